"""Orbit simulator speed: simulated revolutions per second on one core.

Case: ``rig`` at 60 krpm, 13 × 8 grid per half pad, fixed shell, 100 implicit
steps per revolution. Like is compared with like: the compiled kernel and its
plain numpy twin integrate the same ``--compare-revs`` revolutions from the same
static state (static solution excluded from both and timed on its own), in the
same run, so machine load cancels in the ratio. The full ``simulate_speed``
(static solution + ``--revs`` revolutions) is timed too.

Also printed: the cost of a 200-revolution run at several speeds, the 5–140 krpm
sweep **measured** on 2 worker processes (``run_sweep(workers=2)``, wall time),
and the memory a run keeps (pickled SpeedRun) and allocates.

Run::

    .venv/bin/python benchmarks/bench_sim.py [--revs 200] [--compare-revs 2]
"""

from __future__ import annotations

import argparse
import pickle
import time
import tracemalloc

import numpy as np

from sim_bridge._twins import integrate_np
from sim_bridge.orbit import _integrate, simulate_speed, static_state, steps_per_rev
from sim_bridge.params import load_config
from sim_bridge.sweep import run_sweep

TARGET_REV_S = 150.0
TARGET_RATIO = 30.0


def _transient(fn, st, spr, revs):
    m = st.model
    P, q, v = st.pressure.copy(), st.q.copy(), np.zeros(m.nq)
    t0, w0 = time.process_time(), time.perf_counter()
    fn(P, q, v, spr * revs)
    return time.process_time() - t0, time.perf_counter() - w0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--revs", type=int, default=200)
    ap.add_argument("--compare-revs", type=int, default=2,
                    help="revolutions integrated by both kernel and twin for the ratio")
    ap.add_argument("--sweep-speeds-krpm", default="5,20,40,60,80,100,120,140")
    ap.add_argument("--sweep-step-krpm", type=float, default=2.0,
                    help="step of the measured 5-140 krpm sweep on 2 workers (0 = skip)")
    args = ap.parse_args()
    rig = load_config("rig")
    speed = 60_000.0
    assert rig.shell.fixed and (rig.grid.n_theta, rig.grid.n_z) == (13, 8)
    simulate_speed(rig, speed, revs=2, keep_revs=1)  # compile / load the numba cache

    # static solution alone (counted once, the same for both)
    t0 = time.process_time()
    for _ in range(5):
        st = static_state(rig, speed)
    t_static = (time.process_time() - t0) / 5
    spr = steps_per_rev(rig, speed)
    dt = 60.0 / speed / spr
    m = st.model

    def compiled(P, q, v, n):
        out_q, out_h = np.zeros((1, m.nq)), np.zeros(1)
        _integrate(m, rig, P, q, v, dt, n, n - 1, out_q, out_h)

    def twin(P, q, v, n):
        integrate_np(m, P, q, v, dt, n, rig.solver.newton_tol, rig.solver.newton_max_iter)

    nrev = args.compare_revs
    tc = min(_transient(compiled, st, spr, nrev)[0] for _ in range(3))
    tt, tt_wall = _transient(twin, st, spr, nrev)

    # the full run as users call it: static solution + args.revs revolutions
    best = best_wall = np.inf
    for _ in range(3):
        t0, w0 = time.process_time(), time.perf_counter()
        run = simulate_speed(rig, speed, revs=args.revs, keep_revs=20)
        best = min(best, time.process_time() - t0)
        best_wall = min(best_wall, time.perf_counter() - w0)
    rev_s = args.revs / best

    print(f"rig 60 krpm, grid 13x8, fixed shell, {spr} steps/rev, status {run.status}, "
          f"{run.newton_per_step:.2f} Newton iterations/step; static solution {t_static * 1e3:.1f} "
          "ms CPU")
    print(f"simulate_speed: {rev_s:8.1f} simulated rev/s ({args.revs} revs in {best:.3f} s CPU "
          f"incl. the static solution; wall {args.revs / best_wall:.1f} rev/s)   "
          f"target >= {TARGET_REV_S:.0f}  {'PASS' if rev_s >= TARGET_REV_S else 'MISS'}")
    print(f"compiled kernel: {nrev / tc:8.1f} rev/s ({nrev} revs from the static state, CPU)")
    print(f"numpy twin     : {nrev / tt:8.3f} rev/s (the same {nrev} revs, CPU; wall "
          f"{nrev / tt_wall:.3f} rev/s)")
    ratio = tt / tc
    print(f"ratio          : {ratio:8.1f} x (same revolutions, static solution excluded from "
          f"both)   target >= {TARGET_RATIO:.0f}  {'PASS' if ratio >= TARGET_RATIO else 'MISS'}")

    # per-speed cost of a 200-rev run
    speeds = [float(s) * 1e3 for s in args.sweep_speeds_krpm.split(",")]
    for s in speeds:
        t0 = time.process_time()
        r = simulate_speed(rig, s, revs=200, keep_revs=20)
        print(f"  {s / 1e3:6.1f} krpm: {time.process_time() - t0:6.3f} s CPU per 200 revs "
              f"({steps_per_rev(rig, s)} steps/rev, {r.status})")
    if args.sweep_step_krpm > 0:
        grid = np.arange(5.0, 140.0 + 1e-9, args.sweep_step_krpm) * 1e3
        w0 = time.perf_counter()
        runs = run_sweep(rig, grid, revs=200, keep_revs=20, workers=2, progress=False)
        wall = time.perf_counter() - w0
        print(f"sweep 5-140 krpm step {args.sweep_step_krpm:g} ({grid.size} speeds x 200 revs) "
              f"measured on 2 workers: {wall:.1f} s wall (target < 120 s) "
              f"{'PASS' if wall < 120 else 'MISS'}; statuses "
              f"{sorted({r.status for r in runs})}")

    tracemalloc.start()
    run = simulate_speed(rig, speed, revs=args.revs, keep_revs=20)
    _cur, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    print(f"memory   : SpeedRun pickled {len(pickle.dumps(run)) / 1e3:.0f} kB "
          f"(20 kept revs), peak Python allocations during a run {peak / 1e6:.2f} MB")


if __name__ == "__main__":
    main()
