"""Where work runs: the one way every command reaches a Dask cluster, and local processes.

``postproc process``, ``rigsim sweep`` (and the linear analyses and the
identification, which run on the sweep's machinery) all connect through
:func:`connect`, so an unreachable scheduler gives the same one-line message
everywhere.  ``distributed`` is imported only when a scheduler is asked for.
:func:`can_fork` and :func:`default_workers` say what this machine and
process allow locally.
"""

from __future__ import annotations

import multiprocessing
import os
from typing import Any

__all__ = ["SchedulerUnreachable", "can_fork", "connect", "default_workers"]


def can_fork() -> bool:
    """Whether this process may fork children (POSIX ``fork``, and not a daemon worker)."""
    return ("fork" in multiprocessing.get_all_start_methods()
            and not multiprocessing.current_process().daemon)


def default_workers() -> int:
    """Processes for one input's figures: 2 when this process may use 2 cores or more."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cores = os.cpu_count() or 1
    return min(2, cores)


class SchedulerUnreachable(ValueError, ConnectionError):
    """No Dask scheduler answered at the address given (a user's input error)."""


def connect(address: str, timeout_s: float = 10.0) -> Any:
    """A ``distributed.Client`` on the scheduler at ``address`` (not the default client).

    Parameters
    ----------
    address
        Scheduler address, e.g. ``tcp://10.0.0.5:8786``.
    timeout_s
        How long to keep trying to reach it.

    Raises
    ------
    SchedulerUnreachable
        When no scheduler answers within ``timeout_s``; the message names the
        address and says how to start a scheduler and its workers.
    """
    from distributed import Client

    try:
        return Client(address, timeout=f"{timeout_s}s", set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise SchedulerUnreachable(
            f"--scheduler {address}: cannot reach the Dask scheduler ({exc}); start one with "
            "`dask scheduler` and workers with `dask worker ADDRESS`, or omit --scheduler"
        ) from None
