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
  ratio to the 60 s target, the speed-up 1 → 2 workers, the load average, and the
  CPU time of this process and of its workers (load-independent: the machine is
  shared) with the wall time they imply on an idle machine (this process's CPU plus
  the workers' divided by their number: this process waits while they compute);
* the time of each stage and the recovered values against the truth (error / σ).

Usage::

    .venv/bin/python benchmarks/bench_identify.py [--workers 1,2] [--revs 30]
        [--corrections 3] [--cache DIR] [--convergence]

``--convergence`` adds the measurement behind the choice of revolutions and steps
per revolution of the transient sweeps (see ``convergence``).
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from pathlib import Path

TARGET_S = 60.0
TRUTH = {"bearing.clearance_um": 32.6, "imbalance.mg_mm": 640.0, "imbalance.phase_deg": 37.5}
START = ["bearing.clearance_um=33.8", "imbalance.mg_mm=520", "imbalance.phase_deg=0"]
FREE = ["bearing.clearance_um=31.5:35", "imbalance.mg_mm=500:900", "imbalance.phase_deg=-90:90"]


def _cpu_s() -> tuple[float, float]:
    """CPU seconds of (this process, its finished child processes)."""
    me = resource.getrusage(resource.RUSAGE_SELF)
    ch = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime, ch.ru_utime + ch.ru_stime


def _rotor_1x(run, start_rev: int, stop_rev: int) -> tuple[complex, complex]:
    """1X phasors (m) of the rotor's x and y over revolutions [start_rev, stop_rev) of
    the kept part of ``run`` (least squares on cos, sin and a constant)."""
    import numpy as np

    spr = run.samples_per_rev
    sl = slice(start_rev * spr, stop_rev * spr)
    th = 2.0 * np.pi * (np.arange(sl.stop - sl.start) + 1) / spr
    a = np.stack([np.cos(th), np.sin(th), np.ones_like(th)], axis=1)
    out = []
    for sig in (run.rotor_x_m[sl], run.rotor_y_m[sl]):
        c = np.linalg.lstsq(a, sig, rcond=None)[0]
        out.append(complex(c[0], -c[1]))
    return out[0], out[1]


def convergence(truth, speeds_krpm=(10, 16, 24, 34, 100, 110, 128)) -> None:
    """How many revolutions and steps per revolution a 1X from static equilibrium needs:
    the 1X of the 10 revolutions ending at revolution N against that of revolutions
    50-60, and the 1X after 30 revolutions at 50/70/200 steps per revolution against
    the default 100 (rotor x / y, nm; compare with the data's median σ)."""
    from sim_bridge.orbit import simulate_speed

    print("\n1X convergence from static equilibrium (|deviation| x/y, nm):")
    for s in speeds_krpm:
        run = simulate_speed(truth, s * 1e3, revs=60, keep_revs=60)
        ref = _rotor_1x(run, 50, 60)
        devs = []
        for n in (15, 20, 25, 30, 40, 50):
            v = _rotor_1x(run, n - 10, n)
            devs.append(f"{n} revs {abs(v[0] - ref[0]) * 1e9:.1f}/{abs(v[1] - ref[1]) * 1e9:.1f}")
        base = simulate_speed(truth, s * 1e3, revs=30, keep_revs=10)
        b = _rotor_1x(base, 0, 10)
        steps = []
        for spr in (50, 70, 200):
            v = _rotor_1x(simulate_speed(truth, s * 1e3, revs=30, keep_revs=10,
                                         samples_per_rev=spr), 0, 10)
            steps.append(f"{spr}/rev {abs(v[0] - b[0]) * 1e9:.1f}/{abs(v[1] - b[1]) * 1e9:.1f}")
        print(f"  {s:4.0f} krpm, |1X| {abs(ref[0]) * 1e6:.2f} um: vs revs 50-60: "
              + ", ".join(devs) + "; 30 revs vs 100 steps/rev: " + ", ".join(steps))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", default="1,2", help="worker counts to time (default 1,2)")
    ap.add_argument("--revs", type=int, default=30,
                    help="revolutions per speed, synthetic data and transient sweeps (default 30)")
    ap.add_argument("--corrections", type=int, default=3)
    ap.add_argument("--cache", type=Path, default=None, help="folder keeping the synthetic data")
    ap.add_argument("--convergence", action="store_true",
                    help="also print how the transient 1X converges with revolutions and steps "
                    "per revolution (about 10 s of CPU)")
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
    if args.convergence:
        convergence(apply_overrides(rig, [f"{k}={v!r}" for k, v in TRUTH.items()]))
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
        (me0, ch0), t0 = _cpu_s(), time.perf_counter()
        res = identify(rec, start, free=FREE, workers=w, transient_revs=args.revs,
                       transient_keep_revs=10, corrections=args.corrections)
        wall = time.perf_counter() - t0
        me1, ch1 = _cpu_s()
        me, ch = me1 - me0, ch1 - ch0
        load = os.getloadavg()[0]
        walls[w] = wall
        # this process waits while the workers compute, so an idle machine with w cores
        # takes about its own CPU time plus the workers' shared out over the w cores
        idle = me + ch / w
        print(f"\nworkers {w}: identification {wall:.1f} s wall ({wall / TARGET_S:.2f} x the "
              f"{TARGET_S:.0f} s target) at load average {load:.1f} on {os.cpu_count()} cores; "
              f"CPU {me + ch:.1f} s ({me:.1f} s this process, {ch:.1f} s workers) -> about "
              f"{idle:.1f} s on an idle machine ({idle / TARGET_S:.2f} x the target); "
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
