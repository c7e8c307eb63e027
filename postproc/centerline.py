"""Shaft average centerline (docs/postproc-process.md, "Methods").

The mean of each probe signal over a snapshot is the average rotor position
at that speed.  Positions are shifted so that the position at the **highest
speed** is (0, 0); the first snapshot of a coast-down is often taken before
the drive air is shut off (the air pushes the rotor), so it is never chosen as
the reference when there is more than one snapshot.  Snapshots without a
valid speed or position (NaN) are never the reference either.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Centerline:
    """Average positions vs speed, raw and normalised.

    Attributes
    ----------
    speed_hz
        Speed of each snapshot (NaN = no speed).
    position_m
        Mean position by probe role, one value per snapshot.
    normalised_m
        ``position_m`` minus the position at the reference snapshot.
    reference
        Index of the reference snapshot (-1 if none could be chosen; then
        ``normalised_m`` is all NaN).
    """

    speed_hz: np.ndarray
    position_m: dict[str, np.ndarray]
    normalised_m: dict[str, np.ndarray]
    reference: int

    @property
    def speed_rpm(self) -> np.ndarray:
        """Speed in rpm."""
        return self.speed_hz * 60.0


def reference_index(speed_hz: np.ndarray, valid: np.ndarray | None = None) -> int:
    """Index of the highest-speed snapshot, the first excluded when n > 1.

    Parameters
    ----------
    speed_hz
        Speed per snapshot; NaN entries are never chosen.
    valid
        Optional mask of snapshots allowed as reference (e.g. finite positions).

    Returns
    -------
    int
        The index, or -1 if no snapshot qualifies.

    Examples
    --------
    >>> reference_index(np.array([2000.0, 1900.0, 1800.0]))
    1
    """
    s = np.asarray(speed_hz, dtype=np.float64)
    ok = np.isfinite(s)
    if valid is not None:
        ok &= np.asarray(valid, dtype=bool)
    if s.size > 1:
        ok[0] = False
    if not ok.any():
        return -1
    return int(np.flatnonzero(ok)[np.argmax(s[ok])])


def centerline(speed_hz: np.ndarray, position_m: Mapping[str, np.ndarray]) -> Centerline:
    """Normalise mean positions to the highest-speed snapshot after the first.

    Parameters
    ----------
    speed_hz
        Speed of each snapshot, Hz.
    position_m
        Mean position of each probe per snapshot, by role (same length).

    Examples
    --------
    >>> c = centerline(np.array([1500.0, 2000.0, 1000.0]),
    ...                {"FH": np.array([9.0, 1.0, 2.0])})
    >>> c.reference, c.normalised_m["FH"].tolist()
    (1, [8.0, 0.0, 1.0])
    """
    s = np.asarray(speed_hz, dtype=np.float64)
    pos = {k: np.asarray(v, dtype=np.float64) for k, v in position_m.items()}
    for k, v in pos.items():
        if v.shape != s.shape:
            raise ValueError(f"position of {k} has shape {v.shape}, speeds have {s.shape}")
    valid = np.ones(s.shape, dtype=bool)
    for v in pos.values():
        valid &= np.isfinite(v)
    ref = reference_index(s, valid)
    if ref < 0:
        norm = {k: np.full_like(v, np.nan) for k, v in pos.items()}
    else:
        norm = {k: v - v[ref] for k, v in pos.items()}
    return Centerline(speed_hz=s, position_m=pos, normalised_m=norm, reference=ref)
