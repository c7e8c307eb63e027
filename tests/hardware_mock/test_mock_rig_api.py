"""SimulatedRig's interface: channels, read/stream arguments, real-time pacing, noise."""

from __future__ import annotations

import dataclasses
import threading
import time

import numpy as np
import pytest

from hardware_mock import SCENARIOS, TILE, SimulatedRig
from postproc.model import RIG_ZETA_DEG


def test_channels___rig_channel_map_with_the_mocks_gains_and_inversion():
    rig = SimulatedRig("coastdown", spare_channels=2)
    names = [c.name for c in rig.channels]
    assert names == ["FH", "FV", "RH", "RV", "TACH", "AI5", "AI6"]
    assert rig.n_channels == 7
    sc = rig.scenario
    for r, ch in enumerate(rig.channels[:4]):
        assert ch.inverted == ch.role.endswith("H")
        assert ch.probe_gain_v_per_m == pytest.approx(sc.probe_gain_v_per_mm[r] * 1e3)
        assert ch.sensor_angle_deg == RIG_ZETA_DEG[ch.role]
        assert ch.physical_channel == f"Dev1/ai{r}"


def test_channels___at_rest___volts_give_the_gap_and_zero_displacement():
    sc = dataclasses.replace(SCENARIOS["coastdown"], probe_noise_um=0.0, runout_1x_um=(0.0, 0.0),
                             runout_2x_um=(0.0, 0.0))
    rig = SimulatedRig(sc)
    v = rig.read(0, 100)  # pre-roll: at rest
    for r, ch in enumerate(rig.channels[:4]):
        # a negative proximitor voltage proportional to the gap (~ -4.9 V at 0.45 mm)
        assert np.allclose(v[r], -sc.probe_gap_mm[r] * sc.probe_gain_v_per_mm[r], atol=1e-12)
        assert np.allclose(ch.gap_m(v[r]), sc.probe_gap_mm[r] * 1e-3, rtol=1e-12)
        assert np.allclose(ch.to_displacement_m(v[r]), 0.0, atol=1e-15)


def test_channels___horizontal_volts_fall_and_vertical_rise_with_plus_x_plus_y():
    rig = SimulatedRig("dwell")
    pc = rig.model.probes
    dx = 1e-6
    assert rig.model.probe_volts(np.array([dx]), 0)[0] - pc[0].rest_v < 0  # FH at −X: gap grows
    assert rig.model.probe_volts(np.array([dx]), 1)[0] - pc[1].rest_v > 0  # FV at +Y: gap shrinks
    for r, ch in enumerate(rig.channels[:4]):
        v = rig.model.probe_volts(np.array([dx]), r)
        assert ch.to_displacement_m(v)[0] == pytest.approx(dx, rel=1e-9)


def test_spare_channels___white_noise_of_the_stated_rms_only():
    rig = SimulatedRig("dwell", spare_channels=3)
    v = rig.read(100_000, 50_000)
    for row in v[5:]:
        assert abs(row.mean()) < 5 * 1e-3 / np.sqrt(row.size)
        assert row.std() == pytest.approx(1e-3, rel=0.03)
    assert not np.array_equal(v[5], v[6])


@pytest.mark.parametrize(("start", "n", "match"), [(-1, 10, "start"), (0, -1, "n"),
                                                    (1.5, 10, "start"), (True, 10, "start")])
def test_read___bad_arguments___raise_naming_them(start, n, match):
    rig = SimulatedRig("dwell")
    with pytest.raises(ValueError, match=rf"read\(\): {match} must be an int >= 0"):
        rig.read(start, n)


def test_read___zero_samples_and_beyond_the_end___shapes_and_rest():
    rig = SimulatedRig("coastdown_short")
    assert rig.read(5, 0).shape == (5, 0)
    far = rig.read(rig.n_samples * 3, 10)
    assert far.shape == (5, 10) and np.all(np.abs(far[4] + 4.78) < 0.1)


def test_stream___blocks_cover_the_range_with_a_short_last_block():
    rig = SimulatedRig("coastdown_short")
    blocks = list(rig.stream(30_000, start=10, stop=100_010))
    assert [b[0] for b in blocks] == [10, 30_010, 60_010, 90_010]
    assert [b[1].shape[1] for b in blocks] == [30_000, 30_000, 30_000, 10_000]
    whole = np.concatenate([b for _, b in blocks], axis=1)
    assert np.array_equal(whole, rig.read(10, 100_000))
    full = list(SimulatedRig("coastdown_short").stream(1_000_000))
    assert sum(b.shape[1] for _, b in full) == rig.n_samples
    with pytest.raises(ValueError, match="block_samples must be > 0"):
        next(rig.stream(0))
    with pytest.raises(ValueError, match="need 0 <= start <= stop"):
        next(rig.stream(10, start=50, stop=20))


def test_stream_realtime___released_on_schedule_without_drift():
    rig = SimulatedRig("coastdown_short")
    fs = rig.sample_rate_hz
    block = 2_000  # 20 ms
    dt = block / fs
    t_call = time.monotonic()
    released = np.array([time.monotonic() for _ in rig.stream(block, realtime=True,
                                                                stop=40 * block)])
    due_k = dt * np.arange(1, released.size + 1)  # block k is due (k+1)·dt after the reference
    # never early: the reference is taken after the call, so release_k >= t_call + due_k
    assert np.all(released - t_call >= due_k - 1e-3)
    # No drift: all due times count from one reference (estimated as the one that makes
    # the earliest block exactly on time), so after any scheduling hiccup (tens of ms on a
    # loaded 2-core machine) the stream catches up; drift would make all later blocks
    # late.  The best of the last 10 blocks must be on time within 20 ms.
    late = released - due_k
    late -= late.min()
    assert late[-10:].min() < 0.02, late[-10:]


def test_stream_realtime___slow_first_block___does_not_start_a_backlog():
    # a fresh rig pays one-time costs (kernel cache, noise bank) on its first read; the
    # stream's clock starts when the first block is ready, so no burst follows
    rig = SimulatedRig("coastdown_short", seed=11)
    t0 = time.monotonic()
    released = np.array([time.monotonic() for _ in rig.stream(1_000, realtime=True,
                                                                stop=5_000)])
    assert released[0] - t0 >= 0.01 - 1e-3  # block 0 waits its 10 ms after being ready
    # then ~10 ms apart, not a catch-up burst (median: one late wake-up may shorten the next)
    assert np.median(np.diff(released)) > 0.008
    assert released[-1] - t0 >= 0.05 - 1e-3


def test_read___concurrent_threads___same_values_as_a_single_reader():
    rig = SimulatedRig("coastdown")
    starts = [int(s) for s in np.linspace(0, 3_000_000, 12)]
    ref = {s: SimulatedRig("coastdown").read(s, 3 * TILE + 17) for s in starts}
    got: dict[int, np.ndarray] = {}

    def work(ss):
        for s in ss:
            got[s] = rig.read(s, 3 * TILE + 17)

    threads = [threading.Thread(target=work, args=(starts[k::3],)) for k in range(3)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    for s in starts:
        assert np.array_equal(got[s], ref[s])


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("mode", ["bank", "independent"])
def test_noise___gaussian_white_unit_and_independent_between_channels_and_tiles(mode, seed):
    rig = SimulatedRig("dwell", noise=mode, spare_channels=1, seed=seed)
    tiles = [rig._noise_tile(m, c) for m in range(40) for c in range(6)]
    x = np.concatenate(tiles)
    n = x.size  # ~2e6
    assert abs(x.mean()) < 5 / np.sqrt(n)
    assert x.std() == pytest.approx(1.0, abs=5 * np.sqrt(2 / n))
    kurt = np.mean(x**4) / np.mean(x**2) ** 2
    assert kurt == pytest.approx(3.0, abs=5 * np.sqrt(96 / n))  # Gaussian, not uniform/sum
    for lag in (1, 2, 3, 100):
        assert abs(np.corrcoef(x[:-lag], x[lag:])[0, 1]) < 5 / np.sqrt(n)
    # zero-lag correlation between channels of the same tile and between neighbouring tiles
    a = np.array(tiles).reshape(40, 6, TILE)
    for c1, c2 in ((0, 1), (0, 4), (2, 5)):
        rho = np.corrcoef(a[:, c1].ravel(), a[:, c2].ravel())[0, 1]
        assert abs(rho) < 5 / np.sqrt(40 * TILE)
    rho_t = np.corrcoef(a[:-1, 0].ravel(), a[1:, 0].ravel())[0, 1]
    assert abs(rho_t) < 5 / np.sqrt(39 * TILE)


def test_noise___same_seed_same_noise_whatever_the_mode_instance():
    a = SimulatedRig("dwell", seed=7)._noise_tile(5, 2)
    b = SimulatedRig("dwell", seed=7)._noise_tile(5, 2)
    c = SimulatedRig("dwell", seed=8)._noise_tile(5, 2)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_numpy_reference_path___same_volts_as_the_kernel_path():
    a = SimulatedRig("coastdown_faults", seed=2).read(3_000_000, 10_000)
    from hardware_mock._kernels._twins import synthesise_reference

    b = SimulatedRig("coastdown_faults", seed=2, synthesise=synthesise_reference).read(3_000_000,
                                                                                       10_000)
    assert np.max(np.abs(a - b)) < 1e-9


def test_bench_mock___short_run___prints_rates_and_the_truth_check(capsys):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_mock.py"
    spec = importlib.util.spec_from_file_location("bench_mock", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--seconds", "0.5", "--pacing-seconds", "0.2"]) == 0
    out = capsys.readouterr().out
    assert "5 ch @ 100 kS/s, compiled kernel, bank noise" in out
    assert "target >= 100x real time" in out
    line = next(x for x in out.splitlines() if x.startswith("check:"))
    assert abs(float(line.split("noise of ")[1].split()[0]) - 0.150) < 0.01


def test_docstring_examples___of_the_mock_modules___run_and_pass():
    import doctest

    import hardware_mock
    import hardware_mock.profile
    import hardware_mock.rig

    for mod in (hardware_mock, hardware_mock.profile, hardware_mock.rig):
        res = doctest.testmod(mod)
        assert res.attempted > 0 and res.failed == 0, mod.__name__
