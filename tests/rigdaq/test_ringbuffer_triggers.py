"""Ring buffer (indices, wrap, overrun, concurrent reader) and snapshot trigger logic."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from rigdaq.ringbuffer import RingBuffer, RingOverrunError
from rigdaq.triggers import SpeedStepTrigger, TimedSave


def _ramp(start, n, ch=3):
    return (np.arange(start, start + n)[None, :] + 1000.0 * np.arange(ch)[:, None])


def test_ring___writes_wrap_around___read_returns_samples_by_stream_index():
    rb = RingBuffer(3, 1000)
    for k in range(7):
        rb.write(_ramp(300 * k, 300))
    assert rb.end == 2100 and rb.start == 1100
    np.testing.assert_array_equal(rb.read(1100, 1000), _ramp(1100, 1000))
    np.testing.assert_array_equal(rb.read(1950, 100), _ramp(1950, 100))  # across the seam
    start, data = rb.latest(250)
    assert start == 1850
    np.testing.assert_array_equal(data, _ramp(1850, 250))


def test_ring___overwritten_or_future_range___raises_with_the_held_range():
    rb = RingBuffer(1, 100)
    rb.write(np.zeros((1, 250)))
    with pytest.raises(RingOverrunError, match=r"not in the ring \(holds \[150, 250\)\)"):
        rb.read(100, 10)
    with pytest.raises(RingOverrunError):
        rb.read(245, 10)


def test_ring___block_longer_than_ring___keeps_newest_and_indices_stay_consistent():
    rb = RingBuffer(3, 100)
    rb.write(_ramp(0, 250))
    assert rb.end == 250
    np.testing.assert_array_equal(rb.read(150, 100), _ramp(150, 100))


def test_ring___gaps___kept_at_the_index_of_the_following_sample():
    rb = RingBuffer(1, 100)
    rb.write(np.zeros((1, 10)))
    rb.write(np.zeros((1, 5)), gaps=[(42, "overflow")])
    (g,) = rb.gaps
    assert (g.index, g.lost_samples, g.reason) == (10, 42, "overflow")
    assert rb.gaps_between(0, 10) == ()


def test_ring___concurrent_reader___never_returns_a_torn_window():
    # A reader copying the newest window while the writer laps the ring must get
    # samples that all belong to one contiguous index range.
    rb = RingBuffer(2, 5000)
    stop = threading.Event()
    bad = []

    def reader():
        while not stop.is_set():
            start, d = rb.latest(4000)
            if d.shape[1] and not np.array_equal(d[0], np.arange(start, start + d.shape[1])):
                bad.append(start)

    t = threading.Thread(target=reader)
    t.start()
    for k in range(400):
        rb.write(_ramp(1000 * k, 1000, ch=2).astype(np.float32))
    stop.set()
    t.join()
    assert bad == []
    # float32 holds integers exactly up to 2**24
    assert rb.end == 400_000 < 2**24


def test_timed_save___wait_and_duration___snapshots_at_start_plus_k_wait_until_duration():
    t = TimedSave(start=1000, wait_n=300, duration_n=1000, snap_n=50)
    assert t.due(1000) == []  # first sample of the first snapshot not there yet
    got = t.due(1001)
    assert [(r.start, r.stop, r.reason) for r in got] == [(1000, 1050, "timed")]
    got = t.due(5000)
    assert [r.start for r in got] == [1300, 1600, 1900]  # 2200 is past the duration
    assert t.due(9000) == [] and not t.active(5000)


def test_speed_step___coastdown___marks_first_speed_then_every_step():
    trig = SpeedStepTrigger(step_hz=100.0, snap_n=10)
    speeds = [math.nan, 2000.0, 1950.0, 1899.0, 1850.0, 1790.0, 1600.0]
    marks = [trig.update(1000 * (i + 1), s) for i, s in enumerate(speeds)]
    marked = [(m.stop, m.sync_hz) for m in marks if m is not None]
    assert marked == [(2000, 2000.0), (4000, 1899.0), (6000, 1790.0), (7000, 1600.0)]
    assert all(m.reason == "speed_step" and m.stop - m.start == 10 for m in marks if m)
