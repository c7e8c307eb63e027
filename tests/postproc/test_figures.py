"""Which figures ``postproc process`` draws (default set, all) and what it keeps from a former run."""

from __future__ import annotations

import io
import json
import os
import shutil
import signal
import time
from dataclasses import replace

import pytest

from hardware_mock import SCENARIOS, SimulatedRig
from postproc import figures
from postproc.batch import process_inputs
from postproc.figure_server import FigureServer
from postproc.recording import RecordingWriter
from postproc.results import ProcessOptions, result_text
from tests.faults.proc_tools import children, is_running

FS = 50_000.0

DEFAULT = ["bode_1X", "polar_1X", "waterfall", "fullspectrum_cascade_Front",
           "fullspectrum_cascade_Rear", "subsync", "centerline", "coastdown", "orbit_peak"]


@pytest.fixture(scope="module")
def processed(tmp_path_factory):
    """A short coast-down processed with 1X and 2X, tables and spectra only."""
    d = tmp_path_factory.mktemp("figs")
    rig = SimulatedRig(replace(SCENARIOS["coastdown_short"], spinup_s=2.0, duration_s=5.0),
                       sample_rate_hz=FS, seed=3)
    with RecordingWriter(d / "run.h5", rig.channels, FS, source="mock", device="Simulated rig") as w:
        for _, block in rig.stream(int(FS * 0.5)):
            w.append(block)
    status, (res,) = process_inputs([d / "run.h5"], d / "out", ProcessOptions(figures=False),
                                    stream=io.StringIO())
    assert status == 0
    return d / "out", res


def _folder(processed, tmp_path):
    out, res = processed
    for name in ("spectra.h5", "fullspectra.h5"):
        shutil.copy(out / name, tmp_path / name)
    return tmp_path, res


def test_figure_jobs___default_set___the_listed_figures_in_report_order(processed):
    out, res = processed
    assert [j.stem for j in figures.figure_jobs(res, out, "default")] == DEFAULT
    every = [j.stem for j in figures.figure_jobs(res, out, "all")]
    assert set(DEFAULT) < set(every)
    assert {"bode_2X", "polar_2X", "cascade_FH", "fullspectrum_waterfall_Rear", "orbit",
            "orbit_gallery_Front", "orbit_nx_Rear_peak", "polar_speed_Front"} <= set(every)
    # without 1X, the default Bode and polar are of the first order given
    two = replace(res, options=replace(res.options, orders=(2.0, 3.0)))
    assert [j.stem for j in figures.figure_jobs(two, out, "default")][:2] == ["bode_2X",
                                                                               "polar_2X"]
    with pytest.raises(ValueError, match="figure set 'some' is not one of"):
        figures.figure_jobs(res, out, "some")
    with pytest.raises(ValueError, match="figure set 'some' is not one of"):
        ProcessOptions(figure_set="some")


def _mtimes(out):
    return {p.name: p.stat().st_mtime_ns for p in out.iterdir() if p.suffix in (".png", ".svg")}


def _with(res, **kw):
    return replace(res, options=replace(res.options, **kw))


def test_write_figures___default_png___then_all_draws_only_the_missing(processed, tmp_path):
    out, res = _folder(processed, tmp_path)
    files = figures.write_figures(res, out, workers=2)
    assert [p.name for p in files] == [f"{s}.png" for s in DEFAULT]
    assert sorted(_mtimes(out)) == sorted(f"{s}.png" for s in DEFAULT)   # PNG only
    drawn = _mtimes(out)

    files = figures.write_figures(_with(res, figure_set="all"), out, workers=2)
    names = [p.name for p in files]
    assert {"cascade_FH.png", "orbit.png", "bode_2X.png"} <= set(names)
    assert {k: v for k, v in _mtimes(out).items() if k in drawn} == drawn   # kept, not redrawn

    # SVG wanted too: the default figures drawn again (both files), the others kept
    svg = _with(res, figure_formats=("png", "svg"))
    files = figures.write_figures(svg, out, workers=2)
    assert [p.name for p in files] == [f"{s}.{f}" for s in DEFAULT for f in ("png", "svg")]
    rec = json.loads((out / figures.CACHE_FILE).read_text(encoding="utf-8"))
    assert rec["figures"]["bode_1X"] == ["bode_1X.png", "bode_1X.svg"]
    assert rec["figures"]["cascade_FH"] == ["cascade_FH.png"]

    drawn = _mtimes(out)
    files = figures.write_figures(_with(res, figure_set="all"), out, workers=1)
    assert [p.name for p in files] == names and _mtimes(out) == drawn   # nothing drawn


def test_write_figures___other_data___everything_drawn_again(processed, tmp_path):
    out, res = _folder(processed, tmp_path)
    figures.write_figures(res, out)
    first = (out / "coastdown.png").stat().st_mtime_ns
    other = _with(res, subsync_threshold_um=2.0)
    assert figures.figures_key(other) != figures.figures_key(res)
    assert figures.figures_key(res, result_text(res)) == figures.figures_key(res)
    figures.write_figures(other, out)
    assert (out / "coastdown.png").stat().st_mtime_ns != first


# --------------------------------------------------------------------------- figure server


def test_figure_server___draws_what_write_figures_draws_here(processed, tmp_path):
    out, res = processed
    here, there = tmp_path / "here", tmp_path / "there"
    for d in (here, there):
        d.mkdir()
        _folder((out, res), d)
    expected = figures.write_figures(res, here, workers=1)
    with FigureServer.start() as server:
        server.draw(res, there, workers=2, text=result_text(res))
        got = server.wait()
        # the same server takes the next input's job
        server.draw(_with(res, figure_set="all"), there, workers=1)
        every = server.wait()
    assert [p.name for p in got] == [p.name for p in expected]
    for a, b in zip(expected, got, strict=True):
        assert a.read_bytes() == b.read_bytes(), a.name   # warm-up changes nothing drawn
    assert {"orbit_gallery_Front.png", "cascade_FH.png"} <= {p.name for p in every}


def test_figure_server___a_failing_draw___raises_with_its_message_and_serves_on(processed,
                                                                                tmp_path):
    out, res = _folder(processed, tmp_path)
    with FigureServer.start() as server:
        server.draw(res, tmp_path / "no" / "such" / "folder")
        with pytest.raises(RuntimeError, match="drawing the figures failed: .*Error"):
            server.wait()
        server.draw(res, out)
        assert len(server.wait()) == len(DEFAULT)


def test_figure_server___killed___wait_raises_at_once_instead_of_hanging(processed, tmp_path):
    out, res = _folder(processed, tmp_path)
    server = FigureServer.start()
    os.kill(server._proc.pid, signal.SIGKILL)
    server._proc.join(5.0)
    t0 = time.perf_counter()
    with pytest.raises(RuntimeError, match="figure process (has ended|died)"):
        server.draw(res, out)
        server.wait()
    assert time.perf_counter() - t0 < 2.0
    assert not server.alive
    server.close()


def test_figure_server___closed_while_drawing___ends_at_once_with_its_children(processed,
                                                                             tmp_path):
    out, res = _folder(processed, tmp_path)
    server = FigureServer.start()
    server.draw(_with(res, figure_set="all", figure_formats=("png", "svg")), out, workers=2)
    deadline = time.monotonic() + 10.0
    while not children(server._proc.pid) and time.monotonic() < deadline:
        time.sleep(0.02)   # the server has forked its drawing child
    grandchildren = children(server._proc.pid)
    assert grandchildren
    t0 = time.perf_counter()
    server.close()   # an interrupted run: the pending job is not waited for
    assert time.perf_counter() - t0 < 2.0
    assert not server.alive
    deadline = time.monotonic() + 5.0
    while any(is_running(p) for p in grandchildren) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert not any(is_running(p) for p in grandchildren)


@pytest.mark.parametrize("after_s", [0.0, 0.3])
def test_figure_server___closed_at_once_or_while_warming_up___ends_quietly(capfd, after_s):
    """A run whose inputs fail at once closes the server right after starting it."""
    server = FigureServer.start()
    time.sleep(after_s)
    t0 = time.perf_counter()
    server.close()
    assert time.perf_counter() - t0 < 1.0
    assert not server.alive
    assert capfd.readouterr().err == ""


def test_serial_run___tables_of_one_input_fail___the_next_input_still_gets_its_figures(
        processed, tmp_path, monkeypatch):
    """A failure while the server draws must not leave its job pending for the next input."""
    import postproc.batch as batch

    out, _ = processed
    inputs = []
    for k in range(2):
        shutil.copy(out.parent / "run.h5", tmp_path / f"in{k}.h5")
        inputs.append(tmp_path / f"in{k}.h5")
    calls = []
    real = batch.write_tables

    def flaky(result, folder):
        calls.append(folder)
        if len(calls) == 1:
            raise OSError(28, "No space left on device")
        return real(result, folder)

    monkeypatch.setattr(batch, "write_tables", flaky)
    stream = io.StringIO()
    status, results = process_inputs(inputs, tmp_path / "out", ProcessOptions(), stream=stream)
    text = stream.getvalue()
    assert status == 1 and "in0.h5: error: OSError" in text and "No space left" in text
    assert [r.source for r in results] == [str(inputs[1])]
    assert {f"{s}.png" for s in DEFAULT} <= {p.name for p in (tmp_path / "out" / "in1").iterdir()}
