"""A process that draws the figures while this one goes on: started before the analysis.

Drawing a processed recording's figures needs matplotlib and the figure
modules (about half a second to import) and takes one to two seconds of
drawing, which :func:`postproc.figures.write_figures` splits between two
processes.  A :class:`FigureServer` is forked when a run starts, before this
process has imported matplotlib: it imports the figure modules and warms
them up (fonts, the Agg renderer) on the second core while this process
opens and analyses the recording.  When a result is ready,
:meth:`FigureServer.draw` hands it over (pickled through a pipe) and the
server draws the figures with ``workers`` processes (itself and forked
children) while this process writes the tables; :meth:`FigureServer.wait`
returns the files.  This process never imports matplotlib.

The server is a plain child process: it ignores Ctrl-C (the parent stops
the run and the server with it), ends at once on SIGTERM (stopping its
drawing children first),
and ends by itself when the parent's end of the pipe closes, so it cannot
outlive the run.  Where ``fork`` is unavailable (or inside a daemon worker
process) :meth:`FigureServer.start` returns ``None`` and the caller draws
in-process.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from postproc.cluster import can_fork

if TYPE_CHECKING:
    from postproc.results import ProcessResult

__all__ = ["FigureServer"]

_STOPS = {signal.SIGINT, signal.SIGTERM}

_POLL_S = 0.2
"""How often :meth:`FigureServer.wait` checks that the server is still alive."""


class FigureServer:
    """A forked process drawing :func:`postproc.figures.write_figures` for this one.

    Use :meth:`start`; one :meth:`draw` at a time, each followed by
    :meth:`wait`; :meth:`close` when the run ends (also a context manager).
    The server also ends by itself when this process's end of the pipe closes.
    """

    def __init__(self, proc: Any, conn: Any) -> None:
        self._proc = proc
        self._conn = conn
        self._pending = False

    @classmethod
    def start(cls) -> FigureServer | None:
        """Fork the server (it imports and warms up in the background); ``None`` if impossible."""
        if not can_fork():
            return None
        ctx = multiprocessing.get_context("fork")
        here, there = ctx.Pipe(duplex=True)
        proc = ctx.Process(target=_serve, args=(there, here), name="postproc-figures")
        # the child is born with the stop signals blocked and unblocks them once its
        # own handlers are in place: a stop at any moment ends it cleanly
        previous = signal.pthread_sigmask(signal.SIG_BLOCK, _STOPS)
        try:
            proc.start()
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, previous)
        there.close()
        return cls(proc, here)

    @property
    def alive(self) -> bool:
        """Whether the server process is running (and can take a :meth:`draw`)."""
        return self._proc.is_alive()

    def draw(self, result: ProcessResult, out_dir: str | Path, *, workers: int = 2,
             text: str | None = None) -> None:
        """Start drawing the figures of ``result`` into ``out_dir`` (returns at once).

        ``workers`` and ``text`` as in :func:`postproc.figures.write_figures`.

        Raises
        ------
        RuntimeError
            If a draw is still pending or the server has ended.
        """
        if self._pending:
            raise RuntimeError("a figure job is still pending: call wait() first")
        try:
            self._conn.send((result, str(out_dir), int(workers), text))
        except (OSError, EOFError) as err:
            raise RuntimeError(f"the figure process has ended ({err})") from None
        self._pending = True

    def wait(self) -> list[Path]:
        """The files of the pending :meth:`draw`, once drawn.

        Raises
        ------
        RuntimeError
            If the drawing raised (its message) or the server died.
        """
        if not self._pending:
            raise RuntimeError("no figure job is pending")
        # an interrupt while waiting leaves the job pending, so close() stops the server
        while not self._conn.poll(_POLL_S):
            if not self._proc.is_alive() and not self._conn.poll(0):
                self._pending = False
                raise RuntimeError(f"the figure process died (exit code {self._proc.exitcode})")
        try:
            status, payload = self._conn.recv()
        except (EOFError, OSError):
            self._pending = False
            raise RuntimeError(f"the figure process died (exit code {self._proc.exitcode})") from None
        self._pending = False
        if status != "ok":
            raise RuntimeError(f"drawing the figures failed: {payload}")
        return [Path(p) for p in payload]

    def close(self) -> None:
        """End the server (at once: idle, it holds nothing; drawing, the run was interrupted)."""
        if self._proc.is_alive():
            self._proc.terminate()
        self._conn.close()
        self._proc.join(timeout=5.0)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join()

    def __enter__(self) -> FigureServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _stop(signum: int, frame: object) -> None:
    # SIGTERM from the parent (an interrupted run): stop the drawing children and
    # end at once.  Not an exception: one raised inside a garbage-collector or
    # weakref callback would be swallowed and the drawing would go on.
    for child in multiprocessing.active_children():
        child.terminate()
    os._exit(128 + signum)


def _serve(conn: Any, parent_end: Any) -> None:
    """The server's loop: warm up, then draw each job received until EOF (or SIGTERM)."""
    parent_end.close()   # only the parent holds it: EOF here when the parent ends
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _stop)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _STOPS)
    sys.unraisablehook = sys.__unraisablehook__
    from postproc import figures

    figures.warm_up()
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            return
        result, out_dir, workers, text = job
        try:
            files = figures.write_figures(result, out_dir, workers=workers, text=text)
            reply: tuple[str, Any] = ("ok", [str(p) for p in files])
        except Exception as err:  # noqa: BLE001 - reported to the parent, which names the input
            reply = ("error", f"{type(err).__name__}: {err}")
        try:
            conn.send(reply)
        except (OSError, EOFError):
            return
