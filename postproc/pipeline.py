"""Batch processing of recordings: ``postproc process INPUT... --out DIR``.

One recording is processed window by window, streaming (the samples are read
in blocks of about a second -- one h5py read per channel, float32 as stored,
probes converted to metres once per block -- so memory does not grow with the
recording; spectra go straight to ``spectra.h5``).  Per window the tach runs
once, the four probes' nX phasors come from one fit
(:func:`postproc.sync.sync_phasors_multi`; the thesis method goes through
:func:`postproc.sync.sync_response_multi`) and their spectra from one FFT
call (``benchmarks/bench_pipeline.py`` prints the throughput and a breakdown):

1. **Windows.**  ``--windows auto`` (default) uses the stored snapshots when
   they cover at least half of the stored samples (timed saving, legacy
   files, simulator sweeps); otherwise -- a continuous recording with few or no
   snapshots, e.g. a whole coast-down -- it cuts **consecutive, non-overlapping
   windows of** ``--window-s`` (default 0.2 s, the old program's 20,000
   samples at 100 kHz) through every gap-free stretch of the recording
   (a window never spans a recorded gap; a trailing part shorter than a
   window is not processed).  ``--every-rpm N`` keeps only windows whose speed
   differs by at least N rpm from the last kept one (speed is measured first,
   from the tach only, so skipped windows cost almost nothing).
   ``--windows snapshots`` / ``continuous`` force either rule.
2. **Tach** (:func:`postproc.tach.estimate_speed`): speed, sub-sample edges.
   Tach settings come from the recording's stored settings (``settings["tach"]``),
   else the defaults; a legacy pulse train (units ``"1"``) uses
   :meth:`~postproc.tach.TachSettings.for_pulse_train`.
3. **Per probe**: clipping check on the raw volts (any sample with
   ``|v| >= --clip-v``, default 9.95 V of the ±10 V input), NaN check, nX
   phasors (:func:`postproc.sync.sync_phasors_multi` over the probes that
   passed those checks; ``--method thesis``: ``sync_response_multi``), the sensor
   orientation correction (:func:`postproc.phase.compensate_phase_deg`, ζ from
   the recording's channels unless ``--zeta`` overrides), the mean position
   (over the whole revolutions between the first and last tach edge when there
   are any -- a fractional revolution biases the mean by up to A/(π·revs) of
   the 1X amplitude A -- else over the window),
   the amplitude spectrum (Hann, single precision) and its largest
   sub-synchronous peak.
4. **Per plane**: the Childs ellipse of each order.
5. **After the last window**: the centerline normalisation, the coast-down
   fit, the onset/end speeds of sub-synchronous vibration, baseline
   subtraction / slow-roll compensation, CSV tables, figures, ``report.html``.

Outputs (in ``--out``; one sub-folder per input when there are several)
----------------------------------------------------------------------
``sync.csv``
    one row per window × probe × order: ``snapshot, time_s`` (window centre
    from the recording start), ``speed_rpm, channel, order, amp_um`` (0-pk),
    ``phase_deg`` (measured φ = −lag from the tach rising edge, in (−360, 0]),
    ``phase_comp_deg`` (after the sensor-orientation correction, negative =
    lag, → −180° well above the critical), ``method, n_revs, status, flag``.
``major_axis.csv``
    per window × plane × order: ``major_um, minor_um, precession``
    (forward/backward/line), ``major_angle_deg`` (from +X toward +Y).
``centerline.csv``
    per window × plane: ``x_um, y_um`` (mean position) and ``x_norm_um,
    y_norm_um`` (minus the reference window's), ``is_reference``.
``subsync.csv`` / ``subsync_events.csv``
    per window × probe: largest sub-synchronous peak ``peak_hz, amp_um,
    whirl_ratio, above_threshold``; and each stretch above the threshold
    with its ``onset_rpm, end_rpm`` (time order).
``coastdown.csv`` / ``coastdown_fit.csv``
    speed of every window with the fitted speed and ``in_fit``; the fit
    (``n0_rpm, tau_s, tau_std_s, t0_s, t_end_s, ...``).
``spectra.h5``
    the cascade/waterfall data (:class:`postproc.spectra.CascadeWriter`).
``sync_minus_baseline.csv`` (``--baseline``), ``sync_slow_roll.csv`` (``--slow-roll-rpm``)
    the columns of ``sync.csv`` plus ``speed_mismatch_rpm,
    baseline_speed_rpm, pairing`` / the slow-roll phasor used.
``summary.json``, figures (PNG + SVG, :mod:`postproc.plots`), ``report.html``.

Bad input (each reported per window with a reason, flagged in the CSVs)
-----------------------------------------------------------------------
=====================  ==========================================================
flag                   what happens
=====================  ==========================================================
``no_tach_channel``    no speed, no phase: sync rows NaN; means and spectra kept
``no_speed``           tach gives no speed (no edges / stuck / flat): as above
``stuck_tach``         the pulse train never changes: as above
``too_few_revs``       fewer than ``--min-revs`` revolutions: sync rows NaN
``gap_in_window``      a recorded gap inside a stored snapshot: sync rows NaN
``clipped``            probe at the ±10 V rail: that channel's rows NaN (its
                       amplitude would be wrong); its plane's ellipse NaN
``nan_samples``        NaN probe samples: that channel's rows, mean, spectrum NaN
``sync_failed``        the estimator refused (message kept)
``missing_pulses``     warning: the tach cleaner bridged missing/extra pulses
``no_baseline``        ``--baseline``: no baseline point within tolerance (NaN)
``baseline_rate``      warning: test and baseline sample rates differ; phasors
                       are physical quantities, so the subtraction is still made
``no_slow_roll``       ``--slow-roll-rpm``: no valid point in the band (NaN rows)
``read_error``         the window could not be read (message kept); the batch
                       goes on (``error``: any other exception in that window)
=====================  ==========================================================

A window without speed or with too few revolutions **before the first or
after the last rotating window** of a continuous recording is ``skipped``
(the rotor was not turning yet / any more) and is not a failure; anywhere
else, and for every stored snapshot, it is ``failed``.  The exit status is 1
when any window, channel or baseline pair failed or any input could not be
read, else 0.
"""

from __future__ import annotations

import argparse
import cmath
import csv
import itertools
import json
import math
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal, TextIO

import numpy as np

from postproc._kernels.block import to_metres, window_sums
from postproc.baseline import (
    DEFAULT_TOLERANCE_RPM,
    BaselineMatch,
    slow_roll_phasor,
    subtract_baseline,
)
from postproc.centerline import PLANES, Centerline, centerline
from postproc.coastdown import CoastdownFit, fit_coastdown
from postproc.model import PROBE_ROLES, Snapshot, SnapshotData
from postproc.orbit import ellipse_from_phasors
from postproc.phase import compensate_phase_deg, zeta_from_text
from postproc.recording import Recording, open_recording
from postproc.spectra import (
    CascadeWriter,
    WhirlEvent,
    amplitude_spectrum,
    subsync_peaks,
    whirl_events,
)
from postproc.sync import sync_phasors_multi, sync_response_multi
from postproc.tach import TachSettings, estimate_speed

Method = Literal["default", "thesis"]
WindowMode = Literal["auto", "snapshots", "continuous"]

_NAN_C = complex(math.nan, math.nan)

FAIL_FLAGS = frozenset(
    {"no_tach_channel", "no_speed", "stuck_tach", "too_few_revs", "gap_in_window", "clipped",
     "nan_samples", "sync_failed", "no_baseline", "read_error", "error", "no_slow_roll"}
)
"""Flags that make a row/window a failure (the others are warnings)."""


# --------------------------------------------------------------------------- options


@dataclass(frozen=True)
class ProcessOptions:
    """Everything ``postproc process`` can be told (validated).

    Attributes
    ----------
    method
        Synchronous estimator, ``"default"`` or ``"thesis"``.
    orders
        nX orders to estimate (> 0).
    probes
        Probe roles to process; ``None`` = every probe in the recording.
    zeta_deg
        Sensor angles ζ overriding the recording's channel settings.
    windows, window_s, every_rpm
        Window choice (see the module notes).
    min_revs
        Fewer whole revolutions in a window -> ``too_few_revs``.
    clip_v
        Probe raw volts at or beyond this magnitude count as clipped.
    tach
        Tach settings; ``None`` = from the recording (or defaults).
    subsync_threshold_um
        Sub-synchronous peak amplitude (0-pk) above which whirl is "on".
    subsync_band
        Sub-synchronous search band as fractions of the synchronous frequency.
    tolerance_rpm, pairing
        Baseline pairing (:func:`postproc.baseline.pair_by_speed`).
    slow_roll_rpm
        Speed band (rpm) of the slow-roll phasor; ``None`` = no compensation.
    figures
        Draw the figures and ``report.html``.
    figure_formats
        Files written per figure (``png`` always, plus ``svg`` and/or ``pdf``).
    """

    method: Method = "default"
    orders: tuple[float, ...] = (1.0, 2.0)
    probes: tuple[str, ...] | None = None
    zeta_deg: Mapping[str, float] = field(default_factory=dict)
    windows: WindowMode = "auto"
    window_s: float = 0.2
    every_rpm: float = 0.0
    min_revs: int = 4
    clip_v: float = 9.95
    tach: TachSettings | None = None
    subsync_threshold_um: float = 1.0
    subsync_band: tuple[float, float] = (0.1, 0.9)
    tolerance_rpm: float = DEFAULT_TOLERANCE_RPM
    pairing: Literal["interpolate", "nearest"] = "interpolate"
    slow_roll_rpm: tuple[float, float] | None = None
    figures: bool = True
    figure_formats: tuple[str, ...] = ("png", "svg")

    def __post_init__(self) -> None:
        if self.method not in ("default", "thesis"):
            raise ValueError(f"method {self.method!r} is not one of ('default', 'thesis')")
        if not self.orders or any(not (math.isfinite(o) and o > 0) for o in self.orders):
            raise ValueError(f"orders must be positive numbers, got {self.orders}")
        if self.probes is not None:
            bad = [p for p in self.probes if p not in PROBE_ROLES]
            if bad or not self.probes:
                raise ValueError(f"probes {bad or '[]'} are not among {PROBE_ROLES}")
        if self.windows not in ("auto", "snapshots", "continuous"):
            raise ValueError(f"windows {self.windows!r} is not one of ('auto', 'snapshots', 'continuous')")
        if not (math.isfinite(self.window_s) and 0.001 <= self.window_s <= 60):
            raise ValueError(f"window_s must be between 0.001 and 60 s, got {self.window_s}")
        if not (math.isfinite(self.every_rpm) and self.every_rpm >= 0):
            raise ValueError(f"every_rpm must be >= 0, got {self.every_rpm}")
        if self.min_revs < 1:
            raise ValueError(f"min_revs must be >= 1, got {self.min_revs}")
        if not (0 < self.clip_v):
            raise ValueError(f"clip_v must be > 0 V, got {self.clip_v}")
        lo, hi = self.subsync_band
        if not 0 < lo < hi < 1:
            raise ValueError(f"subsync_band must satisfy 0 < low < high < 1, got {self.subsync_band}")
        bad = [f for f in self.figure_formats if f not in ("png", "svg", "pdf")]
        if bad:
            raise ValueError(f"figure formats {bad} are not among ('png', 'svg', 'pdf')")
        if self.slow_roll_rpm is not None and not 0 <= self.slow_roll_rpm[0] < self.slow_roll_rpm[1]:
            raise ValueError(f"slow_roll_rpm must be LOW-HIGH with 0 <= LOW < HIGH, got {self.slow_roll_rpm}")


# --------------------------------------------------------------------------- results


@dataclass(slots=True)
class ChannelResult:
    """One probe in one window (SI: metres, radians)."""

    role: str
    phasors: dict[float, complex]
    flags: list[str]
    mean_m: float
    subsync_hz: float = math.nan
    subsync_amp_m: float = math.nan
    whirl_ratio: float = math.nan
    message: str = ""

    @property
    def failed(self) -> bool:
        return any(f in FAIL_FLAGS for f in self.flags)


@dataclass(slots=True)
class WindowResult:
    """Everything computed for one window (snapshot)."""

    index: int
    start: int
    stop: int
    label: str
    time_s: float
    speed_hz: float
    speed_change_hz: float
    speed_method: str
    n_revs: int
    flags: list[str]
    message: str
    channels: dict[str, ChannelResult]
    status: str = "ok"  # ok | warning | partial | skipped | failed
    edges_s: np.ndarray | None = None  # transient: dropped after the window is processed

    @property
    def speed_rpm(self) -> float:
        return self.speed_hz * 60.0


@dataclass
class ProcessResult:
    """The result of processing one recording (tables are built from it)."""

    source: str
    recording_path: str
    sample_rate_hz: float
    duration_s: float
    metadata: dict[str, Any]
    device: str
    rec_source: str
    mode: str
    options: ProcessOptions
    roles: tuple[str, ...]
    zeta_deg: dict[str, float]
    windows: list[WindowResult]
    centerline: Centerline | None = None
    coastdown: CoastdownFit | None = None
    whirl: dict[str, list[WhirlEvent]] = field(default_factory=dict)
    baseline_rows: list[dict[str, Any]] = field(default_factory=list)
    slow_roll_rows: list[dict[str, Any]] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    outputs: list[str] = field(default_factory=list)
    elapsed_s: float = math.nan
    baseline_requested: bool = False
    orbit_window: dict[str, Any] | None = None
    """Samples of the fastest clean window after the first (for the orbit figure)."""

    def count(self, status: str) -> int:
        return sum(w.status == status for w in self.windows)

    @property
    def n_failed(self) -> int:
        """Failed windows + failed channels in partial windows + refused baseline rows + errors."""
        ch = sum(c.failed for w in self.windows if w.status == "partial" for c in w.channels.values())
        base = sum(r["flag"].startswith("no_baseline") for r in self.baseline_rows)
        return self.count("failed") + ch + base + len(self.errors)

    @property
    def ok(self) -> bool:
        return self.n_failed == 0


# --------------------------------------------------------------------------- windows


@dataclass(frozen=True)
class _Window:
    index: int
    start: int
    stop: int
    label: str
    snapshot: int  # stored snapshot index, -1 for continuous windows


def plan_windows(rec: Recording, options: ProcessOptions) -> tuple[str, list[_Window]]:
    """The windows to process and the rule used (``"snapshots"`` or ``"continuous"``)."""
    snaps = rec.snapshots
    covered = sum(s.n_samples for s in snaps)
    mode = options.windows
    if mode == "auto":
        mode = "snapshots" if snaps and covered >= 0.5 * max(rec.n_samples, 1) else "continuous"
    if mode == "snapshots":
        return mode, [_Window(i, s.start, s.stop, s.label, i) for i, s in enumerate(snaps)]
    n = max(int(round(options.window_s * rec.sample_rate_hz)), 2)
    bounds = [0] + sorted(g.index for g in rec.gaps if 0 < g.index < rec.n_samples) + [rec.n_samples]
    out: list[_Window] = []
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        for s in range(a, b - n + 1, n):
            out.append(_Window(len(out), s, s + n, "", -1))
    return mode, out


def tach_settings_for(rec: Recording, options: ProcessOptions) -> TachSettings:
    """Tach settings: the option, else the recording's stored settings, else defaults."""
    if options.tach is not None:
        return options.tach
    stored = rec.settings.get("tach") if isinstance(rec.settings, dict) else None
    if isinstance(stored, dict):
        try:
            return TachSettings(**{k: float(v) for k, v in stored.items()
                                   if k in TachSettings.__dataclass_fields__})
        except (TypeError, ValueError):
            pass
    return TachSettings()


# --------------------------------------------------------------------------- one window


def _speed(data_tach: np.ndarray | None, tach_units: str, fs: float,
           settings: TachSettings) -> tuple[Any, list[str], str]:
    """(SpeedEstimate | None, flags, message)."""
    if data_tach is None:
        return None, ["no_tach_channel"], "recording has no tach channel"
    if tach_units == "1":
        peak = float(np.nanmax(data_tach)) if np.isfinite(data_tach).any() else 0.0
        settings = TachSettings.for_pulse_train(max(peak, 2.0))
    est = estimate_speed(data_tach, fs, settings)
    flags: list[str] = []
    if not est.ok:
        flags.append("stuck_tach" if est.edges.stuck else "no_speed")
    if est.edges.n_missing or est.edges.n_extra:
        flags.append("missing_pulses")
    return est, flags, est.message


def analyse_window(
    data: Any,
    win: _Window,
    options: ProcessOptions,
    tach: TachSettings,
    roles: Sequence[str],
    *,
    speed_est: Any = None,
    probes: np.ndarray | None = None,
    raw_probes: np.ndarray | None = None,
) -> tuple[WindowResult, dict[str, np.ndarray] | None, np.ndarray | None]:
    """Process one window; returns the result, the spectra by role and their frequencies.

    ``probes`` may give the probe samples in metres as one ``(len(roles), n)``
    float32 array in ``roles`` order (the block reader's view); otherwise
    they are stacked from ``data.probes_m``.  ``raw_probes``, the same rows
    as stored (``data.raw_v``'s arrays for the probes in volts), lets the
    clipping check run on all of them in two calls.
    """
    fs = data.sample_rate_hz
    n = data.n_samples
    time_s = data.t0_s + 0.5 * n / fs
    if speed_est is None:
        speed_est = _speed(data.tach, data.tach_units, fs, tach)
    est, flags, message = speed_est
    speed = est.speed_hz if est is not None else math.nan
    change = est.speed_change_hz if est is not None else math.nan
    method = est.method if est is not None else "none"
    edges = est.edges if est is not None else None
    n_revs = edges.n_revs if edges is not None else 0
    if data.gaps:
        flags.append("gap_in_window")
        message = "; ".join(filter(None, [message, f"{len(data.gaps)} recorded gap(s) inside"]))
    can_sync = est is not None and est.ok and not data.gaps
    if can_sync and n_revs < options.min_revs:
        flags.append("too_few_revs")
        message = "; ".join(filter(None, [message, f"{n_revs} revolution(s) < {options.min_revs}"]))
        can_sync = False

    chans: dict[str, ChannelResult] = {}
    k_roles = len(roles)
    if probes is None:
        stack = np.empty((k_roles, n), dtype=np.float32)
        for k, role in enumerate(roles):
            stack[k] = data.probes_m[role]
    else:
        # one copy into a contiguous (k, n) array: the compiled passes below (means,
        # fit, window) vectorise on it, not on the block's strided view (~0.1 ms a window)
        stack = np.ascontiguousarray(probes)
    # mean over whole revolutions: a non-integer number of them biases the mean by up
    # to A/(π·revs) of the 1X amplitude A (0.1 µm at the critical speed)
    i0 = i1 = 0
    if edges is not None and edges.n_edges >= 2:
        i0 = int(math.ceil(edges.times_s[0] * fs))
        i1 = int(math.ceil(edges.times_s[-1] * fs))
    sums = np.empty((k_roles, 3))
    window_sums(stack, i0, i1, sums)  # one pass: both means and the NaN count
    nan_rows = np.zeros(k_roles, dtype=bool)
    fit_rows: list[int] = []
    hi = lo = None
    if raw_probes is not None and raw_probes.shape[0] == k_roles:
        hi = raw_probes.max(axis=1).tolist()
        lo = raw_probes.min(axis=1).tolist()
    for k, role in enumerate(roles):
        cflags: list[str] = []
        cmsg = ""
        mean = float(sums[k, 0]) / n
        if not math.isfinite(mean):
            cflags.append("nan_samples")
            cmsg = f"{int(sums[k, 2])} NaN sample(s)"
            nan_rows[k] = True
            mean = math.nan
        elif i1 - i0 >= 2:
            mean = float(sums[k, 1]) / (i1 - i0)
        raw = data.raw_v.get(role)
        if raw is not None and (
                (hi[k] >= options.clip_v or lo[k] <= -options.clip_v) if hi is not None
                else (raw.max() >= options.clip_v or raw.min() <= -options.clip_v)):
            n_clip = int(np.count_nonzero(np.abs(raw) >= options.clip_v))
            cflags.append("clipped")
            rail = f"{n_clip} sample(s) at the ±{options.clip_v:g} V rail"
            cmsg = "; ".join(filter(None, [cmsg, rail]))
            mean = math.nan  # a clipped signal's mean is not the rotor position
        if can_sync and not cflags:
            fit_rows.append(k)
        chans[role] = ChannelResult(role, dict.fromkeys(options.orders, _NAN_C), cflags, mean,
                                    message=cmsg)
    if fit_rows:
        sel = stack if len(fit_rows) == k_roles else stack[fit_rows]
        if options.method == "default":
            multi = sync_phasors_multi(sel, fs, edges, orders=options.orders)
            for j, k in enumerate(fit_rows):
                c = chans[roles[k]]
                if multi.ok[j]:
                    row = multi.phasors[j].tolist()
                    c.phasors = dict(zip(options.orders, row, strict=True))
                else:
                    c.flags.append("sync_failed")
                    c.message = multi.row_messages[j] or multi.message
        else:
            results = sync_response_multi(sel, fs, edges, orders=options.orders,
                                          method=options.method)
            for k, res in zip(fit_rows, results, strict=True):
                c = chans[roles[k]]
                if res.ok:
                    c.phasors = {o: res.phasors[o].complex for o in options.orders}
                else:
                    c.flags.append("sync_failed")
                    c.message = res.message

    spectra = freq = None
    if roles:
        if nan_rows.any():
            stack = stack.copy()
            stack[nan_rows] = 0.0
        freq, amp = amplitude_spectrum(stack, fs, window="hann", precision="single")
        if nan_rows.any():
            amp[nan_rows] = np.nan
        spectra = {role: amp[k] for k, role in enumerate(roles)}
        peaks = subsync_peaks(freq, amp, speed, min_ratio=options.subsync_band[0],
                              max_ratio=options.subsync_band[1], speed_change_hz=change)
        for k, role in enumerate(roles):
            if not nan_rows[k]:
                c = chans[role]
                c.subsync_hz, c.subsync_amp_m, c.whirl_ratio = peaks[k]
    win_res = WindowResult(
        index=win.index, start=win.start, stop=win.stop, label=win.label, time_s=time_s,
        speed_hz=speed, speed_change_hz=change, speed_method=method, n_revs=n_revs,
        flags=flags, message=message, channels=chans,
        edges_s=None if edges is None else edges.times_s,
    )
    return win_res, spectra, freq


class _BlockReader:
    """Windows served from blocks of about a second read at once (``Recording.read_block``).

    One h5py read per channel per block (float32, as stored), the probes
    converted to metres once per block (float32, :func:`postproc._kernels.to_metres`);
    a window is a view into the block.  Memory: two block-sized arrays
    (~4 MB for 5 channels at 100 kS/s), whatever the recording's length.
    Recordings whose probes are neither volts nor metres go through
    :meth:`Recording.read_window` (which names the problem).
    """

    BLOCK_S = 1.0

    def __init__(self, rec: Recording, roles: Sequence[str], window_samples: int) -> None:
        self.rec = rec
        self.roles = tuple(roles)
        by_role = {}
        for ch in rec.channels:          # the last channel of a role wins, as in read_window
            if ch.is_probe:
                by_role[ch.role] = ch
        self.probe_ch = [by_role[r] for r in self.roles]
        self.tach_ch = next((c for c in rec.channels if c.role == "tach"), None)
        self.fast = all(c.raw_units in ("V", "m") for c in self.probe_ch)
        self.names = [c.name for c in self.probe_ch] + ([self.tach_ch.name] if self.tach_ch else [])
        self.scale = np.array([1.0 / c.volts_per_m if c.raw_units == "V" else 1.0
                               for c in self.probe_ch])
        self.offset = np.array([c.dc_offset_m for c in self.probe_ch])
        per = max(int(self.BLOCK_S * rec.sample_rate_hz) // window_samples, 1)
        self.block = per * window_samples
        self.b0 = self.b1 = 0
        self.raw = self.metres = np.zeros((0, 0), dtype=np.float32)

    def _load(self, start: int, stop: int) -> None:
        stop = max(stop, min(start + self.block, self.rec.n_samples))
        self.raw = self.rec.read_block(start, stop, np.float32, self.names)
        k = len(self.probe_ch)
        self.metres = np.empty((k, stop - start), dtype=np.float32)
        to_metres(self.raw[:k], self.scale, self.offset, self.metres)
        self.b0, self.b1 = start, stop

    def window(self, win: _Window) -> tuple[Any, np.ndarray | None, np.ndarray | None]:
        """(SnapshotData with float32 views, probes ``(len(roles), n)`` in metres or None,
        the probes' raw samples ``(len(roles), n)`` as stored or None)."""
        rec = self.rec
        if not self.fast:
            data = (rec.read_snapshot(win.snapshot) if win.snapshot >= 0
                    else rec.read_window(win.start, win.stop))
            return data, None, None
        if not (self.b0 <= win.start and win.stop <= self.b1):
            self._load(win.start, win.stop)
        a, b = win.start - self.b0, win.stop - self.b0
        raw = self.raw[:, a:b]
        probes = self.metres[:, a:b]
        snap = rec.snapshots[win.snapshot] if win.snapshot >= 0 else Snapshot(win.start, win.stop,
                                                                               "manual")
        k = len(self.probe_ch)
        data = SnapshotData(
            index=win.snapshot, snapshot=snap, sample_rate_hz=rec.sample_rate_hz,
            t0_s=float(rec.time_at(win.start)) if rec.gaps else win.start / rec.sample_rate_hz,
            probes_m={r: probes[i] for i, r in enumerate(self.roles)},
            tach=raw[k] if self.tach_ch is not None else None,
            tach_units=self.tach_ch.raw_units if self.tach_ch is not None else "",
            raw_v={r: raw[i] for i, (r, c) in enumerate(zip(self.roles, self.probe_ch, strict=True))
                   if c.raw_units == "V"},
            gaps=tuple(g for g in rec.gaps if win.start < g.index < win.stop),
        )
        return data, probes, raw[:k]


def _orbit_window(data: Any, wres: WindowResult) -> dict[str, Any]:
    return {
        "index": wres.index, "time_s": wres.time_s, "speed_hz": wres.speed_hz,
        "fs": data.sample_rate_hz,
        "probes_m": {r: data.probes_m[r].copy() for r in wres.channels},
        "edges_s": np.zeros(0) if wres.edges_s is None else wres.edges_s,
        "phasors": {r: dict(c.phasors) for r, c in wres.channels.items()},
    }


def _finalise_status(windows: list[WindowResult], mode: str, min_revs: int,
                     fs: float) -> None:
    """Set each window's status (see the module notes for skipped vs failed).

    In a continuous recording a window that only lacks speed or revolutions is
    ``skipped`` when it lies before the first or after the last rotating
    window (the rotor was not turning yet / any more).  If no window rotates
    at all, a window with a measured speed is ``failed`` (e.g. windows too
    short for ``min_revs`` revolutions at a constant speed).
    """
    del min_revs, fs  # kept in the signature for callers; the rule needs neither
    not_turning = {"no_speed", "stuck_tach", "too_few_revs"}
    rotating = [i for i, w in enumerate(windows) if not set(w.flags) & not_turning
                and math.isfinite(w.speed_hz)]
    first = rotating[0] if rotating else len(windows)
    last = rotating[-1] if rotating else -1
    for i, w in enumerate(windows):
        window_fail = [f for f in w.flags if f in FAIL_FLAGS]
        if window_fail:
            outside = (i < first or i > last) and (rotating or not math.isfinite(w.speed_hz))
            if mode == "continuous" and set(window_fail) <= not_turning and outside:
                w.status = "skipped"
            else:
                w.status = "failed"
        elif any(c.failed for c in w.channels.values()):
            w.status = "failed" if all(c.failed for c in w.channels.values()) else "partial"
        elif w.flags or any(c.flags for c in w.channels.values()):
            w.status = "warning"
        else:
            w.status = "ok"


# --------------------------------------------------------------------------- tables


def _fmt(v: Any) -> Any:
    t = type(v)
    if t is float or t is np.float64 or t is np.float32:
        return f"{v:.10g}" if math.isfinite(v) else "nan"
    if t is bool or t is np.bool_:
        return int(v)
    return v


SYNC_COLUMNS = ("snapshot", "time_s", "speed_rpm", "channel", "order", "amp_um", "phase_deg",
                "phase_comp_deg", "method", "n_revs", "status", "flag")
MAJOR_COLUMNS = ("snapshot", "time_s", "speed_rpm", "plane", "order", "major_um", "minor_um",
                 "precession", "major_angle_deg", "flag")
CENTERLINE_COLUMNS = ("snapshot", "time_s", "speed_rpm", "plane", "x_um", "y_um", "x_norm_um",
                      "y_norm_um", "is_reference", "flag")
SUBSYNC_COLUMNS = ("snapshot", "time_s", "speed_rpm", "channel", "peak_hz", "amp_um",
                   "whirl_ratio", "above_threshold", "flag")
COASTDOWN_COLUMNS = ("snapshot", "time_s", "speed_rpm", "speed_change_rpm", "speed_method",
                     "fit_rpm", "in_fit", "flag")
BASELINE_COLUMNS = (*SYNC_COLUMNS, "speed_mismatch_rpm", "baseline_speed_rpm", "pairing")


def _flag_text(flags: Iterable[str], message: str) -> str:
    flags = list(flags)
    if not flags:
        return ""
    return ";".join(flags) + (f": {message}" if message else "")


def _phase_deg(p: complex) -> float:
    """Phase of a phasor in degrees, in (−360, 0] (NaN for a NaN phasor)."""
    if not (math.isfinite(p.real) and math.isfinite(p.imag)):
        return math.nan
    return (math.degrees(cmath.phase(p)) % -360.0) + 0.0


def _comp_deg(phase_deg: float, zeta_deg: float) -> float:
    """Scalar twin of :func:`postproc.phase.compensate_phase_deg` (tested against it)."""
    total = (-phase_deg) % 360.0 + zeta_deg
    lag = (total - (360.0 if total >= 360.0 else 0.0)) % 360.0
    out = -lag
    return (0.0 if out <= -360.0 else out) + 0.0


def _fill_comp(rows: list[dict[str, Any]], zeta: Mapping[str, float]) -> None:
    """Set ``phase_comp_deg`` of every row from its ``phase_deg`` (vectorised)."""
    if not rows:
        return
    ph = np.array([r["phase_deg"] for r in rows], dtype=np.float64)
    z = np.array([zeta[r["channel"]] for r in rows], dtype=np.float64)
    for r, c in zip(rows, compensate_phase_deg(ph, z).tolist(), strict=True):
        r["phase_comp_deg"] = c


def sync_rows(result: ProcessResult) -> Iterator[dict[str, Any]]:
    """Rows of ``sync.csv`` (one per window × channel × order), generated lazily."""
    for w in result.windows:
        for role in result.roles:
            c = w.channels[role]
            flag = _flag_text(w.flags + c.flags, "; ".join(filter(None, [w.message, c.message])))
            zeta = result.zeta_deg[role]
            for o in result.options.orders:
                p = c.phasors[o]
                ph = _phase_deg(p)
                yield {
                    "snapshot": w.index, "time_s": w.time_s, "speed_rpm": w.speed_rpm,
                    "channel": role, "order": o, "amp_um": abs(p) * 1e6, "phase_deg": ph,
                    "phase_comp_deg": _comp_deg(ph, zeta),
                    "method": result.options.method, "n_revs": w.n_revs, "status": w.status,
                    "flag": flag,
                }


def major_rows(result: ProcessResult) -> Iterator[dict[str, Any]]:
    """Rows of ``major_axis.csv`` (one per window × plane × order), generated lazily."""
    for w in result.windows:
        for plane, (rx, ry) in PLANES.items():
            if rx not in w.channels or ry not in w.channels:
                continue
            cx, cy = w.channels[rx], w.channels[ry]
            flag = _flag_text(w.flags + cx.flags + cy.flags, w.message)
            for o in result.options.orders:
                px, py = cx.phasors[o], cy.phasors[o]
                if all(math.isfinite(v) for v in (px.real, px.imag, py.real, py.imag)):
                    e = ellipse_from_phasors(px, py)
                    vals = (e.major * 1e6, e.minor * 1e6, e.direction, math.degrees(e.angle_rad))
                else:
                    vals = (math.nan, math.nan, "", math.nan)
                yield {
                    "snapshot": w.index, "time_s": w.time_s, "speed_rpm": w.speed_rpm,
                    "plane": plane, "order": o, "major_um": vals[0], "minor_um": vals[1],
                    "precession": vals[2], "major_angle_deg": vals[3], "flag": flag,
                }


def centerline_rows(result: ProcessResult) -> list[dict[str, Any]]:
    """Rows of ``centerline.csv`` (one per window × plane)."""
    cl = result.centerline
    rows = []
    if cl is None:
        return rows
    for i, w in enumerate(result.windows):
        for plane, (rx, ry) in PLANES.items():
            if rx not in cl.position_m or ry not in cl.position_m:
                continue
            flags = w.channels[rx].flags + w.channels[ry].flags
            rows.append({
                "snapshot": w.index, "time_s": w.time_s, "speed_rpm": w.speed_rpm, "plane": plane,
                "x_um": cl.position_m[rx][i] * 1e6, "y_um": cl.position_m[ry][i] * 1e6,
                "x_norm_um": cl.normalised_m[rx][i] * 1e6, "y_norm_um": cl.normalised_m[ry][i] * 1e6,
                "is_reference": i == cl.reference,
                "flag": _flag_text([f for f in flags if f in ("clipped", "nan_samples")], ""),
            })
    return rows


def subsync_rows(result: ProcessResult) -> list[dict[str, Any]]:
    """Rows of ``subsync.csv`` (one per window × channel)."""
    thr = result.options.subsync_threshold_um
    rows = []
    for w in result.windows:
        for role in result.roles:
            c = w.channels[role]
            amp_um = c.subsync_amp_m * 1e6
            flags = [f for f in w.flags + c.flags if f in ("no_speed", "stuck_tach", "no_tach_channel",
                                                            "nan_samples", "clipped")]
            rows.append({
                "snapshot": w.index, "time_s": w.time_s, "speed_rpm": w.speed_rpm, "channel": role,
                "peak_hz": c.subsync_hz, "amp_um": amp_um, "whirl_ratio": c.whirl_ratio,
                "above_threshold": bool(math.isfinite(amp_um) and amp_um > thr),
                "flag": _flag_text(flags, ""),
            })
    return rows


def coastdown_rows(result: ProcessResult) -> list[dict[str, Any]]:
    """Rows of ``coastdown.csv`` (one per window)."""
    fit = result.coastdown
    rows = []
    ok = fit is not None and fit.ok
    times = np.array([w.time_s for w in result.windows], dtype=np.float64)
    fitted_rpm = (fit.speed_hz(times) * 60.0).tolist() if ok and times.size else [math.nan] * times.size
    for w, fitted in zip(result.windows, fitted_rpm, strict=True):
        in_fit = bool(ok and fit.t0_s <= w.time_s <= fit.t_end_s and math.isfinite(w.speed_hz))
        rows.append({
            "snapshot": w.index, "time_s": w.time_s, "speed_rpm": w.speed_rpm,
            "speed_change_rpm": w.speed_change_hz * 60.0, "speed_method": w.speed_method,
            "fit_rpm": fitted, "in_fit": in_fit, "flag": _flag_text(
                [f for f in w.flags if f in ("no_speed", "stuck_tach", "no_tach_channel")], ""),
        })
    return rows


def _identity(v: Any) -> Any:
    return v


def _formatter(v: Any) -> Callable[[Any], Any]:
    if isinstance(v, bool | np.bool_):
        return int
    if isinstance(v, float | np.floating):
        return "{:.10g}".format  # nan -> "nan", inf -> "inf"
    return _identity  # str / int: the csv writer converts them


def write_csv(path: Path, columns: Sequence[str], rows: Iterable[Mapping[str, Any]]) -> None:
    """Write rows (dicts) with a fixed column order; NaN as ``nan``.

    Each column's formatter is chosen from its first row (the tables are typed
    by column); a row with a cell of another type is formatted cell by cell.
    """
    it = iter(rows)
    first = next(it, None)
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        if first is None:
            return
        pairs = [(c, _formatter(first[c])) for c in columns]
        out = []
        for r in itertools.chain((first,), it):
            try:
                out.append([f(r[c]) for c, f in pairs])
            except (TypeError, ValueError):
                out.append([_fmt(r[c]) for c in columns])
            if len(out) >= 4096:  # bounded buffer: memory does not grow with the table
                w.writerows(out)
                out.clear()
        w.writerows(out)


_F10 = "{:.10g}".format


def _write_cells(path: Path, columns: Sequence[str], rows: Iterable[Sequence[Any]]) -> None:
    """Write rows already formatted (str/int cells), 4096 at a time (bounded memory)."""
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        it = iter(rows)
        while True:
            chunk = list(itertools.islice(it, 4096))
            if not chunk:
                break
            w.writerows(chunk)


def _sync_cells(result: ProcessResult) -> Iterator[tuple[Any, ...]]:
    """The rows of :func:`sync_rows`, formatted as :func:`write_csv` formats them.

    Amplitudes and phases of every (window, channel, order) at once: the same
    functions as the row path, vectorised (``np.angle`` = ``cmath.phase``,
    :func:`postproc.phase.compensate_phase_deg` = :func:`_comp_deg`).
    """
    orders = result.options.orders
    orders_txt = [_F10(o) for o in orders]
    method = result.options.method
    roles = result.roles
    nw, nr, no = len(result.windows), len(roles), len(orders)
    if nw == 0 or nr == 0:
        return
    p = np.array([[[w.channels[r].phasors[o] for o in orders] for r in roles]
                  for w in result.windows], dtype=np.complex128).reshape(nw, nr, no)
    finite = np.isfinite(p.real) & np.isfinite(p.imag)
    with np.errstate(invalid="ignore"):
        ph = np.where(finite, np.degrees(np.angle(p)) % -360.0 + 0.0, np.nan)
        zeta = np.array([result.zeta_deg[r] for r in roles])[None, :, None]
        comp = compensate_phase_deg(ph, np.broadcast_to(zeta, ph.shape))
    amp_txt = [_F10(v) for v in (np.abs(p) * 1e6).ravel().tolist()]
    ph_txt = [_F10(v) for v in ph.ravel().tolist()]
    comp_txt = [_F10(v) for v in np.asarray(comp).ravel().tolist()]
    i = 0
    for w in result.windows:
        t_txt = _F10(w.time_s)
        s_txt = _F10(w.speed_rpm)
        for role in roles:
            c = w.channels[role]
            flag = _flag_text(w.flags + c.flags, "; ".join(filter(None, [w.message, c.message])))
            for o_txt in orders_txt:
                yield (w.index, t_txt, s_txt, role, o_txt, amp_txt[i], ph_txt[i], comp_txt[i],
                       method, w.n_revs, w.status, flag)
                i += 1


def _ellipses(px: np.ndarray, py: np.ndarray) -> tuple[np.ndarray, ...]:
    """:func:`postproc.orbit.ellipse_from_phasors` over arrays: (major, minor, precession, angle)."""
    x_amp, y_amp = np.abs(px), np.abs(py)
    phx, phy = np.angle(px), np.angle(py)
    xc = x_amp * np.cos(phx)
    xs = -x_amp * np.sin(phx)
    yc = y_amp * np.cos(phy)
    ys = -y_amp * np.sin(phy)
    a = (xc * xc + yc * yc + xs * xs + ys * ys) / 2.0
    b = (xc * xc + yc * yc - xs * xs - ys * ys) / 2.0
    c = xc * xs + yc * ys
    r = np.hypot(b, c)
    major = np.sqrt(a + r)
    minor = np.sqrt(np.maximum(a - r, 0.0))
    prec = xc * ys - xs * yc
    t = 0.5 * np.arctan2(c, b)
    ex = xc * np.cos(t) + xs * np.sin(t)
    ey = yc * np.cos(t) + ys * np.sin(t)
    ang = np.where(major > 0, np.arctan2(ey, ex), 0.0)
    ang = np.where(ang > np.pi / 2, ang - np.pi, np.where(ang <= -np.pi / 2, ang + np.pi, ang))
    return major, minor, prec, ang


def _major_cells(result: ProcessResult) -> Iterator[tuple[Any, ...]]:
    """The rows of :func:`major_rows`, formatted as :func:`write_csv` formats them."""
    orders = result.options.orders
    orders_txt = [_F10(o) for o in orders]
    planes = [(pl, rx, ry) for pl, (rx, ry) in PLANES.items()
              if rx in result.roles and ry in result.roles]
    for _pl, rx, ry in planes:
        if not all(rx in w.channels and ry in w.channels for w in result.windows):
            planes = []  # unusual windows: the general (slow) path
            break
    if not planes and any(rx in w.channels and ry in w.channels
                          for w in result.windows for rx, ry in PLANES.values()):
        for r in major_rows(result):
            yield tuple(_fmt(r[c]) if not isinstance(r[c], str) else r[c] for c in MAJOR_COLUMNS)
        return
    # every (window, plane, order) ellipse in one vectorised pass
    nw, no = len(result.windows), len(orders)
    px = np.array([[[w.channels[rx].phasors[o] for o in orders] for _, rx, _ in planes]
                   for w in result.windows], dtype=np.complex128).reshape(nw, len(planes), no)
    py = np.array([[[w.channels[ry].phasors[o] for o in orders] for _, _, ry in planes]
                   for w in result.windows], dtype=np.complex128).reshape(nw, len(planes), no)
    finite = np.isfinite(px.real) & np.isfinite(px.imag) & np.isfinite(py.real) & np.isfinite(py.imag)
    with np.errstate(invalid="ignore"):
        major, minor, prec, ang = _ellipses(px, py)
    major_um = (major * 1e6).tolist()
    minor_um = (minor * 1e6).tolist()
    ang_deg = np.degrees(ang).tolist()
    scale = major * major
    line = (scale == 0) | (np.abs(prec) <= 1e-12 * scale)
    direction = np.where(line, "line", np.where(prec > 0, "forward", "backward")).tolist()
    fin = finite.tolist()
    nan_txt = _F10(math.nan)
    for i, w in enumerate(result.windows):
        t_txt = _F10(w.time_s)
        s_txt = _F10(w.speed_rpm)
        for j, (pl, rx, ry) in enumerate(planes):
            cx, cy = w.channels[rx], w.channels[ry]
            flag = _flag_text(w.flags + cx.flags + cy.flags, w.message)
            for k, o_txt in enumerate(orders_txt):
                if fin[i][j][k]:
                    vals = (_F10(major_um[i][j][k]), _F10(minor_um[i][j][k]), direction[i][j][k],
                            _F10(ang_deg[i][j][k]))
                else:
                    vals = (nan_txt, nan_txt, "", nan_txt)
                yield (w.index, t_txt, s_txt, pl, o_txt, *vals, flag)


def read_csv(path: str | Path) -> list[dict[str, str]]:
    """Read a table written by :func:`write_csv` (strings; convert as needed)."""
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


# --------------------------------------------------------------------------- baseline


def _phasor_table(result: ProcessResult) -> dict[tuple[str, float], tuple[np.ndarray, np.ndarray]]:
    """(role, order) -> (speeds Hz, phasors) over the windows."""
    speeds = np.array([w.speed_hz for w in result.windows])
    out = {}
    for role in result.roles:
        for o in result.options.orders:
            out[(role, o)] = (speeds, np.array([w.channels[role].phasors[o] for w in result.windows],
                                               dtype=np.complex128))
    return out


def _direction(windows: Sequence[WindowResult], rel: float = 1e-3) -> np.ndarray:
    """+1 run-up, −1 coast-down, 0 steady (|change| ≤ rel × speed or unknown), per window."""
    out = np.zeros(len(windows), dtype=np.int64)
    for i, w in enumerate(windows):
        ch = w.speed_change_hz
        if math.isfinite(ch) and math.isfinite(w.speed_hz) and abs(ch) > rel * w.speed_hz:
            out[i] = 1 if ch > 0 else -1
    return out


def apply_baseline(result: ProcessResult, baseline: ProcessResult) -> None:
    """Fill ``result.baseline_rows`` (``sync_minus_baseline.csv``)."""
    rate_flag = ""
    if not math.isclose(result.sample_rate_hz, baseline.sample_rate_hz, rel_tol=1e-6):
        rate_flag = (f"baseline_rate: test {result.sample_rate_hz:g} Hz, "
                     f"baseline {baseline.sample_rate_hz:g} Hz")
        result.warnings.append(f"{rate_flag} (phasors compared anyway; see docs)")
    test = _phasor_table(result)
    base = _phasor_table(baseline)
    t_dir = _direction(result.windows)
    b_dir = _direction(baseline.windows)
    rows = []
    for (role, o), (speeds, phasors) in test.items():
        if (role, o) not in base:
            result.errors.append(f"baseline has no {role} {o:g}X results")
            continue
        bs, bp = base[(role, o)]
        diff = np.full(speeds.size, np.nan + 0j)
        mism = np.full(speeds.size, np.nan)
        used = np.full(speeds.size, np.nan)
        meth = ["refused"] * speeds.size
        why = ["test point has no speed"] * speeds.size
        # run-up points pair with run-up (or steady) baseline points, coast-down with
        # coast-down: a window swept through quickly is smeared differently each way
        for sign in (-1, 0, 1):
            sel = np.flatnonzero(t_dir == sign)
            if sel.size == 0:
                continue
            ok_base = (b_dir == sign) | (b_dir == 0) | (sign == 0)
            d_, m = subtract_baseline(speeds[sel], phasors[sel], bs[ok_base], bp[ok_base],
                                      tolerance_rpm=result.options.tolerance_rpm,
                                      method=result.options.pairing)
            diff[sel], mism[sel], used[sel] = d_, m.mismatch_rpm, m.base_speed_rpm
            for j, i in enumerate(sel):
                meth[i], why[i] = m.method[j], m.reason[j]
        m = BaselineMatch(diff, mism, used, tuple(meth), tuple(why))
        for i, w in enumerate(result.windows):
            c = w.channels[role]
            flags = w.flags + c.flags
            msg = "; ".join(filter(None, [w.message, c.message]))
            if m.method[i] == "refused" and not (set(flags) & FAIL_FLAGS):
                flags = ["no_baseline"] + flags
                msg = "; ".join(filter(None, [m.reason[i], msg]))
            if rate_flag:
                flags = flags + [rate_flag.split(":")[0]]
                msg = "; ".join(filter(None, [msg, rate_flag.split(": ", 1)[1]]))
            ph = _phase_deg(complex(diff[i]))
            rows.append({
                "snapshot": w.index, "time_s": w.time_s, "speed_rpm": w.speed_rpm, "channel": role,
                "order": o, "amp_um": abs(diff[i]) * 1e6, "phase_deg": ph,
                "phase_comp_deg": math.nan,
                "method": result.options.method, "n_revs": w.n_revs, "status": w.status,
                "flag": _flag_text(flags, msg), "speed_mismatch_rpm": m.mismatch_rpm[i],
                "baseline_speed_rpm": m.base_speed_rpm[i], "pairing": m.method[i],
            })
    rows.sort(key=lambda r: (r["snapshot"], r["channel"], r["order"]))
    _fill_comp(rows, result.zeta_deg)
    result.baseline_rows = rows


def apply_slow_roll(result: ProcessResult) -> None:
    """Fill ``result.slow_roll_rows`` (``sync_slow_roll.csv``)."""
    lo, hi = result.options.slow_roll_rpm  # type: ignore[misc]
    rows = []
    for (role, o), (speeds, phasors) in _phasor_table(result).items():
        sr, n = slow_roll_phasor(speeds, phasors, (lo / 60.0, hi / 60.0))
        if n == 0:
            result.errors.append(
                f"slow roll: no valid {role} {o:g}X point between {lo:.0f} and {hi:.0f} rpm")
        for i, w in enumerate(result.windows):
            p = phasors[i] - sr
            ph = _phase_deg(complex(p))
            c = w.channels[role]
            flags = w.flags + c.flags + ([] if n else ["no_slow_roll"])
            rows.append({
                "snapshot": w.index, "time_s": w.time_s, "speed_rpm": w.speed_rpm, "channel": role,
                "order": o, "amp_um": abs(p) * 1e6, "phase_deg": ph,
                "phase_comp_deg": math.nan,
                "method": result.options.method, "n_revs": w.n_revs, "status": w.status,
                "flag": _flag_text(flags, "; ".join(filter(None, [w.message, c.message]))),
                "slow_roll_amp_um": abs(sr) * 1e6, "slow_roll_phase_deg": _phase_deg(sr),
                "slow_roll_points": n,
            })
    rows.sort(key=lambda r: (r["snapshot"], r["channel"], r["order"]))
    _fill_comp(rows, result.zeta_deg)
    result.slow_roll_rows = rows


# --------------------------------------------------------------------------- progress


class ProgressBar:
    """A one-line text progress bar (``\\r``-updated) for the terminal."""

    def __init__(self, total: int, label: str, stream: TextIO | None = None, width: int = 30,
                 min_interval_s: float = 0.1) -> None:
        self.total = max(int(total), 1)
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.min_interval_s = min_interval_s
        self._last = -math.inf
        self._t0 = time.perf_counter()

    def update(self, done: int, note: str = "") -> None:
        now = time.perf_counter()
        if done < self.total and now - self._last < self.min_interval_s:
            return
        self._last = now
        frac = min(done / self.total, 1.0)
        fill = int(round(frac * self.width))
        bar = "#" * fill + "." * (self.width - fill)
        self.stream.write(f"\r{self.label} [{bar}] {done}/{self.total} {frac:4.0%} "
                          f"{now - self._t0:5.1f} s {note}")
        self.stream.flush()

    def close(self) -> None:
        self.stream.write("\n")
        self.stream.flush()


# --------------------------------------------------------------------------- one recording


def process_recording(
    rec: Recording,
    out_dir: str | Path | None,
    options: ProcessOptions | None = None,
    *,
    baseline: ProcessResult | None = None,
    progress: Callable[[int, int], None] | None = None,
    source: str = "",
) -> ProcessResult:
    """Process one open recording into tables (and ``spectra.h5`` in ``out_dir``).

    Parameters
    ----------
    rec
        An open recording.
    out_dir
        Folder for ``spectra.h5`` (and, by :func:`write_outputs`, everything else);
        ``None`` = no spectra file (the baseline run, the benchmark's no-I/O check).
    options
        Processing options (defaults if ``None``).
    baseline
        A processed baseline to subtract (fills ``baseline_rows``).
    progress
        Called as ``progress(done, total)`` after each window.
    source
        Name of the input as the user gave it (for the report).

    Returns
    -------
    ProcessResult
        Errors reading a window are recorded (``read_error``) and processing
        goes on.
    """
    options = options or ProcessOptions()
    t_start = time.perf_counter()
    roles = tuple(r for r in rec.probe_roles if options.probes is None or r in options.probes)
    missing = [p for p in (options.probes or ()) if p not in rec.probe_roles]
    zeta = {r: float(rec.channel(r).sensor_angle_deg) for r in roles}
    zeta.update({k: float(v) for k, v in options.zeta_deg.items() if k in zeta})
    mode, plan = plan_windows(rec, options)
    tach = tach_settings_for(rec, options)
    result = ProcessResult(
        source=source or str(rec.path), recording_path=str(rec.path),
        sample_rate_hz=rec.sample_rate_hz, duration_s=rec.duration_s,
        metadata=rec.metadata.to_dict(), device=rec.device, rec_source=rec.source, mode=mode,
        options=options, roles=roles, zeta_deg=zeta, windows=[],
    )
    if missing:
        result.errors.append(f"probe(s) {missing} not in the recording (has {rec.probe_roles})")
    if not rec.complete:
        result.warnings.append(
            f"recording not closed cleanly (still being written, or the writer stopped): "
            f"processed the {rec.n_samples} samples flushed so far")
    result.warnings += [f"recording: {w}" for w in getattr(rec, "warnings", [])]
    if not plan:
        result.errors.append(
            f"no window to process: {rec.n_samples} samples, {len(rec.snapshots)} snapshots, "
            f"window {options.window_s:g} s")
    reader = _BlockReader(rec, roles, max(int(round(options.window_s * rec.sample_rate_hz)), 2))
    writer: CascadeWriter | None = None
    # One frequency grid for the cascade: that of the longest window. Shorter
    # windows (a simulated sweep keeps a fixed number of revolutions, so its
    # snapshots shorten as the speed rises) are interpolated onto it; a Hann
    # 0-pk peak keeps its height, only its width follows the window's resolution.
    n_longest = max((w.stop - w.start for w in plan), default=0)
    grid = np.fft.rfftfreq(max(n_longest, 2), 1.0 / rec.sample_rate_hz)
    last_kept_rpm = math.nan
    try:
        for k, win in enumerate(plan):
            try:
                speed_est = None
                if options.every_rpm > 0 and mode == "continuous":
                    tach_ch = next((c for c in rec.channels if c.role == "tach"), None)
                    if tach_ch is not None:
                        raw_tach = rec.read_raw(win.start, win.stop, [tach_ch.name])[0]
                        speed_est = _speed(raw_tach, tach_ch.raw_units, rec.sample_rate_hz, tach)
                        s_rpm = speed_est[0].speed_rpm
                        if (math.isfinite(s_rpm) and math.isfinite(last_kept_rpm)
                                and abs(s_rpm - last_kept_rpm) < options.every_rpm):
                            continue
                        if math.isfinite(s_rpm):
                            last_kept_rpm = s_rpm
                data, probes, raw_probes = reader.window(win)
                wres, spectra, freq = analyse_window(data, win, options, tach, roles,
                                                     speed_est=speed_est, probes=probes,
                                                     raw_probes=raw_probes)
                if spectra is not None and out_dir is not None:
                    if writer is None:
                        writer = CascadeWriter(Path(out_dir) / "spectra.h5", grid, roles,
                                               window="hann", sample_rate_hz=rec.sample_rate_hz,
                                               expected_rows=len(plan) - k)
                    if freq.size != grid.size:
                        spectra = {r: np.interp(grid, freq, a, right=np.nan).astype(np.float32)
                                   for r, a in spectra.items()}
                    writer.append(wres.index, wres.time_s, wres.speed_hz, spectra)
            except Exception as err:  # noqa: BLE001 - one bad window must not stop the batch
                kind = "read_error" if isinstance(err, OSError | KeyError) else "error"
                wres = WindowResult(win.index, win.start, win.stop, win.label, math.nan, math.nan,
                                    math.nan, "none", 0, [kind], f"{type(err).__name__}: {err}",
                                    {r: ChannelResult(r, {o: complex(math.nan, math.nan)
                                                          for o in options.orders}, [], math.nan)
                                     for r in roles})
            result.windows.append(wres)
            if (k > 0 and not wres.flags and math.isfinite(wres.speed_hz)
                    and not any(c.flags for c in wres.channels.values())
                    and (result.orbit_window is None
                         or wres.speed_hz > result.orbit_window["speed_hz"])):
                result.orbit_window = _orbit_window(data, wres)
            wres.edges_s = None
            if progress is not None:
                progress(k + 1, len(plan))
    finally:
        if writer is not None:
            writer.close()
    _finalise_status(result.windows, mode, options.min_revs, rec.sample_rate_hz)

    speeds = np.array([w.speed_hz for w in result.windows])
    if result.windows:
        result.centerline = centerline(
            speeds, {r: np.array([w.channels[r].mean_m for w in result.windows]) for r in roles})
        times = np.array([w.time_s for w in result.windows])
        result.coastdown = fit_coastdown(times, speeds)
        thr_m = options.subsync_threshold_um * 1e-6
        for r in roles:
            amp = np.array([w.channels[r].subsync_amp_m for w in result.windows])
            result.whirl[r] = whirl_events(times, speeds * 60.0, amp, thr_m)
    if baseline is not None:
        result.baseline_requested = True
        apply_baseline(result, baseline)
    if options.slow_roll_rpm is not None:
        apply_slow_roll(result)
    result.elapsed_s = time.perf_counter() - t_start
    return result


def write_outputs(result: ProcessResult, out_dir: str | Path) -> list[Path]:
    """Write the CSV tables (and the figures and report when ``options.figures``)."""
    out = Path(out_dir)
    files = []

    def table(name: str, cols: Sequence[str], rows: Iterable[dict[str, Any]]) -> None:
        write_csv(out / name, cols, rows)
        files.append(out / name)

    # the two long tables as tuples of formatted cells (same text as write_csv(sync_rows(...)))
    _write_cells(out / "sync.csv", SYNC_COLUMNS, _sync_cells(result))
    files.append(out / "sync.csv")
    _write_cells(out / "major_axis.csv", MAJOR_COLUMNS, _major_cells(result))
    files.append(out / "major_axis.csv")
    table("centerline.csv", CENTERLINE_COLUMNS, centerline_rows(result))
    table("subsync.csv", SUBSYNC_COLUMNS, subsync_rows(result))
    table("coastdown.csv", COASTDOWN_COLUMNS, coastdown_rows(result))
    fit = result.coastdown
    if fit is not None:
        table("coastdown_fit.csv", ("n0_rpm", "tau_s", "tau_std_s", "t0_s", "t_end_s", "n_points",
                                    "rms_residual_rpm", "ok", "message"),
              [{"n0_rpm": fit.n0_hz * 60, "tau_s": fit.tau_s, "tau_std_s": fit.tau_std_s,
                "t0_s": fit.t0_s, "t_end_s": fit.t_end_s, "n_points": fit.n_points,
                "rms_residual_rpm": fit.rms_residual_hz * 60, "ok": fit.ok, "message": fit.message}])
    ev_rows = [{"channel": r, "onset_rpm": e.onset_rpm, "end_rpm": e.end_rpm,
                "onset_time_s": e.onset_time_s, "end_time_s": e.end_time_s,
                "peak_amp_um": e.peak_amp * 1e6, "open_start": e.open_start, "open_end": e.open_end,
                "threshold_um": result.options.subsync_threshold_um}
               for r, evs in result.whirl.items() for e in evs]
    table("subsync_events.csv", ("channel", "onset_rpm", "end_rpm", "onset_time_s", "end_time_s",
                                 "peak_amp_um", "open_start", "open_end", "threshold_um"), ev_rows)
    if result.baseline_rows or result.baseline_requested:
        table("sync_minus_baseline.csv", BASELINE_COLUMNS, result.baseline_rows)
    if result.options.slow_roll_rpm is not None:
        table("sync_slow_roll.csv", (*SYNC_COLUMNS, "slow_roll_amp_um", "slow_roll_phase_deg",
                                     "slow_roll_points"), result.slow_roll_rows)
    if (out / "spectra.h5").exists():
        files.append(out / "spectra.h5")
    summary = summary_dict(result)
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str), encoding="utf-8")
    files.append(out / "summary.json")
    if result.options.figures:
        from postproc import plots, report

        files += plots.write_figures(result, out)
        result.outputs = [str(p.relative_to(out)) for p in files]
        files.append(report.write_report(result, out))
    result.outputs = [str(p.relative_to(out)) for p in files]
    return files


def summary_dict(result: ProcessResult) -> dict[str, Any]:
    """Machine-readable summary of what was processed and what failed."""
    problems = []
    for w in result.windows:
        if w.status in ("failed", "partial"):
            bad = {r: c.flags for r, c in w.channels.items() if c.failed}
            problems.append({"snapshot": w.index, "time_s": w.time_s, "status": w.status,
                             "flags": w.flags, "message": w.message,
                             "channels": {r: [*f, w.channels[r].message] for r, f in bad.items()}})
    refused = [r for r in result.baseline_rows if r["flag"].startswith("no_baseline")]
    fit = result.coastdown
    return {
        "source": result.source, "recording": result.recording_path, "mode": result.mode,
        "sample_rate_hz": result.sample_rate_hz, "duration_s": result.duration_s,
        "method": result.options.method, "orders": list(result.options.orders),
        "probes": list(result.roles), "zeta_deg": result.zeta_deg,
        "windows": len(result.windows),
        "status_counts": {s: result.count(s) for s in ("ok", "warning", "partial", "skipped", "failed")},
        "baseline_pairs_refused": len(refused), "n_failed": result.n_failed, "ok": result.ok,
        "errors": result.errors, "warnings": result.warnings, "problems": problems,
        "coastdown": None if fit is None else {
            "ok": fit.ok, "tau_s": fit.tau_s, "tau_std_s": fit.tau_std_s, "n0_rpm": fit.n0_hz * 60,
            "t0_s": fit.t0_s, "t_end_s": fit.t_end_s, "message": fit.message},
        "processing_s": result.elapsed_s,
        "metadata": result.metadata,
    }


def format_summary(result: ProcessResult) -> str:
    """Human-readable summary for the terminal."""
    c = {s: result.count(s) for s in ("ok", "warning", "partial", "skipped", "failed")}
    lines = [
        f"{result.source}: {len(result.windows)} window(s) ({result.mode}), "
        + ", ".join(f"{v} {k}" for k, v in c.items() if v)
        + f" in {result.elapsed_s:.2f} s"
    ]
    shown = 0
    for w in result.windows:
        if w.status in ("failed", "partial") and shown < 20:
            chans = "; ".join(f"{r}: {','.join(ch.flags)} {ch.message}".strip()
                              for r, ch in w.channels.items() if ch.failed)
            why = _flag_text([f for f in w.flags if f in FAIL_FLAGS], w.message) or chans
            lines.append(f"  {w.status} window {w.index} at {w.time_s:.2f} s "
                         f"({w.speed_rpm:.0f} rpm): {why}")
            shown += 1
    n_bad = c["failed"] + c["partial"]
    if n_bad > shown:
        lines.append(f"  ... and {n_bad - shown} more (see summary.json)")
    refused = [r for r in result.baseline_rows if r["flag"].startswith("no_baseline")]
    if refused:
        lines.append(f"  baseline: {len(refused)} row(s) refused, e.g. {refused[0]['flag']}")
    lines += [f"  error: {e}" for e in result.errors]
    lines += [f"  warning: {e}" for e in result.warnings]
    fit = result.coastdown
    if fit is not None and fit.ok:
        lines.append(f"  coast-down: tau = {fit.tau_s:.3f} ± {fit.tau_std_s:.2g} s "
                     f"({fit.t0_s:.1f}-{fit.t_end_s:.1f} s)")
    elif fit is not None:
        lines.append(f"  coast-down: no fit ({fit.message})")
    for r, evs in result.whirl.items():
        for e in evs:
            on = " (already on at the start)" if e.open_start else ""
            end = " (still on at the end)" if e.open_end else ""
            lines.append(f"  sub-synchronous {r}: onset {e.onset_rpm:.0f} rpm{on}, "
                         f"end {e.end_rpm:.0f} rpm{end}")
    return "\n".join(lines)


# --------------------------------------------------------------------------- inputs


class _Input:
    """An INPUT argument opened as a recording (legacy folders converted first)."""

    def __init__(self, path: Path, tmp: Path) -> None:
        self.path = path
        self.errors: list[str] = []
        self.rec: Recording | None = None
        if path.is_dir():
            from postproc.legacy import import_legacy_folder

            out = tmp / f"{path.name or 'legacy'}_{abs(hash(str(path))) % 10**8}.h5"
            report = import_legacy_folder(path, out)
            self.errors += [f"legacy import: {e}" for e in report.errors]
            if report.out is None:
                self.errors.append(f"{path}: no TSIG file could be imported")
                return
            path = out
        self.rec = open_recording(path)

    def close(self) -> None:
        if self.rec is not None:
            self.rec.close()


def process_inputs(
    inputs: Sequence[str | Path],
    out_dir: str | Path,
    options: ProcessOptions | None = None,
    *,
    baseline: str | Path | None = None,
    stream: TextIO | None = None,
    progress_bar: bool | None = None,
) -> tuple[int, list[ProcessResult]]:
    """The ``postproc process`` command as a function: returns (exit status, results).

    One input writes into ``out_dir``; several inputs write into
    ``out_dir/<input name>/`` each.
    """
    options = options or ProcessOptions()
    stream = stream if stream is not None else sys.stdout
    if progress_bar is None:
        progress_bar = sys.stderr.isatty()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    results: list[ProcessResult] = []
    failed = False
    tmp = Path(tempfile.mkdtemp(prefix="postproc_"))
    try:
        base_result = None
        if baseline is not None:
            try:
                b = _Input(Path(baseline), tmp)
            except (ValueError, OSError) as err:
                print(f"baseline {baseline}: error: {err}", file=stream)
                return 1, results
            try:
                if b.rec is None:
                    print(f"baseline {baseline}: error: {'; '.join(b.errors)}", file=stream)
                    return 1, results
                base_opts = replace(options, figures=False, slow_roll_rpm=None)
                base_result = process_recording(b.rec, None, base_opts, source=str(baseline),
                                                progress=_bar(progress_bar, b.rec, "baseline"))
                base_result.errors += b.errors
                print("baseline " + format_summary(base_result), file=stream)
            finally:
                b.close()
        used: set[str] = set()
        for item in inputs:
            path = Path(item)
            name = path.stem or "input"
            while name in used:
                name += "_"
            used.add(name)
            target = out if len(inputs) == 1 else out / name
            target.mkdir(parents=True, exist_ok=True)
            try:
                inp = _Input(path, tmp)
            except (ValueError, OSError) as err:
                print(f"{path}: error: {err}", file=stream)
                failed = True
                continue
            try:
                if inp.rec is None:
                    print(f"{path}: error: {'; '.join(inp.errors)}", file=stream)
                    failed = True
                    continue
                try:
                    res = process_recording(inp.rec, target, options, baseline=base_result,
                                            source=str(path),
                                            progress=_bar(progress_bar, inp.rec, path.name))
                    res.errors += inp.errors
                    write_outputs(res, target)
                except Exception as err:  # noqa: BLE001 - report it, go on with the next input
                    print(f"{path}: error: {type(err).__name__}: {err}", file=stream)
                    failed = True
                    continue
                results.append(res)
                print(format_summary(res), file=stream)
                print(f"  wrote {len(res.outputs)} file(s) to {target}", file=stream)
                failed |= not res.ok
            finally:
                inp.close()
        if len(results) > 1 and options.figures:
            from postproc import report

            report.write_index(results, out, [Path(i).stem for i in inputs])
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    n_ok = sum(r.ok for r in results)
    print(f"processed {len(results)} of {len(inputs)} input(s); {n_ok} without failures", file=stream)
    return (1 if failed or len(results) < len(inputs) else 0), results


def _bar(enabled: bool, rec: Recording, label: str) -> Callable[[int, int], None] | None:
    if not enabled:
        return None
    holder: dict[str, ProgressBar] = {}

    def update(done: int, total: int) -> None:
        if "bar" not in holder:
            holder["bar"] = ProgressBar(total, label)
        holder["bar"].update(done)
        if done >= total:
            holder["bar"].close()

    return update


# --------------------------------------------------------------------------- CLI


def _orders(text: str) -> tuple[float, ...]:
    try:
        vals = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"--orders {text!r}: give numbers like 0.5,1,2") from None
    if not vals or any(not (math.isfinite(v) and v > 0) for v in vals):
        raise argparse.ArgumentTypeError(f"--orders {text!r}: orders must be positive")
    return vals


def _band(text: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in text.replace(":", "-").split("-", 1))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: give LOW-HIGH in rpm, e.g. 3000-6000") from None
    return lo, hi


def add_subparser(sub: Any) -> None:
    """Register ``postproc process`` on an argparse subparsers object."""
    p = sub.add_parser(
        "process",
        help="process recordings into sync/centerline/spectra tables, figures and a report",
        description="Process HDF5 recordings (or folders of the old VI's TSIG files) window by "
        "window: speed, nX amplitude/phase, ellipse, centerline, spectra, sub-synchronous whirl, "
        "coast-down fit; CSV tables, figures and report.html in --out. Exit status 1 when "
        "anything failed (see summary.json).",
    )
    p.add_argument("inputs", nargs="+", metavar="INPUT", help="recording (.h5) or legacy folder")
    p.add_argument("--out", type=Path, required=True, help="output folder (created)")
    p.add_argument("--method", choices=("default", "thesis"), default="default",
                   help="synchronous estimator (default: %(default)s)")
    p.add_argument("--orders", type=_orders, default=(1.0, 2.0),
                   help="orders, comma-separated (default: 1,2)")
    p.add_argument("--baseline", metavar="INPUT", default=None,
                   help="baseline recording to vector-subtract (writes sync_minus_baseline.csv)")
    p.add_argument("--tolerance-rpm", type=float, default=DEFAULT_TOLERANCE_RPM,
                   help="baseline pairing tolerance (default: %(default)s rpm)")
    p.add_argument("--pairing", choices=("interpolate", "nearest"), default="interpolate",
                   help="baseline pairing rule (default: %(default)s)")
    p.add_argument("--slow-roll-rpm", type=_band, default=None, metavar="LOW-HIGH",
                   help="subtract the mean phasor of this speed band (writes sync_slow_roll.csv)")
    p.add_argument("--zeta", default="", metavar="FH=180,FV=90,...",
                   help="sensor angles in degrees (default: the recording's channel settings)")
    p.add_argument("--probes", default=None, metavar="FH,FV,...",
                   help="probes to process (default: all in the recording)")
    p.add_argument("--windows", choices=("auto", "snapshots", "continuous"), default="auto",
                   help="window rule (default: %(default)s; see the module docs)")
    p.add_argument("--window-s", type=float, default=0.2,
                   help="continuous window length (default: %(default)s s)")
    p.add_argument("--every-rpm", type=float, default=0.0,
                   help="continuous: keep a window only every N rpm (default: every window)")
    p.add_argument("--min-revs", type=int, default=4,
                   help="fewest revolutions for nX (default: %(default)s)")
    p.add_argument("--clip-v", type=float, default=9.95,
                   help="probe |volts| counted as clipped (default: %(default)s)")
    p.add_argument("--subsync-threshold-um", type=float, default=1.0,
                   help="whirl on/off threshold, 0-pk (default: %(default)s µm)")
    p.add_argument("--no-figures", action="store_true", help="tables only")
    p.add_argument("--figure-formats", default="png,svg", metavar="png,svg,pdf",
                   help="files per figure (default: %(default)s; PNG is always written)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_run)


def _run(args: Any) -> int:
    probes = None if args.probes is None else tuple(p.strip() for p in args.probes.split(",") if p.strip())
    options = ProcessOptions(
        method=args.method, orders=args.orders, probes=probes, zeta_deg=zeta_from_text(args.zeta),
        windows=args.windows, window_s=args.window_s, every_rpm=args.every_rpm,
        min_revs=args.min_revs, clip_v=args.clip_v, subsync_threshold_um=args.subsync_threshold_um,
        tolerance_rpm=args.tolerance_rpm, pairing=args.pairing, slow_roll_rpm=args.slow_roll_rpm,
        figures=not args.no_figures,
        figure_formats=tuple(f.strip().lower() for f in args.figure_formats.split(",") if f.strip()),
    )
    status, _ = process_inputs(args.inputs, args.out, options, baseline=args.baseline,
                               progress_bar=False if args.no_progress else None)
    return status
