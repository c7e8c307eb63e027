"""Every shell command and Python example of the documentation runs, as written.

See :mod:`tests.docs.blocks` for what is collected and how a block that
cannot run here is marked.  Each page gets a fresh folder holding a copy of
the sample data (``sample-data/``, made once per session by the same command
the quick start documents) and a ``.venv`` link to the interpreter's
environment, so ``.venv/bin/postproc`` and ``postproc`` both work; ``HOME`` is
that folder, so settings and calibration records land there.  Commands run
under ``bash -e -o pipefail`` in their own process group, which is killed
after the block (background services a block starts do not outlive it).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.docs.blocks import ROOT, Block, all_blocks

BLOCK_TIMEOUT_S = 240

#: Blocks in pages other helpers own that do not run yet, by (page, first code line).
#: Strict xfail: once a block is fixed (or marked ``not-run``) its entry must go.
KNOWN_BROKEN: dict[tuple[str, str], str] = {}

BLOCKS = all_blocks()
STATS = {"ran": 0, "not_run": 0, "failed": 0, "known_broken": 0, "seconds": 0.0}
_WORKDIRS: dict[str, Path] = {}


def _known_broken(b: Block) -> str | None:
    first = next((ln.strip() for ln in b.code.splitlines() if ln.strip()), "")
    return KNOWN_BROKEN.get((b.page, first))


def _params() -> list:
    out = []
    for b in BLOCKS:
        reason = _known_broken(b)
        marks = [pytest.mark.xfail(strict=True, reason=reason)] if reason else []
        out.append(pytest.param(b, id=b.id, marks=marks))
    return out


def _page_makes_sample_data(page: str) -> bool:
    return any(b.page == page and b.runs and "hardware_mock.sample_data" in b.code
               for b in BLOCKS)


def _workdir(block: Block, sample_data: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    if block.page not in _WORKDIRS:
        work = tmp_path_factory.mktemp("doc-" + block.path.stem)
        if not _page_makes_sample_data(block.page):
            shutil.copytree(sample_data, work / "sample-data")
        (work / ".venv").symlink_to(Path(sys.prefix), target_is_directory=True)
        (work / "home").mkdir()
        _WORKDIRS[block.page] = work
    return _WORKDIRS[block.page]


def _env(work: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if k not in ("RIGDAQ_CONFIG_DIR", "RIGCAL_DIR", "DISPLAY", "WAYLAND_DISPLAY")}
    env.update(
        HOME=str(work / "home"),
        PATH=os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")]),
        PYTHONPATH=os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep),
        QT_QPA_PLATFORM="offscreen",
        MPLBACKEND="Agg",
        COLUMNS="100",
    )
    return env


def _run(block: Block, work: Path) -> subprocess.CompletedProcess[str]:
    if block.language == "python":
        cmd = [sys.executable, "-c", block.code]
    else:
        cmd = ["bash", "-e", "-o", "pipefail", "-c", block.script()]
    proc = subprocess.Popen(cmd, cwd=work, env=_env(work), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        out, err = proc.communicate(timeout=BLOCK_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        err += f"\n(timed out after {BLOCK_TIMEOUT_S} s)"
    finally:
        try:
            os.killpg(proc.pid, signal.SIGTERM)  # anything the block left in the background
        except ProcessLookupError:
            pass
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


@pytest.mark.parametrize("block", _params())
def test_doc_block___runs_as_written(block: Block, sample_data: Path,
                                     tmp_path_factory: pytest.TempPathFactory) -> None:
    if not block.runs:
        STATS["not_run"] += 1
        pytest.skip(f"marked not-run: {block.not_run}")
    work = _workdir(block, sample_data, tmp_path_factory)
    t0 = time.perf_counter()
    result = _run(block, work)
    STATS["seconds"] += time.perf_counter() - t0
    STATS["ran"] += 1
    if result.returncode != block.exit_code:
        STATS["known_broken" if _known_broken(block) else "failed"] += 1
    assert result.returncode == block.exit_code, (
        f"{block.id} ({block.language}) exited {result.returncode}, documented "
        f"{block.exit_code}\n--- block ---\n{block.code}--- stdout (end) ---\n"
        f"{result.stdout[-3000:]}\n--- stderr (end) ---\n{result.stderr[-3000:]}"
    )
    assert "Traceback (most recent call last)" not in result.stderr, (
        f"{block.id} printed a traceback:\n{result.stderr[-3000:]}")


def test_doc_blocks___markers_name_a_reason() -> None:
    """A ``not-run`` marker says why; a page's code is mostly run, not skipped."""
    for b in BLOCKS:
        if b.not_run is not None:
            assert b.not_run.strip(), f"{b.id}: not-run marker without a reason"
    ran = sum(b.runs for b in BLOCKS)
    assert ran >= 2 * sum(not b.runs for b in BLOCKS), "most documented commands must run"
