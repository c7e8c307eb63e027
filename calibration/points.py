"""Calibration points: from micrometer readings or gaps, typed or DAQ-measured volts.

A point is one stop of the procedure of calibration.md: the micrometer reading
(if the gap came from one), the gap in mm and the voltage.  Points measured by
the DAQ also keep the standard deviation of the block and its sample count.

Gaps from micrometer readings follow the calibration procedure (docs/calibration.md)::

    gap_1 = initial gap (the shim, default 0.0127 mm = 0.0005 in)
    gap_n = gap_(n-1) + |reading_n - reading_(n-1)|

so the readings may rise or fall as the gap opens (it depends on how the stage
is mounted) but must move in one direction: a repeated or reversed reading is
refused, naming the point.  Every check raises :class:`CalibrationInputError`
(a ``ValueError``) whose message names the point (and the CSV line) and why.

Units: the calibration works in the lab's units, mm and V, and every name
says so (``gap_mm``, ``volts``).
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Literal

__all__ = [
    "DAQ_LIMIT_MARGIN_V",
    "DAQ_RANGE_V",
    "DEFAULT_SHIM_MM",
    "MAX_GAP_MM",
    "MIN_STEP_MM",
    "MULTIMETER_MAX_V",
    "CalPoint",
    "CalibrationInputError",
    "Method",
    "PointsTable",
    "check_voltage",
    "points_from_gaps",
    "points_from_micrometer",
    "read_points_csv",
]

Method = Literal["multimeter", "daq"]
METHODS: tuple[str, ...] = ("multimeter", "daq")

DEFAULT_SHIM_MM = 0.0127
"""The lab's shim: 0.0005 in = 0.0127 mm."""

DAQ_RANGE_V = 10.0
"""Input range of the NI PCI-4472 (±10 V); the board clips there."""

DAQ_LIMIT_MARGIN_V = 0.05
"""A DAQ mean within this of ±10 V is "at the limit": part of its block clipped."""

MULTIMETER_MAX_V = 25.0
"""Largest plausible multimeter reading: the proximitor's supply is −24 V."""


MAX_GAP_MM = 100.0
"""Largest gap or micrometer reading (mm) accepted.  The probes are linear over
~0.1–2 mm and lab micrometer stages travel 25–50 mm; 100 mm is beyond any real
stop, so a larger number is a typing error (and would overflow the fit)."""


MIN_STEP_MM = 0.001
"""Smallest accepted step between points (mm): 1 µm, a fifth of the micrometer's 5 µm
vernier; a smaller step cannot be set on the stage and would blow up the fitted slope."""


def _num(value: float) -> str:
    """A number for messages: fixed-point when moderate, short scientific otherwise."""
    return f"{value:+.3f}" if abs(value) < 1e6 else f"{value:+.4g}"


class CalibrationInputError(ValueError):
    """Calibration input that cannot be used; the message names the point and the reason."""


@dataclass(frozen=True)
class CalPoint:
    """One calibration point.

    Parameters
    ----------
    index
        1-based point number in acquisition order.
    gap_mm
        Probe-to-rotor gap (mm).
    volts
        Voltage as read (V, with its sign).
    micrometer_mm
        Micrometer reading (mm) or ``None`` when the gap was given directly.
    std_v
        Standard deviation of the DAQ block (V), ``None`` for typed voltages.
    n_samples
        Samples averaged by the DAQ, ``None`` for typed voltages.
    line
        Line of the CSV file the point came from (``None`` otherwise).
    """

    index: int
    gap_mm: float
    volts: float
    micrometer_mm: float | None = None
    std_v: float | None = None
    n_samples: int | None = None
    line: int | None = None

    @property
    def label(self) -> str:
        """``"point 4"`` or ``"point 4 (line 5)"`` for messages."""
        return f"point {self.index}" + (f" (line {self.line})" if self.line is not None else "")

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form for records (``line`` omitted)."""
        d = asdict(self)
        d.pop("line")
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> CalPoint:
        """Inverse of :meth:`to_dict` (unknown keys ignored)."""
        return cls(
            index=int(data["index"]),
            gap_mm=float(data["gap_mm"]),
            volts=float(data["volts"]),
            micrometer_mm=None if data.get("micrometer_mm") is None else float(data["micrometer_mm"]),
            std_v=None if data.get("std_v") is None else float(data["std_v"]),
            n_samples=None if data.get("n_samples") is None else int(data["n_samples"]),
        )


def _label(i: int, lines: Sequence[int] | None) -> str:
    return f"point {i + 1}" + (f" (line {lines[i]})" if lines is not None else "")


def _finite(value: float, what: str, where: str) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise CalibrationInputError(f"{where}: {what} {value!r} is not a number") from None
    if not math.isfinite(value):
        raise CalibrationInputError(f"{where}: {what} is {value} (must be a finite number)")
    return value


def _check_mm(value: float, what: str, where: str) -> None:
    if abs(value) > MAX_GAP_MM:
        raise CalibrationInputError(
            f"{where}: {what} {_num(value)} mm is beyond {MAX_GAP_MM:g} mm (probes are linear "
            "over ~2 mm and micrometer stages travel 25-50 mm); check the entry"
        )


def check_voltage(volts: float, method: Method, where: str) -> float:
    """Check one voltage for the method; return it as float.

    DAQ means at the ±10 V input limit are refused (the board clipped, so the
    value is not the probe's); multimeter readings may exceed 10 V but not the
    proximitor's supply.
    """
    if method not in METHODS:
        raise CalibrationInputError(f"method {method!r} is not one of {METHODS}")
    v = _finite(volts, "voltage", where)
    if method == "daq" and abs(v) >= DAQ_RANGE_V - DAQ_LIMIT_MARGIN_V:
        raise CalibrationInputError(
            f"{where}: DAQ voltage {_num(v)} V is at the ±{DAQ_RANGE_V:g} V input limit "
            f"(|V| >= {DAQ_RANGE_V - DAQ_LIMIT_MARGIN_V:g} V): the board clipped and cannot "
            "see beyond it; stop the DAQ calibration here or read this point with a multimeter"
        )
    if method == "multimeter" and abs(v) > MULTIMETER_MAX_V:
        raise CalibrationInputError(
            f"{where}: multimeter voltage {_num(v)} V is beyond the proximitor's −24 V supply "
            f"(|V| <= {MULTIMETER_MAX_V:g} V); check the entry"
        )
    return v


def _check_volts(volts: Sequence[float], method: Method, lines: Sequence[int] | None) -> list[float]:
    return [check_voltage(v, method, _label(i, lines)) for i, v in enumerate(volts)]


def _extras(
    n: int, std_v: Sequence[float | None] | None, n_samples: Sequence[int | None] | None,
    lines: Sequence[int] | None,
) -> tuple[list[float | None], list[int | None]]:
    stds: list[float | None] = [None] * n
    counts: list[int | None] = [None] * n
    if std_v is not None:
        if len(std_v) != n:
            raise CalibrationInputError(f"std_v has {len(std_v)} values for {n} points")
        for i, s in enumerate(std_v):
            if s is not None:
                s = _finite(s, "std_v", _label(i, lines))
                if s < 0:
                    raise CalibrationInputError(f"{_label(i, lines)}: std_v {s} is negative")
                if s > DAQ_RANGE_V:
                    raise CalibrationInputError(
                        f"{_label(i, lines)}: std_v {_num(s)} V exceeds {DAQ_RANGE_V:g} V, "
                        f"impossible for samples inside the ±{DAQ_RANGE_V:g} V input range"
                    )
                stds[i] = s
    if n_samples is not None:
        if len(n_samples) != n:
            raise CalibrationInputError(f"n_samples has {len(n_samples)} values for {n} points")
        for i, c in enumerate(n_samples):
            if c is not None:
                c_f = _finite(c, "n_samples", _label(i, lines))
                if c_f < 1 or c_f != int(c_f):
                    raise CalibrationInputError(
                        f"{_label(i, lines)}: n_samples {c} must be a whole number >= 1"
                    )
                counts[i] = int(c_f)
    return stds, counts


def points_from_micrometer(
    readings_mm: Sequence[float],
    volts: Sequence[float],
    *,
    initial_gap_mm: float = DEFAULT_SHIM_MM,
    method: Method = "multimeter",
    std_v: Sequence[float | None] | None = None,
    n_samples: Sequence[int | None] | None = None,
    lines: Sequence[int] | None = None,
) -> list[CalPoint]:
    """Points from micrometer readings, the first one taken at the shim gap.

    Parameters
    ----------
    readings_mm
        Micrometer readings (mm) in acquisition order; strictly monotonic in
        either direction.
    volts
        Voltages (V), one per reading.
    initial_gap_mm
        Gap at the first reading (the shim thickness), >= 0.
    method
        ``"multimeter"`` (typed, up to the proximitor supply) or ``"daq"``
        (refused at the ±10 V input limit).
    std_v, n_samples
        DAQ block statistics per point (``None`` entries allowed).
    lines
        CSV line numbers of the points, used in messages.

    Examples
    --------
    >>> pts = points_from_micrometer([5.0, 4.9, 4.8], [0.4, 1.9, 3.0])
    >>> [round(p.gap_mm, 4) for p in pts]
    [0.0127, 0.1127, 0.2127]
    """
    n = len(readings_mm)
    if len(volts) != n:
        raise CalibrationInputError(f"{n} micrometer readings but {len(volts)} voltages")
    if n == 0:
        raise CalibrationInputError("no calibration points")
    g0 = _finite(initial_gap_mm, "initial gap (mm)", "initial gap")
    _check_mm(g0, "initial gap", _label(0, lines))
    if g0 < 0:
        raise CalibrationInputError(
            f"{_label(0, lines)}: initial gap {g0} mm is negative; the gap at the shim "
            "must be >= 0 (a 0.0005 in shim is 0.0127 mm)"
        )
    r = [_finite(x, "micrometer reading", _label(i, lines)) for i, x in enumerate(readings_mm)]
    for i, x in enumerate(r):
        _check_mm(x, "micrometer reading", _label(i, lines))
    v = _check_volts(volts, method, lines)
    stds, counts = _extras(n, std_v, n_samples, lines)
    direction = 0.0
    gaps = [g0]
    for i in range(1, n):
        d = r[i] - r[i - 1]
        if d == 0:
            raise CalibrationInputError(
                f"{_label(i, lines)}: micrometer reading {r[i]:g} mm repeats the previous "
                "reading; every step must move the probe"
            )
        if abs(d) < MIN_STEP_MM:
            raise CalibrationInputError(
                f"{_label(i, lines)}: micrometer reading {r[i]:g} mm moves {abs(d):.3g} mm from "
                f"the previous one; steps below {MIN_STEP_MM:g} mm cannot be set on the stage"
            )
        if direction == 0:
            direction = math.copysign(1.0, d)
        elif math.copysign(1.0, d) != direction:
            trend = "rising" if direction > 0 else "falling"
            raise CalibrationInputError(
                f"{_label(i, lines)}: micrometer reading {r[i]:g} mm reverses direction "
                f"(readings were {trend}, previous {r[i - 1]:g} mm); readings must move "
                "monotonically in one direction as the gap opens"
            )
        gaps.append(gaps[-1] + abs(d))
    return [
        CalPoint(i + 1, gaps[i], v[i], r[i], stds[i], counts[i], None if lines is None else lines[i])
        for i in range(n)
    ]


def points_from_gaps(
    gaps_mm: Sequence[float],
    volts: Sequence[float],
    *,
    method: Method = "multimeter",
    std_v: Sequence[float | None] | None = None,
    n_samples: Sequence[int | None] | None = None,
    lines: Sequence[int] | None = None,
) -> list[CalPoint]:
    """Points from gaps given directly (mm, >= 0, strictly increasing).

    Examples
    --------
    >>> [p.volts for p in points_from_gaps([0.1, 0.2], [1.0, 2.1])]
    [1.0, 2.1]
    """
    n = len(gaps_mm)
    if len(volts) != n:
        raise CalibrationInputError(f"{n} gaps but {len(volts)} voltages")
    if n == 0:
        raise CalibrationInputError("no calibration points")
    g = [_finite(x, "gap", _label(i, lines)) for i, x in enumerate(gaps_mm)]
    for i, gi in enumerate(g):
        _check_mm(gi, "gap", _label(i, lines))
        if gi < 0:
            raise CalibrationInputError(
                f"{_label(i, lines)}: gap {gi:g} mm is negative; a gap must be >= 0"
            )
        if i and gi <= g[i - 1]:
            what = "repeats" if gi == g[i - 1] else "is smaller than"
            raise CalibrationInputError(
                f"{_label(i, lines)}: gap {gi:g} mm {what} the previous gap {g[i - 1]:g} mm; "
                "gaps must increase from point to point"
            )
        if i and gi - g[i - 1] < MIN_STEP_MM:
            raise CalibrationInputError(
                f"{_label(i, lines)}: gap {gi:g} mm is only {gi - g[i - 1]:.3g} mm above the "
                f"previous gap; steps below {MIN_STEP_MM:g} mm cannot be set on the stage"
            )
    v = _check_volts(volts, method, lines)
    stds, counts = _extras(n, std_v, n_samples, lines)
    return [
        CalPoint(i + 1, g[i], v[i], None, stds[i], counts[i], None if lines is None else lines[i])
        for i in range(n)
    ]


@dataclass(frozen=True)
class PointsTable:
    """Points read from a CSV file, with where they came from."""

    points: list[CalPoint]
    source: str
    gap_column: str  # "gap_mm" or "micrometer_mm"


def read_points_csv(
    path: str | Path | io.TextIOBase,
    *,
    initial_gap_mm: float = DEFAULT_SHIM_MM,
    method: Method = "multimeter",
) -> PointsTable:
    """Read a points CSV: header ``gap_mm,volts`` or ``micrometer_mm,volts``.

    Optional columns ``std_v`` and ``n_samples`` (DAQ statistics) are kept.
    Blank lines and lines starting with ``#`` are skipped.  Errors name the
    file, the line and the field.
    """
    if isinstance(path, (str, Path)):
        name = str(path)
        try:
            text = Path(path).read_text(encoding="utf-8-sig")
        except OSError as exc:
            raise CalibrationInputError(f"{name}: cannot read ({exc.strerror})") from None
    else:
        name = getattr(path, "name", "<stream>")
        text = path.read()
    rows = [
        (no, row)
        for no, row in enumerate(csv.reader(io.StringIO(text)), start=1)
        if row and any(c.strip() for c in row) and not row[0].lstrip().startswith("#")
    ]
    if not rows:
        raise CalibrationInputError(f"{name}: no header; expected 'gap_mm,volts' or 'micrometer_mm,volts'")
    header_line, header = rows[0]
    cols = [c.strip().lower() for c in header]
    if "volts" not in cols or not ({"gap_mm", "micrometer_mm"} & set(cols)):
        raise CalibrationInputError(
            f"{name} line {header_line}: header {header!r} must name the columns "
            "'gap_mm,volts' or 'micrometer_mm,volts' (optional: std_v, n_samples)"
        )
    if "gap_mm" in cols and "micrometer_mm" in cols:
        raise CalibrationInputError(
            f"{name} line {header_line}: give either gap_mm or micrometer_mm, not both"
        )
    gap_col = "gap_mm" if "gap_mm" in cols else "micrometer_mm"
    idx = {c: cols.index(c) for c in (gap_col, "volts", "std_v", "n_samples") if c in cols}
    values: dict[str, list[Any]] = {c: [] for c in idx}
    lines: list[int] = []
    for no, row in rows[1:]:
        if len(row) < len(cols):
            raise CalibrationInputError(
                f"{name} line {no} (point {len(lines) + 1}): {len(row)} fields, "
                f"the header has {len(cols)}"
            )
        for c, j in idx.items():
            cell = row[j].strip()
            where = f"{name} line {no} (point {len(lines) + 1})"
            if c in ("std_v", "n_samples") and cell == "":
                values[c].append(None)
                continue
            try:
                x = float(cell)
            except ValueError:
                raise CalibrationInputError(f"{where}: {c} {cell!r} is not a number") from None
            if not math.isfinite(x):
                raise CalibrationInputError(f"{where}: {c} is {cell!r} (must be a finite number)")
            values[c].append(x)
        lines.append(no)
    if not lines:
        raise CalibrationInputError(f"{name}: header only, no calibration points")

    def with_file(exc: CalibrationInputError) -> CalibrationInputError:
        return CalibrationInputError(f"{name}: {exc}")

    try:
        if gap_col == "gap_mm":
            pts = points_from_gaps(
                values["gap_mm"], values["volts"], method=method,
                std_v=values.get("std_v"), n_samples=values.get("n_samples"), lines=lines,
            )
        else:
            pts = points_from_micrometer(
                values["micrometer_mm"], values["volts"], initial_gap_mm=initial_gap_mm,
                method=method, std_v=values.get("std_v"), n_samples=values.get("n_samples"),
                lines=lines,
            )
    except CalibrationInputError as exc:
        raise with_file(exc) from None
    return PointsTable(pts, name, gap_col)
