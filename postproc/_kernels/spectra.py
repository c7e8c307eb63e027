"""Compiled kernels of the amplitude spectra (:mod:`postproc.spectra`, :mod:`postproc.fullspectrum`).

The last steps of the single-precision spectrum in one pass, the
Hann-interpolated peak of a band of each spectrum row, the two-sided
spectrum of an X/Y pair from the probes' one-sided transforms and its
sub-synchronous whirl peak, and the band medians of the noise floor
(:func:`postproc.window.noise_floor`).  Rules: :mod:`postproc._kernels`;
twins: :mod:`postproc._kernels._twins`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["band_medians", "full_amp", "hann_peaks", "spectrum_finish", "whirl_search"]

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
def _hann_refine(freq_hz: np.ndarray, row: np.ndarray, k: int, df: float) -> tuple[float, float]:
    """(frequency, amplitude) of a Hann-window tone whose largest bin is ``k`` of ``row``."""
    ak = float(row[k])
    if k <= 0 or k >= row.size - 1 or ak <= 0.0:
        return freq_hz[k], ak
    left = float(row[k - 1])
    right = float(row[k + 1])
    if right >= left:
        alpha = right / ak
        delta = (2.0 * alpha - 1.0) / (alpha + 1.0)
    else:
        alpha = left / ak
        delta = -(2.0 * alpha - 1.0) / (alpha + 1.0)
    delta = min(max(delta, -0.5), 0.5)
    sinc = math.sin(math.pi * delta) / (math.pi * delta) if delta != 0.0 else 1.0
    return freq_hz[k] + delta * df, ak / (sinc / (1.0 - delta * delta))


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
        out[c, 0], out[c, 1] = _hann_refine(freq_hz, amp[c], k, df)


@njit(cache=True)
def full_amp(xf: np.ndarray, yf: np.ndarray, w_sum: float, out: np.ndarray) -> None:
    """Two-sided amplitudes of ``x + iy`` from the one-sided transforms of ``x`` and ``y``.

    Rows of ``xf``, ``yf`` (``(rows, n//2 + 1)``, complex64 or complex128) are
    the ``rfft`` of the windowed signals; ``out`` (``(rows, n)``, float32 or
    float64) receives ``|Z| / w_sum`` in the ascending (fftshift) layout: bin
    ``n//2 + k`` is ``|X[k] + iY[k]|`` (forward, ``k = 0 … (n-1)//2``) and
    bin ``n//2 − k`` is ``|conj X[k] + i·conj Y[k]|`` (backward, ``k = 1 …
    n//2``).  The sums are formed in the inputs' precision (as NumPy's
    complex arithmetic), the modulus as a float64 ``sqrt`` (correctly rounded
    in single precision, where NumPy's complex64 ``abs`` is within an ulp; no
    ``hypot`` guard, which costs ~6× and protects a range displacements never
    reach), rounded to ``out``'s dtype and divided by ``w_sum`` (given in
    ``out``'s dtype) there.
    Twin: :func:`postproc._kernels._twins.full_amp_py`.
    """
    rows, n = out.shape
    lo = n // 2
    for r in range(rows):
        # rows and halves sliced first: loops from 0 over contiguous 1-D arrays
        # vectorise (an offset index is wrapped when negative, which they do not)
        xr = xf[r]
        yr = yf[r]
        fwd = out[r, lo:]
        for k in range(n - lo):
            a = xr[k]
            b = yr[k]
            re = np.float64(a.real - b.imag)
            im = np.float64(a.imag + b.real)
            fwd[k] = math.sqrt(re * re + im * im)
            fwd[k] /= w_sum
        bwd = out[r, :lo]
        for j in range(lo):
            i = np.uint64(lo - j)   # unsigned: no negative-index wrap generated
            a = xr[i]
            b = yr[i]
            re = np.float64(a.real + b.imag)
            im = np.float64(b.real - a.imag)
            bwd[j] = math.sqrt(re * re + im * im)
            bwd[j] /= w_sum


@njit(cache=True)
def _argmax_near(row: np.ndarray, freq_hz: np.ndarray, f_hz: float, df: float) -> int:
    """Index of the largest of the 3 bins around ``f_hz`` (first NaN wins, as ``np.argmax``)."""
    n = row.size
    k0 = int(min(max(np.rint((f_hz - freq_hz[0]) / df), 0.0), n - 1.0))
    lo = max(k0 - 1, 1)
    hi = min(k0 + 2, n - 1)
    if hi <= lo:
        return -1
    k = lo
    best = row[lo]
    for i in range(lo + 1, hi):
        if best != best:
            break
        v = row[i]
        if v > best or v != v:
            best = v
            k = i
    return k


@njit(cache=True)
def whirl_search(freq_hz: np.ndarray, amp: np.ndarray, zero: int, lo_hz: float, hi_hz: float,
                 hann: bool, out: np.ndarray) -> bool:
    """The largest sub-synchronous peak of one full spectrum, on both sides of 0 Hz.

    ``amp`` is one two-sided spectrum over the ascending ``freq_hz``, 0 Hz at
    index ``zero``.  In the band ``lo_hz ≤ |f| ≤ hi_hz`` (bins present on both
    sides) the largest forward bin and the largest backward bin are found
    (the first of equal ones; a NaN wins, as with ``np.argmax``); the larger
    of the two (forward on a tie) gives ``f0 > 0`` or ``f0 < 0``.  Around
    ``+|f0|`` and ``−|f0|`` the largest of the three nearest bins is taken
    and, with ``hann``, refined as a Hann-window tone (the rule of
    :func:`hann_peaks`).  ``out = (f+, a+, f−, a−)``; ``False`` (``out``
    untouched) when the band holds no bin.  The scan stops at the first bin
    above ``hi_hz`` (the band is a few hundred bins of a spectrum of
    thousands).
    Twin: :func:`postproc._kernels._twins.whirl_search_py`.
    """
    n = amp.size
    m = min(n - zero, zero + 1)
    kf = -1
    kb = -1
    bf = 0.0
    bb = 0.0
    for i in range(m):
        f = freq_hz[zero + i]
        if f > hi_hz:
            break
        if not f >= lo_hz:
            continue
        vf = float(amp[zero + i])
        vb = float(amp[zero - i])
        if kf < 0:
            kf, bf, kb, bb = i, vf, i, vb
            continue
        if bf == bf and (vf > bf or vf != vf):
            kf, bf = i, vf
        if bb == bb and (vb > bb or vb != vb):
            kb, bb = i, vb
    if kf < 0:
        return False
    if bf >= bb:
        f0 = freq_hz[zero + kf]
    else:
        f0 = -freq_hz[zero - kb]
    df = freq_hz[1] - freq_hz[0]
    for side in range(2):
        f = f0 if side == 0 else -f0
        k = _argmax_near(amp, freq_hz, f, df)
        if k < 0 or amp[k] != amp[k]:
            fk, ak = math.nan, math.nan
        elif hann:
            fk, ak = _hann_refine(freq_hz, amp, k, df)
        else:
            fk, ak = freq_hz[k], float(amp[k])
        out[2 * side] = fk
        out[2 * side + 1] = ak
    return True


@njit(cache=True)
def band_medians(freq_hz: np.ndarray, amp: np.ndarray, k0: int, k1: int, fc_hz: float,
                 near_hz: float, out: np.ndarray) -> int:
    """Median of each row of ``amp`` over the bins ``k0 ≤ k < k1`` with ``|f − fc| > near``.

    ``out[c]`` receives the median of row ``c`` over those bins -- NaN if one
    of them is NaN; for an even count the two middle values are summed in
    ``amp``'s precision and halved, as ``np.median`` does -- when there are at
    least 8 bins; otherwise ``out`` is left as it is.  Returns the number of
    bins.  Twin: :func:`postproc._kernels._twins.band_medians_py`.
    """
    sel = np.empty(max(k1 - k0, 0), dtype=np.int64)
    cnt = 0
    for k in range(k0, k1):
        if abs(freq_hz[k] - fc_hz) > near_hz:
            sel[cnt] = k
            cnt += 1
    if cnt < 8:
        return cnt
    buf = np.empty(cnt, dtype=amp.dtype)
    mid = cnt // 2
    for c in range(amp.shape[0]):
        bad = False
        for i in range(cnt):
            v = amp[c, sel[i]]
            if v != v:
                bad = True
                break
            buf[i] = v
        if bad:
            out[c] = math.nan
            continue
        # the middle value(s) by selection, not a full sort
        part = np.partition(buf, mid)
        if cnt % 2:
            out[c] = part[mid]
        else:
            out[c] = (part[:mid].max() + part[mid]) * 0.5
    return cnt
