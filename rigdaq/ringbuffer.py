"""Preallocated multi-channel ring buffer between the reader thread and its consumers.

One writer (the engine's reader thread) and any number of readers (recorder,
live computations, GUI).  Samples are addressed by their *stream index*: the
count of samples written before them, so index ``i`` always means the same
sample for as long as it is in the ring.  Samples lost before a block (driver
overflow, task restart) do not consume indices; they are listed in
:attr:`RingBuffer.gaps` as :class:`postproc.model.Gap` records at the index of
the first sample after them — exactly how a recording stores them.

Lock-light: the writer copies a block into the preallocated array and then
publishes the new end index under a short lock; readers copy without the lock
and check afterwards (seqlock style) that the writer did not overwrite what
they copied.  A reader therefore never delays the writer.

Examples
--------
>>> rb = RingBuffer(2, 8)
>>> rb.write(np.arange(12.0).reshape(2, 6))
0
>>> rb.latest(3)
(3, array([[ 3.,  4.,  5.],
       [ 9., 10., 11.]], dtype=float32))
"""

from __future__ import annotations

import threading
from collections.abc import Sequence

import numpy as np

from postproc.model import Gap

__all__ = ["RingBuffer", "RingOverrunError"]


class RingOverrunError(LookupError):
    """The requested samples are no longer (or not yet) in the ring."""


class RingBuffer:
    """Fixed-size ring of ``n_channels × capacity`` float32 samples.

    Parameters
    ----------
    n_channels
        Rows per sample.
    capacity
        Samples per channel kept (the newest ``capacity`` samples).
    dtype
        Storage type; float32 holds exactly what the recording stores.
    """

    def __init__(self, n_channels: int, capacity: int, *, dtype: type = np.float32) -> None:
        if n_channels < 1:
            raise ValueError(f"n_channels must be >= 1, got {n_channels}")
        if capacity < 2:
            raise ValueError(f"capacity must be >= 2 samples, got {capacity}")
        self.n_channels = int(n_channels)
        self.capacity = int(capacity)
        self._buf = np.empty((self.n_channels, self.capacity), dtype=dtype)
        self._buf.fill(0)  # touch every page now: memory is committed up front, not while running
        self._end = 0  # stream index one past the newest sample
        self._write_end = 0  # end index of the block being written (>= _end)
        self._lock = threading.Lock()
        self._cond = threading.Condition(self._lock)
        self._gaps: list[Gap] = []
        self._closed = False

    # ----------------------------------------------------------------- writer
    def write(self, block: np.ndarray, gaps: Sequence[tuple[int, str]] = ()) -> int:
        """Append ``block`` (n_channels, n); ``gaps`` = (lost_samples, reason) before it.

        Returns the stream index of the block's first sample.  A block longer
        than the ring keeps only its newest ``capacity`` samples (the earlier
        ones still count, so indices stay consistent).
        """
        block = np.asarray(block)
        if block.ndim != 2 or block.shape[0] != self.n_channels:
            raise ValueError(
                f"block shape {block.shape} does not match ({self.n_channels}, n)"
            )
        n = block.shape[1]
        start = self._end
        keep = block[:, -self.capacity :] if n > self.capacity else block
        k = keep.shape[1]
        first = start + n - k
        # Announce the slots about to be overwritten before touching them, so a
        # reader copying older samples can tell that its copy may be torn.
        self._write_end = start + n
        pos = first % self.capacity
        head = min(k, self.capacity - pos)
        self._buf[:, pos : pos + head] = keep[:, :head]
        if k > head:
            self._buf[:, : k - head] = keep[:, head:]
        with self._cond:
            for lost, reason in gaps:
                self._gaps.append(Gap(start, int(lost), reason))
            self._end = start + n
            self._cond.notify_all()
        return start

    def close(self) -> None:
        """Wake every waiter; no more data will come."""
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    # ---------------------------------------------------------------- readers
    @property
    def end(self) -> int:
        """Stream index one past the newest sample (= samples written so far)."""
        return self._end

    @property
    def start(self) -> int:
        """Oldest stream index still held."""
        return max(0, self._end - self.capacity)

    @property
    def closed(self) -> bool:
        """True once the writer has finished."""
        return self._closed

    @property
    def gaps(self) -> tuple[Gap, ...]:
        """Every gap so far (index = stream index of the first sample after it)."""
        with self._lock:
            return tuple(self._gaps)

    def gaps_between(self, start: int, stop: int) -> tuple[Gap, ...]:
        """Gaps with ``start <= index < stop``."""
        with self._lock:
            return tuple(g for g in self._gaps if start <= g.index < stop)

    def wait_for(self, index: int, timeout: float | None = None) -> bool:
        """Block until the ring holds samples up to ``index`` (exclusive) or it closes."""
        with self._cond:
            return self._cond.wait_for(lambda: self._end >= index or self._closed, timeout)

    def read(self, start: int, n: int) -> np.ndarray:
        """Copy of samples ``[start, start + n)``; raises :class:`RingOverrunError`.

        Raised when part of the range was already overwritten (the caller fell
        more than ``capacity`` behind) or is not written yet.
        """
        start = int(start)
        n = int(n)
        if n < 0:
            raise ValueError(f"n must be >= 0, got {n}")
        if n > self.capacity:
            raise RingOverrunError(f"{n} samples requested, the ring holds {self.capacity}")
        end = self._end
        if start < end - self.capacity or start + n > end or start < 0:
            raise RingOverrunError(
                f"samples [{start}, {start + n}) not in the ring "
                f"(holds [{max(0, end - self.capacity)}, {end}))"
            )
        out = self._copy(start, n)
        # Seqlock check: did the writer overwrite [start, ...) while we copied?
        if start < self._write_end - self.capacity:
            raise RingOverrunError(
                f"samples [{start}, {start + n}) were overwritten while being read"
            )
        return out

    def latest(self, n: int) -> tuple[int, np.ndarray]:
        """The newest ``n`` samples (fewer at the start of a run) and their start index."""
        n = min(int(n), self.capacity)
        while True:
            end = self._end
            k = min(n, end)
            try:
                return end - k, self.read(end - k, k)
            except RingOverrunError:
                continue  # the writer lapped us during the copy; take the newer window

    def _copy(self, start: int, n: int) -> np.ndarray:
        pos = start % self.capacity
        head = min(n, self.capacity - pos)
        if head == n:
            return self._buf[:, pos : pos + n].copy()
        return np.concatenate((self._buf[:, pos:], self._buf[:, : n - head]), axis=1)
