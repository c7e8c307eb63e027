"""``postproc process`` as a function: inputs opened, processed, written (tables, figures, report).

:func:`process_inputs` opens each INPUT (a recording, or a folder of the old
VI's TSIG files, imported to a temporary recording first), processes it
with the driver (:func:`postproc.process.process_recording`), optionally
against a processed baseline, and writes everything into the output folder
(:func:`write_outputs`).  One input writes into ``out_dir``; several write
into ``out_dir/<input name>/`` each, with ``index.html`` over them (one
summary table: peak 1X per plane and its speed, whirl onset, τ; a link to
each report).  The outputs are described in ``docs/postproc-process.md``.

Several inputs run serially, in ``workers`` local processes, or on a Dask
``distributed`` cluster (``scheduler``); each input is processed by the same
function (:func:`process_one`) in all three, so the files are the same.

Exit status (:func:`exit_status`): 0 when every input was read and processed
-- skipped and flagged windows are listed in the output, ``summary.json``
and the report; 1 when an input could not be read, its processing raised or
it has input-level errors (e.g. no window to process, a missing probe);
with ``strict`` also when a window failed.  An interrupted run
(``KeyboardInterrupt``) keeps the inputs that finished and removes the
output folder of the ones that did not.
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import shutil
import signal
import sys
import tempfile
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, TextIO

from tqdm import tqdm

from postproc import cluster, report
from postproc.figure_server import FigureServer
from postproc.legacy import import_legacy_folder
from postproc.process import process_recording
from postproc.recording import Recording, open_recording
from postproc.results import (
    ProcessOptions,
    ProcessResult,
    format_summary,
    index_row,
    json_safe,
    result_text,
    summary_dict,
)
from postproc.tables import write_tables

__all__ = ["InputOutcome", "Terminated", "check_out_dir", "exit_status", "on_stop_signal",
           "process_inputs", "process_one", "progress_bar", "quiet_recorded_stops", "stop_signals",
           "write_outputs"]


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the program is so it stops like Ctrl-C (cleanly, one line)."""


#: Stop signals received by :func:`on_stop_signal` during this run.  Python
#: runs a signal handler wherever the main thread is, and an exception raised
#: inside a garbage-collector or weakref callback is printed and dropped
#: ("Exception ignored in ..."), so the batch also checks this list after each
#: window and each input: a stop request is never lost.
_received: list[int] = []


def on_stop_signal(signum: int, frame: object) -> None:
    """Signal handler for SIGINT and SIGTERM: record the signal, then raise."""
    _received.append(signum)
    raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


def _checked(progress: Callable[[int, int], None] | None) -> Callable[[int, int], None]:
    """``progress`` (may be None) that also acts on a swallowed stop signal after each window."""
    def step(done: int, total: int) -> None:
        if progress is not None:
            progress(done, total)
        _raise_if_stopped()
    return step


@contextlib.contextmanager
def stop_signals() -> Iterator[None]:
    """Install :func:`on_stop_signal` for SIGINT and SIGTERM (main thread) for a run.

    A stop whose exception Python swallows (raised inside a garbage-collector
    or weakref callback) is not printed: it is recorded and acted on after the
    window or input in progress.
    """
    _received.clear()
    previous = {sig: signal.signal(sig, on_stop_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        with quiet_recorded_stops(_received):
            yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        _received.clear()


@contextlib.contextmanager
def quiet_recorded_stops(received: list[int]) -> Iterator[None]:
    """Do not print a stop exception Python swallowed once its signal is in ``received``.

    Python hands an exception raised inside a garbage-collector or weakref
    callback to ``sys.unraisablehook``, which prints "Exception ignored ...
    Traceback".  A command whose handler records the signal acts on it later,
    so the user who pressed Ctrl-C sees only the command's one line.  Other
    unraisable exceptions are printed as before.
    """
    previous_hook = sys.unraisablehook

    def unraisable(info: Any) -> None:
        if not (isinstance(info.exc_value, KeyboardInterrupt) and received):
            previous_hook(info)

    sys.unraisablehook = unraisable
    try:
        yield
    finally:
        sys.unraisablehook = previous_hook


def _raise_if_stopped() -> None:
    """Raise the stop a signal handler asked for if its exception was swallowed."""
    if _received:
        raise Terminated() if _received[0] == signal.SIGTERM else KeyboardInterrupt()


def write_outputs(result: ProcessResult, out_dir: str | Path, *, figure_workers: int = 1,
                  server: FigureServer | None = None, identified: str | Path | None = None
                  ) -> list[Path]:
    """Write the CSV tables, ``summary.json`` and (with ``options.figures``) figures and report.

    ``figure_workers`` > 1 renders the figures in that many processes
    (:func:`postproc.figures.write_figures`).  ``server``: a running
    :class:`~postproc.figure_server.FigureServer` draws them while this
    process writes the tables (else they are drawn from here).  ``identified``:
    a ``rigsim identify`` output folder for the report's "Identified model"
    section (:func:`postproc.report.write_report`).
    """
    out = Path(out_dir)
    files: list[Path] = []
    drawing = (result.options.figures and server is not None and server.alive)
    if drawing:
        # handed over first: the server serialises the result for its key itself
        server.draw(result, out, workers=figure_workers)
    text = result_text(result)

    def tables() -> None:
        files.extend(write_tables(result, out))
        files.extend(out / n for n in ("spectra.h5", "fullspectra.h5") if (out / n).exists())
        (out / "summary.json").write_text(json.dumps(summary_dict(result), indent=2,
                                                     default=str, allow_nan=False),
                                          encoding="utf-8")
        (out / "result.json").write_text(text, encoding="utf-8")
        files.extend((out / "summary.json", out / "result.json"))

    if not result.options.figures:
        tables()
    else:
        if drawing:
            try:
                tables()
            except Exception:
                with contextlib.suppress(RuntimeError):
                    server.wait()   # collect the job: the next input needs the server free
                raise
            drawn = server.wait()
        else:
            from postproc import figures  # matplotlib: only where figures are drawn

            # the tables are written while the forked figure process draws its share
            drawn = figures.write_figures(result, out, workers=figure_workers, text=text,
                                          meanwhile=tables)
        files += [*drawn, out / "figures.json"]   # postproc.figures.CACHE_FILE
        result.outputs = [str(p.relative_to(out)) for p in files]
        files.append(report.write_report(result, out, identified=identified))
    result.outputs = [str(p.relative_to(out)) for p in files]
    return files


class _Bar(tqdm):
    """A tqdm bar without tqdm's monitor thread (our bars update often enough by themselves):
    this process stays single-threaded, so worker processes may be forked
    (:func:`_pool_context`)."""

    monitor_interval = 0


def progress_bar(label: str, *, enabled: bool | None = None, stream: TextIO | None = None
                 ) -> Callable[[int, int], None] | None:
    """A ``progress(done, total)`` callback drawing a tqdm bar on ``stream`` (stderr).

    ``enabled=None``: only when the stream is a terminal, so logs and pipes stay clean.
    """
    stream = stream if stream is not None else sys.stderr
    if enabled is None:
        enabled = stream.isatty()
    if not enabled:
        return None
    holder: dict[str, _Bar] = {}

    def update(done: int, total: int) -> None:
        bar = holder.get("bar")
        if bar is None:
            bar = holder["bar"] = _Bar(total=total, desc=label, unit="window", file=stream,
                                       leave=True, mininterval=0.1)
        bar.update(done - bar.n)
        if done >= total:
            bar.close()

    return update


def check_out_dir(out: Path) -> None:
    """Refuse an output folder that is (or lies under) a file, in one line.

    Raises
    ------
    ValueError
        Naming the file in the way.
    """
    for p in (out, *out.parents):
        if p.exists() and not p.is_dir():
            where = "is" if p == out else f"lies under {p}, which is"
            raise ValueError(f"--out {out}: {where} a file, not a folder")


class _Input:
    """An INPUT argument opened as a recording (legacy folders converted first)."""

    def __init__(self, path: Path, tmp: Path) -> None:
        self.path = path
        self.errors: list[str] = []
        self.rec: Recording | None = None
        if path.is_dir():
            out = tmp / f"{path.name or 'legacy'}_{abs(hash(str(path))) % 10**8}.h5"
            imported = import_legacy_folder(path, out)
            self.errors += [f"legacy import: {e}" for e in imported.errors]
            if imported.out is None:
                self.errors.append(f"{path}: no TSIG file could be imported")
                return
            path = out
        self.rec = open_recording(path)

    def close(self) -> None:
        if self.rec is not None:
            self.rec.close()


@dataclass
class InputOutcome:
    """What became of one INPUT (picklable: it comes back from worker processes).

    ``failed``: it could not be read, its processing raised, or it has
    input-level errors.  ``lines``: what to print for it.  ``index``: its
    line of the index page (:func:`postproc.results.index_row`).
    """

    path: str
    name: str
    target: str
    failed: bool
    lines: list[str] = field(default_factory=list)
    result: ProcessResult | None = None
    index: dict[str, Any] | None = None


def process_one(path: str | Path, target: str | Path, options: ProcessOptions,
                baseline: ProcessResult | None = None, *, progress: bool = False,
                figure_workers: int = 1, name: str = "",
                server: FigureServer | None = None, identified: str | Path | None = None
                ) -> InputOutcome:
    """Process one INPUT into ``target`` (created; removed again if nothing could be written).

    The one per-input path of the serial run, the local worker processes and
    the Dask workers.  ``server``, ``identified``: as in :func:`write_outputs`.  A
    ``KeyboardInterrupt`` removes ``target`` (if this call created it) and
    propagates.
    """
    path, target = Path(path), Path(target)
    created = not target.exists()
    target.mkdir(parents=True, exist_ok=True)
    outcome = InputOutcome(str(path), name or path.stem, str(target), failed=True)
    tmp = Path(tempfile.mkdtemp(prefix="postproc_"))
    try:
        try:
            inp = _Input(path, tmp)
        except (ValueError, OSError) as err:
            outcome.lines.append(f"{path}: error: {err}")
            return outcome
        try:
            if inp.rec is None:
                outcome.lines.append(f"{path}: error: {'; '.join(inp.errors)}")
                return outcome
            try:
                bar = progress_bar(path.name, enabled=True) if progress else None
                res = process_recording(inp.rec, target, options, baseline=baseline,
                                        source=str(path), progress=_checked(bar))
                res.errors += inp.errors
                _raise_if_stopped()
                write_outputs(res, target, figure_workers=figure_workers, server=server,
                              identified=identified)
            except Exception as err:  # noqa: BLE001 - report it, go on with the next input
                outcome.lines.append(f"{path}: error: {type(err).__name__}: {err}")
                return outcome
        finally:
            inp.close()
        outcome.failed = bool(res.errors)
        outcome.result = res
        outcome.index = index_row(res)
        outcome.lines += [format_summary(res), f"  wrote {len(res.outputs)} file(s) to {target}"]
        return outcome
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        if outcome.result is None and created:
            # nothing finished here (unreadable, raised or interrupted): no empty/partial folder
            shutil.rmtree(target, ignore_errors=True)


def exit_status(outcomes: Sequence[InputOutcome], *, strict: bool = False) -> int:
    """0 when every input was read and processed; 1 otherwise (``strict``: also flagged windows)."""
    if any(o.failed for o in outcomes):
        return 1
    if strict and any(o.result is not None and o.result.n_flagged for o in outcomes):
        return 1
    return 0


def _targets(inputs: Sequence[str | Path], out: Path) -> list[tuple[Path, Path, str]]:
    """(input, output folder, name) of each input: ``out`` for one, ``out/<stem>`` for several."""
    used: set[str] = set()
    rows = []
    for item in inputs:
        path = Path(item)
        name = path.stem or "input"
        while name in used:
            name += "_"
        used.add(name)
        rows.append((path, out if len(inputs) == 1 else out / name, name))
    return rows


def _worker_signals() -> None:
    """Worker processes leave Ctrl-C to the parent (which stops them), so no worker tracebacks;
    SIGTERM (the parent stopping them) ends them at once."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _pool_context() -> multiprocessing.context.BaseContext:
    """``fork`` where it is safe (POSIX, this process single-threaded), else ``spawn``.

    Forked workers start with this process's imports (about 0.7 s of them), so
    a few inputs on two cores gain from ``--workers 2``; a process with other
    threads (a progress-bar monitor, a Dask client, a GUI) is never forked, since
    a lock another thread holds would stay locked in the child.
    """
    if cluster.can_fork() and threading.active_count() == 1:
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context("spawn")


_Jobs = Sequence[tuple[Path, Path, str]]
_Report = Callable[[InputOutcome], None]


def _run_serial(jobs: _Jobs, options: ProcessOptions, base: ProcessResult | None, progress: bool,
                figure_workers: int, report_done: _Report,
                identified: str | Path | None = None) -> None:
    # the figure process imports and warms up on the other core during the first analysis
    server = FigureServer.start() if options.figures else None
    try:
        for path, target, name in jobs:
            report_done(process_one(path, target, options, base, progress=progress,
                                    figure_workers=figure_workers, name=name, server=server,
                                    identified=identified))
    finally:
        if server is not None:
            server.close()


def _run_local(jobs: _Jobs, options: ProcessOptions, base: ProcessResult | None, workers: int,
               report_done: _Report) -> None:
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=_pool_context(),
                               initializer=_worker_signals)
    futures = {pool.submit(process_one, p, t, options, base, name=n): (p, t, n)
               for p, t, n in jobs}
    try:
        for fut in as_completed(futures):
            report_done(_outcome(fut, *futures[fut]))
    except BaseException:
        for fut in futures:
            fut.cancel()
        # running workers are stopped, not waited for: their inputs are unfinished
        for proc in list(getattr(pool, "_processes", {}).values()):
            proc.terminate()
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def _run_dask(jobs: _Jobs, options: ProcessOptions, base: ProcessResult | None, scheduler: str,
              report_done: _Report, timeout_s: float) -> None:
    from distributed import as_completed as dask_as_completed

    with cluster.connect(scheduler, timeout_s) as client:
        base_f = client.scatter(base, broadcast=True) if base is not None else None
        futures = [client.submit(process_one, str(p), str(t), options, base_f, name=n, pure=False)
                   for p, t, n in jobs]
        meta = {f.key: job for f, job in zip(futures, jobs, strict=True)}
        try:
            for fut in dask_as_completed(futures, loop=client.loop):
                report_done(_outcome(fut, *meta[fut.key]))
        except BaseException:
            client.cancel(futures)
            raise


def _outcome(fut: Any, path: Path, target: Path, name: str) -> InputOutcome:
    try:
        return fut.result()
    except Exception as err:  # noqa: BLE001 - a worker that died is that input's failure
        return InputOutcome(str(path), name, str(target), True,
                            [f"{path}: error: {type(err).__name__}: {err}"])


def process_inputs(
    inputs: Sequence[str | Path],
    out_dir: str | Path,
    options: ProcessOptions | None = None,
    *,
    baseline: str | Path | None = None,
    stream: TextIO | None = None,
    progress_bar: bool | None = None,
    strict: bool = False,
    workers: int = 1,
    scheduler: str | None = None,
    scheduler_timeout_s: float = 10.0,
    figure_workers: int | None = None,
    identified: str | Path | None = None,
) -> tuple[int, list[ProcessResult]]:
    """The ``postproc process`` command as a function: returns (exit status, results).

    Parameters
    ----------
    inputs, out_dir, options, baseline
        As on the command line.
    stream
        Where the per-input summaries go (stdout).
    progress_bar
        Window progress (serial run) / input progress (parallel); ``None``:
        only on a terminal.
    strict
        Failed windows make the exit status 1.
    workers
        Local processes for the inputs (1: in this process).
    scheduler
        Address of a Dask ``distributed`` scheduler (overrides ``workers``).
    scheduler_timeout_s
        How long to try reaching ``scheduler``.
    figure_workers
        Processes rendering one input's figures; ``None``: 2 in a serial run
        (:func:`postproc.cluster.default_workers`), 1 inside parallel workers
        (the cores are taken by the inputs).
    identified
        A ``rigsim identify`` output folder: the report gains its "Identified
        model" section (one input, figures on; checked before processing).

    Returns
    -------
    (int, list of ProcessResult)
        Exit status (:func:`exit_status`) and the results of the inputs that
        were processed, in input order.

    Raises
    ------
    ValueError
        For an output folder under a file, bad ``workers``, an unreachable scheduler.
    KeyboardInterrupt
        After removing the output folders of unfinished inputs (finished ones stay);
        its ``finished`` and ``total`` attributes count the inputs.
    """
    options = options or ProcessOptions()
    if identified is not None:   # checked before the processing, not after it
        if len(inputs) != 1 or not options.figures:
            raise ValueError("--identified adds a section to the report of one recording: give "
                             "one INPUT and no --no-figures")
        report.load_identified(identified)
    stream = stream if stream is not None else sys.stdout
    if progress_bar is None:
        progress_bar = sys.stderr.isatty()
    if workers < 1:
        raise ValueError(f"--workers must be >= 1, got {workers}")
    out = Path(out_dir)
    check_out_dir(out)
    jobs = _targets(inputs, out)
    if len(jobs) > 1:
        out.mkdir(parents=True, exist_ok=True)
    base_result = None
    if baseline is not None:
        base_result = _baseline(Path(baseline), options, stream, progress_bar)
        if base_result is None:
            return 1, []
    done: dict[str, InputOutcome] = {}
    parallel = scheduler is not None or (workers > 1 and len(jobs) > 1)
    bar = (_Bar(total=len(jobs), desc="inputs", unit="input", file=sys.stderr, leave=True)
           if parallel and progress_bar else None)

    def report_done(o: InputOutcome) -> None:
        done[o.path] = o
        for line in o.lines:
            print(line, file=stream)
        if bar is not None:
            bar.update(1)
        _raise_if_stopped()

    try:
        if scheduler is not None:
            _run_dask(jobs, options, base_result, scheduler, report_done, scheduler_timeout_s)
        elif parallel:
            _run_local(jobs, options, base_result, min(workers, len(jobs)), report_done)
        else:
            _run_serial(jobs, options, base_result, bool(progress_bar),
                        figure_workers if figure_workers is not None else cluster.default_workers(),
                        report_done, identified)
        _raise_if_stopped()
    except KeyboardInterrupt as err:
        _forget_unfinished(jobs, done, out)
        err.finished, err.total = sum(o.result is not None for o in done.values()), len(jobs)
        raise
    except BaseException:
        _forget_unfinished(jobs, done, out)
        raise
    finally:
        if bar is not None:
            bar.close()
        _write_index(jobs, done, out, options)
    outcomes = [done[str(p)] for p, _, _ in jobs if str(p) in done]
    results = [o.result for o in outcomes if o.result is not None]
    n_ok = sum(r.ok for r in results)
    print(f"processed {len(results)} of {len(inputs)} input(s); {n_ok} without failures",
          file=stream)
    return exit_status(outcomes, strict=strict), results


def _baseline(path: Path, options: ProcessOptions, stream: TextIO, progress: bool
              ) -> ProcessResult | None:
    """The processed baseline (figures off, no slow roll), or None after printing why not."""
    tmp = Path(tempfile.mkdtemp(prefix="postproc_"))
    try:
        try:
            b = _Input(path, tmp)
        except (ValueError, OSError) as err:
            print(f"baseline {path}: error: {err}", file=stream)
            return None
        try:
            if b.rec is None:
                print(f"baseline {path}: error: {'; '.join(b.errors)}", file=stream)
                return None
            base_opts = replace(options, figures=False, slow_roll_rpm=None)
            res = process_recording(b.rec, None, base_opts, source=str(path),
                                    progress=progress_bar("baseline", enabled=True)
                                    if progress else None)
            res.errors += b.errors
            print("baseline " + format_summary(res), file=stream)
            return res
        finally:
            b.close()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _forget_unfinished(jobs: Sequence[tuple[Path, Path, str]], done: dict[str, InputOutcome],
                       out: Path) -> None:
    """After an interrupt: remove what unfinished inputs (of several) left in their folders."""
    if len(jobs) < 2:
        return
    for path, target, _ in jobs:
        if str(path) not in done and target.is_dir() and target.parent == out:
            shutil.rmtree(target, ignore_errors=True)


def _write_index(jobs: Sequence[tuple[Path, Path, str]], done: dict[str, InputOutcome],
                 out: Path, options: ProcessOptions) -> None:
    """``index.html`` and ``index.json`` over the finished inputs of a multi-input run."""
    if len(jobs) < 2 or not out.is_dir():
        return
    rows = [(name, done[str(p)]) for p, _, name in jobs if str(p) in done]
    entries = [{"name": n, "input": o.path, "failed": o.failed, **(o.index or {})}
               for n, o in rows]
    (out / "index.json").write_text(json.dumps(json_safe(entries), indent=2, allow_nan=False),
                                    encoding="utf-8")
    report.write_index(entries, out, figures=options.figures)
