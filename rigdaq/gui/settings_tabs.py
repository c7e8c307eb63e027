"""The settings tabs of the old VI: DAQ, Amplifier, Probes, Tachometer, Checklist, Test info.

The tabs are views over one :class:`rigdaq.settings.AppSettings` (edited in
place).  A :class:`SettingsController` applies every edit to a *copy* first and
asks :meth:`AppSettings.validate` about it; an edit that makes the settings
invalid is refused — the control snaps back to the last valid value and shows
the validator's message in red at the control.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import pyqtgraph as pg
from PySide6 import QtCore, QtWidgets

from postproc.model import PROBE_ROLES
from rigdaq.gui.style import (
    ALARM_COLOUR,
    OK_COLOUR,
    ROLE_COLOURS,
    TACH_COLOUR,
    WARN_COLOUR,
    StickyRange,
    WrappedLabel,
    configure_pyqtgraph,
    pen,
    setup_plot,
)
from rigdaq.live import LiveState
from rigdaq.settings import AI_LINES, METADATA_TEXT_LIMITS, AppSettings, pci4472_coerced_rate

Setter = Callable[[AppSettings, Any], None]


class SettingsController(QtCore.QObject):
    """Validated edits of an :class:`AppSettings` (shared with the window and the app)."""

    changed = QtCore.Signal(str)  # dotted field path of the accepted edit

    def __init__(self, settings: AppSettings, parent: QtCore.QObject | None = None) -> None:
        super().__init__(parent)
        self.settings = settings

    def try_set(self, path: str, setter: Setter, value: Any) -> list[str]:
        """Apply ``setter(settings, value)`` if the result validates for ``path``.

        Returns the problems (empty = accepted).  Problems elsewhere in the
        settings that the edit did not cause do not block it.
        """
        before = {f for f, _ in self.settings.validate()}
        trial = self.settings.copy()
        try:
            setter(trial, value)
        except (ValueError, TypeError) as exc:
            return [str(exc)]
        group = path.split(".")[0] + "."
        problems = [
            m
            for f, m in trial.validate()
            if f not in before and (f == path or f.startswith(path + ".") or f.startswith(group))
        ]
        if problems:
            return problems
        setter(self.settings, value)
        self.changed.emit(path)
        return []


class FieldError(WrappedLabel):
    """Red message under a control; empty when the last edit was accepted."""

    def __init__(self) -> None:
        super().__init__("")
        self.setStyleSheet(f"color: {ALARM_COLOUR};")
        self.setVisible(False)

    def show_problems(self, problems: list[str]) -> None:
        self.setText("Refused: " + "; ".join(problems) if problems else "")
        self.setVisible(bool(problems))


class NumberField(QtWidgets.QWidget):
    """A spin box bound to one settings field, refusing invalid values with a message.

    ``scale`` converts the model's SI value to the displayed unit
    (e.g. 1e-3 for V/m → V/mm is ``scale=1e-3``).
    """

    def __init__(
        self,
        controller: SettingsController,
        path: str,
        getter: Callable[[AppSettings], float],
        setter: Setter,
        *,
        suffix: str = "",
        decimals: int = 3,
        scale: float = 1.0,
        step: float = 1.0,
        minimum: float = -1e9,
        maximum: float = 1e9,
    ) -> None:
        super().__init__()
        self.controller, self.path = controller, path
        self._getter, self._setter, self._scale = getter, setter, scale
        self._last: list[str] = []
        self.spin = QtWidgets.QDoubleSpinBox()
        self.spin.setKeyboardTracking(False)
        self.spin.setDecimals(decimals)
        self.spin.setRange(minimum, maximum)
        self.spin.setSingleStep(step)
        if suffix:
            self.spin.setSuffix(" " + suffix)
        self.error = FieldError()
        box = QtWidgets.QVBoxLayout(self)
        box.setContentsMargins(0, 0, 0, 0)
        box.setSpacing(1)
        box.addWidget(self.spin)
        box.addWidget(self.error)
        self.refresh()
        self.spin.valueChanged.connect(self._edited)

    def refresh(self) -> None:
        """Show the model's value (without triggering an edit)."""
        self.spin.blockSignals(True)
        self.spin.setValue(self._getter(self.controller.settings) * self._scale)
        self.spin.blockSignals(False)

    def set_value(self, shown: float) -> list[str]:
        """Programmatic edit in displayed units (as if typed); returns the problems."""
        self.spin.setValue(shown)
        return self._last

    def _edited(self, shown: float) -> None:
        value = shown / self._scale
        problems = self.controller.try_set(self.path, self._setter, value)
        self._last = problems
        self.error.show_problems(problems)
        self.spin.setStyleSheet(f"border: 2px solid {ALARM_COLOUR};" if problems else "")
        if problems:
            self.refresh()


class TextField(QtWidgets.QWidget):
    """A line edit bound to one text field of the settings, refusing invalid text with a message.

    Several ``TextField`` widgets may show the same field (the Saving panel and
    the Test info tab both show the test id): each shows the model's text again
    after any accepted edit.
    """

    def __init__(
        self,
        controller: SettingsController,
        path: str,
        getter: Callable[[AppSettings], str],
        setter: Setter,
        *,
        placeholder: str = "",
        max_length: int | None = None,
    ) -> None:
        super().__init__()
        self.controller, self.path = controller, path
        self._getter, self._setter = getter, setter
        self._last: list[str] = []
        self.edit = QtWidgets.QLineEdit()
        self.edit.setPlaceholderText(placeholder)
        if max_length is not None:
            self.edit.setToolTip(f"at most {max_length} printable characters")
        self.error = FieldError()
        box = QtWidgets.QVBoxLayout(self)
        box.setContentsMargins(0, 0, 0, 0)
        box.setSpacing(1)
        box.addWidget(self.edit)
        box.addWidget(self.error)
        self.refresh()
        self.edit.editingFinished.connect(lambda: self.set_text(self.edit.text()))
        controller.changed.connect(self._changed)

    def refresh(self) -> None:
        """Show the model's text."""
        text = self._getter(self.controller.settings)
        if self.edit.text() != text:
            self.edit.setText(text)

    def set_text(self, text: str) -> list[str]:
        """Edit as if typed (surrounding blanks dropped); returns the problems."""
        value = text.strip()
        if value == self._getter(self.controller.settings):
            problems: list[str] = []
        else:
            problems = self.controller.try_set(self.path, self._setter, value)
        self._last = problems
        self.error.show_problems(problems)
        self.edit.setStyleSheet(f"border: 2px solid {ALARM_COLOUR};" if problems else "")
        if problems:
            self.refresh()
        return problems

    def _changed(self, path: str) -> None:
        if path == self.path:
            self.refresh()


def metadata_field(controller: SettingsController, key: str, **kw: Any) -> TextField:
    """A :class:`TextField` for the text field ``key`` of the recording metadata."""
    return TextField(
        controller, f"metadata.{key}", lambda s: str(getattr(s.metadata, key)),
        lambda s, v: setattr(s, "metadata", dataclasses.replace(s.metadata, **{key: v})),
        max_length=METADATA_TEXT_LIMITS.get(key), **kw,
    )


def _set_attr(obj_getter: Callable[[AppSettings], Any], name: str) -> Setter:
    def setter(s: AppSettings, v: Any) -> None:
        setattr(obj_getter(s), name, v)

    return setter


def _set_tach(name: str) -> Setter:
    def setter(s: AppSettings, v: Any) -> None:
        s.tach = dataclasses.replace(s.tach, **{name: float(v)})

    return setter


def _set_probe_gain(name: str) -> Setter:
    """A typed probe gain: it no longer comes from a calibration record, so the id is cleared."""
    def setter(s: AppSettings, v: Any) -> None:
        ch = s.channel(name)
        ch.probe_gain_v_per_m = v
        ch.calibration_id = ""

    return setter


def _grid_header(grid: QtWidgets.QGridLayout, labels: list[str]) -> None:
    for j, text in enumerate(labels):
        lab = QtWidgets.QLabel(f"<b>{text}</b>")
        grid.addWidget(lab, 0, j)


class DaqTab(QtWidgets.QWidget):
    """Device, sample rate (with the rate the board will make), block, buffer, lines."""

    def __init__(self, controller: SettingsController, backend_text: str) -> None:
        super().__init__()
        self.controller = controller
        s = controller.settings
        form = QtWidgets.QFormLayout(self)
        form.setFieldGrowthPolicy(QtWidgets.QFormLayout.FieldGrowthPolicy.FieldsStayAtSizeHint)
        self.backend = QtWidgets.QLabel(f"<b>{backend_text}</b>")
        form.addRow("Backend in use:", self.backend)
        self.device = QtWidgets.QLineEdit(s.daq.device)
        self.device_error = FieldError()
        self.device.editingFinished.connect(self._device_edited)
        form.addRow("NI device:", self.device)
        form.addRow("", self.device_error)
        self.rate = NumberField(
            controller, "daq.rate_hz", lambda s: s.daq.rate_hz,
            _set_attr(lambda s: s.daq, "rate_hz"), suffix="Hz", decimals=1, step=1000.0,
        )
        form.addRow("Sample rate (per channel):", self.rate)
        self.coerced = QtWidgets.QLabel("")
        form.addRow("Board will sample at:", self.coerced)
        self.block = NumberField(
            controller, "daq.block_s", lambda s: s.daq.block_s,
            _set_attr(lambda s: s.daq, "block_s"), suffix="s", decimals=3, step=0.01,
        )
        form.addRow("Block per read:", self.block)
        self.block_samples = QtWidgets.QLabel("")
        form.addRow("Samples per block:", self.block_samples)
        self.buffer = NumberField(
            controller, "daq.buffer_s", lambda s: s.daq.buffer_s,
            _set_attr(lambda s: s.daq, "buffer_s"), suffix="s", decimals=1,
        )
        form.addRow("Driver input buffer:", self.buffer)
        lines = QtWidgets.QHBoxLayout()
        self.line_boxes: dict[str, QtWidgets.QCheckBox] = {}
        for line in AI_LINES:
            ch = s.channel(line)
            cb = QtWidgets.QCheckBox(f"{line} {ch.name}")
            cb.setChecked(line in s.daq.channels)
            cb.toggled.connect(lambda on, ln=line: self._line_toggled(ln, on))
            self.line_boxes[line] = cb
            lines.addWidget(cb)
        form.addRow("Enabled inputs:", lines)
        self.lines_error = FieldError()
        form.addRow("", self.lines_error)
        self.target = NumberField(
            controller, "target_speed_krpm", lambda s: s.target_speed_krpm,
            lambda s, v: setattr(s, "target_speed_krpm", v), suffix="krpm", decimals=1,
        )
        form.addRow("Target (maximum) speed:", self.target)
        self.nyquist = QtWidgets.QLabel("")
        form.addRow("Orders the rate can see:", self.nyquist)
        note = QtWidgets.QLabel(
            "DAQ changes take effect when acquisition is restarted (Stop, then Start)."
        )
        note.setWordWrap(True)
        form.addRow(note)
        controller.changed.connect(self._update_derived)
        self._update_derived("")

    def _device_edited(self) -> None:
        problems = self.controller.try_set(
            "daq.device", _set_attr(lambda s: s.daq, "device"), self.device.text().strip()
        )
        self.device_error.show_problems(problems)
        if problems:
            self.device.setText(self.controller.settings.daq.device)

    def _line_toggled(self, line: str, on: bool) -> None:
        def setter(s: AppSettings, enabled: bool) -> None:
            lines = set(s.daq.channels)
            (lines.add if enabled else lines.discard)(line)
            s.daq.channels = [ln for ln in AI_LINES if ln in lines]

        problems = self.controller.try_set("daq.channels", setter, on)
        self.lines_error.show_problems(problems)
        if problems:
            cb = self.line_boxes[line]
            cb.blockSignals(True)
            cb.setChecked(not on)
            cb.blockSignals(False)

    def _update_derived(self, _path: str) -> None:
        d = self.controller.settings.daq
        try:
            fs = pci4472_coerced_rate(d.rate_hz)
            self.coerced.setText(f"{fs:,.4f} Hz (the actual rate is read back from the driver)")
        except ValueError as exc:
            self.coerced.setText(str(exc))
        self.block_samples.setText(f"{d.block_samples():,}")
        target_hz = self.controller.settings.target_speed_krpm * 1000.0 / 60.0
        if d.rate_hz > 0 and target_hz > 0:
            self.nyquist.setText(
                f"up to {0.5 * d.rate_hz / target_hz:.1f}X at "
                f"{self.controller.settings.target_speed_krpm:g} krpm (Fs ≥ n·N/30)"
            )


class AmplifierTab(QtWidgets.QWidget):
    """Per-channel amplifier gain and NOR/INV phase switch."""

    def __init__(self, controller: SettingsController) -> None:
        super().__init__()
        self.controller = controller
        grid = QtWidgets.QGridLayout(self)
        _grid_header(grid, ["Line", "Channel", "Net gain", "Phase"])
        self.gain: dict[str, NumberField] = {}
        self.phase: dict[str, QtWidgets.QComboBox] = {}
        for i, ch in enumerate(controller.settings.channels, start=1):
            name = ch.name
            grid.addWidget(QtWidgets.QLabel(ch.line), i, 0)
            colour = ROLE_COLOURS.get(ch.role, "black")
            grid.addWidget(QtWidgets.QLabel(f"<span style='color:{colour}'>{name}</span>"), i, 1)
            self.gain[name] = NumberField(
                controller, f"channels.{name}.amp_gain",
                lambda s, n=name: s.channel(n).amp_gain,
                lambda s, v, n=name: setattr(s.channel(n), "amp_gain", v), decimals=3, step=0.1,
            )
            grid.addWidget(self.gain[name], i, 2)
            combo = QtWidgets.QComboBox()
            combo.addItems(["NOR", "INV"])
            combo.setCurrentIndex(1 if ch.inverted else 0)
            combo.currentIndexChanged.connect(lambda k, n=name: self._phase(n, k))
            self.phase[name] = combo
            grid.addWidget(combo, i, 3)
        note = QtWidgets.QLabel(
            "Horizontal probes face −X on the rig, so their channels are INV; vertical probes "
            "face +Y (NOR). Displayed signals are then +X/+Y rotor displacement.\n"
            "Changes show at once in the live views; a recording stores the channel "
            "settings the acquisition was started with (Stop, then Start to apply)."
        )
        note.setWordWrap(True)
        grid.addWidget(note, len(controller.settings.channels) + 1, 0, 1, 4)
        grid.setRowStretch(len(controller.settings.channels) + 2, 1)

    def _phase(self, name: str, k: int) -> None:
        self.controller.try_set(
            f"channels.{name}.inverted", lambda s, v: setattr(s.channel(name), "inverted", v), k == 1
        )


class ProbeTab(QtWidgets.QWidget):
    """Probe gain (V/mm) and DC offset per probe, with live volts, gap and saturation."""

    COLUMNS = ["Probe", "Probe id", "Gain", "DC offset", "Calibration", "Volts (mean, min…max)",
               "Gap", "Position", "Input range"]

    def __init__(
        self, controller: SettingsController, load_calibration: Callable[[], str] | None = None,
        *, calibrate: Callable[[], object] | None = None,
    ) -> None:
        super().__init__()
        self.controller = controller
        outer = QtWidgets.QVBoxLayout(self)
        grid = QtWidgets.QGridLayout()
        outer.addLayout(grid)
        _grid_header(grid, self.COLUMNS)
        self.probe_id: dict[str, QtWidgets.QLineEdit] = {}
        self.gain: dict[str, NumberField] = {}
        self.offset: dict[str, NumberField] = {}
        self.cal: dict[str, QtWidgets.QLabel] = {}
        self.volts: dict[str, QtWidgets.QLabel] = {}
        self.gap: dict[str, QtWidgets.QLabel] = {}
        self.position: dict[str, QtWidgets.QLabel] = {}
        self.saturation: dict[str, QtWidgets.QLabel] = {}
        s = controller.settings
        for i, role in enumerate(PROBE_ROLES, start=1):
            name = next(c.name for c in s.channels if c.role == role)
            colour = ROLE_COLOURS[role]
            grid.addWidget(QtWidgets.QLabel(f"<b style='color:{colour}'>{role}</b>"), i, 0)
            pid = QtWidgets.QLineEdit(s.channel(name).probe_id)
            pid.setPlaceholderText("serial")
            pid.editingFinished.connect(lambda n=name, w=pid: self._probe_id(n, w.text()))
            self.probe_id[role] = pid
            grid.addWidget(pid, i, 1)
            self.gain[role] = NumberField(
                controller, f"channels.{name}.probe_gain_v_per_m",
                lambda s, n=name: s.channel(n).probe_gain_v_per_m,
                _set_probe_gain(name), suffix="V/mm", decimals=3, scale=1e-3, step=0.1,
            )
            grid.addWidget(self.gain[role], i, 2)
            self.offset[role] = NumberField(
                controller, f"channels.{name}.dc_offset_m",
                lambda s, n=name: s.channel(n).dc_offset_m,
                lambda s, v, n=name: setattr(s.channel(n), "dc_offset_m", v),
                suffix="µm", decimals=1, scale=1e6, step=10.0,
            )
            grid.addWidget(self.offset[role], i, 3)
            labels = []
            for store in (self.cal, self.volts, self.gap, self.position, self.saturation):
                lab = QtWidgets.QLabel("—")
                store[role] = lab
                labels.append(lab)
            for j, lab in enumerate(labels, start=4):
                grid.addWidget(lab, i, j)
        self.load_button = QtWidgets.QPushButton("Load probe gains from calibration records")
        self.load_report = QtWidgets.QLabel("")
        self.load_report.setWordWrap(True)
        self._load_calibration = load_calibration
        self.load_button.setEnabled(load_calibration is not None)
        self.load_button.clicked.connect(self._load)
        self.calibrate_button = QtWidgets.QPushButton("Calibrate a probe…")
        self.calibrate_button.setEnabled(calibrate is not None)
        if calibrate is not None:
            self.calibrate_button.clicked.connect(lambda: calibrate())
        buttons = QtWidgets.QHBoxLayout()
        buttons.addWidget(self.load_button)
        buttons.addWidget(self.calibrate_button)
        buttons.addStretch(1)
        outer.addLayout(buttons)
        outer.addWidget(self.load_report)
        note = QtWidgets.QLabel(
            "position = V / (G_amp · G_probe) + DC offset.  The PCI-4472 clips at ±10 V: "
            "keep the probe gap within about 0.1–0.9 mm.  Changes show at once in the live "
            "views; recordings use them after Stop, then Start acquisition."
        )
        note.setWordWrap(True)
        outer.addWidget(note)
        outer.addStretch(1)
        controller.changed.connect(self.refresh)
        self.refresh("")

    def _probe_id(self, name: str, text: str) -> None:
        self.controller.try_set(
            f"channels.{name}.probe_id", lambda s, v: setattr(s.channel(name), "probe_id", v),
            text.strip(),
        )

    def _load(self) -> None:
        if self._load_calibration is not None:
            self.load_report.setText(self._load_calibration())
            self.refresh("")

    def refresh(self, _path: str = "") -> None:
        s = self.controller.settings
        for role in PROBE_ROLES:
            ch = next(c for c in s.channels if c.role == role)
            self.gain[role].refresh()
            self.offset[role].refresh()
            self.cal[role].setText(ch.calibration_id or "none")

    def update_state(self, state: LiveState) -> None:
        for role in PROBE_ROLES:
            lv = state.levels.get(role)
            if lv is None:
                for d in (self.volts, self.gap, self.position, self.saturation):
                    d[role].setText("—")
                continue
            self.volts[role].setText(f"{lv.mean_v:+.3f} V ({lv.min_v:+.2f}…{lv.max_v:+.2f})")
            self.gap[role].setText(f"{lv.gap_mm:.3f} mm" if math.isfinite(lv.gap_mm) else "—")
            self.position[role].setText(f"{lv.position_um:+.1f} µm")
            sat = self.saturation[role]
            if lv.clipped:
                sat.setText("CLIPPING at ±10 V")
                sat.setStyleSheet(f"color: white; background: {ALARM_COLOUR}; font-weight: bold")
            elif lv.near_saturation:
                sat.setText("near ±10 V")
                sat.setStyleSheet(f"color: black; background: {WARN_COLOUR}; font-weight: bold")
            else:
                sat.setText("OK")
                sat.setStyleSheet(f"color: {OK_COLOUR}; font-weight: bold")


class TachTab(QtWidgets.QWidget):
    """Offset, threshold, scale, hysteresis, and the tach signal with its pulse train."""

    def __init__(self, controller: SettingsController) -> None:
        super().__init__()
        configure_pyqtgraph()
        self.controller = controller
        top = QtWidgets.QHBoxLayout(self)
        form = QtWidgets.QFormLayout()
        self.fields: dict[str, NumberField] = {}
        for name, label, suffix in (
            ("offset_v", "Offset", "V"),
            ("threshold_v", "Threshold", "V"),
            ("scale", "Scale (pulse height)", ""),
            ("hysteresis_v", "Hysteresis", "V"),
        ):
            f = NumberField(
                controller, f"tach.{name}", lambda s, n=name: getattr(s.tach, n), _set_tach(name),
                suffix=suffix, decimals=3, step=0.1,
            )
            self.fields[name] = f
            form.addRow(label + ":", f)
        self.method = QtWidgets.QLabel("speed method: —")
        self.method.setWordWrap(True)
        help_text = QtWidgets.QLabel(
            "The raw tach is shifted by Offset so the untriggered level is ~0 V, compared "
            "with Threshold (± hysteresis) and re-created as a pulse train of height Scale.\n"
            "Example: raw 0.0 / −4.78 V, Offset 4.8 V → 4.8 / 0.02 V; Threshold 1.5 V; "
            "Scale 5 → 5 / 0."
        )
        help_text.setWordWrap(True)
        key = QtWidgets.QLabel(
            f"<span style='color:#999999'>━ raw tach (V)</span><br>"
            f"<span style='color:{TACH_COLOUR}'>━ raw + offset (V)</span><br>"
            f"<span style='color:{OK_COLOUR}'>━ re-created pulse train</span><br>"
            f"<span style='color:{ALARM_COLOUR}'>╌ threshold (V)</span>"
        )
        column = QtWidgets.QWidget()
        column.setFixedWidth(340)
        cbox = QtWidgets.QVBoxLayout(column)
        cbox.setContentsMargins(0, 0, 0, 0)
        cbox.addLayout(form)
        cbox.addWidget(self.method)
        cbox.addWidget(key)
        cbox.addWidget(help_text)
        cbox.addStretch(1)
        top.addWidget(column)
        self.plot_widget = pg.PlotWidget()
        self.plot = setup_plot(
            self.plot_widget.getPlotItem(), title="Tachometer", x="time before now (ms)",
            y="volts (V) / pulse",
        )
        self.raw_curve = self.plot.plot(pen=pen("#999999"), name="raw tach (V)")
        self.shifted_curve = self.plot.plot(pen=pen(TACH_COLOUR), name="raw + offset (V)")
        self.pulse_curve = self.plot.plot(pen=pen(OK_COLOUR, width=2), name="pulse train")
        self.threshold_line = pg.InfiniteLine(
            angle=0, movable=False, pen=pg.mkPen(ALARM_COLOUR, style=QtCore.Qt.PenStyle.DashLine),
            label="threshold", labelOpts={"position": 0.05, "color": ALARM_COLOUR},
        )
        self.plot.addItem(self.threshold_line)
        self.x_range = StickyRange(self.plot, "x", margin=0.0)
        self.y_range = StickyRange(self.plot, "y", shrink=0.2)
        top.addWidget(self.plot_widget, 1)
        controller.changed.connect(self._changed)
        self._changed("")

    def _changed(self, _path: str) -> None:
        for f in self.fields.values():
            f.refresh()
        self.threshold_line.setValue(self.controller.settings.tach.threshold_v)

    def update_state(self, state: LiveState) -> None:
        t = state.trace_t_ms
        self.raw_curve.setData(t, state.tach_raw_v)
        self.shifted_curve.setData(t, state.tach_shifted_v)
        self.pulse_curve.setData(t, state.trace_pulse)
        self.x_range.update(state.extents.get("trace_t_ms"))
        self.y_range.update(state.extents.get("tach_v"))
        self.method.setText(
            f"Speed method: <b>{state.speed_method}</b> (pulse periods above ~20 Hz, "
            "FFT tone below)"
        )


CHECKLIST = (
    "Supply air to the gas bearings and both thrust bearings; rotor floats freely by hand.",
    "Proximitor supply (−24 V) on; amplifier gain and NOR/INV set per channel (Amplifier tab).",
    "Probe gaps about 0.45 mm: every probe reads 0.40–0.50 mm and 'OK' in the Probes tab.",
    "Probe gains loaded from accepted calibration records (Probes tab).",
    "Tach target (≥ 15 % duty) in place; pulse train clean at slow roll (Tachometer tab).",
    "Imbalance mass and angle entered (Test info tab).",
    "Saving folder and prefix set; enough disk space shown in the recording status.",
    "Safety shield closed; turbine air valve ready; everybody clear of the rotor plane.",
    "Start recording, then spin up to the target speed; shut the turbine air for the coast-down.",
)


class ChecklistTab(QtWidgets.QWidget):
    """The static pre-test checklist (the boxes are not saved)."""

    def __init__(self) -> None:
        super().__init__()
        box = QtWidgets.QVBoxLayout(self)
        box.addWidget(QtWidgets.QLabel("<b>Before every test</b>"))
        self.items = []
        for text in CHECKLIST:
            cb = QtWidgets.QCheckBox(text)
            self.items.append(cb)
            box.addWidget(cb)
        box.addStretch(1)


class TestInfoTab(QtWidgets.QWidget):
    """Rig and test metadata written into the next recording."""

    TEXT_FIELDS = (
        ("test_id", "Test id", "e.g. coast-07"),
        ("operator", "Operator", "who runs the test"),
        ("front_bearing_id", "Front bearing", ""),
        ("rear_bearing_id", "Rear bearing", ""),
        ("notes", "Notes", "anything the report should carry"),
    )

    def __init__(self, controller: SettingsController) -> None:
        super().__init__()
        self.controller = controller
        form = QtWidgets.QFormLayout(self)
        self.fields: dict[str, TextField] = {}
        for key, label, hint in self.TEXT_FIELDS:
            self.fields[key] = metadata_field(controller, key, placeholder=hint)
            form.addRow(label + ":", self.fields[key])
        self.imbalance = NumberField(
            controller, "metadata.imbalance_kg_m", lambda s: s.metadata.imbalance_kg_m,
            lambda s, v: setattr(s, "metadata", dataclasses.replace(s.metadata, imbalance_kg_m=v)),
            suffix="mg·mm", decimals=1, scale=1e9, minimum=0.0,
        )
        form.addRow("Imbalance:", self.imbalance)
        self.imbalance_angle = NumberField(
            controller, "metadata.imbalance_angle_deg", lambda s: s.metadata.imbalance_angle_deg,
            lambda s, v: setattr(
                s, "metadata", dataclasses.replace(s.metadata, imbalance_angle_deg=v)
            ),
            suffix="deg", decimals=1,
        )
        form.addRow("Imbalance angle:", self.imbalance_angle)
        note = QtWidgets.QLabel(
            "A recording stores these as they are when it starts; postproc's report shows them."
        )
        note.setWordWrap(True)
        form.addRow(note)
