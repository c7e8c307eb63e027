"""Live views: centerline vs speed and the Bode drawn per run; the full spectrum in the spectra tab."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from rigdaq.gui.views.plots import BodeView, CenterlineView
from rigdaq.live import LiveHistory


def test_centerline_vs_speed___spinup_then_coastdown___two_curves_not_joined(qtbot) -> None:
    view = CenterlineView()
    qtbot.addWidget(view)
    # 3 windows spinning up to 90 krpm, then 4 coasting down to 20 krpm
    speed = np.array([10.0, 50.0, 90.0, 80.0, 60.0, 40.0, 20.0])
    pos = np.arange(speed.size, dtype=np.float64)
    h = LiveHistory(t_s=np.arange(speed.size, dtype=np.float64), speed_krpm=speed,
                    centre_um={"FH": pos}, centerline_um={"FH": pos},
                    extents={"speed_krpm": (10.0, 90.0), "centerline_um": (0.0, 6.0),
                             "t_s": (0.0, 6.0)})
    view.update_state(SimpleNamespace(history=h))
    x, y = view.vs_speed_curves["FH"].getData()
    gap = np.flatnonzero(np.isnan(x))
    assert gap.tolist() == [3]                       # one break, after the top speed
    np.testing.assert_array_equal(x[:3], speed[:3])  # run-up up to the top
    np.testing.assert_array_equal(x[4:], speed[2:])  # coast-down from the top
    np.testing.assert_array_equal(y[4:], pos[2:])
    # no segment of the drawn line joins the 10 krpm start to the 20 krpm end
    assert view.vs_speed_curves["FH"].opts["connect"] == "finite"


def test_bode___spinup_then_coastdown___coast_down_main_run_up_faint_not_joined(qtbot) -> None:
    view = BodeView()
    qtbot.addWidget(view)
    # 3 windows spinning up to 90 krpm, then 4 coasting down to 20 krpm (the main run)
    speed = np.array([10.0, 50.0, 90.0, 80.0, 60.0, 40.0, 20.0])
    amp = np.array([1.0, 3.0, 9.0, 8.0, 6.0, 4.0, 2.0])
    phase = -10.0 * np.arange(speed.size)
    h = LiveHistory(t_s=np.arange(speed.size, dtype=np.float64), speed_krpm=speed,
                    amp1x_um={"FV": amp}, phase1x_deg={"FV": phase},
                    extents={"speed_krpm": (10.0, 90.0), "amp1x_um": (1.0, 9.0)})
    view.update_state(SimpleNamespace(history=h, phasors={}))
    x, y = view.amp_curves["FV"].getData()
    np.testing.assert_array_equal(x, speed[2:])      # coast-down from the top, full colour
    np.testing.assert_array_equal(y, amp[2:])
    xf, yf = view.amp_faint["FV"].getData()
    np.testing.assert_array_equal(xf, speed[:3])     # run-up to the top, faint
    np.testing.assert_array_equal(yf, amp[:3])
    assert view.amp_faint["FV"].opts["pen"].color().alpha() < 100
    np.testing.assert_array_equal(view.phase_curves["FV"].getData()[1], phase[2:])
    np.testing.assert_array_equal(view.phase_faint["FV"].getData()[1], phase[:3])
    # a coast-down with no run-up: one curve, nothing faint
    h2 = LiveHistory(t_s=np.arange(4.0), speed_krpm=speed[3:], amp1x_um={"FV": amp[3:]},
                     phase1x_deg={"FV": phase[3:]}, extents={})
    view.update_state(SimpleNamespace(history=h2, phasors={"FV": {}}))
    np.testing.assert_array_equal(view.amp_curves["FV"].getData()[0], speed[3:])
    assert view.amp_faint["FV"].getData()[0] is None or view.amp_faint["FV"].getData()[0].size == 0


def test_spectra_tab___forward_front_backward_rear___full_spectrum_peaks_on_their_sides(
        make_source, qtbot) -> None:
    import cmath
    import math

    from postproc.tach import TachSettings
    from rigdaq.gui.views.plots import SpectrumView
    from rigdaq.live import LiveModel

    def p(amp_um, deg):
        return amp_um * 1e-6 * cmath.exp(1j * math.radians(deg))

    # Front: forward circle of 10 µm (Y lags X by 90°); Rear: backward circle of 5 µm
    ph = {"FH": {1.0: p(10.0, -40.0)}, "FV": {1.0: p(10.0, -130.0)},
          "RH": {1.0: p(5.0, 0.0)}, "RV": {1.0: p(5.0, 90.0)}}
    src = make_source(500.0, phasors=ph)
    src.feed(0.25)
    st = LiveModel(src, TachSettings()).compute_once()
    f = st.full_freq_hz
    for plane, sign, radius in (("Front", 1.0, 10.0), ("Rear", -1.0, 5.0)):
        a = st.full_spectrum_um[plane]
        k = int(np.argmax(a))
        assert f[k] == pytest.approx(sign * 500.0, abs=5.0)
        assert a[k] == pytest.approx(radius, rel=0.02)   # Hann on a bin: exact to the leakage
        assert a[int(np.argmin(np.abs(f + sign * 500.0)))] < 0.02 * radius
    view = SpectrumView()
    qtbot.addWidget(view)
    view.update_state(st)
    x, y = view.full_curves["Rear"].getData()
    np.testing.assert_array_equal(x, f)
    np.testing.assert_array_equal(y, st.full_spectrum_um["Rear"])
    assert view.full_lines["Front"][1].value() == pytest.approx(st.speed_hz)
