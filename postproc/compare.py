"""Measured against simulated: Bode plots overlaid, cascades side by side.

``postproc compare MEASURED SIMULATED --out DIR`` puts a measured coast-down
and the orbit simulator's predicted sweep on the same axes — what the users
mean by "cascades against the orbit simulator" (postprocessing.md §10,
orbit-model.md §6).  Each input is

* a ``postproc process`` output folder (``sync.csv``, ``major_axis.csv``,
  ``subsync.csv``, ``spectra.h5`` are read), or
* a recording (``.h5``, e.g. ``sweep.h5`` from ``rigsim sweep``) or a folder
  holding one: it is processed by :func:`postproc.pipeline.process_recording`
  with default options — exactly what ``postproc process`` does — so the
  measured and the simulated data take the same code path.

Outputs in DIR:

``compare_bode_front.png``, ``compare_bode_rear.png``
    1X amplitude (0-pk, µm) and compensated phase (deg, negative = lag) vs
    speed (krpm) of the X and Y probes and the ellipse major axis, measured
    and predicted overlaid on the same axes, plus the sub-synchronous peak.
``compare_cascade_<probe>.png``
    Measured and predicted cascades side by side, with one colour scale, one
    frequency range and the 0.5X/1X/2X order lines.
``compare.csv``
    Each measured point with the prediction at its speed, interpolated in
    the complex plane between the bracketing sweep points
    (:func:`postproc.baseline.pair_by_speed`), and the speed mismatch; no
    extrapolation outside the predicted speed range.
"""

from __future__ import annotations

import argparse
import csv
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from postproc.centerline import PLANES
from postproc.model import PROBE_ROLES
from postproc.spectra import Cascade

if TYPE_CHECKING:  # pragma: no cover
    from postproc.pipeline import ProcessResult
    from postproc.recording import Recording

__all__ = [
    "BodeSet",
    "add_subparser",
    "bode_from_result",
    "bode_from_tables",
    "cascade_from_recording",
    "compare",
    "find_recording",
    "load_bode",
    "pair_with_prediction",
    "plot_bode_overlay",
    "plot_cascades",
    "process_for_compare",
]

_ORDER_LINES = (0.5, 1.0, 2.0)
_RANGE_SLACK_RPM = 1.0
"""How far outside the predicted speed range a measured point may lie and still be paired."""


# --------------------------------------------------------------------------- Bode sets


@dataclass
class BodeSet:
    """The Bode and cascade data of one source (arrays over windows, sorted by speed).

    Attributes
    ----------
    label
        Legend text (``"measured"`` / ``"predicted"``).
    path
        The recording or folder it came from.
    speed_rpm
        Speed of each point.
    phasor_m
        Role → complex 1X phasors (measurement convention of
        :mod:`postproc.sync`, metres).
    phase_comp_deg
        Role → compensated phase, degrees in (−360, 0].
    zeta_deg
        Role → sensor angle ζ used for the compensation.
    major_m
        Plane (``"Front"``/``"Rear"``) → 1X ellipse major semi-axis, m.
    subsync_m
        Largest sub-synchronous peak of any probe, m 0-pk.
    whirl_ratio
        Its frequency over the synchronous frequency.
    cascade
        The spectra stacked by window (common frequency grid), or None.
    """

    label: str
    path: Path
    speed_rpm: np.ndarray
    phasor_m: dict[str, np.ndarray]
    phase_comp_deg: dict[str, np.ndarray]
    zeta_deg: dict[str, float]
    major_m: dict[str, np.ndarray]
    subsync_m: np.ndarray
    whirl_ratio: np.ndarray
    cascade: Cascade | None = None

    @property
    def roles(self) -> tuple[str, ...]:
        """Probe roles present."""
        return tuple(r for r in PROBE_ROLES if r in self.phasor_m)

    def amp_um(self, role: str) -> np.ndarray:
        """1X amplitude 0-pk of ``role``, µm."""
        return np.abs(self.phasor_m[role]) * 1e6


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
    import h5py

    from postproc.recording import FORMAT_NAME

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
            f"{p}: folder holds neither postproc process tables (sync.csv) nor a recording (.h5)"
        )
    if len(found) > 1:
        raise ValueError(
            f"{p}: folder holds several recordings ({', '.join(f.name for f in found)}); "
            "name the file"
        )
    return found[0]


def bode_from_result(result: ProcessResult, label: str, *, cascade: Cascade | None = None
                     ) -> BodeSet:
    """Bode data from a processed recording (:func:`postproc.pipeline.process_recording`).

    Windows without a speed are left out.
    """
    from postproc.orbit import ellipse_from_phasors

    wins = sorted(
        (w for w in result.windows if math.isfinite(w.speed_hz)), key=lambda w: w.speed_hz
    )
    roles = [r for r in PROBE_ROLES if r in result.roles]
    phasor = {
        r: np.array([w.channels[r].phasors.get(1.0, complex(math.nan, math.nan)) for w in wins],
                    dtype=np.complex128)
        for r in roles
    }
    zeta = {r: float(result.zeta_deg[r]) for r in roles}
    major = {}
    for plane, (rx, ry) in PLANES.items():
        if rx in phasor and ry in phasor:
            major[plane] = np.array([
                ellipse_from_phasors(px, py).major if np.isfinite(px) and np.isfinite(py)
                else math.nan
                for px, py in zip(phasor[rx], phasor[ry], strict=True)
            ])
    sub = np.full(len(wins), math.nan)
    ratio = np.full(len(wins), math.nan)
    for i, w in enumerate(wins):
        best = max(
            (c for c in w.channels.values() if math.isfinite(c.subsync_amp_m)),
            key=lambda c: c.subsync_amp_m,
            default=None,
        )
        if best is not None:
            sub[i], ratio[i] = best.subsync_amp_m, best.whirl_ratio
    return BodeSet(
        label=label,
        path=Path(result.recording_path),
        speed_rpm=np.array([w.speed_hz * 60.0 for w in wins]),
        phasor_m=phasor,
        phase_comp_deg={r: _compensate(phasor[r], zeta[r]) for r in roles},
        zeta_deg=zeta,
        major_m=major,
        subsync_m=sub,
        whirl_ratio=ratio,
        cascade=cascade,
    )


def _compensate(phasor: np.ndarray, zeta_deg: float) -> np.ndarray:
    from postproc.phase import compensate_phase_deg

    ph = np.degrees(np.angle(phasor))
    return np.asarray(compensate_phase_deg(ph, zeta_deg), dtype=np.float64)


def cascade_from_recording(rec: Recording, result: ProcessResult, *,
                           max_order: float = 4.0) -> Cascade:
    """Spectra of every processed window on one frequency grid, for cascade plots.

    Each window's Hann amplitude spectrum (:func:`postproc.spectra.amplitude_spectrum`,
    the one ``postproc process`` computes) is interpolated linearly onto the
    finest window's frequency grid, up to ``max_order`` × the top speed.  This
    is what lets snapshots of different lengths — a simulated sweep keeps a
    fixed number of revolutions, so its snapshots shorten as the speed rises —
    share one cascade; a 0-pk peak keeps its height (Hann amplitude
    correction), only its width follows each window's own resolution.
    """
    from postproc.spectra import amplitude_spectrum

    wins = [w for w in result.windows if math.isfinite(w.speed_hz)]
    roles = [r for r in PROBE_ROLES if r in result.roles]
    if not wins:
        raise ValueError(f"{rec.path}: no window with a speed to draw a cascade from")
    fs = rec.sample_rate_hz
    df = fs / max(w.stop - w.start for w in wins)
    fmax = min(max_order * max(w.speed_hz for w in wins), fs / 2)
    freq = np.arange(0.0, fmax + df, df)
    amp = {r: np.full((len(wins), freq.size), np.nan, dtype=np.float32) for r in roles}
    for i, w in enumerate(wins):
        data = rec.read_window(w.start, w.stop)
        for r in roles:
            f, a = amplitude_spectrum(data.probes_m[r], fs)
            amp[r][i] = np.interp(freq, f, a, right=np.nan)
    return Cascade(
        freq_hz=freq,
        snapshot=np.array([w.index for w in wins]),
        time_s=np.array([w.time_s for w in wins]),
        speed_hz=np.array([w.speed_hz for w in wins]),
        amp=amp,
        window="hann",
    )


def process_for_compare(path: str | Path) -> tuple[ProcessResult, Cascade]:
    """Process a recording exactly as ``postproc process`` does (default options).

    Returns the result and its cascade (:func:`cascade_from_recording`).
    """
    from postproc.pipeline import ProcessOptions, process_recording
    from postproc.recording import open_recording

    with open_recording(path) as rec:
        result = process_recording(rec, None, ProcessOptions(orders=(1.0, 2.0), figures=False))
        return result, cascade_from_recording(rec, result)


def bode_from_tables(folder: str | Path, label: str) -> BodeSet:
    """Bode data from a ``postproc process`` output folder (``sync.csv`` & co.).

    Reads ``sync.csv`` (1X rows), ``major_axis.csv``, ``subsync.csv`` and,
    when present, ``spectra.h5``.
    """
    from postproc.pipeline import read_csv
    from postproc.spectra import read_cascade

    folder = Path(folder)
    sync = [r for r in read_csv(folder / "sync.csv") if float(r["order"]) == 1.0]
    speeds: dict[int, float] = {}
    ph: dict[str, dict[int, complex]] = {}
    comp: dict[str, dict[int, float]] = {}
    for r in sync:
        k = int(r["snapshot"])
        s = float(r["speed_rpm"])
        if not math.isfinite(s):
            continue
        speeds[k] = s
        amp = float(r["amp_um"]) * 1e-6
        phase = math.radians(float(r["phase_deg"]))
        ph.setdefault(r["channel"], {})[k] = amp * complex(math.cos(phase), math.sin(phase))
        comp.setdefault(r["channel"], {})[k] = float(r["phase_comp_deg"])
    if not speeds:
        raise ValueError(f"{folder / 'sync.csv'}: no 1X row with a speed")
    keys = sorted(speeds, key=lambda k: speeds[k])
    nan = complex(math.nan, math.nan)
    roles = [r for r in PROBE_ROLES if r in ph]
    phasor = {r: np.array([ph[r].get(k, nan) for k in keys]) for r in roles}
    phase_comp = {r: np.array([comp[r].get(k, math.nan) for k in keys]) for r in roles}
    zeta = {}
    for r in roles:
        ok = np.isfinite(phasor[r]) & np.isfinite(phase_comp[r])
        if np.any(ok):  # ζ = (φ_resp − ψ) mod 360 with φ_resp = −comp, ψ = −φ
            i = int(np.flatnonzero(ok)[0])
            zeta[r] = float((-phase_comp[r][i] + math.degrees(np.angle(phasor[r][i]))) % 360.0)
        else:
            zeta[r] = 0.0
    major: dict[str, dict[int, float]] = {}
    if (folder / "major_axis.csv").exists():
        for r in read_csv(folder / "major_axis.csv"):
            if float(r["order"]) == 1.0 and int(r["snapshot"]) in speeds:
                major.setdefault(r["plane"], {})[int(r["snapshot"])] = float(r["major_um"]) * 1e-6
    sub: dict[int, tuple[float, float]] = {}
    if (folder / "subsync.csv").exists():
        for r in read_csv(folder / "subsync.csv"):
            k = int(r["snapshot"])
            a = float(r["amp_um"]) * 1e-6
            if k in speeds and math.isfinite(a) and a > sub.get(k, (-1.0, 0.0))[0]:
                sub[k] = (a, float(r["whirl_ratio"]))
    cascade = read_cascade(folder / "spectra.h5") if (folder / "spectra.h5").exists() else None
    return BodeSet(
        label=label,
        path=folder,
        speed_rpm=np.array([speeds[k] for k in keys]),
        phasor_m=phasor,
        phase_comp_deg=phase_comp,
        zeta_deg=zeta,
        major_m={p: np.array([m.get(k, math.nan) for k in keys]) for p, m in major.items()},
        subsync_m=np.array([sub.get(k, (math.nan, math.nan))[0] for k in keys]),
        whirl_ratio=np.array([sub.get(k, (math.nan, math.nan))[1] for k in keys]),
        cascade=cascade,
    )


def load_bode(path: str | Path, label: str) -> BodeSet:
    """Bode data of a ``postproc process`` folder, a recording, or a folder holding one."""
    p = Path(path)
    if p.is_dir() and (p / "sync.csv").exists():
        return bode_from_tables(p, label)
    result, cascade = process_for_compare(find_recording(p))
    if not any(math.isfinite(w.speed_hz) for w in result.windows):
        raise ValueError(f"{p}: no window of the recording gave a speed")
    return bode_from_result(result, label, cascade=cascade)


# --------------------------------------------------------------------------- pairing


def pair_with_prediction(measured: BodeSet, predicted: BodeSet) -> list[dict[str, Any]]:
    """Each measured point with the prediction at its speed (``compare.csv`` rows).

    The predicted phasors are interpolated in the complex plane between the
    two sweep points that bracket the measured speed
    (:func:`postproc.baseline.pair_by_speed`, tolerance = the largest step of
    the predicted sweep), so amplitude and phase are paired consistently;
    outside the predicted speed range the row has NaNs and says why.
    """
    from postproc.baseline import pair_by_speed
    from postproc.phase import compensate_phase_deg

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
        pred_phase = np.degrees(np.angle(match.phasor))
        pred_comp = compensate_phase_deg(pred_phase, predicted.zeta_deg[role])
        for i, row in enumerate(rows):
            row[f"meas_amp_{role}_um"] = abs(measured.phasor_m[role][i]) * 1e6
            row[f"pred_amp_{role}_um"] = abs(match.phasor[i]) * 1e6
            row[f"meas_phase_comp_{role}_deg"] = measured.phase_comp_deg[role][i]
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
    from dataclasses import replace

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


def plot_bode_overlay(sets: Sequence[BodeSet], plane: str, path: str | Path, *,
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
            phase = _display_phase(b.phase_comp_deg[role])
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
        lo, hi = _phase_limits(shown[col])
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


def plot_cascades(sets: Sequence[BodeSet], role: str, path: str | Path, *,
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
        mesh = ax.pcolormesh(_edges(c.freq_hz[:m]), _edges(spd), amp, norm=norm,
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


def _display_phase(phase_comp_deg: np.ndarray) -> np.ndarray:
    """Compensated phase for the plot, unwrapped along speed.

    The points are in speed order; the curve is made continuous (no 360° jumps
    where, e.g., runout makes a low-speed "lag" a small lead) and shifted by a
    whole number of turns so its fastest point lies in (−360°, 0].  compare.csv
    keeps every phase in (−360°, 0].
    """
    p = np.asarray(phase_comp_deg, dtype=np.float64).copy()
    ok = np.isfinite(p)
    if not ok.any():
        return p
    p[ok] = np.degrees(np.unwrap(np.radians(p[ok])))
    last = p[ok][-1]
    p[ok] -= 360.0 * np.ceil(last / 360.0)  # last point into (−360, 0]
    return p


def _phase_limits(axes_curves: Sequence[np.ndarray]) -> tuple[float, float]:
    vals = np.concatenate([c[np.isfinite(c)] for c in axes_curves] or [np.zeros(0)])
    if vals.size == 0:
        return -360.0, 0.0
    lo = min(-360.0, 45.0 * np.floor(vals.min() / 45.0))
    hi = max(0.0, 45.0 * np.ceil(vals.max() / 45.0))
    return float(lo), float(hi)


def _edges(c: np.ndarray) -> np.ndarray:
    """Cell edges around sorted centres (half way between neighbours)."""
    c = np.asarray(c, dtype=np.float64)
    if c.size == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[2 * c[0] - mid[0]], mid, [2 * c[-1] - mid[-1]]])


# --------------------------------------------------------------------------- command


def write_csv(rows: Sequence[Mapping[str, Any]], path: str | Path) -> Path:
    """Write rows (union of their keys, first-seen order) as CSV."""
    keys: list[str] = []
    for row in rows:
        keys += [k for k in row if k not in keys]
    path = Path(path)
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for row in rows:
            w.writerow({k: _fmt(row.get(k, "")) for k in keys})
    return path


def _fmt(v: Any) -> Any:
    if isinstance(v, float | np.floating):
        v = float(v)
        return "nan" if math.isnan(v) else f"{v:.6g}"
    return v


def compare(measured: str | Path, simulated: str | Path, out: str | Path) -> list[Path]:
    """Write the comparison figures and ``compare.csv`` into ``out``; returns the paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    meas = load_bode(measured, "measured")
    pred = load_bode(simulated, "predicted")
    written = [write_csv(pair_with_prediction(meas, pred), out / "compare.csv")]
    for plane in PLANES:
        if plane in meas.major_m or plane in pred.major_m:
            name = f"compare_bode_{plane.lower()}.png"
            written.append(plot_bode_overlay([meas, pred], plane, out / name))
    for role in ("FH", "FV"):
        if role in meas.roles and role in pred.roles:
            written.append(plot_cascades([meas, pred], role, out / f"compare_cascade_{role}.png"))
    return written


def add_subparser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``postproc compare`` on the subcommand set ``sub``."""
    p = sub.add_parser(
        "compare",
        help="measured vs simulated: Bode plots overlaid, cascades side by side",
        description=(
            "Overlay the measured and the predicted (orbit simulator) 1X Bode plots on the same "
            "axes (amplitude 0-pk µm and compensated phase vs krpm), draw their cascades side by "
            "side, and write compare.csv pairing each measured point with the prediction at its "
            "speed. MEASURED and SIMULATED are recordings (.h5) or folders holding one "
            "(postproc process / rigsim sweep output)."
        ),
    )
    p.add_argument("measured", type=Path, help="measured recording or folder")
    p.add_argument("simulated", type=Path, help="simulated recording (rigsim sweep) or folder")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.set_defaults(func=_cmd_compare)
    return p


def _cmd_compare(args: argparse.Namespace) -> int:
    for path in compare(args.measured, args.simulated, args.out):
        print(f"wrote {path}")
    return 0
