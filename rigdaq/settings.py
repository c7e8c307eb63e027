"""Application settings of ``rigdaq``: plain dataclasses, JSON persistence, validation.

The settings are a *model*: the GUI edits the plain (mutable) dataclasses and
asks :meth:`AppSettings.validate` for problems to show at the controls; the
acquisition engine takes a copy when it starts and converts the enabled
channels with :meth:`AppSettings.channel_infos`.  Everything is stored in SI
(V/m, m, s, Hz) except the names that say otherwise (``target_speed_krpm``,
``speed_step_rpm``).

Files
-----
Settings persist as JSON in ``~/.config/rigdaq/settings.json``; the directory
can be changed with the environment variable ``RIGDAQ_CONFIG_DIR`` (tests and
several rigs on one PC).  A recording stores :meth:`AppSettings.to_dict` in
full.

Sample rate of the PCI-4472
---------------------------
The board's delta-sigma converters are clocked by direct digital synthesis:
any rate from 1.0 kS/s to 102.4 kS/s, in steps of 102.4 kHz / 2**29
(190.7 µS/s) above 51.2 kS/s and 51.2 kHz / 2**29 (95.37 µS/s) at or below
it; a rate that is not a multiple of the step is coerced by the driver to the
*next higher* step (NI 447x User Manual, "Selecting the Sample Clock
Frequency").  :func:`pci4472_coerced_rate` implements that rule so the GUI can
show the rate the board will make; the engine still records the rate the
driver reports (``task.timing.samp_clk_rate``), never the requested one.

Examples
--------
>>> s = AppSettings()
>>> s.daq.rate_hz, [c.name for c in s.channel_infos()]
(100000.0, ['FH', 'FV', 'RH', 'RV', 'TACH'])
>>> s.validate()
[]
"""

from __future__ import annotations

import copy
import json
import math
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

from calibration.records import CalibrationRecord, ChannelGain, RecordLookup, channel_gain
from postproc.model import ChannelInfo, RigMetadata, rig_channels
from postproc.tach import TachSettings

__all__ = [
    "AI_LINES",
    "BASE_LINES",
    "PCI4472_MAX_RATE_HZ",
    "PCI4472_MIN_RATE_HZ",
    "PCI4472_RANGE_V",
    "AppSettings",
    "ChannelSettings",
    "DaqSettings",
    "SavingSettings",
    "SettingsError",
    "TachSettings",
    "METADATA_TEXT_LIMITS",
    "default_config_path",
    "metadata_problems",
    "pci4472_coerced_rate",
    "probe_gains_from_calibration",
    "push_gain_to_settings",
]

AI_LINES: tuple[str, ...] = tuple(f"ai{i}" for i in range(8))
"""The eight analog inputs of the PCI-4472."""

BASE_LINES: tuple[str, ...] = AI_LINES[:5]
"""Lines enabled by default: the four probes (ai0–ai3) and the tach (ai4)."""

PCI4472_MAX_RATE_HZ = 102_400.0
PCI4472_MIN_RATE_HZ = 1_000.0
PCI4472_RANGE_V = 10.0
"""Input range ±10 V (the board clips there)."""

_DDS_BITS = 2**29


class SettingsError(ValueError):
    """A settings file or value is not valid; the message names file and field.

    Attributes
    ----------
    path
        The settings file concerned (``None`` for a value).
    backup
        Where :meth:`AppSettings.load` kept a copy of an unreadable file.
    """

    def __init__(self, message: str, *, path: Path | None = None,
                 backup: Path | None = None) -> None:
        super().__init__(message)
        self.path = path
        self.backup = backup


def pci4472_coerced_rate(rate_hz: float) -> float:
    """The sample rate a PCI-4472 makes when ``rate_hz`` is requested.

    Rule (NI 447x User Manual): steps of 102.4 kHz / 2**29 above 51.2 kS/s,
    51.2 kHz / 2**29 at or below; a request between steps goes to the next
    higher step.  Outside 1.0–102.4 kS/s raises ``ValueError``.

    Examples
    --------
    >>> pci4472_coerced_rate(100_000.0)
    100000.0
    >>> 0 < pci4472_coerced_rate(100_000.1) - 100_000.1 < 102_400 / 2**29
    True
    """
    rate_hz = float(rate_hz)
    if not (math.isfinite(rate_hz) and PCI4472_MIN_RATE_HZ <= rate_hz <= PCI4472_MAX_RATE_HZ):
        raise ValueError(
            f"daq.rate_hz: the PCI-4472 samples at 1000 to 102400 Hz, got {rate_hz:g} Hz"
        )
    step = (PCI4472_MAX_RATE_HZ if rate_hz > 51_200.0 else 51_200.0) / _DDS_BITS
    # 1e-9 guards against a float product landing just above an exact step.
    return math.ceil(rate_hz / step - 1e-9) * step


def default_config_path() -> Path:
    """``$RIGDAQ_CONFIG_DIR/settings.json``, else ``~/.config/rigdaq/settings.json``."""
    base = os.environ.get("RIGDAQ_CONFIG_DIR")
    folder = Path(base).expanduser() if base else Path.home() / ".config" / "rigdaq"
    return folder / "settings.json"


@dataclass
class DaqSettings:
    """DAQ tab: device, rate, block size, enabled lines, driver buffer.

    Attributes
    ----------
    device
        NI-DAQmx device name (NI MAX), e.g. ``"Dev1"``.
    rate_hz
        Requested sample rate per channel (the board coerces it, see
        :func:`pci4472_coerced_rate`).
    block_s
        Length of one read (the old VI read ``Fs × 0.1 s``).
    channels
        Enabled analog input lines, in acquisition order (ai0–ai4 by
        default; ai5–ai7 may be added).
    buffer_s
        Driver input buffer length; several seconds so a stall of the PC does
        not overflow the board at once.
    """

    device: str = "Dev1"
    rate_hz: float = 100_000.0
    block_s: float = 0.1
    channels: list[str] = field(default_factory=lambda: list(BASE_LINES))
    buffer_s: float = 5.0

    @property
    def coerced_rate_hz(self) -> float:
        """The rate the PCI-4472 will make for :attr:`rate_hz`."""
        return pci4472_coerced_rate(self.rate_hz)

    def block_samples(self, rate_hz: float | None = None) -> int:
        """Samples per channel in one read (at least 1)."""
        fs = self.rate_hz if rate_hz is None else rate_hz
        return max(1, round(self.block_s * fs))


@dataclass
class ChannelSettings:
    """Amplifier and probe settings of one analog input line.

    The same fields as :class:`postproc.model.ChannelInfo` (gain, NOR/INV,
    probe gain in V/m, DC offset in m, calibration id, ζ) plus the line and
    the probe's serial (``probe_id``) used to look up calibration records.
    Plain and mutable so a GUI can edit it; :meth:`to_channel_info` validates.
    """

    line: str
    name: str
    role: str
    amp_gain: float = 1.0
    inverted: bool = False
    probe_gain_v_per_m: float = 11_000.0
    dc_offset_m: float = 0.0
    calibration_id: str = ""
    sensor_angle_deg: float = 0.0
    probe_id: str = ""

    def to_channel_info(self, device: str) -> ChannelInfo:
        """The recording's channel description (raises ``ValueError`` if invalid)."""
        return ChannelInfo(
            name=self.name,
            role=self.role,
            physical_channel=f"{device}/{self.line}",
            raw_units="V",
            amp_gain=float(self.amp_gain),
            inverted=bool(self.inverted),
            probe_gain_v_per_m=float(self.probe_gain_v_per_m),
            dc_offset_m=float(self.dc_offset_m),
            calibration_id=self.calibration_id,
            sensor_angle_deg=float(self.sensor_angle_deg),
        )

    @classmethod
    def from_channel_info(cls, info: ChannelInfo) -> ChannelSettings:
        """Editable settings of a channel description (the line is the part after ``/``)."""
        return cls(
            line=info.physical_channel.rsplit("/", 1)[-1],
            name=info.name,
            role=info.role,
            amp_gain=info.amp_gain,
            inverted=info.inverted,
            probe_gain_v_per_m=info.probe_gain_v_per_m,
            dc_offset_m=info.dc_offset_m,
            calibration_id=info.calibration_id,
            sensor_angle_deg=info.sensor_angle_deg,
        )

    def use_calibration(self, record: CalibrationRecord) -> ChannelGain:
        """Take probe id, gain and calibration id from an accepted record.

        The rule is :func:`calibration.records.channel_gain` (raises
        ``ValueError`` for a rejected record or an unusable gain, leaving the
        channel unchanged).
        """
        g = channel_gain(record)
        self.probe_id = g.probe_id
        self.probe_gain_v_per_m = g.gain_v_per_m
        self.calibration_id = g.calibration_id
        return g


def _default_channels() -> list[ChannelSettings]:
    """The rig's channel map (:func:`postproc.model.rig_channels`): FH FV RH RV TACH on
    ai0–ai4, then the spares AI5–AI7."""
    return [ChannelSettings.from_channel_info(c) for c in rig_channels(spare=3)]


@dataclass
class SavingSettings:
    """Saving tab: where to write, and when snapshots are marked.

    Attributes
    ----------
    folder
        Folder for recordings.
    prefix
        File name prefix; files are numbered ``<prefix>_0001.h5``, …
    timed_wait_s
        Timed save: time between two snapshots (≥ 0.1 s, as the old VI).
    timed_duration_s
        Timed save: how long timed saving stays active after it is switched on
        (≥ 0.1 s).
    snapshot_s
        Length of one snapshot (the old VI: 20,000 samples = 0.2 s at 100 kHz).
    speed_step_rpm
        Mark a snapshot every time the speed has changed by this much since
        the last speed-step snapshot (0 = off).
    pretrigger_s
        A manual save keeps this much *before* the button press (0 = the
        snapshot starts at the press).
    """

    folder: str = str(Path.home() / "rigdaq-data")
    prefix: str = "run"
    timed_wait_s: float = 1.0
    timed_duration_s: float = 60.0
    snapshot_s: float = 0.2
    speed_step_rpm: float = 1000.0
    pretrigger_s: float = 2.0

    def next_path(self) -> Path:
        """First free ``<folder>/<prefix>_NNNN.h5`` (numbering as the old VI, from 0001)."""
        folder = Path(self.folder).expanduser()
        n = 1
        while (folder / f"{self.prefix}_{n:04d}.h5").exists():
            n += 1
        return folder / f"{self.prefix}_{n:04d}.h5"


MIN_TIMED_S = 0.1
"""Shortest timed-save wait and duration (the old VI's minimum)."""

METADATA_TEXT_LIMITS: dict[str, int] = {
    "test_id": 64,
    "operator": 64,
    "rig": 128,
    "front_bearing_id": 64,
    "rear_bearing_id": 64,
    "notes": 2000,
}
"""Longest accepted text (characters) of each text field of the recording metadata.

Ids and names are short labels (they head the report and its figures); the notes
are a paragraph."""


def metadata_problems(metadata: RigMetadata) -> list[tuple[str, str]]:
    """Problems of the recording metadata's text fields as ``(field, message)``.

    Each text field must be text of at most :data:`METADATA_TEXT_LIMITS`
    characters with no control characters (the notes may hold line breaks).
    ``field`` is ``"metadata.<name>"``.

    Examples
    --------
    >>> metadata_problems(RigMetadata(test_id="coast-07", operator="A. Lab"))
    []
    >>> metadata_problems(RigMetadata(test_id="x" * 65))
    [('metadata.test_id', 'must be at most 64 characters, got 65')]
    """
    p: list[tuple[str, str]] = []
    for name, limit in METADATA_TEXT_LIMITS.items():
        value = getattr(metadata, name)
        key = f"metadata.{name}"
        if not isinstance(value, str):
            p.append((key, f"must be text, got {value!r}"))
            continue
        if len(value) > limit:
            p.append((key, f"must be at most {limit} characters, got {len(value)}"))
        body = value.replace("\r\n", "\n").replace("\n", "") if name == "notes" else value
        if not body.isprintable():
            shown = value if len(value) <= 40 else value[:37] + "..."
            p.append((key, f"must be printable text without control characters, got {shown!r}"))
    return p


@dataclass
class AppSettings:
    """Everything the operator sets; persisted between runs and saved into recordings.

    Attributes
    ----------
    daq
        :class:`DaqSettings`.
    channels
        One :class:`ChannelSettings` per line ai0–ai7 (only the lines in
        ``daq.channels`` are acquired).
    tach
        :class:`postproc.tach.TachSettings` (offset, threshold, scale,
        hysteresis, minimum pulse width).
    saving
        :class:`SavingSettings`.
    target_speed_krpm
        Full scale of the speed bar.
    metadata
        :class:`postproc.model.RigMetadata` written into the next recording.
    """

    daq: DaqSettings = field(default_factory=DaqSettings)
    channels: list[ChannelSettings] = field(default_factory=_default_channels)
    tach: TachSettings = field(default_factory=TachSettings)
    saving: SavingSettings = field(default_factory=SavingSettings)
    target_speed_krpm: float = 120.0
    metadata: RigMetadata = field(default_factory=RigMetadata)

    # ------------------------------------------------------------------ access
    def channel(self, line_or_name: str) -> ChannelSettings:
        """The channel settings of a line (``"ai0"``) or channel name (``"FH"``)."""
        for ch in self.channels:
            if line_or_name in (ch.line, ch.name):
                return ch
        raise KeyError(
            f"no channel {line_or_name!r}; lines: {[c.line for c in self.channels]}, "
            f"names: {[c.name for c in self.channels]}"
        )

    def enabled_channels(self) -> list[ChannelSettings]:
        """Channel settings of the enabled lines, in acquisition order."""
        return [self.channel(line) for line in self.daq.channels]

    def channel_infos(self) -> tuple[ChannelInfo, ...]:
        """:class:`ChannelInfo` of every enabled line (raises :class:`SettingsError`)."""
        problems = self.validate()
        if problems:
            raise SettingsError(
                "invalid settings: " + "; ".join(f"{f}: {m}" for f, m in problems)
            )
        return tuple(ch.to_channel_info(self.daq.device) for ch in self.enabled_channels())

    def copy(self) -> AppSettings:
        """A deep copy (the engine keeps one so GUI edits do not race the reader)."""
        return copy.deepcopy(self)

    # -------------------------------------------------------------- validation
    def validate(self) -> list[tuple[str, str]]:
        """Every problem as ``(field, message)``; an empty list means valid.

        ``field`` is a dotted path a GUI can map to its control, e.g.
        ``"daq.rate_hz"``, ``"channels.FH.amp_gain"``, ``"tach.threshold_v"``.
        """
        p: list[tuple[str, str]] = []
        d = self.daq
        if not d.device.strip():
            p.append(("daq.device", "device name must not be empty (e.g. 'Dev1')"))
        if not _finite(d.rate_hz) or not (
            PCI4472_MIN_RATE_HZ <= d.rate_hz <= PCI4472_MAX_RATE_HZ
        ):
            p.append((
                "daq.rate_hz",
                f"the PCI-4472 samples at 1000 to 102400 Hz per channel, got {d.rate_hz:g} Hz",
            ))
        if not _finite(d.block_s) or not 0.01 <= d.block_s <= 1.0:
            p.append(("daq.block_s", f"block length must be 0.01 to 1 s, got {d.block_s:g} s"))
        if not _finite(d.buffer_s) or not (
            d.buffer_s >= 1.0 and (not _finite(d.block_s) or d.buffer_s >= 4 * d.block_s)
        ):
            p.append((
                "daq.buffer_s",
                f"driver buffer must be >= 1 s and >= 4 blocks, got {d.buffer_s:g} s",
            ))
        lines = list(d.channels)
        bad = [ln for ln in lines if ln not in AI_LINES]
        if bad:
            p.append(("daq.channels", f"unknown line(s) {bad}; allowed: {list(AI_LINES)}"))
        elif not lines:
            p.append(("daq.channels", "enable at least one line"))
        elif len(set(lines)) != len(lines):
            p.append(("daq.channels", f"a line is enabled twice: {lines}"))
        elif lines != sorted(lines, key=AI_LINES.index):
            p.append(("daq.channels", f"lines must be in ai0..ai7 order, got {lines}"))

        if sorted(c.line for c in self.channels) != sorted(AI_LINES):
            p.append(("channels", f"need exactly one entry per line {list(AI_LINES)}"))
        names = [c.name for c in self.channels]
        for ch in self.channels:
            key = f"channels.{ch.name or ch.line}"
            if len(set(names)) != len(names) and names.count(ch.name) > 1:
                p.append((f"{key}.name", f"channel name {ch.name!r} is used twice"))
            if not ch.name.strip():
                p.append((f"{key}.name", "channel name must not be empty"))
            if not _finite(ch.amp_gain) or ch.amp_gain <= 0:
                p.append((f"{key}.amp_gain", f"amplifier gain must be > 0, got {ch.amp_gain:g}"))
            if not _finite(ch.probe_gain_v_per_m) or ch.probe_gain_v_per_m <= 0:
                p.append((
                    f"{key}.probe_gain_v_per_m",
                    f"probe gain must be > 0 V/m, got {ch.probe_gain_v_per_m:g} V/m",
                ))
            if not _finite(ch.dc_offset_m) or abs(ch.dc_offset_m) > 0.01:
                p.append((
                    f"{key}.dc_offset_m",
                    f"DC offset must be within ±10 mm, got {ch.dc_offset_m:g} m",
                ))
            if not _finite(ch.sensor_angle_deg):
                p.append((f"{key}.sensor_angle_deg", "sensor angle must be finite"))
            try:
                ch.to_channel_info(d.device)
            except ValueError as exc:
                if not any(f.startswith(key) for f, _ in p):
                    p.append((key, str(exc)))
        enabled = [c for c in self.channels if c.line in lines]
        if lines and not bad and not any(c.role == "tach" for c in enabled):
            p.append(("daq.channels", "the tach line must be enabled (speed and phase need it)"))

        t = self.tach
        # The shifted tach signal (raw + offset) spans the input range shifted by
        # the offset; a threshold outside it can never (or always) trigger.
        lo = -PCI4472_RANGE_V + t.offset_v
        hi = PCI4472_RANGE_V + t.offset_v
        if not lo + t.hysteresis_v < t.threshold_v < hi - t.hysteresis_v:
            p.append((
                "tach.threshold_v",
                f"threshold {t.threshold_v:g} V is outside the signal range: raw ±10 V "
                f"+ offset {t.offset_v:g} V = {lo:g}..{hi:g} V (minus hysteresis "
                f"{t.hysteresis_v:g} V)",
            ))
        if t.scale < 2:
            p.append(("tach.scale", f"pulse-train scale must be >= 2 (old VI), got {t.scale:g}"))

        s = self.saving
        if not s.folder.strip():
            p.append(("saving.folder", "choose a folder for recordings"))
        if not s.prefix.strip() or any(ch in s.prefix for ch in '/\\:*?"<>|'):
            p.append(("saving.prefix", f"prefix {s.prefix!r} must be a plain file name part"))
        for key in ("timed_wait_s", "timed_duration_s"):
            v = getattr(s, key)
            if not _finite(v) or v < MIN_TIMED_S:
                p.append((f"saving.{key}", f"must be >= {MIN_TIMED_S} s, got {v:g} s"))
        if not _finite(s.snapshot_s) or not 0.01 <= s.snapshot_s <= 60.0:
            p.append((
                "saving.snapshot_s",
                f"snapshot length must be 0.01 to 60 s, got {s.snapshot_s:g} s",
            ))
        if not _finite(s.speed_step_rpm) or s.speed_step_rpm < 0:
            p.append((
                "saving.speed_step_rpm",
                f"must be >= 0 rpm (0 = off), got {s.speed_step_rpm:g}",
            ))
        if not _finite(s.pretrigger_s) or not 0 <= s.pretrigger_s <= 20.0:
            p.append((
                "saving.pretrigger_s",
                f"pre-trigger must be 0 to 20 s, got {s.pretrigger_s:g} s",
            ))
        if not _finite(self.target_speed_krpm) or self.target_speed_krpm <= 0:
            p.append(("target_speed_krpm", f"must be > 0 krpm, got {self.target_speed_krpm:g}"))
        p += metadata_problems(self.metadata)
        return p

    # ------------------------------------------------------------ persistence
    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable form (stored in every recording)."""
        return {
            "daq": asdict(self.daq),
            "channels": [asdict(c) for c in self.channels],
            "tach": asdict(self.tach),
            "saving": asdict(self.saving),
            "target_speed_krpm": self.target_speed_krpm,
            "metadata": self.metadata.to_dict(),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str = "settings") -> AppSettings:
        """Inverse of :meth:`to_dict`; missing keys take defaults, unknown keys are an error.

        Raises
        ------
        SettingsError
            naming ``source`` and the field that is wrong.
        """
        default = cls()
        if not isinstance(data, Mapping):
            raise SettingsError(
                f"{source}: top level must be an object, got {type(data).__name__}"
            )
        _check_keys(data, {f.name for f in fields(cls)}, source, "")
        try:
            daq = _sub(DaqSettings, data.get("daq", {}), source, "daq")
            daq.channels = [str(x) for x in daq.channels]
            chans = default.channels
            if "channels" in data:
                raw = data["channels"]
                if not isinstance(raw, Sequence) or isinstance(raw, str):
                    raise SettingsError(f"{source}: 'channels' must be a list")
                chans = [
                    _sub(ChannelSettings, c, source, f"channels[{i}]",
                         required=("line", "name", "role"))
                    for i, c in enumerate(raw)
                ]
            tach_d = data.get("tach", {})
            _check_keys(tach_d, {f.name for f in fields(TachSettings)}, source, "tach")
            try:
                tach = TachSettings(**tach_d)
            except (TypeError, ValueError) as exc:
                raise SettingsError(f"{source}: tach: {exc}") from exc
            saving = _sub(SavingSettings, data.get("saving", {}), source, "saving")
            meta = RigMetadata.from_dict(dict(data.get("metadata", {})))
            target = float(data.get("target_speed_krpm", default.target_speed_krpm))
        except (TypeError, ValueError) as exc:
            if isinstance(exc, SettingsError):
                raise
            raise SettingsError(f"{source}: {exc}") from exc
        return cls(daq=daq, channels=chans, tach=tach, saving=saving,
                   target_speed_krpm=target, metadata=meta)

    def save(
        self, path: str | os.PathLike[str] | None = None, *, replace_unreadable: bool = False
    ) -> Path:
        """Write JSON atomically (temp file + rename); returns the path.

        A file already there that cannot be read as valid settings is not
        overwritten (it may be the user's only copy of their settings, e.g.
        damaged by a crash) unless ``replace_unreadable`` — the user's choice.

        Raises
        ------
        SettingsError
            if the existing file is unreadable and ``replace_unreadable`` is false.
        """
        path = Path(path) if path is not None else default_config_path()
        if not replace_unreadable and path.exists():
            problem = _settings_file_problem(path)
            if problem:
                raise SettingsError(
                    f"{path}: not overwritten, it could not be read ({problem}); "
                    f"replace it explicitly to save the settings there",
                    path=path,
                )
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        text = json.dumps(self.to_dict(), indent=2, allow_nan=True) + "\n"
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike[str] | None = None) -> AppSettings:
        """Read and validate settings; a missing file gives the defaults.

        A file that cannot be used — not JSON, a wrong-typed or unknown field,
        or a value :meth:`validate` refuses — is copied to
        ``<name>.unreadable-<YYYYmmdd-HHMMSS>`` next to it (once per distinct
        content) before the error is raised, and :meth:`save` will not
        overwrite it unless asked to.

        Raises
        ------
        SettingsError
            naming the file, the field that is wrong and the backup.
        """
        path = Path(path) if path is not None else default_config_path()
        if not path.exists():
            return cls()
        try:
            return _read_settings(cls, path)
        except SettingsError as exc:
            backup = _keep_backup(path)
            kept = f"; a copy was kept as {backup.name}" if backup is not None else ""
            raise SettingsError(f"{exc}{kept}", path=path, backup=backup) from None


def _read_settings(cls: type[AppSettings], path: Path) -> AppSettings:
    """Parse and validate ``path`` (no side effects); :class:`SettingsError` if unusable."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise SettingsError(f"{path}: not a readable settings file: not valid JSON "
                            f"(line {exc.lineno}, column {exc.colno}: {exc.msg})") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise SettingsError(f"{path}: not a readable settings file: {exc}") from exc
    settings = cls.from_dict(data, source=str(path))
    problems = settings.validate()
    if problems:
        raise SettingsError(
            f"{path}: invalid value(s): " + "; ".join(f"{f}: {m}" for f, m in problems)
        )
    return settings


def _settings_file_problem(path: Path) -> str:
    """What is wrong with the settings file at ``path`` ("" if it reads and validates)."""
    try:
        _read_settings(AppSettings, path)
    except SettingsError as exc:
        return str(exc).removeprefix(f"{path}: ")
    return ""


def _keep_backup(path: Path) -> Path | None:
    """Copy ``path`` to ``<name>.unreadable-<time>`` unless a copy of that content exists."""
    try:
        content = path.read_bytes()
        for old in sorted(path.parent.glob(path.name + ".unreadable-*")):
            if old.read_bytes() == content:
                return old
        stamp = time.strftime("%Y%m%d-%H%M%S")
        backup = path.with_name(f"{path.name}.unreadable-{stamp}")
        n = 1
        while backup.exists():
            n += 1
            backup = path.with_name(f"{path.name}.unreadable-{stamp}-{n}")
        backup.write_bytes(content)
        return backup
    except OSError:
        return None


def probe_gains_from_calibration(
    settings: AppSettings, store: RecordLookup, *, roles: Sequence[str] = ("FH", "FV", "RH", "RV")
) -> list[tuple[str, str]]:
    """Set probe gains from the newest accepted calibration record of each probe.

    Parameters
    ----------
    settings
        Edited in place (:meth:`ChannelSettings.use_calibration`) for each
        probe channel whose ``probe_id`` has an accepted record.
    store
        Record lookup (a ``calibration.CalibrationStore``).
    roles
        Probe channels to update.

    Returns
    -------
    list of (channel name, message)
        What was done (or why not) for each probe, for the operator.
    """
    report: list[tuple[str, str]] = []
    for ch in settings.channels:
        if ch.role not in roles:
            continue
        if not ch.probe_id:
            report.append((ch.name, "no probe id set; gain unchanged"))
            continue
        rec = store.latest_accepted(ch.probe_id)
        if rec is None:
            report.append((ch.name, f"no accepted calibration for probe {ch.probe_id!r}"))
            continue
        try:
            g = ch.use_calibration(rec)
        except ValueError as exc:
            report.append((ch.name, f"gain unchanged: {exc}"))
            continue
        report.append((ch.name, f"{g.gain_v_per_m / 1000:.3f} V/mm from record {g.calibration_id}"))
    return report


def push_gain_to_settings(record: CalibrationRecord, channel: str,
                          path: str | os.PathLike[str] | None = None, *,
                          settings: AppSettings | None = None) -> str:
    """Set ``record``'s gain on ``channel`` (the calibration wizard's gain sink).

    Without ``settings``: loads the settings file at ``path`` (default
    :func:`default_config_path`), applies the record to the channel
    (:meth:`ChannelSettings.use_calibration`) and saves it.  With
    ``settings`` (those of a running ``rigdaq``): applies the record to them
    in place and touches no file — the program saves its settings itself
    (``path`` must then be ``None``).  Returns a sentence for the operator.

    Raises
    ------
    ValueError
        If the record was rejected; ``KeyError`` if there is no such channel;
        :class:`SettingsError` if the file is not valid.
    """
    channel_gain(record)  # refuse a rejected record before touching anything
    if settings is not None and path is not None:
        raise ValueError("give the settings in use or a settings file, not both")
    in_use = settings is not None
    if settings is None:
        settings = AppSettings.load(path)
    ch = settings.channel(channel)
    g = ch.use_calibration(record)
    where = ("in the running acquisition program" if in_use
             else f"— saved in {settings.save(path)}")
    return (f"channel {ch.name} ({ch.line}) now uses {g.gain_v_per_m / 1000:.4f} V/mm from "
            f"{g.calibration_id} {where}")


# ----------------------------------------------------------------- helpers
def _finite(x: Any) -> bool:
    try:
        return math.isfinite(float(x))
    except (TypeError, ValueError):
        return False


def _check_keys(data: Any, known: set[str], source: str, where: str) -> None:
    if not isinstance(data, Mapping):
        raise SettingsError(f"{source}: {where or 'settings'} must be an object")
    unknown = set(data) - known
    if unknown:
        raise SettingsError(
            f"{source}: unknown field(s) {sorted(unknown)} in {where or 'top level'}; "
            f"allowed: {sorted(known)}"
        )


def _sub(cls: type, data: Any, source: str, where: str, required: Sequence[str] = ()) -> Any:
    _check_keys(data, {f.name for f in fields(cls)}, source, where)
    missing = [k for k in required if k not in data]
    if missing:
        raise SettingsError(f"{source}: {where} lacks field(s) {missing}")
    kwargs = {}
    for f in fields(cls):
        if f.name not in data:
            continue
        v = data[f.name]
        want = type(getattr(cls(**{k: data[k] for k in required}) if required else cls(), f.name))
        if want is float and isinstance(v, int | float) and not isinstance(v, bool):
            v = float(v)
        elif want is bool and not isinstance(v, bool):
            raise SettingsError(f"{source}: {where}.{f.name} must be true/false, got {v!r}")
        elif want is str and not isinstance(v, str):
            raise SettingsError(f"{source}: {where}.{f.name} must be text, got {v!r}")
        elif want is float and not isinstance(v, int | float):
            raise SettingsError(f"{source}: {where}.{f.name} must be a number, got {v!r}")
        elif want is list and not isinstance(v, list):
            raise SettingsError(f"{source}: {where}.{f.name} must be a list, got {v!r}")
        kwargs[f.name] = v
    return cls(**kwargs)
