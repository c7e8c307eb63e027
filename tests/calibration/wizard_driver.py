"""Drive the calibration wizard through every page on the simulated probe stage.

Used by the end-to-end tests and, run as a script, to render the screenshots
``docs/images/rigcal_*.png``::

    QT_QPA_PLATFORM=offscreen .venv/bin/python -m tests.calibration.wizard_driver docs/images
"""

from __future__ import annotations

import sys
import tempfile
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path

from PySide6 import QtWidgets

from calibration.cli import simulated_setup
from calibration.fit import calibrate
from calibration.gui import CalibrationWizard
from calibration.records import CalibrationRecord, CalibrationStore
from hardware_mock.probe_stage import ProbeCurve, ProbeStage
from rigdaq.settings import push_gain_to_settings

from .synthetic import stage_points

PAGES = ("setup", "shim", "points", "range", "result", "saved")


def seed_previous(store: CalibrationStore, probe_id: str, gain: float = 10.6) -> CalibrationRecord:
    """Store an older accepted calibration of ``probe_id`` (for the comparison)."""
    stage = ProbeStage(ProbeCurve(gain_v_per_mm=gain), seed=99)
    res = calibrate(stage_points(stage, method="multimeter", step_mm=0.1, n=22))
    rec = CalibrationRecord.from_result(res, probe_id=probe_id, channel="FH", operator="lab",
                                        shim_mm=0.0127, date=datetime(2026, 3, 2, 9, 30, tzinfo=UTC))
    store.save(rec)
    return rec


def drive(wiz: CalibrationWizard, sim: dict, *, probe_id: str, method: str, step_mm: float,
          n: int, shot: Callable[[str], None] | None = None, channel: str = "FH") -> None:
    """Fill every page as an operator would and press Save at the end."""
    def snap(name: str) -> None:
        QtWidgets.QApplication.processEvents()
        if shot is not None:
            shot(name)

    setup = wiz.setup_page
    setup.probe.setCurrentText(probe_id)
    setup.channel.setCurrentText(channel)
    setup.operator.setText("A. Operator")
    (setup.daq if method == "daq" else setup.multimeter).setChecked(True)
    snap("setup")
    wiz.next()
    wiz.shim_page.shim.setValue(0.0127)
    snap("shim")
    wiz.next()
    page = wiz.points_page
    start = 5.0
    for k in range(n):
        page.reading.setValue(start + k * step_mm)
        if method == "multimeter":
            sim["on_reading"](page.reading.value())  # the operator reads the meter here
            page.volts.setText(f"{sim['multimeter']():.3f}")
        if not page.record_point():
            raise AssertionError(f"reading {k + 1} refused: {page.error.text()}")
    page.update_live()
    snap("points")
    wiz.next()
    snap("range")
    wiz.next()
    snap("result")
    wiz.next()
    snap("saved")


def main(out_dir: str) -> None:
    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication([])
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        store = CalibrationStore(Path(tmp) / "cal")
        seed_previous(store, "FH-0421")
        sim = simulated_setup(seed=5)
        wiz = CalibrationWizard(
            store, source=sim["source"], on_shim=sim["on_shim"], on_reading=sim["on_reading"],
            pusher=lambda r, c: push_gain_to_settings(r, c, Path(tmp) / "settings.json"),
            n_samples=2000)
        wiz.show()

        def shot(name: str) -> None:
            wiz.grab().save(str(out / f"rigcal_{name}.png"))

        drive(wiz, sim, probe_id="FH-0421", method="daq", step_mm=0.04, n=21, shot=shot)
        wiz.close()
    app.processEvents()
    print("wrote", ", ".join(f"rigcal_{p}.png" for p in PAGES), "to", out)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "docs/images")
