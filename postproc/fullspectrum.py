"""Full (two-sided) spectrum of a probe pair: forward and backward whirl separated.

Direction convention (the rig frame)
------------------------------------
X is horizontal, Y vertical, and the rotor spins about +Z, from +X toward +Y
(the tach, looking along −X, sits 180° from +X and 90° from +Y measured in
the rotation direction).  Forward whirl is whirl in the direction of rotation,
so a forward orbit is the complex position ``z = x + iy`` turning
counter-clockwise in the X–Y plane seen from +Z: ``z ∝ e^{+iωt}``.  The full
spectrum is the FFT of ``z``; with the FFT's ``e^{−i2πkn/N}`` kernel a
component ``e^{+iωt}`` lands at ``+ω``.  Hence:

* **positive frequencies = forward** (with the rotation),
* **negative frequencies = backward** (against it).

This is the same sense as the Childs precession test (``xc·ys − xs·yc > 0``,
:mod:`postproc.orbit`) and as ``hardware_mock`` (whose forward whirl is
``e^{iΦ}`` with Φ growing with the rotation).

Amplitudes
----------
Any planar motion at one frequency is an ellipse, the sum of a forward and a
backward circle.  With the measurement convention of :mod:`postproc.sync`
(probe component ``Re(P·e^{inθ})``, θ growing with the rotation)::

    z = x + iy = ½ (Px + iPy) e^{inθ} + ½ conj(Px − iPy) e^{−inθ}

so the forward radius is ``|Px + iPy| / 2`` and the backward radius
``|Px − iPy| / 2`` (:func:`phasor_components`).  The full spectrum is scaled
the same way: a circle of radius R reads R (0-pk, units of the input) at ±f,
a straight-line vibration of 0-pk amplitude A reads A/2 on each side.  The
ellipse's semi-major axis is ``forward + backward`` and its semi-minor axis
``|forward − backward|``; its precession is forward when ``forward >
backward``.

Window: Hann by default, ``amp = |FFT(w·z)| / Σw`` (exact on a bin; the peak
readers use :func:`postproc.spectra.interpolate_peak`, exact between bins
for one tone).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.fft

from postproc._kernels.spectra import full_amp, whirl_search
from postproc.spectra import interpolate_peak, subsync_band_hz, window_values

__all__ = [
    "FullSpectrum",
    "OrderComponents",
    "WhirlPeak",
    "full_spectrum",
    "order_components",
    "full_from_rfft",
    "phasor_components",
    "whirl_peak",
]

_WINDOWS = ("hann", "flattop", "rect")


@dataclass(frozen=True)
class FullSpectrum:
    """Two-sided amplitude spectrum of ``x + iy``.

    Attributes
    ----------
    freq_hz
        Ascending bin frequencies, ``−fs/2 … +fs/2``; negative = backward.
    amp
        Circular-component radius (0-pk, units of the input) per bin; shape
        ``(..., n)`` for ``(..., n)`` inputs (one row per window).
    window
        Window name.
    """

    freq_hz: np.ndarray
    amp: np.ndarray
    window: str

    @property
    def df_hz(self) -> float:
        """Bin spacing (Hz)."""
        return float(self.freq_hz[1] - self.freq_hz[0])

    def forward(self) -> tuple[np.ndarray, np.ndarray]:
        """``(f ≥ 0, amp)``: the forward half (DC included)."""
        k = int(np.searchsorted(self.freq_hz, 0.0))
        return self.freq_hz[k:], self.amp[..., k:]

    def backward(self) -> tuple[np.ndarray, np.ndarray]:
        """``(|f| ≥ 0 ascending, amp)``: the backward half mirrored to positive frequencies."""
        k = int(np.searchsorted(self.freq_hz, 0.0))
        return -self.freq_hz[k::-1], self.amp[..., k::-1]


def full_spectrum(x: np.ndarray, y: np.ndarray, fs: float, *, window: str = "hann"
                  ) -> FullSpectrum:
    """Full spectrum of the X/Y pair ``(x, y)`` (same shape, samples along the last axis).

    The mean of each signal is removed (the mean position is the centerline's).
    Two float32 inputs are transformed in single precision (complex64, as the
    batch's one-sided spectra; amplitudes to ~1e-6 of the peak), anything
    else in double.  The window and the frequency axis are cached per length.

    Raises
    ------
    ValueError
        For mismatched shapes, fewer than 8 samples, a bad ``fs`` or window.
    """
    xa = np.asarray(x, dtype=np.float64)
    ya = np.asarray(y, dtype=np.float64)
    if xa.shape != ya.shape:
        raise ValueError(f"x and y must have the same shape, got {xa.shape} and {ya.shape}")
    if xa.ndim == 0 or xa.shape[-1] < 8:
        raise ValueError(f"need at least 8 samples along the last axis, got shape {xa.shape}")
    if not (math.isfinite(fs) and fs > 0):
        raise ValueError(f"sample rate fs must be > 0 and finite, got {fs!r}")
    if window not in _WINDOWS:
        raise ValueError(f"window {window!r} is not one of {_WINDOWS}")
    n = xa.shape[-1]
    single = np.asarray(x).dtype == np.float32 and np.asarray(y).dtype == np.float32
    w, w_sum = _window(window, n, single)
    dtype = np.float32 if single else np.float64
    xw = (xa - xa.mean(axis=-1, keepdims=True)).astype(dtype) * w
    yw = (ya - ya.mean(axis=-1, keepdims=True)).astype(dtype) * w
    return full_from_rfft(scipy.fft.rfft(xw, axis=-1), scipy.fft.rfft(yw, axis=-1), n, fs,
                          w_sum, window=window)


def full_from_rfft(xf: np.ndarray, yf: np.ndarray, n: int, fs: float,
                   w_sum: float | None = None, *, window: str = "hann",
                   max_hz: float | None = None) -> FullSpectrum:
    """The full spectrum of ``x + iy`` from the one-sided transforms of ``x`` and ``y``.

    With ``X``, ``Y`` the ``rfft`` of the windowed, mean-removed signals (length
    ``n//2 + 1`` along the last axis), the transform of ``z = x + iy`` is
    ``Z[k] = X[k] + iY[k]`` at ``+k`` (forward) and ``conj(X[k]) + i·conj(Y[k])`` at
    ``−k`` (backward), since x and y are real: no second transform is needed.
    Amplitudes are the circular-component radii ``|Z| / Σw`` (``w_sum``: Σw, by
    default that of ``window`` at length ``n``).  With ``max_hz`` and one
    pair of transforms (1-D), only the bins with ``|f| <= max_hz`` are
    computed (the same values); the others are NaN.

    Examples
    --------
    >>> t = np.arange(64) / 64.0
    >>> x, y = np.cos(2 * np.pi * 4 * t), np.sin(2 * np.pi * 4 * t)   # forward circle, radius 1
    >>> spec = full_from_rfft(np.fft.rfft(x), np.fft.rfft(y), 64, 64.0, 64.0, window="rect")
    >>> round(float(spec.amp[32 + 4]), 12), round(float(spec.amp[32 - 4]), 12)
    (1.0, 0.0)
    """
    xf = np.asarray(xf)
    yf = np.asarray(yf)
    if w_sum is None:
        w_sum = _window(window, n, False)[1]
    m = n // 2 + 1
    if xf.shape != yf.shape or xf.shape[-1] != m:
        raise ValueError(f"one-sided transforms of length n//2 + 1 = {m} expected, got "
                         f"{xf.shape} and {yf.shape}")
    if xf.dtype == np.complex64 and yf.dtype == np.complex64:   # the batch's transforms
        real: type = np.float32
    else:
        real = np.float32 if np.result_type(xf, yf, np.complex64) == np.complex64 else np.float64
        ctype = np.complex64 if real is np.float32 else np.complex128
        xf, yf = xf.astype(ctype, copy=False), yf.astype(ctype, copy=False)
    amp = np.empty((*xf.shape[:-1], n), dtype=real)
    freq = _freqs(n, float(fs))
    zero = n // 2
    k = int(freq.searchsorted(max_hz, "right")) - 1 - zero if max_hz is not None else n
    if xf.ndim == 1 and 0 <= k < (n - 1) // 2:
        # bins -k … k: the kernel's layout for the first k + 1 bins of the transforms
        amp[:zero - k] = np.nan
        amp[zero + k + 1:] = np.nan
        full_amp(xf[:k + 1].reshape(1, -1), yf[:k + 1].reshape(1, -1), real(w_sum),
                 amp[zero - k:zero + k + 1].reshape(1, -1))
    else:
        # compiled: both halves in one pass
        full_amp(xf.reshape(-1, m), yf.reshape(-1, m), real(w_sum), amp.reshape(-1, n))
    return FullSpectrum(freq, amp, window)


@functools.lru_cache(maxsize=16)
def _window(window: str, n: int, single: bool) -> tuple[np.ndarray, float]:
    """The window (read-only, float32 for single precision) and its sum, cached per length."""
    w = window_values(window, n).copy()
    total = float(w.sum())
    w = w.astype(np.float32) if single else w
    w.setflags(write=False)
    return w, total


@functools.lru_cache(maxsize=16)
def _freqs(n: int, fs: float) -> np.ndarray:
    f = scipy.fft.fftshift(scipy.fft.fftfreq(n, 1.0 / fs))
    f.setflags(write=False)
    return f


def phasor_components(px: np.ndarray | complex, py: np.ndarray | complex
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Forward and backward radii ``|Px ± iPy| / 2`` of an order from its X/Y phasors.

    Examples
    --------
    >>> f, b = phasor_components(2.0, -2.0j)       # x = 2 cos θ, y = 2 sin θ: forward circle
    >>> float(f), float(b)
    (2.0, 0.0)
    >>> f, b = phasor_components(1.0, 0.0)         # a horizontal line, 0-pk 1
    >>> float(f), float(b)
    (0.5, 0.5)
    """
    pxa = np.asarray(px, dtype=np.complex128)
    pya = np.asarray(py, dtype=np.complex128)
    return 0.5 * np.abs(pxa + 1j * pya), 0.5 * np.abs(pxa - 1j * pya)


def _peak_near(spec: FullSpectrum, row: np.ndarray, f_hz: float, search_bins: int
               ) -> tuple[float, float]:
    """(frequency, amplitude) of the largest bin within ``search_bins`` of ``f_hz``, refined."""
    freq = spec.freq_hz
    k0 = int(np.clip(np.rint((f_hz - freq[0]) / spec.df_hz), 0, freq.size - 1))
    lo, hi = max(k0 - search_bins, 1), min(k0 + search_bins + 1, freq.size - 1)
    if hi <= lo:
        return math.nan, math.nan
    k = lo + int(np.argmax(row[lo:hi]))
    if spec.window == "hann":
        return interpolate_peak(freq, row, k)
    return float(freq[k]), float(row[k])


@dataclass(frozen=True)
class OrderComponents:
    """Forward and backward full-spectrum amplitudes of orders (arrays ``(..., len(orders))``)."""

    orders: tuple[float, ...]
    forward: np.ndarray
    backward: np.ndarray


def order_components(spec: FullSpectrum, speed_hz: float | np.ndarray,
                     orders: Sequence[float] = (0.5, 1.0, 2.0, 3.0), *,
                     search_bins: int = 2) -> OrderComponents:
    """Forward (+n·f) and backward (−n·f) amplitudes of each order read from the spectrum.

    Each is the largest bin within ``search_bins`` of ±n·f, refined by the
    Hann interpolation.  An order outside the spectrum, or a row without a
    finite speed, gives NaN.  ``speed_hz`` is a scalar or one per row.
    """
    rows = np.atleast_2d(spec.amp)
    lead = spec.amp.shape[:-1]
    speeds = np.broadcast_to(np.asarray(speed_hz, dtype=np.float64), lead).reshape(-1)
    ords = tuple(float(o) for o in orders)
    fwd = np.full((rows.shape[0], len(ords)), np.nan)
    bwd = np.full_like(fwd, np.nan)
    top = float(spec.freq_hz[-1])
    for i, row in enumerate(rows.reshape(-1, rows.shape[-1])):
        s = float(speeds[i])
        if not (math.isfinite(s) and s > 0):
            continue
        for j, o in enumerate(ords):
            f = o * s
            if f + search_bins * spec.df_hz >= top:
                continue
            fwd[i, j] = _peak_near(spec, row, f, search_bins)[1]
            bwd[i, j] = _peak_near(spec, row, -f, search_bins)[1]
    shape = (*lead, len(ords))
    return OrderComponents(ords, fwd.reshape(shape), bwd.reshape(shape))


@dataclass(frozen=True)
class WhirlPeak:
    """The largest sub-synchronous peak of a full spectrum and its whirl direction.

    Attributes
    ----------
    freq_hz
        Peak frequency (> 0; its side gives the direction).
    forward_amp, backward_amp
        Full-spectrum amplitudes at +freq and −freq (0-pk radii).
    direction
        ``"forward"`` (with the rotation) or ``"backward"``; ``""`` when there is no peak.
    whirl_ratio
        ``freq_hz / speed``.
    """

    freq_hz: float
    forward_amp: float
    backward_amp: float
    direction: str
    whirl_ratio: float

    @property
    def major_amp(self) -> float:
        """Semi-major axis of the whirl's elliptical orbit, ``forward + backward``."""
        return self.forward_amp + self.backward_amp


_NO_PEAK = WhirlPeak(math.nan, math.nan, math.nan, "", math.nan)


def whirl_peak(spec: FullSpectrum, speed_hz: float, *, min_ratio: float = 0.1,
               max_ratio: float = 0.9, speed_change_hz: float = 0.0) -> WhirlPeak:
    """Largest sub-synchronous peak on either side of one full spectrum (1-D ``amp``).

    The band is :func:`postproc.spectra.subsync_band_hz` on ``|f|`` (the same
    band as the one-sided whirl search).  The peak is the largest bin of
    either half; its direction is the half it is on; both amplitudes are read
    at ``±f_peak`` (Hann-interpolated).
    """
    if spec.amp.ndim != 1:
        raise ValueError(f"whirl_peak takes one spectrum (1-D amp), got shape {spec.amp.shape}")
    if not (math.isfinite(speed_hz) and speed_hz > 0):
        return _NO_PEAK
    freq = np.asarray(spec.freq_hz, dtype=np.float64)
    zero = int(freq.searchsorted(0.0))
    m = min(freq.size - zero, zero + 1)
    lo, hi = subsync_band_hz(freq[zero:zero + m], speed_hz, min_ratio=min_ratio,
                             max_ratio=max_ratio, speed_change_hz=speed_change_hz)
    out = np.empty(4)
    # compiled: both band maxima and the refined peaks at ±f in one pass
    if not whirl_search(freq, spec.amp, zero, lo, hi, spec.window == "hann", out):
        return _NO_PEAK
    ff, af, fb, ab = out.tolist()
    forward = af >= ab
    freq_hz = ff if forward else -fb
    return WhirlPeak(freq_hz, af, ab, "forward" if forward else "backward", freq_hz / speed_hz)
