"""The simulated probe on a micrometer stage."""

from __future__ import annotations

import numpy as np
import pytest

from hardware_mock.probe_stage import ProbeCurve, ProbeStage


def test_curve___linear_region___follows_true_gain_within_5mv() -> None:
    c = ProbeCurve()
    g = np.linspace(0.25, 1.5, 50)
    assert np.max(np.abs(c.magnitude_v(g) - c.linear_v(g))) < 0.005


def test_curve___near_contact_and_top___below_line_and_saturating() -> None:
    c = ProbeCurve()
    assert c.linear_v(0.0127) - c.magnitude_v(0.0127) > 0.4  # shim point well below the line
    assert c.magnitude_v(3.0) == pytest.approx(c.saturation_v, abs=0.01)
    assert 18.0 < c.saturation_v < 24.0


def test_stage___deterministic_with_seed() -> None:
    def run(seed):
        s = ProbeStage(seed=seed)
        s.set_shim(0.0127)
        out = []
        for _ in range(5):
            s.step(0.1)
            out.append(s.measure(100))
        return out

    assert run(7) == run(7)
    assert run(7) != run(8)


def test_stage___direction_and_polarity___sign_conventions() -> None:
    s = ProbeStage(direction=-1, polarity=-1, reading_error_um=0.0)
    s.set_shim(0.0127)
    s.step(0.5)
    assert s.reading_mm == pytest.approx(4.5) and s.gap_mm == pytest.approx(0.5127)
    assert s.multimeter_v() < -5.0
    assert ProbeStage(polarity=1).proximitor_v() > 0


def test_stage___daq_far_out___clipped_at_10v_multimeter_not() -> None:
    s = ProbeStage(seed=0)
    s.set_shim(0.0127)
    s.step(1.2)
    mean, std, n = s.measure(500)
    assert mean == pytest.approx(-10.0, abs=1e-9) and n == 500
    assert s.multimeter_v() < -13.0


def test_stage___daq_block___std_is_the_sample_noise() -> None:
    s = ProbeStage(seed=0, noise_v=0.004)
    s.set_shim(0.0127)
    s.step(0.4)
    mean, std, n = s.measure(20_000)
    assert std == pytest.approx(0.004, rel=0.03)  # 20k samples: std error of std ~0.5 %
    assert mean == pytest.approx(s.proximitor_v(), abs=1e-4)


def test_stage___into_the_rotor___refused() -> None:
    s = ProbeStage()
    s.set_shim(0.0127)
    with pytest.raises(ValueError, match="into the rotor"):
        s.move_to(s.reading_mm - 0.05)
