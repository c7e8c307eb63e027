"""Every command with a battery of bad arguments: a clear message, the right exit
status, never a Python traceback -- and the table of it in docs/cli-errors.md.

Each CLI runs in one child process (``battery_driver.py``) that calls its ``main``
once per case (each case bounded by a timeout), the four CLIs in parallel, so the
battery costs a few interpreter start-ups instead of one per case.
``docs/cli-errors.md`` is generated from these results and compared with the
file: set ``RIG_UPDATE_CLI_ERRORS=1`` to rewrite it.
"""

from __future__ import annotations

import os
import re
import shlex
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from .proc_tools import ROOT, child_env, run_batch, write_good_recording

DOC = ROOT / "docs" / "cli-errors.md"



# (command line as typed, expected exit status, text the message must hold, mark)
CASES: list[tuple[str, int, str, object]] = [
    # postproc process
    ("postproc process", 2, "the following arguments are required: INPUT, --out", None),
    ("postproc process missing.h5 --out o1 --no-figures --no-progress", 1,
     "missing.h5: no such recording", None),
    ("postproc process trunc.h5 --out o2 --no-figures --no-progress", 1,
     "trunc.h5: truncated recording: the file has", None),
    ("postproc process empty.h5 --out o3 --no-figures --no-progress", 1,
     "empty.h5: empty file (0 bytes)", None),
    ("postproc process notes.h5 --out o4 --no-figures --no-progress", 1,
     "notes.h5: not a readable HDF5 file", None),
    ("postproc process good.h5 --out afile.txt/sub --no-figures --no-progress", 2,
     "afile.txt, which is a file", None),
    ("postproc process good.h5 --out o5 --zeta FH=abc", 2, "'abc' is not a number of degrees", None),
    ("postproc process good.h5 --out o6 --zeta FH=inf", 2, "degrees must be finite", None),
    ("postproc process good.h5 --out o7 --zeta FH=1e400", 2, "degrees must be finite", None),
    ("postproc process good.h5 --out o8 --orders x", 2, "--orders 'x'", None),
    ("postproc process good.h5 --out o9 --slow-roll-rpm 5-1", 2, "LOW-HIGH", None),
    ("postproc process good.h5 --out o10 --window-s -1", 2, "window_s must be between", None),
    # postproc import-legacy
    ("postproc import-legacy nodir --out x.h5", 2, "nodir: not a folder of legacy", None),
    ("postproc import-legacy legacy --out afile.txt/x.h5", 2,
     "afile.txt/x.h5: afile.txt is a file, not a folder", None),
    ("postproc import-legacy legacy --out nodir/sub/x.h5", 2,
     "folder nodir/sub does not exist", None),
    ("postproc import-legacy legacy --out afile.txt", 2, "file exists; recordings are never", None),
    ("postproc import-legacy badlegacy --out l.h5", 1,
     "column 6 (FH): '1e308' does not fit the recording's float32", None),
    # postproc compare
    ("postproc compare trunc.h5 good.h5 --out c1", 2, "trunc.h5: truncated recording", None),
    ("postproc compare empty.h5 good.h5 --out c2", 2, "empty.h5: empty file", None),
    ("postproc compare missing.h5 good.h5 --out c3", 2, "missing.h5: no such recording", None),
    # rigsim
    ("rigsim run nosuch --speed-krpm 10 --out r1", 2, "no config file 'nosuch'", None),
    ("rigsim run rig --speed-krpm 10 --out r2 --set bearing.clearance_um=-5", 2,
     "bearing.clearance_um must be finite and > 0 (got -5)", None),
    ("rigsim run rig --speed-krpm 10 --out r3 --set rotor.diameter_mm=-8", 2,
     "rotor.diameter_mm must be finite and > 0 (got -8)", None),
    ("rigsim run rig --speed-krpm 10 --out r4 --set bearing.clearance_um", 2,
     "must look like section.key=value", None),
    ("rigsim run rig --speed-krpm 10 --revs 20 --keep-revs 5 --out afile.txt", 2,
     "afile.txt", None),
    ("rigsim sweep rig --speeds-krpm 50:10:5 --out s1", 2, "--speeds-krpm '50:10:5'", None),
    ("rigsim sweep rig --speeds-krpm nan --out s2", 2, "every value must be a finite number", None),
    ("rigsim sweep rig --speeds-krpm 1e400 --out s2", 2, "every value must be a finite number", None),
    ("rigsim sweep rig --speeds-krpm 10 --out afile.txt", 2,
     "--out afile.txt: afile.txt is a file, not a folder", None),
    ("rigsim sweep rig --speeds-krpm 10 --out s3 --set bearing.nonsense_um=3", 2,
     "bearing.nonsense_um: unknown key", None),
    ("rigsim sweep --resume nosweep", 2, "nosweep: no sweep.json", None),
    ("rigsim sweep rig --speeds-krpm 10", 2, "give CONFIG, --speeds-krpm and --out", None),
    ("rigsim plain-journal --bearing-number -1 --eccentricity 0.5 --l-over-d 1", 2,
     "bearing_number must be finite and > 0", None),
    ("rigsim plain-journal --bearing-number 1 --eccentricity 1.5 --l-over-d 1", 2,
     "eccentricity must be in [0, 1)", None),
    # rigcal
    ("rigcal fit missing.csv", 2, "missing.csv: cannot read", None),
    ("rigcal fit huge.csv", 2, "multimeter voltage +1e+308 V is beyond", None),
    ("rigcal fit hugegap.csv", 2, "gap +1e+308 mm is beyond 100 mm", None),
    ("rigcal fit badhead.csv", 2, "must name the columns", None),
    ("rigcal fit ok.csv --initial-gap-mm nan", 2, "--initial-gap-mm must be a finite number", None),
    # rigdaq record
    ("rigdaq record --backend mock --duration -1 --out d1.h5", 2, "--duration must be > 0 s", None),
    ("rigdaq record --backend mock --duration 1 --out afile.txt", 2, "file exists", None),
    ("rigdaq record --backend replay --replay trunc.h5 --duration 1 --out d3.h5", 2,
     "trunc.h5: truncated recording", None),
    ("rigdaq record --backend replay --replay missing.h5 --duration 1 --out d4.h5", 2,
     "missing.h5", None),
    ("rigdaq record --backend mock --scenario nosuch --duration 1 --out d5.h5", 2,
     "coastdown", None),
]


def _workspace(tmp: Path) -> None:
    """Inputs the cases refer to, by relative path (so the table holds no tmp paths)."""
    from tests.postproc.legacy_files import tsig_table, write_table

    write_good_recording(tmp / "good.h5")
    good = (tmp / "good.h5").read_bytes()
    (tmp / "trunc.h5").write_bytes(good[: len(good) // 2])
    (tmp / "empty.h5").write_bytes(b"")
    (tmp / "notes.h5").write_text("hello\n")
    (tmp / "afile.txt").write_text("keep\n")
    (tmp / "legacy").mkdir()
    write_table(tmp / "legacy" / "TSIG_data_0001.txt", tsig_table())
    (tmp / "badlegacy").mkdir()
    rows = (tmp / "legacy" / "TSIG_data_0001.txt").read_text().splitlines()
    cells = rows[6].split("\t")
    cells[5] = "1e308"
    rows[6] = "\t".join(cells)
    (tmp / "badlegacy" / "TSIG_data_0001.txt").write_text("\n".join(rows) + "\n")
    (tmp / "nosweep").mkdir()
    (tmp / "cal").mkdir()
    (tmp / "huge.csv").write_text("gap_mm,volts\n0.1,1e308\n0.2,2\n0.3,3\n")
    (tmp / "hugegap.csv").write_text("gap_mm,volts\n0.1,1\n1e308,2\n")
    (tmp / "badhead.csv").write_text("a,b\n1,2\n")
    (tmp / "ok.csv").write_text("gap_mm,volts\n0.1,1\n0.2,2\n0.3,3\n")


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> dict[str, dict]:
    tmp = tmp_path_factory.mktemp("battery")
    _workspace(tmp)
    env = {**child_env(), "RIGCAL_DIR": "cal", "RIGDAQ_CONFIG_DIR": "rigdaq-config"}
    by_tool: dict[str, list[str]] = {}
    for line, *_ in CASES:
        by_tool.setdefault(line.split()[0], []).append(line)

    def batch(tool: str) -> list[dict]:
        argvs = [shlex.split(line)[1:] for line in by_tool[tool]]
        return run_batch(tool, argvs, cwd=tmp, env=env)

    with ThreadPoolExecutor(max_workers=len(by_tool)) as pool:
        done = dict(zip(by_tool, pool.map(batch, by_tool), strict=True))
    return {line: res for tool, lines in by_tool.items()
            for line, res in zip(lines, done[tool], strict=True)}


def seen(res: dict) -> str:
    """The line the user reads: the last on stderr, else the first on stdout."""
    err = [ln for ln in res["stderr"].splitlines() if ln.strip()]
    if err:
        return err[-1]
    lines = [ln for ln in res["stdout"].splitlines() if ln.strip()]
    return lines[0] if lines else ""


@pytest.mark.parametrize(
    ("line", "code", "text"),
    [pytest.param(line, code, text, marks=[mark] if mark else [], id=line)
     for line, code, text, mark in CASES],
)
def test_cli___bad_argument___one_clear_line_no_traceback(results, line, code, text) -> None:
    res = results[line]
    assert "Traceback" not in res["stderr"] + res["stdout"], res["stderr"]
    assert res["code"] == code, res
    assert text in seen(res), res


def _table(results: dict[str, dict]) -> str:
    head = [
        "# Command-line errors",
        "",
        "What a user typing a wrong argument or giving a bad file sees, and the exit",
        "status, for every command. Generated by `tests/faults/test_cli_battery.py`",
        "from real runs (the test fails when this file and the commands disagree;",
        "`RIG_UPDATE_CLI_ERRORS=1` rewrites it). Inputs: `good.h5` a valid recording,",
        "`trunc.h5` its first half, `empty.h5` zero bytes, `notes.h5` a text file,",
        "`afile.txt` a file, `legacy` a valid and `badlegacy` a corrupt VI folder,",
        "`huge.csv` / `hugegap.csv` calibration points with 1e308 in them.",
        "",
        "Exit status: 0 success; 1 some inputs failed (`postproc process`,",
        "`import-legacy`) or a calibration was rejected; 2 bad arguments or unusable",
        "input/output; 130 / 143 interrupted by SIGINT (Ctrl-C) / SIGTERM.",
        "",
        "| typed | seen | exit |",
        "|---|---|---|",
    ]
    rows = []
    for line, *_ in CASES:
        # byte counts of the cut file depend on the HDF5 library's layout, not on the
        # command: the table shows them as N so it does not drift with h5py upgrades
        text = re.sub(r"\b\d{5,}\b", "N", seen(results[line])).replace("|", "\\|")
        if "Traceback" in results[line]["stderr"]:
            text = f"**Python traceback** ending `{text}`"
        rows.append(f"| `{line}` | {text} | {results[line]['code']} |")
    return "\n".join(head + rows) + "\n"


def test_cli_errors_doc___table___matches_the_commands(results) -> None:
    table = _table(results)
    if os.environ.get("RIG_UPDATE_CLI_ERRORS") == "1":
        DOC.write_text(table, encoding="utf-8")
    assert DOC.is_file(), "docs/cli-errors.md missing: run with RIG_UPDATE_CLI_ERRORS=1"
    assert DOC.read_text(encoding="utf-8") == table, (
        "docs/cli-errors.md is out of date: rerun this test with RIG_UPDATE_CLI_ERRORS=1")
