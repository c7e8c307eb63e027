"""``rigcal``: probe calibration from the command line, or the wizard.

Usage::

    rigcal                       open the calibration wizard (Qt)
    rigcal wizard [--simulated]  the same; --simulated uses the simulated probe stage
    rigcal fit POINTS.csv [--range-mm MIN MAX | --drop-first N --drop-last M]
               [--initial-gap-mm 0.0127] [--method multimeter|daq] [--json]
               [--save PROBE_ID [--channel CH] [--operator NAME] [--dir FOLDER]]
    rigcal gain PROBE_ID [--dir FOLDER]   gain of the latest accepted calibration

Exit codes of ``fit``: 0 accepted, 1 rejected (not linear enough), 2 bad input
(unreadable CSV, refused point, bad options).  ``gain``: 0 found, 1 no
accepted calibration, 2 bad record file.

This module is where the wizard (:mod:`calibration.gui`) is composed with its
collaborators: the simulated probe stage of ``hardware_mock``
(:func:`simulated_setup`) or the NI card through ``rigdaq``
(:func:`daq_setup`), and ``rigdaq``'s settings as the gain sink.  Those
packages and Qt are imported only when the wizard is opened.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from calibration.fit import CalibrationResult, calibrate
from calibration.points import DEFAULT_SHIM_MM, CalibrationInputError, read_points_csv
from calibration.records import (
    CalibrationFormatError,
    CalibrationRecord,
    CalibrationStore,
    NoCalibrationError,
)

EXIT_ACCEPTED = 0
EXIT_REJECTED = 1
EXIT_BAD_INPUT = 2


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="rigcal",
        description="Proximity-probe calibration: fit the linear range and accept or reject.",
        epilog="Without a command, opens the calibration wizard.",
    )
    sub = p.add_subparsers(dest="command")
    f = sub.add_parser("fit", help="fit a points CSV (gap_mm,volts or micrometer_mm,volts)",
                       description="Fit the linear range of a calibration and decide. Exit "
                       "codes: 0 accepted, 1 rejected, 2 bad input.")
    f.add_argument("csv", metavar="POINTS.csv")
    f.add_argument("--range-mm", nargs=2, type=float, metavar=("MIN", "MAX"),
                   help="linear range as a gap interval (mm)")
    f.add_argument("--drop-first", type=int, metavar="N", help="drop the first N points")
    f.add_argument("--drop-last", type=int, metavar="M", help="drop the last M points")
    f.add_argument("--initial-gap-mm", type=float, default=DEFAULT_SHIM_MM,
                   help="gap at the first micrometer reading (shim), default %(default)s mm")
    f.add_argument("--method", choices=("multimeter", "daq"), default="multimeter",
                   help="how the voltages were read (daq: refused at the ±10 V limit)")
    f.add_argument("--json", action="store_true", help="print one JSON object")
    f.add_argument("--save", metavar="PROBE_ID", help="store the record for this probe")
    f.add_argument("--channel", default="", help="channel the probe is used on (with --save)")
    f.add_argument("--operator", default="", help="who calibrated (with --save)")
    f.add_argument("--dir", help="calibration folder (default $RIGCAL_DIR or "
                   "~/.local/share/rigdaq/calibrations)")
    g = sub.add_parser("gain", help="print the gain of a probe's latest accepted calibration")
    g.add_argument("probe_id")
    g.add_argument("--dir", help="calibration folder")
    w = sub.add_parser("wizard", help="open the calibration wizard")
    w.add_argument("--simulated", action="store_true",
                   help="measure on the simulated probe stage instead of the DAQ")
    w.add_argument("--dir", help="calibration folder")
    return p


def _summary(result: CalibrationResult) -> dict[str, object]:
    fit, rng = result.fit, result.range
    return {
        "slope_v_per_mm": fit.slope_v_per_mm,
        "intercept_v": fit.intercept_v,
        "r2": fit.r2,
        "range_mm": [rng.gap_min_mm, rng.gap_max_mm],
        "points_used": [p.index for p in result.used_points],
        "accepted": result.decision.accepted,
        "reason": result.decision.reason,
    }


def _print_text(result: CalibrationResult, source: str) -> None:
    fit, rng = result.fit, result.range
    print(f"calibration of {source} ({result.method}, {len(result.points)} points)")
    print(f"  slope      {fit.slope_v_per_mm:+.4f} V/mm  (gain {fit.gain_v_per_mm:.4f} V/mm)")
    print(f"  intercept  {fit.intercept_v:+.4f} V")
    print(f"  R²         {fit.r2:.6f}")
    used = result.used_points
    print(f"  range      {rng.gap_min_mm:.4f}–{rng.gap_max_mm:.4f} mm, points "
          f"{used[0].index}–{used[-1].index} ({len(used)}) [{rng.rule}]")
    print(f"  residuals  rms {fit.rms_residual_v * 1e3:.1f} mV, worst "
          f"{fit.worst_residual_v * 1e3:.1f} mV")
    if result.comparison is not None:
        print(f"  previous   {result.comparison.text}")
    print(("ACCEPTED" if result.decision.accepted else "REJECTED") + f" — {result.decision.reason}")


def _fit(args: argparse.Namespace) -> int:
    if args.range_mm is not None and (args.drop_first is not None or args.drop_last is not None):
        print("rigcal fit: give --range-mm or --drop-first/--drop-last, not both", file=sys.stderr)
        return EXIT_BAD_INPUT
    drop = None
    if args.drop_first is not None or args.drop_last is not None:
        drop = (args.drop_first or 0, args.drop_last or 0)
    if not math.isfinite(args.initial_gap_mm):
        print("rigcal fit: --initial-gap-mm must be a finite number", file=sys.stderr)
        return EXIT_BAD_INPUT
    store = CalibrationStore(args.dir) if args.save else None
    try:
        table = read_points_csv(args.csv, initial_gap_mm=args.initial_gap_mm, method=args.method)
        previous = store.previous_for(args.save) if store is not None else None
        result = calibrate(table.points, method=args.method,
                           range_mm=tuple(args.range_mm) if args.range_mm else None,
                           drop=drop, previous=previous)
    except (CalibrationInputError, CalibrationFormatError) as exc:
        print(f"rigcal fit: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.json:
        print(json.dumps(_summary(result)))
    else:
        _print_text(result, table.source)
    if store is not None:
        shim = args.initial_gap_mm if table.gap_column == "micrometer_mm" else None
        rec = CalibrationRecord.from_result(result, probe_id=args.save, channel=args.channel,
                                            operator=args.operator, shim_mm=shim,
                                            extra={"source_csv": table.source})
        path = store.save(rec)
        print(f"saved {path}", file=sys.stderr)
    return EXIT_ACCEPTED if result.decision.accepted else EXIT_REJECTED


def _gain(args: argparse.Namespace) -> int:
    store = CalibrationStore(args.dir)
    try:
        rec = store.latest_accepted(args.probe_id)
    except CalibrationFormatError as exc:
        print(f"rigcal gain: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if rec is None:
        print(f"rigcal gain: probe {args.probe_id!r} has no accepted calibration in "
              f"{store.folder}", file=sys.stderr)
        return EXIT_REJECTED
    print(f"{rec.probe_id}: {rec.gain_v_per_mm:.4f} V/mm ({rec.gain_v_per_m:.1f} V/m) "
          f"from {rec.id}")
    return 0


def simulated_setup(seed: int = 0, **stage_kw: Any) -> dict[str, Any]:
    """Collaborators of the wizard on the simulated probe stage.

    Returns ``source`` (the stage), ``on_shim`` and ``on_reading`` (hooks that
    move it), ``multimeter`` (the simulated multimeter: the wizard's ``meter``)
    and ``stage``.  ``stage_kw`` go to :class:`hardware_mock.probe_stage.ProbeStage`.
    """
    from hardware_mock.probe_stage import ProbeStage

    stage = ProbeStage(seed=seed, **stage_kw)
    return {
        "source": stage,
        "on_shim": stage.set_shim,
        "on_reading": stage.move_to,
        "multimeter": stage.multimeter_v,
        "stage": stage,
    }


def daq_setup() -> dict[str, Any]:
    """Wizard keyword arguments for the DAQ method on the rig (empty without an NI device).

    The voltages come from the NI card through ``rigdaq``'s backend
    (:class:`rigdaq.probe_calibration.BackendVoltageSource`) with the
    acquisition settings' channel names; ``close`` releases the card.
    """
    from rigdaq.backends import ni_device_available, open_backend
    from rigdaq.probe_calibration import BackendVoltageSource
    from rigdaq.settings import AppSettings, SettingsError

    try:
        settings = AppSettings.load()
    except SettingsError as exc:
        print(f"rigcal: DAQ method off, multimeter only: {exc}", file=sys.stderr)
        return {}
    ok, why = ni_device_available(settings.daq.device)
    if not ok:
        print(f"rigcal: DAQ method off, multimeter only ({why})", file=sys.stderr)
        return {}
    names = [c.name for c in settings.channels if c.role != "tach"]
    source = BackendVoltageSource(open_backend("nidaqmx", settings), names[0])
    return {"source": source, "on_channel": source.select_channel, "channels": names,
            "close": source.close}


def _wizard(*, simulated: bool, folder: str | Path | None, seed: int = 0) -> int:
    """Compose and run the wizard: store, voltage source, hooks, the settings gain sink."""
    from calibration.gui import run_wizard
    from rigdaq.settings import push_gain_to_settings

    kw: dict[str, Any] = {"pusher": push_gain_to_settings}
    if simulated:
        sim = simulated_setup(seed=seed)
        kw.update(source=sim["source"], on_shim=sim["on_shim"], on_reading=sim["on_reading"],
                  meter=sim["multimeter"])
    else:
        kw.update(daq_setup())
    return run_wizard(CalibrationStore(folder), **kw)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rigcal`` console script."""
    args = _parser().parse_args(argv)
    if args.command == "fit":
        return _fit(args)
    if args.command == "gain":
        try:
            return _gain(args)
        except NoCalibrationError as exc:  # pragma: no cover - latest_accepted returns None
            print(f"rigcal gain: {exc}", file=sys.stderr)
            return EXIT_REJECTED
    return _wizard(simulated=getattr(args, "simulated", False), folder=getattr(args, "dir", None))


if __name__ == "__main__":
    sys.exit(main())
