"""Garbage collection only in the GUI thread while the window lives.

Python's cyclic garbage collector runs in whichever thread happens to
allocate when a threshold is crossed. With Qt objects in a cycle that can be
the reader or recorder thread, and destroying a QObject there deadlocks
(shiboken waits for the GIL while the GUI thread waits for a Qt mutex) or
crashes. The same cure as pyqtgraph's ``GarbageCollector``: switch automatic
collection off and collect on a timer in the GUI thread; unlike it, the guard
switches collection back on when it stops.
"""

from __future__ import annotations

import gc

from PySide6 import QtCore


class GuiThreadCollector(QtCore.QObject):
    """Disable automatic GC and collect from a timer in the GUI thread.

    Parameters
    ----------
    interval_s
        Period of the check; a generation is collected when its count passes
        the interpreter's own threshold, so the cost is what automatic
        collection would have spent.
    parent
        Owner (the main window).
    """

    def __init__(self, interval_s: float = 0.5, parent: QtCore.QObject | None = None) -> None:
        super().__init__(parent)
        self._was_enabled = gc.isenabled()
        self._threshold = gc.get_threshold()
        self._timer = QtCore.QTimer(self)
        self._timer.setInterval(int(interval_s * 1000))
        self._timer.timeout.connect(self.check)
        gc.disable()
        self._timer.start()

    def check(self) -> None:
        """Collect the generations whose counts passed their thresholds."""
        t0, t1, t2 = self._threshold
        c0, c1, c2 = gc.get_count()
        if c0 > t0:
            gc.collect(0)
            if c1 > t1:
                gc.collect(1)
                if c2 > t2:
                    gc.collect(2)

    def stop(self) -> None:
        """Stop the timer, collect everything here, and restore automatic collection."""
        self._timer.stop()
        gc.collect()
        if self._was_enabled:
            gc.enable()
