"""Measured against simulated: Bode plots overlaid, cascades side by side.

``postproc compare MEASURED SIMULATED --out DIR`` puts a measured coast-down
and the orbit simulator's predicted sweep on the same axes — what the users
mean by "cascades against the orbit simulator".  Each input is

* a ``postproc process`` output folder: its ``result.json`` (the
  :class:`~postproc.results.ProcessResult`) and ``spectra.h5`` (the cascade)
  are read, nothing is recomputed; or
* a recording (``.h5``, e.g. ``sweep.h5`` from ``rigsim sweep``) or a folder
  holding one: it is processed by the batch driver
  (:func:`postproc.process.process_recording`) with default options —
  exactly what ``postproc process`` does — so the measured and the simulated
  data take the same code path, cascade included.

Outputs in DIR:

``compare_bode_front.png``, ``compare_bode_rear.png``
    1X amplitude (0-pk, µm) and compensated phase (deg, negative = lag,
    drawn continuous along speed by :func:`postproc.phase.display_unwrap`) vs
    speed (krpm) of the X and Y probes and the ellipse major axis, measured
    and predicted overlaid on the same axes, plus the sub-synchronous peak.
``compare_cascade_<probe>.png``
    Measured and predicted cascades side by side, with one colour scale, one
    frequency range and the 0.5X/1X/2X order lines.
``campbell_<probe>.png`` (with ``--campbell DIR``)
    The measured cascade with the predicted natural frequencies drawn over it
    (``DIR/natural_frequencies.csv`` from ``rigsim natural-frequencies``):
    forward modes solid, backward dashed, coloured by the body that dominates
    the mode, the 1X/2X lines, and the predicted critical speeds (crossings of
    the 1X line) marked, so a resonance or a whirl in the measurement can be
    read against the mode that explains it.
``compare.csv``
    Each measured point with the prediction at its speed, interpolated in
    the complex plane between the bracketing sweep points
    (:func:`postproc.baseline.pair_by_speed`), and the speed mismatch; no
    extrapolation outside the predicted speed range.
"""

from __future__ import annotations

import json
import math
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from postproc.baseline import pair_by_speed
from postproc.model import PLANES, PROBE_ROLES
from postproc.phase import compensate_phase_deg, display_unwrap, phasor_phase_deg
from postproc.plots import cell_edges, phase_limits
from postproc.process import process_recording
from postproc.recording import FORMAT_NAME, open_recording
from postproc.results import ProcessOptions, ProcessResult, result_from_dict
from postproc.spectra import Cascade, read_cascade
from postproc.tables import read_csv, write_table

__all__ = [
    "NaturalFrequencyCurve",
    "Source",
    "compare",
    "find_recording",
    "load_source",
    "pair_with_prediction",
    "plot_bode_overlay",
    "plot_cascades",
    "plot_campbell_over_cascade",
    "process_for_compare",
    "read_natural_frequencies",
]

_ORDER_LINES = (0.5, 1.0, 2.0)
_RANGE_SLACK_RPM = 1.0
"""How far outside the predicted speed range a measured point may lie and still be paired."""


# --------------------------------------------------------------------------- inputs


@dataclass
class Source:
    """One side of a comparison: its processed result and cascade, and the 1X curves read off it.

    The arrays are the result's windows with a speed, sorted by speed (a view
    of :class:`~postproc.results.ProcessResult`, not a separate analysis).
    """

    label: str
    path: Path
    result: ProcessResult
    cascade: Cascade | None
    speed_rpm: np.ndarray
    phasor_m: dict[str, np.ndarray]
    major_m: dict[str, np.ndarray]
    subsync_m: np.ndarray
    whirl_ratio: np.ndarray

    @classmethod
    def of(cls, result: ProcessResult, cascade: Cascade | None, label: str, path: Path) -> Source:
        """The 1X curves of ``result`` (windows without a speed left out)."""
        speed = result.speed_hz
        idx = np.flatnonzero(np.isfinite(speed))
        idx = idx[np.argsort(speed[idx], kind="stable")]
        roles = [r for r in PROBE_ROLES if r in result.roles]
        sub = np.stack([result.subsync(r)[1][idx] for r in roles]) if roles else np.zeros((0, 0))
        ratio = np.stack([result.subsync(r)[2][idx] for r in roles]) if roles else sub
        best = np.full(idx.size, math.nan)
        best_ratio = np.full(idx.size, math.nan)
        if roles:
            filled = np.where(np.isfinite(sub), sub, -np.inf)
            k = np.argmax(filled, axis=0)
            has = np.isfinite(sub).any(axis=0)
            cols = np.arange(idx.size)
            best = np.where(has, sub[k, cols], math.nan)
            best_ratio = np.where(has, ratio[k, cols], math.nan)
        return cls(
            label=label, path=path, result=result, cascade=cascade,
            speed_rpm=speed[idx] * 60.0,
            phasor_m={r: result.phasors(r, 1.0)[idx] for r in roles},
            major_m={pl: result.major_m(pl, 1.0)[idx] for pl, (rx, ry) in PLANES.items()
                     if rx in roles and ry in roles},
            subsync_m=best, whirl_ratio=best_ratio,
        )

    @property
    def roles(self) -> tuple[str, ...]:
        """Probe roles present."""
        return tuple(self.phasor_m)

    def amp_um(self, role: str) -> np.ndarray:
        """1X amplitude 0-pk of ``role``, µm."""
        return np.abs(self.phasor_m[role]) * 1e6

    def phase_comp_deg(self, role: str) -> np.ndarray:
        """1X phase after the sensor-orientation correction, degrees in (−360, 0]."""
        return compensate_phase_deg(phasor_phase_deg(self.phasor_m[role]),
                                    self.result.zeta_deg[role])


def find_recording(path: str | Path) -> Path:
    """The recording behind ``path``: the file itself, or the one a folder holds.

    A folder (e.g. ``rigsim sweep`` output) must hold exactly one recording
    (``.h5`` files that are not recordings, such as ``spectra.h5``, are skipped).

    Raises
    ------
    FileNotFoundError
        Nothing at ``path``, or a folder without a recording.
    ValueError
        A folder with several recordings.
    """
    p = Path(path)
    if p.is_file():
        return p
    if not p.is_dir():
        raise FileNotFoundError(f"{p}: no such recording or folder")
    found = []
    for cand in sorted(p.glob("*.h5")) + sorted(p.glob("*.hdf5")):
        try:
            with h5py.File(cand, "r") as f:
                if f.attrs.get("format") == FORMAT_NAME:
                    found.append(cand)
        except OSError:
            continue
    if not found:
        raise FileNotFoundError(
            f"{p}: folder holds neither postproc process tables (result.json) nor a recording (.h5)"
        )
    if len(found) > 1:
        raise ValueError(
            f"{p}: folder holds several recordings ({', '.join(f.name for f in found)}); "
            "name the file"
        )
    return found[0]


def process_for_compare(path: str | Path, options: ProcessOptions | None = None
                        ) -> tuple[ProcessResult, Cascade]:
    """Process a recording exactly as ``postproc process`` does (default options).

    Returns the result and its cascade (the driver's own ``spectra.h5``,
    written to a temporary folder and read back).
    """
    options = options or ProcessOptions(orders=(1.0, 2.0), figures=False)
    with tempfile.TemporaryDirectory(prefix="postproc_compare_") as tmp:
        with open_recording(path) as rec:
            result = process_recording(rec, tmp, options)
        spectra = Path(tmp) / "spectra.h5"
        if not spectra.exists():
            raise ValueError(f"{path}: no window of the recording could be analysed")
        return result, read_cascade(spectra)


def load_source(path: str | Path, label: str) -> Source:
    """A ``postproc process`` folder, a recording, or a folder holding one, as a :class:`Source`."""
    p = Path(path)
    if p.is_dir() and (p / "result.json").exists():
        result = result_from_dict(json.loads((p / "result.json").read_text(encoding="utf-8")),
                                  str(p / "result.json"))
        cascade = read_cascade(p / "spectra.h5") if (p / "spectra.h5").exists() else None
    else:
        result, cascade = process_for_compare(find_recording(p))
    src = Source.of(result, cascade, label, p)
    if src.speed_rpm.size == 0:
        raise ValueError(f"{p}: no window of the recording gave a speed")
    return src


# --------------------------------------------------------------------------- pairing


def pair_with_prediction(measured: Source, predicted: Source) -> list[dict[str, Any]]:
    """Each measured point with the prediction at its speed (``compare.csv`` rows).

    The predicted phasors are interpolated in the complex plane between the
    two sweep points that bracket the measured speed
    (:func:`postproc.baseline.pair_by_speed`, tolerance = the largest step of
    the predicted sweep), so amplitude and phase are paired consistently;
    outside the predicted speed range the row has NaNs and says why.
    """
    steps = np.diff(predicted.speed_rpm)
    tol = float(np.max(steps)) * 1.001 if steps.size else 0.0
    ms = measured.speed_rpm / 60.0
    ps = predicted.speed_rpm / 60.0
    rows: list[dict[str, Any]] = [
        {"speed_krpm": s / 1000.0} for s in measured.speed_rpm
    ]
    first = True
    for role in measured.roles:
        if role not in predicted.phasor_m:
            continue
        match = _refuse_outside(
            pair_by_speed(ms, ps, predicted.phasor_m[role], tolerance_rpm=tol), ms, ps
        )
        if first:
            for i, row in enumerate(rows):
                row["predicted_nearest_krpm"] = match.base_speed_rpm[i] / 1000.0
                row["speed_mismatch_rpm"] = match.mismatch_rpm[i]
                row["pairing"] = match.method[i]
                row["note"] = match.reason[i]
            first = False
        pred_comp = compensate_phase_deg(phasor_phase_deg(match.phasor),
                                         predicted.result.zeta_deg[role])
        meas_comp = measured.phase_comp_deg(role)
        for i, row in enumerate(rows):
            row[f"meas_amp_{role}_um"] = abs(measured.phasor_m[role][i]) * 1e6
            row[f"pred_amp_{role}_um"] = abs(match.phasor[i]) * 1e6
            row[f"meas_phase_comp_{role}_deg"] = float(meas_comp[i])
            row[f"pred_phase_comp_{role}_deg"] = float(pred_comp[i])
    for plane in measured.major_m:
        if plane not in predicted.major_m:
            continue
        pred = _interp_in_range(ms, ps, predicted.major_m[plane])
        for i, row in enumerate(rows):
            row[f"meas_major_{plane}_um"] = measured.major_m[plane][i] * 1e6
            row[f"pred_major_{plane}_um"] = pred[i] * 1e6
    pred_sub = _interp_in_range(ms, ps, predicted.subsync_m)
    pred_ratio = _interp_in_range(ms, ps, predicted.whirl_ratio)
    for i, row in enumerate(rows):
        row["meas_subsync_um"] = measured.subsync_m[i] * 1e6
        row["pred_subsync_um"] = pred_sub[i] * 1e6
        row["meas_whirl_ratio"] = measured.whirl_ratio[i]
        row["pred_whirl_ratio"] = pred_ratio[i]
    return rows


def _refuse_outside(match: Any, ms: np.ndarray, ps: np.ndarray) -> Any:
    """No extrapolation: measured points outside the predicted speed range are refused."""
    lo, hi = float(np.nanmin(ps)) * 60.0, float(np.nanmax(ps)) * 60.0
    # 1 rpm of slack: a tach-measured speed is not exactly the nominal sweep speed.
    outside = (ms * 60.0 < lo - _RANGE_SLACK_RPM) | (ms * 60.0 > hi + _RANGE_SLACK_RPM)
    if not np.any(outside):
        return match
    phasor = np.where(outside, np.nan + 0j, match.phasor)
    method = tuple("refused" if o else m for o, m in zip(outside, match.method, strict=True))
    reason = tuple(
        f"{s * 60:.0f} rpm is outside the predicted speed range {lo:.0f}-{hi:.0f} rpm" if o else r
        for o, s, r in zip(outside, ms, match.reason, strict=True)
    )
    return replace(match, phasor=phasor, method=method, reason=reason)


def _interp_in_range(x: np.ndarray, xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    good = np.isfinite(xp) & np.isfinite(fp)
    xp, fp = xp[good], fp[good]
    out = np.full(x.shape, np.nan)
    if xp.size == 0:
        return out
    slack = _RANGE_SLACK_RPM / 60.0
    inside = (x >= xp[0] - slack) & (x <= xp[-1] + slack)
    out[inside] = np.interp(x[inside], xp, fp)
    return out


# --------------------------------------------------------------------------- figures


def _style(label: str) -> dict[str, Any]:
    if label == "measured":
        return {"color": "C0", "marker": "o", "markersize": 3, "linestyle": "-", "linewidth": 1.0}
    return {"color": "C3", "marker": "", "linestyle": "--", "linewidth": 2.0}


def plot_bode_overlay(sets: Sequence[Source], plane: str, path: str | Path, *,
                      title: str = "") -> Path:
    """Bode plot of one plane with every set overlaid: X, Y, major axis, sub-synchronous peak."""
    from matplotlib.figure import Figure

    rx, ry = PLANES[plane]
    fig = Figure(figsize=(14, 7.5), layout="constrained")
    axes = fig.subplots(2, 3, sharex=True)
    shown: dict[int, list[np.ndarray]] = {0: [], 1: []}
    for b in sets:
        krpm = b.speed_rpm / 1000.0
        st = _style(b.label)
        for col, role in enumerate((rx, ry)):
            if role not in b.phasor_m:
                continue
            axes[0, col].plot(krpm, b.amp_um(role), label=b.label, **st)
            phase = display_unwrap(b.phase_comp_deg(role), b.speed_rpm)
            shown[col].append(phase)
            axes[1, col].plot(krpm, phase, label=b.label, **st)
        if plane in b.major_m:
            axes[0, 2].plot(krpm, b.major_m[plane] * 1e6, label=b.label, **st)
        axes[1, 2].plot(krpm, b.subsync_m * 1e6, label=b.label, **st)
    for col, role in enumerate((rx, ry)):
        axis = "horizontal X" if col == 0 else "vertical Y"
        axes[0, col].set_title(f"{role} ({axis}), 1X")
        axes[0, col].set_ylabel("1X amplitude (µm, 0-pk)")
        axes[1, col].set_ylabel("phase vs imbalance (deg, − = lag)")
        lo, hi = phase_limits(shown[col])
        axes[1, col].set_ylim(lo, hi)
        axes[1, col].set_yticks(np.arange(lo, hi + 1, 45 if hi - lo <= 450 else 90))
    axes[0, 2].set_title(f"{plane} plane, 1X ellipse major axis")
    axes[0, 2].set_ylabel("major axis (µm, 0-pk)")
    axes[1, 2].set_title("largest sub-synchronous peak (any probe)")
    axes[1, 2].set_ylabel("sub-synchronous amplitude (µm, 0-pk)")
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    for ax in axes[1]:
        ax.set_xlabel("speed (krpm)")
    for ax in (*axes[0], axes[1, 2]):
        ax.set_ylim(bottom=0)
    fig.suptitle(title or f"{plane} plane: measured vs predicted (orbit simulator)")
    path = Path(path)
    fig.savefig(path, dpi=110)
    return path


def plot_cascades(sets: Sequence[Source], role: str, path: str | Path, *,
                  max_order: float = 3.5, dynamic_range: float = 1e4) -> Path:
    """Cascades of ``role`` side by side: one colour scale, one frequency range, order lines."""
    from matplotlib.colors import LogNorm
    from matplotlib.figure import Figure

    sets = [b for b in sets if b.cascade is not None and role in b.cascade.amp]
    if not sets:
        raise ValueError(f"no spectra of {role} to draw")
    top_hz = max(float(np.nanmax(b.cascade.speed_hz)) for b in sets)
    fmax = min(max_order * top_hz, min(float(b.cascade.freq_hz[-1]) for b in sets))
    vmax = 0.0
    for b in sets:
        m = int(np.searchsorted(b.cascade.freq_hz, fmax, "right"))
        vmax = max(vmax, float(np.nanmax(b.cascade.amp[role][:, :m])) * 1e6)
    norm = LogNorm(vmin=vmax / dynamic_range, vmax=vmax)
    smin = min(float(np.nanmin(b.cascade.speed_hz)) for b in sets) * 0.06
    smax = top_hz * 0.06
    fig = Figure(figsize=(6.5 * len(sets) + 1.5, 6.5), layout="constrained")
    axes = fig.subplots(1, len(sets), sharey=True, squeeze=False)[0]
    mesh = None
    for ax, b in zip(axes, sets, strict=True):
        c = b.cascade
        ok = np.isfinite(c.speed_hz)
        order = np.argsort(c.speed_hz[ok], kind="stable")
        spd = c.speed_hz[ok][order] * 0.06
        m = int(np.searchsorted(c.freq_hz, fmax, "right"))
        amp = c.amp[role][ok][order][:, :m].astype(np.float64) * 1e6
        amp = np.where(np.isfinite(amp), np.maximum(amp, norm.vmin), np.nan)
        mesh = ax.pcolormesh(cell_edges(c.freq_hz[:m]), cell_edges(spd), amp, norm=norm,
                             cmap="viridis", shading="flat", rasterized=True)
        line = np.linspace(0.0, smax * 1.02, 50)
        for n in _ORDER_LINES:
            ax.plot(n * line / 0.06, line, "--", color="white", lw=0.9)
            label_krpm = min(float(spd.max()), fmax * 0.06 / n) * 0.97
            ax.annotate(f"{n:g}X", (n * label_krpm / 0.06, label_krpm), color="white",
                        fontsize=9, ha="right", va="bottom", xytext=(-3, 2),
                        textcoords="offset points")
        ax.set_xlim(0, fmax)
        ax.set_ylim(smin, smax)
        ax.set_xlabel("frequency (Hz)")
        ax.set_title(f"{b.label}: {role} cascade")
    axes[0].set_ylabel("speed (krpm)")
    if mesh is not None:
        fig.colorbar(mesh, ax=list(axes), label="amplitude (µm, 0-pk)", shrink=0.9)
    path = Path(path)
    fig.savefig(path, dpi=110)
    return path


# --------------------------------------------------------------------------- Campbell overlay


@dataclass(frozen=True)
class NaturalFrequencyCurve:
    """One predicted mode across speed (a row group of ``natural_frequencies.csv``)."""

    mode: str
    whirl: str
    body: str
    speed_rpm: np.ndarray
    freq_hz: np.ndarray


_NF_COLUMNS = ("speed_rpm", "mode", "natural_freq_hz", "whirl", "body")
_BODY_COLOUR = {"rotor": "#ff6f61", "shell": "#ffd166", "pads": "#a0e7ff"}


def read_natural_frequencies(folder: str | Path) -> list[NaturalFrequencyCurve]:
    """The modes of ``folder/natural_frequencies.csv`` (``rigsim natural-frequencies`` output).

    Raises
    ------
    FileNotFoundError
        No ``natural_frequencies.csv`` in ``folder``.
    ValueError
        A column missing, or a value that is not a number (names file, line and column).
    """
    path = Path(folder) / "natural_frequencies.csv"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file (write it with rigsim natural-frequencies)")
    rows = read_csv(path)
    if rows:
        missing = [c for c in _NF_COLUMNS if c not in rows[0]]
        if missing:
            raise ValueError(f"{path}: column(s) {', '.join(missing)} missing")
    by_mode: dict[str, list[tuple[float, float]]] = {}
    kind: dict[str, tuple[str, str]] = {}
    for line, r in enumerate(rows, start=2):
        if not r["mode"] or not r["natural_freq_hz"]:
            continue  # a speed without a mode (no equilibrium): nothing to draw
        try:
            point = (float(r["speed_rpm"]), float(r["natural_freq_hz"]))
        except ValueError:
            raise ValueError(f"{path}, line {line}: speed_rpm / natural_freq_hz must be numbers, "
                             f"got {r['speed_rpm']!r} / {r['natural_freq_hz']!r}") from None
        by_mode.setdefault(r["mode"], []).append(point)
        kind.setdefault(r["mode"], (r["whirl"], r["body"]))
    out = []
    for mode, pts in by_mode.items():
        a = np.array(sorted(pts))
        out.append(NaturalFrequencyCurve(mode, *kind[mode], a[:, 0], a[:, 1]))
    return out


def _crossings_rpm(c: NaturalFrequencyCurve) -> np.ndarray:
    """Speeds (rpm) where the mode's frequency crosses the running speed (1X line)."""
    f = c.freq_hz - c.speed_rpm / 60.0
    k = np.flatnonzero(np.sign(f[:-1]) * np.sign(f[1:]) < 0)
    return c.speed_rpm[k] - f[k] * (c.speed_rpm[k + 1] - c.speed_rpm[k]) / (f[k + 1] - f[k])


def plot_campbell_over_cascade(measured: Source, curves: Sequence[NaturalFrequencyCurve],
                               role: str, path: str | Path, *, max_order: float = 3.5,
                               dynamic_range: float = 1e4) -> Path:
    """The measured cascade of ``role`` with the predicted natural frequencies over it."""
    from matplotlib.colors import LogNorm
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    c = measured.cascade
    if c is None or role not in c.amp:
        raise ValueError(f"{measured.path}: no spectra of {role} to draw the Campbell overlay on")
    ok = np.isfinite(c.speed_hz)
    order = np.argsort(c.speed_hz[ok], kind="stable")
    spd = c.speed_hz[ok][order] * 0.06
    fmax = min(max_order * float(spd.max()) / 0.06, float(c.freq_hz[-1]))
    m = int(np.searchsorted(c.freq_hz, fmax, "right"))
    amp = c.amp[role][ok][order][:, :m].astype(np.float64) * 1e6
    vmax = float(np.nanmax(amp))
    norm = LogNorm(vmin=vmax / dynamic_range, vmax=vmax)
    amp = np.where(np.isfinite(amp), np.maximum(amp, norm.vmin), np.nan)
    fig = Figure(figsize=(9.5, 7), layout="constrained")
    ax = fig.subplots()
    mesh = ax.pcolormesh(cell_edges(c.freq_hz[:m]), cell_edges(spd), amp, norm=norm,
                         cmap="Greys_r", shading="flat", rasterized=True)
    smin, smax = float(spd.min()), float(spd.max())
    line = np.linspace(0.0, smax * 1.02, 50)
    for n in (1.0, 2.0):
        ax.plot(n * line / 0.06, line, ":", color="white", lw=1.0)
        ax.annotate(f"{n:g}X", (n * smax * 0.97 / 0.06, smax * 0.97), color="white", fontsize=9,
                    ha="right", va="top", xytext=(-3, -2), textcoords="offset points")
    for cu in curves:
        colour = _BODY_COLOUR.get(cu.body, "#ffffff")
        style = "-" if cu.whirl == "forward" else "--"
        ax.plot(cu.freq_hz, cu.speed_rpm / 1e3, style, color=colour, lw=2.0)
        if cu.whirl == "forward":
            for x in _crossings_rpm(cu):
                ax.plot(x / 60.0, x / 1e3, "o", ms=9, mfc="none", mec=colour, mew=2.0)
    bodies = sorted({cu.body for cu in curves})
    handles = [Line2D([], [], color=_BODY_COLOUR.get(b, "#ffffff"), lw=2, label=f"{b} mode")
               for b in bodies]
    handles += [Line2D([], [], color="0.5", lw=2, ls="-", label="forward whirl"),
                Line2D([], [], color="0.5", lw=2, ls="--", label="backward whirl"),
                Line2D([], [], color="0.5", ls="none", marker="o", mfc="none", ms=9,
                       label="predicted critical speed")]
    ax.legend(handles=handles, loc="lower right", fontsize=9, framealpha=0.85)
    ax.set_xlim(0, fmax)
    ax.set_ylim(smin, smax)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("speed (krpm)")
    ax.set_title(f"{measured.label} cascade ({role}) with the predicted natural frequencies")
    fig.colorbar(mesh, ax=ax, label="measured amplitude (µm, 0-pk)", shrink=0.9)
    path = Path(path)
    fig.savefig(path, dpi=110)
    return path


# --------------------------------------------------------------------------- command


def write_csv(rows: Sequence[Mapping[str, Any]], path: str | Path) -> Path:
    """Write ``compare.csv`` (the union of the rows' keys, first-seen order) by the tables' writer."""
    keys: list[str] = []
    for row in rows:
        keys += [k for k in row if k not in keys]
    return write_table(path, {k: [row.get(k, math.nan) for row in rows] for k in keys})


def compare(measured: str | Path, simulated: str | Path, out: str | Path, *,
            campbell: str | Path | None = None) -> list[Path]:
    """Write the comparison figures and ``compare.csv`` into ``out``; returns the paths.

    ``campbell``: a ``rigsim natural-frequencies`` folder whose modes are drawn
    over the measured cascades (``campbell_<probe>.png``).
    """
    out = Path(out)
    curves = read_natural_frequencies(campbell) if campbell is not None else None
    out.mkdir(parents=True, exist_ok=True)
    meas = load_source(measured, "measured")
    pred = load_source(simulated, "predicted")
    written = [write_csv(pair_with_prediction(meas, pred), out / "compare.csv")]
    for plane in PLANES:
        if plane in meas.major_m or plane in pred.major_m:
            name = f"compare_bode_{plane.lower()}.png"
            written.append(plot_bode_overlay([meas, pred], plane, out / name))
    for role in ("FH", "FV"):
        if role in meas.roles and role in pred.roles:
            written.append(plot_cascades([meas, pred], role, out / f"compare_cascade_{role}.png"))
        if curves is not None and role in meas.roles:
            written.append(plot_campbell_over_cascade(meas, curves, role,
                                                      out / f"campbell_{role}.png"))
    return written
