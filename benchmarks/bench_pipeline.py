"""Throughput and memory of the ``postproc process`` pipeline.

What is timed: :func:`postproc.pipeline.process_recording` plus the CSV tables
(:func:`postproc.pipeline.write_outputs` with ``figures=False``) on a 60 s
coast-down recorded continuously by the simulated rig: 5 channels (FH, FV,
RH, RV, tach) at 100 kS/s, consecutive 0.2 s windows, default estimator, 1X
and 2X, the ellipse, the centerline, the Hann spectra into ``spectra.h5``,
sub-synchronous peaks and the coast-down fit.  **Figures and report.html are
not timed** (drawing ~20 figures takes tens of seconds and does not grow with
the recording).  Everything runs in this one process on one core
(``OMP_NUM_THREADS=1`` etc. are set before numpy is imported) and the
process is pinned to one core (``--cpu``, ``os.sched_setaffinity``).

The target (issue 3): processing at least 100× faster than real time, i.e.
the 60 s recording in under 0.6 s.  The figure printed is the ratio
recording duration / processing time, both from this run.  The first pass
(which pays numba's compile/cache load) is reported separately and not used.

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
    from postproc.pipeline import ProcessOptions, process_recording, write_outputs
    from postproc.recording import open_recording

    out.mkdir(parents=True, exist_ok=True)
    opts = ProcessOptions(figures=False, orders=(1.0, 2.0), method="default")
    with open_recording(path) as rec:
        c0 = time.process_time()
        t0 = time.perf_counter()
        res = process_recording(rec, out, opts)
        write_outputs(res, out)
        dt = time.perf_counter() - t0
        cpu = time.process_time() - c0
        return dt, rec.duration_s, len(res.windows), cpu


def stage_breakdown(path: Path) -> dict[str, float]:
    """CPU seconds of each stage over all windows, the stages called one by one.

    The same calls as the pipeline: 1 s blocks read as float32 and the probes
    converted to metres once per block, then per 0.2 s window the tach, the
    mean/NaN pass, one synchronous fit of the four probes (1X+2X), the spectra
    of the four probes and the sub-synchronous peaks; the remainder of the
    pipeline's time is its own bookkeeping, the cascade file and the tables.
    """
    import numpy as np

    from postproc._kernels.block import to_metres, window_sums
    from postproc.recording import open_recording
    from postproc.spectra import amplitude_spectrum, subsync_peaks
    from postproc.sync import sync_phasors_multi
    from postproc.tach import TachSettings, estimate_speed

    cpu = {"read (read_block + to_metres)": 0.0, "tach (estimate_speed)": 0.0,
           "window copy + means/NaN": 0.0, "sync 1X+2X, 4 probes, one fit": 0.0,
           "spectra x 4 probes": 0.0, "sub-sync peaks": 0.0}
    keys = list(cpu)
    n = int(round(0.2 * FS))
    block = 5 * n
    roles = ("FH", "FV", "RH", "RV")
    with open_recording(path) as rec:
        chans = [rec.channel(r) for r in roles]
        names = [c.name for c in chans] + [rec.channel("tach").name]
        scale = np.array([1.0 / c.volts_per_m for c in chans])
        offset = np.array([c.dc_offset_m for c in chans])
        sums = np.empty((4, 3))
        for b0 in range(0, rec.n_samples - n + 1, block):
            c = time.process_time()
            b1 = min(b0 + block, rec.n_samples)
            raw = rec.read_block(b0, b1, np.float32, names)
            metres = np.empty((4, b1 - b0), dtype=np.float32)
            to_metres(raw[:4], scale, offset, metres)
            cpu[keys[0]] += time.process_time() - c
            for s in range(0, b1 - b0 - n + 1, n):
                c = time.process_time()
                est = estimate_speed(raw[4, s:s + n], FS, TachSettings())
                c1 = time.process_time()
                x = np.ascontiguousarray(metres[:, s:s + n])   # as the pipeline does
                window_sums(x, 0, n, sums)
                c2 = time.process_time()
                if est.ok and est.edges.n_revs >= 4:
                    sync_phasors_multi(x, FS, est.edges, orders=(1.0, 2.0))
                c3 = time.process_time()
                f, a = amplitude_spectrum(x, FS, precision="single")
                c4 = time.process_time()
                subsync_peaks(f, a, est.speed_hz)
                c5 = time.process_time()
                for k, dt in zip(keys[1:], (c1 - c, c2 - c1, c3 - c2, c4 - c3, c5 - c4), strict=True):
                    cpu[k] += dt
    return cpu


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
    print(f"THROUGHPUT: recording duration / processing time = {dur / best:.1f}x real time (wall), "
          f"{dur / best_cpu:.1f}x (CPU time of this process, i.e. one core; the machine is "
          f"shared, so wall time includes waiting for the CPU). Best of {len(passes)}.")
    stages = stage_breakdown(rec1)
    print("CPU by stage (s for the whole recording; share of the best pass):")
    for k, v in stages.items():
        print(f"  {k:32s} {v:6.3f} s  {100 * v / best_cpu:5.1f} %")
    rest = best_cpu - sum(stages.values())
    print(f"  {'pipeline bookkeeping + files':32s} {rest:6.3f} s  {100 * rest / best_cpu:5.1f} %")
    ok = dur / best_cpu >= 100
    print(f"target >= 100x real time (60 s in < 0.6 s): {'PASS' if ok else 'FAIL'} "
          f"({best_cpu:.3f} s CPU for {dur:.0f} s)")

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
