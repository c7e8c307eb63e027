"""Speed sweeps on local processes and on a real Dask cluster (sim_bridge.sweep).

The parallel machinery is tested with a small deterministic test double of
``simulate_speed`` defined here (a closed-form 1-DOF imbalance response, so
results are known exactly); end-to-end tests with the real solver are in
test_sweep_cli.py.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass

import numpy as np
import pytest

from sim_bridge import sweep
from sim_bridge.orbit import SpeedRun


@dataclass(frozen=True)
class DoubleParams:
    """Parameters of the test double: a 1-DOF rotor with natural frequency and damping."""

    natural_hz: float = 400.0
    zeta: float = 0.1
    imbalance_m: float = 1.7e-6


def double_simulate(
    params: DoubleParams,
    speed_rpm: float,
    *,
    revs: int = 200,
    keep_revs: int = 20,
    samples_per_rev: int | None = None,
) -> SpeedRun:
    """Test double of simulate_speed: the steady 1-DOF imbalance response, in closed form.

    Sums many terms so its float result depends on the arithmetic order (a
    different evaluation path in another process would show up).
    """
    spr = samples_per_rev or 50
    f = speed_rpm / 60.0
    r = f / params.natural_hz
    h = params.imbalance_m * r * r / complex(1 - r * r, 2 * params.zeta * r)
    omega = 2 * math.pi * f
    t = (revs - keep_revs + np.arange(keep_revs * spr) / spr) / f
    z = h * np.exp(1j * omega * t)
    for k in range(2, 40):  # tiny harmonics: make the arithmetic non-trivial
        z = z + h * 1e-3 / k**2 * np.exp(1j * k * omega * t + 0.1 * k)
    zeros = np.zeros_like(t)
    return SpeedRun(
        speed_rpm=float(speed_rpm),
        t_s=t,
        rotor_x_m=z.real + 3e-6,
        rotor_y_m=z.imag,
        shell_x_m=zeros,
        shell_y_m=zeros,
        pad_tilt_rad=np.zeros((4, t.size)),
        pad_defl_m=np.zeros((4, t.size)),
        min_film_m=float(20e-6 - abs(h)),
        growth_m=0.0,
        status="ok",
        message="",
    )


SPEEDS = [6_000.0, 18_000.0, 24_000.0, 30_000.0, 60_000.0]


def assert_runs_identical(a: list, b: list) -> None:
    assert [r.speed_rpm for r in a] == [r.speed_rpm for r in b]
    for ra, rb in zip(a, b, strict=True):
        # Bitwise: the same deterministic function on the same machine and numpy build,
        # only in another process, must give the same bits.
        np.testing.assert_array_equal(ra.t_s, rb.t_s)
        np.testing.assert_array_equal(ra.rotor_x_m, rb.rotor_x_m)
        np.testing.assert_array_equal(ra.rotor_y_m, rb.rotor_y_m)
        assert ra.min_film_m == rb.min_film_m
        assert ra.status == rb.status


def test_run_sweep___two_local_processes___same_runs_in_speed_order_as_in_process() -> None:
    params = DoubleParams()
    serial = sweep.run_sweep(
        params, SPEEDS, revs=30, keep_revs=5, workers=1, progress=False, simulate=double_simulate
    )
    parallel = sweep.run_sweep(
        params, SPEEDS, revs=30, keep_revs=5, workers=2, progress=False, simulate=double_simulate
    )
    assert [r.speed_rpm for r in parallel] == SPEEDS
    assert_runs_identical(serial, parallel)
    # And the in-process result is the double itself (no reordering or mix-up of speeds).
    direct = double_simulate(params, 24_000.0, revs=30, keep_revs=5)
    np.testing.assert_array_equal(serial[2].rotor_x_m, direct.rotor_x_m)


@pytest.fixture(scope="module")
def dask_cluster():
    # dashboard_address=None would still start the scheduler's HTTP server, on
    # 0.0.0.0:8787 (a clash with any other cluster, and not loopback): a random
    # loopback port keeps every listening socket on 127.0.0.1.
    import distributed  # a dependency of the project: never skipped
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address="127.0.0.1:0",
    ) as cluster:
        yield cluster


def test_run_sweep___dask_localcluster_on_loopback___identical_to_local_processes(
    dask_cluster,
) -> None:
    params = DoubleParams(natural_hz=350.0)
    local = sweep.run_sweep(
        params, SPEEDS, revs=30, keep_revs=5, workers=2, progress=False, simulate=double_simulate
    )
    seen: list[tuple[int, int, float]] = []
    on_dask = sweep.run_sweep(
        params,
        SPEEDS,
        revs=30,
        keep_revs=5,
        scheduler=dask_cluster.scheduler_address,
        progress=lambda done, total, run: seen.append((done, total, run.speed_rpm)),
        simulate=double_simulate,
    )
    assert_runs_identical(local, on_dask)
    assert [d for d, _, _ in seen] == [1, 2, 3, 4, 5]
    assert {t for _, t, _ in seen} == {5}
    assert sorted(s for _, _, s in seen) == SPEEDS


def test_run_sweep___unreachable_scheduler___connection_error_naming_address() -> None:
    with pytest.raises(ConnectionError, match="127.0.0.1:9"):
        sweep.run_sweep(
            DoubleParams(),
            [6000.0],
            revs=2,
            keep_revs=1,
            scheduler="tcp://127.0.0.1:9",
            connect_timeout_s=1.0,
            progress=False,
            simulate=double_simulate,
        )


def test_run_sweep___progress_bar_off_a_terminal___quiet() -> None:
    stream = io.StringIO()
    bar = sweep.ProgressBar(len(SPEEDS), stream=stream)
    sweep.run_sweep(
        DoubleParams(), SPEEDS, revs=4, keep_revs=2, workers=1, progress=bar,
        simulate=double_simulate,
    )
    assert stream.getvalue() == ""


def test_run_sweep___progress_bar_enabled___tqdm_counts_and_last_run() -> None:
    stream = io.StringIO()
    bar = sweep.ProgressBar(len(SPEEDS), stream=stream, enabled=True)
    sweep.run_sweep(
        DoubleParams(), SPEEDS, revs=4, keep_revs=2, workers=1, progress=bar,
        simulate=double_simulate,
    )
    text = stream.getvalue()
    assert "5/5" in text and "last: 60.0 krpm ok" in text


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"revs": 0}, "revs must be a positive integer"),
        ({"revs": 10, "keep_revs": 11}, r"keep_revs must be an integer in 1\.\.revs"),
        ({"workers": 0}, "workers must be a positive integer"),
    ],
)
def test_run_sweep___bad_arguments___value_error_naming_them(kwargs, match) -> None:
    with pytest.raises(ValueError, match=match):
        sweep.run_sweep(DoubleParams(), SPEEDS, progress=False, simulate=double_simulate, **kwargs)


def test_run_sweep___negative_speed___value_error() -> None:
    with pytest.raises(ValueError, match="speeds_rpm must be > 0"):
        sweep.run_sweep(DoubleParams(), [1000.0, -5.0], progress=False, simulate=double_simulate)


def test_parse_speeds_krpm___range_list_and_bad_text() -> None:
    assert sweep.parse_speeds_krpm("5:140:2")[:2] == [5000.0, 7000.0]
    assert len(sweep.parse_speeds_krpm("5:140:2")) == 68  # 5, 7, …, 139
    assert sweep.parse_speeds_krpm("10:12:1") == [10_000.0, 11_000.0, 12_000.0]
    assert sweep.parse_speeds_krpm("0.5:0.7:0.1") == [500.0, 600.0, 700.0]
    assert sweep.parse_speeds_krpm("60,80") == [60_000.0, 80_000.0]
    for bad in ("5:1:1", "5:10", "a:b:c", "5:10:0", "-1"):
        with pytest.raises(ValueError, match="--speeds-krpm"):
            sweep.parse_speeds_krpm(bad)


def test_write_sweep_outputs___one_failed_run___nan_row_with_its_status_others_exact(
    tmp_path,
) -> None:
    from dataclasses import replace

    params = DoubleParams()
    runs = [double_simulate(params, s, revs=30, keep_revs=12) for s in (12_000.0, 36_000.0)]
    bad = double_simulate(params, 24_000.0, revs=30, keep_revs=12)
    bad = replace(bad, rotor_x_m=np.full_like(bad.rotor_x_m, np.nan), status="error",
                  message="solver diverged")
    files = sweep.write_sweep_outputs([runs[0], bad, runs[1]], tmp_path)
    assert {p.name for p in files} >= {"sweep.h5", "summary.csv", "bode_1X.png"}
    with (tmp_path / "summary.csv").open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["speed_rpm"]) for r in rows] == [12_000.0, 24_000.0, 36_000.0]
    assert [r["status"] for r in rows] == ["ok", "error", "ok"]
    assert rows[1]["amp_1x_x_um"] == "nan" and rows[1]["major_1x_um"] == "nan"
    # The double's rotor is a forward circle of radius |h| (+ 1e-3 harmonics): the
    # summary's 1X must be |h| on both axes to the estimator's 0.1 % (its 0.5X…6X
    # model absorbs the harmonics).
    for r, speed in zip((rows[0], rows[2]), (12_000.0, 36_000.0), strict=True):
        ratio = speed / 60.0 / params.natural_hz
        h = params.imbalance_m * ratio**2 / abs(complex(1 - ratio**2, 2 * params.zeta * ratio))
        assert float(r["amp_1x_x_um"]) == pytest.approx(h * 1e6, rel=1e-3)
        assert float(r["amp_1x_y_um"]) == pytest.approx(h * 1e6, rel=1e-3)
        assert float(r["major_1x_um"]) == pytest.approx(h * 1e6, rel=1e-3)
        assert r["forward"] == "True"
        assert float(r["min_film_um"]) == pytest.approx((20e-6 - h) * 1e6, rel=1e-5)
