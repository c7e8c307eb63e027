"""Compiled numerical kernels of :mod:`postproc` (private).

Rules for this module
---------------------
* Every kernel is ``@njit(cache=True)``: the compile cost (about a second)
  is paid once per machine, later processes load it from the cache.
* float64 / int64 NumPy arrays and scalars only -- no Python objects, no
  optional arguments, no exceptions raised inside a kernel; callers check
  their input before calling.
* Every kernel ``name`` has a plain-Python/NumPy twin ``name_py`` computing
  the same thing the slow, obvious way; ``tests/postproc/test_tach.py``
  checks one against the other.
* A kernel is here only because profiling showed it pays (per 0.2 s window
  at 100 kHz, 2 kHz speed, one core): the vectorised NumPy
  :func:`edge_refine` cost ~2 ms (kernel 0.3 ms); the NumPy Schmitt trigger
  and pulse-width clean-up ~0.4 ms (:func:`trigger_rises` 0.04 ms); the
  design matrix with per-sample trig ~4.6 ms (:func:`design_basis` 0.45 ms);
  its Gram matrix and projections with a multi-threaded BLAS on the loaded
  machine up to 10x slower than one core (:func:`gram`, :func:`project`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "EDGE_HALF_TAPS",
    "STRAIGHT_EDGE",
    "edge_start",
    "edge_start_py",
    "design_basis",
    "design_basis_py",
    "design_fit",
    "design_fit_py",
    "trigger_rises",
    "trigger_rises_py",
    "offset_count_nan",
    "offset_count_nan_py",
    "edge_refine",
    "edge_refine_py",
    "gram",
    "gram_py",
    "project",
    "project_py",
    "spd_solve",
    "spd_solve_py",
    "cheb_fit",
    "cheb_fit_py",
    "angle_fit",
    "angle_fit_py",
    "fit_phasors",
    "fit_phasors_py",
    "interval_median",
    "interval_median_py",
    "spectrum_finish",
    "spectrum_finish_py",
    "pulse_fit",
    "pulse_fit_py",
    "hann_peaks",
    "hann_peaks_py",
    "to_metres",
    "to_metres_py",
    "window_sums",
    "window_sums_py",
    "window_rows",
    "window_rows_py",
]

EDGE_HALF_TAPS = 8
"""Half-length of the windowed-sinc edge interpolator (16 taps)."""

STRAIGHT_EDGE = 0.02
"""An edge whose second differences around the crossing are below this fraction
of the sample step is straight: its crossing is left to the linear/cubic estimate."""


@njit(cache=True)
def _interp(yw: np.ndarray, s: float, half: int, cmv: np.ndarray, smv: np.ndarray
            ) -> tuple[float, float]:
    """Hann-windowed-sinc interpolant of ``yw`` at ``s`` and its derivative.

    ``yw[j]`` is the sample at offset ``m = j - half + 1`` from the reference
    sample; weights are normalised to sum 1 (exact for constants).  With
    ``d = s - m`` the trigonometry is shared between taps:
    ``sin(πd) = (-1)^m sin(πs)`` and ``cos(πd/half)`` by the angle-sum rule,
    so one iteration costs four trig calls, not sixty-four (``cmv``, ``smv``
    hold ``cos(π m / half)``, ``sin(π m / half)`` per tap).
    """
    sps = math.sin(math.pi * s)
    cps = math.cos(math.pi * s)
    a = math.pi / half
    sa = math.sin(a * s)
    ca = math.cos(a * s)
    sw = 0.0
    swy = 0.0
    sdw = 0.0
    sdwy = 0.0
    for j in range(2 * half):
        m = j - half + 1
        d = s - m
        if abs(d) >= half:
            continue
        sign = 1.0 if m % 2 == 0 else -1.0
        if abs(d) < 1e-12:
            sinc = 1.0
            dsinc = 0.0
        else:
            inv = 1.0 / (math.pi * d)
            sinc = sign * sps * inv
            dsinc = (sign * cps - sinc) * math.pi * inv
        cm = cmv[j]
        sm = smv[j]
        cosx = ca * cm + sa * sm          # cos(a d)
        sinx = sa * cm - ca * sm          # sin(a d)
        h = 0.5 + 0.5 * cosx
        dh = -0.5 * a * sinx
        w = sinc * h
        dw = dsinc * h + sinc * dh
        sw += w
        swy += w * yw[j]
        sdw += dw
        sdwy += dw * yw[j]
    p = swy / sw
    dp = (sdwy * sw - swy * sdw) / (sw * sw)
    return p, dp


@njit(cache=True)
def edge_start(y: np.ndarray, k: np.ndarray, threshold: float) -> np.ndarray:
    """First estimates of threshold crossings between samples ``k - 1`` and ``k``.

    Linear interpolation, then four Newton steps on the 4-point Lagrange
    cubic through ``y[k-2] … y[k+1]``; the linear value is kept where the
    neighbours are missing or NaN or the cubic leaves ``[0, 1]``.  Positions
    are in samples after ``k - 1``.
    """
    n = y.size
    out = np.empty(k.size)
    for e in range(k.size):
        i = k[e]
        y0 = y[i - 1]
        y1 = y[i]
        s_lin = (threshold - y0) / (y1 - y0) if y1 != y0 else 1.0
        if not math.isfinite(s_lin):
            s_lin = 1.0
        s_lin = min(max(s_lin, 0.0), 1.0)
        out[e] = s_lin
        if i < 2 or i + 1 >= n:
            continue
        ym = y[i - 2]
        yp = y[i + 1]
        c0 = y0
        c1 = -ym / 3.0 - y0 / 2.0 + y1 - yp / 6.0
        c2 = ym / 2.0 - y0 + y1 / 2.0
        c3 = -ym / 6.0 + y0 / 2.0 - y1 / 2.0 + yp / 6.0
        s = s_lin
        for _ in range(4):
            p = ((c3 * s + c2) * s + c1) * s + c0 - threshold
            dp = (3.0 * c3 * s + 2.0 * c2) * s + c1
            s = s - p / dp if dp != 0.0 else math.nan
        if math.isfinite(s) and 0.0 <= s <= 1.0:
            out[e] = s
    return out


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


_NEWTON_DONE = 1e-6
"""Newton step (samples) below which :func:`edge_refine` stops iterating: Newton converges
quadratically from the cubic start, so what the skipped steps would still move is ~1e-12
sample (1e-17 s at 100 kHz); typically three steps instead of four."""


@njit(cache=True)
def edge_refine(y: np.ndarray, k: np.ndarray, s0: np.ndarray, threshold: float,
                half: int) -> np.ndarray:
    """Refine threshold crossings on a band-limited reconstruction of the signal.

    Parameters
    ----------
    y
        Signal samples (float64).
    k
        For each crossing, the first sample above the threshold (int64);
        the crossing lies between ``k - 1`` and ``k``.
    s0
        Starting estimates of the crossing, in samples after ``k - 1``.
    threshold
        Crossing level.
    half
        Half-length of the interpolator (taps ``k-half … k+half-1``).

    Returns
    -------
    ndarray
        Refined positions (samples after ``k - 1``); ``s0`` where the taps
        leave the signal, contain NaN, the edge is straight around the
        crossing (:data:`STRAIGHT_EDGE`), or Newton leaves ``[-0.5, 1.5]``.
    """
    n = y.size
    out = s0.copy()
    yw = np.empty(2 * half)
    cmv = np.empty(2 * half)
    smv = np.empty(2 * half)
    for j in range(2 * half):
        cmv[j] = math.cos(math.pi * (j - half + 1) / half)
        smv[j] = math.sin(math.pi * (j - half + 1) / half)
    for e in range(k.size):
        ref = k[e] - 1
        lo = ref - half + 1
        if lo < 0 or ref + half >= n:
            continue
        finite = True
        for j in range(2 * half):
            v = y[lo + j]
            if not math.isfinite(v):
                finite = False
                break
            yw[j] = v
        if not finite:
            continue
        # a straight edge (second differences of the 4 samples around the
        # crossing below 2 % of the step) is already located exactly by the
        # start estimate; reconstruction would only add the corners' ripple
        slope = abs(yw[half] - yw[half - 1])
        bend = max(abs(yw[half + 1] - 2.0 * yw[half] + yw[half - 1]),
                   abs(yw[half] - 2.0 * yw[half - 1] + yw[half - 2]))
        if bend < STRAIGHT_EDGE * slope:
            continue
        s = s0[e]
        good = True
        for _ in range(4):
            p, dp = _interp(yw, s, half, cmv, smv)
            if dp == 0.0 or not math.isfinite(dp):
                good = False
                break
            step = (p - threshold) / dp
            s -= step
            if abs(step) < _NEWTON_DONE:
                break  # converged: see _NEWTON_DONE
        if good and math.isfinite(s) and -0.5 <= s <= 1.5:
            out[e] = s
    return out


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


# --------------------------------------------------------------------------- least squares


_GRAM_BLOCK = 256
"""Samples summed in float32 before the float64 total in :func:`gram`."""


@njit(cache=True, fastmath=True)
def gram(basis: np.ndarray) -> np.ndarray:
    """``basis @ basis.T`` (float64) for a float32 (rows × samples) basis, one core.

    Written out because a multi-threaded BLAS on a loaded 2-core machine
    took ten times longer for this small product than one core does.  The
    products are summed in float32 over blocks of 256 samples (8-wide SIMD;
    ``fastmath`` lets the sums vectorise) and the block sums in float64:
    ~1e-9 relative difference from the float64 twin for bases of unit-size
    cos/sin rows.
    """
    m, n = basis.shape
    g = np.empty((m, m))
    for i in range(m):
        for j in range(i, m):
            tot = 0.0
            for s0 in range(0, n, _GRAM_BLOCK):
                s1 = min(s0 + _GRAM_BLOCK, n)
                acc = np.float32(0.0)
                for s in range(s0, s1):
                    acc += basis[i, s] * basis[j, s]
                tot += acc
            g[i, j] = tot
            g[j, i] = tot
    return g


def gram_py(basis: np.ndarray) -> np.ndarray:
    """Plain-NumPy twin of :func:`gram` (float64 throughout)."""
    b = np.asarray(basis, dtype=np.float64)
    return b @ b.T


@njit(cache=True, fastmath=True)
def project(basis: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``basis @ x`` for a (rows × samples) basis and one float64 signal, one core.

    Accumulated in float64 whatever the basis dtype (float32 here: rounding
    the unit-size basis to float32 changes the projections by ~1e-8 relative).
    """
    m, n = basis.shape
    out = np.empty(m)
    for i in range(m):
        acc = 0.0
        for s in range(n):
            acc += basis[i, s] * x[s]
        out[i] = acc
    return out


def project_py(basis: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Plain-NumPy twin of :func:`project` (float64 throughout)."""
    return np.asarray(basis, dtype=np.float64) @ x


# --------------------------------------------------------------------------- full design


_ROT_BLOCK = 16
"""Samples between exact re-evaluations of the rotor-angle phasor in :func:`design_basis`
(the neglected third difference of a 40 s coast-down costs < 1e-11 rad per block)."""


@njit(cache=True)
def _cheb(coef: np.ndarray, u: float) -> float:
    """Chebyshev series ``Σ c_j T_j(u)`` by Clenshaw's recurrence."""
    b1 = 0.0
    b2 = 0.0
    for j in range(coef.size - 1, 0, -1):
        b1, b2 = 2.0 * u * b1 - b2 + coef[j], b1
    return u * b1 - b2 + coef[0]


@njit(cache=True)
def design_basis(coef: np.ndarray, tc: float, half: float, dt: float, steps: np.ndarray,
                 q: int, out: np.ndarray) -> None:
    """Fill the least-squares design (rows × samples) of the default sync estimator.

    Rows 0–2: Legendre P0, P1, P2 of the scaled sample index (drift of the
    mean).  Rows ``3 + 2i``, ``4 + 2i``: ``cos, sin(steps[i] · θ / q)`` where
    the rotor angle ``θ = 2π k(t)`` and ``k`` is the Chebyshev series
    ``coef`` in ``u = (t − tc) / half``, ``t = s · dt``.

    The phasor ``exp(iθ/q)`` is evaluated exactly every 16 samples and
    advanced in between by a rotation that is itself rotated by the second
    difference of the angle (exact for a quadratic angle; the cubic and
    higher terms of a coast-down contribute < 1e-11 rad over a block), so
    there are no per-sample trig calls; the harmonics follow by complex
    multiplication, one row at a time.
    """
    n = out.shape[1]
    scale = 2.0 / (n - 1) if n > 1 else 0.0
    for s in range(n):
        u = s * scale - 1.0
        out[0, s] = 1.0
        out[1, s] = u
        out[2, s] = 1.5 * u * u - 0.5
    if steps.size == 0:
        return
    w = 2.0 * math.pi / q
    zr = np.empty(n)
    zi = np.empty(n)
    for s0 in range(0, n, _ROT_BLOCK):
        p0 = w * _cheb(coef, (s0 * dt - tc) / half)
        p1 = w * _cheb(coef, ((s0 + 1) * dt - tc) / half)
        p2 = w * _cheb(coef, ((s0 + 2) * dt - tc) / half)
        d1 = p1 - p0
        d2 = p2 - 2.0 * p1 + p0
        cr = math.cos(p0)
        ci = math.sin(p0)
        rr = math.cos(d1)
        ri = math.sin(d1)
        vr = math.cos(d2)
        vi = math.sin(d2)
        for s in range(s0, min(s0 + _ROT_BLOCK, n)):
            zr[s] = cr
            zi[s] = ci
            cr, ci = cr * rr - ci * ri, cr * ri + ci * rr
            rr, ri = rr * vr - ri * vi, rr * vi + ri * vr
    pr = np.ones(n)
    pi = np.zeros(n)
    m_done = 0
    for i in range(steps.size):
        while m_done < steps[i]:
            for s in range(n):
                a = pr[s]
                b = pi[s]
                pr[s] = a * zr[s] - b * zi[s]
                pi[s] = a * zi[s] + b * zr[s]
            m_done += 1
        row = 3 + 2 * i
        for s in range(n):
            out[row, s] = pr[s]
            out[row + 1, s] = pi[s]


def design_basis_py(coef: np.ndarray, tc: float, half: float, dt: float, steps: np.ndarray,
                    q: int, out: np.ndarray) -> None:
    """Plain-NumPy twin of :func:`design_basis` (direct evaluation, per-sample trig)."""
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


# --------------------------------------------------------------------------- tach trigger


@njit(cache=True)
def offset_count_nan(raw: np.ndarray, offset: float, out: np.ndarray) -> int:
    """``out = raw + offset`` in float64 and the number of NaN samples, one pass.

    The tach's first step (the VI's Offset) with the NaN check folded in.
    Plain-NumPy twin: :func:`offset_count_nan_py`.
    """
    n_nan = 0
    for s in range(raw.size):
        v = np.float64(raw[s]) + offset
        out[s] = v
        if v != v:
            n_nan += 1
    return n_nan


def offset_count_nan_py(raw: np.ndarray, offset: float, out: np.ndarray) -> int:
    """Plain-NumPy twin of :func:`offset_count_nan`."""
    np.add(raw, offset, out=out, dtype=np.float64)
    return int(np.isnan(out).sum())


@njit(cache=True)
def trigger_rises(y: np.ndarray, threshold: float, hysteresis: float, min_samples: float
                  ) -> tuple[np.ndarray, int, int, int]:
    """Schmitt trigger, minimum pulse width and rising edges in one pass.

    Same rules as :func:`trigger_rises_py`: the state goes high when
    ``y > threshold`` and low when ``y <= threshold − hysteresis`` (NaN
    holds it; low before the first decision); interior high runs shorter
    than ``min_samples`` are dropped, then interior low gaps shorter than it
    between the remaining runs are bridged.

    Returns
    -------
    rises, n_runs, first_state, first_stop
        Indices ``k >= 1`` where the cleaned state goes high (``y[k-1]`` is
        the last low sample), the number of high runs after cleaning, the
        cleaned state at sample 0 (1 = high) and the end (exclusive) of the
        first high run (-1 if there is none).
    """
    n = y.size
    starts = np.empty(n // 2 + 1, dtype=np.int64)
    stops = np.empty(n // 2 + 1, dtype=np.int64)
    nr = 0
    state = False
    lo_level = threshold - hysteresis
    for s in range(n):
        v = y[s]
        if v > threshold:
            if not state:
                starts[nr] = s
                state = True
        elif v <= lo_level:
            if state:
                stops[nr] = s
                nr += 1
                state = False
    if state:
        stops[nr] = n
        nr += 1
    # drop short interior high runs
    keep = 0
    for j in range(nr):
        a = starts[j]
        b = stops[j]
        if min_samples > 0 and a > 0 and b < n and (b - a) < min_samples:
            continue
        starts[keep] = a
        stops[keep] = b
        keep += 1
    nr = keep
    # bridge short interior low gaps
    if min_samples > 0 and nr > 1:
        keep = 0
        for j in range(1, nr):
            if starts[j] - stops[keep] < min_samples:
                stops[keep] = stops[j]
            else:
                keep += 1
                starts[keep] = starts[j]
                stops[keep] = stops[j]
        nr = keep + 1
    first = 1 if (nr > 0 and starts[0] == 0) else 0
    count = nr - first
    rises = np.empty(count, dtype=np.int64)
    for j in range(count):
        rises[j] = starts[j + first]
    stop0 = stops[0] if nr > 0 else -1
    return rises, nr, first, stop0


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



# --------------------------------------------------------------------------- fused fit


_FIT_BLOCK = 1024
"""Samples of the design generated at a time by :func:`design_fit` (a multiple of
``_FIT_ROT``; the block, ~20 rows × 1024 float32 = 80 KB, stays in the L2 cache;
1024 rather than 512 halves the per-block overhead: 8 % of the kernel's time)."""

_FIT_ROT = 64
"""Samples between exact re-evaluations of the rotor-angle phasor in :func:`design_fit`
(the neglected third difference of the angle: < 1e-9 rad over a block for a 40 s
coast-down at 2 kHz, < 1e-7 rad for a 10 %-per-window run-up)."""


_FIT_SUBS = _FIT_BLOCK // _FIT_ROT


@njit(cache=True, inline="always", fastmath={"reassoc", "contract", "nsz", "arcp"})
def _tile_2x4(a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray, b2: np.ndarray,
              b3: np.ndarray, nb: int, g: np.ndarray, i: int, j: int) -> None:
    """Add the eight products ``a_r · b_c`` over ``nb`` samples to ``g[i + r, j + c]``.

    Six loads feed eight independent float32 accumulators (neither the loads
    nor one accumulator's chain set the pace; 14 of AVX2's 16 registers);
    summed in float32 over the block (8-wide SIMD), the block sums added to
    the float64 ``g`` -- the same scheme as :func:`gram`.  No ``nnan`` in the
    fastmath flags: a NaN sample makes its sums NaN (that is how
    :func:`postproc.sync.sync_phasors_multi` finds such a signal).
    """
    s0 = s1 = s2 = s3 = np.float32(0.0)
    t0 = t1 = t2 = t3 = np.float32(0.0)
    for s in range(nb):
        u = a0[s]
        v = a1[s]
        x0 = b0[s]
        x1 = b1[s]
        x2 = b2[s]
        x3 = b3[s]
        s0 += u * x0
        s1 += u * x1
        s2 += u * x2
        s3 += u * x3
        t0 += v * x0
        t1 += v * x1
        t2 += v * x2
        t3 += v * x3
    g[i, j] += s0
    g[i, j + 1] += s1
    g[i, j + 2] += s2
    g[i, j + 3] += s3
    g[i + 1, j] += t0
    g[i + 1, j + 1] += t1
    g[i + 1, j + 2] += t2
    g[i + 1, j + 3] += t3


@njit(cache=True, fastmath={"reassoc", "contract", "nsz", "arcp"})
def _gram_tiles(blk: np.ndarray, nb: int, m: int, g: np.ndarray) -> None:
    """Add ``blk[i] · blk[j]`` over the block's ``nb`` samples to ``g[i, j]``, ``i <= j < m``.

    Tiles of two rows ``i`` by four rows ``j`` (:func:`_tile_2x4`); ``blk``
    has zero rows after ``m`` so the tiles need no edge cases, and the
    products computed below the diagonal or with the padding are never read.
    """
    for i in range(0, m, 2):
        for j0 in range(i, m, 4):
            _tile_2x4(blk[i], blk[i + 1], blk[j0], blk[j0 + 1], blk[j0 + 2], blk[j0 + 3], nb, g,
                      i, j0)


@njit(cache=True, fastmath={"reassoc", "contract", "nsz", "arcp"})
def _proj_tiles(blk: np.ndarray, x: np.ndarray, off: int, nb: int, m: int, g: np.ndarray) -> None:
    """Add ``blk[i] · x[c, off:off + nb]`` to ``g[i, m + c]`` for ``i < m`` and every row ``c`` of ``x``.

    The signals are read where they are (no copy into the block): tiles of
    two design rows by four signals (:func:`_tile_2x4`), then one signal at a
    time for the rest.  ``x`` should be C-contiguous (a strided view does not
    vectorise).
    """
    k = x.shape[0]
    for i in range(0, m, 2):
        a0 = blk[i]
        a1 = blk[i + 1]
        c0 = 0
        while c0 + 4 <= k:
            _tile_2x4(a0, a1, x[c0, off:off + nb], x[c0 + 1, off:off + nb],
                      x[c0 + 2, off:off + nb], x[c0 + 3, off:off + nb], nb, g, i, m + c0)
            c0 += 4
        while c0 < k:
            b0 = x[c0, off:off + nb]
            s0 = t0 = np.float32(0.0)
            for s in range(nb):
                x0 = b0[s]
                s0 += a0[s] * x0
                t0 += a1[s] * x0
            g[i, m + c0] += s0
            g[i + 1, m + c0] += t0
            c0 += 1


@njit(cache=True)
def design_fit(coef: np.ndarray, tc: float, half: float, dt: float, steps: np.ndarray,
               q: int, x: np.ndarray, g: np.ndarray) -> None:
    """Gram matrix and projections of the default sync design, never storing the design.

    The design has the rows of :func:`design_basis` (drift P0, P1, P2, then
    ``cos, sin(steps[i] · θ / q)``; ``m = 3 + 2·len(steps)`` rows), generated
    1024 samples at a time, rounded to float32 and multiplied, while in the
    cache, into ``g[:, :m] = B Bᵀ`` and ``g[:, m:] = B xᵀ`` for the ``k``
    float32 signals ``x`` (``k × n``, read in place: pass it C-contiguous,
    a strided view is ~50 % slower); ``g`` is float64 ``(m, m + k)``.  One
    pass over the samples serves every probe of a window.

    Differences from :func:`design_basis`, all far below the float32
    rounding of the design (6e-8): the rotor phasor is re-evaluated exactly
    every 64 samples (not 16), and harmonics two steps apart are reached by
    one multiplication by ``exp(2iθ/q)``.  Plain-NumPy twin:
    :func:`design_fit_py`.
    """
    m = g.shape[0]
    k, n = x.shape
    rows = m + k
    scale = 2.0 / (n - 1) if n > 1 else 0.0
    blk = np.zeros((m + 4, _FIT_BLOCK), dtype=np.float32)   # zero rows after m: tile padding
    acc = np.zeros((m + 1, rows + 4))   # padded: the 2 × 4 tiles run over the edges
    zr = np.empty(_FIT_BLOCK)
    zi = np.empty(_FIT_BLOCK)
    z2r = np.empty(_FIT_BLOCK)
    z2i = np.empty(_FIT_BLOCK)
    pr = np.empty(_FIT_BLOCK)
    pi = np.empty(_FIT_BLOCK)
    cr_ = np.empty(_FIT_SUBS)
    ci_ = np.empty(_FIT_SUBS)
    rr_ = np.empty(_FIT_SUBS)
    ri_ = np.empty(_FIT_SUBS)
    vr_ = np.empty(_FIT_SUBS)
    vi_ = np.empty(_FIT_SUBS)
    zt_r = np.empty((_FIT_ROT, _FIT_SUBS))
    zt_i = np.empty((_FIT_ROT, _FIT_SUBS))
    w = 2.0 * math.pi / q
    for b0 in range(0, n, _FIT_BLOCK):
        nb = min(_FIT_BLOCK, n - b0)
        for s in range(nb):
            u = (b0 + s) * scale - 1.0
            blk[0, s] = 1.0
            blk[1, s] = u
            blk[2, s] = 1.5 * u * u - 0.5
        if steps.size:
            # the rotor phasor of the block's sub-blocks of 64 samples: each exact at its
            # start, then rotated sample by sample; the sub-blocks' recurrences are
            # independent and run interleaved (one dependency chain would wait on
            # every multiplication)
            n_sub = (nb + _FIT_ROT - 1) // _FIT_ROT
            for c in range(n_sub):
                a0 = b0 + c * _FIT_ROT
                p0 = w * _cheb(coef, (a0 * dt - tc) / half)
                p1 = w * _cheb(coef, ((a0 + 1) * dt - tc) / half)
                p2 = w * _cheb(coef, ((a0 + 2) * dt - tc) / half)
                d1 = p1 - p0
                d2 = p2 - 2.0 * p1 + p0
                cr_[c] = math.cos(p0)
                ci_[c] = math.sin(p0)
                rr_[c] = math.cos(d1)
                ri_[c] = math.sin(d1)
                vr_[c] = math.cos(d2)
                vi_[c] = math.sin(d2)
            for c in range(n_sub, _FIT_SUBS):
                cr_[c] = ci_[c] = rr_[c] = ri_[c] = vr_[c] = vi_[c] = 0.0
            for s in range(_FIT_ROT):
                for c in range(_FIT_SUBS):
                    cr = cr_[c]
                    ci = ci_[c]
                    rr = rr_[c]
                    ri = ri_[c]
                    zt_r[s, c] = cr
                    zt_i[s, c] = ci
                    cr_[c] = cr * rr - ci * ri
                    ci_[c] = cr * ri + ci * rr
                    rr_[c] = rr * vr_[c] - ri * vi_[c]
                    ri_[c] = rr * vi_[c] + ri * vr_[c]
            for c in range(n_sub):
                for s in range(_FIT_ROT):
                    j = c * _FIT_ROT + s
                    if j < nb:
                        zr[j] = zt_r[s, c]
                        zi[j] = zt_i[s, c]
            for s in range(nb):
                pr[s] = 1.0
                pi[s] = 0.0
                z2r[s] = zr[s] * zr[s] - zi[s] * zi[s]
                z2i[s] = 2.0 * zr[s] * zi[s]
            m_done = 0
            for i in range(steps.size):
                row = 3 + 2 * i
                br = blk[row]
                bi = blk[row + 1]
                while m_done < steps[i]:
                    # two harmonics at a time by exp(2iθ/q), else one by exp(iθ/q)
                    two = steps[i] - m_done >= 2
                    mr = z2r if two else zr
                    mi = z2i if two else zi
                    for s in range(nb):
                        a = pr[s]
                        b = pi[s]
                        c_ = a * mr[s] - b * mi[s]
                        d_ = a * mi[s] + b * mr[s]
                        pr[s] = c_
                        pi[s] = d_
                        br[s] = c_
                        bi[s] = d_
                    m_done += 2 if two else 1
        if nb < _FIT_BLOCK:
            blk[:, nb:] = 0.0
        _gram_tiles(blk, nb, m, acc)
        _proj_tiles(blk, x, b0, nb, m, acc)
    for i in range(m):
        for j in range(i, rows):
            g[i, j] = acc[i, j]
        for j in range(i):
            g[i, j] = acc[j, i]


def design_fit_py(coef: np.ndarray, tc: float, half: float, dt: float, steps: np.ndarray,
                  q: int, x: np.ndarray, g: np.ndarray) -> None:
    """Plain-NumPy twin of :func:`design_fit` (the whole design, float64 products)."""
    m = g.shape[0]
    basis = np.empty((m, x.shape[1]))
    design_basis_py(coef, tc, half, dt, steps, q, basis)
    g[:, :m] = basis @ basis.T
    g[:, m:] = basis @ np.asarray(x, dtype=np.float64).T


# --------------------------------------------------------------------------- window preparation


@njit(cache=True)
def to_metres(raw: np.ndarray, scale: np.ndarray, offset: np.ndarray, out: np.ndarray) -> None:
    """``out[c] = raw[c] · scale[c] + offset[c]`` in float64, stored in ``out``'s dtype.

    The probe conversion of a whole block of raw float32 samples in one pass
    (``scale = 1 / volts_per_m``, ``offset = dc_offset_m``; see
    :meth:`postproc.model.ChannelInfo.to_displacement_m`).
    """
    k, n = raw.shape
    for c in range(k):
        a = scale[c]
        b = offset[c]
        for s in range(n):
            out[c, s] = raw[c, s] * a + b


def to_metres_py(raw: np.ndarray, scale: np.ndarray, offset: np.ndarray, out: np.ndarray) -> None:
    """Plain-NumPy twin of :func:`to_metres`."""
    out[:] = np.asarray(raw, dtype=np.float64) * scale[:, None] + offset[:, None]


_SUM_FLAGS = {"reassoc", "contract"}
"""fastmath flags for the plain sums: reordering lets them vectorise; no ``nnan``/``ninf``
(NaN must still propagate and be detected)."""


@njit(cache=True, fastmath=_SUM_FLAGS)
def _row_sum(x: np.ndarray, c: int, a: int, b: int) -> float:
    tot = 0.0
    for s in range(a, b):
        tot += np.float64(x[c, s])
    return tot


@njit(cache=True)
def window_sums(x: np.ndarray, i0: int, i1: int, out: np.ndarray) -> None:
    """Per row of ``x``: ``out[c] = (sum, sum of [i0, i1), number of NaN samples)``, float64 sums.

    One pass gives the mean position over the window and over whole
    revolutions, and the NaN check (a NaN makes the sums NaN; the NaNs are
    counted only then).
    """
    k, n = x.shape
    a = min(max(i0, 0), n)
    b = min(max(i1, a), n)
    for c in range(k):
        part = _row_sum(x, c, a, b)
        tot = _row_sum(x, c, 0, a) + part + _row_sum(x, c, b, n)
        n_nan = 0
        if tot != tot:
            for s in range(n):
                v = x[c, s]
                if v != v:
                    n_nan += 1
        out[c, 0] = tot
        out[c, 1] = part
        out[c, 2] = n_nan


def window_sums_py(x: np.ndarray, i0: int, i1: int, out: np.ndarray) -> None:
    """Plain-NumPy twin of :func:`window_sums`."""
    xx = np.asarray(x, dtype=np.float64)
    out[:, 0] = xx.sum(axis=1)
    a = min(max(i0, 0), xx.shape[1])
    out[:, 1] = xx[:, a:max(i1, a)].sum(axis=1)
    out[:, 2] = np.isnan(xx).sum(axis=1)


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
    Plain-NumPy twin: :func:`spectrum_finish_py`.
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


def spectrum_finish_py(spec: np.ndarray, scale: float, wk: np.ndarray, wspec: np.ndarray,
                       means: np.ndarray, halve_last: bool, out: np.ndarray) -> None:
    """Plain-NumPy twin of :func:`spectrum_finish`."""
    if means.size:
        spec[:, wk] -= means.astype(np.float32)[:, None] * wspec
    out[:] = np.abs(spec) * np.float32(scale)
    out[:, 0] *= 0.5
    if halve_last:
        out[:, -1] *= 0.5


@njit(cache=True)
def hann_peaks(freq_hz: np.ndarray, amp: np.ndarray, a: int, b: int, out: np.ndarray) -> None:
    """Largest bin of each row of ``amp`` in ``[a, b)``, refined as a Hann-window tone.

    ``out[c] = (frequency, amplitude)`` of the peak: the largest bin ``k``
    (the first of equal ones), then the offset ``δ = ±(2α − 1)/(α + 1)`` bins
    from the larger neighbour ``α = a[k±1]/a[k]`` (clipped to ±0.5) and the
    amplitude ``a[k]·(1 − δ²)/sinc(δ)`` -- :func:`postproc.spectra.interpolate_peak`
    for a whole spectrum at once.  NaN in the range gives NaN; ``b > a``.
    Plain-NumPy twin: :func:`hann_peaks_py`.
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


def hann_peaks_py(freq_hz: np.ndarray, amp: np.ndarray, a: int, b: int, out: np.ndarray) -> None:
    """Plain-Python twin of :func:`hann_peaks` (``interpolate_peak`` row by row)."""
    from postproc.spectra import interpolate_peak

    for c, row in enumerate(amp):
        seg = row[a:b]
        if not np.all(np.isfinite(seg)):
            out[c] = math.nan
            continue
        out[c] = interpolate_peak(freq_hz, row, a + int(np.argmax(seg)))


# --------------------------------------------------------------------------- tach edge cleaning


@njit(cache=True)
def interval_median(times: np.ndarray, tol: float) -> tuple[float, bool]:
    """Median of the intervals between ``times`` and whether all lie within ``(1 ± tol)`` of it.

    The fast path of the tach edge cleaning (no missing, no extra pulse) in one
    call; ``times`` has at least two entries.
    """
    d = np.diff(times)
    period = np.median(d)
    regular = True
    lo = (1.0 - tol) * period
    hi = (1.0 + tol) * period
    for v in d:
        if not (v > lo and v < hi):
            regular = False
            break
    return period, regular


def interval_median_py(times: np.ndarray, tol: float) -> tuple[float, bool]:
    """Plain-NumPy twin of :func:`interval_median` (the ratio test of the old code)."""
    d = np.diff(times)
    period = float(np.median(d))
    ratio = d / period
    return period, bool(np.all((ratio > 1.0 - tol) & (ratio < 1.0 + tol)))


@njit(cache=True, fastmath=_SUM_FLAGS)
def window_rows(x: np.ndarray, w: np.ndarray, out: np.ndarray, means: np.ndarray) -> None:
    """``out[c] = x[c] · w`` (float32) and ``means[c]`` = mean of ``x[c]`` (float64 sum), one pass."""
    k, n = x.shape
    for c in range(k):
        tot = 0.0
        for s in range(n):
            v = x[c, s]
            tot += v
            out[c, s] = v * w[s]
        means[c] = tot / n


def window_rows_py(x: np.ndarray, w: np.ndarray, out: np.ndarray, means: np.ndarray) -> None:
    """Plain-NumPy twin of :func:`window_rows`."""
    out[:] = x * w
    means[:] = np.asarray(x, dtype=np.float64).mean(axis=1)


# --------------------------------------------------------------------------- small solves


@njit(cache=True)
def spd_solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve ``a x = b`` for a symmetric positive-definite ``a`` (Cholesky), ``b`` (m × k).

    For the small normal equations of the sync fit (17 × 17): NumPy's
    ``linalg.solve`` spends ~40 µs per call in its Python wrapper alone.
    """
    m = a.shape[0]
    L = np.zeros((m, m))
    for j in range(m):
        d = a[j, j]
        for p in range(j):
            d -= L[j, p] * L[j, p]
        L[j, j] = math.sqrt(d)
        for i in range(j + 1, m):
            v = a[i, j]
            for p in range(j):
                v -= L[i, p] * L[j, p]
            L[i, j] = v / L[j, j]
    k = b.shape[1]
    x = np.empty((m, k))
    for c in range(k):
        y = np.empty(m)
        for i in range(m):
            v = b[i, c]
            for p in range(i):
                v -= L[i, p] * y[p]
            y[i] = v / L[i, i]
        for i in range(m - 1, -1, -1):
            v = y[i]
            for p in range(i + 1, m):
                v -= L[p, i] * x[p, c]
            x[i, c] = v / L[i, i]
    return x


@njit(cache=True)
def pulse_fit(t: np.ndarray, r: np.ndarray) -> tuple[float, float]:
    """Mean speed and speed change across a window from its cleaned tach edges.

    ``t`` edge times (s), ``r`` their revolution numbers (int64), at least
    two edges.  The speed is revolutions / time between the first and last
    edge; the change (Hz, last minus first edge) is from the quadratic
    ``t(k) = c0 + c1 v + c2 v²``, ``v = (k − k_mid) / k_span``, fitted by least
    squares (speed = 1 / (dt/dk)); NaN with fewer than three edges.
    Plain-NumPy twin: :func:`pulse_fit_py`.
    """
    n = t.size
    span = t[n - 1] - t[0]
    r0 = float(r[0])
    r1 = float(r[n - 1])
    speed = (r1 - r0) / span if span > 0 else math.nan
    change = math.nan
    if n >= 3 and span > 0:
        k_span = max(r1 - r0, 1.0)
        mid = 0.5 * (r0 + r1)
        a = np.zeros((3, 3))
        b = np.zeros((3, 1))
        for i in range(n):
            v = (float(r[i]) - mid) / k_span
            row0 = 1.0
            row1 = v
            row2 = v * v
            y = t[i] - t[0]
            a[0, 0] += row0 * row0
            a[0, 1] += row0 * row1
            a[0, 2] += row0 * row2
            a[1, 1] += row1 * row1
            a[1, 2] += row1 * row2
            a[2, 2] += row2 * row2
            b[0, 0] += row0 * y
            b[1, 0] += row1 * y
            b[2, 0] += row2 * y
        a[1, 0] = a[0, 1]
        a[2, 0] = a[0, 2]
        a[2, 1] = a[1, 2]
        c = spd_solve(a, b)
        v0 = (r0 - mid) / k_span
        v1 = (r1 - mid) / k_span
        dtdk0 = (c[1, 0] + 2.0 * c[2, 0] * v0) / k_span
        dtdk1 = (c[1, 0] + 2.0 * c[2, 0] * v1) / k_span
        change = 1.0 / dtdk1 - 1.0 / dtdk0
    return speed, change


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


@njit(cache=True)
def cheb_fit(u: np.ndarray, r: np.ndarray, deg: int) -> tuple[np.ndarray, float]:
    """Least-squares Chebyshev series of degree ``deg`` through ``(u, r)`` and its RMS residual.

    The Vandermonde columns by the recurrence ``T_k = 2u T_{k-1} − T_{k-2}``
    (as ``numpy.polynomial.chebyshev.chebvander``), normal equations solved
    by :func:`spd_solve`.
    """
    n = u.size
    v = np.empty((n, deg + 1))
    for i in range(n):
        v[i, 0] = 1.0
        if deg >= 1:
            v[i, 1] = u[i]
        for j in range(2, deg + 1):
            v[i, j] = 2.0 * u[i] * v[i, j - 1] - v[i, j - 2]
    a = v.T @ v
    b = np.empty((deg + 1, 1))
    for j in range(deg + 1):
        acc = 0.0
        for i in range(n):
            acc += v[i, j] * r[i]
        b[j, 0] = acc
    coef = spd_solve(a, b)[:, 0]
    ss = 0.0
    for i in range(n):
        e = r[i]
        for j in range(deg + 1):
            e -= v[i, j] * coef[j]
        ss += e * e
    return coef, math.sqrt(ss / n)


@njit(cache=True)
def angle_fit(t: np.ndarray, r: np.ndarray, rms_tol: float, max_degree: int
              ) -> tuple[np.ndarray, float, float, float]:
    """Chebyshev series of revolution number vs edge time, its degree raised until it fits.

    The whole of ``postproc.sync._angle_fit``: ``u = (t − tc) / half`` on
    ``[−1, 1]`` between the first and last edge, degree 1 with < 4 edges, 2
    with < 8, else 3, raised while the RMS residual exceeds ``rms_tol``
    (revolutions), up to ``max_degree`` and a quarter of the edges.
    Returns ``(coef, tc, half, rms)``.  Plain-NumPy twin: :func:`angle_fit_py`.
    """
    n = t.size
    deg = 1 if n < 4 else (2 if n < 8 else 3)
    max_deg = max(deg, min(max_degree, n // 4))
    tc = 0.5 * (t[0] + t[n - 1])
    half = 0.5 * (t[n - 1] - t[0])
    u = (t - tc) / half
    rf = r.astype(np.float64)
    while True:
        coef, rms = cheb_fit(u, rf, deg)
        if rms <= rms_tol or deg >= max_deg:
            return coef, tc, half, rms
        deg += 1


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


@njit(cache=True)
def fit_phasors(g: np.ndarray, m: int, cos_rows: np.ndarray, out: np.ndarray) -> None:
    """Solve the sync fit's normal equations and assemble the requested phasors.

    ``g = [G | B xᵀ]`` as filled by :func:`design_fit` (``m`` design rows, one
    column per signal after them); the coefficients ``G⁻¹ B xᵀ`` by
    :func:`spd_solve`, then ``out[c, i] = a − i·b`` for the cosine/sine rows
    ``cos_rows[i]``, ``cos_rows[i] + 1`` of signal ``c`` (``a cos nθ + b sin nθ
    = Re((a − i b) e^{inθ})``).  Plain-NumPy twin: :func:`fit_phasors_py`.
    """
    coef = spd_solve(g[:, :m], g[:, m:])
    for c in range(out.shape[0]):
        for i in range(cos_rows.size):
            j = cos_rows[i]
            out[c, i] = complex(coef[j, c], -coef[j + 1, c])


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
