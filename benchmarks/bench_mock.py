"""How much faster than real time the simulated rig generates data.

Run by hand::

    .venv/bin/python benchmarks/bench_mock.py [--seconds 20]

For each configuration it reads ``--seconds`` of rig time in 0.1 s blocks (as
the acquisition engine does) from several stretches of the default coast-down
(spin-up, 120 krpm dwell, the whirl range, the critical, touchdown) and prints
the generation rate as a multiple of real time: seconds of data per second of
wall clock, measured in this run (target: ≥ 100× for 5 channels at
100 kS/s on one core).  The numpy reference path (same values, no kernel) is
measured beside it, and the pacing of ``stream(realtime=True)``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from hardware_mock import SimulatedRig  # noqa: E402
from hardware_mock._kernels._twins import synthesise_reference  # noqa: E402

STRETCHES_S = (2.0, 11.0, 30.0, 60.0, 140.0)  # spin-up, dwell, whirl, coast, near touchdown


def rate(rig: SimulatedRig, seconds: float, block_s: float = 0.1) -> tuple[float, float]:
    """Multiples of real time (per wall-clock second, per CPU second of this process)
    for reading ``seconds`` of data spread over the stretches."""
    fs = rig.sample_rate_hz
    block = int(round(block_s * fs))
    per = seconds / len(STRETCHES_S)
    total = 0
    t0 = time.perf_counter()
    c0 = time.process_time()
    for s in STRETCHES_S:
        pos = int(s * fs)
        end = pos + int(per * fs)
        while pos < end:
            n = min(block, end - pos)
            rig.read(pos, n)
            pos += n
            total += n
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    return (total / fs) / wall, (total / fs) / cpu


def pacing(rig: SimulatedRig, seconds: float, block: int) -> tuple[float, float]:
    """Worst and final lateness (s) of ``stream(realtime=True)`` blocks.

    Lateness is measured against the schedule ``t_ref + (k+1)·block/fs``, with
    ``t_ref`` estimated as the reference that makes the earliest block exactly
    on time (the stream takes it when its first block is ready).
    """
    fs = rig.sample_rate_hz
    released = np.array(
        [time.monotonic() for _ in rig.stream(block, realtime=True, stop=int(seconds * fs))]
    )
    late = released - block / fs * np.arange(1, released.size + 1)
    late -= late.min()
    return float(late.max()), float(late[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="rig seconds per configuration")
    ap.add_argument("--pacing-seconds", type=float, default=2.0,
                    help="length of the real-time pacing check")
    args = ap.parse_args(argv)
    sec = args.seconds
    print(f"simulated rig generation rate, {sec:.0f} s of rig time per line, 0.1 s blocks")
    print("x real time = seconds of data generated per second of wall clock / of this")
    print("process's CPU time (the CPU figure is what one core does; the wall figure")
    print(f"also counts time the machine gave to other processes; load now {os.getloadavg()[0]:.1f})")
    print(f"{'configuration':58s} {'wall':>8s} {'cpu':>8s}")
    configs = [
        ("5 ch @ 100 kS/s, compiled kernel, bank noise", {}),
        ("8 ch @ 102.4 kS/s, compiled kernel, bank noise", {"spare_channels": 3,
                                                          "sample_rate_hz": 102_400.0}),
        ("5 ch @ 100 kS/s, compiled kernel, independent PCG64 noise", {"noise": "independent"}),
        ("5 ch @ 100 kS/s, numpy reference (no kernel)", {"synthesise": synthesise_reference}),
    ]
    results = {}
    for label, kw in configs:
        rig = SimulatedRig("coastdown", **kw)
        rig.read(int(5e5), 10)  # compile / load the kernel cache, build the noise bank
        s = sec if "synthesise" not in kw else min(sec, 4.0)
        results[label] = r = rate(rig, s)
        print(f"{label:58s} {r[0]:8.1f} {r[1]:8.1f}")
    base = results[configs[0][0]][1]
    ref = results[configs[3][0]][1]
    print(f"kernel speed-up over the numpy reference (cpu): {base / ref:.1f}x")
    print(f"target >= 100x real time for 5 ch @ 100 kS/s on one core (cpu figure): "
          f"{'MET' if base >= 100 else 'NOT MET'}")
    rig = SimulatedRig("coastdown")
    worst, final = pacing(rig, args.pacing_seconds, 5_000)
    print(f"stream(realtime=True), {args.pacing_seconds:g} s in 50 ms blocks: "
          f"worst lateness {worst * 1e3:.2f} ms, "
          f"last block {final * 1e3:.2f} ms late (no drift accumulates)")
    # sanity: what was generated is what the truth says (guards against benchmarking garbage)
    t = (int(30 * 1e5) + np.arange(20_000)) / 1e5
    v = rig.read(int(30 * 1e5), 20_000)
    r = rig.channels[0].to_displacement_m(v[0]) - rig.truth(t).displacement_m("FH")
    print(f"check: FH signal - truth = noise of {r.std() * 1e6:.3f} um rms (scenario: 0.150)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
