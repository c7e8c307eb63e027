"""Amplitude spectra, cascade/waterfall data, sub-synchronous whirl (docs/postproc-process.md, "Methods").

Window and amplitude correction
-------------------------------
:func:`amplitude_spectrum` removes the mean (the mean position is the
centerline's business and its leakage would swamp low bins), multiplies by the
window ``w`` and scales the one-sided FFT magnitude by ``2 / Σw`` (``1 / Σw``
at DC and Nyquist).  A sinusoid of amplitude A whose frequency falls exactly
on a bin therefore reads A (0-peak, in the units of the input) for every
window.  Between bins the reading is low by the window's scallop loss:
up to 15 % for ``"hann"`` (the default: narrow main lobe, −31 dB first
side lobe, fast side-lobe decay — the right choice for a cascade), below
0.1 % for ``"flattop"``, up to 36 % for ``"rect"``.
:func:`interpolate_peak` recovers the true frequency and amplitude of a
tone from a Hann spectrum exactly (ratio of the two largest bins, the
closed-form Hann kernel), which :func:`subsync_peaks` uses.

Cascade vs waterfall
--------------------
Both are the same stack of per-snapshot spectra; a *cascade* is plotted
against rotor **speed**, a *waterfall* against **time** (the source insists
on the distinction).  :class:`CascadeWriter` streams the rows into an HDF5
file (``spectra.h5``) so memory does not grow with the recording.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import scipy.fft

from postproc._kernels.block import window_rows
from postproc._kernels.spectra import hann_peaks, spectrum_finish

Window = Literal["hann", "flattop", "rect"]
_WINDOWS: tuple[str, ...] = ("hann", "flattop", "rect")

_window_cache: dict[tuple[str, int], np.ndarray] = {}


def _hann(n: int) -> np.ndarray:
    """The periodic Hann window, computed exactly as ``scipy.signal.get_window("hann", n)``.

    The same operations in the same order (a cosine sum over ``n + 1`` points
    from −π to π, the last dropped), so the values are bit-identical (tested)
    without importing ``scipy.signal`` (about a second of every command's start).
    """
    if n <= 1:
        return np.ones(n)   # scipy's length guard
    fac = np.linspace(-np.pi, np.pi, n + 1)
    w = np.zeros(n + 1)
    for k, a in enumerate((0.5, 0.5)):
        w += a * np.cos(k * fac)
    return w[:-1]


def window_values(name: str, n: int) -> np.ndarray:
    """The window ``name`` (``"hann"``, ``"flattop"``, ``"rect"``) of ``n`` samples, periodic.

    Cached per (name, n) and shared: do not modify it.
    """
    return _window(name, n)


def _window(name: str, n: int) -> np.ndarray:
    if name not in _WINDOWS:
        raise ValueError(f"window {name!r} is not one of {_WINDOWS}")
    key = (name, n)
    w = _window_cache.get(key)
    if w is None:
        if name == "rect":
            w = np.ones(n)
        elif name == "hann":
            w = _hann(n)
        else:
            import scipy.signal  # ~1 s to import: only for the windows that need it

            w = scipy.signal.get_window(name, n, fftbins=True)
        if len(_window_cache) > 16:
            _window_cache.clear()
        _window_cache[key] = w
    return w


_wspec_cache: dict[tuple[str, int], tuple[np.ndarray, np.ndarray]] = {}


def _window_spectrum(name: str, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Bins where FFT(window) is not negligible (< 1e-12 of its peak) and its values."""
    key = (name, n)
    hit = _wspec_cache.get(key)
    if hit is None:
        ws = scipy.fft.rfft(_window(name, n))
        k = np.flatnonzero(np.abs(ws) > 1e-12 * np.abs(ws).max())
        hit = (k, ws[k])
        if len(_wspec_cache) > 16:
            _wspec_cache.clear()
        _wspec_cache[key] = hit
    return hit


@functools.lru_cache(maxsize=16)
def _single_window(name: str, n: int) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
    """float32 window, its amplitude gain ``2 / Σw``, and its non-zero spectrum bins (complex64)."""
    w = _window(name, n)
    wk, wspec = _window_spectrum(name, n)
    return w.astype(np.float32), 2.0 / float(w.sum()), wk, wspec.astype(np.complex64)


_NO_MEANS = np.zeros(0)
"""``means`` for :func:`postproc._kernels.spectra.spectrum_finish` when not detrending."""


@functools.lru_cache(maxsize=16)
def _rfftfreq(n: int, fs: float) -> np.ndarray:
    f = scipy.fft.rfftfreq(n, 1.0 / fs)
    f.setflags(write=False)
    return f


def single_rows_spectrum(x: np.ndarray, fs: float, *, window: Window = "hann",
                         detrend: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`amplitude_spectrum` of float32 rows, also returning the complex transform.

    The batch's path: window and row means in one compiled pass, one
    single-precision ``rfft``, ``|.|`` without ``hypot``, window and frequencies
    cached.  The third result is each row's one-sided transform of the
    windowed, mean-removed signal (complex64, ``(rows, n//2 + 1)``, unscaled),
    from which :func:`postproc.fullspectrum.full_from_rfft` builds the two-sided
    spectrum of an X/Y pair without a second transform.  The frequencies are
    the cached grid of ``(n, fs)``, read-only (as the full spectrum's).
    """
    x = np.asarray(x, dtype=np.float32)
    if x.ndim != 2 or x.shape[1] < 2:
        raise ValueError(f"single_rows_spectrum needs (rows, n >= 2) samples, got {x.shape}")
    n = x.shape[1]
    w32, gain, wk, wspec32 = _single_window(window, n)
    xw = np.empty(x.shape, dtype=np.float32)
    row_mean = np.empty(x.shape[0])
    window_rows(x, w32, xw, row_mean)
    spec = scipy.fft.rfft(xw, axis=-1, overwrite_x=True, workers=1)
    amp = np.empty(spec.shape, dtype=np.float32)
    spectrum_finish(spec, gain, wk, wspec32, row_mean if detrend else _NO_MEANS, n % 2 == 0, amp)
    return _rfftfreq(n, float(fs)), amp, spec


def amplitude_spectrum(
    x: np.ndarray,
    fs: float,
    *,
    window: Window = "hann",
    detrend: bool = True,
    axis: int = -1,
    precision: Literal["double", "single"] = "double",
) -> tuple[np.ndarray, np.ndarray]:
    """One-sided amplitude spectrum, 0-peak, in the units of ``x``.

    Parameters
    ----------
    x
        Signal(s); the transform runs along ``axis``.
    fs
        Sample rate, Hz (> 0).
    window
        ``"hann"`` (default), ``"flattop"`` or ``"rect"``; see the module notes
        for the amplitude correction and scallop loss.
    detrend
        Remove the mean first (default).
    axis
        Axis of time.
    precision
        ``"single"`` runs the FFT in float32 (about 3× faster; relative error
        ~1e-6 of the largest component, below a 24-bit DAQ's resolution) and
        returns float32 amplitudes — what the batch cascade uses.

    Returns
    -------
    freq_hz, amp
        Bin frequencies (``fs·k/n``) and 0-peak amplitudes.

    Examples
    --------
    >>> fs, n = 1000.0, 1000
    >>> t = np.arange(n) / fs
    >>> f, a = amplitude_spectrum(3.0 * np.cos(2 * np.pi * 50.0 * t), fs)
    >>> round(float(a[50]), 9)
    3.0
    """
    if not (np.isfinite(fs) and fs > 0):
        raise ValueError(f"fs must be > 0 and finite, got {fs}")
    if precision not in ("double", "single"):
        raise ValueError(f"precision {precision!r} is not one of ('double', 'single')")
    dtype = np.float64 if precision == "double" else np.float32
    x = np.asarray(x, dtype=dtype)
    n = x.shape[axis]
    if n < 2:
        raise ValueError(f"amplitude_spectrum needs at least 2 samples along axis {axis}, got {n}")
    if dtype == np.float32 and x.ndim == 2 and axis in (-1, 1):
        freq, amp, _ = single_rows_spectrum(x, fs, window=window, detrend=detrend)
        return freq.copy(), amp
    w = _window(window, n).astype(dtype, copy=False)
    shape = [1] * x.ndim
    shape[axis] = n
    spec = scipy.fft.rfft(x * w.reshape(shape), axis=axis, overwrite_x=True)
    if detrend:
        # Removing the mean before windowing = subtracting mean·FFT(w) after it
        # (linearity); FFT(w) of a cosine-sum window is non-zero in a few bins only,
        # so this saves a full pass over the samples.
        wk, wspec = _window_spectrum(window, n)
        mean = x.mean(axis=axis, keepdims=True)
        sl = [slice(None)] * x.ndim
        sl[axis] = wk
        wshape = [1] * x.ndim
        wshape[axis] = wk.size
        spec[tuple(sl)] -= mean * wspec.reshape(wshape).astype(spec.dtype)
    amp = np.abs(spec)
    amp *= dtype(2.0 / float(w.sum()))
    sl_dc = [slice(None)] * x.ndim
    sl_dc[axis] = slice(0, 1)
    amp[tuple(sl_dc)] *= 0.5
    if n % 2 == 0:
        sl_ny = [slice(None)] * x.ndim
        sl_ny[axis] = slice(-1, None)
        amp[tuple(sl_ny)] *= 0.5
    return scipy.fft.rfftfreq(n, 1.0 / fs), amp


def interpolate_peak(freq_hz: np.ndarray, amp: np.ndarray, k: int) -> tuple[float, float]:
    """Frequency and amplitude of a tone near bin ``k`` of a **Hann** spectrum.

    Uses the larger neighbour: with ``α = a[k±1]/a[k]`` the offset is
    ``δ = ±(2α − 1)/(α + 1)`` bins (clipped to ±0.5: a second tone nearby can
    push it out) and the amplitude ``a[k]·(1 − δ²)/sinc(δ)`` (the Hann
    kernel), exact for one tone away from DC and Nyquist.  The same
    interpolation as :func:`subsync_peaks` (one compiled kernel).

    Examples
    --------
    >>> fs, n = 1000.0, 1000
    >>> t = np.arange(n) / fs
    >>> f, a = amplitude_spectrum(2.0 * np.sin(2 * np.pi * 100.4 * t), fs)
    >>> fk, ak = interpolate_peak(f, a, int(np.argmax(a)))
    >>> round(fk, 3), round(ak, 3)
    (100.4, 2.0)
    """
    out = np.empty((1, 2))
    hann_peaks(np.asarray(freq_hz, dtype=np.float64), np.atleast_2d(amp), int(k), int(k) + 1, out)
    return float(out[0, 0]), float(out[0, 1])


def subsync_band_hz(
    freq_hz: np.ndarray, speed_hz: float, *, min_ratio: float = 0.1, max_ratio: float = 0.9,
    speed_change_hz: float = 0.0,
) -> tuple[float, float]:
    """The band searched for sub-synchronous whirl, ``(low, high)`` in Hz (inclusive).

    ``min_ratio·f_sync ≤ f ≤ max_ratio·f_sync``, at least 4 bins above DC,
    and at least 4 bins below the lowest frequency 1X swept through in the
    window, ``f_sync − |speed_change_hz|/2`` (the Hann main lobe is ±2 bins
    wide; a fast run-up or coast-down smears 1X over many bins, whose skirts
    must not be taken for whirl).

    Examples
    --------
    >>> subsync_band_hz(np.arange(0.0, 2000.0, 5.0), 1000.0)
    (100.0, 900.0)
    """
    df = float(freq_hz[1] - freq_hz[0])
    sweep = abs(speed_change_hz) if math.isfinite(speed_change_hz) else 0.0
    lo = max(min_ratio * speed_hz, 4 * df)
    hi = min(max_ratio * speed_hz, speed_hz - 0.5 * sweep - 4 * df)
    return lo, hi


def subsync_peaks(
    freq_hz: np.ndarray,
    amp: np.ndarray,
    speed_hz: float,
    *,
    min_ratio: float = 0.1,
    max_ratio: float = 0.9,
    speed_change_hz: float = 0.0,
) -> np.ndarray:
    """Largest sub-synchronous peak of each spectrum: rows ``(peak_hz, peak_amp, whirl_ratio)``.

    The one sub-synchronous rule of the project (batch and live view): the
    largest bin in :func:`subsync_band_hz`, refined by the Hann-kernel
    interpolation of :func:`interpolate_peak`.

    Parameters
    ----------
    freq_hz, amp
        Spectra from :func:`amplitude_spectrum` (``window="hann"``); ``amp``
        1-D (one spectrum) or 2-D (one per row).
    speed_hz
        Synchronous frequency.
    min_ratio, max_ratio
        Search band as fractions of the synchronous frequency.
    speed_change_hz
        Speed change across the window (keeps the band clear of the smeared 1X).

    Returns
    -------
    ndarray
        ``(k, 3)`` float64, one row per spectrum (``(1, 3)`` for 1-D ``amp``);
        NaN rows when the speed is unknown, the band is empty or the band
        holds NaN.

    Examples
    --------
    >>> fs, n = 10_000.0, 2000
    >>> t = np.arange(n) / fs
    >>> x = np.cos(2 * np.pi * 1000.0 * t) + 0.3 * np.cos(2 * np.pi * 420.0 * t)
    >>> f, a = amplitude_spectrum(x, fs)
    >>> np.round(subsync_peaks(f, a, 1000.0)[0], 3).tolist()
    [420.0, 0.3, 0.42]
    """
    rows = np.atleast_2d(amp)
    out = np.full((rows.shape[0], 3), np.nan)
    if not (math.isfinite(speed_hz) and speed_hz > 0):
        return out
    # the band's bins by binary search on the (increasing) bin frequencies
    lo, hi = subsync_band_hz(freq_hz, speed_hz, min_ratio=min_ratio, max_ratio=max_ratio,
                             speed_change_hz=speed_change_hz)
    freq = np.asarray(freq_hz, dtype=np.float64)
    a = int(freq.searchsorted(lo, "left"))
    b = int(freq.searchsorted(hi, "right"))
    if b <= a:
        return out
    hann_peaks(freq, rows, a, b, out[:, :2])
    out[:, 2] = out[:, 0] / speed_hz
    return out


def pool_bins(freq_hz: np.ndarray, amp: np.ndarray, bin_hz: float, n_bins: int) -> np.ndarray:
    """Largest amplitude of each spectrum in the frequency bins ``[k·bin_hz, (k+1)·bin_hz)``.

    The one cascade grid for display: spectra of any resolution (window
    lengths differ between snapshots, the live view's window is its own) land
    on bins of ``bin_hz`` from 0 Hz, and a peak narrower than a bin keeps its
    height (max-pooling, not averaging).  NaN amplitudes are ignored; a bin
    without any spectrum line reads 0.

    Parameters
    ----------
    freq_hz
        Bin frequencies of the spectra (increasing).
    amp
        One spectrum (1-D) or one per row (2-D).
    bin_hz, n_bins
        Width and number of the display bins.

    Returns
    -------
    ndarray
        ``(n_bins,)`` or ``(rows, n_bins)``.

    Examples
    --------
    >>> pool_bins(np.array([0.0, 5.0, 10.0, 15.0]), np.array([1.0, 3.0, 2.0, 0.5]), 10.0, 2).tolist()
    [3.0, 2.0]
    """
    a = np.atleast_2d(np.asarray(amp))
    k = (np.asarray(freq_hz) // bin_hz).astype(np.int64)
    ok = (k >= 0) & (k < n_bins)
    out = np.zeros((a.shape[0], n_bins))
    kk = k[ok]
    if kk.size:
        vals = np.where(np.isfinite(a[:, ok]), a[:, ok], 0.0)
        # the frequencies increase, so each display bin's lines are one run: one
        # reduction per run and row (a bin's maximum, never below the 0 it starts at)
        starts = np.flatnonzero(np.r_[True, kk[1:] != kk[:-1]])
        out[:, kk[starts]] = np.maximum(np.maximum.reduceat(vals, starts, axis=1), 0.0)
    return out[0] if np.ndim(amp) == 1 else out


def order_lines(speed_hz: np.ndarray, orders: Sequence[float]) -> dict[float, np.ndarray]:
    """Frequency of each order line at each speed, ``n·f_sync``."""
    s = np.asarray(speed_hz, dtype=np.float64)
    return {float(n): n * s for n in orders}


@dataclass(frozen=True)
class WhirlEvent:
    """One stretch of sub-synchronous vibration above a threshold.

    ``onset_*`` is where it started and ``end_*`` where it stopped, in recording
    (time) order; speeds are interpolated linearly at the threshold crossing.
    ``open_start``/``open_end`` say the stretch was already present at the first
    point / still present at the last (the true onset/end lies outside the data).
    """

    onset_rpm: float
    end_rpm: float
    onset_time_s: float
    end_time_s: float
    peak_amp: float
    open_start: bool
    open_end: bool


def _crossing(t0: float, t1: float, a0: float, a1: float, thr: float) -> float:
    if not (np.isfinite(a0) and np.isfinite(a1)) or a1 == a0:
        return 0.5 * (t0 + t1)
    return t0 + (thr - a0) / (a1 - a0) * (t1 - t0)


def whirl_events(
    time_s: np.ndarray,
    speed_rpm: np.ndarray,
    amp: np.ndarray,
    threshold: float,
    *,
    min_points: int = 2,
) -> list[WhirlEvent]:
    """Onset and end speeds of sub-synchronous vibration above ``threshold``.

    Points are taken in time order; a stretch of at least ``min_points``
    consecutive points with ``amp > threshold`` is an event (a single noisy
    point is not).  NaN amplitudes count as below the threshold.

    Examples
    --------
    >>> t = np.arange(6.0)
    >>> rpm = 60_000 - 10_000 * t
    >>> amp = np.array([0.0, 0.0, 2.0, 2.0, 0.0, 0.0])
    >>> ev = whirl_events(t, rpm, amp, 1.0)[0]
    >>> ev.onset_rpm, ev.end_rpm
    (45000.0, 25000.0)
    """
    t = np.asarray(time_s, dtype=np.float64)
    s = np.asarray(speed_rpm, dtype=np.float64)
    a = np.asarray(amp, dtype=np.float64)
    if not (t.shape == s.shape == a.shape):
        raise ValueError(f"time, speed and amp must have equal shapes, got {t.shape}, {s.shape}, {a.shape}")
    order = np.argsort(t, kind="stable")
    t, s, a = t[order], s[order], a[order]
    above = np.nan_to_num(a, nan=-np.inf) > threshold
    events: list[WhirlEvent] = []
    i = 0
    n = a.size
    while i < n:
        if not above[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and above[j + 1]:
            j += 1
        if j - i + 1 >= min_points:
            if i == 0:
                on_t, on_s = t[0], s[0]
            else:
                on_t = _crossing(t[i - 1], t[i], a[i - 1], a[i], threshold)
                on_s = float(np.interp(on_t, t[i - 1 : i + 1], s[i - 1 : i + 1]))
            if j == n - 1:
                end_t, end_s = t[j], s[j]
            else:
                end_t = _crossing(t[j], t[j + 1], a[j], a[j + 1], threshold)
                end_s = float(np.interp(end_t, t[j : j + 2], s[j : j + 2]))
            events.append(
                WhirlEvent(
                    onset_rpm=float(on_s), end_rpm=float(end_s), onset_time_s=float(on_t),
                    end_time_s=float(end_t), peak_amp=float(np.max(a[i : j + 1])),
                    open_start=i == 0, open_end=j == n - 1,
                )
            )
        i = j + 1
    return events


class CascadeWriter:
    """Stream per-snapshot spectra into an HDF5 file (``spectra.h5``).

    Layout::

        /freq_hz                (m,)            float64, attrs units="Hz"
        /snapshot               (n,)            int64   snapshot/window index
        /time_s                 (n,)            float64 window centre from recording start
        /speed_hz               (n,)            float64 NaN = no speed
        /amp/<role>             (n, m)          float32 0-pk amplitude, attrs units="m"
        attrs: window, sample_rate_hz, n_fft, amplitude="0-peak", schema="postproc.spectra/1"

    Rows are appended with :meth:`append`; at most ``chunk_rows`` spectra are
    held in memory (the three per-row numbers, 24 bytes a row, until
    :meth:`close`).  ``expected_rows`` (e.g. the number of windows planned)
    sizes the spectra datasets once; they are trimmed to the rows written.
    """

    def __init__(self, path: str | Path, freq_hz: np.ndarray, roles: Sequence[str], *,
                 window: str, sample_rate_hz: float, chunk_rows: int = 16,
                 max_freq_hz: float | None = None, expected_rows: int = 0) -> None:
        import h5py

        self.path = Path(path)
        freq = np.asarray(freq_hz, dtype=np.float64)
        self._m = int(freq.size if max_freq_hz is None else np.searchsorted(freq, max_freq_hz, "right"))
        self.roles = tuple(roles)
        self._f = h5py.File(self.path, "w")
        f = self._f
        f.attrs.update(
            window=window, sample_rate_hz=float(sample_rate_hz), n_fft=int(2 * (freq.size - 1)),
            amplitude="0-peak", schema="postproc.spectra/1",
        )
        d = f.create_dataset("freq_hz", data=freq[: self._m])
        d.attrs["units"] = "Hz"
        self._cols = {
            "snapshot": f.create_dataset("snapshot", (0,), "i8", maxshape=(None,), chunks=(1024,)),
            "time_s": f.create_dataset("time_s", (0,), "f8", maxshape=(None,), chunks=(1024,)),
            "speed_hz": f.create_dataset("speed_hz", (0,), "f8", maxshape=(None,), chunks=(1024,)),
        }
        self._cols["time_s"].attrs["units"] = "s"
        self._cols["speed_hz"].attrs["units"] = "Hz"
        g = f.create_group("amp")
        g.attrs["units"] = "m"
        self._rows_alloc = max(int(expected_rows), 0)
        self._amp = {
            r: g.create_dataset(r, (self._rows_alloc, self._m), "f4", maxshape=(None, self._m),
                                chunks=(chunk_rows, self._m))
            for r in self.roles
        }
        for d in self._amp.values():
            d.attrs["units"] = "m"
        self.n_rows = 0
        self._chunk_rows = max(int(chunk_rows), 1)
        self._meta: list[tuple[int, float, float]] = []
        self._n_buf = 0
        self._buf = {r: np.empty((self._chunk_rows, self._m), dtype=np.float32) for r in self.roles}

    def append(self, snapshot: int, time_s: float, speed_hz: float,
               amp: Mapping[str, np.ndarray]) -> None:
        """Add one row: the spectrum of each role at one snapshot (missing role = NaN).

        Rows are buffered ``chunk_rows`` at a time (bounded memory) and written
        in one go; :meth:`close` writes the rest.
        """
        i = self._n_buf
        self._meta.append((snapshot, time_s, speed_hz))
        for r in self.roles:
            row = amp.get(r)
            self._buf[r][i] = np.nan if row is None else row[: self._m]
        self._n_buf = i + 1
        if self._n_buf >= self._chunk_rows:
            self._write()

    def _write(self) -> None:
        k = self._n_buf
        if k == 0:
            return
        n0, n1 = self.n_rows, self.n_rows + k
        whole = k == self._chunk_rows and n0 % self._chunk_rows == 0
        grow = n1 > self._rows_alloc
        for r, d in self._amp.items():
            if grow:
                d.resize((n1, self._m))
            if whole:
                # exactly one chunk (no filters on these datasets): written as it is,
                # past HDF5's chunk cache -- half the CPU of a selection write
                d.id.write_direct_chunk((n0, 0), self._buf[r])
            else:
                d[n0:n1, :] = self._buf[r][:k]
        self._rows_alloc = max(self._rows_alloc, n1)
        self._n_buf = 0
        self.n_rows = n1

    def close(self) -> None:
        """Write buffered rows and the per-row columns, and close the file (idempotent)."""
        if self._f.id.valid:
            self._write()
            if self._rows_alloc > self.n_rows:
                for d in self._amp.values():
                    d.resize((self.n_rows, self._m))
            meta = np.array(self._meta, dtype=np.float64).reshape(-1, 3)
            for col, key in enumerate(("snapshot", "time_s", "speed_hz")):
                d = self._cols[key]
                d.resize((self.n_rows,))
                d[:] = meta[:, col]
            self._f.close()

    def __enter__(self) -> CascadeWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass(frozen=True)
class Cascade:
    """Spectra stacked by snapshot (read back from ``spectra.h5``)."""

    freq_hz: np.ndarray
    snapshot: np.ndarray
    time_s: np.ndarray
    speed_hz: np.ndarray
    amp: dict[str, np.ndarray]
    window: str

    @property
    def speed_rpm(self) -> np.ndarray:
        """Speed of each row, rpm."""
        return self.speed_hz * 60.0


def read_cascade(path: str | Path, *, max_freq_hz: float | None = None,
                 max_rows: int | None = None) -> Cascade:
    """Read ``spectra.h5`` (optionally band-limited and thinned to ``max_rows`` rows)."""
    import h5py

    with h5py.File(path, "r") as f:
        freq = f["freq_hz"][()]
        m = freq.size if max_freq_hz is None else int(np.searchsorted(freq, max_freq_hz, "right"))
        n = f["time_s"].shape[0]
        step = 1 if not max_rows or n <= max_rows else int(np.ceil(n / max_rows))
        rows = slice(0, n, step)
        amp = {r: f["amp"][r][rows, :m] for r in f["amp"]}
        return Cascade(
            freq_hz=freq[:m], snapshot=f["snapshot"][rows], time_s=f["time_s"][rows],
            speed_hz=f["speed_hz"][rows], amp=amp, window=str(f.attrs["window"]),
        )
