"""The wizard's pages: setup, shim, readings, linear range, verdict, saved.

Each page edits the wizard's :class:`~calibration.session.CalibrationSession`
and redraws from it; the collaborators (record store, voltage source, hooks,
gain sink) are the wizard's attributes, given to it by whoever composes it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets

from calibration.gui.plot import CalibrationPlot, residual_limit
from calibration.points import CalibrationInputError, check_voltage
from calibration.session import Reading

if TYPE_CHECKING:  # pragma: no cover - typing only
    from calibration.gui.wizard import CalibrationWizard

__all__ = ["PointsPage", "RangePage", "ResultPage", "SavedPage", "SetupPage", "ShimPage"]


class SetupPage(QtWidgets.QWizardPage):
    """Probe, channel, operator and method."""

    def __init__(self, wiz: CalibrationWizard) -> None:
        super().__init__()
        self.wiz = wiz
        self.setTitle("Probe, channel and method")
        self.setSubTitle("Name the probe under test (serial or label), the DAQ channel it is "
                         "used on, and how the voltages are read.")
        form = QtWidgets.QFormLayout(self)
        self.probe = QtWidgets.QComboBox()
        self.probe.setEditable(True)
        self.probe.addItems(wiz.known_probes)
        self.probe.setCurrentText(wiz.session.probe_id)
        self.probe.lineEdit().setPlaceholderText("e.g. FH-0421")
        self.channel = QtWidgets.QComboBox()
        self.channel.addItems(wiz.channels)
        self.operator = QtWidgets.QLineEdit(wiz.session.operator)
        self.multimeter = QtWidgets.QRadioButton("Multimeter after the proximitor (typed in; "
                                                 "sees the full range up to the −24 V supply)")
        self.daq = QtWidgets.QRadioButton("DAQ through the amplifier (averaged live; same chain "
                                          "as the test, but blind above ±10 V)")
        self.multimeter.setChecked(True)
        if wiz.source is None:
            self.daq.setEnabled(False)
            self.daq.setToolTip("no DAQ voltage source was given to the wizard")
        else:
            self.daq.setText(self.daq.text() + f"\n    source: {wiz.source.describe()}")
        self.previous = QtWidgets.QLabel()
        self.previous.setWordWrap(True)
        form.addRow("Probe id", self.probe)
        form.addRow("Channel", self.channel)
        form.addRow("Operator", self.operator)
        form.addRow("Method", self.multimeter)
        form.addRow("", self.daq)
        form.addRow("Last calibration", self.previous)
        self.probe.currentTextChanged.connect(self._probe_changed)
        self._probe_changed(self.probe.currentText())

    def _probe_changed(self, text: str) -> None:
        rec = self.wiz.store_latest(text.strip())
        if rec is None:
            self.previous.setText("none accepted in " + str(self.wiz.store.folder))
        else:
            self.previous.setText(
                f"{rec.id}: {rec.gain_v_per_mm:.4f} V/mm, R² {rec.r2:.5f}, {rec.method}, "
                f"{rec.date[:10]}"
            )
        self.completeChanged.emit()

    def isComplete(self) -> bool:  # noqa: N802 - Qt API
        return bool(self.probe.currentText().strip())

    def validatePage(self) -> bool:  # noqa: N802 - Qt API
        s = self.wiz.session
        s.probe_id = self.probe.currentText().strip()
        s.channel = self.channel.currentText()
        s.operator = self.operator.text().strip()
        new_method = "daq" if self.daq.isChecked() else "multimeter"
        if new_method != s.method:
            s.readings.clear()
        s.method = new_method
        if self.wiz.on_channel is not None:
            self.wiz.on_channel(s.channel)
        return True


class ShimPage(QtWidgets.QWizardPage):
    """Initial gap from the shim."""

    def __init__(self, wiz: CalibrationWizard) -> None:
        super().__init__()
        self.wiz = wiz
        self.setTitle("Initial gap with a shim")
        self.setSubTitle("Bring the probe in with the micrometer until the shim is just trapped "
                         "between probe tip and rotor, then remove the shim. That gap is "
                         "point 1.")
        form = QtWidgets.QFormLayout(self)
        self.shim = QtWidgets.QDoubleSpinBox()
        self.shim.setDecimals(4)
        self.shim.setRange(0.0, 1.0)
        self.shim.setSingleStep(0.0127)
        self.shim.setSuffix(" mm")
        self.shim.setValue(wiz.session.shim_mm)
        self.inches = QtWidgets.QLabel()
        self.samples = QtWidgets.QSpinBox()
        self.samples.setRange(10, 1_000_000)
        self.samples.setValue(wiz.n_samples)
        self.samples.setSuffix(" samples")
        form.addRow("Shim thickness", self.shim)
        form.addRow("", self.inches)
        form.addRow("DAQ average over", self.samples)
        hint = QtWidgets.QLabel(
            "Absolute gap is not critical (the slope is), but it helps to find the "
            "near-contact and saturated points. The lab's shim is 0.0005 in = 0.0127 mm.")
        hint.setWordWrap(True)
        form.addRow(hint)
        self.shim.valueChanged.connect(self._inches)
        self._inches(self.shim.value())

    def _inches(self, mm: float) -> None:
        self.inches.setText(f"= {mm / 25.4:.5f} in")

    def initializePage(self) -> None:  # noqa: N802 - Qt API
        self.samples.setEnabled(self.wiz.session.method == "daq")

    def validatePage(self) -> bool:  # noqa: N802 - Qt API
        s = self.wiz.session
        if self.shim.value() != s.shim_mm:
            s.readings.clear()
        s.shim_mm = self.shim.value()
        self.wiz.n_samples = self.samples.value()
        if self.wiz.on_shim is not None:
            self.wiz.on_shim(s.shim_mm)
        return True


class PointsPage(QtWidgets.QWizardPage):
    """Enter each micrometer reading; the voltage is measured live or typed."""

    def __init__(self, wiz: CalibrationWizard) -> None:
        super().__init__()
        self.wiz = wiz
        self.setTitle("Readings")
        self.setSubTitle("Back the probe off step by step (a round micrometer reading is best). "
                         "At each stop enter the reading and record the voltage, until both "
                         "ends of the transducer's range are captured (DAQ: up to ±10 V).")
        outer = QtWidgets.QHBoxLayout(self)
        left = QtWidgets.QVBoxLayout()
        form = QtWidgets.QFormLayout()
        self.reading = QtWidgets.QDoubleSpinBox()
        self.reading.setDecimals(3)
        self.reading.setRange(-100.0, 100.0)
        self.reading.setSingleStep(0.005)
        self.reading.setSuffix(" mm")
        self.reading.setValue(5.0)
        self.volts = QtWidgets.QLineEdit()
        self.volts.setPlaceholderText("multimeter reading, V (e.g. -4.215)")
        self.live = QtWidgets.QLabel("—")
        self.live.setStyleSheet("font-family: monospace; font-size: 13pt;")
        form.addRow("Micrometer reading", self.reading)
        form.addRow("Voltage (typed)", self.volts)
        form.addRow("Voltage (DAQ, live)", self.live)
        left.addLayout(form)
        buttons = QtWidgets.QHBoxLayout()
        self.record = QtWidgets.QPushButton("Record point")
        self.record.setDefault(True)
        self.undo = QtWidgets.QPushButton("Remove last")
        buttons.addWidget(self.record)
        buttons.addWidget(self.undo)
        left.addLayout(buttons)
        self.error = QtWidgets.QLabel("")
        self.error.setWordWrap(True)
        self.error.setStyleSheet("color: #b00020;")
        left.addWidget(self.error)
        self.table = QtWidgets.QTableWidget(0, 5)
        self.table.setHorizontalHeaderLabels(["#", "reading mm", "gap mm", "volts", "σ mV (n)"])
        self.table.verticalHeader().setVisible(False)
        self.table.horizontalHeader().setSectionResizeMode(QtWidgets.QHeaderView.Stretch)
        left.addWidget(self.table, 1)
        self.fit_label = QtWidgets.QLabel("")
        self.fit_label.setWordWrap(True)
        left.addWidget(self.fit_label)
        outer.addLayout(left, 2)
        self.plot = CalibrationPlot()
        outer.addWidget(self.plot, 3)
        self.record.clicked.connect(self.record_point)
        self.undo.clicked.connect(self.remove_last)
        self.reading.editingFinished.connect(self._moved)
        self.timer = QtCore.QTimer(self)
        self.timer.setInterval(300)
        self.timer.timeout.connect(self.update_live)

    # live DAQ readout ---------------------------------------------------
    def initializePage(self) -> None:  # noqa: N802 - Qt API
        daq = self.wiz.session.method == "daq"
        self.volts.setEnabled(not daq)
        self.live.setEnabled(daq)
        if daq:
            self.timer.start()
            self.update_live()
        else:
            self.live.setText("(multimeter method: type the voltage)")
        self.refresh()

    def cleanupPage(self) -> None:  # noqa: N802 - Qt API
        self.timer.stop()

    def update_live(self) -> None:
        """Measure a block and show mean ± std (what will be recorded)."""
        if self.wiz.source is None:
            return
        try:
            mean, std, n = self.wiz.source.measure(self.wiz.n_samples)
        except Exception as exc:  # a source failure is shown, not raised into Qt
            self.live.setText(f"source error: {exc}")
            return
        clip = "  AT ±10 V LIMIT" if abs(mean) >= 9.95 else ""
        self.live.setText(f"{mean:+.4f} V  ± {std * 1e3:.1f} mV  (n={n}){clip}")

    def _moved(self) -> None:
        if self.wiz.on_reading is None:
            return
        try:
            self.wiz.on_reading(self.reading.value())
        except ValueError as exc:
            self.error.setText(str(exc))
            return
        if self.wiz.meter is not None and self.wiz.session.method == "multimeter":
            self.volts.setText(f"{self.wiz.meter():.3f}")

    # recording ---------------------------------------------------------
    def record_point(self) -> bool:
        """Record the current reading; returns False (and shows why) if refused."""
        s = self.wiz.session
        where = f"point {len(s.readings) + 1}"
        try:
            if self.wiz.on_reading is not None:
                self.wiz.on_reading(self.reading.value())
            if s.method == "daq":
                if self.wiz.source is None:
                    raise CalibrationInputError("no DAQ voltage source")
                mean, std, n = self.wiz.source.measure(self.wiz.n_samples)
                reading = Reading(self.reading.value(), mean, std, n)
            else:
                text = self.volts.text().strip().replace(",", ".")
                try:
                    v = float(text)
                except ValueError:
                    raise CalibrationInputError(
                        f"{where}: voltage {text!r} is not a number") from None
                check_voltage(v, "multimeter", where)
                reading = Reading(self.reading.value(), v)
            s.add(reading)
        except (CalibrationInputError, ValueError) as exc:
            self.error.setText(str(exc))
            return False
        self.error.setText("")
        self.volts.clear()
        if len(s.readings) >= 2:  # suggest the next round reading, same step
            step = s.readings[-1].micrometer_mm - s.readings[-2].micrometer_mm
            self.reading.setValue(s.readings[-1].micrometer_mm + step)
        self.refresh()
        return True

    def remove_last(self) -> None:
        self.wiz.session.remove_last()
        self.refresh()

    def refresh(self) -> None:
        """Table, plot and running fit from the session."""
        pts = self.wiz.session.points
        self.table.setRowCount(len(pts))
        for row, p in enumerate(pts):
            sd = "" if p.std_v is None else f"{p.std_v * 1e3:.1f} ({p.n_samples})"
            for col, text in enumerate((str(p.index), f"{p.micrometer_mm:.3f}",
                                        f"{p.gap_mm:.4f}", f"{p.volts:+.4f}", sd)):
                item = QtWidgets.QTableWidgetItem(text)
                item.setTextAlignment(QtCore.Qt.AlignRight | QtCore.Qt.AlignVCenter)
                self.table.setItem(row, col, item)
        if pts:
            self.table.scrollToBottom()
        result = self.wiz.current_result()
        g = np.array([p.gap_mm for p in pts])
        v = np.array([p.volts for p in pts])
        self.plot.show_points(g, v, result)
        if result is None:
            self.fit_label.setText(f"{len(pts)} point(s); the fit appears from 3 points.")
        else:
            f = result.fit
            self.fit_label.setText(
                f"auto range {result.range.gap_min_mm:.3f}–{result.range.gap_max_mm:.3f} mm: "
                f"slope {f.slope_v_per_mm:+.4f} V/mm, R² {f.r2:.6f}")
        self.completeChanged.emit()

    def isComplete(self) -> bool:  # noqa: N802 - Qt API
        return len(self.wiz.session.readings) >= 3

    def validatePage(self) -> bool:  # noqa: N802 - Qt API
        self.timer.stop()
        return True


class RangePage(QtWidgets.QWizardPage):
    """Accept the automatic linear range or choose one."""

    def __init__(self, wiz: CalibrationWizard) -> None:
        super().__init__()
        self.wiz = wiz
        self.setTitle("Linear range")
        self.setSubTitle("The automatic range leaves out the near-contact points below the line "
                         "and the saturated points at the top. Accept it or set your own.")
        outer = QtWidgets.QHBoxLayout(self)
        left = QtWidgets.QVBoxLayout()
        self.auto = QtWidgets.QRadioButton("Automatic")
        self.by_gap = QtWidgets.QRadioButton("Gap interval")
        self.by_drop = QtWidgets.QRadioButton("Drop points at the ends")
        self.auto.setChecked(True)
        self.gmin, self.gmax = QtWidgets.QDoubleSpinBox(), QtWidgets.QDoubleSpinBox()
        for w in (self.gmin, self.gmax):
            w.setDecimals(4)
            w.setRange(0.0, 50.0)
            w.setSingleStep(0.05)
            w.setSuffix(" mm")
        self.dfirst, self.dlast = QtWidgets.QSpinBox(), QtWidgets.QSpinBox()
        for w in (self.dfirst, self.dlast):
            w.setRange(0, 1000)
        left.addWidget(self.auto)
        left.addWidget(self.by_gap)
        row = QtWidgets.QHBoxLayout()
        row.addWidget(QtWidgets.QLabel("from"))
        row.addWidget(self.gmin)
        row.addWidget(QtWidgets.QLabel("to"))
        row.addWidget(self.gmax)
        left.addLayout(row)
        left.addWidget(self.by_drop)
        row2 = QtWidgets.QHBoxLayout()
        row2.addWidget(QtWidgets.QLabel("first"))
        row2.addWidget(self.dfirst)
        row2.addWidget(QtWidgets.QLabel("last"))
        row2.addWidget(self.dlast)
        left.addLayout(row2)
        self.summary = QtWidgets.QLabel("")
        self.summary.setWordWrap(True)
        self.summary.setTextInteractionFlags(QtCore.Qt.TextSelectableByMouse)
        left.addWidget(self.summary)
        self.error = QtWidgets.QLabel("")
        self.error.setWordWrap(True)
        self.error.setStyleSheet("color: #b00020;")
        left.addWidget(self.error)
        left.addStretch(1)
        outer.addLayout(left, 2)
        self.plot = CalibrationPlot()
        outer.addWidget(self.plot, 3)
        for w in (self.auto, self.by_gap, self.by_drop):
            w.toggled.connect(self.apply)
        for w in (self.gmin, self.gmax):
            w.valueChanged.connect(self.apply)
        for w in (self.dfirst, self.dlast):
            w.valueChanged.connect(self.apply)

    def initializePage(self) -> None:  # noqa: N802 - Qt API
        s = self.wiz.session
        s.range_mm, s.drop = None, None
        self.auto.setChecked(True)
        try:
            auto = s.result()
            for w in (self.gmin, self.gmax, self.dfirst, self.dlast):
                w.blockSignals(True)
            self.gmin.setValue(auto.range.gap_min_mm)
            self.gmax.setValue(auto.range.gap_max_mm)
            self.dfirst.setValue(auto.range.first)
            self.dlast.setValue(len(auto.points) - 1 - auto.range.last)
            for w in (self.gmin, self.gmax, self.dfirst, self.dlast):
                w.blockSignals(False)
        except CalibrationInputError:
            pass
        self.apply()

    def apply(self) -> None:
        """Set the session's range from the controls and redraw."""
        s = self.wiz.session
        s.range_mm = (self.gmin.value(), self.gmax.value()) if self.by_gap.isChecked() else None
        s.drop = (self.dfirst.value(), self.dlast.value()) if self.by_drop.isChecked() else None
        pts = s.points
        g = np.array([p.gap_mm for p in pts])
        v = np.array([p.volts for p in pts])
        try:
            result = s.result()
        except CalibrationInputError as exc:
            self.error.setText(str(exc))
            self.summary.setText("")
            self.plot.show_points(g, v, None)
            self._ok = False
            self.completeChanged.emit()
            return
        self.error.setText("")
        f, r = result.fit, result.range
        used = result.used_points
        limit_mm, tol_mv = residual_limit(result)
        self.summary.setText(
            f"<b>slope</b> {f.slope_v_per_mm:+.4f} V/mm (gain {f.gain_v_per_mm:.4f} V/mm)<br>"
            f"<b>intercept</b> {f.intercept_v:+.4f} V<br><b>R²</b> {f.r2:.6f}<br>"
            f"<b>range</b> {r.gap_min_mm:.4f}–{r.gap_max_mm:.4f} mm, points "
            f"{used[0].index}–{used[-1].index} of {len(pts)}<br>"
            f"<b>residuals</b> rms {f.rms_residual_v * 1e3:.1f} mV, worst "
            f"{f.worst_residual_v * 1e3:.1f} mV (limit {tol_mv:.0f} mV = "
            f"{limit_mm * 1e3:.1f} µm of gap for this range)<br><i>{r.rule}</i>")
        self.plot.show_points(g, v, result)
        self._ok = True
        self.completeChanged.emit()

    def isComplete(self) -> bool:  # noqa: N802 - Qt API
        return getattr(self, "_ok", False)


class ResultPage(QtWidgets.QWizardPage):
    """Pass/fail, the reason, the comparison with the last calibration."""

    def __init__(self, wiz: CalibrationWizard) -> None:
        super().__init__()
        self.wiz = wiz
        self.setTitle("Verdict")
        self.setSubTitle("Press Save to store the record (rejected calibrations are stored too, "
                         "marked rejected; their gain is never used).")
        outer = QtWidgets.QHBoxLayout(self)
        lay = QtWidgets.QVBoxLayout()
        outer.addLayout(lay, 2)
        self.plot = CalibrationPlot()
        outer.addWidget(self.plot, 3)
        self.verdict = QtWidgets.QLabel("")
        self.verdict.setAlignment(QtCore.Qt.AlignCenter)
        self.reason = QtWidgets.QLabel("")
        self.reason.setWordWrap(True)
        self.checks = QtWidgets.QListWidget()
        self.comparison = QtWidgets.QLabel("")
        self.comparison.setWordWrap(True)
        self.notes = QtWidgets.QLineEdit()
        self.notes.setPlaceholderText("notes (optional)")
        self.push = QtWidgets.QCheckBox("")
        self.push_label = QtWidgets.QLabel("")
        self.push_label.setWordWrap(True)
        self.checks.setMaximumHeight(150)
        self.checks.setWordWrap(True)
        lay.addWidget(self.verdict)
        lay.addWidget(self.reason)
        lay.addWidget(self.checks)
        lay.addWidget(self.comparison)
        lay.addStretch(1)
        lay.addWidget(self.notes)
        lay.addWidget(self.push)
        lay.addWidget(self.push_label)
        self.setButtonText(QtWidgets.QWizard.NextButton, "Save")

    def initializePage(self) -> None:  # noqa: N802 - Qt API
        s = self.wiz.session
        self.record = s.record(self.wiz.store)
        ok = self.record.accepted
        self.verdict.setText("ACCEPTED" if ok else "REJECTED")
        self.verdict.setStyleSheet(
            "font-size: 22pt; font-weight: bold; padding: 8px; color: white; background: "
            + ("#2e7d32;" if ok else "#c62828;"))
        self.reason.setWordWrap(True)
        self.reason.setText(
            f"Probe <b>{self.record.probe_id}</b> on {self.record.channel}, "
            f"{self.record.method}: gain <b>{self.record.gain_v_per_mm:.4f} V/mm</b>, "
            f"R² {self.record.r2:.6f}, range {self.record.range['gap_min_mm']:.3f}–"
            f"{self.record.range['gap_max_mm']:.3f} mm")
        result = self.wiz.current_result()
        pts = result.points if result is not None else ()
        self.plot.show_points(np.array([p.gap_mm for p in pts]),
                              np.array([p.volts for p in pts]), result)
        self.checks.clear()
        for c in self.record.checks:
            item = QtWidgets.QListWidgetItem(("✔ " if c["passed"] else "✘ ") + c["text"])
            item.setForeground(QtGui.QColor("#2e7d32" if c["passed"] else "#c62828"))
            self.checks.addItem(item)
        for note in self.record.reason.split("; note: ")[1:]:
            item = QtWidgets.QListWidgetItem("⚠ " + note)
            item.setForeground(QtGui.QColor("#b26a00"))
            self.checks.addItem(item)
        prev = self.record.previous
        self.comparison.setText("Previous calibration: " + (
            prev["text"] if prev else "none accepted for this probe"))
        if prev and prev.get("warning"):
            self.comparison.setStyleSheet("color: #b26a00; font-weight: bold;")
        else:
            self.comparison.setStyleSheet("")
        can_push = ok and self.wiz.pusher is not None and s.channel in self.wiz.channels
        self.push.setText(f"Also set this gain on channel {s.channel} in the acquisition "
                          "settings (rigdaq)")
        if self.wiz.pusher is None:
            self.push_label.setText("No acquisition settings were given to the wizard: the "
                                    "gain is stored in the calibration record only.")
        elif not ok:
            self.push_label.setText("A rejected calibration's gain is never pushed.")
        else:
            self.push_label.setText("")
        self.push.setEnabled(can_push)
        self.push.setChecked(can_push and self.wiz.push_default)

    def validatePage(self) -> bool:  # noqa: N802 - Qt API
        self.wiz.session.notes = self.notes.text().strip()
        rec = self.record if not self.wiz.session.notes else self.wiz.session.record(self.wiz.store)
        self.wiz.saved_path = self.wiz.store.save(rec)
        self.wiz.saved_record = self.wiz.store.load(self.wiz.saved_path)
        self.wiz.push_report = ""
        if self.push.isChecked() and self.push.isEnabled():
            try:
                self.wiz.push_report = self.wiz.pusher(self.wiz.saved_record,
                                                       self.wiz.session.channel)
            except Exception as exc:  # shown to the operator; the record is saved anyway
                self.wiz.push_report = f"could not update the acquisition settings: {exc}"
        return True


class SavedPage(QtWidgets.QWizardPage):
    """Where the record went."""

    def __init__(self, wiz: CalibrationWizard) -> None:
        super().__init__()
        self.wiz = wiz
        self.setTitle("Saved")
        lay = QtWidgets.QVBoxLayout(self)
        self.text = QtWidgets.QLabel("")
        self.text.setWordWrap(True)
        self.text.setTextInteractionFlags(QtCore.Qt.TextSelectableByMouse)
        lay.addWidget(self.text)
        lay.addStretch(1)

    def initializePage(self) -> None:  # noqa: N802 - Qt API
        rec = self.wiz.saved_record
        lines = [
            f"Record <b>{rec.id}</b> ({'accepted' if rec.accepted else 'rejected'}) saved to",
            f"<tt>{self.wiz.saved_path}</tt>",
            "",
            self.wiz.push_report or (
                "The acquisition settings were not changed; rigdaq reads accepted gains from "
                "this folder (probe id → latest accepted record)."),
        ]
        self.text.setText("<br>".join(lines))
