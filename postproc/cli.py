"""The ``postproc`` command: argument parsing and exit codes only.

Subcommands: ``process`` (:func:`postproc.batch.process_inputs`), ``compare``
(:func:`postproc.compare.compare`) and ``import-legacy`` (registered by
:mod:`postproc.legacy`).  Bad input ends with one clear line and exit status
2, never a traceback.  Ctrl-C ends with one line and status 130, SIGTERM with
143 (128 + the signal number, as a shell reports it); inputs that finished
before keep their outputs.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from postproc import legacy
from postproc.baseline import DEFAULT_TOLERANCE_RPM
from postproc.batch import Terminated, process_inputs, stop_signals
from postproc.model import CLIP_LEVEL_V
from postproc.phase import zeta_from_text
from postproc.results import ProcessOptions
from postproc.sync import MIN_REVS, THESIS_MIN_REVS, THESIS_VARIANT, THESIS_VARIANTS


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand registered."""
    parser = argparse.ArgumentParser(
        prog="postproc",
        description="Post-processing of rotor rig recordings (HDF5) and the old VI's text files.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    legacy.add_subparser(sub)
    _add_process(sub)
    _add_compare(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``postproc`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with stop_signals():
            return int(args.func(args) or 0)
    except (FileNotFoundError, FileExistsError, NotADirectoryError, ValueError) as err:
        # bad input: one clear line, no traceback (FormatError is a ValueError)
        print(f"postproc {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as err:
        term = isinstance(err, Terminated)
        name = "SIGTERM" if term else "SIGINT"
        done = getattr(err, "finished", None)
        after = (f" after {done} of {err.total} inputs; the inputs that finished keep their outputs"
                 if done is not None else "")
        print(f"postproc {args.command}: interrupted by {name}{after}", file=sys.stderr)
        return 143 if term else 130


# --------------------------------------------------------------------------- process


def _orders(text: str) -> tuple[float, ...]:
    try:
        vals = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"--orders {text!r}: give numbers like 0.5,1,2") from None
    if not vals or any(not (math.isfinite(v) and v > 0) for v in vals):
        raise argparse.ArgumentTypeError(f"--orders {text!r}: orders must be positive")
    return vals


def _band(text: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in text.replace(":", "-").split("-", 1))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: give LOW-HIGH in rpm, e.g. 3000-6000") from None
    return lo, hi


def _add_process(sub: Any) -> None:
    """Register ``postproc process``."""
    p = sub.add_parser(
        "process",
        help="process recordings into sync/centerline/spectra tables, figures and a report",
        description="Process HDF5 recordings (or folders of the old VI's TSIG files) window by "
        "window: speed, nX amplitude/phase, ellipse, centerline, spectra, sub-synchronous whirl, "
        "coast-down fit, full spectrum per plane; CSV tables, figures and report.html in --out "
        "(several inputs: one folder each and index.html). Exit status 0 when every input was "
        "read and processed (skipped and flagged windows are listed in summary.json and the "
        "report), 1 when an input could not be read or processed (--strict: also when a "
        "window failed), 2 for bad arguments.",
    )
    p.add_argument("inputs", nargs="+", metavar="INPUT", help="recording (.h5) or legacy folder")
    p.add_argument("--out", type=Path, required=True, help="output folder (created)")
    p.add_argument("--method", choices=("default", "thesis"), default="default",
                   help="synchronous estimator (default: %(default)s)")
    p.add_argument("--thesis-variant", choices=tuple(THESIS_VARIANTS), default=THESIS_VARIANT,
                   help="variant of --method thesis (default: %(default)s, the one closest to "
                   "the thesis's accuracy report; see docs/thesis-method.md)")
    p.add_argument("--orders", type=_orders, default=(1.0, 2.0),
                   help="orders, comma-separated (default: 1,2)")
    p.add_argument("--baseline", metavar="INPUT", default=None,
                   help="baseline recording to vector-subtract (writes sync_minus_baseline.csv)")
    p.add_argument("--tolerance-rpm", type=float, default=DEFAULT_TOLERANCE_RPM,
                   help="baseline pairing tolerance (default: %(default)s rpm)")
    p.add_argument("--pairing", choices=("interpolate", "nearest"), default="interpolate",
                   help="baseline pairing rule (default: %(default)s)")
    p.add_argument("--slow-roll-rpm", type=_band, default=None, metavar="LOW-HIGH",
                   help="subtract the mean phasor of this speed band (writes sync_slow_roll.csv)")
    p.add_argument("--zeta", default="", metavar="FH=180,FV=90,...",
                   help="sensor angles in degrees (default: the recording's channel settings)")
    p.add_argument("--probes", default=None, metavar="FH,FV,...",
                   help="probes to process (default: all in the recording)")
    p.add_argument("--windows", choices=("auto", "snapshots", "continuous"), default="auto",
                   help="window rule (default: %(default)s; see the module docs)")
    p.add_argument("--window-s", type=float, default=0.2,
                   help="continuous window length (default: %(default)s s)")
    p.add_argument("--every-rpm", type=float, default=0.0,
                   help="continuous: keep a window only every N rpm (default: every window)")
    p.add_argument("--min-revs", type=int, default=None,
                   help="fewest whole revolutions for nX (default: what the estimator needs, "
                   f"{MIN_REVS} for the default estimator, {THESIS_MIN_REVS} for the thesis "
                   "method); slower windows are skipped")
    p.add_argument("--clip-v", type=float, default=CLIP_LEVEL_V,
                   help="probe |volts| counted as clipped (default: %(default)s)")
    p.add_argument("--subsync-threshold-um", type=float, default=1.0,
                   help="whirl on/off threshold, 0-pk (default: %(default)s µm)")
    p.add_argument("--no-figures", action="store_true", help="tables only")
    p.add_argument("--figure-set", choices=("default", "all"), default="default",
                   help="default: Bode and polar 1X, waterfall, full-spectrum cascades, "
                   "sub-synchronous, centerline, coast-down, orbit at the 1X peak; all: also "
                   "every order, per-probe cascades, full-spectrum waterfalls and the orbit "
                   "views (default: %(default)s)")
    p.add_argument("--figure-formats", default="png", metavar="png,svg,pdf",
                   help="files per figure (default: %(default)s; PNG is always written, "
                   "SVG/PDF for papers)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--strict", action="store_true",
                   help="exit status 1 also when a window failed (skipped windows never fail)")
    p.add_argument("--workers", type=int, default=1,
                   help="inputs processed at once in local processes (default: %(default)s)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="Dask distributed scheduler to process the inputs on, e.g. "
                   "tcp://host:8786 (overrides --workers)")
    p.add_argument("--scheduler-timeout-s", type=float, default=10.0,
                   help="how long to try reaching --scheduler (default: %(default)s s)")
    p.add_argument("--identified", type=Path, default=None, metavar="IDDIR",
                   help="output folder of `rigsim identify` for this recording: report.html "
                   "gains an 'Identified model' section (fit.json's values ± 1 sigma, misfit "
                   "before/after, the fitted Bode plots, copied to DIR/identified/); one INPUT")
    p.set_defaults(func=_run_process)


def _run_process(args: Any) -> int:
    probes = None if args.probes is None else tuple(p.strip() for p in args.probes.split(",") if p.strip())
    options = ProcessOptions(
        method=args.method, orders=args.orders, probes=probes, zeta_deg=zeta_from_text(args.zeta),
        windows=args.windows, window_s=args.window_s, every_rpm=args.every_rpm,
        min_revs=args.min_revs, thesis_variant=args.thesis_variant, clip_v=args.clip_v,
        subsync_threshold_um=args.subsync_threshold_um,
        tolerance_rpm=args.tolerance_rpm, pairing=args.pairing, slow_roll_rpm=args.slow_roll_rpm,
        figures=not args.no_figures,
        figure_formats=tuple(f.strip().lower() for f in args.figure_formats.split(",") if f.strip()),
        figure_set=args.figure_set,
    )
    status, results = process_inputs(args.inputs, args.out, options, baseline=args.baseline,
                                     progress_bar=False if args.no_progress else None,
                                     strict=args.strict, workers=args.workers,
                                     scheduler=args.scheduler,
                                     scheduler_timeout_s=args.scheduler_timeout_s,
                                     identified=args.identified)
    if args.identified is not None and results:
        print(f"{Path(args.out) / 'report.html'}: with the identified model of {args.identified}")
    return status


# --------------------------------------------------------------------------- compare


def _add_compare(sub: Any) -> None:
    """Register ``postproc compare``."""
    p = sub.add_parser(
        "compare",
        help="measured vs simulated: Bode plots overlaid, cascades side by side",
        description=(
            "Overlay the measured and the predicted (orbit simulator) 1X Bode plots on the same "
            "axes (amplitude 0-pk µm and compensated phase vs krpm), draw their cascades side by "
            "side, and write compare.csv pairing each measured point with the prediction at its "
            "speed. MEASURED and SIMULATED are recordings (.h5) or folders holding one "
            "(postproc process / rigsim sweep output)."
        ),
    )
    p.add_argument("measured", type=Path, help="measured recording or folder")
    p.add_argument("simulated", type=Path, help="simulated recording (rigsim sweep) or folder")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--campbell", type=Path, metavar="DIR",
                   help="rigsim natural-frequencies output folder: draw its predicted natural "
                        "frequencies over the measured cascades (campbell_<probe>.png)")
    p.set_defaults(func=_run_compare)


def _run_compare(args: Any) -> int:
    from postproc import compare  # matplotlib: imported only by the commands that draw here

    for path in compare.compare(args.measured, args.simulated, args.out, campbell=args.campbell):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
