"""Proximity-probe calibration: points, fit over the linear range, acceptance, records.

The core (everything but the wizard, :mod:`calibration.gui`, and the command,
:mod:`calibration.cli`) is plain Python + numpy: no Qt, no driver, no
acquisition app, no simulated rig.  What it needs from those it names as
protocols (:class:`VoltageSource`, :class:`GainSink`, :class:`RecordLookup`).
The rules are written out in ``docs/calibration.md``.

The acquisition program loads a probe's gain with::

    from calibration import CalibrationStore, channel_gain
    rec = CalibrationStore().latest_accepted("FH-0421")   # None if never accepted
    g = channel_gain(rec)             # refuses a rejected record
    g.gain_v_per_m, g.calibration_id  # -> ChannelInfo.probe_gain_v_per_m, calibration_id
"""

from calibration.fit import (
    CalibrationResult,
    Criteria,
    LineFit,
    RangeChoice,
    auto_range,
    calibrate,
    compare_gain,
    fit_line,
)
from calibration.points import (
    CalibrationInputError,
    CalPoint,
    points_from_gaps,
    points_from_micrometer,
    read_points_csv,
)
from calibration.records import (
    CalibrationFormatError,
    CalibrationRecord,
    CalibrationStore,
    ChannelGain,
    NoCalibrationError,
    RecordLookup,
    apply_calibration,
    channel_gain,
    default_folder,
    probe_gain_v_per_m,
)
from calibration.session import CalibrationSession, GainSink, Reading, VoltageSource

__all__ = [
    "CalPoint",
    "CalibrationFormatError",
    "CalibrationInputError",
    "CalibrationRecord",
    "CalibrationResult",
    "CalibrationSession",
    "CalibrationStore",
    "ChannelGain",
    "Criteria",
    "GainSink",
    "LineFit",
    "NoCalibrationError",
    "RangeChoice",
    "Reading",
    "RecordLookup",
    "VoltageSource",
    "apply_calibration",
    "auto_range",
    "calibrate",
    "channel_gain",
    "compare_gain",
    "default_folder",
    "fit_line",
    "points_from_gaps",
    "points_from_micrometer",
    "probe_gain_v_per_m",
    "read_points_csv",
]
