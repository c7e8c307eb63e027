"""The synthesis kernel of the simulated rig: probe and tach volts, sample by sample.

:func:`synthesise` computes, for every sample, the formulas of
:mod:`hardware_mock.response` (rotor response, runout, harmonics, whirl,
probe transfer, tach waveform) without the ~20 complex array temporaries and
two complex exponentials per sample of the vectorised numpy form: sin/cos only
at recurrence anchors, harmonics by complex multiplication, and passes the
compiler vectorises.  :func:`pack` flattens a
:class:`~hardware_mock.response.RotorModel` into the float arrays the kernel
takes.  Its twins are in :mod:`hardware_mock._kernels._twins`; the rules in
:mod:`hardware_mock._kernels`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hardware_mock.response import TWO_PI, RotorModel

__all__ = ["pack", "synthesise"]

ANCHOR = 64
"""Longest run of samples between exact sin/cos evaluations in the kernel."""
EPS_MAX = 1e-3
"""Largest second-order phase residual the recurrence accepts before re-anchoring."""
#: float flags for the vectorised probe pass: FMA contraction and reassociation only
#: (no 'nnan'/'ninf': the results must stay IEEE-correct).
_FASTMATH = {"contract", "reassoc", "nsz", "arcp"}
CHUNK = 512
"""Samples per pass of the kernel (its scratch arrays stay in the L1/L2 cache)."""

# indices into the scalar parameter vector
(
    P_OMEGA_N,
    P_ZETA,
    P_OMEGA_REF,
    P_WHIRL_RATIO,
    P_WHIRL_LO,
    P_WHIRL_HI,
    P_WHIRL_TAPER,
    P_WHIRL_DT,
    P_TACH_IDLE,
    P_TACH_SWING,
    P_RISE_P,
    P_RISE_SLOPE,
    P_TACH_DUTY,
    P_TACH_EXTRA,
    P_TACH_EXTRA_W,
    P_FAULTS,
    P_TACH_FALL,
    P_RISE_CORE,
    P_RISE_TLOW,
    P_RISE_THIGH,
    N_PARAMS,
) = range(21)

# columns of the per-probe constant table
(
    C_K1R, C_K1I, C_R1R, C_R1I, C_R2R, C_R2I, C_K2R, C_K2I, C_K6R, C_K6I,
    C_WR, C_WI, C_DC2, C_DC1, C_SLOPE, C_REST, C_PUSH, N_COLS,
) = range(18)  # fmt: skip


def pack(model: RotorModel) -> tuple[np.ndarray, np.ndarray]:
    """Scalar parameters and the (4, N_COLS) probe table of a model."""
    sc = model.scenario
    p = np.zeros(N_PARAMS)
    p[P_OMEGA_N] = model.omega_n
    p[P_ZETA] = model.zeta
    p[P_OMEGA_REF] = model.omega_ref
    p[P_WHIRL_RATIO] = model.whirl_ratio
    p[P_WHIRL_LO] = model.whirl_lo
    p[P_WHIRL_HI] = model.whirl_hi
    p[P_WHIRL_TAPER] = model.whirl_taper
    p[P_WHIRL_DT] = model.whirl_dt
    p[P_TACH_IDLE] = model.tach_idle
    p[P_TACH_SWING] = model.tach_swing
    rise = model.tach_rise
    p[P_RISE_P] = rise.p
    p[P_RISE_SLOPE] = rise.slope
    p[P_RISE_CORE] = rise.core
    p[P_RISE_TLOW] = rise.t_low
    p[P_RISE_THIGH] = rise.t_high
    p[P_TACH_FALL] = model.tach_fall
    p[P_TACH_DUTY] = model.tach_duty_rad
    p[P_TACH_EXTRA] = model.tach_extra_rad
    p[P_TACH_EXTRA_W] = model.tach_extra_width_rad
    p[P_FAULTS] = 1.0 if (sc.tach_missing_rate > 0 or sc.tach_double_rate > 0) else 0.0
    tab = np.zeros((4, N_COLS))
    for r, pc in enumerate(model.probes):
        for col_r, col_i, v in (
            (C_K1R, C_K1I, pc.k1),
            (C_R1R, C_R1I, pc.r1),
            (C_R2R, C_R2I, pc.r2),
            (C_K2R, C_K2I, pc.k2),
            (C_K6R, C_K6I, pc.k6),
            (C_WR, C_WI, pc.w),
        ):
            tab[r, col_r] = v.real
            tab[r, col_i] = v.imag
        tab[r, C_DC2] = pc.dc2
        tab[r, C_DC1] = pc.dc1
        tab[r, C_PUSH] = pc.push
        tab[r, C_SLOPE] = pc.sign * pc.gain_v_per_m
        tab[r, C_REST] = pc.rest_v
    return p, tab


@njit(cache=True, error_model="numpy")
def _smoothstep(x: float) -> float:
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    return x * x * (3.0 - 2.0 * x)


@njit(cache=True, error_model="numpy")
def _rise(tau: float, p: float, slope: float, core: float, t_low: float, t_high: float) -> float:
    """Scalar twin of :func:`hardware_mock.shapes.rise_shape`."""
    if tau <= -core:
        lo = tau + (core + t_low)
        return (0.5 * slope / t_low) * lo * lo if lo > 0.0 else 0.0
    if tau < core:
        return p + slope * tau
    hi = (core + t_high) - tau
    return 1.0 - (0.5 * slope / t_high) * hi * hi if hi > 0.0 else 1.0


@njit(cache=True, error_model="numpy")
def _edge(x: float, p: float, inv_p: float, inv_q: float) -> float:
    """Scalar twin of :func:`hardware_mock.shapes.edge_shape` (``inv_p = 1/p``,
    ``inv_q = 1/(1 − p)``)."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    if x < p:
        lo = x * inv_p
        return p * lo * lo * (1.5 - 0.5 * lo)
    hi = (1.0 - x) * inv_q
    return 1.0 - (1.0 - p) * hi * hi * (1.5 - 0.5 * hi)


@njit(cache=True, error_model="numpy")
def _whirl_cubic(xk: int, knots: np.ndarray, knot0: int) -> tuple[float, float, float, float]:
    """Φ_mod on knot interval [xk, xk+1) as ``a0 + u(a1 + u(a2 + u a3))``, u = x − xk."""
    g0 = knots[xk - 1 - knot0]
    g1 = knots[xk - knot0]
    g2 = knots[xk + 1 - knot0]
    g3 = knots[xk + 2 - knot0]
    # uniform cubic B-spline basis on one interval
    a0 = (g0 + 4.0 * g1 + g2) / 6.0
    a1 = (g2 - g0) / 2.0
    a2 = (g0 - 2.0 * g1 + g2) / 2.0
    a3 = (g3 - g0 + 3.0 * (g1 - g2)) / 6.0
    return a0, a1, a2, a3


@njit(cache=True, error_model="numpy", fastmath=_FASTMATH)
def _probe_pass(
    c0, m, c1, s1, cw, sw, omega, air, wn_inv, zeta2, wref_inv, tab,
    c2, s2, c6, s6, hr, hi, sr, sr2, out,
):  # fmt: skip
    """Harmonics by multiplication, H(Ω), speed factors, then each probe's volts.

    Indexing is on slices starting at 0 so the compiler can prove the indices
    non-negative and vectorise the loops.
    """
    wch = omega[c0 : c0 + m]
    ach = air[c0 : c0 + m]
    for k in range(m):
        a = c1[k]
        b = s1[k]
        cc2 = a * a - b * b
        ss2 = 2.0 * a * b
        cc4 = cc2 * cc2 - ss2 * ss2
        ss4 = 2.0 * cc2 * ss2
        c2[k] = cc2
        s2[k] = ss2
        c6[k] = cc4 * cc2 - ss4 * ss2
        s6[k] = cc4 * ss2 + ss4 * cc2
        w = wch[k]
        om = w * wn_inv
        om2 = om * om
        dr = 1.0 - om2
        di = zeta2 * om
        g = om2 / (dr * dr + di * di)
        hr[k] = g * dr
        hi[k] = -g * di
        q = w * wref_inv
        sr[k] = q
        sr2[k] = q * q
    for r in range(4):
        k1r = tab[r, C_K1R]
        k1i = tab[r, C_K1I]
        r1r = tab[r, C_R1R]
        r1i = tab[r, C_R1I]
        k2r = tab[r, C_K2R]
        k2i = tab[r, C_K2I]
        r2r = tab[r, C_R2R]
        r2i = tab[r, C_R2I]
        k6r = tab[r, C_K6R]
        k6i = tab[r, C_K6I]
        wr = tab[r, C_WR]
        wi = tab[r, C_WI]
        dc2 = tab[r, C_DC2]
        dc1 = tab[r, C_DC1]
        push = tab[r, C_PUSH]
        slope = tab[r, C_SLOPE]
        rest = tab[r, C_REST]
        row = out[r, c0 : c0 + m]
        for k in range(m):
            h_r = hr[k]
            h_i = hi[k]
            q2 = sr2[k]
            p1r = k1r * h_r - k1i * h_i + r1r
            p1i = k1r * h_i + k1i * h_r + r1i
            p2r = k2r * q2 + r2r
            p2i = k2i * q2 + r2i
            disp = (
                (p1r * c1[k] - p1i * s1[k])
                + (p2r * c2[k] - p2i * s2[k])
                + q2 * (k6r * c6[k] - k6i * s6[k])
                + (wr * cw[k] - wi * sw[k])
                + (dc2 * q2 + dc1 * sr[k] + push * ach[k])
            )
            row[k] = rest + slope * disp


@njit(cache=True, error_model="numpy")
def _synth_kernel(
    t: np.ndarray,
    theta: np.ndarray,
    omega: np.ndarray,
    air: np.ndarray,
    p: np.ndarray,
    tab: np.ndarray,
    knots: np.ndarray,
    knot0: int,
    missing: np.ndarray,
    double: np.ndarray,
    rev0: int,
    out: np.ndarray,
) -> None:
    """Probe and tach volts, sample by sample (see :func:`synthesise`).

    Work is done in chunks of ``CHUNK`` samples, in passes that keep the
    arithmetic in straight loops the compiler vectorises:

    1. ``e^{iθ}`` and the whirl's ``e^{iΦ}`` by a recurrence anchored exactly
       (sin/cos) at most every ``ANCHOR`` samples: with ``δ = θ_{a+1} − θ_a``
       and ``ε_j = θ_{a+j} − θ_a − jδ`` (second order),
       ``e^{iθ_{a+j}} = e^{iθ_a} (e^{iδ})^j e^{iε_j}`` with a 4th-order series
       for ``e^{iε}``.  Whenever ``|ε| > EPS_MAX`` (a kink in the profile, a
       low sample rate, a fast spin-up) it re-anchors at that sample, so the
       series error stays below ``EPS_MAX⁵/120 ≈ 1e-17``.
    2. harmonics ``e^{2iθ}, e^{6iθ}`` by multiplication, the rigid-body
       response ``H(Ω)``, the speed factors; then each probe's volts.
    3. the tach.
    """
    n = t.size
    two_pi = 2.0 * math.pi
    inv_two_pi = 1.0 / two_pi
    wn_inv = 1.0 / p[P_OMEGA_N]
    zeta2 = 2.0 * p[P_ZETA]
    wref_inv = 1.0 / p[P_OMEGA_REF]
    ratio = p[P_WHIRL_RATIO]
    wlo = p[P_WHIRL_LO]
    whi = p[P_WHIRL_HI]
    wtap_inv = 1.0 / p[P_WHIRL_TAPER]
    wdt_inv = 1.0 / p[P_WHIRL_DT]
    idle = p[P_TACH_IDLE]
    swing = p[P_TACH_SWING]
    rp = p[P_RISE_P]
    rslope = p[P_RISE_SLOPE]
    rcore = p[P_RISE_CORE]
    rlow = p[P_RISE_TLOW]
    rhigh = p[P_RISE_THIGH]
    inv_fall = 1.0 / p[P_TACH_FALL]
    max_edge_s = max(rcore + rlow, 0.5 * p[P_TACH_FALL])  # edge reach before/after
    cos_mid = math.cos(0.5 * p[P_TACH_DUTY])
    sin_mid = math.sin(0.5 * p[P_TACH_DUTY])
    duty = p[P_TACH_DUTY]
    half_win = math.pi + 0.5 * duty
    xoff = p[P_TACH_EXTRA]
    xw = p[P_TACH_EXTRA_W]
    faults = p[P_FAULTS] > 0.0
    w_support_lo = wlo - 0.5 / wtap_inv
    w_support_hi = whi + 0.5 / wtap_inv
    w_plateau_lo = wlo + 0.5 / wtap_inv
    w_plateau_hi = whi - 0.5 / wtap_inv
    c1 = np.empty(CHUNK)
    s1 = np.empty(CHUNK)
    cw = np.zeros(CHUNK)
    sw = np.zeros(CHUNK)
    ph = np.empty(CHUNK)
    c2 = np.empty(CHUNK)
    s2 = np.empty(CHUNK)
    c6 = np.empty(CHUNK)
    s6 = np.empty(CHUNK)
    hr = np.empty(CHUNK)
    hi = np.empty(CHUNK)
    sr = np.empty(CHUNK)
    sr2 = np.empty(CHUNK)
    # rotor recurrence state (carried across chunks)
    ja = -ANCHOR
    th_a = 0.0
    d1 = 0.0
    zr = 1.0
    zi = 0.0
    qr = 1.0
    qi = 0.0
    pr = 1.0
    pi_ = 0.0
    # whirl recurrence state
    wja = -ANCHOR
    wactive = False
    ph_a = 0.0
    e1 = 0.0
    wzr = 1.0
    wzi = 0.0
    wqr = 1.0
    wqi = 0.0
    wpr = 1.0
    wpi = 0.0
    for c0 in range(0, n, CHUNK):
        m = min(CHUNK, n - c0)
        # ---------------- pass 1a: e^{iθ} (serial recurrence)
        for k in range(m):
            i = c0 + k
            th = theta[i]
            j = i - ja
            eps = 0.0
            if j < ANCHOR:
                eps = (th - th_a) - j * d1
            if j >= ANCHOR or abs(eps) > EPS_MAX:
                ja = i
                eps = 0.0
                th_a = th
                zr = math.cos(th)
                zi = math.sin(th)
                d1 = theta[i + 1] - th if i + 1 < n else 0.0
                qr = math.cos(d1)
                qi = math.sin(d1)
                pr = 1.0
                pi_ = 0.0
            eps2 = eps * eps
            er = 1.0 - 0.5 * eps2 + eps2 * eps2 * (1.0 / 24.0)
            ei = eps * (1.0 - eps2 * (1.0 / 6.0))
            tr = pr * er - pi_ * ei
            ti = pr * ei + pi_ * er
            c1[k] = zr * tr - zi * ti
            s1[k] = zr * ti + zi * tr
            npr = pr * qr - pi_ * qi
            pi_ = pr * qi + pi_ * qr
            pr = npr
        # ---------------- pass 1b: whirl e^{iΦ}·E(ω), only where the speed is in its window
        wmin = omega[c0]
        wmax = omega[c0]
        for k in range(m):
            wk = omega[c0 + k]
            wmin = min(wmin, wk)
            wmax = max(wmax, wk)
        if wmax > w_support_lo and wmin < w_support_hi:
            # Φ = rθ + Φ_mod(t); Φ_mod is one cubic per knot interval
            x_first = t[c0] * wdt_inv
            x_last = t[c0 + m - 1] * wdt_inv
            xk = int(math.floor(x_first))
            if xk == int(math.floor(x_last)):
                a0, a1, a2, a3 = _whirl_cubic(xk, knots, knot0)
                for k in range(m):
                    u = t[c0 + k] * wdt_inv - xk
                    ph[k] = ratio * theta[c0 + k] + (a0 + u * (a1 + u * (a2 + u * a3)))
            else:
                for k in range(m):
                    x = t[c0 + k] * wdt_inv
                    xkk = int(math.floor(x))
                    a0, a1, a2, a3 = _whirl_cubic(xkk, knots, knot0)
                    u = x - xkk
                    ph[k] = ratio * theta[c0 + k] + (a0 + u * (a1 + u * (a2 + u * a3)))
            plateau = wmin >= w_plateau_lo and wmax <= w_plateau_hi  # E(ω) = 1 throughout
            for k in range(m):
                i = c0 + k
                w = omega[i]
                if plateau:
                    env = 1.0
                else:
                    env = _smoothstep((w - wlo) * wtap_inv + 0.5) * (
                        1.0 - _smoothstep((w - whi) * wtap_inv + 0.5)
                    )
                if env <= 0.0:
                    wactive = False
                    cw[k] = 0.0
                    sw[k] = 0.0
                    continue
                phk = ph[k]
                wj = i - wja
                weps = 0.0
                if wactive and wj < ANCHOR:
                    weps = (phk - ph_a) - wj * e1
                if (not wactive) or wj >= ANCHOR or abs(weps) > EPS_MAX:
                    wactive = True
                    wja = i
                    weps = 0.0
                    ph_a = phk
                    wzr = math.cos(phk)
                    wzi = math.sin(phk)
                    e1 = 0.0
                    if k + 1 < m:
                        e1 = ph[k + 1] - phk
                    elif i + 1 < n:
                        x = t[i + 1] * wdt_inv
                        xkk = int(math.floor(x))
                        a0, a1, a2, a3 = _whirl_cubic(xkk, knots, knot0)
                        u = x - xkk
                        e1 = ratio * theta[i + 1] + (a0 + u * (a1 + u * (a2 + u * a3))) - phk
                    wqr = math.cos(e1)
                    wqi = math.sin(e1)
                    wpr = 1.0
                    wpi = 0.0
                weps2 = weps * weps
                wer = 1.0 - 0.5 * weps2 + weps2 * weps2 * (1.0 / 24.0)
                wei = weps * (1.0 - weps2 * (1.0 / 6.0))
                tr = wpr * wer - wpi * wei
                ti = wpr * wei + wpi * wer
                cw[k] = env * (wzr * tr - wzi * ti)
                sw[k] = env * (wzr * ti + wzi * tr)
                nw = wpr * wqr - wpi * wqi
                wpi = wpr * wqi + wpi * wqr
                wpr = nw
        else:
            wactive = False
            for k in range(m):
                cw[k] = 0.0
                sw[k] = 0.0
        # ---------------- pass 2: harmonics, response, probe volts (vectorised)
        _probe_pass(c0, m, c1, s1, cw, sw, omega, air, wn_inv, zeta2, wref_inv, tab,
                    c2, s2, c6, s6, hr, hi, sr, sr2, out)
        # ---------------- pass 3: tach, band-limited edges at θ ≡ 0 and θ ≡ 2π·duty
        # Quick reject: the pulse is exactly 0 unless θ is within half_pulse of the
        # target's centre (cos test on the e^{iθ} of pass 1); the margin of 0.05 rad
        # covers the recurrence's error by orders of magnitude.
        half_pulse = 0.5 * duty + wmax * max_edge_s + 0.05
        reject = (not faults) and half_pulse < 3.0
        cos_half = math.cos(half_pulse)
        for k in range(m):
            i = c0 + k
            w = omega[i]
            pulse = 0.0
            if reject and c1[k] * cos_mid + s1[k] * sin_mid < cos_half:
                out[4, i] = idle
                continue
            if w > 0.0:
                th = theta[i]
                phi = th - two_pi * math.floor(th * inv_two_pi)
                a = phi if phi < half_win else phi - two_pi
                inv_w = 1.0 / w
                inv_f = inv_w * inv_fall
                pulse = _rise(a * inv_w, rp, rslope, rcore, rlow, rhigh) - _edge(
                    (a - duty) * inv_f + 0.5, 0.5, 2.0, 2.0
                )
                if faults:
                    krev = int(math.floor((th - a) * inv_two_pi + 0.5))
                    if missing[krev - rev0] != 0:
                        pulse = 0.0
                    kb = int(math.floor(th * inv_two_pi))
                    if double[kb - rev0] != 0:
                        b = phi - xoff
                        pulse += _rise(b * inv_w, rp, rslope, rcore, rlow, rhigh) - _edge(
                            (b - xw) * inv_f + 0.5, 0.5, 2.0, 2.0
                        )
            out[4, i] = idle + swing * pulse
    for r in range(5, out.shape[0]):
        for i in range(n):
            out[r, i] = 0.0


def _patterns(model: RotorModel, t: np.ndarray, theta: np.ndarray):
    """Whirl knots and tach fault flags covering a tile."""
    x0 = math.floor(float(t[0]) / model.whirl_dt)
    x1 = math.floor(float(t[-1]) / model.whirl_dt)
    knot0 = x0 - 1
    knots = model.whirl_knots(knot0, x1 + 2)
    rev0 = int(math.floor(float(theta[0]) / TWO_PI)) - 1
    rev1 = int(math.floor(float(theta[-1]) / TWO_PI)) + 1
    missing, double = model.tach_flags(rev0, rev1)
    return knots, knot0, missing.astype(np.uint8), double.astype(np.uint8), rev0


def _air_array(t: np.ndarray, air: np.ndarray | float | None) -> np.ndarray:
    if air is None:
        return np.zeros(t.size)
    a = np.asarray(air, dtype=np.float64)
    return np.full(t.size, float(a)) if a.ndim == 0 else np.ascontiguousarray(a)


def synthesise(
    model: RotorModel,
    t: np.ndarray,
    theta: np.ndarray,
    omega: np.ndarray,
    out: np.ndarray,
    air: np.ndarray | float | None = None,
) -> None:
    """Noise-free, unclipped volts of every channel into ``out`` (compiled kernel).

    ``out`` has shape ``(n_channels, t.size)``; rows 0–3 the probes FH FV RH RV,
    row 4 the tach, further rows (spares) are zeroed.  ``air`` is the drive-air
    factor per sample (:meth:`hardware_mock.profile.SpeedProfile.air`; None = 0).
    """
    if out.shape[0] < 5 or out.shape[1] != t.size:
        raise ValueError(f"out must have shape (>=5, {t.size}), got {out.shape}")
    air = _air_array(t, air)
    if air.shape != t.shape:
        raise ValueError(f"air must have shape {t.shape}, got {air.shape}")
    cache = getattr(model, "_packed", None)
    if cache is None:
        cache = pack(model)
        model._packed = cache  # type: ignore[attr-defined]
    p, tab = cache
    knots, knot0, missing, double, rev0 = _patterns(model, t, theta)
    _synth_kernel(t, theta, omega, air, p, tab, knots, knot0, missing, double, rev0, out)
