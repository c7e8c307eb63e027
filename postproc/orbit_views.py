"""Orbit views from arrays: nX-filtered and averaged orbits, gallery, centerline, polar.

Every figure function takes arrays (phasors, speeds, samples, edges) and
returns a :class:`matplotlib.figure.Figure` (object API, no pyplot state).
Conventions, as in :mod:`postproc.plots`: displacements in metres in, µm
shown; X horizontal to the right, Y vertical up, so the rotation (+Z, from
+X toward +Y) and forward whirl run counter-clockwise; Front plane blue, Rear
red.  Every orbit carries the **keyphasor dot** (the rotor position at the
tach rising edge, θ = 0) and arrows in its direction of travel.

* :func:`synchronous_average` / :func:`averaged_orbit` -- the unfiltered
  orbit averaged over the revolutions on the rotor angle (keeps every
  synchronous order, averages out the non-synchronous content and noise).
* :func:`nx_orbit_figure` -- one snapshot: 1X, 2X, 1X+2X from phasors
  (:func:`postproc.orbit.filtered_orbit`) and the unfiltered averaged orbit
  over the raw one.
* :func:`orbit_gallery_figure` -- small multiples across speeds on one page,
  one common scale (the growth through a critical speed reads at a glance).
* :func:`centerline_clearance_figure` -- the shaft centerline inside the
  clearance circle (:func:`centerline_in_clearance` places it).
* :func:`polar_speed_figure` -- polar plot of a phasor vs speed with speed
  labels along the curve.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from postproc.orbit import Orbit, ellipse_from_phasors, filtered_orbit, raw_orbit
from postproc.plots import (
    PLANE_COLOUR,
    _order_label,
    arc_marks,
    quiet_angle_deg,
    set_title,
    spaced_marks,
)

__all__ = [
    "averaged_orbit",
    "centerline_clearance_figure",
    "centerline_in_clearance",
    "draw_orbit",
    "arc_marks",
    "nice_speed_marks",
    "nx_orbit_figure",
    "orbit_gallery_figure",
    "polar_speed_figure",
    "synchronous_average",
]

UM = 1e6


# --------------------------------------------------------------------------- computations


def synchronous_average(x: np.ndarray, fs: float, edges_s: np.ndarray, *,
                        points_per_rev: int = 256, max_revs: int | None = None
                        ) -> tuple[np.ndarray, int]:
    """Average of ``x`` over its revolutions, resampled on the rotor angle.

    Revolution k spans tach edges ``e_k … e_{k+1}`` (sub-sample times, s from
    the first sample); each is sampled at ``points_per_rev`` equal angle
    steps, the angle taken linear in time within a revolution, by linear
    interpolation.  ``max_revs`` keeps the last revolutions only.

    Returns
    -------
    average, n_revs
        ``points_per_rev + 1`` values from θ = 0 to 2π (closed), and the
        revolutions averaged.

    Raises
    ------
    ValueError
        With fewer than two edges inside the signal.
    """
    arr = np.asarray(x, dtype=np.float64)
    e = np.asarray(edges_s, dtype=np.float64)
    e = e[(e >= 0) & (e * fs <= arr.size - 1)]
    if e.size < 2:
        raise ValueError(f"a synchronous average needs 2 tach edges inside the signal, got {e.size}")
    if max_revs is not None:
        e = e[-(max_revs + 1):]
    frac = np.arange(points_per_rev + 1) / points_per_rev
    t = e[:-1, None] + frac[None, :] * np.diff(e)[:, None]
    vals = np.interp(t.ravel() * fs, np.arange(arr.size), arr).reshape(t.shape)
    return vals.mean(axis=0), int(t.shape[0])


def averaged_orbit(x: np.ndarray, y: np.ndarray, fs: float, edges_s: np.ndarray, *,
                   points_per_rev: int = 256, speed_hz: float = math.nan,
                   remove_mean: bool = True) -> Orbit:
    """The unfiltered orbit of a probe pair, synchronously averaged (``kind="averaged"``).

    The keyphasor is the first point (θ = 0).  ``speed_hz`` only puts a time
    axis on the points (NaN: from the mean edge spacing).
    """
    ax_, n = synchronous_average(x, fs, edges_s, points_per_rev=points_per_rev)
    ay_, _ = synchronous_average(y, fs, edges_s, points_per_rev=points_per_rev)
    if remove_mean:
        ax_ = ax_ - ax_[:-1].mean()
        ay_ = ay_ - ay_[:-1].mean()
    e = np.asarray(edges_s, dtype=np.float64)
    f = speed_hz if math.isfinite(speed_hz) else (e.size - 1) / (e[-1] - e[0])
    t = np.arange(points_per_rev + 1) / (points_per_rev * f)
    return Orbit(t_s=t, x=ax_, y=ay_, key_t_s=t[:1], key_index=np.zeros(1), key_x=ax_[:1],
                 key_y=ay_[:1], kind="averaged", orders=())


def centerline_in_clearance(x_m: np.ndarray, y_m: np.ndarray, speed_hz: np.ndarray,
                            clearance_m: float, *, rest_xy_m: tuple[float, float] | None = None
                            ) -> tuple[np.ndarray, np.ndarray, int]:
    """Centerline positions moved into the bearing frame (centre of the clearance circle at 0).

    The probes measure position changes, not where the bearing centre is.
    The slowest snapshot is taken to rest on the bottom of the bearing,
    ``(0, −C)`` (gravity pulls along −Y), unless ``rest_xy_m`` gives where it
    is; every position moves by the same offset.

    Returns
    -------
    x, y, anchor
        Shifted positions (m) and the index of the snapshot placed at the rest point.
    """
    x = np.asarray(x_m, dtype=np.float64)
    y = np.asarray(y_m, dtype=np.float64)
    s = np.asarray(speed_hz, dtype=np.float64)
    if not (math.isfinite(clearance_m) and clearance_m > 0):
        raise ValueError(f"clearance_m must be > 0 and finite, got {clearance_m!r}")
    ok = np.isfinite(x) & np.isfinite(y) & np.isfinite(s)
    if not ok.any():
        raise ValueError("no snapshot has a finite speed and position")
    anchor = int(np.flatnonzero(ok)[np.argmin(s[ok])])
    rx, ry = rest_xy_m if rest_xy_m is not None else (0.0, -clearance_m)
    return x - x[anchor] + rx, y - y[anchor] + ry, anchor


def nice_speed_marks(speed_hz: np.ndarray, n: int = 6) -> np.ndarray:
    """Round speeds (krpm) spread over the range, about ``n`` of them (1, 2, 5 × 10^k steps)."""
    s = np.asarray(speed_hz, dtype=np.float64)
    s = s[np.isfinite(s)] * 0.06
    if s.size == 0:
        return np.zeros(0)
    lo, hi = float(s.min()), float(s.max())
    if hi <= lo:
        return np.array([lo])
    raw = (hi - lo) / max(n, 1)
    mag = 10.0 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1, 2, 5, 10) if m * mag >= raw)
    return np.arange(math.ceil(lo / step) * step, hi + 1e-9, step)


# --------------------------------------------------------------------------- drawing


def draw_orbit(ax: Axes, orbit: Orbit, *, colour: str = "black", label: str = "",
               lw: float = 1.6, style: str = "-", keyphasor: bool = True, arrows: int = 2,
               scale: float = UM) -> None:
    """Draw ``orbit`` on ``ax`` with its keyphasor dot and ``arrows`` direction arrows."""
    x, y = orbit.x * scale, orbit.y * scale
    ax.plot(x, y, style, color=colour, lw=lw, label=label)
    n = x.size
    span = max(n // 40, 1)
    for k in range(arrows):
        i = min(int((0.3 + k / arrows) % 1.0 * (n - 1)), n - span - 1)
        ax.annotate("", (x[i + span], y[i + span]), (x[i], y[i]),
                    arrowprops={"arrowstyle": "-|>", "color": colour, "lw": lw,
                                "mutation_scale": 14})
    if keyphasor and orbit.key_x.size:
        ax.plot(orbit.key_x[:1] * scale, orbit.key_y[:1] * scale, "o", ms=8, mfc="white",
                mec=colour, mew=2.0, zorder=5)


def _square(ax: Axes, half: float) -> None:
    ax.set_xlim(-half, half)
    ax.set_ylim(-half, half)
    ax.set_aspect("equal")
    ax.axhline(0, color="#bbbbbb", lw=0.6, zorder=0)
    ax.axvline(0, color="#bbbbbb", lw=0.6, zorder=0)
    ax.grid(True, alpha=0.25)


def _half_range(orbits: Sequence[Orbit], scale: float = UM) -> float:
    m = max((float(np.nanmax(np.hypot(o.x, o.y))) for o in orbits if o.x.size), default=1.0)
    if not (math.isfinite(m) and m > 0):
        m = 1.0
    return 1.15 * m * scale


def _key_legend(ax: Axes) -> None:
    ax.plot([], [], "o", ms=7, mfc="white", mec="black", mew=1.8, label="keyphasor (tach edge)")
    ax.legend(fontsize=7, loc="upper right", framealpha=0.85)


def nx_orbit_figure(phasors_x: Mapping[float, complex], phasors_y: Mapping[float, complex],
                    speed_hz: float, *, x: np.ndarray | None = None, y: np.ndarray | None = None,
                    fs: float = math.nan, edges_s: np.ndarray | None = None,
                    plane: str = "Front", title: str = "") -> Figure:
    """One snapshot's orbits: 1X, 2X, 1X+2X from phasors, and the unfiltered averaged orbit.

    Parameters
    ----------
    phasors_x, phasors_y
        Phasors by order (m, measurement convention), needing 1 and 2.
    speed_hz
        Snapshot speed.
    x, y, fs, edges_s
        The snapshot's samples (m), sample rate and tach edges (s) for the
        unfiltered panel (raw 2 revolutions in grey, synchronous average on
        top); omitted: three panels.
    """
    colour = PLANE_COLOUR.get(plane, "black")
    panels: list[tuple[str, list[tuple[Orbit, str, str, float]]]] = []
    for orders in ((1.0,), (2.0,), (1.0, 2.0)):
        o = filtered_orbit(phasors_x, phasors_y, orders=orders, speed_hz=speed_hz)
        name = "+".join(_order_label(k) for k in orders)
        what = f"{name} filtered"
        if len(orders) == 1:
            e = ellipse_from_phasors(phasors_x[orders[0]], phasors_y[orders[0]])
            what += f" (major {e.major * UM:.2f} µm, {e.direction})"
        panels.append((what, [(o, colour, name, 1.8)]))
    if x is not None and y is not None and edges_s is not None and math.isfinite(fs):
        avg = averaged_orbit(x, y, fs, edges_s, speed_hz=speed_hz)
        layers = []
        try:
            raw = raw_orbit(x, y, fs, edges_s, revs=min(2, np.asarray(edges_s).size - 1))
            layers.append((raw, "#aaaaaa", "raw, 2 revs", 0.8))
        except ValueError:
            pass
        n_revs = int(np.asarray(edges_s).size - 1)
        layers.append((avg, "black", f"sync. average of {n_revs} revs", 1.8))
        panels.append(("unfiltered", layers))
    half = _half_range([o for _, layers in panels for o, *_ in layers])
    fig = Figure(figsize=(3.9 * len(panels) + 0.4, 4.5), layout="constrained")
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    for ax, (name, layers) in zip(axes, panels, strict=True):
        for o, c, lab, lw in layers:
            draw_orbit(ax, o, colour=c, label=lab, lw=lw, keyphasor=o.kind != "raw",
                       arrows=0 if o.kind == "raw" else 2)
        _square(ax, half)
        set_title(ax, name, fontsize=11)
        ax.set_xlabel("X, horizontal (µm)")
        _key_legend(ax)
    axes[0].set_ylabel("Y, vertical (µm)")
    fig.suptitle(title or (f"{plane} plane orbits at {speed_hz * 0.06:.1f} krpm, mean removed "
                           "(arrows: direction of travel; one scale for all panels)"),
                 color=colour)
    return fig


def orbit_gallery_figure(speed_hz: Sequence[float], phasors_x: Sequence[Mapping[float, complex]],
                         phasors_y: Sequence[Mapping[float, complex]], *,
                         orders: tuple[float, ...] = (1.0,), plane: str = "Front",
                         ncols: int = 4, title: str = "") -> Figure:
    """Small multiples of the filtered orbit across speeds, on one page and one scale.

    Snapshots are shown in order of decreasing speed (a coast-down read left
    to right, top to bottom); each panel names its speed and the 1X major
    semi-axis.  Snapshots missing an order are left out.
    """
    colour = PLANE_COLOUR.get(plane, "black")
    items = []
    for s, px, py in zip(speed_hz, phasors_x, phasors_y, strict=True):
        if not math.isfinite(s) or not all(
                o in px and o in py and np.isfinite(px[o]) and np.isfinite(py[o]) for o in orders):
            continue
        items.append((float(s), filtered_orbit(px, py, orders=orders, speed_hz=s), px, py))
    items.sort(key=lambda it: -it[0])
    n = max(len(items), 1)
    ncols = min(ncols, n)
    nrows = int(math.ceil(n / ncols))
    fig = Figure(figsize=(2.6 * ncols + 0.3, 2.75 * nrows + 0.7), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False, sharex=True, sharey=True).ravel()
    half = _half_range([it[1] for it in items]) if items else 1.0
    for ax, (s, orb, px, py) in zip(axes, items, strict=False):
        draw_orbit(ax, orb, colour=colour, lw=1.4, arrows=1)
        _square(ax, half)
        major = ellipse_from_phasors(px[orders[0]], py[orders[0]]).major * UM
        set_title(ax, f"{s * 0.06:.1f} krpm", fontsize=10)
        ax.text(0.03, 0.04, f"{major:.1f} µm", transform=ax.transAxes, fontsize=8,
                color="#444444")
    for ax in axes[len(items):]:
        ax.set_visible(False)
    if not items:
        axes[0].set_visible(True)
        axes[0].text(0.5, 0.5, "no snapshot with these orders", ha="center",
                     transform=axes[0].transAxes)
    for ax in axes.reshape(nrows, ncols)[:, 0]:
        ax.set_ylabel("Y (µm)")
    for ax in axes.reshape(nrows, ncols)[-1, :]:
        ax.set_xlabel("X (µm)")
    name = "+".join(_order_label(o) for o in orders)
    fig.suptitle(title or (f"{plane} plane {name} orbits vs speed (one scale, ±{half:.0f} µm; "
                           "○ keyphasor, arrow: direction; corner: major semi-axis)"),
                 color=colour, fontsize=11)
    return fig


def centerline_clearance_figure(x_m: np.ndarray, y_m: np.ndarray, speed_hz: np.ndarray,
                                clearance_m: float, *, plane: str = "Front",
                                rest_xy_m: tuple[float, float] | None = None, n_labels: int = 8,
                                title: str = "") -> Figure:
    """Shaft centerline inside the clearance circle, and zoomed, with speed labels (krpm).

    ``x_m, y_m`` are mean positions per snapshot (m; any zero), placed by
    :func:`centerline_in_clearance`; ``clearance_m`` is the radial clearance.
    Left: the whole bearing; right: the path enlarged, labelled along its length.
    """
    colour = PLANE_COLOUR.get(plane, "black")
    xs, ys, anchor = centerline_in_clearance(x_m, y_m, speed_hz, clearance_m, rest_xy_m=rest_xy_m)
    s = np.asarray(speed_hz, dtype=np.float64)
    ok = np.isfinite(xs) & np.isfinite(ys) & np.isfinite(s)
    order = np.flatnonzero(ok)[np.argsort(s[ok], kind="stable")]
    px, py = xs[order] * UM, ys[order] * UM
    fig = Figure(figsize=(11.0, 5.4), layout="constrained")
    ax_c, ax_z = fig.subplots(1, 2)
    c_um = clearance_m * UM
    th = np.linspace(0, 2 * np.pi, 361)
    for ax in (ax_c, ax_z):
        ax.fill(c_um * np.cos(th), c_um * np.sin(th), color="#f2f2f2", zorder=0)
        ax.plot(c_um * np.cos(th), c_um * np.sin(th), "-", color="#555555", lw=1.2,
                label=f"clearance circle (C = {c_um:.0f} µm radial)")
        ax.plot(px, py, "-", color=colour, lw=1.6, marker=".", ms=4,
                label="centerline (slow → fast)")
        ax.plot(xs[anchor] * UM, ys[anchor] * UM, "s", color=colour, ms=7,
                label=f"slowest snapshot ({s[anchor] * 0.06:.1f} krpm) at the rest point")
        ax.set_aspect("equal")
        ax.grid(True, alpha=0.25)
        ax.set_xlabel("X, horizontal (µm, bearing centre 0)")
    ax_c.plot(0, 0, "+", color="#555555", ms=10, mew=1.2)
    lim = 1.1 * c_um
    ax_c.set_xlim(-lim, lim)
    ax_c.set_ylim(-lim, lim)
    ax_c.set_ylabel("Y, vertical (µm)")
    ax_c.legend(fontsize=8, loc="upper right")
    set_title(ax_c, "in the bearing")
    for j in arc_marks(px, py, n_labels):
        ax_z.annotate(f"{s[order][j] * 0.06:.0f}", (px[j], py[j]), fontsize=9, color=colour,
                      xytext=(6, -3), textcoords="offset points",
                      bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.8})
    span = max(float(np.ptp(px)), float(np.ptp(py)), 0.05 * c_um)
    cx, cy = 0.5 * (px.max() + px.min()), 0.5 * (py.max() + py.min())
    ax_z.set_xlim(cx - 0.65 * span, cx + 0.65 * span)
    ax_z.set_ylim(cy - 0.65 * span, cy + 0.65 * span)
    set_title(ax_z, "enlarged (labels: krpm)")
    fig.suptitle(title or f"{plane} shaft centerline", color=colour)
    return fig


def polar_speed_figure(speed_hz: np.ndarray, phasors: Mapping[str, np.ndarray], *,
                       colours: Mapping[str, str] | None = None,
                       styles: Mapping[str, str] | None = None, n_labels: int = 7,
                       title: str = "") -> Figure:
    """Polar plot of phasors vs speed (amplitude µm 0-pk, lag clockwise), speed labels on the curve.

    Parameters
    ----------
    speed_hz
        Speed per snapshot.
    phasors
        Curve label → complex phasor per snapshot (m), already compensated if
        wanted (:func:`postproc.phase.compensate_phase_deg`).
    n_labels
        About this many round speeds (krpm) are marked with a dot and a label.
    """
    s = np.asarray(speed_hz, dtype=np.float64)
    fig = Figure(figsize=(6.6, 6.4), layout="constrained")
    ax = fig.add_subplot(projection="polar")
    ax.set_theta_zero_location("E")
    ax.set_theta_direction(-1)      # lag grows clockwise: the angle drawn is −phase
    palette = ("#1f5fbf", "#c8102e", "#2a9d3f", "#7a3fb0")
    curves = [np.asarray(p, dtype=np.complex128) for p in phasors.values()]
    r_top = max((float(np.nanmax(np.abs(p), initial=0.0)) * UM for p in curves), default=0.0)
    taken: list[tuple[float, float]] = []
    drawn_th, drawn_r = [], []
    for k, (name, p) in enumerate(zip(phasors, curves, strict=True)):
        ok = np.isfinite(s) & np.isfinite(p)
        order = np.flatnonzero(ok)[np.argsort(s[ok], kind="stable")]
        th = -np.angle(p[order])
        r = np.abs(p[order]) * UM
        drawn_th.append(th)
        drawn_r.append(r)
        c = (colours or {}).get(name, palette[k % len(palette)])
        ax.plot(th, r, (styles or {}).get(name, "-"), color=c, lw=1.4, label=name)
        for j in spaced_marks(r * np.cos(th), r * np.sin(th), n_labels, taken, 0.08 * r_top):
            ax.plot(th[j], r[j], "o", color=c, ms=4)
            ax.annotate(f"{s[order][j] * 0.06:.0f}", (th[j], r[j]), fontsize=8, color=c,
                        xytext=(4, 4), textcoords="offset points",
                        bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none",
                              "alpha": 0.7})
    if drawn_th:
        ax.set_rlabel_position(quiet_angle_deg(np.concatenate(drawn_th), np.concatenate(drawn_r)))
    ax.set_thetagrids(np.arange(0, 360, 45), [f"−{d}°" if d else "0°" for d in range(0, 360, 45)])
    ax.legend(loc="lower left", bbox_to_anchor=(-0.12, -0.12), fontsize=8)
    set_title(ax, title or "Polar plot: µm 0-pk, lag clockwise (labels: krpm)", fontsize=10)
    return fig
