"""Acceptance on lab-like probe curves: good probes pass, failed probes do not, both methods."""

from __future__ import annotations

import numpy as np
import pytest

from calibration.fit import VERNIER_MM, Criteria, calibrate
from calibration.points import points_from_gaps

from .lab_curves import (
    daq_bad_curve,
    lab_bad_curve,
    lab_daq_points,
    lab_good_curve,
    lab_multimeter_points,
)

#: The rule this one replaced: a fixed 10 µm worst residual and a 5 % end-to-end gain change.
OLD_RULE = Criteria(residual_span_frac=0.0, max_gain_change_pct=5.0)

GAINS = (10.6, 10.8, 11.0)


def _lab_mm(curve_of_gain, seeds=range(10)):
    return [calibrate(lab_multimeter_points(curve_of_gain(g), s), drop=(2, 2))
            for g in GAINS for s in seeds]


def test_lab_good_probes___multimeter_drop_2_2___all_accepted_with_lab_like_numbers() -> None:
    results = _lab_mm(lab_good_curve)
    assert all(r.decision.accepted for r in results), [r.decision.reason for r in results
                                                        if not r.decision.accepted][:1]
    r2 = np.array([r.fit.r2 for r in results])
    worst_um = np.array([r.decision.checks[3].value * 1e3 for r in results])
    change = np.array([r.decision.checks[4].value for r in results])
    # what the lab's accepted probes show: R² ≈ 0.9999, worst residual 11-16 µm, gain -7.6 %
    assert 0.99985 < r2.mean() < 0.99995
    assert 10.0 < np.median(worst_um) < 17.0
    assert -9.0 < change.mean() < -6.0
    assert all(r.range.gap_min_mm == pytest.approx(0.1) and r.range.gap_max_mm == pytest.approx(2.0)
               for r in results)


def test_lab_good_probes___old_fixed_rule___rejects_most_of_them() -> None:
    # the finding this rule fixes: 10 µm / 5 % rejected three of four good lab probes
    pts = [lab_multimeter_points(lab_good_curve(g), s) for g in GAINS for s in range(10)]
    rejected = sum(not calibrate(p, drop=(2, 2), criteria=OLD_RULE).decision.accepted for p in pts)
    assert rejected >= 0.75 * len(pts)


def test_lab_failed_probe___multimeter_drop_2_2___rejected_as_bent() -> None:
    results = _lab_mm(lab_bad_curve)
    r2 = np.array([r.fit.r2 for r in results])
    assert 0.993 < r2.mean() < 0.996  # the lab's R² ≈ 0.995
    for r in results:
        failed = {c.name for c in r.decision.checks if not c.passed}
        assert {"r2", "worst_residual_mm", "gain_change_pct"} <= failed, r.decision.reason
        assert "the probe bends" in r.decision.reason


@pytest.mark.parametrize("drop", [None, (2, 0)], ids=["auto", "drop-2-0"])
def test_lab_good_probes___daq___accepted(drop) -> None:
    results = [calibrate(lab_daq_points(lab_good_curve(g), s), method="daq", drop=drop)
               for g in GAINS for s in range(10)]
    accepted = sum(r.decision.accepted for r in results)
    # measured: 30/30 with the first two points dropped, 28/30 auto (two auto ranges < 0.5 mm)
    assert accepted == len(results) if drop else accepted >= 0.9 * len(results)
    for r in results:
        if r.decision.accepted:
            assert r.range.gap_max_mm < 0.9  # the ±10 V limit ends a DAQ calibration


@pytest.mark.parametrize("drop", [None, (2, 0)], ids=["auto", "drop-2-0"])
def test_probe_bent_below_10v___daq___rejected(drop) -> None:
    for g in GAINS:
        for s in range(10):
            r = calibrate(lab_daq_points(daq_bad_curve(g), s), method="daq", drop=drop)
            assert not r.decision.accepted, r.decision.reason


def test_probe_bent_only_above_10v___daq___cannot_see_it_and_accepts() -> None:
    # the DAQ method's documented blind spot: the multimeter calibration must catch this probe
    for s in range(5):
        r = calibrate(lab_daq_points(lab_bad_curve(), s), method="daq", drop=(2, 0))
        assert r.decision.accepted, r.decision.reason


def test_residual_limit___scales_with_span_above_a_resolution_floor() -> None:
    c = Criteria()
    limit, why = c.residual_limit_mm(1.9, 10.8, 0.001 / np.sqrt(12))
    assert limit == pytest.approx(0.0125 * 1.9) and "1.25 % of the 1.900 mm range" in why
    limit, why = c.residual_limit_mm(0.7, 10.8, 0.001 / np.sqrt(12))
    assert limit == pytest.approx(2 * VERNIER_MM + 3 * 0.001 / np.sqrt(12) / 10.8)
    assert "2 divisions of 5 µm" in why
    # a noisy DAQ block (20 mV per point) raises the floor by 3 × 20 mV / 10.8 V/mm = 5.6 µm
    limit, _ = c.residual_limit_mm(0.7, 10.8, 0.020)
    assert limit == pytest.approx(0.010 + 3 * 0.020 / 10.8)


def test_volt_sigma___daq_points_use_block_statistics_typed_points_the_display() -> None:
    c = Criteria()
    typed = points_from_gaps([0.1, 0.2, 0.3], [1.0, 2.0, 3.0])
    assert c.volt_sigma_v(typed) == pytest.approx(0.001 / np.sqrt(12))
    daq = points_from_gaps([0.1, 0.2, 0.3], [1.0, 2.0, 3.0], method="daq",
                           std_v=[0.004] * 3, n_samples=[400] * 3)
    assert c.volt_sigma_v(daq) == pytest.approx(0.004 / 20)
