"""Legacy import of the old VI's TSIG/FFT text files, good and bad."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from postproc.legacy import LegacyFileError, import_legacy_folder, read_tsig
from postproc.recording import open_recording

from .legacy_files import FS, fft_table, tsig_table, write_table

ROOT = Path(__file__).resolve().parents[2]


def _good_folder(folder: Path, n_files: int = 3) -> list[np.ndarray]:
    folder.mkdir(exist_ok=True)
    tables = []
    for k in range(n_files):
        table = tsig_table(sync_hz=600.0 - 50 * k, seed=k)
        path = write_table(folder / f"TSIG_data_{k + 1:04d}.txt", table)
        write_table(folder / f"FFT_data_{k + 1:04d}.txt", fft_table(sync_hz=600.0 - 50 * k))
        os.utime(path, (1_000_000 + 4.0 * k, 1_000_000 + 4.0 * k))  # one every 4 s
        tables.append(table)
    return tables


def test_import_legacy___good_folder___one_snapshot_per_file_in_microns(tmp_path: Path) -> None:
    tables = _good_folder(tmp_path / "in")
    report = import_legacy_folder(tmp_path / "in", tmp_path / "out.h5")
    assert report.ok and len(report.imported) == 3 and len(report.fft_imported) == 3
    with open_recording(tmp_path / "out.h5") as rec:
        assert rec.source == "legacy" and rec.sample_rate_hz == pytest.approx(FS, rel=1e-6)
        assert [s.label for s in rec.snapshots] == [f"TSIG_data_{k:04d}.txt" for k in (1, 2, 3)]
        assert [s.sync_hz for s in rec.snapshots] == [600.0, 550.0, 500.0]
        assert [s.reason for s in rec.snapshots] == ["imported"] * 3
        for k, table in enumerate(tables):
            snap = rec.read_snapshot(k)
            for j, role in enumerate(("FH", "FV", "RH", "RV")):
                # float32 storage of metres: 1e-7 relative
                np.testing.assert_allclose(snap.probes_um[role], table[:, 5 + 2 * j], rtol=1e-6,
                                           atol=1e-5)
            np.testing.assert_array_equal(snap.tach, table[:, 3])
            assert snap.tach_units == "1"
        # files 4 s apart, 0.02 s long: 3.98 s lost between them
        assert [g.lost_samples for g in rec.gaps] == [398_000, 398_000]
        assert rec.time_at(rec.snapshots[2].start) == pytest.approx(8.0)


def test_import_legacy___fft_files___kept_as_auxiliary_datasets(tmp_path: Path) -> None:
    _good_folder(tmp_path / "in", n_files=1)
    import_legacy_folder(tmp_path / "in", tmp_path / "out.h5")
    import h5py

    with h5py.File(tmp_path / "out.h5", "r") as f:
        grp = f["legacy_fft/0001"]
        assert grp.attrs["sync_hz"] == 600.0
        assert grp["freq_hz"].attrs["units"] == "Hz" and grp["FV_um"].attrs["units"] == "um"
        np.testing.assert_allclose(grp["RV_um"][()], fft_table(sync_hz=600.0)[:, 9], atol=1e-6)  # %.6f text


BAD_CASES = {
    "wrong_columns": (lambda t: "\n".join("\t".join(f"{v:.6f}" for v in row[:11]) for row in t),
                      r"TSIG_data_0002\.txt, line 1: wrong column count: 11 columns, expected 12"),
    "non_numeric": (lambda t: _text(t).replace(_text(t).splitlines()[7].split("\t")[5], "abc", 1),
                    r"TSIG_data_0002\.txt, line 8: column 6: non-numeric text 'abc'"),
    "nan": (lambda t: _text(t, nan_row=10), r"TSIG_data_0002\.txt, line 11: column 8: 'nan' is not a finite"),
    "empty": (lambda t: "", r"TSIG_data_0002\.txt: empty file"),
    "truncated": (lambda t: _text(t)[: len(_text(t)) // 2].rsplit("\t", 3)[0],
                  r"TSIG_data_0002\.txt, line \d+: truncated last row: \d+ columns, expected 12"),
    "time_columns": (lambda t: _text(_shift_time(t)),
                     r"TSIG_data_0002\.txt, line 51: inconsistent time columns: column 9"),
    # finite in float64 but inf in the float32 recording: refused, not stored as inf
    "beyond_float32": (lambda t: _text(t, cell=(7, 5, "1e308")),
                       r"TSIG_data_0002\.txt, line 8: column 6 \(FH\): '1e308' does not fit the "
                       r"recording's float32 samples"),
    "beyond_float32_time": (lambda t: _text(t, cell=(0, 2, "-4e38")),
                            r"line 1: column 3 \(t\): '-4e38' does not fit"),
    "probe_beyond_card": (lambda t: _text(t, cell=(20, 11, "-25000")),
                          r"line 21: column 12 \(RV\): '-25000' µm is beyond ±10000 µm"),
    "tach_beyond_card": (lambda t: _text(t, cell=(3, 3, "1e30")),
                         r"line 4: column 4 \(Tach\): '1e30' is beyond ±100 "),
    "sync_above_nyquist": (lambda t: _text(t, cell=(0, 1, "60000")),
                           r"line 1: column 2 \(Sync\) 60000 Hz is above the Nyquist "
                           r"frequency 50000 Hz"),
}


def _text(table: np.ndarray, nan_row: int | None = None,
          cell: tuple[int, int, str] | None = None) -> str:
    rows = ["\t".join(f"{v:.6f}" for v in row) for row in table]
    if nan_row is not None:
        cell = (nan_row, 7, "nan")
    if cell is not None:
        row, col, text = cell
        cells = rows[row].split("\t")
        cells[col] = text
        rows[row] = "\t".join(cells)
    return "\n".join(rows) + "\n"


def _shift_time(table: np.ndarray) -> np.ndarray:
    table = table.copy()
    table[50:, 8] += 0.5
    return table


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_import_legacy___bad_file___reported_with_line_and_reason_rest_imported(
    tmp_path: Path, case: str
) -> None:
    tables = _good_folder(tmp_path / "in")
    make, message = BAD_CASES[case]
    (tmp_path / "in" / "TSIG_data_0002.txt").write_text(make(tables[1]))
    report = import_legacy_folder(tmp_path / "in", tmp_path / "out.h5")
    assert not report.ok
    assert len(report.errors) == 1
    assert report.errors[0].path.name == "TSIG_data_0002.txt"
    assert __import__("re").search(message, str(report.errors[0])), str(report.errors[0])
    with open_recording(tmp_path / "out.h5") as rec:
        assert [s.label for s in rec.snapshots] == ["TSIG_data_0001.txt", "TSIG_data_0003.txt"]
        np.testing.assert_allclose(rec.read_snapshot(1).probes_um["FH"], tables[2][:, 5], atol=1e-5)


def test_read_tsig___different_sample_rate___file_refused_from_the_recording(tmp_path: Path) -> None:
    folder = tmp_path / "in"
    _good_folder(folder, n_files=2)
    write_table(folder / "TSIG_data_0003.txt", tsig_table(fs=50_000.0))
    report = import_legacy_folder(folder, tmp_path / "out.h5")
    assert [e.path.name for e in report.errors] == ["TSIG_data_0003.txt"]
    assert "sample rate 50000 Hz differs from 100000 Hz" in str(report.errors[0])


def test_read_tsig___binary_garbage___is_a_legacy_error(tmp_path: Path) -> None:
    path = tmp_path / "TSIG_data_0001.txt"
    path.write_bytes(b"\x00\xff\xfe" * 100)
    with pytest.raises(LegacyFileError, match=r"TSIG_data_0001\.txt, line 1: not a text file"):
        read_tsig(path)


def test_postproc_import_legacy_command___one_bad_file___imports_rest_and_exits_nonzero(
    tmp_path: Path,
) -> None:
    tables = _good_folder(tmp_path / "in")
    (tmp_path / "in" / "TSIG_data_0003.txt").write_text(BAD_CASES["nan"][0](tables[2]))
    out = tmp_path / "out.h5"
    proc = subprocess.run(
        [sys.executable, "-m", "postproc.cli", "import-legacy", str(tmp_path / "in"), "--out", str(out)],
        capture_output=True, text=True, cwd=ROOT, timeout=120,
    )
    assert proc.returncode == 1, proc.stderr
    assert "imported 2 TSIG file(s) and 3 FFT file(s)" in proc.stdout
    assert "error: TSIG_data_0003.txt, line 11: column 8: 'nan' is not a finite number" in proc.stdout
    assert "Traceback" not in proc.stdout + proc.stderr
    with open_recording(out) as rec:
        assert len(rec.snapshots) == 2


def test_postproc_import_legacy_command___existing_output___clear_error_exit_2(tmp_path: Path) -> None:
    _good_folder(tmp_path / "in", n_files=1)
    out = tmp_path / "out.h5"
    out.write_text("keep me")
    proc = subprocess.run(
        [sys.executable, "-m", "postproc.cli", "import-legacy", str(tmp_path / "in"), "--out", str(out)],
        capture_output=True, text=True, cwd=ROOT, timeout=120,
    )
    assert proc.returncode == 2
    assert "out.h5: file exists; recordings are never overwritten" in proc.stderr
    assert out.read_text() == "keep me"


def test_read_fft___amplitude_beyond_float32___refused_with_line_and_column(tmp_path: Path) -> None:
    from postproc.legacy import read_fft

    rows = ["\t".join(f"{v:.6f}" for v in row) for row in fft_table()]
    cells = rows[4].split("\t")
    cells[5] = "1e308"
    rows[4] = "\t".join(cells)
    path = tmp_path / "FFT_data_0001.txt"
    path.write_text("\n".join(rows) + "\n")
    with pytest.raises(LegacyFileError, match=r"FFT_data_0001\.txt, line 5: column 6 \(FV\): "
                       r"'1e308' does not fit"):
        read_fft(path)


def test_read_tsig___time_step_faster_than_any_card___refused(tmp_path: Path) -> None:
    path = write_table(tmp_path / "TSIG_data_0001.txt", tsig_table(fs=1e6, sync_hz=50.0))
    with pytest.raises(LegacyFileError, match=r"a sample rate of 1e\+06 Hz; the VI's card samples at most"):
        read_tsig(path)


def _import_cli(tmp_path: Path, out: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "postproc.cli", "import-legacy", str(tmp_path / "in"), "--out", out],
        capture_output=True, text=True, cwd=tmp_path, timeout=120,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )


@pytest.mark.parametrize(
    ("out", "message"),
    [
        ("afile/x.h5", "afile/x.h5: afile is a file, not a folder"),
        ("nodir/sub/x.h5", "nodir/sub/x.h5: folder nodir/sub does not exist; create it first"),
        ("afile", "afile: file exists; recordings are never overwritten"),
    ],
)
def test_postproc_import_legacy_command___unusable_out___one_line_error_before_reading(
    tmp_path: Path, out: str, message: str
) -> None:
    _good_folder(tmp_path / "in", n_files=1)
    (tmp_path / "afile").write_text("keep")
    proc = _import_cli(tmp_path, out)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr == f"postproc import-legacy: error: {message}\n"
    assert proc.stdout == ""
    assert (tmp_path / "afile").read_text() == "keep"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "in"]


def test_postproc_import_legacy_command___read_only_folder___one_line_error(tmp_path: Path) -> None:
    _good_folder(tmp_path / "in", n_files=1)
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        if os.access(ro, os.W_OK):
            pytest.skip("running as root: a read-only folder is still writable")
        proc = _import_cli(tmp_path, "ro/x.h5")
    finally:
        ro.chmod(0o755)
    assert proc.returncode == 2
    assert proc.stderr == "postproc import-legacy: error: ro/x.h5: folder ro is not writable\n"
