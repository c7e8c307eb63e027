"""Compiled passes over blocks of samples (channels × samples).

Probe conversion of a raw block to metres, the per-row sums that give the
window means and the NaN check, and the windowing pass of the spectra.
Rules: :mod:`postproc._kernels`; twins: :mod:`postproc._kernels._twins`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["to_metres", "window_rows", "window_sums"]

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
