"""``rigsim``: command line of the orbit simulator.

Subcommands
-----------
``rigsim plain-journal --bearing-number L --eccentricity E --l-over-d R [--grid NxM] [--json]``
    Steady load ``W/(pa L D)`` and attitude angle of a plain 360° gas journal
    with the simulator's film solver.
``rigsim run CONFIG --speed-krpm S [--revs N] [--keep-revs K] [--set KEY=VALUE ...] --out DIR``
    One constant-speed orbit simulation: the rig recording (``recording.h5``),
    orbit, pad motion, film thickness and pressure fields (``run.npz``,
    ``orbit.csv``, ``film_midplane.csv``), ``summary.json`` with postproc's 1X of
    the recording, and a PNG figure. With ``--to-krpm E`` a run-up/coast-down
    from S to E over N revolutions (``ramp.h5``, ``ramp.npz``, ``ramp_1x.csv`` and
    the Bode plot ``ramp.png`` through postproc, ``ramp_film.png``).
``rigsim sweep ...``
    Speed sweeps (registered by :mod:`sim_bridge.sweep` when that module exists).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
from collections.abc import Sequence
from pathlib import Path

__all__ = ["build_parser", "main"]


def _add_plain_journal(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plain-journal", help="steady load of a plain 360° gas journal",
                       description="Steady compressible Reynolds solution of a plain journal: "
                       "prints W/(pa L D) and the attitude angle (deg).")
    p.add_argument("--bearing-number", type=float, required=True,
                   help="Λ = (6 μ ω / pa)(R/C)²")
    p.add_argument("--eccentricity", type=float, required=True, help="ε = e/C in [0, 1)")
    p.add_argument("--l-over-d", type=float, required=True, help="L/D")
    p.add_argument("--grid", default="72x12",
                   help="θ nodes around x Z nodes over the half length (default 72x12)")
    p.add_argument("--json", action="store_true", help="print JSON {load, attitude_deg, ...}")
    p.set_defaults(func=_cmd_plain_journal)


def _cmd_plain_journal(args: argparse.Namespace) -> int:
    from sim_bridge.journal import parse_grid, plain_journal

    nt, nz = parse_grid(args.grid)
    r = plain_journal(args.bearing_number, args.eccentricity, args.l_over_d, n_theta=nt, n_z=nz)
    if args.json:
        print(json.dumps({"load": r.load, "attitude_deg": r.attitude_deg,
                          "bearing_number": r.bearing_number, "eccentricity": r.eccentricity,
                          "l_over_d": r.l_over_d, "grid": f"{nt}x{nz}"}))
    else:
        print(f"Λ = {r.bearing_number:g}, ε = {r.eccentricity:g}, L/D = {r.l_over_d:g}, "
              f"grid {nt}x{nz}: W/(pa L D) = {r.load:.6g}, attitude = {r.attitude_deg:.3f} deg")
    return 0


def _add_run(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("run", help="simulate one constant speed and write its outputs",
                       description="Orbit simulation at one speed from static equilibrium.")
    p.add_argument("config", help="TOML rig description or bundled name (rig, "
                   "flexible_shell_study)")
    p.add_argument("--speed-krpm", type=float, required=True)
    p.add_argument("--revs", type=int, default=200, help="revolutions simulated (default 200)")
    p.add_argument("--keep-revs", type=int, default=20,
                   help="last revolutions kept in the outputs (default 20)")
    p.add_argument("--to-krpm", type=float, default=None,
                   help="run-up/coast-down: change the speed linearly from --speed-krpm to "
                   "this over --revs revolutions (one constant speed per revolution)")
    p.add_argument("--samples-per-rev", type=int, default=None,
                   help="time steps per revolution (default from [solver])")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config key, e.g. --set bearing.clearance_um=35")
    p.add_argument("--out", required=True, type=Path,
                   help="output directory (created; an earlier run's files in it are replaced)")
    p.set_defaults(func=_cmd_run)


def _cmd_run(args: argparse.Namespace) -> int:
    if args.out.exists() and not args.out.is_dir():
        raise ValueError(f"--out {args.out} is a file; give a directory for the outputs")
    from sim_bridge.orbit import simulate_speed
    from sim_bridge.outputs import write_run
    from sim_bridge.params import apply_overrides, load_config

    params = apply_overrides(load_config(args.config), args.overrides)
    if args.to_krpm is not None:
        from sim_bridge.orbit import simulate_ramp
        from sim_bridge.outputs import write_ramp

        ramp = simulate_ramp(params, args.speed_krpm * 1e3, args.to_krpm * 1e3, revs=args.revs,
                             samples_per_rev=args.samples_per_rev)
        files = write_ramp(ramp, args.out)
        print(f"{ramp.status} ({ramp.message}); wrote {', '.join(f.name for f in files)}")
        return 0 if ramp.status == "ok" else 2
    run = simulate_speed(params, args.speed_krpm * 1e3, revs=args.revs, keep_revs=args.keep_revs,
                         samples_per_rev=args.samples_per_rev)
    files = write_run(run, params, args.out)
    print(f"{args.speed_krpm:g} krpm: {run.status} ({run.message}); "
          f"min film {run.min_film_m * 1e6:.2f} um; wrote {', '.join(f.name for f in files)}")
    return 0 if run.status in ("ok", "unstable") else 2


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rigsim", description="Gas-bearing orbit simulator.")
    sub = parser.add_subparsers(dest="command", required=True)
    _add_plain_journal(sub)
    _add_run(sub)
    # `rigsim sweep` lives in sim_bridge/sweep.py (simsweep); registered when it exists.
    if importlib.util.find_spec("sim_bridge.sweep") is not None:
        from sim_bridge import sweep

        sweep.add_subparser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    from sim_bridge.params import ConfigError

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ConfigError, ValueError, FileNotFoundError) as exc:
        print(f"rigsim {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
