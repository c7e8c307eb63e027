"""Live computations for the acquisition views (no Qt in this module).

A :class:`LiveModel` owns one worker thread.  Every ``period_s`` it takes the
newest window of samples from the acquisition engine's ring buffer
(``source.ring.latest(n)``) and analyses it with
:func:`postproc.window.analyse_window` — the same per-window analysis as
``postproc process``: speed, clip/NaN checks, whole-revolution means, the
nX phasors of the production estimator, spectra, sub-synchronous peaks,
ellipses.  What stays here is display: decimated traces, one tach-triggered
revolution and the synchronous average of the orbit, probe levels, the pacing
of the traces between DAQ blocks, and the coast-down history (Bode points,
cascade rows on the display grid of :func:`postproc.spectra.pool_bins`, the
shaft centerline normalised by :func:`postproc.centerline.centerline`, the
phase drawn by :func:`postproc.phase.display_unwrap`).  The result is
published as an immutable :class:`LiveState`; the GUI *pulls* the latest one
from a timer (:meth:`LiveModel.latest`), so no widget is ever touched from
this thread.

Everything here is SI inside; the published state carries display units in
its field names (``_um``, ``_krpm``, ``_deg``, ``_ms``) so the views only copy
arrays into curves.

The ``source`` only needs ``ring.latest(n) -> (start_index, ndarray)``,
``channels`` and ``sample_rate_hz`` (the contract of
:class:`rigdaq.engine.AcquisitionEngine`).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

import numpy as np

from postproc.centerline import centerline
from postproc.model import PLANES, PROBE_ROLES, ChannelInfo
from postproc.phase import compensate_phase_deg, display_unwrap, phasor_phase_deg
from postproc.results import ProcessOptions, WindowAnalysis
from postproc.spectra import amplitude_spectrum, pool_bins
from postproc.tach import TachSettings, pulse_train
from postproc.window import analyse_window

#: Durations the sampled traces may span (s).
TRACE_SPANS_S: tuple[float, ...] = (0.005, 0.01, 0.02, 0.05, 0.1, 0.2)
#: Orders whose phasors are computed live (1X for Bode, nX for the table).
LIVE_ORDERS: tuple[float, ...] = (1.0, 2.0, 3.0, 6.0)
#: Order lines drawn over the cascade.
CASCADE_ORDERS: tuple[float, ...] = (0.5, 1.0, 2.0, 3.0)
#: Probe voltage magnitude (V) above which a channel is flagged as near the
#: ±10 V input range of the PCI-4472 (the board clips at 10 V).
NEAR_SATURATION_V = 9.5
#: Bottom of the cascade's dB colour scale (dB re 1 µm): 0.01 µm.
CASCADE_FLOOR_DB = -40.0


class RingLike(Protocol):
    """What the live model needs from the engine's ring buffer."""

    def latest(self, n: int) -> tuple[int, np.ndarray]: ...


class LiveSource(Protocol):
    """What the live model needs from the acquisition engine."""

    ring: RingLike
    channels: Sequence[ChannelInfo]
    sample_rate_hz: float


def _frozen(a: Any) -> np.ndarray:
    """A read-only float64 array (the published state must not be mutated)."""
    arr = np.array(a, dtype=np.float64, copy=True)
    arr.setflags(write=False)
    return arr


_EMPTY = _frozen([])


def _empty() -> np.ndarray:
    return _EMPTY


@dataclass(frozen=True)
class ProbeLevel:
    """Live level of one probe channel (the Probe settings tab)."""

    role: str
    mean_v: float
    min_v: float
    max_v: float
    gap_mm: float
    position_um: float
    near_saturation: bool
    clipped: bool


@dataclass(frozen=True)
class PlaneOrbit:
    """Orbit of one plane: sampled trajectory and one triggered revolution."""

    plane: str
    x_um: np.ndarray = field(default_factory=_empty)
    y_um: np.ndarray = field(default_factory=_empty)
    rev_x_um: np.ndarray = field(default_factory=_empty)
    rev_y_um: np.ndarray = field(default_factory=_empty)
    #: synchronous average of the window's revolutions (closed curve from θ = 0)
    avg_x_um: np.ndarray = field(default_factory=_empty)
    avg_y_um: np.ndarray = field(default_factory=_empty)
    n_avg_revs: int = 0
    #: position at the tach rising edge (θ = 0) on the averaged revolution
    keyphasor_um: tuple[float, float] = (math.nan, math.nan)
    #: direction-of-travel markers: rows of (x_um, y_um, angle_deg of travel)
    arrows: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    major_um: float = math.nan
    minor_um: float = math.nan
    forward: bool | None = None


@dataclass(frozen=True)
class SubsyncPeak:
    """Largest sub-synchronous peak over the probes."""

    role: str
    peak_hz: float
    amp_um: float
    whirl_ratio: float


@dataclass(frozen=True)
class LiveHistory:
    """What accumulates during a coast-down (Bode, centerline, cascade)."""

    t_s: np.ndarray = field(default_factory=_empty)
    speed_krpm: np.ndarray = field(default_factory=_empty)
    amp1x_um: dict[str, np.ndarray] = field(default_factory=dict)
    #: compensated 1X phase for display (:func:`postproc.phase.display_unwrap`)
    phase1x_deg: dict[str, np.ndarray] = field(default_factory=dict)
    centre_um: dict[str, np.ndarray] = field(default_factory=dict)
    #: mean position shifted so the point at the highest speed is (0, 0) (docs/background/methods.md)
    centerline_um: dict[str, np.ndarray] = field(default_factory=dict)
    cascade_speed_krpm: np.ndarray = field(default_factory=_empty)
    cascade_freq_hz: np.ndarray = field(default_factory=_empty)
    #: role -> (n_speed_bins, n_freq_bins) 0-pk amplitude in µm (0 where no data yet)
    cascade_amp_um: dict[str, np.ndarray] = field(default_factory=dict)
    #: the same in dB re 1 µm, floored at :data:`CASCADE_FLOOR_DB` (for the colour scale)
    cascade_db: dict[str, np.ndarray] = field(default_factory=dict)
    cascade_step_krpm: float = 1.0
    cascade_rows: int = 0
    #: (lo, hi) of "speed_krpm", "amp1x_um", "centerline_um", "t_s"
    extents: dict[str, tuple[float, float]] = field(default_factory=dict)

    @property
    def n_points(self) -> int:
        """Number of Bode/centerline points."""
        return int(self.speed_krpm.size)


@dataclass(frozen=True)
class LiveState:
    """One immutable snapshot of everything the live views show."""

    seq: int
    end_index: int
    sample_rate_hz: float
    window_s: float
    speed_hz: float
    speed_method: str
    speed_message: str
    n_missing_pulses: int
    n_extra_pulses: int
    roles: tuple[str, ...]
    trace_t_ms: np.ndarray
    trace_um: dict[str, np.ndarray]
    trace_pulse: np.ndarray
    tach_raw_v: np.ndarray
    #: raw tach + offset (what is compared with the threshold)
    tach_shifted_v: np.ndarray
    trig_t_ms: np.ndarray
    trig_um: dict[str, np.ndarray]
    trig_pulse: np.ndarray
    freq_hz: np.ndarray
    spectrum_um: dict[str, np.ndarray]
    #: role -> order -> (0-pk amplitude µm, measured phase deg, negative = lag)
    phasors: dict[str, dict[float, tuple[float, float]]]
    #: role -> 1X phase after the tach-orientation correction (deg, negative = lag),
    #: in (−360°, 0] as in the tables
    phase1x_comp_deg: dict[str, float]
    orbits: dict[str, PlaneOrbit]
    levels: dict[str, ProbeLevel]
    subsync: SubsyncPeak | None
    history: LiveHistory
    compute_s: float
    message: str = ""
    #: end (stream index) of the sampled traces (-1: the end of the analysed window)
    trace_end_index: int = -1
    #: samples covered by the sampled traces
    trace_n: int = 0
    #: data extents (lo, hi) for the views' axis ranges, so no view scans arrays:
    #: "trace_um", "trace_t_ms", "trig_um", "trig_t_ms", "spectrum_um", "tach_v",
    #: "orbit_Front", "orbit_Rear"
    extents: dict[str, tuple[float, float]] = field(default_factory=dict)
    #: two-sided frequencies of the full spectra (Hz; negative = backward, against the rotation)
    full_freq_hz: np.ndarray = field(default_factory=_empty)
    #: plane -> full spectrum of x + iy (0-pk radius µm), :func:`postproc.fullspectrum.full_spectrum`
    full_spectrum_um: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def speed_krpm(self) -> float:
        """Speed in krpm (NaN when there is no speed)."""
        return self.speed_hz * 60.0 / 1000.0

    @property
    def t_s(self) -> float:
        """Time of the newest sample from the start of acquisition."""
        return self.end_index / self.sample_rate_hz


class _History:
    """Append-only coast-down history owned by the worker thread."""

    def __init__(self, max_speed_krpm: float, cascade_step_krpm: float, freq_hz: np.ndarray):
        self.cap = 1024
        self.n = 0
        self.t = np.empty(self.cap)
        self.speed = np.empty(self.cap)
        self.amp = {r: np.empty(self.cap) for r in PROBE_ROLES}
        self.phase = {r: np.empty(self.cap) for r in PROBE_ROLES}
        self.centre = {r: np.empty(self.cap) for r in PROBE_ROLES}
        self.step = cascade_step_krpm
        n_bins = max(1, int(math.ceil(max_speed_krpm / cascade_step_krpm)))
        self.cascade_speed = _frozen((np.arange(n_bins) + 0.5) * cascade_step_krpm)
        self.cascade_freq = _frozen(freq_hz)
        zeros = np.zeros((n_bins, freq_hz.size))
        zeros.setflags(write=False)
        floor = np.full((n_bins, freq_hz.size), CASCADE_FLOOR_DB)
        floor.setflags(write=False)
        self.cascade = {r: zeros for r in PROBE_ROLES}
        self.cascade_db = {r: floor for r in PROBE_ROLES}
        self.filled = np.zeros(n_bins, dtype=bool)
        self.last_bin = -1
        self.rows = 0
        self.snapshot_cache: LiveHistory | None = None

    def _grow(self) -> None:
        self.cap *= 2
        for name in ("t", "speed"):
            old = getattr(self, name)
            new = np.empty(self.cap)
            new[: self.n] = old[: self.n]
            setattr(self, name, new)
        for d in (self.amp, self.phase, self.centre):
            for r, old in d.items():
                new = np.empty(self.cap)
                new[: self.n] = old[: self.n]
                d[r] = new

    def add_point(
        self,
        t_s: float,
        speed_krpm: float,
        amp_um: dict[str, float],
        phase_deg: dict[str, float],
        centre_um: dict[str, float],
    ) -> None:
        if self.n == self.cap:
            self._grow()
        i = self.n
        self.t[i] = t_s
        self.speed[i] = speed_krpm
        for r in PROBE_ROLES:
            self.amp[r][i] = amp_um.get(r, math.nan)
            self.phase[r][i] = phase_deg.get(r, math.nan)
            self.centre[r][i] = centre_um.get(r, math.nan)
        self.n += 1
        self.snapshot_cache = None

    def add_cascade_row(self, speed_krpm: float, rows_um: dict[str, np.ndarray]) -> None:
        b = int(speed_krpm // self.step)
        if not 0 <= b < self.filled.size or b == self.last_bin:
            return
        # copy-on-write: published arrays stay unchanged
        for r, row in rows_um.items():
            new = self.cascade[r].copy()
            new[b] = row
            new.setflags(write=False)
            self.cascade[r] = new
            db = self.cascade_db[r].copy()
            db[b] = np.maximum(20.0 * np.log10(np.maximum(row, 1e-12)), CASCADE_FLOOR_DB)
            db.setflags(write=False)
            self.cascade_db[r] = db
        self.filled[b] = True
        self.last_bin = b
        self.rows += 1
        self.snapshot_cache = None

    def snapshot(self, roles: Sequence[str]) -> LiveHistory:
        if self.snapshot_cache is None:
            n = self.n

            def view(a: np.ndarray) -> np.ndarray:
                v = a[:n]
                v.setflags(write=False)
                return v

            speed = self.speed[:n]
            # the batch's rules: reference = highest speed after the first point, and the
            # phase drawn continuous along speed per run
            cl = centerline(speed, {r: self.centre[r][:n] for r in roles})
            self.snapshot_cache = LiveHistory(
                t_s=view(self.t),
                speed_krpm=view(self.speed),
                amp1x_um={r: view(self.amp[r]) for r in roles},
                phase1x_deg={r: _frozen(display_unwrap(self.phase[r][:n], speed)) for r in roles},
                centre_um={r: view(self.centre[r]) for r in roles},
                centerline_um={r: _frozen(cl.normalised_m[r]) for r in roles},
                cascade_speed_krpm=self.cascade_speed,
                cascade_freq_hz=self.cascade_freq,
                cascade_amp_um={r: self.cascade[r] for r in roles},
                cascade_db={r: self.cascade_db[r] for r in roles},
                cascade_step_krpm=self.step,
                cascade_rows=self.rows,
            )
            h = self.snapshot_cache
            self.snapshot_cache = replace(h, extents={
                "speed_krpm": _extent(h.speed_krpm),
                "t_s": _extent(h.t_s),
                "amp1x_um": _extent(*h.amp1x_um.values()),
                "centerline_um": _extent(*h.centerline_um.values()),
            })
        return self.snapshot_cache


class LiveModel:
    """Worker that turns the newest ring-buffer window into a :class:`LiveState`.

    Parameters
    ----------
    source
        The acquisition engine (``ring.latest``, ``channels``, ``sample_rate_hz``).
    tach
        Tach processing settings (offset, threshold, scale, hysteresis).
    period_s
        Time between computations of the worker thread.
    window_s
        Length of the analysed window (spectra, phasors, speed); the old VI
        used 0.2 s (20 000 samples at 100 kHz).
    max_speed_krpm
        Top of the cascade's speed axis.
    cascade_step_krpm
        Speed resolution of the cascade (one spectrum row per step).
    bode_step_krpm
        Speed change between two Bode/centerline points.
    spectrum_max_hz, cascade_max_hz, cascade_bin_hz
        Frequency span of the spectrum plots and of the cascade, and the width
        of the cascade's frequency bins (the largest amplitude in a bin is kept).
    trace_revs, max_trace_points
        The sampled traces span at least this many revolutions (on a 1-2-5 ms
        grid), decimated to at most this many points.
    paced_spectra
        Recompute the spectra at every display step (see :meth:`compute_once`).
    channels
        Channel map to convert the raw volts with; ``None`` = ``source.channels``.
    clock
        Monotonic clock (for tests).
    """

    def __init__(
        self,
        source: LiveSource,
        tach: TachSettings,
        *,
        period_s: float = 0.04,
        window_s: float = 0.2,
        max_speed_krpm: float = 132.0,
        cascade_step_krpm: float = 1.0,
        bode_step_krpm: float = 0.1,
        spectrum_max_hz: float = 12_500.0,
        cascade_max_hz: float = 6_000.0,
        cascade_bin_hz: float = 10.0,
        trace_revs: float = 8.0,
        max_trace_points: int = 2000,
        paced_spectra: bool = True,
        channels: Sequence[ChannelInfo] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        for name, value in (
            ("period_s", period_s),
            ("window_s", window_s),
            ("max_speed_krpm", max_speed_krpm),
            ("cascade_step_krpm", cascade_step_krpm),
            ("bode_step_krpm", bode_step_krpm),
            ("spectrum_max_hz", spectrum_max_hz),
            ("cascade_max_hz", cascade_max_hz),
            ("cascade_bin_hz", cascade_bin_hz),
        ):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"LiveModel: {name} must be > 0, got {value}")
        self._source = source
        self._tach = tach
        self._channels: tuple[ChannelInfo, ...] | None = (
            tuple(channels) if channels is not None else None
        )
        self.period_s = float(period_s)
        self.window_s = float(window_s)
        self.max_speed_krpm = float(max_speed_krpm)
        self.cascade_step_krpm = float(cascade_step_krpm)
        self.bode_step_krpm = float(bode_step_krpm)
        self.spectrum_max_hz = float(spectrum_max_hz)
        self.cascade_max_hz = float(cascade_max_hz)
        self.cascade_bin_hz = float(cascade_bin_hz)
        self.trace_revs = float(trace_revs)
        self.max_trace_points = int(max_trace_points)
        self.paced_spectra = bool(paced_spectra)
        self._clock = clock
        self._lock = threading.Lock()
        self._state: LiveState | None = None
        self._seq = 0
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._reset = threading.Event()
        self._opts: ProcessOptions | None = None
        self._history = self._new_history()
        self._last_bode_krpm = math.nan
        self._last_end = -1
        self._heavy: LiveState | None = None
        self._heavy_channels: tuple[ChannelInfo, ...] = ()
        self._arrival: tuple[int, float] | None = None
        self._rate: float | None = None
        self._block: float | None = None
        self._cursor = 0.0
        self._cursor_t: float | None = None
        self._last_cursor = -1
        self.last_error = ""
        self.n_computed = 0

    # ----------------------------------------------------------- configuration
    @property
    def tach(self) -> TachSettings:
        return self._tach

    def set_tach(self, tach: TachSettings) -> None:
        """Use new tach settings from the next computation on."""
        self._tach = tach

    def set_source(self, source: LiveSource) -> None:
        """Read from another engine from the next computation on (after a restart)."""
        self._source = source
        self._last_end = -1
        self._heavy = None
        self._arrival = self._rate = self._block = self._cursor_t = None

    def set_channels(self, channels: Sequence[ChannelInfo] | None) -> None:
        """Convert with this channel map (gains, inversion, offsets) from now on."""
        self._channels = tuple(channels) if channels is not None else None

    def reset_history(self) -> None:
        """Forget the Bode/cascade/centerline history (start of a new run)."""
        self._reset.set()

    def _new_history(self) -> _History:
        n_bins = int(math.ceil(self.cascade_max_hz / self.cascade_bin_hz))
        centres = (np.arange(n_bins) + 0.5) * self.cascade_bin_hz
        return _History(self.max_speed_krpm, self.cascade_step_krpm, centres)

    # ---------------------------------------------------------------- threading
    def start(self) -> None:
        """Start the worker thread (idempotent)."""
        if self._thread is not None and self._thread.is_alive():
            return
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="rigdaq-live", daemon=True)
        self._thread.start()

    def stop(self, timeout_s: float = 5.0) -> None:
        """Stop and join the worker thread (idempotent)."""
        self._stop.set()
        thread, self._thread = self._thread, None
        if thread is not None:
            thread.join(timeout_s)
            if thread.is_alive():
                raise RuntimeError("LiveModel: worker thread did not stop within {timeout_s} s")

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def _run(self) -> None:
        while not self._stop.is_set():
            t0 = self._clock()
            try:
                self.compute_once()
            except Exception as exc:  # keep the worker alive; the GUI shows the message
                self.last_error = f"{type(exc).__name__}: {exc}"
            self._stop.wait(max(0.0, self.period_s - (self._clock() - t0)))

    def latest(self) -> LiveState | None:
        """The newest published state (``None`` before the first)."""
        with self._lock:
            return self._state

    # -------------------------------------------------------------- computation
    def compute_once(self, *, force: bool = False) -> LiveState | None:
        """Compute one state and publish it.

        The analysis (speed, phasors, spectra, levels, history) runs when new
        samples arrived; the *sampled* traces and orbits are cut at a display
        cursor that advances smoothly at the rate the data come in, about one
        DAQ block behind the newest sample — so the traces scroll at the
        worker's rate (``1 / period_s``) instead of jumping once per block.

        Returns ``None`` (and publishes nothing) when the ring holds fewer than
        a window of samples, or nothing moved since the last call (unless
        ``force``).
        """
        t_start = self._clock()
        if self._reset.is_set():
            self._reset.clear()
            self._history = self._new_history()
            self._last_bode_krpm = math.nan
        fs = float(self._source.sample_rate_hz)
        if not (math.isfinite(fs) and fs > 0):
            return None
        n = int(round(self.window_s * fs))
        try:
            ring = self._source.ring
            ring_end = getattr(ring, "end", None)
            fresh = ring_end is None or int(ring_end) != self._last_end
            if fresh or force or self._heavy is None:
                start, block = ring.latest(n)
                block = np.asarray(block)
                if block.ndim != 2 or block.shape[1] < n:
                    return None
                end = int(start) + block.shape[1]
                fresh = end != self._last_end
        except (ValueError, LookupError, RuntimeError):
            # not started yet (EngineError), or fewer samples than a window so far
            return None
        if fresh or force or self._heavy is None:
            channels = (
                self._channels if self._channels is not None else tuple(self._source.channels)
            )
            if len(channels) != block.shape[0]:
                raise ValueError(
                    f"LiveModel: channel map has {len(channels)} channels, ring block has "
                    f"{block.shape[0]}"
                )
            self._note_arrival(end, t_start)
            self._last_end = end
            self._heavy = self._compute(block, fs, end, channels)
            self._heavy_channels = channels
            self.n_computed += 1
        cursor = self._advance_cursor(t_start, fs)
        if cursor == self._last_cursor and not (fresh or force):
            return None
        self._last_cursor = cursor
        state = self._paced(self._heavy, cursor, fs)
        self._seq += 1
        state = replace(state, seq=self._seq, compute_s=float(self._clock() - t_start))
        with self._lock:
            self._state = state
        return state

    # ------------------------------------------------------------ display cursor
    def _note_arrival(self, end: int, now: float) -> None:
        """Track the data rate (samples per second of wall time) and the block size."""
        if self._arrival is not None:
            prev_end, prev_t = self._arrival
            dt, dn = now - prev_t, end - prev_end
            if dt > 0 and dn > 0:
                rate = dn / dt
                self._rate = rate if self._rate is None else 0.7 * self._rate + 0.3 * rate
                self._block = dn if self._block is None else 0.7 * self._block + 0.3 * dn
        self._arrival = (end, now)

    def _advance_cursor(self, now: float, fs: float) -> int:
        """End index of the displayed traces (see :meth:`compute_once`)."""
        end = self._last_end
        if self._rate is None or self._block is None or self._cursor_t is None:
            cursor = float(end)
        else:
            cursor = self._cursor + self._rate * (now - self._cursor_t)
            lag = self._block  # stay about one block behind the newest sample
            cursor = min(cursor, float(end))
            if cursor < end - 3 * lag:  # fell behind (faster source, a stall): catch up
                cursor = end - lag
        self._cursor, self._cursor_t = cursor, now
        return int(cursor)

    def _paced(self, heavy: LiveState, cursor: int, fs: float) -> LiveState:
        """``heavy`` with the sampled traces, orbits (and spectra) cut to end at ``cursor``.

        The spectra of the paced window are recomputed when ``paced_spectra``
        (four FFTs, ~1 ms each at 20 000 samples), so the spectrum plots move at the
        worker's rate too; phasors, speed and history stay those of the newest block.
        """
        if cursor >= heavy.end_index or not heavy.trace_t_ms.size:
            return heavy
        n_disp = heavy.trace_n
        n_win = int(round(heavy.window_s * fs)) if self.paced_spectra else n_disp
        try:
            win = np.asarray(self._source.ring.read(cursor - n_win, n_win))
        except (ValueError, LookupError, RuntimeError):
            return heavy
        block = win[:, n_win - n_disp:]
        channels = self._heavy_channels
        stride = max(1, int(math.ceil(n_disp / self.max_trace_points)))
        trace_um: dict[str, np.ndarray] = {}
        spectrum_um: dict[str, np.ndarray] = {}
        keep = heavy.freq_hz.size
        for i, ch in enumerate(channels):
            if ch.is_probe and ch.role in heavy.levels:
                x = ch.to_displacement_m(block[i, ::stride]) * 1e6
                trace_um[ch.role] = _frozen(x - heavy.levels[ch.role].position_um)
                if self.paced_spectra and ch.role in heavy.spectrum_um:
                    # as the analysis: float32 metres, single-precision Hann spectrum
                    x = ch.to_displacement_m(win[i]).astype(np.float32)[None, :]
                    _, a = amplitude_spectrum(x, fs, precision="single")
                    spectrum_um[ch.role] = _frozen(a[0, :keep] * 1e6)
        if not spectrum_um:
            spectrum_um = heavy.spectrum_um
        tach_idx = next((i for i, ch in enumerate(channels) if ch.role == "tach"), None)
        if tach_idx is not None:
            raw = block[tach_idx].astype(np.float64)
            pulse = pulse_train(raw, self._tach)[::stride]
            raw = raw[::stride]
        else:
            raw = pulse = np.zeros(trace_um[next(iter(trace_um))].size if trace_um else 0)
        t_ms = _frozen((np.arange(0, n_disp, stride) - n_disp) / fs * 1e3)
        orbits = {
            plane: replace(orb, x_um=trace_um[PLANES[plane][0]], y_um=trace_um[PLANES[plane][1]])
            for plane, orb in heavy.orbits.items()
            if PLANES[plane][0] in trace_um and PLANES[plane][1] in trace_um
        }
        return replace(
            heavy,
            trace_end_index=int(cursor),
            extents={
                **heavy.extents,
                "trace_um": _extent(*trace_um.values(), symmetric=True),
                "trace_t_ms": _extent(t_ms),
                "spectrum_um": _extent(*spectrum_um.values()),
            },
            spectrum_um=spectrum_um,
            trace_t_ms=t_ms,
            trace_um=trace_um,
            trace_pulse=_frozen(pulse),
            tach_raw_v=_frozen(raw),
            tach_shifted_v=_frozen(raw + self._tach.offset_v),
            orbits={**heavy.orbits, **orbits},
        )

    def _options(self) -> ProcessOptions:
        """The analysis options of the live window: the batch defaults, the live orders."""
        if self._opts is None or self._opts.tach is not self._tach:
            self._opts = ProcessOptions(orders=LIVE_ORDERS, tach=self._tach, figures=False)
        return self._opts

    def analyse(self, block: np.ndarray, fs: float, channels: Sequence[ChannelInfo]
                ) -> WindowAnalysis:
        """The analysis of one window, exactly as ``postproc process`` makes it."""
        return analyse_window(block, channels, fs, self._options())

    def _compute(
        self, block: np.ndarray, fs: float, end: int, channels: Sequence[ChannelInfo]
    ) -> LiveState:
        tach = self._tach
        n = block.shape[1]
        wa = self.analyse(block, fs, channels)
        roles = wa.roles
        probes = {r: i for i, r in enumerate(roles)}
        rows = {ch.role: i for i, ch in enumerate(channels) if ch.is_probe}
        tach_idx = next((i for i, ch in enumerate(channels) if ch.role == "tach"), None)
        # display traces in float64 from the raw samples (the analysis ran on float32
        # metres; a −450 µm DC is worth 3e-5 µm of float32 rounding on a trace)
        disp_m = {r: channels[rows[r]].to_displacement_m(block[rows[r]]) for r in roles}
        messages: list[str] = []
        speed_hz = wa.speed_hz
        have_speed = math.isfinite(speed_hz) and speed_hz > 0
        edges_s = wa.edges_s
        if tach_idx is not None:
            raw_tach = block[tach_idx]
            pulse = pulse_train(raw_tach, tach)
        else:
            raw_tach = np.zeros(n)
            pulse = np.zeros(n)

        # --- sampled traces: at least ``trace_revs`` revolutions, on a 1-2-5 ms grid so
        # the time axis keeps still while the speed changes
        need_s = self.trace_revs / speed_hz if have_speed else 0.02
        span_s = next((d for d in TRACE_SPANS_S if d >= need_s), TRACE_SPANS_S[-1])
        n_disp = int(np.clip(round(span_s * fs), 2, n))
        stride = max(1, int(math.ceil(n_disp / self.max_trace_points)))
        sl = slice(n - n_disp, n, stride)
        trace_t_ms = _frozen((np.arange(n - n_disp, n, stride) - n) / fs * 1e3)
        # traces and orbits are shown about the window's mean (the average position has
        # its own views: probe levels and the centerline)
        mean_m = {r: float(disp_m[r].mean()) for r in roles}
        trace_um = {r: _frozen((disp_m[r][sl] - mean_m[r]) * 1e6) for r in roles}
        trace_pulse = _frozen(pulse[sl])
        tach_raw_v = _frozen(raw_tach[sl])

        # --- levels (probe tab)
        levels: dict[str, ProbeLevel] = {}
        for r in roles:
            ch = channels[rows[r]]
            c = wa.channels[r]
            vmean = float(block[rows[r]].mean(dtype=np.float64))
            peak = max(abs(c.raw_min), abs(c.raw_max))
            gap = float(ch.gap_m(np.array([vmean]))[0]) * 1e3 if ch.raw_units == "V" else math.nan
            levels[r] = ProbeLevel(
                role=r,
                mean_v=vmean,
                min_v=c.raw_min,
                max_v=c.raw_max,
                gap_mm=gap,
                position_um=mean_m[r] * 1e6,
                near_saturation=ch.raw_units == "V" and peak >= NEAR_SATURATION_V,
                clipped="clipped" in c.flags,
            )

        # --- spectra (the analysis's Hann spectra)
        freq_all = wa.freq_hz if wa.freq_hz is not None else np.zeros(0)
        keep = freq_all <= self.spectrum_max_hz
        freq_hz = _frozen(freq_all[keep])
        spectrum_um = {r: _frozen(wa.spectra[k][keep] * 1e6) for r, k in probes.items()}
        full_all = wa.full_freq_hz if wa.full_freq_hz is not None else np.zeros(0)
        full_keep = np.abs(full_all) <= self.spectrum_max_hz
        full_um = {p: _frozen(a[full_keep] * 1e6) for p, a in (wa.full_spectra or {}).items()}

        # --- synchronous phasors
        phasors: dict[str, dict[float, tuple[float, float]]] = {}
        comp: dict[str, float] = {}
        cplx: dict[str, complex] = {}
        for r in roles:
            c = wa.channels[r]
            p1 = c.phasors.get(1.0, complex(math.nan, math.nan))
            if not math.isfinite(p1.real):
                if have_speed and c.message:
                    messages.append(f"{r}: {c.message}")
                continue
            ph = np.array(list(c.phasors.values()), dtype=np.complex128)
            deg = phasor_phase_deg(ph).tolist()
            phasors[r] = {float(o): (abs(p) * 1e6, d)
                          for (o, p), d in zip(c.phasors.items(), deg, strict=True)
                          if math.isfinite(p.real)}
            cplx[r] = p1
            zeta = channels[rows[r]].sensor_angle_deg
            comp[r] = float(compensate_phase_deg(phasor_phase_deg(p1), zeta))
        if have_speed and not phasors and wa.message:
            messages.append(wa.message)

        # --- triggered traces (two revolutions from a tach edge) and one revolution
        trig_t_ms, trig_pulse = _EMPTY, _EMPTY
        trig_um: dict[str, np.ndarray] = {}
        orbits: dict[str, PlaneOrbit] = {}
        rev = None
        if edges_s.size >= 3:
            e0, e1, e2 = edges_s[-3], edges_s[-2], edges_s[-1]
            i0, i2 = int(math.ceil(e0 * fs)), min(int(math.floor(e2 * fs)) + 1, n)
            tstride = max(1, int(math.ceil((i2 - i0) / self.max_trace_points)))
            idx = np.arange(i0, i2, tstride)
            trig_t_ms = _frozen((idx / fs - e0) * 1e3)
            trig_um = {r: _frozen((disp_m[r][idx] - mean_m[r]) * 1e6) for r in roles}
            trig_pulse = _frozen(pulse[idx])
            j0, j1 = int(math.ceil(e1 * fs)), min(int(math.floor(e2 * fs)) + 1, n)
            rev = (e1, e2, j0, j1)
        k1 = wa.orders.index(1.0)
        ellipses = wa.ellipses
        for plane, (rx, ry) in PLANES.items():
            if rx not in disp_m or ry not in disp_m:
                continue
            mx, my = mean_m[rx], mean_m[ry]
            x_um, y_um = (disp_m[rx][sl] - mx) * 1e6, (disp_m[ry][sl] - my) * 1e6
            kwargs: dict[str, Any] = {"x_um": _frozen(x_um), "y_um": _frozen(y_um)}
            if rev is not None:
                e1, e2, j0, j1 = rev
                idx = np.arange(j0, j1)
                xs, ys = (disp_m[rx][j0:j1] - mx) * 1e6, (disp_m[ry][j0:j1] - my) * 1e6
                kx = float(np.interp(e1 * fs, idx, xs))
                ky = float(np.interp(e1 * fs, idx, ys))
                # synchronous average of the window's revolutions on the rotor angle:
                # noise and non-synchronous motion average out, the shape stays
                ax_um, n_avg = _sync_average(disp_m[rx] - mx, fs, edges_s)
                ay_um, _ = _sync_average(disp_m[ry] - my, fs, edges_s)
                ax_um, ay_um = ax_um * 1e6, ay_um * 1e6
                kwargs.update(
                    rev_x_um=_frozen(np.concatenate(([kx], xs))),
                    rev_y_um=_frozen(np.concatenate(([ky], ys))),
                    avg_x_um=_frozen(ax_um),
                    avg_y_um=_frozen(ay_um),
                    n_avg_revs=n_avg,
                    keyphasor_um=(float(ax_um[0]), float(ay_um[0])),
                    arrows=_arrows(ax_um, ay_um),
                )
            el = ellipses.get(plane)
            if el is not None and math.isfinite(el.major[k1]):
                kwargs.update(major_um=float(el.major[k1]) * 1e6,
                              minor_um=float(el.minor[k1]) * 1e6,
                              forward=bool(el.precession[k1] > 0))
            orbits[plane] = PlaneOrbit(plane=plane, **kwargs)

        # --- sub-synchronous peak: the largest over the probes
        subsync: SubsyncPeak | None = None
        for r in roles:
            c = wa.channels[r]
            if math.isfinite(c.subsync_amp_m) and (subsync is None
                                                   or c.subsync_amp_m * 1e6 > subsync.amp_um):
                subsync = SubsyncPeak(r, c.subsync_hz, c.subsync_amp_m * 1e6, c.whirl_ratio)

        # --- history: Bode point, centerline point (the whole-revolution mean), cascade row
        t_now = end / fs
        hist = self._history
        if have_speed:
            krpm = speed_hz * 0.06
            if cplx and not (abs(krpm - self._last_bode_krpm) < self.bode_step_krpm):
                hist.add_point(
                    t_now,
                    krpm,
                    {r: abs(c) * 1e6 for r, c in cplx.items()},
                    comp,
                    {r: wa.channels[r].mean_m * 1e6 for r in roles},
                )
                self._last_bode_krpm = krpm
            if int(krpm // hist.step) != hist.last_bin and wa.spectra is not None:
                pooled = pool_bins(freq_all, wa.spectra, self.cascade_bin_hz,
                                   hist.cascade_freq.size) * 1e6
                hist.add_cascade_row(krpm, {r: pooled[k] for r, k in probes.items()})

        return LiveState(
            seq=0,
            end_index=end,
            sample_rate_hz=fs,
            window_s=n / fs,
            speed_hz=speed_hz if have_speed else math.nan,
            speed_method=wa.speed_method,
            speed_message=wa.message if tach_idx is not None else "no tach channel",
            n_missing_pulses=wa.n_missing_pulses,
            n_extra_pulses=wa.n_extra_pulses,
            roles=roles,
            trace_t_ms=trace_t_ms,
            trace_um=trace_um,
            trace_pulse=trace_pulse,
            tach_raw_v=tach_raw_v,
            tach_shifted_v=_frozen(tach_raw_v + tach.offset_v),
            trig_t_ms=trig_t_ms,
            trig_um=trig_um,
            trig_pulse=trig_pulse,
            freq_hz=freq_hz,
            spectrum_um=spectrum_um,
            full_freq_hz=_frozen(full_all[full_keep]),
            full_spectrum_um=full_um,
            phasors=phasors,
            phase1x_comp_deg=comp,
            orbits=orbits,
            levels=levels,
            subsync=subsync,
            history=hist.snapshot(roles),
            compute_s=0.0,
            message="; ".join(messages),
            trace_end_index=end,
            trace_n=n_disp,
            extents={
                "trace_um": _extent(*trace_um.values(), symmetric=True),
                "trace_t_ms": _extent(trace_t_ms),
                "trig_um": _extent(*trig_um.values(), symmetric=True),
                "trig_t_ms": _extent(trig_t_ms),
                "spectrum_um": _extent(*spectrum_um.values()),
                "tach_v": _extent(tach_raw_v, tach_raw_v + tach.offset_v, trace_pulse),
                "pulse": _extent(trace_pulse, trig_pulse),
                **{
                    f"orbit_{p}": _extent(o.x_um, o.y_um, o.rev_x_um, o.rev_y_um,
                                          symmetric=True)
                    for p, o in orbits.items()
                },
            },
        )


def _extent(*arrays: np.ndarray, symmetric: bool = False) -> tuple[float, float]:
    """(min, max) over arrays (NaN ignored); ``symmetric``: (−m, m), m = max |value|."""
    vals = [a for a in arrays if a.size]
    if not vals:
        return (math.nan, math.nan)
    lo = min(float(np.nanmin(a)) for a in vals)
    hi = max(float(np.nanmax(a)) for a in vals)
    if symmetric:
        m = max(abs(lo), abs(hi))
        return (-m, m)
    return (lo, hi)


def _sync_average(
    x: np.ndarray, fs: float, edges_s: np.ndarray, m: int = 256, max_revs: int = 200
) -> tuple[np.ndarray, int]:
    """Average of the last revolutions of ``x`` resampled on the rotor angle.

    Revolution k spans tach edges ``e_k .. e_{k+1}``; each is sampled at
    ``m`` equal angle steps (linear interpolation; the angle is taken linear
    in time within one revolution).  Returns ``m + 1`` points (closed: the
    last equals the first revolution's end) and the number of revolutions.
    """
    e = edges_s[-(max_revs + 1):]
    frac = np.arange(m + 1) / m
    t = e[:-1, None] + frac[None, :] * np.diff(e)[:, None]
    vals = np.interp(t.ravel() * fs, np.arange(x.size), x).reshape(t.shape)
    return vals.mean(axis=0), int(t.shape[0])


def _arrows(x: np.ndarray, y: np.ndarray, fractions: Sequence[float] = (0.2, 0.45, 0.7)) -> np.ndarray:
    """Direction-of-travel markers along one revolution: rows (x, y, angle_deg)."""
    m = x.size
    if m < 4:
        return np.zeros((0, 3))
    rows = []
    for f in fractions:
        i = int(f * (m - 1))
        j = min(i + max(1, m // 50), m - 1)
        rows.append((x[i], y[i], math.degrees(math.atan2(y[j] - y[i], x[j] - x[i]))))
    out = np.array(rows, dtype=np.float64)
    out.setflags(write=False)
    return out

