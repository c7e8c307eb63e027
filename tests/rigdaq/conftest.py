"""Shared fixtures of the engine tests: a simulated rig and fast settings."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from rigdaq.settings import AppSettings


class _SyntheticRig:
    """Deterministic 5-channel signal (probes: sines; tach: 15 % duty pulses at 500 Hz).

    Used only until ``hardware_mock.SimulatedRig`` is importable; same
    ``read(start, n)`` contract (identical values for the same indices).
    """

    def __init__(self, sample_rate_hz: float = 100_000.0, spare_channels: int = 0) -> None:
        self.sample_rate_hz = float(sample_rate_hz)
        self.n_channels = 5 + spare_channels
        self.duration_s = 60.0

    def read(self, start: int, n: int) -> np.ndarray:
        t = (start + np.arange(n)) / self.sample_rate_hz
        out = np.empty((self.n_channels, n))
        for k in range(4):
            out[k] = -5.0 + 0.5 * np.sin(2 * np.pi * 500.0 * t + k) + 1e-3 * k
        frac = (t * 500.0) % 1.0
        out[4] = np.where(frac < 0.15, 0.0, -4.78)
        for k in range(5, self.n_channels):
            out[k] = 0.1 * np.cos(2 * np.pi * 37.0 * t)
        return out


def make_rig(scenario: str = "coastdown", *, sample_rate_hz: float = 100_000.0,
             spare_channels: int = 0):
    """The mock's rig (contract §2), or the synthetic stand-in while it is not there."""
    try:
        from hardware_mock import SimulatedRig
    except ImportError:
        return _SyntheticRig(sample_rate_hz, spare_channels)
    return SimulatedRig(scenario, sample_rate_hz=sample_rate_hz,
                        spare_channels=spare_channels, seed=0)


@pytest.fixture
def settings(tmp_path) -> AppSettings:
    s = AppSettings()
    s.saving.folder = str(tmp_path)
    s.saving.pretrigger_s = 0.5
    return s


@pytest.fixture(autouse=True)
def _no_thread_left_running():
    """Fail a test that leaves an engine thread running (napari's dangling-thread check)."""
    before = {t.ident for t in threading.enumerate()}
    yield
    left = [
        t.name for t in threading.enumerate()
        if t.ident not in before and t.name.startswith("rigdaq-") and t.is_alive()
    ]
    assert not left, f"threads left running: {left}"
