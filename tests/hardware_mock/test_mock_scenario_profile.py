"""Scenarios (validation, presets) and the closed-form speed profile."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import quad

from hardware_mock import SCENARIOS, Scenario, SimulatedRig
from hardware_mock.profile import SpeedProfile

RPM = 2 * math.pi / 60


# ------------------------------------------------------------------ scenarios
def test_presets___required_names___exist_and_are_valid_scenarios():
    for name in ("coastdown", "dwell", "runup", "coastdown_faults", "saturation"):
        sc = SCENARIOS[name]
        assert isinstance(sc, Scenario) and sc.name == name
    faults = SCENARIOS["coastdown_faults"]
    assert faults.tach_missing_rate > 0 and faults.tach_double_rate > 0
    assert SCENARIOS["dwell"].spinup_s == 0 and not SCENARIOS["dwell"].coastdown


def test_coastdown_preset___numbers_of_the_issue___spinup_dwell_tau_touchdown():
    sc = SCENARIOS["coastdown"]
    assert sc.spinup_s == pytest.approx(10.0) and sc.max_speed_rpm == 120_000.0
    assert 2.0 <= sc.dwell_s <= 5.0 and sc.coastdown_tau_s == 50.0
    assert sc.touchdown_rpm == 6_000.0
    assert 15_000 <= sc.critical_speed_rpm <= 25_000
    assert 0.2 <= sc.whirl_ratio <= 0.5
    rig = SimulatedRig(sc)
    assert 120.0 < rig.duration_s < 240.0  # "a few minutes at most"


def test_scenario___frozen_and_replace_makes_validated_variants():
    sc = SCENARIOS["coastdown"]
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.max_speed_rpm = 1.0  # type: ignore[misc]
    v = dataclasses.replace(sc, critical_speed_rpm=18_000.0, plane_gain=[1.0, 0.5])
    assert v.critical_speed_rpm == 18_000.0 and v.plane_gain == (1.0, 0.5)
    assert sc.with_(damping_ratio=0.2).damping_ratio == 0.2


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"max_speed_rpm": -1.0}, r"Scenario\.max_speed_rpm = -1\.0 is outside the allowed range"),
        ({"coastdown_tau_s": 0.5}, r"coastdown_tau_s = 0\.5 .*\[1\.0, 600\.0\]"),
        ({"touchdown_rpm": 130_000.0}, r"touchdown_rpm"),
        ({"whirl_start_rpm": 90_000.0, "whirl_end_rpm": 50_000.0}, r"whirl_start_rpm .* below"),
        ({"whirl_ratio": 1.2}, r"whirl_ratio"),
        ({"tach_duty": 0.7}, r"tach_duty"),
        ({"tach_ref_level_v": 1.0}, r"tach_ref_level_v = 1\.0 must lie strictly between"),
        ({"probe_gap_mm": (0.45, 0.45, 0.45)}, r"probe_gap_mm must have 4 values, got 3"),
        ({"plane_gain": "ab"}, r"plane_gain"),
        ({"damping_ratio": float("nan")}, r"damping_ratio must be finite"),
        ({"tach_double_offset_rev": 0.1}, r"tach_double_offset_rev = 0\.1 must be in"),
        ({"pattern_seed": -3}, r"pattern_seed must be an int >= 0"),
        ({"duration_s": 0.0}, r"duration_s"),
        ({"max_speed_rpm": "fast"}, r"Scenario\.max_speed_rpm must be a number, got 'fast'"),
        ({"coastdown": 1}, r"coastdown must be True or False"),
    ],
)
def test_scenario___bad_value___raises_naming_field_and_range(changes, match):
    with pytest.raises(ValueError, match=match):
        dataclasses.replace(SCENARIOS["coastdown"], **changes)


def test_rig___unknown_preset_or_bad_arguments___clear_errors():
    with pytest.raises(ValueError, match=r"unknown scenario 'nope'; choose one of \["):
        SimulatedRig("nope")
    with pytest.raises(ValueError, match=r"sample_rate_hz must be in \[100, 1e6\] Hz, got -5"):
        SimulatedRig(sample_rate_hz=-5)
    with pytest.raises(ValueError, match=r"spare must be 0\.\.3"):
        SimulatedRig(spare_channels=4)
    with pytest.raises(ValueError, match=r"seed must be an int >= 0"):
        SimulatedRig(seed=-1)
    with pytest.raises(ValueError, match=r"noise must be 'bank' or 'independent'"):
        SimulatedRig(noise="pink")  # type: ignore[arg-type]
    empty = dataclasses.replace(SCENARIOS["dwell"], dwell_s=0.0)
    with pytest.raises(ValueError, match="zero length"):
        SimulatedRig(empty)


# -------------------------------------------------------------------- profile
@pytest.fixture(scope="module")
def coast() -> SpeedProfile:
    return SpeedProfile(SCENARIOS["coastdown"])


def test_profile___phases___in_order_with_continuous_speed_and_angle(coast):
    kinds = [s.kind for s in coast.segments]
    assert kinds == ["rest", "spinup", "dwell", "coast", "stop", "rest"]
    for a, b in zip(coast.segments[:-1], coast.segments[1:], strict=True):
        assert a.t1 == b.t0
        eps = 1e-9
        th, w = coast.angle_speed(np.array([b.t0 - eps, b.t0 + eps]))
        # |Δω| ≤ α·2ε with α ≤ 2.6e3 rad/s²; Δθ ≤ ω·2ε
        assert abs(w[1] - w[0]) < 1e-4, (a.kind, b.kind, w)
        assert abs(th[1] - th[0]) < 13_000 * 2 * eps + 1e-9


def test_profile___angle___equals_the_integral_of_the_speed(coast):
    for seg in coast.segments:
        if seg.kind == "rest":
            continue
        t = np.linspace(seg.t0, seg.t1, 7)[1:]
        th = coast.angle(t)
        for ti, thi in zip(t, th, strict=True):
            integral, err = quad(lambda x: float(coast.speed(np.array([x]))[0]), seg.t0, ti,
                                 epsabs=1e-9, epsrel=1e-13, limit=200)
            # relative 1e-12 of up to 7e5 rad (quad's own accuracy)
            assert abs((thi - seg.theta0) - integral) < 1e-12 * max(integral, 1.0) + 1e-8


def test_profile___coastdown___exponential_with_tau_to_touchdown(coast):
    seg = next(s for s in coast.segments if s.kind == "coast")
    t = np.linspace(seg.t0, seg.t1 - 1e-9, 50)
    w = coast.speed(t)
    slope = np.polyfit(t - seg.t0, np.log(w), 1)[0]
    assert -1 / slope == pytest.approx(50.0, rel=1e-12)
    assert w[0] == pytest.approx(120_000 * RPM, rel=1e-15)
    assert seg.t1 - seg.t0 == pytest.approx(50.0 * math.log(20.0), rel=1e-15)
    assert coast.speed(np.array([seg.t1 - 1e-12]))[0] == pytest.approx(6_000 * RPM, rel=1e-9)


def test_profile___after_the_stop___rests_with_the_mark_half_a_turn_from_the_sensor(coast):
    stop = next(s for s in coast.segments if s.kind == "stop")
    assert 1.5 <= stop.t1 - stop.t0 <= 1.5 + 4 * math.pi / (6_000 * RPM)
    th_end = coast.angle(np.array([coast.end_s + 1.0]))[0]
    assert abs(math.remainder(th_end - math.pi, 2 * math.pi)) < 1e-9
    assert coast.speed(np.array([stop.t1, coast.end_s, 1e6]))[1:].tolist() == [0.0, 0.0]


def test_profile___times_at_angles___inverts_the_angle_in_every_phase(coast):
    th0 = coast.segments[1].theta0
    th1 = coast.final_angle
    theta = np.linspace(th0, th1, 5_001)[1:-1]
    t = coast.times_at_angles(theta)
    assert np.all(np.isfinite(t))
    # θ(t(θ)) = θ to double precision of θ (≤ 7e5 rad -> ulp 1.2e-10)
    assert np.max(np.abs(coast.angle(t) - theta)) < 1e-9
    assert np.all(np.diff(t) > 0)
    assert np.all(np.isnan(coast.times_at_angles(np.array([th0 - 1.0, th1 + 10.0]))))


def test_profile___duration_shorter_than_the_profile___motion_stops_there():
    sc = dataclasses.replace(SCENARIOS["coastdown"], duration_s=12.0)
    p = SpeedProfile(sc)
    assert p.end_s == 12.0 and p.natural_end_s > 160
    w = p.speed(np.array([11.999, 12.0, 20.0]))
    assert w[0] == pytest.approx(120_000 * RPM) and w[1] == 0.0 and w[2] == 0.0
    rig = SimulatedRig(sc)
    assert rig.duration_s == 12.0 and rig.n_samples == 1_200_000


def test_profile___runup_and_dwell___speeds_as_named():
    runup = SpeedProfile(SCENARIOS["runup"])
    w = runup.speed(np.array([0.25, 0.5 + 20.0, 0.5 + 40.0 + 1.0]))
    assert w[0] == 0.0
    assert w[1] == pytest.approx(0.75 * 120_000 * RPM)  # ω = ω_m(2u − u²) at u = 1/2
    assert w[2] == pytest.approx(120_000 * RPM)
    dwell = SpeedProfile(SCENARIOS["dwell"])
    assert np.allclose(dwell.speed(np.linspace(0, 19.99, 9)), 60_000 * RPM, rtol=1e-15)


# --------------------------------------------------------------- tach shapes
def test_rise_shape___default_edge___crosses_p_at_zero_straight_core_slope_continuous():
    from hardware_mock.shapes import RiseShape, rise_shape

    sc = SCENARIOS["coastdown"]
    p = (sc.tach_ref_level_v - sc.tach_idle_v) / (sc.tach_on_v - sc.tach_idle_v)
    r = RiseShape.make(p, sc.tach_edge_s, sc.tach_edge_linear_s)
    assert r.before_s + r.after_s == pytest.approx(sc.tach_edge_s)
    assert float(rise_shape(np.array(0.0), r)) == pytest.approx(p, abs=1e-15)
    core = np.linspace(-r.core, r.core, 101)
    assert np.allclose(rise_shape(core, r), p + r.slope * core, atol=1e-14)
    tau = np.linspace(-r.before_s - 5e-6, r.after_s + 5e-6, 200_001)
    s = rise_shape(tau, r)
    assert s[0] == 0.0 and s[-1] == 1.0 and np.all(np.diff(s) >= 0)
    ds = np.diff(s) / np.diff(tau)
    assert np.max(np.abs(np.diff(ds))) < r.slope * 2e-2  # no slope jump (C¹)


def test_scenario___edge_core_that_cannot_fit___raises_naming_both_fields():
    with pytest.raises(ValueError, match=r"lengthen tach_edge_s or shorten tach_edge_linear_s"):
        dataclasses.replace(SCENARIOS["coastdown"], tach_edge_s=20e-6, tach_edge_linear_s=10e-6)


def test_profile___air_on_sorted_grids___same_as_the_general_formula(coast):
    for t0 in (0.0, 0.45, 0.6, 5.0, 13.4, 13.6, 100.0, coast.end_s - 0.05, coast.end_s + 1):
        t = t0 + np.arange(16_384) / 1e5
        assert np.array_equal(coast.air_sorted(t), coast.air(t)), t0
