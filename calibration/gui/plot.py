"""The wizard's plot: volts against gap with the fitted line, and the residuals."""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtWidgets

from calibration.fit import CalibrationResult

__all__ = ["CalibrationPlot", "residual_limit"]

IN_COLOR = (31, 119, 180)
OUT_COLOR = (230, 120, 0)
LINE_COLOR = (214, 39, 40)


RESIDUAL_TITLE = "residual from the fit"


def residual_limit(result: CalibrationResult) -> tuple[float, float]:
    """The worst-residual acceptance limit of ``result``'s range: ``(mm of gap, ±mV)``.

    The limit is the one the decision applied (its ``worst_residual_mm``
    check, computed for this range by :mod:`calibration.fit`), turned into
    volts with the fitted gain.
    """
    limit_mm = next(c.limit for c in result.decision.checks if c.name == "worst_residual_mm")
    return limit_mm, limit_mm * result.fit.gain_v_per_mm * 1e3


class CalibrationPlot(QtWidgets.QWidget):
    """Volts vs gap with the fitted line, and the residuals below (mV)."""

    def __init__(self, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        self.main = pg.PlotWidget(background="w")
        self.resid = pg.PlotWidget(background="w")
        for w, ylabel in ((self.main, "voltage (V)"), (self.resid, "residual (mV)")):
            w.showGrid(x=True, y=True, alpha=0.3)
            w.setLabel("left", ylabel)
            w.setLabel("bottom", "gap (mm)")
            for side in ("left", "bottom"):
                w.getAxis(side).setTextPen("k")
                w.getAxis(side).enableAutoSIPrefix(False)  # mm stay mm, not "(x0.001)"
        self.resid.setXLink(self.main)
        self._title(RESIDUAL_TITLE)
        self.legend = self.main.addLegend(offset=(10, 10), labelTextColor="k")
        self.used = self.main.plot([], [], pen=None, symbol="o", symbolSize=8,
                                   symbolBrush=IN_COLOR, symbolPen="k", name="linear range")
        self.unused = self.main.plot([], [], pen=None, symbol="o", symbolSize=9,
                                     symbolBrush=None, symbolPen=pg.mkPen(OUT_COLOR, width=2),
                                     name="excluded")
        self.line = self.main.plot([], [], pen=pg.mkPen(LINE_COLOR, width=2), name="fit")
        self.resid_used = self.resid.plot([], [], pen=None, symbol="o", symbolSize=7,
                                          symbolBrush=IN_COLOR, symbolPen="k")
        self.resid_unused = self.resid.plot([], [], pen=None, symbol="o", symbolSize=8,
                                            symbolBrush=None,
                                            symbolPen=pg.mkPen(OUT_COLOR, width=2))
        self.resid.addItem(pg.InfiniteLine(pos=0, angle=0, pen=pg.mkPen("k", width=1)))
        self.resid_band = [
            pg.InfiniteLine(pos=0, angle=0, pen=pg.mkPen((120, 120, 120), style=QtCore.Qt.DashLine))
            for _ in range(2)
        ]
        for b in self.resid_band:
            self.resid.addItem(b)
        lay.addWidget(self.main, 3)
        lay.addWidget(self.resid, 2)

    def show_points(self, gaps: np.ndarray, volts: np.ndarray,
                    result: CalibrationResult | None) -> None:
        """Draw the points; with a result also the range, the line and the residuals."""
        if result is None:
            self.used.setData(gaps, volts)
            self.unused.setData([], [])
            self.line.setData([], [])
            self.resid_used.setData([], [])
            self.resid_unused.setData([], [])
            self._title(RESIDUAL_TITLE)
            return
        rng = result.range
        # the legend goes in the empty corner: top right when the volts fall with the gap
        corner = (1, 0) if result.fit.slope_v_per_mm < 0 else (0, 0)
        self.legend.anchor(itemPos=corner, parentPos=corner,
                           offset=(-10 if corner[0] else 10, 10))
        inside = np.zeros(gaps.size, dtype=bool)
        inside[rng.first : rng.last + 1] = True
        res_mv = np.array(result.residuals_all_v) * 1e3
        self.used.setData(gaps[inside], volts[inside])
        self.unused.setData(gaps[~inside], volts[~inside])
        x = np.array([min(gaps.min(), 0.0), gaps.max()])
        self.line.setData(x, result.fit.predict(x))
        self.resid_used.setData(gaps[inside], res_mv[inside])
        self.resid_unused.setData(gaps[~inside], res_mv[~inside])
        limit_mm, tol_mv = residual_limit(result)  # acceptance band
        self._title(f"{RESIDUAL_TITLE} — dashed: acceptance limit ±{tol_mv:.0f} mV "
                    f"= {limit_mm * 1e3:.1f} µm of gap for this range")
        for b, s in zip(self.resid_band, (1, -1), strict=True):
            b.setValue(s * tol_mv)
        span = max(np.max(np.abs(res_mv[inside])) * 1.5, tol_mv * 1.3, 5.0)
        self.resid.setYRange(-span, span)

    def _title(self, text: str) -> None:
        self.resid.setTitle(text, color="k", size="9pt")

    @property
    def residual_title(self) -> str:
        """The residual plot's title as shown (plain text)."""
        return self.resid.getPlotItem().titleLabel.text
