"""The ``rigdaq`` main window: header indicators, saving controls, views and settings tabs.

The window is given its collaborators — the acquisition engine, the live model
and the settings — and builds none of them (``rigdaq.gui.app`` does), so tests
drive the real window on the mock backend.  A ``QTimer`` pulls the newest
:class:`rigdaq.live.LiveState` and the engine status and copies them into the
visible view; nothing here runs on another thread and nothing here computes.

When the acquisition stops (the operator, the end of a replay, or a failure
such as an unplugged card) every live value is blanked and greyed until a new
acquisition delivers fresh ones; the last errors and the last file written
stay in the status panel until the operator dismisses them.  A settings file
that could not be read is shown in a banner and never overwritten unless the
operator chooses to.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from PySide6 import QtCore, QtGui, QtWidgets

from rigdaq.gui.gc_guard import GuiThreadCollector
from rigdaq.gui.settings_tabs import (
    AmplifierTab,
    ChecklistTab,
    DaqTab,
    FieldError,
    NumberField,
    ProbeTab,
    SettingsController,
    TachTab,
    TestInfoTab,
    _set_attr,
    metadata_field,
)
from rigdaq.gui.style import WrappedLabel, configure_pyqtgraph
from rigdaq.gui.views.indicators import Light, RecordingStatusPanel, SpeedPanel, SubsyncIndicator
from rigdaq.gui.views.plots import (
    BodeView,
    CascadeView,
    CenterlineView,
    OrbitView,
    SpectrumView,
    TimeTraceView,
)
from rigdaq.live import LiveModel, LiveState
from rigdaq.settings import AppSettings, SettingsError, probe_gains_from_calibration

#: Names of the main view tabs, in order (screenshots and tests use them).
VIEW_NAMES = ("Time traces", "Spectra", "Orbits", "Bode", "Cascade", "Centerline")


class SavingPanel(QtWidgets.QGroupBox):
    """Saving controls and indicators of the old VI (green lights while saving), plus
    continuous recording, speed-step saving and pre-trigger."""

    def __init__(self, controller: SettingsController) -> None:
        super().__init__("Saving")
        self.controller = controller
        s = controller.settings.saving
        form = QtWidgets.QFormLayout(self)
        self.folder = QtWidgets.QLineEdit(s.folder)
        self.folder.editingFinished.connect(self._folder_edited)
        self.browse = QtWidgets.QToolButton()
        self.browse.setText("…")
        row = QtWidgets.QHBoxLayout()
        row.addWidget(self.folder, 1)
        row.addWidget(self.browse)
        form.addRow("Folder:", row)
        self.folder_error = FieldError()
        form.addRow(self.folder_error)
        self.prefix = QtWidgets.QLineEdit(s.prefix)
        self.prefix.editingFinished.connect(self._prefix_edited)
        form.addRow("File prefix:", self.prefix)
        self.prefix_error = FieldError()
        form.addRow(self.prefix_error)
        # the label of every run next to its Record button (operator, notes…: Test info tab)
        self.test_id = metadata_field(controller, "test_id", placeholder="e.g. coast-07")
        form.addRow("Test id:", self.test_id)

        self.record_button = QtWidgets.QPushButton("Start recording")
        self.record_button.setCheckable(True)
        self.record_light = Light()
        form.addRow(self._with_light(self.record_button, self.record_light))

        self.snapshot_button = QtWidgets.QPushButton("Save snapshot (manual)")
        self.snapshot_light = Light()
        form.addRow(self._with_light(self.snapshot_button, self.snapshot_light))
        self.snapshot_len = NumberField(
            controller, "saving.snapshot_s", lambda s: s.saving.snapshot_s,
            _set_attr(lambda s: s.saving, "snapshot_s"), suffix="s", decimals=2, step=0.1,
        )
        form.addRow("Snapshot length:", self.snapshot_len)
        self.pretrigger = NumberField(
            controller, "saving.pretrigger_s", lambda s: s.saving.pretrigger_s,
            _set_attr(lambda s: s.saving, "pretrigger_s"), suffix="s", decimals=1, step=0.5,
        )
        form.addRow("Pre-trigger:", self.pretrigger)

        self.timed_button = QtWidgets.QPushButton("Start timed save")
        self.timed_button.setCheckable(True)
        self.timed_light = Light()
        form.addRow(self._with_light(self.timed_button, self.timed_light))
        self.timed_wait = NumberField(
            controller, "saving.timed_wait_s", lambda s: s.saving.timed_wait_s,
            _set_attr(lambda s: s.saving, "timed_wait_s"), suffix="s", decimals=1, step=0.5,
        )
        form.addRow("Wait between saves:", self.timed_wait)
        self.timed_duration = NumberField(
            controller, "saving.timed_duration_s", lambda s: s.saving.timed_duration_s,
            _set_attr(lambda s: s.saving, "timed_duration_s"), suffix="s", decimals=1, step=1.0,
        )
        form.addRow("Timed save for:", self.timed_duration)

        self.step_button = QtWidgets.QPushButton("Save every speed step")
        self.step_button.setCheckable(True)
        self.step_light = Light()
        form.addRow(self._with_light(self.step_button, self.step_light))
        self.speed_step = NumberField(
            controller, "saving.speed_step_rpm", lambda s: s.saving.speed_step_rpm,
            _set_attr(lambda s: s.saving, "speed_step_rpm"), suffix="rpm", decimals=0,
            step=100.0,
        )
        form.addRow("Speed step:", self.speed_step)
        self.message = WrappedLabel("")
        form.addRow(self.message)

    @staticmethod
    def _with_light(button: QtWidgets.QWidget, light: Light) -> QtWidgets.QHBoxLayout:
        row = QtWidgets.QHBoxLayout()
        row.addWidget(button, 1)
        row.addWidget(light)
        return row

    def _folder_edited(self) -> None:
        p = self.controller.try_set(
            "saving.folder", _set_attr(lambda s: s.saving, "folder"), self.folder.text().strip()
        )
        self.folder_error.show_problems(p)
        if p:
            self.folder.setText(self.controller.settings.saving.folder)

    def _prefix_edited(self) -> None:
        p = self.controller.try_set(
            "saving.prefix", _set_attr(lambda s: s.saving, "prefix"), self.prefix.text().strip()
        )
        self.prefix_error.show_problems(p)
        if p:
            self.prefix.setText(self.controller.settings.saving.prefix)


class SettingsFileBanner(QtWidgets.QFrame):
    """What was wrong with the settings file, with the choice to replace it."""

    def __init__(self) -> None:
        super().__init__()
        self.setObjectName("settingsBanner")
        self.setStyleSheet(
            "#settingsBanner { background: #fff3cd; border: 1px solid #e0a800; }"
        )
        self.text = QtWidgets.QLabel("")
        self.text.setWordWrap(True)
        self.text.setTextInteractionFlags(QtCore.Qt.TextInteractionFlag.TextSelectableByMouse)
        self.replace = QtWidgets.QPushButton("Replace it with the settings in use")
        self.dismiss = QtWidgets.QPushButton("Dismiss")
        box = QtWidgets.QHBoxLayout(self)
        box.setContentsMargins(6, 4, 6, 4)
        box.addWidget(self.text, 1)
        box.addWidget(self.replace)
        box.addWidget(self.dismiss)
        self.dismiss.clicked.connect(self.hide)
        self.setVisible(False)

    def show_problem(self, problem: str) -> None:
        self.text.setText(
            f"<b>Settings file not used:</b> {problem}. The program runs on the defaults; "
            "the file is not overwritten when you close the window unless you replace it."
        )
        self.setVisible(True)


class MainWindow(QtWidgets.QMainWindow):
    """The live acquisition window.

    Parameters
    ----------
    engine
        A started or stopped :class:`rigdaq.engine.AcquisitionEngine`.
    live
        The :class:`rigdaq.live.LiveModel` reading from ``engine``.
    settings
        The application settings (edited in place by the settings tabs).
    settings_path
        Where the settings are saved on close (``None`` = not saved).
    calibration_store
        Anything with ``latest_accepted(probe_id)`` (``calibration.CalibrationStore``);
        ``None`` disables "Load probe gains from calibration records".
    restart_engine
        Called with the settings to build a new engine when DAQ settings
        changed (Stop → Start); ``None`` = restart the same engine.
    calibration_wizard
        Makes the probe-calibration wizard of "Tools → Calibrate a probe…"
        (:func:`rigdaq.gui.app.calibration_wizard_factory`): called with
        ``engine``, ``settings``, ``on_gain`` and ``parent`` keywords;
        ``None`` disables the action.
    refresh_ms
        GUI refresh period.
    status_every
        Engine status is copied every this many ticks.
    """

    def __init__(
        self,
        engine: Any,
        live: LiveModel,
        settings: AppSettings,
        *,
        settings_path: str | Path | None = None,
        calibration_store: Any = None,
        restart_engine: Callable[[AppSettings], Any] | None = None,
        calibration_wizard: Callable[..., QtWidgets.QWizard] | None = None,
        refresh_ms: int = 30,
        status_every: int = 5,
    ) -> None:
        super().__init__()
        configure_pyqtgraph()
        self.engine = engine
        self.live = live
        self.settings = settings
        self.settings_path = Path(settings_path) if settings_path is not None else None
        self.calibration_store = calibration_store
        self._restart_engine = restart_engine
        self._make_wizard = calibration_wizard
        self.wizard: QtWidgets.QWizard | None = None  # the open calibration wizard
        self.controller = SettingsController(settings, self)
        self.controller.changed.connect(self._settings_changed)
        self._last_seq = -1
        self._state: LiveState | None = None
        self._ticks = 0
        self._status_every = max(1, int(status_every))
        self._snapshot_light_until = 0.0
        self._has_run = False
        self._shut_down = False
        self._started_channels: tuple | None = None
        self._stale = False  # live values blanked: their source stopped
        self._was_recording = False
        self._shown_error = ""
        self.frames = 0  # GUI frames that copied a new LiveState into the visible view
        self.setWindowTitle("rigdaq — rotor rig live acquisition")

        # ---- header
        header = QtWidgets.QWidget()
        hbox = QtWidgets.QHBoxLayout(header)
        hbox.setContentsMargins(4, 4, 4, 4)
        self.backend_label = QtWidgets.QLabel(self._backend_text())
        f = self.backend_label.font()
        f.setPointSize(13)
        f.setBold(True)
        self.backend_label.setFont(f)
        self.backend_label.setToolTip("Where the samples come from")
        self.run_button = QtWidgets.QPushButton("Stop acquisition")
        self.run_button.setCheckable(True)
        self.run_light = Light()
        left = QtWidgets.QVBoxLayout()
        left.addWidget(self.backend_label)
        row = QtWidgets.QHBoxLayout()
        row.addWidget(self.run_button)
        row.addWidget(self.run_light)
        self.clear_button = QtWidgets.QPushButton("Clear Bode/cascade history")
        row.addWidget(self.clear_button)
        row.addStretch(1)
        left.addLayout(row)
        self.live_message = QtWidgets.QLabel("")
        self.live_message.setWordWrap(True)
        left.addWidget(self.live_message)
        hbox.addLayout(left, 1)
        self.speed_panel = SpeedPanel(settings.target_speed_krpm)
        hbox.addWidget(self.speed_panel)
        self.subsync = SubsyncIndicator()
        hbox.addWidget(self.subsync)

        # ---- left column: saving + status
        self.saving = SavingPanel(self.controller)
        self.status_panel = RecordingStatusPanel()
        side = QtWidgets.QWidget()
        sbox = QtWidgets.QVBoxLayout(side)
        sbox.setContentsMargins(0, 0, 0, 0)
        sbox.addWidget(self.saving)
        sbox.addWidget(self.status_panel)
        sbox.addStretch(1)
        scroll = QtWidgets.QScrollArea()
        scroll.setWidget(side)
        scroll.setWidgetResizable(True)
        scroll.setMinimumWidth(330)
        scroll.setMaximumWidth(400)

        # ---- views and settings
        self.views: dict[str, Any] = {
            "Time traces": TimeTraceView(),
            "Spectra": SpectrumView(),
            "Orbits": OrbitView(),
            "Bode": BodeView(),
            "Cascade": CascadeView(),
            "Centerline": CenterlineView(),
        }
        self.tabs = QtWidgets.QTabWidget()
        for name, view in self.views.items():
            self.tabs.addTab(view, name)
        self.settings_tabs = QtWidgets.QTabWidget()
        self.daq_tab = DaqTab(self.controller, self._backend_text())
        self.amp_tab = AmplifierTab(self.controller)
        self.probe_tab = ProbeTab(
            self.controller, self._load_calibration if calibration_store is not None else None,
            calibrate=self.open_calibration_wizard if calibration_wizard is not None else None,
        )
        self.tach_tab = TachTab(self.controller)
        self.checklist_tab = ChecklistTab()
        self.test_tab = TestInfoTab(self.controller)
        for name, tab in (
            ("DAQ", self.daq_tab),
            ("Amplifier", self.amp_tab),
            ("Probes", self.probe_tab),
            ("Tachometer", self.tach_tab),
            ("Checklist", self.checklist_tab),
            ("Test info", self.test_tab),
        ):
            self.settings_tabs.addTab(tab, name)
        self.tabs.addTab(self.settings_tabs, "Settings")
        self.tabs.currentChanged.connect(lambda _i: self._refresh_view(force=True))
        self.settings_tabs.currentChanged.connect(lambda _i: self._refresh_view(force=True))

        central = QtWidgets.QWidget()
        grid = QtWidgets.QGridLayout(central)
        grid.setContentsMargins(2, 2, 2, 2)
        self.settings_banner = SettingsFileBanner()
        self.settings_banner.replace.clicked.connect(self._replace_settings_file)
        grid.addWidget(self.settings_banner, 0, 0, 1, 2)
        grid.addWidget(header, 1, 0, 1, 2)
        grid.addWidget(scroll, 2, 0)
        grid.addWidget(self.tabs, 2, 1)
        grid.setColumnStretch(1, 1)
        grid.setRowStretch(2, 1)
        self._check_settings_file()
        self.setCentralWidget(central)
        self.statusBar().showMessage("ready")

        # ---- menu
        tools = self.menuBar().addMenu("&Tools")
        self.calibrate_action = QtGui.QAction("&Calibrate a probe…", self)
        self.calibrate_action.setStatusTip(
            "Calibrate a proximity probe with the micrometer stage; an accepted gain is set on "
            "its channel")
        self.calibrate_action.setEnabled(calibration_wizard is not None)
        self.calibrate_action.triggered.connect(self.open_calibration_wizard)
        tools.addAction(self.calibrate_action)

        # ---- actions
        self.run_button.toggled.connect(self._run_toggled)
        self.clear_button.clicked.connect(self.live.reset_history)
        self.saving.record_button.toggled.connect(self._record_toggled)
        self.saving.snapshot_button.clicked.connect(self.save_snapshot)
        self.saving.timed_button.toggled.connect(self._timed_toggled)
        self.saving.step_button.toggled.connect(self._step_toggled)
        self.saving.browse.clicked.connect(self._browse)
        # F9 marks a snapshot (not Space: it would fire while typing in a text field)
        QtGui.QShortcut(QtGui.QKeySequence("F9"), self, activated=self.save_snapshot)
        self.saving.snapshot_button.setToolTip("Mark a snapshot now (F9)")

        # Qt objects must never be destroyed by a GC pass in the engine's threads
        self._gc = GuiThreadCollector(parent=self)
        self.timer = QtCore.QTimer(self)
        self.timer.setInterval(int(refresh_ms))
        self.timer.timeout.connect(self.tick)
        self._sync_run_button()
        self.timer.start()
        self.resize(1500, 900)

    # ------------------------------------------------------------------ helpers
    def _backend_text(self) -> str:
        try:
            return str(self.engine.status().backend_description)
        except Exception:  # noqa: BLE001 - a status failure must not stop the window
            return "backend: unknown"

    def current_view_name(self) -> str:
        return self.tabs.tabText(self.tabs.currentIndex())

    def show_view(self, name: str) -> None:
        """Bring a main view (or "Settings") to the front."""
        for i in range(self.tabs.count()):
            if self.tabs.tabText(i) == name:
                self.tabs.setCurrentIndex(i)
                return
        for i in range(self.settings_tabs.count()):
            if self.settings_tabs.tabText(i) == name:
                self.tabs.setCurrentWidget(self.settings_tabs)
                self.settings_tabs.setCurrentIndex(i)
                return
        raise KeyError(f"no view {name!r}")

    # --------------------------------------------------------------- the timer
    def tick(self) -> None:
        """Copy the newest live state and (every few ticks) the engine status."""
        self._ticks += 1
        self._refresh_view()
        if self._ticks % self._status_every == 0:
            self.refresh_status()

    def _refresh_view(self, force: bool = False) -> None:
        if self._stale:
            return  # the source stopped: the last state is history, not live
        state = self.live.latest()
        if state is None or (state.seq == self._last_seq and not force):
            return
        self._last_seq = state.seq
        self._state = state
        self.speed_panel.update_state(state)
        self.subsync.update_state(state)
        if self.live.last_error:
            self.live_message.setText(f"live: {self.live.last_error}")
        else:
            self.live_message.setText(state.message)
        widget = self.tabs.currentWidget()
        if widget is self.settings_tabs:
            inner = self.settings_tabs.currentWidget()
            if hasattr(inner, "update_state"):
                inner.update_state(state)
        elif hasattr(widget, "update_state"):
            widget.update_state(state)
        self.frames += 1

    def refresh_status(self) -> None:
        try:
            st = self.engine.status()
        except Exception as exc:  # noqa: BLE001
            self.statusBar().showMessage(f"engine status failed: {exc}")
            return
        self.status_panel.update_status(st)
        recording = bool(st.recording)
        err = getattr(st, "last_error", "") or ""
        if self._was_recording and not recording:
            self._recording_ended(st, err)
        self._was_recording = recording
        self.saving.record_light.set_on(recording)
        self._set_checked(self.saving.record_button, recording)
        self.saving.record_button.setText("Stop recording" if recording else "Start recording")
        for b in (self.saving.snapshot_button, self.saving.timed_button):
            b.setEnabled(recording)
        running = bool(st.running)
        if not running and not self._stale:
            self.blank_live("acquisition stopped" + (f": {err}" if err else ""))
        elif running and self._stale:
            self._stale = False  # fresh values come with the next live state
        self.run_light.set_on(running)
        self._set_checked(self.run_button, not running)
        self.run_button.setText("Stop acquisition" if running else "Start acquisition")
        timed = bool(st.timed_save_active)
        self.saving.timed_light.set_on(timed)
        self._set_checked(self.saving.timed_button, timed)
        self.saving.timed_button.setText("Stop timed save" if timed else "Start timed save")
        step = bool(getattr(self.engine, "speed_step_saving", False))
        # green only while speed steps can really be saved: a step of 0 rpm means off
        self.saving.step_light.set_on(step and recording and self._speed_step_possible())
        self._set_checked(self.saving.step_button, step)
        self.saving.snapshot_light.set_on(time.monotonic() < self._snapshot_light_until)
        if err and err != self._shown_error:
            self.statusBar().showMessage(err)
        self._shown_error = err

    def _speed_step_possible(self) -> bool:
        return self.settings.saving.speed_step_rpm > 0 and any(
            c.role == "tach" for c in getattr(self.engine, "channels", ()))

    def _speed_step_note(self) -> str:
        if self.saving.step_button.isChecked() and self.settings.saving.speed_step_rpm <= 0:
            return ("Speed step is 0 rpm (= off): no speed-step snapshots are saved; "
                    "set a speed step to save one at every step")
        return ""

    def blank_live(self, reason: str) -> None:
        """Blank and grey every live value: their source stopped (``reason`` is shown)."""
        self._stale = True
        self.speed_panel.clear_live(reason.split(":")[0])
        self.subsync.clear_live(reason.split(":")[0])
        for view in self.views.values():
            view.clear_live()
        self.live_message.setText(reason)

    def _recording_ended(self, st: Any, err: str) -> None:
        path = getattr(st, "recording_path", None)
        text = f"Recording stopped: {path}, {float(getattr(st, 'recording_s', 0.0)):.1f} s"
        if err:
            text += f" ({err})"
        self.saving.message.setText(text)

    @staticmethod
    def _set_checked(button: QtWidgets.QAbstractButton, on: bool) -> None:
        if button.isChecked() != on:
            button.blockSignals(True)
            button.setChecked(on)
            button.blockSignals(False)

    def _sync_run_button(self) -> None:
        self.refresh_status()

    # ----------------------------------------------------------------- actions
    def _run_toggled(self, stopped: bool) -> None:
        if stopped:
            self.stop_acquisition()
        else:
            self.start_acquisition()

    def start_acquisition(self, restart: bool = True) -> None:
        """Start the engine and the live model.

        After a Stop (``restart``), a new engine is built with the current
        settings, so DAQ changes (rate, lines, block) take effect.
        """
        if restart and self._restart_engine is not None and self._has_run:
            try:
                self.engine.stop()
                new = self._restart_engine(self.settings.copy())
            except Exception as exc:  # noqa: BLE001 - shown to the operator
                self._start_refused(exc)
                return
            self.engine = new
            self.live.set_source(new)
            self.live.set_channels(None)
            self.live.reset_history()
        try:
            self.engine.start()
        except Exception as exc:  # noqa: BLE001
            self._start_refused(exc)
        else:
            self.statusBar().showMessage(f"acquisition running: {self._backend_text()}")
            self._shown_error = ""
        self._has_run = True
        self._started_channels = self._channel_infos()
        self.backend_label.setText(self._backend_text())
        self.daq_tab.backend.setText(f"<b>{self._backend_text()}</b>")
        self.live.start()
        self.refresh_status()

    def _start_refused(self, exc: BaseException) -> None:
        text = f"cannot start: {exc}"
        self.statusBar().showMessage(text)
        self.status_panel.note_error(text)
        self.refresh_status()

    def stop_acquisition(self) -> None:
        self.engine.stop()
        self.refresh_status()

    def _record_toggled(self, on: bool) -> None:
        if on:
            self.start_recording()
        else:
            self.stop_recording()

    def start_recording(self) -> Path | None:
        """Start the continuous recording into the next numbered file of the folder."""
        problems = [m for f, m in self.settings.validate() if f.startswith("saving.")]
        if problems:
            self.saving.message.setText("Cannot record: " + "; ".join(problems))
            self.refresh_status()
            return None
        path = self.settings.saving.next_path()
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            self.engine.start_recording(path, self.settings.metadata)
        except Exception as exc:  # noqa: BLE001
            self.saving.message.setText(f"Cannot record to {path}: {exc}")
            self.refresh_status()
            return None
        text = f"Recording to {path}"
        if self._speed_step_note():
            text += ". " + self._speed_step_note()
        if self.channels_changed():
            text += (
                ". Note: amplifier/probe settings were changed after the acquisition "
                "started; the file stores the channels it was started with (raw volts are "
                "recorded). Stop and Start the acquisition to record with the new ones."
            )
        self.saving.message.setText(text)
        self.live.reset_history()
        self.refresh_status()
        return path

    def _channel_infos(self) -> tuple | None:
        try:
            return tuple(self.settings.channel_infos())
        except ValueError:
            return None

    def channels_changed(self) -> bool:
        """Whether the channel settings were edited since the acquisition started.

        (The backend reports the channels it acquires with — for the simulated
        rig its own calibrated gains — and the recording stores those.)
        """
        return self._channel_infos() != self._started_channels

    def stop_recording(self) -> None:
        self.engine.stop_recording()
        self.refresh_status()  # shows "Recording stopped: FILE, N s"

    def save_snapshot(self) -> None:
        """Mark a manual snapshot (with the pre-trigger) in the recording."""
        try:
            self.engine.save_snapshot(reason="manual")  # the engine applies the pre-trigger
        except Exception as exc:  # noqa: BLE001
            self.saving.message.setText(f"Snapshot not saved: {exc}")
            return
        # green while the snapshot's samples after the press are still coming in
        self._snapshot_light_until = time.monotonic() + max(0.5, self.settings.saving.snapshot_s)
        self.saving.snapshot_light.set_on(True)
        self.saving.message.setText("Snapshot marked")
        self.refresh_status()

    def _timed_toggled(self, on: bool) -> None:
        try:
            if on:
                self.engine.start_timed_save()
            else:
                self.engine.stop_timed_save()
        except Exception as exc:  # noqa: BLE001
            self.saving.message.setText(f"Timed save: {exc}")
        self.refresh_status()

    def _step_toggled(self, on: bool) -> None:
        try:
            self.engine.set_speed_step_saving(on)
        except Exception as exc:  # noqa: BLE001
            self.saving.message.setText(f"Speed-step save: {exc}")
        else:
            if self._speed_step_note():
                self.saving.message.setText(self._speed_step_note())
        self.refresh_status()

    def _browse(self) -> None:
        folder = QtWidgets.QFileDialog.getExistingDirectory(
            self, "Folder for recordings", self.settings.saving.folder
        )
        if folder:
            self.saving.folder.setText(folder)
            self.saving._folder_edited()

    def _load_calibration(self) -> str:
        report = probe_gains_from_calibration(self.settings, self.calibration_store)
        self.controller.changed.emit("channels")
        return "\n".join(f"{name}: {msg}" for name, msg in report)

    def open_calibration_wizard(self) -> QtWidgets.QWizard | None:
        """Open the calibration wizard over the running acquisition (one at a time).

        The wizard is window-modal: the acquisition cannot be stopped or
        restarted under it while it averages the engine's samples.
        """
        if self._make_wizard is None:
            return None
        if self.wizard is not None:
            self.wizard.raise_()
            return self.wizard
        try:
            wiz = self._make_wizard(engine=self.engine, settings=self.settings,
                                    on_gain=self._gain_calibrated, parent=self)
        except Exception as exc:  # noqa: BLE001 - shown to the operator
            self.statusBar().showMessage(f"cannot calibrate: {exc}")
            return None
        wiz.setWindowModality(QtCore.Qt.WindowModality.WindowModal)
        wiz.finished.connect(self._wizard_closed)
        self.wizard = wiz
        wiz.open()
        return wiz

    def _wizard_closed(self, _result: int) -> None:
        wiz, self.wizard = self.wizard, None
        if wiz is not None:
            wiz.deleteLater()

    def _gain_calibrated(self, channel: str) -> None:
        """The wizard set an accepted gain on ``channel``: show it and apply it like an edit."""
        name = self.settings.channel(channel).name
        self.controller.changed.emit(f"channels.{name}.probe_gain_v_per_m")
        ch = self.settings.channel(name)
        self.statusBar().showMessage(
            f"{name}: probe gain {ch.probe_gain_v_per_m / 1000:.4f} V/mm from calibration "
            f"{ch.calibration_id}")

    def _settings_changed(self, path: str) -> None:
        """Push accepted edits to the live model and the engine where they apply now."""
        s = self.settings
        if path.startswith("tach"):
            self.live.set_tach(s.tach)
        if path.startswith("channels"):
            try:
                infos = s.channel_infos()
            except ValueError:
                infos = None
            if infos is not None and len(infos) == len(self.engine.channels):
                self.live.set_channels(infos)
        if path == "target_speed_krpm":
            self.speed_panel.set_target(s.target_speed_krpm)
        update = getattr(self.engine, "update_settings", None)
        if update is not None and not path.startswith("daq"):
            try:
                update(s)
            except Exception as exc:  # noqa: BLE001
                self.statusBar().showMessage(f"settings not applied: {exc}")
        if path.startswith("daq"):
            self.statusBar().showMessage("DAQ settings change: Stop and Start acquisition")

    # ------------------------------------------------------------------- close
    def closeEvent(self, event: QtGui.QCloseEvent) -> None:  # noqa: N802 - Qt API
        self.shutdown()
        super().closeEvent(event)

    def shutdown(self) -> None:
        """Stop the timer, the live worker, the recording and the engine; save settings."""
        if self._shut_down:
            return
        self._shut_down = True
        self.timer.stop()
        if self.wizard is not None:
            self.wizard.reject()  # its live readout reads the engine stopped below
        try:
            self.live.stop()
        finally:
            try:
                self.engine.stop_recording()
            except Exception:  # noqa: BLE001, S110 - stop() below still runs
                pass
            finally:
                self.engine.stop()
        self._gc.stop()  # the engine's threads have ended: automatic GC is safe again
        if self.settings_path is not None:
            try:
                # refuses to overwrite a file that could not be read (see the banner)
                self.settings.save(self.settings_path)
            except (OSError, SettingsError) as exc:
                self.statusBar().showMessage(f"settings not saved: {exc}")

    # ------------------------------------------------------------ settings file
    def _check_settings_file(self) -> None:
        """Show the banner if the settings file exists but cannot be used."""
        path = self.settings_path
        if path is None or not path.exists():
            return
        try:
            AppSettings.load(path)  # keeps a backup copy of an unusable file
        except SettingsError as exc:
            self.settings_banner.show_problem(str(exc))

    def _replace_settings_file(self) -> None:
        """The operator chose to overwrite the unreadable settings file."""
        if self.settings_path is None:
            return
        try:
            self.settings.save(self.settings_path, replace_unreadable=True)
        except OSError as exc:
            self.statusBar().showMessage(f"settings not saved: {exc}")
            return
        self.settings_banner.hide()
        self.statusBar().showMessage(f"settings saved to {self.settings_path}")

