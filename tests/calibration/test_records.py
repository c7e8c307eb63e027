"""Calibration records on disk and the store the acquisition program reads."""

from __future__ import annotations

import json
from datetime import UTC, datetime

import pytest

from calibration.fit import calibrate
from calibration.records import (
    CalibrationFormatError,
    CalibrationRecord,
    CalibrationStore,
    NoCalibrationError,
    apply_calibration,
    default_folder,
    probe_gain_v_per_m,
)
from hardware_mock.probe_stage import ProbeCurve, ProbeStage
from postproc.model import rig_channels

from .synthetic import stage_points


def _record(seed=1, gain=10.8, when=datetime(2026, 12, 1, 10, 0, tzinfo=UTC), probe="FH-0421",
            method="daq", previous=None, bend=0.0) -> CalibrationRecord:
    stage = ProbeStage(ProbeCurve(gain_v_per_mm=gain, bend_per_mm=bend), seed=seed)
    step = 0.04 if method == "daq" else 0.1
    pts = stage_points(stage, method=method, step_mm=step, n=25)
    res = calibrate(pts, method=method, previous=previous)
    return CalibrationRecord.from_result(res, probe_id=probe, channel="FH", operator="kp",
                                         shim_mm=0.0127, date=when)


def test_record___saved_json___holds_every_raw_point_and_the_decision(tmp_path) -> None:
    store = CalibrationStore(tmp_path)
    rec = _record()
    path = store.save(rec)
    assert path.name == "FH-0421-20261201T100000Z.json"
    data = json.loads(path.read_text(encoding="utf-8"))
    assert data["schema"] == "rigcal-calibration/1"
    for key in ("probe_id", "channel", "date", "operator", "method", "shim_mm", "accepted",
                "reason", "fit", "range", "checks", "previous", "points"):
        assert key in data
    assert len(data["points"]) == len(rec.points)
    p = data["points"][5]
    assert set(p) >= {"index", "micrometer_mm", "gap_mm", "volts", "std_v", "n_samples",
                      "residual_v", "in_range"}
    assert p["n_samples"] == 1000 and 0.003 < p["std_v"] < 0.005  # 4 mV rms sample noise
    assert data["points"][0]["in_range"] is False  # the shim point sits below the line
    assert data["range"]["rule"].startswith("automatic")
    assert "\n  " in path.read_text(encoding="utf-8")  # indented: readable by a person


def test_record___roundtrip___equal_values(tmp_path) -> None:
    store = CalibrationStore(tmp_path)
    rec = _record()
    back = store.load(store.save(rec))
    assert back.to_dict() == rec.to_dict()
    assert back.gain_v_per_m == pytest.approx(abs(rec.slope_v_per_mm) * 1e3)


def test_store___latest_accepted___skips_rejected_and_older(tmp_path) -> None:
    store = CalibrationStore(tmp_path)
    old = _record(gain=10.6, when=datetime(2026, 1, 1, tzinfo=UTC))
    new = _record(gain=10.9, when=datetime(2026, 6, 1, tzinfo=UTC), seed=2)
    bad = _record(bend=0.30, when=datetime(2026, 7, 1, tzinfo=UTC), seed=3)
    other = _record(probe="RV-0007", when=datetime(2026, 8, 1, tzinfo=UTC))
    for r in (bad, new, old, other):
        store.save(r)
    assert not bad.accepted and new.accepted and old.accepted
    latest = store.latest_accepted("FH-0421")
    assert latest.id == new.id
    assert latest.slope_v_per_mm == pytest.approx(-10.9, rel=0.01)
    assert store.latest("FH-0421").id == bad.id
    assert store.probes() == ["FH-0421", "RV-0007"]
    assert [r.id for r in store.records("FH-0421")] == [old.id, new.id, bad.id]


def test_store___same_second_twice___second_file_gets_suffix(tmp_path) -> None:
    store = CalibrationStore(tmp_path)
    p1, p2 = store.save(_record()), store.save(_record())
    assert p1 != p2 and p2.name.endswith("Z-2.json")
    assert store.load(p2).id.endswith("-2")


def test_probe_gain___latest_accepted___v_per_m_and_id_for_channelinfo(tmp_path) -> None:
    store = CalibrationStore(tmp_path)
    rec = _record(gain=10.7)
    store.save(rec)
    gain, rec_id = probe_gain_v_per_m("FH-0421", tmp_path)
    assert rec_id == rec.id
    assert gain == pytest.approx(10_700, rel=0.01)  # DAQ auto-range within 1 %
    ch = apply_calibration(rig_channels()[0], "FH-0421", tmp_path)
    assert ch.probe_gain_v_per_m == gain and ch.calibration_id == rec_id
    assert ch.inverted  # the rest of the channel is untouched


def test_probe_gain___no_accepted_record___clear_error(tmp_path) -> None:
    CalibrationStore(tmp_path).save(_record(bend=0.30))
    with pytest.raises(NoCalibrationError, match=r"probe 'FH-0421' has no accepted calibration"):
        probe_gain_v_per_m("FH-0421", tmp_path)


def test_comparison___with_previous___stored_in_record(tmp_path) -> None:
    store = CalibrationStore(tmp_path)
    store.save(_record(gain=10.5, when=datetime(2026, 1, 1, tzinfo=UTC)))
    prev = store.previous_for("FH-0421")
    rec = _record(gain=10.8, previous=prev)
    assert rec.previous["id"] == prev[0]
    assert rec.previous["change_pct"] == pytest.approx(100 * (rec.gain_v_per_mm / prev[2] - 1))
    assert 1.5 < rec.previous["change_pct"] < 4.5  # true change 2.86 %, each gain within 1 %


def test_store___corrupt_file___error_names_file_and_field(tmp_path) -> None:
    store = CalibrationStore(tmp_path)
    path = store.save(_record())
    data = json.loads(path.read_text(encoding="utf-8"))
    del data["fit"]
    path.write_text(json.dumps(data), encoding="utf-8")
    with pytest.raises(CalibrationFormatError, match=r"FH-0421-20261201T100000Z\.json: missing "
                                                     r"field 'fit'"):
        store.latest_accepted("FH-0421")
    path.write_text("{not json", encoding="utf-8")
    with pytest.raises(CalibrationFormatError, match=r"\.json: not valid JSON"):
        store.records()


def test_default_folder___env_var___overrides(monkeypatch, tmp_path) -> None:
    monkeypatch.setenv("RIGCAL_DIR", str(tmp_path / "cal"))
    assert default_folder() == tmp_path / "cal"
    assert CalibrationStore().folder == tmp_path / "cal"
    monkeypatch.delenv("RIGCAL_DIR")
    assert str(default_folder()).endswith(".local/share/rigdaq/calibrations")
