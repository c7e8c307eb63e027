"""Benchmark: identify clearance + imbalance magnitude + angle from a 60-point coast-down.

Target: at most 60 s on the project's 2-core machine, including the transient
sweeps that correct and confirm the optimum.

The "measured" coast-down is synthetic: the ``rig`` model at a known clearance,
imbalance and angle, 60 speeds 10–128 krpm (2 krpm steps), ``--revs`` revolutions
per speed from static equilibrium, written as a recording through the bridge, with
0.15 µm rms white probe noise (``PROBE_NOISE_M``). It is made once (not timed;
kept with ``--cache DIR``). The identification starts from deliberately wrong
configured values. Windows with sub-synchronous whirl are left out of the fit (the
rig whirls between ~35 and ~100 krpm at these clearances), so fewer than 60 points
enter the misfit; the number is printed.

Printed, all measured in this run:

* surrogate evaluations per second (one evaluation = the linear 1X response at
  every used speed) and per speed, warm, in this process;
* the wall time of the whole identification with 1 and with 2 local workers, their
  ratio to the 60 s target, the speed-up 1 → 2 workers, and the CPU time of this
  process and its workers (load-independent: the machine is shared);
* the time of each stage and the recovered values against the truth (error / σ).

Usage::

    .venv/bin/python benchmarks/bench_identify.py [--workers 1,2] [--revs 30]
        [--corrections 3] [--cache DIR]
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

TARGET_S = 60.0
TRUTH = {"bearing.clearance_um": 32.6, "imbalance.mg_mm": 640.0, "imbalance.phase_deg": 37.5}
START = ["bearing.clearance_um=33.8", "imbalance.mg_mm=520", "imbalance.phase_deg=0"]
FREE = ["bearing.clearance_um=31.5:35", "imbalance.mg_mm=500:900", "imbalance.phase_deg=-90:90"]


def _cpu_s() -> float:
    me = resource.getrusage(resource.RUSAGE_SELF)
    ch = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + ch.ru_utime + ch.ru_stime


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", default="1,2", help="worker counts to time (default 1,2)")
    ap.add_argument("--revs", type=int, default=30,
                    help="revolutions per speed, synthetic data and transient sweeps (default 30)")
    ap.add_argument("--corrections", type=int, default=3)
    ap.add_argument("--cache", type=Path, default=None, help="folder keeping the synthetic data")
    args = ap.parse_args()

    import numpy as np

    from sim_bridge.bridge import write_recording
    from sim_bridge.identify import (
        PROBE_NOISE_M,
        _Evaluator,
        _Executor,
        _Problem,
        add_probe_noise,
        identify,
        measured_from_recording,
        parse_free,
    )
    from sim_bridge.params import apply_overrides, load_config
    from sim_bridge.sweep import run_sweep

    tmp = None
    folder = args.cache
    if folder is None:
        tmp = tempfile.TemporaryDirectory(prefix="bench_identify_")
        folder = Path(tmp.name)
    folder.mkdir(parents=True, exist_ok=True)
    rec = folder / f"coastdown_60_{args.revs}revs.h5"
    rig = load_config("rig")
    if not rec.exists():
        truth = apply_overrides(rig, [f"{k}={v!r}" for k, v in TRUTH.items()])
        speeds = [10e3 + 2e3 * k for k in range(60)]
        t0 = time.perf_counter()
        runs = run_sweep(truth, speeds, revs=args.revs, keep_revs=10, workers=2, progress=False)
        write_recording(runs, rec)
        add_probe_noise(rec, PROBE_NOISE_M, seed=60)
        print(f"synthetic coast-down: 60 speeds x {args.revs} revs in "
              f"{time.perf_counter() - t0:.1f} s (not part of the timing)")
    start = apply_overrides(rig, START)
    meas = measured_from_recording(rec)
    print(f"measured: {meas.n_points} of 60 windows used ({len(meas.excluded)} left out, "
          f"sub-synchronous whirl), median sigma {np.median(meas.sigma_m) * 1e9:.1f} nm")

    # surrogate evaluations per second (warm, this process)
    free = tuple(parse_free(f) for f in FREE)
    prob = _Problem(start, free, meas.speeds_rpm, meas.roles, meas.phasor_m, meas.sigma_m,
                    ("1x",), float("nan"), float("nan"), np.zeros(0))
    with _Executor(1, None) as ex:
        ev = _Evaluator(prob, ex)
        ev.unit(np.full(3, 0.5))
        n_eval = 5
        t0 = time.perf_counter()
        ev.units([np.array([0.1 + 0.15 * k, 0.5, 0.5]) for k in range(n_eval)])
        dt = time.perf_counter() - t0
    print(f"surrogate: {n_eval / dt:.2f} evaluations/s ({meas.n_points} speeds each), "
          f"{dt / n_eval / meas.n_points * 1e3:.1f} ms per speed")

    walls = {}
    for w in (int(v) for v in args.workers.split(",")):
        cpu0, t0 = _cpu_s(), time.perf_counter()
        res = identify(rec, start, free=FREE, workers=w, transient_revs=args.revs,
                       transient_keep_revs=10, corrections=args.corrections)
        wall = time.perf_counter() - t0
        cpu = _cpu_s() - cpu0
        walls[w] = wall
        print(f"\nworkers {w}: identification {wall:.1f} s wall ({wall / TARGET_S:.2f} x the "
              f"{TARGET_S:.0f} s target), CPU {cpu:.1f} s (this process + workers); "
              f"{res.evaluations} surrogate evaluations, {res.transient_speeds} transient runs "
              f"({len(res.history)} sweeps)")
        print("  stages: " + ", ".join(f"{k} {v:.1f} s" for k, v in res.stage_times_s.items()))
        for k, p in res.parameters.items():
            print(f"  {k}: {p.value:.4f} +/- {p.sigma:.3g} (truth {TRUTH[k]}, error "
                  f"{(p.value - TRUTH[k]) / p.sigma:+.2f} sigma)")
        m = res.misfit()
        print(f"  reduced chi2: initial {m['reduced_chi2_initial']:.4g}, surrogate "
              f"{m['reduced_chi2_fit_surrogate']:.4g}, transient {m['reduced_chi2_fit_transient']:.4g}")
    if 1 in walls and 2 in walls:
        print(f"\nscaling 1 -> 2 workers: {walls[1]:.1f} s -> {walls[2]:.1f} s, speed-up "
              f"{walls[1] / walls[2]:.2f} (ideal 2; the pool start and the serial optimiser "
              "steps do not scale)")
    if tmp is not None:
        tmp.cleanup()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
