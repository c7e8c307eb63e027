"""The bridge from simulated speed runs to rig recordings (sim_bridge.bridge).

Ground truth: synthetic runs whose rotor motion is known in closed form
(a circle lagging the imbalance by a chosen angle, plus a static sag along
gravity), pushed through the bridge and read back through postproc's own
recording reader, tach edge detection, synchronous estimator and phase
compensation — the code path measured data take.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from postproc.recording import open_recording
from postproc.tach import TachSettings, find_edges
from sim_bridge import bridge
from sim_bridge.orbit import SpeedRun

FS = bridge.DEFAULT_SAMPLE_RATE_HZ


def circular_run(
    speed_rpm: float,
    lag_deg: float,
    *,
    radius_m: float = 2e-6,
    sag_m: float = 5e-6,
    revs: int = 20,
    first_rev: int = 180,
    samples_per_rev: int = 64,
    whirl: tuple[float, float] = (0.0, 0.0),
) -> SpeedRun:
    """A SpeedRun whose rotor centre is on a forward circle lagging the imbalance by lag.

    The imbalance is at model angle ωt (contract §6); the motion is synthetic, so
    the truth is known exactly.

    ``whirl`` = (amplitude m, frequency ratio) of an added forward sub-synchronous circle.
    """
    omega = 2 * math.pi * speed_rpm / 60.0
    period = 2 * math.pi / omega
    n = revs * samples_per_rev
    t = (first_rev + np.arange(n) / samples_per_rev) * period
    ang = omega * t - math.radians(lag_deg)
    x = sag_m + radius_m * np.cos(ang)
    y = radius_m * np.sin(ang)
    if whirl[0]:
        x = x + whirl[0] * np.cos(whirl[1] * omega * t + 0.3)
        y = y + whirl[0] * np.sin(whirl[1] * omega * t + 0.3)
    zeros = np.zeros_like(t)
    return SpeedRun(speed_rpm=speed_rpm, t_s=t, rotor_x_m=x, rotor_y_m=y, shell_x_m=zeros,
                    shell_y_m=zeros, pad_tilt_rad=np.zeros((4, t.size)),
                    pad_defl_m=np.zeros((4, t.size)), min_film_m=10e-6, growth_m=1e-6,
                    status="ok", message="", samples_per_rev=samples_per_rev)


def test_tach_edge_times___imbalance_at_minus_x_rig___edges_at_270deg_of_rotor_angle() -> None:
    # Model angle ωt = 270°: imbalance along (cos, sin) = (0, −1) in (x̃, ỹ), i.e.
    # ỹ = −1 → X_rig = −1, Y_rig = −x̃ = 0: pointing at −X_rig.
    f = 1000.0
    edges = bridge.tach_edge_times(f, 0.0, 3.0 / f)
    np.testing.assert_allclose(edges * f, [0.75, 1.75, 2.75], rtol=0, atol=1e-12)


def test_tach_waveform___rig_levels___idle_minus_4p78_on_0v_duty_15pct() -> None:
    f = 500.0
    t = np.arange(int(FS / f) * 10) / FS
    v = bridge.tach_waveform_v(t, f)
    assert v.min() == pytest.approx(-4.78)
    assert v.max() == pytest.approx(0.0)
    # Duty measured at the mid level: 15 % (± one sample per edge over 200 samples/rev).
    assert np.mean(v > -2.39) == pytest.approx(0.15, abs=2 / 200)


def test_tach_waveform___is_postprocs_synthetic_tach___same_volts_and_edges() -> None:
    from postproc import synth

    f, t0 = 1234.5, 0.0371
    t = t0 + np.arange(20_000) / FS
    theta0 = 2 * math.pi * f * t0 - 1.5 * math.pi  # the bridge's angle at t = t0
    raw, edges = synth.tach_signal(t.size, FS, f, theta0_rad=theta0)
    # the same waveform at the same instants (the shifted time base costs ~1e-12 s of
    # edge position at the 0.2 V/µs edge slope)
    np.testing.assert_allclose(bridge.tach_waveform_v(t, f), raw, rtol=0, atol=1e-6)
    np.testing.assert_allclose(edges + t0, bridge.tach_edge_times(f, t[0], t[-1]), rtol=0,
                               atol=1e-12)


def test_tach_waveform___trigger_level___continuous_signal_crosses_it_at_edge_times() -> None:
    f = 140_000 / 60.0
    edges = bridge.tach_edge_times(f, 0.01, 0.012)
    v = bridge.tach_waveform_v(edges, f)
    # Off only by the tail of the same pulse's falling edge, 5.9 σ away at 140 krpm:
    # 4.78 V · Φ(−5.9) ≈ 1e-8 V, i.e. 6e-14 s of edge time at the 0.17 V/µs slope.
    np.testing.assert_allclose(v, bridge.TACH_TRIGGER_V, rtol=0, atol=2e-8)
    slope = bridge.tach_waveform_v(edges + 1e-7, f) - v
    assert np.all(slope > 0)  # rising there


@pytest.mark.parametrize("speed_rpm", [5_000.0, 60_000.0, 140_000.0])
def test_tach_waveform___postproc_default_edges___within_0p01_sample_of_truth(speed_rpm) -> None:
    f = speed_rpm / 60.0
    t = 0.123 + np.arange(20_000) / FS  # arbitrary start: edges at arbitrary sub-sample spots
    v = bridge.tach_waveform_v(t, f)
    found = find_edges(v, FS, TachSettings())
    true = bridge.tach_edge_times(f, t[0], t[-1]) - t[0]
    assert found.n_missing == 0 and found.n_extra == 0
    np.testing.assert_array_equal(found.times_s.size, true.size)
    # 0.01 sample = 0.1 µs = 0.08° at 140 krpm: far below the 0.5° phase budget of
    # the estimators; the cubic edge interpolation on a 1-sample-σ edge does better.
    np.testing.assert_allclose(found.times_s, true, rtol=0, atol=0.01 / FS)


def test_to_rig_frame___model_sag_and_circle___x_is_ytilde_y_is_minus_xtilde() -> None:
    run = circular_run(30_000, 90.0, radius_m=2e-6, sag_m=5e-6)
    rig = bridge.to_rig_frame(run, FS)
    # Gravity sag +x̃ shows as the rotor sitting low: mean Y_rig = −5 µm, mean X_rig = 0.
    # The window is 20 revolutions less one sample: the mean of the circle over it is
    # at most r / (π · 20) away from 0.
    leak = 2e-6 / (math.pi * 20)
    assert np.mean(rig.y_m) == pytest.approx(-5e-6, abs=leak)
    assert np.mean(rig.x_m) == pytest.approx(0.0, abs=leak)
    omega = 2 * math.pi * 500.0
    ang = omega * rig.t_s - math.pi / 2
    # Cubic spline from 64 samples/rev: error ~ (2π/64)^4/384·r ≈ 5e-13 m; 1e-10 m bound.
    np.testing.assert_allclose(rig.x_m, 2e-6 * np.sin(ang), rtol=0, atol=1e-10)
    np.testing.assert_allclose(rig.y_m, -(5e-6 + 2e-6 * np.cos(ang)), rtol=0, atol=1e-10)
    assert np.allclose(np.diff(rig.t_s), 1 / FS, rtol=1e-9, atol=0)


def test_to_rig_frame___nan_motion___refused_naming_the_speed() -> None:
    run = circular_run(30_000, 0.0)
    run.rotor_x_m[5] = np.nan
    with pytest.raises(ValueError, match="30000 rpm.*non-finite"):
        bridge.to_rig_frame(run, FS)


def test_write_recording___three_speeds_one_failed___snapshots_gaps_channels(tmp_path) -> None:
    runs = [circular_run(10_000, 10.0), circular_run(20_000, 40.0), circular_run(30_000, 170.0)]
    failed = circular_run(25_000, 0.0)
    failed.rotor_y_m[:] = np.nan
    failed = replace(failed, status="error", message="solver diverged")
    path = bridge.write_recording([runs[0], runs[1], failed, runs[2]], tmp_path / "s.h5")
    with open_recording(path) as rec:
        assert rec.source == "simulator"
        assert rec.sample_rate_hz == FS
        assert rec.complete
        assert [c.name for c in rec.channels] == ["FH", "FV", "RH", "RV", "TACH"]
        assert [c.raw_units for c in rec.channels] == ["m", "m", "m", "m", "V"]
        assert [rec.channel(r).sensor_angle_deg for r in ("FH", "FV")] == [180.0, 90.0]
        assert len(rec.snapshots) == 3
        assert [s.reason for s in rec.snapshots] == ["simulated"] * 3
        assert [s.sync_hz * 60 for s in rec.snapshots] == pytest.approx([10_000, 20_000, 30_000])
        # One gap of unknown length before each new speed, at the snapshot start.
        assert [g.index for g in rec.gaps] == [s.start for s in rec.snapshots[1:]]
        assert all(g.lost_samples == -1 for g in rec.gaps)
        runs_info = rec.settings["simulation"]["runs"]
        assert [r["status"] for r in runs_info] == ["ok", "ok", "error", "ok"]
        assert [r["written"] for r in runs_info] == [True, True, False, True]
        assert runs_info[2]["message"] == "solver diverged"
        snap = rec.read_snapshot(1)
        # Cylindrical motion: rear plane = front plane, sample for sample.
        np.testing.assert_array_equal(snap.probes_m["FH"], snap.probes_m["RH"])
        np.testing.assert_array_equal(snap.probes_m["FV"], snap.probes_m["RV"])
        # The run spans 20 − 1/64 revolutions of 3 ms: 59.953 ms at 100 kHz is
        # 5995.3 sample periods → 5996 samples (the simulated span is never extrapolated).
        assert snap.n_samples == 5996
        # float32 on disk: 2 µm circle + 5 µm sag stored to ~1e-12 m.
        ref = bridge.to_rig_frame(runs[1], FS)
        np.testing.assert_allclose(snap.probes_m["FH"], ref.x_m, rtol=0, atol=1e-12)
        np.testing.assert_allclose(snap.tach, ref.tach_v, rtol=0, atol=1e-6)


def _wrapped_diff_deg(a: float, b: float) -> float:
    return (a - b + 180.0) % 360.0 - 180.0


@pytest.mark.parametrize("speed_rpm", [5_000.0, 60_000.0, 140_000.0])
@pytest.mark.parametrize("lag_deg", [0.0, 90.0, 180.0])
def test_sign_chain___rotor_lagging_imbalance___postproc_compensated_phase_is_minus_lag(
    tmp_path, speed_rpm, lag_deg
) -> None:
    # docs/background/methods.md: compensated phase 0° well below the critical speed
    # (no lag), −180° well above (rotor centre opposite the imbalance); 90° is the
    # critical itself.  The recording goes through postproc exactly as rig data do.
    from postproc.orbit import ellipse
    from postproc.phase import compensate_phase_deg
    from postproc.sync import sync_response

    run = circular_run(speed_rpm, lag_deg, radius_m=2e-6)
    path = bridge.write_recording([run], tmp_path / "sign.h5")
    with open_recording(path) as rec:
        snap = rec.read_snapshot(0)
        edges = find_edges(snap.tach, rec.sample_rate_hz, TachSettings())
        result = {}
        for role in ("FH", "FV", "RH", "RV"):
            s = sync_response(snap.probes_m[role], rec.sample_rate_hz, edges, orders=(1,))
            p = s.phasors[1]
            comp = float(compensate_phase_deg(math.degrees(p.phase_rad),
                                              rec.channel(role).sensor_angle_deg))
            result[role] = (p.amp, p.phase_rad, comp)
    for role, (amp, _, comp) in result.items():
        # Error budget: tach edges < 0.01 sample (0.08° at 140 krpm), float32 storage
        # 1e-7 relative, spline resampling < 1e-6 relative: 0.2° and 0.1 % are ample.
        assert abs(_wrapped_diff_deg(comp, -lag_deg)) < 0.2, (role, comp)
        assert amp == pytest.approx(2e-6, rel=1e-3), role
    ell = ellipse(result["FH"][0], result["FH"][1], result["FV"][0], result["FV"][1])
    assert ell.forward  # the rotor whirls with the rotation (+X toward +Y)
    assert ell.major == pytest.approx(2e-6, rel=1e-3)
    assert ell.minor == pytest.approx(2e-6, rel=1e-3)


def circular_ramp(speeds_rpm, lag_deg: float, *, radius_m: float = 2e-6,
                  samples_per_rev: int = 100):
    """A RampRun whose rotor centre lags the imbalance by ``lag_deg`` on a circle.

    One constant speed per revolution; the imbalance angle restarts at 0 each
    revolution (mod 2π), as :func:`sim_bridge.orbit.simulate_ramp` stores it.
    """
    from sim_bridge.orbit import RampRun

    t, sp, ang = [], [], []
    t0 = 0.0
    for s in speeds_rpm:
        dt = 60.0 / s / samples_per_rev
        k = np.arange(samples_per_rev)
        t.append(t0 + k * dt)
        sp.append(np.full(samples_per_rev, s))
        ang.append(2 * np.pi * k / samples_per_rev)
        t0 += samples_per_rev * dt
    t, sp, ang = (np.concatenate(a) for a in (t, sp, ang))
    x = radius_m * np.cos(ang - math.radians(lag_deg))
    y = radius_m * np.sin(ang - math.radians(lag_deg))
    zeros = np.zeros_like(t)
    return RampRun(t_s=t, speed_rpm=sp, angle_rad=ang, rotor_x_m=x, rotor_y_m=y,
                   shell_x_m=zeros, shell_y_m=zeros, min_film_m=zeros + 1e-5, status="ok",
                   message="synthetic")


@pytest.mark.parametrize("lag_deg", [30.0, 150.0])
def test_write_ramp_recording___circle_lagging_imbalance___postproc_1x_per_two_revolutions(
    tmp_path, lag_deg
) -> None:
    from postproc.phase import compensate_phase_deg
    from sim_bridge.outputs import analyse_recording

    speeds = 60_000.0 * (1 - 0.002 * np.arange(12))  # a slow coast-down, 0.2 % per revolution
    ramp = circular_ramp(speeds, lag_deg)
    path = bridge.write_ramp_recording(ramp, tmp_path / "ramp.h5")
    rig = bridge.ramp_to_rig_frame(ramp, FS)
    assert rig.edges_s.size == 12  # one rising edge per revolution, at ωt ≡ 270°
    result = analyse_recording(path)
    assert len(result.windows) == 10  # edges k to k + 2
    for w in result.windows:
        for role in ("FH", "FV"):
            p = w.channels[role].phasors[1.0]
            comp = float(compensate_phase_deg(math.degrees(np.angle(p)), result.zeta_deg[role]))
            # the speed steps once inside each tach revolution while the estimator takes
            # the angle as uniform between edges: measured 5.2e-4 and 0.18° at 0.2 % a turn
            assert abs(p) == pytest.approx(2e-6, rel=1e-3), (w.index, role)
            assert abs(_wrapped_diff_deg(comp, -lag_deg)) < 0.3, (w.index, role, comp)
    # window k runs from edge k (3/4 into revolution k) to edge k + 2: a quarter of
    # revolution k, all of k + 1 and three quarters of k + 2.  The pipeline's speed is its
    # tach estimate for the window, not this two-revolution mean: measured within 1e-5.
    period = 60.0 / speeds
    truth = 2 * 60.0 / (period[:-2] / 4 + period[1:-1] + 3 * period[2:] / 4)
    np.testing.assert_allclose([w.speed_rpm for w in result.windows], truth, rtol=2e-5)
