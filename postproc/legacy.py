"""Import the old LabVIEW VI's text files into one recording.

The VI saved one pair of files per snapshot (docs/guide/hardware.md):

``TSIG_data_####.txt``
    whitespace-separated, 12 columns, one row per sample:
    ``0, Sync, t, Tach, t, FH, t, FV, t, RH, t, RV`` — row 1 of columns 1–2
    holds ``0, Sync`` (tach frequency in Hz), the other rows hold 0 there;
    probes in µm (gain, inversion and offset already applied), the tach as
    the re-created pulse train (no unit), time in seconds.
``FFT_data_####.txt``
    10 columns: ``0, Sync``, then pairs ``f, FH``, ``f, FV``, ``f, RH``,
    ``f, RV`` (Hz, µm amplitude).

:func:`import_legacy_folder` converts a folder into one recording: one
snapshot per TSIG file (reason ``imported``, label = file name, ``sync_hz`` =
the recorded Sync), probes stored in metres (``raw_units="m"``), the pulse
train as a dimensionless tach channel, and the FFT files kept as auxiliary
datasets ``/legacy_fft/<number>``.  Files are separated by gap records: the
old VI did not store when a snapshot was taken, so the gap length is
estimated from the files' modification times when they increase by at least
a file's duration (the VI wrote each file as it was taken) and is otherwise
recorded as unknown (``lost_samples = -1``).

Bad files are reported with file name, line and reason and skipped; the good
ones are still imported.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from postproc.model import ChannelInfo, RigMetadata
from postproc.recording import RecordingWriter

TSIG_COLUMNS = 12
FFT_COLUMNS = 10
_TSIG_RE = re.compile(r"^TSIG_data_(\d+)\.txt$", re.IGNORECASE)
_FFT_RE = re.compile(r"^FFT_data_(\d+)\.txt$", re.IGNORECASE)
_TIME_COLS = (2, 4, 6, 8, 10)  # zero-based: t before Tach, FH, FV, RH, RV
_PROBES = ("FH", "FV", "RH", "RV")
_RATE_RTOL = 1e-4

FLOAT32_MAX = float(np.finfo(np.float32).max)
"""Largest magnitude a recording's float32 samples hold (3.4e38); larger text values
would be stored as inf."""

PROBE_LIMIT_UM = 10_000.0
"""Largest probe reading (µm) accepted from a legacy file.  The ±10 V DAQ input at
the probes' ~11 V/mm sensitivity spans ±0.9 mm; ten times that (10 mm) leaves room
for any amplifier gain down to 0.1 and any DC offset the VI applied, yet no probe of
the rig can report it: a larger number is a corrupt file, not a displacement."""

TACH_LIMIT = 100.0
"""Largest magnitude of the VI's re-created tach pulse train (no unit).  The train
is 0 / Scale, Scale a few units (5 in the VI's manual) chosen against the ±10 V tach
signal; 100, ten times the card's range, is beyond any setting the VI was used with."""

MAX_RATE_HZ = 204_800.0
"""Highest sample rate accepted from a TSIG time column: twice the 102.4 kS/s of the
VI's NI PCI-4472, so only a corrupt time column is refused."""

# Column names and physical limits, one entry per column (1-based in messages).
_TSIG_SPEC: tuple[tuple[str, str, float], ...] = (
    ("0", "", math.inf), ("Sync", "Hz", math.inf), ("t", "s", math.inf),
    ("Tach", "", TACH_LIMIT), ("t", "s", math.inf), ("FH", "µm", PROBE_LIMIT_UM),
    ("t", "s", math.inf), ("FV", "µm", PROBE_LIMIT_UM), ("t", "s", math.inf),
    ("RH", "µm", PROBE_LIMIT_UM), ("t", "s", math.inf), ("RV", "µm", PROBE_LIMIT_UM),
)
_FFT_SPEC: tuple[tuple[str, str, float], ...] = (
    ("0", "", math.inf), ("Sync", "Hz", math.inf), ("f", "Hz", math.inf),
    ("FH", "µm", PROBE_LIMIT_UM), ("f", "Hz", math.inf), ("FV", "µm", PROBE_LIMIT_UM),
    ("f", "Hz", math.inf), ("RH", "µm", PROBE_LIMIT_UM), ("f", "Hz", math.inf),
    ("RV", "µm", PROBE_LIMIT_UM),
)


class LegacyFileError(ValueError):
    """A legacy text file that cannot be imported; names the file, line and reason."""

    def __init__(self, path: Path, line: int | None, reason: str) -> None:
        self.path = Path(path)
        self.line = line
        self.reason = reason
        where = f"{self.path.name}" + (f", line {line}" if line else "")
        super().__init__(f"{where}: {reason}")


@dataclass(frozen=True)
class TsigData:
    """The content of one valid TSIG file."""

    path: Path
    number: int
    sync_hz: float
    sample_rate_hz: float
    t0_s: float
    tach: np.ndarray
    probes_um: dict[str, np.ndarray]

    @property
    def n_samples(self) -> int:
        """Rows in the file."""
        return self.tach.size


@dataclass(frozen=True)
class FftData:
    """The content of one valid FFT file."""

    path: Path
    number: int
    sync_hz: float
    freq_hz: np.ndarray
    amp_um: dict[str, np.ndarray]


@dataclass
class ImportReport:
    """What :func:`import_legacy_folder` did."""

    out: Path | None
    imported: list[Path] = field(default_factory=list)
    fft_imported: list[Path] = field(default_factory=list)
    errors: list[LegacyFileError] = field(default_factory=list)
    sample_rate_hz: float = math.nan

    @property
    def ok(self) -> bool:
        """True when every file was imported."""
        return not self.errors


def _scan_for_error(path: Path, text: str, n_columns: int) -> LegacyFileError:
    """Find the first line that makes ``text`` unreadable as an n-column table."""
    lines = text.splitlines()
    for number, line in enumerate(lines, start=1):
        tokens = line.split()
        if not tokens:
            if any(rest.strip() for rest in lines[number:]):
                return LegacyFileError(path, number, "blank line inside the data")
            continue
        if len(tokens) != n_columns:
            last = not any(rest.strip() for rest in lines[number:])
            kind = "truncated last row" if last and len(tokens) < n_columns else "wrong column count"
            return LegacyFileError(
                path, number, f"{kind}: {len(tokens)} columns, expected {n_columns}"
            )
        for col, tok in enumerate(tokens, start=1):
            try:
                value = float(tok)
            except ValueError:
                return LegacyFileError(path, number, f"column {col}: non-numeric text {tok!r}")
            if not math.isfinite(value):
                return LegacyFileError(path, number, f"column {col}: {tok!r} is not a finite number")
    return LegacyFileError(path, None, "unreadable table")


def _check_range(path: Path, text: str, table: np.ndarray,
                 spec: Sequence[tuple[str, str, float]]) -> None:
    """Refuse values float32 cannot hold and readings no probe or tach can give."""
    limits = np.array([min(limit, FLOAT32_MAX) for _, _, limit in spec])
    bad = ~(np.abs(table) <= limits)
    if not bad.any():
        return
    row, col = np.unravel_index(int(np.argmax(bad)), bad.shape)
    name, unit, limit = spec[col]
    lines = [line for line in text.splitlines() if line.split()]
    token = lines[row].split()[col]
    where = f"column {col + 1} ({name})"
    if abs(table[row, col]) > FLOAT32_MAX:
        reason = (f"{where}: {token!r} does not fit the recording's float32 samples "
                  f"(|value| <= {FLOAT32_MAX:.3g})")
    elif unit == "µm":
        reason = (f"{where}: {token!r} µm is beyond ±{limit:g} µm "
                  "(no probe reads that far through the ±10 V card)")
    else:
        reason = (f"{where}: {token!r} is beyond ±{limit:g} "
                  "(no pulse train the VI made from the ±10 V tach signal is that large)")
    raise LegacyFileError(path, int(row) + 1, reason)


def _read_table(path: Path, n_columns: int,
                spec: Sequence[tuple[str, str, float]] | None = None) -> np.ndarray:
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise LegacyFileError(path, None, f"cannot read file: {err.strerror or err}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        line = raw[: err.start].count(b"\n") + 1
        raise LegacyFileError(path, line, "not a text file (invalid UTF-8 bytes)") from None
    if not text.strip():
        raise LegacyFileError(path, None, "empty file")
    counts = [len(line.split()) for line in text.splitlines()]
    while counts and counts[-1] == 0:
        counts.pop()
    if any(c != n_columns for c in counts):
        raise _scan_for_error(path, text, n_columns)
    try:
        values = np.array(text.split(), dtype=np.float64)
    except ValueError:
        raise _scan_for_error(path, text, n_columns) from None
    if not np.all(np.isfinite(values)):
        raise _scan_for_error(path, text, n_columns)
    table = values.reshape(-1, n_columns)
    if spec is not None:
        _check_range(path, text, table, spec)
    return table


def read_tsig(path: str | Path) -> TsigData:
    """Read and validate one ``TSIG_data_####.txt`` file.

    Raises
    ------
    LegacyFileError
        Naming the file, the line and the reason.
    """
    path = Path(path)
    match = _TSIG_RE.match(path.name)
    number = int(match.group(1)) if match else -1
    table = _read_table(path, TSIG_COLUMNS, _TSIG_SPEC)
    if table.shape[0] < 3:
        raise LegacyFileError(path, None, f"only {table.shape[0]} rows; need at least 3 samples")
    sync_hz = float(table[0, 1])
    if sync_hz < 0:
        raise LegacyFileError(path, 1, f"column 2 (Sync) must be >= 0 Hz, got {sync_hz}")
    times = table[:, _TIME_COLS]
    t = times[:, 0]
    dt = np.diff(t)
    if not np.all(dt > 0):
        bad = int(np.argmax(~(dt > 0))) + 2
        raise LegacyFileError(path, bad, "time column 3 does not increase")
    dt_mean = (t[-1] - t[0]) / (t.size - 1)
    jitter = np.abs(dt - dt_mean)
    tol = max(1e-3 * dt_mean, 1e-9)
    if np.any(jitter > tol):
        bad = int(np.argmax(jitter > tol)) + 2
        raise LegacyFileError(path, bad, f"time column 3 is not uniformly sampled (step {dt[bad - 2]:g} s "
                              f"vs mean {dt_mean:g} s)")
    if 1.0 / dt_mean > MAX_RATE_HZ:
        raise LegacyFileError(
            path, 2, f"time column 3 steps by {dt_mean:g} s, a sample rate of {1.0 / dt_mean:g} Hz; "
            f"the VI's card samples at most 102.4 kHz (limit {MAX_RATE_HZ:g} Hz)"
        )
    if sync_hz > 0.5 / dt_mean:
        raise LegacyFileError(
            path, 1, f"column 2 (Sync) {sync_hz:g} Hz is above the Nyquist frequency "
            f"{0.5 / dt_mean:g} Hz of the file's own time column; no tach reading can be"
        )
    spread = np.abs(times - t[:, None])
    if np.any(spread > tol):
        row, col = np.unravel_index(int(np.argmax(spread > tol)), spread.shape)
        raise LegacyFileError(
            path, int(row) + 1,
            f"inconsistent time columns: column {_TIME_COLS[col] + 1} = {times[row, col]:g} s "
            f"but column 3 = {t[row]:g} s",
        )
    other_sync = table[1:, :2]
    if np.any(other_sync != 0):
        row = int(np.argmax(np.any(other_sync != 0, axis=1))) + 2
        raise LegacyFileError(path, row, "columns 1-2 must be 0 below row 1 (0, Sync header)")
    probes = {name: table[:, 5 + 2 * k].copy() for k, name in enumerate(_PROBES)}
    return TsigData(path, number, sync_hz, 1.0 / dt_mean, float(t[0]), table[:, 3].copy(), probes)


def read_fft(path: str | Path) -> FftData:
    """Read and validate one ``FFT_data_####.txt`` file."""
    path = Path(path)
    match = _FFT_RE.match(path.name)
    number = int(match.group(1)) if match else -1
    table = _read_table(path, FFT_COLUMNS, _FFT_SPEC)
    freqs = table[:, 2::2]
    f0 = freqs[:, 0]
    spread = np.abs(freqs - f0[:, None])
    if np.any(spread > 1e-6 * max(1.0, float(np.max(np.abs(f0))))):
        row, col = np.unravel_index(int(np.argmax(spread > 1e-6)), spread.shape)
        raise LegacyFileError(path, int(row) + 1,
                              f"inconsistent frequency columns: column {2 * col + 3} differs from column 3")
    if table.shape[0] > 1 and not np.all(np.diff(f0) > 0):
        bad = int(np.argmax(~(np.diff(f0) > 0))) + 2
        raise LegacyFileError(path, bad, "frequency column does not increase")
    amps = {name: table[:, 3 + 2 * k].copy() for k, name in enumerate(_PROBES)}
    return FftData(path, number, float(table[0, 1]), f0.copy(), amps)


def legacy_channels() -> tuple[ChannelInfo, ...]:
    """Channels of an imported recording: probes in metres, tach pulse train."""
    from postproc.model import RIG_ZETA_DEG

    chans = [
        ChannelInfo(name=p, role=p, physical_channel=f"legacy {p} (µm)", raw_units="m",
                    sensor_angle_deg=RIG_ZETA_DEG[p])
        for p in _PROBES
    ]
    chans.append(ChannelInfo(name="TACH", role="tach", physical_channel="legacy pulse train",
                             raw_units="1"))
    return tuple(chans)


def _numbered(folder: Path, pattern: re.Pattern[str]) -> list[Path]:
    files = [p for p in folder.iterdir() if p.is_file() and pattern.match(p.name)]
    return sorted(files, key=lambda p: (int(pattern.match(p.name).group(1)), p.name))  # type: ignore[union-attr]


def import_legacy_folder(
    folder: str | Path,
    out: str | Path,
    *,
    metadata: RigMetadata | None = None,
) -> ImportReport:
    """Convert a folder of ``TSIG_data_####.txt`` / ``FFT_data_####.txt`` files.

    Parameters
    ----------
    folder
        Folder holding the VI's files.
    out
        Recording to create (must not exist).
    metadata
        Rig/test description to store (the text files hold none).

    Returns
    -------
    ImportReport
        Imported files and per-file errors.  ``report.out`` is ``None`` when no
        TSIG file could be imported (then no recording is written).

    Raises
    ------
    FileNotFoundError
        If ``folder`` is not a directory.
    FileExistsError
        If ``out`` exists.
    ValueError
        If ``out`` cannot be created (see :func:`check_output_file`) or writing fails.
    """
    folder = Path(folder)
    out = Path(out)
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: not a folder of legacy TSIG/FFT files")
    check_output_file(out)
    report = ImportReport(out=None)
    tsig_files = _numbered(folder, _TSIG_RE)
    if not tsig_files:
        report.errors.append(LegacyFileError(folder, None, "no TSIG_data_####.txt files in the folder"))
        return report
    good: list[TsigData] = []
    for path in tsig_files:
        try:
            data = read_tsig(path)
        except LegacyFileError as err:
            report.errors.append(err)
            continue
        if good and not math.isclose(data.sample_rate_hz, good[0].sample_rate_hz, rel_tol=_RATE_RTOL):
            report.errors.append(LegacyFileError(
                path, None,
                f"sample rate {data.sample_rate_hz:g} Hz differs from {good[0].sample_rate_hz:g} Hz "
                f"of {good[0].path.name}; one recording has one rate",
            ))
            continue
        good.append(data)
    ffts: list[FftData] = []
    for path in _numbered(folder, _FFT_RE):
        try:
            ffts.append(read_fft(path))
        except LegacyFileError as err:
            report.errors.append(err)
    if not good:
        return report

    fs = good[0].sample_rate_hz
    meta = metadata or RigMetadata(notes=f"imported from {folder}")
    try:
        _write_import(out, good, ffts, fs, meta, report)
    except OSError as err:
        out.unlink(missing_ok=True)  # a half-written recording is worse than none
        raise ValueError(f"{out}: cannot write the recording ({_os_reason(err)})") from None
    report.out = out
    report.sample_rate_hz = fs
    return report


def check_output_file(out: Path) -> None:
    """Refuse an output file that cannot be created, before any input is read.

    Raises
    ------
    FileExistsError
        ``out`` exists (recordings are never overwritten).
    FileNotFoundError
        Its folder does not exist.
    ValueError
        A path component is a file, or the folder is not writable.
    """
    out = Path(out)
    if out.exists() or out.is_symlink():
        raise FileExistsError(f"{out}: file exists; recordings are never overwritten")
    parent = out.parent
    for p in (parent, *parent.parents):
        if p.exists():
            if not p.is_dir():
                raise ValueError(f"{out}: {p} is a file, not a folder")
            break
    if not parent.exists():
        raise FileNotFoundError(f"{out}: folder {parent} does not exist; create it first")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"{out}: folder {parent} is not writable")


def _os_reason(err: OSError) -> str:
    """The operating system's reason inside an OSError, also when h5py wraps it."""
    found = re.search(r"error message = '([^']+)'", str(err))
    if found:  # h5py: "Unable to ... (unable to open file: name = ..., error message = '...')"
        return found.group(1)
    return err.strerror or str(err).split(" (")[0]


def _write_import(out: Path, good: list[TsigData], ffts: list[FftData], fs: float,
                  meta: RigMetadata, report: ImportReport) -> None:
    chans = legacy_channels()
    with RecordingWriter(out, chans, fs, metadata=meta, source="legacy",
                         device="LabVIEW VI text files", swmr=False) as w:
        prev: TsigData | None = None
        for data in good:
            if prev is not None:
                w.add_gap(_estimated_gap(prev, data, fs), f"between {prev.path.name} and {data.path.name}")
            start = w.n_samples
            block = np.vstack([data.probes_um[p] * 1e-6 for p in _PROBES] + [data.tach])
            w.append(block)
            w.add_snapshot(start, w.n_samples, "imported", label=data.path.name, sync_hz=data.sync_hz)
            report.imported.append(data.path)
            prev = data
        if ffts:
            grp = w.file.create_group("legacy_fft")
            grp.attrs["units"] = "freq_hz: Hz; FH, FV, RH, RV: um (0-pk, as the VI computed)"
            for fft in ffts:
                sub = grp.create_group(f"{fft.number:04d}")
                sub.attrs["source_file"] = fft.path.name
                sub.attrs["sync_hz"] = fft.sync_hz
                sub.attrs["units"] = "see datasets"
                d = sub.create_dataset("freq_hz", data=fft.freq_hz)
                d.attrs["units"] = "Hz"
                for name, amp in fft.amp_um.items():
                    d = sub.create_dataset(f"{name}_um", data=amp)
                    d.attrs["units"] = "um"
                report.fft_imported.append(fft.path)


def _estimated_gap(prev: TsigData, nxt: TsigData, fs: float) -> int:
    """Lost sample periods between two files, from modification times, or -1."""
    try:
        dt = nxt.path.stat().st_mtime - prev.path.stat().st_mtime
    except OSError:
        return -1
    duration = nxt.n_samples / fs
    if dt < duration:
        return -1
    return int(round((dt - duration) * fs))


def format_report(report: ImportReport, stream_name: str = "") -> str:
    """Human-readable summary of an import."""
    lines = []
    if report.out is not None:
        lines.append(
            f"imported {len(report.imported)} TSIG file(s) and {len(report.fft_imported)} FFT file(s) "
            f"into {report.out} ({report.sample_rate_hz:g} Hz)"
        )
    for err in report.errors:
        lines.append(f"error: {err}")
    if report.errors:
        lines.append(f"{len(report.errors)} file(s) failed")
    return "\n".join(lines)


def add_subparser(sub: object) -> None:
    """Register ``postproc import-legacy`` on an argparse subparsers object."""
    parser = sub.add_parser(  # type: ignore[attr-defined]
        "import-legacy",
        help="convert a folder of the old VI's TSIG/FFT text files into one recording",
        description="Convert a folder of TSIG_data_####.txt / FFT_data_####.txt files into one "
        "HDF5 recording (one snapshot per file). Bad files are reported and skipped; the exit "
        "status is 1 when any file failed.",
    )
    parser.add_argument("folder", type=Path, help="folder holding the VI's text files")
    parser.add_argument("--out", type=Path, required=True, help="recording to create (.h5)")
    parser.add_argument("--test-id", default="", help="test id to store in the metadata")
    parser.add_argument("--notes", default=None, help="notes to store in the metadata")
    parser.set_defaults(func=_run)


def _run(args: object) -> int:
    meta = RigMetadata(test_id=args.test_id,  # type: ignore[attr-defined]
                       notes=args.notes if args.notes is not None  # type: ignore[attr-defined]
                       else f"imported from {args.folder}")  # type: ignore[attr-defined]
    report = import_legacy_folder(args.folder, args.out, metadata=meta)  # type: ignore[attr-defined]
    print(format_report(report))
    return 0 if report.ok else 1


__all__: Sequence[str] = [
    "FftData",
    "ImportReport",
    "LegacyFileError",
    "TsigData",
    "import_legacy_folder",
    "legacy_channels",
    "read_fft",
    "read_tsig",
]
