"""One calibration in progress: the model behind the wizard (no Qt).

The wizard's pages edit a :class:`CalibrationSession` and redraw from it; the
session validates every reading as it comes (the same rules as the CSV path,
so a refused point gets the same message) and produces the result and the
record.

The wizard's collaborators are defined here as protocols, so the calibration
core names what it needs without importing who provides it:

* :class:`VoltageSource` — ``measure(n_samples) -> (mean_v, std_v, n)``: the
  DAQ through an adapter of the acquisition program, or the simulated probe
  stage; the session does not know which;
* :class:`GainSink` — ``(record, channel) -> message``: puts an accepted
  record's gain into the acquisition program's settings.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

from calibration.fit import CalibrationResult, Criteria, calibrate
from calibration.points import (
    DEFAULT_SHIM_MM,
    CalibrationInputError,
    CalPoint,
    Method,
    points_from_micrometer,
)
from calibration.records import CalibrationRecord, CalibrationStore

__all__ = ["CalibrationSession", "GainSink", "Reading", "VoltageSource"]


@runtime_checkable
class VoltageSource(Protocol):
    """Where DAQ-method voltages come from."""

    def measure(self, n_samples: int) -> tuple[float, float, int]:
        """Average ``n_samples`` samples: ``(mean_v, std_v, n)``."""
        ...

    def describe(self) -> str:
        """One line naming the source for the operator."""
        ...


class GainSink(Protocol):
    """Where an accepted calibration's gain goes (the acquisition settings)."""

    def __call__(self, record: CalibrationRecord, channel: str) -> str:
        """Apply ``record`` to ``channel`` (by :func:`calibration.records.channel_gain`);
        return one sentence for the operator.  Raises ``ValueError`` for a
        rejected record."""
        ...


@dataclass(frozen=True)
class Reading:
    """One stop as entered: micrometer reading and voltage (+ DAQ statistics)."""

    micrometer_mm: float
    volts: float
    std_v: float | None = None
    n_samples: int | None = None


@dataclass
class CalibrationSession:
    """State of one calibration: identity, method, shim, readings and range choice."""

    probe_id: str = ""
    channel: str = ""
    operator: str = ""
    method: Method = "multimeter"
    shim_mm: float = DEFAULT_SHIM_MM
    readings: list[Reading] = field(default_factory=list)
    range_mm: tuple[float, float] | None = None
    drop: tuple[int, int] | None = None
    criteria: Criteria = field(default_factory=Criteria)
    notes: str = ""

    def points_of(self, readings: list[Reading]) -> list[CalPoint]:
        """Points of ``readings`` (raises :class:`CalibrationInputError` naming the point)."""
        return points_from_micrometer(
            [r.micrometer_mm for r in readings], [r.volts for r in readings],
            initial_gap_mm=self.shim_mm, method=self.method,
            std_v=[r.std_v for r in readings], n_samples=[r.n_samples for r in readings],
        )

    @property
    def points(self) -> list[CalPoint]:
        """Points of the readings so far (empty list if none)."""
        return self.points_of(self.readings) if self.readings else []

    def add(self, reading: Reading) -> CalPoint:
        """Append a reading after checking it against the previous ones; returns its point."""
        pts = self.points_of([*self.readings, reading])
        self.readings.append(reading)
        return pts[-1]

    def remove_last(self) -> None:
        """Drop the last reading (a mistyped entry)."""
        if self.readings:
            self.readings.pop()

    def result(self, previous: tuple[str, str, float] | None = None) -> CalibrationResult:
        """Fit and decision with the current range choice."""
        if len(self.readings) < 3:
            raise CalibrationInputError(
                f"{len(self.readings)} calibration point(s): at least 3 are needed for a line"
            )
        return calibrate(self.points, method=self.method, range_mm=self.range_mm,
                         drop=self.drop, criteria=self.criteria, previous=previous)

    def record(self, store: CalibrationStore) -> CalibrationRecord:
        """The record of this session, compared with the probe's last accepted one."""
        if not self.probe_id.strip():
            raise CalibrationInputError("probe id is empty: name the probe (serial or label)")
        result = self.result(store.previous_for(self.probe_id.strip()))
        return CalibrationRecord.from_result(
            result, probe_id=self.probe_id, channel=self.channel, operator=self.operator,
            shim_mm=self.shim_mm, notes=self.notes,
        )
