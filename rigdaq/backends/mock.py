"""Mock backend: the simulated rig of :mod:`hardware_mock` through the same engine.

``hardware_mock`` is imported when the backend opens, never at import time
(the layering rule: production code does not depend on the simulator).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

from rigdaq.backends.protocol import BackendBase, BackendError, Block, Pacer
from rigdaq.settings import AI_LINES, AppSettings, pci4472_coerced_rate

__all__ = ["MockBackend"]


class MockBackend(BackendBase):
    """Blocks of :class:`hardware_mock.SimulatedRig` at real time or faster.

    Parameters
    ----------
    settings
        Rate, block length, enabled lines and channel settings (the same the
        NI backend would use; the rig runs at the rate the PCI-4472 would make).
    scenario
        Scenario name (``hardware_mock.SCENARIOS``) or a ``Scenario`` object.
    speed
        1.0 = real time; ``math.inf`` = as fast as possible.
    duration_s
        Stop after this much signal (default: the scenario's length).
    seed
        Noise seed of the rig.
    rig
        An already built rig (its rate must match); for tests and benchmarks.
    channels_from
        ``"rig"`` (default): the recorded channel gains, inversion and DC
        offsets are the simulated rig's own (its "calibration", so displayed
        and recorded displacements match the simulation's truth); names and
        lines come from the settings.  ``"settings"``: the operator's channel
        settings, as with the NI card.
    clock, sleep
        Time source for pacing (tests).
    """

    can_wait = True  # simulated/recorded data: pausing only slows the run

    source = "mock"
    device = "Simulated rig"

    def __init__(
        self,
        settings: AppSettings,
        *,
        scenario: Any = "coastdown",
        speed: float = 1.0,
        duration_s: float | None = None,
        seed: int = 0,
        rig: Any = None,
        channels_from: str = "rig",
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if channels_from not in ("rig", "settings"):
            raise ValueError(f"channels_from must be 'rig' or 'settings', got {channels_from!r}")
        self._settings = settings.copy()
        self._channels = self._settings.channel_infos()
        self._channels_from = channels_from
        self._requested = float(self._settings.daq.rate_hz)
        self._rate = pci4472_coerced_rate(self._requested)
        self._scenario = scenario
        self._speed = float(speed)
        self._duration_s = duration_s
        self._seed = int(seed)
        self._rig = rig
        self._clock = clock
        self._sleep = sleep
        self._pos = 0
        self._stop: int | None = None
        self._pacer: Pacer | None = None
        self._rows = [AI_LINES.index(ln) for ln in self._settings.daq.channels]
        name = scenario if isinstance(scenario, str) else getattr(scenario, "name", "custom")
        self.description = f"Simulated rig ({name})"
        if not math.isinf(self._speed) and self._speed != 1.0:
            self.description += f", {self._speed:g}× real time"

    @property
    def rig(self) -> Any:
        """The simulated rig (ground truth for tests), after :meth:`open`."""
        return self._rig

    @property
    def position(self) -> int:
        """Rig sample index of the next sample to be read."""
        return self._pos

    def open(self) -> None:
        if self._rig is None:
            try:
                from hardware_mock import SimulatedRig
            except ImportError as exc:  # pragma: no cover - hardware_mock ships with rigdaq
                raise BackendError(f"the simulated rig is not available: {exc}") from exc
            try:
                self._rig = SimulatedRig(
                    self._scenario,
                    sample_rate_hz=self._rate,
                    spare_channels=max(0, max(self._rows) - 4),
                    seed=self._seed,
                )
            except (KeyError, ValueError) as exc:
                raise BackendError(f"mock backend: {exc}") from exc
        rig_fs = float(self._rig.sample_rate_hz)
        if abs(rig_fs - self._rate) > 1e-9 * self._rate:
            raise BackendError(
                f"mock backend: rig runs at {rig_fs} Hz, settings ask {self._rate} Hz"
            )
        if max(self._rows) >= self._rig.n_channels:
            raise BackendError(
                f"mock backend: line ai{max(self._rows)} enabled but the rig has "
                f"{self._rig.n_channels} channels"
            )
        if self._channels_from == "rig":
            rig_ch = tuple(self._rig.channels)
            self._channels = tuple(
                rig_ch[row].with_(name=ch.name, physical_channel=ch.physical_channel)
                if row < len(rig_ch) and rig_ch[row].role == ch.role
                else ch
                for row, ch in zip(self._rows, self._channels, strict=True)
            )
        dur = self._rig.duration_s if self._duration_s is None else self._duration_s
        self._stop = round(dur * self._rate)
        self._block = self._settings.daq.block_samples(self._rate)
        self._pos = 0
        self._pacer = Pacer(self._rate, self._speed, clock=self._clock, sleep=self._sleep)

    def read(self) -> Block | None:
        if self._pacer is None or self._stop is None:
            raise BackendError("mock backend: read() before open()")
        n = min(self._block, self._stop - self._pos)
        if n <= 0:
            return None
        self._pacer.wait_until(self._pos + n)
        data = self._rig.read(self._pos, n)
        if len(self._rows) != data.shape[0] or self._rows != list(range(data.shape[0])):
            data = data[self._rows]
        self._pos += n
        return Block(data)

    def close(self) -> None:
        self._pacer = None
