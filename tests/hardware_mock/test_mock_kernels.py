"""The compiled kernels of the simulated rig against their registered twins.

Driven by :data:`hardware_mock._kernels.TWINS`: every numba function in the
kernel package must belong to a registered entry point, every entry point
must have a twin and cases here, and on each case the two agree to rounding.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import pkgutil

import numpy as np
import pytest
from numba.core.registry import CPUDispatcher

from hardware_mock import SCENARIOS, TILE, SimulatedRig, _kernels
from hardware_mock._kernels import TWINS, _twins

# Volts from two implementations of the same formulas: only rounding may differ.
# The recurrence for e^{iθ} is exact to ~1e-14 relative; θ itself is only known to
# ~1e-10 rad at 7e5 rad, times ≤ 200 V/rad (11 V/mm × 20 µm) -> 1e-9 V is safe.
TOL_V = 1e-9


def _tile_inputs(rig: SimulatedRig, t_s: float, n: int = TILE):
    i0 = int(t_s * rig.sample_rate_hz)
    t = (i0 + np.arange(n)) / rig.sample_rate_hz
    theta, omega = rig.profile.angle_speed(t)
    return t, theta, omega, rig.profile.air(t)


SYNTH_CASES = [
    ("coastdown", 100_000.0, [0.45, 0.52, 5.0, 10.47, 13.5, 30.0, 42.0, 100.0, 163.0, 163.9]),
    ("coastdown_faults", 100_000.0, [20.0, 60.0]),
    ("runup", 100_000.0, [1.0, 20.0, 40.5]),
    ("dwell", 100_000.0, [0.0, 5.0]),
    ("coastdown", 5_000.0, [2.0, 12.0, 30.0]),  # 120 krpm at 5 kS/s: 2.5 rad per sample
    ("coastdown_short", 102_400.0, [3.0, 10.0]),
]


def _synthesise_cases():
    """(args, output index, tolerance) of each synthesis case."""
    for name, fs, times in SYNTH_CASES:
        rig = SimulatedRig(name, sample_rate_hz=fs)
        for ts in times:
            t, th, om, air = _tile_inputs(rig, ts)
            yield (rig.model, t, th, om, np.empty((5, t.size)), air), 4, TOL_V
    # duration cut at full speed: ω drops from 12 566 rad/s to 0 between two samples,
    # a kink the recurrence must re-anchor at
    rig = SimulatedRig(dataclasses.replace(SCENARIOS["coastdown"], duration_s=12.34567))
    t, th, om, air = _tile_inputs(rig, 12.3, n=12_000)
    assert om[0] > 12_000 and om[-1] == 0.0
    assert air[0] == 1.0 and air[-1] == 0.0  # the push goes with the motion
    yield (rig.model, t, th, om, np.empty((5, t.size)), air), 4, TOL_V


def _bank_noise_cases():
    rng = np.random.default_rng(3)
    bank = rng.standard_normal(5000)
    for clip in (math.inf, 2.5):
        out = rng.normal(0.0, 2.0, (3, 700))
        o1, o2 = np.array([0, 1200, 4300]), np.array([2500, 10, 3000])
        # same operations in the same order: bit-identical, clipped samples included
        yield (out, bank, o1, o2, np.array([0.1, 1.0, 3.0]), clip), 0, 0.0


CASES = {"synthesise": _synthesise_cases, "add_bank_noise": _bank_noise_cases}


def _compiled_functions() -> dict[str, object]:
    found = {}
    for info in pkgutil.walk_packages(_kernels.__path__, "hardware_mock._kernels."):
        mod = importlib.import_module(info.name)
        for name, obj in vars(mod).items():
            if isinstance(obj, CPUDispatcher) and obj.py_func.__module__ == mod.__name__:
                found[f"{mod.__name__}.{name}"] = obj
    return found


def test_registry___every_compiled_function___claimed_by_a_registered_entry_point():
    claimed = {id(f) for tw in TWINS.values() for f in tw.compiled}
    unclaimed = [name for name, f in _compiled_functions().items() if id(f) not in claimed]
    assert unclaimed == [], "compiled functions without a registered twin"
    assert len(_compiled_functions()) == len(claimed)  # and nothing registered twice or stale


def test_registry___every_entry_point___has_a_twin_and_cases():
    assert set(CASES) == set(TWINS)
    for name, tw in TWINS.items():
        assert callable(getattr(_twins, tw.twin)), name


def test_registry___compiled_functions___cache_and_numpy_error_model():
    for name, f in _compiled_functions().items():
        assert type(f._cache).__name__ == "FunctionCache", f"{name}: not cache=True"
        assert f.targetoptions.get("error_model") == "numpy", name
        fastmath = f.targetoptions.get("fastmath", False)
        if name.endswith("._probe_pass"):
            assert set(fastmath) == {"contract", "reassoc", "nsz", "arcp"}, name
        else:
            assert not fastmath, name


@pytest.mark.parametrize("name", sorted(TWINS))
def test_entry_point___vs_registered_twin___same_output_to_rounding(name):
    tw = TWINS[name]
    twin = getattr(_twins, tw.twin)
    n = 0
    for args, out_index, tol in CASES[name]():
        a = [x.copy() if isinstance(x, np.ndarray) else x for x in args]
        b = [x.copy() if isinstance(x, np.ndarray) else x for x in args]
        tw.entry(*a)
        twin(*b)
        assert np.all(np.isfinite(a[out_index]))
        err = float(np.max(np.abs(a[out_index] - b[out_index])))
        assert err <= tol, (name, n, err)
        n += 1
    assert n >= 2


def test_kernel___vs_plain_python_run_of_its_own_code___identical_on_a_short_stretch():
    rig = SimulatedRig("coastdown_faults")
    for ts in (0.5, 13.49, 30.0):  # spin-up start (air on); coast start (air off); faults
        t, th, om, air = _tile_inputs(rig, ts, n=400)
        a = np.empty((6, t.size))
        b = np.full((6, t.size), np.nan)
        _kernels.synthesise(rig.model, t, th, om, a, air)
        _twins.synthesise_plain(rig.model, t, th, om, b, air)
        assert np.max(np.abs(a - b)) < 1e-12
        assert np.all(b[5] == 0.0)  # spare rows are zeroed


def test_bank_noise___clip___limits_to_the_board_range():
    out = np.full((1, 100), 9.9)
    _kernels.add_bank_noise(out, np.ones(300), np.array([0]), np.array([150]), np.array([1.0]),
                            10.0)
    assert np.all(out == 10.0)


def test_synthesise___wrong_out_shape___raises_with_both_shapes():
    rig = SimulatedRig("dwell")
    t, th, om, _ = _tile_inputs(rig, 1.0, n=100)
    with pytest.raises(ValueError, match=r"shape \(>=5, 100\), got \(5, 99\)"):
        _kernels.synthesise(rig.model, t, th, om, np.empty((5, 99)))


def test_bank_noise___window_outside_bank___raises():
    bank = np.zeros(1000)
    with pytest.raises(ValueError, match="outside the bank"):
        _kernels.add_bank_noise(np.zeros((1, 100)), bank, np.array([950]), np.array([0]), np.ones(1))
