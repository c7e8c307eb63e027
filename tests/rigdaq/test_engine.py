"""Acquisition engine on the mock and replay backends: recording, snapshots, failures."""

from __future__ import annotations

import errno
import math
from collections import namedtuple

import numpy as np
import pytest

from hardware_mock import SimulatedRig
from postproc.model import Gap
from postproc.recording import RecordingWriter, open_recording
from rigdaq.backends import Block, MockBackend, ReplayBackend
from rigdaq.engine import AcquisitionEngine, EngineError

FS = 100_000.0
F32_ATOL = 10 * 2.0**-24  # float32 storage of |v| < 10 V


def make_rig(scenario: str = "coastdown", *, spare_channels: int = 0) -> SimulatedRig:
    """The mock's simulated rig at 100 kS/s (contract §2), seed 0."""
    return SimulatedRig(scenario, sample_rate_hz=100_000.0, spare_channels=spare_channels, seed=0)


def _run(settings, tmp_path, *, seconds, scenario="coastdown", actions=None, **eng_kw):
    rig = make_rig(scenario)
    be = MockBackend(settings, speed=math.inf, duration_s=seconds, rig=rig)
    eng = AcquisitionEngine(be, settings, **eng_kw)
    path = tmp_path / "run.h5"
    eng.start()
    try:
        eng.start_recording(path)
        if actions:
            actions(eng)
        assert eng.wait(timeout=120)
    finally:
        eng.stop()
    return rig, eng, path


def test_mock_fast___4s_recording___file_holds_every_truth_sample_no_gaps(settings, tmp_path):
    rig, eng, path = _run(settings, tmp_path, seconds=4.0)
    st = eng.status()
    assert st.samples_acquired == 400_000 and st.gaps == () and st.last_error == ""
    assert st.finished and not st.running and not st.recording
    with open_recording(path) as rec:
        assert rec.complete and rec.source == "mock" and rec.sample_rate_hz == FS
        assert rec.n_samples == 400_000 - st.recording_start_index
        assert [c.name for c in rec.channels] == ["FH", "FV", "RH", "RV", "TACH"]
        r0 = st.recording_start_index
        np.testing.assert_allclose(rec.read_raw(0, rec.n_samples), rig.read(r0, rec.n_samples),
                                   rtol=0, atol=F32_ATOL)
        assert rec.settings["daq"]["rate_hz"] == FS
        assert rec.settings["backend"] == "Simulated rig (coastdown)"


def test_mock_fast___run_ten_times_the_ring_length___reader_waits_for_recorder_no_loss(
    settings, tmp_path
):
    # As fast as possible the rig outruns the disk; a source that can wait is held
    # back so that nothing is overwritten before the recorder wrote it.
    rig, eng, path = _run(settings, tmp_path, seconds=5.0, ring_seconds=0.5)
    st = eng.status()
    assert st.samples_acquired == 500_000 and st.gaps == () and st.last_error == ""
    with open_recording(path) as rec:
        assert rec.complete and rec.gaps == ()
        assert rec.n_samples == 500_000 - st.recording_start_index
        r0 = st.recording_start_index
        np.testing.assert_allclose(rec.read_raw(0, rec.n_samples), rig.read(r0, rec.n_samples),
                                   rtol=0, atol=F32_ATOL)


def test_manual_save___pretrigger_0p5s___snapshot_starts_before_the_press(settings, tmp_path):
    settings.saving.pretrigger_s = 0.5
    settings.saving.speed_step_rpm = 0.0
    reqs = []

    def actions(eng):
        eng.ring.wait_for(150_000, timeout=30)
        reqs.append(eng.save_snapshot())

    _, eng, path = _run(settings, tmp_path, seconds=3.0, actions=actions)
    (req,) = reqs
    press = req.start + 50_000
    assert req.reason == "pretrigger" and press >= 150_000
    r0 = eng.status().recording_start_index
    with open_recording(path) as rec:
        (snap,) = rec.snapshots
        assert snap.reason == "pretrigger"
        assert (snap.start, snap.stop) == (press - 50_000 - r0, press + 20_000 - r0)
        assert snap.start < press - r0  # the seconds before the button press are kept
        data = rec.read_snapshot(0)
        assert data.n_samples == 70_000


def test_manual_save___no_pretrigger___snapshot_of_snapshot_s_from_the_press(settings, tmp_path):
    settings.saving.pretrigger_s = 0.0
    settings.saving.speed_step_rpm = 0.0
    reqs = []
    _, eng, path = _run(settings, tmp_path, seconds=2.0,
                        actions=lambda e: reqs.append(e.save_snapshot()))
    with open_recording(path) as rec:
        (snap,) = rec.snapshots
        assert snap.reason == "manual" and snap.n_samples == 20_000
        assert snap.start == reqs[0].start - eng.status().recording_start_index


def test_timed_save___wait_0p5s_duration_2s___four_snapshots_half_a_second_apart(
    settings, tmp_path
):
    settings.saving.speed_step_rpm = 0.0
    settings.saving.timed_wait_s = 0.5
    settings.saving.timed_duration_s = 2.0
    _, eng, path = _run(settings, tmp_path, seconds=4.0, actions=lambda e: e.start_timed_save())
    with open_recording(path) as rec:
        snaps = [s for s in rec.snapshots if s.reason == "timed"]
        assert len(snaps) == 4
        assert np.all(np.diff([s.start for s in snaps]) == 50_000)
        assert all(s.n_samples == 20_000 for s in snaps)


def test_speed_step___coastdown_every_5000rpm___snapshots_at_steps_match_true_speed(
    settings, tmp_path
):
    settings.saving.speed_step_rpm = 5000.0
    settings.saving.pretrigger_s = 0.0
    rig, eng, path = _run(settings, tmp_path, seconds=12.0)  # spin-up to ~120 krpm
    r0 = eng.status().recording_start_index
    with open_recording(path) as rec:
        snaps = [s for s in rec.snapshots if s.reason == "speed_step"]
    rpm = np.array([s.sync_hz * 60 for s in snaps])
    # a step is marked at the first 0.1 s check past 5000 rpm, so marks are 5000 rpm
    # plus at most one check's speed change apart (+2 % for the estimate's noise)
    t = np.arange(0.0, 12.0, 0.1)
    per_check = np.diff(rig.truth(t).speed_hz * 60).max()
    assert len(snaps) >= 14
    steps = np.diff(rpm)
    assert np.all(steps >= 5000.0)
    # (the first step is left out: at the start of the spin-up the estimator reports
    # missing pulses and the recorder rightly skips those windows)
    assert np.all(steps[1:] < 1.02 * (5000.0 + per_check))
    # each marked speed is the measured speed of its window: the true revolutions
    # between the window's first and last true tach edge over the time between them
    # (what the pulse method measures), within 0.1 % (sub-sample edge timing)
    true_rpm = []
    for s in snaps:
        edges = rig.tach_edge_times((s.start + r0) / FS, (s.stop + r0) / FS)
        true_rpm.append((len(edges) - 1) / (edges[-1] - edges[0]) * 60)
    np.testing.assert_allclose(rpm, true_rpm, rtol=0.001)


class _DiskFullWriter:
    """A real RecordingWriter whose append fails with ENOSPC after ``ok_appends`` calls."""

    def __init__(self, *args, ok_appends, **kw):
        self._w = RecordingWriter(*args, **kw)
        self.path = self._w.path
        self._left = ok_appends

    def append(self, block):
        if self._left <= 0:
            raise OSError(errno.ENOSPC, "No space left on device")
        self._left -= 1
        self._w.append(block)
        self._w.flush()

    def __getattr__(self, name):
        return getattr(self._w, name)


def test_disk_full___append_raises_enospc___recording_stops_file_valid_acquisition_goes_on(
    settings, tmp_path
):
    settings.saving.pretrigger_s = 0.0
    rig = make_rig("dwell")
    be = MockBackend(settings, speed=4.0, duration_s=30.0, rig=rig)
    eng = AcquisitionEngine(
        be, settings,
        writer_factory=lambda *a, **k: _DiskFullWriter(*a, ok_appends=3, **k),
    )
    path = tmp_path / "full.h5"
    eng.start()
    try:
        eng.start_recording(path)
        for _ in range(200):
            st = eng.status()
            if st.last_error:
                break
            eng.ring.wait_for(eng.ring.end + 10_000, timeout=1)
        before = eng.status().samples_acquired
        eng.ring.wait_for(before + 50_000, timeout=10)
        st = eng.status()
        assert st.last_error.startswith("disk full: recording stopped at ")
        assert st.last_error.endswith(f" s kept in {path}")
        assert not st.recording
        assert st.running and st.samples_acquired > before  # the acquisition goes on
        with pytest.raises(EngineError, match="not recording"):
            eng.save_snapshot()
    finally:
        eng.stop()
    with open_recording(path) as rec:  # still a valid recording
        assert rec.n_samples > 0 and not rec.complete
        np.testing.assert_allclose(rec.read_raw(0, rec.n_samples),
                                   rig.read(st.recording_start_index, rec.n_samples),
                                   rtol=0, atol=F32_ATOL)


def test_low_disk_space___below_minimum___recording_stops_with_message(settings, tmp_path):
    usage = namedtuple("usage", "total used free")
    calls = []

    def disk_usage(p):  # enough space at the start, then it runs low
        calls.append(p)
        free = 1.5e9 if len(calls) <= 2 else 5e8
        return usage(2e9, 2e9 - free, free)

    be = MockBackend(settings, speed=1.0, duration_s=3.0, rig=make_rig("dwell"))
    eng = AcquisitionEngine(be, settings, min_free_bytes=1e9, disk_usage=disk_usage)
    eng.start()
    try:
        eng.start_recording(tmp_path / "low.h5")
        eng.wait(timeout=60)
    finally:
        eng.stop()
    st = eng.status()
    assert "only 500 MB free" in st.last_error
    with open_recording(tmp_path / "low.h5") as rec:
        assert rec.complete and 0 < rec.n_samples < 300_000


def test_replay___file_with_gaps___same_samples_and_gaps_at_same_indices(settings, tmp_path):
    rig = make_rig("dwell")
    src = tmp_path / "src.h5"
    with RecordingWriter(src, rig.channels, FS, source="mock") as w:
        w.append(rig.read(0, 123_456))
        w.add_gap(777, "test gap")
        w.append(rig.read(200_000, 100_000))
        w.add_snapshot(10, 20_010, "manual")
    settings.saving.pretrigger_s = 20.0  # the copy starts at the replay's first sample
    be = ReplayBackend(src, block_s=0.1, speed=math.inf)
    assert be.description == "Replay: src.h5"
    eng = AcquisitionEngine(be, settings)
    out = tmp_path / "copy.h5"
    eng.start()
    try:
        eng.start_recording(out)
        eng.wait(timeout=60)
    finally:
        eng.stop()
    assert eng.status().gaps == (Gap(123_456, 777, "test gap"),)
    with open_recording(src) as a, open_recording(out) as b:
        assert b.source == "replay" and b.n_samples == a.n_samples == 223_456
        assert [(g.index, g.lost_samples) for g in b.gaps] == [(123_456, 777)]
        np.testing.assert_array_equal(b.read_raw(0, b.n_samples), a.read_raw(0, a.n_samples))


def test_replay___real_time___paced_by_the_injected_clock(tmp_path):
    rig = make_rig("dwell")
    src = tmp_path / "src.h5"
    with RecordingWriter(src, rig.channels, FS) as w:
        w.append(rig.read(0, 50_000))
    t = [0.0]
    sleeps = []

    def sleep(dt):
        sleeps.append(dt)
        t[0] += dt

    be = ReplayBackend(src, block_s=0.1, speed=2.0, clock=lambda: t[0], sleep=sleep)
    be.open()
    blocks = []
    while (b := be.read()) is not None:
        blocks.append(b.n_samples)
    be.close()
    assert blocks == [10_000] * 5
    assert t[0] == pytest.approx(0.25)  # 0.5 s of signal at 2x real time


class _FailingBackend:
    source, device, description = "mock", "test", "failing test backend"
    sample_rate_hz = requested_rate_hz = 1000.0

    def __init__(self, channels):
        self.channels = channels
        self.n = 0
        self.closed = 0

    def open(self):
        pass

    def read(self):
        self.n += 1
        if self.n > 3:
            raise RuntimeError("cable pulled")
        return Block(np.zeros((len(self.channels), 100)))

    def close(self):
        self.closed += 1


def test_backend_raises___reader_stops_backend_closed_error_in_status(settings):
    be = _FailingBackend(settings.channel_infos())
    eng = AcquisitionEngine(be, settings, ring_seconds=1.0)
    eng.start()
    assert eng.wait(timeout=10)
    eng.stop()
    eng.stop()  # idempotent
    st = eng.status()
    assert st.samples_acquired == 300 and not st.running
    assert "cable pulled" in st.last_error
    assert be.closed >= 1


def test_engine___snapshot_without_recording___clear_error(settings):
    eng = AcquisitionEngine(MockBackend(settings, speed=math.inf, duration_s=0.5,
                                        rig=make_rig("dwell")), settings)
    with pytest.raises(EngineError, match="start the engine"):
        eng.start_recording("x.h5")
    eng.start()
    try:
        with pytest.raises(EngineError, match="not recording"):
            eng.save_snapshot()
    finally:
        eng.stop()


def test_speed_step_saving___switched_off___no_speed_step_snapshots(settings, tmp_path):
    settings.saving.speed_step_rpm = 1000.0
    rig = make_rig("coastdown")
    eng = AcquisitionEngine(MockBackend(settings, speed=math.inf, duration_s=4.0, rig=rig),
                            settings)
    eng.set_speed_step_saving(False)
    eng.start()
    try:
        eng.start_recording(tmp_path / "off.h5")
        eng.wait(timeout=60)
    finally:
        eng.stop()
    st = eng.status()
    assert not eng.speed_step_saving
    assert [s for s in st.snapshots if s.reason == "speed_step"] == []
    assert math.isnan(st.speed_hz) and st.last_error == ""
