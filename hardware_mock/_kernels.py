"""Compiled synthesis kernel of the simulated rig, and its numpy reference.

Rules (as in every ``_kernels`` module of this project):

* the numba kernel takes only float64 / int64 / uint8 arrays and floats, no
  Python objects; :func:`pack` flattens a :class:`~hardware_mock.response.RotorModel`
  into such arrays;
* ``@njit(cache=True)``: the compile cost is paid once per machine, not per run;
* every kernel has a twin: ``_synth_kernel.py_func`` (the same code, plain
  Python, for tests on short arrays) and :func:`synthesise_reference`, the
  vectorised numpy formulas of :mod:`hardware_mock.response` that also define
  the ground truth.  Tests check all three agree to rounding.

The kernel exists because profiling showed the vectorised numpy synthesis at
~35× real time for 5 channels at 100 kS/s (temporaries of ~20 complex array
operations per sample); fused into one loop with one sin/cos pair per sample
(harmonics by complex multiplication) it runs several times faster.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hardware_mock.response import TWO_PI, RotorModel

__all__ = ["pack", "synthesise", "synthesise_reference"]

ANCHOR = 64
"""Longest run of samples between exact sin/cos evaluations in the kernel."""
EPS_MAX = 1e-3
"""Largest second-order phase residual the recurrence accepts before re-anchoring."""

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
    P_TACH_U0,
    P_TACH_EDGE,
    P_TACH_DUTY,
    P_TACH_EXTRA,
    P_TACH_EXTRA_W,
    P_FAULTS,
    P_TACH_FALL,
    N_PARAMS,
) = range(18)

# columns of the per-probe constant table
(
    C_K1R, C_K1I, C_R1R, C_R1I, C_R2R, C_R2I, C_K2R, C_K2I, C_K6R, C_K6I,
    C_WR, C_WI, C_DC2, C_DC1, C_SLOPE, C_REST, N_COLS,
) = range(17)  # fmt: skip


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
    p[P_TACH_U0] = model.tach_u_ref
    p[P_TACH_EDGE] = model.tach_edge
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
        tab[r, C_SLOPE] = pc.sign * pc.gain_v_per_m
        tab[r, C_REST] = pc.rest_v
    return p, tab


@njit(cache=True)
def _smoothstep(x: float) -> float:
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    return x * x * (3.0 - 2.0 * x)


@njit(cache=True)
def _edge(x: float, p: float) -> float:
    """Scalar twin of :func:`hardware_mock.response.edge_shape`."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    if x < p:
        lo = x / p
        return p * lo * lo * (1.5 - 0.5 * lo)
    hi = (1.0 - x) / (1.0 - p)
    return 1.0 - (1.0 - p) * hi * hi * (1.5 - 0.5 * hi)


@njit(cache=True)
def _bspline3(x: float) -> float:
    a = abs(x)
    if a < 1.0:
        return 2.0 / 3.0 - a * a + 0.5 * a * a * a
    if a < 2.0:
        b = 2.0 - a
        return b * b * b / 6.0
    return 0.0


@njit(cache=True)
def _whirl_mod(t: float, knots: np.ndarray, knot0: int, wdt: float) -> float:
    x = t / wdt
    base = math.floor(x)
    mod = 0.0
    for j in range(-1, 3):
        k = base + j
        mod += knots[int(k) - knot0] * _bspline3(x - k)
    return mod


@njit(cache=True)
def _synth_kernel(
    t: np.ndarray,
    theta: np.ndarray,
    omega: np.ndarray,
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

    ``e^{iθ}`` and the whirl's ``e^{iΦ}`` come from a recurrence anchored
    exactly (sin/cos) at most every ``ANCHOR`` samples: with
    ``δ = θ_{a+1} − θ_a`` and ``ε_j = θ_{a+j} − θ_a − jδ`` (second order),
    ``e^{iθ_{a+j}} = e^{iθ_a} (e^{iδ})^j e^{iε_j}`` with a 4th-order series for
    ``e^{iε}``.  Whenever ``|ε| > EPS_MAX`` (a kink in the profile, a low
    sample rate, a fast spin-up) the recurrence re-anchors at that sample, so
    the series error stays below ``EPS_MAX⁵/120 ≈ 1e-17``.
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
    wdt = p[P_WHIRL_DT]
    idle = p[P_TACH_IDLE]
    swing = p[P_TACH_SWING]
    u0 = p[P_TACH_U0]
    edge = p[P_TACH_EDGE]
    fall = p[P_TACH_FALL]
    duty = p[P_TACH_DUTY]
    half_win = math.pi + 0.5 * duty
    xoff = p[P_TACH_EXTRA]
    xw = p[P_TACH_EXTRA_W]
    faults = p[P_FAULTS] > 0.0
    # rotor recurrence state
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
    for i in range(n):
        th = theta[i]
        w = omega[i]
        # ---- e^{iθ}
        j = i - ja
        eps = 0.0
        if j < ANCHOR:
            eps = (th - th_a) - j * d1
        if j >= ANCHOR or abs(eps) > EPS_MAX:
            ja = i
            j = 0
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
        er = 1.0 - 0.5 * eps2 + eps2 * eps2 / 24.0
        ei = eps * (1.0 - eps2 / 6.0)
        tr = pr * er - pi_ * ei
        ti = pr * ei + pi_ * er
        c1 = zr * tr - zi * ti
        s1 = zr * ti + zi * tr
        npr = pr * qr - pi_ * qi
        pi_ = pr * qi + pi_ * qr
        pr = npr
        c2 = c1 * c1 - s1 * s1
        s2 = 2.0 * c1 * s1
        c4 = c2 * c2 - s2 * s2
        s4 = 2.0 * c2 * s2
        c6 = c4 * c2 - s4 * s2
        s6 = c4 * s2 + s4 * c2
        # ---- rigid-body response H = Ω²/(1 − Ω² + 2iζΩ)
        om = w * wn_inv
        om2 = om * om
        dr = 1.0 - om2
        di = zeta2 * om
        g = om2 / (dr * dr + di * di)
        hr = g * dr
        hi = -g * di
        sr = w * wref_inv
        sr2 = sr * sr
        # ---- whirl e^{iΦ}, Φ = rθ + Φ_mod(t), inside its speed window only
        cw = 0.0
        sw = 0.0
        env = _smoothstep((w - wlo) * wtap_inv + 0.5) * (
            1.0 - _smoothstep((w - whi) * wtap_inv + 0.5)
        )
        if env > 0.0:
            ph = ratio * th + _whirl_mod(t[i], knots, knot0, wdt)
            wj = i - wja
            weps = 0.0
            if wactive and wj < ANCHOR:
                weps = (ph - ph_a) - wj * e1
            if (not wactive) or wj >= ANCHOR or abs(weps) > EPS_MAX:
                wactive = True
                wja = i
                wj = 0
                weps = 0.0
                ph_a = ph
                wzr = math.cos(ph)
                wzi = math.sin(ph)
                e1 = 0.0
                if i + 1 < n:
                    e1 = ratio * theta[i + 1] + _whirl_mod(t[i + 1], knots, knot0, wdt) - ph
                wqr = math.cos(e1)
                wqi = math.sin(e1)
                wpr = 1.0
                wpi = 0.0
            weps2 = weps * weps
            wer = 1.0 - 0.5 * weps2 + weps2 * weps2 / 24.0
            wei = weps * (1.0 - weps2 / 6.0)
            tr = wpr * wer - wpi * wei
            ti = wpr * wei + wpi * wer
            cw = env * (wzr * tr - wzi * ti)
            sw = env * (wzr * ti + wzi * tr)
            nw = wpr * wqr - wpi * wqi
            wpi = wpr * wqi + wpi * wqr
            wpr = nw
        else:
            wactive = False
        for r in range(4):
            k1r = tab[r, C_K1R]
            k1i = tab[r, C_K1I]
            p1r = k1r * hr - k1i * hi + tab[r, C_R1R]
            p1i = k1r * hi + k1i * hr + tab[r, C_R1I]
            p2r = tab[r, C_K2R] * sr2 + tab[r, C_R2R]
            p2i = tab[r, C_K2I] * sr2 + tab[r, C_R2I]
            disp = (
                (p1r * c1 - p1i * s1)
                + (p2r * c2 - p2i * s2)
                + sr2 * (tab[r, C_K6R] * c6 - tab[r, C_K6I] * s6)
                + (tab[r, C_WR] * cw - tab[r, C_WI] * sw)
                + (tab[r, C_DC2] * sr2 + tab[r, C_DC1] * sr)
            )
            out[r, i] = tab[r, C_REST] + tab[r, C_SLOPE] * disp
        # ---- tach: band-limited edges at θ ≡ 0 and θ ≡ 2π·duty
        pulse = 0.0
        if w > 0.0:
            phi = th - two_pi * math.floor(th * inv_two_pi)
            a = phi if phi < half_win else phi - two_pi
            inv = 1.0 / (w * edge)
            inv_f = 1.0 / (w * fall)
            pulse = _edge(a * inv + u0, u0) - _edge((a - duty) * inv_f + 0.5, 0.5)
            if faults:
                krev = int(math.floor((th - a) * inv_two_pi + 0.5))
                if missing[krev - rev0] != 0:
                    pulse = 0.0
                kb = int(math.floor(th * inv_two_pi))
                if double[kb - rev0] != 0:
                    b = phi - xoff
                    pulse += _edge(b * inv + u0, u0) - _edge((b - xw) * inv_f + 0.5, 0.5)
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


def synthesise(
    model: RotorModel, t: np.ndarray, theta: np.ndarray, omega: np.ndarray, out: np.ndarray
) -> None:
    """Noise-free, unclipped volts of every channel into ``out`` (compiled kernel).

    ``out`` has shape ``(n_channels, t.size)``; rows 0–3 the probes FH FV RH RV,
    row 4 the tach, further rows (spares) are zeroed.
    """
    if out.shape[0] < 5 or out.shape[1] != t.size:
        raise ValueError(f"out must have shape (>=5, {t.size}), got {out.shape}")
    cache = getattr(model, "_packed", None)
    if cache is None:
        cache = pack(model)
        model._packed = cache  # type: ignore[attr-defined]
    p, tab = cache
    knots, knot0, missing, double, rev0 = _patterns(model, t, theta)
    _synth_kernel(t, theta, omega, p, tab, knots, knot0, missing, double, rev0, out)


def synthesise_plain(
    model: RotorModel, t: np.ndarray, theta: np.ndarray, omega: np.ndarray, out: np.ndarray
) -> None:
    """:func:`synthesise` run through the kernel's plain-Python twin (slow; tests)."""
    p, tab = pack(model)
    knots, knot0, missing, double, rev0 = _patterns(model, t, theta)
    _synth_kernel.py_func(t, theta, omega, p, tab, knots, knot0, missing, double, rev0, out)


def synthesise_reference(
    model: RotorModel, t: np.ndarray, theta: np.ndarray, omega: np.ndarray, out: np.ndarray
) -> None:
    """Same as :func:`synthesise` with the vectorised formulas of :mod:`hardware_mock.response`."""
    disp = model.displacement_m(t, theta, omega)
    for r, pc in enumerate(model.probes):
        out[r] = model.probe_volts(disp[pc.role], r)
    out[4] = model.tach_volts(theta, omega)
    out[5:] = 0.0


@njit(cache=True)
def _add_bank_noise(
    out: np.ndarray, bank: np.ndarray, o1: np.ndarray, o2: np.ndarray, sigma: np.ndarray
) -> None:
    """``out[c, j] += σ_c (bank[o1_c + j] + bank[o2_c + n − 1 − j]) / √2`` (one pass)."""
    n = out.shape[1]
    for c in range(out.shape[0]):
        s = sigma[c] * math.sqrt(0.5)
        if s == 0.0:
            continue
        a = o1[c]
        last = o2[c] + n - 1
        for j in range(n):
            out[c, j] += s * (bank[a + j] + bank[last - j])


def add_bank_noise(
    out: np.ndarray, bank: np.ndarray, o1: np.ndarray, o2: np.ndarray, sigma: np.ndarray
) -> None:
    """Add one tile of bank noise to every row of ``out`` in place (see :mod:`hardware_mock.rig`)."""
    o1 = np.asarray(o1, dtype=np.int64)
    o2 = np.asarray(o2, dtype=np.int64)
    sigma = np.asarray(sigma, dtype=np.float64)
    n = out.shape[1]
    if not (o1.shape == o2.shape == sigma.shape == (out.shape[0],)):
        raise ValueError(f"o1, o2, sigma must have shape ({out.shape[0]},)")
    if np.any(o1 < 0) or np.any(o2 < 0) or max(o1.max(), o2.max()) + n > bank.size:
        raise ValueError(f"noise windows + {n} samples fall outside the bank ({bank.size})")
    _add_bank_noise(out, bank, o1, o2, sigma)
