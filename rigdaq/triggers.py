"""When snapshots are marked: timed save and speed steps (pure logic, sample indices).

Indices are stream indices of the ring buffer; nothing here reads a clock, so
a run played as fast as possible marks the same snapshots as at real time.
The manual / pre-trigger save is a single request made by the engine.

Examples
--------
>>> t = TimedSave(start=0, wait_n=100, duration_n=250, snap_n=20)
>>> [(r.start, r.stop) for r in t.due(260)]
[(0, 20), (100, 120), (200, 220)]
>>> t.active(260)
False
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["SnapshotRequest", "SpeedStepTrigger", "TimedSave"]


@dataclass(frozen=True)
class SnapshotRequest:
    """A snapshot ``[start, stop)`` in stream indices, with its reason."""

    start: int
    stop: int
    reason: str
    label: str = ""
    sync_hz: float = math.nan


class TimedSave:
    """The old VI's timed save: a snapshot every ``wait_n`` samples for ``duration_n`` samples.

    Parameters
    ----------
    start
        Stream index where timed saving was switched on (first snapshot there).
    wait_n, duration_n, snap_n
        Wait between snapshots, how long saving stays on, snapshot length
        (all in samples).
    """

    def __init__(self, start: int, wait_n: int, duration_n: int, snap_n: int) -> None:
        if wait_n < 1 or duration_n < 1 or snap_n < 1:
            raise ValueError(
                f"timed save needs wait, duration and length >= 1 sample, got "
                f"{wait_n}, {duration_n}, {snap_n}"
            )
        self.start = int(start)
        self.wait_n = int(wait_n)
        self.duration_n = int(duration_n)
        self.snap_n = int(snap_n)
        self._k = 0  # snapshots issued

    def active(self, end: int) -> bool:
        """Whether timed saving is still on at stream index ``end``."""
        stop = self.start + self.duration_n
        return self._next_start() < stop and end < stop

    def _next_start(self) -> int:
        return self.start + self._k * self.wait_n

    def due(self, end: int) -> list[SnapshotRequest]:
        """Snapshots whose first sample has arrived by ``end`` (each returned once)."""
        out = []
        while True:
            s = self._next_start()
            if s >= self.start + self.duration_n or s >= end:
                return out
            out.append(SnapshotRequest(s, s + self.snap_n, "timed", f"timed {self._k + 1}"))
            self._k += 1


class SpeedStepTrigger:
    """A snapshot every time the speed has moved ``step_hz`` from the last marked speed.

    The first valid speed is marked too (so the top speed of a coast-down is
    always saved).  Snapshots end at the newest sample and span the window the
    speed was measured on.
    """

    def __init__(self, step_hz: float, snap_n: int) -> None:
        if not step_hz > 0:
            raise ValueError(f"step_hz must be > 0, got {step_hz}")
        self.step_hz = float(step_hz)
        self.snap_n = int(snap_n)
        self.reference_hz = math.nan

    def update(self, end: int, speed_hz: float) -> SnapshotRequest | None:
        """Speed measured on the window ending at ``end``; a request if a step was passed."""
        if not (math.isfinite(speed_hz) and speed_hz > 0) or end < self.snap_n:
            return None
        if math.isfinite(self.reference_hz) and abs(speed_hz - self.reference_hz) < self.step_hz:
            return None
        self.reference_hz = speed_hz
        return SnapshotRequest(
            end - self.snap_n, end, "speed_step", f"{speed_hz * 60:.0f} rpm", speed_hz
        )
