"""Rig description: TOML loading, overrides, refusal of impossible values."""

import math
from importlib import resources

import pytest

from sim_bridge.params import (
    ConfigError,
    apply_overrides,
    load_config,
    params_from_dict,
    params_to_dict,
)


def test_load_config___bundled_rig___si_values_of_spec_section5():
    p = load_config("rig")
    assert p.bearing.n_pads == 4
    assert p.bearing.pad_arc == pytest.approx(math.radians(80.0))
    assert p.bearing.clearance == pytest.approx(33e-6)
    assert p.bearing.preload == pytest.approx(15e-6)
    assert p.bearing.length == pytest.approx(33.2e-3)
    assert p.rotor.mass == pytest.approx(0.401)
    assert p.pads.radial_stiffness == (1.5e7, 0.8e7, 0.8e7, 1.5e7)
    assert p.shell.fixed
    # u = 700 mg mm / 0.401 kg = 1.75 um (docs/simulator.md)
    assert p.imbalance.moment / p.rotor.mass == pytest.approx(1.746e-6, rel=1e-3)
    # Λ ≈ 2.6 at 120 krpm; §1: growth ≈ 3.5 um at 120 krpm (solid rotor)
    assert p.bearing_number(120_000.0) == pytest.approx(2.6, abs=0.05)
    assert p.rotor.growth_m(p.omega(120_000.0)) == pytest.approx(3.4e-6, abs=0.3e-6)


def test_load_config___flexible_shell_study___hollow_rotor_grows_about_13um_at_120krpm():
    p = load_config("flexible_shell_study")
    assert not p.shell.fixed
    assert p.shell.mass == pytest.approx(0.2)
    assert p.bearing.preload / p.bearing.clearance == pytest.approx(0.5)
    assert all(math.isinf(k) for k in p.pads.radial_stiffness)
    assert p.rotor.growth_m(p.omega(120_000.0)) == pytest.approx(13e-6, abs=0.5e-6)
    # default structural model: Maxwell elements (internal DOFs), no viscous c_BS
    assert p.shell.damping_model == "maxwell"
    assert p.shell.c_shell() == 0.0
    # the reference model: c = eta k / omega_ref, omega_ref = 2 pi 500 Hz
    ref = apply_overrides(p, ["shell.damping_model=reference"])
    assert ref.shell.c_shell() == pytest.approx(0.25 * 1e7 / (2 * math.pi * 500.0))


def test_apply_overrides___clearance_and_inf___applied_and_round_trip():
    p = apply_overrides(load_config("rig"), ["bearing.clearance_um=35", "shell.stiffness_n_per_m=1e7",
                                             "shell.mass_kg=0.1", "rotor.growth=false",
                                             "pads.radial_stiffness_n_per_m=[1e7, 1e7, 1e7, 2e7]"])
    assert p.bearing.clearance == pytest.approx(35e-6)
    assert not p.shell.fixed and p.shell.stiffness == 1e7
    assert not p.rotor.growth and p.rotor.growth_m(1e4) == 0.0
    assert p.pads.radial_stiffness[3] == 2e7
    assert params_from_dict(params_to_dict(p)) == p


@pytest.mark.parametrize(("override", "match"), [
    ("bearing.preload_um=33", r"bearing\.preload_um.*must be < bearing\.clearance_um"),
    ("bearing.preload_um=40", r"bearing\.preload_um"),
    ("rotor.mass_kg=-0.4", r"rotor\.mass_kg must be finite and > 0"),
    ("pads.mass_kg=0", r"pads\.mass_kg"),
    ("pads.radial_stiffness_n_per_m=-1e7", r"pads\.radial_stiffness_n_per_m must be > 0"),
    ("pads.tilt_stiffness_n_m_per_rad=-20", r"pads\.tilt_stiffness_n_m_per_rad must be >= 0"),
    ("shell.stiffness_n_per_m=-5", r"shell\.stiffness_n_per_m"),
    ("bearing.pad_arc_deg=95", r"bearing\.pad_arc_deg.*overlap.*360/n_pads = 90"),
    ("bearing.pivot_offset=1.2", r"bearing\.pivot_offset must be in \(0, 1\)"),
    ("pads.damper_loss_factor=[0.1, 0.2]", r"pads\.damper_loss_factor needs one value per pad"),
    ("bearing.nonsense_um=3", r"bearing\.nonsense_um: unknown key"),
    ("grid.n_theta=2.5", r"grid\.n_theta must be an integer"),
])
def test_apply_overrides___impossible_value___refused_naming_key_and_limit(override, match):
    with pytest.raises(ConfigError, match=match):
        apply_overrides(load_config("rig"), [override])


def test_load_config___unknown_key_in_file___error_names_file_and_key(tmp_path):
    src = tmp_path / "bad.toml"
    base = (resources.files("sim_bridge") / "configs" / "rig.toml").read_text()
    src.write_text(base.replace("[shell]\n", "[shell]\nstifness_n_per_m = 3.0\n"))
    with pytest.raises(ConfigError, match=r"bad\.toml: shell\.stifness_n_per_m: unknown key"):
        load_config(src)
    src.write_text(base + "\n[rotr]\nmass_kg = 1\n")
    with pytest.raises(ConfigError, match=r"unknown section.*rotr"):
        load_config(src)


def test_check_speed___growth_beyond_set_bore_clearance___refused_with_limit():
    p = apply_overrides(load_config("flexible_shell_study"), ["bearing.preload_um=30"])
    # C - rp = 5 um; the hollow rotor grows ~13 um at 120 krpm
    with pytest.raises(ConfigError, match=r"rotor\.growth: .* reaches the set-bore clearance "
                                          r"C - rp = 5\.00 um"):
        p.check_speed(120_000.0)
    p.check_speed(30_000.0)  # 0.8 um of growth: fine
