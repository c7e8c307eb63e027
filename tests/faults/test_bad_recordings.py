"""Damaged recordings through every reader, each run bounded by a timeout.

Readers: ``postproc process``, ``postproc compare`` and the replay backend of
``rigdaq record``.  Damage: copies cut at 50 %, 10 % and 1 %, a zero-byte file,
a text file, an HDF5 file that is not a recording.  Each must end at once with a
message naming the file (a truncated copy used to hang forever in HDF5's SWMR
retry loop), and leave no output recording behind.  A read-only recording and
one still being written by a live writer process read as usual.
"""

from __future__ import annotations

import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import h5py
import numpy as np
import pytest

from .proc_tools import ROOT, child_env, command, run_batch, write_good_recording

TIMEOUT_S = 60.0  # per case: a hang fails here; a working reader takes a few seconds

READERS = {
    "process": lambda f, tag: ["postproc", "process", f, "--out", f"p_{tag}", "--no-figures",
                               "--no-progress"],
    "compare": lambda f, tag: ["postproc", "compare", f, "good.h5", "--out", f"c_{tag}"],
    "replay": lambda f, tag: ["rigdaq", "record", "--backend", "replay", "--replay", f, "--fast",
                              "--duration", "0.1", "--out", f"r_{tag}.h5"],
}
BAD = {
    "cut50": "truncated recording",
    "cut10": "truncated recording",
    "cut1": "truncated recording",
    "empty": "empty file (0 bytes)",
    "text": "not a readable HDF5 file",
    "other_hdf5": "not a rig recording",
}
GOOD = ("readonly", "live")


def _make_inputs(tmp: Path) -> subprocess.Popen[str]:
    write_good_recording(tmp / "good.h5")
    good = (tmp / "good.h5").read_bytes()
    for pct in (50, 10, 1):
        (tmp / f"cut{pct}.h5").write_bytes(good[: len(good) * pct // 100])
    (tmp / "empty.h5").write_bytes(b"")
    (tmp / "text.h5").write_text("not a recording\n")
    with h5py.File(tmp / "other_hdf5.h5", "w") as f:
        f["x"] = np.arange(10)
    (tmp / "readonly.h5").write_bytes(good)
    (tmp / "readonly.h5").chmod(0o444)
    writer = subprocess.Popen(
        [sys.executable, str(ROOT / "tests" / "postproc" / "writer_process.py"),
         str(tmp / "live.h5"), "--seconds", "120"],
        stdout=subprocess.PIPE, text=True, cwd=ROOT, env=child_env())
    assert writer.stdout is not None
    for line in writer.stdout:  # data (and a snapshot) on disk before the readers start
        if line.startswith("flushed ") and int(line.split()[1]) >= 60_000:
            break
    return writer


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory) -> tuple[Path, dict[tuple[str, str], dict]]:
    """Every reader on every input: one child process per command, each case bounded."""
    tmp = tmp_path_factory.mktemp("damaged")
    writer = _make_inputs(tmp)
    variants = (*BAD, *GOOD)
    by_tool: dict[str, list[tuple[str, str]]] = {}
    for reader, make in READERS.items():
        by_tool.setdefault(make("x", "x")[0], []).extend((reader, v) for v in variants)

    def batch(tool: str) -> list[dict]:
        argvs = [READERS[r](f"{v}.h5", v)[1:] for r, v in by_tool[tool]]
        return run_batch(tool, argvs, cwd=tmp, case_timeout_s=TIMEOUT_S)

    try:
        with ThreadPoolExecutor(max_workers=len(by_tool)) as pool:
            done = dict(zip(by_tool, pool.map(batch, by_tool), strict=True))
    finally:
        writer.kill()
        writer.communicate(timeout=30)
    return tmp, {job: res for tool, jobs in by_tool.items()
                 for job, res in zip(jobs, done[tool], strict=True)}


@pytest.mark.parametrize("variant", sorted(BAD))
@pytest.mark.parametrize("reader", sorted(READERS))
def test_reader___damaged_recording___ends_at_once_naming_the_file(outcomes, reader, variant) -> None:
    tmp, results = outcomes
    res = results[(reader, variant)]
    assert res["code"] != 0
    text = res["stdout"] + res["stderr"]
    assert f"{variant}.h5: {BAD[variant]}" in text, text
    assert not (tmp / f"r_{variant}.h5").exists()  # replay: no empty recording left
    if reader != "replay":  # rigdaq record's traceback is the battery's (faults-daq) case
        assert "Traceback" not in text


def test_postproc_process___truncated_input_in_a_batch___good_input_still_processed(
    outcomes,
) -> None:
    tmp, _ = outcomes
    res = subprocess.run(command("postproc", ["process", "cut50.h5", "good.h5", "--out", "batch",
                                              "--no-figures", "--no-progress"]),
                         capture_output=True, text=True, cwd=tmp, env=child_env(),
                         timeout=TIMEOUT_S)
    assert res.returncode == 1 and "Traceback" not in res.stderr
    assert "cut50.h5: truncated recording" in res.stdout + res.stderr
    assert (tmp / "batch" / "good" / "sync.csv").is_file()


@pytest.mark.parametrize("reader", sorted(READERS))
def test_reader___read_only_recording___reads_as_usual(outcomes, reader) -> None:
    tmp, results = outcomes
    res = results[(reader, "readonly")]
    assert res["code"] == 0, res
    assert "Traceback" not in res["stderr"]
    assert os.stat(tmp / "readonly.h5").st_mode & 0o777 == 0o444


@pytest.mark.parametrize("reader", sorted(READERS))
def test_reader___recording_still_being_written___not_mistaken_for_truncated(
    outcomes, reader
) -> None:
    """The live file has the writer's test pattern and no tach: processing may fail its
    windows (exit 1), but the file must open, never be called truncated or hang."""
    _, results = outcomes
    res = results[(reader, "live")]
    text = res["stdout"] + res["stderr"]
    assert "truncated" not in text and "Traceback" not in text, text
    if reader == "replay":
        assert res["code"] == 0, text
