"""Helpers of the fault-injection tests: CLIs in child processes, signals, children."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

MODULES = {
    "postproc": "postproc.cli",
    "rigsim": "sim_bridge.cli",
    "rigcal": "calibration.cli",
    "rigdaq": "rigdaq.cli",
}
"""Console script -> module run with ``python -m`` (what the entry points call)."""


def child_env() -> dict[str, str]:
    """Environment of a child CLI: this checkout first on the path, no colour, Agg."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg",
           "QT_QPA_PLATFORM": "offscreen", "PYTHONUNBUFFERED": "1"}
    env.pop("COLUMNS", None)
    return env


def command(tool: str, argv: Sequence[str]) -> list[str]:
    """What the console script ``tool`` runs: its module's ``main`` with ``argv``."""
    code = (f"import sys; sys.argv[0] = {tool!r}; from {MODULES[tool]} import main; "
            "sys.exit(main())")
    return [sys.executable, "-c", code, *argv]


def run_cli(tool: str, argv: Sequence[str], *, cwd: Path, timeout_s: float = 60.0
            ) -> subprocess.CompletedProcess[str]:
    """Run a CLI to completion in a child process, bounded by ``timeout_s``."""
    return subprocess.run(command(tool, argv), capture_output=True, text=True, cwd=cwd,
                          env=child_env(), timeout=timeout_s, stdin=subprocess.DEVNULL)


class Child:
    """A CLI running in a child process whose stderr is collected line by line."""

    def __init__(self, tool: str, argv: Sequence[str], *, cwd: Path, merged: bool = False) -> None:
        """``merged``: stdout goes to the same collected stream as stderr."""
        self.proc = subprocess.Popen(command(tool, argv), stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT if merged else subprocess.PIPE,
                                     text=True, cwd=cwd, env=child_env(),
                                     stdin=subprocess.DEVNULL)
        if merged:
            self.proc.stderr, self.proc.stdout = self.proc.stdout, None
        self.pid = self.proc.pid
        self.err_lines: list[str] = []
        self.out = ""
        self._reader = threading.Thread(target=self._read_err, daemon=True)
        self._reader.start()

    def _read_err(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            self.err_lines.append(line)

    def wait_for_line(self, needle: str, timeout_s: float) -> None:
        """Block until a stderr line holds ``needle`` (fails on timeout or exit)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if any(needle in line for line in list(self.err_lines)):
                return
            if self.proc.poll() is not None and not self._reader.is_alive():
                break
            time.sleep(0.02)
        self.proc.kill()
        self.finish(30)
        raise AssertionError(f"{needle!r} not seen within {timeout_s} s; stderr: {self.err}")

    def signal(self, signum: int) -> None:
        self.proc.send_signal(signum)

    def finish(self, timeout_s: float) -> int:
        """Wait (bounded) for the exit; a child still running after ``timeout_s`` fails."""
        try:
            self.out = self.proc.stdout.read() if self.proc.stdout else ""
            self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            self._reader.join(timeout=10)
            for pipe in (self.proc.stdout, self.proc.stderr):
                if pipe is not None:
                    pipe.close()
            raise AssertionError(f"no exit within {timeout_s} s; stderr: {self.err}") from None
        self._reader.join(timeout=10)
        for pipe in (self.proc.stdout, self.proc.stderr):
            if pipe is not None:
                pipe.close()
        return self.proc.returncode

    @property
    def err(self) -> str:
        return "".join(self.err_lines)


def children(pid: int) -> list[int]:
    """Process ids whose parent is ``pid`` (Linux /proc)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[1].split()
        if int(fields[1]) == pid:
            found.append(int(entry.name))
    return found


def is_running(pid: int) -> bool:
    """True while ``pid`` exists and is not a zombie."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] not in ("Z", "X")


def write_good_recording(path: Path, snapshots: int = 1) -> None:
    """A small valid recording: four probes with a 500 Hz (30 krpm) 1X, the rig's tach;
    ``snapshots`` windows of 0.2 s."""
    from datetime import UTC, datetime

    import numpy as np

    from postproc.model import rig_channels
    from postproc.recording import RecordingWriter

    t = np.arange(20_000 * (snapshots + 1)) / 100_000.0
    data = np.vstack([np.sin(2 * np.pi * 500 * t) * 0.1 * (k + 1) for k in range(4)]
                     + [np.where((t * 500) % 1 < 0.15, 0.0, -4.8)])
    with RecordingWriter(path, rig_channels(), 100_000.0, source="test",
                         start_time=datetime(2026, 1, 1, tzinfo=UTC)) as w:
        w.append(data)
        for k in range(snapshots):
            w.add_snapshot(20_000 * k, 20_000 * (k + 1), "manual")


DRIVER = Path(__file__).with_name("battery_driver.py")


def run_batch(tool: str, argvs: Sequence[Sequence[str]], *, cwd: Path,
              env: dict[str, str] | None = None, case_timeout_s: float = 60.0) -> list[dict]:
    """Run ``tool``'s ``main`` on each argument list in one child process.

    Returns one ``{"code", "stdout", "stderr"}`` per list.  Each case is bounded:
    when one does not finish within ``case_timeout_s`` the child is killed and
    the failure names that case (a hang, not a slow machine, at that bound).
    """
    import json
    import queue

    proc = subprocess.Popen([sys.executable, str(DRIVER), tool], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=cwd, env=env or child_env())
    assert proc.stdin is not None and proc.stdout is not None
    proc.stdin.write(json.dumps([list(a) for a in argvs]))
    proc.stdin.close()
    lines: queue.Queue[str] = queue.Queue()
    errors: list[str] = []
    readers = [
        threading.Thread(target=lambda: [lines.put(ln) for ln in proc.stdout], daemon=True),
        threading.Thread(target=lambda: errors.extend(proc.stderr), daemon=True),
    ]
    for reader in readers:
        reader.start()
    results: list[dict] = []
    try:
        for argv in argvs:
            try:
                results.append(json.loads(lines.get(timeout=case_timeout_s)))
            except queue.Empty:
                raise AssertionError(
                    f"{tool} {' '.join(argv)}: no result within {case_timeout_s} s (hang?)"
                ) from None
    finally:
        if proc.poll() is None and len(results) < len(argvs):
            proc.kill()
        proc.wait(timeout=60)
        for reader in readers:
            reader.join(timeout=10)
        proc.stdout.close()
        proc.stderr.close()
    assert proc.returncode == 0, "".join(errors)
    return results
