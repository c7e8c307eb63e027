"""Probe-calibration voltage sources over the acquisition program's data.

Both satisfy :class:`calibration.session.VoltageSource` (``measure(n) ->
(mean_v, std_v, n)`` and ``describe()``), so the calibration wizard can take
its DAQ-method voltages from the rig without knowing about ``rigdaq``:

* :class:`BackendVoltageSource` — averages blocks of one channel read from a
  backend (the NI card through the amplifier), for ``rigcal`` on its own;
* :class:`EngineVoltageSource` — averages new samples of one channel from a
  running acquisition engine's ring buffer (calibrate while ``rigdaq``
  acquires).

The other direction, an accepted gain into the settings, is
:func:`rigdaq.settings.push_gain_to_settings`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from calibration.points import CalibrationInputError

if TYPE_CHECKING:  # pragma: no cover - typing only
    from rigdaq.backends import Backend
    from rigdaq.engine import AcquisitionEngine

__all__ = ["BackendVoltageSource", "EngineVoltageSource"]


class BackendVoltageSource:
    """Average one channel of a ``rigdaq`` backend (the DAQ method on the rig).

    Parameters
    ----------
    backend
        A :class:`rigdaq.backends.Backend`, opened on first use and closed by
        :meth:`close`.
    channel
        Channel name (``"FH"``) whose raw volts are averaged.
    """

    def __init__(self, backend: Backend, channel: str) -> None:
        self.backend = backend
        self.channel = channel
        self._opened = False
        self._row: int | None = None

    def describe(self) -> str:
        return f"{self.backend.description}, channel {self.channel}"

    def select_channel(self, channel: str) -> None:
        """Average ``channel`` from now on."""
        self.channel = channel
        self._row = None if not self._opened else self._row_of(channel)

    def _row_of(self, channel: str) -> int:
        names = [c.name for c in self.backend.channels]
        if channel not in names:
            raise CalibrationInputError(f"channel {channel!r} is not acquired; have {names}")
        return names.index(channel)

    def measure(self, n_samples: int) -> tuple[float, float, int]:
        if not self._opened:
            self.backend.open()
            self._opened = True
        if self._row is None:
            self._row = self._row_of(self.channel)
        chunks, have = [], 0
        while have < n_samples:
            block = self.backend.read()
            if block is None:
                break
            x = np.array(block.data[self._row], dtype=np.float64)
            chunks.append(x)
            have += x.size
        if not chunks:
            raise CalibrationInputError(f"{self.describe()}: no data")
        x = np.concatenate(chunks)[:n_samples]
        return float(x.mean()), float(x.std(ddof=1)) if x.size > 1 else 0.0, int(x.size)

    def close(self) -> None:
        if self._opened:
            self.backend.close()
            self._opened = False


class EngineVoltageSource:
    """Average one channel from a running ``rigdaq`` acquisition engine's ring buffer.

    Lets a probe be calibrated while ``rigdaq`` acquires: each measurement
    waits for ``n_samples`` *new* samples (taken after the call, so after the
    micrometer moved) and averages them.

    Parameters
    ----------
    engine
        A started :class:`rigdaq.engine.AcquisitionEngine`.
    channel
        Channel name averaged.
    timeout_s
        Longest wait for the samples.
    """

    def __init__(self, engine: AcquisitionEngine, channel: str, *, timeout_s: float = 5.0) -> None:
        self.engine = engine
        self.channel = channel
        self.timeout_s = float(timeout_s)

    def describe(self) -> str:
        return f"rigdaq engine ({self.engine.status().backend_description}), channel {self.channel}"

    def select_channel(self, channel: str) -> None:
        """Average ``channel`` from now on."""
        self.channel = channel

    def measure(self, n_samples: int) -> tuple[float, float, int]:
        names = [c.name for c in self.engine.channels]
        if self.channel not in names:
            raise CalibrationInputError(f"channel {self.channel!r} is not acquired; have {names}")
        ring = self.engine.ring
        start = ring.end
        if not ring.wait_for(start + n_samples, self.timeout_s) or ring.end < start + n_samples:
            raise CalibrationInputError(
                f"{self.describe()}: {n_samples} samples did not arrive within {self.timeout_s:g} s")
        x = np.asarray(ring.read(start, n_samples)[names.index(self.channel)], dtype=np.float64)
        return float(x.mean()), float(x.std(ddof=1)) if x.size > 1 else 0.0, int(x.size)
