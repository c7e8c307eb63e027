"""``postproc process`` as a function: inputs opened, processed, written (tables, figures, report).

:func:`process_inputs` opens each INPUT (a recording, or a folder of the old
VI's TSIG files, imported to a temporary recording first), processes it
with the driver (:func:`postproc.process.process_recording`), optionally
against a processed baseline, and writes everything into the output folder
(:func:`write_outputs`).  One input writes into ``out_dir``; several write
into ``out_dir/<input name>/`` each, with an ``index.html`` over them.  The
outputs are described in ``docs/postproc-process.md``.
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TextIO

from tqdm import tqdm

from postproc import plots, report
from postproc.legacy import import_legacy_folder
from postproc.process import process_recording
from postproc.recording import Recording, open_recording
from postproc.results import (
    ProcessOptions,
    ProcessResult,
    format_summary,
    result_to_dict,
    summary_dict,
)
from postproc.tables import write_tables

__all__ = ["process_inputs", "progress_bar", "write_outputs"]


def write_outputs(result: ProcessResult, out_dir: str | Path) -> list[Path]:
    """Write the CSV tables, ``summary.json`` and (with ``options.figures``) figures and report."""
    out = Path(out_dir)
    files = write_tables(result, out)
    if (out / "spectra.h5").exists():
        files.append(out / "spectra.h5")
    (out / "summary.json").write_text(json.dumps(summary_dict(result), indent=2, default=str),
                                      encoding="utf-8")
    (out / "result.json").write_text(json.dumps(result_to_dict(result), default=str),
                                     encoding="utf-8")
    files += [out / "summary.json", out / "result.json"]
    if result.options.figures:
        files += plots.write_figures(result, out)
        result.outputs = [str(p.relative_to(out)) for p in files]
        files.append(report.write_report(result, out))
    result.outputs = [str(p.relative_to(out)) for p in files]
    return files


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
    holder: dict[str, tqdm] = {}

    def update(done: int, total: int) -> None:
        bar = holder.get("bar")
        if bar is None:
            bar = holder["bar"] = tqdm(total=total, desc=label, unit="window", file=stream,
                                       leave=True, mininterval=0.1)
        bar.update(done - bar.n)
        if done >= total:
            bar.close()

    return update


def _bar(enabled: bool | None, label: str) -> Callable[[int, int], None] | None:
    return progress_bar(label, enabled=enabled)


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


def process_inputs(
    inputs: Sequence[str | Path],
    out_dir: str | Path,
    options: ProcessOptions | None = None,
    *,
    baseline: str | Path | None = None,
    stream: TextIO | None = None,
    progress_bar: bool | None = None,
) -> tuple[int, list[ProcessResult]]:
    """The ``postproc process`` command as a function: returns (exit status, results).

    One input writes into ``out_dir``; several inputs write into
    ``out_dir/<input name>/`` each.
    """
    options = options or ProcessOptions()
    stream = stream if stream is not None else sys.stdout
    if progress_bar is None:
        progress_bar = sys.stderr.isatty()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    results: list[ProcessResult] = []
    failed = False
    tmp = Path(tempfile.mkdtemp(prefix="postproc_"))
    try:
        base_result = None
        if baseline is not None:
            try:
                b = _Input(Path(baseline), tmp)
            except (ValueError, OSError) as err:
                print(f"baseline {baseline}: error: {err}", file=stream)
                return 1, results
            try:
                if b.rec is None:
                    print(f"baseline {baseline}: error: {'; '.join(b.errors)}", file=stream)
                    return 1, results
                base_opts = replace(options, figures=False, slow_roll_rpm=None)
                base_result = process_recording(b.rec, None, base_opts, source=str(baseline),
                                                progress=_bar(progress_bar, "baseline"))
                base_result.errors += b.errors
                print("baseline " + format_summary(base_result), file=stream)
            finally:
                b.close()
        used: set[str] = set()
        for item in inputs:
            path = Path(item)
            name = path.stem or "input"
            while name in used:
                name += "_"
            used.add(name)
            target = out if len(inputs) == 1 else out / name
            target.mkdir(parents=True, exist_ok=True)
            try:
                inp = _Input(path, tmp)
            except (ValueError, OSError) as err:
                print(f"{path}: error: {err}", file=stream)
                failed = True
                continue
            try:
                if inp.rec is None:
                    print(f"{path}: error: {'; '.join(inp.errors)}", file=stream)
                    failed = True
                    continue
                try:
                    res = process_recording(inp.rec, target, options, baseline=base_result,
                                            source=str(path),
                                            progress=_bar(progress_bar, path.name))
                    res.errors += inp.errors
                    write_outputs(res, target)
                except Exception as err:  # noqa: BLE001 - report it, go on with the next input
                    print(f"{path}: error: {type(err).__name__}: {err}", file=stream)
                    failed = True
                    continue
                results.append(res)
                print(format_summary(res), file=stream)
                print(f"  wrote {len(res.outputs)} file(s) to {target}", file=stream)
                failed |= not res.ok
            finally:
                inp.close()
        if len(results) > 1 and options.figures:
            report.write_index(results, out, [Path(i).stem for i in inputs])
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    n_ok = sum(r.ok for r in results)
    print(f"processed {len(results)} of {len(inputs)} input(s); {n_ok} without failures", file=stream)
    return (1 if failed or len(results) < len(inputs) else 0), results
