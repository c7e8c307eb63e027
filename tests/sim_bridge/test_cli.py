"""rigsim command line: plain-journal and run."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sim_bridge.cli import build_parser, main
from sim_bridge.journal import plain_journal


def test_plain_journal_cli___json___same_numbers_as_library(capsys):
    assert main(["plain-journal", "--bearing-number", "1", "--eccentricity", "0.6",
                 "--l-over-d", "1", "--grid", "36x8", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    ref = plain_journal(1.0, 0.6, 1.0, n_theta=36, n_z=8)
    assert data["load"] == pytest.approx(ref.load, rel=1e-12)
    assert data["attitude_deg"] == pytest.approx(ref.attitude_deg, rel=1e-12)


def test_plain_journal_cli___console_script___prints_json():
    exe = Path(sys.executable).with_name("rigsim")
    out = subprocess.run([str(exe), "plain-journal", "--bearing-number", "2",
                          "--eccentricity", "0.5", "--l-over-d", "1", "--json"],
                         capture_output=True, text=True, check=True, timeout=120)
    data = json.loads(out.stdout)
    assert 0.0 < data["load"] < 1.0 and 0.0 < data["attitude_deg"] < 90.0


def test_plain_journal_cli___bad_eccentricity___message_and_exit_2(capsys):
    assert main(["plain-journal", "--bearing-number", "1", "--eccentricity", "1.2",
                 "--l-over-d", "1"]) == 2
    assert "eccentricity must be in [0, 1)" in capsys.readouterr().err


def test_run_cli___rig_90krpm___writes_recording_orbit_pads_film_pressure_and_png(tmp_path,
                                                                                 capsys):
    out = tmp_path / "run"
    assert main(["run", "rig", "--speed-krpm", "90", "--keep-revs", "4", "--out", str(out)]) == 0
    assert "90 krpm: ok" in capsys.readouterr().out
    data = np.load(out / "run.npz")
    assert data["rotor_x_m"].shape == (400,) and data["pad_tilt_rad"].shape == (4, 400)
    assert data["pressure"].shape == (4, 13, 8) and data["film_m"].min() > 0.0
    orbit = np.loadtxt(out / "orbit.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(orbit[:, 1], data["rotor_x_m"] * 1e6, rtol=1e-8)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["samples_per_rev"] == 100
    assert (out / "orbit.png").stat().st_size > 20_000
    assert (out / "film_midplane.csv").read_text().startswith("pad,theta_deg,p_over_pa,film_um")
    assert (out / "recording.h5").exists()

    # The 1X is postproc's, from the recording; check it against an independent DFT of the
    # simulator's own samples against the imbalance angle over the same whole tach
    # revolutions (edges at ωt ≡ 270°), rotated into the rig frame (X_rig = ỹ, Y_rig = −x̃).
    # After 200 revolutions the orbit is steady; what is left is the cubic resampling onto
    # 100 kHz and the transient's last trace: measured 3e-5 relative and 0.004°.
    w = 2 * np.pi * 90_000 / 60
    rev = (w * data["t_s"] - 1.5 * np.pi) / (2 * np.pi)
    sel = (rev >= np.ceil(rev[0] - 1e-9) - 1e-9) & (rev < np.floor(rev[-1]) - 1e-9)
    assert sel.sum() == 300  # three whole tach revolutions of the four kept
    e = np.exp(-1j * w * data["t_s"][sel])
    x_model = 2 * np.mean(data["rotor_x_m"][sel] * e)
    y_model = 2 * np.mean(data["rotor_y_m"][sel] * e)
    assert summary["speed_1x_rpm"] == pytest.approx(90_000, rel=1e-6)
    assert summary["amp_1x_fh_um"] == pytest.approx(abs(y_model) * 1e6, rel=2e-4)
    assert summary["amp_1x_fv_um"] == pytest.approx(abs(x_model) * 1e6, rel=2e-4)
    # against the imbalance: X_rig lags it by −angle(ỹ)−90°, Y_rig by −angle(x̃)
    for got, want in ((summary["phase_comp_1x_fh_deg"], np.degrees(np.angle(y_model)) + 90),
                      (summary["phase_comp_1x_fv_deg"], np.degrees(np.angle(x_model)))):
        assert abs((got - want + 180) % 360 - 180) < 0.05


def test_run_cli___out_is_a_file___refused_before_computing(tmp_path, capsys):
    out = tmp_path / "taken.txt"
    out.write_text("not a folder")
    assert main(["run", "rig", "--speed-krpm", "90", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == f"rigsim run: error: --out {out} is a file; give a directory for the outputs\n"
    assert out.read_text() == "not a folder"


def test_run_cli___unknown_override___error_names_key(tmp_path, capsys):
    assert main(["run", "rig", "--speed-krpm", "60", "--set", "bearing.clearence_um=3",
                 "--out", str(tmp_path)]) == 2
    assert "bearing.clearence_um: unknown key" in capsys.readouterr().err


def test_build_parser___subcommands___plain_journal_and_run_present():
    text = build_parser().format_help()
    assert "plain-journal" in text and "run" in text


def test_run_cli___coast_down___writes_ramp_outputs_through_postproc(tmp_path, capsys):
    out = tmp_path / "ramp"
    assert main(["run", "rig", "--speed-krpm", "100", "--to-krpm", "90", "--revs", "8",
                 "--out", str(out)]) == 0
    assert "8 revolutions from 100.00 to 90.00 krpm" in capsys.readouterr().out
    rows = np.loadtxt(out / "ramp_1x.csv", delimiter=",", skiprows=1)
    # 8 simulated revolutions hold 7 tach revolutions: 6 two-revolution snapshots, each
    # at the mean tach speed of its two revolutions, falling by 1.25 krpm per revolution
    assert rows.shape == (6, 7)
    np.testing.assert_allclose(np.diff(rows[:, 0]), -1250.0, rtol=0.02)
    assert np.all(np.isfinite(rows))
    assert (out / "ramp.h5").exists()
    assert (out / "ramp.png").stat().st_size > 20_000  # postproc's Bode plot
    assert (out / "ramp_film.png").stat().st_size > 10_000


def test_build_parser___sweep_module_present___sweep_subcommand_registered():
    import importlib.util

    has_sweep = importlib.util.find_spec("sim_bridge.sweep") is not None
    assert ("sweep" in build_parser().format_help()) == has_sweep
