"""Compiled small dense solves shared by the kernel modules.

Cholesky solve of small symmetric positive-definite systems and the
least-squares Chebyshev fit (normal equations): the tach speed fit and the
sync angle fit call them many times per window, where NumPy's wrappers cost
more than the arithmetic.  Rules: :mod:`postproc._kernels`; twins:
:mod:`postproc._kernels._twins`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["cheb_fit", "spd_solve"]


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
