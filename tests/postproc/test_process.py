"""``postproc process``: the batch driver against the simulated rig's ground truth.

Recordings are made with ``hardware_mock.SimulatedRig`` (tests only) and the
real ``RecordingWriter``; the pipeline reads them back through
``postproc.recording`` like any rig recording.
"""

from __future__ import annotations

import io
import math
import re
from dataclasses import replace
from pathlib import Path

import h5py
import numpy as np
import pytest

from hardware_mock import SCENARIOS, SimulatedRig
from postproc import cli
from postproc.batch import process_inputs
from postproc.model import RigMetadata, rig_channels
from postproc.phase import compensate_phase_deg
from postproc.recording import RecordingWriter
from postproc.results import ProcessOptions
from postproc.tables import read_csv

FS = 100_000.0
# spin-up to 60 krpm in 5 s (the rig's 200 Hz/s: 120 krpm in ~10 s), τ = 6 s coast-down, ~22 s
SHORT = replace(SCENARIOS["coastdown_short"], spinup_s=5.0)


def record(path: Path, scenario, *, fs: float = FS, seed: int = 1, snapshots=(),
           edit=None, channels=None) -> SimulatedRig:
    """Write the rig's output into a recording; ``edit(start, block)`` may alter blocks."""
    rig = SimulatedRig(scenario, sample_rate_hz=fs, seed=seed)
    chans = channels or rig.channels
    keep = [i for i, c in enumerate(rig.channels) if c.name in {ch.name for ch in chans}]
    with RecordingWriter(path, chans, rig.sample_rate_hz, source="mock", device="Simulated rig",
                         metadata=RigMetadata(test_id=f"test {scenario.name}")) as w:
        for start, block in rig.stream(int(fs * 0.5)):
            block = block.copy()
            if edit is not None:
                edit(start, block)
            w.append(block[keep])
        for a, b in snapshots:
            w.add_snapshot(a, b, "manual")
    return rig


def _rows(path: Path, **match) -> list[dict[str, str]]:
    return [r for r in read_csv(path) if all(r[k] == v for k, v in match.items())]


def _f(rows, key):
    return np.array([float(r[key]) for r in rows])


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """The short coast-down, recorded continuously and processed once (no figures)."""
    d = tmp_path_factory.mktemp("short")
    rig = record(d / "short.h5", SHORT)
    status, results = process_inputs([d / "short.h5"], d / "out", ProcessOptions(figures=False),
                                      stream=io.StringIO())
    return rig, d / "out", status, results[0]


def test_process___continuous_coastdown___windows_of_0p2s_and_clean_exit(short_run):
    rig, out, status, res = short_run
    assert status == 0 and res.ok
    assert res.mode == "continuous"
    # consecutive 20,000-sample windows, the partial last one dropped
    assert len(res.windows) == int(rig.duration_s * FS) // 20_000
    counts = {s: res.count(s) for s in ("ok", "warning", "partial", "skipped", "failed")}
    assert counts["failed"] == counts["partial"] == 0
    # only the rest before the spin-up (0.5 s), the first ~0.3 s of it (speed 0 -> 100 Hz in
    # one window: too few or too irregular revolutions) and the stop after touchdown are skipped
    skipped = [w for w in res.windows if w.status == "skipped"]
    assert skipped and all(w.time_s < 1.0 or w.time_s > 20.0 for w in skipped)
    for name in ("sync.csv", "major_axis.csv", "centerline.csv", "subsync.csv", "coastdown.csv",
                 "coastdown_fit.csv", "subsync_events.csv", "spectra.h5", "summary.json",
                 "result.json"):
        assert (out / name).is_file(), name
    assert not (out / "sync_minus_baseline.csv").exists()


def test_process___coastdown___1x_amplitude_and_phase_match_ground_truth(short_run):
    rig, out, _, res = short_run
    head = read_csv(out / "sync.csv")[0]
    for col in ("snapshot", "time_s", "speed_rpm", "channel", "order", "amp_um", "phase_deg",
                "phase_comp_deg", "method", "flag"):
        assert col in head
    for role in ("FH", "FV", "RH", "RV"):
        rows = [r for r in _rows(out / "sync.csv", channel=role, order="1")
                if float(r["time_s"]) > 6.6 and float(r["speed_rpm"]) > 30_000]
        assert len(rows) >= 15
        t = _f(rows, "time_s")
        truth = rig.truth(t)
        p = _f(rows, "amp_um") * np.exp(1j * np.deg2rad(_f(rows, "phase_deg")))
        pt = truth.phasor_m[role][1] * 1e6
        # the default estimator's error is ~0.2 % / 0.15° here (noise 0.15 µm on 2–4 µm and
        # the window-averaging of a 3 %/window coast-down); 1 % and 0.5° leave margin
        assert np.max(np.abs(np.abs(p) / np.abs(pt) - 1)) < 0.01, role
        assert np.max(np.abs(np.angle(p / pt, deg=True))) < 0.5, role
        ph = _f(rows, "phase_deg")
        assert np.all((ph <= 0) & (ph > -360))
        assert _f(rows, "speed_rpm") == pytest.approx(truth.speed_rpm, rel=1e-3)


def test_process___coastdown___compensated_phase_is_minus_response_lag(short_run):
    """With the runout removed, phase_comp is −(lag behind the imbalance), → −180° at speed."""
    rig, _, _, res = short_run
    coast = [w for w in res.windows if w.time_s > 6.6 and w.speed_rpm > 8_000 and w.status == "ok"]
    t = np.array([w.time_s for w in coast])
    truth = rig.truth(t)
    for role in ("FH", "FV", "RH", "RV"):
        p = np.array([w.channels[role].phasors[1.0] for w in coast]) - truth.runout_1x_m[role]
        comp = compensate_phase_deg(np.angle(p, deg=True), res.zeta_deg[role])
        err = (comp + truth.response_lag_deg + 180.0) % 360.0 - 180.0
        # 1X phase error ≤ 0.5° (above) on the runout-free part; near 8 krpm the dynamic part
        # is ~1 µm next to ~0.8 µm runout, so allow 2°
        assert np.max(np.abs(err)) < 2.0, role
        top = truth.speed_rpm > 50_000
        assert np.all(comp[top] < -150) and np.all(comp[top] > -200)


def test_process___coastdown___major_axis_and_centerline_match_ground_truth(short_run):
    rig, out, _, _ = short_run
    from postproc.orbit import ellipse_from_phasors

    rows = [r for r in _rows(out / "major_axis.csv", plane="Front", order="1")
            if float(r["time_s"]) > 6.6 and float(r["speed_rpm"]) > 30_000]
    truth = rig.truth(_f(rows, "time_s"))
    ell = ellipse_from_phasors(truth.phasor_m["FH"][1], truth.phasor_m["FV"][1])
    assert _f(rows, "major_um") == pytest.approx(ell.major * 1e6, rel=0.01)
    # the major axis's direction: 1 % on the phasors moves it by well under 1° unless the
    # orbit is nearly circular (minor/major > 0.9 makes the direction ill-defined)
    elongated = ell.minor < 0.9 * ell.major
    assert elongated.sum() >= 5
    d_ang = (_f(rows, "major_angle_deg") - np.degrees(ell.angle_rad) + 90.0) % 180.0 - 90.0
    assert np.max(np.abs(d_ang[elongated])) < 2.0
    assert {r["precession"] for r in rows} == {"forward"}

    cl = read_csv(out / "centerline.csv")
    front = [r for r in cl if r["plane"] == "Front"]
    ref = [r for r in front if r["is_reference"] == "1"]
    assert len(ref) == 1 and float(ref[0]["x_norm_um"]) == 0.0
    sel = [r for r in front if float(r["speed_rpm"]) > 8_000]
    t = _f(sel, "time_s")
    tr, tref = rig.truth(t), rig.truth(np.array([float(ref[0]["time_s"])]))
    for col, role in (("x_norm_um", "FH"), ("y_norm_um", "FV")):
        expected = (tr.dc_m[role] - tref.dc_m[role][0]) * 1e6
        # a window holds a non-integer number of revolutions: the mean carries up to
        # A/(π·revs) ≈ 4 µm/(π·27) ≈ 0.05 µm of the 1X; noise adds 0.15/√20000 µm
        assert _f(sel, col) == pytest.approx(expected, abs=0.1), role


def test_process___coastdown___tau_fit_and_whirl_onset_end(short_run):
    rig, out, _, res = short_run
    fit = read_csv(out / "coastdown_fit.csv")[0]
    # the mock's coast-down is exactly exponential (τ = 6 s); speed errors ~1e-4
    assert float(fit["tau_s"]) == pytest.approx(SHORT.coastdown_tau_s, rel=2e-3)
    assert 0 < float(fit["tau_std_s"]) < 0.01
    assert fit["ok"] == "1"
    # whirl (ratio 0.42) exists from 45 to 90 krpm with 4 krpm ramps; the run tops at 60 krpm:
    # it starts on the way up and stops on the way down near 45 krpm
    sub = [r for r in _rows(out / "subsync.csv", channel="FH") if r["above_threshold"] == "1"]
    assert len(sub) > 10
    assert _f(sub, "whirl_ratio") == pytest.approx(SHORT.whirl_ratio, abs=0.01)
    ev = _rows(out / "subsync_events.csv", channel="FH")
    assert len(ev) == 1
    for key in ("onset_rpm", "end_rpm"):
        assert 41_000 < float(ev[0][key]) < 49_000
    # the first event starts during the run-up (time order)
    assert float(ev[0]["onset_time_s"]) < 6.0 < float(ev[0]["end_time_s"])


def test_process___spectra_h5___one_row_per_window_in_metres(short_run):
    _, out, _, res = short_run
    with h5py.File(out / "spectra.h5", "r") as f:
        assert f["amp/FH"].shape[0] == len(res.windows)
        assert f["amp"].attrs["units"] == "m" and f.attrs["window"] == "hann"
        row = int(np.nanargmax(f["speed_hz"][()]))
        spd = f["speed_hz"][row]
        k = int(np.argmin(np.abs(f["freq_hz"][()] - spd)))
        # the 1X peak of the fastest window: ~3.9 µm 0-pk at 60 krpm (Hann, ≤15 % scallop)
        assert 2.5e-6 < float(np.max(f["amp/FH"][row, k - 2 : k + 3])) < 4.5e-6


def test_process___snapshots_of_different_lengths___every_one_in_the_cascade(tmp_path):
    # A simulated sweep keeps a fixed number of revolutions: its snapshots shorten as
    # the speed rises. Each must still be a cascade row, on the longest window's grid.
    dw = replace(SCENARIOS["dwell"], duration_s=1.0)  # snapshots cover 80 % of it
    rig = record(tmp_path / "d.h5", dw, snapshots=[(0, 40_000), (40_000, 52_000),
                                                 (52_000, 80_000)])
    status, (res,) = process_inputs([tmp_path / "d.h5"], tmp_path / "out",
                                    ProcessOptions(figures=False))
    assert status == 0 and [w.status for w in res.windows] == ["ok"] * 3
    with h5py.File(tmp_path / "out" / "spectra.h5", "r") as f:
        freq = f["freq_hz"][()]
        assert f["amp/FV"].shape[0] == 3
        assert freq[1] == pytest.approx(FS / 40_000)  # the longest window's resolution
        truth = abs(rig.truth(np.array([0.5])).phasor_m["FV"][1][0])
        for row in range(3):
            spd = f["speed_hz"][row]
            k = int(np.argmin(np.abs(freq - spd)))
            peak = float(np.nanmax(f["amp/FV"][row, k - 3 : k + 4]))
            # Hann 0-pk amplitude at its bin (interpolated rows: scallop loss <= 15 %)
            assert 0.85 * truth < peak < 1.02 * truth, row


def test_cli___process_command___registered_and_writes_tables(tmp_path, short_run):
    rig, _, _, _ = short_run
    src = tmp_path / "dwell.h5"
    record(src, replace(SCENARIOS["dwell"], duration_s=1.0))
    code = cli.main(["process", str(src), "--out", str(tmp_path / "o"), "--no-figures",
                     "--orders", "0.5,1,2,3", "--zeta", "FH=0", "--no-progress"])
    assert code == 0
    rows = read_csv(tmp_path / "o" / "sync.csv")
    assert {r["order"] for r in rows} == {"0.5", "1", "2", "3"}
    assert len(rows) == 5 * 4 * 4  # 5 windows × 4 probes × 4 orders
    fh = [r for r in rows if r["channel"] == "FH" and r["order"] == "1"]
    # ζ = 0 for FH: phase_comp is then −ψ = phase_deg wrapped
    assert all(float(r["phase_comp_deg"]) == pytest.approx(float(r["phase_deg"])) for r in fh)


# ------------------------------------------------------------------------ bad input


def test_process___clipped_probe___flagged_partial_and_exit_1_with_strict(tmp_path):
    sc = replace(SHORT, probe_gap_mm=(0.9, 0.44, 0.46, 0.45), duration_s=8.0)  # FH near −10 V
    record(tmp_path / "sat.h5", sc)
    status, (res,) = process_inputs([tmp_path / "sat.h5"], tmp_path / "o",
                                    ProcessOptions(figures=False), stream=io.StringIO(),
                                    strict=True)
    assert status == 1 and not res.ok and res.n_flagged > 0 and not res.errors
    rows = read_csv(tmp_path / "o" / "sync.csv")
    clipped = [r for r in rows if r["channel"] == "FH" and "clipped" in r["flag"]]
    assert clipped and all(r["amp_um"] == "nan" for r in clipped)
    assert all("±9.95 V rail" in r["flag"] for r in clipped)
    snaps = {r["snapshot"] for r in clipped}
    others = [r for r in rows if r["snapshot"] in snaps and r["channel"] == "FV"]
    assert others and all(r["amp_um"] != "nan" and r["status"] == "partial" for r in others)
    major = [r for r in read_csv(tmp_path / "o" / "major_axis.csv")
             if r["snapshot"] in snaps and r["plane"] == "Front"]
    assert all(r["major_um"] == "nan" for r in major)


def test_process___nan_samples_and_stuck_tach___reported_per_window(tmp_path):
    sc = replace(SCENARIOS["dwell"], duration_s=1.2)
    tach = [c.role for c in rig_channels()].index("tach")

    def edit(start, block):
        idx = np.arange(start, start + block.shape[1])
        block[1, (idx >= 20_000) & (idx < 20_010)] = np.nan          # FV, window 1
        block[tach, (idx >= 60_000) & (idx < 80_000)] = -4.78       # tach dead in window 3

    record(tmp_path / "f.h5", sc, edit=edit)
    status, (res,) = process_inputs([tmp_path / "f.h5"], tmp_path / "o",
                                    ProcessOptions(figures=False), stream=io.StringIO())
    assert status == 0   # read and processed; the flagged windows are listed, not fatal
    w = {w.index: w for w in res.windows}
    assert w[1].status == "partial" and w[1].channels["FV"].flags == ["nan_samples"]
    assert "10 NaN sample(s)" in w[1].channels["FV"].message
    assert math.isnan(w[1].channels["FV"].mean_m) and not math.isnan(w[1].channels["FH"].mean_m)
    # a dead tach in the middle of a run is a failure, not "rotor stopped"
    assert w[3].status == "failed" and "stuck_tach" in w[3].flags
    assert w[0].status == w[2].status == w[4].status == "ok"
    rows = _rows(tmp_path / "o" / "sync.csv", snapshot="3")
    assert rows and all(r["amp_um"] == "nan" and r["flag"].startswith("stuck_tach") for r in rows)


def test_process___snapshots_with_too_few_revs_and_no_tach___skipped_and_failed_with_reason(
        tmp_path):
    sc = replace(SCENARIOS["dwell"], duration_s=1.0)
    # 60 krpm = 1000 rev/s: 250 samples hold 1 whole revolution between edges (< 2; 150 would
    # hold too few edges for a speed), 20,000 hold 200
    record(tmp_path / "s.h5", sc, snapshots=[(0, 20_000), (30_000, 30_250), (40_000, 60_000)])
    no_tach = tuple(c for c in rig_channels() if c.role != "tach")
    record(tmp_path / "nt.h5", sc, channels=no_tach, snapshots=[(0, 20_000)])
    status, results = process_inputs([tmp_path / "s.h5", tmp_path / "nt.h5"], tmp_path / "o",
                                     ProcessOptions(figures=False, windows="snapshots"),
                                     stream=io.StringIO())
    assert status == 1   # nt.h5: no window could be analysed
    res, nt = results
    assert res.mode == "snapshots" and [w.status for w in res.windows] == ["ok", "skipped", "ok"]
    assert "too_few_revs" in res.windows[1].flags and "< 2" in res.windows[1].message
    assert res.ok and not res.errors
    assert nt.windows[0].status == "failed" and nt.windows[0].flags == ["no_tach_channel"]
    assert any("no window could be analysed" in e for e in nt.errors)
    # the position is still measured without a tach
    assert not math.isnan(nt.windows[0].channels["RV"].mean_m)
    assert (tmp_path / "o" / "s" / "sync.csv").is_file() and (tmp_path / "o" / "nt" / "sync.csv").is_file()


def test_process___missing_input___reported_and_others_still_processed(tmp_path):
    record(tmp_path / "ok.h5", replace(SCENARIOS["dwell"], duration_s=0.4))
    (tmp_path / "junk.h5").write_bytes(b"not hdf5")
    log = io.StringIO()
    status, results = process_inputs([tmp_path / "junk.h5", tmp_path / "ok.h5"], tmp_path / "o",
                                     ProcessOptions(figures=False), stream=log)
    assert status == 1 and len(results) == 1 and results[0].ok
    assert "junk.h5" in log.getvalue() and "not a readable HDF5 file" in log.getvalue()


# ------------------------------------------------------------------------ baseline


@pytest.fixture(scope="module")
def baseline_pair(tmp_path_factory):
    """Baseline (imbalance e = 4 µm) and test (e = 8 µm) coast-downs, slightly different τ."""
    d = tmp_path_factory.mktemp("base")
    base = replace(SHORT, duration_s=17.0)
    test = replace(SHORT, duration_s=17.0, imbalance_response_um=8.0, coastdown_tau_s=6.3)
    record(d / "base.h5", base, seed=2)
    rig = record(d / "test.h5", test, seed=3)
    return d, rig


def test_baseline___vector_subtraction___leaves_the_added_imbalance_response(baseline_pair):
    d, rig = baseline_pair
    # the short scenario coasts down 8× faster than the rig (τ = 6 s): its 0.2 s windows
    # are up to 1700 rpm apart at 60 krpm, so the pairing tolerance is widened to 1000 rpm
    opts = ProcessOptions(figures=False, tolerance_rpm=1000.0)
    status, (res,) = process_inputs([d / "test.h5"], d / "o", opts, baseline=d / "base.h5",
                                    stream=io.StringIO())
    assert status == 0
    rows = read_csv(d / "o" / "sync_minus_baseline.csv")
    for col in ("speed_mismatch_rpm", "baseline_speed_rpm", "pairing", "phase_comp_deg"):
        assert col in rows[0]
    coast = [r for r in rows if r["order"] == "1" and float(r["time_s"]) > 6.8
             and 10_000 < float(r["speed_rpm"]) < 55_000 and r["pairing"] != "refused"]
    assert len(coast) > 100
    t = _f(coast, "time_s")
    truth = rig.truth(t)
    # runout cancels; what is left is the response to the added 4 µm of eccentricity:
    # half the test's dynamic 1X part, at −(response lag) after compensation
    for role in ("FH", "RV"):
        sel = [i for i, r in enumerate(coast) if r["channel"] == role]
        dyn = (truth.phasor_m[role][1] - truth.runout_1x_m[role])[sel] / 2 * 1e6
        amp = _f([coast[i] for i in sel], "amp_um")
        # pairing error: 1.5 % over the tightest stretch at the critical (phasor turning
        # ~90° per 2 krpm, mismatch interpolated away); elsewhere the estimator's 0.2 %
        assert amp == pytest.approx(np.abs(dyn), rel=0.05, abs=0.05)
        comp = _f([coast[i] for i in sel], "phase_comp_deg")
        err = (comp + truth.response_lag_deg[sel] + 180) % 360 - 180
        assert np.max(np.abs(err)) < 3.0, role
    mism = np.abs(_f(coast, "speed_mismatch_rpm"))
    assert 0 < np.max(mism) <= 1000.0
    n_interp = sum(r["pairing"] == "interpolate" for r in coast)
    assert n_interp > 0.8 * len(coast)  # the rest: nearest, where a bracket was too wide


def test_baseline___not_covering_test_speeds___refused_rows_and_exit_1_with_strict(
        baseline_pair, tmp_path):
    d, _ = baseline_pair
    low = replace(SHORT, max_speed_rpm=40_000.0, duration_s=13.0)
    record(tmp_path / "low.h5", low, seed=4)
    status, (res,) = process_inputs([d / "test.h5"], tmp_path / "o", ProcessOptions(figures=False),
                                    baseline=tmp_path / "low.h5", stream=io.StringIO(),
                                    strict=True)
    assert status == 1
    rows = read_csv(tmp_path / "o" / "sync_minus_baseline.csv")
    high = [r for r in rows if float(r["speed_rpm"]) > 41_000 and r["status"] in ("ok", "warning")]
    assert high and all(r["pairing"] == "refused" and r["amp_um"] == "nan" for r in high)
    assert all("outside the baseline's speed range" in r["flag"] for r in high)
    assert all(float(r["speed_mismatch_rpm"]) > 0 for r in high)
    # coast-down points inside the baseline's range pair (run-up windows 6 krpm apart do not)
    mid = [r for r in rows if 15_000 < float(r["speed_rpm"]) < 35_000 and r["status"] == "ok"
           and float(r["time_s"]) > 6.6]
    assert mid and all(r["pairing"] != "refused" for r in mid)


def test_baseline___different_sample_rate___subtracted_and_flagged(baseline_pair, tmp_path):
    d, _ = baseline_pair
    record(tmp_path / "b50k.h5", replace(SHORT, duration_s=17.0), fs=50_000.0, seed=2)
    status, (res,) = process_inputs([d / "test.h5"], tmp_path / "o", ProcessOptions(figures=False),
                                    baseline=tmp_path / "b50k.h5", stream=io.StringIO())
    rows = [r for r in read_csv(tmp_path / "o" / "sync_minus_baseline.csv")
            if r["pairing"] != "refused" and r["status"] == "ok"]
    assert rows and all("baseline_rate" in r["flag"] and "50000 Hz" in r["flag"] for r in rows)
    assert any("baseline_rate" in w for w in res.warnings)
    assert all(r["amp_um"] != "nan" for r in rows)


# ------------------------------------------------------------------------ legacy


def _write_tsig(path: Path, n: int, fs: float, f_sync: float, phase0: float) -> None:
    t = np.arange(n) / fs
    theta = 2 * np.pi * f_sync * t + phase0
    tach = np.where(np.mod(theta, 2 * np.pi) < 0.15 * 2 * np.pi, 5.0, 0.0)
    probes = [3.0 * np.cos(theta - 1.0) + 100.0, 2.0 * np.cos(theta - 2.0) - 50.0,
              1.0 * np.cos(theta - 0.5), 0.5 * np.cos(theta)]
    cols = np.zeros((n, 12))
    cols[0, 1] = f_sync
    for k, sig in enumerate([tach, *probes]):
        cols[:, 2 + 2 * k] = t
        cols[:, 3 + 2 * k] = sig
    np.savetxt(path, cols, fmt="%.9g", delimiter="\t")


def test_process___legacy_tsig_folder___imported_and_processed(tmp_path):
    folder = tmp_path / "legacy"
    folder.mkdir()
    # non-integer samples per revolution, so the pulse train's whole-sample edges average out
    for k, f in enumerate((813.7, 711.3, 607.9), start=1):
        _write_tsig(folder / f"TSIG_data_{k:04d}.txt", 4000, 100_000.0, f, 0.3)
    status, (res,) = process_inputs([folder], tmp_path / "o", ProcessOptions(figures=False),
                                    stream=io.StringIO())
    assert status == 0 and res.mode == "snapshots" and len(res.windows) == 3
    rows = _rows(tmp_path / "o" / "sync.csv", channel="FH", order="1")
    # a 0/5 pulse train has whole-sample edges: ±0.5 sample over ~30 revolutions of 4000 samples
    assert _f(rows, "speed_rpm") == pytest.approx([48_822, 42_678, 36_474], rel=5e-4)
    # the VI's pulse train rises where θ ≡ 0; FH = 3 cos(θ − 1 rad) µm.  Edge quantisation
    # (±1.5° per edge at 800 Hz) averages over the revolutions to a few tenths of a degree
    assert _f(rows, "amp_um") == pytest.approx(3.0, rel=5e-3)
    assert _f(rows, "phase_deg") == pytest.approx(-math.degrees(1.0), abs=1.0)
    cl = _rows(tmp_path / "o" / "centerline.csv", plane="Front")
    assert _f(cl, "x_um") == pytest.approx(100.0, abs=0.1)


# ------------------------------------------------------------------------ options


@pytest.fixture(scope="module")
def dwell(tmp_path_factory):
    d = tmp_path_factory.mktemp("dwell")
    rig = record(d / "dwell.h5", replace(SCENARIOS["dwell"], duration_s=1.0))
    return d / "dwell.h5", rig


def test_process___thesis_method___same_columns_and_amplitude_within_5pct(dwell, tmp_path):
    path, rig = dwell
    status, (res,) = process_inputs([path], tmp_path / "o",
                                    ProcessOptions(figures=False, method="thesis", orders=(1.0,)),
                                    stream=io.StringIO())
    assert status == 0
    rows = _rows(tmp_path / "o" / "sync.csv", channel="RH")
    assert {r["method"] for r in rows} == {"thesis"}
    truth = rig.truth(_f(rows, "time_s"))
    # the thesis method: < 5 % amplitude error above 100 Hz (docs/thesis-method.md); 60 krpm = 1 kHz
    assert _f(rows, "amp_um") == pytest.approx(np.abs(truth.phasor_m["RH"][1]) * 1e6, rel=0.05)


def test_process___slow_roll_band___phasor_subtracted_from_every_window(short_run, tmp_path):
    rig, out, _, res = short_run
    from postproc.process import apply_slow_roll
    from postproc.tables import slow_roll_table

    res2 = replace(res, options=replace(res.options, slow_roll_rpm=(9_000.0, 11_000.0)),
                   slow_roll=None, errors=[])
    apply_slow_roll(res2)
    t = slow_roll_table(res2)
    rows = [{c: t[c][i] for c in t} for i in range(len(t["snapshot"]))]
    rows = [r for r in rows if r["channel"] == "FH" and r["order"] == 1.0
            and r["status"] == "ok" and r["time_s"] > 6.6 and r["speed_rpm"] > 30_000]
    assert rows and not res2.errors
    assert rows[0]["slow_roll_points"] >= 2
    truth = rig.truth(np.array([r["time_s"] for r in rows]))
    band = [w.time_s for w in res.windows if 9_000 <= w.speed_rpm <= 11_000
            and math.isfinite(abs(w.channels["FH"].phasors[1.0]))]
    assert len(band) == rows[0]["slow_roll_points"]
    slow = rig.truth(np.array(band)).phasor_m["FH"][1].mean()
    expected = (truth.phasor_m["FH"][1] - slow) * 1e6
    got = np.array([r["amp_um"] * np.exp(1j * np.deg2rad(r["phase_deg"])) for r in rows])
    # estimator error ≤ 1 % of the ~4–8 µm phasors (see the ground-truth test above)
    assert np.max(np.abs(got - expected)) < 0.1
    assert rows[0]["slow_roll_amp_um"] == pytest.approx(abs(slow) * 1e6, rel=0.02)


def test_process___every_rpm___thins_continuous_windows(short_run, tmp_path):
    rig, _, _, res = short_run
    src = tmp_path / "c.h5"
    record(src, replace(SHORT, duration_s=12.0))
    status, (thin,) = process_inputs([src], tmp_path / "o",
                                     ProcessOptions(figures=False, every_rpm=5_000.0),
                                     stream=io.StringIO())
    kept = [w.speed_rpm for w in thin.windows if math.isfinite(w.speed_rpm)]
    assert 10 < len(kept) < 40
    assert np.all(np.abs(np.diff(kept)) >= 5_000.0 - 1e-6)
    # spectra.h5 was sized for every planned window: trimmed to the windows kept
    from postproc.spectra import read_cascade

    cas = read_cascade(tmp_path / "o" / "spectra.h5")
    assert cas.amp["FH"].shape[0] == cas.snapshot.size == len(thin.windows)
    assert np.all(np.isfinite(cas.amp["FH"]))


def test_progress_bar___terminal_stream___tqdm_bar_reaches_total_and_closes():
    from postproc.batch import progress_bar

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    s = Tty()
    update = progress_bar("run.h5", stream=s)
    for k in range(1, 5):
        update(k, 4)
    text = s.getvalue()
    assert "run.h5" in text and "4/4" in text and "100%" in text and text.endswith("\n")


def test_progress_bar___stream_not_a_terminal___no_bar():
    from postproc.batch import progress_bar

    assert progress_bar("run.h5", stream=io.StringIO()) is None


def test_process___recording_still_being_written___flushed_part_processed_with_warning(tmp_path):
    rig = SimulatedRig(replace(SCENARIOS["dwell"], duration_s=1.0), sample_rate_hz=FS, seed=1)
    w = RecordingWriter(tmp_path / "live.h5", rig.channels, FS, source="mock")
    try:
        for _, block in rig.stream(25_000, stop=60_000):
            w.append(block)
        w.flush()
        status, (res,) = process_inputs([tmp_path / "live.h5"], tmp_path / "o",
                                        ProcessOptions(figures=False), stream=io.StringIO())
    finally:
        w.close()
    assert len(res.windows) == 3 and all(x.status == "ok" for x in res.windows)
    assert any("not closed cleanly" in m for m in res.warnings)


def test_process___recorded_gap___continuous_windows_restart_and_snapshot_across_is_flagged(tmp_path):
    rig = SimulatedRig(replace(SCENARIOS["dwell"], duration_s=1.0), sample_rate_hz=FS, seed=1)
    with RecordingWriter(tmp_path / "g.h5", rig.channels, FS, source="mock") as w:
        w.append(rig.read(0, 50_000))
        w.add_gap(10_000, "overflow")              # 0.1 s lost
        w.append(rig.read(60_000, 40_000))
    status, (res,) = process_inputs([tmp_path / "g.h5"], tmp_path / "o",
                                    ProcessOptions(figures=False), stream=io.StringIO())
    # 50,000 samples -> 2 windows (10,000 left over), then 40,000 -> 2 windows after the gap
    assert [(x.start, x.stop) for x in res.windows] == [(0, 20_000), (20_000, 40_000),
                                                         (50_000, 70_000), (70_000, 90_000)]
    assert status == 0 and res.windows[2].time_s == pytest.approx(0.7)  # gap time counted
    with RecordingWriter(tmp_path / "s.h5", rig.channels, FS, source="mock") as w:
        w.append(rig.read(0, 30_000))
        w.add_gap(5_000, "overflow")
        w.append(rig.read(35_000, 30_000))
        w.add_snapshot(20_000, 40_000, "manual")   # spans the gap
        w.add_snapshot(40_000, 60_000, "manual")
    status, (res,) = process_inputs([tmp_path / "s.h5"], tmp_path / "o2",
                                    ProcessOptions(figures=False, windows="snapshots"),
                                    stream=io.StringIO(), strict=True)
    assert status == 1
    assert res.windows[0].status == "failed" and "gap_in_window" in res.windows[0].flags
    assert res.windows[1].status == "ok"


@pytest.mark.parametrize(
    ("args", "message"),
    [(["--probes", "FH,XX"], "probes \\['XX'\\] are not among"),
     (["--zeta", "FH"], "must look like ROLE=DEGREES"),
     (["--figure-formats", "png,eps"], "figure formats \\['eps'\\]"),
     (["--window-s", "0"], "window_s must be between")],
)
def test_cli___bad_option___exit_2_with_one_line_naming_it(tmp_path, capsys, args, message):
    code = cli.main(["process", str(tmp_path / "x.h5"), "--out", str(tmp_path / "o"), *args])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("postproc process: error:")
    assert re.search(message, err[0])


def test_block_reader___windows_equal_read_raw_of_probes_and_tach(tmp_path):
    from postproc.process import BlockReader, Window
    from postproc.recording import open_recording

    record(tmp_path / "d.h5", replace(SCENARIOS["dwell"], duration_s=1.5))
    with open_recording(tmp_path / "d.h5") as rec:
        reader = BlockReader(rec, 20_000)
        assert [c.role for c in reader.channels] == ["FH", "FV", "RH", "RV", "tach"]
        for s in (0, 20_000, 120_000, 40_000):   # inside a block, next block, back again
            raw, t0, n_gaps = reader.window(Window(0, s, s + 20_000, "", -1))
            ref = rec.read_raw(s, s + 20_000, reader.names)
            assert raw.dtype == np.float32 and raw.shape == ref.shape
            np.testing.assert_array_equal(raw.astype(np.float64), ref)
            assert t0 == s / FS and n_gaps == 0


def _spec_compensation_deg(phase_deg: float, zeta_deg: float) -> float:
    """docs/postproc-process.md, "Methods" written out: φ = ψ + ζ − φcorr, reported as −φ in (−360, 0]."""
    psi = (-phase_deg) % 360.0
    total = psi + zeta_deg
    lag = total - (360.0 if total >= 360.0 else 0.0)
    out = -(lag % 360.0)
    return 0.0 if out in (0.0, -360.0) else out


def test_sync_csv___every_cell___equals_an_independent_scalar_computation(tmp_path):
    # each row of sync.csv against the result it came from, computed cell by cell with
    # cmath and the compensation formula (docs/background/methods.md), not the table code;
    # a failed channel's NaN phasors included
    import cmath

    from postproc.process import process_recording
    from postproc.recording import open_recording
    from postproc.tables import sync_table, write_table

    record(tmp_path / "d.h5", replace(SCENARIOS["dwell"], duration_s=1.5))
    with open_recording(tmp_path / "d.h5") as rec:
        res = process_recording(rec, None, ProcessOptions(figures=False, orders=(0.5, 1.0, 2.0)))
    w = res.windows[2]
    w.channels["FV"].phasors = {o: complex(math.nan, math.nan) for o in res.options.orders}
    w.channels["FV"].flags.append("sync_failed")
    write_table(tmp_path / "sync.csv", sync_table(res))
    rows = read_csv(tmp_path / "sync.csv")
    assert len(rows) == len(res.windows) * 4 * 3
    i = 0
    for win in res.windows:
        for role in res.roles:
            for o in res.options.orders:
                r = rows[i]
                i += 1
                p = win.channels[role].phasors[o]
                assert (int(r["snapshot"]), r["channel"], float(r["order"])) == (win.index, role, o)
                assert float(r["speed_rpm"]) == pytest.approx(win.speed_hz * 60.0, rel=1e-9)
                if not math.isfinite(p.real):
                    assert r["amp_um"] == r["phase_deg"] == r["phase_comp_deg"] == "nan"
                    assert r["flag"].startswith("sync_failed")
                    continue
                ph = math.degrees(cmath.phase(p)) % -360.0 + 0.0
                assert float(r["amp_um"]) == pytest.approx(abs(p) * 1e6, rel=1e-9)
                assert float(r["phase_deg"]) == pytest.approx(ph, abs=1e-7)
                assert float(r["phase_comp_deg"]) == pytest.approx(
                    _spec_compensation_deg(ph, res.zeta_deg[role]), abs=1e-7)


def test_result_json___written_by_process___reads_back_the_same_windows(short_run):
    import json

    from postproc.results import result_from_dict

    _, out, _, res = short_run
    back = result_from_dict(json.loads((out / "result.json").read_text(encoding="utf-8")))
    assert back.roles == res.roles and back.zeta_deg == res.zeta_deg
    assert back.options.orders == res.options.orders and back.mode == res.mode
    assert len(back.windows) == len(res.windows)
    for a, b in zip(res.windows, back.windows, strict=True):
        assert (a.index, a.status, a.flags, a.n_revs) == (b.index, b.status, b.flags, b.n_revs)
        np.testing.assert_equal([a.speed_hz, a.time_s], [b.speed_hz, b.time_s])
        for r in res.roles:
            ca, cb = a.channels[r], b.channels[r]
            np.testing.assert_equal(list(ca.phasors.values()), list(cb.phasors.values()))
            np.testing.assert_equal([ca.mean_m, ca.subsync_amp_m], [cb.mean_m, cb.subsync_amp_m])
    # the ellipses drawn from the read-back phasors are the tables' ellipses
    np.testing.assert_array_equal(back.major_m("Front"), res.major_m("Front"))


def test_json_safe___non_finite_floats_numpy_scalars_and_containers___null_python_and_lists():
    from collections import OrderedDict

    from postproc.results import json_safe

    value = {"a": [1.5, math.nan, math.inf, -math.inf, np.float32(np.nan), np.float64(2.5),
                   np.int64(3), np.bool_(True), (1, "x"), None, True],
             "b": OrderedDict(c=math.nan), "d": "text"}
    out = json_safe(value)
    assert out == {"a": [1.5, None, None, None, None, 2.5, 3, True, [1, "x"], None, True],
                   "b": {"c": None}, "d": "text"}
    assert type(out["a"][5]) is float and type(out["a"][6]) is int and type(out["a"][7]) is bool
