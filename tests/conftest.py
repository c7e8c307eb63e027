"""Suite-wide test configuration.

Qt runs on the offscreen platform, matplotlib on Agg, BLAS on one thread, and
the applications' settings and calibration folders point into a per-session temporary folder so
tests never read or write the user's real configuration.
"""

from __future__ import annotations

import gc
import os
import sys
import tempfile

import pytest

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
os.environ.setdefault("MPLBACKEND", "Agg")
# One BLAS thread (set before numpy is first imported, here): the eigen and
# least-squares solves of the tests are small, and on a 2-core machine a
# threaded BLAS competing with the suite's worker processes makes them ~10x slower.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
_SESSION_TMP = tempfile.mkdtemp(prefix="rigtests-")
os.environ.setdefault("RIGDAQ_CONFIG_DIR", os.path.join(_SESSION_TMP, "config"))
os.environ.setdefault("RIGCAL_DIR", os.path.join(_SESSION_TMP, "calibrations"))


@pytest.fixture(autouse=True)
def _collect_qt_garbage_in_the_main_thread():
    """Collect each test's garbage here, in the main thread, once Qt is loaded.

    Qt objects left in reference cycles by a GUI test would otherwise be
    destroyed by whichever thread next triggers a collection (an engine's
    reader or recorder thread in a later test), which deadlocks PySide6.
    """
    yield
    if "PySide6" in sys.modules:
        gc.collect()
