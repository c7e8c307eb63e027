"""The calibration wizard end to end on the simulated probe stage (pytest-qt, offscreen)."""

from __future__ import annotations

import json

import pytest

from calibration.cli import simulated_setup
from calibration.gui import CalibrationWizard
from calibration.records import CalibrationStore
from hardware_mock.probe_stage import ProbeCurve
from rigdaq.settings import AppSettings, push_gain_to_settings

from .wizard_driver import drive, seed_previous

# QWizard asks the window system to propagate size hints on every page change; the
# offscreen platform cannot and says so. A platform artefact, not a problem of the wizard.
pytestmark = pytest.mark.qt_log_ignore(r"This plugin does not support propagateSizeHints")


def _wizard(qtbot, tmp_path, **sim_kw):
    store = CalibrationStore(tmp_path / "cal")
    sim = simulated_setup(seed=5, **sim_kw)
    settings_path = tmp_path / "settings.json"
    wiz = CalibrationWizard(
        store, source=sim["source"], on_shim=sim["on_shim"], on_reading=sim["on_reading"],
        pusher=lambda r, c: push_gain_to_settings(r, c, settings_path), n_samples=1000)
    qtbot.addWidget(wiz)
    wiz.show()
    return wiz, sim, store, settings_path


def test_wizard___daq_20_readings_on_mock___record_gain_matches_true_and_pushed(qtbot, tmp_path):
    wiz, sim, store, settings_path = _wizard(qtbot, tmp_path)
    prev = seed_previous(store, "FH-0421", gain=10.6)
    drive(wiz, sim, probe_id="FH-0421", method="daq", step_mm=0.04, n=20, channel="FV")
    assert wiz.currentPage() is wiz.saved_page
    rec = store.load(wiz.saved_path)
    assert rec.accepted, rec.reason
    assert rec.method == "daq" and rec.channel == "FV" and rec.operator == "A. Operator"
    assert len(rec.points) == 20 and all(p.n_samples == 1000 for p in rec.points)
    # DAQ auto-range recovers the true gain within 1 % (100-seed study, tests/test_fit.py)
    assert rec.gain_v_per_mm == pytest.approx(sim["stage"].true_gain_v_per_mm, rel=0.01)
    assert rec.previous["id"] == prev.id
    assert rec.previous["change_pct"] == pytest.approx(
        100 * (rec.gain_v_per_mm / prev.gain_v_per_mm - 1), rel=1e-9)
    assert "V/mm vs" in wiz.result_page.comparison.text()
    settings = AppSettings.load(settings_path)
    ch = settings.channel("FV")
    assert ch.probe_gain_v_per_m == pytest.approx(rec.gain_v_per_m)
    assert ch.calibration_id == rec.id and ch.probe_id == "FH-0421"
    assert "now uses" in wiz.saved_page.text.text()
    assert not wiz.points_page.timer.isActive()


def test_wizard___multimeter_20_readings___typed_volts_beyond_10v_accepted(qtbot, tmp_path):
    wiz, sim, store, _ = _wizard(qtbot, tmp_path)
    drive(wiz, sim, probe_id="RV-0007", method="multimeter", step_mm=0.1, n=20, channel="RV")
    rec = store.load(wiz.saved_path)
    assert rec.accepted, rec.reason
    assert min(p.volts for p in rec.points) < -18.0  # saturation seen, beyond the DAQ's 10 V
    # multimeter auto-range recovers the true gain within 0.5 % (100-seed study)
    assert rec.gain_v_per_mm == pytest.approx(sim["stage"].true_gain_v_per_mm, rel=0.005)
    assert rec.range["first_point"] >= 2 and rec.range["last_point"] <= 18
    assert rec.previous is None and "none accepted" in wiz.result_page.comparison.text()
    data = json.loads(wiz.saved_path.read_text(encoding="utf-8"))
    assert data["points"][0]["micrometer_mm"] == 5.0 and data["shim_mm"] == 0.0127


def test_wizard___bent_probe___rejected_and_gain_not_pushed(qtbot, tmp_path):
    wiz, sim, store, settings_path = _wizard(qtbot, tmp_path, curve=ProbeCurve(bend_per_mm=0.15))
    drive(wiz, sim, probe_id="FH-BAD", method="multimeter", step_mm=0.1, n=20)
    assert wiz.result_page.verdict.text() == "REJECTED"
    assert not wiz.result_page.push.isEnabled()
    rec = store.load(wiz.saved_path)
    assert not rec.accepted and rec.reason.startswith("rejected: ")
    assert store.latest_accepted("FH-BAD") is None
    assert not settings_path.exists()


def test_wizard___refused_readings___shown_with_point_and_reason(qtbot, tmp_path):
    wiz, sim, store, _ = _wizard(qtbot, tmp_path)
    wiz.setup_page.probe.setCurrentText("FH-0421")
    wiz.setup_page.daq.setChecked(True)
    wiz.next()
    wiz.next()
    page = wiz.points_page
    for r in (5.0, 5.1, 5.2):
        page.reading.setValue(r)
        assert page.record_point()
    page.reading.setValue(5.2)
    assert not page.record_point()
    assert "point 4: micrometer reading 5.2 mm repeats" in page.error.text()
    page.reading.setValue(5.15)
    assert not page.record_point()
    assert "reverses direction" in page.error.text()
    page.reading.setValue(6.2)  # 1.21 mm: the DAQ clips
    assert not page.record_point()
    assert "±10 V input limit" in page.error.text()
    assert len(wiz.session.readings) == 3 and page.table.rowCount() == 3
    page.remove_last()
    assert page.table.rowCount() == 2 and not page.isComplete()


def test_wizard___range_page_manual_choices___fit_follows(qtbot, tmp_path):
    wiz, sim, store, _ = _wizard(qtbot, tmp_path)
    wiz.setup_page.probe.setCurrentText("FH-0421")
    wiz.next()
    wiz.next()
    page = wiz.points_page
    for k in range(20):
        page.reading.setValue(5.0 + 0.1 * k)
        sim["on_reading"](page.reading.value())
        page.volts.setText(f"{sim['multimeter']():.3f}")
        assert page.record_point(), page.error.text()
    wiz.next()
    rp = wiz.range_page
    assert rp.isComplete() and "automatic" in rp.summary.text()
    rp.by_drop.setChecked(True)
    rp.dfirst.setValue(0)
    rp.dlast.setValue(0)
    assert wiz.session.drop == (0, 0)
    assert wiz.current_result().decision.accepted is False  # saturation included
    rp.by_gap.setChecked(True)
    rp.gmin.setValue(0.3)
    rp.gmax.setValue(0.35)
    assert not rp.isComplete() and "at least 3 are needed" in rp.error.text()
    rp.gmax.setValue(1.2)
    assert rp.isComplete()
    assert wiz.current_result().range.gap_min_mm == pytest.approx(0.3127)


@pytest.mark.parametrize("argv,daq", [([], False), (["wizard", "--simulated"], True)])
def test_rigcal_without_command___opens_the_wizard(qtbot, argv, daq):
    from PySide6 import QtCore, QtWidgets

    from calibration.cli import main

    seen = []

    def close_it():
        for w in QtWidgets.QApplication.topLevelWidgets():
            if isinstance(w, CalibrationWizard) and w.isVisible():
                seen.append((w.windowTitle(), w.setup_page.daq.isEnabled()))
                w.close()

    app = QtWidgets.QApplication.instance()
    QtCore.QTimer.singleShot(300, close_it)
    QtCore.QTimer.singleShot(10_000, app.quit)  # safety net: never hang the suite
    assert main(argv) == 0
    # without an NI device the plain wizard has no DAQ source (multimeter only)
    assert seen == [("rigcal — probe calibration", daq)]


def test_wizard___meter_hook___prefills_typed_voltage_after_reading(qtbot, tmp_path):
    store = CalibrationStore(tmp_path / "cal")
    sim = simulated_setup(seed=2)
    wiz = CalibrationWizard(store, source=sim["source"], on_shim=sim["on_shim"],
                            on_reading=sim["on_reading"], meter=sim["multimeter"])
    qtbot.addWidget(wiz)
    wiz.show()
    wiz.setup_page.probe.setCurrentText("FH-0421")
    wiz.next()
    wiz.next()
    page = wiz.points_page
    page.reading.setValue(5.5)
    page.reading.editingFinished.emit()
    # the stage moved to 0.51 mm of gap: the meter reads about -(0.8 + 10.8 * 0.51) V
    assert float(page.volts.text()) == pytest.approx(-(0.8 + 10.8 * 0.5127), abs=0.05)


def test_wizard___mistyped_voltage___verdict_lists_the_suspect_point(qtbot, tmp_path):
    wiz, sim, store, _ = _wizard(qtbot, tmp_path)
    wiz.setup_page.probe.setCurrentText("FH-0421")
    wiz.next()
    wiz.next()
    page = wiz.points_page
    for k in range(20):
        page.reading.setValue(5.0 + 0.1 * k)
        sim["on_reading"](page.reading.value())
        v = sim["multimeter"]() + (0.5 if k == 9 else 0.0)  # point 10 typed 0.5 V off
        page.volts.setText(f"{v:.3f}")
        assert page.record_point(), page.error.text()
    wiz.next()
    wiz.next()
    items = [wiz.result_page.checks.item(i).text() for i in range(wiz.result_page.checks.count())]
    assert wiz.result_page.verdict.text() == "REJECTED"
    assert any(t.startswith("⚠ point 10 departs from its neighbours") for t in items)


def test_wizard___no_gain_sink_given___push_off_and_said_so(qtbot, tmp_path):
    store = CalibrationStore(tmp_path / "cal")
    sim = simulated_setup(seed=5)
    wiz = CalibrationWizard(store, source=sim["source"], on_shim=sim["on_shim"],
                            on_reading=sim["on_reading"], n_samples=1000,
                            channels=("FH", "FV"))
    qtbot.addWidget(wiz)
    wiz.show()
    assert [wiz.setup_page.channel.itemText(i) for i in range(2)] == ["FH", "FV"]
    drive(wiz, sim, probe_id="FH-0421", method="daq", step_mm=0.04, n=20, channel="FV")
    rec = store.load(wiz.saved_path)
    assert rec.accepted and not wiz.result_page.push.isEnabled()
    assert "No acquisition settings were given" in wiz.result_page.push_label.text()
    assert "settings were not changed" in wiz.saved_page.text.text()


def test_wizard___residual_limit___computed_for_the_range_shown_in_title_band_and_summary(
        qtbot, tmp_path):
    wiz, sim, store, _ = _wizard(qtbot, tmp_path)
    drive(wiz, sim, probe_id="FH-0421", method="multimeter", step_mm=0.1, n=20)
    result = wiz.current_result()
    check = next(c for c in result.decision.checks if c.name == "worst_residual_mm")
    limit_um = check.limit * 1e3
    tol_mv = check.limit * result.fit.gain_v_per_mm * 1e3
    for plot in (wiz.range_page.plot, wiz.result_page.plot):
        title = plot.residual_title
        assert f"±{tol_mv:.0f} mV = {limit_um:.1f} µm of gap for this range" in title, title
        assert sorted(b.value() for b in plot.resid_band) == pytest.approx([-tol_mv, tol_mv])
    assert f"limit {tol_mv:.0f} mV = {limit_um:.1f} µm of gap" in wiz.range_page.summary.text()
