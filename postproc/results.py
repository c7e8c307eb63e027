"""The analysis result model: options, one window's analysis, a processed recording.

Every consumer reads these classes -- the tables, figures and report of
``postproc process``, ``postproc compare``, the simulator's sweep summary and
the live view's Bode/cascade/centerline history -- and none of them
recomputes an analysis.  SI inside (metres, hertz, radians); display units
only in the tables.

Flags and statuses
------------------
Each window and each probe in it carries flags (see ``docs/postproc-process.md``);
:data:`FAIL_FLAGS` make a row a failure, the others are warnings.  After the
last window :func:`finalise_status` sets every window's status: ``ok``,
``warning``, ``partial`` (some probes failed), ``skipped`` (below the
analysable speed: too few revolutions for the estimator, or no speed before
the rotor turns / after it stops) or ``failed``.  Skipped windows are listed
but are not failures; :attr:`ProcessResult.n_flagged` counts the failed ones
(what ``--strict`` refuses) and :attr:`ProcessResult.errors` what made the
input itself fail.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from postproc.baseline import DEFAULT_TOLERANCE_RPM, BaselineMatch
from postproc.centerline import Centerline
from postproc.coastdown import CoastdownFit
from postproc.model import CLIP_LEVEL_V, PLANES, PROBE_ROLES
from postproc.orbit import Ellipse, ellipse_from_phasors
from postproc.spectra import WhirlEvent
from postproc.sync import THESIS_VARIANT, THESIS_VARIANTS, min_revs_for
from postproc.tach import TachEdges, TachSettings

Method = Literal["default", "thesis"]
WindowMode = Literal["auto", "snapshots", "continuous"]

STATUSES: tuple[str, ...] = ("ok", "warning", "partial", "skipped", "failed")
"""Window statuses, best first."""

NAN_PHASOR = complex(math.nan, math.nan)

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
        Fewer whole revolutions in a window -> ``too_few_revs``; ``None`` = what
        the estimator needs (:func:`postproc.sync.min_revs_for`: 2 for the
        default estimator, 4 for the thesis method), see :attr:`revs_required`.
    thesis_variant
        Variant of the thesis method (:data:`postproc.sync.THESIS_VARIANTS`).
    clip_v
        Probe raw volts at or beyond this magnitude count as clipped.
    tach
        Tach settings; ``None`` = from the recording (or defaults; the driver
        resolves them before the first window).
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
        Files written per figure (``png`` always, plus ``svg`` and/or ``pdf`` on request).
    figure_set
        ``"default"``: the figures every run needs (:data:`postproc.figures.DEFAULT_FIGURES`);
        ``"all"``: every figure the data allow (nX, per-probe cascades, orbit views).
    """

    method: Method = "default"
    orders: tuple[float, ...] = (1.0, 2.0)
    probes: tuple[str, ...] | None = None
    zeta_deg: Mapping[str, float] = field(default_factory=dict)
    windows: WindowMode = "auto"
    window_s: float = 0.2
    every_rpm: float = 0.0
    min_revs: int | None = None
    thesis_variant: str = THESIS_VARIANT
    clip_v: float = CLIP_LEVEL_V
    tach: TachSettings | None = None
    subsync_threshold_um: float = 1.0
    subsync_band: tuple[float, float] = (0.1, 0.9)
    tolerance_rpm: float = DEFAULT_TOLERANCE_RPM
    pairing: Literal["interpolate", "nearest"] = "interpolate"
    slow_roll_rpm: tuple[float, float] | None = None
    figures: bool = True
    figure_formats: tuple[str, ...] = ("png",)
    figure_set: Literal["default", "all"] = "default"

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
        if self.min_revs is not None and self.min_revs < 1:
            raise ValueError(f"min_revs must be >= 1, got {self.min_revs}")
        if self.thesis_variant not in THESIS_VARIANTS:
            raise ValueError(f"thesis_variant {self.thesis_variant!r} is not one of "
                             f"{tuple(THESIS_VARIANTS)}")
        if not (0 < self.clip_v):
            raise ValueError(f"clip_v must be > 0 V, got {self.clip_v}")
        lo, hi = self.subsync_band
        if not 0 < lo < hi < 1:
            raise ValueError(f"subsync_band must satisfy 0 < low < high < 1, got {self.subsync_band}")
        bad = [f for f in self.figure_formats if f not in ("png", "svg", "pdf")]
        if bad:
            raise ValueError(f"figure formats {bad} are not among ('png', 'svg', 'pdf')")
        if self.figure_set not in ("default", "all"):
            raise ValueError(f"figure set {self.figure_set!r} is not one of ('default', 'all')")
        if self.slow_roll_rpm is not None and not 0 <= self.slow_roll_rpm[0] < self.slow_roll_rpm[1]:
            raise ValueError(f"slow_roll_rpm must be LOW-HIGH with 0 <= LOW < HIGH, got {self.slow_roll_rpm}")

    @property
    def revs_required(self) -> int:
        """Whole revolutions a window needs: ``min_revs``, else the estimator's own minimum."""
        return self.min_revs if self.min_revs is not None else min_revs_for(self.method)


# --------------------------------------------------------------------------- one window


@dataclass(slots=True)
class ChannelAnalysis:
    """One probe in one window (SI: metres, radians).

    Attributes
    ----------
    role
        Probe role.
    phasors
        Order -> complex phasor (metres, measurement convention of
        :mod:`postproc.sync`); NaN when not estimated.
    flags, message
        Flags of this probe (e.g. ``clipped``) and why.
    mean_m
        Mean position over the whole revolutions of the window (NaN when
        clipped or with NaN samples).
    subsync_hz, subsync_amp_m, whirl_ratio
        Largest sub-synchronous peak (:func:`postproc.spectra.subsync_peaks`).
    raw_min, raw_max
        Extremes of the stored samples (volts for a DAQ channel), NaN if unknown.
    phase_unc
        Order -> standard uncertainty of the phase (radians): the estimator's
        noise and the tach quantisation combined (:func:`postproc.window.phase_uncertainty`);
        absent when not estimated.
    """

    role: str
    phasors: dict[float, complex]
    flags: list[str]
    mean_m: float
    subsync_hz: float = math.nan
    subsync_amp_m: float = math.nan
    whirl_ratio: float = math.nan
    message: str = ""
    raw_min: float = math.nan
    raw_max: float = math.nan
    phase_unc: dict[float, float] = field(default_factory=dict)

    @property
    def failed(self) -> bool:
        """True when one of the probe's flags is a failure."""
        return any(f in FAIL_FLAGS for f in self.flags)


@dataclass(slots=True)
class PlaneWhirl:
    """The largest sub-synchronous peak of one plane's full spectrum (x + iy).

    Attributes
    ----------
    freq_hz
        Peak frequency (> 0), NaN without a peak.
    forward_m, backward_m
        Full-spectrum amplitudes (0-pk radii, metres) at +freq (with the
        rotation) and −freq (against it).
    direction
        ``"forward"``, ``"backward"`` or ``""`` (no peak).
    """

    freq_hz: float = math.nan
    forward_m: float = math.nan
    backward_m: float = math.nan
    direction: str = ""


@dataclass(slots=True)
class WindowAnalysis:
    """Everything computed for one window (:func:`postproc.window.analyse_window`).

    ``index``, ``start``, ``stop``, ``label`` place the window in a recording
    (the driver sets them; the live view leaves the defaults).  ``whirl`` holds
    each plane's full-spectrum sub-synchronous peak; ``tach_digital`` says the
    tach edges were placed at whole samples (a 0/5 V pulse train).  ``edges``,
    ``probes_m``, ``spectra`` and ``full_spectra`` (plane -> two-sided
    amplitudes on ``full_freq_hz``) are transient: the driver drops them once
    the window is written.
    """

    time_s: float
    speed_hz: float
    speed_change_hz: float
    speed_method: str
    n_revs: int
    flags: list[str]
    message: str
    channels: dict[str, ChannelAnalysis]
    orders: tuple[float, ...] = ()
    n_missing_pulses: int = 0
    n_extra_pulses: int = 0
    index: int = 0
    start: int = 0
    stop: int = 0
    label: str = ""
    status: str = "ok"
    whirl: dict[str, PlaneWhirl] = field(default_factory=dict)
    tach_digital: bool = False
    edges: TachEdges | None = None
    probes_m: np.ndarray | None = None
    freq_hz: np.ndarray | None = None
    spectra: np.ndarray | None = None
    full_freq_hz: np.ndarray | None = None
    full_spectra: dict[str, np.ndarray] | None = None

    @property
    def speed_rpm(self) -> float:
        """Speed in rpm."""
        return self.speed_hz * 60.0

    @property
    def roles(self) -> tuple[str, ...]:
        """Probe roles analysed, in row order of ``probes_m`` and ``spectra``."""
        return tuple(self.channels)

    @property
    def ellipses(self) -> dict[str, Ellipse]:
        """Plane -> the ellipse of every order (arrays over ``orders``), from the phasors.

        Computed on access by :func:`plane_ellipses` (the batch tables compute every
        window's at once with the same primitive, :func:`postproc.orbit.ellipse_from_phasors`).
        """
        return plane_ellipses(self.channels, self.orders)

    @property
    def edges_s(self) -> np.ndarray:
        """Tach edge times from the window's first sample (empty without edges)."""
        return np.zeros(0) if self.edges is None else np.asarray(self.edges.times_s)

    def centre_m(self, plane: str) -> tuple[float, float]:
        """Centerline point of ``plane``: the mean (X, Y) position, NaN if a probe is missing."""
        rx, ry = PLANES[plane]
        cx, cy = self.channels.get(rx), self.channels.get(ry)
        return (cx.mean_m if cx is not None else math.nan, cy.mean_m if cy is not None else math.nan)


def failed_window(orders: tuple[float, ...], roles: tuple[str, ...], kind: str, message: str
                  ) -> WindowAnalysis:
    """A window that could not be analysed at all (``read_error`` / ``error``)."""
    return WindowAnalysis(
        math.nan, math.nan, math.nan, "none", 0, [kind], message,
        {r: ChannelAnalysis(r, dict.fromkeys(orders, NAN_PHASOR), [], math.nan) for r in roles},
        orders=orders)


def plane_ellipses(channels: Mapping[str, ChannelAnalysis], orders: tuple[float, ...]
                   ) -> dict[str, Ellipse]:
    """The ellipse of every order per plane with both probes (arrays over ``orders``).

    One :func:`~postproc.orbit.ellipse_from_phasors` call for all planes and orders.
    """
    planes = [(pl, rx, ry) for pl, (rx, ry) in PLANES.items() if rx in channels and ry in channels]
    if not planes:
        return {}
    px = np.array([[channels[rx].phasors[o] for o in orders] for _, rx, _ in planes],
                  dtype=np.complex128)
    py = np.array([[channels[ry].phasors[o] for o in orders] for _, _, ry in planes],
                  dtype=np.complex128)
    e = ellipse_from_phasors(px, py)
    return {pl: Ellipse(e.major[j], e.minor[j], e.precession[j], e.angle_rad[j])
            for j, (pl, _, _) in enumerate(planes)}


_NO_WHIRL = PlaneWhirl()


# --------------------------------------------------------------------------- one recording


@dataclass
class PhasorCorrection:
    """Baseline-subtracted or slow-roll-compensated phasors of every window.

    Attributes
    ----------
    phasors
        Role -> ``(n_windows, n_orders)`` corrected phasors (metres).
    match
        Baseline only: role -> order -> how each window was paired
        (:class:`postproc.baseline.BaselineMatch`).
    reference
        Slow roll only: role -> order -> (the subtracted phasor, points averaged).
    rate_note
        Baseline only: the sample-rate mismatch warning ("" if the rates agree).
    """

    phasors: dict[str, np.ndarray]
    match: dict[str, dict[float, BaselineMatch]] = field(default_factory=dict)
    reference: dict[str, dict[float, tuple[complex, int]]] = field(default_factory=dict)
    rate_note: str = ""

    def pairs(self) -> int:
        """Number of (window, probe, order) entries paired with the baseline or refused."""
        return sum(len(m.method) for by in self.match.values() for m in by.values())


@dataclass
class ProcessResult:
    """The result of processing one recording (tables, figures and comparisons read it)."""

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
    windows: list[WindowAnalysis]
    centerline: Centerline | None = None
    coastdown: CoastdownFit | None = None
    whirl: dict[str, list[WhirlEvent]] = field(default_factory=dict)
    baseline: PhasorCorrection | None = None
    slow_roll: PhasorCorrection | None = None
    errors: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    outputs: list[str] = field(default_factory=list)
    elapsed_s: float = math.nan
    baseline_requested: bool = False
    orbit_window: dict[str, Any] | None = None
    """Samples of the fastest clean window after the first (for the orbit figure)."""
    peak_window: dict[str, Any] | None = None
    """Samples of the clean window with the largest 1X amplitude (for the nX orbits)."""
    channels: list[dict[str, Any]] = field(default_factory=list)
    """The recording's channels (:meth:`postproc.model.ChannelInfo.to_dict`): gains, calibration ids."""

    def count(self, status: str) -> int:
        """Number of windows with ``status``."""
        return sum(w.status == status for w in self.windows)

    @property
    def n_failed(self) -> int:
        """Failed windows + failed channels in partial windows + refused baseline pairs + errors."""
        ch = sum(c.failed for w in self.windows if w.status == "partial" for c in w.channels.values())
        return self.count("failed") + ch + self.baseline_refused() + len(self.errors)

    def baseline_refused(self) -> int:
        """Baseline pairs refused (``no_baseline``) for windows and probes that did not fail anyway."""
        if self.baseline is None:
            return 0
        n = 0
        for role, by in self.baseline.match.items():
            bad = np.array([bool(set(w.flags + w.channels[role].flags) & FAIL_FLAGS)
                            for w in self.windows], dtype=bool)
            for m in by.values():
                n += int(np.count_nonzero((np.array(m.method) == "refused") & ~bad))
        return n

    @property
    def ok(self) -> bool:
        """True when nothing failed."""
        return self.n_failed == 0

    @property
    def n_flagged(self) -> int:
        """Failed windows, failed channels of partial windows and refused baseline pairs.

        What ``--strict`` refuses; skipped windows are not counted.
        """
        return self.n_failed - len(self.errors)

    # ------------------------------------------------------------------ arrays over windows
    @property
    def speed_hz(self) -> np.ndarray:
        """Speed of every window (NaN = no speed)."""
        return np.array([w.speed_hz for w in self.windows], dtype=np.float64)

    @property
    def time_s(self) -> np.ndarray:
        """Centre time of every window from the recording start."""
        return np.array([w.time_s for w in self.windows], dtype=np.float64)

    def phasors(self, role: str, order: float = 1.0) -> np.ndarray:
        """Complex phasor of ``role`` and ``order`` in every window (metres)."""
        return np.array([w.channels[role].phasors[order] for w in self.windows],
                        dtype=np.complex128)

    def ellipses(self, plane: str) -> Ellipse:
        """The ellipses of ``plane``, arrays ``(n_windows, n_orders)``, in one vectorised call."""
        rx, ry = PLANES[plane]
        if rx not in self.roles or ry not in self.roles:
            raise KeyError(f"plane {plane!r} needs probes {rx} and {ry}, have {self.roles}")
        nw, no = len(self.windows), len(self.options.orders)
        px = np.array([[w.channels[rx].phasors[o] for o in self.options.orders]
                       for w in self.windows], dtype=np.complex128).reshape(nw, no)
        py = np.array([[w.channels[ry].phasors[o] for o in self.options.orders]
                       for w in self.windows], dtype=np.complex128).reshape(nw, no)
        return ellipse_from_phasors(px, py)

    def major_m(self, plane: str, order: float = 1.0) -> np.ndarray:
        """Ellipse major semi-axis of ``plane`` and ``order`` in every window."""
        return self.ellipses(plane).major[:, self.options.orders.index(order)]

    def phase_unc_rad(self, role: str, order: float = 1.0) -> np.ndarray:
        """Phase standard uncertainty of ``role`` and ``order`` in every window (NaN = none)."""
        return np.array([w.channels[role].phase_unc.get(order, math.nan) for w in self.windows],
                        dtype=np.float64)

    def whirl_direction(self, plane: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
        """Full-spectrum sub-synchronous peak of ``plane`` in every window.

        Returns (peak Hz, forward amplitude m, backward amplitude m, direction).
        """
        rows = [w.whirl.get(plane, _NO_WHIRL) for w in self.windows]
        return (np.array([r.freq_hz for r in rows], dtype=np.float64),
                np.array([r.forward_m for r in rows], dtype=np.float64),
                np.array([r.backward_m for r in rows], dtype=np.float64),
                [r.direction for r in rows])

    def subsync(self, role: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Sub-synchronous peak (Hz, m 0-pk, whirl ratio) of ``role`` in every window."""
        rows = np.array([(w.channels[role].subsync_hz, w.channels[role].subsync_amp_m,
                          w.channels[role].whirl_ratio) for w in self.windows], dtype=np.float64)
        rows = rows.reshape(-1, 3)
        return rows[:, 0], rows[:, 1], rows[:, 2]


def flag_text(flags: list[str], message: str) -> str:
    """``"flag1;flag2: message"`` as written in the tables' ``flag`` column ("" if no flag)."""
    if not flags:
        return ""
    return ";".join(flags) + (f": {message}" if message else "")


# --------------------------------------------------------------------------- statuses


def finalise_status(windows: list[WindowAnalysis], mode: str = "") -> None:
    """Set each window's status (see the module notes for skipped vs failed).

    A window whose only failure is ``too_few_revs`` is below the analysable
    speed for its length: ``skipped`` (a spin-up's first window, a slow-roll
    dip).  A window that only lacks a speed (``no_speed``, ``stuck_tach``) is
    ``skipped`` when it lies before the first or after the last rotating
    window (the rotor was not turning yet / any more), else ``failed`` (a tach
    fault mid-run).  If no window rotates at all, a window with a measured
    speed is ``failed`` (e.g. windows too short for the revolutions needed at
    a constant speed: nothing could be measured).  ``mode`` is accepted for
    the callers' symmetry; the rule is the same for snapshots and continuous
    windows.
    """
    not_turning = {"no_speed", "stuck_tach", "too_few_revs"}
    rotating = [i for i, w in enumerate(windows) if not set(w.flags) & not_turning
                and math.isfinite(w.speed_hz)]
    first = rotating[0] if rotating else len(windows)
    last = rotating[-1] if rotating else -1
    for i, w in enumerate(windows):
        window_fail = set(w.flags) & FAIL_FLAGS
        if window_fail:
            outside = (i < first or i > last) and (rotating or not math.isfinite(w.speed_hz))
            slow = window_fail == {"too_few_revs"} and bool(rotating)
            if window_fail <= not_turning and (outside or slow):
                w.status = "skipped"
            else:
                w.status = "failed"
        elif any(c.failed for c in w.channels.values()):
            w.status = "failed" if all(c.failed for c in w.channels.values()) else "partial"
        elif w.flags or any(c.flags for c in w.channels.values()):
            w.status = "warning"
        else:
            w.status = "ok"


# --------------------------------------------------------------------------- summary


def summary_dict(result: ProcessResult) -> dict[str, Any]:
    """Machine-readable summary of what was processed and what failed."""
    problems = []
    skipped = [{"snapshot": w.index, "time_s": w.time_s, "speed_rpm": w.speed_rpm,
                "flags": w.flags, "message": w.message}
               for w in result.windows if w.status == "skipped"]
    for w in result.windows:
        if w.status in ("failed", "partial"):
            bad = {r: c.flags for r, c in w.channels.items() if c.failed}
            problems.append({"snapshot": w.index, "time_s": w.time_s, "status": w.status,
                             "flags": w.flags, "message": w.message,
                             "channels": {r: [*f, w.channels[r].message] for r, f in bad.items()}})
    fit = result.coastdown
    return json_safe({
        "source": result.source, "recording": result.recording_path, "mode": result.mode,
        "sample_rate_hz": result.sample_rate_hz, "duration_s": result.duration_s,
        "method": result.options.method, "orders": list(result.options.orders),
        "probes": list(result.roles), "zeta_deg": result.zeta_deg,
        "windows": len(result.windows),
        "status_counts": {s: result.count(s) for s in STATUSES},
        "baseline_pairs_refused": result.baseline_refused(),
        "n_failed": result.n_failed, "n_flagged": result.n_flagged, "ok": result.ok,
        "errors": result.errors, "warnings": result.warnings, "problems": problems,
        "skipped": skipped,
        "coastdown": None if fit is None else {
            "ok": fit.ok, "tau_s": fit.tau_s, "tau_std_s": fit.tau_std_s, "n0_rpm": fit.n0_hz * 60,
            "t0_s": fit.t0_s, "t_end_s": fit.t_end_s, "message": fit.message},
        "processing_s": result.elapsed_s,
        "metadata": result.metadata,
    })


def json_safe(value: Any) -> Any:
    """``value`` with every non-finite float replaced by ``None`` (JSON ``null``).

    ``json.dumps`` would write bare ``NaN``/``Infinity``, which is not JSON.
    Containers are rebuilt (dicts, lists, tuples); numpy scalars become Python numbers.
    """
    t = type(value)
    # exact types first: result.json holds tens of thousands of plain floats and strings
    if t is float:
        return value if value - value == 0.0 else None     # NaN and ±inf give NaN
    if t is str or t is int or t is bool or value is None:
        return value
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def format_summary(result: ProcessResult) -> str:
    """Human-readable summary for the terminal."""
    c = {s: result.count(s) for s in STATUSES}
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
            why = flag_text([f for f in w.flags if f in FAIL_FLAGS], w.message) or chans
            lines.append(f"  {w.status} window {w.index} at {w.time_s:.2f} s "
                         f"({w.speed_rpm:.0f} rpm): {why}")
            shown += 1
    n_bad = c["failed"] + c["partial"]
    if n_bad > shown:
        lines.append(f"  ... and {n_bad - shown} more (see summary.json)")
    if result.baseline_refused():
        why = next(r for by in result.baseline.match.values() for m in by.values()
                   for r, k in zip(m.reason, m.method, strict=True) if k == "refused")
        lines.append(f"  baseline: {result.baseline_refused()} row(s) refused, "
                     f"e.g. no_baseline: {why}")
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


# --------------------------------------------------------------------------- on disk

RESULT_SCHEMA = "postproc.result/1"
"""``schema`` of ``result.json``."""


def _f(x: float) -> float | None:
    """``x`` as a JSON number: ``None`` (``null``) when it is not finite."""
    x = float(x)
    return x if x - x == 0.0 else None


def _c(p: complex) -> list[float | None]:
    return [_f(p.real), _f(p.imag)]


def result_to_dict(result: ProcessResult) -> dict[str, Any]:
    """The windows of ``result`` and what they refer to, as JSON-ready data (``result.json``).

    Holds every per-window number (speeds, flags, statuses, phasors as
    ``[re, im]`` metres, means, sub-synchronous peaks) and the options; the
    tables and figures are drawn from the same numbers.
    """
    o = result.options
    data = json_safe({
        "schema": RESULT_SCHEMA, "source": result.source, "recording": result.recording_path,
        "sample_rate_hz": result.sample_rate_hz, "duration_s": result.duration_s,
        "metadata": result.metadata, "device": result.device, "rec_source": result.rec_source,
        "mode": result.mode, "roles": list(result.roles), "zeta_deg": result.zeta_deg,
        "channels": result.channels,
        "options": {"method": o.method, "orders": list(o.orders), "window_s": o.window_s,
                    "min_revs": o.min_revs, "thesis_variant": o.thesis_variant, "clip_v": o.clip_v,
                    "subsync_threshold_um": o.subsync_threshold_um,
                    "subsync_band": list(o.subsync_band)},
    })
    # the windows are built JSON-safe (_f: non-finite -> null) rather than passed through
    # json_safe, which would copy their tens of thousands of values a second time
    data["windows"] = [{
        "index": int(w.index), "start": int(w.start), "stop": int(w.stop), "label": w.label,
        "time_s": _f(w.time_s), "speed_hz": _f(w.speed_hz),
        "speed_change_hz": _f(w.speed_change_hz), "speed_method": w.speed_method,
        "n_revs": int(w.n_revs), "flags": list(w.flags), "message": w.message,
        "status": w.status, "tach_digital": bool(w.tach_digital),
        "channels": {r: {"phasors": [_c(complex(c.phasors[k])) for k in o.orders],
                         "flags": list(c.flags), "message": c.message, "mean_m": _f(c.mean_m),
                         "subsync": [_f(c.subsync_hz), _f(c.subsync_amp_m), _f(c.whirl_ratio)],
                         "phase_unc_rad": [_f(c.phase_unc.get(k, math.nan)) for k in o.orders]}
                     for r, c in w.channels.items()},
        "whirl": {p: [_f(v.freq_hz), _f(v.forward_m), _f(v.backward_m), v.direction]
                  for p, v in w.whirl.items()},
    } for w in result.windows]
    data["errors"] = json_safe(result.errors)
    data["warnings"] = json_safe(result.warnings)
    return data


def result_text(result: ProcessResult) -> str:
    """``result.json``'s text: :func:`result_to_dict` as JSON."""
    return json.dumps(result_to_dict(result), default=str, allow_nan=False)


def _num(v: Any) -> float:
    """A number read back from JSON (``null`` -> NaN)."""
    return math.nan if v is None else float(v)


def result_from_dict(data: Mapping[str, Any], where: str = "result.json") -> ProcessResult:
    """A :class:`ProcessResult` back from :func:`result_to_dict` (windows and options).

    The recording-level analyses (centerline, coast-down fit, whirl events,
    baseline) are not stored here; their tables are.
    """
    if data.get("schema") != RESULT_SCHEMA:
        raise ValueError(f"{where}: schema {data.get('schema')!r} is not {RESULT_SCHEMA!r} "
                         "(re-run postproc process)")
    o = data["options"]
    opts = ProcessOptions(method=o["method"], orders=tuple(o["orders"]), window_s=o["window_s"],
                          min_revs=o["min_revs"],
                          thesis_variant=o.get("thesis_variant", THESIS_VARIANT), clip_v=o["clip_v"],
                          subsync_threshold_um=o["subsync_threshold_um"],
                          subsync_band=tuple(o["subsync_band"]), figures=False)
    windows = []
    for d in data["windows"]:
        chans = {r: ChannelAnalysis(
            r, {k: complex(_num(p[0]), _num(p[1])) for k, p in zip(opts.orders, c["phasors"],
                                                                     strict=True)},
            list(c["flags"]), _num(c["mean_m"]), *(_num(v) for v in c["subsync"]),
            message=c["message"],
            phase_unc={k: _num(u) for k, u in zip(opts.orders, c.get("phase_unc_rad", ()),
                                                  strict=False) if u is not None})
            for r, c in d["channels"].items()}
        whirl = {p: PlaneWhirl(_num(v[0]), _num(v[1]), _num(v[2]), v[3])
                 for p, v in d.get("whirl", {}).items()}
        windows.append(WindowAnalysis(
            _num(d["time_s"]), _num(d["speed_hz"]), _num(d["speed_change_hz"]), d["speed_method"],
            d["n_revs"], list(d["flags"]), d["message"], chans, orders=opts.orders,
            index=d["index"], start=d["start"],
            stop=d["stop"], label=d["label"], status=d["status"], whirl=whirl,
            tach_digital=bool(d.get("tach_digital", False))))
    return ProcessResult(
        source=data["source"], recording_path=data["recording"],
        sample_rate_hz=data["sample_rate_hz"], duration_s=data["duration_s"],
        metadata=data["metadata"], device=data["device"], rec_source=data["rec_source"],
        mode=data["mode"], options=opts, roles=tuple(data["roles"]),
        zeta_deg=dict(data["zeta_deg"]), windows=windows, errors=list(data["errors"]),
        warnings=list(data["warnings"]), channels=list(data.get("channels", [])))


# --------------------------------------------------------------------------- across inputs


def index_row(result: ProcessResult) -> dict[str, Any]:
    """One input's line of the index over several inputs (JSON-ready, NaN as ``None``).

    Per plane the peak 1X ellipse major semi-axis (µm 0-pk) and the speed it
    occurs at (the critical speed of that plane, rpm); the lowest
    sub-synchronous onset speed over the probes (rpm); the coast-down τ (s);
    window counts and the verdict.
    """
    row: dict[str, Any] = {"source": result.source, "windows": len(result.windows),
                           "status_counts": {s: result.count(s) for s in STATUSES},
                           "n_flagged": result.n_flagged, "errors": len(result.errors),
                           "ok": result.ok, "peak_1x": {}}
    speeds = result.speed_hz * 60.0
    if 1.0 in result.options.orders and result.windows:
        for plane, (rx, ry) in PLANES.items():
            if rx not in result.roles or ry not in result.roles:
                continue
            major = result.major_m(plane, 1.0)
            good = np.isfinite(major) & np.isfinite(speeds)
            if good.any():
                k = int(np.flatnonzero(good)[np.argmax(major[good])])
                row["peak_1x"][plane] = {"amp_um": float(major[k] * 1e6),
                                         "speed_rpm": float(speeds[k])}
    onsets = [e.onset_rpm for evs in result.whirl.values() for e in evs if not e.open_start]
    row["whirl_onset_rpm"] = min(onsets) if onsets else None
    fit = result.coastdown
    row["tau_s"] = fit.tau_s if fit is not None and fit.ok else None
    return json_safe(row)
