"""The finite-volume Reynolds equation of one film grid, assembled as sparse matrices.

The same discretisation as the compiled pad kernel
(:func:`sim_bridge._kernels.assemble_pad`), written vectorised over the faces
with scipy.sparse. It is production code where the compiled kernel does not
fit: the plain 360° journal (:mod:`sim_bridge.journal`, periodic in θ) and the
linearisation of that journal (:mod:`sim_bridge.linear`). Because it is written
independently of the kernel, the kernel tests (tests/sim_bridge/test_film.py)
also use it as the kernel's reference.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["assemble_sparse", "unknown_mask"]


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


def assemble_sparse(P, H, hist, ct, kt, lam, dth, dz, A, *, periodic=False):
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
