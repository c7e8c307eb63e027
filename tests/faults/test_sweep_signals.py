"""Real SIGINT / SIGTERM on a real ``rigsim sweep`` (local process pool and Dask).

What finished is written (recording, summary.csv with the missing speeds marked
``not run``, figures), the exit status is 128 + the signal, one line says how
to resume, no traceback, no worker left running; ``--resume`` runs only the
missing speeds.
"""

from __future__ import annotations

import csv
import signal
import time
from pathlib import Path

import pytest

from postproc.recording import open_recording

from .proc_tools import Child, children, is_running, run_cli

# 12 speeds of the real solver on a small grid, 300 revolutions each (~0.3 s a run):
# long enough to stop in the middle, short enough to finish by --resume in seconds.
SPEEDS = "10:120:10"
ARGV = ["rig", "--speeds-krpm", SPEEDS, "--revs", "300", "--keep-revs", "10",
        "--set", "grid.n_theta=7", "--set", "grid.n_z=4"]
N = 12


def _rows(out: Path) -> list[dict[str, str]]:
    with (out / "summary.csv").open(encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def _interrupt(tmp_path: Path, signum: int, extra: list[str], after: int) -> tuple[Path, str, int,
                                                                                    list[int]]:
    out = tmp_path / "sweep"
    child = Child("rigsim", ["sweep", *ARGV, "--out", str(out), *extra], cwd=tmp_path)
    # progress is quiet off a terminal: count the finished runs the sweep keeps for --resume
    deadline = time.monotonic() + 120
    while len(list((out / "runs").glob("*.npz"))) < after:
        if time.monotonic() > deadline or child.proc.poll() is not None:
            child.proc.kill()
            child.finish(30)
            raise AssertionError(f"{after} finished runs not seen within 120 s; stderr: {child.err}")
        time.sleep(0.02)
    kids = children(child.pid)
    child.signal(signum)
    code = child.finish(timeout_s=60)
    return out, child.err, code, kids


def _check_interrupted(out: Path, err: str, code: int, signum: int) -> int:
    name = signal.Signals(signum).name
    assert code == 128 + signum, err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert last.startswith(f"rigsim sweep: interrupted by {name} after ")
    assert last.endswith(f"resume with: rigsim sweep --resume {out}")
    rows = _rows(out)
    assert len(rows) == N  # every requested speed, the missing ones marked
    finished = [r for r in rows if r["status"] != "not run"]
    missing = N - len(finished)
    assert 1 <= len(finished) < N and f"lists {missing} as 'not run'" in last
    with open_recording(out / "sweep.h5") as rec:  # the finished speeds, readable
        runs = rec.settings["simulation"]["runs"]
        assert sorted(r["speed_rpm"] for r in runs) == [float(r["speed_rpm"]) for r in finished]
        assert len(rec.snapshots) == sum(r["written"] for r in runs)
        assert rec.complete and not rec.settings["simulation"]["complete"]
    for name in ("bode_1X.png", "cascade_FH.png"):
        assert (out / name).stat().st_size > 10_000
    return len(finished)


@pytest.mark.timeout(240)
def test_rigsim_sweep___sigint_on_local_pool___finished_kept_then_resume_runs_only_missing(
    tmp_path: Path,
) -> None:
    out, err, code, kids = _interrupt(tmp_path, signal.SIGINT, ["--workers", "2"], after=3)
    n_done = _check_interrupted(out, err, code, signal.SIGINT)
    assert kids, "the pool's workers were not seen"
    assert not [pid for pid in kids if is_running(pid)], "workers left running"
    before = {r["speed_rpm"]: r for r in _rows(out) if r["status"] != "not run"}

    res = run_cli("rigsim", ["sweep", "--resume", str(out), "--workers", "2"], cwd=tmp_path,
                  timeout_s=180)
    assert res.returncode == 0, res.stderr
    assert f"resuming {out}: {n_done} of {N} speeds done, running {N - n_done}" in res.stderr
    rows = _rows(out)
    assert [float(r["speed_rpm"]) for r in rows] == [10_000.0 * k for k in range(1, N + 1)]
    assert all(r["status"] in ("ok", "contact", "unstable") for r in rows)
    for r in rows:  # the speeds finished before the interrupt are the same runs
        if r["speed_rpm"] in before:
            assert r == before[r["speed_rpm"]]
    with open_recording(out / "sweep.h5") as rec:
        assert len(rec.settings["simulation"]["runs"]) == N
        assert rec.settings["simulation"]["complete"]
    assert not (out / "runs").exists()  # the per-run store goes once complete

    again = run_cli("rigsim", ["sweep", "--resume", str(out)], cwd=tmp_path, timeout_s=60)
    assert again.returncode == 0 and "nothing to resume" in again.stdout


@pytest.mark.timeout(240)
def test_rigsim_sweep___sigterm_on_local_pool___exit_143_finished_kept(tmp_path: Path) -> None:
    out, err, code, kids = _interrupt(tmp_path, signal.SIGTERM, ["--workers", "2"], after=2)
    _check_interrupted(out, err, code, signal.SIGTERM)
    assert not [pid for pid in kids if is_running(pid)], "workers left running"


@pytest.fixture(scope="module")
def cluster():
    import distributed  # a dependency of the project: never skipped
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address="127.0.0.1:0") as c:
        yield c


def _cluster_state(dask_scheduler) -> tuple[int, int]:  # noqa: ANN001 - run on the scheduler
    clients = [c for c in dask_scheduler.clients if not c.startswith("fire-and-forget")]
    return len(dask_scheduler.tasks), len(clients)


@pytest.mark.timeout(240)
def test_rigsim_sweep___sigterm_with_dask_localcluster___finished_kept_cluster_left_idle(
    tmp_path: Path, cluster,
) -> None:
    """SIGTERM goes through the sweep's handler (SIGINT through Python's own; the
    local-pool test covers it); the cluster is the user's: it must be left idle."""
    from distributed import Client

    out, err, code, _ = _interrupt(
        tmp_path, signal.SIGTERM, ["--scheduler", cluster.scheduler_address], after=2
    )
    _check_interrupted(out, err, code, signal.SIGTERM)
    with Client(cluster, set_as_default=False) as client:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:  # a run already executing may finish first
            n_tasks, n_clients = client.run_on_scheduler(_cluster_state)
            if (n_tasks, n_clients) == (0, 1):
                break
            time.sleep(0.2)
        assert n_tasks == 0, "the sweep's tasks are still on the cluster"
        assert n_clients == 1  # only this test's: the sweep's client disconnected
