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


def test_run_cli___rig_90krpm___writes_orbit_pads_film_pressure_and_png(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "rig", "--speed-krpm", "90", "--revs", "12", "--keep-revs", "2",
                 "--set", "imbalance.mg_mm=500", "--out", str(out)]) == 0
    assert "90 krpm: ok" in capsys.readouterr().out
    data = np.load(out / "run.npz")
    assert data["rotor_x_m"].shape == (200,) and data["pad_tilt_rad"].shape == (4, 200)
    assert data["pressure"].shape == (4, 13, 8) and data["film_m"].min() > 0.0
    orbit = np.loadtxt(out / "orbit.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(orbit[:, 1], data["rotor_x_m"] * 1e6, rtol=1e-8)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["samples_per_rev"] == 100
    assert (out / "orbit.png").stat().st_size > 20_000
    assert (out / "film_midplane.csv").read_text().startswith("pad,theta_deg,p_over_pa,film_um")


def test_run_cli___unknown_override___error_names_key(tmp_path, capsys):
    assert main(["run", "rig", "--speed-krpm", "60", "--set", "bearing.clearence_um=3",
                 "--out", str(tmp_path)]) == 2
    assert "bearing.clearence_um: unknown key" in capsys.readouterr().err


def test_build_parser___subcommands___plain_journal_and_run_present():
    text = build_parser().format_help()
    assert "plain-journal" in text and "run" in text


def test_run_cli___coast_down___writes_ramp_outputs(tmp_path, capsys):
    out = tmp_path / "ramp"
    assert main(["run", "rig", "--speed-krpm", "100", "--to-krpm", "90", "--revs", "8",
                 "--out", str(out)]) == 0
    assert "8 revolutions from 100.00 to 90.00 krpm" in capsys.readouterr().out
    rows = np.loadtxt(out / "ramp_1x.csv", delimiter=",", skiprows=1)
    assert rows.shape == (8, 5) and rows[0, 0] > rows[-1, 0]
    assert (out / "ramp.png").stat().st_size > 20_000


def test_build_parser___sweep_module_present___sweep_subcommand_registered():
    import importlib.util

    has_sweep = importlib.util.find_spec("sim_bridge.sweep") is not None
    assert ("sweep" in build_parser().format_help()) == has_sweep
