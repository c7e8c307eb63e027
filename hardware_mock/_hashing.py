"""Counter-based random numbers: the same value for the same (seed, stream, index).

Random *patterns* (which revolution loses its tach pulse, the whirl's phase
modulation knots, where a noise tile starts in the noise bank) must not depend
on the order in which samples are read, so they come from a stateless hash of
their index rather than from a sequential generator.  The hash is SplitMix64
(Steele, Lea & Flood 2014), vectorised over numpy ``uint64`` arrays.
"""

from __future__ import annotations

import numpy as np

__all__ = ["hash_normal", "hash_u64", "hash_u64_scalar", "hash_uniform"]

_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)


def _mix(z: np.ndarray) -> np.ndarray:
    with np.errstate(over="ignore"):
        z = (z ^ (z >> np.uint64(30))) * _M1
        z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


def hash_u64(seed: int, stream: int, index: np.ndarray | int) -> np.ndarray:
    """64-bit hash of ``(seed, stream, index)`` (vectorised over ``index``)."""
    idx = np.atleast_1d(np.asarray(index)).astype(np.int64).view(np.uint64)
    key = _mix(np.array([seed & 0xFFFFFFFFFFFFFFFF], dtype=np.uint64) + _GOLDEN)
    key = _mix(key ^ np.uint64(stream & 0xFFFFFFFFFFFFFFFF))
    with np.errstate(over="ignore"):
        return _mix(key + idx * _GOLDEN)


def hash_uniform(seed: int, stream: int, index: np.ndarray | int) -> np.ndarray:
    """Uniform numbers in [0, 1) from :func:`hash_u64` (53-bit resolution)."""
    return (hash_u64(seed, stream, index) >> np.uint64(11)).astype(np.float64) * (2.0**-53)


def hash_normal(seed: int, stream: int, index: np.ndarray | int) -> np.ndarray:
    """Standard normal numbers from two hashed uniforms (Box–Muller)."""
    idx = np.atleast_1d(np.asarray(index)).astype(np.int64)
    u1 = hash_uniform(seed, 2 * stream, idx)
    u2 = hash_uniform(seed, 2 * stream + 1, idx)
    return np.sqrt(-2.0 * np.log1p(-u1)) * np.cos(2.0 * np.pi * u2)


_MASK = 0xFFFFFFFFFFFFFFFF


def _mix_int(z: int) -> int:
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK
    return z ^ (z >> 31)


def hash_u64_scalar(seed: int, stream: int, index: int) -> int:
    """:func:`hash_u64` for one index, in plain Python integers (no array overhead)."""
    key = _mix_int((seed + 0x9E3779B97F4A7C15) & _MASK)
    key = _mix_int(key ^ (stream & _MASK))
    return _mix_int((key + (index & _MASK) * 0x9E3779B97F4A7C15) & _MASK)
