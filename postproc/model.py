"""The data model shared by every producer and consumer of rig data.

A *recording* is a set of synchronously sampled channels with the settings
needed to turn their raw values into physical units, the actual sample rate,
rig and test metadata, explicit gap records and snapshots (index ranges into
the continuous data).  This module holds the plain data classes; the HDF5
layout that stores them is in :mod:`postproc.recording` and
``docs/recording-format.md``.

Conventions
-----------
* SI inside: metres, seconds, hertz, radians.  Names that leave SI carry
  their unit (``amp_um``, ``speed_krpm``).
* Probe channels are converted to rotor displacement along +X (horizontal)
  or +Y (vertical up) by :meth:`ChannelInfo.to_displacement_m`::

      x = s * v / (amp_gain * probe_gain_v_per_m) + dc_offset_m,
      s = -1 if inverted (amplifier phase switch "INV") else +1

  For channels stored already in metres (legacy text files, the orbit
  simulator) the conversion is the identity.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any, Literal

import numpy as np

PROBE_ROLES: tuple[str, ...] = ("FH", "FV", "RH", "RV")
"""Roles of the four proximity probes: Front/Rear, Horizontal (X)/Vertical (Y)."""

CHANNEL_ROLES: tuple[str, ...] = (*PROBE_ROLES, "tach", "spare")
"""Every allowed channel role."""

SNAPSHOT_REASONS: tuple[str, ...] = (
    "manual",
    "timed",
    "speed_step",
    "pretrigger",
    "imported",
    "simulated",
)
"""Why a snapshot was taken (``pretrigger``: manual save that keeps the seconds
before the button press)."""

RAW_UNITS: tuple[str, ...] = ("V", "m", "1")
"""Units a channel's stored samples may have: volts from a DAQ, metres for data
already converted (legacy import, simulator), ``1`` for a dimensionless pulse
train (legacy tach)."""

ProbeRole = Literal["FH", "FV", "RH", "RV"]
ChannelRole = Literal["FH", "FV", "RH", "RV", "tach", "spare"]

PLANES: dict[str, tuple[str, str]] = {"Front": ("FH", "FV"), "Rear": ("RH", "RV")}
"""Measurement planes and their (horizontal X, vertical Y) probe roles."""

CLIP_LEVEL_V: float = 9.95
"""Probe volts at or beyond this magnitude count as clipped: the PCI-4472's
input range is ±10 V and the last 50 mV are where it saturates."""

#: Sensor angle ζ of this rig's tach relative to each probe's positive direction
#: (docs/postproc-process.md, "Methods"): the tach looks along −X.
RIG_ZETA_DEG: dict[str, float] = {"FH": 180.0, "FV": 90.0, "RH": 180.0, "RV": 90.0}


class FormatError(ValueError):
    """A file or field does not follow the recording format.

    The message always names the file and the dataset or field at fault.
    """


@dataclass(frozen=True)
class ChannelInfo:
    """One acquired channel and every setting needed to convert its samples.

    Parameters
    ----------
    name
        Unique channel name, e.g. ``"FH"`` or ``"TACH"``.
    role
        One of :data:`CHANNEL_ROLES`.
    physical_channel
        Where it was acquired, e.g. ``"Dev1/ai0"`` (free text for other sources).
    raw_units
        Unit of the stored samples, one of :data:`RAW_UNITS`.
    amp_gain
        Net amplifier gain (dimensionless, > 0).
    inverted
        Amplifier phase switch: ``True`` = INV (horizontal probes of the rig are
        mounted facing −X, so their channels are inverted).
    probe_gain_v_per_m
        Probe sensitivity in V/m (11 V/mm = 11 000 V/m), > 0.  Only used for
        ``raw_units == "V"`` probe channels.
    dc_offset_m
        User-set shift added after conversion so the display reads a chosen zero.
    calibration_id
        Id of the calibration record the probe gain came from ("" if none).
    sensor_angle_deg
        ζ, angle of the tach sensor measured from the probe's positive
        direction in the direction of rotation (docs/postproc-process.md, "Methods").
    """

    name: str
    role: str
    physical_channel: str = ""
    raw_units: str = "V"
    amp_gain: float = 1.0
    inverted: bool = False
    probe_gain_v_per_m: float = 11_000.0
    dc_offset_m: float = 0.0
    calibration_id: str = ""
    sensor_angle_deg: float = 0.0

    def __post_init__(self) -> None:
        if not self.name or not self.name.strip():
            raise ValueError("channel name must be a non-empty string")
        if self.role not in CHANNEL_ROLES:
            raise ValueError(
                f"channel {self.name!r}: role {self.role!r} is not one of {CHANNEL_ROLES}"
            )
        if self.raw_units not in RAW_UNITS:
            raise ValueError(
                f"channel {self.name!r}: raw_units {self.raw_units!r} is not one of {RAW_UNITS}"
            )
        for key in ("amp_gain", "probe_gain_v_per_m"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"channel {self.name!r}: {key} must be > 0 and finite, got {value}")
        if not math.isfinite(self.dc_offset_m):
            raise ValueError(f"channel {self.name!r}: dc_offset_m must be finite")
        if not math.isfinite(self.sensor_angle_deg):
            raise ValueError(f"channel {self.name!r}: sensor_angle_deg must be finite")

    @property
    def is_probe(self) -> bool:
        """True for the four displacement probes."""
        return self.role in PROBE_ROLES

    @property
    def volts_per_m(self) -> float:
        """Signed overall sensitivity from rotor displacement to raw volts."""
        sign = -1.0 if self.inverted else 1.0
        return sign * self.amp_gain * self.probe_gain_v_per_m

    def to_displacement_m(self, raw: np.ndarray) -> np.ndarray:
        """Convert raw samples of a probe channel to displacement in metres.

        Examples
        --------
        >>> ch = ChannelInfo("FH", "FH", inverted=True, probe_gain_v_per_m=10_000.0)
        >>> float(ch.to_displacement_m(np.array([-0.01]))[0])
        1e-06
        """
        raw = np.asarray(raw, dtype=np.float64)
        if self.raw_units == "m":
            return raw + self.dc_offset_m
        if self.raw_units != "V":
            raise ValueError(f"channel {self.name!r}: cannot convert {self.raw_units!r} to metres")
        return raw / self.volts_per_m + self.dc_offset_m

    def gap_m(self, raw: np.ndarray) -> np.ndarray:
        """Gap implied by the probe voltage, ``|v| / (amp_gain * probe_gain)``."""
        if self.raw_units != "V":
            raise ValueError(f"channel {self.name!r}: gap needs raw volts")
        return np.abs(np.asarray(raw, dtype=np.float64)) / (self.amp_gain * self.probe_gain_v_per_m)

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form (used for HDF5 attributes and settings files)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ChannelInfo:
        """Inverse of :meth:`to_dict`; unknown keys are an error."""
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"unknown channel field(s) {sorted(unknown)}; allowed: {sorted(known)}")
        return cls(**data)

    def with_(self, **changes: Any) -> ChannelInfo:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)


def rig_channels(*, spare: int = 0) -> tuple[ChannelInfo, ...]:
    """The rig's default channel map.

    ai0–ai3 the probes FH, FV, RH, RV (horizontal channels inverted), ai4 the
    tach, and ``spare`` extra channels ai5… (at most 3).
    """
    if not 0 <= spare <= 3:
        raise ValueError(f"spare must be 0..3 (ai5–ai7), got {spare}")
    chans = [
        ChannelInfo(
            name=role,
            role=role,
            physical_channel=f"Dev1/ai{i}",
            inverted=role.endswith("H"),
            sensor_angle_deg=RIG_ZETA_DEG[role],
        )
        for i, role in enumerate(PROBE_ROLES)
    ]
    chans.append(ChannelInfo(name="TACH", role="tach", physical_channel="Dev1/ai4"))
    chans += [
        ChannelInfo(name=f"AI{5 + k}", role="spare", physical_channel=f"Dev1/ai{5 + k}")
        for k in range(spare)
    ]
    return tuple(chans)


@dataclass(frozen=True)
class RigMetadata:
    """Rig and test description stored with every recording.

    Lengths in metres, imbalance in kg·m (1 mg·mm = 1e-9 kg·m).  NaN = unknown.
    """

    test_id: str = ""
    operator: str = ""
    rig: str = "gas-bearing rotor rig"
    front_bearing_id: str = ""
    rear_bearing_id: str = ""
    clearance_m: float = math.nan
    shim_m: float = math.nan
    imbalance_kg_m: float = 0.0
    imbalance_angle_deg: float = 0.0
    notes: str = ""
    extra: dict[str, str] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RigMetadata:
        """Inverse of :meth:`to_dict`; unknown keys go to ``extra`` as text."""
        known = {f.name for f in fields(cls)}
        kwargs = {k: v for k, v in data.items() if k in known}
        extra = dict(kwargs.pop("extra", {}) or {})
        extra.update({k: str(v) for k, v in data.items() if k not in known})
        return cls(**kwargs, extra=extra)


@dataclass(frozen=True)
class Gap:
    """Samples lost before file index ``index`` (overflow, restart, import seam).

    ``lost_samples`` is the exact count of sample periods missing between
    stored sample ``index - 1`` and stored sample ``index``; -1 = unknown.
    """

    index: int
    lost_samples: int
    reason: str = ""


@dataclass(frozen=True)
class Snapshot:
    """A window ``[start, stop)`` of stored samples at one speed.

    Parameters
    ----------
    start, stop
        Index range into the continuous stored data (stop exclusive).
    reason
        One of :data:`SNAPSHOT_REASONS`.
    label
        Free text (e.g. the legacy file name).
    sync_hz
        Synchronous frequency known by the producer (legacy ``Sync``, the
        simulator's speed); NaN when it must be measured from the tach.
    """

    start: int
    stop: int
    reason: str
    label: str = ""
    sync_hz: float = math.nan

    def __post_init__(self) -> None:
        if self.reason not in SNAPSHOT_REASONS:
            raise ValueError(f"snapshot reason {self.reason!r} is not one of {SNAPSHOT_REASONS}")
        if not 0 <= self.start < self.stop:
            raise ValueError(
                f"snapshot range must satisfy 0 <= start < stop, got [{self.start}, {self.stop})"
            )

    @property
    def n_samples(self) -> int:
        """Number of samples in the window."""
        return self.stop - self.start


@dataclass(frozen=True)
class SnapshotData:
    """The samples of one snapshot, converted for processing.

    Attributes
    ----------
    index
        Position of the snapshot in the recording.
    snapshot
        The snapshot record.
    sample_rate_hz
        Actual sample rate.
    t0_s
        Time of the first sample from the recording start (gaps accounted).
    probes_m
        Probe displacement in metres (+X, +Y), keyed by role (FH, FV, RH, RV).
    tach
        Tach channel samples (raw volts, or a 0/1 pulse train for legacy data),
        ``None`` if the recording has no tach.
    tach_units
        Units of ``tach`` (``"V"`` or ``"1"``).
    raw_v
        Raw volts of probe channels stored as volts (for saturation checks),
        keyed by role; empty for data stored in metres.
    spare
        Spare channels in their raw units, keyed by name.
    gaps
        Gaps that fall strictly inside the window (processing must not assume
        continuity across them).
    """

    index: int
    snapshot: Snapshot
    sample_rate_hz: float
    t0_s: float
    probes_m: dict[str, np.ndarray]
    tach: np.ndarray | None
    tach_units: str
    raw_v: dict[str, np.ndarray] = field(default_factory=dict)
    spare: dict[str, np.ndarray] = field(default_factory=dict)
    gaps: tuple[Gap, ...] = ()

    @property
    def n_samples(self) -> int:
        """Number of samples in the window."""
        return self.snapshot.n_samples

    @property
    def time_s(self) -> np.ndarray:
        """Sample times from the recording start (valid when there is no gap inside)."""
        return self.t0_s + np.arange(self.n_samples) / self.sample_rate_hz

    @property
    def probes_um(self) -> dict[str, np.ndarray]:
        """Probe displacement in µm, keyed by role."""
        return {k: v * 1e6 for k, v in self.probes_m.items()}
