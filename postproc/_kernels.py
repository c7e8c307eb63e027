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
* A kernel is here only because profiling showed it pays: per 0.2 s window
  at 2 kHz, the vectorised NumPy :func:`edge_refine` cost ~2 ms (kernel:
  0.3 ms); the order basis and its Gram matrix ~8 ms with a multi-threaded
  BLAS on a loaded machine (kernels: ~1.5 ms).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "EDGE_HALF_TAPS",
    "edge_refine",
    "edge_refine_py",
    "gram",
    "gram_py",
    "order_basis",
    "order_basis_py",
    "project",
    "project_py",
]

EDGE_HALF_TAPS = 8
"""Half-length of the windowed-sinc edge interpolator (16 taps)."""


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
        leave the signal, contain NaN, or Newton leaves ``[-0.5, 1.5]``.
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


# --------------------------------------------------------------------------- order basis


@njit(cache=True)
def order_basis(k: np.ndarray, steps: np.ndarray, q: int, out: np.ndarray, row0: int) -> None:
    """Fill ``out[row0 + 2i]``, ``out[row0 + 2i + 1]`` with cos, sin of ``2π k · steps[i] / q``.

    ``k`` is the revolution count at every sample (float64), ``steps`` the
    orders times ``q`` (int64, ascending, > 0).  Per sample one sine and one
    cosine are evaluated; the harmonics follow by the angle-sum recurrence
    (rounding error grows as ``steps[-1] · 1e-16``).
    """
    n = k.size
    n_ord = steps.size
    top = steps[n_ord - 1]
    for s in range(n):
        phi = 2.0 * math.pi * k[s] / q
        c1 = math.cos(phi)
        s1 = math.sin(phi)
        c = 1.0
        si = 0.0
        i = 0
        for m in range(1, top + 1):
            c, si = c * c1 - si * s1, si * c1 + c * s1
            if m == steps[i]:
                out[row0 + 2 * i, s] = c
                out[row0 + 2 * i + 1, s] = si
                i += 1
                if i == n_ord:
                    break


def order_basis_py(k: np.ndarray, steps: np.ndarray, q: int, out: np.ndarray, row0: int) -> None:
    """Plain-NumPy twin of :func:`order_basis` (direct cos/sin)."""
    for i, m in enumerate(steps):
        ang = 2.0 * np.pi * k * (int(m) / q)
        out[row0 + 2 * i] = np.cos(ang)
        out[row0 + 2 * i + 1] = np.sin(ang)


@njit(cache=True, fastmath=True)
def gram(basis: np.ndarray) -> np.ndarray:
    """``basis @ basis.T`` for a (rows × samples) array, single-threaded.

    Written out because a multi-threaded BLAS on a loaded 2-core machine
    took ten times longer for this small product than one core does.
    ``fastmath`` lets the sums vectorise (reassociation: the result differs
    from the twin by rounding only, ~1e-13 relative).
    """
    m, n = basis.shape
    g = np.empty((m, m))
    for i in range(m):
        for j in range(i, m):
            acc = 0.0
            for s in range(n):
                acc += basis[i, s] * basis[j, s]
            g[i, j] = acc
            g[j, i] = acc
    return g


def gram_py(basis: np.ndarray) -> np.ndarray:
    """Plain-NumPy twin of :func:`gram`."""
    return basis @ basis.T


@njit(cache=True, fastmath=True)
def project(basis: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``basis @ x`` for a (rows × samples) array and one signal, single-threaded."""
    m, n = basis.shape
    out = np.empty(m)
    for i in range(m):
        acc = 0.0
        for s in range(n):
            acc += basis[i, s] * x[s]
        out[i] = acc
    return out


def project_py(basis: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Plain-NumPy twin of :func:`project`."""
    return basis @ x
