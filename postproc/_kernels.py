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
    "trigger_rises",
    "trigger_rises_py",
    "edge_refine",
    "edge_refine_py",
    "gram",
    "gram_py",
    "project",
    "project_py",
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
            pd = math.pi * d
            sinc = sign * sps / pd
            dsinc = (sign * cps * math.pi - math.pi * sinc) / pd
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
            s -= (p - threshold) / dp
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
