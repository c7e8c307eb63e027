"""The drawing helpers of :mod:`postproc.plots`: error bars, colour scale, titles, ticks.

Each draws what the figures show more cheaply than matplotlib's general
calls would; the tests check that what is drawn is still the same
information (bar ends, colour-scale limits and labels, title clear of the
tick labels, the ticks in view).
"""

from __future__ import annotations

import io

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure
from matplotlib.ticker import AutoLocator

from postproc import plots


def _pieces(line) -> list[tuple[np.ndarray, np.ndarray]]:
    """The NaN-separated pieces of a line's data."""
    x, y = (np.asarray(v, dtype=np.float64) for v in line.get_data())
    cut = np.flatnonzero(np.isnan(x) | np.isnan(y))
    bounds = np.concatenate(([-1], cut, [x.size]))
    return [(x[a + 1:b], y[a + 1:b]) for a, b in zip(bounds[:-1], bounds[1:], strict=True)
            if b > a + 1]


def _render(fig: Figure) -> FigureCanvasAgg:
    canvas = FigureCanvasAgg(fig)
    fig.set_dpi(110)
    canvas.draw()
    return canvas


def test_angular_bars___one_arc_per_point_at_its_radius_from_minus_to_plus_sigma() -> None:
    fig = Figure()
    ax = fig.add_subplot(projection="polar")
    theta = np.array([0.1, 1.0, 2.0, np.nan, 3.0, 4.0])
    r = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    unc = np.array([0.05, 0.2, np.nan, 0.1, 0.0, 0.3])
    plots._angular_bars(ax, theta, r, unc, "red")
    (line,) = ax.get_lines()
    arcs = _pieces(line)
    assert len(arcs) == 3   # NaN angle, NaN or zero uncertainty: no bar
    for (th, rr), k in zip(arcs, (0, 1, 5), strict=True):
        assert th.size == 7
        np.testing.assert_allclose(rr, r[k])
        np.testing.assert_allclose([th.min(), th.max()], [theta[k] - unc[k], theta[k] + unc[k]])
    assert line.get_label() == plots.BARS_LABEL and line.get_label().startswith("_")  # no legend
    plots._angular_bars(ax, theta, r, np.full(6, np.nan), "red")
    assert len(ax.get_lines()) == 1           # nothing to draw, nothing added


def test_vertical_bars___each_bar_from_lo_to_hi_and_in_the_data_limits() -> None:
    fig = Figure()
    ax = fig.subplots()
    x = np.array([1.0, 2.0, 3.0])
    plots._vertical_bars(ax, x, x - 0.5, x * 10.0, "blue", alpha=0.6, rasterized=False)
    (line,) = ax.get_lines()
    assert line.get_label() == plots.BARS_LABEL
    bars = _pieces(line)
    assert [tuple(b[0]) for b in bars] == [(1.0, 1.0), (2.0, 2.0), (3.0, 3.0)]
    assert [tuple(b[1]) for b in bars] == [(0.5, 10.0), (1.5, 20.0), (2.5, 30.0)]
    lo, hi = ax.get_ylim()
    assert lo <= 0.5 and hi >= 30.0


def test_norm___top_of_finite_positive_values_times_scale_three_decades() -> None:
    a = np.array([[np.nan, 1e-6, 3e-6], [0.0, 2e-6, np.nan]], dtype=np.float32)
    b = np.array([5e-6, np.nan])
    n = plots._norm(a, b, scale=1e6)
    assert isinstance(n, LogNorm)
    assert n.vmax == pytest.approx(5.0) and n.vmin == pytest.approx(5e-3)
    # an infinite value is no colour-scale top; no positive finite value: the scale ends at 1
    assert plots._norm(np.array([2.0, np.inf, np.nan])).vmax == 2.0
    assert plots._norm(np.array([np.nan, 0.0]), np.zeros(0)).vmax == 1.0
    # matplotlib autoscales the norm of every image it draws: the set limits stay,
    # unset ones are still found (as LogNorm does)
    n.autoscale_None(np.array([1e-9, 1e3]))
    assert (n.vmin, n.vmax) == (pytest.approx(5e-3), pytest.approx(5.0))
    free = type(n)()
    free.autoscale_None(np.array([0.0, 0.5, 2.0]))
    assert (free.vmin, free.vmax) == (0.5, 2.0)
    np.testing.assert_allclose(n(np.array([5e-3, 5e-2, 5.0])), [0.0, 1 / 3, 1.0])


def test_log_colorbar___plain_decade_labels_no_mathtext_unlabelled_2_and_5() -> None:
    fig = Figure()
    ax = fig.subplots()
    img = ax.imshow(np.geomspace(0.02, 20.0, 100).reshape(10, 10), norm=LogNorm(0.02, 20.0))
    cb = plots.log_colorbar(fig, img, ax=ax, label="amplitude (µm, 0-pk)")
    _render(fig)
    lo, hi = cb.ax.get_ylim()
    major = [(t.get_loc(), t.label1.get_text()) for t in cb.ax.yaxis.get_major_ticks()
             if lo <= t.get_loc() <= hi]
    assert major == [(0.1, "0.1"), (1.0, "1"), (10.0, "10")]
    minor = sorted(round(v, 6) for v in cb.ax.yaxis.get_minorticklocs() if lo <= v <= hi)
    assert minor == [0.02, 0.05, 0.2, 0.5, 2.0, 5.0, 20.0]
    assert not any(t.label1.get_text() for t in cb.ax.yaxis.get_minor_ticks())


def test_set_title___clear_of_the_tick_labels_cartesian_and_polar() -> None:
    fig = Figure(figsize=(10, 5))
    ax_c = fig.add_subplot(1, 2, 1)
    ax_p = fig.add_subplot(1, 2, 2, projection="polar")
    ax_c.plot([0, 1], [0, 1])
    ax_p.set_theta_zero_location("E")
    ax_p.set_thetagrids(np.arange(0, 360, 45))
    plots.set_title(ax_c, "cartesian title")
    plots.set_title(ax_p, "polar title\n(two lines)", fontsize=9)
    canvas = _render(fig)
    r = canvas.get_renderer()
    # the top of what is under the title: the axes frame, the polar angle label at 90°
    for ax, top in ((ax_c, ax_c.get_window_extent(r).y1), (ax_p, ax_p.xaxis.get_tightbbox(r).y1)):
        title = ax.title.get_window_extent(r)
        assert top - 0.5 <= title.y0 < top + 0.3 * 110, ax.name   # above it, by < 0.3 in
    assert ax_c.title.get_position()[1] == 1.0


def test_save___only_ticks_in_view_built_same_tick_labels(tmp_path) -> None:
    def make() -> Figure:
        fig = Figure()
        ax = fig.subplots()
        ax.plot([0.3, 9.7], [-1.3, 17.2])
        return fig

    ref = make()
    _render(ref)
    ax = ref.axes[0]

    def shown(a) -> list[tuple[float, str]]:
        lo, hi = sorted(a.get_view_interval())
        return [(t.get_loc(), t.label1.get_text()) for t in a.get_major_ticks()
                if lo <= t.get_loc() <= hi]

    want = (shown(ax.xaxis), shown(ax.yaxis))
    assert len(ax.xaxis.get_major_ticks()) > len(want[0])   # the default builds extra ticks
    fig = make()
    plots.save(fig, tmp_path, "t", formats=("png",))
    got_ax = fig.axes[0]
    for axis, w in zip((got_ax.xaxis, got_ax.yaxis), want, strict=True):
        assert type(axis.get_major_locator()) is not AutoLocator
        lo, hi = sorted(axis.get_view_interval())
        assert all(lo <= v <= hi for v in axis.get_majorticklocs())
        assert shown(axis) == w
    # a locator chosen by the figure (fixed ticks) is left alone
    fig = make()
    fig.axes[0].set_yticks([0, 5, 10, 30])
    plots.save(fig, tmp_path, "u", formats=("png",))
    assert list(fig.axes[0].get_yticks()) == [0, 5, 10, 30]


def test_save___svg_of_a_trimmed_figure_still_written(tmp_path) -> None:
    fig = Figure()
    fig.subplots().plot([1, 2, 3], [3, 1, 2])
    paths = plots.save(fig, tmp_path, "v", formats=("png", "svg"))
    assert [p.suffix for p in paths] == [".png", ".svg"]
    assert b"<svg" in paths[1].read_bytes()[:400]
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    assert buf.getvalue()[:4] == b"\x89PNG"


def test_spaced_marks___two_probes_at_the_same_speeds___second_curve_labels_dropped_where_close():
    t = np.linspace(0.0, np.pi, 200)
    x, y = np.cos(t), np.sin(t)
    taken: list[tuple[float, float]] = []
    first = plots.spaced_marks(x, y, 7, taken, 0.08)
    assert first == list(plots.arc_marks(x, y, 7))
    # the same curve again: every label would print over one already there
    assert plots.spaced_marks(x, y, 7, taken, 0.08) == []
    # a curve 0.05 away: too close at every label; 0.2 away: all kept
    assert plots.spaced_marks(x * 1.05, y * 1.05, 7, taken, 0.08) == []
    assert len(plots.spaced_marks(x * 1.2, y * 1.2, 7, taken, 0.08)) == 7
    xy = np.array(taken)
    d = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    assert d[np.triu_indices(len(taken), 1)].min() >= 0.08


@pytest.mark.parametrize("centre_deg", [10.0, 100.0, 200.0, 300.0])
def test_quiet_angle___curve_in_one_region___radial_labels_in_an_empty_sector(centre_deg):
    th = np.deg2rad(centre_deg + np.linspace(-60.0, 60.0, 100))
    r = np.linspace(1.0, 5.0, 100)
    ang = plots.quiet_angle_deg(th, r)
    assert ang % 45.0 == pytest.approx(22.5)   # between the 45° grid lines
    gap = abs((ang - centre_deg + 180.0) % 360.0 - 180.0)
    assert gap > 60.0 + 22.5 - 1e-9            # the whole sector is clear of the curve
    assert plots.quiet_angle_deg(np.array([np.nan]), np.array([1.0])) == 22.5
