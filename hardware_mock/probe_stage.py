"""A simulated proximity probe on a micrometer stage, for calibrating without a rig.

The lab calibrates each eddy-current probe in the rig (calibration.md): the
probe sits on a manual linear stage, is brought in until a shim is trapped
against the rotor, then backed off step by step while the micrometer reading
and the voltage are written down.  :class:`ProbeStage` plays that bench: you
set the shim, move the micrometer, and read the voltage either as a hand-held
multimeter would (straight after the proximitor, the full ~0…−24 V swing) or
as the DAQ does (through the amplifier, averaged over a block of samples,
clipped at the board's ±10 V input).

The response curve (:class:`ProbeCurve`)
----------------------------------------
In magnitude ``u`` (volts away from zero, growing with the gap ``g`` in mm)::

    x(g) = v0 + G·g − A·exp(−g/λ)                 linear line + near-contact droop
    u(g) = Vsat − s·ln(1 + exp((Vsat − x)/s))     smooth saturation toward Vsat

* ``G`` is the true linear gain (V/mm), 10.6–11.0 V/mm for the rig's probes.
* Near contact the ``A·exp(−g/λ)`` term pulls the first one or two points
  (0.0127 mm shim, ~0.11 mm) *below* the line, as real probes do.
* Toward the proximitor's −24 V supply the output rounds off and flattens at
  ``Vsat`` (~20 V magnitude); the knee width is ``s``.  With the defaults the
  curve departs from the line by less than one micrometer division (5 µm,
  ≈ 55 mV) from ~0.2 mm to ~1.65 mm.
* ``bend_per_mm`` makes a *failed* probe: the gain falls by that fraction per
  mm of gap (``G·g·(1 − bend·g/2)``), a visible bow that a good probe lacks.

Sign conventions
----------------
* The proximitor's output is negative and goes from ~0 V at contact toward
  its −24 V supply as the gap opens: ``polarity=-1`` (default) gives
  ``V = −u``.  ``polarity=+1`` gives magnitudes, as many calibration sheets
  are written.
* The DAQ sees ``amp_gain · V`` (the rig's amplifier has net gain 1; its
  phase switch is set to NOR for calibration), clipped to ±10 V.
* The micrometer reading rises as the gap opens with ``direction=+1`` and
  falls with ``direction=-1`` (it depends on how the stage is mounted).

Noise (all deterministic for a given ``seed`` and call sequence)
----------------------------------------------------------------
* Positioning: each move lands within the reading error of the vernier
  (uniform ±``reading_error_um``, default 2.5 µm = half a 5 µm division).
* DAQ samples: white noise of ``noise_v`` rms (default 4 mV) on every sample.
* Multimeter: the displayed value is the mean over its integration time
  (noise averaged away) rounded to ``multimeter_resolution_v`` (1 mV).

Examples
--------
>>> stage = ProbeStage(seed=1)
>>> stage.set_shim(0.0127)
>>> stage.move_to(stage.reading_mm + 0.5)
>>> round(stage.gap_mm, 2)
0.51
>>> v = stage.multimeter_v()
>>> -6.5 < v < -5.5
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["DAQ_RANGE_V", "ProbeCurve", "ProbeStage"]

DAQ_RANGE_V = 10.0
"""Input range of the NI PCI-4472 (the board clips at ±10 V)."""


@dataclass(frozen=True)
class ProbeCurve:
    """The static voltage-vs-gap curve of one probe + proximitor.

    Parameters
    ----------
    gain_v_per_mm
        True linear sensitivity ``G`` (V/mm).
    offset_v
        Intercept ``v0`` of the linear line (V, magnitude).
    droop_v, droop_mm
        Near-contact deficit ``A`` (V) and its decay length ``λ`` (mm).
    saturation_v
        Magnitude ``Vsat`` the output flattens at (V), below the −24 V supply.
    knee_v
        Width ``s`` of the saturation knee (V).
    bend_per_mm
        Fractional loss of gain per mm of gap; 0 for a good probe.
    """

    gain_v_per_mm: float = 10.8
    offset_v: float = 0.8
    droop_v: float = 0.7
    droop_mm: float = 0.045
    saturation_v: float = 20.5
    knee_v: float = 0.7
    bend_per_mm: float = 0.0

    def __post_init__(self) -> None:
        for name in ("gain_v_per_mm", "droop_mm", "saturation_v", "knee_v"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"ProbeCurve.{name} must be > 0 and finite, got {value}")
        for name in ("offset_v", "droop_v", "bend_per_mm"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"ProbeCurve.{name} must be finite")

    def linear_v(self, gap_mm: np.ndarray | float) -> np.ndarray:
        """The ideal line ``v0 + G·g`` (magnitude, V)."""
        g = np.asarray(gap_mm, dtype=np.float64)
        return self.offset_v + self.gain_v_per_mm * g

    def magnitude_v(self, gap_mm: np.ndarray | float) -> np.ndarray:
        """Output magnitude ``u(g)`` in volts (0 … ``saturation_v``)."""
        g = np.asarray(gap_mm, dtype=np.float64)
        if np.any(g < 0):
            raise ValueError("gap_mm must be >= 0 (the probe cannot go through the rotor)")
        x = (
            self.offset_v
            + self.gain_v_per_mm * g * (1.0 - 0.5 * self.bend_per_mm * g)
            - self.droop_v * np.exp(-g / self.droop_mm)
        )
        s = self.knee_v
        # Vsat - s*softplus((Vsat - x)/s), written to stay finite for any x
        z = (self.saturation_v - x) / s
        softplus = np.where(z > 30.0, z, np.log1p(np.exp(np.minimum(z, 30.0))))
        return self.saturation_v - s * softplus


class ProbeStage:
    """A probe on a micrometer stage in front of the rotor, with its readouts.

    Parameters
    ----------
    curve
        The probe's response; default a good probe at 10.8 V/mm.
    seed
        Seed of the noise generator (same seed + same calls = same values).
    polarity
        −1: proximitor output negative (the real instrument); +1: magnitudes.
    direction
        +1: the micrometer reading rises as the gap opens; −1: it falls.
    start_reading_mm
        Micrometer reading when the shim is trapped.
    reading_error_um
        Half-width of the uniform positioning error of each move (µm).
    noise_v
        RMS white noise on each DAQ sample (V).
    amp_gain
        Net amplifier gain between proximitor and DAQ.
    multimeter_resolution_v
        Display resolution of the multimeter (V).
    """

    def __init__(
        self,
        curve: ProbeCurve | None = None,
        *,
        seed: int = 0,
        polarity: int = -1,
        direction: int = +1,
        start_reading_mm: float = 5.0,
        reading_error_um: float = 2.5,
        noise_v: float = 0.004,
        amp_gain: float = 1.0,
        multimeter_resolution_v: float = 0.001,
    ) -> None:
        if polarity not in (-1, 1):
            raise ValueError(f"polarity must be -1 or +1, got {polarity}")
        if direction not in (-1, 1):
            raise ValueError(f"direction must be -1 or +1, got {direction}")
        if reading_error_um < 0 or noise_v < 0 or multimeter_resolution_v < 0:
            raise ValueError("reading_error_um, noise_v and multimeter_resolution_v must be >= 0")
        if not amp_gain > 0:
            raise ValueError(f"amp_gain must be > 0, got {amp_gain}")
        self.curve = curve if curve is not None else ProbeCurve()
        self.polarity = polarity
        self.direction = direction
        self.reading_error_um = float(reading_error_um)
        self.noise_v = float(noise_v)
        self.amp_gain = float(amp_gain)
        self.multimeter_resolution_v = float(multimeter_resolution_v)
        self._rng = np.random.default_rng(seed)
        self._start_reading_mm = float(start_reading_mm)
        self._shim_mm = 0.0127
        self.reading_mm = float(start_reading_mm)
        self.gap_mm = self._shim_mm

    # ------------------------------------------------------------------ stage
    @property
    def true_gain_v_per_mm(self) -> float:
        """The probe's true linear gain (V/mm) that a calibration should find."""
        return self.curve.gain_v_per_mm

    def set_shim(self, shim_mm: float) -> None:
        """Bring the probe in until a shim of ``shim_mm`` is just trapped.

        The micrometer then reads ``start_reading_mm`` and the gap is the shim
        thickness (the shim is removed before the first reading).
        """
        if not (math.isfinite(shim_mm) and shim_mm >= 0):
            raise ValueError(f"shim_mm must be >= 0 and finite, got {shim_mm}")
        self._shim_mm = float(shim_mm)
        self.reading_mm = self._start_reading_mm
        self.gap_mm = self._shim_mm

    def move_to(self, reading_mm: float) -> None:
        """Turn the micrometer to ``reading_mm``; the gap follows (with reading error)."""
        if not math.isfinite(reading_mm):
            raise ValueError(f"reading_mm must be finite, got {reading_mm}")
        travel = self.direction * (reading_mm - self._start_reading_mm)
        if travel < -self._shim_mm:
            raise ValueError(
                f"micrometer reading {reading_mm:.4f} mm would push the probe "
                f"{-travel - self._shim_mm:.4f} mm into the rotor"
            )
        error_mm = 0.0
        if travel > 0 and self.reading_error_um > 0:
            error_mm = self._rng.uniform(-1.0, 1.0) * self.reading_error_um * 1e-3
        self.reading_mm = float(reading_mm)
        self.gap_mm = max(self._shim_mm + travel + error_mm, 0.0)

    def step(self, increment_mm: float) -> None:
        """Back the probe off by ``increment_mm`` of gap (reading moves by ``direction``)."""
        self.move_to(self.reading_mm + self.direction * increment_mm)

    # --------------------------------------------------------------- readouts
    def proximitor_v(self) -> float:
        """Noise-free proximitor output at the current gap (V, signed)."""
        return float(self.polarity * self.curve.magnitude_v(self.gap_mm))

    def multimeter_v(self) -> float:
        """What a hand-held multimeter right after the proximitor displays (V)."""
        v = self.proximitor_v()
        if self.multimeter_resolution_v > 0:
            v = round(v / self.multimeter_resolution_v) * self.multimeter_resolution_v
        return float(v)

    def daq_samples(self, n_samples: int) -> np.ndarray:
        """``n_samples`` DAQ samples (V) at the current gap, noisy and clipped at ±10 V."""
        if n_samples < 1:
            raise ValueError(f"n_samples must be >= 1, got {n_samples}")
        v = self.amp_gain * self.proximitor_v()
        samples = v + self.noise_v * self._rng.standard_normal(int(n_samples))
        return np.clip(samples, -DAQ_RANGE_V, DAQ_RANGE_V)

    def measure(self, n_samples: int) -> tuple[float, float, int]:
        """Average a DAQ block: ``(mean_v, std_v, n)`` (the calibration's VoltageSource)."""
        samples = self.daq_samples(n_samples)
        std = float(samples.std(ddof=1)) if samples.size > 1 else 0.0
        return float(samples.mean()), std, int(samples.size)

    def describe(self) -> str:
        """One line for the user interface."""
        return (
            f"simulated probe on micrometer stage ({self.curve.gain_v_per_mm:.2f} V/mm, "
            f"{'rising' if self.direction > 0 else 'falling'} reading)"
        )
