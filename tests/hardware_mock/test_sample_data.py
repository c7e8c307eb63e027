"""The documentation's sample set: complete, small, what the pages say it is."""

from __future__ import annotations

import numpy as np
import pytest

from calibration.fit import calibrate
from calibration.points import read_points_csv
from hardware_mock.sample_data import SAMPLE_RATE_HZ, main, write_sample_data
from postproc.legacy import import_legacy_folder
from postproc.recording import open_recording


@pytest.fixture(scope="module")
def sample(tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("sample") / "sample-data"
    files = write_sample_data(out)
    return out, files


def test_sample_data___every_documented_file___written_and_small(sample) -> None:
    out, files = sample
    names = {p.relative_to(out).as_posix() for p in files}
    assert {"coastdown.h5", "baseline.h5", "README.txt"} <= names
    assert {f"legacy/TSIG_data_{k:04d}.txt" for k in range(1, 9)} <= names
    assert {f"legacy/FFT_data_{k:04d}.txt" for k in range(1, 9)} <= names
    assert {f"calibration/{p}_{m}.csv" for p in ("FH", "FV", "RH", "RV")
            for m in ("multimeter", "daq")} | {"calibration/failed_multimeter.csv"} <= names
    # README.txt: the command, then the list of files, no broken sentence between them
    readme = (out / "README.txt").read_text(encoding="utf-8").split("\n\n")
    assert readme[1].strip() == "python -m hardware_mock.sample_data OUT_DIR"
    assert readme[2].startswith("``coastdown.h5``"), readme[2]
    size_mb = sum(p.stat().st_size for p in files) / 1e6
    assert size_mb < 15, f"{size_mb:.1f} MB: the sample set must stay a few MB"


def test_sample_data___recordings___coast_down_through_the_critical(sample) -> None:
    out, _ = sample
    for name, test_id in (("coastdown.h5", "sample-coastdown"), ("baseline.h5", "sample-baseline")):
        with open_recording(out / name) as rec:
            assert rec.sample_rate_hz == SAMPLE_RATE_HZ
            assert [c.name for c in rec.channels] == ["FH", "FV", "RH", "RV", "TACH"]
            assert rec.metadata.test_id == test_id
            assert not rec.gaps
            assert 5.0 < rec.duration_s < 9.0
            raw = rec.read_raw(0, rec.n_samples)
            assert np.all(np.abs(raw) < 10.0), "no channel may clip"


def test_sample_data___legacy_folder___imports_with_estimated_gaps(sample, tmp_path) -> None:
    out, _ = sample
    report = import_legacy_folder(out / "legacy", tmp_path / "old.h5")
    assert report.ok and len(report.imported) == 8 and len(report.fft_imported) == 8
    with open_recording(tmp_path / "old.h5") as rec:
        assert len(rec.snapshots) == 8
        assert all(g.lost_samples > 0 for g in rec.gaps), "file times give every gap"


def test_sample_data___calibration_points___good_probes_accepted_failed_one_rejected(sample) -> None:
    out, _ = sample
    for probe in ("FH", "FV", "RH", "RV"):
        for method in ("multimeter", "daq"):
            pts = read_points_csv(out / f"calibration/{probe}_{method}.csv", method=method)
            assert calibrate(pts.points, method=method).decision.accepted, (probe, method)
    pts = read_points_csv(out / "calibration/failed_multimeter.csv")
    assert not calibrate(pts.points).decision.accepted


def test_sample_data___existing_set___refused_without_force(sample, capsys) -> None:
    out, _ = sample
    assert main([str(out)]) == 2
    err = capsys.readouterr().err
    assert "already holds" in err and "--force" in err and "Traceback" not in err
