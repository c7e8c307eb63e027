"""Header indicators: backend, speed (Hz, krpm, bar), sub-synchronous amplitude, lights,
and the recording status panel."""

from __future__ import annotations

import math
import time
from typing import Any

from PySide6 import QtCore, QtWidgets

from rigdaq.gui.style import (
    ALARM_COLOUR,
    IDLE_COLOUR,
    OK_COLOUR,
    ROLE_COLOURS,
    WARN_COLOUR,
    WrappedLabel,
    light_style,
)
from rigdaq.live import LiveState


class Light(QtWidgets.QLabel):
    """A round indicator light (green while saving, like the old VI)."""

    def __init__(self, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.colour = ""
        self.set_colour(IDLE_COLOUR)

    def set_colour(self, colour: str) -> None:
        if colour != self.colour:
            self.colour = colour
            self.setStyleSheet(light_style(colour))

    def set_on(self, on: bool, colour: str = OK_COLOUR) -> None:
        self.set_colour(colour if on else IDLE_COLOUR)

    @property
    def is_on(self) -> bool:
        return self.colour != IDLE_COLOUR


def _big(text: str, pt: int) -> QtWidgets.QLabel:
    lab = QtWidgets.QLabel(text)
    f = lab.font()
    f.setPointSize(pt)
    f.setBold(True)
    lab.setFont(f)
    return lab


class SpeedPanel(QtWidgets.QGroupBox):
    """Speed in krpm and Hz with a fill bar against the target speed and the tach method."""

    def __init__(self, target_krpm: float, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__("Speed", parent)
        self.krpm = _big("— krpm", 20)
        self.hz = _big("— Hz", 12)
        self.bar = QtWidgets.QProgressBar()
        self.bar.setTextVisible(True)
        self.bar.setMinimumWidth(220)
        self.method = QtWidgets.QLabel("tach: —")
        self.method.setToolTip(
            "How the speed was found: 'pulse' = from tach pulse periods (above ~20 Hz), "
            "'tone' = from the largest FFT peak of the tach signal (slow speeds)."
        )
        grid = QtWidgets.QGridLayout(self)
        grid.addWidget(self.krpm, 0, 0)
        grid.addWidget(self.hz, 0, 1)
        grid.addWidget(self.bar, 1, 0, 1, 2)
        grid.addWidget(self.method, 2, 0, 1, 2)
        self.target_krpm = 1.0
        self.set_target(target_krpm)

    def set_target(self, target_krpm: float) -> None:
        self.target_krpm = float(target_krpm)
        self.bar.setRange(0, max(1, int(round(self.target_krpm * 10))))
        self.bar.setFormat(f"%p % of {self.target_krpm:g} krpm")

    def clear_live(self, reason: str = "acquisition stopped") -> None:
        """No live speed: blank and grey every value (the source stopped)."""
        self.krpm.setText("— krpm")
        self.hz.setText("— Hz")
        self.bar.setValue(0)
        self.method.setText(f"tach: — ({reason})")
        self.setEnabled(False)

    def update_state(self, state: LiveState) -> None:
        self.setEnabled(True)
        if math.isfinite(state.speed_hz):
            self.krpm.setText(f"{state.speed_krpm:7.2f} krpm")
            self.hz.setText(f"{state.speed_hz:8.1f} Hz")
            self.bar.setValue(int(min(state.speed_krpm, self.target_krpm * 1.2) * 10))
        else:
            self.krpm.setText("— krpm")
            self.hz.setText("— Hz")
            self.bar.setValue(0)
        faults = []
        if state.n_missing_pulses:
            faults.append(f"{state.n_missing_pulses} missing pulses")
        if state.n_extra_pulses:
            faults.append(f"{state.n_extra_pulses} extra pulses")
        text = f"tach: {state.speed_method}"
        if faults:
            text += " — " + ", ".join(faults)
        elif state.speed_method == "none" and state.speed_message:
            text += f" — {state.speed_message}"
        self.method.setText(text)


class SubsyncIndicator(QtWidgets.QGroupBox):
    """Largest sub-synchronous peak: amplitude, frequency and whirl-frequency ratio."""

    def __init__(
        self, alarm_um: float = 2.0, warn_um: float = 0.5, parent: QtWidgets.QWidget | None = None
    ) -> None:
        super().__init__("Sub-synchronous", parent)
        self.alarm_um, self.warn_um = alarm_um, warn_um
        self.light = Light()
        self.amp = _big("— µm", 14)
        self.detail = QtWidgets.QLabel("no speed")
        grid = QtWidgets.QGridLayout(self)
        grid.addWidget(self.light, 0, 0)
        grid.addWidget(self.amp, 0, 1)
        grid.addWidget(self.detail, 1, 0, 1, 2)
        self.setToolTip(
            f"Largest peak between 0.1X and 0.9X over the four probes; yellow above "
            f"{warn_um:g} µm, red above {alarm_um:g} µm (onset of whirl)."
        )

    def clear_live(self, reason: str = "acquisition stopped") -> None:
        """No live spectrum: blank and grey the value, light off."""
        self.amp.setText("— µm")
        self.detail.setText(reason)
        self.light.set_on(False)
        self.setEnabled(False)

    def update_state(self, state: LiveState) -> None:
        self.setEnabled(True)
        s = state.subsync
        if s is None:
            self.amp.setText("— µm")
            self.detail.setText("no speed")
            self.light.set_on(False)
            return
        self.amp.setText(f"{s.amp_um:5.2f} µm")
        colour = ROLE_COLOURS.get(s.role, "black")
        self.detail.setText(
            f"<span style='color:{colour}'>{s.role}</span> {s.peak_hz:.0f} Hz, "
            f"whirl ratio {s.whirl_ratio:.2f}"
        )
        if s.amp_um >= self.alarm_um:
            self.light.set_colour(ALARM_COLOUR)
        elif s.amp_um >= self.warn_um:
            self.light.set_colour(WARN_COLOUR)
        else:
            self.light.set_colour(OK_COLOUR)


def _fmt_duration(s: float) -> str:
    if not math.isfinite(s):
        return "—"
    m, sec = divmod(int(s), 60)
    h, m = divmod(m, 60)
    return f"{h:d}:{m:02d}:{sec:02d}"


def _fmt_bytes(n: float | None) -> str:
    if n is None or not math.isfinite(n) or n < 0:
        return "—"
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if n < 1000 or unit == "TB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1000.0
    return "—"  # pragma: no cover


class RecordingStatusPanel(QtWidgets.QGroupBox):
    """File, duration, samples, gaps, snapshots, disk space, last error of the engine."""

    FIELDS = ("backend", "rate", "file", "duration", "samples", "gaps", "snapshots", "disk", "error")

    def __init__(self, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__("Recording status", parent)
        form = QtWidgets.QFormLayout(self)
        form.setFieldGrowthPolicy(QtWidgets.QFormLayout.FieldGrowthPolicy.AllNonFixedFieldsGrow)
        self.values: dict[str, QtWidgets.QLabel] = {}
        names = {
            "backend": "Backend",
            "rate": "Sample rate",
            "file": "File",
            "duration": "Recorded",
            "samples": "Samples",
            "gaps": "Gaps",
            "snapshots": "Snapshots",
            "disk": "Disk free",
            "error": "Last error",
        }
        for key in self.FIELDS:
            lab = WrappedLabel("—")
            lab.setTextInteractionFlags(QtCore.Qt.TextInteractionFlag.TextSelectableByMouse)
            self.values[key] = lab
            form.addRow(names[key] + ":", lab)
        self.dismiss = QtWidgets.QPushButton("Dismiss error")
        self.dismiss.setToolTip("Clear 'Last error' (errors stay shown until dismissed)")
        self.dismiss.setVisible(False)
        self.dismiss.clicked.connect(self.dismiss_errors)
        form.addRow(self.dismiss)
        # kept across engine restarts until the user dismisses them
        self.errors: list[str] = []
        self.last_file: str | None = None
        self._seen: set[str] = set()  # an engine reports its last error on every refresh

    def note_error(self, text: str) -> None:
        """Keep ``text`` (with the time) in 'Last error' until dismissed; newest first."""
        text = " ".join(text.split())
        if not text or text in self._seen:
            return
        self._seen.add(text)
        self.errors.insert(0, f"{time.strftime('%H:%M:%S')} {text}")
        del self.errors[3:]
        self._show_errors()

    def dismiss_errors(self) -> None:
        self.errors.clear()
        self._show_errors()

    def _show_errors(self) -> None:
        lab = self.values["error"]
        lab.setText("\n".join(self.errors) if self.errors else "none")
        lab.setStyleSheet(f"color: {ALARM_COLOUR}" if self.errors else "")
        self.dismiss.setVisible(bool(self.errors))

    def update_status(self, st: Any) -> None:
        """Copy an :class:`rigdaq.engine.EngineStatus` into the labels.

        The last file and the errors survive a new engine (a restart), so the
        pointer to the file just written is not lost.
        """
        v = self.values
        v["backend"].setText(str(getattr(st, "backend_description", "—")))
        fs = getattr(st, "sample_rate_hz", math.nan)
        v["rate"].setText(f"{fs:,.1f} Hz" if fs and math.isfinite(fs) else "—")
        path = getattr(st, "recording_path", None)
        recording = bool(getattr(st, "recording", False))
        if path:
            self.last_file = str(path)
        if path and recording:
            v["file"].setText(str(path))
        elif self.last_file:
            v["file"].setText(self.last_file + "  (closed)")
        else:
            v["file"].setText("not recording")
        v["duration"].setText(_fmt_duration(getattr(st, "recording_s", 0.0) or 0.0) if path else "—")
        v["samples"].setText(
            f"{int(getattr(st, 'samples_acquired', 0)):,} acquired, "
            f"{int(getattr(st, 'recorded_samples', 0)):,} recorded"
        )
        gaps = getattr(st, "gaps", 0)
        n_gaps = len(gaps) if isinstance(gaps, list | tuple) else int(gaps or 0)
        lost = getattr(st, "lost_samples", None)
        text = f"{n_gaps}"
        if lost:
            text += f" ({int(lost):,} samples lost)"
        v["gaps"].setText(text)
        v["gaps"].setStyleSheet(f"color: {ALARM_COLOUR}" if n_gaps else "")
        snaps = getattr(st, "snapshots", 0)
        v["snapshots"].setText(str(len(snaps) if isinstance(snaps, list | tuple) else int(snaps or 0)))
        disk = getattr(st, "disk_free_bytes", None)
        v["disk"].setText(_fmt_bytes(disk))
        low = disk is not None and math.isfinite(disk) and disk < 2e9
        v["disk"].setStyleSheet(f"color: {ALARM_COLOUR}" if low else "")
        self.note_error(getattr(st, "last_error", "") or "")
