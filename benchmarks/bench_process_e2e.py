"""End to end: the real ``postproc process`` command, default figures included.

What is timed, wall clock: the ``postproc process`` command run as a
subprocess (``python -m postproc.cli process REC --out DIR``: interpreter
start, imports, analysis, tables, ``summary.json``, the default figure set as
PNG, ``report.html``) on a 2-minute coast-down recorded
continuously by the simulated rig (5 channels at 100 kS/s, 600 windows of
0.2 s, 1X and 2X).  Each timed run writes into a fresh folder, so no figure
is reused; the best of ``--repeat`` runs is reported after one untimed
warm-up run (numba's cache and the OS file cache filled, as on any second
use).  Printed, all measured in this run:

* the end-to-end ratio, recording duration / wall time (target ≥ 30× on a
  2-core machine), and the CPU seconds the command used (its own and its
  figure processes') with the machine's load average, since on a shared
  machine the wall time includes waiting for a core;
* the same command with ``--no-figures`` (tables only), for the share of the figures;
* the same command with ``--figure-set all --figure-formats png,svg`` (every
  figure, PNG + SVG: what a run drew before the default set), for comparison;
* the same command again into the folder of a finished run (figures kept,
  not redrawn);
* the parallel speed-up on ``--inputs`` copies of a shorter recording:
  wall time with ``--workers 1`` over wall time with ``--workers 2``, with the
  default figures (a serial run already draws one input's figures in two
  processes, so on 2 cores little is left to gain) and tables only.

Usage::

    .venv/bin/python benchmarks/bench_process_e2e.py [--duration 120] [--repeat 2] [--keep DIR]
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

FS = 100_000.0
ENV = dict(os.environ)
"""The command's environment as this script found it (``bench_pipeline`` pins threads at import)."""


def run(args: list[str]) -> tuple[float, float]:
    """(wall s, CPU s of the command and its children) of ``postproc`` with ``args``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "postproc.cli", *args, "--no-progress"],
                          capture_output=True, text=True, check=False, env=ENV)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise RuntimeError(f"postproc {' '.join(args)} exited {proc.returncode}:\n"
                           f"{proc.stdout}\n{proc.stderr}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def best(times: list[tuple[float, float]]) -> tuple[float, float]:
    return min(times)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=120.0, help="coast-down length (s)")
    ap.add_argument("--repeat", type=int, default=2, help="timed runs per case (best kept)")
    ap.add_argument("--inputs", type=int, default=4, help="inputs for the speed-up")
    ap.add_argument("--speedup-duration", type=float, default=30.0,
                    help="length of each speed-up input (s)")
    ap.add_argument("--keep", type=Path, default=None, help="keep the files in this folder")
    a = ap.parse_args()
    from bench_pipeline import make_recording  # the same coast-down recording

    work = a.keep or Path(tempfile.mkdtemp(prefix="bench_e2e_"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        rec = work / "coastdown.h5"
        duration = make_recording(rec, a.duration)
        print(f"recording: {duration:.0f} s coast-down, 5 channels at {FS / 1e3:.0f} kS/s "
              f"({rec.stat().st_size / 1e6:.0f} MB); cores: {len(os.sched_getaffinity(0))}")
        run(["process", str(rec), "--out", str(work / "warm")])

        def timed(extra: list[str], tag: str) -> tuple[float, float]:
            out = []
            for k in range(a.repeat):
                folder = work / f"{tag}{k}"
                shutil.rmtree(folder, ignore_errors=True)
                out.append(run(["process", str(rec), "--out", str(folder), *extra]))
            return best(out)

        load0 = os.getloadavg()[0]
        wall, cpu = timed([], "full")
        wall_t, cpu_t = timed(["--no-figures"], "tables")
        wall_a, cpu_a = timed(["--figure-set", "all", "--figure-formats", "png,svg"], "all")
        again = run(["process", str(rec), "--out", str(work / "full0")])
        print(f"load average (1 min) during the runs: {load0:.1f}-{os.getloadavg()[0]:.1f}")
        print(f"end to end, default figures (PNG):    {wall:6.2f} s wall, {cpu:6.2f} s CPU  "
              f"-> {duration / wall:5.1f}x real time (target >= 30x)")
        print(f"tables only (--no-figures):           {wall_t:6.2f} s wall, {cpu_t:6.2f} s CPU  "
              f"-> {duration / wall_t:5.1f}x real time")
        print(f"every figure, PNG + SVG (--figure-set all --figure-formats png,svg): {wall_a:.2f} s "
              f"wall, {cpu_a:.2f} s CPU -> {duration / wall_a:.1f}x real time")
        print(f"default figures cost {wall - wall_t:.2f} s wall, {cpu - cpu_t:.2f} s CPU; every "
              f"figure as PNG + SVG {wall_a - wall_t:.2f} s wall, {cpu_a - cpu_t:.2f} s CPU")
        print(f"same command into a finished folder:   {again[0]:6.2f} s wall "
              f"(figures kept)  -> {duration / again[0]:5.1f}x real time")

        short = work / "short.h5"
        make_recording(short, a.speedup_duration)
        inputs = []
        for k in range(a.inputs):
            p = work / f"in{k}.h5"
            shutil.copy(short, p)
            inputs.append(str(p))
        for extra, what in (([], "default figures"), (["--no-figures"], "tables only")):
            times = {}
            for workers in (1, 2):
                runs = []
                for k in range(a.repeat):
                    folder = work / f"par{workers}_{k}"
                    shutil.rmtree(folder, ignore_errors=True)
                    runs.append(run(["process", *inputs, "--out", str(folder),
                                     "--workers", str(workers), *extra]))
                times[workers] = best(runs)
            print(f"{a.inputs} inputs of {a.speedup_duration:.0f} s, {what}: --workers 1 "
                  f"{times[1][0]:.2f} s ({times[1][1]:.1f} s CPU), --workers 2 {times[2][0]:.2f} s "
                  f"({times[2][1]:.1f} s CPU) wall -> speed-up {times[1][0] / times[2][0]:.2f}x")
        print(f"load average (1 min) at the end: {os.getloadavg()[0]:.1f}")
    finally:
        if a.keep is None:
            shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
