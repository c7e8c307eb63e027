"""The README's commands are the ones that work (each is run by a test).

``./dev test`` is what CI runs (``.ci/run``), so it is exercised by CI itself;
``./dev run`` is exercised in ``test_dev_run___headless_machine___runs_the_gui_on_the_simulated_rig``.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _first_shell_block() -> list[str]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = re.search(r"```sh\n(.*?)```", text, re.S)
    assert block, "README.md has no ```sh block"
    return [line.split("#")[0].strip() for line in block.group(1).splitlines() if line.strip()]


def test_readme___first_block___is_exactly_the_two_setup_commands() -> None:
    assert _first_shell_block() == ["./dev run", "./dev test"]


def test_ci_run___runs_the_readme_test_command_verbatim() -> None:
    lines = [ln.strip() for ln in (ROOT / ".ci/run").read_text().splitlines()]
    assert "./dev test" in lines


def test_dev_script___unknown_command___usage_and_exit_2() -> None:
    proc = subprocess.run(["bash", str(ROOT / "dev"), "frobnicate"], capture_output=True, text=True,
                          cwd=ROOT, timeout=600)
    assert proc.returncode == 2 and "usage: ./dev run|test" in proc.stderr


def test_readme___benchmark_example___runs_and_prints_its_ratio() -> None:
    proc = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks/bench_recording.py"), "--seconds", "2", "--repeat", "1"],
        capture_output=True, text=True, cwd=ROOT, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert re.search(r"best: [\d.]+x real time", proc.stdout)
    assert re.search(r"file size: [\d.]+ MB per minute", proc.stdout)


def test_dev_run___headless_machine___runs_the_gui_on_the_simulated_rig(tmp_path: Path) -> None:
    """``./dev run`` exactly as the README says, on a machine with no display."""
    import os

    from postproc.recording import open_recording

    env = {k: v for k, v in os.environ.items()
           if k not in ("DISPLAY", "WAYLAND_DISPLAY", "QT_QPA_PLATFORM")}
    proc = subprocess.run(["bash", str(ROOT / "dev"), "run"], capture_output=True, text=True,
                          cwd=tmp_path, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "no display found" in proc.stderr and "Traceback" not in proc.stderr
    out = tmp_path / "rigdaq-headless"
    shots = sorted(p.name for p in out.glob("rigdaq_*.png"))
    assert shots == sorted(f"rigdaq_{v}.png" for v in
                           ("time_traces", "spectra", "orbits", "bode", "cascade", "centerline"))
    assert all((out / s).stat().st_size > 20_000 for s in shots)  # real pictures, not blanks
    (recording,) = out.glob("run_*.h5")
    with open_recording(recording) as rec:
        assert rec.complete and rec.source == "mock" and rec.gaps == ()
        assert rec.duration_s > 60.0  # 30 s at 4x real time, less start-up
        assert len(rec.snapshots) > 10  # speed-step snapshots during the coast-down
