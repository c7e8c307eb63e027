"""Compiled kernels of the default synchronous estimator (:mod:`postproc.sync`).

The rotor-angle fit over the tach edges (Chebyshev series, Cholesky normal
equations), the least-squares design generated block by block into its Gram
matrix and the probes' projections, and the small solve that turns them into
phasors.  Rules: :mod:`postproc._kernels`; twins: :mod:`postproc._kernels._twins`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from postproc._kernels.linalg import cheb_fit, spd_solve

__all__ = ["angle_fit", "design_fit", "fit_phasors"]

@njit(cache=True)
def _cheb(coef: np.ndarray, u: float) -> float:
    """Chebyshev series ``Σ c_j T_j(u)`` by Clenshaw's recurrence."""
    b1 = 0.0
    b2 = 0.0
    for j in range(coef.size - 1, 0, -1):
        b1, b2 = 2.0 * u * b1 - b2 + coef[j], b1
    return u * b1 - b2 + coef[0]


_FIT_BLOCK = 1024
"""Samples of the design generated at a time by :func:`design_fit` (a multiple of
``_FIT_ROT``; the block, ~20 rows × 1024 float32 = 80 KB, stays in the L2 cache;
1024 rather than 512 halves the per-block overhead: 8 % of the kernel's time)."""

_FIT_ROT = 64
"""Samples between exact re-evaluations of the rotor-angle phasor in :func:`design_fit`
(the neglected third difference of the angle: < 1e-9 rad over a block for a 40 s
coast-down at 2 kHz, < 1e-7 rad for a 10 %-per-window run-up)."""


_FIT_SUBS = _FIT_BLOCK // _FIT_ROT


@njit(cache=True, inline="always", fastmath={"reassoc", "contract", "nsz", "arcp"})
def _tile_2x4(a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray, b2: np.ndarray,
              b3: np.ndarray, nb: int, g: np.ndarray, i: int, j: int) -> None:
    """Add the eight products ``a_r · b_c`` over ``nb`` samples to ``g[i + r, j + c]``.

    Six loads feed eight independent float32 accumulators (neither the loads
    nor one accumulator's chain set the pace; 14 of AVX2's 16 registers);
    summed in float32 over the block (8-wide SIMD), the block sums added to
    the float64 ``g`` -- the same scheme as :func:`gram`.  No ``nnan`` in the
    fastmath flags: a NaN sample makes its sums NaN (that is how
    :func:`postproc.sync.sync_phasors_multi` finds such a signal).
    """
    s0 = s1 = s2 = s3 = np.float32(0.0)
    t0 = t1 = t2 = t3 = np.float32(0.0)
    for s in range(nb):
        u = a0[s]
        v = a1[s]
        x0 = b0[s]
        x1 = b1[s]
        x2 = b2[s]
        x3 = b3[s]
        s0 += u * x0
        s1 += u * x1
        s2 += u * x2
        s3 += u * x3
        t0 += v * x0
        t1 += v * x1
        t2 += v * x2
        t3 += v * x3
    g[i, j] += s0
    g[i, j + 1] += s1
    g[i, j + 2] += s2
    g[i, j + 3] += s3
    g[i + 1, j] += t0
    g[i + 1, j + 1] += t1
    g[i + 1, j + 2] += t2
    g[i + 1, j + 3] += t3


@njit(cache=True, fastmath={"reassoc", "contract", "nsz", "arcp"})
def _gram_tiles(blk: np.ndarray, nb: int, m: int, g: np.ndarray) -> None:
    """Add ``blk[i] · blk[j]`` over the block's ``nb`` samples to ``g[i, j]``, ``i <= j < m``.

    Tiles of two rows ``i`` by four rows ``j`` (:func:`_tile_2x4`); ``blk``
    has zero rows after ``m`` so the tiles need no edge cases, and the
    products computed below the diagonal or with the padding are never read.
    """
    for i in range(0, m, 2):
        for j0 in range(i, m, 4):
            _tile_2x4(blk[i], blk[i + 1], blk[j0], blk[j0 + 1], blk[j0 + 2], blk[j0 + 3], nb, g,
                      i, j0)


@njit(cache=True, fastmath={"reassoc", "contract", "nsz", "arcp"})
def _proj_tiles(blk: np.ndarray, x: np.ndarray, off: int, nb: int, m: int, g: np.ndarray) -> None:
    """Add ``blk[i] · x[c, off:off + nb]`` to ``g[i, m + c]`` for ``i < m`` and every row ``c`` of ``x``.

    The signals are read where they are (no copy into the block): tiles of
    two design rows by four signals (:func:`_tile_2x4`), then one signal at a
    time for the rest.  ``x`` should be C-contiguous (a strided view does not
    vectorise).
    """
    k = x.shape[0]
    for i in range(0, m, 2):
        a0 = blk[i]
        a1 = blk[i + 1]
        c0 = 0
        while c0 + 4 <= k:
            _tile_2x4(a0, a1, x[c0, off:off + nb], x[c0 + 1, off:off + nb],
                      x[c0 + 2, off:off + nb], x[c0 + 3, off:off + nb], nb, g, i, m + c0)
            c0 += 4
        while c0 < k:
            b0 = x[c0, off:off + nb]
            s0 = t0 = np.float32(0.0)
            for s in range(nb):
                x0 = b0[s]
                s0 += a0[s] * x0
                t0 += a1[s] * x0
            g[i, m + c0] += s0
            g[i + 1, m + c0] += t0
            c0 += 1


@njit(cache=True, inline="always")
def _times(qr: np.ndarray, qi: np.ndarray, mr: np.ndarray, mi: np.ndarray, pr: np.ndarray,
           pi: np.ndarray, br: np.ndarray, bi: np.ndarray, nb: int) -> None:
    """``p = q · m`` over ``nb`` samples (complex, as real/imaginary arrays) into ``p`` and ``b``.

    Inlined: where ``q`` is ``p`` (in place) the compiler sees one array read
    and written, which vectorises; a choice between arrays made inside the
    loop's caller would need a run-time overlap test that an in-place pass fails.
    """
    for s in range(nb):
        a = qr[s]
        b = qi[s]
        c_ = a * mr[s] - b * mi[s]
        d_ = a * mi[s] + b * mr[s]
        pr[s] = c_
        pi[s] = d_
        br[s] = c_
        bi[s] = d_


@njit(cache=True)
def design_fit(coef: np.ndarray, tc: float, half: float, dt: float, steps: np.ndarray,
               q: int, x: np.ndarray, g: np.ndarray) -> None:
    """Gram matrix and projections of the default sync design, never storing the design.

    The design has the rows of :func:`design_basis` (drift P0, P1, P2, then
    ``cos, sin(steps[i] · θ / q)``; ``m = 3 + 2·len(steps)`` rows), generated
    1024 samples at a time, rounded to float32 and multiplied, while in the
    cache, into ``g[:, :m] = B Bᵀ`` and ``g[:, m:] = B xᵀ`` for the ``k``
    float32 signals ``x`` (``k × n``, read in place: pass it C-contiguous,
    a strided view is ~50 % slower); ``g`` is float64 ``(m, m + k)``.  One
    pass over the samples serves every probe of a window.

    Differences from :func:`design_basis`, all far below the float32
    rounding of the design (6e-8): the rotor phasor is re-evaluated exactly
    every 64 samples (not 16), and harmonics two steps apart are reached by
    one multiplication by ``exp(2iθ/q)``.  Plain-NumPy twin:
    :func:`design_fit_py`.
    """
    m = g.shape[0]
    k, n = x.shape
    rows = m + k
    scale = 2.0 / (n - 1) if n > 1 else 0.0
    blk = np.zeros((m + 4, _FIT_BLOCK), dtype=np.float32)   # zero rows after m: tile padding
    acc = np.zeros((m + 1, rows + 4))   # padded: the 2 × 4 tiles run over the edges
    zr = np.empty(_FIT_BLOCK)
    zi = np.empty(_FIT_BLOCK)
    z2r = np.empty(_FIT_BLOCK)
    z2i = np.empty(_FIT_BLOCK)
    pr = np.empty(_FIT_BLOCK)
    pi = np.empty(_FIT_BLOCK)
    cr_ = np.empty(_FIT_SUBS)
    ci_ = np.empty(_FIT_SUBS)
    rr_ = np.empty(_FIT_SUBS)
    ri_ = np.empty(_FIT_SUBS)
    vr_ = np.empty(_FIT_SUBS)
    vi_ = np.empty(_FIT_SUBS)
    zt_r = np.empty((_FIT_ROT, _FIT_SUBS))
    zt_i = np.empty((_FIT_ROT, _FIT_SUBS))
    w = 2.0 * math.pi / q
    for b0 in range(0, n, _FIT_BLOCK):
        nb = min(_FIT_BLOCK, n - b0)
        for s in range(nb):
            u = (b0 + s) * scale - 1.0
            blk[0, s] = 1.0
            blk[1, s] = u
            blk[2, s] = 1.5 * u * u - 0.5
        if steps.size:
            # the rotor phasor of the block's sub-blocks of 64 samples: each exact at its
            # start, then rotated sample by sample; the sub-blocks' recurrences are
            # independent and run interleaved (one dependency chain would wait on
            # every multiplication)
            n_sub = (nb + _FIT_ROT - 1) // _FIT_ROT
            for c in range(n_sub):
                a0 = b0 + c * _FIT_ROT
                p0 = w * _cheb(coef, (a0 * dt - tc) / half)
                p1 = w * _cheb(coef, ((a0 + 1) * dt - tc) / half)
                p2 = w * _cheb(coef, ((a0 + 2) * dt - tc) / half)
                d1 = p1 - p0
                d2 = p2 - 2.0 * p1 + p0
                cr_[c] = math.cos(p0)
                ci_[c] = math.sin(p0)
                rr_[c] = math.cos(d1)
                ri_[c] = math.sin(d1)
                vr_[c] = math.cos(d2)
                vi_[c] = math.sin(d2)
            for c in range(n_sub, _FIT_SUBS):
                cr_[c] = ci_[c] = rr_[c] = ri_[c] = vr_[c] = vi_[c] = 0.0
            for s in range(_FIT_ROT):
                for c in range(_FIT_SUBS):
                    cr = cr_[c]
                    ci = ci_[c]
                    rr = rr_[c]
                    ri = ri_[c]
                    zt_r[s, c] = cr
                    zt_i[s, c] = ci
                    cr_[c] = cr * rr - ci * ri
                    ci_[c] = cr * ri + ci * rr
                    rr_[c] = rr * vr_[c] - ri * vi_[c]
                    ri_[c] = rr * vi_[c] + ri * vr_[c]
            for c in range(n_sub):
                for s in range(_FIT_ROT):
                    j = c * _FIT_ROT + s
                    if j < nb:
                        zr[j] = zt_r[s, c]
                        zi[j] = zt_i[s, c]
            for s in range(nb):
                z2r[s] = zr[s] * zr[s] - zi[s] * zi[s]
                z2i[s] = 2.0 * zr[s] * zi[s]
            # the harmonic phasor p = z^m_done: z and z² are the arrays above (1·z and
            # z·z give exactly those values), beyond them it is kept in pr, pi
            m_done = 0
            i = 0
            while i < steps.size:
                row = 3 + 2 * i
                br = blk[row]
                bi = blk[row + 1]
                while m_done < steps[i]:
                    # two harmonics at a time by exp(2iθ/q), else one by exp(iθ/q)
                    two = steps[i] - m_done >= 2
                    step = 2 if two else 1
                    nxt = m_done + step
                    if nxt <= 2:
                        m_done = nxt
                        continue
                    mr = z2r if two else zr
                    mi = z2i if two else zi
                    if m_done <= 2:   # the first product, from z or z² into pr, pi
                        if m_done == 1:
                            _times(zr, zi, mr, mi, pr, pi, br, bi, nb)
                        else:
                            _times(z2r, z2i, mr, mi, pr, pi, br, bi, nb)
                        m_done = nxt
                    elif nxt == steps[i] and i + 1 < steps.size and steps[i + 1] - nxt == step:
                        # this product ends order i and one more by the same multiplier
                        # ends order i + 1: both in one pass (p stays in registers)
                        b2r = blk[row + 2]
                        b2i = blk[row + 3]
                        for s in range(nb):
                            a = pr[s]
                            b = pi[s]
                            m_r = mr[s]
                            m_i = mi[s]
                            c_ = a * m_r - b * m_i
                            d_ = a * m_i + b * m_r
                            br[s] = c_
                            bi[s] = d_
                            e_ = c_ * m_r - d_ * m_i
                            f_ = c_ * m_i + d_ * m_r
                            pr[s] = e_
                            pi[s] = f_
                            b2r[s] = e_
                            b2i[s] = f_
                        m_done = nxt + step
                        i += 1
                        break
                    else:   # in place
                        _times(pr, pi, mr, mi, pr, pi, br, bi, nb)
                        m_done = nxt
                if m_done <= 2:   # this order's rows are z or z² themselves
                    qr = zr if m_done == 1 else z2r
                    qi = zi if m_done == 1 else z2i
                    for s in range(nb):
                        br[s] = qr[s]
                        bi[s] = qi[s]
                i += 1
        if nb < _FIT_BLOCK:
            blk[:, nb:] = 0.0
        _gram_tiles(blk, nb, m, acc)
        _proj_tiles(blk, x, b0, nb, m, acc)
    for i in range(m):
        for j in range(i, rows):
            g[i, j] = acc[i, j]
        for j in range(i):
            g[i, j] = acc[j, i]


@njit(cache=True)
def angle_fit(t: np.ndarray, r: np.ndarray, rms_tol: float, max_degree: int
              ) -> tuple[np.ndarray, float, float, float]:
    """Chebyshev series of revolution number vs edge time, its degree raised until it fits.

    The whole of ``postproc.sync._angle_fit``: ``u = (t − tc) / half`` on
    ``[−1, 1]`` between the first and last edge, degree 1 with < 4 edges, 2
    with < 8, else 3, raised while the RMS residual exceeds ``rms_tol``
    (revolutions), up to ``max_degree`` and a quarter of the edges.
    Returns ``(coef, tc, half, rms)``.  Twin: :func:`postproc._kernels._twins.angle_fit_py`.
    """
    n = t.size
    deg = 1 if n < 4 else (2 if n < 8 else 3)
    max_deg = max(deg, min(max_degree, n // 4))
    tc = 0.5 * (t[0] + t[n - 1])
    half = 0.5 * (t[n - 1] - t[0])
    u = (t - tc) / half
    rf = r.astype(np.float64)
    while True:
        coef, rms = cheb_fit(u, rf, deg)
        if rms <= rms_tol or deg >= max_deg:
            return coef, tc, half, rms
        deg += 1


@njit(cache=True)
def fit_phasors(g: np.ndarray, m: int, cos_rows: np.ndarray, out: np.ndarray) -> None:
    """Solve the sync fit's normal equations and assemble the requested phasors.

    ``g = [G | B xᵀ]`` as filled by :func:`design_fit` (``m`` design rows, one
    column per signal after them); the coefficients ``G⁻¹ B xᵀ`` by
    :func:`spd_solve`, then ``out[c, i] = a − i·b`` for the cosine/sine rows
    ``cos_rows[i]``, ``cos_rows[i] + 1`` of signal ``c`` (``a cos nθ + b sin nθ
    = Re((a − i b) e^{inθ})``).  Twin: :func:`postproc._kernels._twins.fit_phasors_py`.
    """
    coef = spd_solve(g[:, :m], g[:, m:])
    for c in range(out.shape[0]):
        for i in range(cos_rows.size):
            j = cos_rows[i]
            out[c, i] = complex(coef[j, c], -coef[j + 1, c])
