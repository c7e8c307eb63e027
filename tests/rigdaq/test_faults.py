"""Faults on the acquisition side: bad arguments, signals, a full disk, write failures.

Every test is bounded by a timeout, so a hang fails fast instead of stalling
the suite. Subprocess tests run the real ``rigdaq`` console entry point.
"""

from __future__ import annotations

import errno
import logging
import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from hardware_mock import SimulatedRig
from postproc.recording import RecordingWriter, open_recording
from rigdaq import cli
from rigdaq.backends import MockBackend
from rigdaq.engine import AcquisitionEngine, EngineError

F32_ATOL = 10 * 2.0**-24
REPO = Path(__file__).resolve().parents[2]


def rig(scenario: str = "dwell") -> SimulatedRig:
    return SimulatedRig(scenario, sample_rate_hz=100_000.0, seed=0)


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    env["RIGDAQ_CONFIG_DIR"] = env.get("RIGDAQ_CONFIG_DIR_TEST", "/nonexistent-rigdaq-config")
    return env


def _rigdaq(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-c", "import sys; from rigdaq.cli import main; sys.exit(main())",
         *args],
        env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw,
    )


@pytest.fixture(scope="module")
def four_second_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("replay") / "four.h5"
    assert cli.main(["record", "--backend", "mock", "--scenario", "dwell", "--duration", "4",
                     "--out", str(path), "--fast"]) == 0
    return path


# ----------------------------------------------------------------- --duration is exact
@pytest.mark.timeout(60)
@pytest.mark.parametrize("pace", [["--fast"], ["--speed", "8"]])
@pytest.mark.parametrize("duration_s", [1.0, 2.5])
def test_record_replay___duration_shorter_than_file___exactly_duration_recorded(
    tmp_path, four_second_file, capsys, pace, duration_s
):
    out = tmp_path / "part.h5"
    code = cli.main(["record", "--backend", "replay", "--replay", str(four_second_file),
                     "--duration", str(duration_s), "--out", str(out), *pace])
    assert code == 0, capsys.readouterr()
    with open_recording(four_second_file) as src, open_recording(out) as rec:
        assert rec.n_samples == round(duration_s * 100_000.0)
        assert rec.complete
        n = rec.n_samples
        np.testing.assert_array_equal(rec.read_raw(0, n), src.read_raw(0, n))


# ----------------------------------------------------------------- bad arguments
@pytest.mark.timeout(60)
@pytest.mark.parametrize(
    ("argv", "wanted"),
    [
        (["--backend", "nidaqmx"], ["NI-DAQmx", "--backend mock"]),
        (["--backend", "replay", "--replay", "MISSING.h5"], ["MISSING.h5", "no such"]),
        (["--backend", "replay", "--replay", "GARBAGE.h5"], ["GARBAGE.h5", "HDF5"]),
        (["--backend", "replay", "--replay", "DIR"], ["DIR", "directory"]),
        (["--backend", "mock", "--scenario", "nosuch"], ["nosuch", "coastdown", "dwell"]),
    ],
)
def test_record___bad_backend_arguments___one_line_message_exit_2_no_file(
    tmp_path, capsys, argv, wanted
):
    from rigdaq.backends import ni_device_available

    if argv[1] == "nidaqmx" and ni_device_available("Dev1")[0]:
        pytest.skip("an NI device is present: the NI backend would start")
    (tmp_path / "GARBAGE.h5").write_text("not a recording\n")
    (tmp_path / "DIR").mkdir()
    argv = [str(tmp_path / a) if a in ("MISSING.h5", "GARBAGE.h5", "DIR") else a for a in argv]
    out = tmp_path / "o.h5"
    code = cli.main(["record", *argv, "--duration", "1", "--out", str(out), "--fast"])
    err = capsys.readouterr().err
    assert code == 2, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("rigdaq record: error:"), err
    for w in wanted:
        assert w in lines[0], lines[0]
    assert not out.exists()


@pytest.mark.timeout(60)
def test_record___nidaqmx_without_driver___no_traceback_in_a_real_process(tmp_path):
    from rigdaq.backends import ni_device_available

    if ni_device_available("Dev1")[0]:
        pytest.skip("an NI device is present")
    p = _rigdaq("record", "--backend", "nidaqmx", "--duration", "1", "--out",
                str(tmp_path / "o.h5"))
    out, err = p.communicate(timeout=50)
    assert p.returncode == 2, err
    assert "Traceback" not in err and "NI-DAQmx is not installed" in err


# ----------------------------------------------------------------- signals
def _start_recording_process(tmp_path: Path, *extra: str) -> tuple[subprocess.Popen, Path]:
    out = tmp_path / "sig.h5"
    p = _rigdaq("record", "--backend", "mock", "--scenario", "dwell", "--duration", "60",
                "--out", str(out), *extra)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:  # until the file holds some flushed samples
        if out.exists():
            try:
                with open_recording(out) as rec:
                    if rec.n_samples >= 100_000:
                        break
            except Exception:  # noqa: BLE001, S110 - not yet readable
                pass
        if p.poll() is not None:
            break
        time.sleep(0.1)
    return p, out


@pytest.mark.timeout(60)
@pytest.mark.parametrize(("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_record___signal_mid_run___file_closed_cleanly_exit_says_interrupted(
    tmp_path, sig, code
):
    p, out = _start_recording_process(tmp_path)
    assert p.poll() is None, p.communicate()
    t_sig = time.monotonic()
    p.send_signal(sig)
    stdout, stderr = p.communicate(timeout=30)
    assert time.monotonic() - t_sig < 10
    assert p.returncode == code, (stdout, stderr)
    assert "Traceback" not in stderr
    assert "interrupted" in (stdout + stderr)
    with h5py.File(out, "r") as f:  # a plain (non-SWMR) open works: closed cleanly
        assert bool(f.attrs["closed_cleanly"])
    with open_recording(out) as rec:
        n = rec.n_samples
        assert rec.complete and n >= 100_000
        m = re.search(r"(\d+) samples recorded|samples recorded: (\d+)", stdout)
        assert m and int(m.group(1) or m.group(2)) == n
        np.testing.assert_allclose(rec.read_raw(0, n), rig().read(0, n), rtol=0, atol=F32_ATOL)


# ----------------------------------------------------------------- a crash left a file
@pytest.mark.timeout(60)
def test_repair_copy___file_of_a_killed_writer___copy_opens_plainly_original_untouched(tmp_path):
    from postproc.recording import repair_copy

    p, out = _start_recording_process(tmp_path)
    p.kill()
    p.communicate(timeout=20)
    with pytest.raises(OSError):
        h5py.File(out, "r").close()  # the SWMR flag is still set
    before = out.read_bytes()
    copy = repair_copy(out, tmp_path / "fixed.h5")
    assert out.read_bytes() == before  # never touched
    with h5py.File(copy, "r") as f:
        assert not bool(f.attrs["closed_cleanly"])
    with open_recording(copy) as rc, open_recording(out) as ro:
        assert rc.n_samples == ro.n_samples > 0 and not rc.complete
        np.testing.assert_array_equal(rc.read_raw(0, rc.n_samples), ro.read_raw(0, ro.n_samples))
    with pytest.raises(FileExistsError):
        repair_copy(out, copy)


# ----------------------------------------------------------------- a full disk
class _EnospcAfter:
    """A real RecordingWriter whose HDF5 flush fails with ENOSPC after ``ok`` flushes.

    The failing flush happens after the datasets were resized and written to
    the chunk cache, as on a real full disk.
    """

    def __init__(self, *args, ok: int, **kw):
        self._w = RecordingWriter(*args, **kw)
        self.path = self._w.path
        self._ok = ok
        real = self._w._file.flush
        calls = {"n": 0}

        def flush():
            calls["n"] += 1
            if calls["n"] > self._ok and not self._w._closed:
                raise OSError(errno.ENOSPC, "No space left on device")
            real()

        self._w._file.flush = flush  # the instance attribute shadows h5py's method

    def __getattr__(self, name):
        return getattr(self._w, name)


def _record_until_error(eng, path, timeout_s=30):
    eng.start()
    eng.start_recording(path)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not eng.status().last_error:
        time.sleep(0.02)
    return eng.status()


@pytest.mark.timeout(60)
def test_disk_full_injected___message_names_time_seconds_and_file_data_intact(
    settings, tmp_path, caplog
):
    settings.saving.pretrigger_s = 0.0
    r = rig()
    eng = AcquisitionEngine(
        MockBackend(settings, speed=8.0, duration_s=30, rig=r), settings,
        writer_factory=lambda *a, **k: _EnospcAfter(*a, ok=3, flush_interval_s=0.1, **k),
        min_free_bytes=0,
    )
    path = tmp_path / "full.h5"
    with caplog.at_level(logging.WARNING):
        try:
            st = _record_until_error(eng, path)
        finally:
            eng.stop()
    st = eng.status()
    m = re.fullmatch(r"disk full: recording stopped at (\d\d:\d\d:\d\d), ([\d.]+) s kept in (.+)",
                     st.last_error)
    assert m, st.last_error
    assert m.group(3) == str(path)
    with open_recording(path) as rec:
        n = rec.n_samples
        assert n > 0
        assert float(m.group(2)) == pytest.approx(n / 100_000.0, abs=0.005)
        x = rec.read_raw(0, n)
        np.testing.assert_allclose(x, r.read(st.recording_start_index, n), rtol=0, atol=F32_ATOL)
    errors = [rec_.getMessage() for rec_ in caplog.records if rec_.levelno >= logging.ERROR]
    assert errors.count(st.last_error) == 1, errors  # reported once, not twice


@pytest.mark.timeout(30)
def test_disk_full___retry_refused___no_empty_file_left_and_message_says_disk_full(
    settings, tmp_path
):
    from collections import namedtuple

    usage = namedtuple("usage", "total used free")
    eng = AcquisitionEngine(
        MockBackend(settings, speed=math.inf, duration_s=2.0, rig=rig()), settings,
        min_free_bytes=200e6, disk_usage=lambda p: usage(1e9, 1e9 - 3e6, 3e6),
    )
    eng.start()
    try:
        with pytest.raises(EngineError, match="disk full"):
            eng.start_recording(tmp_path / "retry.h5")
    finally:
        eng.stop()
    assert list(tmp_path.iterdir()) == []
    assert eng.status().disk_free_bytes == 3e6


@pytest.mark.timeout(30)
def test_writer___claimed_but_unwritten_tail___reader_ends_at_valid_length_and_warns(tmp_path):
    from postproc.model import rig_channels

    path = tmp_path / "tail.h5"
    with RecordingWriter(path, rig_channels(), 100_000.0) as w:
        w.append(np.ones((5, 30_000), dtype=np.float32))
    # What a full disk leaves: the extents grown past the samples that reached the disk.
    with h5py.File(path, "r+") as f:
        for ds in f["channels"].values():
            ds.resize((50_000,))
        if "valid_samples" in f:
            f["valid_samples"][()] = 30_000
    with open_recording(path) as rec:
        assert rec.n_samples == 30_000
        assert any("20000" in w and "not written" in w for w in rec.warnings), rec.warnings
        assert np.all(rec.read_raw(0, rec.n_samples) == 1.0)


def _mount_tmpfs(where: Path, size_mb: int) -> None:
    where.mkdir()
    try:
        subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size_mb}m", "tmpfs", str(where)],
                       check=True, capture_output=True, timeout=10)
    except (OSError, subprocess.SubprocessError) as exc:
        pytest.skip(f"cannot mount a tmpfs for the real disk-full test (needs root): {exc}")


@pytest.mark.timeout(90)
def test_disk_full_real___tmpfs_filled_by_another_process___exact_samples_clean_exit(tmp_path):
    disk = tmp_path / "disk"
    _mount_tmpfs(disk, 24)
    try:
        out = disk / "run.h5"
        p = _rigdaq("record", "--backend", "mock", "--scenario", "dwell", "--duration", "60",
                    "--speed", "2", "--min-free-mb", "0", "--out", str(out))
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and (not out.exists() or out.stat().st_size < 3e6):
            time.sleep(0.05)
        # another process fills the disk (and stops at its first ENOSPC, like dd)
        subprocess.run(
            [sys.executable, "-c",
             "import sys\nf = open(sys.argv[1], 'wb')\ntry:\n    while True:\n"
             "        f.write(b'x' * 65536); f.flush()\nexcept OSError:\n    pass\n",
             str(disk / "filler")], timeout=30, check=True)
        stdout, stderr = p.communicate(timeout=45)
        assert p.returncode == 1, (stdout, stderr)  # an error, not a crash (139) or a hang
        assert "Traceback" not in stderr and "Can't close" not in stderr, stderr
        assert stderr.count("disk full: recording stopped at") == 1, stderr  # not twice
        assert re.search(r"disk full: recording stopped at \d\d:\d\d:\d\d, [\d.]+ s kept in",
                         stdout + stderr), (stdout, stderr)
        (disk / "filler").unlink()
        with open_recording(out) as rec:
            n = rec.n_samples
            assert n > 0
            x = rec.read_raw(0, n)
            np.testing.assert_allclose(x, rig().read(0, n), rtol=0, atol=F32_ATOL)
        assert sorted(q.name for q in disk.iterdir()) == ["run.h5"]  # no reserve file left
    finally:
        subprocess.run(["umount", "-l", str(disk)], capture_output=True, timeout=10)


@pytest.mark.timeout(60)
def test_write_failure___reported_once_on_the_log(settings, tmp_path, caplog):
    settings.saving.pretrigger_s = 0.0
    eng = AcquisitionEngine(
        MockBackend(settings, speed=8.0, duration_s=30, rig=rig()), settings,
        writer_factory=lambda *a, **k: _EnospcAfter(*a, ok=3, flush_interval_s=0.1, **k),
        min_free_bytes=0,
    )
    path = tmp_path / "once.h5"
    with caplog.at_level(logging.WARNING):
        try:
            _record_until_error(eng, path)
        finally:
            eng.stop()
    errors = [r for r in caplog.records if r.levelno >= logging.ERROR and str(path) in r.getMessage()]
    assert len(errors) == 1, [r.getMessage() for r in errors]


class _DyingBackend(MockBackend):
    """The simulated rig until its 5th read, then the card is unplugged."""

    def read(self):
        self.n_reads = getattr(self, "n_reads", 0) + 1
        if self.n_reads == 5:
            raise RuntimeError("NI-DAQmx error -201003: device cannot be accessed")
        return super().read()


@pytest.mark.timeout(30)
def test_backend_failure___reported_once_without_a_traceback(settings, caplog):
    eng = AcquisitionEngine(_DyingBackend(settings, speed=math.inf, rig=rig()), settings)
    with caplog.at_level(logging.WARNING):
        eng.start()
        assert eng.wait(timeout=20)
        eng.stop()
    bad = [r for r in caplog.records if r.levelno >= logging.WARNING]
    assert len(bad) == 1 and "-201003" in bad[0].getMessage() and bad[0].exc_info is None, [
        (r.getMessage(), r.exc_info is not None) for r in bad]
