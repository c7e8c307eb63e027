"""rigsim impedance / natural-frequencies / stability-map: outputs and refusals.

The linear 1X response written by ``natural-frequencies`` (sync.csv) is read back
with postproc's own reader (``postproc.compare.load_source``), and the Campbell data
with :func:`sim_bridge.linear_outputs.read_campbell`; stability maps on a real Dask
``LocalCluster`` equal the in-process ones.
"""

import csv

import numpy as np
import pytest

from sim_bridge.cli import main
from sim_bridge.linear import stability_map, unbalance_response
from sim_bridge.linear_outputs import read_campbell
from sim_bridge.params import load_config


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_impedance_cli___rig___writes_csv_with_bearing_and_pad_coefficients(tmp_path, capsys):
    assert main(["impedance", "rig", "--speed-krpm", "60", "--freq-ratios", "0.5:2:0.5",
                 "--out", str(tmp_path)]) == 0
    rows = _rows(tmp_path / "impedance.csv")
    assert [float(r["nu"]) for r in rows] == [0.5, 1.0, 1.5, 2.0]
    for r in rows:  # the pads sum to the bearing
        tot = sum(float(r[f"pad{p}_k_xx_n_per_m"]) for p in range(1, 5))
        assert tot == pytest.approx(float(r["k_xx_n_per_m"]), rel=1e-7)  # 8 digits in the CSV
    assert (tmp_path / "impedance.png").stat().st_size > 10_000


def test_natural_frequencies_cli___rig___campbell_tables_and_postproc_readable_1x(tmp_path):
    assert main(["natural-frequencies", "rig", "--speeds-krpm", "10:60:5", "--out",
                 str(tmp_path), "--workers", "1"]) == 0
    nf = _rows(tmp_path / "natural_frequencies.csv")
    assert {r["whirl"] for r in nf} == {"forward", "backward"}
    assert {"rotor", "pads"} <= {r["body"] for r in nf}
    for c in ("speed_rpm", "mode", "natural_freq_rpm", "natural_freq_hz", "damping_ratio",
              "log_dec"):
        assert c in nf[0]
    st = _rows(tmp_path / "stability.csv")
    assert float(st[0]["onset_speed_rpm"]) == pytest.approx(31_500, rel=0.03)
    assert _rows(tmp_path / "critical_speeds.csv")
    for f in ("campbell.png", "campbell.svg", "damping.png", "damping.svg"):
        assert (tmp_path / f).stat().st_size > 10_000
    curves = read_campbell(tmp_path)
    assert any(c.body == "rotor" and c.whirl == "forward" for c in curves)

    from postproc.compare import load_source

    bode = load_source(tmp_path, "predicted")
    ref = unbalance_response(load_config("rig"), bode.speed_rpm)
    np.testing.assert_allclose(bode.phasor_m["FH"], ref.probes_m["FH"], rtol=1e-6)
    assert len(_rows(tmp_path / "summary.csv")) == bode.speed_rpm.size
    sync = _rows(tmp_path / "synchronous_coefficients.csv")
    assert len(sync) == bode.speed_rpm.size and float(sync[0]["k_xx_n_per_m"]) > 0


@pytest.mark.parametrize(("argv", "message"), [
    (["impedance", "rig", "--speed-krpm", "60", "--freq-ratios", "1:0.5:0.1"], "empty"),
    (["impedance", "rig", "--speed-krpm", "60", "--freq-ratios", "0:1:0.5"], "> 0"),
    (["impedance", "rig", "--speed-krpm", "3000"], "rotor.growth"),
    (["natural-frequencies", "rig", "--speeds-krpm", "10:3000:500"], "rotor.growth"),
    (["stability-map", "rig", "--vary", "bearing.clearence_um=30:34:2", "--speeds-krpm",
      "30:40:10"], "no such config key"),
    (["stability-map", "rig", "--vary", "bearing.clearance_um=34:30:2", "--speeds-krpm",
      "30:40:10"], "empty"),
    (["stability-map", "rig", "--vary", "bearing.preload_um=10:40:10", "--speeds-krpm",
      "30:40:10"], "bearing.preload_um"),
])
def test_linear_cli___bad_input___one_line_message_exit_2(tmp_path, capsys, argv, message):
    assert main([*argv, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and err.count("\n") == 1
    assert not (tmp_path / "x").exists()


def test_stability_map_cli___one_key___csv_and_plot(tmp_path):
    assert main(["stability-map", "rig", "--vary", "bearing.clearance_um=28,34",
                 "--speeds-krpm", "20:60:10", "--out", str(tmp_path), "--workers", "1"]) == 0
    rows = _rows(tmp_path / "stability_map.csv")
    assert rows[0]["onset_speed_rpm"] == ""  # 28 um: stable in range
    assert 20_000 < float(rows[1]["onset_speed_rpm"]) < 40_000
    assert float(rows[1]["onset_bracket_rpm"]) <= 1_000  # --resolution-krpm 1 by default
    assert (tmp_path / "stability_map.png").stat().st_size > 10_000
    # --resolution-krpm 0: interpolated within the 10 krpm scan step, near the refined onset
    assert main(["stability-map", "rig", "--vary", "bearing.clearance_um=34", "--speeds-krpm",
                 "20:60:10", "--out", str(tmp_path / "coarse"), "--workers", "1",
                 "--resolution-krpm", "0"]) == 0
    coarse = _rows(tmp_path / "coarse" / "stability_map.csv")[0]
    assert float(coarse["onset_bracket_rpm"]) == pytest.approx(10_000)
    assert float(coarse["onset_speed_rpm"]) == pytest.approx(float(rows[1]["onset_speed_rpm"]),
                                                             abs=2_000)


def test_stability_map_cli___negative_resolution___refused_exit_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["stability-map", "rig", "--vary", "bearing.clearance_um=34", "--speeds-krpm",
              "20:60:10", "--out", str(tmp_path / "x"), "--resolution-krpm", "-1"])
    assert exc.value.code == 2
    assert "--resolution-krpm: '-1': give a resolution >= 0" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


@pytest.fixture(scope="module")
def dask_cluster():
    import distributed  # a dependency of the project: never skipped
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address="127.0.0.1:0") as cluster:
        yield cluster


def test_stability_map___dask_localcluster___equals_in_process(dask_cluster):
    rig = load_config("rig")
    vary = [("bearing.clearance_um", [30.0, 34.0]), ("pads.tilt_stiffness_n_m_per_rad", [20.0])]
    speeds = [30_000.0, 40_000.0]
    local = stability_map(rig, vary, speeds, workers=1)
    remote = stability_map(rig, vary, speeds, scheduler=dask_cluster.scheduler_address)
    for a, b in zip(local.points, remote.points, strict=True):
        assert a.values == b.values and a.status == b.status and a.mode == b.mode
        assert a.min_damping_ratio == pytest.approx(b.min_damping_ratio, rel=1e-9)
        if a.onset_speed_rpm is None:
            assert b.onset_speed_rpm is None
        else:
            assert a.onset_speed_rpm == pytest.approx(b.onset_speed_rpm, rel=1e-9)
