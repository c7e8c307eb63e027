"""The thesis method's variants against the thesis's own accuracy report.

The thesis's accuracy study (written out in docs/thesis-method.md):
100 kHz, 0.2 s windows of the 0.5X…4X mix, noise "0 to 0.25 (random)".
Test 1 sweeps the 1X amplitude 0.2…1.8 at −90° (the amplitude study), Test 2
the 1X phase −5°…−355° at amplitude 1 (the phase study).  Reported: mean
amplitude error < 5 % above 100 Hz and < 1 % above 200 Hz, phase error < 3°
(2σ) above 80 Hz.

For every variant of :data:`postproc.sync.THESIS_VARIANTS` and frequency the
script prints the mean signed amplitude error of Test 1 (%) and the 2σ phase
error (2·RMS, bias included) of Test 2 (°), marks each cell against the
report (✓ within its limit, ✗ outside, · where the report gives no limit),
counts the cells within limits and sums the excess ``Σ max(0, |error| /
limit − 1)`` over the cells with a limit (0 = the report reproduced; the
variant with the smallest excess is the default).  A second table repeats the chosen
variant under the three readings of "noise 0 to 0.25": ``0.25·rand`` per
sample (MATLAB's ``0.25*rand(size(t))``, uniform in [0, 0.25]), Gaussian
σ = 0.25, and Gaussian with σ drawn uniformly in [0, 0.25] per window.
Edges come from ``postproc.tach.find_edges`` on a synthetic raw tach.  The
tables are the ones in docs/thesis-method.md.

Run:  .venv/bin/python benchmarks/bench_thesis_variants.py [--quick]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from postproc import synth
from postproc.sync import THESIS_VARIANT, THESIS_VARIANTS, sync_response
from postproc.tach import TachSettings, find_edges

FS = 100_000.0
FREQS = (81.0, 101.0, 151.0, 204.0, 300.0, 500.0, 1000.0)
TEST1_AMPS = tuple(round(0.2 * k, 1) for k in range(1, 10))        # 0.2 … 1.8
TEST2_PHASES = tuple(-5.0 - 35.0 * k for k in range(11))           # −5° … −355°
NOISES = ("0.25·rand", "gauss σ=0.25", "gauss σ∈[0,0.25]")


def report_limits(f_hz: float) -> tuple[float | None, float | None]:
    """(amplitude %, phase °) limits the thesis reported at ``f_hz`` (None: no claim)."""
    amp = 1.0 if f_hz > 200.0 else 5.0 if f_hz > 100.0 else None
    return amp, 3.0 if f_hz > 80.0 else None


def noise(kind: str, n: int, rng: np.random.Generator) -> np.ndarray:
    """One reading of the thesis's "noise 0 to 0.25 (random)"."""
    if kind == "0.25·rand":
        return 0.25 * rng.random(n)
    if kind == "gauss σ=0.25":
        return 0.25 * rng.standard_normal(n)
    return rng.uniform(0.0, 0.25) * rng.standard_normal(n)


def cases(f_hz: float, kind: str, amps=TEST1_AMPS, phases=TEST2_PHASES):
    """(test, true 1X phasor, x, edges) of every window at ``f_hz``."""
    out = []
    specs = [(1, a, -90.0) for a in amps] + [(2, 1.0, p) for p in phases]
    for j, (test, a, p) in enumerate(specs):
        seed = 10_000 * test + 100 * j + int(f_hz)
        snap = synth.snapshot(f_hz, synth.thesis_mix(a, p), seed=seed)
        x = snap.x + noise(kind, snap.x.size, np.random.default_rng(seed + 1))
        out.append((test, snap.phasors[1.0], x, find_edges(snap.tach_v, FS, TachSettings())))
    return out


def errors(windows, variant: str) -> tuple[float, float, float]:
    """Mean amplitude error of Test 1 (%), 2σ phase error of Test 2 and of Test 1 (°)."""
    amp, ph1, ph2 = [], [], []
    for test, truth, x, edges in windows:
        p = sync_response(x, FS, edges, orders=(1,), method="thesis",
                          thesis_variant=variant).phasors[1]   # type: ignore[arg-type]
        dphi = (math.degrees(p.phase_rad - np.angle(truth)) + 180.0) % 360.0 - 180.0
        if test == 1:
            amp.append(100.0 * (p.amp - abs(truth)) / abs(truth))
            ph1.append(dphi)
        else:
            ph2.append(dphi)
    two_sigma = lambda v: 2.0 * float(np.sqrt(np.mean(np.square(v))))  # noqa: E731
    return float(np.mean(amp)), two_sigma(ph2), two_sigma(ph1)


def mark(value: float, limit: float | None) -> str:
    return "·" if limit is None else "✓" if abs(value) < limit else "✗"


def table(rows: dict[str, dict[float, tuple[float, float, float]]], freqs, label: str) -> str:
    head = (f"| {label} | " + " | ".join(f"{f:g} Hz" for f in freqs)
            + " | within report | excess |")
    lines = [head, "|---" * (len(freqs) + 3) + "|"]
    for name, by_f in rows.items():
        cells, ok, total, excess = [], 0, 0, 0.0
        for f in freqs:
            a, p2, _ = by_f[f]
            la, lp = report_limits(f)
            for v, lim in ((a, la), (p2, lp)):
                if lim is not None:
                    total += 1
                    ok += abs(v) < lim
                    excess += max(0.0, abs(v) / lim - 1.0)
            cells.append(f"{a:+.1f} % {mark(a, la)} / {p2:.1f}° {mark(p2, lp)}")
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {ok}/{total} | {excess:.2f} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="3 frequencies, fewer windows")
    args = ap.parse_args()
    freqs = (101.0, 151.0, 204.0) if args.quick else FREQS
    amps = TEST1_AMPS[::2] if args.quick else TEST1_AMPS
    phases = TEST2_PHASES[::2] if args.quick else TEST2_PHASES
    t0 = time.perf_counter()
    windows = {f: cases(f, NOISES[0], amps, phases) for f in freqs}
    rows = {name + (" (default)" if name == THESIS_VARIANT else ""):
            {f: errors(windows[f], name) for f in freqs} for name in THESIS_VARIANTS}
    print(f"thesis report: amplitude < 5 % above 100 Hz, < 1 % above 200 Hz; phase < 3° (2σ) "
          f"above 80 Hz.  Cells: Test 1 mean amplitude error / Test 2 2σ phase error; noise "
          f"{NOISES[0]}; {len(amps)} + {len(phases)} windows per frequency\n")
    print(table(rows, freqs, "variant"))
    print("\nTest 1 2σ phase error (°), same windows:")
    print("| variant | " + " | ".join(f"{f:g} Hz" for f in freqs) + " |")
    print("|---" * (len(freqs) + 1) + "|")
    for name, by_f in rows.items():
        print(f"| {name} | " + " | ".join(f"{by_f[f][2]:.1f}" for f in freqs) + " |")
    by_noise = {}
    for kind in NOISES:
        w = windows if kind == NOISES[0] else {f: cases(f, kind, amps, phases) for f in freqs}
        by_noise[kind] = {f: errors(w[f], THESIS_VARIANT) for f in freqs}
    print(f"\nvariant {THESIS_VARIANT!r} under the readings of \"noise 0 to 0.25\":\n")
    print(table(by_noise, freqs, "noise"))
    print(f"\n({time.perf_counter() - t0:.1f} s)")


if __name__ == "__main__":
    main()
