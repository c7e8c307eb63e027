"""Identification of bearing and imbalance parameters from a (synthetic) coast-down.

The synthetic "measured" recordings are transient sweeps of the ``rig`` model
written through the bridge, with white probe noise of a real probe chain
(``PROBE_NOISE_M``, 0.15 µm rms at 100 kHz) added to every probe sample, then read
through postproc like a measurement. To keep the tests short they use few speeds
(8, the critical-speed region and the high-speed end, outside the rig's whirl
band) and 40 revolutions per speed from static equilibrium; the identification's
transient sweeps run the same 40 revolutions, so simulated truth and model agree
like for like.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim_bridge.bridge import write_recording
from sim_bridge.identify import (
    PROBE_NOISE_M,
    add_probe_noise,
    identify,
    measured_from_recording,
    parse_free,
)
from sim_bridge.params import ConfigError, apply_overrides, load_config
from sim_bridge.sweep import run_sweep

SPEEDS = [10e3, 13e3, 16e3, 19e3, 22e3, 25e3, 120e3, 130e3]
REVS, KEEP = 40, 10
FREE = ["bearing.clearance_um=31.5:35", "imbalance.mg_mm=500:900", "imbalance.phase_deg=-90:90"]


def synthetic(path, truth, speeds=SPEEDS, seed=0, workers=1):
    runs = run_sweep(truth, speeds, revs=REVS, keep_revs=KEEP, workers=workers, progress=False)
    write_recording(runs, path)
    add_probe_noise(path, PROBE_NOISE_M, seed=seed)
    return path


def _truth(c_um, mg, ph):
    return apply_overrides(load_config("rig"), [f"bearing.clearance_um={c_um!r}",
                                                f"imbalance.mg_mm={mg!r}",
                                                f"imbalance.phase_deg={ph!r}"])


@pytest.fixture(scope="module")
def small_recording(tmp_path_factory):
    """6 speeds, truth C = 33.4 um, 650 mg mm at 20 deg (shared by the cheaper tests);
    50 krpm lies in the rig's whirl band (left out of the 1X fit, gives the onset)."""
    path = tmp_path_factory.mktemp("ident") / "small.h5"
    return synthetic(path, _truth(33.4, 650.0, 20.0),
                     speeds=[12e3, 16e3, 20e3, 24e3, 50e3, 125e3], seed=3)


# --------------------------------------------------------------------------- phase_deg


def test_imbalance_phase___linear_and_transient___rotate_the_1x_by_the_angle(tmp_path):
    """A leading imbalance angle φ multiplies the measured-convention 1X phasor by e^{iφ}."""
    from sim_bridge.linear import unbalance_response

    p0 = load_config("rig")
    p1 = apply_overrides(p0, ["imbalance.phase_deg=70"])
    r0, r1 = unbalance_response(p0, [20e3]), unbalance_response(p1, [20e3])
    for role in ("FH", "FV"):
        assert r1.probes_m[role][0] == pytest.approx(r0.probes_m[role][0] * np.exp(1j * math.radians(70)),
                                                     rel=1e-12)
    # transient -> bridge -> postproc: the same rotation of the measured phasor
    m = []
    for p in (p0, p1):
        path = tmp_path / f"{p.imbalance.phase:.3f}.h5"
        write_recording(run_sweep(p, [20e3], revs=30, keep_revs=10, workers=1, progress=False),
                        path)
        m.append(measured_from_recording(path).phasor_m[0])
    assert np.angle(m[1] / m[0], deg=True) == pytest.approx(70.0, abs=0.05)
    assert abs(m[1] / m[0]) == pytest.approx(1.0, abs=1e-3)


# --------------------------------------------------------------------------- recovery


def test_identify___synthetic_coastdowns_from_a_wrong_start___recover_within_tolerance_and_2sigma(
        tmp_path):
    """Two seeds (six speeds each); random truth within the bounds; configured (initial)
    values deliberately wrong. Clearance within 0.3 µm, imbalance within 3 % and 3°,
    each within 3σ, and the 2σ intervals cover the truth in at least 5 of the 6 cases
    (nominal 95 %: all 6 in 74 % of runs, at least 5 in 96.7 %)."""
    zs = []
    for seed in (1, 2):
        rng = np.random.default_rng(seed)
        c, mg, ph = rng.uniform(32.0, 34.5), rng.uniform(550.0, 850.0), rng.uniform(-60.0, 60.0)
        path = synthetic(tmp_path / f"measured_{seed}.h5", _truth(c, mg, ph), seed=seed,
                         speeds=[10e3, 14e3, 18e3, 22e3, 120e3, 130e3])
        start = _truth(c + (1.2 if c < 33.2 else -1.2), mg * 0.8, ph + 40.0)
        res = identify(path, start, free=FREE, workers=1, transient_revs=REVS,
                       transient_keep_revs=KEEP)
        got = res.parameters
        truth = {"bearing.clearance_um": c, "imbalance.mg_mm": mg, "imbalance.phase_deg": ph}
        z = {k: (got[k].value - v) / got[k].sigma for k, v in truth.items()}
        zs += list(z.values())
        print(f"seed {seed}: " + ", ".join(
            f"{k} {got[k].value:.4f} ± {got[k].sigma:.3g} (truth {v:.4f}, z {z[k]:+.2f})"
            for k, v in truth.items()) + f"; {res.stage_times_s}")
        assert abs(got["bearing.clearance_um"].value - c) < 0.3
        assert abs(got["imbalance.mg_mm"].value / mg - 1.0) < 0.03
        assert abs(got["imbalance.phase_deg"].value - ph) < 3.0
        assert res.chi2_surrogate < 0.01 * res.chi2_initial  # far better than the start
        assert not any(p.poorly_determined for p in got.values())
    zs = np.abs(np.array(zs))
    print(f"coverage of the 2 sigma intervals: {np.mean(zs <= 2.0):.0%} of {zs.size}; "
          f"1 sigma: {np.mean(zs <= 1.0):.0%}")
    assert np.all(zs <= 3.0), zs
    assert np.sum(zs <= 2.0) >= 5, zs


# --------------------------------------------------------------------------- identifiability


def test_identify___stiff_shell_free___flagged_not_determined_with_its_sensitivity(
        small_recording):
    """The shell stiffness of a practically rigid mount (1e11..1e12 N/m) does not change
    the 1X: it is reported as not determined, keeps its configured value, no σ."""
    cfg = apply_overrides(load_config("rig"), ["shell.mass_kg=0.2",
                                               "shell.stiffness_n_per_m=5e11"])
    res = identify(small_recording, cfg, free=["bearing.clearance_um=31.5:35",
                                               "imbalance.mg_mm=500:900",
                                               "imbalance.phase_deg=-90:90",
                                               "shell.stiffness_n_per_m=1e11:1e12"],
                   transient=False)
    sh = res.parameters["shell.stiffness_n_per_m"]
    assert not sh.determined and sh.poorly_determined and sh.sigma is None
    assert sh.value == 5e11
    assert sh.range_effect < 1.0 and "not determined" in sh.reason
    c = res.parameters["bearing.clearance_um"]
    # surrogate only (no transient correction): the linear model's bias, ~0.4 µm
    assert c.determined and c.sigma is not None and abs(c.value - 33.4) < 1.0


def test_identify___subsync_target___measured_onset_fitted_and_reported(small_recording):
    """The whirl window is left out of the 1X misfit but gives the measured onset; with
    ``targets=1x,subsync`` the linear onset enters the objective (one more residual)."""
    m = measured_from_recording(small_recording)
    assert m.n_points == 5 and len(m.excluded) == 1 and "whirl" in m.excluded[0][1]
    assert m.onset_rpm == pytest.approx(50e3, rel=1e-3) and m.onset_sigma_rpm > 0
    # imbalance only: one model evaluation (the onset costs an eigen analysis per speed)
    free = FREE[1:]
    res = identify(m, load_config("rig"), free=free, targets=["1x", "subsync"],
                   transient=False, n_starts=2, onset_speeds_n=3)
    assert res.dof == 2 * m.phasor_m.size + 1 - 2
    assert res.onset_model_rpm is not None and 25e3 <= res.onset_model_rpm <= 75e3
    with pytest.raises(ConfigError, match="--targets 1x,2x"):
        identify(m, load_config("rig"), free=FREE, targets=["1x", "2x"])


# --------------------------------------------------------------------------- workers


def test_identify___1_worker_2_workers_and_localcluster___same_result(small_recording):
    from distributed import LocalCluster

    kw = dict(free=FREE, corrections=0, transient_revs=REVS, transient_keep_revs=KEEP,
              n_starts=4)
    cfg = load_config("rig")
    one = identify(small_recording, cfg, workers=1, **kw)
    two = identify(small_recording, cfg, workers=2, **kw)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      host="127.0.0.1", dashboard_address=None) as cluster:
        dask = identify(small_recording, cfg, scheduler=cluster.scheduler_address, **kw)
    for other in (two, dask):
        for k, p in one.parameters.items():
            assert other.parameters[k].value == pytest.approx(p.value, rel=1e-9, abs=1e-9)
            assert other.parameters[k].sigma == pytest.approx(p.sigma, rel=1e-6)
        assert other.chi2_transient == pytest.approx(one.chi2_transient, rel=1e-9)
    assert dask.workers == 2 and two.workers == 2


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("text, needle", [
    ("bearing.no_such_um=1:2", "bearing.no_such_um: no such config key"),
    ("bearing.clearance_um=34:34", "empty bounds"),
    ("bearing.clearance_um=35:31", "inverted bounds"),
    ("bearing.n_pads=3:5", "not a scalar numeric key"),
    ("bearing.clearance_um", "expected KEY=LO:HI"),
    ("bearing.clearance_um=a:b", "bounds must be numbers"),
])
def test_parse_free___bad_key_or_bounds___refused_naming_them(text, needle):
    with pytest.raises(ConfigError, match=needle):
        parse_free(text)


def test_identify___bound_that_makes_the_bearing_impossible___refused_naming_the_bound(
        small_recording):
    with pytest.raises(ConfigError, match=r"bearing.clearance_um=10:35: bound LO = 10 makes the "
                       r"bearing impossible.*preload"):
        identify(small_recording, load_config("rig"), free=["bearing.clearance_um=10:35"])


def test_identify___no_1x_points_in_the_speed_range___refused_naming_the_file(small_recording):
    with pytest.raises(ConfigError, match=rf"{small_recording.name}: no usable 1X points in "
                       r"200..300 krpm"):
        identify(small_recording, load_config("rig"), free=FREE,
                 speed_range_rpm=(200e3, 300e3))


def test_identify___missing_recording_or_probe___refused(tmp_path, small_recording):
    with pytest.raises(ConfigError, match="does not exist"):
        identify(tmp_path / "nope.h5", load_config("rig"), free=FREE)
    with pytest.raises(ConfigError, match="--probes XX: not in"):
        identify(small_recording, load_config("rig"), free=FREE, probes=["XX"])


def test_cli_identify___bad_free_key___one_line_error_exit_2(small_recording, tmp_path, capsys):
    from sim_bridge.cli import main

    rc = main(["identify", str(small_recording), "rig", "--free", "bearing.nope=1:2",
               "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "bearing.nope" in err


def test_cli_identify___outputs___toml_loads_and_sweeps_json_has_the_fields(
        small_recording, tmp_path):
    """identified.toml is a valid config (loaded as ``rigsim sweep`` loads it)."""
    import json

    from sim_bridge.cli import main

    out = tmp_path / "o"
    rc = main(["identify", str(small_recording), "rig", "--free", FREE[0], "--free", FREE[1],
               "--free", FREE[2], "--out", str(out), "--corrections", "0",
               "--transient-revs", str(REVS), "--map-grid", "5", "--workers", "1"])
    assert rc == 0
    fitted = load_config(out / "identified.toml")
    fit = json.loads((out / "fit.json").read_text())
    assert set(fit["parameters"]) == {"bearing.clearance_um", "imbalance.mg_mm",
                                      "imbalance.phase_deg"}
    c = fit["parameters"]["bearing.clearance_um"]
    assert fitted.bearing.clearance * 1e6 == pytest.approx(c["value"], rel=1e-9)
    assert c["sigma"] > 0
    assert len(fit["correlation"]["matrix"]) == 3
    for k in ("chi2_initial", "chi2_fit_surrogate", "chi2_fit_transient"):
        assert fit["misfit"][k] is not None
    assert fit["evaluations"]["surrogate"] > 0 and fit["wall_time_s"] > 0
    assert "poorly_determined" in fit
    for name in ("fit_bode_front.png", "fit_bode_rear.png", "misfit_map.png"):
        assert (out / name).stat().st_size > 10_000


def test_docstring_examples___identify_modules___run_as_written():
    import doctest

    import sim_bridge.identify
    import sim_bridge.identify_outputs

    for module in (sim_bridge.identify, sim_bridge.identify_outputs):
        result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
        assert result.attempted > 0 and result.failed == 0
