"""Compiled kernels of the amplitude spectra (:mod:`postproc.spectra`).

The last steps of the single-precision spectrum in one pass, and the
Hann-interpolated peak of a band of each spectrum row.  Rules:
:mod:`postproc._kernels`; twins: :mod:`postproc._kernels._twins`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["hann_peaks", "spectrum_finish"]

@njit(cache=True, fastmath=True)
def spectrum_finish(spec: np.ndarray, scale: float, wk: np.ndarray, wspec: np.ndarray,
                    means: np.ndarray, halve_last: bool, out: np.ndarray) -> None:
    """The single-precision spectrum's last steps in one pass: detrend, |.|, scale, DC/Nyquist.

    Per row ``c``: ``spec[c, wk] -= means[c] · wspec`` (the row's mean removed
    after windowing, in the few bins where the window's own spectrum is
    non-zero; skipped when ``means`` is empty), ``out = |spec| · scale`` (not
    ``np.abs``: its ``hypot`` guards a range amplitudes never reach, ~6×
    slower), and the DC bin -- with ``halve_last`` also the last (Nyquist)
    bin of an even-length transform -- halved, having no mirror image.
    Twin: :func:`postproc._kernels._twins.spectrum_finish_py`.
    """
    k, m = spec.shape
    sc = np.float32(scale)
    half = np.float32(0.5)
    for c in range(k):
        if means.size:
            mu = np.float32(means[c])
            for i in range(wk.size):
                spec[c, wk[i]] -= mu * wspec[i]
        for j in range(m):
            v = spec[c, j]
            out[c, j] = np.sqrt(v.real * v.real + v.imag * v.imag) * sc
        out[c, 0] *= half
        if halve_last:
            out[c, m - 1] *= half


@njit(cache=True)
def hann_peaks(freq_hz: np.ndarray, amp: np.ndarray, a: int, b: int, out: np.ndarray) -> None:
    """Largest bin of each row of ``amp`` in ``[a, b)``, refined as a Hann-window tone.

    ``out[c] = (frequency, amplitude)`` of the peak: the largest bin ``k``
    (the first of equal ones), then the offset ``δ = ±(2α − 1)/(α + 1)`` bins
    from the larger neighbour ``α = a[k±1]/a[k]`` (clipped to ±0.5) and the
    amplitude ``a[k]·(1 − δ²)/sinc(δ)`` -- :func:`postproc.spectra.interpolate_peak`
    for a whole spectrum at once.  NaN in the range gives NaN; ``b > a``.
    Twin: :func:`postproc._kernels._twins.hann_peaks_py`.
    """
    m = amp.shape[1]
    df = freq_hz[1] - freq_hz[0]
    for c in range(amp.shape[0]):
        k = a
        best = amp[c, a]
        bad = best != best
        for j in range(a + 1, b):
            v = amp[c, j]
            if v != v:
                bad = True
                break
            if v > best:
                best = v
                k = j
        if bad:
            out[c, 0] = math.nan
            out[c, 1] = math.nan
            continue
        ak = float(amp[c, k])
        if k <= 0 or k >= m - 1 or ak <= 0.0:
            out[c, 0] = freq_hz[k]
            out[c, 1] = ak
            continue
        left = float(amp[c, k - 1])
        right = float(amp[c, k + 1])
        if right >= left:
            alpha = right / ak
            delta = (2.0 * alpha - 1.0) / (alpha + 1.0)
        else:
            alpha = left / ak
            delta = -(2.0 * alpha - 1.0) / (alpha + 1.0)
        delta = min(max(delta, -0.5), 0.5)
        sinc = math.sin(math.pi * delta) / (math.pi * delta) if delta != 0.0 else 1.0
        out[c, 0] = freq_hz[k] + delta * df
        out[c, 1] = ak / (sinc / (1.0 - delta * delta))
