"""NI-DAQmx backend for the NI PCI-4472 (the official ``nidaqmx`` package).

Configuration (docs/guide/hardware.md): one task, a voltage channel per enabled
line, DC coupling, ±10 V, continuous sampling on the internal clock at the
requested rate; the rate the board actually makes is read back from
``task.timing.samp_clk_rate`` and recorded.  The input buffer holds several
seconds; the reader fetches a block about ten times a second with
``AnalogMultiChannelReader.read_many_sample`` into a preallocated array.

Lost samples are detected from the driver's counters: before every read the
backlog ``in_stream.avail_samp_per_chan`` is checked (a warning when it passes
half the buffer); after every read ``in_stream.total_samp_per_chan_acquired``
must equal the samples read plus the backlog.  On an overflow (NI-DAQmx
error −200279, or an input-FIFO overflow) the backend

1. reads the acquired-sample counter: ``acquired − read`` samples were taken
   by the board but never reached the program — an exact count;
2. stops and restarts the task (the sample clock is stopped meanwhile: the
   periods between the board's last sample, ``t_start + acquired / fs``, and
   the restart are estimated from the PC clock);
3. reports both as gaps before the next block.

``nidaqmx`` is imported when the backend opens, so the rest of the program
runs on machines without the NI driver.  The task is always stopped and
closed by :meth:`NidaqmxBackend.close`, also after a failed ``open``.

Tests inject ``task_factory`` / ``reader_factory`` (autospec'd stand-ins of
the real ``nidaqmx`` classes, see ``hardware_mock.nidaqmx_standin``) and a
``clock``; production uses ``nidaqmx.Task``, ``AnalogMultiChannelReader`` and
``time.monotonic``.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from rigdaq.backends.protocol import BackendBase, BackendError, Block
from rigdaq.settings import PCI4472_RANGE_V, AppSettings

__all__ = ["NO_DRIVER_MESSAGE", "OVERFLOW_ERROR_CODES", "NidaqmxBackend", "ni_device_available"]

log = logging.getLogger("rigdaq.nidaq")

#: Error codes that mean "samples were lost, restart the task":
#: −200279 samples no longer available (buffer overflow), −200361 / −200010
#: input FIFO overflow, −200283 acquisition stopped to prevent a buffer overflow.
OVERFLOW_ERROR_CODES = frozenset({-200279, -200361, -200010, -200283})

#: What the operator sees when the ``nidaqmx`` package finds no NI driver.
NO_DRIVER_MESSAGE = (
    "NI-DAQmx is not installed on this machine (the nidaqmx Python package needs NI's "
    "driver: install NI-DAQmx from ni.com/downloads, or run 'python -m nidaqmx "
    "installdriver'); without the card use --backend mock (the simulated rig) or "
    "--backend replay --replay FILE.h5"
)


def ni_device_available(device: str = "Dev1") -> tuple[bool, str]:
    """Whether the NI-DAQmx driver is installed and ``device`` exists.

    Returns ``(ok, reason)``; never raises (used to choose the default backend).
    """
    try:
        import nidaqmx.system
    except Exception as exc:  # pragma: no cover - nidaqmx is a dependency
        return False, f"nidaqmx not importable: {exc}"
    try:
        system = nidaqmx.system.System.local()
        names = list(system.devices.device_names)
    except Exception as exc:  # DaqNotFoundError without the driver, others on odd setups
        return False, f"NI-DAQmx driver not available: {type(exc).__name__}: {exc}"
    if device not in names:
        return False, f"no NI device {device!r} (found {names or 'none'})"
    return True, f"NI device {device} present"


class NidaqmxBackend(BackendBase):
    """Continuous acquisition from a PCI-4472 through ``nidaqmx``.

    Parameters
    ----------
    settings
        Device, rate, block length, buffer length, enabled lines, channels.
    task_factory
        Creates the task (default ``nidaqmx.Task``).
    reader_factory
        Builds the stream reader from ``task.in_stream`` (default
        ``nidaqmx.stream_readers.AnalogMultiChannelReader``).
    clock
        Monotonic seconds (default ``time.monotonic``), used to estimate the
        restart dead time after an overflow.
    """

    can_wait = False  # the card's clock runs on: never hold the reader back

    source = "nidaqmx"

    def __init__(
        self,
        settings: AppSettings,
        *,
        task_factory: Callable[[], Any] | None = None,
        reader_factory: Callable[[Any], Any] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self._settings = settings.copy()
        self._channels = self._settings.channel_infos()
        self._requested = float(self._settings.daq.rate_hz)
        self._rate = math.nan
        self._task_factory = task_factory
        self._reader_factory = reader_factory
        self._clock = clock
        self._task: Any = None
        self._reader: Any = None
        self._running = False
        self._pending_gaps: list[tuple[int, str]] = []
        self.device = f"NI PCI-4472 {self._settings.daq.device}"
        self.description = self.device
        self.buffer_samples = 0
        self.n_overflows = 0

    # ------------------------------------------------------------------ setup
    def open(self) -> None:
        try:
            import nidaqmx
            from nidaqmx.constants import AcquisitionType, Coupling, VoltageUnits
            from nidaqmx.stream_readers import AnalogMultiChannelReader
        except ImportError as exc:  # pragma: no cover - nidaqmx is a dependency
            raise BackendError(f"the nidaqmx package is not installed: {exc}") from exc
        self._errors = nidaqmx.errors
        task_factory = self._task_factory or nidaqmx.Task
        reader_factory = self._reader_factory or AnalogMultiChannelReader
        d = self._settings.daq
        try:
            self._task = task_factory()
            for ch in self._channels:
                chan = self._task.ai_channels.add_ai_voltage_chan(
                    ch.physical_channel,
                    name_to_assign_to_channel=ch.name,
                    min_val=-PCI4472_RANGE_V,
                    max_val=PCI4472_RANGE_V,
                    units=VoltageUnits.VOLTS,
                )
                chan.ai_coupling = Coupling.DC
            # Continuous mode: samps_per_chan sizes the input buffer.
            want_buffer = max(round(d.buffer_s * self._requested),
                              4 * self._block_for(self._requested))
            self._task.timing.cfg_samp_clk_timing(
                self._requested,
                sample_mode=AcquisitionType.CONTINUOUS,
                samps_per_chan=want_buffer,
            )
            self._rate = float(self._task.timing.samp_clk_rate)  # the coerced, actual rate
            self._task.in_stream.input_buf_size = max(want_buffer, round(d.buffer_s * self._rate))
            self.buffer_samples = int(self._task.in_stream.input_buf_size)
            self._block = self._block_for(self._rate)
            # Preallocated: room for catching up by up to 4 blocks in one read.
            self._flat = np.zeros(len(self._channels) * 4 * self._block, dtype=np.float64)
            self._reader = reader_factory(self._task.in_stream)
            self._start_task()
        except self._errors.DaqNotFoundError as exc:
            self.close()
            raise BackendError(NO_DRIVER_MESSAGE) from exc
        except self._errors.DaqError as exc:
            self.close()
            raise BackendError(
                f"NI-DAQmx could not start {self.device} "
                f"(error {exc.error_code}): {exc}"
            ) from exc
        except Exception:
            self.close()
            raise
        if abs(self._rate - self._requested) > 1e-6 * self._requested:
            log.info("%s: requested %.6f Hz, board makes %.6f Hz", self.device,
                     self._requested, self._rate)

    def _block_for(self, rate: float) -> int:
        return self._settings.daq.block_samples(rate)

    def _start_task(self) -> None:
        self._task.start()
        self._t_start = self._clock()
        self._read_since_start = 0
        self._running = True

    # ------------------------------------------------------------------- read
    def read(self) -> Block | None:
        if self._task is None or self._reader is None:
            raise BackendError(f"{self.device}: read() before open()")
        errors = self._errors
        for _attempt in range(3):
            try:
                return self._read_once()
            except errors.DaqError as exc:
                if exc.error_code not in OVERFLOW_ERROR_CODES:
                    raise BackendError(
                        f"{self.device}: NI-DAQmx error {exc.error_code}: {exc}"
                    ) from exc
                self._recover_from_overflow(exc)
        raise BackendError(f"{self.device}: overflow again right after restarting the task")

    def _read_once(self) -> Block:
        """One read of a block (more when catching up); DaqError propagates."""
        backlog = int(self._task.in_stream.avail_samp_per_chan)
        if backlog > self.buffer_samples // 2:
            log.warning("%s: falling behind, %d samples (%.2f s) waiting in the driver buffer",
                        self.device, backlog, backlog / self._rate)
        # Read one block, or more (up to 4) to catch up with a backlog.
        n = min(4 * self._block, max(self._block, backlog - backlog % self._block))
        data = self._flat[: len(self._channels) * n].reshape(len(self._channels), n)
        timeout = max(1.0, 4 * self._block / self._rate)
        got = self._reader.read_many_sample(
            data, number_of_samples_per_channel=n, timeout=timeout
        )
        if got != n:
            raise BackendError(f"{self.device}: read {got} of {n} samples")
        self._read_since_start += n
        acquired = int(self._task.in_stream.total_samp_per_chan_acquired)
        if acquired < self._read_since_start:
            raise BackendError(
                f"{self.device}: driver counts {acquired} samples acquired, "
                f"{self._read_since_start} read"
            )
        gaps = tuple(self._pending_gaps)
        self._pending_gaps.clear()
        return Block(data, gaps)

    def _recover_from_overflow(self, exc: Any) -> None:
        """Count what was lost (driver counters + restart), restart the task."""
        self.n_overflows += 1
        try:
            acquired = int(self._task.in_stream.total_samp_per_chan_acquired)
        except self._errors.DaqError:
            acquired = -1
        lost = acquired - self._read_since_start if acquired >= 0 else -1
        t_last_sample = self._t_start + (acquired / self._rate if acquired >= 0 else math.nan)
        log.warning(
            "%s: buffer overflow (NI-DAQmx error %d): %s samples lost; restarting the task",
            self.device, exc.error_code, lost if lost >= 0 else "an unknown number of",
        )
        self._task.stop()
        self._running = False
        self._start_task()
        dead = (self._t_start - t_last_sample) * self._rate
        # Recording gap reasons hold 64 characters: keep them short and plain.
        self._pending_gaps.append((lost, f"overflow {exc.error_code}: not read (driver counters)"))
        if math.isfinite(dead):
            dead_n = max(0, round(dead))
            self._pending_gaps.append((dead_n, "task restart: clock stopped (PC clock estimate)"))
        else:
            self._pending_gaps.append((-1, "task restart: duration unknown"))

    # ------------------------------------------------------------------ close
    def close(self) -> None:
        task, self._task = self._task, None
        self._reader = None
        if task is None:
            return
        try:
            if self._running:
                task.stop()
        except Exception as exc:  # close anyway; report the reason
            log.warning("%s: stopping the task failed: %s", self.device, exc)
        finally:
            self._running = False
            task.close()
