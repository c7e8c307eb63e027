"""Amplitude spectra, sub-synchronous peaks, whirl onset/end, cascade file."""

import numpy as np
import pytest

from postproc.spectra import (
    CascadeWriter,
    amplitude_spectrum,
    interpolate_peak,
    order_lines,
    read_cascade,
    subsync_peaks,
    whirl_events,
)

FS, N = 100_000.0, 20_000  # the rig's snapshot: 0.2 s at 100 kS/s, 5 Hz bins
T = np.arange(N) / FS


@pytest.mark.parametrize("window", ["hann", "flattop", "rect"])
def test_amplitude_spectrum___tone_on_a_bin___reads_its_amplitude(window):
    x = 7.5 + 12.0 * np.cos(2 * np.pi * 1235.0 * T + 0.3)  # 1235 Hz = bin 247
    f, a = amplitude_spectrum(x, FS, window=window)
    assert f[247] == 1235.0
    # exact in exact arithmetic; rounding of a 20k-point FFT is ~1e-12
    assert a[247] == pytest.approx(12.0, rel=1e-9)
    assert a[0] < 1e-9  # the mean is removed


def test_amplitude_spectrum___tone_between_bins___flattop_within_0p1pct_hann_scallops_15pct():
    x = 2.0 * np.sin(2 * np.pi * 1237.5 * T)  # exactly half-way between bins
    _, a_ft = amplitude_spectrum(x, FS, window="flattop")
    _, a_hn = amplitude_spectrum(x, FS, window="hann")
    # flat-top scallop loss is < 0.01 dB (0.12 %); Hann's at half a bin is 1 − 0.8488
    assert a_ft.max() == pytest.approx(2.0, rel=2e-3)
    assert a_hn.max() == pytest.approx(2.0 * 0.8488, rel=1e-3)


@pytest.mark.parametrize("offset_bins", [0.0, 0.1, 0.25, 0.5, 0.77])
def test_interpolate_peak___hann_tone_between_bins___frequency_and_amplitude_exact(offset_bins):
    f0 = 400 * 5.0 + offset_bins * 5.0
    x = 3.0 * np.cos(2 * np.pi * f0 * T - 1.0)
    f, a = amplitude_spectrum(x, FS)
    fk, ak = interpolate_peak(f, a, int(np.argmax(a)))
    # the Hann kernel formula is exact for one tone; the negative-frequency image
    # 800 bins away leaks < 1e-9 of the amplitude
    assert fk == pytest.approx(f0, abs=1e-4)
    assert ak == pytest.approx(3.0, rel=1e-6)


def test_amplitude_spectrum___2d_input_and_bad_fs___per_row_and_clear_error():
    x = np.vstack([np.cos(2 * np.pi * 100 * T), 2 * np.cos(2 * np.pi * 200 * T)])
    f, a = amplitude_spectrum(x, FS)
    assert a.shape == (2, N // 2 + 1)
    assert a[0, 20] == pytest.approx(1.0) and a[1, 40] == pytest.approx(2.0)
    with pytest.raises(ValueError, match="fs must be > 0"):
        amplitude_spectrum(x, 0.0)
    with pytest.raises(ValueError, match="window 'kaiser' is not one of"):
        amplitude_spectrum(x, FS, window="kaiser")


def test_subsync_peak___whirl_below_strong_1x___found_with_its_ratio():
    sync = 1000.0
    whirl = 0.43 * sync + 1.7  # off-bin
    x = 20.0 * np.cos(2 * np.pi * sync * T) + 1.5 * np.cos(2 * np.pi * whirl * T)
    x += 0.05 * np.random.default_rng(0).standard_normal(N)
    f, a = amplitude_spectrum(x, FS)
    pf, pa, ratio = subsync_peaks(f, a, sync)[0]
    # noise floor per bin ≈ 0.05·sqrt(2·1.5/N) ≈ 6e-4: amplitude to < 0.5 %, freq to < 0.05 Hz
    assert pf == pytest.approx(whirl, abs=0.05)
    assert pa == pytest.approx(1.5, rel=5e-3)
    assert ratio == pytest.approx(whirl / sync, abs=1e-4)
    assert all(np.isnan(v) for v in subsync_peaks(f, a, np.nan)[0])


def test_subsync_peak___low_speed_1x_leakage___not_taken_for_whirl():
    sync = 60.0  # 12 bins: the 1X main lobe and coast-down smear must stay out of the band
    x = 10.0 * np.cos(2 * np.pi * sync * T) + 0.2 * np.cos(2 * np.pi * 25.0 * T)
    f, a = amplitude_spectrum(x, FS)
    pf, pa, _ = subsync_peaks(f, a, sync)[0]
    assert pf == pytest.approx(25.0, abs=0.1) and pa == pytest.approx(0.2, rel=1e-2)


def test_order_lines___orders___n_times_speed():
    lines = order_lines(np.array([100.0, 200.0]), (0.5, 1, 2))
    assert lines[0.5].tolist() == [50.0, 100.0] and lines[2.0].tolist() == [200.0, 400.0]


def test_whirl_events___coastdown_with_whirl_band___onset_and_end_interpolated():
    t = np.arange(10.0)
    rpm = 100_000 - 8_000 * t
    amp = np.array([0.1, 0.2, 3.0, 5.0, 4.0, 0.2, 2.0, 0.1, 0.1, 0.1])
    events = whirl_events(t, rpm, amp, 1.0)
    assert len(events) == 1  # the single point at t=6 is not an event (min_points=2)
    ev = events[0]
    # crossing 1.0 between t=1 (0.2) and t=2 (3.0): t = 1 + 0.8/2.8
    assert ev.onset_time_s == pytest.approx(1 + 0.8 / 2.8)
    assert ev.onset_rpm == pytest.approx(100_000 - 8_000 * (1 + 0.8 / 2.8))
    assert ev.end_time_s == pytest.approx(4 + 3.0 / 3.8)
    assert ev.peak_amp == 5.0 and not ev.open_start and not ev.open_end


def test_whirl_events___above_at_both_ends_and_nan___open_flags_and_nan_is_below():
    t = np.arange(5.0)
    ev = whirl_events(t, 1000 * t, np.array([2.0, 2.0, np.nan, 2.0, 2.0]), 1.0)
    assert len(ev) == 2 and ev[0].open_start and ev[1].open_end
    assert ev[0].onset_rpm == 0.0 and ev[1].end_rpm == 4000.0


def test_cascade_writer___rows_streamed___read_back_identical(tmp_path):
    f, _ = amplitude_spectrum(np.zeros(N), FS)
    path = tmp_path / "spectra.h5"
    rows = []
    with CascadeWriter(path, f, ("FH", "FV"), window="hann", sample_rate_hz=FS, chunk_rows=4) as w:
        for i in range(11):
            a = np.random.default_rng(i).random(f.size)
            rows.append(a)
            w.append(i, 0.2 * i + 0.1, 2000.0 - 10 * i, {"FH": a})  # FV missing -> NaN
    c = read_cascade(path)
    assert c.amp["FH"].shape == (11, f.size) and c.window == "hann"
    assert np.allclose(c.amp["FH"], np.array(rows), rtol=1e-7)  # float32 on disk
    assert np.all(np.isnan(c.amp["FV"]))
    assert c.speed_rpm[3] == pytest.approx(60 * 1970.0) and c.time_s[10] == pytest.approx(2.1)
    thin = read_cascade(path, max_freq_hz=1000.0, max_rows=4)
    assert thin.freq_hz[-1] == 1000.0 and thin.amp["FH"].shape[0] == 4
    # sized for more rows than came (skipped windows): trimmed to the rows written
    with CascadeWriter(path, f, ("FH",), window="hann", sample_rate_hz=FS, chunk_rows=4,
                       expected_rows=20) as w:
        for i in range(11):
            w.append(i, 0.2 * i + 0.1, 2000.0 - 10 * i, {"FH": rows[i]})
    c2 = read_cascade(path)
    assert c2.amp["FH"].shape == (11, f.size) and c2.snapshot.tolist() == list(range(11))
    assert np.allclose(c2.amp["FH"], np.array(rows), rtol=1e-7)


def test_amplitude_spectrum___single_precision___matches_double_to_1e_5():
    x = 5.0 * np.cos(2 * np.pi * 1235.0 * T) + 0.01 * np.cos(2 * np.pi * 700.0 * T)
    _, a64 = amplitude_spectrum(x, FS)
    _, a32 = amplitude_spectrum(x, FS, precision="single")
    assert a32.dtype == np.float32
    # float32 FFT rounding ~ 1e-7·sqrt(log2 N) of the largest component
    assert np.max(np.abs(a32 - a64)) < 1e-5 * 5.0
    assert a32[140] == pytest.approx(0.01, rel=1e-3)


def test_subsync_peak___fast_runup_smears_1x___band_stops_below_the_sweep():
    # 1X sweeping 350 -> 450 Hz in the window (a 2 s run-up to 60 krpm does this)
    f0, f1 = 350.0, 450.0
    phase = 2 * np.pi * (f0 * T + 0.5 * (f1 - f0) / T[-1] * T**2)
    x = 15.0 * np.cos(phase)
    f, a = amplitude_spectrum(x, FS)
    speed, change = 400.0, 100.0
    naive = subsync_peaks(f, a, speed)[0][1]
    pf, pa, _ = subsync_peaks(f, a, speed, speed_change_hz=change)[0]
    assert naive > 0.3  # the smeared 1X skirt fools the plain band...
    assert pa < 0.05    # ...not the band that stops 4 bins below 350 Hz
    assert pf <= 350.0 - 3.5 * 5.0  # band edge 4 bins below, peak interpolation moves ≤ ½ bin


def test_amplitude_spectrum___single_precision_rows___match_double_per_row():
    rng = np.random.default_rng(4)
    x = 3e-6 * np.cos(2 * np.pi * 1234.0 * T) + 1e-7 * rng.standard_normal((4, N)) + 4e-4
    x32 = x.astype(np.float32)
    # reference: the double-precision spectrum of the same (float32-rounded) samples, so
    # only the single-precision arithmetic is measured, not the rounding of the input
    f64, a64 = amplitude_spectrum(x32.astype(np.float64), FS)
    f32, a32 = amplitude_spectrum(x32, FS, precision="single")
    np.testing.assert_array_equal(f32, f64)
    assert a32.dtype == np.float32
    # float32 arithmetic (window, FFT, mean removed after the FFT) on samples dominated
    # by the 400 µm mean: errors of about one float32 ulp of the mean (2^-24 · 4e-4 m =
    # 2.4e-11 m) in any bin; allow two, and four in the DC bin (where the mean itself,
    # 4e-4 · Σw in the FFT, is cancelled).  The 3 µm tone reads the same to 1e-5.
    np.testing.assert_allclose(a32[:, 1:], a64[:, 1:], rtol=0, atol=2 * 2.0**-24 * 4e-4)
    np.testing.assert_allclose(a32[:, 0], a64[:, 0], rtol=0, atol=4 * 2.0**-24 * 4e-4)
    k = int(round(1234.0 * N / FS))
    assert a32[:, k] == pytest.approx(a64[:, k], rel=1e-5)




@pytest.mark.parametrize("n", [1, 2, 7, 1024, 20_000, 20_001])
def test_hann_window___any_length___bit_identical_to_scipy_get_window(n: int) -> None:
    import scipy.signal

    from postproc.spectra import window_values

    np.testing.assert_array_equal(window_values("hann", n),
                                  scipy.signal.get_window("hann", n, fftbins=True))


@pytest.mark.parametrize(("n", "bin_hz", "n_bins"), [(2001, 5.0, 300), (2001, 37.3, 40),
                                                     (300, 1.0, 500), (7, 10.0, 3)])
def test_pool_bins___against_a_bin_by_bin_maximum___nan_ignored_empty_bins_zero(n, bin_hz,
                                                                                 n_bins):
    from postproc.spectra import pool_bins

    rng = np.random.default_rng(n)
    freq = np.linspace(0.0, 2.5 * n, n)
    amp = rng.random((6, n)).astype(np.float32)
    amp[rng.random(amp.shape) < 0.05] = np.nan
    want = np.zeros((6, n_bins))
    for b in range(n_bins):
        sel = (freq >= b * bin_hz) & (freq < (b + 1) * bin_hz)
        if sel.any():
            want[:, b] = np.max(np.where(sel & np.isfinite(amp), amp, 0.0), axis=1)
    got = pool_bins(freq, amp, bin_hz, n_bins)
    assert got.shape == (6, n_bins)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(pool_bins(freq, amp[2], bin_hz, n_bins), want[2])
