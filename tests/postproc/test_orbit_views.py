"""Orbit views: synchronous average, nX orbits, gallery, centerline in the clearance, polar."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from hardware_mock import SimulatedRig
from postproc.orbit import filtered_orbit
from postproc.orbit_views import (
    arc_marks,
    averaged_orbit,
    centerline_clearance_figure,
    centerline_in_clearance,
    nice_speed_marks,
    nx_orbit_figure,
    orbit_gallery_figure,
    polar_speed_figure,
    synchronous_average,
)
from postproc.sync import sync_response
from postproc.tach import TachSettings, find_edges

FS = 100_000.0


def _png(fig) -> bytes:
    buf = io.BytesIO()
    FigureCanvasAgg(fig).print_png(buf)
    return buf.getvalue()


def _signal(f_hz: float, n: int, phasors: dict[float, complex], *, whirl: complex = 0j,
            noise: float = 0.0, seed: int = 0, t0: float = 0.00031):
    t = np.arange(n) / FS
    theta = 2 * np.pi * f_hz * (t - t0)
    x = sum(np.real(p * np.exp(1j * o * theta)) for o, p in phasors.items())
    x = x + np.real(whirl * np.exp(1j * 0.42 * theta))
    x = x + noise * np.random.default_rng(seed).standard_normal(n)
    edges = t0 + np.arange(0, f_hz * n / FS) / f_hz
    return x, edges[edges * FS <= n - 1]


def test_synchronous_average___keeps_orders_removes_whirl_and_noise() -> None:
    ph = {1.0: 3.0 * np.exp(-0.7j), 2.0: 0.8j}
    x, edges = _signal(500.0, 20_000, ph, whirl=2.0, noise=0.2)
    avg, n = synchronous_average(x, FS, edges, points_per_rev=128)
    assert n == edges.size - 1 == 99
    th = 2 * np.pi * np.arange(129) / 128
    truth = sum(np.real(p * np.exp(1j * o * th)) for o, p in ph.items())
    # noise 0.2/√99 = 0.02 per point; the 0.42X whirl sums to < 2·0.5/99 = 0.01
    assert np.max(np.abs(avg - truth)) < 0.08
    assert avg[0] == pytest.approx(avg[-1], abs=0.08)   # closed


def test_synchronous_average___too_few_edges___refused() -> None:
    with pytest.raises(ValueError, match="needs 2 tach edges inside the signal, got 1"):
        synchronous_average(np.zeros(100), FS, np.array([1e-4]))


def test_averaged_orbit___forward_circle___keyphasor_first_point_counterclockwise() -> None:
    x, edges = _signal(400.0, 10_000, {1.0: 1.0})
    y, _ = _signal(400.0, 10_000, {1.0: -1.0j})
    o = averaged_orbit(x, y, FS, edges)
    assert o.kind == "averaged"
    assert (o.key_x[0], o.key_y[0]) == pytest.approx((1.0, 0.0), abs=1e-3)
    cross = o.x[:-1] * np.diff(o.y) - o.y[:-1] * np.diff(o.x)
    assert np.all(cross > 0)    # +X toward +Y: the rotation's sense


def test_nx_orbit_figure___four_panels_one_scale_keyphasor_at_theta_zero() -> None:
    px = {1.0: 4e-6 * np.exp(-0.5j), 2.0: 1e-6 + 0j}
    py = {1.0: 3e-6 * np.exp(-2.1j), 2.0: -1e-6j}
    x, edges = _signal(700.0, 20_000, {o: p for o, p in px.items()}, noise=2e-7)
    y, _ = _signal(700.0, 20_000, {o: p for o, p in py.items()}, noise=2e-7, seed=1)
    fig = nx_orbit_figure(px, py, 700.0, x=x, y=y, fs=FS, edges_s=edges, plane="Rear")
    axes = fig.axes
    assert [a.get_title().split(" (")[0] for a in axes] == ["1X filtered", "2X filtered",
                                                           "1X+2X filtered", "unfiltered"]
    assert len({a.get_xlim() for a in axes}) == 1 and len({a.get_ylim() for a in axes}) == 1
    from postproc.orbit import ellipse_from_phasors
    major = ellipse_from_phasors(px[1.0], py[1.0]).major * 1e6
    assert f"(major {major:.2f} µm, forward)" in axes[0].get_title()
    f1 = filtered_orbit(px, py, orders=(1.0,), speed_hz=700.0)
    dot = [ln for ln in axes[0].lines if ln.get_marker() == "o" and len(ln.get_xdata()) == 1][0]
    assert dot.get_xdata()[0] == pytest.approx(f1.key_x[0] * 1e6)
    assert dot.get_ydata()[0] == pytest.approx(f1.key_y[0] * 1e6)
    assert len(axes[0].texts) == 2          # two direction arrows
    assert _png(fig)[:4] == b"\x89PNG"


def test_nx_orbit_figure___arrows_follow_a_backward_orbit() -> None:
    px, py = {1.0: 1e-6 + 0j, 2.0: 0j}, {1.0: 1e-6j, 2.0: 0j}    # y = −sin θ: clockwise
    fig = nx_orbit_figure(px, py, 500.0)
    assert len(fig.axes) == 3 and "backward" in fig.axes[0].get_title()
    for arrow in fig.axes[0].texts:
        (x0, y0), (x1, y1) = arrow.xyann, arrow.xy
        assert x0 * y1 - y0 * x1 < 0


def test_orbit_gallery___decreasing_speed_common_scale_skips_missing() -> None:
    speeds = [300.0, 900.0, 600.0, math.nan, 450.0]
    pxs = [{1.0: a * 1e-6 + 0j} for a in (1.0, 2.0, 5.0, 1.0, 1.5)]
    pys = [{1.0: -a * 1e-6j} for a in (1.0, 2.0, 5.0, 1.0, 1.5)]
    pxs[4] = {1.0: complex(math.nan, math.nan)}
    fig = orbit_gallery_figure(speeds, pxs, pys, ncols=2)
    shown = [a for a in fig.axes if a.get_visible()]
    assert [a.get_title() for a in shown] == ["54.0 krpm", "36.0 krpm", "18.0 krpm"]
    assert len({a.get_xlim() for a in shown}) == 1
    assert shown[0].get_xlim()[1] == pytest.approx(1.15 * 5.0)
    assert _png(fig)[:4] == b"\x89PNG"


def test_centerline_in_clearance___slowest_at_bottom_and_shift_common() -> None:
    x = np.array([1e-6, 3e-6, 2e-6])
    y = np.array([5e-6, 9e-6, 7e-6])
    s = np.array([100.0, 1000.0, 500.0])
    xs, ys, anchor = centerline_in_clearance(x, y, s, 30e-6)
    assert anchor == 0 and (xs[0], ys[0]) == (0.0, -30e-6)
    np.testing.assert_allclose(xs - x, xs[0] - x[0])
    np.testing.assert_allclose(ys - y, ys[0] - y[0])
    xs, ys, _ = centerline_in_clearance(x, y, s, 30e-6, rest_xy_m=(0.0, -25e-6))
    assert ys[0] == -25e-6
    with pytest.raises(ValueError, match="clearance_m must be > 0"):
        centerline_in_clearance(x, y, s, math.nan)


def test_centerline_clearance_figure___circle_path_and_labels() -> None:
    s = np.linspace(100.0, 2000.0, 40)
    fig = centerline_clearance_figure(2e-6 * (s / 2000) ** 2, 8e-6 * s / 2000, s, 25e-6)
    ax_c, ax_z = fig.axes
    assert ax_c.get_xlim() == pytest.approx((-27.5, 27.5))
    labels = [t.get_text() for t in ax_z.texts]
    assert labels[0] == "6" and labels[-1] == "120" and len(labels) >= 6
    assert _png(fig)[:4] == b"\x89PNG"


def test_polar_speed_figure___lag_clockwise_and_labels_at_arc_marks() -> None:
    s = np.linspace(100.0, 1500.0, 60)
    omega = s / 600.0
    p = 1e-5 * omega**2 / (1 - omega**2 + 0.2j * omega)     # through a critical at 36 krpm
    fig = polar_speed_figure(s, {"FH": np.conj(p)})
    ax = fig.axes[0]
    line = ax.lines[0]
    np.testing.assert_allclose(line.get_xdata(), -np.angle(np.conj(p)))
    assert ax.get_theta_direction() == -1
    th, r = line.get_xdata(), line.get_ydata()
    idx = arc_marks(r * np.cos(th), r * np.sin(th), 7)
    assert [t.get_text() for t in ax.texts] == [f"{v * 0.06:.0f}" for v in s[idx]]


def test_arc_marks_and_nice_speed_marks() -> None:
    x = np.concatenate((np.linspace(0, 1, 11), np.full(50, 1.0)))   # lingers at the end
    y = np.zeros_like(x)
    idx = arc_marks(x, y, 3)
    assert idx.tolist() == [0, 5, 10]
    np.testing.assert_allclose(nice_speed_marks(np.array([100.0, 2000.0]), 6), [20, 40, 60, 80,
                                                                                 100, 120])


def test_averaged_orbit___mock_rig___matches_the_truth_synchronous_orbit() -> None:
    # at 60 krpm the mock carries a 2.5 µm forward whirl at 0.42X and probe noise; the
    # synchronous average over 200 revolutions keeps 1X+2X+6X and loses both (measured
    # worst 0.032 µm: the 0.15 µm noise interpolated between samples, averaged 200 times)
    rig = SimulatedRig("dwell", sample_rate_hz=FS, seed=0)
    i0, n = int(10.0 * FS), 20_000
    block = rig.read(i0, n)
    edges = find_edges(block[4], FS, TachSettings())
    x = rig.channels[0].to_displacement_m(block[0])
    y = rig.channels[1].to_displacement_m(block[1])
    o = averaged_orbit(x, y, FS, edges.times_s, points_per_rev=120)
    truth = rig.truth((i0 + np.arange(n)) / FS)
    th = 2 * np.pi * np.arange(121) / 120
    tx = sum(np.real(truth.phasor_m["FH"][k].mean() * np.exp(1j * k * th)) for k in (1, 2, 6))
    ty = sum(np.real(truth.phasor_m["FV"][k].mean() * np.exp(1j * k * th)) for k in (1, 2, 6))
    err = np.hypot(o.x - (tx - tx[:-1].mean()), o.y - (ty - ty[:-1].mean()))
    assert err.max() < 0.1e-6, err.max()
    # and it agrees with the default estimator's 1X phasor at the keyphasor
    px = sync_response(x, FS, edges, orders=(1, 2, 6)).phasors
    assert o.key_x[0] == pytest.approx(sum(px[k].complex.real for k in (1, 2, 6)), abs=0.1e-6)
