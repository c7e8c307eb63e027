"""``rigcal fit`` / ``rigcal gain`` in a subprocess, as a user runs them."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from hardware_mock.probe_stage import ProbeCurve, ProbeStage

ROOT = Path(__file__).resolve().parents[2]


def _rigcal(*args: str, env_dir: Path | None = None) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ)
    if env_dir is not None:
        env["RIGCAL_DIR"] = str(env_dir)
    return subprocess.run([sys.executable, "-m", "calibration.cli", *args], capture_output=True,
                          text=True, cwd=ROOT, env=env, timeout=60)


def _write_csv(path: Path, *, bend=0.0, seed=3, n=22, gap=False) -> Path:
    stage = ProbeStage(ProbeCurve(bend_per_mm=bend), seed=seed)
    stage.set_shim(0.0127)
    rows = ["gap_mm,volts" if gap else "micrometer_mm,volts"]
    for k in range(n):
        if k:
            stage.step(0.1)
        x = 0.0127 + 0.1 * k if gap else stage.reading_mm
        rows.append(f"{x:.4f},{stage.multimeter_v():.3f}")
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return path


def test_rigcal_fit___good_probe_json___one_object_accepted_exit_0(tmp_path) -> None:
    out = _rigcal("fit", str(_write_csv(tmp_path / "p.csv")), "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)  # exactly one JSON object
    assert set(data) == {"slope_v_per_mm", "intercept_v", "r2", "range_mm", "points_used",
                         "accepted", "reason"}
    assert data["accepted"] is True
    assert abs(data["slope_v_per_mm"]) == pytest.approx(10.8, rel=0.005)
    assert data["r2"] >= 0.9999
    assert data["points_used"][0] >= 2 and data["range_mm"][1] < 1.7


def test_rigcal_fit___text_output___slope_range_and_verdict(tmp_path) -> None:
    out = _rigcal("fit", str(_write_csv(tmp_path / "p.csv", gap=True)))
    assert out.returncode == 0
    assert "slope      -10.8" in out.stdout and "R²" in out.stdout
    assert "range      0." in out.stdout and "ACCEPTED" in out.stdout


def test_rigcal_fit___bent_probe___rejected_exit_1_with_reason(tmp_path) -> None:
    out = _rigcal("fit", str(_write_csv(tmp_path / "p.csv", bend=0.15)), "--json")
    assert out.returncode == 1
    data = json.loads(out.stdout)
    assert data["accepted"] is False and data["reason"].startswith("rejected: ")


def test_rigcal_fit___drop_and_range_options___used(tmp_path) -> None:
    csv = str(_write_csv(tmp_path / "p.csv"))
    d = json.loads(_rigcal("fit", csv, "--json", "--drop-first", "2", "--drop-last", "6").stdout)
    assert d["points_used"] == list(range(3, 17))
    r = json.loads(_rigcal("fit", csv, "--json", "--range-mm", "0.3", "1.0").stdout)
    assert r["range_mm"] == pytest.approx([0.3127, 0.9127], abs=1e-9)


def test_rigcal_fit___bad_inputs___exit_2_with_message(tmp_path) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("micrometer_mm,volts\n5.0,0.4\n4.9,1.9\n4.95,2.0\n", encoding="utf-8")
    out = _rigcal("fit", str(bad))
    assert out.returncode == 2
    assert "point 3 (line 4): micrometer reading 4.95 mm reverses direction" in out.stderr
    assert "Traceback" not in out.stderr
    out = _rigcal("fit", str(_write_csv(tmp_path / "p.csv")), "--method", "daq")
    assert out.returncode == 2 and "±10 V input limit" in out.stderr
    out = _rigcal("fit", str(_write_csv(tmp_path / "p.csv")), "--range-mm", "0.3", "0.4")
    assert out.returncode == 2 and "at least 3 are needed" in out.stderr
    out = _rigcal("fit", str(_write_csv(tmp_path / "p.csv")), "--range-mm", "0.3", "1.0",
                  "--drop-first", "1")
    assert out.returncode == 2 and "not both" in out.stderr


def test_rigcal_fit_save_then_gain___record_stored_and_read_back(tmp_path) -> None:
    csv = str(_write_csv(tmp_path / "p.csv"))
    out = _rigcal("fit", csv, "--save", "FH-0421", "--channel", "FH", env_dir=tmp_path / "cal")
    assert out.returncode == 0 and "saved" in out.stderr
    files = list((tmp_path / "cal").glob("FH-0421-*.json"))
    assert len(files) == 1
    rec = json.loads(files[0].read_text(encoding="utf-8"))
    assert rec["shim_mm"] == 0.0127 and rec["channel"] == "FH" and len(rec["points"]) == 22
    out = _rigcal("gain", "FH-0421", env_dir=tmp_path / "cal")
    assert out.returncode == 0 and "V/mm" in out.stdout and files[0].stem in out.stdout
    assert _rigcal("gain", "XX-1", env_dir=tmp_path / "cal").returncode == 1


def test_rigcal_console_script___installed___runs_fit(tmp_path) -> None:
    exe = Path(sys.executable).with_name("rigcal")  # installed with the package
    assert exe.exists(), f"{exe}: the rigcal console script is not installed"
    out = subprocess.run([str(exe), "fit", str(_write_csv(tmp_path / "p.csv")), "--json"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and json.loads(out.stdout)["accepted"]
