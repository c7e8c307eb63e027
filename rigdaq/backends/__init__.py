"""Sources of samples behind one Protocol: NI card, simulated rig, replayed file.

:func:`open_backend` builds one by name; :func:`default_backend_name` picks
``"nidaqmx"`` when the NI driver and the configured device are present, else
``"mock"`` (the simulated rig running a coast-down).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from rigdaq.backends.mock import MockBackend
from rigdaq.backends.nidaq import NidaqmxBackend, ni_device_available
from rigdaq.backends.protocol import Backend, BackendError, Block, Pacer
from rigdaq.backends.replay import ReplayBackend
from rigdaq.settings import AppSettings

__all__ = [
    "BACKENDS",
    "Backend",
    "BackendError",
    "Block",
    "MockBackend",
    "NidaqmxBackend",
    "Pacer",
    "ReplayBackend",
    "default_backend_name",
    "ni_device_available",
    "open_backend",
]

BACKENDS = ("nidaqmx", "mock", "replay")


def default_backend_name(settings: AppSettings) -> tuple[str, str]:
    """``("nidaqmx", why)`` if the driver and device exist, else ``("mock", why)``."""
    ok, why = ni_device_available(settings.daq.device)
    return ("nidaqmx", why) if ok else ("mock", why)


def open_backend(
    name: str | None,
    settings: AppSettings,
    *,
    scenario: Any = "coastdown",
    replay: str | Path | None = None,
    fast: bool = False,
    speed: float | None = None,
    duration_s: float | None = None,
    seed: int = 0,
) -> Backend:
    """Build a backend by name (``None`` = :func:`default_backend_name`).

    Parameters
    ----------
    name
        ``"nidaqmx"``, ``"mock"``, ``"replay"`` or ``None``.
    settings
        Application settings.
    scenario
        Mock scenario name.
    replay
        Recording to replay (required for ``"replay"``).
    fast
        Mock / replay as fast as possible (``speed = inf``).
    speed
        Mock / replay speed factor (1 = real time); overrides ``fast``.
    duration_s
        Mock: length of signal to generate (default the scenario's length).
    seed
        Mock noise seed.
    """
    if name is None:
        name, _ = default_backend_name(settings)
    sp = speed if speed is not None else (math.inf if fast else 1.0)
    if name == "nidaqmx":
        return NidaqmxBackend(settings)
    if name == "mock":
        return MockBackend(settings, scenario=scenario, speed=sp, duration_s=duration_s, seed=seed)
    if name == "replay":
        if replay is None:
            raise ValueError("backend 'replay' needs a recording: give --replay FILE")
        return ReplayBackend(replay, block_s=settings.daq.block_s, speed=sp)
    raise ValueError(f"unknown backend {name!r}; choose one of {BACKENDS}")
