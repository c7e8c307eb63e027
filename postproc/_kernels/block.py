"""Compiled passes over blocks of samples (channels × samples).

Probe conversion of a raw block to metres, the per-row sums that give the
window means and the NaN check, and the windowing pass of the spectra.
Rules: :mod:`postproc._kernels`; twins: :mod:`postproc._kernels._twins`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["level_span", "to_metres", "window_rows", "window_sums"]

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


@njit(cache=True)
def level_span(x: np.ndarray, frac: float) -> tuple[float, float, int]:
    """``(min, max, count)`` of ``x`` ignoring NaN; ``count`` = samples strictly inside the span.

    Inside means ``min + frac·swing < x < max − frac·swing`` with
    ``swing = max − min``, the bounds rounded to ``x``'s dtype first (as a
    NumPy comparison of a float32 array with a Python float does).  ``count``
    is 0 when the swing is not finite and positive; ``min``/``max`` are NaN
    when ``x`` has no number.  The digital-tach test of
    :func:`postproc.window.tach_is_digital` in two passes.
    """
    lo = math.inf
    hi = -math.inf
    seen = False
    for i in range(x.size):
        v = x[i]
        if v == v:
            seen = True
            if v < lo:
                lo = float(v)
            if v > hi:
                hi = float(v)
    if not seen:
        return math.nan, math.nan, 0
    swing = hi - lo
    if not (math.isfinite(swing) and swing > 0.0):
        return lo, hi, 0
    bounds = np.empty(2, dtype=x.dtype)
    bounds[0] = lo + frac * swing
    bounds[1] = hi - frac * swing
    a = bounds[0]
    b = bounds[1]
    count = 0
    for i in range(x.size):
        v = x[i]
        if v > a and v < b:
            count += 1
    return lo, hi, count
