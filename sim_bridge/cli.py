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
``rigsim impedance CONFIG --speed-krpm S --out DIR [--freq-ratios A:B:S]``
    Bearing stiffness and damping coefficients vs frequency ratio
    (``impedance.csv``, ``impedance.png``; :func:`sim_bridge.linear.impedance`).
``rigsim natural-frequencies CONFIG --speeds-krpm A:B:S --out DIR [--method eigen|modal-stiffness]``
    Campbell diagram, damping, critical speeds, onset of instability and the linear
    1X response (``natural_frequencies.csv``, ``critical_speeds.csv``,
    ``stability.csv``, ``campbell.png/.svg``, ``damping.png/.svg``, ``sync.csv``,
    ``summary.csv``, ``synchronous_coefficients.csv``; :mod:`sim_bridge.linear`).
``rigsim stability-map CONFIG --vary KEY=A:B:S [--vary KEY2=...] --speeds-krpm A:B:S --out DIR``
    Onset speed over one or two parameters (``stability_map.csv``, ``stability_map.png``).
``rigsim identify MEASURED CONFIG --free KEY=LO:HI [--free ...] --out DIR``
    Fit config keys to a measured coast-down (``identified.toml``, ``fit.json``,
    ``fit_bode_front.png``/``rear``, ``misfit_map.png``; :mod:`sim_bridge.identify`).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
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


def _add_common_linear(p: argparse.ArgumentParser) -> None:
    p.add_argument("config", help="TOML rig description or bundled name (rig, "
                   "flexible_shell_study)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config key, e.g. --set bearing.clearance_um=35")
    p.add_argument("--out", required=True, type=Path, help="output directory")


def _add_parallel(p: argparse.ArgumentParser, default_workers: int | None) -> None:
    p.add_argument("--workers", type=int, default=default_workers,
                   help="local worker processes (default: "
                   f"{'CPU cores' if default_workers is None else 'this process'})")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="Dask scheduler, e.g. tcp://host:8786")


def _add_impedance(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("impedance", help="bearing stiffness and damping coefficients vs ν",
                       description="Linearised bearing impedance Z_B(ν) = K + iΩC at one speed "
                       "(pads condensed, shell fixed), bearing and per pad.")
    _add_common_linear(p)
    p.add_argument("--speed-krpm", type=float, required=True)
    p.add_argument("--freq-ratios", default="0.2:4:0.2", metavar="START:STOP:STEP",
                   help="frequency ratios ν = Ω/ω (default 0.2:4:0.2)")
    p.set_defaults(func=_cmd_impedance)


def _cmd_impedance(args: argparse.Namespace) -> int:
    from sim_bridge.linear import impedance, parse_freq_ratios
    from sim_bridge.linear_outputs import write_impedance
    from sim_bridge.params import apply_overrides, load_config

    params = apply_overrides(load_config(args.config), args.overrides)
    nu = parse_freq_ratios(args.freq_ratios)
    params.check_speed(args.speed_krpm * 1e3)
    imp = impedance(params, args.speed_krpm * 1e3, nu)
    files = write_impedance(imp, args.out)
    print(f"{args.speed_krpm:g} krpm: {imp.status}{' (' + imp.message + ')' if imp.message else ''}"
          f"; wrote {', '.join(f.name for f in files)}")
    return 0 if imp.status == "ok" else 2


def _add_natural_frequencies(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("natural-frequencies",
                       help="Campbell diagram, critical speeds, onset of instability",
                       description="Natural frequencies vs speed from the linearised model, the "
                       "critical speeds (1X crossings), the onset speed of instability and the "
                       "linear 1X imbalance response.")
    _add_common_linear(p)
    p.add_argument("--speeds-krpm", required=True, metavar="START:STOP:STEP")
    p.add_argument("--method", choices=("eigen", "modal-stiffness"), default="eigen",
                   help="eigen: damped complex eigenvalues (default); modal-stiffness: the "
                   "thesis's method on the --freq-ratios grid")
    p.add_argument("--freq-ratios", default="0.2:4:0.2", metavar="START:STOP:STEP",
                   help="ν grid of the modal-stiffness method (default 0.2:4:0.2)")
    # ~70 ms per speed: starting worker processes (~2-4 s each) only pays for long maps
    _add_parallel(p, 1)
    p.set_defaults(func=_cmd_natural_frequencies)


def _speeds(params, text: str) -> list[float]:
    from sim_bridge.sweep import parse_speeds_krpm

    speeds = parse_speeds_krpm(text)
    for s in speeds:
        params.check_speed(s)
    return speeds


def _cmd_natural_frequencies(args: argparse.Namespace) -> int:
    from sim_bridge.linear import (
        impedance,
        natural_frequencies,
        parse_freq_ratios,
        unbalance_response,
    )
    from sim_bridge.linear_outputs import (
        write_natural_frequencies,
        write_synchronous_coefficients,
        write_unbalance_response,
    )
    from sim_bridge.params import apply_overrides, load_config

    params = apply_overrides(load_config(args.config), args.overrides)
    speeds = _speeds(params, args.speeds_krpm)
    nu = parse_freq_ratios(args.freq_ratios)
    try:
        nf = natural_frequencies(params, speeds, method=args.method, freq_ratios=nu,
                                 workers=args.workers, scheduler=args.scheduler)
    except ConnectionError as exc:
        print(f"rigsim natural-frequencies: error: {exc}", file=sys.stderr)
        return 2
    name = f" ({params.name})" if params.name else ""
    files = write_natural_frequencies(nf, args.out, title=f"Campbell diagram{name}, {nf.method}")
    files += write_unbalance_response(unbalance_response(params, speeds), args.out)
    files.append(write_synchronous_coefficients([impedance(params, s, [1.0]) for s in speeds],
                                                args.out / "synchronous_coefficients.csv"))
    bad = [sm for sm in nf.speeds if sm.status != "ok"]
    for sm in bad:
        print(f"{sm.speed_rpm / 1e3:g} krpm: {sm.status} ({sm.message})", file=sys.stderr)
    o = nf.onset
    onset = ("stable over the range" if o.onset_speed_rpm is None else
             f"onset of instability {o.onset_speed_rpm / 1e3:.2f} krpm, whirl {o.whirl_ratio:.3f}X")
    crit = ", ".join(f"{c.critical_speed_rpm / 1e3:.1f}" for c in nf.critical_speeds) or "none"
    print(f"critical speeds (krpm): {crit}; {onset}; wrote {', '.join(f.name for f in files)}")
    return 0


def parse_vary(text: str) -> tuple[str, list[float]]:
    """``KEY=START:STOP:STEP`` (or ``KEY=v1,v2,...``) → (key, values); the key must exist."""
    from sim_bridge.params import SCHEMA, ConfigError, parse_grid_values

    if "=" not in text:
        raise ConfigError(f"--vary {text!r}: expected KEY=START:STOP:STEP, e.g. "
                          "bearing.clearance_um=30:36:1")
    key, rng = (t.strip() for t in text.split("=", 1))
    sec, _, k = key.partition(".")
    if sec not in SCHEMA or k not in SCHEMA[sec]:
        allowed = sorted(f"{s}.{n}" for s, keys in SCHEMA.items() for n, v in keys.items()
                         if v[2] in ("float", "pads"))
        raise ConfigError(f"--vary {key}: no such config key; numeric keys: {', '.join(allowed)}")
    if SCHEMA[sec][k][2] not in ("float", "pads"):
        raise ConfigError(f"--vary {key}: not a numeric key (kind {SCHEMA[sec][k][2]})")
    return key, parse_grid_values(rng, f"--vary {key}=")


def _add_stability_map(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("stability-map", help="onset speed of instability over 1 or 2 parameters",
                       description="Onset speed of instability and lowest modal damping over a "
                       "grid of one or two config keys (linearised model), in parallel.")
    _add_common_linear(p)
    p.add_argument("--vary", action="append", required=True, metavar="KEY=START:STOP:STEP",
                   help="config key and range, e.g. bearing.clearance_um=30:36:1 (once or twice)")
    p.add_argument("--speeds-krpm", required=True, metavar="START:STOP:STEP")
    p.add_argument("--resolution-krpm", type=_resolution_krpm, default=1.0, metavar="R",
                   help="narrow each onset to R krpm between the scan speeds (default: "
                   "%(default)s; 0: interpolate within the scan step)")
    _add_parallel(p, None)
    p.set_defaults(func=_cmd_stability_map)


def _resolution_krpm(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= 0.0):
        raise argparse.ArgumentTypeError(f"{text!r}: give a resolution >= 0 in krpm, e.g. 1")
    return value


def _cmd_stability_map(args: argparse.Namespace) -> int:
    from sim_bridge.linear import stability_map
    from sim_bridge.linear_outputs import write_stability_map
    from sim_bridge.params import apply_overrides, load_config
    from sim_bridge.sweep import parse_speeds_krpm

    params = apply_overrides(load_config(args.config), args.overrides)
    vary = [parse_vary(v) for v in args.vary]
    speeds = parse_speeds_krpm(args.speeds_krpm)
    try:
        smap = stability_map(params, vary, speeds, workers=args.workers,
                             scheduler=args.scheduler,
                             resolution_rpm=args.resolution_krpm * 1e3 or None)
    except ConnectionError as exc:
        print(f"rigsim stability-map: error: {exc}", file=sys.stderr)
        return 2
    files = write_stability_map(smap, args.out)
    n_unst = sum(p.onset_speed_rpm is not None for p in smap.points)
    print(f"{len(smap.points)} grid points, {n_unst} unstable in range; "
          f"wrote {', '.join(f.name for f in files)}")
    return 0


def _add_identify(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("identify", help="fit config keys to a measured coast-down",
                       description="Identify bearing and imbalance parameters from a measured "
                       "recording: weighted complex 1X misfit, Sobol' start set and bounded least "
                       "squares on the linear 1X response, transient sweeps to correct and "
                       "confirm the optimum.")
    p.add_argument("measured", type=Path, help="measured recording (HDF5)")
    p.add_argument("config", help="TOML rig description or bundled name")
    p.add_argument("--free", action="append", required=True, metavar="KEY=LO:HI",
                   help="free config key and bounds, e.g. bearing.clearance_um=31:36 (repeatable)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config key before fitting")
    p.add_argument("--out", required=True, type=Path, help="output directory")
    p.add_argument("--speeds-krpm", default=None, metavar="A:B",
                   help="use only windows between A and B krpm")
    p.add_argument("--probes", default=None, metavar="FH,FV,...", help="probes (default: all)")
    p.add_argument("--targets", default="1x", metavar="1x[,subsync]",
                   help="misfit terms: 1x (always), subsync (onset of sub-synchronous whirl)")
    p.add_argument("--corrections", type=int, default=3,
                   help="at most this many transient-corrected refits, stopping when a refit "
                   "moves every parameter by < 0.5 sigma (default 3; 0 = surrogate only)")
    p.add_argument("--transient-revs", type=int, default=40,
                   help="revolutions per speed of the transient sweeps (default 40)")
    p.add_argument("--no-transient", action="store_true", help="skip the transient sweeps")
    p.add_argument("--starts", type=int, default=8, help="Sobol' start points (default 8)")
    p.add_argument("--map-grid", type=int, default=11,
                   help="model evaluations per non-imbalance axis of misfit_map.png (0: no map)")
    _add_parallel(p, None)
    p.set_defaults(func=_cmd_identify)


def _cmd_identify(args: argparse.Namespace) -> int:
    from sim_bridge.identify import identify, parse_free, parse_speed_range_krpm
    from sim_bridge.identify_outputs import write_identify_outputs
    from sim_bridge.params import apply_overrides, load_config

    params = apply_overrides(load_config(args.config), args.overrides)
    free = [parse_free(f) for f in args.free]
    rng = parse_speed_range_krpm(args.speeds_krpm) if args.speeds_krpm else None
    probes = [r.strip() for r in args.probes.split(",") if r.strip()] if args.probes else None
    targets = [t.strip() for t in args.targets.split(",") if t.strip()]
    try:
        ident = identify(args.measured, params, free=free, speed_range_rpm=rng, probes=probes,
                         targets=targets, workers=args.workers, scheduler=args.scheduler,
                         n_starts=args.starts, corrections=args.corrections,
                         transient=not args.no_transient, transient_revs=args.transient_revs,
                         progress=lambda msg: print(msg, file=sys.stderr, flush=True))
        files = write_identify_outputs(ident, args.out, map_grid=args.map_grid,
                                       workers=args.workers, scheduler=args.scheduler)
    except ConnectionError as exc:
        print(f"rigsim identify: error: {exc}", file=sys.stderr)
        return 2
    for k, pf in ident.parameters.items():
        sig = "not determined" if pf.sigma is None else f"+/- {pf.sigma:.3g}"
        flag = f"  [{pf.reason}]" if pf.poorly_determined else ""
        print(f"{k} = {pf.value:.6g} {sig}{flag}")
    mis = ident.misfit()
    tr = mis["reduced_chi2_fit_transient"]
    print(f"reduced chi2: initial {mis['reduced_chi2_initial']:.4g}, fitted surrogate "
          f"{mis['reduced_chi2_fit_surrogate']:.4g}, transient at the fit "
          f"{'n/a' if tr is None else f'{tr:.4g}'}; {ident.measured.n_points} points, "
          f"{ident.evaluations} surrogate evaluations, {ident.wall_time_s:.1f} s; "
          f"wrote {', '.join(f.name for f in files)}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rigsim", description="Gas-bearing orbit simulator.")
    sub = parser.add_subparsers(dest="command", required=True)
    _add_plain_journal(sub)
    _add_run(sub)
    _add_impedance(sub)
    _add_natural_frequencies(sub)
    _add_stability_map(sub)
    _add_identify(sub)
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
