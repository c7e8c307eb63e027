"""Full spectrum of a probe pair: forward/backward separation, orders, whirl direction."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hardware_mock import SimulatedRig
from postproc.fullspectrum import (
    FullSpectrum,
    full_from_rfft,
    full_spectrum,
    order_components,
    phasor_components,
    whirl_peak,
)
from postproc.orbit import ellipse_from_phasors

FS = 100_000.0
N = 20_000
T = np.arange(N) / FS


def _orbit(components: list[tuple[float, complex, complex]], noise: float = 0.0, seed: int = 0
           ) -> tuple[np.ndarray, np.ndarray]:
    """x, y = Σ Re(P e^{i 2π f t}) for (f, Px, Py)."""
    x = np.zeros(N)
    y = np.zeros(N)
    for f, px, py in components:
        e = np.exp(2j * np.pi * f * T)
        x += np.real(px * e)
        y += np.real(py * e)
    rng = np.random.default_rng(seed)
    return x + noise * rng.standard_normal(N), y + noise * rng.standard_normal(N)


def test_full_spectrum___forward_circle_between_bins___positive_side_radius() -> None:
    # x = 3 cos ωt, y = 3 sin ωt: counter-clockwise from +X toward +Y, the rotation's sense
    f = 137.3
    x, y = _orbit([(f, 3.0, -3.0j)])
    spec = full_spectrum(x, y, FS)
    wp = whirl_peak(spec, 300.0)
    assert wp.direction == "forward"
    assert wp.freq_hz == pytest.approx(f, abs=0.01)
    assert wp.forward_amp == pytest.approx(3.0, rel=1e-3)
    assert wp.backward_amp < 1e-3 * 3.0


def test_full_spectrum___backward_circle___negative_side_radius() -> None:
    f = 92.6
    x, y = _orbit([(f, 2.0, 2.0j)])            # y = −2 sin ωt: clockwise
    spec = full_spectrum(x, y, FS)
    wp = whirl_peak(spec, 200.0)
    assert wp.direction == "backward"
    assert wp.freq_hz == pytest.approx(f, abs=0.01)
    assert wp.backward_amp == pytest.approx(2.0, rel=1e-3)
    assert wp.forward_amp < 2e-3
    k = int(np.argmax(spec.amp))
    assert spec.freq_hz[k] < 0


@pytest.mark.parametrize(("px", "py"), [(1.0, -0.5j), (0.3 + 0.8j, 0.1 - 0.2j), (1.0, 0.0),
                                        (0.5 - 0.5j, 0.9 + 0.3j)])
def test_full_spectrum___ellipses___components_sum_to_major_and_differ_by_minor(px, py) -> None:
    f = 250.0                                   # on a bin (5 Hz spacing): exact reading
    x, y = _orbit([(f, px, py)])
    spec = full_spectrum(x, y, FS)
    oc = order_components(spec, f, (1.0,))
    fwd, bwd = phasor_components(px, py)
    assert oc.forward[0] == pytest.approx(float(fwd), rel=1e-9, abs=1e-12)
    assert oc.backward[0] == pytest.approx(float(bwd), rel=1e-9, abs=1e-12)
    e = ellipse_from_phasors(px, py)
    assert float(fwd + bwd) == pytest.approx(e.major, rel=1e-12)
    assert abs(float(fwd - bwd)) == pytest.approx(e.minor, rel=1e-9, abs=1e-12)
    if e.direction != "line":
        assert (fwd > bwd) == e.forward        # the same sense as the Childs precession test


def test_order_components___rig_like_mix_with_noise___each_order_within_0p5pct() -> None:
    speed = 501.7
    mix = [(0.5 * speed, 0.2, -0.2j), (speed, 5.0 * np.exp(-1j), 4.0 * np.exp(-2.2j)),
           (2 * speed, 1.0, 1.2j), (3 * speed, 0.4j, 0.1)]
    x, y = _orbit(mix, noise=0.05, seed=3)
    oc = order_components(full_spectrum(x, y, FS), speed, (0.5, 1.0, 2.0, 3.0))
    for j, (_, px, py) in enumerate(mix):
        fwd, bwd = phasor_components(px, py)
        # Hann interpolation of a tone between bins is exact; noise 0.05 over 20 000
        # samples adds ~2e-4 per bin; the 0.5X/2X side lobes at 1X are < 1e-4
        assert oc.forward[j] == pytest.approx(float(fwd), abs=max(5e-3 * float(fwd), 2e-3))
        assert oc.backward[j] == pytest.approx(float(bwd), abs=max(5e-3 * float(bwd), 2e-3))


def test_order_components___rows_and_per_row_speeds___shape_and_nan_without_speed() -> None:
    x1, y1 = _orbit([(300.0, 1.0, -1.0j)])
    x2, y2 = _orbit([(400.0, 2.0, 2.0j)])
    spec = full_spectrum(np.stack([x1, x2, x1]), np.stack([y1, y2, y1]), FS)
    oc = order_components(spec, np.array([300.0, 400.0, np.nan]), (1.0,))
    assert oc.forward.shape == (3, 1)
    np.testing.assert_allclose(oc.forward[:2, 0], [1.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(oc.backward[:2, 0], [0.0, 2.0], atol=1e-9)
    assert np.isnan(oc.forward[2, 0]) and np.isnan(oc.backward[2, 0])


def test_whirl_peak___forward_1x_and_backward_subsync___direction_of_the_subsync() -> None:
    speed = 600.0
    x, y = _orbit([(speed, 8.0, -8.0j), (0.37 * speed, 0.6, 0.6j)], noise=0.05, seed=5)
    wp = whirl_peak(full_spectrum(x, y, FS), speed)
    assert wp.direction == "backward"
    assert wp.whirl_ratio == pytest.approx(0.37, abs=1e-3)
    assert wp.backward_amp == pytest.approx(0.6, rel=0.01)
    assert wp.forward_amp < 0.02


def test_whirl_peak___no_speed___empty() -> None:
    x, y = _orbit([(100.0, 1.0, -1.0j)])
    wp = whirl_peak(full_spectrum(x, y, FS), math.nan)
    assert wp.direction == "" and math.isnan(wp.freq_hz)


def test_full_spectrum___bad_input___clear_errors() -> None:
    with pytest.raises(ValueError, match="same shape"):
        full_spectrum(np.zeros(100), np.zeros(99), FS)
    with pytest.raises(ValueError, match="window 'kaiser' is not one of"):
        full_spectrum(np.zeros(100), np.zeros(100), FS, window="kaiser")
    with pytest.raises(ValueError, match="1-D amp"):
        whirl_peak(FullSpectrum(np.arange(8.0), np.zeros((2, 8)), "hann"), 10.0)


def test_full_spectrum___mock_rig_forward_whirl___direction_and_amplitudes_of_the_truth() -> None:
    # the mock's whirl is forward (e^{iΦ}, Φ growing with the rotation), ellipse-scaled
    # per plane: forward |Wx + iWy|/2, backward |Wx − iWy|/2 of its whirl phasors
    rig = SimulatedRig("dwell", sample_rate_hz=FS, seed=0)
    i0 = int(10.0 * FS)
    block = rig.read(i0, N)
    truth = rig.truth((i0 + np.arange(N)) / FS)
    speed = float(truth.speed_hz.mean())
    for plane, (ix, iy) in {"Front": (0, 1), "Rear": (2, 3)}.items():
        rx, ry = rig.channels[ix].name, rig.channels[iy].name
        x = rig.channels[ix].to_displacement_m(block[ix])
        y = rig.channels[iy].to_displacement_m(block[iy])
        spec = full_spectrum(x, y, FS)
        wp = whirl_peak(spec, speed)
        fwd, bwd = phasor_components(truth.whirl_phasor_m[rx].mean(), truth.whirl_phasor_m[ry].mean())
        assert wp.direction == "forward", plane
        assert wp.freq_hz == pytest.approx(float(truth.whirl_hz.mean()), abs=0.5)
        # the whirl wanders by ~0.5 Hz rms inside 0.2 s (a narrow band, not a tone) and the
        # probes carry 1X/2X and noise: measured within 0.13 % (forward), 0.36 % (backward)
        assert wp.forward_amp == pytest.approx(float(fwd), rel=0.02), plane
        assert wp.backward_amp == pytest.approx(float(bwd), rel=0.05), plane
        oc = order_components(spec, speed, (1.0,))
        f1, b1 = phasor_components(truth.phasor_m[rx][1].mean(), truth.phasor_m[ry][1].mean())
        assert oc.forward[0] == pytest.approx(float(f1), rel=0.01)
        assert oc.backward[0] == pytest.approx(float(b1), rel=0.01)


def test_full_from_rfft___max_hz___computes_the_same_bins_up_to_it_and_nan_beyond() -> None:
    rng = np.random.default_rng(4)
    for n in (20_000, 12_345, 64):
        x = rng.standard_normal(n).astype(np.float32)
        y = rng.standard_normal(n).astype(np.float32)
        xf, yf = np.fft.rfft(x).astype(np.complex64), np.fft.rfft(y).astype(np.complex64)
        whole = full_from_rfft(xf, yf, n, 100_000.0)
        for max_hz in (0.0, 3_000.0, 25_000.0, 49_000.0, 60_000.0):
            part = full_from_rfft(xf, yf, n, 100_000.0, max_hz=max_hz)
            inside = np.abs(part.freq_hz) <= max_hz
            np.testing.assert_array_equal(part.freq_hz, whole.freq_hz)
            np.testing.assert_array_equal(part.amp[inside], whole.amp[inside])
            computed = ~np.isnan(part.amp)
            assert computed[inside].all()
            # beyond: NaN, unless max_hz reaches the edge of the spectrum (all computed)
            assert np.isnan(part.amp[~inside]).all() or computed.all()
            if computed.all():
                np.testing.assert_array_equal(part.amp, whole.amp)
