"""The calibration wizard (Qt): a view over :class:`calibration.session.CalibrationSession`.

It receives its collaborators (record store, voltage source, gain sink,
stage hooks) and imports nothing of the acquisition program or of the
simulated rig; :mod:`calibration.cli` composes it.
"""

from calibration.gui.plot import CalibrationPlot
from calibration.gui.wizard import DEFAULT_CHANNELS, CalibrationWizard, run_wizard

__all__ = ["DEFAULT_CHANNELS", "CalibrationPlot", "CalibrationWizard", "run_wizard"]
