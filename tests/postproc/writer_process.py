"""A real writer process for the SWMR and SIGKILL tests.

Usage: ``python writer_process.py PATH [--seconds S]``.  Appends blocks of a
known pattern (:func:`expected`) as fast as a paced loop allows, prints
``flushed N`` each time a flush has put N samples per channel into the file,
and marks a snapshot every few blocks.  The test process reads the file while
this runs, or kills it with SIGKILL and checks what survived.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from postproc.model import rig_channels
from postproc.recording import RecordingWriter

BLOCK = 10_000
FS = 100_000.0


def expected(start: int, stop: int, n_channels: int) -> np.ndarray:
    """The pattern sample i of channel c carries: exact in float32."""
    i = np.arange(start, stop)
    return np.stack([(i % 65536) * 0.125 + 10_000.0 * c for c in range(n_channels)])


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("path")
    parser.add_argument("--seconds", type=float, default=60.0)
    args = parser.parse_args()
    channels = rig_channels()
    w = RecordingWriter(args.path, channels, FS, source="test", flush_interval_s=0.1)
    print("started", flush=True)
    reported = 0
    t_end = time.monotonic() + args.seconds
    k = 0
    while time.monotonic() < t_end:
        start = w.n_samples
        w.append(expected(start, start + BLOCK, len(channels)))
        if k % 5 == 4:
            w.add_snapshot(start, start + BLOCK, "timed", label=f"block {k}")
        if w.flushed_samples != reported:
            reported = w.flushed_samples
            print(f"flushed {reported}", flush=True)
        k += 1
        time.sleep(0.005)
    w.close()
    print("closed", flush=True)
    sys.exit(0)


if __name__ == "__main__":
    main()
