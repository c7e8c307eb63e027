"""Benchmark: a full speed sweep on local worker processes.

The target sweep: ``rig`` configuration, 5–140 krpm in 2 krpm steps (68
speeds), 200 revolutions per speed, 2 local worker processes — under 2
minutes on the project's 2-core machine.

Printed, all measured in this run:

* wall time of the parallel sweep and its ratio to the 120 s target;
* wall time per speed (sweep time / speeds) and simulated revolutions per
  second over the sweep;
* a serial reference: a few speeds spread over the range simulated one after
  the other in this process (warm), extrapolated to the whole sweep, and the
  parallel speed-up over it (ideal = number of workers);
* the workers' CPU time (a load-independent figure: on a busy shared machine
  the wall time measures the other users too) and the idle-machine estimate
  CPU time / workers;
* the time to turn the runs into outputs (recording, summary through
  postproc, figures), which ``rigsim sweep`` adds.

Usage::

    .venv/bin/python benchmarks/bench_sweep.py [--workers 2] [--revs 200]
        [--speeds-krpm 5:140:2] [--config rig] [--serial-sample 4] [--no-outputs]
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

TARGET_S = 120.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="rig")
    ap.add_argument("--speeds-krpm", default="5:140:2")
    ap.add_argument("--revs", type=int, default=200)
    ap.add_argument("--keep-revs", type=int, default=20)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--serial-sample", type=int, default=4,
                    help="speeds simulated serially for the speed-up reference (0 = skip)")
    ap.add_argument("--no-outputs", action="store_true", help="skip timing the output stage")
    args = ap.parse_args()

    from sim_bridge import sweep
    from sim_bridge.orbit import simulate_speed
    from sim_bridge.params import load_config

    params = load_config(args.config)
    speeds = sweep.parse_speeds_krpm(args.speeds_krpm)
    n = len(speeds)
    print(f"sweep: config {args.config!r}, {n} speeds {speeds[0] / 1e3:g}-{speeds[-1] / 1e3:g} "
          f"krpm, {args.revs} revs/speed, {args.workers} local workers, "
          f"grid {params.grid.n_theta}x{params.grid.n_z}, "
          f"{params.solver.steps_per_rev} steps/rev")

    cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    runs = sweep.run_sweep(params, speeds, revs=args.revs, keep_revs=args.keep_revs,
                           workers=args.workers, progress=True)
    wall = time.perf_counter() - t0
    cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)  # the pool's workers, joined
    worker_cpu = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)
    statuses = {s: sum(r.status == s for r in runs) for s in sorted({r.status for r in runs})}
    print(f"parallel sweep wall time      {wall:8.1f} s   (target {TARGET_S:.0f} s: "
          f"ratio {wall / TARGET_S:.2f}, {'MET' if wall < TARGET_S else 'NOT MET'})")
    print(f"wall time per speed           {wall / n:8.3f} s")
    print(f"simulated revolutions / s     {n * args.revs / wall:8.1f}   "
          f"(all workers together)")
    print(f"run status                    {statuses}")
    print(f"worker CPU time               {worker_cpu:8.1f} s   (busy "
          f"{worker_cpu / (wall * args.workers):.0%} of wall x workers = "
          f"{wall * args.workers:.1f} s; the rest: other processes' load, pool start-up)")
    print(f"CPU-bound estimate, idle {args.workers}-core machine: {worker_cpu / args.workers:.1f} s "
          f"(ratio to target {worker_cpu / args.workers / TARGET_S:.2f})")

    if args.serial_sample > 0:
        k = min(args.serial_sample, n)
        sample = [speeds[round(i * (n - 1) / max(k - 1, 1))] for i in range(k)]
        simulate_speed(params, sample[0], revs=5, keep_revs=2)  # warm: compiled kernels loaded
        t1, c1 = time.perf_counter(), time.process_time()
        for s in sample:
            simulate_speed(params, s, revs=args.revs, keep_revs=args.keep_revs)
        per_run = (time.perf_counter() - t1) / k
        per_run_cpu = (time.process_time() - c1) / k
        serial = per_run * n
        print(f"serial reference ({k} speeds)  {per_run:8.3f} s/run wall, {per_run_cpu:.3f} s/run "
              f"CPU -> {serial:.1f} s for the sweep; parallel speed-up {serial / wall:.2f}x "
              f"(ideal {args.workers}x; both under the same machine load)")
        print(f"single-core revolutions / s   {args.revs / per_run:8.1f} wall, "
              f"{args.revs / per_run_cpu:.1f} per CPU-second; pool efficiency "
              f"{per_run_cpu * n / max(worker_cpu, 1e-9):.0%} (serial CPU / worker CPU: "
              "process start, imports and IPC cost the rest)")

    if not args.no_outputs:
        with tempfile.TemporaryDirectory() as tmp:
            t2 = time.perf_counter()
            files = sweep.write_sweep_outputs(runs, Path(tmp), params=params)
            t_out = time.perf_counter() - t2
        print(f"outputs (recording, summary via postproc, figures): {t_out:.1f} s, "
              f"{len(files)} files; sweep + outputs {wall + t_out:.1f} s "
              f"(ratio to target {(wall + t_out) / TARGET_S:.2f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
