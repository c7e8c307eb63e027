"""Compiled kernels of the tach processing (:mod:`postproc.tach`).

Schmitt trigger and pulse-width clean-up, sub-sample edge interpolation
(linear/cubic start, windowed-sinc Newton refinement), the regular-interval
test and the speed fit over the edges.  The rules of every kernel module are
in :mod:`postproc._kernels`; the twins are in :mod:`postproc._kernels._twins`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from postproc._kernels.linalg import spd_solve

__all__ = [
    "EDGE_HALF_TAPS",
    "STRAIGHT_EDGE",
    "edge_refine",
    "edge_start",
    "interval_median",
    "offset_count_nan",
    "pulse_fit",
    "trigger_rises",
]

EDGE_HALF_TAPS = 8
"""Half-length of the windowed-sinc edge interpolator (16 taps)."""

STRAIGHT_EDGE = 0.02
"""An edge whose second differences around the crossing are below this fraction
of the sample step is straight: its crossing is left to the linear/cubic estimate."""


@njit(cache=True)
def _interp(yw: np.ndarray, s: float, half: int, cmv: np.ndarray, smv: np.ndarray
            ) -> tuple[float, float]:
    """Hann-windowed-sinc interpolant of ``yw`` at ``s`` and its derivative.

    ``yw[j]`` is the sample at offset ``m = j - half + 1`` from the reference
    sample; weights are normalised to sum 1 (exact for constants).  With
    ``d = s - m`` the trigonometry is shared between taps:
    ``sin(πd) = (-1)^m sin(πs)`` and ``cos(πd/half)`` by the angle-sum rule,
    so one iteration costs four trig calls, not sixty-four (``cmv``, ``smv``
    hold ``cos(π m / half)``, ``sin(π m / half)`` per tap).
    """
    sps = math.sin(math.pi * s)
    cps = math.cos(math.pi * s)
    a = math.pi / half
    sa = math.sin(a * s)
    ca = math.cos(a * s)
    sw = 0.0
    swy = 0.0
    sdw = 0.0
    sdwy = 0.0
    for j in range(2 * half):
        m = j - half + 1
        d = s - m
        if abs(d) >= half:
            continue
        sign = 1.0 if m % 2 == 0 else -1.0
        if abs(d) < 1e-12:
            sinc = 1.0
            dsinc = 0.0
        else:
            inv = 1.0 / (math.pi * d)
            sinc = sign * sps * inv
            dsinc = (sign * cps - sinc) * math.pi * inv
        cm = cmv[j]
        sm = smv[j]
        cosx = ca * cm + sa * sm          # cos(a d)
        sinx = sa * cm - ca * sm          # sin(a d)
        h = 0.5 + 0.5 * cosx
        dh = -0.5 * a * sinx
        w = sinc * h
        dw = dsinc * h + sinc * dh
        sw += w
        swy += w * yw[j]
        sdw += dw
        sdwy += dw * yw[j]
    p = swy / sw
    dp = (sdwy * sw - swy * sdw) / (sw * sw)
    return p, dp


@njit(cache=True)
def edge_start(y: np.ndarray, k: np.ndarray, threshold: float) -> np.ndarray:
    """First estimates of threshold crossings between samples ``k - 1`` and ``k``.

    Linear interpolation, then four Newton steps on the 4-point Lagrange
    cubic through ``y[k-2] … y[k+1]``; the linear value is kept where the
    neighbours are missing or NaN or the cubic leaves ``[0, 1]``.  Positions
    are in samples after ``k - 1``.
    """
    n = y.size
    out = np.empty(k.size)
    for e in range(k.size):
        i = k[e]
        y0 = y[i - 1]
        y1 = y[i]
        s_lin = (threshold - y0) / (y1 - y0) if y1 != y0 else 1.0
        if not math.isfinite(s_lin):
            s_lin = 1.0
        s_lin = min(max(s_lin, 0.0), 1.0)
        out[e] = s_lin
        if i < 2 or i + 1 >= n:
            continue
        ym = y[i - 2]
        yp = y[i + 1]
        c0 = y0
        c1 = -ym / 3.0 - y0 / 2.0 + y1 - yp / 6.0
        c2 = ym / 2.0 - y0 + y1 / 2.0
        c3 = -ym / 6.0 + y0 / 2.0 - y1 / 2.0 + yp / 6.0
        s = s_lin
        for _ in range(4):
            p = ((c3 * s + c2) * s + c1) * s + c0 - threshold
            dp = (3.0 * c3 * s + 2.0 * c2) * s + c1
            s = s - p / dp if dp != 0.0 else math.nan
        if math.isfinite(s) and 0.0 <= s <= 1.0:
            out[e] = s
    return out


_NEWTON_DONE = 1e-6
"""Newton step (samples) below which :func:`edge_refine` stops iterating: Newton converges
quadratically from the cubic start, so what the skipped steps would still move is ~1e-12
sample (1e-17 s at 100 kHz); typically three steps instead of four."""


@njit(cache=True)
def edge_refine(y: np.ndarray, k: np.ndarray, s0: np.ndarray, threshold: float,
                half: int) -> np.ndarray:
    """Refine threshold crossings on a band-limited reconstruction of the signal.

    Parameters
    ----------
    y
        Signal samples (float64).
    k
        For each crossing, the first sample above the threshold (int64);
        the crossing lies between ``k - 1`` and ``k``.
    s0
        Starting estimates of the crossing, in samples after ``k - 1``.
    threshold
        Crossing level.
    half
        Half-length of the interpolator (taps ``k-half … k+half-1``).

    Returns
    -------
    ndarray
        Refined positions (samples after ``k - 1``); ``s0`` where the taps
        leave the signal, contain NaN, the edge is straight around the
        crossing (:data:`STRAIGHT_EDGE`), or Newton leaves ``[-0.5, 1.5]``.
    """
    n = y.size
    out = s0.copy()
    yw = np.empty(2 * half)
    cmv = np.empty(2 * half)
    smv = np.empty(2 * half)
    for j in range(2 * half):
        cmv[j] = math.cos(math.pi * (j - half + 1) / half)
        smv[j] = math.sin(math.pi * (j - half + 1) / half)
    for e in range(k.size):
        ref = k[e] - 1
        lo = ref - half + 1
        if lo < 0 or ref + half >= n:
            continue
        finite = True
        for j in range(2 * half):
            v = y[lo + j]
            if not math.isfinite(v):
                finite = False
                break
            yw[j] = v
        if not finite:
            continue
        # a straight edge (second differences of the 4 samples around the
        # crossing below 2 % of the step) is already located exactly by the
        # start estimate; reconstruction would only add the corners' ripple
        slope = abs(yw[half] - yw[half - 1])
        bend = max(abs(yw[half + 1] - 2.0 * yw[half] + yw[half - 1]),
                   abs(yw[half] - 2.0 * yw[half - 1] + yw[half - 2]))
        if bend < STRAIGHT_EDGE * slope:
            continue
        s = s0[e]
        good = True
        for _ in range(4):
            p, dp = _interp(yw, s, half, cmv, smv)
            if dp == 0.0 or not math.isfinite(dp):
                good = False
                break
            step = (p - threshold) / dp
            s -= step
            if abs(step) < _NEWTON_DONE:
                break  # converged: see _NEWTON_DONE
        if good and math.isfinite(s) and -0.5 <= s <= 1.5:
            out[e] = s
    return out


@njit(cache=True)
def offset_count_nan(raw: np.ndarray, offset: float, out: np.ndarray) -> int:
    """``out = raw + offset`` in float64 and the number of NaN samples, one pass.

    The tach's first step (the VI's Offset) with the NaN check folded in.
    Twin: :func:`postproc._kernels._twins.offset_count_nan_py`.
    """
    n_nan = 0
    for s in range(raw.size):
        v = np.float64(raw[s]) + offset
        out[s] = v
        if v != v:
            n_nan += 1
    return n_nan


_SKIP = 16
"""Samples :func:`trigger_rises` tests at once for a possible state change."""


@njit(cache=True)
def trigger_rises(y: np.ndarray, threshold: float, hysteresis: float, min_samples: float
                  ) -> tuple[np.ndarray, int, int, int]:
    """Schmitt trigger, minimum pulse width and rising edges in one pass.

    Same rules as :func:`trigger_rises_py`: the state goes high when
    ``y > threshold`` and low when ``y <= threshold − hysteresis`` (NaN
    holds it; low before the first decision); interior high runs shorter
    than ``min_samples`` are dropped, then interior low gaps shorter than it
    between the remaining runs are bridged.

    Returns
    -------
    rises, n_runs, first_state, first_stop
        Indices ``k >= 1`` where the cleaned state goes high (``y[k-1]`` is
        the last low sample), the number of high runs after cleaning, the
        cleaned state at sample 0 (1 = high) and the end (exclusive) of the
        first high run (-1 if there is none).
    """
    n = y.size
    starts = np.empty(n // 2 + 1, dtype=np.int64)
    stops = np.empty(n // 2 + 1, dtype=np.int64)
    nr = 0
    state = False
    lo_level = threshold - hysteresis
    s = 0
    while s < n:
        # skip whole blocks that cannot change the state (a NaN never does): the
        # block test is branch-free and vectorises, the per-sample loop is not
        while s + _SKIP <= n:
            blk = y[s:s + _SKIP]
            hit = 0
            if state:
                for t in range(_SKIP):
                    hit += blk[t] <= lo_level
            else:
                for t in range(_SKIP):
                    hit += blk[t] > threshold
            if hit:
                break
            s += _SKIP
        # sample by sample up to the state change (or the end of the block)
        stop = min(s + _SKIP, n)
        while s < stop:
            v = y[s]
            if v > threshold:
                if not state:
                    starts[nr] = s
                    state = True
                    s += 1
                    break
            elif v <= lo_level:
                if state:
                    stops[nr] = s
                    nr += 1
                    state = False
                    s += 1
                    break
            s += 1
    if state:
        stops[nr] = n
        nr += 1
    # drop short interior high runs
    keep = 0
    for j in range(nr):
        a = starts[j]
        b = stops[j]
        if min_samples > 0 and a > 0 and b < n and (b - a) < min_samples:
            continue
        starts[keep] = a
        stops[keep] = b
        keep += 1
    nr = keep
    # bridge short interior low gaps
    if min_samples > 0 and nr > 1:
        keep = 0
        for j in range(1, nr):
            if starts[j] - stops[keep] < min_samples:
                stops[keep] = stops[j]
            else:
                keep += 1
                starts[keep] = starts[j]
                stops[keep] = stops[j]
        nr = keep + 1
    first = 1 if (nr > 0 and starts[0] == 0) else 0
    count = nr - first
    rises = np.empty(count, dtype=np.int64)
    for j in range(count):
        rises[j] = starts[j + first]
    stop0 = stops[0] if nr > 0 else -1
    return rises, nr, first, stop0


@njit(cache=True)
def interval_median(times: np.ndarray, tol: float) -> tuple[float, bool]:
    """Median of the intervals between ``times`` and whether all lie within ``(1 ± tol)`` of it.

    The fast path of the tach edge cleaning (no missing, no extra pulse) in one
    call; ``times`` has at least two entries.
    """
    d = np.diff(times)
    period = np.median(d)
    regular = True
    lo = (1.0 - tol) * period
    hi = (1.0 + tol) * period
    for v in d:
        if not (v > lo and v < hi):
            regular = False
            break
    return period, regular


@njit(cache=True)
def pulse_fit(t: np.ndarray, r: np.ndarray) -> tuple[float, float]:
    """Mean speed and speed change across a window from its cleaned tach edges.

    ``t`` edge times (s), ``r`` their revolution numbers (int64), at least
    two edges.  The speed is revolutions / time between the first and last
    edge; the change (Hz, last minus first edge) is from the quadratic
    ``t(k) = c0 + c1 v + c2 v²``, ``v = (k − k_mid) / k_span``, fitted by least
    squares (speed = 1 / (dt/dk)); NaN with fewer than three edges.
    Twin: :func:`postproc._kernels._twins.pulse_fit_py`.
    """
    n = t.size
    span = t[n - 1] - t[0]
    r0 = float(r[0])
    r1 = float(r[n - 1])
    speed = (r1 - r0) / span if span > 0 else math.nan
    change = math.nan
    if n >= 3 and span > 0:
        k_span = max(r1 - r0, 1.0)
        mid = 0.5 * (r0 + r1)
        a = np.zeros((3, 3))
        b = np.zeros((3, 1))
        for i in range(n):
            v = (float(r[i]) - mid) / k_span
            row0 = 1.0
            row1 = v
            row2 = v * v
            y = t[i] - t[0]
            a[0, 0] += row0 * row0
            a[0, 1] += row0 * row1
            a[0, 2] += row0 * row2
            a[1, 1] += row1 * row1
            a[1, 2] += row1 * row2
            a[2, 2] += row2 * row2
            b[0, 0] += row0 * y
            b[1, 0] += row1 * y
            b[2, 0] += row2 * y
        a[1, 0] = a[0, 1]
        a[2, 0] = a[0, 2]
        a[2, 1] = a[1, 2]
        c = spd_solve(a, b)
        v0 = (r0 - mid) / k_span
        v1 = (r1 - mid) / k_span
        dtdk0 = (c[1, 0] + 2.0 * c[2, 0] * v0) / k_span
        dtdk1 = (c[1, 0] + 2.0 * c[2, 0] * v1) / k_span
        change = 1.0 / dtdk1 - 1.0 / dtdk0
    return speed, change
