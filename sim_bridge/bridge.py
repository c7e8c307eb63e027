"""Write simulated speed runs as a rig recording.

The orbit simulator works in the MODEL frame (x̃ along gravity, ỹ
horizontal, imbalance at rotor angle ω·t from +x̃ toward +ỹ).  The rig and
:mod:`postproc` work in the RIG frame (X horizontal, Y vertical up, rotation
+Z) with a once-per-revolution tach.  This module turns a list of
:class:`~sim_bridge.orbit.SpeedRun` into a recording in the foundation's HDF5
format (:class:`postproc.recording.RecordingWriter`) that ``postproc process``
reads exactly like a measured coast-down (docs/simulator.md):

* probes FH, FV, RH, RV stored in metres (``raw_units="m"``, not inverted),
  ``X_rig = ỹ`` and ``Y_rig = −x̃``; the motion is cylindrical, so the
  rear plane repeats the front plane;
* a synthetic tach in volts like the rig's sensor — postproc's own synthetic
  tach (:func:`postproc.synth.tach_at`: idle −4.78 V, 0 V while the ~15 %
  target passes, Gaussian-smoothed edges) — whose rising edge fires when the
  imbalance points at −X_rig (the imbalance and the tach target share the 0°
  mark and the tach sensor looks along −X_rig);
* one snapshot per speed (reason ``"simulated"``, ``sync_hz`` = the speed),
  with a :class:`~postproc.model.Gap` before each new speed because simulated
  time is not continuous from one speed to the next.

A run-up or coast-down (:class:`~sim_bridge.orbit.RampRun`, one constant speed
per revolution) is written continuously by :func:`write_ramp_recording`, with
one snapshot per pair of tach revolutions.

Sign chain
----------
The imbalance points along rig angle ``ω t − 90°`` (+x̃ is −Y_rig), so it
points at −X_rig (rig angle 180°) when ``ω t ≡ 270°``: the tach edges are at
``t_k = (3π/2 + 2π k) / ω``.  A rotor centre lagging the imbalance by 180°
then peaks in X at the edge (measured phase ψX = 0°) and in Y a quarter turn
later (ψY = 90°); with ζX = 180°, ζY = 90° both compensate to −180°
(docs/background/methods.md).  ``tests/sim_bridge/test_bridge.py`` checks this
through postproc's own tach, sync and phase code.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.interpolate import CubicSpline

from postproc.model import PROBE_ROLES, RIG_ZETA_DEG, ChannelInfo, RigMetadata
from postproc.synth import (
    TACH_DUTY,
    TACH_IDLE_V,
    TACH_ON_V,
    TACH_TRIGGER_V,
    tach_at,
    tach_from_edges,
)

if TYPE_CHECKING:  # pragma: no cover - typing only
    from sim_bridge.orbit import RampRun, SpeedRun

__all__ = [
    "DEFAULT_SAMPLE_RATE_HZ",
    "TACH_DUTY",
    "TACH_IDLE_V",
    "TACH_ON_V",
    "TACH_RISE_SIGMA_SAMPLES",
    "TACH_TRIGGER_V",
    "RigFrameRamp",
    "RigFrameRun",
    "ramp_to_rig_frame",
    "sim_channels",
    "tach_edge_times",
    "tach_waveform_v",
    "to_rig_frame",
    "write_ramp_recording",
    "write_recording",
]

DEFAULT_SAMPLE_RATE_HZ = 100_000.0
"""Sample rate of simulated recordings: the rig's usual 100 kHz."""

TACH_RISE_SIGMA_SAMPLES = 1.0
"""Width of the synthetic tach edges in sample periods: each transition is a
normal-CDF step of standard deviation one sample period (10 µs at 100 kHz, the
edge model of :data:`postproc.synth.TACH_RISE_SIGMA_S`, which postproc's
sub-sample edge interpolation is built for)."""

_TACH_FIRE_ANGLE_RAD = 1.5 * math.pi
"""Rotor angle ω·t (model frame, from +x̃) at which the imbalance points at −X_rig."""


def sim_channels() -> tuple[ChannelInfo, ...]:
    """Channel map of a simulated recording.

    Probes in metres (not inverted: the bridge already writes +X/+Y), with the
    rig's tach sensor angles ζX = 180°, ζY = 90°; tach in volts.
    """
    probes = tuple(
        ChannelInfo(
            name=role,
            role=role,
            physical_channel=f"sim/{role}",
            raw_units="m",
            inverted=False,
            sensor_angle_deg=RIG_ZETA_DEG[role],
        )
        for role in PROBE_ROLES
    )
    tach = ChannelInfo(name="TACH", role="tach", physical_channel="sim/tach", raw_units="V")
    return (*probes, tach)


def tach_edge_times(speed_hz: float, t0_s: float, t1_s: float) -> np.ndarray:
    """Times in ``[t0_s, t1_s)`` at which the synthetic tach fires.

    The imbalance is at model angle ``ω t``; it points at −X_rig when
    ``ω t ≡ 3π/2 (mod 2π)``.

    Examples
    --------
    >>> tach_edge_times(1.0, 0.0, 2.0)
    array([0.75, 1.75])
    """
    _check_speed(speed_hz)
    omega = 2.0 * math.pi * speed_hz
    k0 = math.ceil((omega * t0_s - _TACH_FIRE_ANGLE_RAD) / (2.0 * math.pi) - 1e-12)
    k1 = math.ceil((omega * t1_s - _TACH_FIRE_ANGLE_RAD) / (2.0 * math.pi) - 1e-12)
    k = np.arange(k0, k1, dtype=np.float64)
    return (_TACH_FIRE_ANGLE_RAD + 2.0 * math.pi * k) / omega


def tach_waveform_v(
    t_s: np.ndarray,
    speed_hz: float,
    *,
    idle_v: float = TACH_IDLE_V,
    on_v: float = TACH_ON_V,
    duty: float = TACH_DUTY,
    rise_sigma_s: float = TACH_RISE_SIGMA_SAMPLES / DEFAULT_SAMPLE_RATE_HZ,
    trigger_v: float = TACH_TRIGGER_V,
) -> np.ndarray:
    """Synthetic tach voltage at times ``t_s`` for a rotor at constant speed.

    :func:`postproc.synth.tach_at` with the rotor angle of the simulator's time
    base (imbalance at ``ω t``).  The output idles at ``idle_v`` and sits at
    ``on_v`` while the target passes (``duty`` of a revolution from each
    edge); each transition is a
    normal-CDF step of standard deviation ``rise_sigma_s`` placed so the
    continuous signal crosses ``trigger_v`` rising exactly at each
    :func:`tach_edge_times` instant (and falling at the end of the target).

    Parameters
    ----------
    t_s
        Sample times, s (the simulator's time base: imbalance at ``ω t``).
    speed_hz
        Rotor speed, Hz.
    idle_v, on_v
        Output without and with the target in front of the sensor, V.
    duty
        Fraction of a revolution covered by the target, 0 < duty < 0.5.
    rise_sigma_s
        Standard deviation of the edges, s (default one sample at 100 kHz).
    trigger_v
        Level crossed (rising) exactly at each edge instant.

    Returns
    -------
    ndarray
        Volts, same shape as ``t_s``.

    Examples
    --------
    >>> v = tach_waveform_v(np.array([0.0, 0.75e-3, 0.8e-3]), 1000.0)
    >>> [round(float(x), 3) + 0.0 for x in v]
    [-4.78, -3.3, 0.0]
    """
    _check_speed(speed_hz)
    if not 0.0 < duty < 0.5:
        raise ValueError(f"tach duty must be 0 < duty < 0.5, got {duty}")
    if not on_v > trigger_v > idle_v:
        raise ValueError(
            "tach levels must satisfy idle_v < trigger_v < on_v, "
            f"got {idle_v}, {trigger_v}, {on_v}"
        )
    _check_rise(rise_sigma_s, duty, speed_hz)
    # θ = ω t − 3π/2 is 0 (mod 2π) exactly at the tach_edge_times instants
    raw, _ = tach_at(np.asarray(t_s, dtype=np.float64), speed_hz, math.inf,
                     -_TACH_FIRE_ANGLE_RAD, duty=duty, low_v=idle_v, high_v=on_v,
                     trigger_v=trigger_v, rise_sigma_s=rise_sigma_s)
    return raw


@dataclass(frozen=True)
class RigFrameRun:
    """One speed resampled onto the recording's clock, in the rig frame.

    Attributes
    ----------
    speed_rpm
        Rotor speed.
    t_s
        Sample times in the simulator's time base (uniform at the recording rate).
    x_m, y_m
        Rotor centre along +X_rig (= ỹ) and +Y_rig (= −x̃), m.
    tach_v
        Synthetic tach, V.
    """

    speed_rpm: float
    t_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    tach_v: np.ndarray

    @property
    def speed_hz(self) -> float:
        """Rotor speed, Hz."""
        return self.speed_rpm / 60.0


def to_rig_frame(run: SpeedRun, sample_rate_hz: float = DEFAULT_SAMPLE_RATE_HZ) -> RigFrameRun:
    """Resample a run onto a uniform clock and rotate it into the rig frame.

    The simulator's kept revolutions are resampled with a cubic spline and
    transformed with ``X_rig = ỹ``, ``Y_rig = −x̃``.  The solver stores at
    least 100 samples per revolution, so the spline's error is ~4e-8 of the
    1X amplitude and ~5e-5 of a 6X harmonic ((2π/m)⁴/384 at m samples per
    cycle); going down to 100 kHz at the highest speeds (233 kHz at
    140 krpm) needs no anti-alias filter because the orbit holds nothing
    near 21X.  The resampled span never extends past the simulated one.

    Raises
    ------
    ValueError
        If the run has fewer than 4 samples, non-increasing times, or
        non-finite rotor motion.
    """
    if not (math.isfinite(sample_rate_hz) and sample_rate_hz > 0):
        raise ValueError(f"sample_rate_hz must be > 0 and finite, got {sample_rate_hz}")
    speed_hz = float(run.speed_rpm) / 60.0
    _check_speed(speed_hz)
    t = np.asarray(run.t_s, dtype=np.float64)
    xm = np.asarray(run.rotor_x_m, dtype=np.float64)
    ym = np.asarray(run.rotor_y_m, dtype=np.float64)
    label = f"SpeedRun at {run.speed_rpm:.6g} rpm"
    if t.ndim != 1 or t.size < 4 or xm.shape != t.shape or ym.shape != t.shape:
        raise ValueError(
            f"{label}: t_s, rotor_x_m, rotor_y_m must be 1-D of equal length >= 4, got shapes "
            f"{t.shape}, {xm.shape}, {ym.shape}"
        )
    dt = np.diff(t)
    if not np.all(dt > 0):
        raise ValueError(f"{label}: t_s must be strictly increasing")
    if not (np.all(np.isfinite(xm)) and np.all(np.isfinite(ym))):
        raise ValueError(f"{label}: rotor motion contains non-finite values")
    n_out = int(math.floor((t[-1] - t[0]) * sample_rate_hz + 1e-9)) + 1
    t_out = t[0] + np.arange(n_out) / sample_rate_hz
    t_out = np.minimum(t_out, t[-1])  # guard the last sample against round-off
    x_rig = CubicSpline(t, ym)(t_out)
    y_rig = -CubicSpline(t, xm)(t_out)
    sigma_s = TACH_RISE_SIGMA_SAMPLES / sample_rate_hz
    tach = tach_waveform_v(t_out, speed_hz, rise_sigma_s=sigma_s)
    return RigFrameRun(float(run.speed_rpm), t_out, x_rig, y_rig, tach)


def write_recording(
    runs: Sequence[SpeedRun],
    path: str | Path,
    *,
    sample_rate_hz: float = DEFAULT_SAMPLE_RATE_HZ,
    metadata: RigMetadata | None = None,
    settings: Mapping[str, Any] | None = None,
) -> Path:
    """Write speed runs as one recording, one snapshot per usable speed.

    Runs are written in the given order.  A run whose motion is missing or not
    finite (e.g. ``status == "error"``) gets no snapshot; every run, written or
    not, is listed with its status in ``settings["simulation"]["runs"]`` of the
    recording, together with the keys of ``settings``.

    Parameters
    ----------
    runs
        Results of :func:`sim_bridge.orbit.simulate_speed`.
    path
        Output HDF5 file.
    sample_rate_hz
        Sample rate of the recording.
    metadata
        Rig/test description stored with the recording.
    settings
        Extra JSON-serialisable settings (e.g. the simulation parameters).

    Returns
    -------
    Path
        ``path``.
    """
    run_table: list[dict[str, Any]] = []
    prepared: list[tuple[SpeedRun, RigFrameRun | None, str]] = []
    for run in runs:
        try:
            rig = to_rig_frame(run, sample_rate_hz)
            note = ""
        except ValueError as exc:
            rig, note = None, str(exc)
        prepared.append((run, rig, note))
    for run, rig, note in prepared:
        run_table.append(
            {
                "speed_rpm": float(run.speed_rpm),
                "status": str(run.status),
                "message": str(run.message) or note,
                "min_film_m": _finite_or_none(run.min_film_m),
                "growth_m": _finite_or_none(run.growth_m),
                "written": rig is not None,
            }
        )
    all_settings = _with_simulation(settings, sample_rate_hz, runs=run_table)
    with _writer(path, sample_rate_hz, metadata, all_settings) as writer:
        first = True
        for run, rig, _ in prepared:
            if rig is None:
                continue
            if not first:
                writer.add_gap(-1, f"simulator: new speed {run.speed_rpm:.6g} rpm")
            first = False
            start = writer.n_samples
            block = np.vstack([rig.x_m, rig.y_m, rig.x_m, rig.y_m, rig.tach_v])
            writer.append(block)
            writer.add_snapshot(
                start,
                writer.n_samples,
                "simulated",
                label=f"{run.speed_rpm / 1000.0:.3f} krpm, {run.status}",
                sync_hz=rig.speed_hz,
            )
    return Path(path)


def _writer(path: str | Path, sample_rate_hz: float, metadata: RigMetadata | None,
            settings: dict[str, Any]) -> Any:
    """A :class:`postproc.recording.RecordingWriter` of a simulated recording."""
    from postproc.recording import RecordingWriter

    return RecordingWriter(Path(path), sim_channels(), sample_rate_hz, metadata=metadata,
                           source="simulator", device="Orbit simulator (sim_bridge)",
                           requested_rate_hz=sample_rate_hz, settings=settings)


def _with_simulation(settings: Mapping[str, Any] | None, sample_rate_hz: float,
                     **extra: Any) -> dict[str, Any]:
    """``settings`` with its ``"simulation"`` entry holding how the recording was made."""
    out: dict[str, Any] = dict(settings or {})
    sim = dict(out.get("simulation", {}))
    sim.update(_frame_settings(sample_rate_hz), **extra)
    out["simulation"] = sim
    return out


def _frame_settings(sample_rate_hz: float) -> dict[str, Any]:
    """How the recording was made from the simulation (stored in its settings)."""
    return {
        "frame": "X_rig = y_model, Y_rig = -x_model; front plane = rear plane",
        "tach": {
            "fires_when": "imbalance points at -X_rig (model angle omega*t = 270 deg)",
            "idle_v": TACH_IDLE_V,
            "on_v": TACH_ON_V,
            "duty": TACH_DUTY,
            "rise_sigma_s": TACH_RISE_SIGMA_SAMPLES / sample_rate_hz,
            "trigger_v": TACH_TRIGGER_V,
        },
    }


@dataclass(frozen=True)
class RigFrameRamp:
    """A run-up or coast-down resampled onto the recording's clock, in the rig frame.

    Attributes
    ----------
    t_s
        Sample times in the simulator's time base (uniform at the recording rate).
    x_m, y_m
        Rotor centre along +X_rig (= ỹ) and +Y_rig (= −x̃), m.
    tach_v
        Synthetic tach, V.
    edges_s
        Its rising edges within the span (the imbalance pointing at −X_rig).
    """

    t_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    tach_v: np.ndarray
    edges_s: np.ndarray


def ramp_to_rig_frame(ramp: RampRun,
                      sample_rate_hz: float = DEFAULT_SAMPLE_RATE_HZ) -> RigFrameRamp:
    """Resample a speed ramp onto a uniform clock, rotate it into the rig frame, add a tach.

    The motion is resampled as in :func:`to_rig_frame`.  The rotor angle is
    piecewise linear (one constant speed per revolution), so the tach edges —
    where the angle is 3π/2 (mod 2π) — and the ends of the target passages
    are found exactly by linear interpolation of the unwrapped angle, and
    :func:`postproc.synth.tach_from_edges` draws the waveform.

    Raises
    ------
    ValueError
        Fewer than 4 samples, non-increasing times, non-finite motion, or a
        speed too high for the sample rate's edge width.
    """
    if not (math.isfinite(sample_rate_hz) and sample_rate_hz > 0):
        raise ValueError(f"sample_rate_hz must be > 0 and finite, got {sample_rate_hz}")
    t = np.asarray(ramp.t_s, dtype=np.float64)
    xm = np.asarray(ramp.rotor_x_m, dtype=np.float64)
    ym = np.asarray(ramp.rotor_y_m, dtype=np.float64)
    speed_hz = np.asarray(ramp.speed_rpm, dtype=np.float64) / 60.0
    if t.ndim != 1 or t.size < 4 or xm.shape != t.shape or ym.shape != t.shape:
        raise ValueError(f"ramp: t_s, rotor_x_m, rotor_y_m must be 1-D of equal length >= 4, "
                         f"got shapes {t.shape}, {xm.shape}, {ym.shape}")
    if not np.all(np.diff(t) > 0):
        raise ValueError("ramp: t_s must be strictly increasing")
    if not (np.all(np.isfinite(xm)) and np.all(np.isfinite(ym))):
        raise ValueError("ramp: rotor motion contains non-finite values")
    for f in (speed_hz.min(), speed_hz.max()):
        _check_speed(float(f))
    sigma_s = TACH_RISE_SIGMA_SAMPLES / sample_rate_hz
    _check_rise(sigma_s, TACH_DUTY, float(speed_hz.max()))
    n_out = int(math.floor((t[-1] - t[0]) * sample_rate_hz + 1e-9)) + 1
    t_out = np.minimum(t[0] + np.arange(n_out) / sample_rate_hz, t[-1])
    x_rig = CubicSpline(t, ym)(t_out)
    y_rig = -CubicSpline(t, xm)(t_out)
    ang = np.unwrap(np.asarray(ramp.angle_rad, dtype=np.float64))
    two_pi = 2.0 * math.pi
    # one pulse more on each side, so pulses overlapping the ends are drawn whole
    k = np.arange(math.floor((ang[0] - _TACH_FIRE_ANGLE_RAD) / two_pi) - 1,
                  math.ceil((ang[-1] - _TACH_FIRE_ANGLE_RAD) / two_pi) + 2)
    fire = _TACH_FIRE_ANGLE_RAD + two_pi * k

    def time_at(target: np.ndarray) -> np.ndarray:
        out = np.interp(target, ang, t)
        before, after = target < ang[0], target > ang[-1]
        out[before] = t[0] - (ang[0] - target[before]) / (two_pi * speed_hz[0])
        out[after] = t[-1] + (target[after] - ang[-1]) / (two_pi * speed_hz[-1])
        return out

    rises = time_at(fire)
    tach = tach_from_edges(t_out, rises, time_at(fire + two_pi * TACH_DUTY),
                           rise_sigma_s=sigma_s)
    edges = rises[(rises >= t_out[0]) & (rises <= t_out[-1])]
    return RigFrameRamp(t_out, x_rig, y_rig, tach, edges)


def write_ramp_recording(
    ramp: RampRun,
    path: str | Path,
    *,
    sample_rate_hz: float = DEFAULT_SAMPLE_RATE_HZ,
    metadata: RigMetadata | None = None,
    settings: Mapping[str, Any] | None = None,
) -> Path:
    """Write a speed ramp as one continuous recording, one snapshot per tach revolution.

    Snapshot ``k`` spans the two revolutions from tach edge ``k`` to edge
    ``k + 2`` (the least the synchronous estimators take) with a tenth of a
    revolution to spare on each side, so the detector sees the edges whole;
    it is labelled with its mean speed.

    Returns
    -------
    Path
        ``path``.
    """
    rig = ramp_to_rig_frame(ramp, sample_rate_hz)
    all_settings = _with_simulation(settings, sample_rate_hz, ramp={
        "status": str(ramp.status), "message": str(ramp.message)})
    with _writer(path, sample_rate_hz, metadata, all_settings) as writer:
        writer.append(np.vstack([rig.x_m, rig.y_m, rig.x_m, rig.y_m, rig.tach_v]))
        n = writer.n_samples
        at = (rig.edges_s - rig.t_s[0]) * sample_rate_hz
        for a, b in zip(at[:-2], at[2:], strict=True):
            spare = 0.05 * (b - a)
            start, stop = int(math.floor(a - spare)), int(math.ceil(b + spare))
            if start < 0 or stop > n:
                continue
            rev_hz = 2.0 * sample_rate_hz / (b - a)
            writer.add_snapshot(start, stop, "simulated", label=f"{rev_hz * 0.06:.3f} krpm",
                                sync_hz=rev_hz)
    return Path(path)


def _finite_or_none(value: Any) -> float | None:
    try:
        v = float(value)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _check_rise(rise_sigma_s: float, duty: float, speed_hz: float) -> None:
    period = 1.0 / speed_hz
    if not 0.0 < rise_sigma_s <= duty * period / 4.0:
        raise ValueError(
            f"tach rise_sigma_s must be > 0 and <= {duty * period / 4.0:.3g} s (a quarter of "
            f"the target passage, duty {duty} at {speed_hz:.6g} Hz), got {rise_sigma_s:.3g} s; "
            "raise the sample rate for higher speeds"
        )


def _check_speed(speed_hz: float) -> None:
    if not (math.isfinite(speed_hz) and speed_hz > 0):
        raise ValueError(f"speed must be > 0 and finite, got {speed_hz} Hz")
