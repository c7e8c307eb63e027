"""Coast-down exponential fit (docs/postproc-process.md, "Methods")."""

import numpy as np
import pytest

from postproc.coastdown import fit_coastdown, fit_range


def _coastdown(tau=50.0, n0=2000.0, dwell_s=2.0, dt=0.2):
    """Spin-up 5 s, dwell, then exponential decay for 140 s (to ~7 krpm at τ = 50 s)."""
    t = np.arange(0, 5 + dwell_s + 140, dt)
    s = np.where(t < 5, n0 * t / 5, n0)
    dec = t >= 5 + dwell_s
    s = np.where(dec, n0 * np.exp(-(t - 5 - dwell_s) / tau), s)
    return t, s


def test_fit_coastdown___exact_exponential___tau_and_n0_recovered():
    t, s = _coastdown()
    fit = fit_coastdown(t, s)
    assert fit.ok
    assert fit.tau_s == pytest.approx(50.0, rel=1e-9)
    assert fit.n0_hz == pytest.approx(fit.speed_hz(np.array([fit.t0_s]))[0])
    # automatic range: starts after the dwell below 98 % of the peak, ends above 10 krpm
    assert fit.t0_s == pytest.approx(7.0 + 50 * np.log(1 / 0.98), abs=0.2 + 1e-9)
    assert fit.speed_hz(np.array([fit.t_end_s]))[0] * 60 >= 10_000
    assert fit.speed_hz(np.array([fit.t_end_s + 0.4]))[0] * 60 < 10_000


def test_fit_coastdown___noisy_speed___tau_std_matches_monte_carlo_scatter():
    t, s = _coastdown(tau=44.0)
    rng = np.random.default_rng(7)
    taus, stds = [], []
    for _ in range(200):
        fit = fit_coastdown(t, s + rng.normal(0, 5.0, s.size), t_range_s=(7.5, 100.0))
        taus.append(fit.tau_s)
        stds.append(fit.tau_std_s)
    taus = np.array(taus)
    assert taus.mean() == pytest.approx(44.0, abs=3 * taus.std() / np.sqrt(200))
    # 200 samples estimate a standard deviation to ±5 % (1σ); allow 20 %
    assert np.mean(stds) == pytest.approx(taus.std(), rel=0.2)


def test_fit_coastdown___too_few_points_or_no_decay___ok_false_with_reason():
    fit = fit_coastdown(np.array([0.0, 1.0]), np.array([100.0, 90.0]))
    assert not fit.ok and "no coast-down" in fit.message and np.isnan(fit.tau_s)
    rise = fit_coastdown(np.arange(5.0), 100 + np.arange(5.0), t_range_s=(0, 4))
    assert not rise.ok and "does not decay" in rise.message
    with pytest.raises(ValueError, match="equal shapes"):
        fit_coastdown(np.arange(3.0), np.arange(4.0))


def test_fit_range___nan_speeds_and_runup_only___handled():
    t, s = _coastdown()
    s[10] = np.nan
    t0, t1 = fit_range(t, s)
    assert 7.0 < t0 < 8.5 and 120 < t1 < 135
    assert all(np.isnan(fit_range(np.arange(10.0), np.arange(10.0))))


def test_process___gaps_of_unknown_length___no_coastdown_fit_and_says_why(tmp_path) -> None:
    """Old VI files without usable file times: the time between snapshots is unknown."""
    from postproc import synth
    from postproc.model import rig_channels
    from postproc.process import process_recording
    from postproc.recording import RecordingWriter, open_recording
    from postproc.results import ProcessOptions

    fs, n = 100_000.0, 20_000
    chans = rig_channels()
    with RecordingWriter(tmp_path / "old.h5", chans, fs, source="legacy", device="VI") as w:
        for k, speed_rpm in enumerate((60_000.0, 50_000.0, 40_000.0, 30_000.0)):
            if k:
                w.add_gap(-1, "between legacy files, length unknown")
            f = speed_rpm / 60.0
            tach, _ = synth.tach_signal(n, fs, f)
            theta = synth.angle(np.arange(n) / fs, f)
            rows = [synth.order_signal(theta, {1: 2e-6 + 0j}, dc=-0.45e-3) * ch.volts_per_m
                    for ch in chans[:4]]
            start = w.n_samples
            w.append(np.vstack([*rows, tach]))
            w.add_snapshot(start, w.n_samples, "timed")
    with open_recording(tmp_path / "old.h5") as rec:
        res = process_recording(rec, None, ProcessOptions(orders=(1.0,), figures=False))
    assert np.allclose(res.speed_hz * 60.0, [60_000, 50_000, 40_000, 30_000], rtol=1e-4)
    assert not res.coastdown.ok and np.isnan(res.coastdown.tau_s)
    assert "3 gap(s) of unknown length" in res.coastdown.message


@pytest.mark.parametrize("shape", ["noisy exponential", "quadratic drag", "short range"])
def test_fit_coastdown___same_minimum_and_covariance_as_scipy_curve_fit(shape):
    """The in-house Levenberg–Marquardt against scipy's, on the same points and start.

    scipy's default tolerances (1.5e-8) stop short of the minimum by ~1e-7
    relative; with tight ones both land in the same flat valley: the sum of
    squares agrees to 1e-12 (ours no larger) and the parameters to 1e-8.
    """
    import scipy.optimize

    rng = np.random.default_rng(3)
    t = np.arange(0.0, 90.0, 0.2)
    if shape == "quadratic drag":       # not an exponential: a 1/(1 + t/T) decay
        s = 2000.0 / (1.0 + t / 40.0)
    elif shape == "short range":
        t = t[:12]
        s = 2000.0 * np.exp(-t / 30.0) + rng.normal(0.0, 2.0, t.size)
    else:
        s = 2000.0 * np.exp(-t / 44.0) + rng.normal(0.0, 5.0, t.size)
    fit = fit_coastdown(t, s, t_range_s=(t[0], t[-1]))
    slope, icpt = np.polyfit(t, np.log(s), 1)
    popt, pcov = scipy.optimize.curve_fit(lambda x, n0, tau: n0 * np.exp(-x / tau), t, s,
                                          p0=(np.exp(icpt), -1.0 / slope),
                                          ftol=1e-15, xtol=1e-15, gtol=1e-15)
    def ssr(n0, tau):
        return float(np.sum((s - n0 * np.exp(-t / tau)) ** 2))

    assert fit.ok
    assert ssr(fit.n0_hz, fit.tau_s) <= ssr(*popt) * (1 + 1e-12)
    assert fit.n0_hz == pytest.approx(popt[0], rel=1e-8)
    assert fit.tau_s == pytest.approx(popt[1], rel=1e-8)
    assert fit.tau_std_s == pytest.approx(np.sqrt(pcov[1, 1]), rel=1e-6)
