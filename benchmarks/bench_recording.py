"""Benchmark: how much faster than real time the recording writer appends.

Writes a continuous recording of 5 channels at 100 kS/s (the rig's default)
in 0.1 s blocks, as the acquisition engine does, flushing once a second, and
prints the throughput as a multiple of the real-time rate measured in the
same run, plus the file size per minute of recording.  Pinned to one core.

Run by hand::

    .venv/bin/python benchmarks/bench_recording.py [--seconds 60] [--channels 5]

Target: >= 50x real time for 5 channels at 100 kS/s (25 MS/s appended).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from postproc.model import rig_channels
from postproc.recording import RecordingWriter, open_recording


def run(seconds: float, n_channels: int, rate_hz: float, folder: Path) -> dict[str, float]:
    block = int(rate_hz * 0.1)
    chans = rig_channels(spare=max(0, n_channels - 5))[:n_channels]
    rng = np.random.default_rng(0)
    # ten distinct blocks of realistic voltages, cycled (generation is not timed)
    blocks = [rng.normal(0.0, 2.0, size=(n_channels, block)) for _ in range(10)]
    n_blocks = int(round(seconds * rate_hz / block))
    path = folder / "bench.h5"
    t0 = time.perf_counter()
    with RecordingWriter(path, chans, rate_hz, flush_interval_s=1.0) as w:
        for k in range(n_blocks):
            w.append(blocks[k % 10])
            if k % 50 == 49:
                w.add_snapshot(w.n_samples - block, w.n_samples, "timed")
    elapsed = time.perf_counter() - t0
    size = path.stat().st_size
    with open_recording(path) as rec:
        assert rec.n_samples == n_blocks * block and rec.complete
    path.unlink()
    recorded_s = n_blocks * block / rate_hz
    return {
        "recorded_s": recorded_s,
        "elapsed_s": elapsed,
        "ratio": recorded_s / elapsed,
        "msps": n_blocks * block * n_channels / elapsed / 1e6,
        "mb_per_min": size / 1e6 * 60.0 / recorded_s,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--channels", type=int, default=5)
    parser.add_argument("--rate-hz", type=float, default=100_000.0)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    with tempfile.TemporaryDirectory() as tmp:
        results = [run(args.seconds, args.channels, args.rate_hz, Path(tmp))
                   for _ in range(args.repeat)]
    best = max(results, key=lambda r: r["ratio"])
    print(f"recording writer, {args.channels} ch at {args.rate_hz / 1e3:g} kS/s, "
          f"{args.seconds:g} s of data, 0.1 s blocks, flush 1/s, one core")
    for r in results:
        print(f"  run: {r['elapsed_s']:.3f} s wall -> {r['ratio']:.1f}x real time, "
              f"{r['msps']:.1f} MS/s appended")
    print(f"best: {best['ratio']:.1f}x real time ({best['msps']:.1f} MS/s); target >= 50x (25 MS/s)")
    print(f"file size: {best['mb_per_min']:.1f} MB per minute of recording")


if __name__ == "__main__":
    main()
