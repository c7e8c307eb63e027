"""The real main window on the mock backend, driven with pytest-qt (offscreen).

Each test builds the world the way ``rigdaq`` does (:func:`rigdaq.gui.app.build_world`)
on the simulated rig, faster than real time, and checks what the operator would
see — curve data equal to the live state, lights, refused settings — and what
lands in the recording.  The autouse ``no_dangling_threads`` fixture fails any
test that leaves the reader, recorder or live thread running.
"""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest
from PySide6 import QtCore

from postproc.phase import runs_with_main
from postproc.recording import open_recording
from rigdaq.gui.app import build_world, make_window, parser
from rigdaq.gui.main_window import VIEW_NAMES
from rigdaq.settings import AppSettings

WAIT_MS = 15_000  # generous: 2 shared cores, other test suites running


@pytest.fixture
def make(qtbot, tmp_path, monkeypatch):
    """Factory: a started window on the mock rig (scenario, speed × real time)."""
    windows = []
    monkeypatch.setenv("RIGCAL_DIR", str(tmp_path / "cal"))  # never the user's records

    def factory(scenario: str = "dwell", speed: float = 4.0, settings: AppSettings | None = None,
                config=None):
        s = settings or AppSettings()
        s.saving.folder = str(tmp_path / "data")
        s.saving.pretrigger_s = 0.5
        args = ["--backend", "mock", "--scenario", scenario, "--speed", str(speed)]
        if config is not None:
            args += ["--config", str(config)]
        world = build_world(parser().parse_args(args), settings=s,
                            live_kwargs={"period_s": 0.03})
        if config is None:
            world.settings_path = None
        w = make_window(world, refresh_ms=30, status_every=2)
        qtbot.addWidget(w)
        w.start_acquisition(restart=False)
        windows.append(w)
        return w

    yield factory
    for w in windows:
        w.close()


def _wait_state(qtbot, w, pred=lambda st: math.isfinite(st.speed_hz)):
    qtbot.waitUntil(lambda: w.live.latest() is not None and bool(pred(w.live.latest())),
                    timeout=WAIT_MS)
    return w.live.latest()


def _curve(item):
    """The data given to a curve (before pyqtgraph's clipping/downsampling for display)."""
    x, y = item.xData, item.yData
    return (np.zeros(0) if x is None else x), (np.zeros(0) if y is None else y)


def test_window___mock_dwell___backend_named_and_speed_shown(make, qtbot):
    w = make("dwell")
    st = _wait_state(qtbot, w)
    assert "Simulated rig" in w.backend_label.text()
    # the dwell scenario runs at 60 krpm; the pulse method is far better than 0.1 %
    assert st.speed_krpm == pytest.approx(60.0, rel=1e-3)
    qtbot.waitUntil(lambda: "krpm" in w.speed_panel.krpm.text()
                    and w.speed_panel.krpm.text() != "— krpm", timeout=WAIT_MS)
    shown = float(w.speed_panel.krpm.text().split()[0])
    assert shown == pytest.approx(60.0, rel=2e-3)
    # bar against the 120 krpm target: half full
    assert w.speed_panel.bar.value() == pytest.approx(600, abs=2)
    assert w.run_light.is_on


def test_views___each_main_view___curves_hold_the_live_state(make, qtbot):
    w = make("dwell")
    _wait_state(qtbot, w, lambda st: st.history.n_points >= 1 and st.orbits)
    for name in VIEW_NAMES:
        w.show_view(name)
        frames = w.frames
        qtbot.waitUntil(lambda f=frames: w.frames > f, timeout=WAIT_MS)
        st = w._state
        v = w.views[name]
        if name == "Time traces":
            x, y = _curve(v.sampled_curves["FH"])
            np.testing.assert_array_equal(y, st.trace_um["FH"])
            np.testing.assert_array_equal(x, st.trace_t_ms)
            assert _curve(v.triggered_pulse)[1].max() == pytest.approx(st.trig_pulse.max())
            assert st.trig_t_ms.size > 10
        elif name == "Spectra":
            x, y = _curve(v.curves["RV"])
            np.testing.assert_array_equal(y, st.spectrum_um["RV"])
            # the 1X marker line sits at the speed
            assert v.order_lines["RV"][1].value() == pytest.approx(st.speed_hz)
        elif name == "Orbits":
            x, y = _curve(v.avg_curves["Rear"])
            np.testing.assert_array_equal(x, st.orbits["Rear"].avg_x_um)
            kx, ky = st.orbits["Front"].keyphasor_um
            pts = v.keyphasors["Front"].getData()
            assert pts[0][0] == pytest.approx(kx) and pts[1][0] == pytest.approx(ky)
            assert all(a.isVisible() for a in v.arrows["Front"])
            assert "1X ellipse" in v.labels["Front"].toPlainText()
        elif name == "Bode":
            x, y = _curve(v.amp_curves["FV"])
            main = next(p for p, m in runs_with_main(st.history.speed_krpm) if m)
            np.testing.assert_array_equal(x, st.history.speed_krpm[main])
            np.testing.assert_array_equal(y, st.history.amp1x_um["FV"][main])
            assert "∠" in v.table.item(0, 0).text()
        elif name == "Cascade":
            img = v.image.image
            assert img is not None and img.shape == st.history.cascade_db["FH"].shape
            assert v.speed_marker.value() == pytest.approx(st.speed_krpm)
        elif name == "Centerline":
            x, y = _curve(v.xy_curves["Front"])
            np.testing.assert_array_equal(x, st.history.centerline_um["FH"])
            np.testing.assert_array_equal(y, st.history.centerline_um["FV"])


def test_record_and_snapshot___buttons___recording_holds_snapshot_and_settings(make, qtbot):
    w = make("dwell")
    _wait_state(qtbot, w)
    qtbot.mouseClick(w.saving.record_button, QtCore.Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: w.engine.status().recorded_samples > 100_000, timeout=WAIT_MS)
    qtbot.waitUntil(lambda: w.saving.record_light.is_on, timeout=WAIT_MS)
    assert w.saving.record_button.text() == "Stop recording"
    path = w.engine.status().recording_path
    qtbot.mouseClick(w.saving.snapshot_button, QtCore.Qt.MouseButton.LeftButton)
    assert w.saving.snapshot_light.is_on
    # the snapshot ends 0.2 s after the press; wait for the recorder to take it
    qtbot.waitUntil(lambda: len(w.engine.status().snapshots) >= 1, timeout=WAIT_MS)
    qtbot.waitUntil(
        lambda: "1" in w.status_panel.values["snapshots"].text(), timeout=WAIT_MS
    )
    assert str(path) in w.status_panel.values["file"].text()
    # timed save: every 0.2 s for 0.5 s -> snapshots at 0, 0.2, 0.4 s; green while active
    assert w.saving.timed_wait.set_value(0.2) == []
    assert w.saving.timed_duration.set_value(0.5) == []
    qtbot.mouseClick(w.saving.timed_button, QtCore.Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: w.saving.timed_light.is_on, timeout=WAIT_MS)
    qtbot.waitUntil(lambda: not w.saving.timed_light.is_on, timeout=WAIT_MS)
    qtbot.waitUntil(
        lambda: sum(s.reason == "timed" for s in w.engine.status().snapshots) == 3,
        timeout=WAIT_MS,
    )
    # speed-step saving is switched from its button (the dwell has no speed steps)
    assert w.saving.step_light.is_on and w.engine.speed_step_saving
    qtbot.mouseClick(w.saving.step_button, QtCore.Qt.MouseButton.LeftButton)
    assert not w.engine.speed_step_saving and not w.saving.step_light.is_on
    qtbot.mouseClick(w.saving.record_button, QtCore.Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: not w.saving.record_light.is_on, timeout=WAIT_MS)
    with open_recording(path) as rec:
        reasons = [s.reason for s in rec.snapshots]
        assert reasons.count("timed") == 3
        timed = [s for s in rec.snapshots if s.reason == "timed"]
        # 0.2 s apart at 100 kHz, 0.2 s long each
        assert [b.start - a.start for a, b in zip(timed[:-1], timed[1:], strict=True)] == [
            20_000, 20_000
        ]
        assert all(t.stop - t.start == 20_000 for t in timed)
        assert "pretrigger" in reasons
        snap = rec.snapshots[reasons.index("pretrigger")]
        # pre-trigger 0.5 s + snapshot 0.2 s at 100 kHz
        assert snap.stop - snap.start == 70_000
        assert rec.source == "mock" and "Simulated rig" in rec.settings["backend"]
        assert rec.settings["saving"]["pretrigger_s"] == 0.5
        assert rec.settings["tach"]["offset_v"] == pytest.approx(w.settings.tach.offset_v)
        assert rec.complete


def test_settings___invalid_values___refused_at_the_control_model_unchanged(make, qtbot):
    w = make("dwell")
    s = w.settings
    gain = w.probe_tab.gain["FH"]
    assert gain.set_value(0.0)  # 0 V/mm
    assert gain.error.isVisible() or gain.error.text()
    assert "probe gain must be > 0" in gain.error.text()
    assert s.channel("FH").probe_gain_v_per_m == 11_000.0
    assert gain.spin.value() == pytest.approx(11.0)  # snapped back
    # the old VI's Nyquist rule (docs/guide/hardware.md): 100 kHz at 120 krpm sees up to 25X
    assert w.daq_tab.nyquist.text().startswith("up to 25.0X at 120 krpm")
    rate = w.daq_tab.rate
    assert rate.set_value(200_000.0)
    assert "1000 to 102400 Hz" in rate.error.text()
    assert s.daq.rate_hz == 100_000.0
    thr = w.tach_tab.fields["threshold_v"]
    assert thr.set_value(20.0)
    assert "outside the signal range" in thr.error.text()
    assert s.tach.threshold_v == 1.5
    amp = w.amp_tab.gain["RV"]
    assert amp.set_value(-1.0)
    assert "amplifier gain must be > 0" in amp.error.text()
    # unchecking the tach line is refused too
    w.daq_tab.line_boxes["ai4"].setChecked(False)
    assert w.daq_tab.line_boxes["ai4"].isChecked()
    assert "tach line must be enabled" in w.daq_tab.lines_error.text()


def test_settings___valid_tach_and_gain_edits___reach_live_model_and_engine(make, qtbot):
    w = make("dwell")
    st0 = _wait_state(qtbot, w)
    assert w.tach_tab.fields["threshold_v"].set_value(1.0) == []
    assert w.settings.tach.threshold_v == 1.0
    assert w.live.tach.threshold_v == 1.0
    assert w.engine.settings.tach.threshold_v == 1.0
    assert not w.channels_changed()
    # doubling the FV probe gain halves the displayed FV amplitude
    amp0 = st0.phasors["FV"][1.0][0]
    assert w.probe_tab.gain["FV"].set_value(22.0) == []
    seq = w.live.latest().seq
    st = _wait_state(qtbot, w, lambda st: st.seq > seq + 1 and "FV" in st.phasors)
    # the dwell's 1X is steady; 2 % covers noise and window-to-window change
    assert st.phasors["FV"][1.0][0] == pytest.approx(amp0 / 2, rel=2e-2)
    # the running engine keeps its channels; recording now says so
    assert w.channels_changed()
    assert w.start_recording() is not None
    assert "Stop and Start" in w.saving.message.text()
    w.stop_recording()
    # the tachometer tab shows the pulse train and the shifted raw signal
    w.show_view("Tachometer")
    qtbot.waitUntil(lambda: _curve(w.tach_tab.pulse_curve)[1].size > 0, timeout=WAIT_MS)
    st = w._state
    np.testing.assert_array_equal(_curve(w.tach_tab.pulse_curve)[1], st.trace_pulse)
    assert set(np.unique(st.trace_pulse)) <= {0.0, w.settings.tach.scale}
    np.testing.assert_allclose(_curve(w.tach_tab.shifted_curve)[1],
                               st.tach_raw_v + w.settings.tach.offset_v)
    assert w.tach_tab.threshold_line.value() == 1.0


def test_probe_tab___live_levels___volts_gap_and_ok_shown(make, qtbot):
    w = make("dwell")
    w.show_view("Probes")
    qtbot.waitUntil(lambda: "mm" in w.probe_tab.gap["FH"].text(), timeout=WAIT_MS)
    lv = w._state.levels["FH"]
    # the mock sets its probes at ~0.45 mm (contract §2)
    assert lv.gap_mm == pytest.approx(0.45, abs=0.03)
    assert f"{lv.gap_mm:.3f} mm" == w.probe_tab.gap["FH"].text()
    assert w.probe_tab.saturation["FH"].text() == "OK"


def test_probe_tab___saturation_scenario___warns_near_10v(make, qtbot):
    # FH set at 0.9 mm gap: ~−9.9 V DC, clipping near the critical
    w = make("saturation", speed=8.0)
    w.show_view("Probes")
    qtbot.waitUntil(
        lambda: w._state is not None and w._state.levels["FH"].near_saturation, timeout=WAIT_MS
    )
    qtbot.waitUntil(
        lambda: "10 V" in w.probe_tab.saturation["FH"].text(), timeout=WAIT_MS
    )
    assert w.probe_tab.saturation["RV"].text() == "OK"


def test_calibration___accepted_record___loads_probe_gain(make, qtbot, tmp_path):
    from calibration.fit import calibrate
    from calibration.points import CalPoint
    from calibration.records import CalibrationRecord, CalibrationStore

    gaps = np.arange(0.10, 1.001, 0.05)
    points = [CalPoint(index=i + 1, gap_mm=float(g), volts=float(-7.9 * g - 0.3))
              for i, g in enumerate(gaps)]
    result = calibrate(points)
    rec = CalibrationRecord.from_result(result, probe_id="P-17", channel="FH")
    assert rec.accepted
    store = CalibrationStore(tmp_path / "cal")
    store.save(rec)
    w = make("dwell")
    w.calibration_store = store
    w.probe_tab._load_calibration = w._load_calibration
    w.probe_tab.probe_id["FH"].setText("P-17")
    w.probe_tab.probe_id["FH"].editingFinished.emit()
    assert w.settings.channel("FH").probe_id == "P-17"
    w.probe_tab.load_button.setEnabled(True)
    qtbot.mouseClick(w.probe_tab.load_button, QtCore.Qt.MouseButton.LeftButton)
    assert w.settings.channel("FH").probe_gain_v_per_m == pytest.approx(7900.0, rel=1e-6)
    assert w.settings.channel("FH").calibration_id == rec.id
    assert w.probe_tab.gain["FH"].spin.value() == pytest.approx(7.9)
    assert "7.900 V/mm" in w.probe_tab.load_report.text()
    assert "no probe id" in w.probe_tab.load_report.text()  # the other three


def test_settings___persist_between_runs___saved_on_close_and_reloaded(make, qtbot, tmp_path):
    cfg = tmp_path / "settings.json"
    w = make("dwell", config=cfg)
    assert w.daq_tab.target.set_value(95.0) == []
    assert w.speed_panel.target_krpm == 95.0
    w.close()
    assert AppSettings.load(cfg).target_speed_krpm == 95.0
    # the next run starts with them
    w2 = make("dwell", settings=AppSettings.load(cfg), config=cfg)
    assert w2.daq_tab.target.spin.value() == 95.0


def test_stop_start___new_rate___engine_rebuilt_at_coerced_rate(make, qtbot):
    w = make("dwell")
    _wait_state(qtbot, w)
    qtbot.mouseClick(w.run_button, QtCore.Qt.MouseButton.LeftButton)  # stop
    assert not w.engine.running
    assert w.daq_tab.rate.set_value(51_200.0) == []
    qtbot.mouseClick(w.run_button, QtCore.Qt.MouseButton.LeftButton)  # start
    assert w.engine.running
    assert w.engine.sample_rate_hz == 51_200.0
    st = _wait_state(qtbot, w, lambda st: st.sample_rate_hz == 51_200.0
                     and math.isfinite(st.speed_hz))
    assert st.speed_krpm == pytest.approx(60.0, rel=1e-3)


def test_close___while_recording___file_closed_and_no_thread_left(make, qtbot):
    w = make("dwell")
    _wait_state(qtbot, w)
    path = w.start_recording()
    assert path is not None
    qtbot.waitUntil(lambda: w.engine.status().recorded_samples > 50_000, timeout=WAIT_MS)
    w.close()
    names = [t.name for t in threading.enumerate()]
    assert not [n for n in names if n.startswith("rigdaq")], names
    assert not w.engine.running and not w.live.running
    with open_recording(path) as rec:
        assert rec.complete and rec.n_samples >= 50_000


def test_replay___recorded_file___backend_named_and_views_update(make, qtbot, tmp_path):
    from rigdaq.backends import MockBackend
    from rigdaq.engine import AcquisitionEngine

    s = AppSettings()
    eng = AcquisitionEngine(MockBackend(s, scenario="dwell", speed=math.inf, duration_s=3.0), s)
    eng.start()
    path = eng.start_recording(tmp_path / "dwell_0001.h5")
    eng.wait(60)
    eng.stop()
    settings = AppSettings()
    settings.saving.folder = str(tmp_path / "out")
    world = build_world(
        parser().parse_args(["--backend", "replay", "--replay", str(path), "--speed", "2"]),
        settings=settings,
    )
    world.settings_path = None
    w = make_window(world)
    qtbot.addWidget(w)
    w.start_acquisition(restart=False)
    try:
        assert w.backend_label.text() == "Replay: dwell_0001.h5"
        st = _wait_state(qtbot, w)
        assert st.speed_krpm == pytest.approx(60.0, rel=1e-3)
    finally:
        w.close()


def test_test_info___saving_panel_and_tab___one_field_refused_when_bad_stored_in_recording(
        make, qtbot):
    w = make("dwell")
    _wait_state(qtbot, w)
    assert w.saving.test_id.set_text("  coast-07 ") == []
    assert w.settings.metadata.test_id == "coast-07"
    # the Test info tab shows the same field
    assert w.test_tab.fields["test_id"].edit.text() == "coast-07"
    assert w.test_tab.fields["operator"].set_text("A. Lab") == []
    assert w.test_tab.fields["notes"].set_text("new rear bearing") == []
    # too long, or a control character: refused at the control, model unchanged
    problems = w.saving.test_id.set_text("x" * 65)
    assert problems == ["must be at most 64 characters, got 65"]
    assert "Refused: must be at most 64 characters" in w.saving.test_id.error.text()
    assert w.saving.test_id.edit.text() == "coast-07" == w.settings.metadata.test_id
    operator = w.test_tab.fields["operator"]
    assert operator.set_text("A.\x07Lab")
    assert w.settings.metadata.operator == "A. Lab" == operator.edit.text()
    assert operator.set_text("B. Lab") == []
    assert not operator.error.isVisible()
    # an edit in the tab shows in the Saving panel
    assert w.test_tab.fields["test_id"].set_text("coast-08") == []
    assert w.saving.test_id.edit.text() == "coast-08"
    path = w.start_recording()
    assert path is not None
    qtbot.waitUntil(lambda: w.engine.status().recorded_samples > 20_000, timeout=WAIT_MS)
    w.stop_recording()
    with open_recording(path) as rec:
        md = rec.metadata
    assert (md.test_id, md.operator, md.notes) == ("coast-08", "B. Lab", "new rear bearing")


def test_probe_tab___typed_gain___calibration_id_cleared(make, qtbot):
    w = make("dwell")
    ch = w.settings.channel("RH")
    ch.calibration_id = "RH-1-20260302T093000Z"
    w.probe_tab.refresh()
    assert w.probe_tab.cal["RH"].text() == "RH-1-20260302T093000Z"
    assert w.probe_tab.gain["RH"].set_value(9.5) == []
    # the typed gain did not come from that record: the recording must not say it did
    assert ch.probe_gain_v_per_m == pytest.approx(9500.0) and ch.calibration_id == ""
    assert w.probe_tab.cal["RH"].text() == "none"


# QWizard asks the window system to propagate size hints (and to raise it when opened
# again); the offscreen platform cannot and says so: a platform artefact.
@pytest.mark.qt_log_ignore(r"This plugin does not support (propagateSizeHints|raise)")
def test_calibrate_action___wizard_on_the_running_rig___accepted_gain_in_the_live_settings(
        make, qtbot):
    from calibration.cli import simulated_setup
    from hardware_mock.probe_stage import ProbeCurve
    from tests.calibration.wizard_driver import drive

    w = make("dwell", speed=1.0)  # the dwell's 20 s of signal outlast the wizard
    st0 = _wait_state(qtbot, w, lambda st: "FV" in st.phasors and "FH" in st.phasors)
    ratio0 = st0.phasors["FV"][1.0][0] / st0.phasors["FH"][1.0][0]
    gain0 = w.engine.channels[1].probe_gain_v_per_m  # the live view starts on these channels
    assert w.calibrate_action.isEnabled() and w.probe_tab.calibrate_button.isEnabled()
    qtbot.mouseClick(w.probe_tab.calibrate_button, QtCore.Qt.MouseButton.LeftButton)
    wiz = w.wizard
    assert wiz is not None and wiz.isVisible()
    assert wiz.windowModality() == QtCore.Qt.WindowModality.WindowModal
    w.calibrate_action.trigger()
    assert w.wizard is wiz  # one wizard at a time
    assert wiz.channels == ("FH", "FV", "RH", "RV")
    assert wiz.source.describe().startswith("rigdaq engine (Simulated rig")
    # the bench: an 8 V/mm probe on the simulated stage, read with the multimeter
    bench = simulated_setup(seed=5, curve=ProbeCurve(gain_v_per_mm=8.0))
    drive(wiz, bench, probe_id="FV-0042", method="multimeter", step_mm=0.1, n=20, channel="FV")
    # the DAQ readout of the points page averaged the running engine's FV samples
    live_v = float(wiz.points_page.live.text().split()[0])
    assert live_v == pytest.approx(w.live.latest().levels["FV"].mean_v, abs=0.02)
    rec = wiz.saved_record
    assert rec.accepted, rec.reason
    assert rec.gain_v_per_mm == pytest.approx(8.0, rel=0.02)
    ch = w.settings.channel("FV")
    assert ch.probe_gain_v_per_m == rec.gain_v_per_m
    assert ch.calibration_id == rec.id and ch.probe_id == "FV-0042"
    assert w.calibration_store.latest_accepted("FV-0042").id == rec.id  # the app's store
    assert "now uses" in wiz.saved_page.text.text()
    assert w.probe_tab.cal["FV"].text() == rec.id
    assert w.probe_tab.gain["FV"].spin.value() == pytest.approx(rec.gain_v_per_mm, abs=5e-4)
    assert rec.id in w.statusBar().currentMessage()
    # the live view converts FV with the new gain at once: the amplitude scales by the ratio
    assert w.engine.running
    # the live model converts with the new gain from its next analysis of fresh samples;
    # paced states in between reuse the last analysis (same phasors, new seq), so wait
    # for a state analysed from a window that starts after the change
    qtbot.waitUntil(lambda: w.engine.settings.channel("FV").calibration_id == rec.id,
                    timeout=WAIT_MS)
    n0 = w.engine.status().samples_acquired
    st = _wait_state(qtbot, w, lambda st: "FV" in st.phasors and "FH" in st.phasors
                     and st.end_index - st.window_s * st.sample_rate_hz > n0)
    # FV against FH (whose gain did not change), so a slow machine whose wizard outlasts
    # the dwell and reads the start of the coast-down still compares like with like; the
    # orbit's FV/FH ratio is steady there, 2 % covers noise and window-to-window change
    ratio = st.phasors["FV"][1.0][0] / st.phasors["FH"][1.0][0]
    assert ratio == pytest.approx(ratio0 * gain0 / rec.gain_v_per_m, rel=2e-2)
    assert w.engine.settings.channel("FV").calibration_id == rec.id
    wiz.accept()
    assert w.wizard is None
