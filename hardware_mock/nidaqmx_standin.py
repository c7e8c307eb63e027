"""A stand-in PCI-4472 behind autospec'd ``nidaqmx`` objects, for tests without hardware.

Everything the program touches is built with :func:`unittest.mock.create_autospec`
from the *installed* ``nidaqmx`` classes with ``spec_set=True`` — ``Task``, its
``ai_channels`` (``AIChannelCollection``) and the channels it returns
(``AIChannel``), ``timing`` (``Timing``), ``in_stream`` (``InStream``) and
``AnalogMultiChannelReader`` — so a call with a wrong name or signature fails
exactly as it would against the real package.  Behind them sits a small model
of the board:

* the sample clock runs on an injected clock (:class:`VirtualClock` for fast,
  deterministic tests; :class:`RealClock` for real-time runs) at the rate the
  PCI-4472 would make (delta-sigma DDS steps, next higher step);
* samples come from a data source with ``read(start, n)`` (normally
  :class:`hardware_mock.SimulatedRig`), so the truth for every acquired sample
  is known: :attr:`StandinBoard.segments` maps the program's read positions to
  source indices;
* a finite input buffer: if the program does not read for longer than the
  buffer holds, the board stops and the next read raises
  ``DaqReadError(-200279)``; :meth:`StandinBoard.inject_stall` forces that
  mid-run.  ``total_samp_per_chan_acquired`` and ``avail_samp_per_chan``
  behave like the driver's counters.

This module imports ``nidaqmx`` (a declared dependency) but needs no NI driver.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any
from unittest import mock

import numpy as np

__all__ = ["RealClock", "Segment", "StandinBoard", "VirtualClock", "pci4472_rate"]


def pci4472_rate(rate_hz: float) -> float:
    """Rate a PCI-4472 makes: DDS steps of 102.4 kHz/2**29 (> 51.2 kS/s) or 51.2 kHz/2**29."""
    step = (102_400.0 if rate_hz > 51_200.0 else 51_200.0) / 2**29
    return math.ceil(rate_hz / step - 1e-9) * step


class VirtualClock:
    """Time that advances only when someone sleeps (deterministic tests)."""

    def __init__(self, t0: float = 1000.0) -> None:
        self.t = float(t0)

    def now(self) -> float:
        return self.t

    def sleep(self, dt: float) -> None:
        if dt > 0:
            self.t += dt


class RealClock:
    """``time.monotonic`` / ``time.sleep``."""

    @staticmethod
    def now() -> float:
        return time.monotonic()

    @staticmethod
    def sleep(dt: float) -> None:
        if dt > 0:
            time.sleep(dt)


@dataclass(frozen=True)
class Segment:
    """Read samples ``[first, ...)`` come from source index ``source_start`` on."""

    first: int
    source_start: int


@dataclass
class _Overflow:
    read_index: int          # program read position (cumulative) when it happened
    lost_counted: int        # acquired but never read (what the counters show)
    dead_samples: int        # sample periods while the clock was stopped


@dataclass
class StandinBoard:
    """Model PCI-4472 + autospec'd ``nidaqmx`` objects wired to it.

    Parameters
    ----------
    source
        Object with ``read(start, n) -> ndarray (n_channels, n)`` and
        ``n_channels`` (a :class:`hardware_mock.SimulatedRig`).
    clock
        :class:`VirtualClock` (default) or :class:`RealClock`.
    restart_latency_s
        Time ``task.start()`` takes (the clock is stopped meanwhile after an
        overflow, so it adds to the dead time).
    """

    source: Any
    clock: Any = field(default_factory=VirtualClock)
    restart_latency_s: float = 0.05
    tasks: list[Any] = field(default_factory=list)
    segments: list[Segment] = field(default_factory=list)
    overflows: list[_Overflow] = field(default_factory=list)
    channel_calls: list[dict[str, Any]] = field(default_factory=list)
    timing_calls: list[dict[str, Any]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.rate = math.nan
        self.buffer = 0
        self.running = False
        self.closed = False
        self.n_reads = 0
        self._stalls: dict[int, float] = {}
        self._errors_at: dict[int, int] = {}
        self.channels: list[Any] = []  # the AIChannel stand-ins, in creation order
        self._t_start = 0.0
        self._read = 0          # samples read since the task (re)started
        self._total_read = 0    # samples read over the whole run
        self._base = 0          # source index of the first sample since (re)start
        self._frozen: int | None = None
        self._t_overflow = 0.0
        self._next_source = 0   # source index where the next start begins
        self.n_lines = 0
        self.rows: list[int] = []

    # ------------------------------------------------------------ injection
    def inject_error(self, at_read: int, error_code: int) -> None:
        """The ``at_read``-th read call raises ``DaqError(error_code)`` (e.g. a device removal)."""
        self._errors_at[int(at_read)] = int(error_code)

    def inject_stall(self, at_read: int, stall_s: float) -> None:
        """Before the ``at_read``-th read call (1-based), the program 'stalls' ``stall_s``."""
        self._stalls[int(at_read)] = float(stall_s)

    # ------------------------------------------------------------ the model
    def _acquired(self) -> int:
        if not self.running:
            return self._frozen if self._frozen is not None else 0
        if self._frozen is not None:
            return self._frozen
        n = math.floor((self.clock.now() - self._t_start) * self.rate + 1e-6)
        if n - self._read > self.buffer:
            # Buffer full: the board stops at the sample that did not fit.
            self._frozen = self._read + self.buffer
            self._t_overflow = self._t_start + self._frozen / self.rate
            return self._frozen
        return n

    def _start(self) -> None:
        from nidaqmx.errors import DaqError

        if self.closed:
            raise DaqError("task was closed", -200088)
        if not math.isfinite(self.rate):
            raise DaqError("sample clock timing not configured", -200077)
        if self._frozen is not None:  # restart after an overflow
            self.clock.sleep(self.restart_latency_s)
            dead = round((self.clock.now() - self._t_overflow) * self.rate)
            lost = self._frozen - self._read
            self.overflows.append(_Overflow(self._total_read, lost, dead))
            self._next_source = self._base + self._frozen + dead
        self._frozen = None
        self._base = self._next_source
        self._read = 0
        self._t_start = self.clock.now()
        self.segments.append(Segment(self._total_read, self._base))
        self.running = True

    def _stop(self) -> None:
        if self.running and self._frozen is None:
            self._frozen = self._acquired()
            self._t_overflow = self._t_start + self._frozen / self.rate
            self._next_source = self._base + self._frozen
            self._frozen_by_stop = True
        self.running = False
        if getattr(self, "_frozen_by_stop", False):
            # A plain stop is not an overflow: the next start continues later in the source.
            self._frozen = None
            self._frozen_by_stop = False

    def _read_into(self, data: np.ndarray, n: int, timeout: float) -> int:
        from nidaqmx.errors import DaqError, DaqReadError

        self.n_reads += 1
        if self.n_reads in self._stalls:
            self.clock.sleep(self._stalls[self.n_reads])
        if self.n_reads in self._errors_at:
            raise DaqError("injected error", self._errors_at[self.n_reads])
        if n < 0:
            raise DaqError("reading all available samples is not modelled", -200011)
        if data.shape != (self.n_lines, n) or data.dtype != np.float64:
            raise DaqError(
                f"read array has shape {data.shape} dtype {data.dtype}, "
                f"expected ({self.n_lines}, {n}) float64",
                -200229,
            )
        if not data.flags.c_contiguous:
            raise DaqError("read array must be C-contiguous", -200229)
        if not self.running:
            raise DaqError("task is not running", -200983)
        acq = self._acquired()
        if self._frozen is not None:
            raise DaqReadError(
                "Attempted to read samples that are no longer available. The requested "
                "sample was previously available, but has since been overwritten.",
                -200279,
                0,
            )
        need = self._read + n - acq
        if need > 0:
            wait = need / self.rate
            if wait > timeout:
                self.clock.sleep(timeout)
                raise DaqError("Some or all of the samples requested have not yet been acquired.",
                               -200284)
            self.clock.sleep(wait + 1e-9)
        src = self._base + self._read
        data[...] = self.source.read(src, n)[self.rows]
        self._read += n
        self._total_read += n
        return n

    # --------------------------------------------------- autospec'd objects
    def task_factory(self, new_task_name: str = "") -> Any:
        """Replacement for ``nidaqmx.Task(...)``: an autospec'd ``Task`` on this board."""
        import nidaqmx
        from nidaqmx.task import InStream, Timing
        from nidaqmx.task.channels import AIChannel
        from nidaqmx.task.collections import AIChannelCollection

        board = self
        task = mock.create_autospec(nidaqmx.Task, instance=True, spec_set=True)
        task.name = new_task_name or f"standin{len(self.tasks)}"

        chans = mock.create_autospec(AIChannelCollection, instance=True, spec_set=True)

        def add_ai_voltage_chan(physical_channel, name_to_assign_to_channel="", **kw):
            board.channel_calls.append(
                {"physical_channel": physical_channel, "name": name_to_assign_to_channel, **kw}
            )
            board.n_lines += 1
            # Source row = the line number ("Dev1/ai7" -> row 7), as wired on the rig.
            board.rows.append(int(str(physical_channel).rsplit("ai", 1)[-1]))
            chan = mock.create_autospec(AIChannel, instance=True, spec_set=True)
            board.channels.append(chan)
            return chan

        chans.add_ai_voltage_chan.side_effect = add_ai_voltage_chan
        task.ai_channels = chans

        timing = mock.create_autospec(Timing, instance=True, spec_set=True)

        def cfg_samp_clk_timing(rate, source="", active_edge=None, sample_mode=None,
                                samps_per_chan=1000):
            board.timing_calls.append(
                {"rate": rate, "sample_mode": sample_mode, "samps_per_chan": samps_per_chan}
            )
            board.rate = pci4472_rate(float(rate))
            board.buffer = max(board.buffer, int(samps_per_chan))

        timing.cfg_samp_clk_timing.side_effect = cfg_samp_clk_timing
        type(timing).samp_clk_rate = mock.PropertyMock(side_effect=lambda *a: board.rate)
        task.timing = timing

        stream = mock.create_autospec(InStream, instance=True, spec_set=True)

        def buf_size(*value):
            if value:
                board.buffer = int(value[0])
                return None
            return board.buffer

        type(stream).input_buf_size = mock.PropertyMock(side_effect=buf_size)
        type(stream).avail_samp_per_chan = mock.PropertyMock(
            side_effect=lambda *a: min(board._acquired() - board._read, board.buffer)
        )
        type(stream).total_samp_per_chan_acquired = mock.PropertyMock(
            side_effect=lambda *a: board._acquired()
        )
        task.in_stream = stream
        task.start.side_effect = lambda: board._start()
        task.stop.side_effect = lambda: board._stop()

        def close():
            board.running = False
            board.closed = True

        task.close.side_effect = close
        self.tasks.append(task)
        return task

    def reader_factory(self, task_in_stream: Any) -> Any:
        """Replacement for ``AnalogMultiChannelReader(task.in_stream)``."""
        from nidaqmx.stream_readers import AnalogMultiChannelReader

        if not self.tasks or task_in_stream is not self.tasks[-1].in_stream:
            raise AssertionError("the reader must be built from the task's in_stream")
        reader = mock.create_autospec(AnalogMultiChannelReader, instance=True, spec_set=True)

        def read_many_sample(data, number_of_samples_per_channel=-1, timeout=10.0):
            return self._read_into(data, number_of_samples_per_channel, timeout)

        reader.read_many_sample.side_effect = read_many_sample
        return reader

    # ------------------------------------------------------------ the truth
    def source_index(self, read_index: int | np.ndarray) -> np.ndarray:
        """Source index of the program's ``read_index``-th sample (cumulative over restarts)."""
        idx = np.asarray(read_index)
        firsts = np.array([s.first for s in self.segments])
        k = np.searchsorted(firsts, idx, side="right") - 1
        return np.array([s.source_start for s in self.segments])[k] + (idx - firsts[k])
