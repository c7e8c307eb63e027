"""Figures of a processed recording (matplotlib, no pyplot state, no Qt).

Every function takes result data (:class:`postproc.results.ProcessResult`,
:class:`postproc.spectra.Cascade`) and returns a
:class:`matplotlib.figure.Figure`; :func:`save` writes one as
PNG (for the report) and SVG (vector, for papers); :mod:`postproc.figures`
draws and saves all of a processed recording's.  The figure code holds no
computation beyond unit conversion and sorting.

Conventions: speed axes in krpm, amplitudes 0-peak in µm, phases in degrees
(negative = lag, after the sensor-orientation correction), Front plane blue
and Rear plane red everywhere; horizontal probes solid, vertical dashed, the
ellipse major axis dotted.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure
from matplotlib.ticker import AutoLocator

from postproc.model import PLANES
from postproc.orbit import filtered_orbit, raw_orbit
from postproc.phase import (
    compensate_phase_deg,
    display_unwrap,
    phasor_phase_deg,
    runs_with_main,
)
from postproc.spectra import Cascade, pool_bins

if TYPE_CHECKING:  # pragma: no cover
    from postproc.results import ProcessResult

PLANE_COLOUR = {"Front": "#1f5fbf", "Rear": "#c8102e"}
"""Front blue, Rear red (the rig's colour code), used by every figure."""

ROLE_PLANE = {"FH": "Front", "FV": "Front", "RH": "Rear", "RV": "Rear"}
ROLE_STYLE = {"FH": "-", "FV": "--", "RH": "-", "RV": "--"}
ROLE_LABEL = {"FH": "FH (front horizontal)", "FV": "FV (front vertical)",
              "RH": "RH (rear horizontal)", "RV": "RV (rear vertical)"}
MAJOR_STYLE = ":"

ORDER_LINES = (0.5, 1.0, 2.0, 3.0, 6.0)
"""Order lines drawn on cascades and waterfalls (6X: the turbine blades)."""


def _order_label(o: float) -> str:
    return f"{o:g}X"


def _finite(*arrays: np.ndarray) -> np.ndarray:
    ok = np.ones(np.shape(arrays[0]), dtype=bool)
    for a in arrays:
        ok &= np.isfinite(a)
    return ok


def _segments(speed: np.ndarray) -> list[tuple[np.ndarray, bool]]:
    """The windows (time order) split at the top speed: (indices, is_main) pairs.

    A coast-down test has a short run-up before the top speed and the
    coast-down after it; joining them with one line draws nonsense, so they
    are drawn as separate curves, the main one (:func:`postproc.phase.runs_with_main`)
    in full colour and in the legend, the other faint -- as the live Bode view does.
    """
    return runs_with_main(speed)


DENSE_POINTS = 300
"""Curves with more points are rasterised in vector files (SVG/PDF): thousands of
markers as vector elements make a slow, megabyte SVG and look no better."""


BARS_LABEL = "_error bars"
"""Label of the lines that draw error bars (the leading ``_`` keeps them out of legends)."""


def _curve(ax, x: np.ndarray, y: np.ndarray, style: str, colour: str, label: str,
           speed: np.ndarray, err: np.ndarray | None = None, **kw) -> None:
    """Plot y vs x per run (see :func:`_segments`), NaN points dropped.

    ``err``: ± error bars (same units as ``y``; NaN = none) drawn by
    :func:`_vertical_bars`.
    """
    for part, main in _segments(speed):
        xs, ys = x[part], y[part]
        ok = np.isfinite(xs) & np.isfinite(ys)
        xs, ys = xs[ok], ys[ok]
        dense = xs.size > DENSE_POINTS
        ax.plot(xs, ys, style, color=colour, label=label if main else None,
                alpha=1.0 if main else 0.3, rasterized=dense, **kw)
        if err is not None:
            e = err[part][ok]
            has = np.isfinite(e) & (e > 0)
            if has.any():
                _vertical_bars(ax, xs[has], ys[has] - e[has], ys[has] + e[has], colour,
                               alpha=0.6 if main else 0.2, rasterized=dense)


def _vertical_bars(ax, x: np.ndarray, lo: np.ndarray, hi: np.ndarray, colour: str, *,
                   alpha: float, rasterized: bool) -> None:
    """Vertical bars from ``lo`` to ``hi`` at ``x``, drawn as one line with NaN between bars.

    One path instead of a collection of one path per bar (``Axes.vlines``):
    a collection builds a masked array and a path per bar, about 0.1 s for
    the 2 × 600 bars of a Bode figure, and transforms each path again at
    draw time.  The bars count in the data limits, as error bars should.
    """
    n = x.size
    xs = np.full((n, 3), np.nan)
    ys = np.full((n, 3), np.nan)
    xs[:, 0] = xs[:, 1] = x
    ys[:, 0], ys[:, 1] = lo, hi
    ax.plot(xs.ravel(), ys.ravel(), "-", color=colour, lw=0.7, alpha=alpha,
            solid_capstyle="butt", rasterized=rasterized, label=BARS_LABEL)


def _arrays(result: ProcessResult, role: str, order: float) -> tuple[np.ndarray, ...]:
    """(speed krpm, amp µm, compensated phase deg in (−360, 0]) over the windows."""
    speed = result.speed_hz * 0.06
    p = result.phasors(role, order)
    return speed, np.abs(p) * 1e6, compensate_phase_deg(phasor_phase_deg(p), result.zeta_deg[role])


def phase_limits(curves: Sequence[np.ndarray]) -> tuple[float, float]:
    """Phase axis limits for display-unwrapped curves: at least (−360°, 0], in 45° steps."""
    vals = np.concatenate([c[np.isfinite(c)] for c in curves] or [np.zeros(0)])
    if vals.size == 0:
        return -360.0, 0.0
    lo = min(-360.0, 45.0 * np.floor(vals.min() / 45.0))
    hi = max(0.0, 45.0 * np.ceil(vals.max() / 45.0))
    return float(lo), float(hi)


def _title(result: ProcessResult, what: str) -> str:
    test = result.metadata.get("test_id") or Path(result.source).name
    return f"{what} — {test} ({result.options.method} estimator)"


def _note_runs(fig: Figure, result: ProcessResult) -> None:
    """Say which curves are faint when the data hold a run-up and a coast-down."""
    speed = np.array([w.speed_hz for w in result.windows])
    if len(_segments(speed)) > 1:
        fig.suptitle(fig.get_suptitle() + "\n(faint curves: the other run, i.e. the run-up "
                     "before or the coast-down after the top speed)", fontsize=11)


def _planes(result: ProcessResult) -> list[str]:
    return [p for p, (x, y) in PLANES.items() if x in result.roles or y in result.roles]


def set_title(ax, text: str, **kw) -> None:
    """``ax.set_title(text, **kw)`` at a fixed height, not auto-placed.

    An auto-placed title is moved above any tick labels on top of the axes,
    which makes matplotlib measure the axes' tick labels once more at every
    draw (~15 ms per cartesian axes, ~30 ms per polar one).  The cartesian
    axes here keep their ticks at the bottom and left: the title sits on the
    top edge (``y=1``), where it would land anyway.  A polar axes has an angle
    label above its top: the title is lifted by that label's height (1.6 × its
    font size, the label's box with its descent) and the tick pad.
    """
    if ax.name == "polar" and "pad" not in kw:
        from matplotlib import rcParams
        from matplotlib.font_manager import FontProperties

        label_pt = FontProperties(size=rcParams["xtick.labelsize"]).get_size_in_points()
        kw["pad"] = rcParams["axes.titlepad"] + rcParams["xtick.major.pad"] + 1.6 * label_pt
    ax.set_title(text, y=1.0, **kw)


def fixed_layout(fig: Figure, *, left: float = 0.8, right: float = 0.3, bottom: float = 0.6,
                 top: float = 0.45, wspace: float = 0.2, hspace: float = 0.2) -> None:
    """Place the subplot grid with fixed margins (inches), instead of a layout engine.

    A constrained layout measures every tick label and title at each save,
    about half the time of a figure; the figures of every run have a known
    shape, so their margins are fixed here.  ``top`` is the margin above the
    axes titles' row without a suptitle; each suptitle line adds 0.22 in.
    ``wspace``/``hspace`` are fractions of the mean axes width/height
    (:meth:`matplotlib.figure.Figure.subplots_adjust`).  Call it before
    ``colorbar(ax=[...])`` of several axes (which moves them).
    """
    w, h = fig.get_size_inches()
    title = fig.get_suptitle()
    top_in = top + (0.22 * (title.count("\n") + 1) + 0.1 if title else 0.0)
    fig.subplots_adjust(left=left / w, right=1 - right / w, bottom=bottom / h,
                        top=1 - top_in / h, wspace=wspace, hspace=hspace)


# --------------------------------------------------------------------------- Bode / polar


def bode_figure(result: ProcessResult, order: float = 1.0) -> Figure:
    """Amplitude and compensated phase vs speed; FH, FV, major axis; Front and Rear."""
    planes = _planes(result)
    fig = Figure(figsize=(6.0 * len(planes) + 1, 7.5))
    axes = fig.subplots(2, len(planes), sharex=True, squeeze=False)
    for col, plane in enumerate(planes):
        colour = PLANE_COLOUR[plane]
        ax_a, ax_p = axes[0, col], axes[1, col]
        shown: list[np.ndarray] = []
        for role in PLANES[plane]:
            if role not in result.roles:
                continue
            s, a, ph = _arrays(result, role, order)
            _curve(ax_a, s, a, ROLE_STYLE[role], colour, ROLE_LABEL[role], s, marker=".", ms=3,
                   lw=1.2)
            shown.append(display_unwrap(ph, s))
            _curve(ax_p, s, shown[-1], ROLE_STYLE[role], colour, ROLE_LABEL[role], s,
                   err=np.degrees(result.phase_unc_rad(role, order)), marker=".", ms=3, lw=1.2)
        if all(r in result.roles for r in PLANES[plane]):
            s = result.speed_hz * 0.06
            _curve(ax_a, s, result.major_m(plane, order) * 1e6, MAJOR_STYLE, "black",
                   f"{plane} major axis", s, lw=1.8)
        set_title(ax_a, f"{plane} plane, {_order_label(order)}")
        ax_a.set_ylabel(f"{_order_label(order)} amplitude (µm, 0-pk)")
        ax_p.set_ylabel("phase vs imbalance (deg, − = lag; bars ±1σ)")
        ax_p.set_xlabel("speed (krpm)")
        lo, hi = phase_limits(shown)
        ax_p.set_ylim(lo, hi)
        ax_p.set_yticks(np.arange(lo, hi + 1, 90))
        for ax in (ax_a, ax_p):
            ax.grid(True, alpha=0.3)
            ax.legend(loc="best", fontsize=8)
        ax_a.set_ylim(bottom=0)
    fig.suptitle(_title(result, f"Bode plot {_order_label(order)}"))
    _note_runs(fig, result)
    fixed_layout(fig, left=0.75, right=0.25, bottom=0.55, top=0.35, wspace=0.17, hspace=0.08)
    return fig


def _angular_bars(ax, theta: np.ndarray, r: np.ndarray, unc_rad: np.ndarray, colour: str) -> None:
    """±1σ phase error bars on a polar plot: arcs of radius r from θ−u to θ+u.

    The arcs are sampled here (7 points each) and drawn as one line in data
    coordinates, NaN between arcs: the polar transform runs once on one path
    at draw time, instead of once per arc for a collection (and once more per
    arc for its data limits).  The bars lie at the radii of their points, so
    they do not change the axes limits.
    """
    has = np.isfinite(unc_rad) & (unc_rad > 0) & np.isfinite(theta) & np.isfinite(r)
    n = int(has.sum())
    if not n:
        return
    steps = np.linspace(-1.0, 1.0, 7)
    th = np.full((n, steps.size + 1), np.nan)
    rr = np.full((n, steps.size + 1), np.nan)
    th[:, :-1] = theta[has, None] + unc_rad[has, None] * steps[None, :]
    rr[:, :-1] = r[has, None]
    ax.plot(th.ravel(), rr.ravel(), "-", color=colour, lw=0.7, alpha=0.6,
            rasterized=n > DENSE_POINTS, scalex=False, scaley=False, label=BARS_LABEL)


def arc_marks(x: np.ndarray, y: np.ndarray, n: int = 7) -> np.ndarray:
    """Indices of about ``n`` points equally spaced along the path ``(x, y)``, both ends included.

    Labels placed by arc length stay apart where a curve moves and do not pile
    up where it lingers (speed marks at round krpm would, e.g. well above a
    critical speed, where the response hardly changes).
    """
    xa = np.asarray(x, dtype=np.float64)
    ya = np.asarray(y, dtype=np.float64)
    if xa.size == 0:
        return np.zeros(0, dtype=np.intp)
    arc = np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(xa), np.diff(ya)))))
    if arc[-1] <= 0:
        return np.array([0], dtype=np.intp)
    targets = np.linspace(0.0, arc[-1], max(n, 2))
    return np.unique(np.searchsorted(arc, targets).clip(0, xa.size - 1))


def spaced_marks(x: np.ndarray, y: np.ndarray, n: int, taken: list[tuple[float, float]],
                 min_dist: float) -> list[int]:
    """:func:`arc_marks` of the path, without those within ``min_dist`` of a label in ``taken``.

    ``taken`` holds the positions of the labels already placed on the same axes
    (other curves' included) and gains the kept ones, so the labels of two
    probes at the same speeds (e.g. both at the top speed, near the centre of a
    polar plot) do not print over each other.
    """
    kept = []
    for j in arc_marks(x, y, n):
        px, py = float(x[j]), float(y[j])
        if all(math.hypot(px - qx, py - qy) >= min_dist for qx, qy in taken):
            kept.append(int(j))
            taken.append((px, py))
    return kept


def quiet_angle_deg(theta: np.ndarray, radius: np.ndarray) -> float:
    """Middle (deg, the axes' own theta) of the 45° sector holding the least of the curves.

    Where a polar plot's radial tick labels go, so they do not sit on a curve or its labels.
    """
    th = np.asarray(theta, dtype=np.float64)
    r = np.asarray(radius, dtype=np.float64)
    ok = np.isfinite(th) & np.isfinite(r)
    if not ok.any():
        return 22.5
    # sectors between the 45° grid lines; a point counts by its radius (the labels run
    # from the centre outwards, so what is far out in a sector covers more of them)
    sector = np.minimum(np.floor(np.mod(np.rad2deg(th[ok]), 360.0) / 45.0), 7).astype(np.intp)
    weight = np.bincount(sector, weights=r[ok], minlength=8)
    return float(22.5 + 45.0 * int(np.argmin(weight)))


def polar_figure(result: ProcessResult, order: float = 1.0) -> Figure:
    """Polar plot of the compensated phasors per plane with krpm labels."""
    planes = _planes(result)
    fig = Figure(figsize=(5.5 * len(planes) + 1, 5.8))
    for col, plane in enumerate(planes):
        ax = fig.add_subplot(1, len(planes), col + 1, projection="polar")
        ax.set_theta_zero_location("E")
        ax.set_theta_direction(-1)  # lag grows clockwise
        colour = PLANE_COLOUR[plane]
        taken: list[tuple[float, float]] = []
        drawn_th, drawn_r = [], []
        curves = {r: _arrays(result, r, order) for r in PLANES[plane] if r in result.roles}
        r_top = max((float(np.nanmax(c[1], initial=0.0)) for c in curves.values()), default=0.0)
        for role, (s, a, ph) in curves.items():
            ok = _finite(s, a, ph)
            # theta_direction=-1 draws +angle clockwise; a lag (negative phase) must go
            # clockwise, so plot the lag −phase as the angle.
            th = np.deg2rad(-ph[ok])
            _curve(ax, np.deg2rad(-ph), a, ROLE_STYLE[role], colour, ROLE_LABEL[role], s,
                   marker=".", ms=3, lw=1.0)
            _angular_bars(ax, th, a[ok], result.phase_unc_rad(role, order)[ok], colour)
            # speed labels along the main run, equally spaced by arc length (they
            # do not pile up near the centre, where the low speeds linger)
            main = next(p for p, is_main in _segments(s) if is_main)
            main = main[ok[main]]
            drawn_th.append(th)
            drawn_r.append(a[ok])
            if main.size >= 2:
                r_m, th_m = a[main], np.deg2rad(-ph[main])
                for j in spaced_marks(r_m * np.cos(th_m), r_m * np.sin(th_m), 7, taken,
                                      0.08 * r_top):
                    ax.annotate(f"{s[main][j]:.0f}", (th_m[j], r_m[j]), fontsize=7,
                                color=colour, xytext=(3, 3), textcoords="offset points")
        if drawn_th:
            ax.set_rlabel_position(quiet_angle_deg(np.concatenate(drawn_th),
                                                   np.concatenate(drawn_r)))
        set_title(ax, f"{plane} plane {_order_label(order)}: µm 0-pk, lag in deg clockwise\n"
                  "(labels: krpm)", fontsize=9)
        ax.set_thetagrids(np.arange(0, 360, 45),
                          [f"−{d}°" if d else "0°" for d in range(0, 360, 45)])
        ax.legend(loc="lower left", bbox_to_anchor=(-0.1, -0.15), fontsize=8)
    fig.suptitle(_title(result, f"Polar plot {_order_label(order)}"))
    _note_runs(fig, result)
    fixed_layout(fig, left=0.55, right=0.35, bottom=0.8, top=0.75, wspace=0.35)
    return fig


# --------------------------------------------------------------------------- cascade / waterfall


SPECTRA_MAX_ORDER = 7.0
"""Cascades and waterfalls show frequencies up to this multiple of the top speed."""


def _fmax(cascade: Cascade) -> float:
    s = cascade.speed_hz[np.isfinite(cascade.speed_hz)]
    top = SPECTRA_MAX_ORDER * float(s.max()) if s.size else float(cascade.freq_hz[-1])
    return min(top, float(cascade.freq_hz[-1]))


class _FixedLogNorm(LogNorm):
    """A :class:`~matplotlib.colors.LogNorm` whose limits are set: autoscaling leaves them.

    ``LogNorm.autoscale_None`` takes the logarithm of the whole image to find
    limits even when both are set (and then keeps them); matplotlib calls it
    for each image and colour bar several times, ~10 ms per call on a
    spectra image.
    """

    def autoscale_None(self, A) -> None:
        if self.vmin is None or self.vmax is None:
            super().autoscale_None(A)


def _norm(*arrays: np.ndarray, scale: float = 1.0) -> LogNorm:
    """Log colour scale of three decades below the largest amplitude of ``arrays`` × ``scale``.

    Amplitudes are ≥ 0, so the largest finite value is the largest positive
    one: one NaN-skipping pass over each array as stored (e.g. float32 rows),
    no scaled float64 copy.  Without a positive finite value (or with an
    infinite one) the positive finite values are searched one by one (none:
    the scale ends at 1).
    """
    tops = [float(np.fmax.reduce(np.asarray(a), axis=None)) for a in arrays if np.size(a)]
    tops = [t for t in tops if not np.isnan(t)]
    top = max(tops) * scale if tops else math.nan
    if not (math.isfinite(top) and top > 0):
        v = np.concatenate([np.asarray(a, dtype=np.float64).ravel() * scale for a in arrays]
                           or [np.zeros(0)])
        v = v[np.isfinite(v) & (v > 0)]
        top = float(v.max()) if v.size else 1.0
    return _FixedLogNorm(vmin=top / 1000.0, vmax=top)


def _pool(freq: np.ndarray, amp: np.ndarray, max_bins: int = 900) -> tuple[np.ndarray, np.ndarray]:
    """Spectra max-pooled onto at most ``max_bins`` display bins (a peak narrower than a
    pixel must not vanish in the rendering); returns (bin edges, pooled amplitudes, float64)."""
    m = freq.size
    k = max(int(np.ceil(m / max_bins)), 1)
    if k == 1 or not np.size(amp):
        return cell_edges(freq), np.asarray(amp, dtype=np.float64)
    df = float(freq[1] - freq[0])
    n_bins = int(np.ceil((freq[-1] + 0.5 * df) / (k * df)))
    return np.arange(n_bins + 1) * k * df, pool_bins(freq, amp, k * df, n_bins)


def spectra_image(ax, x_edges: np.ndarray, y_edges: np.ndarray, values: np.ndarray, norm):
    """Spectra drawn as one image on cell edges (``Axes.pcolorfast``), not a mesh of quads.

    Drawing ~10⁶ quads of a mesh costs about a second per figure in Agg; the
    image is resampled once.  In SVG/PDF it is one embedded raster (a dense
    layer rasterised), the axes, labels and order lines stay vector.  Edges
    must be increasing (cells of zero height, from repeated speeds, are
    allowed).
    """
    y = np.asarray(y_edges, dtype=np.float64)
    y = np.maximum.accumulate(y)            # repeated speeds: zero-height rows, not reversals
    return ax.pcolorfast(np.asarray(x_edges, dtype=np.float64), y, values, norm=norm,
                         cmap="viridis")


def _plain_number(value: float, _pos=None) -> str:
    return f"{value:g}"


def log_colorbar(fig: Figure, mappable, **kw):
    """``fig.colorbar(mappable, **kw)`` of a :class:`~matplotlib.colors.LogNorm` image,
    labelled in plain numbers (0.1, 1, 10) at the decades, unlabelled ticks at 2 and 5.

    Matplotlib's default log labels (10⁻¹ as mathtext) are typeset by a
    parser that costs about 0.1 s per colour bar; decimal labels read as
    well.  The decades are the major ticks, 2× and 5× the minor ones (a tick
    at every integer multiple is too dense to help read a colour scale).
    """
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    cb = fig.colorbar(mappable, **kw)
    cb.locator = LogLocator(base=10.0)
    cb.formatter = FuncFormatter(_plain_number)
    cb.minorlocator = LogLocator(base=10.0, subs=(2.0, 5.0))
    cb.minorformatter = NullFormatter()
    return cb


def cell_edges(v: np.ndarray) -> np.ndarray:
    """Cell edges around sorted centres (half way between neighbours)."""
    if v.size == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate(([2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]))


def cascade_figure(cascade: Cascade, role: str, *, title: str = "") -> Figure:
    """Spectra stacked against speed (krpm) for one probe, with order lines."""
    fig = Figure(figsize=(9.0, 6.5))
    ax = fig.subplots()
    fixed_layout(fig, left=0.75, right=0.2, bottom=0.55, top=0.4)
    ok = np.isfinite(cascade.speed_hz)
    order = np.argsort(cascade.speed_hz[ok], kind="stable")
    spd = cascade.speed_hz[ok][order] * 0.06
    fmax = _fmax(cascade)
    m = int(np.searchsorted(cascade.freq_hz, fmax, "right"))
    amp = cascade.amp[role][ok][order][:, :m]     # as stored (m); pooled first, scaled after
    if spd.size:
        f_edges, pooled = _pool(cascade.freq_hz[:m], amp)
        mesh = spectra_image(ax, f_edges, cell_edges(spd), pooled * 1e6, _norm(amp, scale=1e6))
        log_colorbar(fig, mesh, ax=ax, label="amplitude (µm, 0-pk)")
        line_s = np.linspace(0, spd.max() * 1.02, 50)
        s_lab = 0.9 * spd.max()
        for o in ORDER_LINES:
            ax.plot(o * line_s / 0.06, line_s, "--", color="white", lw=0.8, alpha=0.55)
            if o * s_lab / 0.06 < fmax:
                ax.annotate(_order_label(o), (o * s_lab / 0.06, s_lab), color="white",
                            fontsize=10, fontweight="bold", ha="right", va="bottom",
                            xytext=(-3, 0), textcoords="offset points")
        ax.set_ylim(spd.min(), spd.max())
    else:
        ax.text(0.5, 0.5, "no window with a speed", ha="center", transform=ax.transAxes)
    ax.set_xlim(0, fmax)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("speed (krpm)")
    set_title(ax, title or f"Cascade {ROLE_LABEL.get(role, role)} ({cascade.window} window; "
              "colour: largest bin per pixel column)")
    return fig


def waterfall_figure(cascade: Cascade, roles: Sequence[str], *, title: str = "") -> Figure:
    """Spectra stacked against time for every probe, with order lines from the speed."""
    n = len(roles)
    ncol = 2 if n > 1 else 1
    nrow = int(math.ceil(n / ncol))
    fig = Figure(figsize=(6.0 * ncol + 1, 4.2 * nrow + 0.6))
    axes = np.atleast_1d(fig.subplots(nrow, ncol, squeeze=False).ravel())
    fig.suptitle(title or "Waterfall (spectra vs time)")
    fixed_layout(fig, left=0.7, right=0.3, bottom=0.55, top=0.35, wspace=0.2, hspace=0.32)
    fmax = _fmax(cascade)
    m = int(np.searchsorted(cascade.freq_hz, fmax, "right"))
    t = cascade.time_s
    norm = _norm(*(cascade.amp[r][:, :m] for r in roles), scale=1e6)
    mesh = None
    for ax, role in zip(axes, roles, strict=False):
        if t.size:
            # as stored (m): pooled first, scaled after (one pass over the full rows)
            f_edges, pooled = _pool(cascade.freq_hz[:m], cascade.amp[role][:, :m])
            mesh = spectra_image(ax, f_edges, cell_edges(t), pooled * 1e6, norm)
            for o in ORDER_LINES:
                ax.plot(o * cascade.speed_hz, t, "--", color="white", lw=0.8, alpha=0.55)
                ok = np.isfinite(cascade.speed_hz) & (o * cascade.speed_hz < fmax)
                if ok.any():
                    j = np.flatnonzero(ok)[np.argmax(cascade.speed_hz[ok])]
                    ax.annotate(_order_label(o), (o * cascade.speed_hz[j], t[j]), color="white",
                                fontsize=8, xytext=(2, 2), textcoords="offset points")
            ax.set_ylim(t.min(), t.max())
        ax.set_xlim(0, fmax)
        set_title(ax, ROLE_LABEL.get(role, role), color=PLANE_COLOUR[ROLE_PLANE.get(role, "Front")])
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel("time (s)")
    for ax in axes[n:]:
        ax.set_visible(False)
    if mesh is not None:
        log_colorbar(fig, mesh, ax=axes[:n].tolist(), label="amplitude (µm, 0-pk)",
                     fraction=0.06, pad=0.03)
    return fig


# --------------------------------------------------------------------------- others


def subsync_figure(result: ProcessResult) -> Figure:
    """Sub-synchronous peak amplitude and whirl-frequency ratio vs speed."""
    fig = Figure(figsize=(9.0, 7.5))
    ax_a, ax_r = fig.subplots(2, 1, sharex=True)
    speed = result.speed_hz * 0.06
    thr = result.options.subsync_threshold_um
    for role in result.roles:
        colour = PLANE_COLOUR[ROLE_PLANE[role]]
        _, amp, wfr = result.subsync(role)
        amp = amp * 1e6
        ok = _finite(speed, amp)
        _curve(ax_a, speed, amp, ROLE_STYLE[role], colour, ROLE_LABEL[role], speed, marker=".",
               ms=3, lw=1.0)
        on = ok & (amp > thr)
        ax_r.plot(speed[on], wfr[on], "o" if ROLE_STYLE[role] == "-" else "^", color=colour,
                  ms=4, ls="none", label=f"{role} (above threshold)")
        ax_r.plot(speed[ok & ~on], wfr[ok & ~on], ".", color=colour, ms=2, alpha=0.25)
        for e in result.whirl.get(role, []):
            for spd, mk in ((e.onset_rpm, ">"), (e.end_rpm, "<")):
                ax_a.plot([spd / 1000.0], [thr], mk, color=colour, ms=9, mec="black")
    ax_a.axhline(thr, color="grey", lw=1.0, ls="-.", label=f"threshold {thr:g} µm")
    ax_a.set_ylabel("sub-synchronous peak (µm, 0-pk)")
    set_title(ax_a, "Sub-synchronous vibration (largest peak between "
              f"{result.options.subsync_band[0]:g} and {result.options.subsync_band[1]:g} × "
              "running speed); ▶ onset, ◀ end")
    ax_a.set_ylim(bottom=0)
    ax_r.set_ylabel("whirl frequency ratio (–)")
    ax_r.set_xlabel("speed (krpm)")
    ax_r.set_ylim(0, 1)
    for ax in (ax_a, ax_r):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    fig.suptitle(_title(result, "Sub-synchronous whirl"))
    _note_runs(fig, result)
    fixed_layout(fig, left=0.75, right=0.25, bottom=0.55, top=0.35, hspace=0.08)
    return fig


def centerline_figure(result: ProcessResult) -> Figure:
    """Normalised average position: Y vs X per plane, and X, Y vs speed."""
    cl = result.centerline
    fig = Figure(figsize=(15.0, 5.2))
    ax_xy, ax_x, ax_y = fig.subplots(1, 3)
    if cl is not None:
        spd = cl.speed_hz * 0.06
        for plane, (rx, ry) in PLANES.items():
            if rx not in cl.normalised_m or ry not in cl.normalised_m:
                continue
            colour = PLANE_COLOUR[plane]
            x = cl.normalised_m[rx] * 1e6
            y = cl.normalised_m[ry] * 1e6
            _curve(ax_xy, x, y, "-", colour, plane, spd, marker=".", ms=3, lw=1.0)
            ok = _finite(spd, x, y)
            if ok.any():
                lo, hi = np.flatnonzero(ok)[[np.argmin(spd[ok]), np.argmax(spd[ok])]]
                ax_xy.annotate(f"{spd[lo]:.0f} krpm", (x[lo], y[lo]), color=colour, fontsize=8)
                ax_xy.annotate(f"{spd[hi]:.0f} krpm", (x[hi], y[hi]), color=colour, fontsize=8)
                if cl.reference >= 0:
                    ax_xy.plot([0], [0], "*", color=colour, ms=11, mec="black")
            _curve(ax_x, spd, x, "-", colour, f"{plane} X ({rx})", spd, marker=".", ms=3, lw=1.0)
            _curve(ax_y, spd, y, "--", colour, f"{plane} Y ({ry})", spd, marker=".", ms=3, lw=1.0)
    ax_xy.set_xlabel("X, horizontal (µm)")
    ax_xy.set_ylabel("Y, vertical (µm)")
    ax_xy.set_aspect("equal", adjustable="datalim")
    set_title(ax_xy, "Shaft centerline (★ = reference: highest speed after the first window)",
              fontsize=10)
    ax_x.set_xlabel("speed (krpm)")
    ax_x.set_ylabel("X position (µm)")
    ax_y.set_xlabel("speed (krpm)")
    ax_y.set_ylabel("Y position (µm)")
    for ax in (ax_xy, ax_x, ax_y):
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:   # no centerline: no empty legend (and warning)
            ax.legend(fontsize=8)
    fig.suptitle(_title(result, "Average position"))
    _note_runs(fig, result)
    fixed_layout(fig, left=0.7, right=0.2, bottom=0.55, top=0.35, wspace=0.3)
    return fig


def coastdown_figure(result: ProcessResult) -> Figure:
    """Speed vs time with the exponential fit over its range."""
    fig = Figure(figsize=(9.0, 5.2))
    ax = fig.subplots()
    t = np.array([w.time_s for w in result.windows])
    s = np.array([w.speed_hz for w in result.windows]) * 0.06
    ok = _finite(t, s)
    ax.plot(t[ok], s[ok], ".", color="#333333", ms=3, label="measured (window centres)")
    fit = result.coastdown
    if fit is not None and fit.ok:
        tt = np.linspace(fit.t0_s, fit.t_end_s, 200)
        ax.plot(tt, fit.speed_hz(tt) * 0.06, "-", color="#d98200", lw=2.0,
                label=f"N0·exp(−(t−t0)/τ), τ = {fit.tau_s:.3f} ± {fit.tau_std_s:.2g} s (1σ)")
        ax.axvspan(fit.t0_s, fit.t_end_s, color="#d98200", alpha=0.08, label="fitted range")
    elif fit is not None:
        ax.text(0.5, 0.9, f"no fit: {fit.message}", transform=ax.transAxes, ha="center")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("speed (krpm)")
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=9)
    fig.suptitle(_title(result, "Coast-down"))
    fixed_layout(fig, left=0.7, right=0.25, bottom=0.55, top=0.05)
    return fig


def orbit_figure(result: ProcessResult, which: str = "fastest") -> Figure | None:
    """Raw and filtered (1X, and all orders) orbits of one stored window.

    ``which``: ``"fastest"``, the fastest clean window (``result.orbit_window``),
    or ``"peak"``, the window of the largest 1X amplitude (``result.peak_window``,
    at the critical speed).
    """
    ow = getattr(result, "peak_window" if which == "peak" else "orbit_window", None)
    if ow is None:
        return None
    what = "largest 1X" if which == "peak" else "fastest clean window"
    planes = [p for p, (x, y) in PLANES.items() if x in ow["probes_m"] and y in ow["probes_m"]]
    if not planes:
        return None
    fig = Figure(figsize=(5.5 * len(planes) + 0.5, 5.6))
    axes = fig.subplots(1, len(planes), squeeze=False)[0]
    for ax, plane in zip(axes, planes, strict=True):
        rx, ry = PLANES[plane]
        colour = PLANE_COLOUR[plane]
        try:
            raw = raw_orbit(ow["probes_m"][rx], ow["probes_m"][ry], ow["fs"], ow["edges_s"],
                            revs=min(2, ow["edges_s"].size - 1))
        except ValueError:
            raw = None
        if raw is not None:
            ax.plot(raw.x * 1e6, raw.y * 1e6, "-", color="#999999", lw=0.8, label="raw, 2 revs")
        ph = ow["phasors"]
        orders = tuple(o for o in ph[rx] if math.isfinite(abs(ph[rx][o])) and
                       math.isfinite(abs(ph[ry][o])))
        if 1.0 in orders:
            f1 = filtered_orbit(ph[rx], ph[ry], orders=(1.0,), speed_hz=ow["speed_hz"])
            ax.plot(f1.x * 1e6, f1.y * 1e6, "-", color=colour, lw=1.8, label="1X filtered")
            ax.plot(f1.key_x[:1] * 1e6, f1.key_y[:1] * 1e6, "o", color=colour, ms=8, mec="black",
                    label="keyphasor (tach edge)")
            # direction of travel: arrow over the first tenth of a revolution
            ax.annotate("", (f1.x[36] * 1e6, f1.y[36] * 1e6), (f1.x[30] * 1e6, f1.y[30] * 1e6),
                        arrowprops={"arrowstyle": "->", "color": colour, "lw": 1.5})
        if len(orders) > 1:
            fa = filtered_orbit(ph[rx], ph[ry], orders=orders, speed_hz=ow["speed_hz"], revs=2)
            ax.plot(fa.x * 1e6, fa.y * 1e6, "--", color="black", lw=0.9,
                    label="+".join(_order_label(o) for o in orders))
        if raw is not None:
            ax.plot(raw.key_x * 1e6, raw.key_y * 1e6, "s", color="#555555", ms=5,
                    label="raw at tach edges")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel(f"X, horizontal {rx} (µm)")
        ax.set_ylabel(f"Y, vertical {ry} (µm)")
        set_title(ax, f"{plane} orbit at {ow['speed_hz'] * 0.06:.1f} krpm (mean removed)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    fig.suptitle(_title(result, f"Orbit, window {ow['index']} at {ow['time_s']:.2f} s ({what})"))
    fixed_layout(fig, left=0.7, right=0.2, bottom=0.55, top=0.35, wspace=0.2)
    return fig


# --------------------------------------------------------------------------- all


FIGURE_FORMATS: tuple[str, ...] = ("png", "svg", "pdf")
"""Formats :func:`save` can write (PNG for the report; SVG/PDF vector for papers)."""


class _InViewLocator(AutoLocator):
    """:class:`~matplotlib.ticker.AutoLocator` without the ticks outside the view interval."""

    def __call__(self):
        locs = np.asarray(super().__call__())
        lo, hi = sorted(self.axis.get_view_interval())
        tol = 1e-10 * (hi - lo)
        return locs[(locs >= lo - tol) & (locs <= hi + tol)]


def _ticks_in_view(fig: Figure) -> None:
    """Give each cartesian axis on the default tick locator one that keeps only the ticks in view.

    The default locator also returns the ticks just beyond each end of the
    axis; matplotlib does not draw those but builds them (five artists per
    tick): one in seven of the default figures' ticks.  The ticks drawn and
    their labels are the same.
    """
    for ax in fig.axes:
        if ax.name != "rectilinear":
            continue
        for axis in (ax.xaxis, ax.yaxis):
            if type(axis.get_major_locator()) is AutoLocator:
                axis.set_major_locator(_InViewLocator())


def save(fig: Figure, out_dir: Path, stem: str, *, dpi: int = 110,
         formats: tuple[str, ...] = ("png", "svg")) -> list[Path]:
    """Save as ``stem.<format>`` for each format (default PNG and SVG); returns the paths.

    The figure's default tick locators are first swapped for ones that leave
    out the ticks outside the axes (:func:`_ticks_in_view`; the same drawing).
    """
    bad = [f for f in formats if f not in FIGURE_FORMATS]
    if bad or not formats:
        raise ValueError(f"figure formats {bad or formats} are not among {FIGURE_FORMATS}")
    _ticks_in_view(fig)
    paths = []
    for k, fmt in enumerate(formats):
        path = out_dir / f"{stem}.{fmt}"
        # zlib level 1 encodes faster than the default 6; the files are ~10 % larger
        fig.savefig(path, dpi=dpi, **({"pil_kwargs": {"compress_level": 1}} if fmt == "png" else {}))
        if k == 0:
            # the constrained layout is solved by the first save; keep it for the
            # others instead of solving it again (the layout is most of the time)
            fig.set_layout_engine("none")
        paths.append(path)
    return paths
