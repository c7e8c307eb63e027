"""Orbit simulator speed: simulated revolutions per second on one core.

Case (issue 6): ``rig`` at 60 krpm, 13 × 8 grid per half pad, fixed shell,
100 implicit steps per revolution. The compiled kernels and their plain numpy
twin are timed in the same run, so machine load cancels in the ratio.

Also printed: the cost of a 200-revolution run at several speeds (what a
5–140 krpm sweep pays per speed), an estimate of that sweep on 2 worker
processes, and the memory a run keeps (pickled SpeedRun) and allocates.

Run::

    .venv/bin/python benchmarks/bench_sim.py [--revs 200] [--twin-steps 100]
"""

from __future__ import annotations

import argparse
import pickle
import time
import tracemalloc

import numpy as np

from sim_bridge._twins import integrate_np
from sim_bridge.orbit import simulate_speed, static_state, steps_per_rev
from sim_bridge.params import load_config

TARGET_REV_S = 150.0
TARGET_RATIO = 30.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--revs", type=int, default=200)
    ap.add_argument("--twin-steps", type=int, default=100)
    ap.add_argument("--sweep-speeds-krpm", default="5,20,40,60,80,100,120,140")
    args = ap.parse_args()
    rig = load_config("rig")
    speed = 60_000.0
    assert rig.shell.fixed and (rig.grid.n_theta, rig.grid.n_z) == (13, 8)
    simulate_speed(rig, speed, revs=2, keep_revs=1)  # compile / load the numba cache

    # compiled: full simulate_speed (static equilibrium + transient). CPU time of
    # this process (one core, no threads); wall time printed too (shared machine)
    best = best_wall = np.inf
    for _ in range(3):
        t0, w0 = time.process_time(), time.perf_counter()
        run = simulate_speed(rig, speed, revs=args.revs, keep_revs=20)
        best = min(best, time.process_time() - t0)
        best_wall = min(best_wall, time.perf_counter() - w0)
    rev_s = args.revs / best

    # twin: the same implicit steps in plain numpy, from the same static state
    st = static_state(rig, speed)
    m = st.model
    spr = steps_per_rev(rig, speed)
    dt = 60.0 / speed / spr
    P, q, v = st.pressure.copy(), st.q.copy(), np.zeros(m.nq)
    t0, w0 = time.process_time(), time.perf_counter()
    integrate_np(m, P, q, v, dt, args.twin_steps, rig.solver.newton_tol,
                 rig.solver.newton_max_iter)
    twin_rev_s = args.twin_steps / spr / (time.process_time() - t0)
    twin_wall = args.twin_steps / spr / (time.perf_counter() - w0)

    print(f"rig 60 krpm, grid 13x8, fixed shell, {spr} steps/rev, status {run.status}, "
          f"{run.newton_per_step:.2f} Newton iterations/step")
    print(f"compiled : {rev_s:8.1f} simulated rev/s ({args.revs} revs in {best:.3f} s, "
          f"CPU, incl. static equilibrium; wall {args.revs / best_wall:.1f} rev/s)   "
          f"target >= {TARGET_REV_S:.0f}  {'PASS' if rev_s >= TARGET_REV_S else 'MISS'}")
    print(f"twin     : {twin_rev_s:8.3f} simulated rev/s ({args.twin_steps} steps, CPU; "
          f"wall {twin_wall:.3f} rev/s)")
    ratio = rev_s / twin_rev_s
    print(f"ratio    : {ratio:8.1f} x   target >= {TARGET_RATIO:.0f}  "
          f"{'PASS' if ratio >= TARGET_RATIO else 'MISS'}")

    # per-speed cost of a 200-rev run and the 5-140 krpm / 2 krpm sweep estimate
    speeds = [float(s) * 1e3 for s in args.sweep_speeds_krpm.split(",")]
    costs = []
    for s in speeds:
        t0 = time.process_time()
        r = simulate_speed(rig, s, revs=200, keep_revs=20)  # CPU s per speed
        costs.append(time.process_time() - t0)
        print(f"  {s / 1e3:6.1f} krpm: {costs[-1]:6.3f} s per 200 revs "
              f"({steps_per_rev(rig, s)} steps/rev, {r.status})")
    grid = np.arange(5.0, 140.0 + 1e-9, 2.0) * 1e3
    est = float(np.sum(np.interp(grid, speeds, costs)))
    print(f"sweep 5-140 krpm step 2 ({grid.size} speeds x 200 revs): ~{est:.0f} s on one core, "
          f"~{est / 2:.0f} s on 2 workers (target < 120 s); max per run {max(costs):.2f} s")

    tracemalloc.start()
    run = simulate_speed(rig, speed, revs=args.revs, keep_revs=20)
    _cur, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    print(f"memory   : SpeedRun pickled {len(pickle.dumps(run)) / 1e3:.0f} kB "
          f"(20 kept revs), peak Python allocations during a run {peak / 1e6:.2f} MB")


if __name__ == "__main__":
    main()
