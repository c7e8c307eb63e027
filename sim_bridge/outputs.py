"""Files written by ``rigsim run``: the recording, arrays, CSV tables, summary and figures.

Each run is also written as a rig recording (:mod:`sim_bridge.bridge`:
``recording.h5`` for one speed, ``ramp.h5`` for a run-up or coast-down) and
that recording is analysed by postproc's pipeline
(:func:`postproc.process.process_recording`), so the 1X numbers in
``summary.json`` and ``ramp_1x.csv`` and the ramp's Bode plot are what
``postproc process`` reports for a measured run: probes FH = +X_rig and
FV = +Y_rig, phase as measured from the tach edge and compensated for the tach
sensor angle (``phase_comp``: the phase against the imbalance).  The pipeline
is told ``min_revs=2``, the least its synchronous estimator takes: the
simulated signal is noise-free and periodic at each constant speed, so two
whole tach revolutions already give its exact 1X (a run needs at least three
kept revolutions to hold two between tach edges, and a ramp's snapshots are
two revolutions each).

Orbits are drawn in the RIG frame (X_rig = ỹ horizontal, Y_rig = −x̃ up) so the
figure reads like the rig's probe orbit; the CSV keeps the model frame
(x̃ down, ỹ horizontal) of :class:`~sim_bridge.orbit.SpeedRun`.  Figures use
matplotlib's object API (no pyplot state).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure

from sim_bridge.bridge import write_ramp_recording, write_recording
from sim_bridge.dynamics import pad_grid
from sim_bridge.orbit import RampRun, SpeedRun
from sim_bridge.params import SimParams

if TYPE_CHECKING:  # pragma: no cover - typing only
    from postproc.results import ProcessResult, WindowAnalysis

__all__ = ["analyse_recording", "plot_ramp_film", "plot_run", "write_ramp", "write_run"]

ONE_X_COLUMNS = ("speed_rpm", "amp_1x_fh_um", "phase_1x_fh_deg", "phase_comp_1x_fh_deg",
                 "amp_1x_fv_um", "phase_1x_fv_deg", "phase_comp_1x_fv_deg")
"""1X fields of a window as reported (``ramp_1x.csv`` columns, ``summary.json`` keys)."""


def analyse_recording(path: str | Path) -> ProcessResult:
    """A simulated recording through postproc's pipeline: 1X of every snapshot."""
    from postproc.process import process_recording
    from postproc.recording import open_recording
    from postproc.results import ProcessOptions

    options = ProcessOptions(orders=(1.0,), windows="snapshots", min_revs=2, figures=False)
    with open_recording(path) as rec:
        return process_recording(rec, None, options, source=str(path))


def _one_x(result: ProcessResult, window: WindowAnalysis | None) -> dict[str, float | None]:
    """The :data:`ONE_X_COLUMNS` of one window (``None`` where the pipeline found none)."""
    from postproc.phase import compensate_phase_deg

    out: dict[str, float | None] = dict.fromkeys(ONE_X_COLUMNS)
    if window is None:
        return out
    out["speed_rpm"] = _finite(window.speed_rpm)
    for role in ("FH", "FV"):
        tag = role.lower()
        ch = window.channels.get(role)
        p = ch.phasors.get(1.0, complex("nan")) if ch is not None else complex("nan")
        if not (math.isfinite(p.real) and math.isfinite(p.imag)):
            continue
        phase = math.degrees(math.atan2(p.imag, p.real))
        out[f"amp_1x_{tag}_um"] = abs(p) * 1e6
        out[f"phase_1x_{tag}_deg"] = phase
        out[f"phase_comp_1x_{tag}_deg"] = float(compensate_phase_deg(phase,
                                                                     result.zeta_deg[role]))
    return out


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _fresh(path: Path) -> Path:
    """``path`` with an earlier run's file there deleted: the recording writer never
    overwrites a file, and a new run's outputs replace the old ones."""
    path.unlink(missing_ok=True)
    return path


def _summary(run: SpeedRun, one_x: dict[str, float | None], note: str) -> dict[str, Any]:
    return {
        "speed_rpm": run.speed_rpm, "status": run.status, "message": run.message,
        "bearing_number": run.bearing_number, "samples_per_rev": run.samples_per_rev,
        "revs_done": run.revs_done, "growth_um": run.growth_m * 1e6,
        "min_film_um": run.min_film_m * 1e6,
        "static_rotor_x_um": run.static_rotor_m[0] * 1e6,
        "static_rotor_y_um": run.static_rotor_m[1] * 1e6,
        "newton_per_step": run.newton_per_step,
        **{k: v for k, v in one_x.items() if k != "speed_rpm"},
        "speed_1x_rpm": one_x["speed_rpm"],
        "note_1x": note,
    }


def write_run(run: SpeedRun, params: SimParams, out: Path) -> list[Path]:
    """Write recording.h5, run.npz, orbit.csv, film_midplane.csv, summary.json and orbit.png.

    The 1X in ``summary.json`` is postproc's, from ``recording.h5`` (``None``
    when the run kept no motion or the pipeline found no revolution).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    theta, zeta, *_ = pad_grid(params)
    files = []
    rec = write_recording([run], _fresh(out / "recording.h5"))
    files.append(rec)
    result = analyse_recording(rec)
    window = result.windows[0] if result.windows else None
    one_x = _one_x(result, window)
    if window is None:
        note = "no motion kept: nothing to analyse"
    else:  # why the 1X is missing, if it is (each reason once)
        note = "; ".join(dict.fromkeys(filter(None, [
            window.message, *(c.message for c in window.channels.values())])))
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
    summ.write_text(json.dumps(_summary(run, one_x, note), indent=2) + "\n")
    files.append(summ)
    png = out / "orbit.png"
    plot_run(run, params, png)
    files.append(png)
    return files


def plot_run(run: SpeedRun, params: SimParams, path: Path) -> None:
    """Orbit (rig frame), pad motion and mid-plane pressure of one run, to PNG."""
    theta, *_ = pad_grid(params)
    fig = Figure(figsize=(15, 4.8), layout="constrained")
    axes = fig.subplots(1, 3)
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


def write_ramp(ramp: RampRun, out: Path) -> list[Path]:
    """Write ramp.h5, ramp.npz, ramp_1x.csv (per revolution), summary.json and the figures.

    ``ramp_1x.csv`` has one row per tach revolution of ``ramp.h5`` as postproc's
    pipeline reports it (:data:`ONE_X_COLUMNS`); ``ramp.png`` is postproc's Bode
    plot of it and ``ramp_film.png`` the minimum film per simulated revolution.
    """
    from postproc import plots

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []
    result = None
    if ramp.t_s.size >= 4:
        rec = write_ramp_recording(ramp, _fresh(out / "ramp.h5"))
        files.append(rec)
        result = analyse_recording(rec)
    npz = out / "ramp.npz"
    np.savez_compressed(npz, t_s=ramp.t_s, speed_rpm=ramp.speed_rpm, angle_rad=ramp.angle_rad,
                        rotor_x_m=ramp.rotor_x_m, rotor_y_m=ramp.rotor_y_m,
                        shell_x_m=ramp.shell_x_m, shell_y_m=ramp.shell_y_m,
                        min_film_m=ramp.min_film_m)
    files.append(npz)
    rows = [_one_x(result, w) for w in result.windows] if result is not None else []
    csv = out / "ramp_1x.csv"
    table = np.array([[np.nan if r[c] is None else r[c] for c in ONE_X_COLUMNS] for r in rows],
                     dtype=float).reshape(len(rows), len(ONE_X_COLUMNS))
    np.savetxt(csv, table, delimiter=",", comments="", fmt="%.9g", header=",".join(ONE_X_COLUMNS))
    files.append(csv)
    summ = out / "summary.json"
    summ.write_text(json.dumps({"status": ramp.status, "message": ramp.message,
                                "samples": int(ramp.t_s.size),
                                "revolutions_analysed": len(rows),
                                "min_film_um": float(ramp.min_film_m.min() * 1e6)
                                if ramp.t_s.size else None}, indent=2) + "\n")
    files.append(summ)
    if result is not None and result.windows:
        files += plots.save(plots.bode_figure(result, 1.0), out, "ramp", formats=("png",))
    png = out / "ramp_film.png"
    plot_ramp_film(ramp, png)
    files.append(png)
    return files


def plot_ramp_film(ramp: RampRun, path: Path) -> None:
    """Minimum film thickness per simulated revolution against speed, to PNG."""
    fig = Figure(figsize=(7, 4.5), layout="constrained")
    ax = fig.subplots()
    if ramp.t_s.size:
        starts = np.concatenate([[0], np.flatnonzero(np.diff(ramp.speed_rpm) != 0.0) + 1])
        ax.plot(ramp.speed_rpm[starts] / 1e3,
                np.minimum.reduceat(ramp.min_film_m, starts) * 1e6, marker=".")
    ax.set(xlabel="speed [krpm]", ylabel="minimum film thickness per revolution [µm]",
           title=f"minimum film — {ramp.message} ({ramp.status})")
    ax.grid(alpha=0.3)
    fig.savefig(path, dpi=110)
