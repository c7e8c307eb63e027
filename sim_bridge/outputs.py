"""Files written by ``rigsim run``: arrays, CSV tables, summary and a figure.

Orbits are shown in the RIG frame (X_rig = ỹ horizontal, Y_rig = −x̃ up) so the
figure reads like the rig's probe orbit; the CSV keeps the model frame
(x̃ down, ỹ horizontal) of :class:`~sim_bridge.orbit.SpeedRun`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from sim_bridge.dynamics import pad_grid
from sim_bridge.orbit import RampRun, SpeedRun
from sim_bridge.params import SimParams

__all__ = ["phasor_1x", "plot_ramp", "plot_run", "ramp_1x", "write_ramp", "write_run"]


def phasor_1x(run: SpeedRun) -> tuple[complex, complex]:
    """1X phasors of rotor x̃, ỹ (m) relative to the imbalance angle ω t."""
    if run.t_s.size == 0:
        return complex("nan"), complex("nan")
    w = 2.0 * math.pi * run.speed_rpm / 60.0
    e = np.exp(-1j * w * run.t_s)
    return complex(2.0 * np.mean(run.rotor_x_m * e)), complex(2.0 * np.mean(run.rotor_y_m * e))


def _summary(run: SpeedRun) -> dict:
    X, Y = phasor_1x(run)
    ok = run.t_s.size > 0
    return {
        "speed_rpm": run.speed_rpm, "status": run.status, "message": run.message,
        "bearing_number": run.bearing_number, "samples_per_rev": run.samples_per_rev,
        "revs_done": run.revs_done, "growth_um": run.growth_m * 1e6,
        "min_film_um": run.min_film_m * 1e6,
        "static_rotor_x_um": run.static_rotor_m[0] * 1e6,
        "static_rotor_y_um": run.static_rotor_m[1] * 1e6,
        "amp_1x_x_um": abs(X) * 1e6 if ok else None,
        "amp_1x_y_um": abs(Y) * 1e6 if ok else None,
        "phase_1x_x_deg": math.degrees(np.angle(X)) if ok else None,
        "phase_1x_y_deg": math.degrees(np.angle(Y)) if ok else None,
        "newton_per_step": run.newton_per_step,
    }


def write_run(run: SpeedRun, params: SimParams, out: Path) -> list[Path]:
    """Write run.npz, orbit.csv, film_midplane.csv, summary.json and orbit.png to ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    theta, zeta, *_ = pad_grid(params)
    files = []
    npz = out / "run.npz"
    np.savez_compressed(npz, t_s=run.t_s, rotor_x_m=run.rotor_x_m, rotor_y_m=run.rotor_y_m,
                        shell_x_m=run.shell_x_m, shell_y_m=run.shell_y_m,
                        pad_tilt_rad=run.pad_tilt_rad, pad_defl_m=run.pad_defl_m,
                        min_film_history_m=run.min_film_history_m, pressure=run.pressure,
                        film_m=run.film_m, theta_rad=theta, zeta=zeta)
    files.append(npz)
    csv = out / "orbit.csv"
    npad = run.pad_tilt_rad.shape[0]
    cols = [run.t_s, run.rotor_x_m * 1e6, run.rotor_y_m * 1e6, run.shell_x_m * 1e6,
            run.shell_y_m * 1e6, *(run.pad_tilt_rad * 1e6), *(run.pad_defl_m * 1e6),
            run.min_film_history_m * 1e6]
    head = (["t_s", "rotor_x_um", "rotor_y_um", "shell_x_um", "shell_y_um"]
            + [f"pad{p + 1}_tilt_urad" for p in range(npad)]
            + [f"pad{p + 1}_defl_um" for p in range(npad)] + ["min_film_um"])
    np.savetxt(csv, np.column_stack(cols) if run.t_s.size else np.zeros((0, len(head))),
               delimiter=",", header=",".join(head), comments="", fmt="%.9g")
    files.append(csv)
    film = out / "film_midplane.csv"
    rows = []
    for p in range(npad):
        for i in range(theta.shape[1]):
            rows.append((p + 1, math.degrees(theta[p, i]), run.pressure[p, i, 0],
                         run.film_m[p, i, 0] * 1e6))
    np.savetxt(film, np.array(rows), delimiter=",", comments="",
               header="pad,theta_deg,p_over_pa,film_um", fmt=["%d", "%.6g", "%.9g", "%.9g"])
    files.append(film)
    summ = out / "summary.json"
    summ.write_text(json.dumps(_summary(run), indent=2) + "\n")
    files.append(summ)
    png = out / "orbit.png"
    plot_run(run, params, png)
    files.append(png)
    return files


def plot_run(run: SpeedRun, params: SimParams, path: Path) -> None:
    """Orbit (rig frame), pad motion and mid-plane pressure of one run, to PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    theta, *_ = pad_grid(params)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8), constrained_layout=True)
    ax = axes[0]
    c_um = params.bearing.clearance * 1e6
    csb = (params.bearing.clearance - params.bearing.preload) * 1e6
    t = np.linspace(0, 2 * np.pi, 200)
    ax.plot(csb * np.cos(t), csb * np.sin(t), color="0.6", lw=1, ls="--",
            label=f"set-bore clearance C - rp = {csb:.1f} µm")
    if run.t_s.size:
        ax.plot(run.rotor_y_m * 1e6, -run.rotor_x_m * 1e6, lw=1.2, label="rotor orbit (kept revs)")
    ax.plot(run.static_rotor_m[1] * 1e6, -run.static_rotor_m[0] * 1e6, "k+", ms=10,
            label="static equilibrium")
    lim = max(csb, c_um * 0.6) * 1.1
    ax.set(xlim=(-lim, lim), ylim=(-lim, lim), aspect="equal", xlabel="X rig (horizontal) [µm]",
           ylabel="Y rig (vertical, up) [µm]",
           title=f"{run.speed_rpm / 1e3:.1f} krpm — {run.status}")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    ax = axes[1]
    if run.t_s.size:
        rev = (run.t_s - run.t_s[0]) * run.speed_rpm / 60.0
        for p in range(run.pad_tilt_rad.shape[0]):
            ax.plot(rev, run.pad_tilt_rad[p] * params.rotor.radius * 1e6, label=f"pad {p + 1} R·φ")
        for p in range(run.pad_defl_m.shape[0]):
            ax.plot(rev, run.pad_defl_m[p] * 1e6, ls="--", label=f"pad {p + 1} δ")
    ax.set(xlabel="revolutions (kept)", ylabel="pad tilt R·φ and deflection δ [µm]",
           title="pad motion")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    ax = axes[2]
    for p in range(run.pressure.shape[0]):
        ax.plot(np.degrees(theta[p]), run.pressure[p, :, 0], marker=".",
                label=f"pad {p + 1}, min h {run.film_m[p].min() * 1e6:.1f} µm")
    ax.axhline(1.0, color="0.6", lw=1)
    ax.set(xlabel="θ from +x̃ (down) toward +ỹ [deg]", ylabel="p / pa at the mid-plane",
           title="final pressure on the pads")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def ramp_1x(ramp: RampRun) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-revolution 1X phasors of x̃, ỹ (m) against the imbalance angle.

    Returns (speed_rpm, X, Y), one entry per constant-speed revolution.
    """
    if ramp.t_s.size == 0:
        z = np.zeros(0)
        return z, z.astype(complex), z.astype(complex)
    edges = np.flatnonzero(np.diff(ramp.speed_rpm) != 0.0) + 1
    bounds = np.concatenate([[0], edges, [ramp.t_s.size]])
    sp, xs, ys = [], [], []
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        e = np.exp(-1j * ramp.angle_rad[a:b])
        sp.append(ramp.speed_rpm[a])
        xs.append(2.0 * np.mean(ramp.rotor_x_m[a:b] * e))
        ys.append(2.0 * np.mean(ramp.rotor_y_m[a:b] * e))
    return np.asarray(sp), np.asarray(xs), np.asarray(ys)


def write_ramp(ramp: RampRun, out: Path) -> list[Path]:
    """Write ramp.npz, ramp_1x.csv (per revolution), summary.json and ramp.png."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    npz = out / "ramp.npz"
    np.savez_compressed(npz, t_s=ramp.t_s, speed_rpm=ramp.speed_rpm, angle_rad=ramp.angle_rad,
                        rotor_x_m=ramp.rotor_x_m, rotor_y_m=ramp.rotor_y_m,
                        shell_x_m=ramp.shell_x_m, shell_y_m=ramp.shell_y_m,
                        min_film_m=ramp.min_film_m)
    sp, X, Y = ramp_1x(ramp)
    csv = out / "ramp_1x.csv"
    np.savetxt(csv, np.column_stack([sp, np.abs(X) * 1e6, np.degrees(np.angle(X)),
                                     np.abs(Y) * 1e6, np.degrees(np.angle(Y))]),
               delimiter=",", comments="", fmt="%.9g",
               header="speed_rpm,amp_1x_x_um,phase_1x_x_deg,amp_1x_y_um,phase_1x_y_deg")
    summ = out / "summary.json"
    summ.write_text(json.dumps({"status": ramp.status, "message": ramp.message,
                                "samples": int(ramp.t_s.size),
                                "min_film_um": float(ramp.min_film_m.min() * 1e6)
                                if ramp.t_s.size else None}, indent=2) + "\n")
    png = out / "ramp.png"
    plot_ramp(ramp, png)
    return [npz, csv, summ, png]


def plot_ramp(ramp: RampRun, path: Path) -> None:
    """1X amplitude (rig frame) and minimum film against speed, to PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sp, X, Y = ramp_1x(ramp)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), constrained_layout=True)
    ax = axes[0]
    ax.plot(sp / 1e3, np.abs(Y) * 1e6, label="X rig (= ỹ), 1X")
    ax.plot(sp / 1e3, np.abs(X) * 1e6, label="Y rig (= −x̃), 1X")
    ax.set(xlabel="speed [krpm]", ylabel="1X amplitude, 0-pk [µm] (per-revolution DFT)",
           title=f"{ramp.message} — {ramp.status}")
    ax.legend()
    ax.grid(alpha=0.3)
    ax = axes[1]
    if ramp.t_s.size:
        edges = np.flatnonzero(np.diff(ramp.speed_rpm) != 0.0) + 1
        hmin = np.minimum.reduceat(ramp.min_film_m, np.concatenate([[0], edges]))
        ax.plot(sp / 1e3, hmin * 1e6)
    ax.set(xlabel="speed [krpm]", ylabel="minimum film thickness per revolution [µm]",
           title="minimum film")
    ax.grid(alpha=0.3)
    fig.savefig(path, dpi=110)
    plt.close(fig)
