"""Film solver: kernel vs twin, mass conservation, slider vs shooting, plain journal.

References
----------
- First-order perturbation solution of the finite gas journal (small ε, any Λ):
  P = 1 + ε Re[f(Z) e^{iθ}], f'' − (1 + iΛ) f = −iΛ, f(±L/D) = 0 — the classic
  small-eccentricity solution of Ausman (1957) as presented in Gross, *Gas Film
  Lubrication* (Wiley 1962), ch. 5; derived again here, closed form below.
- Long-bearing (full Sommerfeld) incompressible load W/(pa L D) = π Λ ε /
  ((2 + ε²) √(1 − ε²)).
"""

import cmath
import math

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from sim_bridge import _kernels as kn
from sim_bridge.dynamics import build_model
from sim_bridge.film_sparse import assemble_sparse
from sim_bridge.journal import parse_grid, plain_journal, slider_pressure
from sim_bridge.params import load_config


@pytest.fixture(scope="module")
def pad_case():
    m = build_model(load_config("rig"), 60_000.0)
    rng = np.random.default_rng(7)
    nt, nz = m.Hb.shape[1:]
    P = 1.0 + 0.3 * rng.random((nt, nz))
    P[[0, -1], :] = 1.0
    P[:, -1] = 1.0
    H = m.Hb[0] * (1.0 + 0.2 * rng.random((nt, nz)))
    hist = P * H * (1.0 + 0.05 * rng.standard_normal((nt, nz)))
    return m, P, H, hist


def _kernel_assembly(m, P, H, hist, ct):
    nt, nz = P.shape
    nu, bw = (nt - 2) * (nz - 1), nz - 1
    G, band, jps = np.empty(nu), np.empty((nu, 2 * bw + 1)), np.empty((nu, 4))
    kn.assemble_pad(P, H, hist, ct, m.kt, m.lam, m.dth, m.dz, m.dH[0], m.A, G, band, jps)
    dense = np.zeros((nu, nu))
    for k in range(nu):
        for c in range(max(0, k - bw), min(nu, k + bw + 1)):
            dense[k, c] = band[k, bw + c - k]
    return G, dense, jps, band


def test_assemble_pad___kernel_vs_numpy_twin___equal_to_roundoff(pad_case):
    m, P, H, hist = pad_case
    G, J, jps, _ = _kernel_assembly(m, P, H, hist, 2.0e4)
    G2, J2, JH2, _mask = assemble_sparse(P, H, hist, 2.0e4, m.kt, m.lam, m.dth, m.dz, m.A)
    scale = np.abs(G2).max()
    assert np.abs(G - G2).max() < 1e-13 * scale
    assert np.abs(J - J2.toarray()).max() < 1e-13 * np.abs(J).max()
    jps2 = JH2 @ m.dH[0].reshape(-1, 4)
    assert np.abs(jps - jps2).max() < 1e-12 * np.abs(jps2).max()


def test_assemble_pad___jacobian___matches_finite_differences(pad_case):
    m, P, H, hist = pad_case
    G, J, jps, _ = _kernel_assembly(m, P, H, hist, 2.0e4)
    k = 40  # an interior unknown: node (i, j) = (1 + 40 // 7, 40 % 7)
    i, j = 1 + k // (P.shape[1] - 1), k % (P.shape[1] - 1)
    Pp = P.copy()
    Pp[i, j] += 1e-7
    Gp = _kernel_assembly(m, Pp, H, hist, 2.0e4)[0]
    np.testing.assert_allclose((Gp - G) / 1e-7, J[:, k], rtol=1e-5, atol=1e-7 * np.abs(J).max())


def test_band_solve___random_diagonally_dominant_band___matches_lapack():
    rng = np.random.default_rng(3)
    n, bw = 77, 7
    band = rng.standard_normal((n, 2 * bw + 1))
    band[:, bw] += 12.0
    dense = np.zeros((n, n))
    for k in range(n):
        for c in range(max(0, k - bw), min(n, k + bw + 1)):
            dense[k, c] = band[k, bw + c - k]
    rhs = rng.standard_normal((n, 5))
    x = rhs.copy()
    kn.band_solve(band.copy(), x)
    np.testing.assert_allclose(x, np.linalg.solve(dense, rhs), rtol=1e-10, atol=1e-12)


def test_film_residual___sum_over_volumes___equals_time_term_plus_boundary_outflow(pad_case):
    """Discrete mass conservation: interior face fluxes cancel exactly (telescoping)."""
    m, P, H, hist = pad_case
    ct = 2.0e4
    G = _kernel_assembly(m, P, H, hist, ct)[0]
    nt, nz = P.shape
    unk = np.zeros((nt, nz), dtype=bool)
    unk[1:-1, :-1] = True
    storage = np.sum((m.kt * m.A * ct * (P * H - hist))[unk])

    def face(pa, pb, ha, hb, step, lam):
        return lam * 0.5 * (pa * ha + pb * hb) - 0.5 * (pa * ha**3 + pb * hb**3) * (pb - pa) / step

    lz = np.where(np.arange(nz - 1) == 0, 0.5 * m.dz, m.dz)
    # out through the leading edge face (between i=0 and i=1) is -flux, trailing +flux
    lead = face(P[0, :-1], P[1, :-1], H[0, :-1], H[1, :-1], m.dth, m.lam) * lz
    trail = face(P[-2, :-1], P[-1, :-1], H[-2, :-1], H[-1, :-1], m.dth, m.lam) * lz
    end = face(P[1:-1, -2], P[1:-1, -1], H[1:-1, -2], H[1:-1, -1], m.dz, 0.0) * m.dth
    outflow = -lead.sum() + trail.sum() + end.sum()
    assert G.sum() == pytest.approx(storage + outflow, rel=1e-12, abs=1e-13)


def test_slider_pressure___infinitely_long_inclined_slider___matches_shooting_ode():
    """1-D steady compressible Reynolds P H³ P' = Λ (P H − K), P(0) = P(β) = 1,
    solved by shooting on K (RK45 at rtol 1e-10) against the finite-volume solver."""
    lam, span = 6.0, 1.0

    def film(th):
        return 2.0 - th / span  # H from 2 (inlet) to 1 (outlet)

    def shoot(kk):
        sol = solve_ivp(lambda th, p: lam * (p * film(th) - kk) / (p * film(th) ** 3),
                        (0.0, span), [1.0], rtol=1e-10, atol=1e-12, dense_output=True)
        return sol

    kk = brentq(lambda k: shoot(k).y[0, -1] - 1.0, 1.0, 2.0, xtol=1e-14)
    theta, P = slider_pressure(film, lam, span, n_theta=201)
    ref = shoot(kk).sol(theta)[0]
    assert ref.max() > 1.2  # a real load-carrying film (peak P ≈ 1.24)
    # second-order scheme on 200 intervals: error ~ (Δθ)^2 P'' ~ 1e-4
    assert np.abs(P - ref).max() < 5e-4


def _perturbation(lam, eps, l_over_d):
    ze = l_over_d
    k = cmath.sqrt(1.0 + 1j * lam)
    fbar = 1j * lam / (1.0 + 1j * lam) * (ze - cmath.tanh(k * ze) / k)
    return 2.0 * math.pi * eps * abs(fbar) / (4.0 * l_over_d), math.degrees(cmath.phase(fbar))


@pytest.mark.parametrize("lam", [0.1, 1.0, 5.0, 20.0])
def test_plain_journal___ld1_small_eccentricity___matches_first_order_perturbation(lam):
    """L/D = 1, ε = 0.01 (first-order solution exact to O(ε²) ~ 1e-4 relative).
    The 72 × 12 grid's own error was measured at ~0.4 % in load; allow 1 %, 0.5°."""
    r = plain_journal(lam, 0.01, 1.0)
    load, att = _perturbation(lam, 0.01, 1.0)
    assert r.load == pytest.approx(load, rel=0.01)
    assert r.attitude_deg == pytest.approx(att, abs=0.5)


def _incompressible_ld(eps, l_over_d, nt=72, nz=12):
    """Independent incompressible solve: ∂θ(H³∂θp) + ∂Z(H³∂Zp) = ∂θH, p = 0 at the
    ends, with H³ evaluated exactly at the faces (not averaged as in the solver)."""
    th = 2 * np.pi * np.arange(nt) / nt
    dth, dz = 2 * np.pi / nt, l_over_d / (nz - 1)
    hf3 = (1 - eps * np.cos(th + 0.5 * dth)) ** 3  # face i+1/2
    n = nt * (nz - 1)
    idx = np.arange(n).reshape(nt, nz - 1)
    A = sp.lil_matrix((n, n))
    b = np.zeros(n)
    h3 = (1 - eps * np.cos(th)) ** 3
    for i in range(nt):
        for j in range(nz - 1):
            w = 0.5 * dz if j == 0 else dz
            r = idx[i, j]
            for ii, hf in (((i + 1) % nt, hf3[i]), ((i - 1) % nt, hf3[i - 1])):
                A[r, r] -= hf * w / dth
                A[r, idx[ii, j]] += hf * w / dth
            A[r, r] -= h3[i] * dth / dz  # towards j+1 (p = 0 at the end row)
            if j + 1 < nz - 1:
                A[r, idx[i, j + 1]] += h3[i] * dth / dz
            if j > 0:
                A[r, r] -= h3[i] * dth / dz
                A[r, idx[i, j - 1]] += h3[i] * dth / dz
            # ∂θH integrated over the volume: H(i+1/2) - H(i-1/2), H = 1 - ε cos θ
            b[r] = -eps * (np.cos(th[i] + 0.5 * dth) - np.cos(th[i] - 0.5 * dth)) * w
    p = spla.spsolve(A.tocsr(), b).reshape(nt, nz - 1)
    full = np.zeros((nt, nz))
    full[:, :-1] = p
    return full


def test_plain_journal___small_bearing_number___p_tends_to_1_plus_lambda_pbar():
    """Λ → 0: P = 1 + Λ p̄ + O(Λ²), p̄ from the incompressible Reynolds equation
    (our own independent solve above, L/D = 1, ε = 0.6)."""
    lam, eps = 1e-3, 0.6
    r = plain_journal(lam, eps, 1.0)
    pbar = _incompressible_ld(eps, 1.0)
    lin = (r.pressure - 1.0) / lam
    # O(Λ) nonlinearity ~ 1e-3 and the two discretisations differ by O(Δθ²) ~ 0.3 %
    assert np.abs(lin - pbar).max() < 0.01 * np.abs(pbar).max()


def test_plain_journal___long_bearing_small_lambda___extrapolates_to_sommerfeld():
    """Full Sommerfeld long bearing; end leakage falls as D/L, so Richardson-
    extrapolate L/D = 50 and 100 to L/D → ∞."""
    lam, eps = 1e-3, 0.3
    w50 = plain_journal(lam, eps, 50.0, n_z=40).load
    w100 = plain_journal(lam, eps, 100.0, n_z=60).load
    w_inf = 2.0 * w100 - w50
    exact = math.pi * lam * eps / ((2.0 + eps**2) * math.sqrt(1.0 - eps**2))
    assert w_inf == pytest.approx(exact, rel=0.01)


def test_plain_journal___large_bearing_number___ph_tends_to_constant():
    """Λ → ∞: PH → const away from the ends; the mid-plane PH spread shrinks with
    Λ; at ε = 0.01 the load at Λ = 1000 matches the first-order solution (which
    tends to π ε / 2 as Λ → ∞). The axial end layer is thin (~ Λ^-1/2), hence
    n_z = 48; measured error 0.13 %, allow 1 %."""
    spreads = []
    for lam in (10.0, 100.0, 1000.0):
        r = plain_journal(lam, 0.5, 1.0, n_theta=144, n_z=12)
        ph = r.pressure[:, 0] * (1.0 - 0.5 * np.cos(r.theta))
        spreads.append((ph.max() - ph.min()) / ph.mean())
    assert spreads[0] > spreads[1] > spreads[2]
    assert spreads[2] < 0.02
    small = plain_journal(1000.0, 0.01, 1.0, n_theta=144, n_z=48)
    load, att = _perturbation(1000.0, 0.01, 1.0)
    assert small.load == pytest.approx(load, rel=0.01)
    assert load == pytest.approx(math.pi * 0.01 / 2.0, rel=0.03)
    assert small.attitude_deg == pytest.approx(att, abs=0.5)


def test_plain_journal___bad_arguments___clear_errors():
    with pytest.raises(ValueError, match="eccentricity must be in"):
        plain_journal(1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="bearing_number"):
        plain_journal(-1.0, 0.5, 1.0)
    with pytest.raises(ValueError, match="--grid must look like NxM"):
        parse_grid("13-8")
    assert parse_grid("36x9") == (36, 9)
