"""Orbit simulation: the physical checks of docs/simulator.md and the run status.

Phase convention (contract §6): the imbalance is at rotor angle ω t, so a
response x = Re(X e^{iωt}) with arg X = −180° lags the imbalance by 180°.
"""

import math

import numpy as np
import pytest

from sim_bridge import _kernels as kn
from sim_bridge._twins import integrate_np
from sim_bridge.dynamics import build_model
from sim_bridge.orbit import simulate_speed, static_state, steps_per_rev
from sim_bridge.params import ConfigError, apply_overrides, load_config

ISOTROPIC = ["load.gravity_m_per_s2=0", "pads.radial_stiffness_n_per_m=1.5e7"]


def phasors_1x(run):
    """1X phasors (X, Y) of the rotor over the kept revolutions (whole revolutions)."""
    w = 2.0 * math.pi * run.speed_rpm / 60.0
    e = np.exp(-1j * w * run.t_s)
    return 2.0 * np.mean(run.rotor_x_m * e), 2.0 * np.mean(run.rotor_y_m * e)


def ramp_phasors_1x(ramp):
    """Per-revolution 1X phasors of x̃ (m) against the imbalance angle: (speed_rpm, X)."""
    starts = np.concatenate([[0], np.flatnonzero(np.diff(ramp.speed_rpm) != 0.0) + 1])
    stops = np.concatenate([starts[1:], [ramp.t_s.size]])
    X = [2.0 * np.mean(ramp.rotor_x_m[a:b] * np.exp(-1j * ramp.angle_rad[a:b]))
         for a, b in zip(starts, stops, strict=True)]
    return ramp.speed_rpm[starts], np.asarray(X)


def forward(X, Y):
    """docs/simulator.md: forward whirl when Re(y)Im(x) − Re(x)Im(y) > 0."""
    return Y.real * X.imag - X.real * Y.imag > 0.0


@pytest.fixture(scope="module")
def rig():
    return load_config("rig")


@pytest.fixture(scope="module")
def rig_static(rig):
    return static_state(rig, 60_000.0)


def test_static_state___rig_under_gravity___rotor_sinks_and_film_carries_weight(rig, rig_static):
    st = rig_static
    m = st.model
    assert st.ok
    assert st.q[0] > 0.1e-6  # sinks along +x̃ (down)
    assert abs(st.q[1]) < st.q[0]  # mostly along gravity
    # film force on the rotor (virtual work, recomputed here) balances the weight
    fx = m.fs * np.sum(m.A * (st.pressure - 1.0) * m.dH[..., 0])
    fy = m.fs * np.sum(m.A * (st.pressure - 1.0) * m.dH[..., 1])
    assert fx == pytest.approx(-rig.rotor.mass * rig.load.gravity, rel=1e-8)
    assert abs(fy) < 1e-8 * rig.rotor.mass * rig.load.gravity


def test_static_state___rig___lower_pads_more_loaded_and_pads_balanced(rig, rig_static):
    st = rig_static
    thp = np.asarray(rig.bearing.pivot_angles())
    lower = np.cos(thp) > 0.0  # pivots below the horizontal (x̃ down): pads 1 and 4
    assert list(lower) == [True, False, False, True]
    assert st.pad_load_n[lower].min() > st.pad_load_n[~lower].max()
    # each pad in equilibrium: k_δ δ = Q_δ + Couette shear·e_r + m_p g cos θp, and
    # k_φ φ = Q_φ > 0 (the pad tilts to a converging wedge: its leading edge opens)
    m = st.model
    kd = np.asarray(rig.pads.k_delta())
    delta = st.q[4 + 4:4 + 8]
    shear = m.cs * np.sum(m.shr / (st.film_m / m.clearance), axis=(1, 2))
    assert np.abs(shear).max() < 2e-3 * st.pad_load_n.min()  # ~3 orders below
    np.testing.assert_allclose(kd * delta, st.pad_load_n + shear
                               + rig.pads.mass * 9.81 * np.cos(thp), rtol=1e-8)
    assert np.all(st.q[4:8] > 0.0)


@pytest.mark.parametrize("axis", [0, 1])
def test_static_state___side_load___positive_direct_stiffness(rig, rig_static, axis):
    key = ["load.x_n", "load.y_n"][axis]
    loaded = static_state(apply_overrides(rig, [f"{key}=2.0"]), 60_000.0)
    k_direct = 2.0 / (loaded.q[axis] - rig_static.q[axis])
    assert loaded.ok
    assert 1e5 < k_direct < 1e8  # N/m: positive and of the film's order (~1e6)


def test_simulate_speed___centred_unloaded_identical_pads___stays_centred():
    p = apply_overrides(load_config("rig"), ISOTROPIC + ["imbalance.mg_mm=0"])
    run = simulate_speed(p, 60_000.0, revs=10, keep_revs=5)
    assert run.status == "ok"
    assert np.abs(run.static_rotor_m).max() < 1e-15
    assert np.hypot(run.rotor_x_m, run.rotor_y_m).max() < 1e-15


@pytest.fixture(scope="module")
def iso_run():
    p = apply_overrides(load_config("rig"), ISOTROPIC)
    return simulate_speed(p, 120_000.0, revs=80, keep_revs=10)


def test_simulate_speed___isotropic_no_gravity___circular_forward_orbit(iso_run):
    X, Y = phasors_1x(iso_run)
    assert iso_run.status == "ok"
    assert abs(Y) == pytest.approx(abs(X), rel=0.005)
    assert np.degrees(np.angle(X / Y)) == pytest.approx(90.0, abs=0.5)  # y lags x by 90°
    assert forward(X, Y)
    r = np.hypot(iso_run.rotor_x_m, iso_run.rotor_y_m)
    assert (r.max() - r.min()) < 0.02 * r.mean()


def test_simulate_speed___well_above_critical___lags_imbalance_by_180_and_spins_about_cg(iso_run):
    X, _ = phasors_1x(iso_run)
    p = load_config("rig")
    u = p.imbalance.moment / p.rotor.mass
    lag = -np.degrees(np.angle(X)) % 360.0
    assert lag == pytest.approx(180.0, abs=3.0)
    assert abs(X) == pytest.approx(u, rel=0.1)  # amplitude → u above the critical


def test_simulate_speed___rig_with_gravity_120krpm___forward_and_about_180_lag(rig):
    run = simulate_speed(rig, 120_000.0, revs=80, keep_revs=10)
    X, Y = phasors_1x(run)
    assert run.status == "ok"
    assert forward(X, Y)
    assert (-np.degrees(np.angle(X)) % 360.0) == pytest.approx(180.0, abs=5.0)
    assert run.min_film_m > 0.0
    assert np.all(np.isfinite(run.pad_tilt_rad)) and run.pad_defl_m.shape == (4, len(run.t_s))


def test_simulate_speed___huge_imbalance___contact_reported_with_speed_not_nan(rig):
    p = apply_overrides(rig, ["imbalance.mg_mm=40000"])  # u = 100 um > C
    run = simulate_speed(p, 30_000.0, revs=20, keep_revs=5)
    assert run.status == "contact"
    assert "30.00 krpm" in run.message
    assert math.isfinite(run.min_film_m) and run.min_film_m <= 0.0
    assert run.t_s.size == 0


def test_simulate_speed___whirl_still_growing___reported_unstable(rig):
    """No growth at 60 krpm: sub-synchronous whirl grows through the kept revolutions."""
    p = apply_overrides(rig, ["rotor.growth=false"])
    run = simulate_speed(p, 60_000.0, revs=30, keep_revs=20)
    assert run.status == "unstable"
    assert "growing" in run.message


def test_simulate_speed___bad_input___refused_before_computing(rig):
    with pytest.raises(ValueError, match="speed_rpm must be finite and > 0"):
        simulate_speed(rig, 0.0)
    with pytest.raises(ValueError, match="keep_revs"):
        simulate_speed(rig, 30_000.0, revs=5, keep_revs=10)
    hollow = apply_overrides(load_config("flexible_shell_study"), ["bearing.preload_um=30"])
    with pytest.raises(ConfigError, match="rotor.growth"):
        simulate_speed(hollow, 120_000.0)


def test_steps_per_rev___low_speed___step_bounded_by_max_step(rig):
    assert steps_per_rev(rig, 60_000.0) == 100
    spr = steps_per_rev(rig, 5_000.0)
    assert 60.0 / 5_000.0 / spr <= rig.solver.max_step
    assert steps_per_rev(rig, 5_000.0, 64) == 64


def test_integrate___kernel_vs_numpy_twin___same_trajectory(rig, rig_static):
    m = rig_static.model
    dt = 60.0 / 60_000.0 / 100
    n = 30
    args = dict(tol=rig.solver.newton_tol, maxit=rig.solver.newton_max_iter)
    P1, q1, v1 = rig_static.pressure.copy(), rig_static.q.copy(), np.zeros(m.nq)
    status, out_np = integrate_np(m, P1, q1, v1, dt, n, args["tol"], args["maxit"])
    P2, q2, v2 = rig_static.pressure.copy(), rig_static.q.copy(), np.zeros(m.nq)
    oq, oh = np.zeros((n, m.nq)), np.zeros(n)
    res = kn.integrate(m.Hb, m.dH, m.A, m.shr, m.shx, m.shy, P2, q2, v2, m.M, m.Cm, m.K,
                       m.act, m.Fc, m.Tm, m.mix, m.imb, m.omega, 0.0, dt, n, 0, m.kt, m.lam, m.dth, m.dz,
                       m.fs, m.cs, m.clearance, m.qscale, args["tol"], args["maxit"], oq, oh,
                       100, np.zeros(0))
    assert status == 0 and res[0] == 0
    assert np.abs(oq[:, 0] - q2[0]).max() > 1e-9  # the rotor really moved
    np.testing.assert_allclose(out_np, oq, rtol=0, atol=1e-12 * np.abs(oq).max())
    np.testing.assert_allclose(P1, P2, rtol=0, atol=1e-12)


def test_simulate_speed___limit_cases_are_settings___stiff_shell_and_pads_match_rigid(rig):
    """k_BS → ∞ and k_δ → ∞ are limits of the same model, not separate code."""
    ref = simulate_speed(apply_overrides(rig, ["pads.radial_stiffness_n_per_m=inf"]),
                         90_000.0, revs=40, keep_revs=10)
    stiff = simulate_speed(apply_overrides(rig, ["pads.radial_stiffness_n_per_m=1e11",
                                                 "shell.stiffness_n_per_m=1e11",
                                                 "shell.mass_kg=0.2"]),
                           90_000.0, revs=40, keep_revs=10)
    assert ref.status == stiff.status == "ok"
    X0, _ = phasors_1x(ref)
    X1, _ = phasors_1x(stiff)
    assert abs(X1) == pytest.approx(abs(X0), rel=0.005)
    assert np.abs(stiff.shell_x_m).max() < 1e-9  # ~N / 1e11 N/m
    assert np.all(ref.pad_defl_m == 0.0)


def test_simulate_speed___flexible_shell_study___shell_moves_with_rotor():
    p = load_config("flexible_shell_study")
    run = simulate_speed(p, 60_000.0, revs=40, keep_revs=10)
    assert run.status in ("ok", "unstable")
    assert np.abs(run.shell_x_m - run.shell_x_m.mean()).max() > 1e-9
    # static sag of the shell under its own and the rotor's weight on the static
    # stiffness of the Maxwell support model, k0 k_BS (the elements carry no static load)
    from sim_bridge.damping import maxwell_fit

    k0 = maxwell_fit(p.shell.loss_factor, p.shell.loss_ref_hz)[0]
    sag = (p.shell.mass + 4 * p.pads.mass + p.rotor.mass) * 9.81 / (k0 * p.shell.stiffness)
    assert run.shell_x_m.mean() == pytest.approx(sag, rel=0.1)


@pytest.mark.slow
def test_simulate_speed___reference_case_90krpm___converged_in_step_and_grid(rig):
    """1X amplitude within 1 % when the step is halved (100 → 200 per rev) and when
    the grid is doubled (13 × 8 → 25 × 15). Measured: 0.2 % and 0.1 %."""
    kw = dict(revs=60, keep_revs=20)
    base = abs(phasors_1x(simulate_speed(rig, 90_000.0, **kw))[0])
    half = abs(phasors_1x(simulate_speed(rig, 90_000.0, samples_per_rev=200, **kw))[0])
    fine = abs(phasors_1x(simulate_speed(apply_overrides(rig, ["grid.n_theta=25", "grid.n_z=15"]),
                                         90_000.0, **kw))[0])
    assert half == pytest.approx(base, rel=0.01)
    assert fine == pytest.approx(base, rel=0.01)


def test_build_model___mass_matrix___reproduces_spec_shell_effective_masses(rig):
    """Eliminating δ̈ from the shell rows gives A1 = m_BS + m_p Σ sin²θp,
    A2 = B1 = −m_p Σ sin θp cos θp, B2 = m_BS + m_p Σ cos²θp (thesis V-11/12)."""
    p = apply_overrides(rig, ["shell.stiffness_n_per_m=1e7", "shell.mass_kg=0.2"])
    m = build_model(p, 60_000.0)
    thp = np.asarray(p.bearing.pivot_angles())
    mp, mbs = p.pads.mass, p.shell.mass
    idel = 4 + 4 + np.arange(4)
    Mss = m.M[2:4, 2:4] - m.M[2:4][:, idel] @ np.linalg.solve(m.M[np.ix_(idel, idel)],
                                                             m.M[idel][:, 2:4])
    expect = np.array([[mbs + mp * np.sum(np.sin(thp) ** 2), -mp * np.sum(np.sin(thp) * np.cos(thp))],
                       [-mp * np.sum(np.sin(thp) * np.cos(thp)), mbs + mp * np.sum(np.cos(thp) ** 2)]])
    np.testing.assert_allclose(Mss, expect, rtol=1e-12, atol=1e-12)


def test_simulate_ramp___slow_coast_through_120krpm___1x_matches_constant_speed(rig):
    """Speed changing by 2 krpm over 60 revolutions is quasi-steady: the last
    revolutions' 1X equals the constant-speed 1X; the imbalance angle is continuous."""
    from sim_bridge.orbit import simulate_ramp

    ramp = simulate_ramp(rig, 122_000.0, 120_000.0, revs=60)
    assert ramp.status == "ok"
    assert np.all(np.diff(ramp.speed_rpm) <= 0.0) and np.all(np.diff(ramp.t_s) > 0.0)
    dang = np.diff(np.unwrap(ramp.angle_rad))
    np.testing.assert_allclose(dang, 2 * np.pi * ramp.speed_rpm[1:] / 60.0 * np.diff(ramp.t_s),
                               rtol=1e-9)
    sp, X = ramp_phasors_1x(ramp)
    assert sp.size == 60
    const = simulate_speed(rig, float(sp[-1]), revs=60, keep_revs=10)
    Xc, _ = phasors_1x(const)
    # the ramp starts from static equilibrium at 122 krpm, as the constant run does
    assert abs(np.mean(X[-10:])) == pytest.approx(abs(Xc), rel=0.02)


def test_film_forces___shell_row___equals_pad_radial_plus_transverse_forces():
    """Virtual work on x_BS (∂h/∂x_BS = cos θ) must equal the shell load
    Σ_p [Q_δ,p e_r + F_trans,p e_t], F_trans = pa R² ∬ (P − 1) sin(θ − θp)."""
    p = apply_overrides(load_config("flexible_shell_study"),
                        ["pads.radial_stiffness_n_per_m=1e7", "solver.couette_shear=false"])
    st = static_state(p, 80_000.0)
    m = st.model
    assert st.ok
    npad, nt, nz = st.pressure.shape
    H = st.film_m / m.clearance
    nu = (nt - 2) * (nz - 1)
    qf, kf, ff = np.empty(m.nq), np.empty((m.nq, m.nq)), np.empty(m.nq)
    kn.film_newton_update(st.pressure.copy(), H, np.zeros_like(H), 0.0, m.kt, m.lam, m.dth,
                          m.dz, m.dH, m.A, m.Tm, m.mix, m.fs, qf, kf, ff,
                          np.empty((npad, nu)), np.empty((npad, nu, 4)))
    thp = np.asarray(p.bearing.pivot_angles())
    rel = m.theta - thp[:, None]
    scale = p.gas.ambient_pressure * p.rotor.radius**2 * 2.0  # both half pads
    w = (st.pressure - 1.0) * m.A[None]
    q_delta = scale * np.sum(w * np.cos(rel)[:, :, None], axis=(1, 2))
    f_trans = scale * np.sum(w * np.sin(rel)[:, :, None], axis=(1, 2))
    er = np.stack([np.cos(thp), np.sin(thp)], axis=1)
    et = np.stack([-np.sin(thp), np.cos(thp)], axis=1)
    shell = (q_delta[:, None] * er + f_trans[:, None] * et).sum(axis=0)
    np.testing.assert_allclose(qf[2:4], shell, rtol=1e-10, atol=1e-10 * np.abs(q_delta).max())
    np.testing.assert_allclose(qf[8:12], q_delta, rtol=1e-10)
    # and the rotor carries the opposite of the total pad load (Newton's third law)
    np.testing.assert_allclose(qf[0:2], -shell, rtol=1e-10, atol=1e-10 * np.abs(q_delta).max())
