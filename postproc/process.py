"""The batch driver: plan windows over a recording, read them, analyse each, build the result.

One recording is processed window by window, streaming: samples are read in
blocks of about a second (one h5py read per channel, float32 as stored), so
memory does not grow with the recording; each window goes through
:func:`postproc.window.analyse_window`, its spectra straight to
``spectra.h5`` and each plane's full spectrum (two-sided, ``|f| <=``
:data:`FULL_SPECTRUM_MAX_FRACTION` · fs) to ``fullspectra.h5`` (same layout,
one dataset per plane, negative frequencies = backward whirl).  After the
last window: statuses, the centerline normalisation, the coast-down fit,
the sub-synchronous onset/end speeds and, when asked, baseline subtraction or slow-roll compensation.

Windows (``--windows``): ``auto`` uses the stored snapshots when they cover at
least half of the stored samples (timed saving, legacy files, simulator
sweeps), else consecutive, non-overlapping windows of ``window_s`` through
every gap-free stretch (a window never spans a recorded gap; a trailing part
shorter than a window is not processed).  ``every_rpm`` keeps only windows
whose speed differs by at least that much from the last kept one (speed is
measured first, from the tach only, so skipped windows cost little).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from postproc.baseline import run_direction, slow_roll_phasor, subtract_by_direction
from postproc.centerline import centerline
from postproc.coastdown import fit_coastdown, no_fit
from postproc.model import PLANES
from postproc.recording import Recording
from postproc.results import (
    PhasorCorrection,
    ProcessOptions,
    ProcessResult,
    WindowAnalysis,
    failed_window,
    finalise_status,
)
from postproc.spectra import CascadeWriter, whirl_events
from postproc.tach import TachEdges, TachSettings
from postproc.window import analyse_window, speed_of

__all__ = ["FULL_SPECTRUM_MAX_FRACTION", "Window", "BlockReader", "plan_windows",
           "process_recording", "tach_settings_for"]

FULL_SPECTRUM_MAX_FRACTION = 0.25
"""``fullspectra.h5`` keeps ``|f| <= 0.25·fs`` (beyond the 6X of any speed the
0.45·fs estimator limit allows at 2X, and half the file of the whole spectrum)."""


@dataclass(frozen=True)
class Window:
    """One planned window: ``[start, stop)`` stored samples (``snapshot`` -1: continuous)."""

    index: int
    start: int
    stop: int
    label: str
    snapshot: int


def plan_windows(rec: Recording, options: ProcessOptions) -> tuple[str, list[Window]]:
    """The windows to process and the rule used (``"snapshots"`` or ``"continuous"``)."""
    snaps = rec.snapshots
    covered = sum(s.n_samples for s in snaps)
    mode = options.windows
    if mode == "auto":
        mode = "snapshots" if snaps and covered >= 0.5 * max(rec.n_samples, 1) else "continuous"
    if mode == "snapshots":
        return mode, [Window(i, s.start, s.stop, s.label, i) for i, s in enumerate(snaps)]
    n = max(int(round(options.window_s * rec.sample_rate_hz)), 2)
    bounds = [0] + sorted(g.index for g in rec.gaps if 0 < g.index < rec.n_samples) + [rec.n_samples]
    out: list[Window] = []
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        for s in range(a, b - n + 1, n):
            out.append(Window(len(out), s, s + n, "", -1))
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


class BlockReader:
    """Windows served from blocks of about a second read at once (``Recording.read_block``).

    One h5py read per channel per block (float32, as stored) of the probes
    and the tach only; a window is a view into the block.  Memory: one
    block (~2 MB for 5 channels at 100 kS/s), whatever the recording's length.
    """

    BLOCK_S = 1.0

    def __init__(self, rec: Recording, window_samples: int) -> None:
        self.rec = rec
        self.channels = tuple(c for c in rec.channels if c.is_probe or c.role == "tach")
        self.names = [c.name for c in self.channels]
        per = max(int(self.BLOCK_S * rec.sample_rate_hz) // window_samples, 1)
        self.block = per * window_samples
        self.b0 = self.b1 = 0
        self.raw = np.zeros((len(self.names), 0), dtype=np.float32)

    def window(self, win: Window) -> tuple[np.ndarray, float, int]:
        """(raw samples ``(len(channels), n)``, time of the first sample, gaps inside)."""
        rec = self.rec
        if not (self.b0 <= win.start and win.stop <= self.b1):
            stop = max(win.stop, min(win.start + self.block, rec.n_samples))
            self.raw = rec.read_block(win.start, stop, np.float32, self.names)
            self.b0, self.b1 = win.start, stop
        raw = self.raw[:, win.start - self.b0:win.stop - self.b0]
        t0 = float(rec.time_at(win.start)) if rec.gaps else win.start / rec.sample_rate_hz
        n_gaps = sum(1 for g in rec.gaps if win.start < g.index < win.stop)
        return raw, t0, n_gaps


def _orbit_window(pick: tuple[WindowAnalysis, np.ndarray, TachEdges | None] | None, fs: float
                  ) -> dict | None:
    """The orbit plot's data of a window kept as ``(window, its probes_m, its edges)``."""
    if pick is None:
        return None
    w, probes_m, edges = pick
    return {
        "index": w.index, "time_s": w.time_s, "speed_hz": w.speed_hz, "fs": fs,
        "probes_m": {r: probes_m[k].astype(np.float64) for k, r in enumerate(w.roles)},
        "edges_s": np.zeros(0) if edges is None else np.asarray(edges.times_s),
        "phasors": {r: dict(c.phasors) for r, c in w.channels.items()},
    }


def _peak_1x(w: WindowAnalysis) -> float:
    """Largest 1X amplitude over the clean probes of a window with samples (0: none)."""
    if w.probes_m is None or w.flags or 1.0 not in w.orders:
        return 0.0
    amps = [abs(c.phasors[1.0]) for c in w.channels.values() if not c.flags]
    amps = [a for a in amps if math.isfinite(a)]
    return max(amps, default=0.0)


def process_recording(
    rec: Recording,
    out_dir: str | Path | None,
    options: ProcessOptions | None = None,
    *,
    baseline: ProcessResult | None = None,
    progress: Callable[[int, int], None] | None = None,
    source: str = "",
) -> ProcessResult:
    """Process one open recording (and write ``spectra.h5`` into ``out_dir``).

    Parameters
    ----------
    rec
        An open recording.
    out_dir
        Folder for ``spectra.h5``; ``None`` = no spectra file (a baseline run).
    options
        Processing options (defaults if ``None``).
    baseline
        A processed baseline to subtract (fills ``result.baseline``).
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
    fs = rec.sample_rate_hz
    win_opts = replace(options, tach=tach_settings_for(rec, options))
    result = ProcessResult(
        source=source or str(rec.path), recording_path=str(rec.path),
        sample_rate_hz=fs, duration_s=rec.duration_s,
        metadata=rec.metadata.to_dict(), device=rec.device, rec_source=rec.source, mode=mode,
        options=options, roles=roles, zeta_deg=zeta, windows=[],
        channels=[c.to_dict() for c in rec.channels],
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
    reader = BlockReader(rec, max(int(round(options.window_s * fs)), 2))
    tach_row = next((i for i, c in enumerate(reader.channels) if c.role == "tach"), None)
    writer: CascadeWriter | None = None
    # One frequency grid for the cascade: that of the longest window. Shorter
    # windows (a simulated sweep keeps a fixed number of revolutions, so its
    # snapshots shorten as the speed rises) are interpolated onto it; a Hann
    # 0-pk peak keeps its height, only its width follows the window's resolution.
    n_longest = max((w.stop - w.start for w in plan), default=0)
    grid = np.fft.rfftfreq(max(n_longest, 2), 1.0 / fs)
    full_grid = np.fft.fftshift(np.fft.fftfreq(max(n_longest, 2), 1.0 / fs))
    kept = np.flatnonzero(np.abs(full_grid) <= FULL_SPECTRUM_MAX_FRACTION * fs)
    full_keep = slice(int(kept[0]), int(kept[-1]) + 1)   # |f| <= limit: one run of the ascending grid
    n_full = full_grid.size
    full_grid = full_grid[full_keep]
    full_max_hz = FULL_SPECTRUM_MAX_FRACTION * fs   # the windows' full spectra: only that far
    full_writer: CascadeWriter | None = None
    planes = tuple(pl for pl, (rx, ry) in PLANES.items() if rx in roles and ry in roles)
    last_kept_rpm = math.nan
    peak_amp = 0.0
    # the fastest clean window and the one of largest 1X, kept with their samples and
    # converted for the orbit plots once, after the loop (a coast-down replaces the
    # largest-1X window dozens of times)
    orbit_pick = peak_pick = None
    try:
        for k, win in enumerate(plan):
            try:
                raw, t0, n_gaps = reader.window(win)
                speed = None
                if options.every_rpm > 0 and mode == "continuous" and tach_row is not None:
                    speed = speed_of(raw[tach_row], reader.channels[tach_row].raw_units, fs,
                                     win_opts.tach)
                    s_rpm = speed[0].speed_rpm
                    if (math.isfinite(s_rpm) and math.isfinite(last_kept_rpm)
                            and abs(s_rpm - last_kept_rpm) < options.every_rpm):
                        continue
                    if math.isfinite(s_rpm):
                        last_kept_rpm = s_rpm
                w = analyse_window(raw, reader.channels, fs, win_opts, t0_s=t0, n_gaps=n_gaps,
                                   speed=speed, full_max_hz=full_max_hz)
                w.index, w.start, w.stop, w.label = win.index, win.start, win.stop, win.label
                if w.spectra is not None and out_dir is not None:
                    if writer is None:
                        writer = CascadeWriter(Path(out_dir) / "spectra.h5", grid, roles,
                                               window="hann", sample_rate_hz=fs,
                                               expected_rows=len(plan) - k)
                    amp = w.spectra
                    rows = {r: amp[j] for j, r in enumerate(w.roles)}
                    if w.freq_hz.size != grid.size:
                        rows = {r: np.interp(grid, w.freq_hz, a, right=np.nan).astype(np.float32)
                                for r, a in rows.items()}
                    writer.append(w.index, w.time_s, w.speed_hz, rows)
                if w.full_spectra and out_dir is not None:
                    if full_writer is None:
                        full_writer = CascadeWriter(Path(out_dir) / "fullspectra.h5", full_grid,
                                                    planes, window="hann",
                                                    sample_rate_hz=fs,
                                                    expected_rows=len(plan) - k)
                    if w.full_freq_hz.size == n_full:
                        frows = {p: a[full_keep] for p, a in w.full_spectra.items()}
                    else:
                        frows = {p: np.interp(full_grid, w.full_freq_hz, a, left=np.nan,
                                              right=np.nan).astype(np.float32)
                                 for p, a in w.full_spectra.items()}
                    full_writer.append(w.index, w.time_s, w.speed_hz, frows)
            except Exception as err:  # noqa: BLE001 - one bad window must not stop the batch
                kind = "read_error" if isinstance(err, OSError | KeyError) else "error"
                w = failed_window(options.orders, roles, kind, f"{type(err).__name__}: {err}")
                w.index, w.start, w.stop, w.label = win.index, win.start, win.stop, win.label
            result.windows.append(w)
            if (k > 0 and not w.flags and math.isfinite(w.speed_hz) and w.probes_m is not None
                    and not any(c.flags for c in w.channels.values())
                    and (orbit_pick is None or w.speed_hz > orbit_pick[0].speed_hz)):
                orbit_pick = (w, w.probes_m, w.edges)
            a1 = _peak_1x(w)
            if a1 > peak_amp:
                peak_amp, peak_pick = a1, (w, w.probes_m, w.edges)
            w.edges = w.probes_m = w.spectra = w.freq_hz = None
            w.full_spectra = w.full_freq_hz = None
            if progress is not None:
                progress(k + 1, len(plan))
    finally:
        if writer is not None:
            writer.close()
        if full_writer is not None:
            full_writer.close()
    result.orbit_window = _orbit_window(orbit_pick, fs)
    result.peak_window = _orbit_window(peak_pick, fs)
    finalise_status(result.windows, mode)
    statuses = {w.status for w in result.windows}
    if statuses and statuses <= {"failed", "skipped"} and "failed" in statuses:
        why = next(w for w in result.windows if w.status == "failed")
        result.errors.append(
            f"no window could be analysed (e.g. window {why.index}: "
            f"{', '.join(why.flags) or 'failed'})")
    speeds = result.speed_hz
    if result.windows:
        result.centerline = centerline(
            speeds, {r: np.array([w.channels[r].mean_m for w in result.windows]) for r in roles})
        times = result.time_s
        unknown = sum(1 for g in rec.gaps if g.lost_samples < 0)
        # across a gap of unknown length (old VI files without usable file times) the
        # time between windows is unknown, so there is no decay to fit
        result.coastdown = fit_coastdown(times, speeds) if not unknown else no_fit(
            f"{unknown} gap(s) of unknown length in the recording: no time base across them, "
            "so no coast-down time constant can be fitted")
        thr_m = options.subsync_threshold_um * 1e-6
        for r in roles:
            result.whirl[r] = whirl_events(times, speeds * 60.0, result.subsync(r)[1], thr_m)
    if baseline is not None:
        result.baseline_requested = True
        apply_baseline(result, baseline)
    if options.slow_roll_rpm is not None:
        apply_slow_roll(result)
    result.elapsed_s = time.perf_counter() - t_start
    return result


def _direction(windows: Sequence[WindowAnalysis]) -> np.ndarray:
    return run_direction(np.array([w.speed_hz for w in windows]),
                         np.array([w.speed_change_hz for w in windows]))


def apply_baseline(result: ProcessResult, baseline: ProcessResult) -> None:
    """Vector-subtract the baseline's phasors from every window (``result.baseline``)."""
    note = ""
    if not math.isclose(result.sample_rate_hz, baseline.sample_rate_hz, rel_tol=1e-6):
        note = (f"test {result.sample_rate_hz:g} Hz, baseline {baseline.sample_rate_hz:g} Hz")
        result.warnings.append(f"baseline_rate: {note} (phasors compared anyway; see docs)")
    t_dir, b_dir = _direction(result.windows), _direction(baseline.windows)
    corr = PhasorCorrection({}, rate_note=note)
    for role in result.roles:
        if role not in baseline.roles:
            result.errors += [f"baseline has no {role} {o:g}X results" for o in result.options.orders]
            continue
        cols, corr.match[role] = [], {}
        for o in result.options.orders:
            if o not in baseline.options.orders:
                result.errors.append(f"baseline has no {role} {o:g}X results")
                cols.append(np.full(len(result.windows), np.nan + 0j))
                continue
            diff, m = subtract_by_direction(
                result.speed_hz, t_dir, result.phasors(role, o), baseline.speed_hz, b_dir,
                baseline.phasors(role, o), tolerance_rpm=result.options.tolerance_rpm,
                method=result.options.pairing)
            cols.append(diff)
            corr.match[role][o] = m
        corr.phasors[role] = np.stack(cols, axis=1).reshape(len(result.windows), -1)
    result.baseline = corr


def apply_slow_roll(result: ProcessResult) -> None:
    """Subtract the mean phasor of the slow-roll speed band from every window."""
    lo, hi = result.options.slow_roll_rpm  # type: ignore[misc]
    corr = PhasorCorrection({})
    speeds = result.speed_hz
    for role in result.roles:
        cols, corr.reference[role] = [], {}
        for o in result.options.orders:
            p = result.phasors(role, o)
            sr, n = slow_roll_phasor(speeds, p, (lo / 60.0, hi / 60.0))
            if n == 0:
                result.errors.append(
                    f"slow roll: no valid {role} {o:g}X point between {lo:.0f} and {hi:.0f} rpm")
            cols.append(p - sr)
            corr.reference[role][o] = (sr, n)
        corr.phasors[role] = np.stack(cols, axis=1).reshape(len(result.windows), -1)
    result.slow_roll = corr
