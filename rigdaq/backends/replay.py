"""Replay backend: play an HDF5 recording back through the engine.

Blocks come out at real time (or ``speed`` × real time, or as fast as
possible); gaps stored in the file come out as gaps before the sample they
precede, so a re-recording of a replay has the same gaps at the same indices.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

from postproc.model import FormatError
from postproc.recording import Recording, open_recording
from rigdaq.backends.protocol import BackendBase, BackendError, Block, Pacer

__all__ = ["ReplayBackend"]


class ReplayBackend(BackendBase):
    """Blocks read from a recording.

    Parameters
    ----------
    path
        The ``.h5`` recording.
    block_s
        Block length (the last block and blocks ending at a gap are shorter).
    speed
        1.0 = real time; ``math.inf`` = as fast as possible.
    clock, sleep
        Time source for pacing (tests).
    """

    can_wait = True  # simulated/recorded data: pausing only slows the run

    source = "replay"

    def __init__(
        self,
        path: str | Path,
        *,
        block_s: float = 0.1,
        speed: float = 1.0,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        self.path = Path(path)
        if not block_s > 0:
            raise ValueError(f"block_s must be > 0, got {block_s}")
        self._block_s = float(block_s)
        self._speed = float(speed)
        self._clock = clock
        self._sleep = sleep
        self._rec: Recording | None = None
        self.description = f"Replay: {self.path.name}"
        self.device = f"Replay of {self.path.name}"
        # Read the header now so channels and rate are known before open().
        if self.path.is_dir():
            raise BackendError(f"replay: {self.path} is a directory, not a recording (.h5)")
        try:
            with open_recording(self.path) as rec:
                self._channels = rec.channels
                self._rate = rec.sample_rate_hz
                req = rec.requested_rate_hz
        except (OSError, FormatError) as exc:
            raise BackendError(f"replay: {exc}") from exc
        self._requested = self._rate if req != req else float(req)  # NaN -> actual

    def open(self) -> None:
        try:
            self._rec = open_recording(self.path)
        except (OSError, FormatError) as exc:
            raise BackendError(f"replay: cannot open {self.path}: {exc}") from exc
        self._n = self._rec.n_samples
        self._gaps = {g.index: g for g in self._rec.gaps}
        self._gap_idx = sorted(i for i in self._gaps if 0 < i < self._n)
        self._pos = 0
        self._lost = 0  # sample periods lost so far (for real-time pacing)
        self._block = max(1, round(self._block_s * self._rate))
        self._pacer = Pacer(self._rate, self._speed, clock=self._clock, sleep=self._sleep)

    def read(self) -> Block | None:
        rec = self._rec
        if rec is None:
            raise BackendError("replay: read() before open()")
        if self._pos >= self._n:
            return None
        stop = min(self._pos + self._block, self._n)
        nxt = [i for i in self._gap_idx if self._pos < i < stop]
        if nxt:
            stop = nxt[0]
        gaps: tuple[tuple[int, str], ...] = ()
        g = self._gaps.get(self._pos)
        if g is not None:
            gaps = ((g.lost_samples, g.reason or "gap in replayed file"),)
            self._lost += max(0, g.lost_samples)
        self._pacer.wait_until(self._lost + stop)
        data = rec.read_raw(self._pos, stop)
        self._pos = stop
        return Block(data, gaps)

    def close(self) -> None:
        if self._rec is not None:
            self._rec.close()
            self._rec = None
