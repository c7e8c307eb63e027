"""The HDF5 recording format: round trip, SWMR reading, crash safety, bad files."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

import h5py
import numpy as np
import pytest

from postproc.model import ChannelInfo, FormatError, RigMetadata, rig_channels
from postproc.recording import SCHEMA_VERSION, RecordingWriter, open_recording

from .writer_process import expected

HERE = Path(__file__).parent
WRITER = HERE / "writer_process.py"


def _write_demo(path: Path, n_blocks: int = 3, block: int = 20_000) -> np.ndarray:
    rng = np.random.default_rng(1)
    chans = rig_channels(spare=1)
    data = rng.normal(0.0, 3.0, size=(len(chans), n_blocks * block)).astype(np.float32)
    meta = RigMetadata(test_id="T-17", clearance_m=33e-6, shim_m=25.4e-6,
                       imbalance_kg_m=480e-9, notes="baseline ü")
    with RecordingWriter(path, chans, 102_400.0, metadata=meta, source="mock",
                         device="Simulated rig", requested_rate_hz=100_000.0,
                         settings={"tach": {"threshold_v": 1.5}},
                         start_time=datetime(2026, 12, 1, 9, 30, tzinfo=UTC)) as w:
        for k in range(n_blocks):
            w.append(data[:, k * block:(k + 1) * block])
            if k == 1:
                w.add_gap(1234, "overflow -200279")
        w.add_snapshot(0, block, "manual", label="first")
        w.add_snapshot(block, 2 * block, "speed_step", sync_hz=1000.0)
    return data


def test_recording___write_then_read___round_trips_every_field(tmp_path: Path) -> None:
    path = tmp_path / "r.h5"
    data = _write_demo(path)
    with open_recording(path) as rec:
        assert rec.schema_version == SCHEMA_VERSION
        assert rec.complete
        assert rec.sample_rate_hz == 102_400.0 and rec.requested_rate_hz == 100_000.0
        assert rec.start_time == datetime(2026, 12, 1, 9, 30, tzinfo=UTC)
        assert rec.source == "mock" and rec.device == "Simulated rig"
        assert rec.metadata.test_id == "T-17" and rec.metadata.notes == "baseline ü"
        assert rec.metadata.imbalance_kg_m == pytest.approx(480e-9)
        assert rec.settings == {"tach": {"threshold_v": 1.5}}
        assert rec.channels == rig_channels(spare=1)
        assert rec.n_samples == data.shape[1]
        np.testing.assert_array_equal(rec.read_raw(0, rec.n_samples), data.astype(np.float64))
        assert [(g.index, g.lost_samples) for g in rec.gaps] == [(40_000, 1234)]
        assert [s.reason for s in rec.snapshots] == ["manual", "speed_step"]
        assert rec.snapshots[0].label == "first"
        assert math.isnan(rec.snapshots[0].sync_hz) and rec.snapshots[1].sync_hz == 1000.0
        # time accounts for the gap: sample 40 000 comes 1234 periods late
        assert rec.time_at(39_999) == pytest.approx(39_999 / 102_400.0)
        assert rec.time_at(40_000) == pytest.approx((40_000 + 1234) / 102_400.0)
        assert rec.duration_s == pytest.approx((60_000 + 1234) / 102_400.0)


def test_recording___every_dataset___carries_units(tmp_path: Path) -> None:
    path = tmp_path / "r.h5"
    _write_demo(path)
    with h5py.File(path, "r") as f:
        seen = []
        f.visititems(lambda name, obj: seen.append(name) if isinstance(obj, h5py.Dataset) else None)
        assert len(seen) == 9  # with /valid_samples
        for name in seen:
            assert "units" in f[name].attrs, name
        assert f["channels/FH"].attrs["units"] == "V"
        assert json.loads(f["gaps"].attrs["units"])["lost_samples"] == "sample periods"


def test_read_snapshot___probe_channels___are_plus_x_plus_y_microns(tmp_path: Path) -> None:
    chans = rig_channels()
    gain = 11_000.0  # V/m
    x_m, y_m = 2e-6, -3e-6
    block = np.zeros((5, 1000))
    block[0] = -x_m * gain  # FH inverted: +X displacement gives negative volts
    block[1] = y_m * gain   # FV not inverted
    block[2] = -x_m * gain * 2
    block[3] = y_m * gain * 2
    block[4] = -4.8
    path = tmp_path / "r.h5"
    with RecordingWriter(path, chans, 100_000.0) as w:
        w.append(block)
        w.add_snapshot(100, 900, "manual")
    with open_recording(path) as rec:
        snap = rec.read_snapshot(0)
    assert snap.n_samples == 800 and snap.t0_s == pytest.approx(0.001)
    np.testing.assert_allclose(snap.probes_um["FH"], 2.0, rtol=1e-6)
    np.testing.assert_allclose(snap.probes_um["FV"], -3.0, rtol=1e-6)
    np.testing.assert_allclose(snap.probes_um["RH"], 4.0, rtol=1e-6)
    np.testing.assert_allclose(snap.probes_um["RV"], -6.0, rtol=1e-6)
    np.testing.assert_allclose(snap.tach, -4.8, rtol=1e-6)
    assert snap.tach_units == "V" and set(snap.raw_v) == {"FH", "FV", "RH", "RV"}


def test_read_snapshot___large_recording___reads_only_the_window(tmp_path: Path) -> None:
    """A 0.2 s snapshot of a long file is read without touching the rest."""
    path = tmp_path / "long.h5"
    chans = rig_channels()
    with RecordingWriter(path, chans, 100_000.0) as w:
        for k in range(30):  # 30 s, 60 MB
            w.append(expected(k * 100_000, (k + 1) * 100_000, 5))
        w.add_snapshot(2_500_000, 2_520_000, "manual")
    import tracemalloc

    with open_recording(path) as rec:
        tracemalloc.start()
        snap = rec.read_snapshot(0)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert peak < 20 * 20_000 * 8 * 5  # a few copies of the window, not 60 MB
    np.testing.assert_array_equal(snap.tach, expected(2_500_000, 2_520_000, 5)[4])


def _start_writer(path: Path, seconds: float = 30.0) -> subprocess.Popen[str]:
    proc = subprocess.Popen(
        [sys.executable, str(WRITER), str(path), "--seconds", str(seconds)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        cwd=HERE.parents[1],
    )
    assert proc.stdout is not None
    line = proc.stdout.readline()
    assert line.strip() == "started", proc.stderr.read() if proc.stderr else line
    return proc


def _wait_flushed(proc: subprocess.Popen[str], at_least: int) -> int:
    assert proc.stdout is not None
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if line.startswith("flushed "):
            n = int(line.split()[1])
            if n >= at_least:
                return n
    raise AssertionError("writer process did not report flushes")


def test_recording___reader_in_another_process___sees_data_grow_while_written(
    tmp_path: Path,
) -> None:
    path = tmp_path / "live.h5"
    proc = _start_writer(path)
    try:
        _wait_flushed(proc, 50_000)
        rec = open_recording(path)
        assert not rec.complete
        sizes = []
        for _ in range(4):
            time.sleep(0.3)
            rec.refresh()
            sizes.append(rec.n_samples)
            n = rec.n_samples
            np.testing.assert_array_equal(rec.read_raw(n - 5000, n), expected(n - 5000, n, 5))
        assert sizes == sorted(sizes) and sizes[-1] > sizes[0]
        assert len(rec.snapshots) >= 1
        snap = rec.read_snapshot(-1)
        np.testing.assert_array_equal(snap.tach, expected(snap.snapshot.start,
                                                           snap.snapshot.stop, 5)[4])
        rec.close()
    finally:
        proc.kill()
        proc.communicate(timeout=30)


def test_recording___writer_killed_with_sigkill___file_opens_with_every_flushed_sample(
    tmp_path: Path,
) -> None:
    path = tmp_path / "killed.h5"
    proc = _start_writer(path)
    flushed = _wait_flushed(proc, 300_000)
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    with open_recording(path) as rec:
        assert not rec.complete  # the writer never closed it
        assert rec.n_samples >= flushed
        np.testing.assert_array_equal(rec.read_raw(0, rec.n_samples),
                                      expected(0, rec.n_samples, 5))
        assert len(rec.snapshots) >= flushed // 50_000 - 1
        for snap in rec.snapshots:
            assert snap.stop <= rec.n_samples


def test_writer___wrong_block_shape___names_file_and_both_shapes(tmp_path: Path) -> None:
    with RecordingWriter(tmp_path / "r.h5", rig_channels(), 1e5) as w:
        with pytest.raises(ValueError, match=r"r\.h5: block shape \(4, 10\) does not match \(5, n\)"):
            w.append(np.zeros((4, 10)))


def test_writer___existing_file___is_never_overwritten(tmp_path: Path) -> None:
    path = tmp_path / "r.h5"
    path.write_bytes(b"precious")
    with pytest.raises(FileExistsError, match="never overwritten"):
        RecordingWriter(path, rig_channels(), 1e5)
    assert path.read_bytes() == b"precious"


def test_channel_info___zero_gain___refused_naming_the_field() -> None:
    with pytest.raises(ValueError, match="'FH': probe_gain_v_per_m must be > 0"):
        ChannelInfo("FH", "FH", probe_gain_v_per_m=0.0)


def test_open_recording___newer_schema___rejected_with_clear_message(tmp_path: Path) -> None:
    path = tmp_path / "r.h5"
    _write_demo(path, n_blocks=1)
    with h5py.File(path, "r+") as f:
        f.attrs["schema_version"] = SCHEMA_VERSION + 1
    with pytest.raises(FormatError, match=rf"r\.h5: schema_version {SCHEMA_VERSION + 1} is not supported"):
        open_recording(path)


def test_open_recording___not_a_recording___names_the_attribute(tmp_path: Path) -> None:
    path = tmp_path / "other.h5"
    with h5py.File(path, "w") as f:
        f["x"] = np.arange(3)
    with pytest.raises(FormatError, match=r"other\.h5: not a rig recording \(attribute /@format"):
        open_recording(path)


def test_open_recording___text_file___is_a_format_error_not_a_traceback(tmp_path: Path) -> None:
    path = tmp_path / "notes.h5"
    path.write_text("hello")
    with pytest.raises(FormatError, match=r"notes\.h5: not a readable HDF5 file"):
        open_recording(path)


def test_open_recording___missing_channel_dataset___names_it(tmp_path: Path) -> None:
    path = tmp_path / "r.h5"
    _write_demo(path, n_blocks=1)
    with h5py.File(path, "r+") as f:
        del f["channels/RV"]
    with pytest.raises(FormatError, match=r"dataset /channels/RV is missing"):
        open_recording(path)


def test_open_recording___snapshot_past_the_data___ignored_with_warning(tmp_path: Path) -> None:
    path = tmp_path / "r.h5"
    with RecordingWriter(path, rig_channels(), 1e5) as w:
        w.append(np.zeros((5, 1000)))
        w.add_snapshot(0, 500, "manual")
        w.add_snapshot(500, 5000, "timed")  # still filling when the writer stopped
    with open_recording(path) as rec:
        assert len(rec.snapshots) == 1
        assert "reaches past the 1000 stored samples" in rec.warnings[0]


# -- truncated files: refused at once, never a hang in HDF5's SWMR retry loop --------------

_OPEN_SNIPPET = (
    "import sys\n"
    "from postproc.model import FormatError\n"
    "from postproc.recording import open_recording\n"
    "try:\n"
    "    with open_recording(sys.argv[1]) as rec:\n"
    "        rec.read_raw(0, rec.n_samples) if rec.n_samples else None\n"
    "except FormatError as err:\n"
    "    print(err)\n"
    "    sys.exit(3)\n"
)


def _open_in_subprocess(path: Path, timeout_s: float = 30.0) -> subprocess.CompletedProcess[str]:
    """open_recording in a child process: a hang inside HDF5 ignores signals, so it
    can only be bounded from outside (the timeout fails the test instead of the run)."""
    return subprocess.run([sys.executable, "-c", _OPEN_SNIPPET, str(path)],
                          capture_output=True, text=True, timeout=timeout_s,
                          cwd=HERE.parents[1], env={**os.environ, "PYTHONPATH": str(HERE.parents[2])})


@pytest.mark.parametrize("fraction", [0.5, 0.1, 0.01])
def test_open_recording___truncated_copy___format_error_naming_file_and_sizes(
    tmp_path: Path, fraction: float
) -> None:
    good = tmp_path / "good.h5"
    _write_demo(good)
    cut = tmp_path / "trunc.h5"
    cut.write_bytes(good.read_bytes()[: int(good.stat().st_size * fraction)])
    t0 = time.monotonic()
    res = _open_in_subprocess(cut)
    assert res.returncode == 3, res.stderr
    line = res.stdout.strip()
    assert "\n" not in line and "Traceback" not in res.stderr
    assert line.startswith(f"{cut}: truncated recording: the file has {cut.stat().st_size} bytes")
    assert f"says {good.stat().st_size}" in line
    assert time.monotonic() - t0 < 20


def test_open_recording___truncated_copy_of_crashed_swmr_file___refused_after_short_watch(
    tmp_path: Path,
) -> None:
    """A writer killed mid-run leaves the SWMR-write flag set; a cut copy of that file
    does not grow, so it is truncated too (after the short growth watch)."""
    path = tmp_path / "killed.h5"
    proc = _start_writer(path)
    _wait_flushed(proc, 100_000)
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)
    cut = tmp_path / "cut.h5"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with open(cut, "rb") as fh:
        assert fh.read(12)[11] & 0x04  # the SWMR-write flag is still set
    res = _open_in_subprocess(cut)
    assert res.returncode == 3 and "truncated recording" in res.stdout, res.stderr


def test_open_recording___zero_byte_file___format_error(tmp_path: Path) -> None:
    path = tmp_path / "empty.h5"
    path.write_bytes(b"")
    with pytest.raises(FormatError, match=r"empty\.h5: empty file \(0 bytes\)"):
        open_recording(path)


def test_open_recording___file_being_written___opens_every_time_while_it_grows(
    tmp_path: Path,
) -> None:
    """The truncation check must never mistake a live SWMR file for a cut one."""
    path = tmp_path / "live.h5"
    proc = _start_writer(path, seconds=30.0)
    try:
        _wait_flushed(proc, 20_000)
        seen = []
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline:
            with open_recording(path) as rec:
                assert not rec.complete
                seen.append(rec.n_samples)
        assert len(seen) >= 5 and seen[-1] > seen[0]
    finally:
        proc.kill()
        proc.communicate(timeout=30)


def test_read_block___chunk_reads___equal_h5py_selections_across_chunk_boundaries(
    tmp_path: Path,
) -> None:
    """The whole-chunk read path returns what a selection read does, at any range."""
    path = tmp_path / "blocks.h5"
    chans = rig_channels()
    rng = np.random.default_rng(3)
    data = rng.normal(0.0, 1.0, size=(len(chans), 300_000)).astype(np.float32)
    with RecordingWriter(path, chans, 100_000.0) as w:
        for k in range(0, 300_000, 30_000):
            w.append(data[:, k:k + 30_000])
    names = [c.name for c in chans]
    with open_recording(path) as rec, h5py.File(path, "r") as f:
        chunk = f["channels"][names[0]].chunks[0]
        assert chunk < 300_000 // 3   # several chunks: the ranges below cross their edges
        ranges = [(0, 1), (0, chunk), (chunk - 1, chunk + 1), (5, 3 * chunk + 7),
                  (chunk, 2 * chunk), (299_990, 300_000), (0, 300_000)]
        ranges += [tuple(sorted(rng.integers(0, 300_001, 2))) for _ in range(30)]
        for a, b in ranges:     # in an order that revisits and skips the kept chunk
            if a == b:
                continue
            got = rec.read_block(a, b)
            want = np.stack([f["channels"][n][a:b] for n in names])
            np.testing.assert_array_equal(got, want)
            np.testing.assert_array_equal(got, data[:, a:b])
        # another dtype is read (and converted) through h5py: the same values
        np.testing.assert_array_equal(rec.read_block(10, 70_000, np.float64),
                                      data[:, 10:70_000].astype(np.float64))


def test_read_block___compressed_copy___falls_back_to_h5py_with_the_same_samples(
    tmp_path: Path,
) -> None:
    path = tmp_path / "plain.h5"
    data = _write_demo(path)
    packed = tmp_path / "packed.h5"
    with h5py.File(path, "r") as src, h5py.File(packed, "w") as dst:
        for key, value in src.attrs.items():
            dst.attrs[key] = value
        for name in ("gaps", "snapshots"):
            src.copy(name, dst)
        grp = dst.create_group("channels")
        for key, value in src["channels"].attrs.items():
            grp.attrs[key] = value
        for name, ds in src["channels"].items():
            out = grp.create_dataset(name, data=ds[()], chunks=(4096,), compression="gzip",
                                     maxshape=(None,))
            for key, value in ds.attrs.items():
                out.attrs[key] = value
    with open_recording(packed) as rec:
        np.testing.assert_array_equal(rec.read_block(1000, 50_000), data[:, 1000:50_000])


def test_read_block___file_being_written___matches_selection_reads_as_it_grows(
    tmp_path: Path,
) -> None:
    """Chunks a writer is still filling are read again, not served from the kept buffer."""
    path = tmp_path / "live_blocks.h5"
    proc = _start_writer(path)
    try:
        _wait_flushed(proc, 80_000)
        rec = open_recording(path)
        for _ in range(5):
            time.sleep(0.25)
            rec.refresh()
            n = rec.n_samples
            a = max(n - 70_000, 0)
            np.testing.assert_array_equal(rec.read_block(a, n), rec.read_raw(a, n))
        rec.close()
    finally:
        proc.kill()
        proc.communicate(timeout=30)
