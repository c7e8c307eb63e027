"""Test scenarios of the simulated rig: speed profile, rotor response, probes, tach.

A :class:`Scenario` is a frozen dataclass holding every number the simulated
rig uses; :data:`SCENARIOS` holds the named presets.  Variants are made with
:func:`dataclasses.replace`, e.g.
``replace(SCENARIOS["coastdown"], critical_speed_rpm=18_000)``.

Units are carried by the field names (``_rpm``, ``_um``, ``_mm``, ``_s``,
``_v``, ``_deg``) because a scenario is written by people; the rig converts to
SI on entry.  Every field is checked in ``__post_init__`` and a bad value
raises :class:`ValueError` naming the field, the value and what is allowed.

Speed profile (all phases optional, in this order)::

    rest (pre_roll_s) -> spin-up (spinup_s) -> dwell (dwell_s)
      -> exponential coast-down (coastdown_tau_s, to touchdown_rpm)
      -> rapid stop (stop_s, linear deceleration) -> rest (post_roll_s)

* Spin-up from rest to ``max_speed_rpm`` with linearly falling acceleration
  (``ω = ω_max (2u − u²)``, ``u = t/spinup_s``): speed and angle are smooth
  where it joins the dwell.  ``spinup_s = 0`` starts the record at full speed.
* Coast-down ``ω = ω_max exp(−t/τ)`` until the speed reaches
  ``touchdown_rpm``, then a linear deceleration to rest in about ``stop_s``
  (stretched by at most one revolution so that the rotor stops with the tach
  mark half a turn away from the sensor: the tach idles at rest).
* ``duration_s`` (``None`` = the natural length of the profile) truncates or
  pads the record; after the end the rotor is at rest, the tach idles and the
  probes read their rest gap (plus runout at the rest angle and noise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

from hardware_mock.shapes import RiseShape

__all__ = ["SCENARIOS", "Scenario"]

REFERENCE_SPEED_RPM = 120_000.0
"""Speed at which the speed-dependent amplitudes (2X, 6X, DC shift) are given."""


def _pair(name: str, value: Any, n: int = 2) -> tuple[float, ...]:
    try:
        if isinstance(value, str):
            raise TypeError
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"Scenario.{name} must be a sequence of {n} numbers, got {value!r}") from None
    if len(out) != n:
        raise ValueError(f"Scenario.{name} must have {n} values, got {len(out)}: {value!r}")
    if not all(math.isfinite(v) for v in out):
        raise ValueError(f"Scenario.{name} must be finite, got {value!r}")
    return out


@dataclass(frozen=True)
class Scenario:
    """Everything the simulated rig needs to synthesise one test.

    Speed profile
    -------------
    pre_roll_s
        Seconds at rest before the spin-up (tach idle, probes at rest gap).
    spinup_s
        Spin-up time from rest to ``max_speed_rpm`` (0: start at full speed).
    max_speed_rpm
        Top speed of the test (≤ 150 krpm).
    dwell_s
        Time held at ``max_speed_rpm``.
    coastdown
        ``True``: coast down after the dwell; ``False``: the scenario ends at
        the end of the dwell.
    coastdown_tau_s
        Time constant τ of the exponential coast-down (air drag), 1–600 s.
    touchdown_rpm
        Speed at which the rotor touches down and the rapid stop begins.
    stop_s
        Nominal duration of the rapid stop after touchdown.
    post_roll_s
        Seconds at rest after the stop (part of the natural duration).
    duration_s
        Length of the record; ``None`` = natural length of the profile.
    initial_angle_deg
        Rotor angle at rest before the spin-up (180°: mark at +X, tach idle).

    Synchronous response (rigid-body mode, per plane)
    -------------------------------------------------
    critical_speed_rpm, damping_ratio
        Undamped natural frequency and damping ratio ζ of the rigid-body mode;
        the rotor-centre response to the imbalance is
        ``e Ω²/(1 − Ω² + 2iζΩ)``, ``Ω = ω/ω_n`` (lag 0° → 90° at the critical
        → 180°).
    imbalance_response_um
        Mass eccentricity e (1X amplitude well above the critical), 0-pk, µm.
    imbalance_angle_deg
        Angle of the imbalance from the tach mark, in the direction of rotation.
    plane_gain
        (front, rear) factors on every rotor-motion component (1X, 2X, 6X,
        whirl, DC shift).
    ellipse_xy
        (horizontal, vertical) factors of the forward elliptical orbit: the
        vertical amplitude differs from the horizontal one.

    Runout (fixed in the rotor frame, constant with speed, per plane)
    ------------------------------------------------------------------
    runout_1x_um, runout_1x_angle_deg
        Radial surface error of order 1 (apparent eccentricity) and the angle
        of its high spot from the mark (rotation direction), (front, rear).
    runout_2x_um, runout_2x_angle_deg
        Order-2 out-of-roundness and the angle of one of its high spots.

    Harmonics (forward, fixed in the rotor frame, amplitude ∝ speed²)
    -----------------------------------------------------------------
    harmonic_2x_um, harmonic_2x_angle_deg
        2X (misalignment) orbit radius at 120 krpm and its angle.
    harmonic_6x_um, harmonic_6x_angle_deg
        6X (six-bladed turbines) orbit radius at 120 krpm and its angle.

    Sub-synchronous whirl (forward, narrow band)
    --------------------------------------------
    whirl_amp_um
        Orbit radius of the whirl inside its speed range (before plane and
        ellipse factors).
    whirl_ratio
        Whirl frequency / spin frequency (0.05–0.95).
    whirl_start_rpm, whirl_end_rpm
        Speed range where the whirl exists (inclusive, lower < upper).
    whirl_taper_rpm
        Width of the smooth amplitude ramps at both ends of the range.
    whirl_jitter_hz
        RMS deviation of the whirl frequency around ``whirl_ratio × speed``
        (a smooth random phase modulation: the whirl is a narrow band, not a
        line).  0 = a pure tone.
    whirl_jitter_time_s
        Correlation time of that modulation.

    Probes
    ------
    probe_gap_mm
        Rest gap of (FH, FV, RH, RV), mm (the DAQ's ±10 V covers ~0–0.9 mm).
    probe_gain_v_per_mm
        True sensitivity of each probe, V/mm (the channels report these gains).
    dc_shift_x_um, dc_lift_y_um
        Mean rotor position at 120 krpm relative to rest, (front, rear):
        horizontal shift ∝ (N/120 krpm)², vertical lift ∝ N/120 krpm.
    drive_air_push_um
        (X, Y) displacement of both planes while the turbine drive air is on
        (spin-up and dwell; docs/background/methods.md: the first snapshot of a
        coast-down is pushed by the air).  It ramps in/out over
        ``drive_air_release_s`` when the air is switched on (at the start of
        the spin-up) and off (at the start of the coast-down).
    probe_noise_um
        RMS white noise of each probe channel, in µm of displacement.

    Tach (as the sensor delivers it)
    --------------------------------
    tach_idle_v, tach_on_v
        Level with no target in view and while the target passes.
    tach_duty
        Fraction of a revolution the target covers (0.01–0.5).
    tach_edge_s
        Duration of the band-limited rising edge (0 → 100 %), seconds
        (:func:`hardware_mock.response.rise_shape`: slope-continuous).
    tach_edge_linear_s
        Half-width of the straight part of the rising edge around the instant
        it crosses ``tach_ref_level_v``.  With the default 10.5 µs the two
        samples bracketing that crossing are both on it at ≥ 95.2 kS/s, so a
        linearly interpolated crossing is exact but for noise.
    tach_fall_s
        Duration of the falling edge (centred on the trailing edge of the
        target).  Rise + fall must stay below the pulse duration
        (duty / speed) for the pulse to reach ``tach_on_v`` (75 µs at 120 krpm).
    tach_ref_level_v
        Level the rising edge crosses exactly at the true edge time (the rotor
        angle is 0 mod 2π there).  Default −3.3 V = the level the default
        detector settings trigger at (offset 4.8 V, threshold 1.5 V).
    tach_noise_v
        RMS white noise on the tach channel.
    tach_missing_rate, tach_double_rate
        Probability per revolution that the pulse is missing / that a false
        second pulse follows it (chosen deterministically per revolution).
    tach_double_offset_rev, tach_double_duty
        Where the false pulse starts after the true rising edge (revolutions)
        and how long it lasts (fraction of a revolution).

    Other
    -----
    spare_noise_v
        RMS noise on the spare channels (they carry noise only).
    clip_v
        Input range of the board; every channel saturates at ±clip_v.
    pattern_seed
        Seed of the scenario's random *patterns* (which revolutions lose or
        double their tach pulse, the whirl's phase modulation).  The rig's
        ``seed`` changes the noise only.
    """

    name: str = "coastdown"
    description: str = "spin-up to 120 krpm, short dwell, exponential coast-down, touchdown"
    # speed profile
    pre_roll_s: float = 0.5
    spinup_s: float = 10.0
    max_speed_rpm: float = 120_000.0
    dwell_s: float = 3.0
    coastdown: bool = True
    coastdown_tau_s: float = 50.0
    touchdown_rpm: float = 6_000.0
    stop_s: float = 1.5
    post_roll_s: float = 0.5
    duration_s: float | None = None
    initial_angle_deg: float = 180.0
    # synchronous response
    critical_speed_rpm: float = 20_000.0
    damping_ratio: float = 0.12
    imbalance_response_um: float = 4.0
    imbalance_angle_deg: float = 0.0
    plane_gain: tuple[float, float] = (1.0, 0.8)
    ellipse_xy: tuple[float, float] = (1.0, 0.7)
    # runout
    runout_1x_um: tuple[float, float] = (0.8, 0.6)
    runout_1x_angle_deg: tuple[float, float] = (40.0, -70.0)
    runout_2x_um: tuple[float, float] = (0.3, 0.25)
    runout_2x_angle_deg: tuple[float, float] = (10.0, 100.0)
    # harmonics
    harmonic_2x_um: float = 0.5
    harmonic_2x_angle_deg: float = 30.0
    harmonic_6x_um: float = 0.3
    harmonic_6x_angle_deg: float = -60.0
    # whirl
    whirl_amp_um: float = 2.5
    whirl_ratio: float = 0.42
    whirl_start_rpm: float = 45_000.0
    whirl_end_rpm: float = 90_000.0
    whirl_taper_rpm: float = 4_000.0
    whirl_jitter_hz: float = 1.0
    whirl_jitter_time_s: float = 0.25
    # probes
    probe_gap_mm: tuple[float, float, float, float] = (0.45, 0.44, 0.46, 0.45)
    probe_gain_v_per_mm: tuple[float, float, float, float] = (11.0, 10.9, 11.1, 11.05)
    dc_shift_x_um: tuple[float, float] = (3.0, 2.0)
    dc_lift_y_um: tuple[float, float] = (8.0, 6.0)
    drive_air_push_um: tuple[float, float] = (2.0, -1.0)
    drive_air_release_s: float = 1.0
    probe_noise_um: float = 0.15
    # tach
    tach_idle_v: float = -4.78
    tach_on_v: float = 0.0
    tach_duty: float = 0.15
    tach_edge_s: float = 50e-6
    tach_edge_linear_s: float = 10.5e-6
    tach_fall_s: float = 15e-6
    tach_ref_level_v: float = -3.3
    tach_noise_v: float = 0.01
    tach_missing_rate: float = 0.0
    tach_double_rate: float = 0.0
    tach_double_offset_rev: float = 0.3
    tach_double_duty: float = 0.04
    # other
    spare_noise_v: float = 0.001
    clip_v: float = 10.0
    pattern_seed: int = 0

    def __post_init__(self) -> None:
        # normalise sequences to tuples of floats (lists are accepted)
        for name, n in (
            ("plane_gain", 2),
            ("ellipse_xy", 2),
            ("runout_1x_um", 2),
            ("runout_1x_angle_deg", 2),
            ("runout_2x_um", 2),
            ("runout_2x_angle_deg", 2),
            ("probe_gap_mm", 4),
            ("probe_gain_v_per_mm", 4),
            ("dc_shift_x_um", 2),
            ("dc_lift_y_um", 2),
            ("drive_air_push_um", 2),
        ):
            object.__setattr__(self, name, _pair(name, getattr(self, name), n))
        for f in fields(self):
            v = getattr(self, f.name)
            numeric = isinstance(f.default, float) or f.name == "duration_s"
            if numeric and v is not None:
                if isinstance(v, bool) or not isinstance(v, (int, float)):
                    raise ValueError(f"Scenario.{f.name} must be a number, got {v!r}")
                v = float(v)
                object.__setattr__(self, f.name, v)
            if isinstance(v, float) and not math.isfinite(v):
                raise ValueError(f"Scenario.{f.name} must be finite, got {v}")
        self._check()

    # ------------------------------------------------------------------ checks
    def _range(self, name: str, lo: float, hi: float, *, lo_open: bool = False) -> None:
        v = getattr(self, name)
        ok = (v > lo if lo_open else v >= lo) and v <= hi
        if not ok:
            bracket = "(" if lo_open else "["
            raise ValueError(f"Scenario.{name} = {v} is outside the allowed range {bracket}{lo}, {hi}]")

    def _check(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError("Scenario.name must be a non-empty string")
        r = self._range
        r("pre_roll_s", 0.0, 3600.0)
        r("spinup_s", 0.0, 3600.0)
        r("max_speed_rpm", 0.0, 150_000.0, lo_open=True)
        r("dwell_s", 0.0, 24 * 3600.0)
        r("coastdown_tau_s", 1.0, 600.0)
        if self.coastdown:
            r("touchdown_rpm", 0.0, self.max_speed_rpm, lo_open=True)
        else:
            r("touchdown_rpm", 0.0, 150_000.0, lo_open=True)
        r("stop_s", 0.0, 60.0, lo_open=True)
        r("post_roll_s", 0.0, 3600.0)
        if self.duration_s is not None:
            r("duration_s", 0.0, 24 * 3600.0, lo_open=True)
        r("critical_speed_rpm", 100.0, 150_000.0)
        r("damping_ratio", 1e-3, 2.0)
        r("imbalance_response_um", 0.0, 100.0)
        for name in ("plane_gain", "ellipse_xy"):
            if not all(0.0 <= v <= 10.0 for v in getattr(self, name)):
                raise ValueError(f"Scenario.{name} = {getattr(self, name)} must be in [0, 10]")
        for name in ("runout_1x_um", "runout_2x_um"):
            if not all(0.0 <= v <= 100.0 for v in getattr(self, name)):
                raise ValueError(f"Scenario.{name} = {getattr(self, name)} must be in [0, 100] µm")
        r("harmonic_2x_um", 0.0, 100.0)
        r("harmonic_6x_um", 0.0, 100.0)
        r("whirl_amp_um", 0.0, 100.0)
        r("whirl_ratio", 0.05, 0.95)
        r("whirl_start_rpm", 0.0, 150_000.0)
        r("whirl_end_rpm", 0.0, 150_000.0)
        if not self.whirl_start_rpm < self.whirl_end_rpm:
            raise ValueError(
                f"Scenario.whirl_start_rpm ({self.whirl_start_rpm}) must be below "
                f"whirl_end_rpm ({self.whirl_end_rpm})"
            )
        r("whirl_taper_rpm", 1.0, 50_000.0)
        r("whirl_jitter_hz", 0.0, 50.0)
        r("whirl_jitter_time_s", 0.01, 100.0)
        if not all(0.01 <= v <= 2.0 for v in self.probe_gap_mm):
            raise ValueError(f"Scenario.probe_gap_mm = {self.probe_gap_mm} must be in [0.01, 2] mm")
        if not all(0.1 <= v <= 100.0 for v in self.probe_gain_v_per_mm):
            raise ValueError(
                f"Scenario.probe_gain_v_per_mm = {self.probe_gain_v_per_mm} must be in [0.1, 100]"
            )
        r("drive_air_release_s", 1e-3, 60.0)
        for name in ("dc_shift_x_um", "dc_lift_y_um", "drive_air_push_um"):
            if not all(abs(v) <= 200.0 for v in getattr(self, name)):
                raise ValueError(f"Scenario.{name} = {getattr(self, name)} must be within ±200 µm")
        r("probe_noise_um", 0.0, 100.0)
        r("tach_duty", 0.01, 0.5)
        r("tach_edge_s", 1e-7, 1e-3)
        r("tach_fall_s", 1e-7, 1e-3)
        r("tach_edge_linear_s", 1e-8, 1e-3)
        if not self.tach_on_v != self.tach_idle_v:
            raise ValueError("Scenario.tach_on_v must differ from tach_idle_v")
        lo, hi = sorted((self.tach_idle_v, self.tach_on_v))
        if not lo < self.tach_ref_level_v < hi:
            raise ValueError(
                f"Scenario.tach_ref_level_v = {self.tach_ref_level_v} must lie strictly between "
                f"tach_idle_v ({self.tach_idle_v}) and tach_on_v ({self.tach_on_v})"
            )
        RiseShape.make(
            (self.tach_ref_level_v - self.tach_idle_v) / (self.tach_on_v - self.tach_idle_v),
            self.tach_edge_s,
            self.tach_edge_linear_s,
        )
        r("tach_noise_v", 0.0, 5.0)
        r("tach_missing_rate", 0.0, 0.5)
        r("tach_double_rate", 0.0, 0.5)
        r("tach_double_duty", 0.005, 0.2)
        lo_off = self.tach_duty + 0.02
        hi_off = 0.95 - self.tach_double_duty
        if not lo_off <= self.tach_double_offset_rev <= hi_off:
            raise ValueError(
                f"Scenario.tach_double_offset_rev = {self.tach_double_offset_rev} must be in "
                f"[{lo_off:.3f}, {hi_off:.3f}] (after the true pulse, before the next one)"
            )
        r("spare_noise_v", 0.0, 5.0)
        r("clip_v", 0.1, 100.0)
        if not isinstance(self.pattern_seed, int) or self.pattern_seed < 0:
            raise ValueError(f"Scenario.pattern_seed must be an int >= 0, got {self.pattern_seed!r}")
        if not isinstance(self.coastdown, bool):
            raise ValueError(f"Scenario.coastdown must be True or False, got {self.coastdown!r}")

    def with_(self, **changes: Any) -> Scenario:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)


_BASE = Scenario()

SCENARIOS: dict[str, Scenario] = {
    "coastdown": _BASE,
    "dwell": replace(
        _BASE,
        name="dwell",
        description="constant 60 krpm (whirl present: 60 krpm is inside the whirl range)",
        pre_roll_s=0.0,
        spinup_s=0.0,
        max_speed_rpm=60_000.0,
        dwell_s=20.0,
        coastdown=False,
        post_roll_s=0.0,
    ),
    "runup": replace(
        _BASE,
        name="runup",
        description="run-up from rest to 120 krpm in 40 s through the critical, 2 s dwell",
        spinup_s=40.0,
        dwell_s=2.0,
        coastdown=False,
        post_roll_s=0.0,
    ),
    "coastdown_faults": replace(
        _BASE,
        name="coastdown_faults",
        description="coastdown with missing (0.2 %) and double (0.2 %) tach pulses",
        tach_missing_rate=0.002,
        tach_double_rate=0.002,
    ),
    "saturation": replace(
        _BASE,
        name="saturation",
        description="coastdown with FH set at 0.9 mm gap: it clips at -10 V near the critical",
        probe_gap_mm=(0.9, 0.44, 0.46, 0.45),
    ),
    "coastdown_short": replace(
        _BASE,
        name="coastdown_short",
        description="short test run: 2 s spin-up to 60 krpm, τ = 6 s coast-down through the "
        "critical to 6 krpm (~19 s in all)",
        spinup_s=2.0,
        max_speed_rpm=60_000.0,
        dwell_s=1.0,
        coastdown_tau_s=6.0,
        stop_s=1.0,
    ),
}
"""Named presets.  ``"coastdown"`` is the default of :class:`~hardware_mock.SimulatedRig`."""
