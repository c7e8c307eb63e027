"""Plain-Python/NumPy twins of the compiled kernels of :mod:`postproc._kernels`.

Each twin computes what its kernel computes the slow, obvious way (vectorised
NumPy, ``numpy.linalg``, per-sample trigonometry), written independently of
the kernel's loop structure so that comparing the two checks the algorithm as
well as the compilation.  :data:`TWINS` maps every kernel (``"module.name"``)
to its twin; ``tests/postproc/test_kernels.py`` fails for a compiled kernel
that is not registered here, and compares each pair on the same inputs.
Nothing in the production code imports this module.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from postproc._kernels import block, linalg, spectra, sync, tach
from postproc._kernels.tach import STRAIGHT_EDGE


def edge_start_py(y: np.ndarray, k: np.ndarray, threshold: float) -> np.ndarray:
    """Plain-NumPy twin of :func:`edge_start` (vectorised over edges)."""
    n = y.size
    y0 = y[k - 1]
    y1 = y[k]
    with np.errstate(invalid="ignore", divide="ignore"):
        s_lin = np.where(y1 != y0, (threshold - y0) / np.where(y1 != y0, y1 - y0, 1.0), 1.0)
    s_lin = np.where(np.isfinite(s_lin), np.clip(s_lin, 0.0, 1.0), 1.0)
    has4 = (k >= 2) & (k + 1 < n)
    ym = y[np.where(has4, k - 2, 0)]
    yp = y[np.where(has4, k + 1, 0)]
    c0 = y0
    c1 = -ym / 3.0 - y0 / 2.0 + y1 - yp / 6.0
    c2 = ym / 2.0 - y0 + y1 / 2.0
    c3 = -ym / 6.0 + y0 / 2.0 - y1 / 2.0 + yp / 6.0
    s = s_lin.copy()
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        for _ in range(4):
            p = ((c3 * s + c2) * s + c1) * s + c0 - threshold
            dp = (3.0 * c3 * s + 2.0 * c2) * s + c1
            s = np.where(dp != 0.0, s - p / np.where(dp != 0.0, dp, 1.0), np.nan)
        good = has4 & np.isfinite(s) & (s >= 0.0) & (s <= 1.0)
    return np.where(good, s, s_lin)


def _interp_py(yw: np.ndarray, s: float, half: int) -> tuple[float, float]:
    """Twin of :func:`_interp` (vectorised over taps, derivative by central difference)."""
    def value(ss: float) -> float:
        d = ss - (np.arange(2 * half) - half + 1)
        x = d / half
        w = np.where(np.abs(x) < 1.0, np.sinc(d) * (0.5 + 0.5 * np.cos(np.pi * x)), 0.0)
        return float(np.sum(w * yw) / np.sum(w))

    h = 1e-6
    return value(s), (value(s + h) - value(s - h)) / (2 * h)


def edge_refine_py(y: np.ndarray, k: np.ndarray, s0: np.ndarray, threshold: float,
                   half: int) -> np.ndarray:
    """Plain-Python twin of :func:`edge_refine`."""
    n = y.size
    out = np.array(s0, dtype=np.float64, copy=True)
    for e in range(k.size):
        ref = int(k[e]) - 1
        lo = ref - half + 1
        if lo < 0 or ref + half >= n:
            continue
        yw = np.asarray(y[lo : lo + 2 * half], dtype=np.float64)
        if not np.isfinite(yw).all():
            continue
        second = np.diff(yw[half - 2 : half + 2], 2)
        if np.max(np.abs(second)) < STRAIGHT_EDGE * abs(yw[half] - yw[half - 1]):
            continue
        s = float(s0[e])
        good = True
        for _ in range(4):
            p, dp = _interp_py(yw, s, half)
            if dp == 0.0 or not math.isfinite(dp):
                good = False
                break
            s -= (p - threshold) / dp
        if good and math.isfinite(s) and -0.5 <= s <= 1.5:
            out[e] = s
    return out


def _design_rows(coef: np.ndarray, tc: float, half: float, dt: float, steps: np.ndarray,
                 q: int, out: np.ndarray) -> None:
    """The default sync design (rows × samples), evaluated directly with per-sample trig.

    Rows 0–2: Legendre P0, P1, P2 of the scaled sample index (drift of the
    mean); rows ``3 + 2i``, ``4 + 2i``: ``cos, sin(steps[i] · θ / q)`` with the
    rotor angle ``θ = 2π k(t)``, ``k`` the Chebyshev series ``coef`` in
    ``u = (t − tc) / half``, ``t = s · dt``.
    """
    n = out.shape[1]
    u = np.linspace(-1.0, 1.0, n)
    out[0] = 1.0
    out[1] = u
    out[2] = 1.5 * u * u - 0.5
    k = np.polynomial.chebyshev.chebval((np.arange(n) * dt - tc) / half, coef)
    for i, m in enumerate(steps):
        ang = 2.0 * np.pi * k * (int(m) / q)
        out[3 + 2 * i] = np.cos(ang)
        out[4 + 2 * i] = np.sin(ang)


def offset_count_nan_py(raw: np.ndarray, offset: float, out: np.ndarray) -> int:
    """Plain-NumPy twin of :func:`offset_count_nan`."""
    np.add(raw, offset, out=out, dtype=np.float64)
    return int(np.isnan(out).sum())


def trigger_rises_py(y: np.ndarray, threshold: float, hysteresis: float, min_samples: float
                     ) -> tuple[np.ndarray, int, int, int]:
    """Plain-NumPy twin of :func:`trigger_rises` (state array, then run surgery)."""
    n = y.size
    hi = y > threshold
    lo = y <= threshold - hysteresis
    idx = np.where(hi | lo, np.arange(n), -1)
    np.maximum.accumulate(idx, out=idx)
    state = np.zeros(n, dtype=bool)
    state[idx >= 0] = hi[idx[idx >= 0]]
    d = np.diff(state.astype(np.int8))
    starts = list(np.flatnonzero(d == 1) + 1)
    stops = list(np.flatnonzero(d == -1) + 1)
    if n and state[0]:
        starts.insert(0, 0)
    if n and state[-1]:
        stops.append(n)
    runs = [(a, b) for a, b in zip(starts, stops, strict=True)
            if not (min_samples > 0 and a > 0 and b < n and (b - a) < min_samples)]
    if min_samples > 0 and len(runs) > 1:
        merged = [runs[0]]
        for a, b in runs[1:]:
            if a - merged[-1][1] < min_samples:
                merged[-1] = (merged[-1][0], b)
            else:
                merged.append((a, b))
        runs = merged
    first = 1 if runs and runs[0][0] == 0 else 0
    rises = np.array([a for a, _ in runs[first:]], dtype=np.int64)
    return rises, len(runs), first, (int(runs[0][1]) if runs else -1)


def design_fit_py(coef: np.ndarray, tc: float, half: float, dt: float, steps: np.ndarray,
                  q: int, x: np.ndarray, g: np.ndarray) -> None:
    """Plain-NumPy twin of :func:`design_fit` (the whole design, float64 products)."""
    m = g.shape[0]
    basis = np.empty((m, x.shape[1]))
    _design_rows(coef, tc, half, dt, steps, q, basis)
    g[:, :m] = basis @ basis.T
    g[:, m:] = basis @ np.asarray(x, dtype=np.float64).T


def probe_pass_py(raw: np.ndarray, scale: float, offset: float, i0: int, i1: int,
                  out: np.ndarray, res: np.ndarray, k: int) -> None:
    """Plain-NumPy twin of :func:`probe_pass`."""
    out[:] = np.asarray(raw, dtype=np.float64) * scale + offset
    xx = out.astype(np.float64)
    a = min(max(i0, 0), xx.size)
    res[k] = (xx.sum(), xx[a:max(i1, a)].sum(), np.isnan(xx).sum())


def level_span_py(x: np.ndarray, frac: float) -> tuple[float, float, int]:
    """Plain-NumPy twin of :func:`level_span` (``nanmin``/``nanmax``, a boolean count)."""
    if not np.any(~np.isnan(x)):
        return math.nan, math.nan, 0
    lo, hi = float(np.nanmin(x)), float(np.nanmax(x))
    swing = hi - lo
    if not (math.isfinite(swing) and swing > 0):
        return lo, hi, 0
    return lo, hi, int(np.count_nonzero((x > lo + frac * swing) & (x < hi - frac * swing)))


def spectrum_finish_py(spec: np.ndarray, scale: float, wk: np.ndarray, wspec: np.ndarray,
                       means: np.ndarray, halve_last: bool, out: np.ndarray) -> None:
    """Plain-NumPy twin of :func:`spectrum_finish`."""
    if means.size:
        spec[:, wk] -= means.astype(np.float32)[:, None] * wspec
    out[:] = np.abs(spec) * np.float32(scale)
    out[:, 0] *= 0.5
    if halve_last:
        out[:, -1] *= 0.5


def hann_peaks_py(freq_hz: np.ndarray, amp: np.ndarray, a: int, b: int, out: np.ndarray) -> None:
    """Plain-Python twin of :func:`hann_peaks` (row by row, scalar arithmetic).

    The Hann kernel's closed form: a tone ``δ`` bins from bin ``k`` reads
    ``A·sinc(δ)/(1 − δ²)`` there and the neighbour ratio gives
    ``δ = ±(2α − 1)/(α + 1)``.
    """
    df = float(freq_hz[1] - freq_hz[0])
    for c, row in enumerate(amp):
        seg = np.asarray(row[a:b], dtype=np.float64)
        if not np.all(np.isfinite(seg)):
            out[c] = math.nan
            continue
        k = a + int(np.argmax(seg))
        ak = float(row[k])
        if k <= 0 or k >= row.size - 1 or ak <= 0:
            out[c] = (freq_hz[k], ak)
            continue
        left, right = float(row[k - 1]), float(row[k + 1])
        sign = 1.0 if right >= left else -1.0
        alpha = max(left, right) / ak
        delta = min(max(sign * (2 * alpha - 1) / (alpha + 1), -0.5), 0.5)
        sinc = float(np.sinc(delta))
        out[c] = (freq_hz[k] + delta * df, ak * (1 - delta * delta) / sinc)


def full_amp_py(xf: np.ndarray, yf: np.ndarray, w_sum: float, out: np.ndarray) -> None:
    """Plain-NumPy twin of :func:`full_amp` (complex sums, ``np.abs``, index reversal)."""
    n = out.shape[1]
    fwd = np.abs(xf + 1j * yf)
    bwd = np.abs(np.conj(xf) + 1j * np.conj(yf))
    lo = n // 2
    out[:, lo:] = fwd[:, : n - lo]
    out[:, :lo] = bwd[:, lo - np.arange(lo)]
    out /= out.dtype.type(w_sum)


def _near_py(freq_hz: np.ndarray, amp: np.ndarray, f_hz: float, hann: bool) -> tuple[float, float]:
    df = float(freq_hz[1] - freq_hz[0])
    k0 = int(np.clip(np.rint((f_hz - freq_hz[0]) / df), 0, freq_hz.size - 1))
    lo, hi = max(k0 - 1, 1), min(k0 + 2, freq_hz.size - 1)
    if hi <= lo:
        return math.nan, math.nan
    k = lo + int(np.argmax(amp[lo:hi]))
    if np.isnan(amp[k]):
        return math.nan, math.nan
    if not hann:
        return float(freq_hz[k]), float(amp[k])
    out = np.empty((1, 2))
    hann_peaks_py(freq_hz, amp[None, :], k, k + 1, out)
    return float(out[0, 0]), float(out[0, 1])


def whirl_search_py(freq_hz: np.ndarray, amp: np.ndarray, zero: int, lo_hz: float, hi_hz: float,
                    hann: bool, out: np.ndarray) -> bool:
    """Plain-NumPy twin of :func:`whirl_search` (mirrored halves, ``np.argmax`` over the band)."""
    f_pos, a_pos = freq_hz[zero:], amp[zero:]
    f_neg, a_neg = -freq_hz[zero::-1], amp[zero::-1]
    m = min(f_pos.size, f_neg.size)
    band = np.flatnonzero((f_pos[:m] >= lo_hz) & (f_pos[:m] <= hi_hz))
    if band.size == 0:
        return False
    kf = int(band[np.argmax(a_pos[band])])
    kb = int(band[np.argmax(a_neg[band])])
    f0 = float(f_pos[kf] if a_pos[kf] >= a_neg[kb] else f_neg[kb])
    out[:2] = _near_py(freq_hz, amp, f0, hann)
    out[2:] = _near_py(freq_hz, amp, -f0, hann)
    return True


def band_medians_py(freq_hz: np.ndarray, amp: np.ndarray, k0: int, k1: int, fc_hz: float,
                    near_hz: float, out: np.ndarray) -> int:
    """Plain-NumPy twin of :func:`band_medians` (``np.median`` of the selected columns)."""
    sel = np.flatnonzero(np.abs(freq_hz[k0:k1] - fc_hz) > near_hz) + k0
    if sel.size >= 8:
        out[:] = np.median(amp[:, sel], axis=1)
    return int(sel.size)


def interval_median_py(times: np.ndarray, tol: float) -> tuple[float, bool]:
    """Plain-NumPy twin of :func:`interval_median` (the ratio test of the old code)."""
    d = np.diff(times)
    period = float(np.median(d))
    ratio = d / period
    return period, bool(np.all((ratio > 1.0 - tol) & (ratio < 1.0 + tol)))


def window_rows_py(x: np.ndarray, w: np.ndarray, out: np.ndarray, means: np.ndarray) -> None:
    """Plain-NumPy twin of :func:`window_rows`."""
    out[:] = x * w
    means[:] = np.asarray(x, dtype=np.float64).mean(axis=1)


def pulse_fit_py(t: np.ndarray, r: np.ndarray) -> tuple[float, float]:
    """Plain-NumPy twin of :func:`pulse_fit`."""
    rf = np.asarray(r, dtype=np.float64)
    span = t[-1] - t[0]
    speed = (rf[-1] - rf[0]) / span if span > 0 else math.nan
    change = math.nan
    if t.size >= 3 and span > 0:
        k_span = max(rf[-1] - rf[0], 1.0)
        v = (rf - 0.5 * (rf[0] + rf[-1])) / k_span
        vander = np.stack((np.ones_like(v), v, v * v), axis=1)
        c = np.linalg.solve(vander.T @ vander, vander.T @ (t - t[0]))
        dtdk0 = (c[1] + 2 * c[2] * v[0]) / k_span
        dtdk1 = (c[1] + 2 * c[2] * v[-1]) / k_span
        change = 1.0 / dtdk1 - 1.0 / dtdk0
    return float(speed), float(change)


def spd_solve_py(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Plain-NumPy twin of :func:`spd_solve` (LU, ``numpy.linalg.solve``)."""
    return np.linalg.solve(a, b)


def angle_fit_py(t: np.ndarray, r: np.ndarray, rms_tol: float, max_degree: int
                 ) -> tuple[np.ndarray, float, float, float]:
    """Plain-NumPy twin of :func:`angle_fit`."""
    n = t.size
    deg = 1 if n < 4 else (2 if n < 8 else 3)
    max_deg = max(deg, min(max_degree, n // 4))
    tc = 0.5 * (t[0] + t[-1])
    half = 0.5 * (t[-1] - t[0])
    u = (t - tc) / half
    rf = np.asarray(r, dtype=np.float64)
    while True:
        coef, rms = cheb_fit_py(u, rf, deg)
        if rms <= rms_tol or deg >= max_deg:
            return coef, float(tc), float(half), rms
        deg += 1


def fit_phasors_py(g: np.ndarray, m: int, cos_rows: np.ndarray, out: np.ndarray) -> None:
    """Plain-NumPy twin of :func:`fit_phasors`."""
    coef = np.linalg.solve(g[:, :m], g[:, m:])
    out[:] = (coef[cos_rows] - 1j * coef[cos_rows + 1]).T


def cheb_fit_py(u: np.ndarray, r: np.ndarray, deg: int) -> tuple[np.ndarray, float]:
    """Plain-NumPy twin of :func:`cheb_fit` (the code of ``postproc.sync._angle_fit``)."""
    vander = np.polynomial.chebyshev.chebvander(u, deg)
    coef = np.linalg.solve(vander.T @ vander, vander.T @ r)
    resid = r - vander @ coef
    return coef, float(np.sqrt(np.mean(resid**2)))


TWINS: dict[str, Callable[..., object]] = {
    "block.level_span": level_span_py,
    "block.probe_pass": probe_pass_py,
    "block.window_rows": window_rows_py,
    "spectra.band_medians": band_medians_py,
    "spectra.full_amp": full_amp_py,
    "spectra.hann_peaks": hann_peaks_py,
    "spectra.whirl_search": whirl_search_py,
    "spectra.spectrum_finish": spectrum_finish_py,
    "sync.angle_fit": angle_fit_py,
    "linalg.cheb_fit": cheb_fit_py,
    "sync.design_fit": design_fit_py,
    "sync.fit_phasors": fit_phasors_py,
    "linalg.spd_solve": spd_solve_py,
    "tach.edge_refine": edge_refine_py,
    "tach.edge_start": edge_start_py,
    "tach.interval_median": interval_median_py,
    "tach.offset_count_nan": offset_count_nan_py,
    "tach.pulse_fit": pulse_fit_py,
    "tach.trigger_rises": trigger_rises_py,
}
"""Twin of every public compiled kernel, by ``"module.name"`` in :mod:`postproc._kernels`."""

KERNEL_MODULES = {"block": block, "linalg": linalg, "spectra": spectra, "sync": sync, "tach": tach}
"""The kernel modules whose public ``@njit`` functions must all have a twin in :data:`TWINS`."""
