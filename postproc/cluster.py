"""The one way every command reaches a Dask ``distributed`` cluster (``--scheduler``).

``postproc process``, ``rigsim sweep`` (and the linear analyses and the
identification, which run on the sweep's machinery) all connect through
:func:`connect`, so an unreachable scheduler gives the same one-line message
everywhere.  ``distributed`` is imported only when a scheduler is asked for.
"""

from __future__ import annotations

from typing import Any

__all__ = ["SchedulerUnreachable", "connect"]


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
