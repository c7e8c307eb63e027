"""Fixtures of the GUI tests: a synthetic ring source and a dangling-thread guard.

Like napari's ``_dangling_qthreads``: a test that leaves a Python thread or a
running ``QThread`` behind fails, so every window and live model must shut its
workers down.
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

from postproc import synth
from postproc.model import rig_channels
from rigdaq.ringbuffer import RingBuffer


@pytest.fixture(autouse=True)
def no_dangling_threads():
    """Fail the test if it leaves a thread running (checked after a short grace)."""
    before = set(threading.enumerate())
    yield
    deadline = time.monotonic() + 2.0
    while True:
        extra = [t for t in threading.enumerate() if t not in before and t.is_alive()]
        if not extra or time.monotonic() > deadline:
            break
        time.sleep(0.02)
    assert not extra, f"test left threads running: {[t.name for t in extra]}"
    # and no Qt worker threads (napari's _dangling_qthreads checks QThreads likewise)
    from PySide6 import QtCore

    pool = QtCore.QThreadPool.globalInstance()
    assert pool.activeThreadCount() == 0, f"{pool.activeThreadCount()} QThreadPool threads left"


class SyntheticSource:
    """A real :class:`RingBuffer` fed with synthetic rig volts of known truth.

    Probes: ``x = Re(P·e^{iθ})`` per role (metres) converted to volts with the
    rig's channel map (horizontal channels inverted) plus a DC gap voltage;
    tach: :func:`postproc.synth.tach_signal` (idle −4.78 V, 15 % duty).
    """

    def __init__(self, f0_hz, tau_s=math.inf, phasors=None, *, fs=100_000.0, dc_v=-4.95,
                 ring_s=2.0, extra_v=None):
        self.channels = rig_channels()
        self.sample_rate_hz = fs
        self.ring = RingBuffer(len(self.channels), int(ring_s * fs))
        self.f0, self.tau = f0_hz, tau_s
        self.phasors = phasors or {}
        self.dc_v = dc_v
        self.extra_v = extra_v or {}
        self.n = 0

    def feed(self, seconds: float) -> None:
        """Append the next ``seconds`` of signal (continuous with what came before)."""
        fs = self.sample_rate_hz
        n = int(round(seconds * fs))
        t = (self.n + np.arange(n)) / fs
        theta = synth.angle(t, self.f0, self.tau)
        block = np.zeros((len(self.channels), n))
        for i, ch in enumerate(self.channels):
            if ch.is_probe:
                x_m = synth.order_signal(theta, self.phasors.get(ch.role, {}))
                block[i] = x_m * ch.volts_per_m + self.dc_v + self.extra_v.get(ch.role, 0.0)
        # the tach for the whole stream so far, last n samples (edges continuous)
        raw, _ = synth.tach_signal(self.n + n, fs, self.f0, self.tau)
        block[4] = raw[self.n:]
        self.ring.write(block)
        self.n += n


@pytest.fixture
def make_source():
    """Factory of :class:`SyntheticSource` (tests have no package to import it from)."""
    return SyntheticSource
