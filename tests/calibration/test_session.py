"""The wizard's model (no Qt), rigdaq's voltage sources for it, and the settings push."""

from __future__ import annotations

import pytest

from calibration.points import CalibrationInputError
from calibration.records import CalibrationStore
from calibration.session import CalibrationSession, Reading, VoltageSource
from hardware_mock.probe_stage import ProbeCurve, ProbeStage
from rigdaq.backends import open_backend
from rigdaq.engine import AcquisitionEngine
from rigdaq.probe_calibration import BackendVoltageSource, EngineVoltageSource
from rigdaq.settings import AppSettings, probe_gains_from_calibration, push_gain_to_settings


def _session_on_stage(stage: ProbeStage, n: int = 20) -> CalibrationSession:
    s = CalibrationSession(probe_id="FV-0102", channel="FV", method="daq")
    stage.set_shim(s.shim_mm)
    for k in range(n):
        stage.move_to(5.0 + 0.04 * k)
        s.add(Reading(stage.reading_mm, *stage.measure(500)))
    return s


def test_session___daq_readings_from_stage___accepted_true_gain(tmp_path) -> None:
    stage = ProbeStage(seed=11)
    assert isinstance(stage, VoltageSource)  # the stage is a voltage source as it stands
    s = _session_on_stage(stage)
    rec = s.record(CalibrationStore(tmp_path))
    assert rec.accepted
    assert rec.gain_v_per_mm == pytest.approx(stage.true_gain_v_per_mm, rel=0.01)
    assert rec.points[3].n_samples == 500


def test_session___bad_reading___refused_and_not_kept() -> None:
    s = _session_on_stage(ProbeStage(seed=1), n=4)
    with pytest.raises(CalibrationInputError, match=r"point 5: micrometer reading 5\.08 mm "
                                                    r"reverses direction"):
        s.add(Reading(5.08, -1.0, 0.004, 500))
    with pytest.raises(CalibrationInputError, match=r"point 5: DAQ voltage \+10\.000 V is at"):
        s.add(Reading(5.5, 10.0, 0.0, 500))
    assert len(s.readings) == 4


def test_session___too_few_points_or_no_probe___clear_errors(tmp_path) -> None:
    s = _session_on_stage(ProbeStage(seed=1), n=2)
    with pytest.raises(CalibrationInputError, match=r"2 calibration point\(s\): at least 3"):
        s.result()
    s.probe_id = " "
    with pytest.raises(CalibrationInputError, match="probe id is empty"):
        s.record(CalibrationStore(tmp_path))


def test_backend_source___rigdaq_mock_backend___averages_chosen_channel() -> None:
    # the simulated rig at rest: probes sit at their DC gap (~0.45 mm x 11 V/mm)
    src = BackendVoltageSource(open_backend("mock", AppSettings(), fast=True, seed=3), "FV")
    try:
        assert isinstance(src, VoltageSource)
        mean, std, n = src.measure(4000)
        assert n == 4000 and -6.0 < mean < -4.0 and 0 < std < 0.05
        src.select_channel("RH")
        assert src.measure(1000)[2] == 1000
        with pytest.raises(CalibrationInputError, match=r"channel 'XX' is not acquired"):
            src.select_channel("XX")
    finally:
        src.close()


def test_push_gain___accepted_record___written_to_app_settings(tmp_path) -> None:
    rec = _session_on_stage(ProbeStage(seed=2)).record(CalibrationStore(tmp_path / "cal"))
    path = tmp_path / "settings.json"
    msg = push_gain_to_settings(rec, "FV", path)
    ch = AppSettings.load(path).channel("FV")
    assert ch.probe_gain_v_per_m == pytest.approx(rec.gain_v_per_m)
    assert ch.calibration_id == rec.id and ch.probe_id == "FV-0102"
    assert "channel FV (ai1)" in msg
    # the acquisition side's own loader finds the same gain in the record folder
    store = CalibrationStore(tmp_path / "cal")
    store.save(rec)
    fresh = AppSettings()
    fresh.channel("FV").probe_id = "FV-0102"
    probe_gains_from_calibration(fresh, store)
    assert fresh.channel("FV").probe_gain_v_per_m == pytest.approx(rec.gain_v_per_m)
    assert fresh.channel("FV").calibration_id == rec.id


def test_push_gain___rejected_record___refused(tmp_path) -> None:
    stage = ProbeStage(ProbeCurve(bend_per_mm=0.3), seed=2)
    rec = _session_on_stage(stage).record(CalibrationStore(tmp_path))
    assert not rec.accepted
    with pytest.raises(ValueError, match="was rejected"):
        push_gain_to_settings(rec, "FV", tmp_path / "settings.json")
    assert not (tmp_path / "settings.json").exists()


def test_engine_source___running_acquisition_engine___averages_new_samples() -> None:
    settings = AppSettings()
    engine = AcquisitionEngine(open_backend("mock", settings, speed=1.0, seed=4), settings,
                               ring_seconds=2.0)
    engine.start()
    try:
        src = EngineVoltageSource(engine, "RV")
        assert isinstance(src, VoltageSource)
        before = engine.ring.end
        mean, std, n = src.measure(2000)
        assert n == 2000 and engine.ring.end >= before + 2000  # samples taken after the call
        assert -6.0 < mean < -4.0 and 0 < std < 0.05  # probe at its ~0.45 mm DC gap
        src.select_channel("nope")
        with pytest.raises(CalibrationInputError, match=r"channel 'nope' is not acquired"):
            src.measure(10)
    finally:
        engine.stop()
    assert not engine.running
