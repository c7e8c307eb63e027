"""CPU cost of the default figure set, per figure: drawing vs saving as PNG.

What is timed, CPU seconds of this process (``time.process_time``): each job
of :func:`postproc.figures.figure_jobs` for the default set
(:data:`postproc.figures.DEFAULT_FIGURES`) of a 2-minute coast-down recorded
by the simulated rig (5 channels at 100 kS/s, 600 windows of 0.2 s, 1X and
2X): ``job.draw()`` (building the figure; the waterfall and the first
full-spectrum cascade include reading their spectra file, as in
``postproc process``) and :func:`postproc.plots.save` as PNG (Agg rendering
and PNG encoding), one process, one job after the other, as
``postproc process --workers 1`` draws them.

The analysis (tables only, :func:`postproc.batch.process_inputs` without
figures) runs first and is not timed.  One figure (the coast-down) is drawn
and saved before the timed jobs, untimed: the first figure of a process pays
matplotlib's font loading and caches, which belong to no one figure.  Pass 1
is what one ``postproc process`` run pays (text measurements, the spectra
read from disk and matplotlib's parser caches are cold); ``--repeat`` more
passes in the same process give the best time of each figure (warm caches).
Printed: per figure draw, save and sum, the default set's total, and the
ratio recording duration / figure CPU (the real-time factor of the figures
alone on one core).  On a shared machine CPU time still rises with load
(caches, SMT): the load average is printed; compare runs made side by side.

``--against ROOT`` compares with another checkout (e.g. ``git worktree add``
of an older commit): this script runs in subprocesses on the same recording,
alternately with ``PYTHONPATH`` at ``ROOT`` and at this checkout,
``--rounds`` times each, and prints per figure the least pass-1 CPU of each
side and their ratio (this checkout / ``ROOT``), the ratio of the totals
being the gain measured in this run.

Usage::

    .venv/bin/python benchmarks/bench_figures.py [--duration 120] [--repeat 2] [--keep DIR]
    .venv/bin/python benchmarks/bench_figures.py --against ../old-checkout [--rounds 3]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def time_jobs(result, out: Path, figs: Path) -> dict[str, tuple[float, float]]:
    """(draw CPU s, save CPU s) of each default-set job, in job order."""
    from postproc import figures, plots

    times = {}
    for job in figures.figure_jobs(result, out, "default"):
        c0 = time.process_time()
        fig = job.draw()
        c1 = time.process_time()
        if fig is None:
            continue
        plots.save(fig, figs, job.stem, formats=("png",))
        times[job.stem] = (c1 - c0, time.process_time() - c1)
    return times


HERE = Path(__file__).resolve()


def against(root: Path, a: argparse.Namespace) -> int:
    """Pass-1 CPU per figure of the checkout at ``root`` and of this one, run alternately."""
    from bench_pipeline import make_recording  # the same coast-down recording

    with tempfile.TemporaryDirectory(prefix="bench_figures_cmp_") as tmp:
        rec = Path(tmp) / "coastdown.h5"
        make_recording(rec, a.duration)
        sides = {"other": root.resolve(), "this": HERE.parents[1]}
        runs: dict[str, list[dict[str, list[float]]]] = {k: [] for k in sides}
        for _ in range(a.rounds):
            for side, path in sides.items():
                env = dict(os.environ, PYTHONPATH=str(path))
                proc = subprocess.run([sys.executable, str(HERE), "--recording", str(rec),
                                       "--repeat", "0", "--json"], env=env, check=True,
                                      capture_output=True, text=True)
                runs[side].append(json.loads(proc.stdout.splitlines()[-1]))
    least = {side: {stem: min((r[stem] for r in rs), key=sum) for stem in rs[0]}
             for side, rs in runs.items()}
    print(f"least pass-1 CPU of {a.rounds} runs each (s), other = {sides['other']}, "
          f"this = {sides['this']}; load average (1 min) {os.getloadavg()[0]:.1f}")
    print(f"{'figure':28s} {'other: draw   save    sum':>26s}   {'this: draw   save    sum':>25s}"
          f"  this/other")
    for stem, (od, os_) in least["other"].items():
        td, ts = least["this"].get(stem, (float("nan"), float("nan")))
        print(f"{stem:28s} {od:11.3f} {os_:6.3f} {od + os_:6.3f}   {td:10.3f} {ts:6.3f} "
              f"{td + ts:6.3f}  {(td + ts) / (od + os_):9.2f}")
    tot = {side: sum(map(sum, v.values())) for side, v in least.items()}
    print(f"{'total (default set)':28s} {tot['other']:25.3f}   {tot['this']:24.3f}  "
          f"{tot['this'] / tot['other']:9.2f}")
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=120.0, help="coast-down length (s)")
    ap.add_argument("--repeat", type=int, default=2, help="passes after the first (best kept)")
    ap.add_argument("--keep", type=Path, default=None, help="keep the files in this folder")
    ap.add_argument("--recording", type=Path, default=None,
                    help="time the figures of this recording (none made)")
    ap.add_argument("--json", action="store_true",
                    help="also print pass 1 as one JSON line {stem: [draw, save]}")
    ap.add_argument("--against", type=Path, default=None,
                    help="compare with the checkout at this path (see the module notes)")
    ap.add_argument("--rounds", type=int, default=3, help="runs of each side with --against")
    a = ap.parse_args()
    if a.against is not None:
        return against(a.against, a)
    from bench_pipeline import make_recording  # the same coast-down recording

    from postproc import plots
    from postproc.batch import process_inputs
    from postproc.results import ProcessOptions

    with contextlib.ExitStack() as stack:
        if a.keep is None:
            work = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="bench_figures_")))
        else:
            work = a.keep
            work.mkdir(parents=True, exist_ok=True)
        rec = a.recording or work / "coastdown.h5"
        duration = make_recording(rec, a.duration) if a.recording is None else 0.0
        out = work / "out"
        opts = ProcessOptions(figures=False, orders=(1.0, 2.0))
        status, (res,) = process_inputs([rec], out, opts, stream=io.StringIO(),
                                        progress_bar=False)
        if status != 0:
            raise RuntimeError(f"postproc process failed on {rec}: {res.errors}")
        duration = duration or float(res.duration_s)
        print(f"recording: {duration:.0f} s coast-down, {len(res.windows)} windows; "
              f"load average (1 min) {os.getloadavg()[0]:.1f}")
        figs = work / "figures"
        figs.mkdir(exist_ok=True)
        c0 = time.process_time()
        plots.save(plots.coastdown_figure(res), figs, "warm_up", formats=("png",))
        print(f"warm-up figure (coastdown, not counted): {time.process_time() - c0:.3f} s CPU")

        first = time_jobs(res, out, figs)
        best = dict(first)
        for _ in range(a.repeat):
            for stem, (d, s) in time_jobs(res, out, figs).items():
                if d + s < sum(best[stem]):
                    best[stem] = (d, s)
        print(f"\n{'figure':28s} {'pass 1: draw   save    sum':>27s}   "
              f"{f'best of {a.repeat + 1}: draw   save    sum':>32s}")
        for stem, (d, s) in first.items():
            bd, bs = best[stem]
            print(f"{stem:28s} {d:12.3f} {s:6.3f} {d + s:6.3f}   {bd:17.3f} {bs:6.3f} "
                  f"{bd + bs:6.3f}")
        tot1 = sum(d + s for d, s in first.values())
        totb = sum(d + s for d, s in best.values())
        draw1 = sum(d for d, _ in first.values())
        save1 = sum(s for _, s in first.values())
        print(f"{'total (default set)':28s} {draw1:12.3f} {save1:6.3f} {tot1:6.3f}   "
              f"{sum(d for d, _ in best.values()):17.3f} {sum(s for _, s in best.values()):6.3f} "
              f"{totb:6.3f}")
        print(f"\nfigures alone: recording duration / figure CPU = {duration / tot1:.0f}x real time "
              f"(pass 1), {duration / totb:.0f}x (best); load average (1 min) at the end "
              f"{os.getloadavg()[0]:.1f}")
        if a.json:
            print(json.dumps(first))
    return 0


if __name__ == "__main__":
    sys.exit(main())
