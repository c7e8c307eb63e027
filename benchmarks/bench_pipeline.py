"""Throughput and memory of ``postproc process``, timed end to end on the real driver.

What is timed, wall clock: :func:`postproc.batch.process_inputs` -- the
``postproc process INPUT --out DIR --no-figures`` command as a function:
open the recording, the driver (:func:`postproc.process.process_recording`,
every window through :func:`postproc.window.analyse_window`), the CSV tables,
``summary.json`` and ``result.json`` -- on a 60 s coast-down recorded
continuously by the simulated rig: 5 channels (FH, FV, RH, RV, tach) at
100 kS/s, consecutive 0.2 s windows, default estimator, 1X and 2X, the
ellipses, the centerline, the Hann spectra into ``spectra.h5``,
sub-synchronous peaks and the coast-down fit.  **Figures and report.html are
not timed** (drawing ~20 figures takes tens of seconds and does not grow with
the recording).  Everything runs in this one process on one core
(``OMP_NUM_THREADS=1`` etc. are set before numpy is imported) and the
process is pinned to one core (``--cpu``, ``os.sched_setaffinity``).

The target: processing at least 100× faster than real time, i.e. the 60 s
recording in under 0.6 s of wall time.  The figure printed is the ratio
recording duration / wall time of the best pass, both from this run (the CPU
time of the process is printed beside it: on a shared machine the wall time
includes waiting for the core).  The first pass (which pays numba's
compile/cache load) is reported separately and not used.  The breakdown by
stage is a ``cProfile`` of one more pass of the same call, so it measures
the production path, not a copy of its loop.

Memory: the same pipeline on a 1× (60 s) and a 3× (180 s) recording, each in
a fresh subprocess: peak RSS (``ru_maxrss``) and the tracemalloc peak of the
processing call.  Streaming means both stay flat.

Usage::

    .venv/bin/python benchmarks/bench_pipeline.py [--profile] [--keep DIR]
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import resource  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import tracemalloc  # noqa: E402
from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402

FS = 100_000.0


def make_recording(path: Path, duration_s: float) -> float:
    """Record the rig's coast-down scenario for ``duration_s`` seconds; returns its duration."""
    from hardware_mock import SCENARIOS, SimulatedRig
    from postproc.model import RigMetadata
    from postproc.recording import RecordingWriter

    rig = SimulatedRig(replace(SCENARIOS["coastdown"], duration_s=duration_s), sample_rate_hz=FS,
                       seed=0)
    with RecordingWriter(path, rig.channels, rig.sample_rate_hz, source="mock",
                         device="Simulated rig", metadata=RigMetadata(test_id="bench")) as w:
        for _, block in rig.stream(int(FS * 0.5)):
            w.append(block)
    return rig.duration_s


def run_once(path: Path, out: Path) -> tuple[float, float, int, float]:
    """(wall seconds, recording seconds, windows, CPU seconds) of one timed pass."""
    import io

    from postproc.batch import process_inputs
    from postproc.results import ProcessOptions

    out.mkdir(parents=True, exist_ok=True)
    opts = ProcessOptions(figures=False, orders=(1.0, 2.0), method="default")
    c0 = time.process_time()
    t0 = time.perf_counter()
    status, (res,) = process_inputs([path], out, opts, stream=io.StringIO(), progress_bar=False)
    dt = time.perf_counter() - t0
    cpu = time.process_time() - c0
    if status != 0:
        raise RuntimeError(f"postproc process failed on {path}: {res.errors}")
    return dt, res.duration_s, len(res.windows), cpu


WINDOW_STAGES = {
    "  tach (estimate_speed)": ("tach.py", "estimate_speed"),
    "  probes to metres, means, checks (_probe_checks)": ("window.py", "_probe_checks"),
    "  sync fit (_fit: sync_phasors_multi)": ("window.py", "_fit"),
    "  digital-tach test (tach_is_digital)": ("window.py", "tach_is_digital"),
    "  spectra (single_rows_spectrum)": ("spectra.py", "single_rows_spectrum"),
    "  sub-sync peaks (subsync_peaks)": ("spectra.py", "subsync_peaks"),
    "  noise floor, phase unc. (_phase_unc)": ("window.py", "_phase_unc"),
    "  full spectra, whirl peaks (_full_spectra)": ("window.py", "_full_spectra"),
}
"""The steps of :func:`postproc.window.analyse_window`, each a function of its own so
that the profile can attribute it; together they must cover >= 90 % of the window total."""

STAGES = {
    "read (Recording.read_block)": ("recording.py", "read_block"),
    "window analysis, total": ("window.py", "analyse_window"),
    **WINDOW_STAGES,
    "cascade files (CascadeWriter.append)": ("spectra.py", "append"),
    "tables (write_tables)": ("tables.py", "write_tables"),
    "  ellipses, all windows (ProcessResult.ellipses)": ("results.py", "ellipses"),
    "result.json data (result_to_dict)": ("results.py", "result_to_dict"),
}
"""Functions of the production path whose cumulative time the breakdown prints."""


def stage_breakdown(path: Path, out: Path) -> tuple[float, dict[str, float]]:
    """Profiled total and cumulative seconds of each stage of one real pass (cProfile)."""
    import cProfile
    import pstats

    prof = cProfile.Profile()
    prof.enable()
    run_once(path, out)
    prof.disable()
    st = pstats.Stats(prof)
    cum: dict[str, float] = {}
    total = 0.0
    for (file, _line, func), (_cc, _nc, _tt, ct, _callers) in st.stats.items():
        if func == "process_inputs" and file.endswith("batch.py"):
            total = ct
        for label, (f, fn) in STAGES.items():
            if file.endswith(f) and func == fn:
                cum[label] = cum.get(label, 0.0) + ct
    return total, {k: cum.get(k, 0.0) for k in STAGES}


def child(path: str, out: str) -> None:
    """Subprocess entry: one warm-up pass, then a tracemalloc'd pass; prints JSON."""
    run_once(Path(path), Path(out) / "warm")
    tracemalloc.start()
    dt, dur, n, _ = run_once(Path(path), Path(out) / "mem")
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    rss_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(json.dumps({"duration_s": dur, "windows": n, "seconds_traced": dt,
                      "tracemalloc_peak_mb": peak / 1e6, "peak_rss_mb": rss_kb / 1024}))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--profile", action="store_true", help="pyinstrument profile of a pass")
    ap.add_argument("--keep", type=Path, default=None, help="keep recordings/outputs here")
    ap.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    ap.add_argument("--repeat", type=int, default=3, help="timed passes (best is reported)")
    ap.add_argument("--cpu", type=int, default=None,
                    help="pin to this core (default: the last one this process may use)")
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity") and not args.child:
        # one core, and always the same one: the subprocesses inherit the affinity
        os.sched_setaffinity(0, {args.cpu if args.cpu is not None else max(os.sched_getaffinity(0))})
    if args.child:
        child(*args.child)
        return 0
    work = args.keep or Path(tempfile.mkdtemp(prefix="bench_pipeline_"))
    work.mkdir(parents=True, exist_ok=True)
    rec1, rec3 = work / "coast_60s.h5", work / "coast_180s.h5"
    if not rec1.exists():
        make_recording(rec1, 60.0)
    if not rec3.exists():
        make_recording(rec3, 180.0)

    first = run_once(rec1, work / "out_first")[0]
    passes = [run_once(rec1, work / f"out_{k}") for k in range(args.repeat)]
    best = min(p[0] for p in passes)
    best_cpu = min(p[3] for p in passes)
    dur, n_win = passes[0][1], passes[0][2]
    print(f"recording: {dur:.1f} s, 5 channels at {FS / 1000:g} kS/s, {n_win} windows of 0.2 s")
    print("timed: tach, speed, 1X+2X (default estimator), ellipse, centerline, spectra -> "
          "spectra.h5, sub-sync peaks, coast-down fit, CSV tables; NOT timed: figures, report.html")
    print(f"first pass (numba cache load): {first:.3f} s")
    print("timed passes (wall / CPU): " + ", ".join(f"{p[0]:.3f} / {p[3]:.3f} s" for p in passes))
    print(f"THROUGHPUT: recording duration / processing time = {dur / best:.1f}x real time "
          f"(wall clock, end to end), {dur / best_cpu:.1f}x by the CPU time of this process "
          f"(one core; the machine is shared). Best of {len(passes)}.")
    total, stages = stage_breakdown(rec1, work / "out_profile")
    print(f"breakdown: cProfile of one more pass ({total:.3f} s under the profiler, which "
          "slows small calls; shares of that total):")
    for k, v in stages.items():
        print(f"  {k:52s} {v:6.3f} s  {100 * v / total:5.1f} %")
    win = stages["window analysis, total"]
    listed = sum(stages[k] for k in WINDOW_STAGES)
    print(f"  the listed window stages cover {100 * listed / max(win, 1e-12):.0f} % of the window "
          f"analysis (rest {win - listed:.3f} s: its own lines, the result objects)")
    load = os.getloadavg()[0]
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1
    share = min(p[3] / p[0] for p in passes if p[0] == best)
    print(f"target >= 100x real time (60 s in < 0.6 s): wall clock "
          f"{'PASS' if dur / best >= 100 else 'FAIL'} ({best:.3f} s); CPU time "
          f"{'PASS' if dur / best_cpu >= 100 else 'FAIL'} ({best_cpu:.3f} s). During the "
          f"best pass the process ran {100 * share:.0f} % of the wall time (load average "
          f"{load:.1f}, {os.cpu_count()} CPUs, pinned to {cores}): below ~90 % the wall "
          "figure measures the other load, not the code")

    mem = {}
    for name, path in (("1x", rec1), ("3x", rec3)):
        proc = subprocess.run([sys.executable, __file__, "--child", str(path), str(work / f"m_{name}")],
                              capture_output=True, text=True, check=True)
        mem[name] = json.loads(proc.stdout.strip().splitlines()[-1])
    for name, m in mem.items():
        print(f"memory {name}: {m['duration_s']:.0f} s recording, {m['windows']} windows: "
              f"peak RSS {m['peak_rss_mb']:.0f} MB, tracemalloc peak {m['tracemalloc_peak_mb']:.1f} MB")
    r_rss = mem["3x"]["peak_rss_mb"] / mem["1x"]["peak_rss_mb"]
    r_tm = mem["3x"]["tracemalloc_peak_mb"] / mem["1x"]["tracemalloc_peak_mb"]
    print(f"MEMORY: 3x recording / 1x recording: peak RSS ratio {r_rss:.2f}, tracemalloc peak "
          f"ratio {r_tm:.2f} (flat = ~1; the recording itself grows 3x: "
          f"{rec1.stat().st_size / 1e6:.0f} MB -> {rec3.stat().st_size / 1e6:.0f} MB)")

    if args.profile:
        from pyinstrument import Profiler

        prof = Profiler(interval=0.0005)
        prof.start()
        run_once(rec1, work / "out_prof")
        prof.stop()
        print(prof.output_text(unicode=False, color=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
