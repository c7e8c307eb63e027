"""The Qt-free live model: values against the known truth of synthetic rig signals."""

from __future__ import annotations

import cmath
import math

import numpy as np
import pytest

from postproc.spectra import amplitude_spectrum
from postproc.tach import TachSettings
from rigdaq.live import LiveModel

UM = 1e-6


def _p(amp_um: float, phase_deg: float) -> complex:
    return amp_um * UM * cmath.exp(1j * math.radians(phase_deg))


# A forward 1X orbit in both planes (Y lags X by 90°) with a 2X in FH.
PHASORS = {
    "FH": {1.0: _p(20.0, -60.0), 2.0: _p(3.0, -10.0)},
    "FV": {1.0: _p(20.0, -150.0)},
    "RH": {1.0: _p(12.0, -30.0)},
    "RV": {1.0: _p(8.0, -120.0)},
}


def _model(src, **kw) -> LiveModel:
    return LiveModel(src, TachSettings(), **kw)


def test_compute_once___constant_1000hz___speed_phasors_and_spectrum_match_truth(make_source):
    src = make_source(1000.0, phasors=PHASORS)
    src.feed(0.25)
    st = _model(src).compute_once()
    assert st is not None
    # pulse method over ~200 revolutions of a noise-free tach: far better than 1e-4
    assert st.speed_hz == pytest.approx(1000.0, rel=1e-4)
    assert st.speed_method == "pulse"
    assert st.speed_krpm == pytest.approx(60.0, rel=1e-4)
    for role, orders in PHASORS.items():
        for order, p in orders.items():
            amp_um, deg = st.phasors[role][order]
            # exact synthetic orders, whole revolutions: 0.5 % / 0.5° is generous
            assert amp_um == pytest.approx(abs(p) / UM, rel=5e-3)
            assert (deg - math.degrees(cmath.phase(p)) + 180) % 360 - 180 == pytest.approx(
                0.0, abs=0.5
            )
    # spectrum: 1000 Hz falls on a bin of the 0.2 s window, Hann amplitude is exact there
    k = int(np.argmin(abs(st.freq_hz - 1000.0)))
    assert st.spectrum_um["FH"][k] == pytest.approx(20.0, rel=1e-2)
    k2 = int(np.argmin(abs(st.freq_hz - 2000.0)))
    assert st.spectrum_um["FH"][k2] == pytest.approx(3.0, rel=2e-2)
    assert st.freq_hz[-1] <= 12_500.0
    # one Bode point, 1X amplitude as truth
    h = st.history
    assert h.n_points == 1
    assert h.amp1x_um["RH"][0] == pytest.approx(12.0, rel=5e-3)
    # compensated phase: FV measured −150°, ζ = 90° → lag ψ = 150°, φ = 240°, shown −240°
    assert st.phase1x_comp_deg["FV"] == pytest.approx(-240.0, abs=0.5)
    # no sub-synchronous content: the indicator's peak is tiny (leakage only)
    assert st.subsync is not None and st.subsync.amp_um < 0.2


def test_orbits___forward_circle___ellipse_keyphasor_and_arrows_follow_travel(make_source):
    ph = {"FH": {1.0: _p(10.0, -40.0)}, "FV": {1.0: _p(10.0, -130.0)},
          "RH": {1.0: _p(5.0, 0.0)}, "RV": {1.0: _p(5.0, 90.0)}}  # Rear: backward
    src = make_source(500.0, phasors=ph)
    src.feed(0.25)
    st = _model(src).compute_once()
    front, rear = st.orbits["Front"], st.orbits["Rear"]
    assert front.major_um == pytest.approx(10.0, rel=1e-2)
    assert front.minor_um == pytest.approx(10.0, rel=1e-2)
    assert front.forward is True
    assert rear.forward is False
    # keyphasor dot = position at the tach edge (θ = 0) about the mean: Re(P); the mean
    # of a 0.2 s window holds < 0.1 µm of 1X residue (partial revolution), hence 0.2 µm
    kx, ky = front.keyphasor_um
    assert kx == pytest.approx(10.0 * math.cos(math.radians(-40.0)), abs=0.2)
    assert ky == pytest.approx(10.0 * math.cos(math.radians(-130.0)), abs=0.2)
    # the synchronous average is a closed 1X circle of radius 10 µm through the dot
    np.testing.assert_allclose(np.hypot(front.avg_x_um, front.avg_y_um), 10.0, rtol=2e-2)
    assert front.avg_x_um[0] == pytest.approx(kx) and front.n_avg_revs >= 90
    # traces and orbits are shown about their mean
    assert abs(front.x_um.mean()) < 1.0
    assert abs(st.trace_um["FV"].mean()) < 1.0
    # one revolution at 500 Hz and 100 kHz: 200 samples (+ the interpolated dot)
    assert 199 <= front.rev_x_um.size <= 202
    # travel direction: counter-clockwise (forward) in front, clockwise in rear
    for orb, sign in ((front, 1.0), (rear, -1.0)):
        cx, cy = orb.avg_x_um.mean(), orb.avg_y_um.mean()
        assert orb.arrows.shape == (3, 3)
        for x, y, ang in orb.arrows:
            cross = (x - cx) * math.sin(math.radians(ang)) - (y - cy) * math.cos(math.radians(ang))
            assert sign * cross > 0


def test_history___coastdown___bode_and_cascade_grow_with_falling_speed(make_source):
    # fast synthetic coast-down (τ = 2 s) so 1.2 s of signal spans ~45 → 25 krpm
    src = make_source(750.0, tau_s=2.0, phasors=PHASORS, ring_s=0.5)
    model = _model(src, bode_step_krpm=0.5, cascade_step_krpm=2.0)
    states = []
    for _ in range(12):
        src.feed(0.1)
        st = model.compute_once()
        if st is not None:
            states.append(st)
    h = states[-1].history
    assert h.n_points >= 8
    assert np.all(np.diff(h.speed_krpm) < 0)
    # each point is the mean speed of its 0.2 s window: within 1 % of the truth
    t_mid = h.t_s - 0.1
    truth_krpm = 750.0 * np.exp(-t_mid / 2.0) * 0.06
    np.testing.assert_allclose(h.speed_krpm, truth_krpm, rtol=1e-2)
    np.testing.assert_allclose(h.amp1x_um["FH"], 20.0, rtol=1e-2)
    assert h.cascade_rows >= 5
    filled = np.flatnonzero(h.cascade_amp_um["FH"].max(axis=1) > 0)
    assert filled.size == h.cascade_rows
    # the dB image is 20·log10(µm) floored at −40 dB (0.01 µm), and the floor where empty
    amp = h.cascade_amp_um["FH"][filled]
    np.testing.assert_allclose(
        h.cascade_db["FH"][filled], np.maximum(20 * np.log10(np.maximum(amp, 1e-12)), -40.0)
    )
    assert np.all(np.delete(h.cascade_db["FH"], filled, axis=0) == -40.0)
    # every filled row peaks at its own 1X (bin of 10 Hz)
    for b in filled:
        row = h.cascade_amp_um["FH"][b]
        f_peak = h.cascade_freq_hz[int(np.argmax(row))]
        speed_hz = h.cascade_speed_krpm[b] / 0.06
        assert abs(f_peak - speed_hz) < h.cascade_step_krpm / 0.06
    # centerline: constant DC here, so 0 everywhere after the normalisation
    np.testing.assert_allclose(h.centerline_um["FV"], 0.0, atol=0.05)
    # the published arrays are frozen
    with pytest.raises(ValueError):
        h.speed_krpm[0] = 1.0
    model.reset_history()
    src.feed(0.1)
    assert model.compute_once().history.n_points == 1


def test_levels___probe_near_10v___flagged_and_gap_from_volts(make_source):
    src = make_source(800.0, phasors=PHASORS, extra_v={"RV": -4.7})  # RV at −9.65 V
    src.feed(0.25)
    st = _model(src).compute_once()
    assert st.levels["RV"].near_saturation and not st.levels["RV"].clipped
    assert not st.levels["FH"].near_saturation
    # gap = |−4.95 V| / 11 V/mm = 0.45 mm (1X of ±0.22 V averages out over whole revs)
    assert st.levels["FV"].gap_mm == pytest.approx(0.45, abs=2e-3)


def test_compute_once___ring_shorter_than_window___publishes_nothing(make_source):
    src = make_source(800.0, phasors=PHASORS)
    src.feed(0.05)
    model = _model(src)
    assert model.compute_once() is None
    assert model.latest() is None


def test_worker_thread___started_and_stopped___publishes_states_and_leaves_no_thread(make_source):
    src = make_source(800.0, phasors=PHASORS)
    src.feed(0.25)
    model = _model(src, period_s=0.02)
    model.start()
    try:
        import time

        deadline = time.monotonic() + 5.0
        while model.latest() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        assert model.latest() is not None
        assert model.latest().speed_hz == pytest.approx(800.0, rel=1e-4)
    finally:
        model.stop()
    assert not model.running


def test_constructor___nonpositive_window___raises_naming_parameter(make_source):
    src = make_source(800.0)
    with pytest.raises(ValueError, match="window_s must be > 0"):
        LiveModel(src, TachSettings(), window_s=0.0)


def test_paced_traces___0p1s_blocks_polled_every_40ms___traces_scroll_between_blocks(make_source):
    # a manual clock: blocks of 0.1 s arrive every 0.1 s, the worker runs every 40 ms
    now = [0.0]
    src = make_source(1000.0, phasors=PHASORS)
    model = LiveModel(src, TachSettings(), clock=lambda: now[0])
    ends, heavy_ends = [], []
    src.feed(0.2)
    for _ in range(6):  # 0.6 s of data
        src.feed(0.1)
        for _ in range(5):  # five polls per block, 20 ms apart
            st = model.compute_once()
            if st is not None:
                ends.append(st.trace_end_index)
                heavy_ends.append(st.end_index)
                # the trace shown is exactly the ring's data ending at the cursor
                raw = src.ring.read(st.trace_end_index - st.trace_n, st.trace_n)
                ch = src.channels[1]  # FV
                x_um = ch.to_displacement_m(raw[1][:: max(1, st.trace_n // 2000)]) * 1e6
                np.testing.assert_allclose(
                    st.trace_um["FV"], x_um - st.levels["FV"].position_um, atol=1e-9
                )
                np.testing.assert_array_equal(st.orbits["Front"].y_um, st.trace_um["FV"])
                # and the spectra are those of the 0.2 s window ending at the cursor
                win = src.ring.read(st.trace_end_index - 20_000, 20_000)
                _, a = amplitude_spectrum(ch.to_displacement_m(win[1]), 100_000.0)
                # the live spectra are the analysis's single-precision ones: float32
                # rounding of the −450 µm DC (2^-24 · 450 µm ≈ 3e-5 µm) sets the floor
                np.testing.assert_allclose(
                    st.spectrum_um["FV"], a[: st.freq_hz.size] * 1e6, rtol=1e-5, atol=1e-4
                )
            now[0] += 0.02
    ends = np.array(ends)
    heavy_ends = np.array(heavy_ends)
    # never ahead of the data, never more than ~3 blocks behind, and it moves on
    # most polls (not only once per block)
    assert np.all(ends <= heavy_ends)
    assert np.all(heavy_ends - ends <= 30_000)
    assert np.all(np.diff(ends) >= 0)
    assert np.count_nonzero(np.diff(ends) > 0) >= 0.6 * (len(ends) - 1)
    # after the first blocks the data rate is learnt: the cursor advances by about
    # 20 ms of samples per 20 ms poll (100 kHz → 2000 samples)
    steps = np.diff(ends)[-10:]
    assert np.median(steps[steps > 0]) == pytest.approx(2000, rel=0.3)


def test_worker_thread___computation_fails___error_kept_and_thread_survives(make_source):
    src = make_source(800.0, phasors=PHASORS)
    src.feed(0.25)
    model = _model(src, period_s=0.01)
    model.set_channels(src.channels[:3])  # wrong channel map: every computation fails
    model.start()
    try:
        import time

        deadline = time.monotonic() + 5.0
        while not model.last_error and time.monotonic() < deadline:
            time.sleep(0.01)
        assert "channel map has 3 channels, ring block has 5" in model.last_error
        assert model.running
        model.set_channels(None)  # fixed: states come again
        src.feed(0.1)
        deadline = time.monotonic() + 5.0
        while model.latest() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        assert model.latest() is not None
    finally:
        model.stop()


def test_live_and_batch___same_recorded_block___identical_phasors_ellipses_subsync_centerline(
        tmp_path):
    # the promise of one analysis path: a window of a recorded coast-down (with whirl)
    # analysed by `postproc process` and by the live view gives the same numbers, bit
    # for bit -- both call postproc.window.analyse_window on the same float32 samples
    from dataclasses import replace

    from hardware_mock import SCENARIOS, SimulatedRig
    from postproc.phase import phasor_phase_deg
    from postproc.process import process_recording
    from postproc.recording import RecordingWriter, open_recording
    from postproc.results import ProcessOptions
    from rigdaq.live import LIVE_ORDERS
    from rigdaq.ringbuffer import RingBuffer

    fs = 100_000.0
    rig = SimulatedRig(replace(SCENARIOS["coastdown_short"], spinup_s=5.0, duration_s=9.0),
                       sample_rate_hz=fs, seed=3)
    with RecordingWriter(tmp_path / "r.h5", rig.channels, fs, source="mock") as w:
        for _, block in rig.stream(50_000):
            w.append(block)
    n = 20_000
    with open_recording(tmp_path / "r.h5") as rec:
        batch = process_recording(rec, None, ProcessOptions(orders=LIVE_ORDERS, figures=False,
                                                            windows="continuous"))
        chans = rec.channels
        picks = [k for k, w in enumerate(batch.windows) if w.status in ("ok", "warning")][::7]
        assert len(picks) >= 4
        whirl_seen = False
        for k in picks:
            bw = batch.windows[k]

            class Source:
                channels = chans
                sample_rate_hz = fs
                ring = RingBuffer(len(chans), 2 * n)

            Source.ring.write(rec.read_block(bw.start - n if bw.start >= n else 0, bw.stop))
            st = LiveModel(Source, batch.options.tach or TachSettings()).compute_once()
            assert st.speed_hz == bw.speed_hz
            for r in batch.roles:
                p = np.array([bw.channels[r].phasors[o] for o in LIVE_ORDERS])
                amp, deg = [abs(x) * 1e6 for x in p], phasor_phase_deg(p).tolist()
                for j, o in enumerate(LIVE_ORDERS):
                    if math.isfinite(amp[j]):
                        assert st.phasors[r][o] == (amp[j], deg[j]), (k, r, o)
                # the centerline point: the whole-revolution mean of the window
                assert st.history.centre_um[r][-1] == bw.channels[r].mean_m * 1e6
            for plane in ("Front", "Rear"):
                assert st.orbits[plane].major_um == bw.ellipses[plane].major[0] * 1e6
                assert st.orbits[plane].minor_um == bw.ellipses[plane].minor[0] * 1e6
            finite = [c for c in bw.channels.values() if math.isfinite(c.subsync_amp_m)]
            if not finite:
                assert st.subsync is None
                continue
            best = max(finite, key=lambda c: c.subsync_amp_m)
            assert st.subsync.role == best.role
            assert (st.subsync.peak_hz, st.subsync.amp_um, st.subsync.whirl_ratio) == (
                best.subsync_hz, best.subsync_amp_m * 1e6, best.whirl_ratio)
            whirl_seen |= best.subsync_amp_m > 1e-6
        assert whirl_seen, "no window with whirl above 1 µm: the sub-synchronous check is empty"
