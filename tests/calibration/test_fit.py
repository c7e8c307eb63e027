"""Line fit, linear-range rules, acceptance and comparison."""

from __future__ import annotations

import numpy as np
import pytest

from calibration.fit import (
    Criteria,
    auto_range,
    calibrate,
    compare_gain,
    fit_line,
    range_from_drop,
    range_from_gaps,
)
from calibration.points import CalibrationInputError, points_from_gaps
from hardware_mock.probe_stage import ProbeCurve, ProbeStage

from .synthetic import CURVES, PLANS, accuracy_study, calibrate_stage, stage_points


def test_fit_line___exact_line___slope_intercept_and_r2_exact() -> None:
    g = np.linspace(0.1, 1.5, 15)
    f = fit_line(g, -10.8 * g - 0.8)
    assert f.slope_v_per_mm == pytest.approx(-10.8, rel=1e-12)
    assert f.intercept_v == pytest.approx(-0.8, abs=1e-12)
    assert f.r2 == pytest.approx(1.0, abs=1e-12)
    assert f.gain_v_per_mm == pytest.approx(10.8, rel=1e-12)
    assert f.worst_residual_v < 1e-12


def test_fit_line___known_residuals___r2_matches_definition() -> None:
    g = np.array([0.0, 1.0, 2.0, 3.0])
    v = np.array([0.0, 1.1, 1.9, 3.0])
    f = fit_line(g, v)
    res = np.array(f.residuals_v)
    assert f.r2 == pytest.approx(1 - np.sum(res**2) / np.sum((v - v.mean()) ** 2), rel=1e-12)
    assert np.sum(res) == pytest.approx(0.0, abs=1e-12)  # LS residuals sum to zero


def _points(curve=None, step=0.1, n=22, seed=0, method="multimeter", **kw):
    return stage_points(ProbeStage(curve or ProbeCurve(), seed=seed, **kw), method=method,
                        step_mm=step, n=n)


def test_auto_range___default_probe___drops_contact_and_saturation_points() -> None:
    pts = _points()
    rng = auto_range(pts)
    # the curve leaves the line by > 1 division (55 mV) at the shim point (0.53 V below)
    # and from ~1.7 mm (0.115 V below at 1.71 mm) on: those must be out
    assert rng.first >= 1 and pts[rng.first].gap_mm < 0.25
    assert 1.5 < pts[rng.last].gap_mm < 1.7
    assert rng.mode == "auto" and "median-slope" in rng.rule


@pytest.mark.parametrize("curve", CURVES, ids=lambda c: f"G{c.gain_v_per_mm}")
@pytest.mark.parametrize("plan", PLANS, ids=lambda p: f"{p[0]}-{p[1]}mm")
def test_auto_range___noise_free_synthetic_probes___gain_within_0p5pct(curve, plan) -> None:
    method, step, n = plan
    res = calibrate_stage(curve, seed=0, method=method, step_mm=step, n=n, noise_free=True)
    # The rule's own bias: end points departing by up to one division partly join the
    # range (measured <= 0.42 %, DAQ plans, whose range is shortest); 0.5 % bounds it.
    assert abs(res.fit.gain_v_per_mm / curve.gain_v_per_mm - 1) < 0.005
    assert res.decision.accepted, res.decision.reason


def test_auto_range___100_noisy_calibrations_per_plan___gain_within_1pct_every_time() -> None:
    # ±2.5 µm uniform positioning error (half a vernier division) dominates: its slope
    # scatter alone is 0.1-0.25 % (1 sigma); bias adds <= 0.31 % for the DAQ plans.
    for row in accuracy_study(range(100)):
        assert row.worst_pct < 1.0, (row.method, row.step_mm, row.worst_pct)
        assert abs(row.bias_pct) < 0.4, (row.method, row.step_mm, row.bias_pct)
        # measured 100/100 on every plan: with the ±5 % local-gain tolerance the droop
        # points left in a short DAQ range no longer read as a bend
        assert row.accepted == 100
        if row.method == "multimeter":
            assert row.worst_pct < 0.5


@pytest.mark.parametrize("polarity,direction", [(-1, 1), (1, -1), (-1, -1)])
def test_auto_range___sign_and_stage_direction___same_gain(polarity, direction) -> None:
    res = calibrate(_points(seed=4, polarity=polarity, direction=direction))
    assert np.sign(res.fit.slope_v_per_mm) == polarity
    assert res.fit.gain_v_per_mm == pytest.approx(10.8, rel=0.005)
    assert res.decision.accepted


@pytest.mark.parametrize("method,step,n,bend", [("multimeter", 0.1, 22, 0.15), ("daq", 0.04, 25, 0.30)])
def test_acceptance___visibly_bent_probe___rejected_with_reason(method, step, n, bend) -> None:
    # End-to-end gain change = bend × span: 15 %/mm over the ~1.4 mm multimeter range and
    # 30 %/mm over the ~0.75 mm DAQ range both give ~21 %, a local gain ±10 % off the line's
    # (twice the ±5 % tolerance).  15 %/mm over the DAQ range is ~11 %: at the limit.
    rejected = [
        calibrate_stage(ProbeCurve(bend_per_mm=bend), seed=s, method=method, step_mm=step, n=n)
        for s in range(10)
    ]
    assert all(not r.decision.accepted for r in rejected)
    assert all(r.decision.reason.startswith("rejected: ") for r in rejected)
    assert all("the probe bends" in r.decision.reason or "< 0.5 mm" in r.decision.reason
               for r in rejected)


def test_acceptance___full_range_of_good_probe___rejected_for_saturation_by_r2_and_residual() -> None:
    pts = _points()
    res = calibrate(pts, drop=(0, 0))
    assert not res.decision.accepted
    failed = {c.name for c in res.decision.checks if not c.passed}
    assert {"r2", "worst_residual_mm"} <= failed
    assert "R² 0.98994 < 0.9998" in res.decision.reason
    assert "µm of gap at point 22" in res.decision.reason


def test_acceptance___good_probe___every_check_passes_and_r2_at_least_0p9999() -> None:
    res = calibrate(_points(seed=2))
    assert res.decision.accepted
    assert all(c.passed for c in res.decision.checks)
    assert res.fit.r2 >= 0.9999
    assert res.decision.reason.startswith("accepted: ")


def test_acceptance___short_range___rejected_for_span_and_points() -> None:
    pts = _points()
    res = calibrate(pts, range_mm=(0.2, 0.45))
    failed = {c.name for c in res.decision.checks if not c.passed}
    assert failed == {"points", "span_mm"}
    assert "spans 0.200 mm (< 0.5 mm needed)" in res.decision.reason


def test_criteria___custom_thresholds___applied() -> None:
    res = calibrate(_points(seed=2), criteria=Criteria(min_r2=0.9999999))
    assert not res.decision.accepted and "R² " in res.decision.reason


def test_range_from_gaps___interval___inclusive_of_rounded_gaps() -> None:
    pts = points_from_gaps([0.1, 0.2, 0.3, 0.4, 0.5], [1, 2, 3, 4, 5])
    r = range_from_gaps(pts, 0.2, 0.4)
    assert (r.first, r.last, r.n_points) == (1, 3, 3)


def test_range_from_gaps___two_points_inside___refused_naming_them() -> None:
    pts = points_from_gaps([0.1, 0.2, 0.3, 0.4, 0.5], [1, 2, 3, 4, 5])
    with pytest.raises(CalibrationInputError,
                       match=r"linear range 0\.2–0\.3 mm holds 2 point\(s\) \(point 2 to point 3\); "
                             r"at least 3 are needed"):
        range_from_gaps(pts, 0.2, 0.3)


def test_range_from_drop___too_many_dropped___refused() -> None:
    pts = points_from_gaps([0.1, 0.2, 0.3, 0.4, 0.5], [1, 2, 3, 4, 5])
    with pytest.raises(CalibrationInputError, match=r"holds 2 point\(s\).*at least 3"):
        range_from_drop(pts, 2, 1)
    assert range_from_drop(pts, 1, 1).n_points == 3


def test_calibrate___fewer_than_three_points___refused() -> None:
    with pytest.raises(CalibrationInputError, match=r"2 calibration point\(s\): at least 3"):
        calibrate(points_from_gaps([0.1, 0.2], [1.0, 2.0]))


def test_calibrate___range_and_drop_together___refused() -> None:
    pts = points_from_gaps([0.1, 0.2, 0.3, 0.4], [1, 2, 3, 4])
    with pytest.raises(CalibrationInputError, match="not both"):
        calibrate(pts, range_mm=(0.1, 0.4), drop=(0, 0))


def test_compare_gain___previous_calibration___percent_change_and_warning() -> None:
    c = compare_gain(10.8, 10.5, previous_id="FH-1", previous_date="2026-01-02T00:00:00+00:00")
    assert c.change_pct == pytest.approx(100 * 0.3 / 10.5, rel=1e-12)
    assert not c.warning and "(2026-01-02)" in c.text
    assert compare_gain(11.3, 10.5, previous_id="FH-1").warning


def test_calibrate___previous_given___comparison_in_result() -> None:
    res = calibrate(_points(seed=2), previous=("FH-old", "2026-01-01T00:00:00+00:00", 10.0))
    assert res.comparison is not None
    assert res.comparison.change_pct == pytest.approx(100 * (res.fit.gain_v_per_mm - 10) / 10)


def test_auto_range___flat_voltages___refused_as_no_response() -> None:
    with pytest.raises(CalibrationInputError, match=r"the voltage does not change with the gap "
                                                    r"\(point 1 to point 4 all read \+1\.000 V\)"):
        calibrate(points_from_gaps([0.1, 0.2, 0.3, 0.4], [1.0, 1.0, 1.0, 1.0]))


def test_acceptance___mistyped_middle_point___never_accepted() -> None:
    for seed in range(10):
        pts = _points(seed=seed)
        bad = list(pts)
        p = pts[9]
        bad[9] = type(p)(p.index, p.gap_mm, p.volts + 0.5, p.micrometer_mm)  # 46 µm of gap off
        res = calibrate(bad)
        assert not res.decision.accepted, seed
        assert "note: point 10 departs from its neighbours by +0." in res.decision.reason
        assert res.decision.reason.count("note:") == 1


def test_suspect_points___clean_and_bent_probes___none_flagged() -> None:
    # curvature (droop, knee, bend) moves neighbours the same way: never a spike
    for curve in (ProbeCurve(), ProbeCurve(bend_per_mm=0.15)):
        for plan in PLANS:
            for seed in range(10):
                res = calibrate_stage(curve, seed=seed, method=plan[0], step_mm=plan[1], n=plan[2])
                assert "note:" not in res.decision.reason, (curve, plan, seed)
