"""Calibration records: one human-readable JSON file per calibration, and the store.

A record holds everything calibration.md asks for: probe identity, channel,
date, operator, method, shim, every raw point (micrometer reading, gap,
voltage, DAQ sample count and standard deviation), the linear range and how
it was chosen, the fit and residuals, the decision and its reason, and the
comparison with the probe's previous accepted calibration.

Folder
------
``$RIGCAL_DIR`` if set, else ``~/.local/share/rigdaq/calibrations``; any
folder can be given explicitly.  Files are named ``<record id>.json`` with
ids like ``FH-0421-20261212T163500Z`` (probe id, UTC time).

The acquisition program's gains
-------------------------------
>>> store = CalibrationStore(folder)                                # doctest: +SKIP
>>> rec = store.latest_accepted("FH-0421")                          # doctest: +SKIP
>>> rec.gain_v_per_m, rec.id                                        # doctest: +SKIP
(10812.3, 'FH-0421-20261212T163500Z')

Applying a record
-----------------
:func:`channel_gain` is the one rule for what a record sets on a channel
(only an accepted record, with a finite positive gain; the gain in V/m, the
record id as calibration id, the record's probe id).  Every consumer goes
through it: :func:`apply_calibration` (a recording's ``ChannelInfo``),
:func:`probe_gain_v_per_m`, and the acquisition program's settings.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Protocol

from calibration.fit import CalibrationResult, Comparison
from calibration.points import CalPoint
from postproc.model import ChannelInfo

__all__ = [
    "DEFAULT_DIR",
    "ENV_VAR",
    "SCHEMA",
    "CalibrationFormatError",
    "CalibrationRecord",
    "CalibrationStore",
    "ChannelGain",
    "NoCalibrationError",
    "RecordLookup",
    "apply_calibration",
    "channel_gain",
    "default_folder",
    "probe_gain_v_per_m",
]

SCHEMA = "rigcal-calibration/1"
ENV_VAR = "RIGCAL_DIR"
DEFAULT_DIR = Path("~/.local/share/rigdaq/calibrations")

_ID_SAFE = re.compile(r"[^A-Za-z0-9._-]+")


class CalibrationFormatError(ValueError):
    """A record file is not a valid calibration record (message names file and field)."""


class NoCalibrationError(LookupError):
    """The probe has no accepted calibration in the folder."""


def default_folder() -> Path:
    """``$RIGCAL_DIR`` or ``~/.local/share/rigdaq/calibrations`` (not created)."""
    env = os.environ.get(ENV_VAR, "").strip()
    return Path(env).expanduser() if env else DEFAULT_DIR.expanduser()


def _utc_now() -> datetime:
    return datetime.now(UTC).replace(microsecond=0)


@dataclass(frozen=True)
class CalibrationRecord:
    """One calibration, as stored.

    Build one from a result with :meth:`from_result`; ``to_dict``/``from_dict``
    are the JSON form (see docs/calibration.md for every field).
    """

    id: str
    probe_id: str
    channel: str
    date: str  # ISO 8601, UTC
    operator: str
    method: str
    shim_mm: float | None
    points: tuple[CalPoint, ...]
    range: dict[str, Any]
    fit: dict[str, Any]
    residuals_v: tuple[float, ...]
    accepted: bool
    reason: str
    checks: tuple[dict[str, Any], ...]
    previous: dict[str, Any] | None = None
    notes: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    # ------------------------------------------------------------ quantities
    @property
    def slope_v_per_mm(self) -> float:
        """Fitted slope as measured (signed: negative for raw proximitor output)."""
        return float(self.fit["slope_v_per_mm"])

    @property
    def gain_v_per_mm(self) -> float:
        """Probe gain ``|slope|`` (V/mm)."""
        return abs(self.slope_v_per_mm)

    @property
    def gain_v_per_m(self) -> float:
        """Probe gain in V/m, as ``ChannelInfo.probe_gain_v_per_m`` takes it."""
        return self.gain_v_per_mm * 1e3

    @property
    def intercept_v(self) -> float:
        """Fitted intercept (V)."""
        return float(self.fit["intercept_v"])

    @property
    def r2(self) -> float:
        """R² of the fit over the linear range."""
        return float(self.fit["r2"])

    @property
    def datetime(self) -> datetime:
        """``date`` as an aware datetime."""
        return datetime.fromisoformat(self.date)

    # --------------------------------------------------------------- build
    @classmethod
    def from_result(
        cls,
        result: CalibrationResult,
        *,
        probe_id: str,
        channel: str = "",
        operator: str = "",
        shim_mm: float | None = None,
        date: datetime | None = None,
        notes: str = "",
        extra: dict[str, Any] | None = None,
    ) -> CalibrationRecord:
        """A record of ``result`` for ``probe_id`` (id from probe id and UTC time)."""
        if not probe_id or not probe_id.strip():
            raise ValueError("probe_id must be a non-empty string (the probe's serial or label)")
        when = (date or _utc_now()).astimezone(UTC).replace(microsecond=0)
        rec_id = f"{_ID_SAFE.sub('_', probe_id.strip())}-{when.strftime('%Y%m%dT%H%M%SZ')}"
        rng, fit = result.range, result.fit
        comparison: Comparison | None = result.comparison
        return cls(
            id=rec_id,
            probe_id=probe_id.strip(),
            channel=channel,
            date=when.isoformat(),
            operator=operator,
            method=result.method,
            shim_mm=shim_mm,
            points=result.points,
            range={
                "mode": rng.mode,
                "gap_min_mm": rng.gap_min_mm,
                "gap_max_mm": rng.gap_max_mm,
                "first_point": result.points[rng.first].index,
                "last_point": result.points[rng.last].index,
                "points_used": rng.n_points,
                "rule": rng.rule,
                "tolerance_v": None if math.isnan(rng.tolerance_v) else rng.tolerance_v,
                "noise_v": None if math.isnan(rng.noise_v) else rng.noise_v,
            },
            fit={
                "slope_v_per_mm": fit.slope_v_per_mm,
                "gain_v_per_mm": fit.gain_v_per_mm,
                "intercept_v": fit.intercept_v,
                "r2": fit.r2,
                "rms_residual_v": fit.rms_residual_v,
                "worst_residual_v": fit.worst_residual_v,
            },
            residuals_v=result.residuals_all_v,
            accepted=result.decision.accepted,
            reason=result.decision.reason,
            checks=tuple(
                {"name": c.name, "passed": c.passed, "value": c.value, "limit": c.limit,
                 "text": c.text}
                for c in result.decision.checks
            ),
            previous=None if comparison is None else {
                "id": comparison.previous_id,
                "date": comparison.previous_date,
                "gain_v_per_mm": comparison.previous_gain_v_per_mm,
                "change_pct": comparison.change_pct,
                "warning": comparison.warning,
                "text": comparison.text,
            },
            notes=notes,
            extra=dict(extra or {}),
        )

    # ---------------------------------------------------------------- JSON
    def to_dict(self) -> dict[str, Any]:
        """The JSON form: points with their residual and whether they are in the range."""
        first, last = self.range["first_point"], self.range["last_point"]
        pts = []
        for p, r in zip(self.points, self.residuals_v, strict=True):
            d = p.to_dict()
            d["residual_v"] = r
            d["in_range"] = first <= p.index <= last
            pts.append(d)
        return {
            "schema": SCHEMA,
            "id": self.id,
            "probe_id": self.probe_id,
            "channel": self.channel,
            "date": self.date,
            "operator": self.operator,
            "method": self.method,
            "shim_mm": self.shim_mm,
            "accepted": self.accepted,
            "reason": self.reason,
            "fit": dict(self.fit),
            "range": dict(self.range),
            "checks": [dict(c) for c in self.checks],
            "previous": None if self.previous is None else dict(self.previous),
            "points": pts,
            "notes": self.notes,
            "extra": dict(self.extra),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, source: str = "<dict>") -> CalibrationRecord:
        """Inverse of :meth:`to_dict`; errors name ``source`` and the field."""
        if not isinstance(data, dict):
            raise CalibrationFormatError(f"{source}: not a JSON object")
        if data.get("schema") != SCHEMA:
            raise CalibrationFormatError(
                f"{source}: field 'schema' is {data.get('schema')!r}, expected {SCHEMA!r}"
            )
        try:
            points = tuple(CalPoint.from_dict(p) for p in data["points"])
            residuals = tuple(float(p.get("residual_v", math.nan)) for p in data["points"])
            rec = cls(
                id=str(data["id"]),
                probe_id=str(data["probe_id"]),
                channel=str(data.get("channel", "")),
                date=str(data["date"]),
                operator=str(data.get("operator", "")),
                method=str(data["method"]),
                shim_mm=None if data.get("shim_mm") is None else float(data["shim_mm"]),
                points=points,
                range=dict(data["range"]),
                fit=dict(data["fit"]),
                residuals_v=residuals,
                accepted=bool(data["accepted"]),
                reason=str(data.get("reason", "")),
                checks=tuple(dict(c) for c in data.get("checks", [])),
                previous=None if data.get("previous") is None else dict(data["previous"]),
                notes=str(data.get("notes", "")),
                extra=dict(data.get("extra", {})),
            )
            rec.datetime  # noqa: B018 - validates the date
            for key in ("slope_v_per_mm", "intercept_v", "r2"):
                float(rec.fit[key])
            for key in ("first_point", "last_point"):
                int(rec.range[key])
        except KeyError as exc:
            raise CalibrationFormatError(f"{source}: missing field {exc.args[0]!r}") from None
        except (TypeError, ValueError) as exc:
            raise CalibrationFormatError(f"{source}: bad value ({exc})") from None
        return rec


class CalibrationStore:
    """The calibration folder: save, list and look up records.

    Parameters
    ----------
    folder
        Folder of the records; default :func:`default_folder`.  Created on
        the first save.
    """

    def __init__(self, folder: str | Path | None = None) -> None:
        self.folder = Path(folder).expanduser() if folder is not None else default_folder()

    def __repr__(self) -> str:
        return f"CalibrationStore({str(self.folder)!r})"

    def path_of(self, record_id: str) -> Path:
        """File of a record id."""
        return self.folder / f"{record_id}.json"

    def save(self, record: CalibrationRecord) -> Path:
        """Write ``record`` as JSON; an id already used gets a ``-2``, ``-3``… suffix.

        Returns the path written.  The file is written to a temporary name and
        renamed, so a crash never leaves half a record.
        """
        self.folder.mkdir(parents=True, exist_ok=True)
        rec_id, k = record.id, 1
        while self.path_of(rec_id).exists():
            k += 1
            rec_id = f"{record.id}-{k}"
        if rec_id != record.id:
            record = _with_id(record, rec_id)
        path = self.path_of(rec_id)
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(record.to_dict(), indent=2, ensure_ascii=False) + "\n",
                       encoding="utf-8")
        os.replace(tmp, path)
        return path

    def load(self, record_id_or_path: str | Path) -> CalibrationRecord:
        """Read one record by id or path."""
        path = Path(record_id_or_path)
        if path.suffix != ".json":
            path = self.path_of(str(record_id_or_path))
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise NoCalibrationError(f"no calibration record {path}") from None
        except json.JSONDecodeError as exc:
            raise CalibrationFormatError(f"{path}: not valid JSON (line {exc.lineno}: {exc.msg})") from None
        return CalibrationRecord.from_dict(data, source=str(path))

    def __iter__(self) -> Iterator[CalibrationRecord]:
        return iter(self.records())

    def records(self, probe_id: str | None = None) -> list[CalibrationRecord]:
        """All records (of one probe if given), oldest first."""
        if not self.folder.is_dir():
            return []
        recs = [self.load(p) for p in sorted(self.folder.glob("*.json"))]
        if probe_id is not None:
            recs = [r for r in recs if r.probe_id == probe_id]
        return sorted(recs, key=lambda r: (r.datetime, r.id))

    def probes(self) -> list[str]:
        """Probe ids that have at least one record."""
        return sorted({r.probe_id for r in self.records()})

    def latest(self, probe_id: str) -> CalibrationRecord | None:
        """The newest record of the probe, accepted or not (``None`` if none)."""
        recs = self.records(probe_id)
        return recs[-1] if recs else None

    def latest_accepted(self, probe_id: str) -> CalibrationRecord | None:
        """The newest accepted record of the probe (``None`` if none)."""
        recs = [r for r in self.records(probe_id) if r.accepted]
        return recs[-1] if recs else None

    def previous_for(self, probe_id: str) -> tuple[str, str, float] | None:
        """``(id, date, gain_v_per_mm)`` of the latest accepted record, for
        :func:`calibration.fit.calibrate`'s ``previous`` argument."""
        rec = self.latest_accepted(probe_id)
        return None if rec is None else (rec.id, rec.date, rec.gain_v_per_mm)


def _with_id(record: CalibrationRecord, rec_id: str) -> CalibrationRecord:
    return replace(record, id=rec_id)


class RecordLookup(Protocol):
    """What a consumer of calibrations needs from a store (:class:`CalibrationStore` has it)."""

    def latest_accepted(self, probe_id: str) -> CalibrationRecord | None:
        """The newest accepted record of the probe, or ``None``."""
        ...


@dataclass(frozen=True)
class ChannelGain:
    """What an accepted calibration record sets on the channel its probe is used on."""

    probe_id: str
    gain_v_per_m: float
    calibration_id: str


def channel_gain(record: CalibrationRecord) -> ChannelGain:
    """The gain, record id and probe id that ``record`` puts on a channel.

    Raises
    ------
    TypeError
        If ``record`` is not a :class:`CalibrationRecord`.
    ValueError
        If the record was rejected (its gain must never be used) or its gain
        is not a finite positive number.
    """
    if not isinstance(record, CalibrationRecord):
        raise TypeError(f"expected a CalibrationRecord, got {type(record).__name__}")
    if not record.accepted:
        raise ValueError(f"record {record.id} was rejected; its gain must not be used")
    gain = record.gain_v_per_m
    if not (math.isfinite(gain) and gain > 0):
        raise ValueError(f"record {record.id} has unusable gain {gain:g} V/m")
    return ChannelGain(probe_id=record.probe_id, gain_v_per_m=gain, calibration_id=record.id)


def _latest_gain(probe_id: str, folder: str | Path | None) -> ChannelGain:
    store = CalibrationStore(folder)
    rec = store.latest_accepted(probe_id)
    if rec is None:
        raise NoCalibrationError(
            f"probe {probe_id!r} has no accepted calibration in {store.folder}"
        )
    return channel_gain(rec)


def probe_gain_v_per_m(probe_id: str, folder: str | Path | None = None) -> tuple[float, str]:
    """Gain (V/m) of the probe's latest accepted calibration and that record's id.

    Raises
    ------
    NoCalibrationError
        If the folder holds no accepted calibration of ``probe_id``.
    """
    g = _latest_gain(probe_id, folder)
    return g.gain_v_per_m, g.calibration_id


def apply_calibration(channel: ChannelInfo, probe_id: str,
                      folder: str | Path | None = None) -> ChannelInfo:
    """``channel`` with ``probe_gain_v_per_m`` and ``calibration_id`` from the probe's record."""
    g = _latest_gain(probe_id, folder)
    return channel.with_(probe_gain_v_per_m=g.gain_v_per_m, calibration_id=g.calibration_id)
