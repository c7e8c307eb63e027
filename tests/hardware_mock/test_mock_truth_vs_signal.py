"""The mock's ground truth checked against its own signals.

Tolerances come from the noise: probe noise σ = 0.15 µm rms; a least-squares
phasor over N samples has a standard error of σ·sqrt(2/N) per component
(N = 20 000 → 1.5 nm), so 10 nm is ≳ 6 standard errors.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hardware_mock import SCENARIOS, SimulatedRig

from .mock_helpers import fit_orders, rising_crossings, window

SIGMA_M = 0.15e-6


@pytest.fixture(scope="module")
def dwell_rig() -> SimulatedRig:
    return SimulatedRig("dwell", seed=3)


@pytest.fixture(scope="module")
def coast_rig() -> SimulatedRig:
    return SimulatedRig("coastdown", seed=1)


def test_dwell___lstsq_on_rotor_angle___recovers_truth_phasors_within_10nm(dwell_rig):
    rig = dwell_rig
    t, v, _ = window(rig, 5.0, 0.2)
    tr = rig.truth(t)
    for c, ch in enumerate(rig.channels[:4]):
        x = ch.to_displacement_m(v[c])
        fit = fit_orders(x, tr.angle_rad, extra={"whirl": tr.whirl_phase_rad})
        for n in (1, 2, 6):
            want = tr.phasor_m[ch.role][n][len(t) // 2]
            assert abs(fit[n] - want) < 10e-9, (ch.role, n, fit[n], want)
        assert abs(fit["whirl"] - tr.whirl_phasor_m[ch.role][0]) < 10e-9
        assert abs(fit["dc"] - tr.dc_m[ch.role][0]) < 5e-9
        # the 1X (≥ 2 µm) is big enough that 10 nm is a phase check too (< 0.3°)
        assert abs(tr.phasor_m[ch.role][1][0]) > 2e-6


def test_coastdown_dwell_phase___lstsq___1x_phase_error_below_0p1deg(coast_rig):
    # 120 krpm dwell of the default scenario (t = 10.5 .. 13.5 s), 1 s window
    rig = coast_rig
    t, v, _ = window(rig, 11.0, 1.0)
    tr = rig.truth(t)
    assert np.allclose(tr.speed_rpm, 120_000.0)
    for c, ch in enumerate(rig.channels[:4]):
        fit = fit_orders(ch.to_displacement_m(v[c]), tr.angle_rad)
        want = tr.phasor_m[ch.role][1][0]
        err_deg = np.degrees(abs(np.angle(fit[1] / want)))
        # 1σ = σ·sqrt(2/N)/|P| = 0.67 nm / 2.2 µm (smallest, RV) = 3e-4 rad = 0.017°
        assert err_deg < 0.1, (ch.role, err_deg)
        assert abs(abs(fit[1]) / abs(want) - 1) < 2e-3


@pytest.mark.parametrize("t0", [0.2, 6.0, 14.0, 40.0, 110.0, 155.0, 163.0])
def test_coastdown___signal_minus_truth___is_white_noise_of_the_stated_rms(coast_rig, t0):
    # holds through spin-up, dwell, the critical, whirl on/off, touchdown and stop
    rig = coast_rig
    t, v, _ = window(rig, t0, 0.1)
    tr = rig.truth(t)
    for c, ch in enumerate(rig.channels[:4]):
        r = ch.to_displacement_m(v[c]) - tr.displacement_m(ch.role)
        n = r.size
        # rms within 5 % (std error of a variance estimate: sqrt(2/N) = 0.45 %)
        assert abs(r.std() / SIGMA_M - 1) < 0.05, (t0, ch.role, r.std())
        # mean within 5 standard errors
        assert abs(r.mean()) < 5 * SIGMA_M / np.sqrt(n)
        # white: lag-1..5 autocorrelation below 5/sqrt(N)
        rc = r - r.mean()
        for lag in range(1, 6):
            rho = np.dot(rc[:-lag], rc[lag:]) / np.dot(rc, rc)
            assert abs(rho) < 5 / np.sqrt(n), (t0, ch.role, lag, rho)


def test_truth___edge_times___are_where_angle_is_zero_mod_2pi(coast_rig):
    rig = coast_rig
    edges = rig.tach_edge_times(0.0, rig.duration_s)
    assert 100_000 < edges.size < 130_000  # ~115 k revolutions in the coast-down test
    tr = rig.truth(edges)
    k = tr.angle_rad / (2 * np.pi)
    # θ up to ~7e5 rad: double precision resolves ~1e-10 rad
    assert np.max(np.abs(k - np.round(k))) < 1e-9
    assert np.all(np.diff(np.round(k)) == 1)  # one edge per revolution, none skipped


def _nearest(found: np.ndarray, true: np.ndarray) -> np.ndarray:
    """For each true time, the signed offset of the nearest found time."""
    i = np.clip(np.searchsorted(found, true), 1, found.size - 1)
    left, right = found[i - 1], found[i]
    return np.where(np.abs(left - true) < np.abs(right - true), left, right) - true


@pytest.mark.parametrize("t0", [5.0, 11.0, 60.0, 150.0])
def test_tach___linear_crossings_at_default_level___unbiased_and_within_0p35us(coast_rig, t0):
    # Default detector level: offset 4.8 V, threshold 1.5 V -> raw -3.3 V.  The mock's
    # rising edge crosses it exactly at the true edge, on a straight core of ±10.5 µs, so
    # both samples around the crossing are on the line (10 µs apart): linear interpolation
    # is exact but for the tach noise, 10 mV on a slope of 0.135 V/µs -> ≤ 0.075 µs rms.
    rig = coast_rig
    t, v, _ = window(rig, t0, 0.2)
    tc = rising_crossings(t, v[4], -3.3)
    te = rig.tach_edge_times(t[0] + 1e-4, t[-1] - 1e-4)
    tc = tc[(tc >= t[0] + 1e-4) & (tc < t[-1] - 1e-4)]
    assert tc.size == te.size
    err = tc - te
    assert np.max(np.abs(err)) < 0.35e-6, np.max(np.abs(err))  # ~4.5 σ over ≤ 400 edges
    assert abs(np.mean(err)) < 5 * 0.075e-6 / np.sqrt(err.size)  # no bias
    # and within the edge band-limit at any level between idle and on
    for level in (-4.3, -2.4, -0.5):
        e2 = _nearest(rising_crossings(t, v[4], level), te)
        assert np.max(np.abs(e2)) < rig.scenario.tach_edge_s


def test_tach___levels_and_duty___idle_on_and_15_percent(coast_rig):
    rig = coast_rig
    t, v, _ = window(rig, 60.0, 0.2)
    tach = v[4]
    idle = np.median(tach[tach < -2.4])
    on = np.median(tach[tach > -2.4])
    assert abs(idle - (-4.78)) < 0.005 and abs(on - 0.0) < 0.005
    duty = np.mean(tach > -2.4)
    assert abs(duty - 0.15) < 0.01


def test_speed___from_true_and_detected_edge_intervals___matches_truth(coast_rig):
    rig = coast_rig
    for t0 in (11.0, 30.0, 100.0):
        t, v, _ = window(rig, t0, 0.2)
        te = rig.tach_edge_times(t[0], t[-1])
        mid = 0.5 * (te[1:] + te[:-1])
        f_true = rig.truth(mid).speed_hz
        # exact edges: 1/period equals the speed at the mid-time to second order in T/τ
        assert np.max(np.abs(1 / np.diff(te) / f_true - 1)) < 1e-7
        # detected edges: jitter 0.04 µs rms per edge on a >= 0.5 ms period -> 1.1e-4 rms
        tc = rising_crossings(t, v[4], -3.3)
        assert tc.size == te.size
        assert np.max(np.abs(1 / np.diff(tc) / f_true - 1)) < 6e-4
        assert abs(np.mean(1 / np.diff(tc) / f_true) - 1) < 5e-5


def test_saturation___raw_beyond_10v___reads_exactly_minus_10v():
    rig = SimulatedRig("saturation")
    # the FH probe at 0.9 mm clips when x > 9 µm: near the 20 krpm critical
    tr = rig.truth(np.linspace(0, rig.duration_s, 20_001))
    i = int(np.argmax(np.abs(tr.phasor_m["FH"][1])))
    t0 = tr.t_s[i]
    fs = rig.sample_rate_hz
    i0 = int(t0 * fs)
    clipped = rig.read(i0, 20_000)
    raw = rig.read(i0, 20_000, clip=False)
    assert raw[0].min() < -10.05  # really driven past the range
    assert np.array_equal(clipped, np.clip(raw, -10.0, 10.0))
    assert np.mean(clipped[0] == -10.0) > 0.05
    assert np.array_equal(clipped[1:], raw[1:])  # the other channels are within range


@pytest.mark.parametrize("name", ["coastdown", "coastdown_faults"])
def test_determinism___any_block_sizes_and_order___identical_values(name):
    rig = SimulatedRig(name, seed=1)
    start, n = 1_234_567, 50_000
    ref = rig.read(start, n)
    rng = np.random.default_rng(0)
    cuts = np.sort(rng.choice(np.arange(1, n), size=9, replace=False))
    cuts = np.r_[0, 1, 2, cuts, n - 1, n]
    cuts = np.unique(cuts)
    parts = [(a, b) for a, b in zip(cuts[:-1], cuts[1:], strict=True)]
    fresh = SimulatedRig(name, seed=1)
    got = np.empty_like(ref)
    for a, b in reversed(parts):  # out of order, on a fresh rig
        got[:, a:b] = fresh.read(start + int(a), int(b - a))
    assert np.array_equal(got, ref)
    streamed = np.concatenate(
        [blk for _, blk in rig.stream(7_777, start=start, stop=start + n)], axis=1
    )
    assert np.array_equal(streamed, ref)


def test_seed___changes_noise_only():
    sc = SCENARIOS["coastdown_faults"]
    a = SimulatedRig(sc, seed=0)
    b = SimulatedRig(sc, seed=1)
    t, va, _ = window(a, 40.0, 0.2)
    _, vb, _ = window(b, 40.0, 0.2)
    tr = a.truth(t)
    assert not np.array_equal(va, vb)
    for c, ch in enumerate(a.channels[:4]):
        ra = ch.to_displacement_m(va[c]) - tr.displacement_m(ch.role)
        rb = b.channels[c].to_displacement_m(vb[c]) - tr.displacement_m(ch.role)
        for r in (ra, rb):
            assert abs(r.std() / SIGMA_M - 1) < 0.05
        rho = np.corrcoef(ra, rb)[0, 1]
        assert abs(rho) < 5 / np.sqrt(ra.size)  # independent noise
    # same tach pattern (missing/double pulses belong to the scenario)
    assert np.array_equal(a.tach_faults(0, 160)[0], b.tach_faults(0, 160)[0])
    assert np.max(np.abs(va[4] - vb[4])) < 10 * sc.tach_noise_v


def test_after_the_end___rotor_at_rest___tach_idle_probes_at_rest():
    sc = dataclasses.replace(SCENARIOS["coastdown_short"], tach_noise_v=0.0, probe_noise_um=0.0)
    rig = SimulatedRig(sc)
    n_end = rig.n_samples
    v = rig.read(n_end + 10, 5_000)
    assert np.all(v[4] == sc.tach_idle_v)
    t = (n_end + 10 + np.arange(5_000)) / rig.sample_rate_hz
    tr = rig.truth(t)
    assert np.all(tr.speed_hz == 0)
    # the rotor stopped with its mark half a turn from the sensor
    assert abs(np.mod(tr.angle_rad[0], 2 * np.pi) - np.pi) < 1e-9
    for c, ch in enumerate(rig.channels[:4]):
        x = ch.to_displacement_m(v[c])
        assert np.ptp(x) < 1e-15
        # at rest the probe reads the rotor's runout at its rest angle (µm-level), no DC shift
        assert abs(x[0] - tr.displacement_m(ch.role)[0]) < 1e-12
        assert abs(x[0]) < 1.5e-6
    assert np.all(rig.read(0, 1000)[4] == sc.tach_idle_v)  # before the spin-up too


def test_faults___missing_and_double_pulses___appear_in_the_signal_where_the_truth_says():
    rig = SimulatedRig("coastdown_faults", seed=0)
    t, v, _ = window(rig, 30.0, 3.0)
    te_all = rig.tach_edge_times(t[0], t[-1])
    te_seen = rig.tach_edge_times(t[0], t[-1], include_missing=False)
    missing, extra = rig.tach_faults(t[0], t[-1])
    assert missing.size >= 3 and extra.size >= 3  # 0.2 % of ~4000 revolutions each
    assert te_all.size - te_seen.size == missing.size
    tc = rising_crossings(t, v[4], -3.3)
    want = np.sort(np.r_[te_seen, extra])
    assert tc.size == want.size
    assert np.max(np.abs(tc - want)) < 0.4e-6  # noise only (see the crossing test)
    # no pulse at all in a revolution with a missing pulse
    for tm in missing:
        sel = (t > tm - 20e-6) & (t < tm + 200e-6)
        assert np.max(v[4][sel]) < -4.5


def test_whirl___speed_window_ratio_and_narrow_band___as_the_scenario_says():
    rig = SimulatedRig("coastdown")
    sc = rig.scenario
    t = np.linspace(0.0, rig.duration_s, 200_001)
    tr = rig.truth(t)
    n = tr.speed_rpm
    amp = tr.whirl_amp_m["FH"]
    full = sc.whirl_amp_um * 1e-6 * sc.plane_gain[0] * sc.ellipse_xy[0]
    half = sc.whirl_taper_rpm / 2
    assert np.all(amp[(n < sc.whirl_start_rpm - half) | (n > sc.whirl_end_rpm + half)] == 0)
    inside = (n > sc.whirl_start_rpm + half) & (n < sc.whirl_end_rpm - half)
    assert inside.sum() > 1000 and np.allclose(amp[inside], full, rtol=1e-12)
    assert np.allclose(tr.whirl_amp_m["FV"][inside], full * sc.ellipse_xy[1], rtol=1e-12)
    # whirl_hz is the derivative of the whirl phase (central difference, h = 10 µs)
    ts = np.linspace(20.0, 60.0, 401)
    h = 1e-5
    dphi = rig.truth(ts + h).whirl_phase_rad - rig.truth(ts - h).whirl_phase_rad
    f_num = dphi / (2 * h) / (2 * np.pi)
    assert np.max(np.abs(f_num - rig.truth(ts).whirl_hz)) < 1e-5  # Hz
    # ratio ~0.42 with a narrow-band (1 Hz rms) frequency jitter
    dev = tr.whirl_hz[inside] - sc.whirl_ratio * tr.speed_hz[inside]
    assert 0.5 < dev.std() < 1.5  # ~160 correlation times: rms estimate good to ~15 %
    assert np.max(np.abs(tr.whirl_ratio[inside] - sc.whirl_ratio)) < 0.01


def test_dc_position___moves_with_speed___lift_and_shift_from_rest():
    rig = SimulatedRig("coastdown")
    sc = rig.scenario
    tr = rig.truth(np.array([0.1, 11.0, 60.0]))  # rest, 120 krpm dwell (air on), ~70 krpm
    assert tr.dc_m["FH"][0] == 0.0 and tr.dc_m["FV"][0] == 0.0
    push_x, push_y = (v * 1e-6 for v in sc.drive_air_push_um)
    assert tr.dc_m["FH"][1] == pytest.approx(sc.dc_shift_x_um[0] * 1e-6 + push_x)
    assert tr.dc_m["RV"][1] == pytest.approx(sc.dc_lift_y_um[1] * 1e-6 + push_y)
    s = tr.speed_rpm[2] / 120_000
    assert tr.dc_m["FH"][2] == pytest.approx(sc.dc_shift_x_um[0] * 1e-6 * s**2)
    assert tr.dc_m["FV"][2] == pytest.approx(sc.dc_lift_y_um[0] * 1e-6 * s)


def test_drive_air___pushes_the_rotor_until_the_coastdown_starts___signal_shows_it():
    # docs/background/methods.md: the first snapshot is pushed by the drive air, later ones not
    rig = SimulatedRig("coastdown", seed=4)
    p = rig.profile
    coast = next(s for s in p.segments if s.kind == "coast")
    rel = rig.scenario.drive_air_release_s
    air = p.air(np.array([0.0, p.air_on_s + rel, coast.t0 - 1e-3, coast.t0 + rel, 100.0]))
    assert air.tolist() == [0.0, 1.0, 1.0, 0.0, 0.0]
    # measured mean position (LS constant term) before and after the air goes off, at
    # nearly the same speed: the difference is the push (noise: 1σ ≈ 0.5 nm per window)
    out = []
    for t0 in (coast.t0 - 0.1, coast.t0 + rel + 0.01):
        t, v, _ = window(rig, t0, 0.08)
        tr = rig.truth(t)
        x = rig.channels[0].to_displacement_m(v[0])
        fit = fit_orders(x, tr.angle_rad, extra={"whirl": tr.whirl_phase_rad})
        no_air = rig.model.dc_m(tr.speed_hz * 2 * np.pi)["FH"].mean()
        out.append((fit["dc"], tr.dc_m["FH"].mean(), no_air))
    (before, want_b, still_b), (after, want_a, still_a) = out
    assert abs(before - want_b) < 5e-9 and abs(after - want_a) < 5e-9
    # what changed beyond the speed-dependent shift is the push, gone after the release
    push = rig.scenario.drive_air_push_um[0] * 1e-6
    assert (before - after) - (still_b - still_a) == pytest.approx(push, abs=10e-9)
