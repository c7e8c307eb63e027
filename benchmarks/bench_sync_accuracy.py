"""Accuracy study of the synchronous estimators, scored on the production path.

Reproduces the thesis's study (docs/postproc-process.md, "Accuracy of the
estimators") -- 100 kHz, 0.2 s windows, the 0.5X…4X mix of Tests 1 and 2 --
for the thesis band-pass method and the default least-squares estimator,
sweeping the synchronous frequency from 20 Hz to 2 kHz (1.2–120 krpm), at
constant speed and during a coast-down with a 40 s time constant.  Every
window gets Gaussian noise σ = 0.1 × its 1X amplitude; the tach is a
synthetic raw tach with band-limited edges (10 µs Gaussian smoothing, 2 mV
noise).  Each window goes through :func:`postproc.window.analyse_window` --
what ``postproc process`` and the live view run: the tach processing, the
float32 probe block, the fit -- with ``min_revs=2`` (the estimator's own
minimum; the batch default of 4 would leave 20 Hz windows unestimated).

Per frequency, 10 windows: Test 1 (1X amplitude 0.2, 0.6, 1.0, 1.4, 1.8 at
−90°) and Test 2 (1X amplitude 1 at −5°, −95°, −185°, −275°, −355°).  The
script prints per-frequency worst and RMS errors of both methods, the
default's worst case over the sweep against the issue's limits -- both with
the thesis's statistics per frequency (mean |amplitude error|, 2σ phase
error) and as the single worst window of all 310 (which at this noise level
is set by the Cramér–Rao bound: σ = 0.1 %, 0.057°) --, the
per-frequency ratio thesis/default and the thesis method's RMS error over
the Cramér–Rao bound (where it is below 10, no unbiased estimator can be 10×
better than the thesis method), the per-snapshot cost (4 probes) as a
ratio to the snapshot's duration, and draws the errors into ``--out`` (a file
in the temporary folder unless given; the tracked ``docs/images`` figure is
only rewritten when asked for explicitly).

Run:  .venv/bin/python benchmarks/bench_sync_accuracy.py [--quick] [--out PNG]
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from postproc import synth
from postproc.model import ChannelInfo
from postproc.results import ProcessOptions
from postproc.tach import TachSettings, estimate_speed
from postproc.window import analyse_window

FS = 100_000.0
N = 20_000
TAU_COAST_S = 40.0
TEST1_AMPS = (0.2, 0.6, 1.0, 1.4, 1.8)
TEST2_PHASES = (-5.0, -95.0, -185.0, -275.0, -355.0)
LIMITS = {"constant": (0.3, 0.2), "coastdown": (0.5, 0.5)}
"""Targets of the default estimator's worst window, (amp %, phase deg)."""


@dataclass
class Errors:
    """Errors of one method at one frequency over its windows."""

    amp_pct: np.ndarray
    phase_deg: np.ndarray

    @property
    def amp_max(self) -> float:
        return float(np.max(np.abs(self.amp_pct)))

    @property
    def phase_max(self) -> float:
        return float(np.max(np.abs(self.phase_deg)))

    @property
    def amp_rms(self) -> float:
        return float(np.sqrt(np.mean(self.amp_pct**2)))

    @property
    def phase_rms(self) -> float:
        return float(np.sqrt(np.mean(self.phase_deg**2)))

    @property
    def amp_mean_abs(self) -> float:
        """The thesis's amplitude statistic: mean |error| over the windows."""
        return float(np.mean(np.abs(self.amp_pct)))

    @property
    def phase_2rms(self) -> float:
        """The thesis's phase statistic, 2σ (here 2·RMS, bias included)."""
        return 2.0 * self.phase_rms


def _cases() -> list[tuple[float, float]]:
    return [(a, -90.0) for a in TEST1_AMPS] + [(1.0, p) for p in TEST2_PHASES]


PROBES = tuple(ChannelInfo(r, r, raw_units="m") for r in ("FH", "FV", "RH", "RV"))
TACH = ChannelInfo("TACH", "tach")
OPTIONS = {m: ProcessOptions(method=m, orders=(1.0, 2.0), min_revs=2, tach=TachSettings(),
                             figures=False) for m in ("default", "thesis")}


def _one(f_hz: float, tau_s: float, amp: float, phase_deg: float, seed: int, noise: bool
         ) -> dict[str, tuple[float, float]]:
    snap = synth.snapshot(f_hz, synth.thesis_mix(amp, phase_deg), tau_s=tau_s,
                          noise=0.1 * amp if noise else 0.0, seed=seed,
                          tach_noise_v=0.002 if noise else 0.0)
    # one probe channel in metres (the signal's units) and the raw tach, as stored
    block = np.vstack([snap.x, snap.tach_v]).astype(np.float32)
    truth = snap.phasors[1.0]
    out = {}
    for method, opts in OPTIONS.items():
        p = analyse_window(block, (PROBES[0], TACH), FS, opts).channels["FH"].phasors[1.0]
        amp_err = 100.0 * (abs(p) - abs(truth)) / abs(truth)
        ph_err = (math.degrees(np.angle(p) - np.angle(truth)) + 180.0) % 360.0 - 180.0
        out[method] = (amp_err, ph_err)
    return out


def sweep(freqs: np.ndarray, tau_s: float, *, noise: bool = True, seed0: int = 0
          ) -> dict[str, list[Errors]]:
    """Errors of both methods at every frequency."""
    res: dict[str, list[Errors]] = {"default": [], "thesis": []}
    for i, f in enumerate(freqs):
        rows = [_one(float(f), tau_s, a, p, seed0 + 1000 * i + j, noise)
                for j, (a, p) in enumerate(_cases())]
        for m in res:
            res[m].append(Errors(np.array([r[m][0] for r in rows]),
                                 np.array([r[m][1] for r in rows])))
    return res


def snapshot_cost(repeats: int = 30) -> dict[str, float]:
    """Per-snapshot cost (ms) of analyse_window on 4 probes + tach (1X/2X), each method, at 1 kHz.

    CPU time of this process (the machine is shared, so wall time is noisy;
    the code is single-threaded) and the median wall time.
    """
    snaps = [synth.snapshot(1000.0, synth.thesis_mix(1.0, -30.0 * i), tau_s=TAU_COAST_S,
                            noise=0.1, seed=i) for i in range(4)]
    tach_v = snaps[0].tach_v
    block = np.vstack([*(s.x for s in snaps), tach_v]).astype(np.float32)
    out = {}
    for method in ("default", "thesis"):
        def run(method: str = method) -> None:
            analyse_window(block, (*PROBES, TACH), FS, OPTIONS[method])

        run()  # compile / warm up
        times = []
        c0 = time.process_time()
        for _ in range(repeats):
            t0 = time.perf_counter()
            run()
            times.append(time.perf_counter() - t0)
        out[method + "_cpu"] = 1e3 * (time.process_time() - c0) / repeats
        out[method] = 1e3 * float(np.median(times))
    c0 = time.process_time()
    for _ in range(repeats):
        estimate_speed(tach_v, FS, TachSettings())
    out["tach_cpu"] = 1e3 * (time.process_time() - c0) / repeats
    return out


def plot(freqs: np.ndarray, results: dict[str, dict[str, list[Errors]]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(9.0, 8.0), sharex=True, constrained_layout=True)
    styles = {
        ("thesis", "constant"): dict(color="tab:red", ls="-", marker="o", ms=3),
        ("thesis", "coastdown"): dict(color="tab:orange", ls="--", marker="s", ms=3),
        ("default", "constant"): dict(color="tab:blue", ls="-", marker="o", ms=3),
        ("default", "coastdown"): dict(color="tab:cyan", ls="--", marker="s", ms=3),
    }
    names = {"thesis": "thesis band-pass", "default": "default least squares"}
    for profile, res in results.items():
        for method, errs in res.items():
            label = f"{names[method]}, {'constant speed' if profile == 'constant' else 'coast-down τ=40 s'}"
            st = styles[(method, profile)]
            axes[0].plot(freqs, [e.amp_max for e in errs], label=label, **st)
            axes[1].plot(freqs, [e.phase_max for e in errs], label=label, **st)
    crb = (100 * 0.1 * math.sqrt(2 / N), math.degrees(0.1 * math.sqrt(2 / N)))
    for ax, k, unit in ((axes[0], 0, "%"), (axes[1], 1, "°")):
        ax.axhline(LIMITS["constant"][k], color="k", lw=1.0, ls=":")
        ax.axhline(LIMITS["coastdown"][k], color="0.4", lw=1.0, ls="-.")
        ax.axhline(crb[k], color="tab:green", lw=1.0, ls="--")
        for y, text, color in (
            (LIMITS["constant"][k], f"limit, constant speed ({LIMITS['constant'][k]:g} {unit})", "k"),
            (LIMITS["coastdown"][k], f"limit, coast-down ({LIMITS['coastdown'][k]:g} {unit})", "0.3"),
            (crb[k], f"noise limit: 1σ Cramér–Rao bound ({crb[k]:.3f} {unit})", "tab:green"),
        ):
            ax.text(1250, y * 1.04, text, fontsize=7.5, va="bottom", ha="right", color=color)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("1X amplitude error, worst of 10 windows (%)")
    axes[1].set_ylabel("1X phase error, worst of 10 windows (°)")
    axes[1].set_xlabel("synchronous frequency (Hz)")
    axes[0].set_title("Synchronous estimators on the thesis test mix (0.5X…4X, noise σ = 0.1·A₁ₓ, "
                      "100 kHz, 0.2 s)", fontsize=10)
    axes[0].legend(fontsize=8, loc="upper right")
    top = axes[0].secondary_xaxis("top", functions=(lambda f: f * 0.06, lambda k: k / 0.06))
    top.set_xlabel("speed (krpm)")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="9 frequencies instead of 31")
    ap.add_argument("--out", type=Path, default=Path(tempfile.gettempdir()) / "sync_accuracy.png",
                    help="figure of the errors (default: %(default)s)")
    args = ap.parse_args(argv)
    freqs = np.geomspace(20.0, 2000.0, 9 if args.quick else 31)
    t0 = time.perf_counter()
    results = {"constant": sweep(freqs, math.inf, seed0=0),
               "coastdown": sweep(freqs, TAU_COAST_S, seed0=500_000)}
    floor = {"constant": sweep(freqs, math.inf, noise=False, seed0=900_000),
             "coastdown": sweep(freqs, TAU_COAST_S, noise=False, seed0=950_000)}
    elapsed = time.perf_counter() - t0

    ok = True
    for profile, res in results.items():
        d, th = res["default"], res["thesis"]
        title = "constant speed" if profile == "constant" else f"coast-down, τ = {TAU_COAST_S:g} s"
        print(f"\n=== {title}")
        print("  f_Hz   krpm | default max |amp| %  |ph| deg | thesis max |amp| %  |ph| deg "
              "| thesis mean|amp| % | ratio thesis/default (RMS) amp  phase")
        for i, f in enumerate(freqs):
            ra = th[i].amp_rms / d[i].amp_rms
            rp = th[i].phase_rms / d[i].phase_rms
            print(f"{f:7.1f} {f * 0.06:6.1f} | {d[i].amp_max:19.3f} {d[i].phase_max:8.3f} |"
                  f" {th[i].amp_max:18.2f} {th[i].phase_max:8.2f} | {np.mean(np.abs(th[i].amp_pct)):18.2f} |"
                  f" {ra:31.1f} {rp:6.1f}")
        lim_a, lim_p = LIMITS[profile]
        fl = floor[profile]["default"]
        # (a) the thesis's statistics per frequency (mean |amplitude error|,
        # 2σ phase error over the windows at that frequency), worst over the sweep
        stat_a = [e.amp_mean_abs for e in d]
        stat_p = [e.phase_2rms for e in d]
        sa, sp = max(stat_a), max(stat_p)
        print(f"  default, thesis statistics (per frequency: mean |amp err|, 2σ phase), worst over "
              f"the sweep: amplitude {sa:.3f} % (at {freqs[int(np.argmax(stat_a))]:.0f} Hz; limit "
              f"{lim_a:g} %) {'PASS' if sa <= lim_a else 'FAIL'}; phase {sp:.3f} deg (at "
              f"{freqs[int(np.argmax(stat_p))]:.0f} Hz; limit {lim_p:g} deg) "
              f"{'PASS' if sp <= lim_p else 'FAIL'}")
        # (b) the single worst window of all
        amp_worst = max(e.amp_max for e in d)
        ph_worst = max(e.phase_max for e in d)
        fa = freqs[int(np.argmax([e.amp_max for e in d]))]
        fp = freqs[int(np.argmax([e.phase_max for e in d]))]
        n_win = len(freqs) * len(_cases())
        print(f"  default, single worst of {n_win} windows: amplitude {amp_worst:.3f} % (at {fa:.0f} Hz; "
              f"limit {lim_a:g} %) {'PASS' if amp_worst <= lim_a else 'FAIL'}; "
              f"phase {ph_worst:.3f} deg (at {fp:.0f} Hz; limit {lim_p:g} deg) "
              f"{'PASS' if ph_worst <= lim_p else 'FAIL'}")
        all_a = np.concatenate([e.amp_pct for e in d])
        all_p = np.concatenate([e.phase_deg for e in d])
        print(f"  default error spread over all windows: amplitude std {all_a.std():.3f} %, mean "
              f"{all_a.mean():+.3f} %; phase std {all_p.std():.3f} deg, mean {all_p.mean():+.3f} deg")
        ratio_a = min(th[i].amp_rms / d[i].amp_rms for i in range(len(freqs)))
        ratio_p = min(th[i].phase_rms / d[i].phase_rms for i in range(len(freqs)))
        print(f"  default noise-free floor: amplitude {max(e.amp_max for e in fl):.2e} %, "
              f"phase {max(e.phase_max for e in fl):.2e} deg (method error without noise)")
        crb_a = 100 * 0.1 * math.sqrt(2 / N)
        print(f"  noise limit (Cramér-Rao, σ=0.1·A, N={N}): 1σ = {crb_a:.3f} % amplitude, "
              f"{math.degrees(crb_a / 100):.3f} deg phase; the expected worst of {n_win} windows is "
              f"~{math.sqrt(2 * math.log(n_win)):.1f}σ")
        print(f"  smallest per-frequency ratio thesis/default (RMS over windows): amplitude "
              f"{ratio_a:.1f}x, phase {ratio_p:.1f}x (target >= 10x) "
              f"{'PASS' if min(ratio_a, ratio_p) >= 10 else 'FAIL'}")
        below = [f"{f:.0f}" for i, f in enumerate(freqs)
                 if min(th[i].amp_rms / d[i].amp_rms, th[i].phase_rms / d[i].phase_rms) < 10]
        if below:
            print(f"    ratio < 10x at {', '.join(below)} Hz")
        # why the 10x cannot hold at every frequency: an unbiased estimator's RMS error
        # is at least the Cramér–Rao bound, so "10x better than the thesis method" needs
        # the thesis method's RMS error to be at least 10x that bound
        crb_amp = 100 * 0.1 * math.sqrt(2 / N)
        crb_ph = math.degrees(0.1 * math.sqrt(2 / N))
        head_a = [th[i].amp_rms / crb_amp for i in range(len(freqs))]
        head_p = [th[i].phase_rms / crb_ph for i in range(len(freqs))]
        no_room = [f"{f:.0f}" for f, a, q in zip(freqs, head_a, head_p, strict=True) if min(a, q) < 10]
        print(f"  thesis method's RMS error / Cramér–Rao bound: amplitude min {min(head_a):.1f}x (at "
              f"{freqs[int(np.argmin(head_a))]:.0f} Hz), phase min {min(head_p):.1f}x (at "
              f"{freqs[int(np.argmin(head_p))]:.0f} Hz)")
        if no_room:
            print(f"    below 10x at {', '.join(no_room)} Hz: there no unbiased estimator can be "
                  "10x better than the thesis method (an RMS error cannot go below the bound)")
        ft = floor[profile]["thesis"]
        nr_a = min(ft[i].amp_rms / max(fl[i].amp_rms, 1e-12) for i in range(len(freqs)))
        nr_p = min(ft[i].phase_rms / max(fl[i].phase_rms, 1e-12) for i in range(len(freqs)))
        print(f"  without noise (method error only) the smallest ratio is amplitude {nr_a:.0f}x, "
              f"phase {nr_p:.0f}x")
        thm = [float(np.mean(np.abs(e.amp_pct))) for e in th]
        above = [f for f, a in zip(freqs, thm, strict=True) if a >= 5.0]
        print(f"  thesis method: mean amplitude error >= 5 % up to {max(above) if above else 0:.0f} Hz"
              f" (thesis: 100 Hz); max phase error above 100 Hz "
              f"{max(e.phase_max for f, e in zip(freqs, th, strict=True) if f > 100):.2f} deg")
        ok &= sa <= lim_a and sp <= lim_p

    cost = snapshot_cost()
    snap_ms = 1e3 * N / FS
    print("\nper-snapshot cost (analyse_window on a 0.2 s window of 4 probes and the tach: speed, "
          "1X/2X, spectra, sub-sync peaks; 1 kHz coast-down):")
    print(f"  tach (estimate_speed) alone: {cost['tach_cpu']:.2f} ms CPU")
    for m in ("default", "thesis"):
        print(f"  {m:8s} {cost[m + '_cpu']:6.2f} ms CPU ({cost[m]:6.2f} ms wall, median) = "
              f"{snap_ms / cost[m + '_cpu']:.0f}x faster than real time (CPU)")
    print(f"  default/thesis cost ratio (CPU): {cost['default_cpu'] / cost['thesis_cpu']:.2f}")
    plot(freqs, results, args.out)
    print(f"\nplot: {args.out}   (sweep took {elapsed:.1f} s)")
    return 0 if ok else 1   # exit status: the thesis statistics against the limits


if __name__ == "__main__":
    raise SystemExit(main())
