"""The compiled synthesis kernel against its plain-Python twin and the numpy formulas."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hardware_mock import SCENARIOS, TILE, SimulatedRig, _kernels

# Volts from three implementations of the same formulas: only rounding may differ.
# The recurrence for e^{iθ} is exact to ~1e-14 relative; θ itself is only known to
# ~1e-10 rad at 7e5 rad, times ≤ 200 V/rad (11 V/mm × 20 µm) -> 1e-9 V is safe.
TOL_V = 1e-9


def _tile_inputs(rig: SimulatedRig, t_s: float, n: int = TILE):
    i0 = int(t_s * rig.sample_rate_hz)
    t = (i0 + np.arange(n)) / rig.sample_rate_hz
    theta, omega = rig.profile.angle_speed(t)
    return t, theta, omega, rig.profile.air(t)


CASES = [
    ("coastdown", 100_000.0, [0.45, 0.52, 5.0, 10.47, 13.5, 30.0, 42.0, 100.0, 163.0, 163.9]),
    ("coastdown_faults", 100_000.0, [20.0, 60.0]),
    ("runup", 100_000.0, [1.0, 20.0, 40.5]),
    ("dwell", 100_000.0, [0.0, 5.0]),
    ("coastdown", 5_000.0, [2.0, 12.0, 30.0]),  # 120 krpm at 5 kS/s: 2.5 rad per sample
    ("coastdown_short", 102_400.0, [3.0, 10.0]),
]


@pytest.mark.parametrize(("name", "fs", "times"), CASES)
def test_kernel___vs_numpy_reference___same_volts_to_1e_9(name, fs, times):
    rig = SimulatedRig(name, sample_rate_hz=fs)
    for ts in times:
        t, th, om, air = _tile_inputs(rig, ts)
        a = np.empty((5, t.size))
        b = np.empty((5, t.size))
        _kernels.synthesise(rig.model, t, th, om, a, air)
        _kernels.synthesise_reference(rig.model, t, th, om, b, air)
        assert np.max(np.abs(a - b)) < TOL_V, (name, fs, ts, np.max(np.abs(a - b)))


def test_kernel___truncated_scenario_with_a_speed_jump___still_exact():
    # duration cut at full speed: ω drops from 12 566 rad/s to 0 between two samples,
    # a kink the recurrence must re-anchor at
    sc = dataclasses.replace(SCENARIOS["coastdown"], duration_s=12.34567)
    rig = SimulatedRig(sc)
    t, th, om, air = _tile_inputs(rig, 12.3, n=12_000)
    assert om[0] > 12_000 and om[-1] == 0.0
    assert air[0] == 1.0 and air[-1] == 0.0  # the push goes with the motion
    a = np.empty((5, t.size))
    b = np.empty((5, t.size))
    _kernels.synthesise(rig.model, t, th, om, a, air)
    _kernels.synthesise_reference(rig.model, t, th, om, b, air)
    assert np.max(np.abs(a - b)) < TOL_V


def test_kernel___vs_plain_python_twin___identical_on_a_short_stretch():
    rig = SimulatedRig("coastdown_faults")
    for ts in (0.5, 13.49, 30.0):  # spin-up start (air on); coast start (air off); faults
        t, th, om, air = _tile_inputs(rig, ts, n=400)
        a = np.empty((6, t.size))
        b = np.full((6, t.size), np.nan)
        _kernels.synthesise(rig.model, t, th, om, a, air)
        _kernels.synthesise_plain(rig.model, t, th, om, b, air)
        assert np.max(np.abs(a - b)) < 1e-12
        assert np.all(b[5] == 0.0)  # spare rows are zeroed


def test_synthesise___wrong_out_shape___raises_with_both_shapes():
    rig = SimulatedRig("dwell")
    t, th, om, _ = _tile_inputs(rig, 1.0, n=100)
    with pytest.raises(ValueError, match=r"shape \(>=5, 100\), got \(5, 99\)"):
        _kernels.synthesise(rig.model, t, th, om, np.empty((5, 99)))


def test_bank_noise___window_outside_bank___raises():
    bank = np.zeros(1000)
    with pytest.raises(ValueError, match="outside the bank"):
        _kernels.add_bank_noise(np.zeros((1, 100)), bank, np.array([950]), np.array([0]), np.ones(1))
