"""Tests of postproc.sync: both synchronous estimators, conventions, bad input.

Noise bounds: with Gaussian noise σ = 0.1·A on 20 000 samples the least-squares
standard error is σ·sqrt(2/N)/A = 0.1 % in amplitude and 0.057° in phase
(the Cramér–Rao bound; no unbiased estimator can do better).  The reduced
sweeps below allow 4σ (0.4 %, 0.25°) at constant speed and 5σ (0.5 %, 0.3°)
during the coast-down; the full sweep with the binding numbers is
``benchmarks/bench_sync_accuracy.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from postproc import synth
from postproc.sync import (
    OrderPhasor,
    SyncResult,
    subsync_residual,
    sync_response,
    sync_response_multi,
    wrap_phase,
)
from postproc.tach import TachSettings, find_edges

FS = 100_000.0
N = 20_000


def _errors(result: SyncResult, truth: complex, order: float = 1.0) -> tuple[float, float]:
    """(amplitude error %, phase error deg) of one order."""
    p = result.phasors[order]
    amp_err = 100.0 * (p.amp - abs(truth)) / abs(truth)
    ph_err = (math.degrees(p.phase_rad - np.angle(truth)) + 180.0) % 360.0 - 180.0
    return amp_err, ph_err


# --------------------------------------------------------------------------- conventions


@pytest.mark.parametrize("method", ["default", "thesis"])
def test_sync___cosine_peaking_quarter_rev_after_edge___phase_is_minus_90deg(method):
    f = 500.0
    edges = np.arange(0.0, 0.2, 1 / f) + 0.37e-3
    t = np.arange(N) / FS
    x = 3.0 * np.cos(2 * np.pi * f * (t - edges[0]) - np.pi / 2)
    r = sync_response(x, FS, edges, orders=(1,), method=method)
    assert r.ok and r.method == method
    # thesis: nearest-sample peak and whole-sample edges, 1.8 deg per sample at 500 Hz
    tol = 1e-6 if method == "default" else 1.8
    assert r.phasors[1].phase_deg == pytest.approx(-90.0, abs=tol)
    # default: the float32 design basis (rounding 6e-8) limits it to ~1e-8
    assert r.phasors[1].amp == pytest.approx(3.0, rel=1e-7 if method == "default" else 0.01)


def test_sync___response_peaking_at_the_edge___phase_is_0_not_minus_360():
    f = 400.0
    edges = np.arange(0.0, 0.2, 1 / f)
    x = np.cos(2 * np.pi * f * np.arange(N) / FS)
    ph = sync_response(x, FS, edges, orders=(1,)).phasors[1].phase_rad
    assert -2 * np.pi < ph <= 0.0 and abs(ph) < 1e-7


def test_wrap_phase___maps_into_minus_2pi_to_0():
    vals = np.array([0.0, -0.0, 2 * np.pi, -2 * np.pi, 0.1, -0.1, 7.0, -7.0])
    w = wrap_phase(vals)
    assert np.all((w > -2 * np.pi) & (w <= 0.0))
    np.testing.assert_allclose(np.exp(1j * w), np.exp(1j * vals), atol=1e-12)
    assert wrap_phase(0.0) == 0.0 and math.copysign(1.0, wrap_phase(-0.0)) == 1.0


def test_order_phasor___complex_and_degrees_are_consistent():
    p = OrderPhasor.from_complex(complex(0.0, -2.0))
    assert p.amp == pytest.approx(2.0) and p.phase_deg == pytest.approx(-90.0)
    assert p.complex == pytest.approx(complex(0.0, -2.0))


# --------------------------------------------------------------------------- default accuracy


def test_sync_default___noise_free_mix_exact_edges___recovers_every_order_exactly():
    snap = synth.snapshot(317.3, synth.thesis_mix(1.3, -123.0), seed=2)
    r = sync_response(snap.x, FS, snap.edges_s, orders=(0.5, 1, 2, 3, 4))
    for order, truth in snap.phasors.items():
        a, p = _errors(r, truth, order)
        # the fit runs on float32 samples and a float32 design (rounding 6e-8 each):
        # 1e-5 % and 1e-5 deg are ~1e-7 relative, a few roundings
        assert abs(a) < 1e-5 and abs(p) < 1e-5, order


@pytest.mark.parametrize("f_hz", [20.0, 63.0, 200.0, 631.0, 2000.0])
def test_sync_default___constant_speed_noise_0p1___amplitude_0p4pct_phase_0p25deg(f_hz):
    # tach edges from the synthetic band-limited tach, found by find_edges
    for i, (amp, phase) in enumerate([(0.2, -90.0), (1.8, -90.0), (1.0, -5.0), (1.0, -355.0)]):
        snap = synth.snapshot(f_hz, synth.thesis_mix(amp, phase), noise=0.1 * amp,
                              seed=100 + i + int(f_hz))
        edges = find_edges(snap.tach_v, FS, TachSettings())
        r = sync_response(snap.x, FS, edges, orders=(1,))
        a, p = _errors(r, snap.phasors[1.0])
        assert abs(a) < 0.4 and abs(p) < 0.25, (f_hz, amp, phase, a, p)


@pytest.mark.parametrize("f_hz", [20.0, 200.0, 2000.0])
def test_sync_default___coastdown_tau_40s___amplitude_0p5pct_phase_0p3deg(f_hz):
    for i, (amp, phase) in enumerate([(0.2, -90.0), (1.0, -200.0)]):
        snap = synth.snapshot(f_hz, synth.thesis_mix(amp, phase), tau_s=40.0,
                              noise=0.1 * amp, seed=200 + i + int(f_hz))
        edges = find_edges(snap.tach_v, FS, TachSettings())
        r = sync_response(snap.x, FS, edges, orders=(1, 2))
        a, p = _errors(r, snap.phasors[1.0])
        assert abs(a) < 0.5 and abs(p) < 0.3, (f_hz, amp, phase, a, p)
        assert r.speed_hz == pytest.approx(f_hz, rel=1e-3)   # mean ≈ centre speed


def test_sync_default___coastdown_without_angle_fit_would_fail___fit_matters():
    # A constant-speed angle model (θ linear between first and last edge) is
    # ~0.5 % off in speed at the window ends during a 40 s coast-down; the
    # polynomial fit of the edges removes it.  Noise-free so only the model counts.
    snap = synth.snapshot(1500.0, {1.0: 1.0 + 0j}, tau_s=40.0, seed=4, tach_noise_v=0.0)
    edges = find_edges(snap.tach_v, FS, TachSettings())
    r = sync_response(snap.x, FS, edges, orders=(1,))
    a, p = _errors(r, snap.phasors[1.0])
    assert abs(a) < 0.01 and abs(p) < 0.01
    # the same signal analysed as if the speed were constant loses amplitude
    theta_lin = 2 * np.pi * 1500.0 * (np.arange(N) / FS - edges.times_s[0])
    c = np.mean(snap.x * np.exp(-1j * theta_lin)) * 2
    assert abs(abs(c) - 1.0) > 0.05


def test_sync_default___fast_runup_10pct_in_window___angle_fit_degree_follows():
    # speed rising ~10 % within the window (τ = −2 s); noise-free, so only the
    # angle model counts: < 1e-3 % and 0.01°
    snap = synth.snapshot(300.0, synth.thesis_mix(1.0, -40.0), tau_s=-2.0, seed=3,
                          tach_noise_v=0.0)
    r = sync_response(snap.x, FS, find_edges(snap.tach_v, FS, TachSettings()), orders=(1, 2))
    for order in (1.0, 2.0):
        a, p = _errors(r, snap.phasors[order], order)
        assert abs(a) < 1e-3 and abs(p) < 0.01
    assert r.message == ""


# --------------------------------------------------------------------------- thesis method


def test_sync_thesis___accuracy_like_the_thesis___large_below_100hz_small_above_300():
    def amp_err(f_hz, seed):
        snap = synth.snapshot(f_hz, synth.thesis_mix(1.0, -90.0), noise=0.1, seed=seed)
        edges = find_edges(snap.tach_v, FS, TachSettings())
        r = sync_response(snap.x, FS, edges, orders=(1,), method="thesis")
        return _errors(r, snap.phasors[1.0])

    # the thesis: "amplitude error < 5 % above 100 Hz, < 1 % above 200 Hz,
    # large below"; this reproduction crosses 5 % near 170 Hz (see the benchmark)
    a20, _ = amp_err(20.0, 1)
    a50, _ = amp_err(50.0, 2)
    assert abs(a20) > 50.0 and abs(a50) > 20.0
    for f_hz, seed in ((400.0, 3), (1000.0, 4)):
        a, p = amp_err(f_hz, seed)
        assert abs(a) < 3.0 and abs(p) < 3.0 + 360 * f_hz / FS


@pytest.mark.parametrize("f_hz", [20.0, 517.3, 2000.0, 12_000.0])
def test_thesis_bandpass___closed_form___equals_scipy_butter(f_hz):
    from scipy import signal

    from postproc.sync import _thesis_bandpass

    band = (0.97 * f_hz, 1.03 * f_hz)
    ref = signal.butter(1, band, btype="bandpass", output="sos", fs=FS)
    np.testing.assert_allclose(_thesis_bandpass(*band, FS), ref, rtol=1e-9, atol=1e-15)


def test_sync___both_methods_agree_within_thesis_resolution_at_500hz():
    snap = synth.snapshot(500.0, synth.thesis_mix(1.0, -140.0), noise=0.05, seed=9)
    edges = find_edges(snap.tach_v, FS, TachSettings())
    d = sync_response(snap.x, FS, edges, orders=(1, 2))
    t = sync_response(snap.x, FS, edges, orders=(1, 2), method="thesis")
    for order in (1, 2):
        # thesis resolution: one sample = 360·n·f/fs deg (1.8° at 1X, 3.6° at 2X),
        # amplitude within its ~1 % noise-peak bias at this speed
        res_deg = 360.0 * order * 500.0 / FS
        dphi = (d.phasors[order].phase_deg - t.phasors[order].phase_deg + 180) % 360 - 180
        assert abs(dphi) < res_deg
        assert t.phasors[order].amp == pytest.approx(d.phasors[order].amp, rel=0.02)


@pytest.mark.parametrize(("f_hz", "quantity"), [(50.0, "amp"), (150.0, "amp"),
                                               (40.0, "phase"), (2000.0, "phase")])
def test_sync_default___ten_times_better_than_thesis_where_noise_allows(f_hz, quantity):
    # RMS over 4 windows.  Above ~250 Hz the thesis amplitude error (0.2–1 %)
    # and at 100–1000 Hz its phase error (1–3°) come within 10x of the noise
    # limit of any estimator (0.1 %, 0.057°; see the benchmark), so the ratio
    # is checked where the thesis method's own errors dominate: filter
    # transients at low speed, whole-sample timing at 2 kHz.
    d_err, t_err = [], []
    for i, (amp, phase) in enumerate([(0.2, -90.0), (1.8, -90.0), (1.0, -5.0), (1.0, -185.0)]):
        snap = synth.snapshot(f_hz, synth.thesis_mix(amp, phase), noise=0.1 * amp,
                              seed=300 + i + int(f_hz))
        edges = find_edges(snap.tach_v, FS, TachSettings())
        k = 0 if quantity == "amp" else 1
        d_err.append(_errors(sync_response(snap.x, FS, edges, orders=(1,)), snap.phasors[1.0])[k])
        t_err.append(_errors(sync_response(snap.x, FS, edges, orders=(1,), method="thesis"),
                             snap.phasors[1.0])[k])
    rms = lambda v: float(np.sqrt(np.mean(np.square(v))))  # noqa: E731
    assert rms(t_err) >= 10.0 * rms(d_err)


def test_sync_thesis___2khz___phase_quantised_by_whole_samples():
    # at exactly 2 kHz = 50 samples per revolution every edge and peak falls on
    # the same sub-sample position: no dithering, the error stays within one
    # sample (7.2°) and is not zero -- the old program's resolution
    f = 2000.0
    edges = np.arange(0.0, 0.2, 1 / f) + 0.3e-5
    x = np.cos(2 * np.pi * f * (np.arange(N) / FS - edges[0]) - math.radians(100.0))
    r = sync_response(x, FS, edges, orders=(1,), method="thesis")
    err = r.phasors[1].phase_deg + 100.0
    assert 0.5 < abs(err) < 7.2


# --------------------------------------------------------------------------- revolutions, faults


def test_sync___missing_pulse_in_tach_edges___same_answer_as_complete_edges():
    snap = synth.snapshot(700.0, synth.thesis_mix(1.0, -60.0), noise=0.1, seed=11)
    full = sync_response(snap.x, FS, snap.edges_s, orders=(0.5, 1))
    holed = np.delete(snap.edges_s, [17, 40, 41])
    r_arr = sync_response(snap.x, FS, holed, orders=(0.5, 1))
    raw = snap.tach_v.copy()
    i = int(round(snap.edges_s[17] * FS))
    raw[i - 20 : i + 40] = -4.78
    e = find_edges(raw, FS, TachSettings())
    assert e.n_missing == 1
    r_edges = sync_response(snap.x, FS, e, orders=(0.5, 1))
    for r in (r_arr, r_edges):
        assert r.ok and r.n_revs == full.n_revs
        for order in (0.5, 1):
            assert r.phasors[order].complex == pytest.approx(full.phasors[order].complex,
                                                             abs=2e-4)


@pytest.mark.parametrize("method", ["default", "thesis"])
@pytest.mark.parametrize("case", ["no_edges", "one_rev", "nan", "edges_outside"])
def test_sync___unusable_window___ok_false_with_message_not_exception(method, case):
    x = np.cos(2 * np.pi * 300.0 * np.arange(N) / FS)
    edges = np.arange(0.0, 0.2, 1 / 300.0)
    if case == "no_edges":
        edges = np.zeros(0)
    elif case == "one_rev":
        edges = edges[:2]
    elif case == "nan":
        x = x.copy()
        x[100] = np.nan
    else:
        edges = edges + 1.0
    r = sync_response(x, FS, edges, orders=(1, 2), method=method)
    assert not r.ok
    assert all(math.isnan(p.amp) for p in r.phasors.values())
    expect = {"no_edges": "no tach edges", "one_rev": "too few revolutions",
              "nan": "NaN", "edges_outside": "no tach edges"}[case]
    assert expect in r.message


def test_sync___irregular_tach_edges___ok_false():
    rng = np.random.default_rng(0)
    raw = np.full(N, -4.78)
    for i in rng.integers(0, N - 100, 60):
        raw[i : i + 5] = 0.0
    e = find_edges(raw, FS, TachSettings())
    r = sync_response(np.ones(N), FS, e, orders=(1,))
    assert not r.ok and "irregular" in r.message
    assert np.isnan(subsync_residual(np.ones(N), FS, e)).all()


def test_sync___order_above_nyquist___nan_for_that_order_only():
    f = 2000.0
    edges = np.arange(0.0, 0.2, 1 / f)
    x = np.cos(2 * np.pi * f * np.arange(N) / FS)
    r = sync_response(x, FS, edges, orders=(1, 25))
    assert r.ok and r.phasors[1].amp == pytest.approx(1.0, rel=1e-7)   # float32 basis
    assert math.isnan(r.phasors[25].amp)
    assert "25X" in r.message


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"method": "fft"}, "method"),
        ({"orders": (0,)}, "orders"),
        ({"orders": ()}, "orders"),
        ({"orders": (math.pi,)}, "ratio of small integers"),
    ],
)
def test_sync___bad_arguments___raise_value_error_naming_them(kwargs, match):
    x = np.zeros(1000)
    with pytest.raises(ValueError, match=match):
        sync_response(x, FS, np.arange(0.0, 0.01, 1e-3), **kwargs)
    with pytest.raises(ValueError, match="1-D"):
        sync_response(np.zeros((2, 10)), FS, np.zeros(0))
    with pytest.raises(ValueError, match="fs"):
        sync_response(x, -1.0, np.zeros(0))


# --------------------------------------------------------------------------- sub-synchronous


def test_subsync_residual___keeps_whirl_and_mean___removes_1x_and_above():
    f = 600.0
    snap = synth.snapshot(f, synth.thesis_mix(1.0, -70.0), noise=0.02, seed=13)
    t = np.arange(N) / FS
    whirl = 0.3 * np.cos(2 * np.pi * 0.43 * f * t + 0.4)
    x = snap.x + whirl + 5.0
    res = subsync_residual(x, FS, find_edges(snap.tach_v, FS, TachSettings()))
    mid = slice(2000, N - 2000)   # away from the low-pass's end transients
    assert np.mean(res[mid]) == pytest.approx(5.0, abs=0.01)
    # what is left is 0.5X + whirl (+ filtered noise): 1X..4X gone
    expect = 5.0 + whirl + np.real(snap.phasors[0.5] * np.exp(0.5j * snap.theta_rad))
    assert np.sqrt(np.mean((res[mid] - expect[mid]) ** 2)) < 0.02
    c1 = 2 * np.mean(res[mid] * np.exp(-1j * snap.theta_rad[mid]))
    assert abs(c1) < 0.01


def test_subsync_residual___no_speed___all_nan():
    out = subsync_residual(np.ones(N), FS, np.zeros(0))
    assert out.shape == (N,) and np.isnan(out).all()


# --------------------------------------------------------------------------- kernel twins


@pytest.mark.parametrize("f_hz", [20.0, 500.0, 2000.0])
def test_sync_multi___four_probes_one_fit___each_row_its_ground_truth_and_independent(f_hz):
    snap = synth.snapshot(f_hz, synth.thesis_mix(1.0, -70.0), seed=20)
    truths = [synth.thesis_mix(1.0, -70.0 - 40 * i) for i in range(4)]
    rng = np.random.default_rng(21)
    # four probes on one rotor angle (one tach), each its own response and noise
    x = np.stack([synth.order_signal(snap.theta_rad, p, noise=0.1, rng=rng) for p in truths])
    x[:, :] += 3.0   # a large mean position: centred before the float32 fit
    edges = find_edges(snap.tach_v, FS, TachSettings())
    multi = sync_response_multi(x, FS, edges, orders=(0.5, 1, 2))
    # rows are fitted independently: reversed rows give the reversed results exactly
    rev = sync_response_multi(x[::-1].copy(), FS, edges, orders=(0.5, 1, 2))
    for i in range(4):
        assert multi[i].ok and multi[i].n_revs == rev[3 - i].n_revs
        for o in (0.5, 1, 2):
            p = multi[i].phasors[o].complex
            assert p == rev[3 - i].phasors[o].complex
            if o == 0.5:
                continue   # referred to the first edge found, which may be either of a pair
            true = truths[i][o]
            # noise σ = 0.1 on 20 000 samples: standard error of each phasor component
            # ≈ σ·sqrt(2/N) = 1e-3; 5e-3 is 5σ (and far above the float32 rounding, ~1e-7)
            assert abs(p - true) < 5e-3


def test_sync_multi___nan_row_and_unusable_edges___fail_alone_or_together():
    snap = synth.snapshot(400.0, synth.thesis_mix(1.0, -30.0), noise=0.0, seed=3)
    x = np.stack([snap.x, snap.x, snap.x]).astype(np.float32)
    x[1, 100] = np.nan
    edges = find_edges(snap.tach_v, FS, TachSettings())
    res = sync_response_multi(x, FS, edges, orders=(1,))
    assert res[0].ok and res[2].ok and not res[1].ok and "NaN" in res[1].message
    assert res[0].phasors[1].complex == res[2].phasors[1].complex
    none = sync_response_multi(x, FS, np.zeros(0), orders=(1,))
    assert all(not r.ok and "no tach edges" in r.message for r in none)
    with pytest.raises(ValueError, match="2-D"):
        sync_response_multi(snap.x, FS, edges)


