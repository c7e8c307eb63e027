"""Sensor-orientation phase correction (docs/postproc-process.md, "Methods")."""

import numpy as np
import pytest

from postproc.model import RIG_ZETA_DEG
from postproc.phase import (
    compensate_phase_deg,
    measured_lag_deg,
    response_lag_deg,
    wrap_lag_deg,
    zeta_from_text,
)


@pytest.mark.parametrize(
    ("lag_deg", "psi_x", "psi_y"),
    [(0.0, 180.0, 270.0), (90.0, 270.0, 0.0), (180.0, 0.0, 90.0)],
)
def test_worked_check_of_spec___both_probes___map_back_to_response_lag(lag_deg, psi_x, psi_y):
    # Worked check (docs/background/methods.md): ψ is the measured lag, the estimator's φ = −ψ.
    zx, zy = RIG_ZETA_DEG["FH"], RIG_ZETA_DEG["FV"]
    assert (zx, zy) == (180.0, 90.0)
    assert response_lag_deg(-psi_x, zx) == pytest.approx(lag_deg, abs=1e-12)
    assert response_lag_deg(-psi_y, zy) == pytest.approx(lag_deg, abs=1e-12)
    # The table convention writes the lag negative; 0 stays 0 (never -0 or -360).
    assert compensate_phase_deg(-psi_x, zx) == pytest.approx(-lag_deg, abs=1e-12)
    assert compensate_phase_deg(-psi_y, zy) == pytest.approx(-lag_deg, abs=1e-12)


def _measured_phase_deg(lag_deg: float, probe: str) -> float:
    """Simulate the rig geometry independently of the formula and measure φ.

    The tach fires when the imbalance points at −X (rotor angle θ = 0), rotation +Z,
    so the imbalance direction is π + θ; the rotor centre lags it by lag_deg.
    The probe's 1X phase is the DFT of the displacement against θ.
    """
    theta = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    direction = np.pi + theta - np.deg2rad(lag_deg)
    sig = np.cos(direction) if probe == "X" else np.sin(direction)
    phasor = 2 * np.mean(sig * np.exp(-1j * theta))  # sig = Re(P e^{iθ})
    return float(np.rad2deg(np.angle(phasor)))


@pytest.mark.parametrize("lag_deg", [0.0, 15.0, 90.0, 135.0, 180.0, 200.0, 270.0, 359.0])
def test_compensated_phase___rig_geometry___equals_minus_response_lag(lag_deg):
    for probe, zeta in (("X", 180.0), ("Y", 90.0)):
        comp = compensate_phase_deg(_measured_phase_deg(lag_deg, probe), zeta)
        expected = 0.0 if lag_deg == 0 else -lag_deg
        assert comp == pytest.approx(expected, abs=1e-9), probe


def test_compensated_phase___rigid_rotor_above_critical___approaches_minus_180():
    # Lag 179.5° (just short of 180°): both probes must read about −180°, not +180 or −540.
    for probe, zeta in (("X", 180.0), ("Y", 90.0)):
        assert compensate_phase_deg(_measured_phase_deg(179.5, probe), zeta) == pytest.approx(-179.5)


def test_compensated_phase___any_input___lies_in_minus360_to_0():
    rng = np.random.default_rng(1)
    phase = rng.uniform(-1000, 1000, 10_000)
    phase[:4] = [0.0, -360.0, 360.0, -1e-15]
    zeta = rng.uniform(0, 360, phase.size)
    out = compensate_phase_deg(phase, zeta)
    assert np.all(out <= 0.0) and np.all(out > -360.0)
    assert not np.any(np.signbit(out[out == 0.0]))  # no negative zero in the CSVs


def test_wrap_and_lag___nan___propagates():
    assert np.isnan(compensate_phase_deg(np.nan, 90.0))
    assert np.isnan(measured_lag_deg(np.nan))
    assert wrap_lag_deg([-720.0, 1.0]).tolist() == [0.0, -359.0]


def test_zeta_from_text___rig_string___parses_and_bad_entries_are_named():
    assert zeta_from_text("FH=180, FV=90,RH=180,RV=90") == RIG_ZETA_DEG
    with pytest.raises(ValueError, match=r"'XX'.*is not one of"):
        zeta_from_text("XX=3")
    with pytest.raises(ValueError, match=r"'FH=abc'.*not a number"):
        zeta_from_text("FH=abc")
    with pytest.raises(ValueError, match="ROLE=DEGREES"):
        zeta_from_text("FH")
