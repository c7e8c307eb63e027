"""Doc tests: the shared sample set, and how many documented code blocks ran."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def sample_data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The sample set, written once by the documented command."""
    out = tmp_path_factory.mktemp("docs-sample") / "sample-data"
    proc = subprocess.run([sys.executable, "-m", "hardware_mock.sample_data", str(out)],
                          capture_output=True, text=True, timeout=300, cwd=ROOT,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.returncode == 0, proc.stderr
    return out


def pytest_terminal_summary(terminalreporter, exitstatus, config) -> None:  # noqa: ARG001
    try:
        from tests.docs.test_code_blocks import STATS
    except ImportError:  # pragma: no cover
        return
    if STATS["ran"] or STATS["not_run"]:
        terminalreporter.write_line(
            f"docs: {STATS['ran']} code block(s) ran in {STATS['seconds']:.1f} s, "
            f"{STATS['failed']} failed, {STATS['known_broken']} known broken (KNOWN_BROKEN), "
            f"{STATS['not_run']} marked not-run"
        )
