"""Proximity-probe calibration: points, fit over the linear range, acceptance, records.

The core (everything but :mod:`calibration.wizard` and :mod:`calibration.cli`)
is plain Python + numpy: no Qt, no driver, no acquisition app.  The rules are
written out in ``docs/calibration.md``.

The acquisition program loads a probe's gain with::

    from calibration import CalibrationStore
    rec = CalibrationStore().latest_accepted("FH-0421")   # None if never accepted
    rec.gain_v_per_m, rec.id                              # -> ChannelInfo.probe_gain_v_per_m, calibration_id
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
    NoCalibrationError,
    apply_calibration,
    default_folder,
    probe_gain_v_per_m,
)
from calibration.session import CalibrationSession, Reading, VoltageSource

__all__ = [
    "CalPoint",
    "CalibrationFormatError",
    "CalibrationInputError",
    "CalibrationRecord",
    "CalibrationResult",
    "CalibrationSession",
    "CalibrationStore",
    "Criteria",
    "LineFit",
    "NoCalibrationError",
    "RangeChoice",
    "Reading",
    "VoltageSource",
    "apply_calibration",
    "auto_range",
    "calibrate",
    "compare_gain",
    "default_folder",
    "fit_line",
    "points_from_gaps",
    "points_from_micrometer",
    "probe_gain_v_per_m",
    "read_points_csv",
]
