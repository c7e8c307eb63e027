"""Run one CLI's ``main`` on many argument lists in this one process (for the battery test).

Usage: ``python battery_driver.py TOOL`` with a JSON list of argument lists on stdin;
prints one JSON line ``{"code", "stdout", "stderr"}`` per list as soon as it is done,
so the caller can bound each case by its own timeout and name a case that hangs.  An exception escaping
``main`` is what the console script would print as a traceback: it is recorded
in ``stderr`` with the interpreter's own formatting and exit status 1.
"""

from __future__ import annotations

import contextlib
import importlib
import io
import json
import sys
import traceback

MODULES = {"postproc": "postproc.cli", "rigsim": "sim_bridge.cli", "rigcal": "calibration.cli",
           "rigdaq": "rigdaq.cli"}


def main() -> None:
    tool = sys.argv[1]
    sys.argv[0] = tool  # argparse's prog, as under the console script
    entry = importlib.import_module(MODULES[tool]).main
    real_stdout = sys.stdout
    for argv in json.loads(sys.stdin.read()):
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = entry(argv)
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
            except BaseException:  # noqa: BLE001 - a traceback is what the test looks for
                err.write(traceback.format_exc())
                code = 1
        result = {"code": int(code or 0), "stdout": out.getvalue(), "stderr": err.getvalue()}
        real_stdout.write(json.dumps(result) + "\n")
        real_stdout.flush()


if __name__ == "__main__":
    main()
