"""Files written by ``rigsim identify``: identified.toml, fit.json, fit_bode_*.png, misfit_map.png.

>>> toml_text({"name": "rig", "bearing": {"clearance_um": 33.5, "n_pads": 4}})
'name = "rig"\\n\\n[bearing]\\nclearance_um = 33.5\\nn_pads = 4\\n'
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from sim_bridge.identify import IMB_MAG, IMB_PHASE, Identification, _Evaluator, _Executor
from sim_bridge.params import params_to_dict

__all__ = ["misfit_map", "toml_text", "write_fit_json", "write_fit_bode", "write_identified_toml",
           "write_identify_outputs", "write_misfit_map"]

PLANES = {"front": ("FH", "FV"), "rear": ("RH", "RV")}


# --------------------------------------------------------------------------- TOML


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"no TOML form for {v!r}")


def toml_text(data: dict[str, Any], header: str = "") -> str:
    """TOML of a config-shaped dict (top-level scalars, then one table per section)."""
    lines = [f"# {h}" if h else "#" for h in header.splitlines()] if header else []
    tables = {k: v for k, v in data.items() if isinstance(v, dict)}
    for k, v in data.items():
        if not isinstance(v, dict):
            lines.append(f"{k} = {_toml_value(v)}")
    for sec, vals in tables.items():
        lines.append("")
        lines.append(f"[{sec}]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in vals.items()]
    return "\n".join(lines) + "\n"


def write_identified_toml(ident: Identification, path: str | Path) -> Path:
    """The rig description with the fitted values (loadable by ``rigsim sweep`` as is)."""
    path = Path(path)
    lines = [f"identified by rigsim identify from {ident.measured.source}"]
    for k, p in ident.parameters.items():
        sig = "not determined, configured value" if p.sigma is None else f"+/- {p.sigma:.4g} (1 sigma)"
        lines.append(f"{k} = {p.value:.6g} {sig}")
    path.write_text(toml_text(params_to_dict(ident.params), "\n".join(lines)), encoding="utf-8")
    return path


# --------------------------------------------------------------------------- fit.json


def _num(v: Any) -> Any:
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def fit_dict(ident: Identification) -> dict[str, Any]:
    """What fit.json holds (JSON-ready)."""
    keys = list(ident.parameters)
    corr = [[_num(ident.correlation[i, j]) for j in range(len(keys))] for i in range(len(keys))]
    m = ident.measured
    return {
        "parameters": {k: {"value": p.value, "sigma": _num(p.sigma), "initial": p.initial,
                           "bounds": [p.lo, p.hi], "determined": p.determined,
                           "poorly_determined": p.poorly_determined, "reason": p.reason,
                           "sensitivity_per_unit": p.sensitivity,
                           "range_effect": p.range_effect, "at_bound": p.at_bound}
                       for k, p in ident.parameters.items()},
        "correlation": {"keys": keys, "matrix": corr},
        "poorly_determined": [{"key": k, "sensitivity_per_unit": p.sensitivity,
                               "range_effect": p.range_effect, "why": p.reason}
                              for k, p in ident.parameters.items() if p.poorly_determined],
        "misfit": {k: _num(v) for k, v in ident.misfit().items()},
        "evaluations": {"surrogate": ident.evaluations,
                        "transient_speeds": ident.transient_speeds},
        "wall_time_s": ident.wall_time_s,
        "stage_times_s": ident.stage_times_s,
        "workers": ident.workers,
        "history": [{k: (v if not isinstance(v, float) else _num(v)) for k, v in h.items()}
                    for h in ident.history],
        "measured": {"recording": m.source, "probes": list(m.roles), "points": m.n_points,
                     "speeds_rpm": [float(s) for s in m.speeds_rpm],
                     "excluded": [{"speed_rpm": float(s), "reason": r} for s, r in m.excluded],
                     "median_sigma_um": float(np.median(m.sigma_m) * 1e6),
                     "onset_rpm": _num(m.onset_rpm)},
        "onset_model_rpm": _num(ident.onset_model_rpm),
        "uncertainty": "1 sigma from the Jacobian at the optimum, cov = s^2 (J^T J)^-1 with "
                       "s^2 = max(1, chi2/dof)",
    }


def write_fit_json(ident: Identification, path: str | Path) -> Path:
    path = Path(path)
    path.write_text(json.dumps(fit_dict(ident), indent=2), encoding="utf-8")
    return path


# --------------------------------------------------------------------------- Bode


def _comp_phase(ph: np.ndarray, zeta_deg: float) -> np.ndarray:
    """Compensated phase (postproc's sensor-orientation correction), unwrapped along speed."""
    from postproc.phase import compensate_phase_deg

    deg = np.degrees(np.angle(ph))
    out = np.asarray(compensate_phase_deg(deg, zeta_deg), dtype=float)
    ok = np.isfinite(out)
    if ok.any():
        out[ok] = np.degrees(np.unwrap(np.radians(out[ok])))
        out[ok] -= 360.0 * np.ceil(out[ok][-1] / 360.0)
    return out


def write_fit_bode(ident: Identification, plane: str, path: str | Path) -> Path | None:
    """Measured (±2σ), initial and fitted 1X of one plane's probes on the same axes."""
    from matplotlib.figure import Figure

    m = ident.measured
    roles = [r for r in PLANES[plane] if r in m.roles]
    if not roles:
        return None
    krpm = m.speeds_rpm / 1e3
    # model curves are drawn through the measured points only: break them across gaps
    # (left-out windows) wider than twice the usual spacing
    gap = np.zeros(krpm.size, dtype=bool)
    if krpm.size > 2:
        d = np.diff(krpm)
        gap[1:] = d > 2.0 * np.median(d)

    def broken(y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        xs, ys = [], []
        for i in range(krpm.size):
            if gap[i]:
                xs.append(np.nan)
                ys.append(np.nan)
            xs.append(krpm[i])
            ys.append(y[i])
        return np.array(xs), np.array(ys)

    fig = Figure(figsize=(12, 7), layout="constrained")
    axes = fig.subplots(2, len(roles), sharex=True, squeeze=False)
    curves = [("initial (configured)", ident.predicted_initial_m,
               {"color": "0.45", "linestyle": ":", "linewidth": 1.8}),
              ("fitted (surrogate)", ident.predicted_fit_m,
               {"color": "C3", "linestyle": "--", "linewidth": 2.0})]
    for col, role in enumerate(roles):
        j = m.roles.index(role)
        z = m.zeta_deg.get(role, 0.0)
        ax_a, ax_p = axes[0, col], axes[1, col]
        amp = np.abs(m.phasor_m[:, j]) * 1e6
        ax_a.errorbar(krpm, amp, yerr=2e6 * m.sigma_m[:, j], color="C0", fmt="o", ms=3,
                      label="measured (±2σ)")
        ph_m = _comp_phase(m.phasor_m[:, j], z)
        ax_p.errorbar(krpm, ph_m, yerr=np.degrees(2 * m.sigma_m[:, j] / np.abs(m.phasor_m[:, j])),
                      color="C0", fmt="o", ms=3, label="measured (±2σ)")
        for label, pred, st in curves:
            ax_a.plot(*broken(np.abs(pred[:, j]) * 1e6), label=label, **st)
            p = _comp_phase(pred[:, j], z)
            p += 360.0 * np.round(np.nanmean(ph_m - p) / 360.0) if np.isfinite(p).any() else 0.0
            ax_p.plot(*broken(p), label=label, **st)
        if ident.predicted_transient_m is not None:
            tr = ident.predicted_transient_m[:, j]
            ax_a.plot(krpm, np.abs(tr) * 1e6, "x", color="C2", ms=6, label="transient at the fit")
            p = _comp_phase(tr, z)
            ok = np.isfinite(p) & np.isfinite(ph_m)
            if ok.any():
                p += 360.0 * np.round(np.mean(ph_m[ok] - p[ok]) / 360.0)
            ax_p.plot(krpm, p, "x", color="C2", ms=6, label="transient at the fit")
        axis = "horizontal X" if role.endswith("H") else "vertical Y"
        ax_a.set_title(f"{role} ({axis}), 1X")
        ax_a.set_ylabel("1X amplitude (µm, 0-pk)")
        ax_a.set_ylim(bottom=0)
        ax_p.set_ylabel("phase vs imbalance (deg, − = lag)")
        ax_p.set_xlabel("speed (krpm)")
        for ax in (ax_a, ax_p):
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8, loc="best")
    fitted = ", ".join(f"{k} = {p.value:.4g}" + (f" ± {p.sigma:.2g}" if p.sigma else "")
                       for k, p in ident.parameters.items())
    mis = ident.misfit()
    fig.suptitle(f"{plane.capitalize()} plane: measured vs identified model\n{fitted}; reduced χ² "
                 f"{mis['reduced_chi2_initial']:.3g} → {mis['reduced_chi2_fit_surrogate']:.3g}",
                 fontsize=10)
    path = Path(path)
    fig.savefig(path, dpi=110)
    return path


# --------------------------------------------------------------------------- misfit map


def _important(ident: Identification) -> list[int]:
    """The two determined parameters with the largest range effect (‖∂r/∂z‖), largest first."""
    det = [i for i, f in enumerate(ident.free) if ident.parameters[f.key].determined]
    det.sort(key=lambda i: -ident.parameters[ident.free[i].key].range_effect)
    return det[:2]


def misfit_map(ident: Identification, *, n_fast: int = 41, n_slow: int = 11, n_sigma: float = 4.0,
               workers: int | None = 1, scheduler: str | None = None
               ) -> tuple[list[int], np.ndarray, np.ndarray, np.ndarray] | None:
    """χ² over a grid of the two most important parameters (others at the optimum).

    The grid spans ±``n_sigma`` σ around the optimum, clipped to the bounds; axes
    that need new model evaluations (not the imbalance) get ``n_slow`` points, the
    imbalance axes ``n_fast`` (analytic scaling). Returns (indices, axis 0 values,
    axis 1 values, χ² (n0, n1)) in TOML units, or None with fewer than two
    determined parameters.
    """
    idx = _important(ident)
    if len(idx) < 2 or ident.problem is None or ident.z_opt is None:
        return None
    prob, z0 = ident.problem, ident.z_opt
    axes = []
    for i in idx:
        f = ident.free[i]
        s = ident.parameters[f.key].sigma or f.span / 2
        sz = s / f.span
        n = n_fast if f.key in (IMB_MAG, IMB_PHASE) else n_slow
        axes.append(np.linspace(max(0.0, z0[i] - n_sigma * sz), min(1.0, z0[i] + n_sigma * sz), n))
    with _Executor(workers, scheduler) as ex:
        ev = _Evaluator(prob, ex)
        pts = []
        for a in axes[0]:
            for b in axes[1]:
                z = z0.copy()
                z[idx[0]], z[idx[1]] = a, b
                pts.append(z)
        ev.units(pts)
        chi = np.array([ev.chi2(z) for z in pts]).reshape(len(axes[0]), len(axes[1]))
    vals = [ident.free[i].lo + ax * ident.free[i].span for i, ax in zip(idx, axes, strict=True)]
    return idx, vals[0], vals[1], chi


def write_misfit_map(ident: Identification, path: str | Path, **kw: Any) -> Path | None:
    """misfit_map.png: Δχ²/s² over the grid, the optimum and its 1σ ellipse."""
    from matplotlib.figure import Figure

    res = misfit_map(ident, **kw)
    if res is None:
        return None
    idx, xa, ya, chi = res
    s2 = max(1.0, ident.chi2_scale / max(ident.dof, 1))
    dchi = (chi - np.nanmin(chi)) / s2
    fig = Figure(figsize=(7.5, 6), layout="constrained")
    ax = fig.subplots()
    levels = np.array([0, 0.25, 1, 2.3, 4, 9, 16, 25, 50, 100, 200, 500, 1000])
    levels = levels[levels <= max(float(np.nanmax(dchi)), 1.0)]
    cs = ax.contourf(ya, xa, dchi, levels=np.append(levels, np.nanmax(dchi) + 1), cmap="viridis_r")
    ax.contour(ya, xa, dchi, levels=[1.0], colors="w", linestyles="--", linewidths=1.2)
    fig.colorbar(cs, ax=ax, label="Δχ² / s² (slice, other parameters at the optimum)")
    fx, fy = ident.free[idx[0]], ident.free[idx[1]]
    px, py = ident.parameters[fx.key], ident.parameters[fy.key]
    ax.plot([py.value], [px.value], "r+", ms=14, mew=2, label="optimum")
    cov = ident.cov_z[np.ix_(idx, idx)] * np.outer([fx.span, fy.span], [fx.span, fy.span])
    if np.all(np.isfinite(cov)):
        w, v = np.linalg.eigh(cov)
        t = np.linspace(0, 2 * np.pi, 200)
        e = v @ (np.sqrt(np.clip(w, 0, None))[:, None] * np.vstack([np.cos(t), np.sin(t)]))
        ax.plot(py.value + e[1], px.value + e[0], "r-", lw=1.5, label="1σ ellipse (covariance)")
    ax.ticklabel_format(useOffset=False)
    ax.set_xlabel(fy.key)
    ax.set_ylabel(fx.key)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title("Misfit around the optimum (dashed white: Δχ²/s² = 1)", fontsize=10)
    path = Path(path)
    fig.savefig(path, dpi=110)
    return path


def write_identify_outputs(ident: Identification, out: str | Path, *, map_grid: int = 11,
                           workers: int | None = 1, scheduler: str | None = None) -> list[Path]:
    """Every output of ``rigsim identify`` into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = [write_identified_toml(ident, out / "identified.toml"),
             write_fit_json(ident, out / "fit.json")]
    for plane in PLANES:
        p = write_fit_bode(ident, plane, out / f"fit_bode_{plane}.png")
        if p is not None:
            files.append(p)
    if map_grid > 0:
        p = write_misfit_map(ident, out / "misfit_map.png", n_slow=map_grid,
                             n_fast=max(4 * map_grid, 21), workers=workers, scheduler=scheduler)
        if p is not None:
            files.append(p)
    return files
