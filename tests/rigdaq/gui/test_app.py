"""``rigdaq`` (the GUI entry point) without an NI driver: the simulated rig, coast-down."""

from __future__ import annotations

import time

import pytest
from PySide6 import QtCore, QtWidgets

from rigdaq.gui.app import main
from rigdaq.gui.main_window import MainWindow
from rigdaq.settings import AppSettings


# the offscreen platform warns that it cannot propagate size hints when a window is shown
@pytest.mark.qt_log_ignore("propagateSizeHints")
def test_main___no_ni_device___runs_simulated_coastdown_and_saves_settings(qtbot, tmp_path):
    cfg = tmp_path / "settings.json"
    s = AppSettings()
    s.target_speed_krpm = 110.0
    s.save(cfg)
    seen: dict = {}
    t0 = time.monotonic()

    def poke() -> None:
        wins = [w for w in QtWidgets.QApplication.topLevelWidgets() if isinstance(w, MainWindow)]
        w = wins[0] if wins else None
        if w is None or (w.live.latest() is None and time.monotonic() - t0 < 60.0):
            QtCore.QTimer.singleShot(50, poke)
            return
        seen["backend"] = w.backend_label.text()
        seen["state"] = w.live.latest()
        seen["target"] = w.speed_panel.target_krpm
        seen["visible"] = w.isVisible()
        w.close()

    QtCore.QTimer.singleShot(50, poke)
    rc = main(["--config", str(cfg)])
    assert rc == 0
    # no NI driver or device in the test environment: the simulated rig, coast-down
    assert seen["backend"].startswith("Simulated rig (coastdown)")
    assert seen["state"] is not None and seen["visible"]
    assert seen["target"] == 110.0  # settings came from the file
    assert AppSettings.load(cfg).target_speed_krpm == 110.0  # and were saved on close
