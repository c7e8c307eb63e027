"""The mock's phase convention against the thesis's worked example (docs/background/methods.md).

Rotor position vectors at response lag 0°, 90°, 180° must read measured lags
ψX = 180°, 270°, 0° and ψY = 270°, 0°, 90° (ψ = −φ, from the tach rising edge
to the response peak), and ``φ = ψ + ζ − φcorr`` with ζX = 180°, ζY = 90°
must map them back to 0°, 90°, 180°.  Checked on the synthesised volts, with
an estimator independent of postproc.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hardware_mock import SCENARIOS, SimulatedRig
from postproc.model import RIG_ZETA_DEG

from .mock_helpers import fit_orders, rising_crossings, window

CRIT_RPM = 20_000.0


def _rig(speed_rpm: float, *, zeta: float = 0.002, imbalance_deg: float = 0.0) -> SimulatedRig:
    """A pure-imbalance rotor (no runout, harmonics, whirl) dwelling at one speed."""
    sc = dataclasses.replace(
        SCENARIOS["dwell"],
        max_speed_rpm=speed_rpm,
        dwell_s=0.3,
        critical_speed_rpm=CRIT_RPM,
        damping_ratio=zeta,
        imbalance_angle_deg=imbalance_deg,
        imbalance_response_um=20.0,
        runout_1x_um=(0.0, 0.0),
        runout_2x_um=(0.0, 0.0),
        harmonic_2x_um=0.0,
        harmonic_6x_um=0.0,
        whirl_amp_um=0.0,
    )
    return SimulatedRig(sc, seed=5)


def _measured_lag_deg(rig: SimulatedRig, role: str) -> float:
    """ψ from the volts: lag from the tach's -3.3 V rising crossings to the 1X peak."""
    t, v, _ = window(rig, 0.05, 0.2)
    c = [ch.role for ch in rig.channels].index(role)
    x = rig.channels[c].to_displacement_m(v[c])
    # rotor angle rebuilt from the detected tach edges only (linear between edges)
    edges = rising_crossings(t, v[4], -3.3)
    rev = np.interp(t, edges, np.arange(edges.size), left=np.nan, right=np.nan)
    ok = np.isfinite(rev)
    fit = fit_orders(x[ok], 2 * np.pi * rev[ok], orders=(1,))
    return float(np.mod(-np.degrees(np.angle(fit[1])), 360.0))


def _wrap180(a: float) -> float:
    return (a + 180.0) % 360.0 - 180.0


@pytest.mark.parametrize(
    ("speed_rpm", "lag_deg", "psi_x", "psi_y"),
    [
        (4_000.0, 0.0, 180.0, 270.0),  # Ω = 0.2: lag = 0.05°
        (CRIT_RPM, 90.0, 270.0, 0.0),  # at the critical: lag = 90° exactly
        (110_000.0, 180.0, 0.0, 90.0),  # Ω = 5.5: lag = 179.96°
    ],
)
def test_worked_example___lag_0_90_180___measured_psi_as_in_spec(speed_rpm, lag_deg, psi_x, psi_y):
    rig = _rig(speed_rpm)
    tr = rig.truth(np.array([0.1]))
    assert abs(tr.response_lag_deg[0] - lag_deg) < 0.05
    for role, want in (("FH", psi_x), ("FV", psi_y), ("RH", psi_x), ("RV", psi_y)):
        # truth phasor convention: ψ = −angle(P)
        psi_truth = np.mod(-np.degrees(np.angle(tr.phasor_m[role][1][0])), 360.0)
        assert abs(_wrap180(psi_truth - want)) < 0.05, (role, psi_truth)
        # from the volts: noise 0.15 µm -> 1.5 nm per phasor component over 20 000 samples,
        # on 0.58 µm (RV at 4 krpm) that is 0.15° (1σ); above the critical ≤ 0.01°
        psi = _measured_lag_deg(rig, role)
        tol = 1.0 if speed_rpm < 10_000 else 0.1
        assert abs(_wrap180(psi - want)) < tol, (role, psi, want)
        # φ = ψ + ζ − φcorr maps back to the response lag
        zeta = RIG_ZETA_DEG[role]
        phi = psi_truth + zeta - (360.0 if psi_truth + zeta >= 360.0 else 0.0)
        assert abs(_wrap180(phi - lag_deg)) < 0.05, (role, phi)


@pytest.mark.parametrize("speed_rpm", [5_000.0, 15_000.0, 19_000.0, 25_000.0, 60_000.0])
def test_response_lag___any_speed___psi_x_is_lag_plus_180_and_psi_y_lag_plus_270(speed_rpm):
    rig = _rig(speed_rpm, zeta=0.12)
    tr = rig.truth(np.array([0.1]))
    lag = tr.response_lag_deg[0]
    assert 0.0 < lag < 180.0
    for role, offset in (("FH", 180.0), ("FV", 270.0), ("RH", 180.0), ("RV", 270.0)):
        psi = np.mod(-np.degrees(np.angle(tr.phasor_m[role][1][0])), 360.0)
        assert abs(_wrap180(psi - (lag + offset))) < 1e-9


def test_imbalance_angle___ahead_of_mark_by_beta___measured_lag_shrinks_by_beta():
    # an imbalance β ahead of the mark (rotation direction) reaches −X β/ω earlier
    base = _rig(60_000.0).truth(np.array([0.1])).phasor_m["FH"][1][0]
    moved = _rig(60_000.0, imbalance_deg=30.0).truth(np.array([0.1])).phasor_m["FH"][1][0]
    assert abs(np.degrees(np.angle(moved / base)) - 30.0) < 1e-9
    assert abs(abs(moved) - abs(base)) < 1e-15


def test_orbit___1x_and_whirl___are_forward_ellipses_with_x_bigger_than_y():
    tr = SimulatedRig("dwell").truth(np.array([1.0]))
    for plane in ("F", "R"):
        px = tr.phasor_m[plane + "H"][1][0] - tr.runout_1x_m[plane + "H"][0]
        py = tr.phasor_m[plane + "V"][1][0] - tr.runout_1x_m[plane + "V"][0]
        # x = Re(Px e^{iθ}), y = Re(Py e^{iθ}); forward (counter-clockwise, +Z) iff
        # xc·ys − xs·yc > 0 with xc = Re Px, xs = −Im Px (docs/background/methods.md)
        xc, xs, yc, ys = px.real, -px.imag, py.real, -py.imag
        assert xc * ys - xs * yc > 0
        assert abs(px) / abs(py) == pytest.approx(1.0 / 0.7)
        wx, wy = tr.whirl_phasor_m[plane + "H"][0], tr.whirl_phasor_m[plane + "V"][0]
        assert wx.real * -wy.imag - (-wx.imag) * wy.real > 0
        assert abs(wx) > abs(wy) > 0
