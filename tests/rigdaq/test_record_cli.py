"""``rigdaq record`` end to end on the mock and replay backends (in-process)."""

from __future__ import annotations

import numpy as np
import pytest

from hardware_mock import SimulatedRig
from postproc.recording import open_recording
from rigdaq import cli


def make_rig(scenario: str = "coastdown", *, spare_channels: int = 0) -> SimulatedRig:
    """The mock's simulated rig at 100 kS/s (contract §2), seed 0."""
    return SimulatedRig(scenario, sample_rate_hz=100_000.0, spare_channels=spare_channels, seed=0)


def test_record_mock_fast___2s___file_written_and_summary_printed(tmp_path, capsys):
    out = tmp_path / "run.h5"
    code = cli.main(["record", "--backend", "mock", "--scenario", "dwell", "--duration", "2",
                     "--out", str(out), "--fast", "--timed"])
    text = capsys.readouterr().out
    assert code == 0, text
    assert "samples acquired: 200000 per channel" in text
    assert "gaps:             0 (0 samples lost)" in text
    assert "snapshots:" in text and "timed" in text
    with open_recording(out) as rec:
        assert rec.complete and rec.source == "mock"
        assert rec.n_samples == 200_000  # default pretrigger 2 s covers the whole run
        np.testing.assert_allclose(rec.read_raw(0, 1000), make_rig("dwell").read(0, 1000),
                                   rtol=0, atol=10 * 2.0**-24)


def test_record_replay___of_a_recording___same_samples(tmp_path, capsys):
    a, b = tmp_path / "a.h5", tmp_path / "b.h5"
    assert cli.main(["record", "--backend", "mock", "--duration", "1", "--out", str(a),
                     "--fast"]) == 0
    assert cli.main(["record", "--backend", "replay", "--replay", str(a), "--duration", "5",
                     "--out", str(b), "--fast"]) == 0
    text = capsys.readouterr().out
    assert "Replay: a.h5" in text
    with open_recording(a) as ra, open_recording(b) as rb:
        assert rb.n_samples == ra.n_samples == 100_000
        np.testing.assert_array_equal(rb.read_raw(0, rb.n_samples), ra.read_raw(0, ra.n_samples))


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--backend", "replay", "--duration", "1"], "--backend replay needs --replay FILE"),
        (["--backend", "mock", "--duration", "-1"], "--duration must be > 0"),
    ],
)
def test_record___bad_arguments___exit_2_with_message(tmp_path, capsys, argv, message):
    code = cli.main(["record", *argv, "--out", str(tmp_path / "x.h5")])
    assert code == 2
    assert message in capsys.readouterr().err


def test_record___existing_output___refused(tmp_path, capsys):
    out = tmp_path / "x.h5"
    out.write_bytes(b"")
    assert cli.main(["record", "--backend", "mock", "--duration", "1", "--out", str(out)]) == 2
    assert "file exists" in capsys.readouterr().err


def test_gui_subcommand___help___routed_to_the_gui_parser(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["gui", "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "--backend" in out and "--scenario" in out and "--replay" in out


def test_default_backend___no_ni_driver_or_device___simulated_rig_with_reason(tmp_path, capsys):
    from rigdaq.backends import default_backend_name, ni_device_available
    from rigdaq.settings import AppSettings

    ok, why = ni_device_available("Dev1")
    if ok:
        pytest.skip("an NI device Dev1 is present; the default is then the NI backend")
    assert default_backend_name(AppSettings()) == ("mock", why)
    out = tmp_path / "d.h5"
    assert cli.main(["record", "--duration", "0.5", "--out", str(out), "--fast"]) == 0
    text = capsys.readouterr().out
    assert "backend: mock (" in text and "Simulated rig (coastdown)" in text


def test_record___test_id_operator_notes___stored_in_the_metadata_with_the_settings_rest(
        tmp_path, capsys):
    import dataclasses

    from rigdaq.settings import AppSettings

    cfg = tmp_path / "settings.json"
    s = AppSettings()
    s.metadata = dataclasses.replace(s.metadata, test_id="from-settings", operator="nobody",
                                     front_bearing_id="FB-3", notes="settings notes")
    s.save(cfg)
    out = tmp_path / "run.h5"
    code = cli.main(["record", "--backend", "mock", "--scenario", "dwell", "--duration", "0.3",
                     "--fast", "--config", str(cfg), "--out", str(out), "--test-id", "coast-07",
                     "--operator", "A. Lab", "--notes", "rear bearing new; 30 mg·mm at 0°"])
    text = capsys.readouterr().out
    assert code == 0, text
    assert "test:             test id 'coast-07', operator 'A. Lab'" in text
    with open_recording(out) as rec:
        md = rec.metadata
    assert (md.test_id, md.operator, md.notes) == (
        "coast-07", "A. Lab", "rear bearing new; 30 mg·mm at 0°")
    assert md.front_bearing_id == "FB-3"  # what no option replaced comes from the settings
    assert AppSettings.load(cfg).metadata.test_id == "from-settings"  # the file is not changed


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("--test-id", "x" * 65, "--test-id: must be at most 64 characters, got 65"),
        ("--operator", "A.\tLab", "--operator: must be printable text without control characters"),
        ("--notes", "n" * 2001, "--notes: must be at most 2000 characters, got 2001"),
        ("--notes", "bell\x07", "--notes: must be printable text"),
    ],
)
def test_record___bad_metadata_text___exit_2_one_line_naming_the_option(
        tmp_path, capsys, option, value, message):
    out = tmp_path / "x.h5"
    code = cli.main(["record", "--backend", "mock", "--duration", "0.2", "--fast",
                     "--out", str(out), option, value])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith(f"rigdaq record: error: {message}")
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists()


def test_record___gains_from_calibration_records___every_probe_channel_stores_gain_and_id(
        tmp_path, capsys, monkeypatch):
    """Calibration store -> settings -> ``rigdaq record`` -> the recording's channels."""
    from calibration.fit import calibrate
    from calibration.records import CalibrationRecord, CalibrationStore
    from hardware_mock.probe_stage import ProbeCurve, ProbeStage
    from rigdaq import backends
    from rigdaq.settings import AppSettings, probe_gains_from_calibration
    from tests.calibration.synthetic import stage_points

    store = CalibrationStore(tmp_path / "cal")
    records = {}
    for k, (role, gain) in enumerate({"FH": 7.6, "FV": 7.9, "RH": 8.2, "RV": 8.5}.items()):
        stage = ProbeStage(ProbeCurve(gain_v_per_mm=gain), seed=k)
        res = calibrate(stage_points(stage, method="multimeter", step_mm=0.1, n=22))
        rec = CalibrationRecord.from_result(res, probe_id=f"P-{role}", channel=role)
        assert rec.accepted, rec.reason
        store.save(rec)
        records[role] = rec
    s = AppSettings()
    for role in records:
        s.channel(role).probe_id = f"P-{role}"
    report = probe_gains_from_calibration(s, store)
    assert all("V/mm from record" in msg for _, msg in report), report
    cfg = tmp_path / "settings.json"
    s.save(cfg)

    # the mock normally records the simulated rig's own gains; here it records the
    # settings' channels, as the NI card does
    def open_like_ni(name, settings, **kw):
        return backends.MockBackend(settings, scenario=kw["scenario"], speed=float("inf"),
                                    duration_s=kw["duration_s"], channels_from="settings")

    monkeypatch.setattr(backends, "open_backend", open_like_ni)
    out = tmp_path / "run.h5"
    assert cli.main(["record", "--backend", "mock", "--scenario", "dwell", "--duration", "0.3",
                     "--config", str(cfg), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    with open_recording(out) as rec:
        probes = {c.role: c for c in rec.channels if c.is_probe}
    assert set(probes) == set(records)
    for role, cal in records.items():
        assert probes[role].probe_gain_v_per_m == cal.gain_v_per_m
        assert probes[role].calibration_id == cal.id
        assert f"{cal.gain_v_per_mm:.4f} V/mm" in text and f"calibration {cal.id}" in text


def test_record___settings_file_with_bad_metadata___refused_naming_file_and_field(
        tmp_path, capsys):
    import json

    from rigdaq.settings import AppSettings

    cfg = tmp_path / "settings.json"
    data = AppSettings().to_dict()
    data["metadata"]["operator"] = "o" * 65
    cfg.write_text(json.dumps(data), encoding="utf-8")
    out = tmp_path / "x.h5"
    code = cli.main(["record", "--backend", "mock", "--duration", "0.2", "--fast",
                     "--config", str(cfg), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and not out.exists()
    assert str(cfg) in err
    assert "metadata.operator: must be at most 64 characters, got 65" in err
