"""One window's analysis: the single per-window path of the batch and the live view.

:func:`analyse_window` takes a block of samples as stored or acquired (one
row per channel, volts from a DAQ or metres from the simulator/legacy
import) with its channel map, and returns a
:class:`~postproc.results.WindowAnalysis`:

1. **Tach** (:func:`postproc.tach.estimate_speed`): speed, its change across
   the window, sub-sample edges.  A legacy pulse train (units ``"1"``) uses
   :meth:`~postproc.tach.TachSettings.for_pulse_train`.
2. **Per probe**: clipping check on the raw volts (any sample with
   ``|v| >= options.clip_v``, default :data:`postproc.model.CLIP_LEVEL_V`),
   NaN check, the mean position over the whole revolutions between the first
   and last tach edge (a fractional revolution biases the mean by up to
   A/(π·revs) of the 1X amplitude A) -- the centerline point.
3. **nX phasors** of every probe that passed those checks in one fit
   (:func:`postproc.sync.sync_phasors_multi`, the default estimator;
   ``method="thesis"``: :func:`postproc.sync.sync_response_multi`).
4. **Spectra** (Hann, single precision, one call for all probes) and the
   largest sub-synchronous peak of each (:func:`postproc.spectra.subsync_peaks`,
   band clear of the 1X smeared by the speed change).
5. **Full spectrum** of each plane with both probes (x + iy,
   :func:`postproc.fullspectrum.full_from_rfft`) and its largest
   sub-synchronous peak with the whirl direction
   (:func:`postproc.fullspectrum.whirl_peak`; positive frequencies are
   forward, with the rotation).
6. **Phase uncertainty** of every phasor (:func:`phase_uncertainty`): the
   estimator's noise spread from the noise floor of the spectrum around the
   order, and the tach quantisation when the tach is digital (edges at whole
   samples, :func:`tach_is_digital`).
7. **Ellipses** of every order per plane (:attr:`WindowAnalysis.ellipses
   <postproc.results.WindowAnalysis.ellipses>`, :func:`postproc.orbit.ellipse`,
   from the phasors on access; the batch tables compute every window's at once).

``postproc process`` calls it for every window of a recording and the live
view (:class:`rigdaq.live.LiveModel`) for the newest window of the ring
buffer, so what the GUI shows during a coast-down is what the batch writes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from postproc._kernels.block import level_span, probe_pass
from postproc._kernels.spectra import band_medians
from postproc.fullspectrum import full_from_rfft, whirl_peak
from postproc.model import PLANES, PROBE_ROLES, ChannelInfo
from postproc.results import (
    NAN_PHASOR,
    ChannelAnalysis,
    PlaneWhirl,
    ProcessOptions,
    WindowAnalysis,
)
from postproc.spectra import single_rows_spectrum, subsync_peaks
from postproc.sync import sync_phasors_multi, sync_response_multi
from postproc.tach import SpeedEstimate, TachSettings, estimate_speed

__all__ = ["ChannelMap", "NOISE_TO_PHASE", "analyse_window", "channel_map", "noise_floor",
           "phase_uncertainty", "speed_of", "tach_is_digital"]

NOISE_TO_PHASE = 1.0 / math.sqrt(3.0 * math.log(2.0))
"""Phase standard deviation (rad) per unit of (noise floor / amplitude).

For a tone of amplitude A in white noise σ over N samples the Cramér–Rao
bound on the phase is ``σ/A · sqrt(2/N)``.  The median bin of a Hann
amplitude spectrum (0-pk scaling) of that noise is ``σ · sqrt(6 ln 2 / N)``
(Rayleigh-distributed bins), so ``std φ = NOISE_TO_PHASE · median / A``
whatever N."""


class ChannelMap:
    """Where the probes and the tach sit in a block, and how to convert them (cached per map).

    Attributes
    ----------
    roles
        Probe roles analysed, in :data:`postproc.model.PROBE_ROLES` order.
    probe_rows, tach_row
        Block rows of those probes and of the tach (``None``: no tach).
    scale, offset
        Per probe: metres = raw · scale + offset.
    volts
        Per probe: stored in volts (the clipping check applies).
    tach_units
        Stored units of the tach row.
    """

    def __init__(self, channels: Sequence[ChannelInfo], probes: Sequence[str] | None) -> None:
        by_role: dict[str, int] = {}
        for i, ch in enumerate(channels):   # the last channel of a role wins
            if ch.role in PROBE_ROLES or ch.role == "tach":
                by_role[ch.role] = i
        self.roles = tuple(r for r in PROBE_ROLES if r in by_role
                           and (probes is None or r in probes))
        self.probe_rows = np.array([by_role[r] for r in self.roles], dtype=np.intp)
        self.tach_row = by_role.get("tach")
        chans = [channels[i] for i in self.probe_rows]
        bad = [c.name for c in chans if c.raw_units not in ("V", "m")]
        if bad:
            raise ValueError(f"probe channel(s) {bad}: stored units must be 'V' or 'm' to "
                             "convert to metres")
        self.scale = np.array([1.0 / c.volts_per_m if c.raw_units == "V" else 1.0 for c in chans])
        self.offset = np.array([c.dc_offset_m for c in chans])
        self.scale_list = self.scale.tolist()
        self.offset_list = self.offset.tolist()
        self.volts = np.array([c.raw_units == "V" for c in chans], dtype=bool)
        self.tach_units = channels[self.tach_row].raw_units if self.tach_row is not None else ""
        self.contiguous = bool(self.probe_rows.size) and bool(
            np.all(np.diff(self.probe_rows) == 1))


_MAPS: dict[tuple[Any, ...], ChannelMap] = {}
_LAST: list[tuple[Any, Any, Any]] = [(None, None, None)]
"""(channels object, probes, map) of the last call: one tuple, swapped atomically."""


def channel_map(channels: Sequence[ChannelInfo], probes: Sequence[str] | None = None) -> ChannelMap:
    """The :class:`ChannelMap` of ``channels`` (cached: a recording or a live source has one)."""
    last_channels, last_probes, last_map = _LAST[0]
    if last_channels is channels and last_probes is probes:
        return last_map
    key = (tuple(channels), None if probes is None else tuple(probes))
    hit = _MAPS.get(key)
    if hit is None:
        if len(_MAPS) > 16:
            _MAPS.clear()
        hit = _MAPS[key] = ChannelMap(channels, probes)
    _LAST[0] = (channels, probes, hit)
    return hit


def speed_of(tach: np.ndarray | None, tach_units: str, fs: float, settings: TachSettings
             ) -> tuple[SpeedEstimate | None, list[str], str]:
    """Speed of one window from its tach samples: (estimate or None, flags, message).

    Flags: ``no_tach_channel``, ``no_speed``, ``stuck_tach`` (failures) and
    ``missing_pulses`` (the edge cleaner bridged missing/extra pulses).
    """
    if tach is None:
        return None, ["no_tach_channel"], "recording has no tach channel"
    if tach_units == "1":
        peak = float(np.nanmax(tach)) if np.isfinite(tach).any() else 0.0
        settings = TachSettings.for_pulse_train(max(peak, 2.0))
    est = estimate_speed(tach, fs, settings)
    flags: list[str] = []
    if not est.ok:
        flags.append("stuck_tach" if est.edges.stuck else "no_speed")
    if est.edges.n_missing or est.edges.n_extra:
        flags.append("missing_pulses")
    return est, flags, est.message


def tach_is_digital(tach: np.ndarray, n_edges: int) -> bool:
    """True when the tach is a two-level pulse train sampled without its transitions.

    A 0/5 V digital tach (the old files' pulse train, a TTL keyphasor) has
    (almost) no sample between its levels, so an edge cannot be placed inside
    a sample: fewer samples between 10 % and 90 % of the swing than half the
    edges.  An analogue pulse with a sampled rise has one or more per edge.
    """
    if tach.size == 0 or n_edges < 1:
        return False
    x = np.ascontiguousarray(tach, dtype=tach.dtype if tach.dtype.kind == "f" else np.float64)
    lo, hi, mid = level_span(x, 0.1)   # compiled: two passes
    swing = hi - lo
    if not (math.isfinite(swing) and swing > 0):
        return False
    return mid < 0.5 * n_edges


def noise_floor(freq_hz: np.ndarray, amp: np.ndarray, speed_hz: float, orders: Sequence[float],
                speed_change_hz: float = 0.0) -> np.ndarray:
    """Median Hann amplitude near each order, ``(rows, len(orders))`` (units of ``amp``).

    The bins within ``±max(0.25·f, 40 bins)`` of ``n·f`` except the order's own
    line (±4 bins plus the sweep of the speed change); the median ignores the
    few other lines in the band.  NaN where fewer than 8 bins remain.
    """
    rows = amp.shape[0]
    out = np.full((rows, len(orders)), np.nan)
    if not (math.isfinite(speed_hz) and speed_hz > 0) or freq_hz.size < 16:
        return out
    df = float(freq_hz[1] - freq_hz[0])
    sweep = abs(speed_change_hz) if math.isfinite(speed_change_hz) else 0.0
    for j, o in enumerate(orders):
        fc = o * speed_hz
        half = max(0.25 * speed_hz, 40 * df)
        near = 4 * df + o * sweep
        k0 = max(int((fc - half) / df), 1)
        k1 = min(int((fc + half) / df) + 1, freq_hz.size)
        band_medians(freq_hz, amp, k0, k1, fc, near, out[:, j])   # compiled (>= 8 bins)
    return out


def phase_uncertainty(amp_m: np.ndarray, noise_m: np.ndarray, orders: Sequence[float],
                      speed_hz: float, fs: float, digital_tach: bool) -> np.ndarray:
    """Standard uncertainty (rad) of each phase: estimator noise and tach quantisation.

    ``sqrt(u_noise² + u_tach²)`` with ``u_noise = NOISE_TO_PHASE · noise / amp``
    (:data:`NOISE_TO_PHASE`, ``noise`` from :func:`noise_floor`) and, for a
    digital tach, ``u_tach = 2π·n·f/fs / √12``: every edge sits up to one
    sample late, and at a whole number of samples per revolution all edges of
    a window share that offset, so it does not average out (uniform over one
    sample).  ``amp_m`` and ``noise_m`` are ``(rows, len(orders))``.
    """
    ords = np.asarray(orders, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        u_noise = NOISE_TO_PHASE * noise_m / amp_m
    u_tach = (2.0 * np.pi * ords * speed_hz / fs / math.sqrt(12.0)) if digital_tach \
        else np.zeros_like(ords)
    return np.hypot(u_noise, u_tach[None, :])


def analyse_window(
    block: np.ndarray,
    channels: Sequence[ChannelInfo],
    fs: float,
    options: ProcessOptions,
    *,
    t0_s: float = 0.0,
    n_gaps: int = 0,
    speed: tuple[SpeedEstimate | None, list[str], str] | None = None,
    full_max_hz: float | None = None,
) -> WindowAnalysis:
    """Analyse one window of samples (see the module notes).

    Parameters
    ----------
    block
        ``(len(channels), n)`` samples as stored (float32 or float64; volts or
        metres per channel, see :class:`postproc.model.ChannelInfo`).
    channels
        The channel of each row.
    fs
        Sample rate, Hz.
    options
        Orders, method, probes, ``min_revs``, ``clip_v``, tach settings
        (``None`` = defaults), sub-synchronous band.
    t0_s
        Time of the first sample from the recording start (for ``time_s``).
    n_gaps
        Recorded gaps inside the window (> 0: ``gap_in_window``, no phasors).
    speed
        The tach result if already computed (:func:`speed_of`; the batch's
        ``--every-rpm`` thinning measures speed first).
    full_max_hz
        Compute the full spectra only up to ``|f| = full_max_hz`` (and at
        least over the whirl-peak search band), NaN beyond: the batch stores
        no more.  ``None``: the whole spectrum.

    Returns
    -------
    WindowAnalysis
        With ``probes_m`` (the probes in metres, float32, rows in ``roles``
        order), ``edges``, ``freq_hz`` and ``spectra`` attached.
    """
    if block.ndim != 2 or block.shape[0] != len(channels):
        raise ValueError(f"block has shape {block.shape}, expected ({len(channels)}, n) "
                         "(one row per channel)")
    cmap = channel_map(channels, options.probes)
    n = block.shape[1]
    tach = options.tach if options.tach is not None else TachSettings()
    if speed is None:
        speed = speed_of(block[cmap.tach_row] if cmap.tach_row is not None else None,
                         cmap.tach_units, fs, tach)
    est, flags, message = speed
    flags = list(flags)
    sp = est.speed_hz if est is not None else math.nan
    change = est.speed_change_hz if est is not None else math.nan
    edges = est.edges if est is not None else None
    n_revs = edges.n_revs if edges is not None else 0
    if n_gaps:
        flags.append("gap_in_window")
        message = "; ".join(filter(None, [message, f"{n_gaps} recorded gap(s) inside"]))
    can_sync = est is not None and est.ok and not n_gaps
    need = options.revs_required
    if can_sync and n_revs < need:
        flags.append("too_few_revs")
        message = "; ".join(filter(None, [message, f"{n_revs} revolution(s) < {need}"]))
        can_sync = False

    roles = cmap.roles
    k_roles = len(roles)
    stack, nan_rows, fit_rows, chans = _probe_checks(block, cmap, edges, fs, options, can_sync)
    if fit_rows:
        _fit(stack, fit_rows, roles, chans, fs, edges, options)

    freq = amp = None
    digital = False
    if edges is not None and cmap.tach_row is not None:
        digital = cmap.tach_units == "1" or tach_is_digital(block[cmap.tach_row], edges.n_edges)
    full_freq = None
    full: dict[str, np.ndarray] = {}
    whirl: dict[str, PlaneWhirl] = {}
    if k_roles:
        spec_in = stack
        any_nan = bool(nan_rows.any())
        if any_nan:
            spec_in = stack.copy()
            spec_in[nan_rows] = 0.0
        freq, amp, rows_rfft = single_rows_spectrum(spec_in, fs, window="hann")
        if any_nan:
            amp[nan_rows] = np.nan
        peaks = subsync_peaks(freq, amp, sp, min_ratio=options.subsync_band[0],
                              max_ratio=options.subsync_band[1], speed_change_hz=change).tolist()
        for k, role in enumerate(roles):
            if not nan_rows[k]:
                c = chans[role]
                c.subsync_hz, c.subsync_amp_m, c.whirl_ratio = peaks[k]
        if fit_rows:
            _phase_unc(freq, amp, chans, roles, fit_rows, sp, change, fs, digital, options.orders)
        full_freq, full, whirl = _full_spectra(rows_rfft, n, roles, nan_rows, fs, sp, change,
                                               options, full_max_hz)
    return WindowAnalysis(
        time_s=t0_s + 0.5 * n / fs, speed_hz=sp, speed_change_hz=change,
        speed_method=est.method if est is not None else "none", n_revs=n_revs, flags=flags,
        message=message, channels=chans, orders=options.orders,
        n_missing_pulses=int(edges.n_missing) if edges is not None else 0,
        n_extra_pulses=int(edges.n_extra) if edges is not None else 0,
        start=0, stop=n, edges=edges, probes_m=stack, freq_hz=freq, spectra=amp,
        whirl=whirl, tach_digital=digital, full_freq_hz=full_freq, full_spectra=full,
    )


def _probe_checks(block: np.ndarray, cmap: ChannelMap, edges: Any, fs: float,
                  options: ProcessOptions, can_sync: bool
                  ) -> tuple[np.ndarray, np.ndarray, list[int], dict[str, ChannelAnalysis]]:
    """The probes in metres and each one's checks: ``(stack, nan_rows, fit_rows, channels)``.

    ``stack`` holds the probes in metres (float32, rows in ``cmap.roles``
    order); a probe with NaN samples is flagged ``nan_samples``, one touching
    the ±``clip_v`` rail ``clipped``; the mean over the whole revolutions
    between the first and last edge is the centerline point.  ``fit_rows``
    are the rows that passed, when the window can be fitted at all.
    """
    n = block.shape[1]
    roles = cmap.roles
    k_roles = len(roles)
    raw = block[cmap.probe_rows[0]:cmap.probe_rows[-1] + 1] if cmap.contiguous else block[cmap.probe_rows]
    stack = np.empty((k_roles, n), dtype=np.float32)
    i0 = i1 = 0
    if edges is not None and edges.n_edges >= 2:
        i0 = int(math.ceil(edges.times_s[0] * fs))
        i1 = int(math.ceil(edges.times_s[-1] * fs))
    res = np.empty((k_roles, 3))
    for k in range(k_roles):   # compiled, row by row (a row of a block is contiguous)
        probe_pass(raw[k], cmap.scale_list[k], cmap.offset_list[k], i0, i1, stack[k], res, k)
    sums = res.tolist()   # per row: sum, sum over whole revolutions, NaN samples
    his = raw.max(axis=1).tolist() if k_roles else []
    los = raw.min(axis=1).tolist() if k_roles else []
    nan_rows = np.zeros(k_roles, dtype=bool)
    fit_rows: list[int] = []
    clip = options.clip_v
    chans: dict[str, ChannelAnalysis] = {}
    for k, role in enumerate(roles):
        cflags: list[str] = []
        cmsg = ""
        tot, part, n_nan = sums[k]
        lo, hi = los[k], his[k]
        mean = tot / n
        if not math.isfinite(mean):
            cflags.append("nan_samples")
            cmsg = f"{int(n_nan)} NaN sample(s)"
            nan_rows[k] = True
            mean = math.nan
        elif i1 - i0 >= 2:
            mean = part / (i1 - i0)
        if cmap.volts[k] and (hi >= clip or lo <= -clip):
            n_clip = int(np.count_nonzero(np.abs(raw[k]) >= clip))
            cflags.append("clipped")
            cmsg = "; ".join(filter(None, [cmsg, f"{n_clip} sample(s) at the ±{clip:g} V rail"]))
            mean = math.nan  # a clipped signal's mean is not the rotor position
        if can_sync and not cflags:
            fit_rows.append(k)
        chans[role] = ChannelAnalysis(role, dict.fromkeys(options.orders, NAN_PHASOR), cflags, mean,
                                      message=cmsg, raw_min=lo, raw_max=hi)
    return stack, nan_rows, fit_rows, chans


def _phase_unc(freq: np.ndarray, amp: np.ndarray, chans: dict[str, ChannelAnalysis],
               roles: tuple[str, ...], fit_rows: list[int], speed_hz: float, change_hz: float,
               fs: float, digital: bool, orders: tuple[float, ...]) -> None:
    """``phase_unc`` of the fitted probes (:func:`noise_floor`, :func:`phase_uncertainty`)."""
    noise = noise_floor(freq, amp, speed_hz, orders, change_hz)
    amps = np.abs(np.array([[chans[r].phasors[o] for o in orders] for r in roles],
                           dtype=np.complex128))
    unc = phase_uncertainty(amps, noise, orders, speed_hz, fs, digital).tolist()
    for k in fit_rows:
        chans[roles[k]].phase_unc = {o: u for o, u in zip(orders, unc[k], strict=True)
                                     if math.isfinite(u)}


def _full_spectra(rows_rfft: np.ndarray, n: int, roles: tuple[str, ...], nan_rows: np.ndarray,
                  fs: float, speed_hz: float, change_hz: float, options: ProcessOptions,
                  max_hz: float | None = None
                  ) -> tuple[np.ndarray | None, dict[str, np.ndarray], dict[str, PlaneWhirl]]:
    """Each plane's full spectrum (float32 amplitudes) and sub-synchronous peak.

    Built from the probes' one-sided transforms the window's spectra already took
    (:func:`postproc.fullspectrum.full_from_rfft`), not from a second transform;
    with ``max_hz``, up to two bins past ``|f| = max_hz`` (a spectrum interpolated
    onto another grid finds its neighbours) and 8 bins past the whirl search band
    (the search reads its band and the bins around the peak).
    """
    freq = None
    full: dict[str, np.ndarray] = {}
    whirl: dict[str, PlaneWhirl] = {}
    if n < 8:
        return freq, full, whirl
    if max_hz is not None:
        max_hz += 2 * fs / n
        if math.isfinite(speed_hz):
            max_hz = max(max_hz, options.subsync_band[1] * speed_hz + 8 * fs / n)
    for plane, (rx, ry) in PLANES.items():
        if rx not in roles or ry not in roles:
            continue
        ix, iy = roles.index(rx), roles.index(ry)
        if nan_rows[ix] or nan_rows[iy]:
            continue
        spec = full_from_rfft(rows_rfft[ix], rows_rfft[iy], n, fs, max_hz=max_hz)
        freq = spec.freq_hz
        full[plane] = spec.amp.astype(np.float32, copy=False)
        pk = whirl_peak(spec, speed_hz, min_ratio=options.subsync_band[0],
                        max_ratio=options.subsync_band[1],
                        speed_change_hz=change_hz if math.isfinite(change_hz) else 0.0)
        whirl[plane] = PlaneWhirl(pk.freq_hz, pk.forward_amp, pk.backward_amp, pk.direction)
    return freq, full, whirl


def _fit(stack: np.ndarray, rows: list[int], roles: tuple[str, ...],
         chans: dict[str, ChannelAnalysis], fs: float, edges: Any, options: ProcessOptions) -> None:
    """nX phasors of the probes ``rows`` of ``stack`` into ``chans`` (one fit for all)."""
    sel = stack if len(rows) == len(roles) else stack[rows]
    if options.method == "default":
        multi = sync_phasors_multi(sel, fs, edges, orders=options.orders)
        for j, k in enumerate(rows):
            c = chans[roles[k]]
            if multi.ok[j]:
                c.phasors = dict(zip(options.orders, multi.phasors[j].tolist(), strict=True))
            else:
                c.flags.append("sync_failed")
                c.message = multi.row_messages[j] or multi.message
        return
    results = sync_response_multi(sel, fs, edges, orders=options.orders, method=options.method,
                                  thesis_variant=options.thesis_variant)  # type: ignore[arg-type]
    for k, res in zip(rows, results, strict=True):
        c = chans[roles[k]]
        if res.ok:
            c.phasors = {o: res.phasors[o].complex for o in options.orders}
        else:
            c.flags.append("sync_failed")
            c.message = res.message
