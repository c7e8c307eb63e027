"""``postproc compare``: measured vs predicted Bode overlays, cascades, compare.csv.

Ground truth: a 1-DOF imbalance response in closed form, ``P(r) = u r² / (1 − r² + 2iζr)``
(the rotor-centre vector relative to the imbalance, lag = −arg P).  The *measured*
recording is synthesised like rig data (volts, horizontal channels inverted,
postproc.synth tach with band-limited edges, tach-referenced phasors from the
sensor angles ζX = 180°, ζY = 90°); the *predicted* one is written by
``sim_bridge.bridge`` from model-frame runs of a slightly different rotor.  The
comparison must recover both responses and pair them by speed.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass

import numpy as np
import pytest

from postproc import compare, synth
from postproc.model import RIG_ZETA_DEG, rig_channels
from postproc.recording import RecordingWriter

FS = 100_000.0
U_M = 1.7e-6  # imbalance eccentricity u, m


def response(speed_rpm: np.ndarray | float, natural_hz: float, zeta: float) -> np.ndarray:
    r = np.asarray(speed_rpm, dtype=float) / 60.0 / natural_hz
    return U_M * r * r / (1 - r * r + 2j * zeta * r)


def measured_phasor(p_resp: complex, zeta_deg: float) -> complex:
    """Tach-referenced phasor of a probe (docs/postproc-process.md, "Methods" inverted: ψ = φ_resp − ζ)."""
    lag = -math.degrees(np.angle(p_resp))  # φ_resp, 0…180°
    psi = lag - zeta_deg
    return abs(p_resp) * np.exp(-1j * math.radians(psi))


def write_measured(path, speeds_rpm, natural_hz, zeta) -> None:
    chans = rig_channels()
    n = 10_000  # 0.1 s snapshots
    with RecordingWriter(path, chans, FS, source="mock", device="synthetic rig") as w:
        for speed in speeds_rpm:
            f = speed / 60.0
            tach, _ = synth.tach_signal(n, FS, f)
            theta = synth.angle(np.arange(n) / FS, f)
            p = complex(response(speed, natural_hz, zeta))
            rows = []
            for ch in chans[:4]:
                x_m = synth.order_signal(theta, {1: measured_phasor(p, RIG_ZETA_DEG[ch.role])},
                                         dc=-0.45e-3)
                rows.append(x_m * ch.volts_per_m)  # raw volts as the card gives them
            start = w.n_samples
            w.append(np.vstack([*rows, tach]))
            w.add_snapshot(start, w.n_samples, "timed")


@dataclass(frozen=True)
class ModelRun:
    """Just the SpeedRun fields the bridge reads (contract §6)."""

    speed_rpm: float
    t_s: np.ndarray
    rotor_x_m: np.ndarray
    rotor_y_m: np.ndarray
    min_film_m: float = 10e-6
    growth_m: float = 0.0
    status: str = "ok"
    message: str = ""


def write_predicted(path, speeds_rpm, natural_hz, zeta) -> None:
    from sim_bridge.bridge import write_recording

    runs = []
    for speed in speeds_rpm:
        omega = 2 * math.pi * speed / 60.0
        t = (100 + np.arange(20 * 64) / 64) * (2 * math.pi / omega)
        z = complex(response(speed, natural_hz, zeta)) * np.exp(1j * omega * t)
        runs.append(ModelRun(float(speed), t, 5e-6 + z.real, z.imag))
    write_recording(runs, path)


MEAS_SPEEDS = np.arange(8_000.0, 46_001.0, 1_500.0)  # 8 … 45.5 krpm
PRED_SPEEDS = np.arange(10_000.0, 44_001.0, 500.0)  # 10 … 44 krpm
MEAS_MODEL = (380.0, 0.08)
PRED_MODEL = (400.0, 0.10)


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("compare")
    write_measured(d / "measured.h5", MEAS_SPEEDS, *MEAS_MODEL)
    (d / "sim").mkdir()
    write_predicted(d / "sim" / "sweep.h5", PRED_SPEEDS, *PRED_MODEL)
    return d


@pytest.fixture(scope="module")
def compared(inputs):
    out = inputs / "out"
    files = compare.compare(inputs / "measured.h5", inputs / "sim" / "sweep.h5", out)
    with (out / "compare.csv").open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    return files, rows


def _col(rows, key) -> np.ndarray:
    return np.array([float(r[key]) for r in rows])


def _lag_diff(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a - b + 180.0) % 360.0 - 180.0


def test_compare___files___csv_and_png_figures_written(compared) -> None:
    files, _ = compared
    names = sorted(p.name for p in files)
    assert names == [
        "compare.csv", "compare_bode_front.png", "compare_bode_rear.png",
        "compare_cascade_FH.png", "compare_cascade_FV.png",
    ]
    for p in files:
        if p.suffix == ".png":
            assert p.stat().st_size > 30_000  # a drawn figure, not an empty canvas


def test_compare_csv___measured_columns___recover_the_measured_response(compared) -> None:
    _, rows = compared
    speed = _col(rows, "speed_krpm") * 1000.0
    np.testing.assert_allclose(speed, MEAS_SPEEDS, rtol=1e-6)  # speeds from the tach
    truth = response(speed, *MEAS_MODEL)
    for role in ("FH", "FV", "RH", "RV"):
        # The default estimator on noise-free 0.1 s windows: amplitude to 0.1 %,
        # phase to 0.1° (tach edge interpolation and float32 storage only).
        np.testing.assert_allclose(_col(rows, f"meas_amp_{role}_um"), np.abs(truth) * 1e6,
                                   rtol=1e-3)
        err = _lag_diff(_col(rows, f"meas_phase_comp_{role}_deg"), np.degrees(np.angle(truth)))
        assert np.max(np.abs(err)) < 0.1, role
    np.testing.assert_allclose(_col(rows, "meas_major_Front_um"), np.abs(truth) * 1e6, rtol=1e-3)


def test_compare_csv___predicted_columns___interpolated_in_complex_plane_inside_range(
    compared,
) -> None:
    _, rows = compared
    speed = _col(rows, "speed_krpm") * 1000.0
    # 1 rpm slack: the measured 44 krpm point reads 44 000.005 rpm from its tach.
    inside = (speed >= PRED_SPEEDS[0] - 1.0) & (speed <= PRED_SPEEDS[-1] + 1.0)
    # 8 and 9.5 krpm below, 45.5 krpm above the predicted 10-44 krpm.
    assert [r["pairing"] for r, i in zip(rows, inside, strict=True) if not i] == ["refused"] * 3
    assert all("outside the predicted speed range" in r["note"]
               for r, i in zip(rows, inside, strict=True) if not i)
    assert np.all(np.isnan(_col(rows, "pred_amp_FH_um")[~inside]))
    # Expected: the analytic prediction at the sweep points, linearly interpolated
    # (real and imaginary parts) to the measured speed -- what the pairing promises.
    grid = response(PRED_SPEEDS, *PRED_MODEL)
    s = speed[inside]
    expect = np.interp(s, PRED_SPEEDS, grid.real) + 1j * np.interp(s, PRED_SPEEDS, grid.imag)
    for role in ("FH", "FV"):
        # Each sweep point is itself estimated to 0.1 % / 0.1° (see above).
        np.testing.assert_allclose(_col(rows, f"pred_amp_{role}_um")[inside],
                                   np.abs(expect) * 1e6, rtol=2e-3)
        err = _lag_diff(_col(rows, f"pred_phase_comp_{role}_deg")[inside],
                        np.degrees(np.angle(expect)))
        assert np.max(np.abs(err)) < 0.2, role
    # The predicted rotor is stiffer: its critical (400 Hz = 24 krpm) lies above the
    # measured one (380 Hz = 22.8 krpm), so at 23 krpm it lags less.
    i = int(np.argmin(np.abs(speed - 23_000.0)))
    assert float(rows[i]["pred_phase_comp_FH_deg"]) > float(rows[i]["meas_phase_comp_FH_deg"])
    mismatch = _col(rows, "speed_mismatch_rpm")[inside]
    assert np.all(np.abs(mismatch) <= 250.0 + 1e-6)  # half the 500 rpm sweep step


def test_compare___postproc_process_folder_as_measured___same_values_as_recording(
    inputs, compared
) -> None:
    from postproc.batch import process_inputs
    from postproc.results import ProcessOptions

    folder = inputs / "processed"
    status, _ = process_inputs([inputs / "measured.h5"], folder,
                               ProcessOptions(figures=False), progress_bar=False)
    assert status == 0
    out = inputs / "out_from_folder"
    compare.compare(folder, inputs / "sim", out)  # a folder holding exactly one recording
    with (out / "compare.csv").open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    _, ref = compared
    # sync.csv holds 10 significant digits: the same numbers.
    for key in ("speed_krpm", "meas_amp_FH_um", "meas_phase_comp_FV_deg", "pred_amp_FV_um",
                "meas_major_Front_um"):
        np.testing.assert_allclose(_col(rows, key), _col(ref, key), rtol=1e-6, equal_nan=True)


def test_compare___missing_input___file_not_found_naming_it(inputs, tmp_path) -> None:
    with pytest.raises(FileNotFoundError, match="nothere.h5"):
        compare.compare(tmp_path / "nothere.h5", inputs / "sim" / "sweep.h5", tmp_path / "o")
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="neither postproc process tables"):
        compare.compare(tmp_path / "empty", inputs / "sim" / "sweep.h5", tmp_path / "o")


def test_postproc_cli_compare___recordings___exit_0_and_prints_written_files(
    inputs, tmp_path, capsys
) -> None:
    from postproc.cli import main

    out = tmp_path / "cli"
    assert main(["compare", str(inputs / "measured.h5"), str(inputs / "sim"), "--out",
                 str(out)]) == 0
    assert (out / "compare.csv").exists() and (out / "compare_bode_front.png").exists()
    assert "compare.csv" in capsys.readouterr().out
    assert main(["compare", str(tmp_path / "nope.h5"), str(inputs / "sim"), "--out",
                 str(out)]) == 2
    assert "postproc compare: error:" in capsys.readouterr().err


def test_display_unwrap___runout_lead_at_low_speed___drawn_continuous_not_wrapped() -> None:
    # (−360, 0] phases of a coast-down going from −180° at the top to a 30° lead (runout)
    # at low speed: the lead reads −330° in the table but is drawn at +30° beside its
    # neighbours, the fastest point stays in (−360, 0]
    from postproc.phase import display_unwrap

    table = np.array([-180.0, -170.0, -90.0, -10.0, -359.0, -345.0, -330.0])
    speed = np.array([700.0, 600.0, 500.0, 400.0, 300.0, 200.0, 100.0])
    shown = display_unwrap(table, speed)
    np.testing.assert_allclose(shown, [-180.0, -170.0, -90.0, -10.0, 1.0, 15.0, 30.0], atol=1e-9)
    # a run-up before the top speed is unwrapped on its own, the same way
    both = display_unwrap(np.concatenate([table[::-1], table[1:]]),
                          np.concatenate([speed[::-1], speed[1:]]))
    np.testing.assert_allclose(both, np.concatenate([shown[::-1], shown[1:]]), atol=1e-9)
