"""Settings model: defaults, validation messages, JSON persistence, PCI-4472 rate rule."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from calibration import CalibrationStore
from calibration.fit import calibrate
from calibration.points import CalPoint, points_from_micrometer
from calibration.records import CalibrationRecord
from hardware_mock.probe_stage import ProbeCurve, ProbeStage
from rigdaq.settings import (
    AI_LINES,
    AppSettings,
    SettingsError,
    default_config_path,
    pci4472_coerced_rate,
    probe_gains_from_calibration,
)


def _fields(problems):
    return [f for f, _ in problems]


def test_defaults___validate___no_problems_and_five_rig_channels():
    s = AppSettings()
    assert s.validate() == []
    infos = s.channel_infos()
    assert [c.name for c in infos] == ["FH", "FV", "RH", "RV", "TACH"]
    assert [c.physical_channel for c in infos] == [f"Dev1/ai{i}" for i in range(5)]
    # Horizontal probes face -X on the rig, so their amplifier channel is inverted.
    assert [c.inverted for c in infos] == [True, False, True, False, False]
    assert s.daq.block_samples() == 10_000
    assert s.target_speed_krpm == 120.0


def test_spare_lines___enabled___appear_after_tach_in_order():
    s = AppSettings()
    s.daq.channels = ["ai0", "ai1", "ai2", "ai3", "ai4", "ai6"]
    assert [c.physical_channel for c in s.channel_infos()][-1] == "Dev1/ai6"


@pytest.mark.parametrize(
    ("rate", "expected"),
    [
        (100_000.0, 100_000.0),  # 100 kHz is an exact multiple of 102.4 kHz / 2**29
        (102_400.0, 102_400.0),
        (51_200.0, 51_200.0),
        (1_000.0, 1_000.0),
    ],
)
def test_pci4472_rate___exact_steps___unchanged(rate, expected):
    assert pci4472_coerced_rate(rate) == expected


def test_pci4472_rate___between_steps___next_higher_step():
    step_hi = 102_400.0 / 2**29
    step_lo = 51_200.0 / 2**29
    r = pci4472_coerced_rate(100_000.00005)
    assert 100_000.00005 < r <= 100_000.0 + step_hi + 1e-9
    r = pci4472_coerced_rate(10_000.00001)
    assert 10_000.00001 < r <= 10_000.0 + step_lo + 1e-9


@pytest.mark.parametrize("rate", [200_000.0, 999.0, 0.0, float("nan")])
def test_rate___board_cannot_make_it___problem_at_daq_rate(rate):
    s = AppSettings()
    s.daq.rate_hz = rate
    problems = s.validate()
    assert _fields(problems) == ["daq.rate_hz"]
    assert "1000 to 102400 Hz" in problems[0][1]
    with pytest.raises(ValueError, match="daq.rate_hz"):
        pci4472_coerced_rate(rate)


@pytest.mark.parametrize("gain", [0.0, -1.0])
def test_gains___zero_or_negative___problem_names_the_channel_field(gain):
    s = AppSettings()
    s.channel("FV").amp_gain = gain
    s.channel("RH").probe_gain_v_per_m = gain
    assert _fields(s.validate()) == ["channels.FV.amp_gain", "channels.RH.probe_gain_v_per_m"]
    with pytest.raises(SettingsError, match="channels.FV.amp_gain"):
        s.channel_infos()


def test_tach_threshold___outside_shifted_signal_range___problem_at_threshold():
    s = AppSettings()
    s.tach = replace(s.tach, threshold_v=15.0)  # offset 4.8 V: signal spans -5.2..14.8 V
    problems = s.validate()
    assert _fields(problems) == ["tach.threshold_v"]
    assert "outside the signal range" in problems[0][1]


def test_timed_save___below_old_vi_minimum___problems_for_wait_and_duration():
    s = AppSettings()
    s.saving.timed_wait_s = 0.05
    s.saving.timed_duration_s = 0.0
    assert _fields(s.validate()) == ["saving.timed_wait_s", "saving.timed_duration_s"]


def test_channels___tach_line_disabled___problem_at_daq_channels():
    s = AppSettings()
    s.daq.channels = ["ai0", "ai1", "ai2", "ai3"]
    assert _fields(s.validate()) == ["daq.channels"]
    s.daq.channels = ["ai0", "ai9"]
    assert "unknown line" in s.validate()[0][1]


def test_json___save_then_load___same_settings(tmp_path):
    s = AppSettings()
    s.daq.rate_hz = 51_200.0
    s.daq.channels.append("ai5")
    s.channel("FH").probe_gain_v_per_m = 7_870.0
    s.channel("FH").probe_id = "BN-1234"
    s.saving.prefix = "coast"
    s.tach = replace(s.tach, threshold_v=2.0)
    path = s.save(tmp_path / "a" / "settings.json")
    back = AppSettings.load(path)
    assert json.dumps(back.to_dict()) == json.dumps(s.to_dict())
    assert back.channel("FH").probe_gain_v_per_m == 7_870.0
    assert back.tach.threshold_v == 2.0


def test_config_path___env_override___used_by_save_and_load(tmp_path, monkeypatch):
    monkeypatch.setenv("RIGDAQ_CONFIG_DIR", str(tmp_path / "cfg"))
    assert default_config_path() == tmp_path / "cfg" / "settings.json"
    assert AppSettings.load().validate() == []  # missing file -> defaults
    s = AppSettings()
    s.target_speed_krpm = 90.0
    s.save()
    assert AppSettings.load().target_speed_krpm == 90.0


def test_load___unknown_field___error_names_file_and_field(tmp_path):
    p = tmp_path / "settings.json"
    p.write_text(json.dumps({"daq": {"rate": 100_000}}))
    with pytest.raises(SettingsError, match=r"settings\.json.*'rate'.*daq"):
        AppSettings.load(p)


def test_load___not_json___error_names_file(tmp_path):
    p = tmp_path / "settings.json"
    p.write_text("{not json")
    with pytest.raises(SettingsError, match="settings.json: not a readable settings file"):
        AppSettings.load(p)


def test_load___wrong_type___error_names_field(tmp_path):
    p = tmp_path / "settings.json"
    p.write_text(json.dumps({"saving": {"snapshot_s": "long"}}))
    with pytest.raises(SettingsError, match="saving.snapshot_s must be a number"):
        AppSettings.load(p)


def _line_record(probe_id: str, gain_v_per_mm: float, bend_per_mm: float = 0.0):
    """A record fitted to an ideal (or bent) probe line, through the real fit."""
    gaps = np.arange(0.10, 1.001, 0.05)
    points = [CalPoint(index=i + 1, gap_mm=float(g),
                       volts=float(-gain_v_per_mm * g * (1 + bend_per_mm * g) - 0.3))
              for i, g in enumerate(gaps)]
    return CalibrationRecord.from_result(calibrate(points), probe_id=probe_id, channel="FH")


class _Store:
    """Minimal collaborator with the calibration store's lookup method."""

    def __init__(self, records):
        self.records = records

    def latest_accepted(self, probe_id):
        return self.records.get(probe_id)


def test_probe_gains___store_has_records___gains_and_ids_set():
    s = AppSettings()
    s.channel("FH").probe_id = "P1"
    s.channel("FV").probe_id = "P2"
    rec = _line_record("P1", 7.9)
    report = dict(probe_gains_from_calibration(s, _Store({"P1": rec})))
    assert s.channel("FH").probe_gain_v_per_m == pytest.approx(7_900.0, rel=1e-9)
    assert s.channel("FH").calibration_id == rec.id
    assert s.channel("FV").probe_gain_v_per_m == 11_000.0
    assert "no accepted calibration" in report["FV"]
    assert "no probe id" in report["RH"]


def test_probe_gains___rejected_record_or_not_a_record___gain_unchanged_with_reason():
    s = AppSettings()
    s.channel("FH").probe_id = "BENT"
    s.channel("FV").probe_id = "DICT"
    bent = _line_record("BENT", 10.8, bend_per_mm=0.3)
    assert not bent.accepted
    with pytest.raises(TypeError, match="expected a CalibrationRecord, got dict"):
        probe_gains_from_calibration(s, _Store({"DICT": {"gain_v_per_m": 1.0, "id": "x"}}))
    s.channel("FV").probe_id = ""
    report = dict(probe_gains_from_calibration(s, _Store({"BENT": bent})))
    assert s.channel("FH").probe_gain_v_per_m == 11_000.0 and s.channel("FH").calibration_id == ""
    assert f"record {bent.id} was rejected" in report["FH"]


def test_probe_gains___real_calibration_store___gain_and_record_id_from_latest_accepted(
    tmp_path,
):
    stage = ProbeStage(ProbeCurve(gain_v_per_mm=10.7), seed=3)
    stage.set_shim(0.0127)
    readings, volts = [], []
    for k in range(22):
        if k:
            stage.step(0.1)
        readings.append(round(stage.reading_mm, 4))
        volts.append(stage.multimeter_v())
    pts = points_from_micrometer(readings, volts, initial_gap_mm=0.0127)
    rec = CalibrationRecord.from_result(calibrate(pts), probe_id="FV-77", channel="FV")
    store = CalibrationStore(tmp_path)
    store.save(rec)
    accepted = store.latest_accepted("FV-77")
    assert accepted is not None  # the default probe curve passes the acceptance rules

    s = AppSettings()
    s.channel("FV").probe_id = "FV-77"
    report = dict(probe_gains_from_calibration(s, store))
    assert s.channel("FV").probe_gain_v_per_m == pytest.approx(accepted.gain_v_per_m)
    # the fit recovers the simulated probe's 10.7 V/mm within 1 %
    assert s.channel("FV").probe_gain_v_per_m == pytest.approx(10_700.0, rel=0.01)
    assert s.channel("FV").calibration_id == accepted.id
    assert accepted.id in report["FV"]
    assert s.channel_infos()[1].calibration_id == accepted.id


def test_defaults___channel_map___the_rig_map_of_the_data_model():
    from postproc.model import rig_channels

    assert AppSettings().channel_infos() == rig_channels()
    s = AppSettings()
    s.daq.channels = list(AI_LINES)
    assert s.channel_infos() == rig_channels(spare=3)


def test_load___unusable_file___backup_kept_once_and_save_refuses_to_overwrite(tmp_path):
    p = tmp_path / "settings.json"
    bad = '{"daq": {"rate_hz": 51200.0}, "target_speed_krpm": -95.0}'
    p.write_text(bad)
    for _ in range(2):
        with pytest.raises(SettingsError, match=r"target_speed_krpm.*kept as settings\.json"
                                                 r"\.unreadable-") as exc:
            AppSettings.load(p)
    backups = list(tmp_path.glob("settings.json.unreadable-*"))
    assert backups == [exc.value.backup] and backups[0].read_text() == bad
    with pytest.raises(SettingsError, match="not overwritten"):
        AppSettings().save(p)
    assert p.read_text() == bad
    AppSettings().save(p, replace_unreadable=True)
    assert AppSettings.load(p).validate() == []
