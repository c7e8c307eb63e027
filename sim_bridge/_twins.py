"""Plain numpy twins of the compiled kernels in :mod:`sim_bridge._kernels`.

Written independently of the kernels (vectorised over faces, sparse/dense
LAPACK solves with pivoting) so that the tests comparing the two check the
discretisation as well as the compilation; ``benchmarks/bench_sim.py`` times
both in the same run. The twin of the film assembly kernel is the sparse
assembly :func:`sim_bridge.film_sparse.assemble_sparse`, which is production
code in its own right (the periodic plain journal and the linear analysis use
it), so it lives outside this test-only module.
"""

from __future__ import annotations

import numpy as np

from sim_bridge.dynamics import Model
from sim_bridge.film_sparse import assemble_sparse

__all__ = ["film_h_np", "integrate_np"]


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
        G, J, JH, mask = assemble_sparse(P[p], H[p], hist[p], ct, model.kt, model.lam, model.dth,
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
