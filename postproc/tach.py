"""Tachometer signal: pulse train, sub-sample rising edges, speed.

The old LabVIEW VI turned the raw once-per-revolution tach voltage into a
pulse train ``pulse = Scale · [(raw + Offset) > Threshold]`` and took the
speed from the pulse period above 20 Hz ("pulse" method) or from the largest
FFT peak of the tach below 20 Hz ("tone" method); it crashed near standstill.
This module keeps those semantics and adds what order-analysis toolkits do:

* **hysteresis** (a Schmitt trigger): the pulse goes high when
  ``raw + offset_v`` rises above ``threshold_v`` (exactly the old rule, so the
  rising edge, which defines the phase reference, is where it always was) and
  low only when it falls below ``threshold_v - hysteresis_v``;
* a **minimum pulse width**: high pulses shorter than ``min_pulse_s`` are
  dropped (noise spikes) and low gaps shorter than it are bridged (a noisy
  dip inside a pulse), so noise cannot double-trigger;
* **sub-sample rising edges**: the threshold crossing is located on a
  band-limited (16-tap windowed-sinc) reconstruction of the edge, solved by
  Newton steps from a cubic and a linear estimate;
* detection of **missing** pulses (an interval ≈ 2, 3, … × the local period)
  and **extra** pulses (an interval much shorter than the period), with the
  cleaned edges numbered by revolution so estimators can bridge a missing one;
* a clear **no-speed** result (``speed_hz = nan``, ``method = "none"`` and a
  message) for standstill, a stuck tach or an empty window -- never an
  exception for a valid but empty signal.

Times are measured from the first sample of the window: sample ``i`` is at
``t = i / fs``.

Examples
--------
>>> import numpy as np
>>> fs = 100_000.0
>>> t = np.arange(20_000) / fs
>>> raw = np.where((t * 500.0) % 1.0 < 0.15, 0.0, -4.78)   # 500 Hz, 15 % duty
>>> est = estimate_speed(raw, fs, TachSettings())
>>> est.method, round(est.speed_hz, 3)
('pulse', 500.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from postproc._kernels.tach import (
    EDGE_HALF_TAPS,
    edge_refine,
    edge_start,
    interval_median,
    offset_count_nan,
    pulse_fit,
    trigger_rises,
)

__all__ = [
    "IRREGULAR_FRACTION",
    "PULSE_MIN_HZ",
    "TachSettings",
    "TachEdges",
    "SpeedEstimate",
    "pulse_train",
    "find_edges",
    "estimate_speed",
]

PULSE_MIN_HZ = 20.0
"""Below this speed the tone method is used (as in the old VI)."""

INPUT_SPAN_V = 20.0
"""Span of the DAQ input (±10 V): a hysteresis band this wide could never release."""

IRREGULAR_FRACTION = 0.2
"""More missing + extra pulses than this fraction of the revolutions: unusable tach."""

_EXTRA_FRACTION = 0.5
"""An edge closer than this fraction of the local period to the previous kept
edge cannot be a revolution: it is an extra pulse."""

_TONE_MIN_CYCLES = 2.0
"""The tone method needs at least this many tach cycles in the window."""

_TONE_MIN_SNR = 10.0
"""The tone peak must exceed the median spectrum level by this factor (20 dB)."""


@dataclass(frozen=True)
class TachSettings:
    """How the raw tach voltage becomes a pulse train (the VI's Tachometer tab).

    Parameters
    ----------
    offset_v
        Added to the raw signal so the untriggered level is about 0 V.
    threshold_v
        The pulse is high when ``raw + offset_v`` rises above this.
    scale
        Amplitude of the re-created pulse train (the VI required ≥ 2).
    hysteresis_v
        The pulse returns low only when ``raw + offset_v`` falls below
        ``threshold_v - hysteresis_v``; 0 gives the old single-threshold rule.
        ``0 <= hysteresis_v < 20`` (the ±10 V input span).
    min_pulse_s
        High pulses shorter than this are noise and are dropped; low gaps
        shorter than this inside a pulse are bridged.  ``0 <= min_pulse_s < 1``.

    Examples
    --------
    >>> TachSettings(scale=1.0)
    Traceback (most recent call last):
    ...
    ValueError: TachSettings.scale must be >= 2 (the VI's minimum), got 1.0
    """

    offset_v: float = 4.8
    threshold_v: float = 1.5
    scale: float = 5.0
    hysteresis_v: float = 0.3
    min_pulse_s: float = 20e-6

    def __post_init__(self) -> None:
        for name in ("offset_v", "threshold_v", "scale", "hysteresis_v", "min_pulse_s"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float | np.floating):
                raise ValueError(f"TachSettings.{name} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"TachSettings.{name} must be finite, got {value}")
        if self.scale < 2.0:
            raise ValueError(f"TachSettings.scale must be >= 2 (the VI's minimum), got {self.scale}")
        if not 0.0 <= self.hysteresis_v < INPUT_SPAN_V:
            raise ValueError(
                f"TachSettings.hysteresis_v must be >= 0 and < {INPUT_SPAN_V} V "
                f"(the ±10 V input span), got {self.hysteresis_v}"
            )
        if not 0.0 <= self.min_pulse_s < 1.0:
            raise ValueError(
                f"TachSettings.min_pulse_s must be >= 0 and < 1 s, got {self.min_pulse_s}"
            )

    @classmethod
    def for_pulse_train(cls, scale: float = 5.0) -> TachSettings:
        """Settings for a tach already stored as a 0/``scale`` pulse train (legacy files).

        Examples
        --------
        >>> TachSettings.for_pulse_train(5.0).threshold_v
        2.5
        """
        return cls(offset_v=0.0, threshold_v=scale / 2.0, scale=max(scale, 2.0),
                   hysteresis_v=0.0, min_pulse_s=0.0)


@dataclass(frozen=True)
class TachEdges:
    """Rising edges of the tach in one window.

    Attributes
    ----------
    times_s
        Cleaned rising-edge times (extra pulses removed), sub-sample, in
        seconds from the first sample of the window.
    revs
        Revolution number of each cleaned edge (first edge = 0); a missing
        pulse shows as a step of 2 so ``times_s`` vs ``revs`` stays a smooth
        curve.
    n_missing
        Number of missing pulses (revolutions without an edge) between the
        first and the last edge.
    n_extra
        Number of detected edges rejected as extra pulses.
    stuck
        True when the pulse train never changed state in the window (tach
        stuck high or low, or rotor at standstill); no edges then.
    raw_times_s
        Every detected rising edge before cleaning.
    period_s
        Median revolution period from the cleaned edges (nan with < 2 edges).
    message
        Human-readable note on anything unusual ("" when all is well).
    """

    times_s: np.ndarray
    revs: np.ndarray
    n_missing: int = 0
    n_extra: int = 0
    stuck: bool = False
    raw_times_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    period_s: float = math.nan
    message: str = ""

    @property
    def n_edges(self) -> int:
        """Number of cleaned edges."""
        return int(self.times_s.size)

    @property
    def n_revs(self) -> int:
        """Whole revolutions between the first and the last cleaned edge."""
        return int(self.revs[-1] - self.revs[0]) if self.revs.size else 0

    @property
    def irregular(self) -> bool:
        """True when more than 20 % of the revolutions had a missing or extra pulse.

        Such a tach (a noisy or misadjusted trigger, a damaged target) gives
        no trustworthy revolution count; speed and phase are not computed.
        """
        return (self.n_missing + self.n_extra) > IRREGULAR_FRACTION * max(self.n_revs, 1)


@dataclass(frozen=True)
class SpeedEstimate:
    """Rotor speed in one window.

    Attributes
    ----------
    speed_hz
        Mean speed in the window (``nan`` = no speed).  Pulse method: whole
        revolutions between the first and last edge divided by the time
        between them (1 / mean period), i.e. the speed near the window centre.
    method
        ``"pulse"``, ``"tone"`` or ``"none"``.
    speed_change_hz
        Speed at the last edge minus speed at the first edge, from a
        quadratic fit of edge time vs revolution number (``nan`` unless the
        pulse method with >= 3 edges was used).
    edges
        The edges the estimate came from.
    message
        Why there is no speed, or what was unusual ("" when all is well).
    """

    speed_hz: float
    method: str
    speed_change_hz: float
    edges: TachEdges
    message: str = ""

    @property
    def speed_rpm(self) -> float:
        """Speed in rev/min."""
        return self.speed_hz * 60.0

    @property
    def speed_krpm(self) -> float:
        """Speed in 1000 rev/min."""
        return self.speed_hz * 0.06

    @property
    def ok(self) -> bool:
        """True when a speed was found."""
        return math.isfinite(self.speed_hz)


# --------------------------------------------------------------------------- helpers


def _check_raw_fs(raw: np.ndarray, fs: float | None = None, *, convert: bool = True) -> np.ndarray:
    """``raw`` as a 1-D array (float64 unless ``convert=False`` and it is already a float array)."""
    arr = np.asarray(raw)
    if convert or arr.dtype.kind != "f":
        arr = np.asarray(arr, dtype=np.float64)
    if arr.ndim != 1:
        raise ValueError(f"tach signal raw must be 1-D, got shape {arr.shape}")
    if fs is not None and not (math.isfinite(fs) and fs > 0):
        raise ValueError(f"sample rate fs must be > 0 and finite, got {fs}")
    return arr


def _schmitt_state(y: np.ndarray, threshold: float, hysteresis: float) -> np.ndarray:
    """Boolean Schmitt-trigger state of ``y`` (vectorised; NaN samples hold the state)."""
    hi = y > threshold
    lo = y <= threshold - hysteresis
    if hysteresis == 0.0 and not np.isnan(y).any():
        return hi
    event = hi | lo
    idx = np.where(event, np.arange(y.size), -1)
    np.maximum.accumulate(idx, out=idx)
    state = np.zeros(y.size, dtype=bool)
    known = idx >= 0
    state[known] = hi[idx[known]]
    return state


def _runs(state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and stop indices of the high runs of ``state``."""
    d = np.diff(state.view(np.int8))
    starts = np.flatnonzero(d == 1) + 1
    stops = np.flatnonzero(d == -1) + 1
    if state.size and state[0]:
        starts = np.concatenate(([0], starts))
    if state.size and state[-1]:
        stops = np.concatenate((stops, [state.size]))
    return starts, stops


def _clean_state(state: np.ndarray, min_samples: float) -> np.ndarray:
    """Drop high runs shorter than ``min_samples`` and bridge shorter low gaps.

    Runs touching the window boundary are truncated and are kept as they are.
    """
    if min_samples <= 0 or state.size == 0:
        return state
    starts, stops = _runs(state)
    n = state.size
    interior = (starts > 0) & (stops < n)
    short = interior & ((stops - starts) < min_samples)
    if short.any():
        state = state.copy()
        for a, b in zip(starts[short], stops[short], strict=True):
            state[a:b] = False
        starts, stops = starts[~short], stops[~short]
    if starts.size > 1:
        gaps = starts[1:] - stops[:-1]
        bridge = gaps < min_samples
        if bridge.any():
            state = state.copy()
            for a, b in zip(stops[:-1][bridge], starts[1:][bridge], strict=True):
                state[a:b] = True
    return state


def _subsample_crossings(y: np.ndarray, k: np.ndarray, threshold: float) -> np.ndarray:
    """Fractional sample positions of the threshold crossings just before samples ``k``.

    ``y[k-1] <= threshold < y[k]``; the result ``s`` is measured from sample
    ``k-1``.  Three stages, each used where the previous one is valid:

    1. linear interpolation between ``y[k-1]`` and ``y[k]``;
    2. Newton steps on the 4-point Lagrange cubic through ``y[k-2] … y[k+1]``;
    3. Newton steps on a 16-tap Hann-windowed sinc interpolant (weights
       normalised to sum 1), i.e. band-limited reconstruction of the edge.
       On a Gaussian-smoothed edge of 10 µs σ sampled at 100 kHz (26 µs
       rise) it locates a crossing at 31 % of the swing within 0.02 µs
       (linear interpolation: 0.7 µs, cubic: 0.24 µs).  It is skipped on a
       straight edge (a linear ramp through the 4 samples around the
       crossing: second differences < 2 % of the step), where stage 2 is
       exact and the ramp's corners would only bias a reconstruction.

    Where taps are missing (window boundary) or NaN, or an iteration leaves
    the sample interval, the previous stage is kept.
    """
    kk = k.astype(np.int64)
    thr = float(threshold)
    # compiled kernels (postproc._kernels.tach)
    return edge_refine(y, kk, edge_start(y, kk, thr), thr, EDGE_HALF_TAPS)


def _clean_edges(times: np.ndarray) -> tuple[np.ndarray, np.ndarray, int, int, float]:
    """Reject extra pulses and number the revolutions (missing pulses bridged).

    Returns ``(times, revs, n_missing, n_extra, median_period)``.
    """
    if times.size < 2:
        return times, np.arange(times.size, dtype=np.int64), 0, 0, math.nan
    period, regular = interval_median(times, 0.3)
    if period <= 0:
        return times[:1], np.zeros(1, dtype=np.int64), 0, times.size - 1, math.nan
    if regular:
        # Fast path: nothing missing, nothing extra.
        return times, np.arange(times.size, dtype=np.int64), 0, 0, float(period)
    intervals = np.diff(times)
    if intervals.size >= 2 and np.all(intervals > 0):
        step = intervals[1:] / intervals[:-1]
        if np.all((step > 1.0 - _CHIRP_STEP) & (step < 1.0 + _CHIRP_STEP)):
            # a fast speed change (a spin-up from rest: 30 -> 150 Hz in one window):
            # every interval within 30 % of its neighbours, so nothing is missing or
            # extra -- a missing pulse doubles one interval, an extra one splits an
            # interval into parts of which at least one is < 0.59 of it
            return times, np.arange(times.size, dtype=np.int64), 0, 0, float(period)
    ratio = intervals / period
    # Robust period: median of intervals that look like single revolutions.
    single = (ratio > 0.7) & (ratio < 1.3)
    if single.sum() >= 2:
        period = float(np.median(intervals[single]))
    kept_t = [float(times[0])]
    kept_r = [0]
    recent: list[float] = []
    n_extra = 0
    i = 1
    n = times.size
    while i < n:
        local = float(np.median(recent[-8:])) if len(recent) >= 3 else period
        last = kept_t[-1]
        # edges too close to the last kept one cannot be a revolution: extra
        while i < n and times[i] - last < _EXTRA_FRACTION * local:
            n_extra += 1
            i += 1
        if i == n:
            break
        step = max(int(round((times[i] - last) / local)), 1)
        # every edge within half a period of the predicted time is a rival;
        # keep the one nearest the prediction
        j = i
        while j < n and times[j] - last < (step + 0.5) * local:
            j += 1
        cand = times[i:j]
        best = int(np.argmin(np.abs(cand - last - step * local)))
        n_extra += cand.size - 1
        chosen = float(cand[best])
        i = j
        kept_t.append(chosen)
        kept_r.append(kept_r[-1] + step)
        recent.append((chosen - last) / step)
    t_out = np.asarray(kept_t)
    r_out = np.asarray(kept_r, dtype=np.int64)
    t_out, r_out, n_dropped = _drop_misfits(t_out, r_out)
    n_extra += n_dropped
    n_missing = int(r_out[-1] - r_out[0] - (r_out.size - 1))
    if r_out.size >= 2:
        period = float(np.median(np.diff(t_out) / np.diff(r_out)))
    return t_out, r_out, n_missing, n_extra, period


_CHIRP_STEP = 0.3
"""Consecutive intervals within this fraction of each other: a smooth (if fast) speed change."""

_MISFIT_REV = 0.15
"""A kept edge further than this (revolutions) from the smooth fit of the others is extra."""


def _drop_misfits(t: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Second pass after the greedy cleaning: drop edges off the smooth time-vs-revolution curve.

    The greedy pass has to trust the first edge; if that one is an extra
    pulse (e.g. a double pulse just at the window start), it sits a fraction
    of a revolution off the curve ``t(k)`` through the others.  Up to three
    times, the worst edge is dropped while it lies more than 0.15 rev from a
    quadratic fit of the remaining edges (fitted without it).
    """
    dropped = 0
    for _ in range(3):
        if t.size < 5:
            break
        k = r.astype(np.float64)
        kc = (k - k.mean()) / max(k[-1] - k[0], 1.0)
        vander = np.stack((np.ones_like(kc), kc, kc * kc), axis=1)
        c = np.linalg.lstsq(vander, t, rcond=None)[0]
        period = max(float(np.median(np.diff(t) / np.diff(k))), 1e-300)
        res = np.abs(t - vander @ c) / period
        worst = int(np.argmax(res))
        if res[worst] <= _MISFIT_REV:
            break
        others = np.ones(t.size, dtype=bool)
        others[worst] = False
        c2 = np.linalg.lstsq(vander[others], t[others], rcond=None)[0]
        if abs(t[worst] - vander[worst] @ c2) / period <= _MISFIT_REV:
            break
        t, r = t[others], r[others]
        r = r - r[0]
        dropped += 1
    return t, r, dropped


# --------------------------------------------------------------------------- public API


def pulse_train(raw: np.ndarray, settings: TachSettings, fs: float | None = None) -> np.ndarray:
    """Re-create the VI's pulse train ``Scale · [(raw + Offset) > Threshold]``.

    With ``settings.hysteresis_v > 0`` the pulse stays high until
    ``raw + offset_v`` falls below ``threshold_v - hysteresis_v``.  When the
    sample rate ``fs`` is given, pulses and gaps shorter than
    ``settings.min_pulse_s`` are removed as well (see :func:`find_edges`).

    Parameters
    ----------
    raw
        Raw tach samples (V), 1-D.
    settings
        Offset, threshold, scale, hysteresis and minimum pulse width.
    fs
        Sample rate in Hz; needed only for the minimum pulse width.

    Returns
    -------
    ndarray
        ``scale`` where the pulse is high, 0 elsewhere (float64).

    Examples
    --------
    The worked example of the VI's manual (docs/postproc-process.md, "Methods"): raw 0.0 V
    triggered / −4.78 V untriggered, Offset +4.8 V, Threshold 1.5 V, Scale 5.

    >>> import numpy as np
    >>> s = TachSettings(offset_v=4.8, threshold_v=1.5, scale=5.0, hysteresis_v=0.0)
    >>> pulse_train(np.array([0.0, -4.78, 0.0]), s).tolist()
    [5.0, 0.0, 5.0]
    """
    y = _check_raw_fs(raw, fs) + settings.offset_v
    state = _schmitt_state(y, settings.threshold_v, settings.hysteresis_v)
    if fs is not None:
        state = _clean_state(state, settings.min_pulse_s * fs)
    return state * float(settings.scale)


def find_edges(raw: np.ndarray, fs: float, settings: TachSettings) -> TachEdges:
    """Rising edges of the tach with sub-sample accuracy, cleaned of extra pulses.

    Parameters
    ----------
    raw
        Raw tach samples (V), 1-D.  NaN samples hold the trigger state.
    fs
        Sample rate in Hz.
    settings
        Pulse-train settings.

    Returns
    -------
    TachEdges
        ``times_s`` from the first sample of the window (``t = index / fs``).

    Examples
    --------
    >>> import numpy as np
    >>> fs = 100_000.0
    >>> t = np.arange(2_000) / fs
    >>> raw = np.where((t * 1000.0 - 0.2503) % 1.0 < 0.15, 0.0, -4.78)
    >>> e = find_edges(raw, fs, TachSettings())
    >>> e.n_edges, e.n_missing, e.n_extra
    (20, 0, 0)
    """
    # float64 from here on (a float32 recording's samples are exact in float64)
    arr = _check_raw_fs(raw, fs, convert=False)
    y = np.empty(arr.size)
    n_nan = offset_count_nan(arr, float(settings.offset_v), y)   # compiled: one pass
    empty = np.zeros(0)
    if y.size < 2:
        return TachEdges(empty, np.zeros(0, dtype=np.int64), stuck=False, raw_times_s=empty,
                         message=f"window too short ({y.size} samples) for tach edges")
    # Schmitt trigger + minimum pulse width + rising edges in one compiled
    # pass (the same rules as pulse_train's)
    rises, n_runs, first_high, stop0 = trigger_rises(
        y, float(settings.threshold_v), float(settings.hysteresis_v),
        float(settings.min_pulse_s * fs))
    if rises.size == 0:
        changed = n_runs > 1 or (n_runs == 1 and not (first_high and stop0 == y.size))
        if not changed:
            level = "high" if n_runs else "low"
            msg = (f"no tach transitions in the window (tach stuck {level}, "
                   "or rotor at standstill)")
            return TachEdges(empty, np.zeros(0, dtype=np.int64), stuck=True,
                             raw_times_s=empty, message=msg)
        return TachEdges(empty, np.zeros(0, dtype=np.int64), stuck=False, raw_times_s=empty,
                         message="no rising tach edge in the window")
    frac = _subsample_crossings(y, rises, settings.threshold_v)
    raw_times = (rises - 1 + frac) / fs
    times, revs, n_missing, n_extra, period = _clean_edges(raw_times)
    notes = []
    if n_missing:
        notes.append(f"{n_missing} missing tach pulse(s)")
    if n_extra:
        notes.append(f"{n_extra} extra tach pulse(s) rejected")
    if n_nan:
        notes.append(f"{n_nan} NaN tach samples")
    return TachEdges(times, revs, n_missing=n_missing, n_extra=n_extra, stuck=False,
                     raw_times_s=raw_times, period_s=period, message="; ".join(notes))


def _pulse_speed(edges: TachEdges) -> tuple[float, float]:
    """Mean speed and speed change across the window from cleaned edges (compiled:
    :func:`postproc._kernels.tach.pulse_fit`)."""
    speed, change = pulse_fit(edges.times_s, edges.revs)
    return float(speed), float(change)


def _tone_speed(raw: np.ndarray, fs: float) -> tuple[float, str]:
    """Frequency of the largest FFT peak of the tach (Hann, 8× zero padding, parabolic)."""
    y = np.asarray(raw, dtype=np.float64)
    finite = np.isfinite(y)
    if finite.sum() < 8:
        return math.nan, "too few finite tach samples for the tone method"
    y = np.where(finite, y, np.mean(y[finite]))
    y = y - y.mean()
    n = y.size
    duration = n / fs
    w = np.hanning(n)
    nfft = 1 << int(math.ceil(math.log2(8 * n)))
    spec = np.abs(np.fft.rfft(y * w, nfft))
    freq = np.fft.rfftfreq(nfft, 1.0 / fs)
    lo = _TONE_MIN_CYCLES / duration
    band = freq >= lo
    if not band.any() or not np.any(spec[band] > 0):
        return math.nan, "tach signal is flat: no tone"
    idx = int(np.flatnonzero(band)[np.argmax(spec[band])])
    if not (0 < idx < spec.size - 1 and spec[idx - 1] < spec[idx] > spec[idx + 1]):
        # the maximum sits on the edge of the band: the tail of the window's
        # low-frequency lobe (less than two cycles in the window), not a tone
        return math.nan, f"no tone peak above {lo:.1f} Hz in the tach spectrum"
    noise = float(np.median(spec[band]))
    if spec[idx] < _TONE_MIN_SNR * max(noise, 1e-300):
        return math.nan, "no clear tone in the tach spectrum"
    if 0 < idx < spec.size - 1:
        a, b, c = np.log(spec[idx - 1 : idx + 2] + 1e-300)
        denom = a - 2 * b + c
        delta = 0.5 * (a - c) / denom if denom != 0 else 0.0
    else:
        delta = 0.0
    f = (idx + float(np.clip(delta, -0.5, 0.5))) * fs / nfft
    if f < lo:
        return math.nan, f"tone at {f:.2f} Hz is below {lo:.1f} Hz ({_TONE_MIN_CYCLES:g} cycles)"
    return float(f), ""


def estimate_speed(raw: np.ndarray, fs: float, settings: TachSettings) -> SpeedEstimate:
    """Rotor speed in a window of tach samples.

    Above 20 Hz the speed is 1 / (mean pulse period) from the sub-sample
    edges ("pulse"); below 20 Hz, or with fewer than two edges, it is the
    frequency of the largest FFT component of the raw tach ("tone", Hann
    window, 8× zero padding and parabolic interpolation of the peak; at least
    two cycles in the window and a peak 20 dB above the median spectrum
    level are required, and the tone must agree with the edges: within
    ``[(n-1)/T, (n+1)/T]`` for ``n`` edges in a window of ``T`` seconds, and
    within 5 % of the pulse speed when there are two edges or more -- the
    largest peak is otherwise a harmonic or the window's low-frequency lobe).
    When neither works -- standstill, stuck tach, empty window -- the result
    is ``speed_hz = nan``, ``method = "none"`` with a message.  If the tone
    method fails below 20 Hz but there are at least two edges, the pulse
    speed is returned (with a message saying so).

    Parameters
    ----------
    raw
        Raw tach samples (V), 1-D.
    fs
        Sample rate in Hz.
    settings
        Pulse-train settings.

    Returns
    -------
    SpeedEstimate

    Examples
    --------
    >>> import numpy as np
    >>> estimate_speed(np.full(20_000, -4.78), 100_000.0, TachSettings()).method
    'none'
    """
    arr = _check_raw_fs(raw, fs, convert=False)   # float32 stays float32 (find_edges converts)
    edges = find_edges(arr, fs, settings)
    speed = change = math.nan
    if edges.irregular:
        return SpeedEstimate(math.nan, "none", math.nan, edges,
                             f"no speed: tach edges irregular ({edges.n_missing} missing, "
                             f"{edges.n_extra} extra in {edges.n_revs} revolutions)")
    if edges.n_edges >= 2:
        speed, change = _pulse_speed(edges)
        if speed >= PULSE_MIN_HZ:
            return SpeedEstimate(speed, "pulse", change, edges, edges.message)
    if arr.size < 8:
        return SpeedEstimate(math.nan, "none", math.nan, edges,
                             f"no speed: window too short ({arr.size} samples)")
    if edges.stuck and edges.n_edges == 0:
        return SpeedEstimate(math.nan, "none", math.nan, edges, f"no speed: {edges.message}")
    tone, why = _tone_speed(arr, fs)
    if math.isfinite(tone):
        # n rising edges in a window of length T mean (n-1)/T <= f < (n+1)/T;
        # a tone outside that is the window's low-frequency lobe or noise
        n_raw = edges.raw_times_s.size
        duration = arr.size / fs
        f_lo, f_hi = 0.95 * (n_raw - 1) / duration, (n_raw + 1) / duration
        if not f_lo <= tone <= f_hi:
            why = (f"tone at {tone:.2f} Hz disagrees with {n_raw} tach edge(s) in "
                   f"{duration:g} s")
            tone = math.nan
        elif math.isfinite(speed) and abs(tone / speed - 1.0) > 0.05:
            # e.g. a harmonic when the fundamental has < 2 cycles in the window
            why = f"tone at {tone:.2f} Hz disagrees with the pulse period ({speed:.2f} Hz)"
            tone = math.nan
    if math.isfinite(tone):
        return SpeedEstimate(tone, "tone", math.nan, edges, edges.message)
    if math.isfinite(speed):
        msg = f"pulse method below {PULSE_MIN_HZ:g} Hz (tone method: {why})"
        return SpeedEstimate(speed, "pulse", change, edges, msg)
    reason = edges.message or why
    return SpeedEstimate(math.nan, "none", math.nan, edges, f"no speed: {reason}; {why}"
                         if edges.message else f"no speed: {why}")
