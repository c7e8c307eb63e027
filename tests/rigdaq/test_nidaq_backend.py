"""NI-DAQmx backend against autospec'd nidaqmx objects (no driver), and on a real device.

The stand-in (hardware_mock.nidaqmx_standin) builds Task, AIChannelCollection,
AIChannel, Timing, InStream and AnalogMultiChannelReader with
``create_autospec(..., spec_set=True)`` from the installed package, so any call
with a wrong name or signature fails here as it would on the real driver.
"""

from __future__ import annotations

import logging
import os

import numpy as np
import pytest
from nidaqmx.constants import AcquisitionType, Coupling, VoltageUnits

from hardware_mock import SimulatedRig
from hardware_mock.nidaqmx_standin import RealClock, StandinBoard
from postproc.recording import open_recording
from rigdaq.backends import BackendError, NidaqmxBackend, ni_device_available
from rigdaq.engine import AcquisitionEngine
from rigdaq.settings import pci4472_coerced_rate


def make_rig(scenario: str = "coastdown", *, spare_channels: int = 0) -> SimulatedRig:
    """The mock's simulated rig at 100 kS/s (contract §2), seed 0."""
    return SimulatedRig(scenario, sample_rate_hz=100_000.0, spare_channels=spare_channels, seed=0)


def _backend(board, settings):
    return NidaqmxBackend(settings, task_factory=board.task_factory,
                          reader_factory=board.reader_factory, clock=board.clock.now)


def test_open___pci4472_task___dc_coupled_pm10v_continuous_and_coerced_rate_read_back(settings):
    settings.daq.rate_hz = 100_000.1  # not a DDS step: the board makes the next step up
    settings.daq.channels = ["ai0", "ai1", "ai2", "ai3", "ai4", "ai7"]
    board = StandinBoard(make_rig(spare_channels=3))
    be = _backend(board, settings)
    be.open()
    try:
        assert be.sample_rate_hz == pci4472_coerced_rate(100_000.1)
        assert be.sample_rate_hz != be.requested_rate_hz
        assert [c["physical_channel"] for c in board.channel_calls] == [
            f"Dev1/ai{i}" for i in (0, 1, 2, 3, 4, 7)
        ]
        for call in board.channel_calls:
            assert (call["min_val"], call["max_val"]) == (-10.0, 10.0)
            assert call["units"] is VoltageUnits.VOLTS
        assert [c.ai_coupling for c in board.channels] == [Coupling.DC] * 6
        (timing,) = board.timing_calls
        assert timing["sample_mode"] is AcquisitionType.CONTINUOUS
        # several seconds of input buffer (settings.daq.buffer_s = 5 s)
        assert be.buffer_samples >= 5 * 100_000
        block = be.read()
        assert block.data.shape == (6, 10_000)  # 0.1 s per read, about ten reads a second
        assert block.gaps == ()
        np.testing.assert_allclose(block.data, board.source.read(0, 10_000)[[0, 1, 2, 3, 4, 7]])
    finally:
        be.close()
    task = board.tasks[0]
    task.stop.assert_called_once_with()
    task.close.assert_called_once_with()


def test_overflow_mid_run___engine_warns_records_exact_gaps_restarts_and_keeps_recording(
    settings, tmp_path, caplog
):
    # Read 31 (after 3 s) stalls 6.5 s with a 5 s buffer: the board overflows (-200279).
    settings.saving.pretrigger_s = 20.0  # the file starts at stream index 0
    settings.saving.speed_step_rpm = 0.0
    rig = make_rig("dwell")
    board = StandinBoard(rig)
    board.inject_stall(at_read=31, stall_s=6.5)
    eng = AcquisitionEngine(_backend(board, settings), settings, ring_seconds=30.0)
    path = tmp_path / "ovf.h5"
    with caplog.at_level(logging.WARNING, logger="rigdaq"):
        eng.start()
        try:
            eng.start_recording(path)
            assert eng.ring.wait_for(80 * 10_000, timeout=60)
        finally:
            eng.stop()
    st = eng.status()
    assert st.last_error == ""
    (ovf,) = board.overflows
    assert ovf.read_index == 300_000
    # exact: what the driver counters say was acquired but never read (a full buffer) ...
    assert ovf.lost_counted == 500_000
    # ... and the periods while the clock was stopped: 6.5 s stall - 5 s buffer + 50 ms restart
    assert ovf.dead_samples == 155_000
    assert [(g.index, g.lost_samples) for g in st.gaps] == [(300_000, 500_000), (300_000, 155_000)]
    assert any("overflow" in r.getMessage() for r in caplog.records)
    task = board.tasks[0]
    assert task.start.call_count == 2 and task.stop.call_count == 2
    task.close.assert_called_once_with()

    with open_recording(path) as rec:
        assert rec.complete
        assert [(g.index, g.lost_samples) for g in rec.gaps] == [
            (300_000, 500_000), (300_000, 155_000)
        ]
        n = rec.n_samples
        assert n >= 800_000
        data = rec.read_raw(0, n)
        src = board.source_index(np.arange(n))
        # after the gap the file continues at the source sample the board took next
        assert src[300_000] == 300_000 + 500_000 + 155_000
        truth = np.concatenate([rig.read(0, 300_000), rig.read(src[300_000], n - 300_000)], axis=1)
        # stored float32: |v| < 10 V -> rounding below 10 * 2**-24 V
        np.testing.assert_allclose(data, truth, rtol=0, atol=10 * 2.0**-24)
        # the time axis accounts for both gaps
        assert rec.time_at(300_000) == pytest.approx((300_000 + 655_000) / 100_000.0)


def test_driver_error_other_than_overflow___acquisition_stops_task_closed_error_reported(settings):
    board = StandinBoard(make_rig("dwell"))
    board.inject_error(at_read=5, error_code=-201003)  # device cannot be accessed
    eng = AcquisitionEngine(_backend(board, settings), settings, ring_seconds=5.0)
    eng.start()
    assert eng.wait(timeout=20)
    eng.stop()
    st = eng.status()
    assert not st.running
    assert "-201003" in st.last_error
    assert st.samples_acquired == 4 * 10_000
    board.tasks[0].close.assert_called_once_with()


def test_open___driver_rejects_configuration___task_closed_and_clear_error(settings):
    import nidaqmx.errors

    board = StandinBoard(make_rig("dwell"))

    def failing_factory():
        task = board.task_factory()
        task.timing.cfg_samp_clk_timing.side_effect = nidaqmx.errors.DaqError(
            "Requested value is not a supported value for this property.", -200077)
        return task

    be = NidaqmxBackend(settings, task_factory=failing_factory,
                        reader_factory=board.reader_factory, clock=board.clock.now)
    with pytest.raises(BackendError, match=r"could not start NI PCI-4472 Dev1 \(error -200077\)"):
        be.open()
    board.tasks[0].close.assert_called_once_with()


def test_standin___wrong_name_or_signature___fails_like_the_real_package():
    board = StandinBoard(make_rig("dwell"))
    task = board.task_factory()
    with pytest.raises(TypeError):
        task.ai_channels.add_ai_voltage_chan("Dev1/ai0", coupling="DC")
    with pytest.raises(AttributeError):
        task.timing.sample_rate  # noqa: B018 - the real property is samp_clk_rate
    reader = board.reader_factory(task.in_stream)
    with pytest.raises(TypeError):
        reader.read_many_sample(np.zeros((1, 10)), n_samples=10)


def _real_device() -> str:
    dev = os.environ.get("RIGDAQ_NI_DEVICE", "")
    how = ("needs a real or simulated NI-DAQmx device: in NI MAX choose Devices and "
           "Interfaces > Create New > Simulated NI-DAQmx Device > PCI-4472, then set "
           "RIGDAQ_NI_DEVICE=Dev1 (the device name NI MAX shows)")
    if not dev:
        pytest.skip(how)
    ok, why = ni_device_available(dev)
    if not ok:
        pytest.skip(f"{why}; {how}")
    return dev


@pytest.mark.nidevice
def test_real_device___two_seconds___coerced_rate_and_no_gaps(settings, tmp_path):
    settings.daq.device = _real_device()
    eng = AcquisitionEngine(NidaqmxBackend(settings), settings, ring_seconds=5.0)
    eng.start()
    try:
        eng.start_recording(tmp_path / "dev.h5")
        assert eng.ring.wait_for(round(2 * eng.sample_rate_hz), timeout=10)
    finally:
        eng.stop()
    st = eng.status()
    assert st.last_error == "" and st.gaps == ()
    assert st.sample_rate_hz == pytest.approx(pci4472_coerced_rate(settings.daq.rate_hz))
    with open_recording(tmp_path / "dev.h5") as rec:
        assert rec.sample_rate_hz == st.sample_rate_hz and rec.source == "nidaqmx"


def test_stall_shorter_than_buffer___warned_caught_up_with_bigger_reads___no_gap(
    settings, caplog
):
    # 3 s stall, 5 s buffer: the backlog passes half the buffer (warning), the backend
    # reads 4 blocks at a time until it has caught up, and nothing is lost.
    rig = make_rig("dwell")
    board = StandinBoard(rig)
    board.inject_stall(at_read=11, stall_s=3.0)
    be = _backend(board, settings)
    be.open()
    sizes = []
    with caplog.at_level(logging.WARNING, logger="rigdaq"):
        try:
            while sum(sizes) < 600_000:
                block = be.read()
                assert block.gaps == ()
                np.testing.assert_array_equal(block.data, rig.read(sum(sizes), block.n_samples))
                sizes.append(block.n_samples)
        finally:
            be.close()
    assert board.overflows == []
    assert sizes[:10] == [10_000] * 10
    assert 40_000 in sizes  # catching up: four blocks per read
    assert sizes[-1] == 10_000  # back to one block per read once caught up
    assert any("falling behind" in r.getMessage() for r in caplog.records)


def test_real_time_board___engine_stopped_mid_run___task_closed_file_complete_no_gap(
    settings, tmp_path
):
    # The board's clock is the wall clock: reads block until the samples exist,
    # about ten reads a second; stop() (the GUI's window close) ends it cleanly.
    board = StandinBoard(make_rig("dwell"), clock=RealClock())
    eng = AcquisitionEngine(_backend(board, settings), settings, ring_seconds=5.0)
    eng.start()
    try:
        eng.start_recording(tmp_path / "rt.h5")
        assert eng.ring.wait_for(150_000, timeout=20)
    finally:
        eng.stop()
    st = eng.status()
    assert st.gaps == () and st.last_error == "" and not st.running
    board.tasks[0].close.assert_called_once_with()
    # one block per read, up to four when the (loaded) PC lags behind the board
    assert board.n_reads >= 150_000 // 40_000
    assert st.samples_acquired % 10_000 == 0
    with open_recording(tmp_path / "rt.h5") as rec:
        assert rec.complete and rec.n_samples == st.samples_acquired - st.recording_start_index
