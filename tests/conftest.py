"""Suite-wide test configuration.

Qt runs on the offscreen platform, matplotlib on Agg, and the applications'
settings and calibration folders point into a per-session temporary folder so
tests never read or write the user's real configuration.
"""

from __future__ import annotations

import os
import tempfile

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
os.environ.setdefault("MPLBACKEND", "Agg")
_SESSION_TMP = tempfile.mkdtemp(prefix="rigtests-")
os.environ.setdefault("RIGDAQ_CONFIG_DIR", os.path.join(_SESSION_TMP, "config"))
os.environ.setdefault("RIGCAL_DIR", os.path.join(_SESSION_TMP, "calibrations"))
