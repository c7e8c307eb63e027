"""Per-window phase uncertainty: the estimator's noise spread and a digital tach's quantisation.

``phase_unc`` is a standard uncertainty (1σ).  The noise part is predicted from
the spectrum's noise floor around the order (:func:`postproc.window.noise_floor`)
with the Cramér–Rao relation, and checked here against the scatter of the
default estimator over independent noise draws; the tach part (a 0/5 V pulse
train sampled without its transitions, edges one sample late at most, the same
offset on every edge) against the scatter over random sub-sample start angles.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from postproc import synth
from postproc.spectra import amplitude_spectrum
from postproc.sync import sync_phasors_multi
from postproc.tach import TachSettings, find_edges
from postproc.window import NOISE_TO_PHASE, noise_floor, phase_uncertainty, tach_is_digital

FS = 100_000.0


def _wrap(rad: np.ndarray) -> np.ndarray:
    return (rad + np.pi) % (2 * np.pi) - np.pi


def test_noise_part___predicted_sigma_matches_scatter_over_noise_draws() -> None:
    # 1X of 1 (arbitrary unit) at 300 Hz with white noise σ = 0.3: the Cramér–Rao spread
    # is σ/A·sqrt(2/N) = 0.3·0.01 rad = 0.172°.  Over 60 draws the sample std is within
    # ±18 % (2σ of a std estimate from 60 points); the prediction from each window's own
    # noise floor must agree with it within 25 %.
    errs, preds = [], []
    for seed in range(60):
        snap = synth.snapshot(300.0, {1.0: 1.0 * np.exp(-1j * 0.7)}, noise=0.3, seed=seed)
        edges = find_edges(snap.tach_v, FS, TachSettings())
        x = snap.x[None, :].astype(np.float32)
        fit = sync_phasors_multi(x, FS, edges, orders=(1.0,))
        errs.append(np.angle(fit.phasors[0, 0] / snap.phasors[1.0]))
        f, a = amplitude_spectrum(x, FS, window="hann", precision="single")
        noise = noise_floor(f, a, fit.speed_hz, (1.0,))
        preds.append(phase_uncertainty(np.abs(fit.phasors), noise, (1.0,), fit.speed_hz, FS,
                                       False)[0, 0])
    scatter = float(np.std(errs))
    predicted = float(np.mean(preds))
    cr = 0.3 * math.sqrt(2.0 / 20_000)
    assert predicted == pytest.approx(cr, rel=0.1)
    assert predicted == pytest.approx(scatter, rel=0.25)


def test_noise_to_phase___median_of_rayleigh_noise_bins() -> None:
    # median Hann 0-pk bin of white noise σ over N samples = σ·sqrt(6 ln2 / N)
    rng = np.random.default_rng(3)
    n = 20_000
    _, a = amplitude_spectrum(rng.standard_normal((4, n)).astype(np.float32), FS,
                              window="hann", precision="single")
    med = float(np.median(a))
    assert med == pytest.approx(math.sqrt(6 * math.log(2) / n), rel=0.02)
    assert NOISE_TO_PHASE * med == pytest.approx(math.sqrt(2.0 / n), rel=0.02)


def _digital(f_hz: float, fs: float, n: int, start_frac: float) -> tuple[np.ndarray, np.ndarray]:
    """x = cos θ and a 0/5 V tach high for θ mod 2π < π, sampled; θ starts ``start_frac`` rev in."""
    t = np.arange(n) / fs
    theta = 2 * np.pi * (f_hz * t + start_frac)
    return np.cos(theta), np.where(np.mod(theta, 2 * np.pi) < np.pi, 5.0, 0.0)


def test_tach_part___digital_tach_at_whole_samples_per_rev___scatter_is_q_over_sqrt12() -> None:
    # 800 Hz at 200 kS/s: 250 samples a revolution, every edge sits the same fraction of
    # a sample late; over random start angles the phase error spreads uniformly over one
    # sample, q = 360°·800/200 000 = 1.44°, i.e. σ = q/√12 = 0.416°.
    fs, f = 200_000.0, 800.0
    rng = np.random.default_rng(7)
    errs = []
    for frac in rng.uniform(0.0, 1.0, 80):
        x, tach = _digital(f, fs, 40_000, frac)
        assert tach_is_digital(tach, 100)
        edges = find_edges(tach, fs, TachSettings.for_pulse_train(5.0))
        fit = sync_phasors_multi(x[None, :].astype(np.float32), fs, edges, orders=(1.0,))
        errs.append(float(np.angle(fit.phasors[0, 0])))
    errs = _wrap(np.array(errs) - np.angle(np.mean(np.exp(1j * np.array(errs)))))
    q = 2 * np.pi * f / fs
    assert np.ptp(errs) < 1.05 * q                          # never more than one sample
    assert np.std(errs) == pytest.approx(q / math.sqrt(12), rel=0.2)
    u = phase_uncertainty(np.ones((1, 1)), np.zeros((1, 1)), (1.0,), f, fs, True)[0, 0]
    assert math.degrees(u) == pytest.approx(1.44 / math.sqrt(12), rel=1e-6)


def test_tach_is_digital___analogue_rise_is_not() -> None:
    raw, edges = synth.tach_signal(20_000, FS, 1000.0)   # Gaussian-smoothed edges, 10 µs
    assert not tach_is_digital(raw, edges.size)
    assert tach_is_digital(np.where(raw > raw.mean(), 5.0, 0.0), edges.size)
