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
