"""Engine benchmark: throughput, CPU use at real time, soak (zero loss, truth, memory).

Run::

    .venv/bin/python benchmarks/bench_engine.py              # throughput + CPU + 30 s soak
    .venv/bin/python benchmarks/bench_engine.py --soak-s 600 # the 10-minute soak, by hand

Figures (all ratios measured in this run):

1. **Throughput** — 5 channels at 100 kS/s from the mock backend as fast as
   possible, recording to HDF5 and the GUI's live model (``rigdaq.live.LiveModel``,
   its own thread, as in the app) on, pinned to one core.  Reported as seconds of
   signal per wall second (× real time), twice: with the rig's signal
   generated ahead ("engine"), and with the simulated rig synthesising on the
   fly ("end to end"); plus the synthesis alone for comparison.  Target ≥ 20×.
2. **CPU at real time** — the whole app without GUI (reader, recorder, live
   model) on the mock at real time: process CPU time / wall time, over 10 s.
3. **Soak** — real time for ``--soak-s`` seconds: zero lost samples, every
   sample of the rig's ground truth found in the file (``rig.read`` of the same
   indices, float32 rounding), RSS sampled each second (growth after warm-up).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import psutil

from hardware_mock import SimulatedRig
from postproc.recording import open_recording
from rigdaq.backends import MockBackend
from rigdaq.engine import AcquisitionEngine
from rigdaq.settings import AppSettings

FS = 100_000.0
F32_ATOL = 10 * 2.0**-24  # float32 storage of |v| < 10 V


class PregeneratedRig:
    """The rig's first ``seconds`` of signal held in memory, repeated (engine-only throughput)."""

    def __init__(self, rig: SimulatedRig, seconds: float = 10.0) -> None:
        self.rig = rig
        self.sample_rate_hz = rig.sample_rate_hz
        self.n_channels = rig.n_channels
        self.channels = rig.channels
        self.duration_s = rig.duration_s
        self._n = round(seconds * rig.sample_rate_hz)
        self._data = rig.read(0, self._n)

    def read(self, start: int, n: int) -> np.ndarray:
        a = start % self._n
        if a + n <= self._n:
            return self._data[:, a : a + n]
        idx = (start + np.arange(n)) % self._n
        return self._data[:, idx]


def _settings(folder: str) -> AppSettings:
    s = AppSettings()
    s.saving.folder = folder
    s.saving.pretrigger_s = 0.0
    return s


def _live_model(eng: AcquisitionEngine, settings: AppSettings):
    from rigdaq.live import LiveModel

    live = LiveModel(eng, settings.tach)
    live.start()
    return live


def throughput(seconds: float, folder: str, *, pregenerated: bool, live: bool) -> dict:
    """Mock as fast as possible for ``seconds`` of signal with recording (+ live) on."""
    s = _settings(folder)
    rig = SimulatedRig("coastdown", sample_rate_hz=FS)
    src = PregeneratedRig(rig) if pregenerated else rig
    be = MockBackend(s, speed=math.inf, duration_s=seconds, rig=src)
    eng = AcquisitionEngine(be, s)
    path = Path(folder) / f"tp_{pregenerated}_{live}_{time.monotonic_ns()}.h5"
    proc = psutil.Process()
    cpu0 = proc.cpu_times()
    t0 = time.perf_counter()
    eng.start()
    lm = _live_model(eng, s) if live else None
    eng.start_recording(path)
    eng.wait()
    eng.stop()
    wall = time.perf_counter() - t0
    if lm is not None:
        lm.stop(timeout_s=120.0)
    cpu1 = proc.cpu_times()
    st = eng.status()
    assert st.last_error == "" and st.gaps == (), st
    with open_recording(path) as rec:
        assert rec.n_samples == round(seconds * FS) - st.recording_start_index
    path.unlink()
    return {
        "ratio": seconds / wall,
        "wall_s": wall,
        "cpu_s": (cpu1.user - cpu0.user) + (cpu1.system - cpu0.system),
        "cpu_ratio": seconds / ((cpu1.user - cpu0.user) + (cpu1.system - cpu0.system)),
        "live_computations": lm.n_computed if lm is not None else 0,
        "snapshots": len(st.snapshots),
    }


def live_compute_ms(folder: str, n: int = 20) -> float:
    """Mean wall time of one ``LiveModel.compute_once`` on a full 0.2 s window (ms)."""
    from rigdaq.live import LiveModel

    s = _settings(folder)
    be = MockBackend(s, speed=math.inf, duration_s=15.0,
                     rig=SimulatedRig("coastdown", sample_rate_hz=FS))
    eng = AcquisitionEngine(be, s)
    eng.start()
    eng.wait()
    live = LiveModel(eng, s.tach)
    live.compute_once(force=True)  # warm-up
    t0 = time.perf_counter()
    for _ in range(n):
        live.compute_once(force=True)
    eng.stop()
    return (time.perf_counter() - t0) / n * 1e3


def synthesis_ratio(seconds: float) -> float:
    """The simulated rig's synthesis alone, × real time."""
    rig = SimulatedRig("coastdown", sample_rate_hz=FS)
    rig.read(0, 10_000)  # compile / warm up
    n = 10_000
    t0 = time.perf_counter()
    for k in range(round(seconds * FS / n)):
        rig.read(k * n, n)
    return seconds / (time.perf_counter() - t0)


def cpu_at_real_time(seconds: float, folder: str) -> dict:
    """Process CPU use with reader + recorder + live model on the mock at real time."""
    s = _settings(folder)
    rig = SimulatedRig("coastdown", sample_rate_hz=FS)
    rig.read(0, 10_000)
    be = MockBackend(s, speed=1.0, duration_s=seconds + 5.0, rig=rig)
    eng = AcquisitionEngine(be, s)
    eng.start()
    lm = _live_model(eng, s)
    eng.start_recording(Path(folder) / f"cpu_{time.monotonic_ns()}.h5")
    time.sleep(2.0)  # warm-up (first live computation, file creation)
    proc = psutil.Process()
    c0, t0 = proc.cpu_times(), time.perf_counter()
    time.sleep(seconds)
    c1, t1 = proc.cpu_times(), time.perf_counter()
    n_live = lm.n_computed
    lm.stop(timeout_s=120.0)
    eng.stop()
    cpu = (c1.user - c0.user) + (c1.system - c0.system)
    return {"cpu_fraction_of_one_core": cpu / (t1 - t0), "live_per_s": n_live / (seconds + 2.0),
            "gaps": len(eng.status().gaps)}


def soak(seconds: float, folder: str | Path, *, scenario: str = "dwell",
         check: bool = True) -> dict:
    """Real-time run: zero loss, file == rig truth, RSS each second.

    Returns a dict with the samples, gaps, max |file − truth|, the RSS samples
    (MB) and the RSS growth after the first 20 % of the run (warm-up).
    """
    s = _settings(str(folder))
    s.saving.speed_step_rpm = 0.0
    rig = SimulatedRig(scenario, sample_rate_hz=FS)
    rig.read(0, 10_000)
    be = MockBackend(s, speed=1.0, duration_s=seconds, rig=rig)
    eng = AcquisitionEngine(be, s)
    path = Path(folder) / f"soak_{time.monotonic_ns()}.h5"
    proc = psutil.Process()
    rss: list[float] = []
    stop = threading.Event()

    def sample_rss():
        while not stop.wait(1.0):
            rss.append(proc.memory_info().rss / 1e6)

    sampler = threading.Thread(target=sample_rss, name="bench-rss", daemon=True)
    eng.start()
    lm = _live_model(eng, s)
    eng.start_recording(path)
    sampler.start()
    eng.wait()
    stop.set()
    sampler.join()
    lm.stop(timeout_s=120.0)
    eng.stop()
    st = eng.status()
    out = {"samples": st.samples_acquired, "gaps": len(st.gaps), "lost": st.lost_samples,
           "last_error": st.last_error, "rss_mb": rss}
    warm = max(1, len(rss) // 5)
    out["rss_growth_mb"] = (max(rss[warm:]) - rss[warm - 1]) if len(rss) > warm else math.nan
    if check:
        worst = 0.0
        with open_recording(path) as rec:
            out["recorded"] = rec.n_samples
            out["complete"] = rec.complete
            r0 = st.recording_start_index
            step = 100_000
            for a in range(0, rec.n_samples, step):
                n = min(step, rec.n_samples - a)
                d = rec.read_raw(a, a + n) - rig.read(r0 + a, n)
                worst = max(worst, float(np.abs(d).max()))
        out["max_abs_diff_v"] = worst
        out["recording_start_index"] = r0
    path.unlink()
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=30.0, help="signal per throughput run")
    ap.add_argument("--cpu-s", type=float, default=10.0, help="CPU measurement window")
    ap.add_argument("--soak-s", type=float, default=30.0, help="soak length (600 by hand)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per throughput figure")
    ap.add_argument("--all-cores", action="store_true", help="do not pin to one core")
    args = ap.parse_args(argv)
    if not args.all_cores and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    print(f"bench_engine: 5 channels at {FS:.0f} S/s, cores {sorted(os.sched_getaffinity(0))}")
    with tempfile.TemporaryDirectory(prefix="bench-engine-") as folder:
        throughput(3.0, folder, pregenerated=True, live=True)  # warm-up: numba, imports
        # Best of --repeat interleaved runs per configuration: the machine is shared,
        # and the best run is the one least disturbed by other processes.
        runs: dict[str, list[dict]] = {"engine": [], "e2e": [], "no_live": []}
        synths = []
        for _ in range(args.repeat):
            synths.append(synthesis_ratio(5.0))
            runs["engine"].append(throughput(args.seconds, folder, pregenerated=True, live=True))
            runs["e2e"].append(throughput(args.seconds, folder, pregenerated=False, live=True))
            runs["no_live"].append(
                throughput(args.seconds, folder, pregenerated=True, live=False))
        # best wall and best CPU ratio of each configuration (each from its best run)
        eng_only, e2e, no_live = (
            {"ratio": max(r["ratio"] for r in runs[k]),
             "cpu_ratio": max(r["cpu_ratio"] for r in runs[k]),
             "live_computations": max(r["live_computations"] for r in runs[k])}
            for k in ("engine", "e2e", "no_live"))
        synth = max(synths)
        print("   all runs (x real time, wall/cpu): " + "; ".join(
            f"{k} " + " ".join(f"{r['ratio']:.1f}/{r['cpu_ratio']:.1f}" for r in v)
            for k, v in runs.items()))
        print("\n1. throughput (recording + live model on, one core), x real time, best of "
              f"{args.repeat}")
        print("   wall = signal s / wall s; cpu = signal s / process CPU s (what one idle core "
              "would give: immune to other processes on this shared machine)")
        print(f"   engine (rig signal generated ahead):     {eng_only['ratio']:6.1f}x wall "
              f"{eng_only['cpu_ratio']:6.1f}x cpu  (target >= 20x)  live computations: "
              f"{eng_only['live_computations']}")
        print(f"   engine without live model:               {no_live['ratio']:6.1f}x wall "
              f"{no_live['cpu_ratio']:6.1f}x cpu")
        print(f"   end to end (rig synthesised on the fly): {e2e['ratio']:6.1f}x wall "
              f"{e2e['cpu_ratio']:6.1f}x cpu")
        print(f"   rig synthesis alone:                     {synth:6.1f}x")
        ms = live_compute_ms(folder)
        print(f"   live model: one computation (0.2 s window, all views) takes {ms:.1f} ms "
              f"wall; it runs on wall-clock time in its own thread (the GUI's rate), so in "
              f"the as-fast-as-possible runs it made only the counts shown")
        cpu = cpu_at_real_time(args.cpu_s, folder)
        print(f"\n2. CPU at real time (reader + recorder + live model + rig synthesis), "
              f"{args.cpu_s:g} s")
        print(f"   {100 * cpu['cpu_fraction_of_one_core']:.1f} % of one core "
              f"({50 * cpu['cpu_fraction_of_one_core']:.1f} % of this 2-core machine); "
              f"live computations {cpu['live_per_s']:.1f}/s; gaps {cpu['gaps']}")
        if args.soak_s > 0:
            r = soak(args.soak_s, folder)
            rss = r["rss_mb"]
            print(f"\n3. soak at real time, {args.soak_s:g} s")
            print(f"   samples acquired {r['samples']}, recorded {r['recorded']}, gaps "
                  f"{r['gaps']}, lost {r['lost']}, file complete {r['complete']}")
            print(f"   max |file - rig truth| = {r['max_abs_diff_v']:.2e} V "
                  f"(float32 bound {F32_ATOL:.1e} V)")
            print(f"   RSS {rss[0]:.0f} -> {rss[-1]:.0f} MB; growth after warm-up "
                  f"{r['rss_growth_mb']:.1f} MB over {len(rss)} samples")
            ok = (r["gaps"] == 0 and r["lost"] == 0 and r["max_abs_diff_v"] <= F32_ATOL
                  and r["recorded"] == r["samples"] - r["recording_start_index"])
            print(f"   {'PASS' if ok else 'FAIL'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
