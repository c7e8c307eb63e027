"""Plain numpy twins of the compiled kernels in :mod:`sim_bridge._kernels`.

Written independently of the kernels (vectorised over faces, sparse/dense
LAPACK solves with pivoting) so that the tests comparing the two check the
discretisation as well as the compilation; ``benchmarks/bench_sim.py`` times
both in the same run. :func:`assemble_np` also handles a periodic θ direction,
which is how the plain 360° journal (:mod:`sim_bridge.journal`) uses the same
finite-volume scheme.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from sim_bridge.dynamics import Model

__all__ = ["assemble_np", "film_h_np", "integrate_np", "unknown_mask"]


def unknown_mask(nt: int, nz: int, *, periodic: bool = False) -> np.ndarray:
    """Boolean (nt, nz) mask of the nodes whose pressure is unknown."""
    m = np.zeros((nt, nz), dtype=bool)
    m[:, :-1] = True
    if not periodic:
        m[[0, -1], :] = False
    return m


def _face_terms(pa, pb, ha, hb, step, lam, length):
    """Flux through a face between nodes a and b and its derivatives."""
    dp = (pb - pa) / step
    d = 0.5 * (pa * ha**3 + pb * hb**3)
    flux = (lam * 0.5 * (pa * ha + pb * hb) - d * dp) * length
    dfa = (lam * 0.5 * ha - 0.5 * ha**3 * dp + d / step) * length
    dfb = (lam * 0.5 * hb - 0.5 * hb**3 * dp - d / step) * length
    dfha = (lam * 0.5 * pa - 1.5 * pa * ha**2 * dp) * length
    dfhb = (lam * 0.5 * pb - 1.5 * pb * hb**2 * dp) * length
    return flux, dfa, dfb, dfha, dfhb


def assemble_np(P, H, hist, ct, kt, lam, dth, dz, A, *, periodic=False):
    """Residual and Jacobians of the finite-volume Reynolds equation on one grid.

    Returns
    -------
    G : (nu,) residual of the unknown nodes (θ-major order, as the kernel)
    J : (nu, nu) sparse ∂G/∂P over the unknowns
    JH : (nu, nt·nz) sparse ∂G/∂H over all nodes
    mask : (nt, nz) unknown nodes
    """
    nt, nz = P.shape
    n = nt * nz
    idx = np.arange(n).reshape(nt, nz)
    mask = unknown_mask(nt, nz, periodic=periodic)
    Gf = np.zeros(n)
    rows, cols, vals, hrows, hcols, hvals = [], [], [], [], [], []
    # time term
    a = (kt * A * ct).ravel()
    Gf += a * (P * H - hist).ravel()
    rows.append(idx.ravel())
    cols.append(idx.ravel())
    vals.append(a * H.ravel())
    hrows.append(idx.ravel())
    hcols.append(idx.ravel())
    hvals.append(a * P.ravel())
    # θ faces (rows j < nz-1 only: the axial-end row has no equations)
    ia = np.arange(nt - 1) if not periodic else np.arange(nt)
    ib = (ia + 1) % nt
    jj = np.arange(nz - 1)
    lz = np.where(jj == 0, 0.5 * dz, dz)
    A_, B_ = idx[np.ix_(ia, jj)], idx[np.ix_(ib, jj)]
    terms = _face_terms(P.ravel()[A_], P.ravel()[B_], H.ravel()[A_], H.ravel()[B_], dth, lam,
                        lz[None, :])
    faces = [(A_, B_, terms)]
    # Z faces (all i; rows of Dirichlet nodes are dropped below)
    A_, B_ = idx[:, :-1], idx[:, 1:]
    terms = _face_terms(P.ravel()[A_], P.ravel()[B_], H.ravel()[A_], H.ravel()[B_], dz, 0.0,
                        dth)
    faces.append((A_, B_, terms))
    for fa, fb, (flux, dfa, dfb, dfha, dfhb) in faces:
        fa, fb = fa.ravel(), fb.ravel()
        np.add.at(Gf, fa, flux.ravel())
        np.add.at(Gf, fb, -flux.ravel())
        for r, sgn in ((fa, 1.0), (fb, -1.0)):
            rows += [r, r]
            cols += [fa, fb]
            vals += [sgn * dfa.ravel(), sgn * dfb.ravel()]
            hrows += [r, r]
            hcols += [fa, fb]
            hvals += [sgn * dfha.ravel(), sgn * dfhb.ravel()]
    rows_, cols_, vals_ = np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
    Jf = sp.csr_matrix((vals_, (rows_, cols_)), shape=(n, n))
    JHf = sp.csr_matrix((np.concatenate(hvals), (np.concatenate(hrows), np.concatenate(hcols))),
                        shape=(n, n))
    u = mask.ravel()
    return Gf[u], Jf[u][:, u], JHf[u], mask


def film_h_np(model: Model, q: np.ndarray) -> np.ndarray:
    """H of every pad node (npad, nt, nz) for the mechanical state q."""
    s = np.einsum("par,r->pa", model.Tm, q)
    return model.Hb + np.einsum("pija,pa->pij", model.dH, s)


def _film_update_np(model: Model, P, H, hist, ct):
    nq = model.nq
    qforce = np.zeros(nq)
    kfilm = np.zeros((nq, nq))
    ffilm = np.zeros(nq)
    x0s, x1s = [], []
    for p in range(model.npad):
        G, J, JH, mask = assemble_np(P[p], H[p], hist[p], ct, model.kt, model.lam, model.dth,
                                     model.dz, model.A)
        jps = JH @ model.dH[p].reshape(-1, 4)
        X = np.linalg.solve(J.toarray(), np.column_stack([G, jps]))
        x0, x1 = X[:, 0], X[:, 1:]
        B = model.fs * (model.A[mask][:, None] * model.dH[p][mask]).T  # (4, nu)
        qloc = B @ (P[p][mask] - 1.0)
        T = model.Tm[p]
        qforce += T.T @ qloc
        ffilm += T.T @ (-B @ x0)
        kfilm += T.T @ (B @ x1) @ T
        x0s.append(x0)
        x1s.append(x1)
    if model.cs != 0.0:
        ih = 1.0 / H
        qforce[4 + model.npad:] += model.cs * np.sum(model.shr * ih, axis=(1, 2))
        qforce[2] += model.cs * np.sum(model.shx * ih)
        qforce[3] += model.cs * np.sum(model.shy * ih)
    return qforce, kfilm, ffilm, x0s, x1s, mask


def integrate_np(model: Model, P, q, v, dt, nsteps, tol, maxit, angle0=0.0):
    """Twin of :func:`sim_bridge._kernels.integrate` (no output buffers).

    Advances (P, q, v) in place by ``nsteps`` steps; returns (status, q history).
    """
    act = model.act.astype(bool)
    H = film_h_np(model, q)
    PH = P * H
    PH_prev, P_prev, q_prev, v_prev = PH.copy(), P.copy(), q.copy(), v.copy()
    P_prev2, q_prev2 = P.copy(), q.copy()
    out = np.zeros((nsteps, model.nq))
    for n in range(nsteps):
        t = (n + 1) * dt
        if n == 0:
            g, hq, hv, hist, qn, Pn = 1.0, q.copy(), v.copy(), PH.copy(), q.copy(), P.copy()
        else:
            g = 2.0 / 3.0
            hq, hv = (4 * q - q_prev) / 3, (4 * v - v_prev) / 3
            hist = (4 * PH - PH_prev) / 3
            c0, c1, c2 = (3.0, -3.0, 1.0) if n >= 2 else (2.0, -1.0, 0.0)
            qn = c0 * q + c1 * q_prev + c2 * q_prev2
            Pn = c0 * P + c1 * P_prev + c2 * P_prev2
        ct = 1.0 / (g * dt)
        fimb = np.zeros(model.nq)
        ang = angle0 + model.omega * t
        fimb[:2] = model.imb * model.omega**2 * np.array([np.cos(ang), np.sin(ang)])
        converged = False
        for it in range(maxit + 10):
            H = film_h_np(model, qn)
            if H.min() <= 0.0:
                return 1, out[:n]
            qforce, kfilm, ffilm, x0s, x1s, mask = _film_update_np(model, Pn, H, hist, ct)
            vn = (qn - hq) * ct
            an = (vn - hv) * ct
            res = model.M @ an + model.Cm @ vn + model.K @ qn - qforce - model.Fc - fimb
            J = model.M * ct**2 + model.Cm * ct + model.K + kfilm
            rhs = -res + ffilm
            J[~act, :] = 0.0
            J[:, ~act] = 0.0
            J[~act, ~act] = 1.0
            rhs[~act] = 0.0
            dq = np.linalg.solve(J, rhs)
            dmax = 0.0
            for p in range(model.npad):
                dP = -x0s[p] - x1s[p] @ (model.Tm[p] @ dq)
                Pn[p][mask] += dP
                dmax = max(dmax, np.abs(dP).max())
            qn = qn + dq
            err = max(dmax, np.max(np.abs(dq) * model.qscale) / model.clearance)
            if err < tol or (it + 1 >= maxit and err < 1e-2):
                converged = True
                break
        if not converged:
            return 3, out[:n]
        H = film_h_np(model, qn)
        if H.min() <= 0.0:
            return 1, out[:n]
        q_prev2, q_prev, v_prev = q_prev, q.copy(), v.copy()
        v[:] = (qn - hq) * ct
        q[:] = qn
        P_prev2, P_prev = P_prev, P.copy()
        P[:] = Pn
        PH_prev, PH = PH, Pn * H
        out[n] = q
    return 0, out
