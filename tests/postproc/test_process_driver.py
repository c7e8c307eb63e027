"""``postproc process`` as a command: exit codes, slow-roll windows, many inputs, interrupts.

Real recordings from the simulated rig, the real CLI (``postproc.cli.main``, or a
subprocess for the signal tests), a real Dask ``LocalCluster`` on loopback.
"""

from __future__ import annotations

import io
import json
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from hardware_mock import SCENARIOS
from postproc import plots
from postproc.batch import process_inputs
from postproc.cli import main
from postproc.results import ProcessOptions
from postproc.tables import read_csv
from tests.postproc.test_process import record

SHORT = SCENARIOS["coastdown_short"]
TABLES = ("sync.csv", "major_axis.csv", "centerline.csv", "subsync.csv", "coastdown.csv",
          "subsync_events.csv")


@pytest.fixture(scope="module")
def mock_run(tmp_path_factory):
    """A spin-up from rest and a coast-down through whirl, recorded as ``rigdaq record`` does."""
    d = tmp_path_factory.mktemp("mock")
    from rigdaq.cli import main as rigdaq_main

    assert rigdaq_main(["record", "--backend", "mock", "--duration", "12", "--out",
                        str(d / "f.h5")]) == 0
    return d


def test_mock_record_then_process___exit_0___first_window_skipped_not_failed(mock_run, capsys):
    d = mock_run
    assert main(["process", str(d / "f.h5"), "--out", str(d / "o"), "--no-figures",
                 "--no-progress"]) == 0
    s = json.loads((d / "o" / "summary.json").read_text(),
                   parse_constant=lambda c: pytest.fail(f"bare {c} in summary.json"))
    assert s["status_counts"]["failed"] == 0 and s["status_counts"]["skipped"] >= 1
    assert s["skipped"][0]["flags"] == ["too_few_revs"] and s["skipped"][0]["snapshot"] == 0
    assert s["n_flagged"] == 0 and not s["errors"]
    # NaN numbers (the skipped window has no phasor) are written as null
    assert "NaN" not in (d / "o" / "summary.json").read_text()
    json.loads((d / "o" / "result.json").read_text(),
               parse_constant=lambda c: pytest.fail(f"bare {c} in result.json"))
    out = capsys.readouterr().out
    assert "1 skipped" in out and "1 without failures" in out


def test_mock___whirl_direction_forward_in_subsync_csv(mock_run):
    d = mock_run
    if not (d / "o" / "subsync.csv").exists():
        main(["process", str(d / "f.h5"), "--out", str(d / "o"), "--no-figures", "--no-progress"])
    rows = [r for r in read_csv(d / "o" / "subsync.csv") if r["above_threshold"] == "1"]
    assert rows, "the mock coast-down whirls above the threshold"
    # the mock's whirl is forward (e^{+iΦ}): every row above threshold says so, with the
    # forward component larger than the backward one
    assert {r["whirl_direction"] for r in rows} == {"forward"}
    assert all(float(r["forward_um"]) > float(r["backward_um"]) for r in rows)
    major = [r for r in read_csv(d / "o" / "major_axis.csv") if r["order"] == "1"
             and r["major_um"] != "nan"]
    # ellipse major = forward + backward (the full-spectrum radii of 1X)
    for r in major[:50]:
        assert float(r["major_um"]) == pytest.approx(float(r["forward_um"]) + float(r["backward_um"]),
                                                     rel=1e-6)


def test_bode_phase___mock_coastdown___continuous_no_360_jump(mock_run):
    d = mock_run
    _, (res,) = process_inputs([d / "f.h5"], d / "o_bode", ProcessOptions(figures=False),
                               stream=io.StringIO(), progress_bar=False)
    fig = plots.bode_figure(res, 1.0)
    phase_axes = [ax for ax in fig.axes if "phase" in ax.get_ylabel()]
    assert phase_axes
    for ax in phase_axes:
        for line in ax.get_lines():
            if line.get_label() == plots.BARS_LABEL:
                continue  # the ±1σ bars (vertical strokes), not a phase curve
            x, y = (np.asarray(v, dtype=float) for v in line.get_data())
            order = np.argsort(x)
            steps = np.abs(np.diff(y[order]))
            assert steps.size > 10 and steps.max() < 90.0, (line.get_label(), steps.max())


def test_slow_roll_snapshot_1200rpm___measured_by_default_refused_by_thesis(tmp_path):
    # a 0.2 s snapshot at 1200 rpm: 3 whole revolutions between tach edges
    sc = replace(SCENARIOS["dwell"], max_speed_rpm=1200.0, duration_s=0.6)
    record(tmp_path / "sr.h5", sc, snapshots=[(20_000, 40_000)])
    status, (res,) = process_inputs([tmp_path / "sr.h5"], tmp_path / "o",
                                    ProcessOptions(figures=False, windows="snapshots"),
                                    stream=io.StringIO())
    (w,) = res.windows
    assert status == 0 and w.status == "ok" and w.n_revs == 3
    assert all(math.isfinite(abs(c.phasors[1.0])) for c in w.channels.values())
    _, (th,) = process_inputs([tmp_path / "sr.h5"], tmp_path / "t",
                              ProcessOptions(figures=False, method="thesis", windows="snapshots"),
                              stream=io.StringIO())
    # the thesis method needs 4: its only window is refused (nothing else rotates: failed)
    assert th.windows[0].flags == ["too_few_revs"] and "< 4" in th.windows[0].message


def test_cli___thesis_variant_and_strict_flags_parsed(tmp_path):
    sc = replace(SCENARIOS["dwell"], duration_s=0.6)
    record(tmp_path / "d.h5", sc, snapshots=[(0, 20_000)])
    assert main(["process", str(tmp_path / "d.h5"), "--out", str(tmp_path / "o"),
                 "--method", "thesis", "--thesis-variant", "forward-backward", "--no-figures",
                 "--strict", "--no-progress"]) == 0
    r = json.loads((tmp_path / "o" / "result.json").read_text())
    assert r["options"]["thesis_variant"] == "forward-backward"
    with pytest.raises(SystemExit) as exc:   # argparse: choices listed, exit 2
        main(["process", str(tmp_path / "d.h5"), "--out", str(tmp_path / "o2"),
              "--thesis-variant", "bogus"])
    assert exc.value.code == 2


def test_out_under_a_file___one_line_error_exit_2(tmp_path, capsys):
    (tmp_path / "afile.txt").write_text("x")
    sc = replace(SCENARIOS["dwell"], duration_s=0.3)
    record(tmp_path / "d.h5", sc)
    assert main(["process", str(tmp_path / "d.h5"), "--out",
                 str(tmp_path / "afile.txt" / "sub")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "afile.txt, which is a file, not a folder" in err[0]
    assert "Traceback" not in err[0] and "NotADirectoryError" not in err[0]


def test_failed_input___leaves_no_folder_behind(tmp_path):
    record(tmp_path / "ok.h5", replace(SCENARIOS["dwell"], duration_s=0.3))
    (tmp_path / "junk.h5").write_bytes(b"not hdf5")
    status, results = process_inputs([tmp_path / "junk.h5", tmp_path / "ok.h5"], tmp_path / "o",
                                     ProcessOptions(figures=False), stream=io.StringIO())
    assert status == 1 and len(results) == 1
    assert not (tmp_path / "o" / "junk").exists() and (tmp_path / "o" / "ok" / "sync.csv").exists()
    idx = json.loads((tmp_path / "o" / "index.json").read_text())
    assert [e["name"] for e in idx] == ["junk", "ok"] and idx[0]["failed"]
    # one input that cannot be read: no empty output folder either
    status, _ = process_inputs([tmp_path / "junk.h5"], tmp_path / "single",
                               ProcessOptions(figures=False), stream=io.StringIO())
    assert status == 1 and not (tmp_path / "single").exists()


@pytest.fixture(scope="module")
def two_inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("two")
    record(d / "a.h5", replace(SHORT, duration_s=5.0), seed=1)
    record(d / "b.h5", replace(SHORT, duration_s=5.0, max_speed_rpm=50_000.0), seed=2)
    serial = d / "serial"
    status, res = process_inputs([d / "a.h5", d / "b.h5"], serial, ProcessOptions(figures=False),
                                 stream=io.StringIO(), progress_bar=False)
    assert status == 0 and len(res) == 2
    return d, serial


def _same_tables(a: Path, b: Path) -> None:
    for name in ("a", "b"):
        for t in TABLES:
            assert (a / name / t).read_bytes() == (b / name / t).read_bytes(), (name, t)


def test_workers_2___tables_identical_to_serial_and_index_over_inputs(two_inputs):
    d, serial = two_inputs
    out = d / "par"
    status, res = process_inputs([d / "a.h5", d / "b.h5"], out, ProcessOptions(figures=False),
                                 stream=io.StringIO(), progress_bar=False, workers=2)
    assert status == 0 and [r.source for r in res] == [str(d / "a.h5"), str(d / "b.h5")]
    _same_tables(serial, out)
    idx = json.loads((out / "index.json").read_text())
    assert [e["name"] for e in idx] == ["a", "b"]
    for e in idx:
        assert set(e["peak_1x"]) == {"Front", "Rear"} and e["tau_s"] > 0
        assert 0 < e["peak_1x"]["Front"]["speed_rpm"] <= 60_000
    html = (out / "index.html").read_text()
    assert "peak 1X Front" in html and "τ (s)" in html and "whirl onset" in html


def test_command_workers_2___forked_workers___tables_identical_to_serial(two_inputs):
    """The command run from a shell is single-threaded, so its workers are forked."""
    d, serial = two_inputs
    out = d / "par_cli"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    code = ("import sys, postproc.batch as b; from postproc.cli import main; ctx = b._pool_context; "
            "b._pool_context = lambda: print('start method', ctx().get_start_method(), "
            "file=sys.stderr) or ctx(); sys.exit(main(sys.argv[1:]))")
    proc = subprocess.run([sys.executable, "-c", code, "process", str(d / "a.h5"),
                           str(d / "b.h5"), "--out", str(out), "--workers", "2", "--no-figures",
                           "--no-progress"], capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "start method fork" in proc.stderr and "Traceback" not in proc.stderr
    _same_tables(serial, out)


def test_pool_context___another_thread_running___spawn_not_fork():
    import threading

    from postproc.batch import _pool_context

    stop = threading.Event()
    t = threading.Thread(target=stop.wait)
    t.start()
    try:
        assert _pool_context().get_start_method() == "spawn"
    finally:
        stop.set()
        t.join()
    if threading.active_count() == 1:
        assert _pool_context().get_start_method() == "fork"


def test_dask_localcluster_loopback___tables_identical_to_serial(two_inputs):
    import distributed  # a dependency of the project: never skipped
    d, serial = two_inputs
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        status, res = process_inputs([d / "a.h5", d / "b.h5"], d / "dask",
                                     ProcessOptions(figures=False), stream=io.StringIO(),
                                     progress_bar=False, scheduler=cluster.scheduler_address)
    assert status == 0 and len(res) == 2
    _same_tables(serial, d / "dask")


def test_unreachable_scheduler___one_line_error(tmp_path, capsys):
    record(tmp_path / "d.h5", replace(SCENARIOS["dwell"], duration_s=0.3))
    assert main(["process", str(tmp_path / "d.h5"), str(tmp_path / "d.h5"), "--out",
                 str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:9",
                 "--scheduler-timeout-s", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot reach the Dask scheduler" in err[0]


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)],
                         ids=["sigterm", "ctrl-c"])
def test_signal_during_several_inputs___finished_kept_one_line_no_traceback(tmp_path, sig, code):
    record(tmp_path / "a.h5", replace(SCENARIOS["dwell"], duration_s=0.4))
    # long enough to be interrupted: ~0.6 s of processing at 100x real time
    record(tmp_path / "b.h5", replace(SHORT, duration_s=60.0))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    proc = subprocess.Popen([sys.executable, "-m", "postproc.cli", "process",
                             str(tmp_path / "a.h5"), str(tmp_path / "b.h5"), "--out",
                             str(tmp_path / "o"), "--no-figures", "--no-progress"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.monotonic() + 120
    while not (tmp_path / "o" / "a" / "summary.json").exists():
        assert proc.poll() is None and time.monotonic() < deadline, "a.h5 never finished"
        time.sleep(0.05)
    time.sleep(0.1)    # a.h5's last files written, inside b.h5 by now
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == code, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "finished keep their outputs" in lines[0], err
    assert "Traceback" not in err
    assert (tmp_path / "o" / "a" / "sync.csv").exists()     # finished input kept
    assert not (tmp_path / "o" / "b").exists()              # unfinished input removed
