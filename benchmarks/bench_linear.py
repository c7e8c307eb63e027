"""Linear analysis speed and grid convergence (sim_bridge.linear).

Figures printed (each with its target and PASS/MISS):

1. impedances for 20 frequency ratios at one speed, rig, 13 × 8 grid, one core:
   the whole ``impedance()`` call (static solution + linearisation + 20 ν) and
   the 20 ν alone from an existing linearisation (CPU time);
2. a natural-frequency map of 60 speeds (eigen method) on 2 worker processes (wall);
3. a 20 × 20 stability map (clearance × pad tilt stiffness; scan ``--map-speeds``,
   onset bracket narrowed to ``--map-resolution`` krpm) on 2 workers: wall time and
   the CPU seconds of the workers, and — in the same run, on 3 points of the map —
   CPU and onset against a plain scan at the resolution step (the dense method);
4. grid convergence of the rig's rotor natural frequencies and damping at 60 krpm
   (13 × 8, 19 × 11, 25 × 15, 31 × 18): the coarsest grid within 0.5 % of the finest.

BLAS runs single-threaded (set before numpy loads) so "one core" means one core and
two workers use two.

Run::

    .venv/bin/python benchmarks/bench_linear.py [--skip-map]
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from sim_bridge.linear import (  # noqa: E402
    _bearing_z,
    eigen_modes,
    impedance,
    linearize,
    natural_frequencies,
    stability_map,
)
from sim_bridge.params import apply_overrides, load_config  # noqa: E402

T_IMP_S = 0.050
T_MAP60_S = 10.0
T_SMAP_S = 120.0


def _verdict(ok: bool) -> str:
    return "PASS" if ok else "MISS"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skip-map", action="store_true", help="skip the 20x20 stability map")
    ap.add_argument("--map-speeds", default="20:90:10", help="krpm START:STOP:STEP per map point")
    ap.add_argument("--map-resolution", type=float, default=1.0,
                    help="krpm to which each point's onset is bracketed")
    args = ap.parse_args()
    rig = load_config("rig")
    nu = np.linspace(0.2, 4.0, 20)
    impedance(rig, 60_000.0, nu)  # compile / load the numba cache

    best = np.inf
    for _ in range(5):
        t0 = time.process_time()
        impedance(rig, 60_000.0, nu)
        best = min(best, time.process_time() - t0)
    lin = linearize(rig, 60_000.0)
    om = nu * lin.omega
    best_z = np.inf
    for _ in range(5):
        t0 = time.process_time()
        _bearing_z(lin, 1j * om, per_pad=True)
        best_z = min(best_z, time.process_time() - t0)
    print(f"impedance, 20 nu, rig 60 krpm, 13x8, one core: {best * 1e3:.1f} ms CPU incl. the "
          f"static solution ({best_z * 1e3:.1f} ms for the 20 nu alone)   target <= "
          f"{T_IMP_S * 1e3:.0f} ms  {_verdict(best <= T_IMP_S)}")

    t0 = time.process_time()
    eigen_modes(lin)
    print(f"eigen modes at one speed (state size {lin.state_matrix()[0].shape[0]}): "
          f"{(time.process_time() - t0) * 1e3:.0f} ms CPU")

    speeds = np.linspace(5_000.0, 140_000.0, 60)
    t0, w0 = time.process_time(), time.perf_counter()
    natural_frequencies(rig, speeds, workers=1)
    cpu1, wall1 = time.process_time() - t0, time.perf_counter() - w0
    w0 = time.perf_counter()
    nf = natural_frequencies(rig, speeds, workers=2)
    wall = time.perf_counter() - w0
    print(f"natural-frequency map, 60 speeds 5-140 krpm, eigen: in this process {cpu1:.2f} s CPU "
          f"({wall1:.2f} s wall); on 2 workers {wall:.2f} s wall incl. starting them "
          f"(onset {nf.onset.onset_speed_rpm / 1e3:.2f} krpm)   target <= {T_MAP60_S:.0f} s  "
          f"{_verdict(min(wall, wall1) <= T_MAP60_S)}")

    if not args.skip_map:
        a, b, st = (float(v) for v in args.map_speeds.split(":"))
        mspeeds = np.arange(a, b + 1e-9, st) * 1e3
        res = args.map_resolution * 1e3
        vary = [("bearing.clearance_um", np.linspace(26.0, 40.0, 20)),
                ("pads.tilt_stiffness_n_m_per_rad", np.linspace(5.0, 100.0, 20))]
        c0, w0 = os.times(), time.perf_counter()
        smap = stability_map(rig, vary, mspeeds, resolution_rpm=res, workers=2)
        wall = time.perf_counter() - w0
        c1 = os.times()
        cpu = (c1.children_user + c1.children_system + c1.user + c1.system
               - c0.children_user - c0.children_system - c0.user - c0.system)
        n_unst = sum(p.onset_speed_rpm is not None for p in smap.points)
        print(f"stability map 20x20 (clearance x tilt stiffness), scan {args.map_speeds} krpm, "
              f"onset to {args.map_resolution:g} krpm, 2 workers: {wall:.1f} s wall, {cpu:.1f} "
              f"CPU-s incl. this process, {cpu / cpu1:.1f}x the 60-speed map's CPU above "
              f"({n_unst} of 400 unstable in range)   target <= "
              f"{T_SMAP_S:.0f} s wall on 2 idle cores  {_verdict(wall <= T_SMAP_S)}")
        # the same run: 3 of its points against a plain scan at the resolution step
        sub = [("bearing.clearance_um", [29.0, 33.0, 36.0]),
               ("pads.tilt_stiffness_n_m_per_rad", [50.0])]
        t0 = time.process_time()
        ref = stability_map(rig, sub, np.arange(a * 1e3, b * 1e3 + 1e-6, res))
        t_dense = time.process_time() - t0
        t0 = time.process_time()
        fine = stability_map(rig, sub, mspeeds, resolution_rpm=res)
        t_fine = time.process_time() - t0
        dev = max(abs(p.onset_speed_rpm - q.onset_speed_rpm)
                  for p, q in zip(fine.points, ref.points, strict=True))
        print(f"  3 points vs a plain scan at {args.map_resolution:g} krpm steps: onset within "
              f"{dev:.0f} rpm (resolution {res:.0f} rpm), CPU {t_fine:.2f} s vs {t_dense:.2f} s "
              f"(ratio {t_dense / t_fine:.1f})  {_verdict(dev <= res)}")

    # grid convergence of the rotor modes at 60 krpm
    grids = [(13, 8), (19, 11), (25, 15), (31, 18)]
    res = {}
    for g in grids:
        p = apply_overrides(rig, [f"grid.n_theta={g[0]}", f"grid.n_z={g[1]}"])
        t0 = time.process_time()
        modes = [md for md in eigen_modes(linearize(p, 60_000.0)) if md.body == "rotor"]
        res[g] = {md.whirl: md for md in modes}
        print(f"  grid {g[0]}x{g[1]}: " + ", ".join(
            f"rotor {w} {md.freq_hz:.2f} Hz zeta {md.damping_ratio:.4f}"
            for w, md in sorted(res[g].items())) + f"  ({time.process_time() - t0:.1f} s CPU)")
    ref = res[grids[-1]]
    conv = None
    for g in grids:
        errs = [abs(res[g][w].freq_hz / ref[w].freq_hz - 1) for w in ref if w in res[g]]
        print(f"  grid {g[0]}x{g[1]}: natural frequency within {max(errs) * 100:.2f} % of "
              f"{grids[-1][0]}x{grids[-1][1]}")
        if conv is None and max(errs) <= 0.005:
            conv = g
    print(f"converged (<= 0.5 % in natural frequency) from grid {conv[0]}x{conv[1]}"
          if conv else "not converged within 0.5 % on the grids tried")


if __name__ == "__main__":
    main()
