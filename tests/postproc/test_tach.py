"""Tests of postproc.tach: pulse train, sub-sample edges, speed, faults."""

from __future__ import annotations

import math

import numpy as np
import pytest

from postproc import synth, tach
from postproc.tach import (
    SpeedEstimate,
    TachEdges,
    TachSettings,
    estimate_speed,
    find_edges,
    pulse_train,
)

FS = 100_000.0
N = 20_000  # the old program's 0.2 s snapshot


def _tach(f0_hz: float, tau_s: float = math.inf, theta0: float = -1.0, **kw):
    return synth.tach_signal(N, FS, f0_hz, tau_s, theta0, **kw)


# --------------------------------------------------------------------------- settings


def test_tach_settings___defaults___are_the_vi_worked_example():
    s = TachSettings()
    assert (s.offset_v, s.threshold_v, s.scale) == (4.8, 1.5, 5.0)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"scale": 1.5}, "scale"),
        ({"hysteresis_v": -0.1}, "hysteresis_v"),
        ({"hysteresis_v": 25.0}, "hysteresis_v"),
        ({"offset_v": math.nan}, "offset_v"),
        ({"threshold_v": math.inf}, "threshold_v"),
        ({"min_pulse_s": -1e-6}, "min_pulse_s"),
        ({"min_pulse_s": "20us"}, "min_pulse_s"),
    ],
)
def test_tach_settings___bad_value___raises_naming_the_field(kwargs, field):
    with pytest.raises(ValueError, match=rf"TachSettings\.{field}"):
        TachSettings(**kwargs)


# --------------------------------------------------------------------------- pulse train


def test_pulse_train___vi_manual_worked_example___gives_5_and_0():
    # raw triggered 0.0 V / untriggered -4.78 V; Offset +4.8 V -> 4.8 / 0.02 V;
    # Threshold 1.5 V -> 1 / 0; Scale 5 -> 5 / 0 (docs/postproc-process.md, "Methods")
    raw = np.array([0.0, -4.78, 0.0, -4.78])
    settings = TachSettings(offset_v=4.8, threshold_v=1.5, scale=5.0, hysteresis_v=0.0)
    shifted = raw + settings.offset_v
    np.testing.assert_allclose(shifted, [4.8, 0.02, 4.8, 0.02], atol=1e-12)
    assert ((shifted > settings.threshold_v) * 1).tolist() == [1, 0, 1, 0]
    assert pulse_train(raw, settings).tolist() == [5.0, 0.0, 5.0, 0.0]
    # hysteresis does not change a clean signal's pulse train
    assert pulse_train(raw, TachSettings()).tolist() == [5.0, 0.0, 5.0, 0.0]


def test_pulse_train___noise_around_threshold___hysteresis_prevents_chatter():
    rng = np.random.default_rng(3)
    # a slow ramp through the threshold with 50 mV noise: one real transition
    y = np.linspace(-4.78, 0.0, 2000) + rng.normal(0.0, 0.05, 2000)
    no_hyst = pulse_train(y, TachSettings(hysteresis_v=0.0))
    with_hyst = pulse_train(y, TachSettings(hysteresis_v=0.3))
    rises = lambda p: int(np.count_nonzero(np.diff(p) > 0))  # noqa: E731
    assert rises(no_hyst) > 3      # the old single threshold chatters
    assert rises(with_hyst) == 1   # 0.3 V = 6 sigma of the noise


def test_pulse_train___short_spike_and_short_dip___removed_by_min_pulse_width():
    raw = np.full(1000, -4.78)
    raw[100:102] = 0.0          # 20 µs spike at 100 kHz: shorter than 30 µs
    raw[500:700] = 0.0          # a real pulse ...
    raw[600:601] = -4.78        # ... with a 10 µs dropout
    s = TachSettings(min_pulse_s=30e-6)
    p = pulse_train(raw, s, fs=FS)
    assert p[100] == 0.0
    assert np.all(p[500:700] == 5.0)
    assert np.count_nonzero(np.diff(p) > 0) == 1


# --------------------------------------------------------------------------- edges


def test_find_edges___band_limited_edges___sub_sample_accuracy_below_0p05us():
    # Gaussian-smoothed edges, 10 µs sigma (26 µs rise), trigger at 31 % of
    # the swing.  0.05 µs = 1/200 sample; at 2 kHz it is 0.036 deg of phase.
    raw, true = _tach(1999.7, tau_s=40.0)
    e = find_edges(raw, FS, TachSettings())
    assert e.n_edges == true.size
    assert np.max(np.abs(e.times_s - true)) < 0.05e-6
    # linear interpolation would be 0.7 µs off on this edge
    y = raw + 4.8
    k = np.flatnonzero((y[:-1] <= 1.5) & (y[1:] > 1.5)) + 1
    lin = (k - 1 + (1.5 - y[k - 1]) / (y[k] - y[k - 1])) / FS
    assert np.max(np.abs(lin - true)) > 10 * np.max(np.abs(e.times_s - true))


def test_find_edges___straight_ramp_edges___exact_crossing():
    # linear 100 µs ramps from the idle level: the 4 samples around each
    # crossing lie on the ramp, so the crossing is exact (no reconstruction
    # ripple from the ramp's corners)
    t = np.arange(N) / FS
    true = np.arange(0.0013, 0.2 - 1e-3, 1 / 733.3)
    p = (1.5 - 0.02) / 4.78                       # trigger at 31 % of the swing
    level = np.zeros(N)
    for te in true:
        near = np.abs(t - te) < 300e-6
        rise = np.clip((t[near] - te) / 100e-6 + p, 0.0, 1.0)
        level[near] = np.maximum(level[near], np.where(t[near] < te + 250e-6, rise, 0.0))
    raw = -4.78 + 4.78 * level
    e = find_edges(raw, FS, TachSettings())
    assert e.n_edges == true.size
    np.testing.assert_allclose(e.times_s, true, atol=1e-11)


def test_find_edges___noisy_tach___edge_jitter_matches_noise_over_slope():
    # 10 mV noise on an edge of slope ~0.17 V/µs at the trigger: ~0.06 µs rms
    raw, true = _tach(517.3, noise_v=0.010, rng=np.random.default_rng(5))
    e = find_edges(raw, FS, TachSettings())
    err = e.times_s - true
    assert e.n_edges == true.size and e.n_extra == 0
    assert np.sqrt(np.mean(err**2)) < 0.15e-6
    assert abs(np.mean(err)) < 0.03e-6


def test_find_edges___times_are_measured_from_the_first_sample():
    raw = np.full(100, -4.78)
    raw[40:60] = 0.0
    e = find_edges(raw, FS, TachSettings(min_pulse_s=0.0))
    # a sharp step between samples 39 and 40: crossing between them
    assert 39 / FS <= e.times_s[0] <= 40 / FS


def test_find_edges___one_missing_pulse___counted_and_revolutions_bridged():
    raw, true = _tach(500.0, theta0=-0.5)
    period_samples = int(FS / 500.0)
    # blank the 10th pulse
    i = int(round(true[9] * FS))
    raw[i - 20 : i + period_samples // 2] = -4.78
    e = find_edges(raw, FS, TachSettings())
    assert e.n_missing == 1 and e.n_extra == 0
    expect = np.delete(true, 9)
    np.testing.assert_allclose(e.times_s, expect, atol=0.1e-6)
    assert e.revs[9] - e.revs[8] == 2
    assert e.revs[-1] == true.size - 1
    assert "missing" in e.message


def test_find_edges___extra_pulses___rejected_and_counted():
    raw, true = _tach(500.0, theta0=-0.5)
    # a spurious 60 µs reflection at 55 % of revolution 5, and a double pulse
    # 0.25 rev after revolution 12's edge (both wider than min_pulse_s)
    for t_extra in (true[5] + 0.55 / 500.0, true[12] + 0.25 / 500.0):
        i = int(round(t_extra * FS))
        raw[i : i + 6] = 0.0
    e = find_edges(raw, FS, TachSettings())
    assert e.n_extra == 2 and e.n_missing == 0
    np.testing.assert_allclose(e.times_s, true, atol=0.1e-6)
    np.testing.assert_array_equal(e.revs, np.arange(true.size))
    assert e.raw_times_s.size == true.size + 2


def test_find_edges___extra_pulse_before_the_first_real_edge___rejected():
    # a double pulse at the very start of the window (its real edge came
    # before the window): the greedy pass must trust the first edge, the
    # smooth-fit pass removes it
    raw, true = _tach(1700.0, theta0=-2 * np.pi * 0.7)   # first real edge 0.7 rev in
    raw[5:12] = 0.0
    e = find_edges(raw, FS, TachSettings())
    assert e.n_extra == 1 and e.n_missing == 0
    np.testing.assert_allclose(e.times_s, true, atol=0.1e-6)
    np.testing.assert_array_equal(e.revs, np.arange(true.size))


def test_find_edges___nan_samples___hold_state_and_edges_elsewhere_survive():
    raw, true = _tach(500.0)
    raw[5000:5600] = np.nan
    e = find_edges(raw, FS, TachSettings())
    outside = (true < 4990 / FS) | (true > 5610 / FS)
    # every true edge outside the NaN block is found, within 0.1 µs
    for t in true[outside]:
        assert np.min(np.abs(e.times_s - t)) < 0.1e-6
    assert "NaN" in e.message


def test_find_edges___stuck_tach___flagged_with_no_edges():
    for level in (-4.78, 0.0):
        e = find_edges(np.full(N, level), FS, TachSettings())
        assert isinstance(e, TachEdges)
        assert e.stuck and e.n_edges == 0
        assert ("stuck low" if level < -1 else "stuck high") in e.message


def test_find_edges___bad_arguments___raise_naming_them():
    with pytest.raises(ValueError, match="1-D"):
        find_edges(np.zeros((2, 10)), FS, TachSettings())
    with pytest.raises(ValueError, match="fs"):
        find_edges(np.zeros(10), 0.0, TachSettings())


def test_pulse_train_settings___legacy_0_5_pulse_train___edges_at_the_rising_sample():
    p = np.zeros(1000)
    p[100:150] = 5.0
    p[600:650] = 5.0
    e = find_edges(p, FS, TachSettings.for_pulse_train(5.0))
    # crossing of 2.5 between 0 and 5: half-way between samples (linear, sharp step)
    assert e.n_edges == 2
    np.testing.assert_allclose(e.times_s * FS, [99.5, 599.5], atol=0.5)


# --------------------------------------------------------------------------- speed


def test_estimate_speed___500hz_constant___pulse_method_exact():
    raw, _ = _tach(500.0)
    s = estimate_speed(raw, FS, TachSettings())
    assert isinstance(s, SpeedEstimate)
    assert s.method == "pulse"
    assert s.speed_hz == pytest.approx(500.0, rel=1e-7)   # sub-sample edges: ~1e-9
    assert s.speed_rpm == pytest.approx(30_000.0, rel=1e-7)
    assert abs(s.speed_change_hz) < 1e-4


def test_estimate_speed___coastdown_tau_40s___speed_change_across_window():
    f0, tau = 1000.0, 40.0
    raw, true = _tach(f0, tau_s=tau)
    s = estimate_speed(raw, FS, TachSettings())
    # true speed at the first and last edge
    f_first, f_last = f0 * math.exp(-true[0] / tau), f0 * math.exp(-true[-1] / tau)
    assert s.speed_change_hz == pytest.approx(f_last - f_first, rel=1e-3)   # ≈ -5 Hz
    # mean speed = revolutions / time between first and last edge; each edge
    # is within 0.05 µs, so over ~0.2 s the relative error is < 5e-7
    assert s.speed_hz == pytest.approx((true.size - 1) / (true[-1] - true[0]), rel=5e-7)


def test_estimate_speed___15hz___tone_method_within_1p5_percent():
    # three cycles in 0.2 s; Hann window + 8x padding + parabolic peak: the
    # measured error over start phases is < 1 %
    for theta0 in (-0.3, -2.0, -5.0):
        raw, _ = _tach(15.0, theta0=theta0)
        s = estimate_speed(raw, FS, TachSettings())
        assert s.method == "tone"
        assert s.speed_hz == pytest.approx(15.0, rel=0.015)
        assert math.isnan(s.speed_change_hz)


def test_estimate_speed___6hz_two_edges___falls_back_to_pulse_with_message():
    raw, _ = _tach(6.0, theta0=-0.3)
    s = estimate_speed(raw, FS, TachSettings())
    assert s.method == "pulse"
    assert s.speed_hz == pytest.approx(6.0, rel=1e-6)
    assert "tone" in s.message


@pytest.mark.parametrize("case", ["standstill", "stuck_high", "one_edge", "empty", "all_nan"])
def test_estimate_speed___no_usable_tach___no_speed_result_not_an_exception(case):
    if case == "standstill":
        raw = np.full(N, -4.78) + np.random.default_rng(0).normal(0, 0.01, N)
    elif case == "stuck_high":
        raw = np.full(N, 0.0)
    elif case == "one_edge":
        raw, _ = _tach(3.0, theta0=-0.3)
    elif case == "empty":
        raw = np.zeros(0)
    else:
        raw = np.full(N, np.nan)
    s = estimate_speed(raw, FS, TachSettings())
    assert s.method == "none"
    assert math.isnan(s.speed_hz) and not s.ok
    assert s.message.startswith("no speed")


def test_estimate_speed___random_glitches_not_a_tach___no_speed_irregular():
    rng = np.random.default_rng(0)
    raw = np.full(N, -4.78)
    for i in rng.integers(0, N - 100, 60):
        raw[i : i + 5] = 0.0
    s = estimate_speed(raw, FS, TachSettings())
    assert s.method == "none" and s.edges.irregular
    assert "irregular" in s.message


def test_estimate_speed___missing_pulse___speed_still_exact():
    raw, true = _tach(800.0, theta0=-0.5)
    i = int(round(true[20] * FS))
    raw[i - 20 : i + 40] = -4.78
    s = estimate_speed(raw, FS, TachSettings())
    assert s.method == "pulse" and s.edges.n_missing == 1
    assert s.speed_hz == pytest.approx(800.0, rel=1e-7)


# --------------------------------------------------------------------------- kernel twin


def test_estimate_speed___spin_up_from_rest_30_to_150hz_in_a_window___edges_regular_and_exact():
    # the rig's spin-up (5 s to 60 krpm from rest): 0.6-0.8 s after the start the speed
    # rises from ~30 to ~150 Hz within one 0.2 s window -- the edge cleaning used to call
    # that "irregular" (12 missing, 3 extra) and the batch lost the window
    from dataclasses import replace

    from hardware_mock import SCENARIOS, SimulatedRig
    from postproc.sync import sync_response

    rig = SimulatedRig(replace(SCENARIOS["coastdown_short"], spinup_s=5.0), sample_rate_hz=FS,
                       seed=1)
    roles = [c.role for c in rig.channels]
    s0 = 60_000
    block = rig.read(s0, N)
    est = estimate_speed(block[roles.index("tach")], FS, TachSettings())
    true = rig.tach_edge_times(s0 / FS, (s0 + N) / FS) - s0 / FS
    assert est.method == "pulse" and est.edges.n_missing == est.edges.n_extra == 0
    assert est.edges.n_edges == true.size >= 15
    # the rig's band-limited tach: sub-sample edges within 1 µs (0.04° at 100 Hz)
    assert np.max(np.abs(est.edges.times_s - true)) < 1e-6
    # 1 µs edge errors over the 0.15 s between first and last edge: < 1e-5 of the speed
    assert est.speed_hz == pytest.approx((true.size - 1) / (true[-1] - true[0]), rel=1e-5)
    # speed change first -> last edge (truth ~72 Hz) from the quadratic fit of edge time vs
    # revolution, a diagnostic: a from-rest spin-up is not quadratic in k, so within 30 %
    change = np.diff(rig.truth(s0 / FS + true[[0, -1]]).speed_hz)[0]
    assert est.speed_change_hz == pytest.approx(change, rel=0.3)
    # and the angle fit follows the acceleration: 1X of FH against the truth at the
    # window centre (the response itself changes across the window: 5 %, 3°)
    ch = rig.channels[roles.index("FH")]
    res = sync_response(ch.to_displacement_m(block[roles.index("FH")]), FS, est.edges, orders=(1,))
    truth = rig.truth(np.array([(s0 + N / 2) / FS])).phasor_m["FH"][1][0]
    assert res.ok
    assert abs(res.phasors[1].complex) == pytest.approx(abs(truth), rel=0.05)
    assert abs(math.degrees(np.angle(res.phasors[1].complex / truth))) < 3.0


def test_find_edges___missing_or_extra_pulse_during_a_fast_run_up___still_detected():
    # a run-up from ~80 to ~280 Hz in 30 revolutions (every interval 8 % shorter than the
    # one before): the smooth-speed-change rule must not hide a fault
    k = np.arange(30)
    times = 0.002 + k / 80.0 - (k / 80.0) ** 2
    t_miss = np.delete(times, 12)
    t_extra = np.insert(times, 12, 0.5 * (times[11] + times[12]))
    _, revs, n_missing, n_extra, _ = tach._clean_edges(times)
    assert n_missing == n_extra == 0 and revs[-1] == times.size - 1
    # the fault is flagged (the window is reported, never silently computed); with the
    # speed tripling in the window the greedy cleaning cannot always name the count
    for faulty in (t_miss, t_extra):
        _, _, n_missing, n_extra, _ = tach._clean_edges(faulty)
        assert n_missing + n_extra >= 1
