"""The probe-calibration wizard (PySide6 ``QWizard`` + pyqtgraph).

Pages follow docs/calibration.md: probe / channel / method → shim → readings
(micrometer reading entered, voltage captured live from the DAQ or typed,
with a live plot of volts vs gap, the fitted line and the residuals) →
linear range (automatic or chosen) → verdict and comparison with the last
calibration → saved (and optionally pushed into the acquisition settings).

The wizard is a view over :class:`calibration.session.CalibrationSession`.
It is given every collaborator: the record store, a
:class:`~calibration.session.VoltageSource` (or ``None`` for multimeter
only), a :class:`~calibration.session.GainSink` that puts an accepted gain
into the acquisition settings (or ``None``), and optional hooks the
simulation uses to move its stage when the operator sets the shim or enters
a reading (on the real bench the operator turns the micrometer).  It does not
know whether the source is the DAQ or the simulated probe stage, nor which
program's settings the gain goes to: the commands compose it
(``rigcal`` in :mod:`calibration.cli`).
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from PySide6 import QtCore, QtWidgets

from calibration.fit import CalibrationResult
from calibration.gui.pages import (
    PointsPage,
    RangePage,
    ResultPage,
    SavedPage,
    SetupPage,
    ShimPage,
)
from calibration.points import DEFAULT_SHIM_MM, CalibrationInputError
from calibration.records import CalibrationRecord, CalibrationStore
from calibration.session import CalibrationSession, GainSink, VoltageSource
from postproc.model import rig_channels

__all__ = ["DEFAULT_CHANNELS", "CalibrationWizard", "run_wizard"]

DEFAULT_CHANNELS: tuple[str, ...] = tuple(
    c.name for c in rig_channels(spare=3) if c.role != "tach"
)
"""Channels a probe can be calibrated on: the rig map's probes and spares."""


class CalibrationWizard(QtWidgets.QWizard):
    """The calibration wizard.

    Parameters
    ----------
    store
        Where records are read (previous calibration) and saved.
    source
        DAQ voltage source (``measure(n) -> (mean, std, n)``), or ``None``:
        multimeter only.
    on_shim, on_reading, on_channel
        Optional hooks called with the shim thickness / each entered
        micrometer reading (the simulation moves its stage with them) / the
        chosen channel (a DAQ source averages that channel).
    meter
        Optional multimeter display: its value pre-fills the typed voltage
        after each reading is entered (the simulation's multimeter).
    pusher
        :class:`~calibration.session.GainSink`: ``(record, channel) -> message``
        that puts an accepted gain into the acquisition settings, or ``None``:
        the gain stays in the record (the verdict page says so).
    channels
        Channel names offered on the setup page (default: the probe and spare
        channels of the rig's channel map, :func:`postproc.model.rig_channels`).
    n_samples
        Default DAQ block size averaged per point.
    session
        Start from an existing session (probe id prefilled etc.).
    """

    def __init__(
        self,
        store: CalibrationStore,
        *,
        source: VoltageSource | None = None,
        on_shim: Callable[[float], None] | None = None,
        on_reading: Callable[[float], None] | None = None,
        on_channel: Callable[[str], None] | None = None,
        meter: Callable[[], float] | None = None,
        pusher: GainSink | None = None,
        channels: Sequence[str] | None = None,
        n_samples: int = 2000,
        session: CalibrationSession | None = None,
        parent: QtWidgets.QWidget | None = None,
    ) -> None:
        super().__init__(parent)
        self.store = store
        self.source = source
        self.on_shim = on_shim
        self.on_reading = on_reading
        self.on_channel = on_channel
        self.meter = meter
        self.pusher = pusher
        self.channels = tuple(channels) if channels is not None else DEFAULT_CHANNELS
        self.push_default = True
        self.n_samples = n_samples
        self.session = session or CalibrationSession(shim_mm=DEFAULT_SHIM_MM)
        self.saved_path: Path | None = None
        self.saved_record: CalibrationRecord | None = None
        self.push_report = ""
        try:
            self.known_probes = store.probes()
        except ValueError:
            self.known_probes = []
        self.setWindowTitle("rigcal — probe calibration")
        self.setWizardStyle(QtWidgets.QWizard.ClassicStyle)
        self.setOption(QtWidgets.QWizard.NoBackButtonOnLastPage, True)
        self.resize(1100, 720)
        self.setup_page = SetupPage(self)
        self.shim_page = ShimPage(self)
        self.points_page = PointsPage(self)
        self.range_page = RangePage(self)
        self.result_page = ResultPage(self)
        self.saved_page = SavedPage(self)
        for p in (self.setup_page, self.shim_page, self.points_page, self.range_page,
                  self.result_page, self.saved_page):
            self.addPage(p)

    def store_latest(self, probe_id: str) -> CalibrationRecord | None:
        if not probe_id:
            return None
        try:
            return self.store.latest_accepted(probe_id)
        except ValueError:
            return None

    def current_result(self) -> CalibrationResult | None:
        """Fit with the session's current range, or ``None`` if it cannot be made yet."""
        try:
            return self.session.result() if len(self.session.readings) >= 3 else None
        except CalibrationInputError:
            return None

    def done(self, result: int) -> None:  # noqa: D102 - stop the live timer on close
        self.points_page.timer.stop()
        super().done(result)


def run_wizard(store: CalibrationStore, *, close: Callable[[], None] | None = None,
               **collaborators: Any) -> int:
    """Show a :class:`CalibrationWizard` over ``store`` until it is closed.

    ``collaborators`` are the wizard's keyword arguments (source, hooks,
    pusher, channels…); ``close`` is called afterwards (e.g. to release the
    DAQ).  Returns 0 when the Qt event loop ended normally, else 1.
    """
    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(sys.argv[:1])
    wiz = CalibrationWizard(store, **collaborators)
    wiz.show()
    try:
        return 0 if app.exec() == 0 else 1
    finally:
        if close is not None:
            close()
        # delete the C++ side now: left to Python's cycle collector, pyqtgraph items can
        # receive Qt calls after their Python state has been cleared
        wiz.deleteLater()
        QtCore.QCoreApplication.sendPostedEvents(None, QtCore.QEvent.Type.DeferredDelete)
