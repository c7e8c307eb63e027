"""The one hardware seam: what the engine needs from a source of samples.

Every producer (NI card, simulated rig, replayed file) is a :class:`Backend`.
The engine's reader thread calls :meth:`Backend.open` once, then
:meth:`Backend.read` in a loop, and :meth:`Backend.close` always — also after
an exception — exactly like a procedure with a shutdown that always runs.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from postproc.model import ChannelInfo

__all__ = ["Backend", "BackendError", "Block", "Pacer"]


class BackendError(RuntimeError):
    """A backend cannot start or continue (message says what and how to fix it)."""


@dataclass(frozen=True)
class Block:
    """One read: samples plus what was lost just before them.

    Attributes
    ----------
    data
        ``(n_channels, n)`` raw samples in channel order.  May be a view of the
        backend's preallocated buffer: valid only until the next ``read``.
    gaps
        ``(lost_samples, reason)`` pairs for sample periods missing between
        the previous block and this one (overflow, task restart); ``-1`` =
        count unknown.
    """

    data: np.ndarray
    gaps: tuple[tuple[int, str], ...] = ()

    @property
    def n_samples(self) -> int:
        """Samples per channel."""
        return int(self.data.shape[1])


@runtime_checkable
class Backend(Protocol):
    """A source of synchronously sampled blocks.

    Attributes
    ----------
    source
        Recording ``source`` tag: ``"nidaqmx"``, ``"mock"`` or ``"replay"``.
    description
        Shown plainly to the operator: ``"NI PCI-4472 Dev1"``,
        ``"Simulated rig (coastdown)"``, ``"Replay: run_0001.h5"``.
    device
        Recording ``device`` attribute.
    channels
        The acquired channels, in the order of the rows of each block.
    sample_rate_hz
        The *actual* rate (valid after :meth:`open`; read back from the driver
        for the NI card).
    requested_rate_hz
        What was asked for.
    """

    source: str
    description: str
    device: str
    #: True for sources not tied to a wall clock (mock, replay): the engine may
    #: hold the reader back until the recorder has caught up, so a run faster
    #: than real time never outruns the file. False for the NI card, whose
    #: samples keep coming whatever the engine does.
    can_wait: bool

    @property
    def channels(self) -> tuple[ChannelInfo, ...]: ...

    @property
    def sample_rate_hz(self) -> float: ...

    @property
    def requested_rate_hz(self) -> float: ...

    def open(self) -> None:
        """Configure and start acquiring (raises :class:`BackendError`)."""

    def read(self) -> Block | None:
        """Next block (blocks until it is available); ``None`` at the end of the data."""

    def close(self) -> None:
        """Stop and release everything; idempotent, safe after a failed ``open``."""


class BackendBase:
    """The :class:`Backend` properties every implementation stores the same way.

    Subclasses set ``_channels``, ``_rate`` (actual) and ``_requested``.
    """

    _channels: tuple[ChannelInfo, ...]
    _rate: float
    _requested: float

    @property
    def channels(self) -> tuple[ChannelInfo, ...]:
        """The acquired channels, in block row order."""
        return self._channels

    @property
    def sample_rate_hz(self) -> float:
        """The actual (coerced) sample rate."""
        return self._rate

    @property
    def requested_rate_hz(self) -> float:
        """The rate that was asked for."""
        return self._requested


class Pacer:
    """Sleep so samples come out at ``speed`` × real time (``speed = inf``: no sleep).

    Parameters
    ----------
    sample_rate_hz
        Rate of the stream.
    speed
        1.0 = real time, 2.0 = twice as fast, ``math.inf`` = as fast as possible.
    clock, sleep
        Injected time source (tests).
    """

    def __init__(
        self,
        sample_rate_hz: float,
        speed: float = 1.0,
        *,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if not speed > 0:
            raise ValueError(
                f"speed must be > 0 (1 = real time, inf = as fast as possible), got {speed}"
            )
        self.rate = float(sample_rate_hz) * float(speed)
        self._clock = clock
        self._sleep = sleep
        self._t0: float | None = None

    def wait_until(self, n_samples: int) -> None:
        """Return once ``n_samples`` samples would have been acquired since the first call."""
        if self.rate == float("inf"):
            return
        now = self._clock()
        if self._t0 is None:
            self._t0 = now
        due = self._t0 + n_samples / self.rate
        if due > now:
            self._sleep(due - now)
