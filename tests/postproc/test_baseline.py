"""Baseline subtraction and slow-roll compensation (docs/postproc-process.md, "Methods")."""

import numpy as np
import pytest

from postproc.baseline import (
    pair_by_speed,
    slow_roll_compensate,
    slow_roll_phasor,
    subtract_baseline,
)


def _response(speed_hz, m=1.0, wn=300.0, zeta=0.1):
    """1X response of a rigid rotor to imbalance m (complex, measurement convention)."""
    r = speed_hz / wn
    return m * r**2 / (1 - r**2 + 2j * zeta * r)


def test_subtract_baseline___offset_speeds___recovers_added_imbalance_response():
    runout = 2.0 * np.exp(-1j * 0.7)
    base_speed = np.arange(2000.0, 100.0, -1.5)          # continuous baseline, 90 rpm apart
    test_speed = np.arange(1990.0, 150.0, -7.3)           # never the same speeds
    base = runout + _response(base_speed, 1.0)
    test = runout + _response(test_speed, 1.0) + _response(test_speed, 0.5)
    diff, match = subtract_baseline(test_speed, test, base_speed, base)
    assert all(m == "interpolate" for m in match.method)
    # linear interpolation over 1.5 Hz steps of a resonance with 60 Hz half-power width
    err = np.abs(diff - _response(test_speed, 0.5)) / np.abs(_response(test_speed, 0.5)).max()
    assert err.max() < 2e-3
    assert np.all(np.abs(match.mismatch_rpm) <= 45.0 + 1e-9)  # half the 90 rpm spacing
    ratio = np.abs(diff) / np.abs(_response(test_speed, 0.5))
    assert np.median(ratio) == pytest.approx(1.0, abs=1e-3)  # linear in the added imbalance


def test_pair_by_speed___nearest_mode___uses_nearest_and_reports_signed_mismatch():
    m = pair_by_speed(np.array([100.0, 200.0]), np.array([99.0, 101.5, 203.0]),
                      np.array([1 + 0j, 2 + 0j, 3 + 0j]), method="nearest")
    assert m.phasor.tolist() == [1 + 0j, 3 + 0j]
    assert m.mismatch_rpm == pytest.approx([60.0, -180.0])
    assert m.base_speed_rpm == pytest.approx([5940.0, 12180.0])


def test_pair_by_speed___outside_range_or_in_a_gap___refused_with_reason_never_extrapolated():
    base_speed = np.array([100.0, 101.0, 150.0, 151.0])
    base = np.ones(4, complex)
    m = pair_by_speed(np.array([90.0, 125.0, 151.3, np.nan]), base_speed, base, tolerance_rpm=100)
    assert m.method == ("refused", "refused", "nearest", "refused")
    assert np.isnan(m.phasor[0]) and np.isnan(m.phasor[1]) and m.phasor[2] == 1
    assert "outside the baseline's speed range 6000-9060 rpm" in m.reason[0]
    assert "no baseline point within ±100 rpm of 7500 rpm (nearest 6060 rpm)" in m.reason[1]
    assert m.reason[3] == "test point has no speed"
    assert m.mismatch_rpm[0] == pytest.approx(-600.0)   # still reported when refused
    assert list(m.ok) == [False, False, True, False]


def test_pair_by_speed___nan_baseline_points___ignored_and_bad_options_named():
    m = pair_by_speed(np.array([100.0]), np.array([100.0, 100.5]), np.array([np.nan, 5 + 0j]))
    assert m.phasor[0] == 5 and m.method[0] == "nearest"
    with pytest.raises(ValueError, match="pairing method 'cubic'"):
        pair_by_speed(np.array([1.0]), np.array([1.0]), np.array([1 + 0j]), method="cubic")
    with pytest.raises(ValueError, match="tolerance_rpm must be >= 0"):
        pair_by_speed(np.array([1.0]), np.array([1.0]), np.array([1 + 0j]), tolerance_rpm=-1)


def test_slow_roll___band_mean_subtracted___leaves_the_dynamic_response():
    speed = np.linspace(2000, 50, 300)
    runout = 3.0 * np.exp(-1j * 2.0)
    p = runout + _response(speed)
    sr, n = slow_roll_phasor(speed, p, (50.0, 70.0))
    assert n > 0
    # |response| at ≤70 Hz is ≤ 0.058 of m, averaged over the band; residual < 0.06
    assert abs(sr - runout) < 0.06
    comp = slow_roll_compensate(p, sr)
    assert np.abs(comp - _response(speed)).max() == pytest.approx(abs(sr - runout))
    assert np.isnan(slow_roll_phasor(speed, p, (1.0, 2.0))[0])
