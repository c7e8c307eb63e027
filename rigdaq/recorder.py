"""The recorder thread: ring buffer → :class:`postproc.recording.RecordingWriter`.

It follows the ring from a start index, appends every sample to the file (so
the whole run is recorded, gap-free), copies the ring's gap records to the
file at the right indices, and marks snapshots (manual / pre-trigger, timed,
speed step) as index ranges once their data are in the file.  It runs on its
own thread, so the reader never waits for the disk.

Failure policy: any error while writing (disk full, I/O error) stops the
recording cleanly — the writer is aborted in this thread, which leaves a valid
file ending at the last sample that reached the disk — and is reported once
through ``on_event`` and ``last_error`` ("disk full: recording stopped at
12:03:41, 1.97 s kept in FILE").  The acquisition itself goes on.  The
recorder also stops on its own when the free space on the disk falls below
``min_free_bytes``; a recorder refused at the start leaves no file.
"""

from __future__ import annotations

import errno
import logging
import math
import queue
import shutil
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from postproc.model import Gap, Snapshot
from postproc.tach import TachSettings, estimate_speed
from rigdaq.ringbuffer import RingBuffer, RingOverrunError
from rigdaq.triggers import SnapshotRequest, SpeedStepTrigger, TimedSave

__all__ = ["Recorder"]

log = logging.getLogger("rigdaq.recorder")


class Recorder:
    """Write stream samples ``[start_index, ...)`` of ``ring`` to ``writer``.

    Parameters
    ----------
    ring
        The engine's ring buffer.
    writer
        An open :class:`~postproc.recording.RecordingWriter` (or anything
        with its ``append/add_gap/add_snapshot/close/n_samples`` interface).
    start_index
        Stream index that becomes file index 0.
    sample_rate_hz
        Actual rate (for seconds ↔ samples).
    tach_row
        Row of the tach channel (``None``: no speed-step snapshots).
    tach
        Tach settings for the speed estimate.
    snapshot_s, speed_step_rpm
        Snapshot length; speed step (0 = off).
    min_free_bytes
        Stop cleanly when the disk has less free space than this.
    on_event
        Called with ``(level, message)`` for the operator (from this thread);
        it reports (logs) them.  Default: the ``rigdaq.recorder`` logger.
    disk_usage
        ``shutil.disk_usage``-like function (injected in tests).
    stop_index
        Stream index (exclusive) at which the recording ends by itself
        (``None``: when stopped); snapshots still filling then are shortened.
    """

    def __init__(
        self,
        ring: RingBuffer,
        writer: Any,
        *,
        start_index: int,
        sample_rate_hz: float,
        tach_row: int | None,
        tach: TachSettings,
        snapshot_s: float,
        speed_step_rpm: float,
        min_free_bytes: float = 200e6,
        on_event: Callable[[str, str], None] | None = None,
        disk_usage: Callable[[str], Any] = shutil.disk_usage,
        stop_index: int | None = None,
    ) -> None:
        self.ring = ring
        self.writer = writer
        self.path = Path(getattr(writer, "path", ""))
        self.r0 = int(start_index)
        self.fs = float(sample_rate_hz)
        self.tach_row = tach_row
        self.tach = tach
        self.snap_n = max(1, round(snapshot_s * self.fs))
        self._speed = (
            SpeedStepTrigger(speed_step_rpm / 60.0, self.snap_n)
            if speed_step_rpm > 0 and tach_row is not None
            else None
        )
        self._speed_step_on = True
        self.min_free_bytes = float(min_free_bytes)
        self._on_event = on_event or _log_event
        self._disk_usage = disk_usage
        self._requests: queue.SimpleQueue[Any] = queue.SimpleQueue()
        self._pending: list[SnapshotRequest] = []
        self._timed: TimedSave | None = None
        self.snapshots: list[Snapshot] = []
        self.gaps: list[Gap] = []
        self.cursor = self.r0
        self._gaps_written: set[tuple[int, str]] = set()
        self._stop_at: int | None = None
        self._end = None if stop_index is None else int(stop_index)
        self._extend = True
        self._stop_evt = threading.Event()
        self.last_error = ""
        self.disk_free_bytes = math.nan
        self.speed_hz = math.nan
        self.closed = False
        self._write_failed = False
        self._failure: tuple[BaseException, str] | None = None
        self._lost_in_file = 0  # stream samples never stored (recorder overrun)
        self._n_gaps_seen = len(ring.gaps)
        self._old_gaps = [g for g in ring.gaps if g.index > self.r0]
        # made in start(): a thread never started would keep a cycle through _run
        self._thread: threading.Thread | None = None

    # ------------------------------------------------------------ control
    def start(self) -> None:
        """Start the thread (or, on a (nearly) full disk, delete the empty file and stop)."""
        if not self._check_disk():
            discard = getattr(self.writer, "discard_if_empty", None)
            if discard is None or not discard():
                self._close()
            self.closed = True
            return
        self._thread = threading.Thread(target=self._run, name="rigdaq-recorder", daemon=True)
        self._thread.start()

    def request(self, req: SnapshotRequest) -> None:
        """Mark a snapshot (thread-safe); written once its data are in the file."""
        self._requests.put(req)

    def start_timed(self, start: int, wait_s: float, duration_s: float) -> None:
        """Switch timed saving on from stream index ``start`` (thread-safe)."""
        self._requests.put(
            TimedSave(start, round(wait_s * self.fs), round(duration_s * self.fs), self.snap_n)
        )

    def stop_timed(self) -> None:
        """Switch timed saving off (thread-safe)."""
        self._requests.put("stop_timed")

    def configure(self, tach: TachSettings, speed_step_rpm: float) -> None:
        """New tach settings and speed step for the next checks (thread-safe enough:
        the loop reads each attribute once per check)."""
        self.tach = tach
        if self.tach_row is None:
            return
        if speed_step_rpm <= 0:
            self._speed = None
        elif self._speed is None or abs(self._speed.step_hz * 60 - speed_step_rpm) > 1e-9:
            self._speed = SpeedStepTrigger(speed_step_rpm / 60.0, self.snap_n)

    def set_speed_step(self, on: bool) -> None:
        """Speed-step snapshots on/off (thread-safe: a flag read by the loop)."""
        self._speed_step_on = bool(on)

    def timed_active(self) -> bool:
        """Whether timed saving is on."""
        t = self._timed
        return t is not None and t.active(self.cursor)

    def stop(self, at_index: int | None = None, timeout: float = 30.0, *,
             extend: bool = True) -> None:
        """Write up to ``at_index`` (default: the ring's end now), close.

        With ``extend`` the file goes on until the pending snapshots are
        complete; without, it ends at ``at_index`` and they are shortened.
        """
        t = self._thread
        if (t is None or not t.is_alive()) and self.closed:
            return
        self._extend = bool(extend)
        self._stop_at = self.ring.end if at_index is None else int(at_index)
        self._stop_evt.set()
        if t is not None and t.is_alive():
            t.join(timeout)
            if t.is_alive():  # pragma: no cover - disk hung
                log.error("recorder did not finish within %.0f s", timeout)

    def join(self, timeout: float | None = None) -> None:
        """Wait for the thread to finish (after the ring closed)."""
        if self._thread is not None:
            self._thread.join(timeout)

    @property
    def alive(self) -> bool:
        """Whether the recorder thread is running."""
        return self._thread is not None and self._thread.is_alive()

    @property
    def recorded_samples(self) -> int:
        """Samples per channel in the file (after a write failure: those kept)."""
        if self.closed and self._write_failed:
            return int(getattr(self.writer, "kept_samples", self.writer.n_samples))
        return int(self.writer.n_samples)

    # ----------------------------------------------------------- the loop
    def _run(self) -> None:
        last_disk = time.monotonic()
        last_speed = self.cursor  # stream index of the last speed check
        chunk = max(1, round(0.1 * self.fs))
        try:
            while True:
                self._drain_requests()
                target = self._target()
                if self.cursor >= target and self._finished():
                    break
                if self.cursor >= self.ring.end:
                    self.ring.wait_for(self.cursor + 1, timeout=0.1)
                    continue
                end = min(self.ring.end, target, self.cursor + 10 * chunk)
                self._write_until(end)
                # Speed steps are checked every 0.1 s of signal, also when catching up.
                while self._speed is not None and self.cursor - last_speed >= chunk:
                    last_speed += chunk
                    self._speed_check(last_speed)
                if self._timed is not None:
                    for r in self._timed.due(self.cursor):
                        self._pending.append(r)
                self._flush_pending()
                now = time.monotonic()
                if now - last_disk >= 1.0:
                    last_disk = now
                    if not self._check_disk():
                        break
        except Exception as exc:
            self._write_failed = True
            self._failure = (exc, time.strftime("%H:%M:%S"))
        finally:
            self._close()

    def _finished(self) -> bool:
        if self._stop_evt.is_set() or (self._end is not None and self.cursor >= self._end):
            return True
        return self.ring.closed and self.cursor >= self.ring.end

    def _target(self) -> int:
        """Index to write up to: the stop index extended to cover pending snapshots."""
        want = self.ring.end
        if self._stop_evt.is_set() and self._stop_at is not None:
            want = self._stop_at
            if self._extend:
                want = max([want] + [r.stop for r in self._pending])
            if self.ring.closed:
                want = min(want, self.ring.end)
        return want if self._end is None else min(want, self._end)

    def _drain_requests(self) -> None:
        while True:
            try:
                item = self._requests.get_nowait()
            except queue.Empty:
                return
            if isinstance(item, SnapshotRequest):
                self._pending.append(item)
            elif isinstance(item, TimedSave):
                self._timed = item
            elif item == "stop_timed":
                self._timed = None

    def _new_gaps(self, start: int, stop: int) -> list[Gap]:
        gaps = [g for g in self._old_gaps if start <= g.index < stop]
        all_gaps = self.ring.gaps
        gaps += [g for g in all_gaps[self._n_gaps_seen :] if start <= g.index < stop]
        return sorted(gaps, key=lambda g: g.index)

    def _write_until(self, end: int) -> None:
        """Append stream samples ``[cursor, end)``, with the gaps that precede any of them.

        If the reader overwrites samples while they are being copied (the
        recorder fell a whole ring behind), the next pass records them as a gap.
        """
        for _ in range(100):
            try:
                self._write_until_once(end)
                return
            except RingOverrunError:
                continue
        raise RingOverrunError(f"the recorder cannot keep up with the ring buffer at {self.cursor}")

    def _write_until_once(self, end: int) -> None:
        if self.cursor < self.ring.start:
            # We fell more than the ring's length behind: those samples are gone.
            lost = self.ring.start - self.cursor
            reason = f"recorder fell behind the ring buffer by {lost} samples"
            self._add_gap(lost, reason)
            self._on_event("warning", reason)
            self._lost_in_file += lost
            self.cursor = self.ring.start
        # Each gap index lies in exactly one [cursor, end) range, so each is written
        # once; the cursor advances after every append so a retry repeats nothing.
        for g in self._new_gaps(self.cursor, end):
            if g.index > self.cursor:
                self._append(self.cursor, g.index)
                self.cursor = g.index
            if (g.index, g.reason) not in self._gaps_written:  # gaps are rare: a set is fine
                self._add_gap(g.lost_samples, g.reason)
                self._gaps_written.add((g.index, g.reason))
        if end > self.cursor:
            self._append(self.cursor, end)
        self.cursor = end

    def _file_index(self, stream_index: int) -> int:
        return stream_index - self.r0 - self._lost_in_file

    def _append(self, start: int, stop: int) -> None:
        self.writer.append(self.ring.read(start, stop - start))

    def _add_gap(self, lost: int, reason: str) -> None:
        self.gaps.append(self.writer.add_gap(lost, reason))

    def _speed_check(self, end: int) -> None:
        """Speed on the snapshot-long tach window ending at stream index ``end``."""
        trig = self._speed  # read once: configure() may swap it from another thread
        n = min(self.snap_n, end - self.r0)
        if n < self.snap_n or self.tach_row is None or trig is None:
            return
        try:
            raw = self.ring.read(end - n, n)[self.tach_row].astype(np.float64)
        except LookupError:
            return
        est = estimate_speed(raw, self.fs, self.tach)
        self.speed_hz = est.speed_hz
        if not self._speed_step_on:
            trig.reference_hz = math.nan  # mark afresh when switched on again
            return
        if est.message:
            # Missing/extra pulses or a stuck tach: not a speed to mark a Bode point at.
            return
        req = trig.update(end, est.speed_hz)
        if req is not None:
            self._pending.append(req)

    def _flush_pending(self, *, final: bool = False) -> None:
        keep = []
        for r in self._pending:
            if r.stop <= self.cursor or final:
                start = max(0, self._file_index(r.start))
                stop = min(self._file_index(r.stop), self.writer.n_samples)
                if stop > start:
                    label = r.label
                    if r.stop > self.cursor:
                        label = (label + " (truncated)").strip()
                    self.writer.add_snapshot(start, stop, r.reason, label, r.sync_hz)
                    self.snapshots.append(Snapshot(start, stop, r.reason, label, r.sync_hz))
            else:
                keep.append(r)
        self._pending = keep

    def _check_disk(self) -> bool:
        try:
            self.disk_free_bytes = float(self._disk_usage(str(self.path.parent or ".")).free)
        except OSError:
            return True
        if self.disk_free_bytes < self.min_free_bytes:
            self.last_error = (
                f"recording stopped: only {self.disk_free_bytes / 1e6:.0f} MB free on the disk "
                f"of {self.path} (minimum {self.min_free_bytes / 1e6:.0f} MB)"
            )
            self._on_event("error", self.last_error)
            return False
        return True

    def _failure_message(self, exc: BaseException, when: str) -> str:
        kept = self.recorded_samples / self.fs
        if _is_disk_full(exc):
            return f"disk full: recording stopped at {when}, {kept:.2f} s kept in {self.path}"
        first = str(exc).splitlines()[0] if str(exc) else ""
        return (f"recording stopped at {when}: {type(exc).__name__}: {first}; "
                f"{kept:.2f} s kept in {self.path}")

    def _close(self) -> None:
        try:
            if not self.last_error and not self._write_failed:
                self._drain_requests()
                self._flush_pending(final=True)
        except Exception as exc:  # the snapshots are lost, the data are not
            self.last_error = self.last_error or f"recording: marking snapshots failed: {exc}"
        failed = self._write_failed
        try:
            if failed and hasattr(self.writer, "abort"):
                # After a write failure: the writer gives back its disk reserve,
                # flushes what it can and closes its HDF5 objects here, in the
                # thread that wrote them; the file ends at the last sample on disk.
                self.writer.abort()
            else:
                self.writer.close()
        except Exception as exc:
            msg = f"closing {self.path} failed: {type(exc).__name__}: {exc}"
            self.last_error = f"{self.last_error}; {msg}" if self.last_error else msg
            log.error("%s", msg)
        self.closed = True
        if self._failure is not None:
            exc, when = self._failure
            self.last_error = self._failure_message(exc, when)
            try:  # the free-space figure after the failure (the reserve is given back)
                self.disk_free_bytes = float(
                    self._disk_usage(str(self.path.parent or ".")).free)
            except OSError:
                pass
            self._on_event("error", self.last_error)


def _is_disk_full(exc: BaseException) -> bool:
    """Whether ``exc`` (or its cause) is ENOSPC — also as HDF5's text ("errno = 28")."""
    seen: BaseException | None = exc
    for _ in range(5):
        if seen is None:
            break
        if isinstance(seen, OSError) and seen.errno in (errno.ENOSPC, errno.EDQUOT):
            return True
        text = str(seen)
        if f"errno = {errno.ENOSPC}," in text or "No space left on device" in text:
            return True
        seen = seen.__cause__ or seen.__context__
    return False


def _log_event(level: str, text: str) -> None:
    log.log(logging.ERROR if level == "error" else logging.WARNING if level == "warning"
            else logging.INFO, "%s", text)
