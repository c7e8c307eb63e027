"""Colours, plot defaults and the wrapped label shared by every view.

Front/Rear colour coding is the same everywhere: Front probes are blue (FH dark,
FV light), Rear probes are red/orange (RH dark red, RV orange); a plane's own
colour is the darker one of its pair.
"""

from __future__ import annotations

import math

import pyqtgraph as pg
from PySide6 import QtCore, QtGui, QtWidgets

ROLE_COLOURS: dict[str, str] = {
    "FH": "#0b4f9c",
    "FV": "#3a9ad9",
    "RH": "#b2182b",
    "RV": "#f08020",
}
PLANE_COLOURS: dict[str, str] = {"Front": "#0b4f9c", "Rear": "#b2182b"}
ROLE_LABELS: dict[str, str] = {
    "FH": "Front horizontal (FH, X)",
    "FV": "Front vertical (FV, Y)",
    "RH": "Rear horizontal (RH, X)",
    "RV": "Rear vertical (RV, Y)",
}
TACH_COLOUR = "#404040"
OK_COLOUR = "#2e9d3a"
WARN_COLOUR = "#e0a000"
ALARM_COLOUR = "#d0202a"
IDLE_COLOUR = "#9a9a9a"

_configured = False


def configure_pyqtgraph() -> None:
    """White background, black text, no antialiasing (speed); idempotent."""
    global _configured
    if not _configured:
        pg.setConfigOptions(background="w", foreground="k", antialias=False)
        _configured = True


def pen(role_or_colour: str, width: float = 1.0, **kwargs) -> object:
    """A cosmetic pen in a role's colour; 1 px by default (Qt draws 1-px lines fastest)."""
    colour = ROLE_COLOURS.get(role_or_colour, PLANE_COLOURS.get(role_or_colour, role_or_colour))
    return pg.mkPen(colour, width=width, **kwargs)


def setup_plot(
    plot: pg.PlotItem,
    *,
    title: str = "",
    x: str = "",
    y: str = "",
    legend: bool = False,
    legend_offset: tuple[float, float] = (-5, 5),
) -> pg.PlotItem:
    """Label a plot (units in the label text, never pyqtgraph's SI prefixes).

    ``legend_offset``: pyqtgraph's anchor convention, (−, +) = top right,
    (−, −) = bottom right, (+, +) = top left.
    """
    if title:
        plot.setTitle(title, size="11pt")
    font_style = {"font-size": "10pt"}
    if x:
        plot.setLabel("bottom", x, **font_style)
    if y:
        plot.setLabel("left", y, **font_style)
    plot.showGrid(x=True, y=True, alpha=0.25)
    for name in ("bottom", "left"):
        plot.getAxis(name).enableAutoSIPrefix(False)
    if legend:
        plot.addLegend(
            offset=legend_offset, labelTextSize="9pt", brush=pg.mkBrush(255, 255, 255, 200),
            pen=pg.mkPen("#bbb"),
        )
    return plot


def light_style(colour: str) -> str:
    """Style sheet of a round indicator light."""
    return (
        f"background-color: {colour}; border: 1px solid #555; border-radius: 8px;"
        "min-width: 16px; max-width: 16px; min-height: 16px; max-height: 16px;"
    )


class StickyRange:
    """An axis range that follows the data with hysteresis.

    pyqtgraph's auto-range re-lays out the axis (ticks, labels) on every frame
    whose data extent changed — most of the cost of a frame.  This range only
    moves when the data leave it, or shrink below ``shrink`` of it, and then
    adds ``margin`` on each side.  The extents come ready-made in the
    LiveState, so nothing is scanned here.
    """

    def __init__(
        self, plot: pg.PlotItem, axis: str, *, margin: float = 0.08, shrink: float = 0.4
    ) -> None:
        if axis not in ("x", "y"):
            raise ValueError(f"axis must be 'x' or 'y', got {axis!r}")
        self.plot, self.axis, self.margin, self.shrink = plot, axis, margin, shrink
        self.lo: float | None = None
        self.hi: float | None = None
        plot.enableAutoRange(axis=axis, enable=False)

    def update(self, extent: tuple[float, float] | None) -> bool:
        """Follow ``(lo, hi)``; returns True when the axis range was changed."""
        if extent is None:
            return False
        lo, hi = extent
        if not (math.isfinite(lo) and math.isfinite(hi)):
            return False
        span = hi - lo
        if span <= 0:
            span = abs(hi) if hi else 1.0
            lo, hi = lo - 0.5 * span, hi + 0.5 * span
            span = hi - lo
        if self.lo is not None and self.hi is not None:
            inside = self.lo <= lo and hi <= self.hi
            if inside and span >= self.shrink * (self.hi - self.lo):
                return False
        m = self.margin * span
        self.lo, self.hi = lo - m, hi + m
        if self.axis == "x":
            self.plot.setXRange(self.lo, self.hi, padding=0)
        else:
            self.plot.setYRange(self.lo, self.hi, padding=0)
        return True


class WrappedLabel(QtWidgets.QLabel):
    """A word-wrapped label that always gets the height its text needs.

    Layouts ask a wrapped label for its height at one width and may then
    give it another (a form layout inside a scroll area whose scroll bar comes
    and goes, or a row added below it): the label is left a line or two short
    and the next row is painted over its text.  So the label does not take
    part in height-for-width layout at all: it holds its minimum height at
    ``heightForWidth(width)`` after every text change and (from the event loop,
    once the layout pass is over) every resize; layouts respect a minimum height.
    """

    def __init__(self, text: str = "") -> None:
        super().__init__(text)
        self.setWordWrap(True)
        self._fit()

    def setText(self, text: str) -> None:  # noqa: N802 - Qt API
        super().setText(text)
        self._fit()

    def resizeEvent(self, event: QtGui.QResizeEvent) -> None:  # noqa: N802 - Qt API
        super().resizeEvent(event)
        # not now: a size change requested while the layout is being applied is lost
        QtCore.QTimer.singleShot(0, self, self._fit)

    def _fit(self) -> None:
        policy = self.sizePolicy()
        if policy.hasHeightForWidth():  # QLabel turns it on again with every text
            policy.setHeightForWidth(False)
            self.setSizePolicy(policy)
        need = self.heightForWidth(self.width()) if self.text() else 0
        if need >= 0 and need != self.minimumHeight():
            self.setMinimumHeight(need)
