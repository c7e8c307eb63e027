"""Linear perturbation analysis (sim_bridge.linear) against the nonlinear solvers.

Each check names what it compares with:
- ν → 0 bearing stiffness vs central finite differences of the steady solver's
  rotor force (pads re-equilibrated at every displaced rotor position);
- ν ≠ 0 bearing impedance vs the transient solver (compiled BDF2 kernel) driven by a
  small harmonic force at Ω: Z = F X⁻¹ + Ω² m from forward and backward excitation;
- plain 360° journal coefficients vs finite differences of ``plain_journal`` loads
  (what ``rigsim plain-journal`` prints).
"""

import dataclasses
import math

import numpy as np
import pytest

from sim_bridge import _kernels as kn
from sim_bridge.dynamics import build_model
from sim_bridge.journal import plain_journal
from sim_bridge.linear import impedance, linearize, plain_journal_coefficients, unbalance_response
from sim_bridge.orbit import _integrate, static_state
from sim_bridge.params import ConfigError, apply_overrides, load_config

DAMPER = ["pads.damper_stiffness_n_per_m=2e6", "pads.damper_loss_factor=0.25"]


def _rotor_force(model, params, speed_rpm, xy):
    """Film force on the rotor held at ``xy`` with pads (and shell) in static equilibrium."""
    st = static_state(params, speed_rpm, model=model)
    act = model.act.copy()
    act[0:2] = 0.0
    m = dataclasses.replace(model, act=act)
    P, q = st.pressure.copy(), st.q.copy()
    q[0:2] = xy
    status, _, _ = kn.static_equilibrium(
        m.Hb, m.dH, m.A, m.shr, m.shx, m.shy, P, q, m.K, m.act, m.Fc, m.Tm, m.mix, m.kt, m.lam,
        m.dth, m.dz, m.fs, m.cs, m.clearance, m.qscale, 1e-12, 400, 0.0)
    assert status == kn.STATUS_OK
    H = np.empty_like(P)
    kn._film_h(m.Hb, m.dH, q, m.npad, H)
    nq, npad, nu = m.nq, m.npad, P.shape[1] - 2
    qf, kf, ff = np.empty(nq), np.empty((nq, nq)), np.empty(nq)
    x0, x1 = np.empty((npad, nu * (P.shape[2] - 1))), np.empty((npad, nu * (P.shape[2] - 1), 4))
    kn.film_newton_update(P, H, np.zeros_like(P), 0.0, m.kt, m.lam, m.dth, m.dz, m.dH, m.A, m.Tm,
                          m.mix, m.fs, qf, kf, ff, x0, x1)
    return qf[0:2].copy(), st.q[0:2].copy()


@pytest.mark.parametrize("overrides", [[], DAMPER], ids=["rig", "rig+damper"])
def test_impedance___nu_to_zero___equals_finite_differences_of_steady_forces(overrides):
    params = apply_overrides(load_config("rig"), overrides)
    speed = 60_000.0
    model = build_model(params, speed)
    _, q0 = _rotor_force(model, params, speed, np.zeros(2))
    h = 1e-3 * params.bearing.clearance
    k_fd = np.empty((2, 2))
    for b in range(2):
        e = np.zeros(2)
        e[b] = h
        fp, _ = _rotor_force(model, params, speed, q0 + e)
        fm, _ = _rotor_force(model, params, speed, q0 - e)
        k_fd[:, b] = -(fp - fm) / (2 * h)
    k_lin = impedance(params, speed, [1e-5]).k_n_per_m[0]
    err = np.abs(k_lin - k_fd).max() / np.abs(k_fd).max()
    assert err < 0.005, (k_lin, k_fd)


def _harmonic_response(params, speed, omega_f, force_n, direction, k_support, n_periods=100,
                       steps_per_period=400):
    """Transient kernel at ``speed`` driven by a rotating force F0 (cos, sin)(±Ωt).

    The kernel's imbalance force ``imb ω² (cos ωt, sin ωt)`` is the drive, with ω set
    to ±Ω (Λ, growth and shear stay those of the running speed); the rotor gets an
    extra support spring ``k_support`` about its static position.
    """
    model = build_model(params, speed)
    st = static_state(params, speed, model=model)
    w = direction * omega_f
    K = model.K.copy()
    K[0, 0] += k_support
    K[1, 1] += k_support
    fc = model.Fc.copy()
    fc[0:2] += k_support * st.q[0:2]  # the spring is unstretched at the static position
    m = dataclasses.replace(model, omega=w, imb=force_n / omega_f**2, K=K, Fc=fc)
    dt = 2 * math.pi / omega_f / steps_per_period
    nsteps = n_periods * steps_per_period
    keep = 10 * steps_per_period
    out_q, out_h = np.zeros((keep, m.nq)), np.zeros(keep)
    P, q, v = st.pressure.copy(), st.q.copy(), np.zeros(m.nq)
    status, *_ = _integrate(m, params, P, q, v, dt, nsteps, nsteps - keep, out_q, out_h)
    assert status == kn.STATUS_OK
    t = (nsteps - keep + 1 + np.arange(keep)) * dt
    basis = np.column_stack([np.ones_like(t), np.cos(omega_f * t), -np.sin(omega_f * t),
                             np.cos(2 * omega_f * t), np.sin(2 * omega_f * t)])
    coef, *_ = np.linalg.lstsq(basis, out_q[:, :2], rcond=None)
    return coef[1] + 1j * coef[2]  # x(t) = Re(X e^{iΩt}) per rotor coordinate


@pytest.mark.parametrize("nu", [0.5, 2.0])
def test_impedance___nu_nonzero___equals_transient_response_to_harmonic_force(nu):
    # light rotor (0.05 kg) carrying the rig's static load as an external force, on a
    # support spring k_s = Ω² m that cancels its inertia at Ω: X = F / Z_B, so the
    # measured Z = F X⁻¹ + Ω² m − k_s is well conditioned
    params = apply_overrides(load_config("rig"), DAMPER + [
        "rotor.mass_kg=0.05", "load.gravity_m_per_s2=0", f"load.x_n={0.401 * 9.81}"])
    speed = 110_000.0
    om = nu * speed * math.pi / 30
    ks = om**2 * params.rotor.mass
    f0 = 0.01 * params.bearing.clearance * 3e6
    xf = _harmonic_response(params, speed, om, f0, +1, ks)
    xb = _harmonic_response(params, speed, om, f0, -1, ks)
    fmat = f0 * np.array([[1.0, 1.0], [-1j, 1j]])
    z_tr = fmat @ np.linalg.inv(np.column_stack([xf, xb])) + (om**2 * params.rotor.mass - ks) \
        * np.eye(2)
    z_lin = impedance(params, speed, [nu]).z[0]
    err = np.abs(z_lin - z_tr).max() / np.abs(z_lin).max()
    assert err < 0.01, (z_lin, z_tr)


@pytest.mark.parametrize(("lam", "eps"), [(1.0, 0.3), (5.0, 0.5)])
def test_plain_journal_coefficients___static___equal_finite_differences_of_loads(lam, eps):
    ld = 1.0
    grid = dict(n_theta=48, n_z=10)

    def w(e):
        r = plain_journal(lam, e, ld, **grid)
        a = math.radians(r.attitude_deg)
        return r.load * np.array([math.cos(a), -math.sin(a)])

    h = 1e-4
    kx = (w(eps + h) - w(eps - h)) / (2 * h)
    w0 = w(eps)
    ky = np.array([-w0[1], w0[0]]) / eps  # rotating the eccentricity rotates the load
    k_fd = np.column_stack([kx, ky])
    k, _c = plain_journal_coefficients(lam, eps, ld, [1e-6], **grid)
    assert np.abs(k[0] - k_fd).max() / np.abs(k_fd).max() < 1e-3, (k[0], k_fd)


def test_unbalance_response___high_speed___lags_imbalance_and_tends_to_u():
    params = load_config("rig")
    r = unbalance_response(params, [120_000.0])
    u = params.imbalance.moment / params.rotor.mass
    # rigid-rotor theory above the critical: rotor centre opposite the imbalance, |x| → u
    assert abs(r.rotor_x_m[0]) == pytest.approx(u, rel=0.15)
    lag = -math.degrees(np.angle(r.rotor_x_m[0]))
    assert 150.0 < lag % 360 < 210.0
    # forward circular-ish: ỹ lags x̃ by 90°
    assert abs(np.angle(r.rotor_y_m[0] / r.rotor_x_m[0]) + math.pi / 2) < 0.2


def test_unbalance_response___bad_speed___refused_naming_the_limit():
    with pytest.raises(ConfigError, match="rotor.growth"):
        unbalance_response(load_config("rig"), [60_000.0, 5e6])
    with pytest.raises(ConfigError, match="speed_rpm"):
        unbalance_response(load_config("rig"), [-1.0])


def test_linearize___static_state___equals_the_solvers():
    params = load_config("rig")
    lin = linearize(params, 60_000.0)
    st = static_state(params, 60_000.0)
    np.testing.assert_array_equal(lin.q0, st.q)


# --------------------------------------------------------------------------- natural frequencies


def _spring_system(kb=3e6, ks=1e7, mr=0.4, ms=0.3):
    """Flexible-shell model with the film replaced by a constant spring kb between
    rotor and shell (no film, undamped support): a two-mass spring system."""
    from sim_bridge.linear import Linearization

    params = apply_overrides(load_config("flexible_shell_study"), [
        f"shell.mass_kg={ms}", f"shell.stiffness_n_per_m={ks}", "shell.loss_factor=0",
        f"rotor.mass_kg={mr}"])
    model = build_model(params, 30_000.0)
    K = model.K.copy()
    for a, b in ((0, 2), (1, 3)):
        K[a, a] += kb
        K[b, b] += kb
        K[a, b] = K[b, a] = -kb
    model = dataclasses.replace(model, K=K)
    lin = Linearization(params, 30_000.0, "ok", "", model=model, q0=np.zeros(model.nq),
                        pads=(), k_shear=np.zeros((model.nq, model.nq)))
    m_s = model.M[2, 2]  # shell + pads translating with it
    # analytic: det([[kb − mr w², −kb], [−kb, kb + ks − m_s w²]]) = 0
    a, b, c = mr * m_s, -(mr * (kb + ks) + m_s * kb), kb * ks
    w2 = np.sort(np.roots([a, b, c]).real)
    return lin, np.sqrt(w2) / (2 * math.pi)


def test_eigen_modes___two_mass_spring_system___analytic_frequencies_exactly():
    from sim_bridge.linear import eigen_modes

    lin, f_exact = _spring_system()
    modes = [m for m in eigen_modes(lin) if m.body in ("rotor", "shell")]
    f = np.array([m.freq_hz for m in modes])
    assert len(modes) == 4  # each frequency twice (x̃ and ỹ)
    for fe in f_exact:
        assert np.sum(np.abs(f / fe - 1) < 1e-9) == 2
    assert all(abs(m.damping_ratio) < 1e-9 for m in modes)


def test_modal_stiffness___two_mass_spring_system___analytic_frequencies_exactly():
    from sim_bridge.linear import DEFAULT_FREQ_RATIOS, modal_stiffness_roots, two_mass_impedance

    lin, f_exact = _spring_system()
    masses = two_mass_impedance(lin, np.array([1j]))[1]
    roots = modal_stiffness_roots(lambda om: two_mass_impedance(lin, 1j * om)[0], masses,
                                  lin.omega, np.array(DEFAULT_FREQ_RATIOS))
    f = np.array([r.freq_hz for r in roots])
    for fe in f_exact:
        assert np.any(np.abs(f / fe - 1) < 1e-9), (f, fe)


# --------------------------------------------------------------------------- linear vs transient


def _sweep_summary(params, speeds, out):
    from sim_bridge.sweep import run_sweep, write_sweep_outputs

    runs = run_sweep(params, speeds, workers=2, progress=False)
    write_sweep_outputs(runs, out, params=params)
    import csv

    with open(out / "summary.csv", newline="") as fh:
        return [{k: (float(v) if k not in ("status", "forward") else v) for k, v in r.items()}
                for r in csv.DictReader(fh)]


def _peak(x, y):
    """Abscissa of the maximum, refined by a parabola through the three highest points."""
    i = int(np.clip(np.argmax(y), 1, len(y) - 2))
    a, b, c = y[i - 1], y[i], y[i + 1]
    return x[i] + 0.5 * (a - c) / (a - 2 * b + c) * (x[i + 1] - x[i])


# The transient sweeps below cost 1-3 CPU-s per speed (200 revolutions); on a shared
# machine they can take minutes of wall time, hence the longer timeouts.


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_rig___linear_onset_and_whirl_ratio___match_transient_sweep(tmp_path):
    """Transient: ``run_sweep`` (200 revs from static equilibrium) processed by postproc
    (summary.csv); sub-synchronous whirl = a reported ``whirl_ratio`` (measured: first at
    32 krpm, 0.601X). Linear: eigen onset interpolated in ζ (31.5 krpm) and its whirl
    ratio (0.597X)."""
    from sim_bridge.linear import natural_frequencies

    rig = load_config("rig")
    speeds = [29_000.0 + 1000.0 * k for k in range(7)]
    rows = _sweep_summary(rig, speeds, tmp_path)
    whirl = [r for r in rows if math.isfinite(r["whirl_ratio"])]
    assert whirl and whirl[0]["speed_rpm"] > speeds[0]
    nf = natural_frequencies(rig, np.arange(20_000.0, 60_001.0, 2_000.0))
    assert nf.onset.onset_speed_rpm == pytest.approx(whirl[0]["speed_rpm"], rel=0.05)
    assert nf.onset.whirl_ratio == pytest.approx(whirl[0]["whirl_ratio"], rel=0.03)


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_rig_tight_clearance___linear_stable___transient_shows_no_whirl(tmp_path):
    from sim_bridge.linear import natural_frequencies

    tight = apply_overrides(load_config("rig"), ["bearing.clearance_um=28"])
    assert natural_frequencies(tight, np.arange(20_000.0, 120_001.0, 10_000.0)).onset \
        .onset_speed_rpm is None
    rows = _sweep_summary(tight, [40_000.0, 60_000.0, 80_000.0], tmp_path)
    assert not any(math.isfinite(r["whirl_ratio"]) for r in rows)


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_rig___linear_1x_response___peak_and_phasor_match_transient_sweep(tmp_path):
    """Peak speed of the transient Bode (postproc 1X, FH) vs the linear 1X response,
    both refined by a parabola; the phasor at the top speed in postproc's convention
    (measured at 26-30 krpm: 1-2.5 % in amplitude, < 1.2 deg in phase)."""
    rig = load_config("rig")
    speeds = [10_000.0 + 1000.0 * k for k in range(15)]
    rows = _sweep_summary(rig, speeds, tmp_path)
    s = np.array([r["speed_rpm"] for r in rows])
    a = np.array([r["amp_1x_x_um"] for r in rows])
    lin = unbalance_response(rig, np.arange(10_000.0, 24_001.0, 250.0))
    peak_lin = _peak(lin.speeds_rpm, lin.amplitude_m("FH"))
    assert peak_lin == pytest.approx(_peak(s, a), rel=0.05)
    top = unbalance_response(rig, [s[-1]]).probes_m["FH"][0]
    assert abs(top) * 1e6 == pytest.approx(a[-1], rel=0.05)
    dphi = (math.degrees(np.angle(top)) - rows[-1]["phase_1x_x_deg"] + 180.0) % 360.0 - 180.0
    assert abs(dphi) < 3.0


def test_natural_frequencies___eigen_vs_modal_stiffness___agree_within_the_nu_grid():
    """Rig: the rotor critical speed of the two methods within the ν-grid step
    (Δν = 0.2 at ν = 1, i.e. 20 % of the speed; measured 11.4 vs 13.6 krpm: the eigen
    method gives the damped frequency of a mode with ζ ≈ 0.4 there); the onset speed
    and its whirl ratio within 1 % (measured 31.47 vs 31.36 krpm, 0.598 vs 0.600)."""
    from sim_bridge.linear import natural_frequencies

    rig = load_config("rig")
    speeds = np.arange(5_000.0, 40_001.0, 1_000.0)
    eig = natural_frequencies(rig, speeds, method="eigen")
    ms = natural_frequencies(rig, speeds, method="modal-stiffness")
    ce = [c.critical_speed_rpm for c in eig.critical_speeds if c.body == "rotor"]
    cm = [c.critical_speed_rpm for c in ms.critical_speeds if c.body == "rotor"]
    assert len(ce) == len(cm) == 1
    assert abs(ce[0] - cm[0]) <= 0.2 * cm[0]
    assert eig.onset.onset_speed_rpm == pytest.approx(ms.onset.onset_speed_rpm, rel=0.01)
    assert eig.onset.whirl_ratio == pytest.approx(ms.onset.whirl_ratio, rel=0.01)


def _rotor_and_shell_hz(ms, ks, speed=40_000.0):
    from sim_bridge.linear import eigen_modes

    p = apply_overrides(load_config("flexible_shell_study"),
                        [f"shell.mass_kg={ms}", f"shell.stiffness_n_per_m={ks}"])
    modes = [m for m in eigen_modes(linearize(p, speed)) if m.whirl == "forward"]
    rotor = min(m.freq_hz for m in modes if m.body == "rotor")
    shell = [m.freq_hz for m in modes if m.body == "shell"]
    return rotor, min(shell)


def test_flexible_shell___natural_frequencies___follow_the_thesis_trends():
    """The thesis's shell study: the rotor mode falls slightly as the shell mass rises and rises
    with the support stiffness; the shell mode falls with mass, rises with stiffness."""
    r1, s1 = _rotor_and_shell_hz(0.1, 1e7)
    r3, s3 = _rotor_and_shell_hz(0.3, 1e7)
    assert r3 < r1 and r3 > 0.95 * r1  # slightly
    assert s3 < s1
    rk1, sk1 = _rotor_and_shell_hz(0.2, 5e6)
    rk2, sk2 = _rotor_and_shell_hz(0.2, 5e7)
    assert rk2 > rk1
    assert sk2 > sk1


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_flexible_shell___supersynchronous_shell_instability___matches_transient():
    """m_BS = 0.3 kg: the linear model has an unstable forward shell mode above ~70 krpm
    (Maxwell support, η = 0.25) at ~1.10X; the transient run at 90 krpm whirls at the
    same frequency ratio (spectrum peak of the rotor motion, within 3 %)."""
    from sim_bridge.linear import eigen_modes
    from sim_bridge.orbit import simulate_speed

    p = apply_overrides(load_config("flexible_shell_study"), ["shell.mass_kg=0.3"])
    speed = 90_000.0
    unstable = [m for m in eigen_modes(linearize(p, speed)) if m.damping_ratio < 0]
    assert len(unstable) == 1 and unstable[0].body == "shell"
    assert unstable[0].whirl == "forward"
    ratio_lin = unstable[0].freq_hz * 60 / speed
    run = simulate_speed(p, speed, revs=400, keep_revs=100)
    x = run.shell_x_m - run.shell_x_m.mean()
    f = np.fft.rfftfreq(x.size, 1 / run.sample_rate_hz)
    spec = np.abs(np.fft.rfft(x * np.hanning(x.size)))
    ratio_tr = f[np.argmax(spec)] * 60 / speed
    assert ratio_tr == pytest.approx(ratio_lin, rel=0.03)


def test_natural_frequencies___bad_input___refused_before_computing():
    from sim_bridge.linear import natural_frequencies, parse_freq_ratios, stability_map

    rig = load_config("rig")
    with pytest.raises(ConfigError, match="empty"):
        parse_freq_ratios("2:1:0.2")
    with pytest.raises(ConfigError, match="> 0"):
        parse_freq_ratios("-0.2:1:0.2")
    with pytest.raises(ConfigError, match="STEP"):
        parse_freq_ratios("0.2:1:0")
    with pytest.raises(ConfigError, match="rotor.growth"):
        natural_frequencies(rig, [60_000.0, 3e6])
    with pytest.raises(ConfigError, match="method"):
        natural_frequencies(rig, [60_000.0], method="thesis")
    with pytest.raises(ConfigError, match="bearing.preload_um"):
        stability_map(rig, [("bearing.clearance_um", [30.0, 14.0])], [60_000.0])
    with pytest.raises(ConfigError, match="unknown key"):
        stability_map(rig, [("bearing.clearence_um", [30.0])], [60_000.0])
    with pytest.raises(ConfigError, match="resolution_rpm"):
        stability_map(rig, [("bearing.clearance_um", [30.0])], [60_000.0], resolution_rpm=0.0)
    with pytest.raises(ConfigError, match="ascending"):
        stability_map(rig, [("bearing.clearance_um", [30.0])], [60_000.0, 40_000.0])


def test_stability_map___refined_onset___equals_a_dense_scan_within_the_resolution():
    """Scan 20:90:10 krpm, bracket narrowed to 1 krpm on the sign of the least damped
    root, vs a plain scan at 1 krpm steps over 20–60 krpm (both interpolate ζ inside
    their last bracket): onset within the 1 krpm resolution (measured ≤ 10 rpm apart on
    20 points of the benchmark map; the unrefined 10 krpm scan is 0.1–1.4 krpm off),
    whirl ratio within 1 %, same mode."""
    from sim_bridge.linear import stability_map

    rig = load_config("rig")
    vary = [("bearing.clearance_um", [32.0, 33.0, 36.0])]
    fine = stability_map(rig, vary, np.arange(20_000.0, 90_001.0, 10_000.0),
                         resolution_rpm=1000.0)
    dense = stability_map(rig, vary, np.arange(20_000.0, 60_001.0, 1_000.0))
    assert fine.resolution_rpm == 1000.0
    for a, b in zip(fine.points, dense.points, strict=True):
        assert a.onset_speed_rpm is not None and b.onset_speed_rpm is not None
        assert abs(a.onset_speed_rpm - b.onset_speed_rpm) <= 1000.0, (a, b)
        assert a.onset_bracket_rpm <= 1000.0
        assert a.whirl_ratio == pytest.approx(b.whirl_ratio, rel=0.01)
        assert a.mode == b.mode == "rotor-forward"


def test_root_mode___every_root___classified_as_the_full_eigen_decomposition():
    """Inverse iteration on one eigenvalue (what the stability map names the unstable
    mode with) vs the eigenvectors of :func:`eigen_modes`: same body, whirl and shares."""
    from sim_bridge.linear import eigen_modes, root_mode

    lin = linearize(load_config("rig"), 40_000.0)
    modes = eigen_modes(lin)
    assert any(md.damping_ratio < 0 for md in modes)
    for md in modes:
        r = root_mode(lin, md.eigenvalue)
        assert (r.body, r.whirl) == (md.body, md.whirl)
        np.testing.assert_allclose(r.shares, md.shares, atol=1e-6)


def test_root_near___guess_1_percent_off___the_nearest_of_all_eigenvalues():
    """Shift-invert from a guess 1 % off each mechanical root (what the onset bracket
    follows its root with) vs all eigenvalues of the state matrix: the nearest one to
    1e-9 (for the rotor modes the root itself; the pad radial modes come in pairs
    0.05 % apart, where the nearest may be the partner)."""
    import scipy.linalg as sla

    from sim_bridge.linear import eigen_modes, root_near

    lin = linearize(load_config("rig"), 40_000.0)
    every = sla.eigvals(lin.state_matrix()[0])
    for md in eigen_modes(lin):
        guess = md.eigenvalue * complex(1.01, 0.005)
        want = every[np.argmin(np.abs(every - guess))]
        got = root_near(lin, guess)
        assert abs(got - want) <= 1e-9 * abs(want), (got, want)
        if md.body == "rotor":
            assert abs(got - md.eigenvalue) <= 1e-9 * abs(want)


def test_linearize___no_static_equilibrium___reported_with_a_status():
    # a heavy static side load closes the film: no equilibrium, a status not NaN rows
    from sim_bridge.linear import natural_frequencies

    p = apply_overrides(load_config("rig"), ["load.x_n=2000"])
    nf = natural_frequencies(p, [20_000.0])
    assert nf.speeds[0].status in ("contact", "no_equilibrium")
    assert nf.speeds[0].message
    imp = impedance(p, 20_000.0, [1.0])
    assert imp.status == nf.speeds[0].status
    r = unbalance_response(p, [20_000.0])
    assert r.status[0] == nf.speeds[0].status


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_flexible_shell___rotor_critical___a_little_below_the_transient_first_1x_peak(tmp_path):
    """The thesis's shell study: the rotor mode's 1X crossing lies a little below the first
    critical speed of the orbit simulation (a damped response peaks above the
    crossing). Transient: sweep 10–24 krpm / 1 krpm through postproc (summary.csv)."""
    from sim_bridge.linear import natural_frequencies

    p = load_config("flexible_shell_study")
    nf = natural_frequencies(p, np.arange(5_000.0, 30_001.0, 1_000.0))
    crit = [c.critical_speed_rpm for c in nf.critical_speeds if c.body == "rotor"]
    rows = _sweep_summary(p, [10_000.0 + 1000.0 * k for k in range(15)], tmp_path)
    s = np.array([r["speed_rpm"] for r in rows])
    peak = _peak(s, np.array([r["amp_1x_x_um"] for r in rows]))
    assert len(crit) == 1
    assert 0.6 * peak < crit[0] < peak


# --------------------------------------------------------------------------- shell 1X peak


def _shell_1x_m(run):
    """0-pk 1X amplitude of the shell's x̃ motion over a run's kept (whole) revolutions.

    A Hann-windowed DFT at exactly 1X: a super-synchronous whirl at 1.09–1.10X lies
    4.5–5 DFT bins away over 50 revolutions, where the window passes at most 0.4 % of
    it (≈ 1 % of the 1X at the study's whirl, 3× the 1X); a plain DFT of the same
    revolutions passes up to 7 % of it and scatters the 1X by up to 25 %.
    """
    x, t = np.asarray(run.shell_x_m), np.asarray(run.t_s)
    win = np.hanning(x.size)
    xm = x - np.sum(x * win) / win.sum()
    om = run.speed_rpm * math.pi / 30.0
    return abs(2.0 * np.sum(xm * win * np.exp(-1j * om * t)) / win.sum())


SHELL_STUDY = ["shell.mass_kg=0.3"]


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_flexible_shell_stable_shell_mode___transient_1x_peak___at_the_linear_response_peak():
    """m_BS = 0.3 kg with the viscous (reference) support model, whose shell modes stay
    stable to 98.9 krpm: the transient sweep's shell 1X peak (80–90 krpm / 2 krpm, 120
    revs, parabola) equals the linear unbalance response's shell peak (measured 84.50 vs
    84.45 krpm; test 1 %). The shell mode carrying that peak is heavily damped (ζ ≈ 0.5
    near 1X, amplification factor ≈ 1.9): its Campbell 1X crossing (damped Im s, the
    critical speed the CSV lists) lies above the peak, measured 89.0 krpm = +5.3 %; its
    undamped |s| never reaches 1X (|s|/ω ≥ 1.05)."""
    from sim_bridge.linear import natural_frequencies
    from sim_bridge.sweep import run_sweep

    p = apply_overrides(load_config("flexible_shell_study"),
                        SHELL_STUDY + ["shell.damping_model=reference"])
    speeds = np.array([80_000.0 + 2000.0 * k for k in range(6)])
    runs = run_sweep(p, list(speeds), revs=120, keep_revs=40, workers=2, progress=False)
    assert all(r.status == "ok" for r in runs)
    peak_tr = _peak(speeds, np.array([_shell_1x_m(r) for r in runs]))
    lin = unbalance_response(p, np.arange(78_000.0, 92_001.0, 250.0))
    peak_lin = _peak(lin.speeds_rpm, np.abs(lin.shell_x_m))
    assert peak_tr == pytest.approx(peak_lin, rel=0.01)
    nf = natural_frequencies(p, np.arange(50_000.0, 100_001.0, 2_000.0))
    assert nf.onset.onset_speed_rpm is None or nf.onset.onset_speed_rpm > speeds[-1]
    crit = [c.critical_speed_rpm for c in nf.critical_speeds if c.body == "shell"]
    nearest = min(crit, key=lambda c: abs(c - peak_tr))
    assert 1.03 * peak_tr < nearest < 1.08 * peak_tr


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_flexible_shell___shell_1x___linear_below_the_onset_shifted_by_the_whirl_above():
    """The study's case (m_BS = 0.3 kg, Maxwell support): below the linear onset (70.3
    krpm) the transient shell 1X equals the linear unbalance response (measured 0.0–0.4 %
    at 60 and 66 krpm; test 1 %). Above it the forward shell mode whirls at ~1.1X on a
    limit cycle (whirl 2.6 um, 3× the 1X; min film 1.3 um at 78 krpm) and the transient
    1X peak (200 revs, 50 kept; measured 78.6 krpm, 400 revs: 78.6) lies below the linear
    response peak (84.2 krpm), measured −6.7 %, and 12.6 % below the shell mode's nearer
    1X crossing (89.9 krpm): the 5 % criterion against a linear critical speed cannot
    hold here (test: 3–10 % below the linear peak)."""
    from sim_bridge.sweep import run_sweep

    p = apply_overrides(load_config("flexible_shell_study"), SHELL_STUDY)
    speeds = np.array([60_000.0, 66_000.0, 76_000.0, 78_000.0, 80_000.0, 82_000.0])
    runs = run_sweep(p, list(speeds), revs=200, keep_revs=50, workers=2, progress=False)
    assert all(r.status == "ok" for r in runs)
    amp = np.array([_shell_1x_m(r) for r in runs])
    lin = unbalance_response(p, speeds[:2])
    np.testing.assert_allclose(amp[:2], np.abs(lin.shell_x_m), rtol=0.01)
    peak_tr = _peak(speeds[2:], amp[2:])
    ub = unbalance_response(p, np.arange(78_000.0, 92_001.0, 250.0))
    peak_lin = _peak(ub.speeds_rpm, np.abs(ub.shell_x_m))
    assert 0.90 * peak_lin < peak_tr < 0.97 * peak_lin
