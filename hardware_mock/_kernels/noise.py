"""The noise kernel of the simulated rig: one tile of bank noise added and clipped.

See :mod:`hardware_mock.rig` for how the bank and its windows are chosen; the
rules of this package are in :mod:`hardware_mock._kernels`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["add_bank_noise"]


@njit(cache=True, error_model="numpy")
def _add_bank_noise(
    out: np.ndarray,
    bank: np.ndarray,
    o1: np.ndarray,
    o2: np.ndarray,
    sigma: np.ndarray,
    clip: float,
) -> None:
    """``out[c, j] = clamp(out[c, j] + σ_c (bank[o1_c + j] + bank[o2_c + j]) / √2)``.

    ``clamp`` limits to ±clip (the board's range); ``clip = inf`` disables it.
    Slices starting at 0 let the compiler vectorise the loop.
    """
    n = out.shape[1]
    for c in range(out.shape[0]):
        s = sigma[c] * math.sqrt(0.5)
        row = out[c]
        b1 = bank[o1[c] : o1[c] + n]
        b2 = bank[o2[c] : o2[c] + n]
        for j in range(n):
            v = row[j] + s * (b1[j] + b2[j])
            row[j] = min(max(v, -clip), clip)


def add_bank_noise(
    out: np.ndarray,
    bank: np.ndarray,
    o1: np.ndarray,
    o2: np.ndarray,
    sigma: np.ndarray,
    clip: float = math.inf,
) -> None:
    """Add one tile of bank noise to every row of ``out`` in place, then clip to ±clip.

    See :mod:`hardware_mock.rig` for how the windows ``o1``, ``o2`` are chosen.
    """
    o1 = np.asarray(o1, dtype=np.int64)
    o2 = np.asarray(o2, dtype=np.int64)
    sigma = np.asarray(sigma, dtype=np.float64)
    n = out.shape[1]
    if not (o1.shape == o2.shape == sigma.shape == (out.shape[0],)):
        raise ValueError(f"o1, o2, sigma must have shape ({out.shape[0]},)")
    if np.any(o1 < 0) or np.any(o2 < 0) or max(o1.max(), o2.max()) + n > bank.size:
        raise ValueError(f"noise windows + {n} samples fall outside the bank ({bank.size})")
    _add_bank_noise(out, bank, o1, o2, sigma, float(clip))
