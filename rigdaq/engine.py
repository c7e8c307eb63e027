"""The acquisition engine: backend → reader thread → ring buffer → recorder.

No Qt here.  The reader thread does nothing but ``backend.read()`` and
``ring.write()``, so it never waits for the disk or the GUI; the recorder has
its own thread (:mod:`rigdaq.recorder`); live views read ``engine.ring``.
The backend is always closed when the reader thread ends — normally, at the
end of the data, or after an exception.

Examples
--------
A recording of two seconds of the simulated rig, as fast as possible::

    from rigdaq.backends import MockBackend
    from rigdaq.engine import AcquisitionEngine
    from rigdaq.settings import AppSettings

    s = AppSettings()
    eng = AcquisitionEngine(MockBackend(s, speed=float("inf"), duration_s=2.0), s)
    eng.start()
    eng.start_recording("run.h5")
    eng.wait()                      # until the backend runs out of data
    eng.stop()
    print(eng.status())
"""

from __future__ import annotations

import collections
import logging
import math
import shutil
import threading
import time
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

from postproc.model import ChannelInfo, Gap, RigMetadata, Snapshot
from postproc.recording import RecordingWriter
from rigdaq.backends.protocol import Backend
from rigdaq.recorder import Recorder
from rigdaq.ringbuffer import RingBuffer
from rigdaq.settings import AppSettings
from rigdaq.triggers import SnapshotRequest

__all__ = ["AcquisitionEngine", "EngineError", "EngineStatus"]

log = logging.getLogger("rigdaq.engine")


class EngineError(RuntimeError):
    """The engine cannot do what was asked (message says why)."""


def _weak_callback(method: Callable[[str, str], None]) -> Callable[[str, str], None]:
    """``method`` without a strong reference to its object.

    The recorder keeps its event callback; a bound method would make a
    reference cycle engine → recorder → engine, and a stopped engine (with
    its ring of several tens of MB) would then live until a full garbage
    collection — which the GUI holds off while the engine's threads run.
    """
    ref = weakref.WeakMethod(method)

    def call(level: str, text: str) -> None:
        m = ref()
        if m is not None:
            m(level, text)

    return call


@dataclass(frozen=True)
class EngineStatus:
    """A consistent picture of the engine for the operator (immutable).

    Attributes
    ----------
    samples_acquired
        Samples per channel read from the backend since :meth:`AcquisitionEngine.start`.
    gaps
        Every gap in the stream (stream indices; ``lost_samples`` exact or -1).
    snapshots
        Snapshots of the current (or last) recording, file indices.
    recording_path
        File being written (or last written), ``None`` if none.
    recording
        Whether a recording is being written now.
    recording_s
        Seconds of signal in the file.
    recorded_samples
        Samples per channel in the file.
    recording_start_index
        Stream index (ring index) of the file's first sample.
    disk_free_bytes
        Free space where the recording goes (NaN if unknown).
    backend_description
        ``"NI PCI-4472 Dev1"``, ``"Simulated rig (coastdown)"``, ``"Replay: x.h5"``.
    sample_rate_hz
        Actual (coerced) rate.
    last_error
        Last error for the operator ("" if none): write failure, disk full,
        backend failure.
    running
        Whether the reader thread runs.
    finished
        The backend ran out of data (end of a replay or a scenario).
    lost_samples
        Sum of the known lost sample counts of all gaps.
    timed_save_active
        Whether timed saving is on.
    speed_hz
        Latest speed the recorder measured (NaN when not recording).
    messages
        The last warnings / errors, oldest first, as ``(time, level, text)``.
    """

    samples_acquired: int
    gaps: tuple[Gap, ...]
    snapshots: tuple[Snapshot, ...]
    recording_path: Path | None
    recording: bool
    recording_s: float
    recorded_samples: int
    recording_start_index: int
    disk_free_bytes: float
    backend_description: str
    sample_rate_hz: float
    last_error: str
    running: bool
    finished: bool
    lost_samples: int
    timed_save_active: bool
    speed_hz: float
    messages: tuple[tuple[float, str, str], ...]


WriterFactory = Callable[..., Any]


class AcquisitionEngine:
    """Run a backend continuously into a ring buffer; record on demand.

    Parameters
    ----------
    backend
        Any :class:`rigdaq.backends.Backend`.
    settings
        Application settings (a copy is kept; see :meth:`update_settings`).
    ring_seconds
        Length of the ring buffer (pre-trigger and live views read from it).
    writer_factory
        Makes the recording writer; called like
        :class:`postproc.recording.RecordingWriter` (the seam for tests that
        need a failing disk).
    min_free_bytes
        The recorder stops cleanly below this much free disk space.
    disk_usage
        ``shutil.disk_usage``-like function (tests).
    """

    def __init__(
        self,
        backend: Backend,
        settings: AppSettings,
        *,
        ring_seconds: float = 30.0,
        writer_factory: WriterFactory = RecordingWriter,
        min_free_bytes: float = 200e6,
        disk_usage: Callable[[str], Any] = shutil.disk_usage,
    ) -> None:
        if not ring_seconds > 0:
            raise ValueError(f"ring_seconds must be > 0, got {ring_seconds}")
        self.backend = backend
        self._settings = settings.copy()
        self.ring_seconds = float(ring_seconds)
        self._writer_factory = writer_factory
        self._min_free = float(min_free_bytes)
        self._disk_usage = disk_usage
        self._ring: RingBuffer | None = None
        self._thread: threading.Thread | None = None
        self._stop_evt = threading.Event()
        self._lock = threading.Lock()
        self._samples = 0
        self._running = False
        self._finished = threading.Event()
        self._last_error = ""
        self._messages: collections.deque[tuple[float, str, str]] = collections.deque(maxlen=50)
        self._recorder: Recorder | None = None
        self._last_path: Path | None = None
        self._speed_step_on = True
        self._disk_free = math.nan
        self._disk_checked = -math.inf

    # -------------------------------------------------------------- properties
    @property
    def ring(self) -> RingBuffer:
        """The ring buffer (exists after :meth:`start`)."""
        if self._ring is None:
            raise EngineError("the engine has not been started; call start() first")
        return self._ring

    @property
    def channels(self) -> tuple[ChannelInfo, ...]:
        """Acquired channels, in ring row order."""
        return tuple(self.backend.channels)

    @property
    def sample_rate_hz(self) -> float:
        """The actual (coerced) sample rate (NaN before the NI backend opened)."""
        return float(self.backend.sample_rate_hz)

    @property
    def settings(self) -> AppSettings:
        """A copy of the settings in use."""
        return self._settings.copy()

    @property
    def running(self) -> bool:
        """Whether the reader thread runs."""
        return self._running

    # ---------------------------------------------------------------- control
    def start(self) -> None:
        """Open the backend and start the reader thread (raises if the backend cannot open)."""
        if self._thread is not None and self._thread.is_alive():
            return
        self._stop_evt.clear()
        self._finished.clear()
        self._last_error = ""
        try:
            self.backend.open()
        except Exception:
            self.backend.close()
            raise
        fs = self.sample_rate_hz
        n_ch = len(self.channels)
        self._ring = RingBuffer(n_ch, max(2, round(self.ring_seconds * fs)))
        self._samples = 0
        self._running = True
        self._thread = threading.Thread(target=self._reader, name="rigdaq-reader", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 10.0) -> None:
        """Stop acquisition and recording; the backend is closed.  Idempotent.

        The reader stops first, so the file ends with the last sample acquired.
        """
        self._stop_evt.set()
        t = self._thread
        if t is not None and t.is_alive() and t is not threading.current_thread():
            t.join(timeout)
            if t.is_alive():  # pragma: no cover - a driver call hung
                self._event("error", f"reader thread did not stop within {timeout:.0f} s")
        if t is None or not t.is_alive():
            self.backend.close()  # idempotent; covers a reader that never ran
        self._running = False
        self.stop_recording()

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the backend ran out of data or the reader stopped; True if it did."""
        t = self._thread
        if t is None:
            return True
        t.join(timeout)
        return not t.is_alive()

    def _reader(self) -> None:
        ring = self._ring
        assert ring is not None
        try:
            while not self._stop_evt.is_set():
                block = self.backend.read()
                if block is None:
                    self._finished.set()
                    break
                for _lost, reason in block.gaps:
                    self._event("warning", f"gap in the acquisition: {reason}")
                if getattr(self.backend, "can_wait", False):
                    self._wait_for_recorder(ring, block.n_samples)
                ring.write(block.data, block.gaps)
                self._samples += block.n_samples
        except Exception as exc:
            self._last_error = f"acquisition stopped: {type(exc).__name__}: {exc}"
            self._event("error", self._last_error)  # reported once, without a traceback
            log.debug("reader thread failed", exc_info=True)
        finally:
            try:
                self.backend.close()
            except Exception as exc:  # pragma: no cover - reported, nothing else to do
                self._event("error", f"closing the backend failed: {exc}")
            ring.close()
            self._running = False

    def _wait_for_recorder(self, ring: RingBuffer, incoming: int) -> None:
        """Hold a source that can wait until the recorder is within half a ring.

        Faster than real time, a simulated or replayed source would otherwise
        overwrite samples the recorder has not written yet.
        """
        # keep half a ring of margin; a block too large for that only has to fit
        half = ring.capacity // 2
        limit = half if incoming <= half else ring.capacity
        while not self._stop_evt.is_set():
            rec = self._recorder
            if rec is None or not rec.alive:
                return
            behind = ring.end - rec.cursor
            if behind <= 0 or behind + incoming <= limit:  # caught up, or room enough
                return
            time.sleep(0.001)

    # ------------------------------------------------------------- recording
    def start_recording(
        self,
        path: str | Path | None = None,
        metadata: RigMetadata | None = None,
        *,
        start_index: int | None = None,
        stop_index: int | None = None,
    ) -> Path:
        """Start writing the stream to ``path`` (default: the next numbered file).

        The file starts ``saving.pretrigger_s`` before now (the ring holds
        it), so a pre-trigger save right after the start still has its
        history; ``start_index`` instead starts it at that stream index (or
        the oldest sample the ring still holds).  With ``stop_index`` the
        recording ends by itself at that stream index (exclusive).  Raises :class:`EngineError`
        if already recording, not running, or the disk is (nearly) full — no
        file is created then.
        """
        if self._ring is None:
            raise EngineError("start the engine before recording")
        with self._lock:
            if self._recorder is not None and self._recorder.alive:
                raise EngineError(f"already recording to {self._recorder.path}")
            s = self._settings
            path = Path(path) if path is not None else s.saving.next_path()
            path.parent.mkdir(parents=True, exist_ok=True)
            self._refuse_full_disk(path)
            fs = self.sample_rate_hz
            ring = self._ring
            end = ring.end
            if start_index is None:
                r0 = max(ring.start, end - round(s.saving.pretrigger_s * fs))
            else:
                r0 = min(max(ring.start, int(start_index)), end)
            meta = metadata if metadata is not None else s.metadata
            try:
                writer = self._writer_factory(
                    path,
                    self.channels,
                    fs,
                    metadata=meta,
                    source=self.backend.source,
                    device=self.backend.device,
                    requested_rate_hz=self.backend.requested_rate_hz,
                    settings={**s.to_dict(), "backend": self.backend.description},
                    start_time=datetime.now(UTC) - timedelta(seconds=(end - r0) / fs),
                )
            except OSError as exc:
                self._refresh_disk_free(path.parent, force=True)
                msg = str(exc) if str(exc).startswith("disk full") else (
                    f"cannot create {path}: {exc.strerror or exc}")
                raise EngineError(msg) from exc
            tach_rows = [i for i, c in enumerate(self.channels) if c.role == "tach"]
            self._recorder = Recorder(
                ring,
                writer,
                start_index=r0,
                sample_rate_hz=fs,
                tach_row=tach_rows[0] if tach_rows else None,
                tach=s.tach,
                snapshot_s=s.saving.snapshot_s,
                speed_step_rpm=s.saving.speed_step_rpm,
                min_free_bytes=self._min_free,
                on_event=_weak_callback(self._event),
                disk_usage=self._disk_usage,
                stop_index=stop_index,
            )
            self._recorder.set_speed_step(self._speed_step_on)
            self._last_path = path
            self._recorder.start()
        self._event("info", f"recording to {path}")
        return path

    def _refuse_full_disk(self, path: Path) -> None:
        free = self._refresh_disk_free(path.parent, force=True)
        if free < self._min_free:
            raise EngineError(
                f"disk full: only {free / 1e6:.0f} MB free on the disk of {path.parent} "
                f"(a recording needs {self._min_free / 1e6:.0f} MB); recording not started"
            )

    def _refresh_disk_free(self, folder: Path, *, force: bool = False) -> float:
        """Free bytes on ``folder``'s disk (re-read at most once a second unless ``force``)."""
        now = time.monotonic()
        if force or now - self._disk_checked >= 1.0:
            self._disk_checked = now
            try:
                while not folder.exists() and folder != folder.parent:
                    folder = folder.parent
                self._disk_free = float(self._disk_usage(str(folder)).free)
            except OSError:
                self._disk_free = math.nan
        return self._disk_free

    def stop_recording(self, at_index: int | None = None, *, extend: bool = True) -> None:
        """Finish the file and close it.

        Parameters
        ----------
        at_index
            Last stream index (exclusive) to write; default the ring's end now.
        extend
            Write on until the pending snapshots are complete (default); with
            ``False`` the file ends exactly at ``at_index`` and a snapshot still
            filling is stored shortened.
        """
        with self._lock:
            rec = self._recorder
        if rec is not None and not rec.closed:
            rec.stop(at_index, extend=extend)
            if rec.last_error:
                self._last_error = rec.last_error

    @property
    def recording(self) -> bool:
        """Whether a recording is being written."""
        rec = self._recorder
        return rec is not None and rec.alive

    def save_snapshot(self, reason: str = "manual", label: str = "") -> SnapshotRequest:
        """Mark a snapshot now (the old VI's Save button).

        With ``saving.pretrigger_s > 0`` the snapshot starts that long before
        the press (reason ``"pretrigger"``) and ends ``snapshot_s`` after it;
        otherwise it is ``[press, press + snapshot_s)``.
        """
        rec = self._require_recording()
        s = self._settings.saving
        fs = self.sample_rate_hz
        press = self.ring.end
        pre = round(s.pretrigger_s * fs)
        n = max(1, round(s.snapshot_s * fs))
        if reason in ("manual", "pretrigger"):
            reason = "pretrigger" if pre > 0 else "manual"
        else:
            pre = 0
        req = SnapshotRequest(press - pre, press + n, reason, label)
        rec.request(req)
        return req

    def start_timed_save(self) -> None:
        """Timed save: a snapshot every ``timed_wait_s`` for ``timed_duration_s``."""
        rec = self._require_recording()
        s = self._settings.saving
        rec.start_timed(self.ring.end, s.timed_wait_s, s.timed_duration_s)

    def stop_timed_save(self) -> None:
        """Switch timed saving off."""
        if self._recorder is not None:
            self._recorder.stop_timed()

    def set_speed_step_saving(self, on: bool) -> None:
        """Switch the speed-step snapshots (every ``saving.speed_step_rpm``) on or off.

        Applies to the current recording and the next ones.
        """
        self._speed_step_on = bool(on)
        rec = self._recorder
        if rec is not None and rec.alive:
            rec.set_speed_step(self._speed_step_on)

    @property
    def speed_step_saving(self) -> bool:
        """Whether speed-step snapshots are on."""
        return self._speed_step_on

    def _require_recording(self) -> Recorder:
        rec = self._recorder
        if rec is None or not rec.alive:
            raise EngineError("not recording: start a recording before saving snapshots")
        return rec

    def update_settings(self, settings: AppSettings) -> None:
        """Use new settings: tach and speed step at once, saving from the next snapshot.

        DAQ and channel settings take effect when the engine is started again
        with a new backend.
        """
        self._settings = settings.copy()
        rec = self._recorder
        if rec is not None and rec.alive:
            rec.configure(self._settings.tach, self._settings.saving.speed_step_rpm)

    # ----------------------------------------------------------------- status
    def _event(self, level: str, text: str) -> None:
        self._messages.append((time.time(), level, text))
        getattr(log, "warning" if level == "warning" else "error" if level == "error" else "info")(
            "%s", text
        )

    def status(self) -> EngineStatus:
        """A snapshot of the engine state (cheap; call it from a GUI timer)."""
        ring = self._ring
        rec = self._recorder
        gaps = ring.gaps if ring is not None else ()
        fs = self.sample_rate_hz
        last_error = self._last_error
        if rec is not None and rec.last_error:
            last_error = rec.last_error
        recorded = rec.recorded_samples if rec is not None else 0
        if rec is not None and rec.alive:
            disk = rec.disk_free_bytes
        else:  # not recording: the figure of the disk the next file goes to, kept fresh
            folder = self._last_path.parent if self._last_path is not None else Path(
                self._settings.saving.folder).expanduser()
            disk = self._refresh_disk_free(folder)
        return EngineStatus(
            samples_acquired=self._samples,
            gaps=tuple(gaps),
            snapshots=tuple(rec.snapshots) if rec is not None else (),
            recording_path=self._last_path,
            recording=rec is not None and rec.alive,
            recording_s=recorded / fs if fs > 0 else 0.0,
            recorded_samples=recorded,
            recording_start_index=rec.r0 if rec is not None else 0,
            disk_free_bytes=disk,
            backend_description=self.backend.description,
            sample_rate_hz=fs,
            last_error=last_error,
            running=self._running,
            finished=self._finished.is_set(),
            lost_samples=sum(max(0, g.lost_samples) for g in gaps),
            timed_save_active=rec is not None and rec.alive and rec.timed_active(),
            speed_hz=rec.speed_hz if rec is not None and rec.alive else math.nan,
            messages=tuple(self._messages),
        )

    def __enter__(self) -> AcquisitionEngine:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

