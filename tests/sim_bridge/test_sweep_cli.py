"""``rigsim sweep`` end to end with the real solver (short sweep, small grid, few revs).

Checks, each against an independent computation:

* summary.csv's 1X amplitudes equal a direct least-squares fit of the
  simulator's own model-frame rotor motion (X_rig = ỹ, Y_rig = −x̃);
* ``postproc process`` reads the sweep recording unchanged (every window ok) and
  its sync.csv agrees with summary.csv;
* a real Dask ``LocalCluster`` on loopback returns the same runs, bit for bit,
  as the local run.
"""

from __future__ import annotations

import argparse
import csv
import math

import numpy as np
import pytest

from sim_bridge import sweep
from sim_bridge.params import apply_overrides, load_config

# A small, fast case: 7 × 4 grid per half pad, 40 revolutions.  Whether a speed
# whirls or touches down is the solver's business (tested in its own files); these
# tests check what the sweep makes of whatever the runs are, against the runs.
SMALL = ["grid.n_theta=7", "grid.n_z=4"]
SPEEDS = [20_000.0, 120_000.0, 140_000.0]


def run_cli(argv: list[str]) -> int:
    try:
        from sim_bridge.cli import main
    except ImportError:  # simcore's cli not there yet: the same subparser on its own
        parser = argparse.ArgumentParser(prog="rigsim")
        sweep.add_subparser(parser.add_subparsers(dest="command", required=True))
        args = parser.parse_args(argv)
        return int(args.func(args) or 0)
    return int(main(argv) or 0)


def sweep_argv(out) -> list[str]:
    argv = ["sweep", "rig", "--speeds-krpm", "20,120,140", "--out", str(out), "--revs", "40",
            "--keep-revs", "12", "--no-progress"]
    for s in SMALL:
        argv += ["--set", s]
    return argv


@pytest.fixture(scope="module")
def sweep_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    assert run_cli([*sweep_argv(out), "--workers", "1"]) == 0
    with (out / "summary.csv").open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    return out, rows


def _lsq_1x(t: np.ndarray, x: np.ndarray, omega: float) -> float:
    """0-pk amplitude of the ω component of x by least squares on the model-frame samples.

    Same signal model as postproc's default estimator (orders 0.5X…6X and a
    quadratic drift, so a residual transient does not leak into 1X), but an
    independent implementation: the simulator's own time base and samples, no
    tach, no resampling, no rig frame, no float32 storage.
    """
    tc = (t - t.mean()) / (t.max() - t.min())
    cols = [np.ones_like(t), tc, tc * tc]
    for n in (0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0):
        cols += [np.cos(n * omega * t), np.sin(n * omega * t)]
    c, *_ = np.linalg.lstsq(np.column_stack(cols), x, rcond=None)
    return float(math.hypot(c[5], c[6]))


def test_rigsim_sweep___outputs___recording_summary_and_figures(sweep_out) -> None:
    out, rows = sweep_out
    for name in ("bode_1X.png", "cascade_FH.png", "cascade_FV.png"):
        assert (out / name).stat().st_size > 20_000, name  # a drawn figure
    assert (out / "sweep.h5").exists()
    for col in ("speed_rpm", "amp_1x_x_um", "amp_1x_y_um", "major_1x_um", "amp_subsync_um",
                "whirl_ratio", "min_film_um", "status"):
        assert col in rows[0]
    assert [float(r["speed_rpm"]) for r in rows] == SPEEDS
    assert {r["status"] for r in rows} <= {"ok", "contact", "unstable"}
    for r in rows:
        if r["status"] != "ok":
            continue
        assert 0 < float(r["min_film_um"]) < 33.0  # inside the clearance
        # The 1X orbit of this loaded bearing is an ellipse: major ≥ each axis.
        assert float(r["major_1x_um"]) >= max(float(r["amp_1x_x_um"]),
                                              float(r["amp_1x_y_um"])) * (1 - 1e-6)


def test_rigsim_sweep___summary_1x___matches_direct_fit_of_the_model_frame_run(sweep_out) -> None:
    from sim_bridge.orbit import simulate_speed

    _, rows = sweep_out
    params = apply_overrides(load_config("rig"), SMALL)
    n_ok = 0
    for r in rows:
        speed = float(r["speed_rpm"])
        run = simulate_speed(params, speed, revs=40, keep_revs=12)
        assert r["status"] == run.status, speed  # passed through from the run
        assert float(r["min_film_um"]) == pytest.approx(run.min_film_m * 1e6, rel=1e-5)
        if run.status != "ok":  # a growing or truncated orbit has no steady 1X
            continue
        n_ok += 1
        omega = 2 * math.pi * speed / 60.0
        amp_x = _lsq_1x(run.t_s, run.rotor_y_m, omega) * 1e6  # X_rig = ỹ
        amp_y = _lsq_1x(run.t_s, run.rotor_x_m, omega) * 1e6  # Y_rig = −x̃
        # Differences: the estimator fits between the first and last tach edge of the
        # resampled window (the direct fit uses every kept sample) -- 0.5 % covers it.
        assert float(r["amp_1x_x_um"]) == pytest.approx(amp_x, rel=0.005), speed
        assert float(r["amp_1x_y_um"]) == pytest.approx(amp_y, rel=0.005), speed
        # Mean position, Y_rig = −x̃ (x̃ along gravity).  postproc averages over the
        # whole revolutions between the first and the last tach edge (imbalance at
        # −X_rig, ωt ≡ 270°); the direct mean takes the same revolutions of the run's
        # own samples.  amp/600 covers the different sampling of the two (100 per rev
        # vs 100 kHz) at the window ends.
        rev = (omega * run.t_s - 1.5 * math.pi) / (2 * math.pi)
        inside = (rev >= math.ceil(rev[0])) & (rev < math.floor(rev[-1]))
        assert float(r["mean_y_um"]) == pytest.approx(
            -np.mean(run.rotor_x_m[inside]) * 1e6, abs=amp_y / 600)
    assert n_ok >= 1  # at least the 20 krpm run (gas bearings are stable at low speed)


def test_rigsim_sweep___well_above_critical___compensated_phase_near_minus_180(sweep_out) -> None:
    # docs/simulator.md: well above the critical speed (~17 krpm on this rig) the rotor
    # lags the imbalance by ~180°; through the whole chain (solver, rig frame, synthetic
    # tach, postproc sync and ζ compensation) both probes must read ≈ −180°.  15° allows
    # for the film's damping-induced lead that the physics leaves at 120–140 krpm.
    _, rows = sweep_out
    high = [r for r in rows if float(r["speed_rpm"]) >= 120_000 and r["status"] == "ok"]
    assert high, "no stable run above 120 krpm to check"
    for r in high:
        for key in ("phase_comp_1x_x_deg", "phase_comp_1x_y_deg"):
            assert float(r[key]) == pytest.approx(-180.0, abs=15.0), (r["speed_rpm"], key)


def test_postproc_process___sweep_recording___every_window_ok_and_same_1x(sweep_out) -> None:
    from postproc.batch import process_inputs
    from postproc.results import ProcessOptions

    out, rows = sweep_out
    status, results = process_inputs([out / "sweep.h5"], out / "processed",
                                     ProcessOptions(figures=False), progress_bar=False)
    assert status == 0
    assert [w.status for w in results[0].windows] == ["ok"] * len(rows)
    with (out / "processed" / "sync.csv").open(encoding="utf-8") as fh:
        sync = [s for s in csv.DictReader(fh) if s["channel"] == "FH" and float(s["order"]) == 1]
    np.testing.assert_allclose([float(s["amp_um"]) for s in sync],
                               [float(r["amp_1x_x_um"]) for r in rows], rtol=1e-5)


@pytest.fixture(scope="module")
def dask_cluster():
    # dashboard_address=None would still start the scheduler's HTTP server, on
    # 0.0.0.0:8787 (a clash with any other cluster, and not loopback): a random
    # loopback port keeps every listening socket on 127.0.0.1.
    import distributed  # a dependency of the project: never skipped
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address="127.0.0.1:0") as cluster:
        yield cluster


def test_run_sweep___real_solver_on_dask_localcluster___equal_to_local_run_to_roundoff(
    dask_cluster,
) -> None:
    params = apply_overrides(load_config("rig"), SMALL)
    speeds = [30_000.0, 110_000.0]
    kw = {"revs": 20, "keep_revs": 5, "progress": False}
    # In-process local run: the process pool itself is compared bitwise with in-process
    # runs in test_sweep.py; spawning two more numba processes here would only cost time.
    local = sweep.run_sweep(params, speeds, workers=1, **kw)
    remote = sweep.run_sweep(params, speeds, scheduler=dask_cluster.scheduler_address, **kw)
    for a, b in zip(local, remote, strict=True):
        # Same inputs, same machine. Not bitwise: the fastmath kernels compiled fresh in
        # one process and loaded from numba's cache in another are linked (inlined)
        # differently, which reorders floating-point sums (measured: 2e-11 relative on a
        # cold cache, 0 on a warm one). 1e-9 relative is round-off, 1e7 below the 1 %
        # convergence tolerance of the solver; a scheduling or input error is far larger.
        assert a.speed_rpm == b.speed_rpm and a.status == b.status
        np.testing.assert_array_equal(a.t_s, b.t_s)
        scale = np.max(np.abs(a.rotor_x_m))
        np.testing.assert_allclose(a.rotor_x_m, b.rotor_x_m, rtol=0, atol=1e-9 * scale)
        np.testing.assert_allclose(a.rotor_y_m, b.rotor_y_m, rtol=0, atol=1e-9 * scale)
        np.testing.assert_allclose(a.pad_tilt_rad, b.pad_tilt_rad, rtol=0,
                                   atol=1e-9 * np.max(np.abs(a.pad_tilt_rad)))
        assert a.min_film_m == pytest.approx(b.min_film_m, rel=1e-9)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--speeds-krpm", "50:10:5"], "--speeds-krpm '50:10:5'"),
        (["--speeds-krpm", "10", "--set", "bearing.nonsense_um=3"], "unknown key"),
        (["--speeds-krpm", "10", "--scheduler", "tcp://127.0.0.1:9", "--scheduler-timeout-s",
          "1"], "Dask scheduler"),
    ],
)
def test_rigsim_sweep___bad_input___exit_2_with_one_line_message(
    tmp_path, capsys, extra, message
) -> None:
    assert run_cli(["sweep", "rig", "--out", str(tmp_path / "o"), "--no-progress", *extra]) == 2
    err = capsys.readouterr().err
    assert err.startswith("rigsim sweep: error:") and message in err
    assert "Traceback" not in err


def test_rigsim_sweep___scheduler_option___same_summary_csv_as_local_run(
    sweep_out, dask_cluster, tmp_path
) -> None:
    out, _ = sweep_out
    remote = tmp_path / "remote"
    assert run_cli([*sweep_argv(remote), "--scheduler", dask_cluster.scheduler_address]) == 0
    # Runs equal to round-off (see above) give the same table: same rows, same text
    # fields, numbers equal to 1e-9 relative.
    def rows(path):
        with path.open(encoding="utf-8") as fh:
            return list(csv.DictReader(fh))

    local_rows, remote_rows = rows(out / "summary.csv"), rows(remote / "summary.csv")
    assert [list(r) for r in remote_rows] == [list(r) for r in local_rows]
    for lr, rr in zip(local_rows, remote_rows, strict=True):
        for key, value in lr.items():
            try:
                expected = float(value)
            except ValueError:
                assert rr[key] == value, key
                continue
            assert float(rr[key]) == pytest.approx(expected, rel=1e-9, abs=1e-12, nan_ok=True), key


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["rig", "--speeds-krpm", "10", "--out", "afile"], "--out afile: afile is a file, not a folder"),
        (["rig", "--speeds-krpm", "10", "--out", "afile/sub"],
         "--out afile/sub: afile is a file, not a folder"),
        (["rig", "--speeds-krpm", "10"], "give CONFIG, --speeds-krpm and --out, or --resume DIR"),
        (["--resume", "nosweep"], "nosweep: no sweep.json; not the output folder of a sweep"),
        (["--resume", "d", "--revs", "3"],
         "--resume takes the config, speeds and options from d/sweep.json; do not give --revs with it"),
    ],
)
def test_rigsim_sweep___unusable_output___refused_before_computing(
    tmp_path, capsys, monkeypatch, argv, message
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("keep")
    (tmp_path / "nosweep").mkdir()
    t0 = __import__("time").monotonic()
    assert run_cli(["sweep", "--no-progress", *argv]) == 2
    err = capsys.readouterr().err
    assert err == f"rigsim sweep: error: {message}\n"
    assert (tmp_path / "afile").read_text() == "keep"
    assert __import__("time").monotonic() - t0 < 10  # no simulation ran


def test_rigsim_sweep___folder_of_an_interrupted_sweep___fresh_sweep_refused(tmp_path, capsys) -> None:
    out = tmp_path / "o"
    (out / "runs").mkdir(parents=True)
    (out / "runs" / "0000_10000.000rpm.npz").write_bytes(b"")
    assert run_cli(["sweep", "rig", "--speeds-krpm", "10", "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "holds an interrupted sweep (1 speeds finished)" in err
    assert f"rigsim sweep --resume {out}" in err


def _interrupting_simulate(params, speed_rpm, **kw):
    """The real solver, but Ctrl-C arrives during the third speed."""
    from sim_bridge.orbit import simulate_speed

    if speed_rpm == 30_000.0:
        raise KeyboardInterrupt
    return simulate_speed(params, speed_rpm, **kw)


def test_run_sweep___ctrl_c_in_process___sweep_interrupted_carries_finished_runs() -> None:
    params = apply_overrides(load_config("rig"), SMALL)
    seen = []
    with pytest.raises(sweep.SweepInterrupted, match="SIGINT after 2 of 4 speeds") as info:
        sweep.run_sweep(params, [10_000.0, 20_000.0, 30_000.0, 40_000.0], revs=20, keep_revs=5,
                        workers=1, progress=False, simulate=_interrupting_simulate,
                        on_result=lambda i, run: seen.append(i))
    assert sorted(info.value.finished) == [0, 1] == seen
    assert [r.speed_rpm for r in info.value.finished.values()] == [10_000.0, 20_000.0]


def test_save_run___round_trip___every_field_exact(tmp_path) -> None:
    import dataclasses

    from sim_bridge.orbit import simulate_speed

    run = simulate_speed(apply_overrides(load_config("rig"), SMALL), 20_000.0, revs=20, keep_revs=5)
    sweep._save_run(tmp_path, 3, run)
    back = sweep._load_runs(tmp_path, [0.0, 0.0, 0.0, 20_000.0])[3]
    for f in dataclasses.fields(run):
        a, b = getattr(run, f.name), getattr(back, f.name)
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b)
        else:
            assert a == b and type(a) is type(b), f.name
