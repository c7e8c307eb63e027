"""The HDF5 recording format: an incremental, crash-safe writer and a reader.

The layout is documented in ``docs/recording-format.md``.  In short::

    /                      attrs: format, schema_version, sample_rate_hz, ...
    /channels/<name>       float32 (n,), chunked, extendible; attrs: units, role, gains ...
    /gaps                  compound (index, lost_samples, reason), extendible
    /snapshots             compound (start, stop, reason, label, sync_hz), extendible

The writer opens the file in SWMR mode (single writer, multiple readers): all
datasets are created up front, appends only resize them, and the file is
flushed at least every ``flush_interval_s``.  Another process can open it
with :func:`open_recording` while it is written (and call
:meth:`Recording.refresh`), and a writer killed with SIGKILL leaves a file
that opens and holds every sample up to its last flush.

After every successful flush the writer stores the number of samples per
channel that reached the file in the scalar dataset ``/valid_samples``; the
reader never reads past it (a failed flush can leave the dataset extents grown
over chunks that never reached the disk).  While it writes, the writer keeps a
small reserve file next to the recording; after a write failure (disk full) it
deletes the reserve, so the final flush and close have room to finish and the
file ends at the last sample appended.  :func:`repair_copy` makes a copy of a
file left by a crashed writer that plain (non-SWMR) HDF5 readers open.

Examples
--------
>>> import tempfile, os
>>> from postproc.model import rig_channels
>>> path = os.path.join(tempfile.mkdtemp(), "demo.h5")
>>> with RecordingWriter(path, rig_channels(), 100_000.0) as w:
...     w.append(np.zeros((5, 1000)))
...     _ = w.add_snapshot(0, 1000, "manual")
>>> with open_recording(path) as rec:
...     rec.n_samples, len(rec.snapshots), rec.complete
(1000, 1, True)
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import shutil
import time
from collections.abc import Iterator, Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from postproc.model import (
    PROBE_ROLES,
    SNAPSHOT_REASONS,
    ChannelInfo,
    FormatError,
    Gap,
    RigMetadata,
    Snapshot,
    SnapshotData,
)

FORMAT_NAME = "rotor-rig-recording"
SCHEMA_VERSION = 1
"""Version of the layout this module writes; the reader accepts 1..SCHEMA_VERSION."""

_REASON_LEN = 64
_LABEL_LEN = 128
GAP_DTYPE = np.dtype([("index", "<i8"), ("lost_samples", "<i8"), ("reason", f"S{_REASON_LEN}")])
SNAPSHOT_DTYPE = np.dtype(
    [
        ("start", "<i8"),
        ("stop", "<i8"),
        ("reason", "S16"),
        ("label", f"S{_LABEL_LEN}"),
        ("sync_hz", "<f8"),
    ]
)
_CHANNEL_ATTRS = (
    "role",
    "physical_channel",
    "amp_gain",
    "inverted",
    "probe_gain_v_per_m",
    "dc_offset_m",
    "calibration_id",
    "sensor_angle_deg",
)


def _encode(text: str, length: int) -> bytes:
    raw = text.encode("utf-8")
    if len(raw) > length:
        raw = raw[:length]
        while raw:  # never cut a multi-byte character in half
            try:
                raw.decode("utf-8")
                break
            except UnicodeDecodeError:
                raw = raw[:-1]
    return raw


def _decode(value: bytes | str) -> str:
    return value.decode("utf-8") if isinstance(value, bytes) else str(value)


class RecordingWriter:
    """Write a recording incrementally, crash-safe and readable while written.

    Parameters
    ----------
    path
        File to create (an existing file is an error: recordings are never
        overwritten by accident).
    channels
        The acquired channels, in the order of the rows given to :meth:`append`.
    sample_rate_hz
        The *actual* sample rate (as coerced by the board).
    metadata
        Rig and test description.
    source, device
        Who produced the data (``"nidaqmx"``, ``"mock"``, ``"replay"``,
        ``"legacy"``, ``"simulator"``) and a human-readable device name.
    requested_rate_hz
        The rate the user asked for (NaN if not applicable).
    settings
        The producing application's full settings, JSON-serialisable; stored
        verbatim so the run can be reproduced.
    start_time
        Wall-clock time of the first sample (default: now, UTC).
    flush_interval_s
        Longest time between flushes during :meth:`append`.
    chunk_samples
        HDF5 chunk length per channel.
    swmr
        Open in SWMR mode (default).  Off only for one-shot writers such as
        the legacy import, which then may add auxiliary datasets.
    reserve_bytes
        Size of the reserve file kept next to the recording while it is
        written (default: twice the chunk cache plus 1 MiB); 0 = none.

    Raises
    ------
    OSError
        With ``errno.ENOSPC`` and a message starting ``"disk full:"`` when
        there is no room for the reserve; no file is left behind then.
    """

    def __init__(
        self,
        path: str | Path,
        channels: Sequence[ChannelInfo],
        sample_rate_hz: float,
        *,
        metadata: RigMetadata | None = None,
        source: str = "",
        device: str = "",
        requested_rate_hz: float | None = None,
        settings: Mapping[str, Any] | None = None,
        start_time: datetime | None = None,
        flush_interval_s: float = 1.0,
        chunk_samples: int = 65536,
        swmr: bool = True,
        reserve_bytes: int | None = None,
    ) -> None:
        self.path = Path(path)
        channels = tuple(channels)
        if not channels:
            raise ValueError(f"{self.path}: a recording needs at least one channel")
        names = [c.name for c in channels]
        if len(set(names)) != len(names):
            raise ValueError(f"{self.path}: channel names must be unique, got {names}")
        probe_roles = [c.role for c in channels if c.is_probe]
        if len(set(probe_roles)) != len(probe_roles):
            raise ValueError(f"{self.path}: each probe role may appear once, got {probe_roles}")
        if not (math.isfinite(sample_rate_hz) and sample_rate_hz > 0):
            raise ValueError(f"{self.path}: sample_rate_hz must be > 0, got {sample_rate_hz}")
        if not flush_interval_s > 0:
            raise ValueError(f"{self.path}: flush_interval_s must be > 0, got {flush_interval_s}")
        if chunk_samples < 1024:
            raise ValueError(f"{self.path}: chunk_samples must be >= 1024, got {chunk_samples}")
        if self.path.exists():
            raise FileExistsError(f"{self.path}: file exists; recordings are never overwritten")
        settings_json = json.dumps(dict(settings or {}), sort_keys=True, default=str)
        self.channels = channels
        self.sample_rate_hz = float(sample_rate_hz)
        self.flush_interval_s = float(flush_interval_s)
        self._n = 0
        self._flushed_n = 0
        self._n_gaps = 0
        self._n_snapshots = 0
        self._closed = False
        start = start_time or datetime.now(UTC)
        if start.tzinfo is None:
            start = start.replace(tzinfo=UTC)

        # ~4 chunks per channel in the chunk cache keeps partial chunks resident
        cache = max(1 << 20, 4 * chunk_samples * 4 * len(channels))
        self._reserve: Path | None = None
        self._make_reserve(2 * cache + (1 << 20) if reserve_bytes is None else int(reserve_bytes))
        try:
            self._file = h5py.File(self.path, "w", libver="latest", rdcc_nbytes=cache)
        except BaseException:
            self._release_reserve()
            with contextlib.suppress(OSError):
                self.path.unlink()  # h5py may have created it before failing
            raise
        f = self._file
        try:
            f.attrs["format"] = FORMAT_NAME
            f.attrs["schema_version"] = SCHEMA_VERSION
            f.attrs["sample_rate_hz"] = self.sample_rate_hz
            f.attrs["requested_rate_hz"] = (
                float("nan") if requested_rate_hz is None else float(requested_rate_hz)
            )
            f.attrs["start_time"] = start.isoformat()
            f.attrs["source"] = source
            f.attrs["device"] = device
            f.attrs["metadata_json"] = json.dumps((metadata or RigMetadata()).to_dict())
            f.attrs["settings_json"] = settings_json
            f.attrs["closed_cleanly"] = False
            f.attrs["created_by"] = "postproc.recording"
            grp = f.create_group("channels")
            grp.attrs["order"] = json.dumps(names)
            self._datasets = []
            for ch in channels:
                ds = grp.create_dataset(
                    ch.name,
                    shape=(0,),
                    maxshape=(None,),
                    dtype="<f4",
                    chunks=(chunk_samples,),
                )
                ds.attrs["units"] = ch.raw_units
                for key in _CHANNEL_ATTRS:
                    ds.attrs[key] = getattr(ch, key)
                self._datasets.append(ds)
            self._gaps = f.create_dataset(
                "gaps", shape=(0,), maxshape=(None,), dtype=GAP_DTYPE, chunks=(256,)
            )
            self._gaps.attrs["units"] = json.dumps(
                {"index": "sample", "lost_samples": "sample periods", "reason": "text"}
            )
            self._snaps = f.create_dataset(
                "snapshots", shape=(0,), maxshape=(None,), dtype=SNAPSHOT_DTYPE, chunks=(256,)
            )
            self._snaps.attrs["units"] = json.dumps(
                {"start": "sample", "stop": "sample", "reason": "text", "label": "text",
                 "sync_hz": "Hz"}
            )
            # samples per channel known to be in the file (written before SWMR starts,
            # so its storage exists and later writes go in place)
            self._valid = f.create_dataset("valid_samples", data=np.int64(0))
            self._valid.attrs["units"] = "sample"
            self._swmr = swmr
            if swmr:
                f.swmr_mode = True
            f.flush()
        except BaseException:
            with contextlib.suppress(Exception):
                f.close()
            self._release_reserve()
            with contextlib.suppress(OSError):
                self.path.unlink()
            raise
        self._last_flush = time.monotonic()

    def _make_reserve(self, nbytes: int) -> None:
        """Claim ``nbytes`` of disk next to the file, given back after a write failure."""
        if nbytes <= 0:
            return
        reserve = self.path.with_name(f".{self.path.name}.reserve")
        try:
            fd = os.open(reserve, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        except FileExistsError:
            return  # a reserve left by a crash: leave it, it still reserves the space
        try:
            try:
                os.posix_fallocate(fd, 0, nbytes)
            except OSError as exc:
                if exc.errno not in (errno.EOPNOTSUPP, errno.EINVAL):
                    raise
                os.write(fd, b"\0" * nbytes)  # file systems without fallocate
        except OSError as exc:
            os.close(fd)
            reserve.unlink()
            if exc.errno == errno.ENOSPC:
                raise OSError(
                    errno.ENOSPC,
                    f"disk full: no room for a recording in {self.path.parent} "
                    f"({shutil.disk_usage(self.path.parent).free / 1e6:.0f} MB free)",
                ) from None
            raise
        os.close(fd)
        self._reserve = reserve

    def _release_reserve(self) -> None:
        reserve, self._reserve = self._reserve, None
        if reserve is not None:
            with contextlib.suppress(OSError):
                reserve.unlink()

    # -- writing -----------------------------------------------------------------
    @property
    def n_samples(self) -> int:
        """Samples per channel appended so far."""
        return self._n

    @property
    def flushed_samples(self) -> int:
        """Samples per channel that had reached the file at the last flush."""
        return self._flushed_n

    @property
    def file(self) -> h5py.File:
        """The open h5py file (for auxiliary datasets when ``swmr=False``)."""
        return self._file

    def _check_open(self) -> None:
        if self._closed:
            raise ValueError(f"{self.path}: recording is closed")

    def append(self, block: np.ndarray) -> None:
        """Append a block of samples, shape ``(n_channels, n)``, in raw units."""
        self._check_open()
        block = np.asarray(block)
        if block.ndim != 2 or block.shape[0] != len(self.channels):
            raise ValueError(
                f"{self.path}: block shape {block.shape} does not match "
                f"({len(self.channels)}, n) for channels {[c.name for c in self.channels]}"
            )
        n = block.shape[1]
        if n:
            new = self._n + n
            for row, ds in zip(block, self._datasets, strict=True):
                ds.resize((new,))
                ds[self._n : new] = row
            self._n = new
        if time.monotonic() - self._last_flush >= self.flush_interval_s:
            self.flush()

    def add_gap(self, lost_samples: int, reason: str) -> Gap:
        """Record that ``lost_samples`` sample periods are missing before the next sample.

        Use ``-1`` when the count is unknown (it then counts as zero in
        :meth:`Recording.time_at`).
        """
        self._check_open()
        lost = int(lost_samples)
        if lost < -1:
            raise ValueError(f"{self.path}: lost_samples must be >= 0 or -1 (unknown), got {lost}")
        gap = Gap(self._n, lost, reason)
        self._gaps.resize((self._n_gaps + 1,))
        self._gaps[self._n_gaps] = (gap.index, gap.lost_samples, _encode(reason, _REASON_LEN))
        self._n_gaps += 1
        self.flush()
        return gap

    def add_snapshot(
        self, start: int, stop: int, reason: str, label: str = "", sync_hz: float = math.nan
    ) -> int:
        """Mark ``[start, stop)`` of the stored samples as a snapshot; returns its index.

        The range may reach past the samples appended so far (a timed save
        that is still filling); readers ignore it until the data are there.
        """
        self._check_open()
        snap = Snapshot(int(start), int(stop), reason, label, float(sync_hz))
        self._snaps.resize((self._n_snapshots + 1,))
        self._snaps[self._n_snapshots] = (
            snap.start,
            snap.stop,
            _encode(reason, 16),
            _encode(label, _LABEL_LEN),
            snap.sync_hz,
        )
        self._n_snapshots += 1
        self.flush()
        return self._n_snapshots - 1

    def flush(self) -> None:
        """Push everything appended so far to the file (readers and crash survivors see it)."""
        self._check_open()
        self._flush()

    def _flush(self) -> None:
        # data first; only once they are in the file does /valid_samples cover them
        self._file.flush()
        self._flushed_n = self._n
        self._valid[()] = self._n
        self._file.flush()
        self._last_flush = time.monotonic()

    @property
    def kept_samples(self) -> int:
        """Samples per channel the file holds for certain (all of them after a clean close)."""
        return self._flushed_n

    def close(self) -> None:
        """Flush, close, and mark the file as closed cleanly."""
        if self._closed:
            return
        self._closed = True
        try:
            self._flush()
        finally:
            # after a write failure (disk full) the file still holds everything up
            # to the last successful flush; closing must not lose that
            self._file.close()
            self._release_reserve()
        # SWMR forbids attribute changes while open; mark completion afterwards.
        with h5py.File(self.path, "r+", libver="latest") as f:
            f.attrs["closed_cleanly"] = True

    def abort(self) -> None:
        """Close after a write failure without raising.

        Call it from the thread that wrote.  The reserve file is given back
        first, so HDF5 has room to write its caches and the file closes
        consistently; then the datasets and the file are closed in order.  A
        chunk whose write failed is not written again by HDF5, so the file
        keeps — and ``/valid_samples`` claims — the samples of the last
        successful flush (:attr:`kept_samples`); it stays marked as not closed
        cleanly.
        """
        if self._closed:
            return
        self._closed = True
        self._release_reserve()
        with contextlib.suppress(OSError, RuntimeError, ValueError):
            self._valid[()] = self._flushed_n  # what a successful flush put in the file
            self._file.flush()
        self._close_objects()

    def _close_objects(self) -> bool:
        """Close every dataset, then the file; ``False`` if HDF5 could not write its caches."""
        ok = True
        objs = [*self._datasets, self._gaps, self._snaps, self._valid]
        for obj in objs:
            try:
                if obj.id.valid:
                    obj.id.close()
            except (OSError, RuntimeError, ValueError):
                ok = False
        try:
            self._file.close()
        except (OSError, RuntimeError, ValueError):
            ok = False
        return ok

    def discard_if_empty(self) -> bool:
        """Close and delete the file if no sample was appended; ``True`` if deleted."""
        if self._n:
            return False
        if not self._closed:
            self._closed = True
            self._close_objects()
            self._release_reserve()
        with contextlib.suppress(OSError):
            self.path.unlink()
        return not self.path.exists()

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def _lookup3(data: bytes, initval: int = 0) -> int:
    """Bob Jenkins' lookup3 ``hashlittle``: HDF5's metadata checksum."""
    m = 0xFFFFFFFF

    def rot(x: int, k: int) -> int:
        return ((x << k) | (x >> (32 - k))) & m

    n = len(data)
    a = b = c = (0xDEADBEEF + n + initval) & m
    if n == 0:
        return c
    pos = 0
    while n - pos > 12:
        a = (a + int.from_bytes(data[pos : pos + 4], "little")) & m
        b = (b + int.from_bytes(data[pos + 4 : pos + 8], "little")) & m
        c = (c + int.from_bytes(data[pos + 8 : pos + 12], "little")) & m
        a = (a - c) & m; a ^= rot(c, 4); c = (c + b) & m  # noqa: E702
        b = (b - a) & m; b ^= rot(a, 6); a = (a + c) & m  # noqa: E702
        c = (c - b) & m; c ^= rot(b, 8); b = (b + a) & m  # noqa: E702
        a = (a - c) & m; a ^= rot(c, 16); c = (c + b) & m  # noqa: E702
        b = (b - a) & m; b ^= rot(a, 19); a = (a + c) & m  # noqa: E702
        c = (c - b) & m; c ^= rot(b, 4); b = (b + a) & m  # noqa: E702
        pos += 12
    tail = data[pos:].ljust(12, b"\0")  # the last 1..12 bytes, zero-padded
    a = (a + int.from_bytes(tail[0:4], "little")) & m
    b = (b + int.from_bytes(tail[4:8], "little")) & m
    c = (c + int.from_bytes(tail[8:12], "little")) & m
    c ^= b; c = (c - rot(b, 14)) & m  # noqa: E702
    a ^= c; a = (a - rot(c, 11)) & m  # noqa: E702
    b ^= a; b = (b - rot(a, 25)) & m  # noqa: E702
    c ^= b; c = (c - rot(b, 16)) & m  # noqa: E702
    a ^= c; a = (a - rot(c, 4)) & m  # noqa: E702
    b ^= a; b = (b - rot(a, 14)) & m  # noqa: E702
    c ^= b; c = (c - rot(b, 24)) & m  # noqa: E702
    return c


def repair_copy(src: str | Path, dst: str | Path) -> Path:
    """Copy a recording left by a crashed writer so that plain HDF5 readers open it.

    A writer that did not close its file (killed, power cut) leaves the SWMR
    write flag set in the superblock; SWMR readers (:func:`open_recording`)
    open such a file, plain ones refuse it.  This copies ``src`` to ``dst``
    and, in the copy only, clears the superblock's consistency flags
    (what ``h5clear -s`` does) and, if the superblock claims a longer file
    than was written, extends the copy to that length.  ``src`` is only read.
    The copy keeps ``@closed_cleanly`` false: it is still an interrupted
    recording, holding the samples of the last flush.

    Raises
    ------
    FileExistsError
        If ``dst`` exists.
    FormatError
        If ``src`` is not an HDF5 file with a version 2/3 superblock.
    """
    src, dst = Path(src), Path(dst)
    if dst.exists():
        raise FileExistsError(f"{dst}: file exists; give a new name for the repaired copy")
    with open(src, "rb") as f:
        head = f.read(1 << 16)
    base = next((off for off in (0, 512, 1024, 2048, 4096, 8192, 16384, 32768)
                 if head[off : off + 8] == _HDF5_SIGNATURE), None)
    if base is None:
        raise FormatError(f"{src}: not an HDF5 file (no superblock signature)")
    version, size_off = head[base + 8], head[base + 9]
    if version not in (2, 3) or size_off not in (4, 8):
        raise FormatError(
            f"{src}: HDF5 superblock version {version} has no SWMR flag to clear "
            f"(only versions 2 and 3, written with libver='latest', do)"
        )
    end = base + 12 + 4 * size_off  # signature..root address; the checksum follows
    sb = bytearray(head[base:end])
    stored = int.from_bytes(head[end : end + 4], "little")
    if _lookup3(bytes(sb)) != stored:
        raise FormatError(f"{src}: HDF5 superblock checksum does not match; not repairable")
    eof = int.from_bytes(sb[12 + 2 * size_off : 12 + 3 * size_off], "little")
    sb[11] = 0  # file consistency flags: not open for writing, no SWMR writer
    tmp = dst.with_name(f".{dst.name}.partial")
    try:
        shutil.copyfile(src, tmp)
        with open(tmp, "r+b") as f:
            f.seek(base)
            f.write(bytes(sb) + _lookup3(bytes(sb)).to_bytes(4, "little"))
            if f.seek(0, os.SEEK_END) < base + eof:
                f.truncate(base + eof)
        os.replace(tmp, dst)
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()
    return dst


def open_recording(path: str | Path) -> Recording:
    """Open a recording for reading (also while it is being written).

    Raises
    ------
    FormatError
        If the file is not a recording, is of an unknown or newer schema, or a
        dataset is malformed.  The message names the file and the field.
    FileNotFoundError
        If there is no such file.
    """
    return Recording(path)


_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
_SWMR_WRITE_FLAG = 0x04
"""Superblock v3 file-consistency flag: a writer has the file open in SWMR mode."""
_GROWTH_RECHECK_S = 0.25
"""How long a short file flagged as SWMR-written is watched for growth before it is
called truncated (a live writer flushes at least every second; see ``flush_interval_s``)."""


def _superblock_end(head: bytes) -> tuple[int, int] | None:
    """``(end of file address, consistency flags)`` from the HDF5 superblock, or None.

    The superblock sits at offset 0 or at 512, 1024, 2048 ... (after a user
    block).  Versions 0/1 and 2/3 store the base address and the end-of-file
    address at different offsets (HDF5 File Format Specification, "Superblock").
    HDF5 itself compares that address with the file's size (user block
    included).  Returns None when no superblock is found in ``head`` (then it
    is not HDF5, and h5py says so without retrying).
    """
    offsets = [0] + [512 << k for k in range(12)]
    for off in offsets:
        if off + 8 > len(head):
            break
        if head[off:off + 8] != _HDF5_SIGNATURE:
            continue
        sb = head[off:]
        version = sb[8] if len(sb) > 8 else -1
        if version in (0, 1):
            if len(sb) < 16:
                return -1, 0
            size_o = sb[13]
            p = 24 + (4 if version == 1 else 0)
            flags = 0
        elif version in (2, 3):
            if len(sb) < 12:
                return -1, 0
            size_o = sb[9]
            flags = sb[11]
            p = 12
        else:
            return None
        if size_o not in (2, 4, 8) or len(sb) < p + 3 * size_o:
            return -1, flags
        fields = [int.from_bytes(sb[p + k * size_o:p + (k + 1) * size_o], "little")
                  for k in range(3)]
        eof = fields[2]  # after base address and free-space/extension address
        if eof == (1 << (8 * size_o)) - 1:  # "undefined address"
            return None
        return eof, flags
    return None


def _check_complete_file(path: Path) -> None:
    """Refuse a file shorter than its HDF5 superblock says, before h5py opens it.

    h5py's SWMR read mode skips HDF5's own truncation check and then retries
    reads of the missing metadata without end (a truncated copy used to hang
    every reader).  A file that a live SWMR writer is extending is recognised
    by its consistency flag and by its size or stored end changing within
    :data:`_GROWTH_RECHECK_S`; it is opened as before.
    """
    size = path.stat().st_size
    if size == 0:
        raise FormatError(f"{path}: empty file (0 bytes), not a recording")
    with path.open("rb") as fh:
        head = fh.read(1 << 20)
    info = _superblock_end(head)
    if info is None:
        return
    end, flags = info
    if end < 0:
        raise FormatError(
            f"{path}: truncated recording: {size} bytes, too short to hold its HDF5 superblock"
        )
    if size >= end:
        return
    if flags & _SWMR_WRITE_FLAG:
        time.sleep(_GROWTH_RECHECK_S)
        with path.open("rb") as fh:
            again = _superblock_end(fh.read(1 << 20))
        if again is not None and (again[0] != end or path.stat().st_size != size):
            return  # growing: a writer is at work
    raise FormatError(
        f"{path}: truncated recording: the file has {size} bytes but its HDF5 superblock "
        f"says {end} ({100.0 * size / end:.3g} % present); it was cut short "
        "(interrupted copy or download?) - copy it again from the original"
    )


class Recording:
    """Read access to a recording; see :func:`open_recording`."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._raw: Any = None   # the file opened for _read_chunks
        if not self.path.is_file():
            raise FileNotFoundError(f"{self.path}: no such recording file")
        try:
            _check_complete_file(self.path)
        except OSError as err:
            raise FormatError(f"{self.path}: cannot read ({err.strerror or err})") from None
        try:
            self._file = h5py.File(self.path, "r", libver="latest", swmr=True)
        except OSError as err:
            try:
                self._file = h5py.File(self.path, "r")
            except OSError:
                raise FormatError(f"{self.path}: not a readable HDF5 file ({err})") from None
        try:
            self._load_header()
            self.refresh()
        except FormatError:
            self._file.close()
            raise
        except (KeyError, ValueError, TypeError) as err:
            self._file.close()
            raise FormatError(f"{self.path}: malformed recording ({err})") from None

    # -- header --------------------------------------------------------------------
    def _attr(self, name: str, where: h5py.HLObject | None = None) -> Any:
        obj = self._file if where is None else where
        if name not in obj.attrs:
            raise FormatError(f"{self.path}: attribute {obj.name}@{name} is missing")
        value = obj.attrs[name]
        return _decode(value) if isinstance(value, bytes) else value

    def _load_header(self) -> None:
        f = self._file
        fmt = f.attrs.get("format")
        if fmt is None or _decode(fmt) != FORMAT_NAME:
            raise FormatError(
                f"{self.path}: not a rig recording (attribute /@format is {fmt!r}, "
                f"expected {FORMAT_NAME!r})"
            )
        version = self._attr("schema_version")
        if isinstance(version, np.generic):
            version = version.item()
        if not isinstance(version, (int, np.integer)) or not 1 <= int(version) <= SCHEMA_VERSION:
            raise FormatError(
                f"{self.path}: schema_version {version} is not supported; this version of "
                f"postproc reads schema 1..{SCHEMA_VERSION} (a newer file needs a newer postproc)"
            )
        self.schema_version = int(version)
        self.sample_rate_hz = float(self._attr("sample_rate_hz"))
        if not (math.isfinite(self.sample_rate_hz) and self.sample_rate_hz > 0):
            raise FormatError(f"{self.path}: /@sample_rate_hz must be > 0, got {self.sample_rate_hz}")
        self.requested_rate_hz = float(f.attrs.get("requested_rate_hz", math.nan))
        self.start_time = datetime.fromisoformat(self._attr("start_time"))
        self.source = str(self._attr("source"))
        self.device = str(self._attr("device"))
        try:
            self.metadata = RigMetadata.from_dict(json.loads(self._attr("metadata_json")))
            self.settings: dict[str, Any] = json.loads(self._attr("settings_json"))
        except (json.JSONDecodeError, TypeError) as err:
            raise FormatError(f"{self.path}: /@metadata_json or /@settings_json: {err}") from None
        if "channels" not in f:
            raise FormatError(f"{self.path}: group /channels is missing")
        grp = f["channels"]
        order = json.loads(self._attr("order", grp))
        channels = []
        self._datasets = []
        self._chunk_plan: dict[str, tuple[int, dict[int, int]]] = {}
        for name in order:
            if name not in grp:
                raise FormatError(f"{self.path}: dataset /channels/{name} is missing")
            ds = grp[name]
            if ds.ndim != 1:
                raise FormatError(f"{self.path}: /channels/{name} must be 1-D, has shape {ds.shape}")
            kwargs = {key: ds.attrs[key] for key in _CHANNEL_ATTRS if key in ds.attrs}
            kwargs = {k: _decode(v) if isinstance(v, bytes) else v for k, v in kwargs.items()}
            for key in ("amp_gain", "probe_gain_v_per_m", "dc_offset_m", "sensor_angle_deg"):
                if key in kwargs:
                    kwargs[key] = float(kwargs[key])
            if "inverted" in kwargs:
                kwargs["inverted"] = bool(kwargs["inverted"])
            try:
                channels.append(
                    ChannelInfo(name=name, raw_units=self._attr("units", ds), **kwargs)
                )
            except ValueError as err:
                raise FormatError(f"{self.path}: /channels/{name}: {err}") from None
            self._datasets.append(ds)
        self.channels: tuple[ChannelInfo, ...] = tuple(channels)
        for name, dtype in (("gaps", GAP_DTYPE), ("snapshots", SNAPSHOT_DTYPE)):
            if name not in f:
                raise FormatError(f"{self.path}: dataset /{name} is missing")
            missing = set(dtype.names or ()) - set(f[name].dtype.names or ())
            if missing:
                raise FormatError(f"{self.path}: /{name} lacks field(s) {sorted(missing)}")

    def refresh(self) -> None:
        """Re-read sizes, gaps and snapshots (for a file still being written)."""
        for ds in self._datasets:
            ds.refresh()
        self._file["gaps"].refresh()
        self._file["snapshots"].refresh()
        self.warnings: list[str] = []
        # after a crash the channels may differ by one unflushed block: use the common part
        self.n_samples = self._valid_length(min((ds.shape[0] for ds in self._datasets), default=0))
        rows = self._file["gaps"][()]
        self.gaps = tuple(
            Gap(int(r["index"]), int(r["lost_samples"]), _decode(r["reason"])) for r in rows
        )
        self._lost_before = np.cumsum([max(g.lost_samples, 0) for g in self.gaps])
        snaps = []
        for i, r in enumerate(self._file["snapshots"][()]):
            reason = _decode(r["reason"])
            try:
                snap = Snapshot(
                    int(r["start"]), int(r["stop"]), reason, _decode(r["label"]),
                    float(r["sync_hz"]),
                )
            except ValueError as err:
                self.warnings.append(f"/snapshots[{i}] ignored: {err}")
                continue
            if snap.stop > self.n_samples:
                self.warnings.append(
                    f"/snapshots[{i}] [{snap.start}, {snap.stop}) reaches past the "
                    f"{self.n_samples} stored samples; ignored"
                )
                continue
            snaps.append(snap)
        self.snapshots: tuple[Snapshot, ...] = tuple(snaps)
        self.complete = bool(self._file.attrs.get("closed_cleanly", False))

    def _valid_length(self, claimed: int) -> int:
        """Samples per channel to read: the extents, capped by ``/valid_samples``.

        The writer stores ``/valid_samples`` after each successful flush.  A
        write failure (disk full) or a crash between flushes can leave the
        extents claiming samples whose chunks never reached the disk; those
        would read as zeros, so they are dropped with a warning.  Files
        without ``/valid_samples`` (older writers) use the extents.
        """
        ds = self._file.get("valid_samples")
        if not isinstance(ds, h5py.Dataset) or ds.shape != ():
            return claimed
        ds.refresh()
        valid = int(ds[()])
        if 0 <= valid < claimed:
            self.warnings.append(
                f"{claimed - valid} samples per channel after sample {valid} are claimed by "
                f"the dataset sizes but were not written (disk full or writer stopped between "
                f"flushes); ignored"
            )
            return valid
        return claimed

    # -- queries ------------------------------------------------------------------
    @property
    def duration_s(self) -> float:
        """Time spanned by the stored samples, including recorded gaps."""
        if self.n_samples == 0:
            return 0.0
        return self.time_at(self.n_samples - 1) + 1.0 / self.sample_rate_hz

    @property
    def probe_roles(self) -> tuple[str, ...]:
        """Probe roles present, in FH, FV, RH, RV order."""
        present = {c.role for c in self.channels if c.is_probe}
        return tuple(r for r in PROBE_ROLES if r in present)

    def channel(self, name_or_role: str) -> ChannelInfo:
        """The channel with that name, or else the first with that role."""
        for ch in self.channels:
            if ch.name == name_or_role:
                return ch
        for ch in self.channels:
            if ch.role == name_or_role:
                return ch
        raise KeyError(
            f"{self.path}: no channel named or with role {name_or_role!r}; "
            f"channels are {[c.name for c in self.channels]}"
        )

    def time_at(self, index: int | np.ndarray) -> float | np.ndarray:
        """Seconds from the first sample to stored sample ``index``, gaps included.

        Gaps of unknown length (``lost_samples == -1``) count as zero.
        """
        idx = np.asarray(index, dtype=np.int64)
        if self.gaps:
            gap_idx = np.array([g.index for g in self.gaps], dtype=np.int64)
            k = np.searchsorted(gap_idx, idx, side="right")
            lost = np.where(k > 0, self._lost_before[np.maximum(k - 1, 0)], 0)
        else:
            lost = 0
        t = (idx + lost) / self.sample_rate_hz
        return float(t) if np.ndim(t) == 0 else t

    def _check_range(self, start: int, stop: int) -> None:
        if not 0 <= start < stop <= self.n_samples:
            raise ValueError(
                f"{self.path}: sample range [{start}, {stop}) is outside the "
                f"{self.n_samples} stored samples"
            )

    def read_raw(self, start: int, stop: int, names: Sequence[str] | None = None) -> np.ndarray:
        """Raw samples ``[start, stop)`` of the named channels (all by default), float64."""
        self._check_range(start, stop)
        chans = self.channels if names is None else [self.channel(n) for n in names]
        out = np.empty((len(chans), stop - start), dtype=np.float64)
        by_name = {c.name: ds for c, ds in zip(self.channels, self._datasets, strict=True)}
        for row, ch in zip(out, chans, strict=True):
            row[:] = by_name[ch.name][start:stop]
        return out

    def read_block(self, start: int, stop: int, dtype: Any = np.float32,
                   names: Sequence[str] | None = None) -> np.ndarray:
        """Raw samples ``[start, stop)`` of the named channels (all by default) as ``dtype``.

        The fast path for batch processing: one read per channel straight
        into the result, in the stored float32 by default (no conversion);
        read a second or two at a time and slice windows out of it.
        """
        self._check_range(start, stop)
        chans = self.channels if names is None else [self.channel(n) for n in names]
        out = np.empty((len(chans), stop - start), dtype=dtype)
        by_name = {c.name: ds for c, ds in zip(self.channels, self._datasets, strict=True)}
        for row, ch in zip(out, chans, strict=True):
            ds = by_name[ch.name]
            if not self._read_chunks(ds, start, stop, row):
                row[:] = ds[start:stop]
        return out

    def _read_chunks(self, ds: h5py.Dataset, start: int, stop: int, row: np.ndarray) -> bool:
        """Samples ``[start, stop)`` of ``ds`` into ``row`` from the file's bytes; False: not possible.

        For a chunked dataset without filters stored as ``row``'s native dtype
        (how the recorder writes), a chunk's samples are the bytes at its file
        address (from HDF5's chunk index), so each chunk's part of the range
        is read with one positional read straight into ``row`` -- past HDF5's
        chunk cache, selection machinery and per-call overhead.  A chunk not
        in the index yet (a file still being written) re-reads the index once.
        Anything else (another layout or dtype, no ``os.preadv``, a chunk not
        allocated, a short read) returns False and the caller reads through h5py.
        """
        if row.dtype != ds.dtype or not row.flags.c_contiguous:
            return False
        plan = self._chunk_plan.get(ds.name)
        if plan is None:
            plan = self._chunk_plan[ds.name] = self._plan_chunks(ds)
        chunk, where = plan
        if not chunk:
            return False
        item = row.itemsize
        fd = self._raw.fileno()
        pos = start
        while pos < stop:
            ci = pos // chunk
            c0 = ci * chunk
            end = min(c0 + chunk, stop)
            addr = where.get(ci)
            if addr is None:
                where.update(self._chunk_addresses(ds, chunk))
                addr = where.get(ci)
                if addr is None:
                    return False
            part = row[pos - start:end - start]
            if os.preadv(fd, [part], addr + (pos - c0) * item) != part.nbytes:
                return False
            pos = end
        return True

    def _plan_chunks(self, ds: h5py.Dataset) -> tuple[int, dict[int, int]]:
        """(chunk length, file address of each chunk) for :meth:`_read_chunks`; (0, {}): not usable."""
        chunks = ds.chunks
        dtype = ds.dtype
        if not (chunks is not None and len(chunks) == 1 and dtype.isnative
                and ds.id.get_create_plist().get_nfilters() == 0 and hasattr(os, "preadv")
                and hasattr(ds.id, "chunk_iter")):
            return 0, {}
        chunk = int(chunks[0])
        where = self._chunk_addresses(ds, chunk)
        if self._raw is None:
            self._raw = open(self.path, "rb")   # noqa: SIM115 - closed in close()
        if not where:
            return 0, {}
        # the addresses must give the bytes HDF5 reads (a user block would shift them)
        ci, addr = next(iter(where.items()))
        mine = np.empty(chunk, dtype=dtype)
        hdf5 = np.empty(chunk, dtype=dtype)
        ds.id.read_direct_chunk((ci * chunk,), out=hdf5.view(np.uint8))
        if (os.preadv(self._raw.fileno(), [mine], addr) != mine.nbytes
                or mine.tobytes() != hdf5.tobytes()):
            return 0, {}
        return chunk, where

    @staticmethod
    def _chunk_addresses(ds: h5py.Dataset, chunk: int) -> dict[int, int]:
        """File address of every allocated chunk of the 1-D ``ds``, by chunk index."""
        where: dict[int, int] = {}
        ds.id.chunk_iter(lambda info: where.__setitem__(info.chunk_offset[0] // chunk,
                                                         int(info.byte_offset)))
        return where

    def read_window(self, start: int, stop: int, *, _snapshot: Snapshot | None = None,
                    _index: int = -1) -> SnapshotData:
        """Converted samples of any index range (see :meth:`read_snapshot`)."""
        snap = _snapshot or Snapshot(start, stop, "manual")
        raw = self.read_raw(start, stop)
        probes: dict[str, np.ndarray] = {}
        raw_v: dict[str, np.ndarray] = {}
        spare: dict[str, np.ndarray] = {}
        tach = None
        tach_units = ""
        for ch, row in zip(self.channels, raw, strict=True):
            if ch.is_probe:
                probes[ch.role] = ch.to_displacement_m(row)
                if ch.raw_units == "V":
                    raw_v[ch.role] = row
            elif ch.role == "tach" and tach is None:
                tach, tach_units = row, ch.raw_units
            else:
                spare[ch.name] = row
        inside = tuple(g for g in self.gaps if start < g.index < stop)
        return SnapshotData(
            index=_index,
            snapshot=snap,
            sample_rate_hz=self.sample_rate_hz,
            t0_s=float(self.time_at(start)),
            probes_m=probes,
            tach=tach,
            tach_units=tach_units,
            raw_v=raw_v,
            spare=spare,
            gaps=inside,
        )

    def read_snapshot(self, i: int) -> SnapshotData:
        """Snapshot ``i``: probes in metres (+X, +Y, inversion applied) and the tach.

        Only the snapshot's samples are read from disk.
        """
        if not -len(self.snapshots) <= i < len(self.snapshots):
            raise IndexError(f"{self.path}: snapshot {i} does not exist ({len(self.snapshots)} stored)")
        i %= len(self.snapshots)
        snap = self.snapshots[i]
        return self.read_window(snap.start, snap.stop, _snapshot=snap, _index=i)

    def iter_snapshots(self) -> Iterator[SnapshotData]:
        """Every snapshot in order, one at a time."""
        for i in range(len(self.snapshots)):
            yield self.read_snapshot(i)

    def close(self) -> None:
        """Close the file."""
        self._file.close()
        if self._raw is not None:
            self._raw.close()
            self._raw = None

    def __enter__(self) -> Recording:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return (
            f"Recording({str(self.path)!r}, {len(self.channels)} channels, "
            f"{self.n_samples} samples at {self.sample_rate_hz:g} Hz, "
            f"{len(self.snapshots)} snapshots, {len(self.gaps)} gaps)"
        )


__all__ = [
    "FORMAT_NAME",
    "SCHEMA_VERSION",
    "SNAPSHOT_REASONS",
    "Recording",
    "RecordingWriter",
    "open_recording",
    "repair_copy",
]
