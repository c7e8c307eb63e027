"""The plot views: time traces, spectra, orbits, Bode, cascade, centerline.

Every view builds its curves once and, in :meth:`update_state`, only copies the
arrays of a :class:`rigdaq.live.LiveState` into them with ``setData``.
:meth:`clear_live` empties whatever shows the present (traces, spectra, orbits,
the phasor table, the speed marker) when the acquisition behind it stops; the
run's history (Bode curves, cascade, centerline) stays.
"""

from __future__ import annotations

import math

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtWidgets

from postproc.model import PLANES, PROBE_ROLES
from postproc.phase import runs_with_main, split_runs
from rigdaq.gui.style import (
    PLANE_COLOURS,
    ROLE_COLOURS,
    TACH_COLOUR,
    StickyRange,
    configure_pyqtgraph,
    pen,
    setup_plot,
)
from rigdaq.live import CASCADE_FLOOR_DB, CASCADE_ORDERS, LiveState

_EMPTY = np.zeros(0)


def _joined(values: np.ndarray, runs: list[np.ndarray]) -> np.ndarray:
    """``values`` of each run one after the other, a NaN between runs (a break in the line)."""
    if len(runs) == 1:
        return values[runs[0]]
    out = [values[runs[0]]]
    for run in runs[1:]:
        out += [np.array([np.nan]), values[run]]
    return np.concatenate(out)


def _faint(role: str) -> tuple[int, int, int, int]:
    """A role's colour at 30 % opacity: the secondary run of a curve along speed."""
    c = pg.mkColor(ROLE_COLOURS[role])
    return (c.red(), c.green(), c.blue(), 77)


class _LayoutView(QtWidgets.QWidget):
    """A view made of one pyqtgraph GraphicsLayoutWidget."""

    def __init__(self, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        configure_pyqtgraph()
        self.layout_widget = pg.GraphicsLayoutWidget()
        box = QtWidgets.QVBoxLayout(self)
        box.setContentsMargins(2, 2, 2, 2)
        box.addWidget(self.layout_widget)

    def update_state(self, state: LiveState) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    def clear_live(self) -> None:
        """Empty the live curves (the acquisition stopped); history views keep theirs."""


class TimeTraceView(_LayoutView):
    """Probe displacement and tach pulse train: sampled (newest) and triggered on the tach."""

    def __init__(self, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        lw = self.layout_widget
        self.sampled = setup_plot(
            lw.addPlot(row=0, col=0),
            title="Sampled — newest revolutions",
            y="displacement about mean (µm)",
            legend=True,
        )
        self.sampled.legend.setColumnCount(4)
        self.sampled_tach = setup_plot(
            lw.addPlot(row=1, col=0), x="time before now (ms)", y="tach pulse"
        )
        self.triggered = setup_plot(
            lw.addPlot(row=0, col=1),
            title="Triggered — two revolutions from a tach rising edge",
            y="displacement about mean (µm)",
        )
        self.triggered_tach = setup_plot(
            lw.addPlot(row=1, col=1), x="time after tach rising edge (ms)", y="tach pulse"
        )
        for top, bottom in ((self.sampled, self.sampled_tach), (self.triggered, self.triggered_tach)):
            bottom.setXLink(top)
            bottom.setMaximumHeight(150)
        lw.ci.layout.setRowStretchFactor(0, 3)
        lw.ci.layout.setRowStretchFactor(1, 1)
        self.sampled_curves = {
            r: self.sampled.plot(pen=pen(r), name=r) for r in PROBE_ROLES
        }
        self.triggered_curves = {r: self.triggered.plot(pen=pen(r)) for r in PROBE_ROLES}
        self.sampled_pulse = self.sampled_tach.plot(pen=pen(TACH_COLOUR))
        self.triggered_pulse = self.triggered_tach.plot(pen=pen(TACH_COLOUR))
        self._shown_trig: object = None
        self.ranges = {
            "sx": StickyRange(self.sampled, "x", margin=0.0),
            "sy": StickyRange(self.sampled, "y"),
            "tx": StickyRange(self.triggered, "x", margin=0.0),
            "ty": StickyRange(self.triggered, "y"),
            "sp": StickyRange(self.sampled_tach, "y", shrink=0.0),
            "tp": StickyRange(self.triggered_tach, "y", shrink=0.0),
        }

    def update_state(self, state: LiveState) -> None:
        for r, c in self.sampled_curves.items():
            if r in state.trace_um:
                c.setData(state.trace_t_ms, state.trace_um[r])
            else:
                c.setData(_EMPTY, _EMPTY)
        self.sampled_pulse.setData(state.trace_t_ms, state.trace_pulse)
        ext, rg = state.extents, self.ranges
        rg["sx"].update(ext.get("trace_t_ms"))
        rg["sy"].update(ext.get("trace_um"))
        rg["sp"].update(ext.get("pulse"))
        if state.trig_um is self._shown_trig:
            return
        self._shown_trig = state.trig_um
        rg["tx"].update(ext.get("trig_t_ms"))
        rg["ty"].update(ext.get("trig_um"))
        rg["tp"].update(ext.get("pulse"))
        for r, c in self.triggered_curves.items():
            if r in state.trig_um:
                c.setData(state.trig_t_ms, state.trig_um[r])
            else:
                c.setData(_EMPTY, _EMPTY)
        self.triggered_pulse.setData(state.trig_t_ms, state.trig_pulse)

    def clear_live(self) -> None:
        for c in (*self.sampled_curves.values(), *self.triggered_curves.values(),
                  self.sampled_pulse, self.triggered_pulse):
            c.setData(_EMPTY, _EMPTY)
        self._shown_trig = None


class SpectrumView(_LayoutView):
    """Amplitude spectra (0-pk µm vs Hz) of the four probes, with 1X/2X/… markers."""

    ORDERS = (0.5, 1.0, 2.0, 3.0, 6.0)

    def __init__(self, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        lw = self.layout_widget
        self.plots: dict[str, pg.PlotItem] = {}
        self.curves: dict[str, pg.PlotDataItem] = {}
        self.order_lines: dict[str, list[pg.InfiniteLine]] = {}
        for k, r in enumerate(PROBE_ROLES):
            p = setup_plot(
                lw.addPlot(row=k // 2, col=k % 2),
                title=f"{r} spectrum",
                x="frequency (Hz)",
                y="amplitude 0-pk (µm)",
            )
            self.plots[r] = p
            self.curves[r] = p.plot(pen=pen(r))
            # draw at most ~2 points per pixel, keeping each pixel's peak
            self.curves[r].setDownsampling(auto=True, method="peak")
            self.curves[r].setClipToView(True)
            lines = []
            for order in self.ORDERS:
                line = pg.InfiniteLine(
                    angle=90,
                    movable=False,
                    pen=pg.mkPen("#888", width=1, style=QtCore.Qt.PenStyle.DashLine),
                    label=f"{order:g}X",
                    labelOpts={"position": 0.95 - 0.07 * len(lines), "color": "#555"},
                )
                line.setVisible(False)
                p.addItem(line, ignoreBounds=True)
                lines.append(line)
            self.order_lines[r] = lines
        for p in list(self.plots.values())[1:]:
            p.setXLink(self.plots["FH"])
        # full spectrum of each plane (x + iy): backward whirl left of 0, forward right
        self.full_plots: dict[str, pg.PlotItem] = {}
        self.full_curves: dict[str, pg.PlotDataItem] = {}
        self.full_lines: dict[str, list[pg.InfiniteLine]] = {}
        for k, plane in enumerate(PLANES):
            p = setup_plot(lw.addPlot(row=2, col=k),
                           title=f"{plane} full spectrum (x + iy): ← backward | forward →",
                           x="frequency (Hz)", y="amplitude 0-pk (µm)")
            self.full_plots[plane] = p
            self.full_curves[plane] = p.plot(pen=pen(plane))
            self.full_curves[plane].setDownsampling(auto=True, method="peak")
            lines = []
            for sign in (-1.0, 1.0):
                line = pg.InfiniteLine(angle=90, movable=False, label="1X" if sign > 0 else "−1X",
                                       pen=pg.mkPen("#888", width=1,
                                                    style=QtCore.Qt.PenStyle.DashLine),
                                       labelOpts={"position": 0.95, "color": "#555"})
                line.setVisible(False)
                p.addItem(line, ignoreBounds=True)
                lines.append(line)
            p.addItem(pg.InfiniteLine(0.0, angle=90, movable=False, pen=pg.mkPen("#bbb")),
                      ignoreBounds=True)
            self.full_lines[plane] = lines

        self._span_hz = 0.0
        self._shown: object = None
        self._lines_at = math.nan
        self.y_ranges = [StickyRange(p, "y", shrink=0.3) for p in self.plots.values()]
        for p in self.plots.values():
            p.enableAutoRange(axis="x", enable=False)

    def update_state(self, state: LiveState) -> None:
        if state.spectrum_um is self._shown:
            return  # same analysis as the last frame (only the traces moved)
        self._shown = state.spectrum_um
        have_speed = math.isfinite(state.speed_hz)
        if have_speed:
            # show up to 6.5X (the turbine's 6X) — re-ranged only when it moved by 10 %
            span = min(6.5 * state.speed_hz, float(state.freq_hz[-1]) if state.freq_hz.size else 1.0)
            if abs(span - self._span_hz) > 0.1 * max(self._span_hz, 1.0):
                self._span_hz = span
                self.plots["FH"].setXRange(0.0, span, padding=0.02)
                for p in self.full_plots.values():
                    p.setXRange(-span / 2.6, span / 2.6, padding=0.02)   # ±2.5X
        for plane, c in self.full_curves.items():
            amp = state.full_spectrum_um.get(plane)
            if amp is not None:
                c.setData(state.full_freq_hz, amp)
            else:
                c.setData(_EMPTY, _EMPTY)
            for sign, line in zip((-1.0, 1.0), self.full_lines[plane], strict=True):
                line.setVisible(have_speed)
                if have_speed:
                    line.setValue(sign * state.speed_hz)
        lo_hi = state.extents.get("spectrum_um")
        if lo_hi is not None:
            for rg in self.y_ranges:
                rg.update((0.0, lo_hi[1]))
        for r, c in self.curves.items():
            if r in state.spectrum_um:
                c.setData(state.freq_hz, state.spectrum_um[r])
            else:
                c.setData(_EMPTY, _EMPTY)
            if state.speed_hz == self._lines_at:
                continue
            for order, line in zip(self.ORDERS, self.order_lines[r], strict=True):
                line.setVisible(have_speed)
                if have_speed:
                    line.setValue(order * state.speed_hz)
        if state.speed_hz != self._lines_at:
            self._lines_at = state.speed_hz

    def clear_live(self) -> None:
        for r, c in self.curves.items():
            c.setData(_EMPTY, _EMPTY)
            for line in self.order_lines[r]:
                line.setVisible(False)
        self._shown = None
        self._lines_at = math.nan


class OrbitView(_LayoutView):
    """Orbits per plane: sampled, and one triggered revolution with keyphasor and direction."""

    def __init__(self, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        lw = self.layout_widget
        self.sampled: dict[str, pg.PlotItem] = {}
        self.rev: dict[str, pg.PlotItem] = {}
        self.sampled_curves: dict[str, pg.PlotDataItem] = {}
        self.rev_curves: dict[str, pg.PlotDataItem] = {}
        self.avg_curves: dict[str, pg.PlotDataItem] = {}
        self.keyphasors: dict[str, pg.ScatterPlotItem] = {}
        self.arrows: dict[str, list[pg.ArrowItem]] = {}
        self.labels: dict[str, pg.TextItem] = {}
        self.ranges: dict[str, list[tuple[StickyRange, StickyRange]]] = {}
        self._shown: dict[str, object] = {}
        for col, plane in enumerate(PLANES):
            colour = PLANE_COLOURS[plane]
            hx, vy = PLANES[plane]
            s = setup_plot(
                lw.addPlot(row=0, col=col),
                title=f"<span style='color:{colour}'>{plane} orbit — sampled</span>",
                x=f"{hx}: X horizontal about mean (µm)",
                y=f"{vy}: Y vertical (µm)",
            )
            t = setup_plot(
                lw.addPlot(row=1, col=col),
                title=f"<span style='color:{colour}'>{plane} — triggered revolution</span>",
                x=f"{hx}: X horizontal (µm)",
                y=f"{vy}: Y vertical (µm)",
            )
            for p in (s, t):
                p.setAspectLocked(True)
            self.sampled[plane], self.rev[plane] = s, t
            self.sampled_curves[plane] = s.plot(pen=pen(colour, width=1.0))
            self.rev_curves[plane] = t.plot(pen=pg.mkPen(colour + "70", width=1.0))
            self.avg_curves[plane] = t.plot(pen=pen(colour, width=2.5))
            kp = pg.ScatterPlotItem(size=12, brush=pg.mkBrush("k"), pen=pg.mkPen("w", width=1))
            t.addItem(kp)
            self.keyphasors[plane] = kp
            arrows = []
            for _ in range(3):
                # with a tail, so the direction reads at a glance
                a = pg.ArrowItem(
                    angle=0, headLen=13, tipAngle=40, tailLen=12, tailWidth=3,
                    brush=pg.mkBrush("k"), pen=pg.mkPen("k"),
                )
                a.setVisible(False)
                t.addItem(a)
                arrows.append(a)
            self.arrows[plane] = arrows
            self.ranges[plane] = [
                (StickyRange(s, "x"), StickyRange(s, "y")),
                (StickyRange(t, "x"), StickyRange(t, "y")),
            ]
            label = pg.TextItem(color="k", anchor=(0, 0))
            label.setParentItem(t.vb)
            label.setPos(4, 2)
            self.labels[plane] = label

    def _clear_plane(self, plane: str) -> None:
        self._shown.pop(plane, None)
        self.sampled_curves[plane].setData(_EMPTY, _EMPTY)
        self.rev_curves[plane].setData(_EMPTY, _EMPTY)
        self.avg_curves[plane].setData(_EMPTY, _EMPTY)
        self.keyphasors[plane].setData([], [])
        for a in self.arrows[plane]:
            a.setVisible(False)
        self.labels[plane].setText("")

    def clear_live(self) -> None:
        for plane in PLANES:
            self._clear_plane(plane)

    def update_state(self, state: LiveState) -> None:
        for plane in PLANES:
            orb = state.orbits.get(plane)
            if orb is None:
                self._clear_plane(plane)
                continue
            ext = state.extents.get(f"orbit_{plane}")
            for rx_, ry_ in self.ranges[plane]:
                rx_.update(ext)
                ry_.update(ext)
            self.sampled_curves[plane].setData(orb.x_um, orb.y_um)
            if self._shown.get(plane) is orb.avg_x_um:
                continue  # the triggered revolution did not change (only the traces moved)
            self._shown[plane] = orb.avg_x_um
            self.rev_curves[plane].setData(orb.rev_x_um, orb.rev_y_um)
            self.avg_curves[plane].setData(orb.avg_x_um, orb.avg_y_um)
            kx, ky = orb.keyphasor_um
            if math.isfinite(kx) and math.isfinite(ky):
                self.keyphasors[plane].setData([kx], [ky])
            else:
                self.keyphasors[plane].setData([], [])
            for k, a in enumerate(self.arrows[plane]):
                if k < orb.arrows.shape[0]:
                    x, y, ang = orb.arrows[k]
                    # ArrowItem's angle 0 points its tip to the left (−x); the view's
                    # y axis points up, Qt's down, hence the sign.
                    a.setStyle(angle=180.0 - ang)
                    a.setPos(x, y)
                    a.setVisible(True)
                else:
                    a.setVisible(False)
            if math.isfinite(orb.major_um):
                whirl = "forward" if orb.forward else "backward"
                text = (
                    f"1X ellipse: major {orb.major_um:.1f} µm, minor {orb.minor_um:.1f} µm, "
                    f"{whirl}\n● tach edge; thick: mean of {orb.n_avg_revs} revs, thin: last rev"
                )
            else:
                text = "● = tach rising edge"
            self.labels[plane].setText(text)


class BodeView(QtWidgets.QWidget):
    """Live Bode: 1X amplitude and phase vs speed (krpm), plus the nX phasor table."""

    TABLE_ORDERS = (1.0, 2.0, 3.0, 6.0)

    def __init__(self, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        configure_pyqtgraph()
        self.layout_widget = pg.GraphicsLayoutWidget()
        lw = self.layout_widget
        self.amp = setup_plot(
            lw.addPlot(row=0, col=0),
            title="Bode — 1X response during the run",
            y="1X amplitude 0-pk (µm)",
            legend=True,
        )
        self.phase = setup_plot(
            lw.addPlot(row=1, col=0),
            x="speed (krpm)",
            y="1X phase vs imbalance (deg, − = lag)",
        )
        self.phase.setXLink(self.amp)
        self.phase.setYRange(-360, 45)  # display_unwrap: fastest point in (−360, 0], leads above 0
        # the main run (the coast-down) in full colour; the other run (the run-up
        # before the top speed) faint, as in the batch's Bode figures
        self.amp_curves = {r: self.amp.plot(pen=pen(r, width=2), name=r) for r in PROBE_ROLES}
        self.amp_faint = {r: self.amp.plot(pen=pen(_faint(r), width=1)) for r in PROBE_ROLES}
        self.phase_curves = {
            r: self.phase.plot(pen=None, symbol="o", symbolSize=3,
                               symbolBrush=ROLE_COLOURS[r], symbolPen=None)
            for r in PROBE_ROLES
        }
        self.phase_faint = {
            r: self.phase.plot(pen=None, symbol="o", symbolSize=3,
                               symbolBrush=_faint(r), symbolPen=None)
            for r in PROBE_ROLES
        }
        self.table = QtWidgets.QTableWidget(len(PROBE_ROLES), len(self.TABLE_ORDERS))
        self.table.setHorizontalHeaderLabels([f"{o:g}X  µm ∠deg" for o in self.TABLE_ORDERS])
        self.table.setVerticalHeaderLabels(list(PROBE_ROLES))
        self.table.setEditTriggers(QtWidgets.QAbstractItemView.EditTrigger.NoEditTriggers)
        self.table.horizontalHeader().setSectionResizeMode(
            QtWidgets.QHeaderView.ResizeMode.Stretch
        )
        self.table.setMaximumHeight(150)
        for i in range(len(PROBE_ROLES)):
            for j in range(len(self.TABLE_ORDERS)):
                self.table.setItem(i, j, QtWidgets.QTableWidgetItem("—"))
        box = QtWidgets.QVBoxLayout(self)
        box.setContentsMargins(2, 2, 2, 2)
        box.addWidget(lw, 1)
        caption = QtWidgets.QLabel("Live nX phasors (measured phase, 0 = tach rising edge)")
        box.addWidget(caption)
        box.addWidget(self.table)
        self._shown: object = None
        self.x_range = StickyRange(self.amp, "x", margin=0.03)
        self.y_range = StickyRange(self.amp, "y", margin=0.1)

    def update_state(self, state: LiveState) -> None:
        if state.phasors is self._shown:
            return  # same analysis as the last frame
        self._shown = state.phasors
        h = state.history
        self.x_range.update(h.extents.get("speed_krpm"))
        amp = h.extents.get("amp1x_um")
        if amp is not None:
            self.y_range.update((0.0, amp[1]))
        runs = runs_with_main(h.speed_krpm)
        main = next(p for p, is_main in runs if is_main)
        other = [p for p, is_main in runs if not is_main]
        for r in PROBE_ROLES:
            if r in h.amp1x_um:
                self.amp_curves[r].setData(h.speed_krpm[main], h.amp1x_um[r][main])
                self.phase_curves[r].setData(h.speed_krpm[main], h.phase1x_deg[r][main])
                if other:
                    self.amp_faint[r].setData(h.speed_krpm[other[0]], h.amp1x_um[r][other[0]])
                    self.phase_faint[r].setData(h.speed_krpm[other[0]],
                                                h.phase1x_deg[r][other[0]])
                else:
                    self.amp_faint[r].setData(_EMPTY, _EMPTY)
                    self.phase_faint[r].setData(_EMPTY, _EMPTY)
            else:
                for c in (self.amp_curves, self.amp_faint, self.phase_curves, self.phase_faint):
                    c[r].setData(_EMPTY, _EMPTY)
        for i, r in enumerate(PROBE_ROLES):
            ph = state.phasors.get(r, {})
            for j, order in enumerate(self.TABLE_ORDERS):
                if order in ph:
                    amp, deg = ph[order]
                    text = f"{amp:7.2f} ∠{deg:6.1f}°"
                else:
                    text = "—"
                self.table.item(i, j).setText(text)

    def clear_live(self) -> None:
        """Blank the live phasor table; the run's Bode curves stay."""
        for i in range(self.table.rowCount()):
            for j in range(self.table.columnCount()):
                self.table.item(i, j).setText("—")
        self._shown = None


class CascadeView(QtWidgets.QWidget):
    """Live cascade: spectra against speed (colour = µm) with order lines."""

    def __init__(self, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        configure_pyqtgraph()
        self.layout_widget = pg.GraphicsLayoutWidget()
        self.plot = setup_plot(
            self.layout_widget.addPlot(row=0, col=0),
            title="Cascade — spectra vs speed",
            x="frequency (Hz)",
            y="speed (krpm)",
        )
        self.image = pg.ImageItem(axisOrder="row-major")
        self.plot.addItem(self.image)
        cmap = pg.colormap.get("viridis")
        self.colorbar = pg.ColorBarItem(
            values=(CASCADE_FLOOR_DB, 30.0), colorMap=cmap,
            label="amplitude 0-pk (dB re 1 µm: 0 dB = 1 µm, −20 dB = 0.1 µm)",
            interactive=False,
        )
        self.colorbar.setImageItem(self.image, insert_in=self.plot)
        self.order_lines: list[pg.PlotDataItem] = []
        for _ in CASCADE_ORDERS:
            line = self.plot.plot(
                pen=pg.mkPen((255, 255, 255, 140), width=1, style=QtCore.Qt.PenStyle.DashLine)
            )
            self.order_lines.append(line)
        self.order_labels = [
            pg.TextItem(f"{o:g}X", color="w", anchor=(0, 1)) for o in CASCADE_ORDERS
        ]
        for t in self.order_labels:
            self.plot.addItem(t)
        self.speed_marker = pg.InfiniteLine(
            angle=0, movable=False, pen=pg.mkPen("#ff4040", width=1.5)
        )
        self.plot.addItem(self.speed_marker, ignoreBounds=True)
        self.role = QtWidgets.QComboBox()
        self.role.addItems(list(PROBE_ROLES))
        top = QtWidgets.QHBoxLayout()
        top.addWidget(QtWidgets.QLabel("Probe:"))
        top.addWidget(self.role)
        top.addStretch(1)
        self.rows_label = QtWidgets.QLabel("")
        top.addWidget(self.rows_label)
        box = QtWidgets.QVBoxLayout(self)
        box.setContentsMargins(2, 2, 2, 2)
        box.addLayout(top)
        box.addWidget(self.layout_widget, 1)
        self._last_key: tuple | None = None

    def update_state(self, state: LiveState) -> None:
        h = state.history
        role = self.role.currentText()
        img = h.cascade_db.get(role)
        if h.cascade_freq_hz.size:
            fmax = float(h.cascade_freq_hz[-1] + 0.5 * (h.cascade_freq_hz[1] - h.cascade_freq_hz[0]))
            smax = float(h.cascade_speed_krpm[-1] + 0.5 * h.cascade_step_krpm)
        else:
            fmax, smax = 1.0, 1.0
        key = (role, id(img))
        if img is not None and key != self._last_key:
            self._last_key = key
            self.image.setImage(img, autoLevels=False)
            self.image.setRect(QtCore.QRectF(0.0, 0.0, fmax, smax))
            self.colorbar.setLevels((CASCADE_FLOOR_DB, 30.0))
        for order, line, label in zip(CASCADE_ORDERS, self.order_lines, self.order_labels,
                                      strict=True):
            # f = n · speed: the line from (0, 0) to where it leaves the plot
            s_end = min(smax, fmax / order * 60.0 / 1000.0)
            line.setData([0.0, order * s_end * 1000.0 / 60.0], [0.0, s_end])
            label.setPos(order * s_end * 1000.0 / 60.0 * 0.92, s_end * 0.92)
        if math.isfinite(state.speed_krpm):
            self.speed_marker.setValue(state.speed_krpm)
            self.speed_marker.setVisible(True)
        else:
            self.speed_marker.setVisible(False)
        self.rows_label.setText(f"{h.cascade_rows} spectra, one per {h.cascade_step_krpm:g} krpm")

    def clear_live(self) -> None:
        """Hide the present-speed marker; the cascade (history) stays."""
        self.speed_marker.setVisible(False)


class CenterlineView(_LayoutView):
    """Live shaft average centerline: Y vs X per plane, and position vs speed."""

    def __init__(self, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        lw = self.layout_widget
        self.xy = setup_plot(
            lw.addPlot(row=0, col=0, rowspan=2),
            title="Shaft centerline (0 at the highest speed)",
            x="X horizontal (µm)",
            y="Y vertical (µm)",
            legend=True,
        )
        self.xy.setAspectLocked(True)
        self.xy_curves = {
            plane: self.xy.plot(pen=pen(plane, width=2.0), name=plane, symbol="o",
                                symbolSize=4, symbolBrush=PLANE_COLOURS[plane], symbolPen=None)
            for plane in PLANES
        }
        self.vs_speed = setup_plot(
            lw.addPlot(row=0, col=1),
            title="Average position vs speed (0 at the highest speed)",
            y="position (µm)",
            legend=True,
            legend_offset=(-5, -5),
        )
        self.vs_speed_curves = {
            r: self.vs_speed.plot(pen=pen(r), name=r) for r in PROBE_ROLES
        }
        self.speed_t = setup_plot(
            lw.addPlot(row=1, col=1), x="time (s)", y="speed (krpm)",
            title="Coast-down: speed vs time",
        )
        self.speed_curve = self.speed_t.plot(pen=pen(TACH_COLOUR, width=2))
        self._shown: object = None
        self.ranges = {
            "xy_x": StickyRange(self.xy, "x"),
            "xy_y": StickyRange(self.xy, "y"),
            "vs_x": StickyRange(self.vs_speed, "x", margin=0.03),
            "vs_y": StickyRange(self.vs_speed, "y"),
            "t_x": StickyRange(self.speed_t, "x", margin=0.03),
            "t_y": StickyRange(self.speed_t, "y"),
        }

    def update_state(self, state: LiveState) -> None:
        h = state.history
        if h is self._shown:
            return
        self._shown = h
        ext, rg = h.extents, self.ranges
        rg["xy_x"].update(ext.get("centerline_um"))
        rg["xy_y"].update(ext.get("centerline_um"))
        rg["vs_x"].update(ext.get("speed_krpm"))
        rg["vs_y"].update(ext.get("centerline_um"))
        rg["t_x"].update(ext.get("t_s"))
        rg["t_y"].update(ext.get("speed_krpm"))
        for plane, (rx, ry) in PLANES.items():
            if rx in h.centre_um and ry in h.centre_um:
                self.xy_curves[plane].setData(h.centerline_um[rx], h.centerline_um[ry])
            else:
                self.xy_curves[plane].setData(_EMPTY, _EMPTY)
        # each run (up to the top speed, and after it) its own curve, NaN-separated
        runs = split_runs(h.speed_krpm)
        for r, c in self.vs_speed_curves.items():
            if r in h.centre_um:
                c.setData(_joined(h.speed_krpm, runs), _joined(h.centerline_um[r], runs),
                          connect="finite")
            else:
                c.setData(_EMPTY, _EMPTY)
        self.speed_curve.setData(h.t_s, h.speed_krpm)
