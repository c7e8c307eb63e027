"""Synthetic calibrations on the simulated probe stage, and the auto-range accuracy study.

Run as a script to print the study's figures (the numbers quoted in
docs/calibration.md)::

    .venv/bin/python -m tests.calibration.synthetic
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from calibration.fit import CalibrationResult, calibrate
from calibration.points import CalPoint, points_from_micrometer
from hardware_mock.probe_stage import ProbeCurve, ProbeStage

#: Step plans of the study: (method, step in mm, readings).  DAQ calibrations stop
#: at the ±10 V limit (~0.85 mm), so they need finer steps to have enough points.
PLANS: tuple[tuple[str, float, int], ...] = (
    ("multimeter", 0.10, 22),
    ("multimeter", 0.05, 44),
    ("daq", 0.04, 25),
    ("daq", 0.05, 20),
)

#: Probe curves of the study: default, and variants of gain, droop and saturation.
CURVES: tuple[ProbeCurve, ...] = (
    ProbeCurve(),
    ProbeCurve(gain_v_per_mm=10.6, droop_v=1.0, droop_mm=0.06),
    ProbeCurve(gain_v_per_mm=11.0, saturation_v=18.5, knee_v=1.0),
    ProbeCurve(gain_v_per_mm=10.9, offset_v=0.3, droop_v=0.3),
)


def stage_points(stage: ProbeStage, *, method: str, step_mm: float, n: int,
                 shim_mm: float = 0.0127, n_samples: int = 1000) -> list[CalPoint]:
    """Run the procedure on ``stage``: shim, then ``n`` readings ``step_mm`` apart.

    DAQ readings stop before the first one at the ±10 V limit, as the lab does.
    """
    stage.set_shim(shim_mm)
    readings, volts, stds, counts = [], [], [], []
    for k in range(n):
        if k:
            stage.step(step_mm)
        if method == "daq":
            mean, std, count = stage.measure(n_samples)
            if abs(mean) >= 9.95:
                break
            stds.append(std)
            counts.append(count)
        else:
            mean = stage.multimeter_v()
        readings.append(round(stage.reading_mm, 4))
        volts.append(mean)
    return points_from_micrometer(
        readings, volts, initial_gap_mm=shim_mm, method=method,  # type: ignore[arg-type]
        std_v=stds or None, n_samples=counts or None,
    )


def calibrate_stage(curve: ProbeCurve, *, seed: int, method: str, step_mm: float, n: int,
                    noise_free: bool = False, **stage_kw) -> CalibrationResult:
    """Auto-range calibration of a simulated probe."""
    if noise_free:
        stage_kw.update(reading_error_um=0.0, noise_v=0.0, multimeter_resolution_v=0.0)
    stage = ProbeStage(curve, seed=seed, **stage_kw)
    return calibrate(stage_points(stage, method=method, step_mm=step_mm, n=n),
                     method=method)  # type: ignore[arg-type]


@dataclass(frozen=True)
class StudyRow:
    """Gain-recovery errors (%) of one plan over many seeds."""

    method: str
    step_mm: float
    errors_pct: np.ndarray
    accepted: int

    @property
    def bias_pct(self) -> float:
        return float(self.errors_pct.mean())

    @property
    def worst_pct(self) -> float:
        return float(np.abs(self.errors_pct).max())


def accuracy_study(seeds: range = range(100), curve: ProbeCurve | None = None) -> list[StudyRow]:
    """Auto-range gain recovery on the default probe with the stage's noise, per plan."""
    curve = curve if curve is not None else ProbeCurve()
    rows = []
    for method, step, n in PLANS:
        errs, acc = [], 0
        for seed in seeds:
            res = calibrate_stage(curve, seed=seed, method=method, step_mm=step, n=n)
            errs.append(100.0 * (res.fit.gain_v_per_mm / curve.gain_v_per_mm - 1.0))
            acc += res.decision.accepted
        rows.append(StudyRow(method, step, np.array(errs), acc))
    return rows


def main() -> None:
    print("noise-free curves: auto-range gain error (%)")
    for curve in CURVES:
        errs = [
            100.0 * (calibrate_stage(curve, seed=0, method=m, step_mm=s, n=n, noise_free=True)
                     .fit.gain_v_per_mm / curve.gain_v_per_mm - 1.0)
            for m, s, n in PLANS
        ]
        print(f"  G={curve.gain_v_per_mm:5.2f} V/mm: " + "  ".join(f"{e:+.3f}" for e in errs))
    print("100 seeds, ±2.5 µm reading error, 4 mV DAQ noise, 1 mV multimeter resolution")
    for row in accuracy_study():
        print(f"  {row.method:10s} step {row.step_mm:.2f} mm: bias {row.bias_pct:+.3f} %, "
              f"std {row.errors_pct.std():.3f} %, worst {row.worst_pct:.3f} %, "
              f"accepted {row.accepted}/100")


if __name__ == "__main__":
    main()
