"""Ellipse (Childs), filtered and raw orbits."""

import numpy as np
import pytest

from postproc.orbit import ellipse, ellipse_from_phasors, filtered_orbit, raw_orbit


def _brute_force(x_amp, phx, y_amp, phy):
    th = np.linspace(0, 2 * np.pi, 200_001)
    x = x_amp * np.cos(th + phx)
    y = y_amp * np.cos(th + phy)
    r = np.hypot(x, y)
    k = np.argmax(r)
    ang = np.arctan2(y[k], x[k])
    # signed area: positive when the orbit turns from +X toward +Y
    area = 0.5 * np.sum(x[:-1] * np.diff(y) - y[:-1] * np.diff(x))
    return r.max(), r.min(), area, ang


def test_ellipse___random_phasors___axes_and_direction_match_brute_force():
    rng = np.random.default_rng(0)
    for _ in range(50):
        xa, ya = rng.uniform(0.1, 5, 2)
        phx, phy = rng.uniform(-2 * np.pi, 0, 2)
        e = ellipse(xa, phx, ya, phy)
        major, minor, area, ang = _brute_force(xa, phx, ya, phy)
        # brute force samples 2e5 points/rev: radius error < r·(π/2e5)²/2, far below 1e-6
        assert e.major == pytest.approx(major, rel=1e-6)
        # the minimum of a thin ellipse is flat in θ only to first order: allow 1e-6·major
        assert e.minor == pytest.approx(minor, abs=1e-6 * major)
        assert e.forward == (area > 0)
        # area of an ellipse = π·a·b; the sign is the precession direction
        assert abs(area) == pytest.approx(np.pi * e.major * e.minor, rel=1e-6, abs=1e-6 * major**2)
        d = (e.angle_rad - ang) % np.pi  # the axis is a line: compare mod π
        if e.major - e.minor > 1e-3 * e.major:
            assert min(d, np.pi - d) < 1e-3


def test_ellipse___circles_and_line___forward_backward_and_zero_minor():
    fwd = ellipse(1.0, 0.0, 1.0, -np.pi / 2)   # y = sin θ: +X toward +Y
    bwd = ellipse(1.0, 0.0, 1.0, +np.pi / 2)   # y = −sin θ
    line = ellipse(2.0, -0.3, 1.0, -0.3)        # in phase: straight line
    assert fwd.major == pytest.approx(1.0) and fwd.forward
    assert fwd.minor == pytest.approx(1.0) and fwd.direction == "forward"
    assert bwd.minor == pytest.approx(1.0) and not bwd.forward and bwd.direction == "backward"
    assert line.major == pytest.approx(np.sqrt(5.0)) and line.minor == pytest.approx(0, abs=1e-7)
    assert line.direction == "line"
    assert line.angle_rad == pytest.approx(np.arctan2(1.0, 2.0))


def test_ellipse_from_phasors___same_as_amplitude_phase_form():
    px, py = 2.0 * np.exp(-1j * 0.4), 0.5 * np.exp(-1j * 2.0)
    a = ellipse_from_phasors(px, py)
    b = ellipse(2.0, -0.4, 0.5, -2.0)
    assert (a.major, a.minor, a.forward) == pytest.approx((b.major, b.minor, b.forward))


def test_filtered_orbit___1x_and_2x___keyphasor_is_sum_of_real_parts():
    px = {1: 3 * np.exp(-1j * 1.0), 2: 0.5 * np.exp(-1j * 0.2)}
    py = {1: 2 * np.exp(-1j * 2.5), 2: 0.1 + 0j}
    o = filtered_orbit(px, py, orders=(1, 2), speed_hz=100.0, revs=2, points_per_rev=90)
    assert o.x.size == 181 and o.key_index.tolist() == [0.0, 90.0, 180.0]
    assert o.key_x == pytest.approx([np.real(px[1] + px[2])] * 3)
    assert o.key_y == pytest.approx([np.real(py[1] + py[2])] * 3)
    assert o.t_s[-1] == pytest.approx(0.02)  # two revolutions at 100 Hz
    with pytest.raises(ValueError, match="order 3 missing"):
        filtered_orbit(px, py, orders=(3,))


def test_raw_orbit___synthetic_signal___keyphasor_points_match_the_signal_at_edges():
    fs, f = 100_000.0, 987.0
    t = np.arange(2000) / fs
    edges = (np.arange(1, 15) + 0.37) / f  # sub-sample edge times
    x = 5.0 + 2.0 * np.cos(2 * np.pi * f * t - 0.8)
    y = -3.0 + 1.5 * np.cos(2 * np.pi * f * t - 2.1)
    o = raw_orbit(x, y, fs, edges, revs=2, first_edge=1, t0_s=10.0)
    assert o.key_t_s.size == 3
    assert o.key_t_s == pytest.approx(10.0 + edges[1:4])
    # remove_mean over whole revolutions leaves a zero-mean sinusoid (to ~1 sample of 203)
    x_edge = 2.0 * np.cos(2 * np.pi * f * edges[1:4] - 0.8)
    y_edge = 1.5 * np.cos(2 * np.pi * f * edges[1:4] - 2.1)
    # linear interpolation between samples of a 987 Hz tone at 100 kS/s: error < A·(ωΔt)²/8 ≈ 0.1 %
    assert o.key_x == pytest.approx(x_edge, abs=0.02)
    assert o.key_y == pytest.approx(y_edge, abs=0.02)
    assert o.t_s[0] <= o.key_t_s[0] < o.t_s[1]
    with pytest.raises(ValueError, match="only 14 tach edges"):
        raw_orbit(x, y, fs, edges, revs=20)
