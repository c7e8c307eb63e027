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
