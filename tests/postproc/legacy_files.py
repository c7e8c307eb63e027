"""Writers of synthetic files in the old VI's text formats (for tests)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

FS = 100_000.0


def tsig_table(n: int = 2000, sync_hz: float = 500.0, t0: float = 0.0, fs: float = FS,
               seed: int = 0) -> np.ndarray:
    """A 12-column TSIG table: probes in µm with a 1X component, a pulse train."""
    rng = np.random.default_rng(seed)
    t = t0 + np.arange(n) / fs
    theta = 2 * np.pi * sync_hz * (t - t0)
    table = np.zeros((n, 12))
    table[0, 1] = sync_hz
    table[:, 3] = np.where((theta % (2 * np.pi)) < 0.3 * np.pi, 5.0, 0.0)
    for k, (amp, ph) in enumerate([(10, 0.3), (8, 1.9), (6, 0.4), (5, 2.0)]):
        table[:, 5 + 2 * k] = amp * np.cos(theta + ph) + rng.normal(0, 0.1, n)
    for col in (2, 4, 6, 8, 10):
        table[:, col] = t
    return table


def write_table(path: Path, table: np.ndarray) -> Path:
    """Write like the VI: tab-separated, one row per line."""
    np.savetxt(path, table, fmt="%.6f", delimiter="\t")
    return path


def fft_table(n: int = 1000, sync_hz: float = 500.0) -> np.ndarray:
    f = np.arange(n) * 5.0
    table = np.zeros((n, 10))
    table[0, 1] = sync_hz
    for k in range(4):
        table[:, 2 + 2 * k] = f
        table[:, 3 + 2 * k] = np.exp(-((f - sync_hz) / 20.0) ** 2) * (k + 1)
    return table
