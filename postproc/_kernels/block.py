"""Compiled passes over blocks of samples (channels × samples).

Probe conversion of a raw row to metres with the sums that give the window
means, the NaN check and the raw extremes of the clipping check, the
windowing pass of the spectra and the digital-tach level test.
Rules: :mod:`postproc._kernels`; twins: :mod:`postproc._kernels._twins`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["level_span", "probe_pass", "window_rows"]

_SUM_FLAGS = {"reassoc", "contract"}
"""fastmath flags for the plain sums: reordering lets them vectorise; no ``nnan``/``ninf``
(NaN must still propagate and be detected)."""


@njit(cache=True)
def _convert(raw: np.ndarray, a: float, b: float, out: np.ndarray) -> None:
    """``out = raw · a + b`` in float64 (no fused multiply-add), stored in ``out``'s dtype."""
    for s in range(raw.size):
        out[s] = raw[s] * a + b


@njit(cache=True, fastmath=_SUM_FLAGS)
def _sum(x: np.ndarray) -> float:
    """Float64 sum of ``x`` (any order: vectorised)."""
    tot = 0.0
    for s in range(x.size):
        tot += np.float64(x[s])
    return tot


@njit(cache=True)
def probe_pass(raw: np.ndarray, scale: float, offset: float, i0: int, i1: int, out: np.ndarray,
               res: np.ndarray, k: int) -> None:
    """One probe row of a window: its metres, their sums and NaN count.

    ``out = raw · scale + offset`` in float64, stored in ``out``'s dtype (the
    probe conversion: ``scale = 1 / volts_per_m``, ``offset = dc_offset_m``,
    see :meth:`postproc.model.ChannelInfo.to_displacement_m`) and
    ``res[k] = (sum of out, sum of out[i0:i1], NaN samples of out)``: the
    mean position over the window and over whole revolutions and the NaN
    check (a NaN makes the sums NaN; the NaNs are counted only then).
    ``raw`` and ``out`` are 1-D (a contiguous row vectorises; the sums are
    float64, in any order).
    """
    n = raw.size
    _convert(raw, scale, offset, out)
    a = min(max(i0, 0), n)
    b = min(max(i1, a), n)
    part = _sum(out[a:b])
    tot = _sum(out[:a]) + part + _sum(out[b:])
    n_nan = 0
    if tot != tot:
        for s in range(n):
            v = out[s]
            if v != v:
                n_nan += 1
    res[k, 0] = tot
    res[k, 1] = part
    res[k, 2] = n_nan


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
