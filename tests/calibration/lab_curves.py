"""Probe curves shaped like the lab's real calibrations, good and failed, for both methods.

The lab's good probes, read with a multimeter at 24 points from contact to
saturation, fit a line over 0.1–2 mm with R² ≈ 0.9999, a worst residual of
11–16 µm and a quadratic-fit gain that falls ≈ 7 % across the range: real
probes bow gently.  :func:`lab_good_curve` reproduces that (gain falling
3 %/mm, output saturating toward the −24 V supply at ~23.5 V).  The probe the
lab failed is straight up to ~10 V and visibly bent above (R² ≈ 0.995 over
0.1–2 mm): :class:`KneeBentCurve` with :func:`lab_bad_curve`.  A DAQ
calibration cannot see above ±10 V, so the failed probe of a DAQ calibration
must bend below 10 V (:func:`daq_bad_curve`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from calibration.points import CalPoint, points_from_micrometer
from hardware_mock.probe_stage import ProbeCurve, ProbeStage

#: The lab's multimeter plan: contact (shim), 0.05 mm, 0.1…2.0 mm by 0.1 mm, two saturated points.
LAB_GAPS_MM: tuple[float, ...] = (
    (0.0127, 0.05) + tuple(round(0.1 * k, 4) for k in range(1, 21)) + (2.1, 2.2)
)


@dataclass(frozen=True)
class KneeBentCurve(ProbeCurve):
    """A probe straight up to ``bend_from_v`` whose gain then falls by ``knee_bend_per_mm`` per mm.

    Beyond the gap ``g0`` where the line reaches ``bend_from_v``, the output loses
    ``½ · G · knee_bend_per_mm · (g − g0)²``: the slope falls linearly from ``G``.
    """

    bend_from_v: float = 10.0
    knee_bend_per_mm: float = 0.0

    def magnitude_v(self, gap_mm: np.ndarray | float) -> np.ndarray:
        """Output magnitude (V): :class:`ProbeCurve`'s, bent beyond ``bend_from_v``."""
        g = np.asarray(gap_mm, dtype=np.float64)
        g0 = (self.bend_from_v - self.offset_v) / self.gain_v_per_mm
        d = np.maximum(g - g0, 0.0)
        return super().magnitude_v(g) - 0.5 * self.gain_v_per_mm * self.knee_bend_per_mm * d**2


def lab_good_curve(gain_v_per_mm: float = 10.8) -> ProbeCurve:
    """A probe the lab accepts: gain falling 3 %/mm, saturating at ~23.5 V."""
    return ProbeCurve(gain_v_per_mm=gain_v_per_mm, bend_per_mm=0.03, saturation_v=23.5, knee_v=0.5)


def lab_bad_curve(gain_v_per_mm: float = 10.8) -> KneeBentCurve:
    """The probe the lab failed: straight to 10 V, gain falling 35 %/mm above (R² ≈ 0.995)."""
    return KneeBentCurve(gain_v_per_mm=gain_v_per_mm, saturation_v=23.5, knee_v=0.5,
                         bend_from_v=10.0, knee_bend_per_mm=0.35)


def daq_bad_curve(gain_v_per_mm: float = 10.8) -> KneeBentCurve:
    """A probe failed by a DAQ calibration: bent from 4 V on, inside the ±10 V the DAQ sees."""
    return KneeBentCurve(gain_v_per_mm=gain_v_per_mm, saturation_v=23.5, knee_v=0.5,
                         bend_from_v=4.0, knee_bend_per_mm=0.25)


def lab_multimeter_points(curve: ProbeCurve, seed: int,
                          gaps_mm: tuple[float, ...] = LAB_GAPS_MM) -> list[CalPoint]:
    """The lab's 24-point multimeter calibration of ``curve`` on the simulated stage."""
    stage = ProbeStage(curve, seed=seed)
    stage.set_shim(gaps_mm[0])
    start = stage.reading_mm
    readings, volts = [], []
    for g in gaps_mm:
        if g > gaps_mm[0]:
            stage.move_to(start + (g - gaps_mm[0]))
        readings.append(round(stage.reading_mm, 4))
        volts.append(stage.multimeter_v())
    return points_from_micrometer(readings, volts, initial_gap_mm=gaps_mm[0], method="multimeter")


def lab_daq_points(curve: ProbeCurve, seed: int, step_mm: float = 0.05,
                   n_samples: int = 1000) -> list[CalPoint]:
    """A DAQ calibration of ``curve``: ``step_mm`` steps from the shim until the ±10 V limit."""
    stage = ProbeStage(curve, seed=seed)
    stage.set_shim(0.0127)
    readings, volts, stds, counts = [], [], [], []
    while True:
        mean, std, count = stage.measure(n_samples)
        if abs(mean) >= 9.95:
            break
        readings.append(round(stage.reading_mm, 4))
        volts.append(mean)
        stds.append(std)
        counts.append(count)
        stage.step(step_mm)
    return points_from_micrometer(readings, volts, initial_gap_mm=0.0127, method="daq",
                                  std_v=stds, n_samples=counts)
