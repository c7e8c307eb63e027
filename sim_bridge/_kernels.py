"""Compiled kernels of the orbit simulator (numba, ``cache=True``).

Rules for this module
---------------------
- float64 / int64 arrays and scalars only; no Python objects, no allocation in the
  inner loops beyond small work arrays created once per call.
- Compile cost is paid once per machine (``cache=True`` writes to ``__pycache__``).
- Every kernel has a plain-numpy twin written independently of it: the film
  assembly's is the sparse assembly :func:`sim_bridge.film_sparse.assemble_sparse`
  (production code of its own, for the periodic journal and the linearisation), the
  others are in :mod:`sim_bridge._twins`, which no production module imports (an
  import-linter contract). The tests check that both give the same numbers, and
  ``benchmarks/bench_sim.py`` times both.

Discretisation (see docs/simulator.md)
--------------------------------------
Finite volumes on each half pad: nodes ``(i, j)``, ``i = 0..nt-1`` in θ from the
leading to the trailing edge, ``j = 0..nz-1`` in Z from the mid-plane (symmetry,
half control volume, no flux) to the axial end. ``P = 1`` on both θ edges and at
the axial end; the unknowns are the ``(nt-2)·(nz-1)`` other nodes, numbered
``k = (i-1)·(nz-1) + j``, which makes the Jacobian banded with half-width nz-1.

Mass balance of node k (area A_k), the compressible Reynolds equation in physical
time (σ ∂/∂τ = κ ∂/∂t with κ = 2Λ/ω = 12 μ R² / (pa C²)):

    κ A_k d(PH)_k/dt + Σ_faces Γ·(face length) = 0,
    Γ_θ = Λ (PH)_face − (PH³)_face ∂P/∂θ,   Γ_Z = −(PH³)_face ∂P/∂Z,

with arithmetic face averages of PH and PH³ (central, second order). The time
derivative is BDF2 (backward Euler on the first step): d(PH)/dt ≈ c_t (PH − hist).
Mass is conserved to round-off: every face flux leaves one volume and enters the
next (tested in tests/sim_bridge/test_film.py).

Coupling: per pad, Newton on ``G(P, H(s)) = 0`` with local pad coordinates
``s = (x_R − x_BS, y_R − y_BS, φ, δ)``; the pad's pressure correction is
eliminated (Schur complement ``ΔP = −X0 − X1 Δs``), which gives the film's
tangent stiffness on the mechanical unknowns, solved as one small dense system.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "assemble_pad",
    "band_solve",
    "dense_solve",
    "film_newton_update",
    "integrate",
    "static_equilibrium",
]

STATUS_OK = 0
STATUS_CONTACT = 1
STATUS_UNSTABLE = 2
STATUS_NEWTON = 3


@njit(cache=True, fastmath=True)
def assemble_pad(P, H, hist, ct, kt, lam, dth, dz, dH, A, G, band, jps, nc=4):
    """Residual G, banded Jacobian ∂G/∂P and ∂G/∂s of one half pad.

    Parameters
    ----------
    P, H, hist : (nt, nz) arrays
        Pressure / pa, film thickness / C, and the BDF history of PH.
    ct : float
        1/(γ dt) of the time discretisation (0 for the steady problem).
    kt, lam : float
        κ = 2Λ/ω (s) and the bearing number Λ.
    dth, dz : float
        Grid steps in θ (rad) and Z = z/R.
    dH : (nt, nz, 4) array
        ∂H/∂s for the pad coordinates s (1/m, 1/m, 1/rad, 1/m).
    A : (nt, nz) array
        Control-volume areas (trapezoid weights) in (θ, Z).
    G : (nu,) out, band : (nu, 2·bw+1) out, jps : (nu, 4) out
        bw = nz − 1; ``band[k, bw + (col − k)]`` holds ∂G_k/∂P_col.
    nc : int
        Columns of ``jps`` to compute (the first nc pad coordinates).
    """
    nt, nz = P.shape
    bw = nz - 1
    G[:] = 0.0
    band[:, :] = 0.0
    jps[:, :] = 0.0
    # time term of every unknown node
    for i in range(1, nt - 1):
        for j in range(nz - 1):
            k = (i - 1) * bw + j
            a = kt * A[i, j] * ct
            G[k] += a * (P[i, j] * H[i, j] - hist[i, j])
            band[k, bw] += a * H[i, j]
            ah = a * P[i, j]
            for c in range(nc):
                jps[k, c] += ah * dH[i, j, c]
    # theta faces between (i, j) and (i+1, j); face length = Z width of row j
    for j in range(nz - 1):
        lz = 0.5 * dz if j == 0 else dz
        for i in range(nt - 1):
            pa_, pb = P[i, j], P[i + 1, j]
            ha, hb = H[i, j], H[i + 1, j]
            ha3, hb3 = ha * ha * ha, hb * hb * hb
            dp = (pb - pa_) / dth
            d = 0.5 * (pa_ * ha3 + pb * hb3)
            flux = (lam * 0.5 * (pa_ * ha + pb * hb) - d * dp) * lz
            dfa = (lam * 0.5 * ha - 0.5 * ha3 * dp + d / dth) * lz
            dfb = (lam * 0.5 * hb - 0.5 * hb3 * dp - d / dth) * lz
            dfha = (lam * 0.5 * pa_ - 1.5 * pa_ * ha * ha * dp) * lz
            dfhb = (lam * 0.5 * pb - 1.5 * pb * hb * hb * dp) * lz
            ka = (i - 1) * bw + j  # row of node a (valid if 1 <= i)
            kb = i * bw + j  # row of node b = (i+1, j) (valid if i+1 <= nt-2)
            if i >= 1:
                G[ka] += flux
                band[ka, bw] += dfa
                if i + 1 <= nt - 2:
                    band[ka, bw + bw] += dfb
                for c in range(nc):
                    jps[ka, c] += dfha * dH[i, j, c] + dfhb * dH[i + 1, j, c]
            if i + 1 <= nt - 2:
                G[kb] -= flux
                band[kb, bw] -= dfb
                if i >= 1:
                    band[kb, 0] -= dfa
                for c in range(nc):
                    jps[kb, c] -= dfha * dH[i, j, c] + dfhb * dH[i + 1, j, c]
    # Z faces between (i, j) and (i, j+1); face length = dth (interior i only)
    for i in range(1, nt - 1):
        for j in range(nz - 1):
            pa_, pb = P[i, j], P[i, j + 1]
            ha, hb = H[i, j], H[i, j + 1]
            ha3, hb3 = ha * ha * ha, hb * hb * hb
            dp = (pb - pa_) / dz
            d = 0.5 * (pa_ * ha3 + pb * hb3)
            flux = -d * dp * dth
            dfa = (-0.5 * ha3 * dp + d / dz) * dth
            dfb = (-0.5 * hb3 * dp - d / dz) * dth
            dfha = (-1.5 * pa_ * ha * ha * dp) * dth
            dfhb = (-1.5 * pb * hb * hb * dp) * dth
            ka = (i - 1) * bw + j
            G[ka] += flux
            band[ka, bw] += dfa
            if j + 1 <= nz - 2:
                band[ka, bw + 1] += dfb
                kb = ka + 1
                G[kb] -= flux
                band[kb, bw] -= dfb
                band[kb, bw - 1] -= dfa
                for c in range(nc):
                    jps[kb, c] -= dfha * dH[i, j, c] + dfhb * dH[i, j + 1, c]
            for c in range(nc):
                jps[ka, c] += dfha * dH[i, j, c] + dfhb * dH[i, j + 1, c]


@njit(cache=True, fastmath=True)
def band_solve(band, rhs):
    """Solve ``A X = rhs`` in place (A banded, no pivoting); A is destroyed.

    ``band[k, bw + (col − k)]`` holds A[k, col]; rhs is (n, m) and becomes X.
    The film Jacobian is diagonally dominant enough (positive diffusion, time
    term) for elimination without pivoting; the twin uses LAPACK with pivoting.
    """
    n = band.shape[0]
    bw = (band.shape[1] - 1) // 2
    m = rhs.shape[1]
    for k in range(n):
        ip = 1.0 / band[k, bw]
        band[k, bw] = ip
        top = min(k + bw + 1, n)
        cnt = top - k - 1
        for r in range(k + 1, top):
            o = bw + k - r
            lr = band[r, o] * ip
            for c in range(1, cnt + 1):
                band[r, o + c] -= lr * band[k, bw + c]
            for q in range(m):
                rhs[r, q] -= lr * rhs[k, q]
    for k in range(n - 1, -1, -1):
        top = min(k + bw + 1, n)
        for c in range(1, top - k):
            a = band[k, bw + c]
            for q in range(m):
                rhs[k, q] -= a * rhs[k + c, q]
        ip = band[k, bw]
        for q in range(m):
            rhs[k, q] *= ip


@njit(cache=True)
def dense_solve(a, b):
    """Solve the small dense system ``a x = b`` (partial pivoting); a, b destroyed."""
    n = a.shape[0]
    for k in range(n):
        p = k
        for r in range(k + 1, n):
            if abs(a[r, k]) > abs(a[p, k]):
                p = r
        if p != k:
            for c in range(n):
                t = a[k, c]
                a[k, c] = a[p, c]
                a[p, c] = t
            t = b[k]
            b[k] = b[p]
            b[p] = t
        for r in range(k + 1, n):
            f = a[r, k] / a[k, k]
            if f != 0.0:
                for c in range(k, n):
                    a[r, c] -= f * a[k, c]
                b[r] -= f * b[k]
    for k in range(n - 1, -1, -1):
        s = b[k]
        for c in range(k + 1, n):
            s -= a[k, c] * b[c]
        b[k] = s / a[k, k]
    return b


@njit(cache=True)
def _film_h(Hb, dH, q, npad, H):
    """H of every pad node for the mechanical state q; returns min H."""
    nt, nz = Hb.shape[1], Hb.shape[2]
    hmin = 1e300
    for p in range(npad):
        s0 = q[0] - q[2]
        s1 = q[1] - q[3]
        s2 = q[4 + p]
        s3 = q[4 + npad + p]
        for i in range(nt):
            for j in range(nz):
                h = (Hb[p, i, j] + dH[p, i, j, 0] * s0 + dH[p, i, j, 1] * s1
                     + dH[p, i, j, 2] * s2 + dH[p, i, j, 3] * s3)
                H[p, i, j] = h
                if h < hmin:
                    hmin = h
    return hmin


@njit(cache=True, fastmath=True)
def film_newton_update(P, H, hist, ct, kt, lam, dth, dz, dH, A, Tm, mix, fs, qforce, kfilm,
                       ffilm, x0, x1):
    """Assemble and factor every pad; film forces and tangent stiffness.

    Fills ``qforce`` (nq) with the film's generalised forces at (P, H),
    ``kfilm`` (nq, nq) with Σ Tᵀ (B X1) T and ``ffilm`` (nq) with −Σ Tᵀ B X0, and
    stores X0 (npad, nu), X1 (npad, nu, 4) for the pressure update
    ``ΔP_p = −X0_p − X1_p (T_p Δq)``. ``mix[p]`` (2, 2) gives ∂H/∂φ and ∂H/∂δ as
    combinations of ∂H/∂s0 and ∂H/∂s1 (exact for rigid pads, see dynamics.py).
    """
    npad, nt, nz = P.shape
    bw = nz - 1
    nu = (nt - 2) * bw
    nq = qforce.shape[0]
    G = np.empty(nu)
    band = np.empty((nu, 2 * bw + 1))
    jps = np.empty((nu, 4))
    rhs = np.empty((nu, 3))
    xs = np.empty(4)
    qforce[:] = 0.0
    kfilm[:, :] = 0.0
    ffilm[:] = 0.0
    qloc = np.empty(4)
    kloc = np.empty((4, 4))
    floc = np.empty(4)
    tix = np.zeros((4, 2), dtype=np.int64)
    tsg = np.zeros((4, 2))
    tn = np.zeros(4, dtype=np.int64)
    for p in range(npad):
        assemble_pad(P[p], H[p], hist[p], ct, kt, lam, dth, dz, dH[p], A, G, band, jps, 2)
        # rigid pad motion is relative rotor motion: ∂H/∂φ and ∂H/∂δ are fixed
        # combinations (mix) of ∂H/∂x and ∂H/∂y, so two solves give all of X1
        for k in range(nu):
            rhs[k, 0] = G[k]
            rhs[k, 1] = jps[k, 0]
            rhs[k, 2] = jps[k, 1]
        band_solve(band, rhs)
        qloc[:] = 0.0
        kloc[:, :] = 0.0
        floc[:] = 0.0
        for i in range(1, nt - 1):
            for j in range(bw):
                k = (i - 1) * bw + j
                x0[p, k] = rhs[k, 0]
                xs[0] = rhs[k, 1]
                xs[1] = rhs[k, 2]
                xs[2] = mix[p, 0, 0] * xs[0] + mix[p, 0, 1] * xs[1]
                xs[3] = mix[p, 1, 0] * xs[0] + mix[p, 1, 1] * xs[1]
                w = fs * A[i, j]
                for a in range(2):  # rows 2, 3 follow from rows 0, 1 through mix
                    ba = w * dH[p, i, j, a]
                    qloc[a] += ba * (P[p, i, j] - 1.0)
                    floc[a] -= ba * rhs[k, 0]
                    kloc[a, 0] += ba * xs[0]
                    kloc[a, 1] += ba * xs[1]
                for c in range(4):
                    x1[p, k, c] = xs[c]
        for a in range(2):
            kloc[a, 2] = mix[p, 0, 0] * kloc[a, 0] + mix[p, 0, 1] * kloc[a, 1]
            kloc[a, 3] = mix[p, 1, 0] * kloc[a, 0] + mix[p, 1, 1] * kloc[a, 1]
        for b in range(2):
            qloc[2 + b] = mix[p, b, 0] * qloc[0] + mix[p, b, 1] * qloc[1]
            floc[2 + b] = mix[p, b, 0] * floc[0] + mix[p, b, 1] * floc[1]
            for c in range(4):
                kloc[2 + b, c] = mix[p, b, 0] * kloc[0, c] + mix[p, b, 1] * kloc[1, c]
        # map local pad coordinates to the global mechanical unknowns through the
        # (at most two) nonzeros of each row of T_p
        for a in range(4):
            na = 0
            for r in range(nq):
                if Tm[p, a, r] != 0.0:
                    tix[a, na] = r
                    tsg[a, na] = Tm[p, a, r]
                    na += 1
            tn[a] = na
        for a in range(4):
            for u in range(tn[a]):
                r = tix[a, u]
                t = tsg[a, u]
                qforce[r] += t * qloc[a]
                ffilm[r] += t * floc[a]
                for c in range(4):
                    tk = t * kloc[a, c]
                    for w in range(tn[c]):
                        kfilm[r, tix[c, w]] += tk * tsg[c, w]


@njit(cache=True)
def _shear(H, shr, shx, shy, cs, npad, qforce):
    """Couette shear on pad translation (lagged): adds to δ_p and the shell."""
    nt, nz = H.shape[1], H.shape[2]
    for p in range(npad):
        fr = 0.0
        fx = 0.0
        fy = 0.0
        for i in range(nt):
            for j in range(nz):
                ih = 1.0 / H[p, i, j]
                fr += shr[p, i, j] * ih
                fx += shx[p, i, j] * ih
                fy += shy[p, i, j] * ih
        qforce[4 + npad + p] += cs * fr
        qforce[2] += cs * fx
        qforce[3] += cs * fy


@njit(cache=True)
def _pressure_update(P, x0, x1, Tm, dq, alpha, dP):
    """P += α ΔP with ΔP_p = −X0 − X1 (T_p Δq); returns max |ΔP| and min P."""
    npad, nt, nz = P.shape
    bw = nz - 1
    nq = dq.shape[0]
    ds = np.empty(4)
    dmax = 0.0
    pmin = 1e300
    for p in range(npad):
        for a in range(4):
            s = 0.0
            for r in range(nq):
                s += Tm[p, a, r] * dq[r]
            ds[a] = s
        for i in range(1, nt - 1):
            for j in range(bw):
                k = (i - 1) * bw + j
                d = -x0[p, k]
                for a in range(4):
                    d -= x1[p, k, a] * ds[a]
                d *= alpha
                dP[p, i, j] = d
                if abs(d) > dmax:
                    dmax = abs(d)
    for p in range(npad):
        for i in range(1, nt - 1):
            for j in range(bw):
                P[p, i, j] += dP[p, i, j]
                if P[p, i, j] < pmin:
                    pmin = P[p, i, j]
    return dmax, pmin


@njit(cache=True)
def static_equilibrium(Hb, dH, A, shr, shx, shy, P, q, K, act, Fc, Tm, mix, kt, lam, dth, dz,
                       fs, cs, clearance, qscale, tol, maxit, mu0):
    """Steady film + static balance ``K q = Q_film + F`` (in place).

    Pseudo-transient continuation: ``(J + μ·diag|J|) Δq = −R`` with μ starting at
    ``mu0`` and halved while the scaled residual falls, so the iteration follows the
    damped motion toward a *stable* equilibrium (plain Newton can land on the
    unstable pad-tilt root) and ends as pure Newton. Steps are limited to 0.1 C
    (``qscale``: length per unit coordinate, 1 for translations, R for tilts) and
    halved while they would close the film or make P ≤ 0.

    Returns (status, iterations, min H).
    """
    npad, nt, nz = P.shape
    nq = q.shape[0]
    nu = (nt - 2) * (nz - 1)
    H = np.empty_like(P)
    hist = np.zeros_like(P)
    x0 = np.empty((npad, nu))
    x1 = np.empty((npad, nu, 4))
    qforce = np.empty(nq)
    kfilm = np.empty((nq, nq))
    ffilm = np.empty(nq)
    J = np.empty((nq, nq))
    rhs = np.empty(nq)
    dP = np.zeros_like(P)
    Psave = np.empty_like(P)
    qsave = np.empty(nq)
    mu = mu0
    rprev = 1e300
    hmin = _film_h(Hb, dH, q, npad, H)
    for it in range(maxit):
        film_newton_update(P, H, hist, 0.0, kt, lam, dth, dz, dH, A, Tm, mix, fs, qforce, kfilm,
                           ffilm, x0, x1)
        if cs != 0.0:
            _shear(H, shr, shx, shy, cs, npad, qforce)
        rnorm = 0.0
        for r in range(nq):
            res = -qforce[r] - Fc[r]
            for c in range(nq):
                res += K[r, c] * q[c]
                J[r, c] = K[r, c] + kfilm[r, c]
            rhs[r] = -res + ffilm[r]
            if act[r] != 0.0 and J[r, r] != 0.0:
                e = abs(res / J[r, r]) * qscale[r] / clearance
                if e > rnorm:
                    rnorm = e
        if rnorm < rprev:
            mu = 0.0 if mu < 1e-6 else 0.5 * mu
        else:
            mu = min(3.0 * mu, 1e6) if mu > 0.0 else 1e-3
        rprev = rnorm
        for r in range(nq):
            J[r, r] += mu * abs(J[r, r])
            if act[r] == 0.0:
                for c in range(nq):
                    J[r, c] = 0.0
                    J[c, r] = 0.0
                J[r, r] = 1.0
                rhs[r] = 0.0
        dq = dense_solve(J, rhs)
        step = 0.0
        for r in range(nq):
            if abs(dq[r]) * qscale[r] > step:
                step = abs(dq[r]) * qscale[r]
        alpha = 1.0
        if step > 0.1 * clearance:
            alpha = 0.1 * clearance / step
        Psave[:, :, :] = P
        qsave[:] = q
        for _ls in range(30):
            for r in range(nq):
                q[r] = qsave[r] + alpha * dq[r]
            P[:, :, :] = Psave
            dmax, pmin = _pressure_update(P, x0, x1, Tm, dq, alpha, dP)
            hmin = _film_h(Hb, dH, q, npad, H)
            if hmin > 0.01 and pmin > 0.02:
                break
            alpha *= 0.5
        err = dmax
        for r in range(nq):
            e = abs(alpha * dq[r]) * qscale[r] / clearance
            if e > err:
                err = e
        if not np.isfinite(err):
            return STATUS_NEWTON, it + 1, hmin
        if err < tol and alpha == 1.0 and mu < 1.0:
            return STATUS_OK, it + 1, hmin
    return STATUS_NEWTON, maxit, hmin


@njit(cache=True)
def integrate(Hb, dH, A, shr, shx, shy, P, q, v, M, Cm, K, act, Fc, Tm, mix, imb, omega, angle0, dt,
              nsteps, keep_from, kt, lam, dth, dz, fs, cs, clearance, qscale, tol, maxit,
              out_q, out_hmin, spr, out_rmax):
    """Advance rotor, pads, shell and films by ``nsteps`` implicit BDF2 steps (in place).

    The mechanical system ``M q̈ + Cm q̇ + K q = Q_film(P, q) + Fc + F_imb(t)`` and
    every pad film are solved together by Newton at each step (the first step is
    backward Euler). ``F_imb = imb·ω²·(cos(α0 + ωt), sin(α0 + ωt))`` on the rotor, t from
    the start of this call (α0 = ``angle0`` carries the imbalance angle across calls). Steps from
    ``keep_from`` on are stored in ``out_q`` (rows) and ``out_hmin`` (min H);
    ``out_rmax[n // spr]`` gets the largest rotor excursion from its starting
    position during every block of ``spr`` steps (one revolution), for the
    growth diagnosis.

    Newton per step starts from a quadratic extrapolation of the last three steps and
    stops when the update is below ``tol``, or after ``maxit`` iterations if the
    last update was below 1e-2 (then the remaining error is ~1e-4 of the update by
    quadratic convergence: ``maxit = 1`` is the linearly implicit BDF2 scheme);
    otherwise it continues for up to 10 more iterations before giving up.

    Returns
    -------
    status, steps_done, newton_iterations_total, hmin_all
        status: 0 ok, 1 contact (H ≤ 0), 3 Newton failure.
    """
    npad, nt, nz = P.shape
    nq = q.shape[0]
    nu = (nt - 2) * (nz - 1)
    H = np.empty_like(P)
    hist = np.empty_like(P)
    PH = np.empty_like(P)
    PH_prev = np.empty_like(P)
    P_prev = P.copy()
    P_prev2 = P.copy()
    q_prev = q.copy()
    q_prev2 = q.copy()
    v_prev = v.copy()
    x0 = np.empty((npad, nu))
    x1 = np.empty((npad, nu, 4))
    qforce = np.empty(nq)
    kfilm = np.empty((nq, nq))
    ffilm = np.empty(nq)
    J = np.empty((nq, nq))
    rhs = np.empty(nq)
    dP = np.zeros_like(P)
    hq = np.empty(nq)
    hv = np.empty(nq)
    vn = np.empty(nq)
    an = np.empty(nq)
    qn = np.empty(nq)
    Pn = np.empty_like(P)
    hmin = _film_h(Hb, dH, q, npad, H)
    for p in range(npad):
        for i in range(nt):
            for j in range(nz):
                PH[p, i, j] = P[p, i, j] * H[p, i, j]
    PH_prev[:, :, :] = PH
    hmin_all = hmin
    total_it = 0
    x_start = q[0]
    y_start = q[1]
    nrev_out = out_rmax.shape[0]
    for n in range(nsteps):
        t = (n + 1) * dt
        if n == 0:
            g = 1.0
            for r in range(nq):
                hq[r] = q[r]
                hv[r] = v[r]
                qn[r] = q[r]
            hist[:, :, :] = PH
            Pn[:, :, :] = P
        else:
            g = 2.0 / 3.0
            # predictor: quadratic extrapolation (linear on the second step)
            c0, c1, c2 = (3.0, -3.0, 1.0) if n >= 2 else (2.0, -1.0, 0.0)
            for r in range(nq):
                hq[r] = (4.0 * q[r] - q_prev[r]) / 3.0
                hv[r] = (4.0 * v[r] - v_prev[r]) / 3.0
                qn[r] = c0 * q[r] + c1 * q_prev[r] + c2 * q_prev2[r]
            for p in range(npad):
                for i in range(nt):
                    for j in range(nz):
                        hist[p, i, j] = (4.0 * PH[p, i, j] - PH_prev[p, i, j]) / 3.0
                        Pn[p, i, j] = (c0 * P[p, i, j] + c1 * P_prev[p, i, j]
                                       + c2 * P_prev2[p, i, j])
        gdt = g * dt
        ct = 1.0 / gdt
        fx = imb * omega * omega * np.cos(angle0 + omega * t)
        fy = imb * omega * omega * np.sin(angle0 + omega * t)
        converged = False
        contact = False
        for it in range(maxit + 10):
            hmin = _film_h(Hb, dH, qn, npad, H)
            if hmin <= 0.0:
                contact = True
                break
            film_newton_update(Pn, H, hist, ct, kt, lam, dth, dz, dH, A, Tm, mix, fs, qforce, kfilm,
                               ffilm, x0, x1)
            if cs != 0.0:
                _shear(H, shr, shx, shy, cs, npad, qforce)
            for r in range(nq):
                vn[r] = (qn[r] - hq[r]) * ct
            for r in range(nq):
                an[r] = (vn[r] - hv[r]) * ct
            for r in range(nq):
                res = -qforce[r] - Fc[r]
                if r == 0:
                    res -= fx
                elif r == 1:
                    res -= fy
                for c in range(nq):
                    res += M[r, c] * an[c] + Cm[r, c] * vn[c] + K[r, c] * qn[c]
                    J[r, c] = M[r, c] * ct * ct + Cm[r, c] * ct + K[r, c] + kfilm[r, c]
                rhs[r] = -res + ffilm[r]
            for r in range(nq):
                if act[r] == 0.0:
                    for c in range(nq):
                        J[r, c] = 0.0
                        J[c, r] = 0.0
                    J[r, r] = 1.0
                    rhs[r] = 0.0
            dq = dense_solve(J, rhs)
            dmax, pmin = _pressure_update(Pn, x0, x1, Tm, dq, 1.0, dP)
            err = dmax
            for r in range(nq):
                qn[r] += dq[r]
                e = abs(dq[r]) * qscale[r] / clearance
                if e > err:
                    err = e
            total_it += 1
            if not np.isfinite(err):
                break
            if err < tol or (it + 1 >= maxit and err < 1e-2):
                converged = True
                break
        if not contact:
            hmin = _film_h(Hb, dH, qn, npad, H)
            if hmin <= 0.0:
                contact = True
        if contact:
            return STATUS_CONTACT, n, total_it, min(hmin_all, hmin)
        if not converged:
            return STATUS_NEWTON, n, total_it, hmin_all
        if hmin < hmin_all:
            hmin_all = hmin
        # shift the histories
        for r in range(nq):
            q_prev2[r] = q_prev[r]
            q_prev[r] = q[r]
            v_prev[r] = v[r]
            q[r] = qn[r]
            v[r] = (qn[r] - hq[r]) * ct
        for p in range(npad):
            for i in range(nt):
                for j in range(nz):
                    P_prev2[p, i, j] = P_prev[p, i, j]
                    P_prev[p, i, j] = P[p, i, j]
                    P[p, i, j] = Pn[p, i, j]
                    PH_prev[p, i, j] = PH[p, i, j]
                    PH[p, i, j] = Pn[p, i, j] * H[p, i, j]
        rev = n // spr
        if rev < nrev_out:
            rad = np.sqrt((q[0] - x_start) ** 2 + (q[1] - y_start) ** 2)
            if rad > out_rmax[rev]:
                out_rmax[rev] = rad
        m = n - keep_from
        if m >= 0:
            for r in range(nq):
                out_q[m, r] = q[r]
            out_hmin[m] = hmin
    return STATUS_OK, nsteps, total_it, hmin_all
