"""Speed sweeps: independent orbit simulations run in parallel.

A sweep runs :func:`sim_bridge.orbit.simulate_speed` once per speed.  The
runs are independent, so they go to a pool of local processes by default
(:class:`concurrent.futures.ProcessPoolExecutor` with the ``spawn`` start
method, safe on every platform and with numba) or to an existing Dask
``distributed`` cluster when a scheduler address is given.  Both modes call
the same function with the same arguments, so they return identical results.

``rigsim sweep`` wraps this: it writes the runs as a rig recording
(:mod:`sim_bridge.bridge`), then computes ``summary.csv`` and the Bode and
cascade figures **through postproc** from that recording, so simulated and
measured data take the same code path.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import multiprocessing
import os
import shutil
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

import numpy as np
from tqdm import tqdm

from postproc import cluster
from postproc.batch import quiet_recorded_stops
from sim_bridge.params import MAX_GRID_VALUES, parse_grid_values

if TYPE_CHECKING:  # pragma: no cover - typing only
    from sim_bridge.orbit import SpeedRun
    from sim_bridge.params import SimParams

__all__ = [
    "ProgressBar",
    "SUMMARY_COLUMNS",
    "SweepInterrupted",
    "SweepStop",
    "add_subparser",
    "parse_speeds_krpm",
    "run_sweep",
    "summarize_recording",
    "write_summary_csv",
]

ProgressFn = Callable[[int, int, "SpeedRun"], None]
SimulateFn = Callable[..., "SpeedRun"]
ResultFn = Callable[[int, "SpeedRun"], None]


class SweepStop(KeyboardInterrupt):
    """Raised in the main thread by a stop signal (SIGINT, SIGTERM) during a sweep."""

    def __init__(self, signum: int = signal.SIGINT) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)


#: Stop signals received by the command's handler (:func:`_raise_stop`).  A
#: handler's exception raised inside a garbage-collector or weakref callback is
#: printed and dropped by Python, so the sweep also checks this list after each
#: finished speed: a stop request is never lost.
_received: list[int] = []


class SweepInterrupted(Exception):
    """A sweep stopped by a signal; carries the runs that had finished.

    Attributes
    ----------
    finished
        ``{index into speeds_rpm: SpeedRun}`` of every run that completed.
    signum
        The signal that stopped it (``SIGINT`` for Ctrl-C).
    """

    def __init__(self, finished: dict[int, SpeedRun], total: int, signum: int) -> None:
        name = signal.Signals(signum).name
        super().__init__(f"sweep interrupted by {name} after {len(finished)} of {total} speeds")
        self.finished = finished
        self.total = total
        self.signum = signum


# --------------------------------------------------------------------------- progress


class ProgressBar:
    """Progress of a sweep as a tqdm bar (counts, elapsed time, ETA, last run).

    Quiet when the stream is not a terminal (a log file, a pipe), unless
    ``enabled=True``.

    Parameters
    ----------
    total
        Number of runs.
    stream
        Where to draw (default ``sys.stderr``).
    enabled
        ``None``: only on a terminal.
    """

    def __init__(self, total: int, *, stream: TextIO | None = None,
                 enabled: bool | None = None) -> None:
        self.total = int(total)
        self.stream = stream if stream is not None else sys.stderr
        if enabled is None:
            enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self.done = 0
        self._bar = tqdm(total=self.total, desc="sweep", unit="speed", file=self.stream,
                         disable=not enabled, leave=True, mininterval=0.1)

    def start(self) -> None:
        """Show the empty bar before the first run finishes."""
        self._bar.set_postfix_str("starting workers")

    def __call__(self, done: int, total: int, run: SpeedRun) -> None:
        """Report that ``done`` of ``total`` runs are finished, the last being ``run``."""
        self._bar.set_postfix_str(f"last: {run.speed_rpm / 1000.0:.1f} krpm {run.status}",
                                  refresh=False)
        self._bar.update(done - self.done)
        self.done = done
        if done >= self.total:
            self._bar.close()


# --------------------------------------------------------------------------- sweeps


def _default_simulate() -> SimulateFn:
    from sim_bridge.orbit import simulate_speed

    return simulate_speed


def _run_one(
    simulate: SimulateFn,
    params: SimParams,
    speed_rpm: float,
    revs: int,
    keep_revs: int,
    samples_per_rev: int | None,
) -> SpeedRun:
    """One sweep point; module-level so spawn-started workers can import it."""
    return simulate(
        params, speed_rpm, revs=revs, keep_revs=keep_revs, samples_per_rev=samples_per_rev
    )


def run_sweep(
    params: SimParams,
    speeds_rpm: Sequence[float],
    *,
    revs: int = 200,
    keep_revs: int = 20,
    samples_per_rev: int | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool | ProgressFn = True,
    simulate: SimulateFn | None = None,
    connect_timeout_s: float = 10.0,
    on_result: ResultFn | None = None,
) -> list[SpeedRun]:
    """Simulate every speed, in parallel, and return the runs in speed order given.

    Parameters
    ----------
    params
        Simulation parameters (:func:`sim_bridge.params.load_config`).
    speeds_rpm
        Speeds to run, rpm (each > 0).
    revs, keep_revs, samples_per_rev
        Passed to :func:`sim_bridge.orbit.simulate_speed`.
    workers
        Local worker processes (default: the number of CPU cores, at most the
        number of speeds).  ``1`` runs in this process without a pool.
        Ignored when ``scheduler`` is given (the cluster's workers are used).
    scheduler
        Address of a running Dask ``distributed`` scheduler, e.g.
        ``"tcp://127.0.0.1:8786"``.  Its workers must be able to import
        ``sim_bridge`` (same installation).
    progress
        ``True`` draws a :class:`ProgressBar` on stderr, ``False`` is silent,
        a callable is called as ``progress(done, total, run)`` after each run.
    simulate
        The function run per speed (default
        :func:`sim_bridge.orbit.simulate_speed`); must be importable by name
        by the workers (a module-level function).
    connect_timeout_s
        How long to try reaching ``scheduler`` before giving up.
    on_result
        Called as ``on_result(i, run)`` in this process as soon as run ``i``
        (index into ``speeds_rpm``) has finished, e.g. to save it.

    Returns
    -------
    list of SpeedRun
        One per speed, in the order of ``speeds_rpm``.

    Raises
    ------
    ValueError
        On a bad speed, ``revs``, ``keep_revs`` or ``workers`` value.
    ConnectionError
        When ``scheduler`` cannot be reached within ``connect_timeout_s``.
    RuntimeError
        When a run raises; names the speed (the other runs are cancelled).
    SweepInterrupted
        On Ctrl-C (``KeyboardInterrupt``) or a :class:`SweepStop`: the pending
        runs are cancelled, local workers are killed (a Dask cluster's tasks
        are cancelled and the client closed), and the exception carries the
        runs that had finished.

    Notes
    -----
    The local pool starts its workers with ``spawn``: a script that calls
    this with more than one worker must do so under
    ``if __name__ == "__main__":`` (each worker imports the script's module).
    Results do not depend on the mode: every run is the same deterministic
    function of ``(params, speed)``; the tests check local and Dask results
    bit for bit.
    """
    speeds = [float(s) for s in speeds_rpm]
    if not speeds:
        raise ValueError("speeds_rpm must hold at least one speed")
    bad = [s for s in speeds if not (math.isfinite(s) and s > 0)]
    if bad:
        raise ValueError(f"speeds_rpm must be > 0 and finite, got {bad}")
    if int(revs) != revs or revs < 1:
        raise ValueError(f"revs must be a positive integer, got {revs}")
    if int(keep_revs) != keep_revs or not 1 <= keep_revs <= revs:
        raise ValueError(f"keep_revs must be an integer in 1..revs ({revs}), got {keep_revs}")
    if workers is not None and (int(workers) != workers or workers < 1):
        raise ValueError(f"workers must be a positive integer, got {workers}")
    simulate = simulate or _default_simulate()
    report = _progress_fn(progress, len(speeds))
    args = (int(revs), int(keep_revs), samples_per_rev)
    results: list[SpeedRun | None] = [None] * len(speeds)
    done = 0

    def finished(i: int, run: SpeedRun) -> None:
        nonlocal done
        results[i] = run
        done += 1
        if on_result is not None:
            on_result(i, run)
        report(done, len(speeds), run)
        if _received:
            raise SweepStop(_received[0])

    try:
        if scheduler:
            _run_dask(simulate, params, speeds, args, scheduler, finished, connect_timeout_s)
        else:
            n_workers = min(int(workers or os.cpu_count() or 1), len(speeds))
            if n_workers == 1:
                for i, speed in enumerate(speeds):
                    finished(i, _run_one(simulate, params, speed, *args))
            else:
                _run_local(simulate, params, speeds, args, n_workers, finished)
    except KeyboardInterrupt as exc:
        kept = {i: r for i, r in enumerate(results) if r is not None}
        raise SweepInterrupted(kept, len(speeds), getattr(exc, "signum", signal.SIGINT)) from None
    return results  # type: ignore[return-value]


def _progress_fn(progress: bool | ProgressFn, total: int) -> ProgressFn:
    if progress is True:
        bar = ProgressBar(total)
        bar.start()
        return bar
    if progress is False or progress is None:
        return lambda done, total, run: None
    return progress


def _worker_init() -> None:
    """Local workers leave stop signals to the parent, which kills them on a stop.

    A terminal's Ctrl-C reaches the whole process group; workers that died of it
    on their own would print tracebacks and break the pool under the parent.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)


def _run_local(
    simulate: SimulateFn,
    params: SimParams,
    speeds: list[float],
    args: tuple[int, int, int | None],
    n_workers: int,
    finished: ResultFn,
) -> None:
    ctx = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(max_workers=n_workers, mp_context=ctx, initializer=_worker_init)
    # A stop signal only records itself here and the loop below acts on it between
    # waits: raised at an arbitrary point (inside the executor's future locks) it can
    # leave a lock held, and the pool's manager thread then blocks the exit for ever.
    stops: list[int] = []
    main = threading.current_thread() is threading.main_thread()
    previous = {}
    if main:
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, lambda signum, frame: stops.append(signum))
    try:
        futures = {
            pool.submit(_run_one, simulate, params, speed, *args): i
            for i, speed in enumerate(speeds)
        }
        pending = set(futures)
        while pending:
            if stops:
                raise SweepStop(stops[0])
            done, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
            for fut in done:
                i = futures[fut]
                finished(i, _result_or_raise(fut, speeds[i]))
    except BaseException:
        _kill_pool(pool)
        raise
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    pool.shutdown(wait=True)


def _kill_pool(pool: ProcessPoolExecutor) -> None:
    """Cancel what is queued and kill the workers now (a run cannot be interrupted).

    ``ProcessPoolExecutor`` has no public way to stop running calls before
    Python 3.14 (``terminate_workers``); its worker table is read the same way.
    """
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        if proc.is_alive():
            proc.kill()
    for proc in procs:
        proc.join(timeout=10)


def _run_dask(
    simulate: SimulateFn,
    params: SimParams,
    speeds: list[float],
    args: tuple[int, int, int | None],
    scheduler: str,
    finished: ResultFn,
    connect_timeout_s: float,
) -> None:
    from distributed import as_completed as dask_as_completed

    with cluster.connect(scheduler, connect_timeout_s) as client:
        futures = []
        try:
            params_future = client.scatter(params, broadcast=True)
            futures = [
                client.submit(_run_one, simulate, params_future, speed, *args, pure=False)
                for speed in speeds
            ]
            index = {fut.key: i for i, fut in enumerate(futures)}
            for fut in dask_as_completed(futures, loop=client.loop):
                i = index[fut.key]
                finished(i, _result_or_raise(fut, speeds[i]))
        except BaseException:
            # release every task of this sweep on the cluster; runs already
            # executing finish there and their results are dropped
            if futures:
                client.cancel(futures, force=True)
            raise


def _result_or_raise(fut: Any, speed_rpm: float) -> SpeedRun:
    try:
        return fut.result()
    except Exception as exc:
        raise RuntimeError(f"sweep: the run at {speed_rpm:.6g} rpm failed: {exc}") from exc


# --------------------------------------------------------------------------- summary

SUMMARY_COLUMNS: tuple[str, ...] = (
    "speed_rpm",
    "speed_krpm",
    "amp_1x_x_um",
    "phase_1x_x_deg",
    "phase_comp_1x_x_deg",
    "amp_1x_y_um",
    "phase_1x_y_deg",
    "phase_comp_1x_y_deg",
    "major_1x_um",
    "minor_1x_um",
    "forward",
    "amp_subsync_um",
    "subsync_hz",
    "whirl_ratio",
    "mean_x_um",
    "mean_y_um",
    "min_film_um",
    "growth_um",
    "status",
)
"""Columns of ``summary.csv`` (front plane; the rear plane is identical)."""


def summarize_recording(path: str | Path) -> list[dict[str, Any]]:
    """One summary row per speed of a simulated recording, computed through postproc.

    The recording is processed by :func:`postproc.process.process_recording`
    with default options — what ``postproc process`` does to a measured
    recording — and the rows are read off its result by :func:`summary_rows`.
    """
    from postproc.compare import process_for_compare
    from postproc.recording import open_recording

    result, _ = process_for_compare(path)
    with open_recording(path) as rec:
        runs_info = rec.settings.get("simulation", {}).get("runs", [])
    return summary_rows(result, runs_info)


def summary_rows(result: Any, runs_info: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Summary rows from a processed simulated recording.

    Parameters
    ----------
    result
        :class:`postproc.results.ProcessResult` of the recording (windows =
        its snapshots): its tach edges, 1X phasors
        (:func:`postproc.sync.sync_response`) and sub-synchronous spectral
        peaks (:func:`postproc.spectra.subsync_peaks`); the compensated phase is
        :func:`postproc.phase.compensate_phase_deg` and the major axis
        :func:`postproc.orbit.ellipse_from_phasors` of FH/FV.
    runs_info
        ``settings["simulation"]["runs"]`` of the recording, in run order: the
        simulator's own ``speed_rpm``, ``status``, ``min_film_m``,
        ``growth_m`` and whether the run was ``written`` (snapshot k is the
        k-th written run).

    Notes
    -----
    X is FH and Y is FV (the rear plane is identical).  ``speed_rpm`` is the
    simulated speed (the tach-measured one agrees to ~1e-6).
    ``amp_subsync_um`` is the largest sub-synchronous peak of the two probes
    and ``whirl_ratio`` its frequency ratio, reported only when the peak
    reaches :data:`MIN_WHIRL_AMP_UM` (below that it is leakage and round-off).
    Runs without a snapshot (failed) get a row with NaNs and their status.
    """
    from postproc.phase import compensate_phase_deg

    by_snapshot = {w.index: w for w in result.windows}
    rows: list[dict[str, Any]] = []
    snapshot = -1
    for info in runs_info:
        speed_rpm = float(info["speed_rpm"])
        row: dict[str, Any] = {c: math.nan for c in SUMMARY_COLUMNS}
        row.update(speed_rpm=speed_rpm, speed_krpm=speed_rpm / 1000.0, forward="",
                   status=str(info.get("status", "")), min_film_um=_um(info.get("min_film_m")),
                   growth_um=_um(info.get("growth_m")))
        rows.append(row)
        if not info.get("written", True):
            continue
        snapshot += 1
        w = by_snapshot.get(snapshot)
        if w is None or "FH" not in w.channels or "FV" not in w.channels:
            continue
        cx, cy = w.channels["FH"], w.channels["FV"]
        px, py = cx.phasors.get(1.0, complex(math.nan)), cy.phasors.get(1.0, complex(math.nan))
        ell = _ellipse(px, py)
        best = max((c for c in (cx, cy) if math.isfinite(c.subsync_amp_m)),
                   key=lambda c: c.subsync_amp_m, default=None)
        sub_um = best.subsync_amp_m * 1e6 if best is not None else math.nan
        whirl = best is not None and sub_um >= MIN_WHIRL_AMP_UM
        ph_x, ph_y = _phase_deg(px), _phase_deg(py)
        row.update({
            "amp_1x_x_um": abs(px) * 1e6,
            "phase_1x_x_deg": ph_x,
            "phase_comp_1x_x_deg": float(compensate_phase_deg(ph_x, result.zeta_deg["FH"])),
            "amp_1x_y_um": abs(py) * 1e6,
            "phase_1x_y_deg": ph_y,
            "phase_comp_1x_y_deg": float(compensate_phase_deg(ph_y, result.zeta_deg["FV"])),
            "major_1x_um": ell[0] * 1e6,
            "minor_1x_um": ell[1] * 1e6,
            "forward": ell[2],
            "amp_subsync_um": sub_um,
            "subsync_hz": best.subsync_hz if whirl else math.nan,
            "whirl_ratio": best.whirl_ratio if whirl else math.nan,
            "mean_x_um": cx.mean_m * 1e6,
            "mean_y_um": cy.mean_m * 1e6,
        })
    rows.sort(key=lambda r: r["speed_rpm"])
    return rows


MIN_WHIRL_AMP_UM = 0.01
"""Smallest sub-synchronous peak (µm 0-pk) whose frequency is reported as a whirl ratio."""


def _ellipse(px: complex, py: complex) -> tuple[float, float, Any]:
    from postproc.orbit import ellipse_from_phasors

    if not all(math.isfinite(v) for v in (px.real, px.imag, py.real, py.imag)):
        return math.nan, math.nan, ""
    e = ellipse_from_phasors(px, py)
    return e.major, e.minor, bool(e.forward)


def _phase_deg(p: complex) -> float:
    if not (math.isfinite(p.real) and math.isfinite(p.imag)):
        return math.nan
    return float(-np.mod(-math.degrees(math.atan2(p.imag, p.real)), 360.0)) + 0.0


def _um(value: Any) -> float:
    return math.nan if value is None else float(value) * 1e6


def write_summary_csv(rows: Sequence[dict[str, Any]], path: str | Path) -> Path:
    """Write summary rows (:data:`SUMMARY_COLUMNS`) as CSV."""
    path = Path(path)
    with path.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(SUMMARY_COLUMNS), extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _csv_value(row.get(k, "")) for k in SUMMARY_COLUMNS})
    return path


def _csv_value(value: Any) -> Any:
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.6g}"
    return value


# --------------------------------------------------------------------------- CLI


def parse_speeds_krpm(text: str) -> list[float]:
    """Parse ``START:STOP:STEP`` (krpm, STOP included when on the grid) into rpm.

    A single number or a comma-separated list is accepted too.

    Examples
    --------
    >>> parse_speeds_krpm("5:11:2")
    [5000.0, 7000.0, 9000.0, 11000.0]
    """
    text = text.strip()
    krpm = parse_grid_values(text, "--speeds-krpm")
    rpm = [round(k * 1000.0, 9) for k in krpm]
    if not krpm or any(not (math.isfinite(r) and r > 0) for r in rpm):
        raise ValueError(f"--speeds-krpm {text!r}: every speed must be > 0 krpm (and at least "
                         "1e-9 rpm)")
    return rpm


MAX_SPEEDS = MAX_GRID_VALUES
"""Most speeds one sweep runs (:data:`sim_bridge.params.MAX_GRID_VALUES`)."""


def add_subparser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``rigsim sweep`` on the subcommand set ``sub``."""
    p = sub.add_parser(
        "sweep",
        help="simulate a speed sweep and write a recording, summary.csv and figures",
        description=(
            "Run the orbit simulation at each speed (in parallel), write the runs as a rig "
            "recording (sweep.h5: probes in the rig frame, synthetic tach), then compute "
            "summary.csv and Bode/cascade figures through postproc from that recording. "
            "Ctrl-C or SIGTERM writes the finished speeds (summary.csv lists the others as "
            "'not run') and `rigsim sweep --resume DIR` runs only the missing ones."
        ),
    )
    p.add_argument("config", nargs="?", default=None,
                   help="TOML rig description, or the name of a shipped example")
    p.add_argument(
        "--speeds-krpm", default=None, metavar="START:STOP:STEP", help="speeds, krpm"
    )
    p.add_argument("--out", type=Path, default=None, help="output folder")
    p.add_argument("--resume", type=Path, default=None, metavar="DIR",
                   help="finish the interrupted sweep in DIR (its config, speeds and options "
                   "are read from DIR/sweep.json)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        dest="overrides",
        help="override a config key, e.g. --set bearing.clearance_um=33 (repeatable)",
    )
    p.add_argument("--revs", type=int, default=None, help="revolutions per speed (default 200)")
    p.add_argument(
        "--keep-revs", type=int, default=None, help="revolutions kept per speed (default 20)"
    )
    p.add_argument("--workers", type=int, default=None, help="local worker processes")
    p.add_argument(
        "--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler, e.g. tcp://host:8786"
    )
    p.add_argument("--scheduler-timeout-s", type=float, default=10.0,
                   help="how long to try reaching --scheduler (default 10 s)")
    p.add_argument("--no-progress", action="store_true", help="do not draw the progress bar")
    p.set_defaults(func=_cmd_sweep)
    return p


MANIFEST = "sweep.json"
"""The sweep's description in its output folder: what ``--resume`` continues."""
RUNS_DIR = "runs"
"""Sub-folder holding each finished run (``.npz``) until the sweep is complete."""
NOT_RUN = "not run"
"""``summary.csv`` status of a speed an interrupted sweep did not reach."""


class _SweepError(ValueError):
    """A sweep command that cannot start; one line for the user."""


def _cmd_sweep(args: argparse.Namespace) -> int:
    """``rigsim sweep``: exit 0 when complete, 130 / 143 when stopped by SIGINT / SIGTERM."""
    previous = signal.getsignal(signal.SIGTERM)
    _received.clear()
    stop: Callable[[int, Any], None] = lambda signum, frame: _raise_stop(signum)  # noqa: E731
    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    try:
        with quiet_recorded_stops(_received):
            return _sweep_command(args)
    except _SweepError as exc:
        print(f"rigsim sweep: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:  # before computing started, or while writing
        signum = getattr(exc, "signum", signal.SIGINT)
        print(f"rigsim sweep: interrupted by {signal.Signals(signum).name}", file=sys.stderr)
        return 128 + signum
    finally:
        signal.signal(signal.SIGTERM, previous)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        _received.clear()


def _raise_stop(signum: int) -> None:
    _received.append(signum)
    raise SweepStop(signum)


def _sweep_command(args: argparse.Namespace) -> int:
    from sim_bridge.params import apply_overrides, load_config

    if args.resume is not None:
        job = _resume_job(args)
    else:
        job = _new_job(args)
    out: Path = job["out"]
    params = apply_overrides(load_config(job["config"]), job["overrides"])
    if args.resume is not None and _jsonable(_params_dict(params)) != job["params"]:
        raise _SweepError(
            f"{out}: the config {job['config']!r} no longer gives the parameters the sweep "
            "started with; start a new sweep with --out"
        )
    speeds: list[float] = job["speeds_rpm"]
    runs_dir = out / RUNS_DIR
    done = _load_runs(runs_dir, speeds)
    if args.resume is None:
        job["params"] = _jsonable(_params_dict(params))
        _write_manifest(out, {**{k: v for k, v in job.items() if k != "out"}, "complete": False})
    todo = [i for i in range(len(speeds)) if i not in done]
    if args.resume is not None:
        if job.get("complete") and not _incomplete(out):
            print(f"rigsim sweep: all {len(speeds)} speeds of {out} are done; nothing to resume")
            return 0
        if not todo:  # stopped while writing the outputs of the last runs
            for path in _finish(out, speeds, done, params, job, complete=True):
                print(f"wrote {path}")
            return 0
        print(f"resuming {out}: {len(done)} of {len(speeds)} speeds done, running {len(todo)}",
              file=sys.stderr)
    runs_dir.mkdir(exist_ok=True)

    def save(k: int, run: SpeedRun) -> None:
        _save_run(runs_dir, todo[k], run)
        done[todo[k]] = run

    t0 = time.monotonic()
    try:
        run_sweep(
            params,
            [speeds[i] for i in todo],
            revs=job["revs"],
            keep_revs=job["keep_revs"],
            workers=args.workers,
            scheduler=args.scheduler,
            progress=not args.no_progress,
            connect_timeout_s=args.scheduler_timeout_s,
            on_result=save,
        )
    except ConnectionError as exc:
        print(f"rigsim sweep: error: {exc}", file=sys.stderr)
        return 2
    except SweepInterrupted as exc:
        for k, run in exc.finished.items():
            if todo[k] not in done:
                save(k, run)
        return _interrupted(out, speeds, done, params, job, exc.signum)
    except RuntimeError as exc:  # a run raised: keep the others for --resume
        print(f"rigsim sweep: error: {exc}; the {len(done)} finished speeds are kept, "
              f"resume with: rigsim sweep --resume {out}", file=sys.stderr)
        return 2
    elapsed = time.monotonic() - t0
    written = _finish(out, speeds, done, params, job, complete=True)
    print(f"simulated {len(todo)} speeds in {elapsed:.1f} s")
    for path in written:
        print(f"wrote {path}")
    return 0


def _new_job(args: argparse.Namespace) -> dict[str, Any]:
    if args.config is None or args.speeds_krpm is None or args.out is None:
        raise _SweepError("give CONFIG, --speeds-krpm and --out, or --resume DIR")
    speeds = parse_speeds_krpm(args.speeds_krpm)
    out = _check_out(args.out)
    runs_dir = out / RUNS_DIR
    if runs_dir.is_dir() and any(runs_dir.glob("*.npz")):
        n = len(list(runs_dir.glob("*.npz")))
        raise _SweepError(
            f"{out} holds an interrupted sweep ({n} speeds finished); finish it with "
            f"`rigsim sweep --resume {out}`, or choose another --out"
        )
    config = str(args.config)
    if Path(config).is_file():  # resume from anywhere: the manifest keeps an absolute path
        config = str(Path(config).resolve())
    return {
        "out": out,
        "config": config,
        "overrides": list(args.overrides),
        "speeds_rpm": speeds,
        "revs": 200 if args.revs is None else args.revs,
        "keep_revs": 20 if args.keep_revs is None else args.keep_revs,
    }


def _resume_job(args: argparse.Namespace) -> dict[str, Any]:
    given = [name for name, value in (("CONFIG", args.config), ("--speeds-krpm", args.speeds_krpm),
                                      ("--out", args.out), ("--revs", args.revs),
                                      ("--keep-revs", args.keep_revs))
             if value is not None]
    if args.overrides:
        given.append("--set")
    if given:
        raise _SweepError(
            f"--resume takes the config, speeds and options from {args.resume / MANIFEST}; "
            f"do not give {', '.join(given)} with it"
        )
    out = Path(args.resume)
    path = out / MANIFEST
    try:
        job = json.loads(path.read_text(encoding="utf-8"))
        job["speeds_rpm"] = [float(v) for v in job["speeds_rpm"]]
        job["overrides"] = [str(v) for v in job["overrides"]]
        job["revs"], job["keep_revs"] = int(job["revs"]), int(job["keep_revs"])
        job["config"] = str(job["config"])
        job["params"]  # noqa: B018 - presence check
    except FileNotFoundError:
        raise _SweepError(f"{out}: no {MANIFEST}; not the output folder of a sweep") from None
    except OSError as exc:
        raise _SweepError(f"{path}: cannot read ({exc.strerror})") from None
    except (ValueError, KeyError, TypeError) as exc:
        raise _SweepError(f"{path}: not a sweep description ({exc})") from None
    _check_out(out)
    job["out"] = out
    return job


def _check_out(out: Path) -> Path:
    """Create the output folder now, before computing, or say why it cannot be."""
    out = Path(out)
    for p in (out, *out.parents):
        if p.exists():
            if not p.is_dir():
                raise _SweepError(f"--out {out}: {p} is a file, not a folder")
            break
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _SweepError(f"--out {out}: cannot create the folder ({exc.strerror})") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise _SweepError(f"--out {out}: folder is not writable")
    return out


def _write_manifest(out: Path, job: dict[str, Any]) -> None:
    tmp = out / (MANIFEST + ".tmp")
    tmp.write_text(json.dumps(job, indent=1) + "\n", encoding="utf-8")
    os.replace(tmp, out / MANIFEST)


def _incomplete(out: Path) -> bool:
    try:
        with (out / "summary.csv").open(encoding="utf-8") as fh:
            return any(r.get("status") == NOT_RUN for r in csv.DictReader(fh))
    except OSError:
        return True


def _run_file(runs_dir: Path, i: int, speed_rpm: float) -> Path:
    return runs_dir / f"{i:04d}_{speed_rpm:.3f}rpm.npz"


def _save_run(runs_dir: Path, i: int, run: SpeedRun) -> None:
    """Store one finished run (every field, exactly) for ``--resume``; atomic."""
    arrays = {f.name: np.asarray(getattr(run, f.name)) for f in dataclasses.fields(run)}
    path = _run_file(runs_dir, i, run.speed_rpm)
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, **arrays)
    os.replace(tmp, path)


def _load_runs(runs_dir: Path, speeds: Sequence[float]) -> dict[int, SpeedRun]:
    """The runs an earlier, interrupted invocation saved (unreadable files are re-run)."""
    from sim_bridge.orbit import SpeedRun

    done: dict[int, SpeedRun] = {}
    if not runs_dir.is_dir():
        return done
    fields = dataclasses.fields(SpeedRun)
    for i, speed in enumerate(speeds):
        path = _run_file(runs_dir, i, speed)
        if not path.is_file():
            continue
        try:
            with np.load(path, allow_pickle=False) as data:
                kw: dict[str, Any] = {}
                for f in fields:
                    if f.name not in data:
                        continue  # a field added since: its default
                    value = data[f.name]
                    if "ndarray" in str(f.type):
                        kw[f.name] = value
                    elif str(f.type).startswith("tuple"):
                        kw[f.name] = tuple(value.tolist())
                    else:
                        kw[f.name] = value.item()
            run = SpeedRun(**kw)
        except (OSError, ValueError, TypeError, KeyError):
            continue
        if run.speed_rpm == speed:
            done[i] = run
    return done


def _finish(out: Path, speeds: Sequence[float], done: dict[int, SpeedRun], params: SimParams,
            job: dict[str, Any], *, complete: bool) -> list[Path]:
    runs = [done[i] for i in sorted(done)]
    written = write_sweep_outputs(
        runs,
        out,
        params=params,
        settings={
            "config": job["config"],
            "overrides": list(job["overrides"]),
            "revs": job["revs"],
            "keep_revs": job["keep_revs"],
            "requested_speeds_rpm": list(speeds),
            "complete": complete,
        },
        requested_speeds_rpm=speeds,
    )
    if complete:
        _write_manifest(out, {**{k: v for k, v in job.items() if k != "out"}, "complete": True})
        shutil.rmtree(out / RUNS_DIR, ignore_errors=True)
    return written


def _interrupted(out: Path, speeds: Sequence[float], done: dict[int, SpeedRun], params: SimParams,
                 job: dict[str, Any], signum: int) -> int:
    name = signal.Signals(signum).name
    resume = f"resume with: rigsim sweep --resume {out}"
    sys.stderr.write("\n" if sys.stderr.isatty() else "")
    if not done:
        print(f"rigsim sweep: interrupted by {name} before any speed finished; nothing "
              f"written; {resume}", file=sys.stderr)
        return 128 + signum
    try:
        _finish(out, speeds, done, params, job, complete=False)
    except KeyboardInterrupt:
        print(f"rigsim sweep: interrupted by {name} after {len(done)} of {len(speeds)} speeds "
              f"and again while writing; the finished runs are kept in {out / RUNS_DIR}; "
              f"{resume}", file=sys.stderr)
        return 128 + signum
    print(f"rigsim sweep: interrupted by {name} after {len(done)} of {len(speeds)} speeds; "
          f"wrote them to {out} (summary.csv lists {len(speeds) - len(done)} as "
          f"'{NOT_RUN}'); {resume}", file=sys.stderr)
    return 128 + signum


def write_sweep_outputs(
    runs: Sequence[SpeedRun],
    out: str | Path,
    *,
    params: SimParams | None = None,
    settings: dict[str, Any] | None = None,
    requested_speeds_rpm: Sequence[float] | None = None,
) -> list[Path]:
    """Write the recording, ``summary.csv`` and figures of a sweep into ``out``.

    An existing ``sweep.h5`` in ``out`` (an earlier simulation) is replaced.
    ``requested_speeds_rpm`` lists every speed of the sweep: those without a
    run (an interrupted sweep) get a ``summary.csv`` row with status
    :data:`NOT_RUN`, which marks the table incomplete.
    """
    from postproc.compare import process_for_compare
    from postproc.recording import open_recording
    from sim_bridge.bridge import write_recording

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rec_path = out / "sweep.h5"
    if rec_path.exists():
        rec_path.unlink()
    sim_settings: dict[str, Any] = dict(settings or {})
    if params is not None:
        sim_settings["params"] = _params_dict(params)
    write_recording(
        runs,
        rec_path,
        metadata=_metadata(params),
        settings={"simulation": sim_settings},
    )
    result, cascade = process_for_compare(rec_path)
    with open_recording(rec_path) as rec:
        runs_info = rec.settings["simulation"]["runs"]
    rows = summary_rows(result, runs_info)
    have = {float(r.speed_rpm) for r in runs}
    for speed in requested_speeds_rpm or ():
        if float(speed) not in have:
            row: dict[str, Any] = {c: math.nan for c in SUMMARY_COLUMNS}
            row.update(speed_rpm=float(speed), speed_krpm=float(speed) / 1000.0, forward="",
                       status=NOT_RUN)
            rows.append(row)
    rows.sort(key=lambda r: r["speed_rpm"])
    written = [rec_path, write_summary_csv(rows, out / "summary.csv")]
    written += _figures(result, cascade, out)
    return written


def _params_dict(params: Any) -> dict[str, Any]:
    from sim_bridge.params import params_to_dict

    return _jsonable(params_to_dict(params))


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(obj)
    if obj is None or isinstance(obj, bool | int | float | str):
        return obj
    return str(obj)


def _metadata(params: Any) -> Any:
    from postproc.model import RigMetadata

    if params is None:
        return RigMetadata(test_id="orbit simulation", rig="orbit simulator (sim_bridge)")
    return RigMetadata(
        test_id=f"orbit simulation {params.name}".strip(),
        extra={"config": params.name},
        rig="orbit simulator (sim_bridge)",
        clearance_m=float(params.bearing.clearance),
        shim_m=float(params.bearing.shim),
        imbalance_kg_m=float(params.imbalance.moment),
        notes="simulated speed sweep; front and rear planes identical (cylindrical motion)",
    )


def _name(result: Any) -> str:
    name = str(result.metadata.get("extra", {}).get("config", ""))
    return f" ({name})" if name else ""


def _figures(result: Any, cascade: Any, out: Path) -> list[Path]:
    """Bode and cascade figures through :mod:`postproc.plots` (PNG)."""
    from postproc import plots

    written = []
    for order in (1.0, 2.0):
        fig = plots.bode_figure(result, order)
        tag = f"{order:g}X"
        fig.suptitle(f"Orbit simulation{_name(result)}: predicted Bode plot {tag}")
        path = out / f"bode_{tag}.png"
        fig.savefig(path, dpi=110)
        written.append(path)
    for role in ("FH", "FV"):
        fig = plots.cascade_figure(
            cascade, role, title=f"Orbit simulation{_name(result)}: predicted cascade, {role}"
        )
        path = out / f"cascade_{role}.png"
        fig.savefig(path, dpi=110)
        written.append(path)
    return written
