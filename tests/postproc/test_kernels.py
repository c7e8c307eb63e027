"""Every compiled kernel of postproc against its plain-Python twin.

The registry test fails for a public kernel (an ``@njit`` function without a
leading underscore in a :mod:`postproc._kernels` module) that has no twin in
:data:`postproc._kernels._twins.TWINS`, and for a registered pair that no
test below compares (each comparison names the kernels it covers).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba.core.registry import CPUDispatcher

from postproc._kernels import _twins as tw
from postproc._kernels import block, linalg, spectra, sync, tach
from postproc.spectra import amplitude_spectrum
from postproc.tach import TachSettings, pulse_train
from tests.postproc.test_tach import _tach

FS, N = 100_000.0, 20_000

COVERED: set[str] = set()


def covers(*names: str):
    """Mark a test as the kernel-vs-twin comparison of the kernels ``names``."""
    COVERED.update(names)
    return lambda f: f


def _public_kernels() -> set[str]:
    return {f"{mod_name}.{name}" for mod_name, mod in tw.KERNEL_MODULES.items()
            for name, obj in vars(mod).items()
            if isinstance(obj, CPUDispatcher) and not name.startswith("_")
            and obj.__module__ == mod.__name__}


def test_twin_registry___every_public_kernel___has_a_twin_and_a_comparison():
    kernels = _public_kernels()
    assert kernels, "no kernels found: the registry test would pass vacuously"
    assert sorted(kernels - set(tw.TWINS)) == [], "kernels without a registered twin"
    assert sorted(set(tw.TWINS) - kernels) == [], "twins registered for no kernel"
    assert sorted(kernels - COVERED) == [], "kernels no test compares with their twin"


def test_twin_registry___twins___take_the_kernels_parameters_and_are_plain_python():
    import inspect

    for key, twin in tw.TWINS.items():
        mod_name, name = key.split(".")
        kernel = getattr(tw.KERNEL_MODULES[mod_name], name)
        assert not isinstance(twin, CPUDispatcher), f"twin of {key} is compiled"
        assert (list(inspect.signature(twin).parameters)
                == list(inspect.signature(kernel.py_func).parameters)), key


@covers("block.probe_pass")
def test_probe_pass_kernel___metres_sums_and_nan_count___match_plain_numpy_twin():
    big = np.random.default_rng(0).standard_normal((4, 6000)).astype(np.float32)
    x = big[:3, 500:5500]   # rows of a window inside a longer block, as the batch passes them
    x[1, 7] = np.nan
    x[2, 9] = np.inf
    sc, off = np.array([1e-4, -2e-4, 1.0]), np.array([4e-4, 0.0, -1e-3])
    m1, m2 = np.empty(x.shape, np.float32), np.empty(x.shape, np.float32)
    a, b = np.empty((3, 3)), np.empty((3, 3))
    for k in range(3):
        block.probe_pass(x[k], sc[k], off[k], 100, 4000, m1[k], a, k)
        tw.probe_pass_py(x[k], sc[k], off[k], 100, 4000, m2[k], b, k)
    np.testing.assert_array_equal(m1, m2)
    np.testing.assert_allclose(a, b, rtol=1e-12)
    assert np.isnan(a[1, 0]) and a[1, 2] == 1 and a[0, 2] == 0
    assert a[2, 0] == np.inf and a[2, 2] == 0
    # and against the definition: the sums of the float64 metres
    np.testing.assert_allclose(a[0], [m1[0].astype(float).sum(),
                                      m1[0, 100:4000].astype(float).sum(), 0], rtol=1e-12)
    # the range clipped to the row
    block.probe_pass(x[0], 1.0, 0.0, -5, 10**6, m1[0], a, 0)
    assert a[0, 1] == pytest.approx(a[0, 0], rel=1e-12)


@covers("tach.edge_refine")
def test_edge_refine_kernel___matches_its_plain_python_twin():
    raw, _ = _tach(1234.5, tau_s=40.0, noise_v=0.005, rng=np.random.default_rng(1))
    y = raw + 4.8
    k = (np.flatnonzero((y[:-1] <= 1.5) & (y[1:] > 1.5)) + 1).astype(np.int64)
    k = np.concatenate(([3], k))          # one crossing too near the start: left alone
    s0 = np.clip((1.5 - y[k - 1]) / (y[k] - y[k - 1]), 0, 1)
    y[k[5] + 2] = np.nan                  # NaN inside the taps of one edge: left alone
    fast = tach.edge_refine(y, k, s0, 1.5, tach.EDGE_HALF_TAPS)
    slow = tw.edge_refine_py(y, k, s0, 1.5, tach.EDGE_HALF_TAPS)
    np.testing.assert_allclose(fast, slow, atol=1e-9)
    assert fast[0] == s0[0] and fast[5] == s0[5]
    assert np.any(np.abs(fast - s0) > 1e-3)   # the refinement did something


@covers("tach.edge_start")
def test_edge_start_kernel___matches_its_plain_python_twin():
    raw, _ = _tach(777.7, noise_v=0.005, rng=np.random.default_rng(2))
    y = raw + 4.8
    k = (np.flatnonzero((y[:-1] <= 1.5) & (y[1:] > 1.5)) + 1).astype(np.int64)
    k = np.concatenate(([1], k, [y.size - 1]))   # no cubic neighbours at the ends
    y[k[4] + 1] = np.nan                           # cubic impossible for one edge
    fast = tach.edge_start(y, k, 1.5)
    slow = tw.edge_start_py(y, k, 1.5)
    np.testing.assert_allclose(fast, slow, atol=1e-12)
    assert np.all((fast >= 0) & (fast <= 1))


@covers("tach.trigger_rises")
def test_trigger_rises_kernel___matches_its_twin_and_the_pulse_train_rules():
    rng = np.random.default_rng(7)
    for trial in range(150):
        n = int(rng.integers(1, 400))
        y = np.cumsum(rng.normal(0.0, 0.5, n))
        if trial % 3 == 0:
            y[rng.integers(0, n, 3)] = np.nan
        thr = float(rng.normal())
        hyst = float(abs(rng.normal(0.0, 0.5))) * (trial % 2)
        min_s = float(rng.integers(0, 6))
        fast = tach.trigger_rises(y, thr, hyst, min_s)
        slow = tw.trigger_rises_py(y, thr, hyst, min_s)
        np.testing.assert_array_equal(fast[0], slow[0])
        assert tuple(fast[1:]) == tuple(slow[1:])
        # and the rising edges of pulse_train's pulse train are the same samples
        p = pulse_train(y, TachSettings(offset_v=0.0, threshold_v=thr, hysteresis_v=hyst,
                                        min_pulse_s=min_s / FS), fs=FS)
        np.testing.assert_array_equal(np.flatnonzero(np.diff(p) > 0) + 1, fast[0])


@covers("tach.interval_median")
def test_interval_median_kernel___matches_its_twin_on_regular_and_holed_edges():
    t = np.cumsum(np.full(50, 1e-3)) + 1e-4 * np.sin(np.arange(50))
    for times in (t, np.delete(t, 20), np.insert(t, 10, t[10] + 2e-4)):
        assert tach.interval_median(times, 0.3) == tw.interval_median_py(times, 0.3)
    assert tach.interval_median(t, 0.3)[1] and not tach.interval_median(np.delete(t, 20), 0.3)[1]


@covers("tach.offset_count_nan")
def test_offset_count_nan_kernel___matches_twin():
    raw = np.array([-4.78, 0.0, np.nan, 0.01, np.nan, -4.8], dtype=np.float32)
    fast, slow = np.empty(raw.size), np.empty(raw.size)
    assert tach.offset_count_nan(raw, 4.8, fast) == tw.offset_count_nan_py(raw, 4.8, slow) == 2
    np.testing.assert_array_equal(fast, slow)
    assert fast[1] == 4.8 and fast[0] == np.float64(np.float32(-4.78)) + 4.8


@covers("tach.pulse_fit")
def test_pulse_fit_kernel___speed_and_change_match_plain_python_twin():
    # a 40 s coast-down at 1 kHz over 0.2 s (edges with 20 ns jitter), a missing pulse,
    # and the two- and three-edge limits
    rng = np.random.default_rng(3)
    k = np.arange(200)
    t = k / 1000.0 * (1 + k / 1000.0 / 80.0) + 2e-8 * rng.standard_normal(k.size)
    r = k.astype(np.int64)
    for tt, rr in ((t, r), (np.delete(t, 50), np.delete(r, 50)), (t[:3], r[:3]), (t[:2], r[:2])):
        fast = tach.pulse_fit(tt, rr)
        slow = tw.pulse_fit_py(tt, rr)
        assert fast[0] == pytest.approx(slow[0], rel=1e-12)
        if tt.size >= 3:
            assert fast[1] == pytest.approx(slow[1], rel=1e-6, abs=1e-9)
        else:
            assert math.isnan(fast[1]) and math.isnan(slow[1])
    # the coast-down's own change over the window: f = 1 kHz·(1 − t/40 s) -> about −5 Hz
    assert tach.pulse_fit(t, r)[1] == pytest.approx(-5.0, rel=0.02)


@covers("sync.design_fit")
def test_design_fit_kernel___gram_and_projections_match_plain_python_twin():
    # the fused kernel (design generated block by block, never stored) against the
    # direct per-sample-trig design; a strongly curved angle, 0.5X…6X, 1 to 4 signals
    coef = np.array([200.0, 199.5, -0.3, 0.01])
    rng = np.random.default_rng(5)
    for steps in (np.array([1, 2, 4, 6, 8, 10, 12], dtype=np.int64), np.array([1, 3], dtype=np.int64),
                  np.zeros(0, dtype=np.int64)):
        m = 3 + 2 * steps.size
        for k in (1, 4):
            x = (rng.standard_normal((k, N)) + np.sin(np.arange(N) * 0.01)).astype(np.float32)
            fast = np.empty((m, m + k))
            slow = np.empty((m, m + k))
            sync.design_fit(coef, 0.1, 0.1, 1 / FS, steps, 2, x, fast)
            tw.design_fit_py(coef, 0.1, 0.1, 1 / FS, steps, 2, x, slow)
            # Gram: float32 rounding of the design and float32 block sums, ~1e-8 of N
            np.testing.assert_allclose(fast[:, :m], slow[:, :m], rtol=0, atol=1e-7 * N)
            # projections: sums of ~N unit-size products, float32 block sums
            np.testing.assert_allclose(fast[:, m:], slow[:, m:], rtol=0, atol=1e-6 * N)
            np.testing.assert_array_equal(fast[:, :m], fast[:, :m].T)


@covers("linalg.spd_solve", "linalg.cheb_fit", "sync.angle_fit", "sync.fit_phasors")
def test_small_solve_kernels___cholesky_and_chebyshev_fit_match_numpy_twins():
    rng = np.random.default_rng(8)
    b = rng.standard_normal((17, 20_000)).astype(np.float32).astype(np.float64)
    a = b @ b.T
    rhs = rng.standard_normal((17, 4))
    np.testing.assert_allclose(linalg.spd_solve(a, rhs), tw.spd_solve_py(a, rhs),
                               rtol=1e-10, atol=1e-14)
    u = np.linspace(-1.0, 1.0, 401)
    r = 200.0 + 199.5 * u - 0.3 * (2 * u * u - 1) + 1e-3 * rng.standard_normal(u.size)
    for deg in (1, 2, 3, 6):
        c_fast, rms_fast = linalg.cheb_fit(u, r, deg)
        c_slow, rms_slow = tw.cheb_fit_py(u, r, deg)
        np.testing.assert_allclose(c_fast, c_slow, rtol=1e-9, atol=1e-10)
        assert rms_fast == pytest.approx(rms_slow, rel=1e-6)
    # the whole angle fit: a steady window stays at degree 3; a run-up 30 -> 150 Hz in
    # 0.2 s (revolutions quartic in time) needs a higher degree
    for t in (np.arange(200) / 1000.0 * (1 + np.arange(200) / 8e4),
              np.sqrt(np.arange(20) / 20.0) * 0.2 + 1e-3 * np.arange(20) ** 2 / 400):
        rr = np.arange(t.size, dtype=np.int64)
        fast = sync.angle_fit(t, rr, 0.002, 9)
        slow = tw.angle_fit_py(t, rr, 0.002, 9)
        assert fast[0].size == slow[0].size
        np.testing.assert_allclose(fast[0], slow[0], rtol=1e-9, atol=1e-9)
        assert fast[1:3] == pytest.approx(slow[1:3], rel=1e-15)
        assert fast[3] == pytest.approx(slow[3], rel=1e-6, abs=1e-12)
    assert sync.angle_fit(t, rr, 0.002, 9)[0].size > 4
    # solve + phasor assembly: a − i·b from the cosine/sine rows of each signal
    g = np.hstack([a, rhs])
    rows = np.array([3, 7], dtype=np.intp)
    fa = np.empty((4, 2), dtype=complex)
    fb = np.empty((4, 2), dtype=complex)
    sync.fit_phasors(g, 17, rows, fa)
    tw.fit_phasors_py(g, 17, rows, fb)
    np.testing.assert_allclose(fa, fb, rtol=1e-10, atol=1e-14)
    coef = np.linalg.solve(a, rhs)
    assert fa[2, 1] == pytest.approx(complex(coef[7, 2], -coef[8, 2]), rel=1e-10)


@covers("block.window_rows", "spectra.spectrum_finish")
def test_spectrum_kernels___window_rows_and_spectrum_finish___match_plain_numpy_twins():
    rng = np.random.default_rng(2)
    x = (rng.standard_normal((4, N)) * 1e-5 + 2e-4).astype(np.float32)
    w = np.hanning(N).astype(np.float32)
    a, b = np.empty_like(x), np.empty_like(x)
    ma, mb = np.empty(4), np.empty(4)
    block.window_rows(x, w, a, ma)
    tw.window_rows_py(x, w, b, mb)
    np.testing.assert_array_equal(a, b)                     # one float32 product per sample
    np.testing.assert_allclose(ma, mb, rtol=1e-12)          # float64 sums, order differs
    spec = np.fft.rfft(x).astype(np.complex64)
    wk = np.array([0, 1, N - 1 - N // 2], dtype=np.intp)
    wspec = np.array([1.0, -0.5, -0.5j], dtype=np.complex64)
    for means, halve in ((ma, True), (ma, False), (np.zeros(0), True)):
        fa, fb = np.empty(spec.shape, np.float32), np.empty(spec.shape, np.float32)
        sa, sb = spec.copy(), spec.copy()
        spectra.spectrum_finish(sa, 0.5, wk, wspec, means, halve, fa)
        tw.spectrum_finish_py(sb, 0.5, wk, wspec, means, halve, fb)
        np.testing.assert_allclose(fa, fb, rtol=1e-6)       # float32 sqrt vs hypot
        # the DC bin always halved, the last (Nyquist) bin only when asked
        np.testing.assert_allclose(fa[:, 0], 0.25 * np.abs(sa[:, 0]), rtol=1e-6)
        np.testing.assert_allclose(fa[:, -1], (0.25 if halve else 0.5) * np.abs(sa[:, -1]), rtol=1e-6)
        if means.size:   # the row means removed in the bins of the window's spectrum
            np.testing.assert_allclose(sa[:, 1], spec[:, 1] + 0.5 * ma.astype(np.float32), rtol=1e-5)
        else:
            np.testing.assert_array_equal(sa, spec)


@covers("spectra.hann_peaks")
def test_hann_peaks_kernel___matches_interpolate_peak_row_by_row():
    rng = np.random.default_rng(8)
    t = np.arange(N) / FS
    x = np.stack([a * np.cos(2 * np.pi * f * t) + 1e-3 * rng.standard_normal(N)
                  for a, f in ((2.0, 301.3), (0.5, 455.8), (1.0, 120.0))])
    f, amp = amplitude_spectrum(x, FS, precision="single")
    amp[2, 40] = np.nan                      # a NaN inside the band: no peak for that row
    fast, slow = np.empty((3, 2)), np.empty((3, 2))
    spectra.hann_peaks(f, amp, 20, 200, fast)
    tw.hann_peaks_py(f, amp, 20, 200, slow)
    # the twin forms α from float32 amplitudes in float32, the kernel in float64
    np.testing.assert_allclose(fast, slow, rtol=1e-7)
    assert fast[0] == pytest.approx((301.3, 2.0), rel=1e-4)
    assert fast[1] == pytest.approx((455.8, 0.5), rel=1e-4)
    assert np.isnan(fast[2]).all()




def _pair_rfft(seed: int, dtype: type = np.float32) -> tuple[np.ndarray, np.ndarray]:
    """One-sided transforms of a noisy forward 1X with a backward sub-synchronous whirl."""
    rng = np.random.default_rng(seed)
    t = np.arange(N) / FS
    w = np.hanning(N)
    x = 3.0 * np.cos(2 * np.pi * 301.3 * t) + 0.4 * np.cos(2 * np.pi * 122.7 * t)
    y = 3.0 * np.sin(2 * np.pi * 301.3 * t) - 0.4 * np.sin(2 * np.pi * 122.7 * t)
    xw = ((x + 0.01 * rng.standard_normal(N)) * w).astype(dtype)
    yw = ((y + 0.01 * rng.standard_normal(N)) * w).astype(dtype)
    return np.fft.rfft(xw).astype(np.result_type(dtype, np.complex64)), \
        np.fft.rfft(yw).astype(np.result_type(dtype, np.complex64))


@covers("spectra.full_amp")
def test_full_amp_kernel___matches_numpy_twin_to_an_ulp_both_layouts_and_precisions():
    for n in (N, N - 1):                          # even and odd lengths: the 0 Hz bin moves
        xf, yf = _pair_rfft(4)
        xf, yf = xf[None, : n // 2 + 1], yf[None, : n // 2 + 1]
        fast, slow = np.empty((1, n), np.float32), np.empty((1, n), np.float32)
        spectra.full_amp(xf, yf, np.float32(0.5 * n), fast)
        tw.full_amp_py(xf, yf, 0.5 * n, slow)
        # NumPy's complex64 |.| is within 1 ulp of the correctly rounded modulus ...
        np.testing.assert_allclose(fast, slow, rtol=2.5e-7, atol=0)
        # ... which the kernel forms exactly: the same float32 sums, a float64 sqrt
        z = xf + 1j * yf
        exact = np.sqrt(z.real.astype(float) ** 2 + z.imag.astype(float) ** 2).astype(np.float32)
        np.testing.assert_array_equal(fast[0, n // 2:], exact[0, : n - n // 2] / np.float32(0.5 * n))
    xf, yf = _pair_rfft(5, np.float64)
    fast, slow = np.empty((1, N)), np.empty((1, N))
    spectra.full_amp(xf[None], yf[None], 0.5 * N, fast)
    tw.full_amp_py(xf[None], yf[None], 0.5 * N, slow)
    np.testing.assert_allclose(fast, slow, rtol=1e-15, atol=0)   # sqrt vs hypot: an ulp or two
    k = N // 2 + int(round(301.3 * N / FS))       # the forward 1X is on the positive side
    assert fast[0, k] > 2.0 and fast[0, N // 2 - (k - N // 2)] < 0.1


@covers("spectra.whirl_search")
def test_whirl_search_kernel___matches_twin_on_tones_ties_nan_and_an_empty_band():
    xf, yf = _pair_rfft(6)
    amp = np.empty((1, N), np.float32)
    spectra.full_amp(xf[None], yf[None], np.float32(0.5 * N), amp)
    row = amp[0]
    freq = np.fft.fftshift(np.fft.fftfreq(N, 1.0 / FS))
    z = N // 2
    cases = [(row, 30.0, 270.0, True), (row, 30.0, 270.0, False), (row, 400.0, 300.0, True)]
    tie = row.copy()
    tie[z + 40], tie[z - 40] = 1.0, 1.0          # equal forward and backward maxima
    nan = row.copy()
    nan[z - 30] = np.nan                         # a NaN in the backward band wins its argmax
    cases += [(tie, 30.0, 270.0, True), (nan, 30.0, 270.0, True)]
    for r, lo, hi, hann in cases:
        fast, slow = np.full(4, -1.0), np.full(4, -1.0)
        got = spectra.whirl_search(freq, r, z, lo, hi, hann, fast)
        assert got == tw.whirl_search_py(freq, r, z, lo, hi, hann, slow)
        np.testing.assert_allclose(fast, slow, rtol=1e-7)     # α in float32 vs float64
    assert not spectra.whirl_search(freq, row, z, 400.0, 300.0, True, fast)
    spectra.whirl_search(freq, row, z, 30.0, 270.0, True, fast)
    assert fast[2] == pytest.approx(-122.7, abs=0.01) and fast[3] == pytest.approx(0.4, rel=1e-3)


@covers("spectra.band_medians")
def test_band_medians_kernel___equals_numpy_median_odd_even_nan_and_too_few_bins():
    rng = np.random.default_rng(9)
    freq = np.arange(2001) * 5.0
    amp32 = rng.rayleigh(1e-6, (3, 2001)).astype(np.float32)
    amp32[2, 530] = np.nan
    for amp in (amp32, amp32.astype(np.float64)):
        for k0, k1, fc, near in ((480, 561, 2600.0, 20.0), (480, 560, 2600.0, 20.0),
                                 (480, 561, 2600.0, 0.0), (500, 510, 2525.0, 20.0)):
            fast, slow = np.full(3, -1.0), np.full(3, -1.0)
            n = spectra.band_medians(freq, amp, k0, k1, fc, near, fast)
            assert n == tw.band_medians_py(freq, amp, k0, k1, fc, near, slow)
            np.testing.assert_array_equal(fast, slow)   # a median selects: no rounding
            if n < 8:
                assert (fast == -1.0).all()
            else:
                assert np.isnan(fast[2]) and np.isfinite(fast[:2]).all()


@covers("block.level_span")
def test_level_span_kernel___matches_twin_on_float32_pulses_nan_flat_and_empty_input():
    rng = np.random.default_rng(10)
    pulses = np.where(np.sin(np.arange(N) * 0.07) > 0, 5.0, 0.0) + 0.01 * rng.standard_normal(N)
    ramp = np.linspace(-1.0, 1.0, 1001)
    ramp[::97] = np.nan
    edge = np.array([0.0, 0.5, 4.5, 5.0], dtype=np.float32)   # 0.5 and 4.5: exactly on a bound
    cases = [pulses.astype(np.float32), pulses, ramp, ramp.astype(np.float32), edge,
             np.full(10, 2.0), np.full(5, np.nan), np.zeros(0)]
    for x in cases:
        fast = block.level_span(x, 0.1)
        slow = tw.level_span_py(x, 0.1)
        np.testing.assert_array_equal(np.array(fast[:2]), np.array(slow[:2]))
        assert fast[2] == slow[2]
    assert 780 < block.level_span(ramp, 0.1)[2] < 800       # 80 % of 1001 samples, less the NaNs
    assert block.level_span(edge, 0.1)[2] == 0
