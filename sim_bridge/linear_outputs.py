"""Tables and figures of the linear analysis (:mod:`sim_bridge.linear`).

Data classes live in :mod:`sim_bridge.linear`; this module only writes them:
``impedance.csv`` + ``impedance.png``; ``natural_frequencies.csv``,
``critical_speeds.csv``, ``stability.csv``, ``campbell.png/.svg``,
``damping.png/.svg``; the linear 1X response as ``sync.csv`` (postproc's
``sync.csv`` columns, so ``postproc compare MEASURED DIR`` reads it as a
prediction) and ``summary.csv`` (the sweep's columns); ``stability_map.csv`` +
``stability_map.png``. :func:`read_campbell` reads a Campbell diagram back for an
overlay on a measured cascade.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sim_bridge.linear import Impedance, NaturalFrequencies, UnbalanceResponse

__all__ = [
    "CampbellCurve",
    "NATURAL_FREQUENCY_COLUMNS",
    "plot_campbell",
    "plot_impedance",
    "read_campbell",
    "write_impedance",
    "write_natural_frequencies",
    "write_stability_map",
    "write_synchronous_coefficients",
    "write_unbalance_response",
]

NATURAL_FREQUENCY_COLUMNS = ("speed_rpm", "mode", "natural_freq_rpm", "natural_freq_hz", "whirl",
                             "damping_ratio", "log_dec", "body", "status", "message")


def _fmt(v: Any) -> Any:
    if v is None:
        return ""
    if isinstance(v, float | np.floating):
        return "" if not math.isfinite(v) else f"{float(v):.8g}"
    return v


def _write(path: Path, columns: Sequence[str], rows: Sequence[dict[str, Any]]) -> Path:
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(columns), extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: _fmt(r.get(k)) for k in columns})
    return path


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


# --------------------------------------------------------------------------- impedance

_AB = ("xx", "xy", "yx", "yy")


def write_impedance(imp: Impedance, out: str | Path, *, title: str = "") -> list[Path]:
    """``impedance.csv`` (ν, bearing and per-pad K, C) and ``impedance.png``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    npad = imp.pad_k_n_per_m.shape[1]
    cols = ["nu", "freq_hz"] + [f"k_{ab}_n_per_m" for ab in _AB] + \
        [f"c_{ab}_n_s_per_m" for ab in _AB]
    for p in range(npad):
        cols += [f"pad{p + 1}_k_{ab}_n_per_m" for ab in _AB]
        cols += [f"pad{p + 1}_c_{ab}_n_s_per_m" for ab in _AB]
    cols += ["status"]
    rows = []
    for i, v in enumerate(imp.nu):
        r: dict[str, Any] = {"nu": float(v), "freq_hz": float(v * imp.speed_rpm / 60.0),
                             "status": imp.status}
        for n, ab in enumerate(_AB):
            a, b = divmod(n, 2)
            r[f"k_{ab}_n_per_m"] = float(imp.k_n_per_m[i, a, b])
            r[f"c_{ab}_n_s_per_m"] = float(imp.c_n_s_per_m[i, a, b])
            for p in range(npad):
                r[f"pad{p + 1}_k_{ab}_n_per_m"] = float(imp.pad_k_n_per_m[i, p, a, b])
                r[f"pad{p + 1}_c_{ab}_n_s_per_m"] = float(imp.pad_c_n_s_per_m[i, p, a, b])
        rows.append(r)
    files = [_write(out / "impedance.csv", cols, rows)]
    files.append(plot_impedance(imp, out / "impedance.png", title=title))
    return files


def plot_impedance(imp: Impedance, path: Path, *, title: str = "") -> Path:
    """K(ν) and C(ν) of the bearing, two panels, all four coefficients each."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), constrained_layout=True)
    styles = {"xx": ("C0", "-"), "yy": ("C1", "-"), "xy": ("C2", "--"), "yx": ("C3", "--")}
    for n, ab in enumerate(_AB):
        a, b = divmod(n, 2)
        col, ls = styles[ab]
        axes[0].plot(imp.nu, imp.k_n_per_m[:, a, b] / 1e6, color=col, ls=ls, marker="o",
                     ms=3, label=f"K$_{{{ab}}}$")
        axes[1].plot(imp.nu, imp.c_n_s_per_m[:, a, b], color=col, ls=ls, marker="o", ms=3,
                     label=f"C$_{{{ab}}}$")
    axes[0].set_ylabel("stiffness K (MN/m)")
    axes[1].set_ylabel("damping C (N·s/m)")
    for ax in axes:
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.axvline(1.0, color="0.6", lw=0.8, ls=":")
        ax.set_xlabel("frequency ratio ν = Ω/ω")
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.suptitle(title or f"Bearing impedance at {imp.speed_rpm / 1e3:g} krpm "
                 "(model frame: x down, y horizontal)")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_synchronous_coefficients(imps: Sequence[Impedance], path: str | Path) -> Path:
    """``synchronous_coefficients.csv``: the ν = 1 bearing K and C at every speed."""
    cols = ["speed_rpm"] + [f"k_{ab}_n_per_m" for ab in _AB] + \
        [f"c_{ab}_n_s_per_m" for ab in _AB] + ["status"]
    rows = []
    for imp in imps:
        i = int(np.argmin(np.abs(imp.nu - 1.0)))
        r: dict[str, Any] = {"speed_rpm": imp.speed_rpm, "status": imp.status}
        for n, ab in enumerate(_AB):
            a, b = divmod(n, 2)
            r[f"k_{ab}_n_per_m"] = float(imp.k_n_per_m[i, a, b])
            r[f"c_{ab}_n_s_per_m"] = float(imp.c_n_s_per_m[i, a, b])
        rows.append(r)
    return _write(Path(path), cols, rows)


# --------------------------------------------------------------------------- natural frequencies


def write_natural_frequencies(nf: NaturalFrequencies, out: str | Path, *, title: str = ""
                              ) -> list[Path]:
    """``natural_frequencies.csv``, ``critical_speeds.csv``, ``stability.csv`` and the figures."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for sm, labs in zip(nf.speeds, nf.labels, strict=True):
        if not sm.modes:
            rows.append({"speed_rpm": sm.speed_rpm, "status": sm.status if sm.status != "ok"
                         else "no_mode", "message": sm.message})
        for md, lab in zip(sm.modes, labs, strict=True):
            rows.append({"speed_rpm": sm.speed_rpm, "mode": lab,
                         "natural_freq_rpm": md.freq_hz * 60.0, "natural_freq_hz": md.freq_hz,
                         "whirl": md.whirl, "damping_ratio": md.damping_ratio,
                         "log_dec": md.log_dec, "body": md.body, "status": sm.status,
                         "message": sm.message})
    files = [_write(out / "natural_frequencies.csv", NATURAL_FREQUENCY_COLUMNS, rows)]
    files.append(_write(out / "critical_speeds.csv", ("mode", "body", "critical_speed_rpm"),
                        [{"mode": c.mode, "body": c.body,
                          "critical_speed_rpm": c.critical_speed_rpm}
                         for c in nf.critical_speeds]))
    o = nf.onset
    files.append(_write(out / "stability.csv", ("onset_speed_rpm", "whirl_ratio", "mode"),
                        [{"onset_speed_rpm": o.onset_speed_rpm, "whirl_ratio": o.whirl_ratio,
                          "mode": o.mode}]))
    files += plot_campbell(nf, out, title=title)
    return files


_BODY_COLOUR = {"rotor": "C0", "shell": "C3", "pads": "C2"}


def _body(curve: dict[str, np.ndarray]) -> str:
    """The body that dominates a mode over most of its track (for its colour)."""
    vals, counts = np.unique(curve["body"], return_counts=True)
    return str(vals[int(np.argmax(counts))])


def plot_campbell(nf: NaturalFrequencies, out: Path, *, title: str = "",
                  max_freq_hz: float | None = None) -> list[Path]:
    """Campbell diagram and damping-ratio plot (PNG and SVG each)."""
    plt = _plt()
    curves = nf.curves()
    speeds = np.array([sm.speed_rpm for sm in nf.speeds])
    smax = speeds.max() / 1e3
    if max_freq_hz is None:
        # keep the rotor/shell modes and the 2X line legible: pads modes far above are cut
        rs = [c["freq_hz"].max() for c in curves.values() if _body(c) != "pads"]
        max_freq_hz = max([1.3 * speeds.max() / 60.0] + [1.15 * v for v in rs])
    fig, ax = plt.subplots(figsize=(10, 6.5), constrained_layout=True)
    sk = np.array([0.0, smax])
    ax.plot(sk, sk * 1e3 / 60.0, color="k", lw=1.2, label="1X (running speed)")
    ax.plot(sk, 2 * sk * 1e3 / 60.0, color="k", lw=0.8, ls=":", label="2X")
    shown = set()
    for c in curves.values():
        fw = c["whirl"][0] == "forward"
        body = _body(c)
        key = (body, fw)
        ax.plot(c["speed_rpm"] / 1e3, c["freq_hz"], color=_BODY_COLOUR.get(body, "C7"),
                ls="-" if fw else "--", lw=1.8 if fw else 1.2, marker="o" if c["freq_hz"].size < 40
                else None, ms=2.5,
                label=None if key in shown else f"{body}, {'forward' if fw else 'backward'}")
        shown.add(key)
    for k, cs in enumerate(nf.critical_speeds):
        f = cs.critical_speed_rpm / 60.0
        if f <= max_freq_hz:
            ax.plot(cs.critical_speed_rpm / 1e3, f, "o", ms=10, mfc="none", mec="C1", mew=2)
            # labels alternate below-right / above-left so neighbouring crossings stay legible
            ax.annotate(f"{cs.critical_speed_rpm / 1e3:.1f} krpm",
                        (cs.critical_speed_rpm / 1e3, f), textcoords="offset points",
                        xytext=(8, -16) if k % 2 == 0 else (-62, 10), fontsize=9, color="C1")
    if nf.critical_speeds:
        ax.plot([], [], "o", ms=10, mfc="none", mec="C1", mew=2, label="critical speed")
    o = nf.onset
    if o.onset_speed_rpm is not None:
        ax.axvline(o.onset_speed_rpm / 1e3, color="C3", lw=1.0, ls="-.",
                   label=f"onset of instability {o.onset_speed_rpm / 1e3:.1f} krpm "
                   f"(whirl {o.whirl_ratio:.2f}X)")
    ax.set_xlim(0, smax)
    ax.set_ylim(0, max_freq_hz)
    ax.set_xlabel("running speed (krpm)")
    ax.set_ylabel("natural frequency (Hz)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize=9)
    ax.set_title(title or f"Campbell diagram ({nf.method})")
    files = []
    for ext in ("png", "svg"):
        p = out / f"campbell.{ext}"
        fig.savefig(p, dpi=110)
        files.append(p)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(10, 5), constrained_layout=True)
    shown = set()
    for c in curves.values():
        fw = c["whirl"][0] == "forward"
        body = _body(c)
        if c["freq_hz"].min() > max_freq_hz:
            continue
        key = (body, fw)
        ax.plot(c["speed_rpm"] / 1e3, c["damping_ratio"], color=_BODY_COLOUR.get(body, "C7"),
                ls="-" if fw else "--", lw=1.8 if fw else 1.2,
                label=None if key in shown else f"{body}, {'forward' if fw else 'backward'}")
        shown.add(key)
    ax.axhline(0.0, color="k", lw=1.0)
    ax.axhspan(-1.0, 0.0, color="C3", alpha=0.08, label="unstable (ζ < 0)")
    if o.onset_speed_rpm is not None:
        ax.axvline(o.onset_speed_rpm / 1e3, color="C3", lw=1.0, ls="-.")
    zs = np.concatenate([c["damping_ratio"] for c in curves.values()]) if curves else np.zeros(1)
    ax.set_ylim(min(-0.05, float(zs.min()) * 1.2), min(1.0, max(0.2, float(zs.max()) * 1.1)))
    ax.set_xlim(0, smax)
    ax.set_xlabel("running speed (krpm)")
    ax.set_ylabel("damping ratio ζ")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=9)
    ax.set_title((title or f"Modal damping ({nf.method})") + " — modes shown in the Campbell "
                 "diagram")
    for ext in ("png", "svg"):
        p = out / f"damping.{ext}"
        fig.savefig(p, dpi=110)
        files.append(p)
    plt.close(fig)
    return files


@dataclass(frozen=True)
class CampbellCurve:
    """One mode of a Campbell diagram read back from ``natural_frequencies.csv``."""

    mode: str
    whirl: str
    body: str
    speed_rpm: np.ndarray
    natural_freq_hz: np.ndarray
    damping_ratio: np.ndarray


def read_campbell(path: str | Path) -> list[CampbellCurve]:
    """Campbell curves of a ``rigsim natural-frequencies`` output (folder or CSV).

    For an overlay on a measured cascade (frequency vs speed): draw
    ``natural_freq_hz`` against ``speed_rpm`` of each curve, forward solid,
    backward dashed.

    Raises
    ------
    FileNotFoundError
        No ``natural_frequencies.csv`` at ``path``.
    """
    p = Path(path)
    if p.is_dir():
        p = p / "natural_frequencies.csv"
    if not p.is_file():
        raise FileNotFoundError(f"{p}: no natural_frequencies.csv (run rigsim natural-frequencies)")
    data: dict[str, list[dict[str, str]]] = {}
    with p.open(newline="", encoding="utf-8") as fh:
        for r in csv.DictReader(fh):
            if r.get("mode"):
                data.setdefault(r["mode"], []).append(r)
    out = []
    for mode, rows in data.items():
        out.append(CampbellCurve(mode, rows[0]["whirl"], rows[0]["body"],
                                 np.array([float(r["speed_rpm"]) for r in rows]),
                                 np.array([float(r["natural_freq_hz"]) for r in rows]),
                                 np.array([float(r["damping_ratio"]) for r in rows])))
    return out


# --------------------------------------------------------------------------- 1X response


def unbalance_result(resp: UnbalanceResponse) -> Any:
    """The linear 1X response as a :class:`postproc.results.ProcessResult`.

    One window per speed (``speed_hz`` = the running speed, ``channels[role].phasors[1.0]``
    = the probe phasor in postproc's measurement convention, status ``ok`` or the
    linear analysis's status), so every postproc consumer — tables, ``postproc
    compare`` — reads a prediction exactly as it reads a processed recording.
    """
    from postproc.model import RIG_ZETA_DEG
    from postproc.results import ChannelAnalysis, ProcessOptions, ProcessResult, WindowAnalysis

    roles = ("FH", "FV", "RH", "RV")
    windows = []
    for k, s in enumerate(resp.speeds_rpm):
        st = str(resp.status[k])
        chans = {r: ChannelAnalysis(r, {1.0: complex(resp.probes_m[r][k])}, [], math.nan)
                 for r in roles}
        windows.append(WindowAnalysis(
            time_s=math.nan, speed_hz=float(s) / 60.0, speed_change_hz=0.0,
            speed_method="model", n_revs=0, flags=[] if st == "ok" else [st],
            message="" if st == "ok" else f"linear analysis: {st}", channels=chans,
            orders=(1.0,), index=k, label=f"{float(s):.0f} rpm",
            status="ok" if st == "ok" else "failed"))
    return ProcessResult(
        source="sim_bridge.linear.unbalance_response", recording_path="", sample_rate_hz=math.nan,
        duration_s=math.nan, metadata={}, device="linear model", rec_source="linear model",
        mode="speeds", options=ProcessOptions(orders=(1.0,), figures=False), roles=roles,
        zeta_deg={r: float(RIG_ZETA_DEG[r]) for r in roles}, windows=windows)


def write_unbalance_response(resp: UnbalanceResponse, out: str | Path) -> list[Path]:
    """The linear 1X response as ``result.json``, ``sync.csv`` and ``summary.csv``.

    ``result.json`` and ``sync.csv`` come from :func:`unbalance_result` through
    postproc's own writers (``sync.csv``'s ``method`` column says ``linear``), so
    ``postproc compare MEASURED DIR`` loads the folder as a prediction
    (:func:`postproc.compare.load_source`); ``summary.csv`` has the columns of a
    sweep's summary (the transient-only ones empty).
    """
    import json

    from postproc.phase import compensate_phase_deg, phasor_phase_deg
    from postproc.results import result_to_dict
    from postproc.tables import sync_table, write_table
    from sim_bridge.sweep import SUMMARY_COLUMNS, write_summary_csv

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    result = unbalance_result(resp)
    table = sync_table(result)
    table["method"] = ["linear"] * len(table["method"])
    summary = []
    comp = {r: result.phasors(r, 1.0) for r in ("FH", "FV")}
    ell = result.ellipses("Front")
    for k, w in enumerate(result.windows):
        px, py = comp["FH"][k], comp["FV"][k]
        phx, phy = float(phasor_phase_deg(px)), float(phasor_phase_deg(py))
        row = {c: math.nan for c in SUMMARY_COLUMNS}
        major, minor = float(np.ravel(ell.major)[k]), float(np.ravel(ell.minor)[k])
        row.update(speed_rpm=w.speed_rpm, speed_krpm=w.speed_rpm / 1e3, amp_1x_x_um=abs(px) * 1e6,
                   phase_1x_x_deg=phx, amp_1x_y_um=abs(py) * 1e6, phase_1x_y_deg=phy,
                   phase_comp_1x_x_deg=float(compensate_phase_deg(phx, result.zeta_deg["FH"])),
                   phase_comp_1x_y_deg=float(compensate_phase_deg(phy, result.zeta_deg["FV"])),
                   major_1x_um=major * 1e6, minor_1x_um=minor * 1e6,
                   forward=bool(np.ravel(ell.forward)[k]) if math.isfinite(major) else "",
                   status=str(resp.status[k]))
        summary.append(row)
    rj = out / "result.json"
    rj.write_text(json.dumps(result_to_dict(result), default=str), encoding="utf-8")
    return [rj, write_table(out / "sync.csv", table), write_summary_csv(summary, out / "summary.csv")]


# --------------------------------------------------------------------------- stability map


def write_stability_map(smap: Any, out: str | Path, *, title: str = "") -> list[Path]:
    """``stability_map.csv`` (one row per grid point) and ``stability_map.png``.

    ``onset_bracket_rpm``: width of the speed interval (stable below, unstable above) the
    onset was interpolated in (empty when stable in range or unstable at the first speed).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cols = [*smap.keys, "onset_speed_rpm", "whirl_ratio", "mode", "min_damping_ratio",
            "onset_bracket_rpm", "status"]
    rows = []
    for pt in smap.points:
        r = dict(zip(smap.keys, pt.values, strict=True))
        r.update(onset_speed_rpm=pt.onset_speed_rpm, whirl_ratio=pt.whirl_ratio, mode=pt.mode,
                 min_damping_ratio=pt.min_damping_ratio, onset_bracket_rpm=pt.onset_bracket_rpm,
                 status=pt.status)
        rows.append(r)
    files = [_write(out / "stability_map.csv", cols, rows)]
    plt = _plt()
    grid = smap.onset_grid() / 1e3
    smin, smax = smap.speeds_rpm.min() / 1e3, smap.speeds_rpm.max() / 1e3
    if len(smap.keys) == 1:
        fig, ax = plt.subplots(figsize=(9, 5.5), constrained_layout=True)
        x = smap.axes[0]
        ax.plot(x, grid, "o-", color="C3", label="onset of instability")
        stable = ~np.isfinite(grid)
        if stable.any():
            ax.plot(x[stable], np.full(stable.sum(), smax), "v", color="C2", ms=9,
                    label=f"stable up to {smax:g} krpm")
        ax.set_ylim(smin, smax * 1.05)
        ax.set_xlabel(smap.keys[0])
        ax.set_ylabel("onset speed of instability (krpm)")
        ax.grid(True, alpha=0.3)
        ax.legend()
    else:
        fig, ax = plt.subplots(figsize=(9, 7), constrained_layout=True)
        x, y = smap.axes
        masked = np.ma.masked_invalid(grid.T)
        levels = np.linspace(smin, smax, 11)
        cf = ax.contourf(x, y, masked, levels=levels, cmap="viridis_r", extend="both") \
            if np.isfinite(grid).sum() >= 4 and x.size > 1 and y.size > 1 else None
        if cf is not None:
            cs = ax.contour(x, y, masked, levels=levels, colors="k", linewidths=0.6)
            ax.clabel(cs, fmt="%g", fontsize=8)
            fig.colorbar(cf, ax=ax, label="onset speed of instability (krpm)")
        xx, yy = np.meshgrid(x, y, indexing="ij")
        st = ~np.isfinite(grid)
        ax.plot(xx[st], yy[st], "s", color="C2", ms=5, mfc="none",
                label=f"stable up to {smax:g} krpm")
        ax.plot(xx[~st], yy[~st], ".", color="k", ms=3, label="grid point (unstable in range)")
        ax.set_xlabel(smap.keys[0])
        ax.set_ylabel(smap.keys[1])
        ax.legend(loc="upper right", fontsize=9)
    ax.set_title(title or "Stability map: lowest speed with a negatively damped mode (linear)")
    p = out / "stability_map.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    files.append(p)
    return files
