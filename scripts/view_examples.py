"""Render the example full-spectrum and orbit views into ``docs/images/`` from the simulated rig.

The default coast-down scenario (120 krpm, τ = 50 s, forward whirl at 0.42X
between 45 and 90 krpm, critical speed ~20 krpm) is read window by window
(0.2 s every ``--step`` seconds); speed and phasors come from the real
analysis (:func:`postproc.tach.estimate_speed`, :func:`postproc.sync.sync_response`).

::

    .venv/bin/python scripts/view_examples.py [--out docs/images] [--step 1.0]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hardware_mock import SimulatedRig  # noqa: E402
from postproc.fullspectrum import full_spectrum  # noqa: E402
from postproc.sync import sync_response  # noqa: E402
from postproc.tach import TachSettings, estimate_speed  # noqa: E402

FS = 100_000.0
N = 20_000
PAIRS = {"Front": (0, 1), "Rear": (2, 3)}


def coastdown_windows(step_s: float, t0_s: float = 13.5, t1_s: float = 160.0) -> dict:
    """Per-window time, speed, full spectra, displacements and 1X/2X phasors of the coast-down."""
    rig = SimulatedRig("coastdown", sample_rate_hz=FS, seed=0)
    out: dict = {"time_s": [], "speed_hz": [], "spec": {p: [] for p in PAIRS},
                 "phasors": {p: [] for p in PAIRS}, "xy": {p: [] for p in PAIRS},
                 "edges_s": [], "dc": {p: [] for p in PAIRS}}
    for t in np.arange(t0_s, t1_s, step_s):
        i0 = int(round(t * FS))
        block = rig.read(i0, N)
        est = estimate_speed(block[4], FS, TachSettings())
        out["time_s"].append(t + 0.5 * N / FS)
        out["speed_hz"].append(est.speed_hz)
        out["edges_s"].append(est.edges.times_s)
        for plane, (ix, iy) in PAIRS.items():
            x = rig.channels[ix].to_displacement_m(block[ix])
            y = rig.channels[iy].to_displacement_m(block[iy])
            out["spec"][plane].append(full_spectrum(x, y, FS))
            out["dc"][plane].append((float(x.mean()), float(y.mean())))
            out["xy"][plane].append((x, y))
            rx = sync_response(x, FS, est.edges, orders=(1, 2))
            ry = sync_response(y, FS, est.edges, orders=(1, 2))
            out["phasors"][plane].append(
                ({o: rx.phasors[o].complex for o in (1.0, 2.0)},
                 {o: ry.phasors[o].complex for o in (1.0, 2.0)}))
    out["time_s"] = np.array(out["time_s"])
    out["speed_hz"] = np.array(out["speed_hz"])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "images"))
    ap.add_argument("--step", type=float, default=1.0, help="seconds between windows")
    ap.add_argument("--dpi", type=int, default=80)
    args = ap.parse_args()
    from postproc.fullspectrum_plots import full_cascade_figure, full_waterfall_figure

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    w = coastdown_windows(args.step)
    for plane in ("Front",):
        spec = w["spec"][plane]
        amp = np.stack([s.amp for s in spec])
        fig = full_cascade_figure(spec[0].freq_hz, amp, w["speed_hz"], plane=plane)
        fig.savefig(out / f"fullspectrum_cascade_{plane}.png", dpi=args.dpi)
        fig = full_waterfall_figure(spec[0].freq_hz, amp, w["time_s"], w["speed_hz"], plane=plane)
        fig.savefig(out / f"fullspectrum_waterfall_{plane}.png", dpi=args.dpi)
    render_orbits(w, out, dpi=args.dpi)


def render_orbits(w: dict, out: Path, *, dpi: int = 80, clearance_m: float = 25e-6) -> None:
    """Orbit views of the coast-down windows ``w`` (the simulated rig has no clearance in
    its metadata: ``clearance_m`` is assumed, 25 µm radial)."""
    from postproc.orbit_views import (
        centerline_clearance_figure,
        nx_orbit_figure,
        orbit_gallery_figure,
        polar_speed_figure,
    )
    from postproc.phase import compensate_phase_deg

    speed = w["speed_hz"]
    plane = "Front"
    j = int(np.argmin(np.abs(speed * 0.06 - 70.0)))
    px, py = w["phasors"][plane][j]
    x, y = w["xy"][plane][j]
    fig = nx_orbit_figure(px, py, float(speed[j]), x=x, y=y, fs=FS, edges_s=w["edges_s"][j],
                          plane=plane)
    fig.savefig(out / "orbit_nx_Front.png", dpi=dpi)
    picks = [int(np.argmin(np.abs(speed * 0.06 - k))) for k in np.linspace(110, 10, 12)]
    fig = orbit_gallery_figure(speed[picks], [w["phasors"][plane][i][0] for i in picks],
                               [w["phasors"][plane][i][1] for i in picks], plane=plane)
    fig.savefig(out / "orbit_gallery_Front.png", dpi=dpi)
    dc = np.array(w["dc"][plane])
    fig = centerline_clearance_figure(dc[:, 0], dc[:, 1], speed, clearance_m, plane=plane)
    fig.savefig(out / "centerline_clearance_Front.png", dpi=dpi)
    ph = {}
    for role, k, zeta in (("FH", 0, 180.0), ("FV", 1, 90.0)):
        p = np.array([w["phasors"][plane][i][k][1.0] for i in range(speed.size)])
        comp = np.deg2rad(compensate_phase_deg(np.degrees(np.angle(p)), zeta))
        ph[role] = np.abs(p) * np.exp(1j * comp)
    fig = polar_speed_figure(speed, ph, styles={"FV": "--"},
                             colours={"FH": "#1f5fbf", "FV": "#1f5fbf"},
                             title="Front 1X, phase vs imbalance: µm 0-pk, lag clockwise "
                                   "(labels: krpm)")
    fig.savefig(out / "polar_speed_Front.png", dpi=dpi)


if __name__ == "__main__":
    main()
