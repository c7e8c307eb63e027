"""Baseline subtraction and slow-roll compensation (docs/postproc-process.md, "Methods").

Both are complex-phasor subtractions, probe by probe and order by order:
``R_added(ω) = R_with(ω) − R_baseline(ω)`` with phasors ``A·e^{iφ}`` in the
measurement convention of :mod:`postproc.sync`.

Pairing by speed (baseline subtraction)
---------------------------------------
Two coast-downs are never sampled at identical speeds, so every test point
is paired with the baseline explicitly (:func:`pair_by_speed`):

1. ``"interpolate"`` (default): when two adjacent baseline points (sorted by
   speed) bracket the test speed and **both** lie within ``tolerance_rpm`` of
   it (so they are at most 2 × tolerance apart), the baseline phasor is
   interpolated linearly in speed (real and imaginary parts).  Why: a
   continuously recorded baseline has points every few tens to hundreds of
   rpm; interpolating removes the bias of a nearest-point mismatch (the
   phasor turns fastest at the critical speed), while the tolerance on both
   sides keeps it from bridging a gap in which the response could have done
   anything.
2. Otherwise the **nearest** baseline point is used if it lies within
   ``tolerance_rpm`` (``method="nearest"`` makes this the only rule — what
   the old program did, data matched within ~100 rpm).
3. Otherwise the pair is **refused**: the result is NaN and the reason names
   the test speed, the nearest baseline speed and the tolerance.

The batch driver (:func:`subtract_by_direction`) also pairs run-up points only
with run-up (or steady) baseline points and coast-down with coast-down,
judged from the speed change across each window.

``speed_mismatch_rpm`` is always ``test speed − nearest baseline speed``
(signed), so a user sees how far apart the two runs were even where the
interpolation absorbed it.

Slow-roll compensation
----------------------
:func:`slow_roll_phasor` takes the vector mean of the phasors measured in a
low-speed band (the rotor's runout plus electrical runout there), and
:func:`slow_roll_compensate` subtracts it from every snapshot.  On this rig
lift-off is at 6–10 krpm, so a clean slow-roll phasor is hard to get; baseline
subtraction was used instead.  Both are offered.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

Pairing = Literal["interpolate", "nearest"]

DEFAULT_TOLERANCE_RPM = 500.0
"""Default pairing tolerance.  The old data matched within ~100 rpm with
manual snapshots; a continuous baseline split into 0.2 s windows has points
480–550 rpm apart at 120 krpm (τ = 44–50 s), so ±500 rpm lets every test
speed find a bracketing pair (spacing ≤ 2 × tolerance) while still refusing
real gaps.  Near the critical speed the same baseline has points ~80 rpm
apart, so the mismatch there is small whatever the tolerance."""


@dataclass(frozen=True)
class BaselineMatch:
    """How each test point was paired with the baseline (arrays over test points).

    Attributes
    ----------
    phasor
        Baseline phasor at each test speed (NaN where refused).
    mismatch_rpm
        Test speed − nearest valid baseline speed, rpm (NaN if none).
    base_speed_rpm
        Speed of the nearest valid baseline point used, rpm.
    method
        ``"interpolate"``, ``"nearest"`` or ``"refused"`` per point.
    reason
        Empty when paired, else why not.
    """

    phasor: np.ndarray
    mismatch_rpm: np.ndarray
    base_speed_rpm: np.ndarray
    method: tuple[str, ...]
    reason: tuple[str, ...]

    @property
    def ok(self) -> np.ndarray:
        """True where a baseline phasor was found."""
        return np.array([m != "refused" for m in self.method], dtype=bool)


def pair_by_speed(
    test_speed_hz: np.ndarray,
    base_speed_hz: np.ndarray,
    base_phasor: np.ndarray,
    *,
    tolerance_rpm: float = DEFAULT_TOLERANCE_RPM,
    method: Pairing = "interpolate",
) -> BaselineMatch:
    """Baseline phasor at each test speed (see the module notes for the rule).

    Parameters
    ----------
    test_speed_hz
        Speeds of the test points, Hz (NaN = no speed -> refused).
    base_speed_hz, base_phasor
        Baseline speeds (Hz) and complex phasors; points where either is not
        finite are ignored.
    tolerance_rpm
        Largest allowed distance between a test speed and a baseline point used.
    method
        ``"interpolate"`` (default) or ``"nearest"``.

    Examples
    --------
    >>> m = pair_by_speed(np.array([1000.0]), np.array([999.0, 1002.0]),
    ...                   np.array([1.0 + 0j, 4.0 + 0j]))
    >>> complex(m.phasor[0]), m.method[0], float(m.mismatch_rpm[0])
    ((2+0j), 'interpolate', 60.0)
    """
    if method not in ("interpolate", "nearest"):
        raise ValueError(f"pairing method {method!r} is not one of ('interpolate', 'nearest')")
    if not (np.isfinite(tolerance_rpm) and tolerance_rpm >= 0):
        raise ValueError(f"tolerance_rpm must be >= 0 and finite, got {tolerance_rpm}")
    ts = np.asarray(test_speed_hz, dtype=np.float64) * 60.0
    bs = np.asarray(base_speed_hz, dtype=np.float64) * 60.0
    bp = np.asarray(base_phasor, dtype=np.complex128)
    if bs.shape != bp.shape:
        raise ValueError(f"base_speed_hz {bs.shape} and base_phasor {bp.shape} differ in shape")
    good = np.isfinite(bs) & np.isfinite(bp.real) & np.isfinite(bp.imag)
    bs, bp = bs[good], bp[good]
    order = np.argsort(bs, kind="stable")
    bs, bp = bs[order], bp[order]

    n = ts.size
    out = np.full(n, np.nan + 0j)
    mism = np.full(n, np.nan)
    used = np.full(n, np.nan)
    meth: list[str] = []
    why: list[str] = []
    for i, s in enumerate(ts):
        if not np.isfinite(s):
            meth.append("refused")
            why.append("test point has no speed")
            continue
        if bs.size == 0:
            meth.append("refused")
            why.append("baseline has no valid point for this channel/order")
            continue
        j = int(np.argmin(np.abs(bs - s)))
        mism[i] = s - bs[j]
        used[i] = bs[j]
        k = int(np.searchsorted(bs, s, side="right"))  # bs[k-1] <= s < bs[k]
        if (method == "interpolate" and 0 < k < bs.size
                and s - bs[k - 1] <= tolerance_rpm and bs[k] - s <= tolerance_rpm):
            lo, hi = bs[k - 1], bs[k]
            w = 0.0 if hi == lo else (s - lo) / (hi - lo)
            out[i] = (1 - w) * bp[k - 1] + w * bp[k]
            meth.append("interpolate")
            why.append("")
        elif abs(s - bs[j]) <= tolerance_rpm:
            out[i] = bp[j]
            meth.append("nearest")
            why.append("")
        else:
            meth.append("refused")
            if s < bs[0] or s > bs[-1]:
                why.append(
                    f"{s:.0f} rpm is outside the baseline's speed range {bs[0]:.0f}-{bs[-1]:.0f} rpm"
                    f" (tolerance ±{tolerance_rpm:.0f} rpm)"
                )
            else:
                why.append(
                    f"no baseline point within ±{tolerance_rpm:.0f} rpm of {s:.0f} rpm"
                    f" (nearest {bs[j]:.0f} rpm)"
                )
    return BaselineMatch(out, mism, used, tuple(meth), tuple(why))


def subtract_baseline(
    test_speed_hz: np.ndarray,
    test_phasor: np.ndarray,
    base_speed_hz: np.ndarray,
    base_phasor: np.ndarray,
    *,
    tolerance_rpm: float = DEFAULT_TOLERANCE_RPM,
    method: Pairing = "interpolate",
) -> tuple[np.ndarray, BaselineMatch]:
    """``R_with − R_baseline`` at each test point, with the pairing used.

    Returns
    -------
    phasor, match
        The difference (NaN where the pairing was refused) and the
        :class:`BaselineMatch` that explains it.

    Examples
    --------
    >>> d, m = subtract_baseline(np.array([500.0]), np.array([3 + 1j]),
    ...                          np.array([500.0]), np.array([1 + 1j]))
    >>> complex(d[0])
    (2+0j)
    """
    tp = np.asarray(test_phasor, dtype=np.complex128)
    m = pair_by_speed(test_speed_hz, base_speed_hz, base_phasor,
                      tolerance_rpm=tolerance_rpm, method=method)
    if tp.shape != m.phasor.shape:
        raise ValueError(f"test_phasor {tp.shape} and test_speed_hz {m.phasor.shape} differ in shape")
    return tp - m.phasor, m


def slow_roll_phasor(
    speed_hz: np.ndarray, phasor: np.ndarray, band_hz: tuple[float, float]
) -> tuple[complex, int]:
    """Vector mean of the phasors measured in a slow-roll speed band.

    Returns
    -------
    phasor, n
        The mean (NaN if no valid point lies in the band) and the points used.
    """
    s = np.asarray(speed_hz, dtype=np.float64)
    p = np.asarray(phasor, dtype=np.complex128)
    lo, hi = band_hz
    sel = np.isfinite(s) & np.isfinite(p.real) & np.isfinite(p.imag) & (s >= lo) & (s <= hi)
    if not sel.any():
        return complex(np.nan, np.nan), 0
    return complex(p[sel].mean()), int(sel.sum())


def slow_roll_compensate(phasor: np.ndarray, slow_roll: complex) -> np.ndarray:
    """Subtract the slow-roll phasor from every phasor (same channel and order)."""
    return np.asarray(phasor, dtype=np.complex128) - complex(slow_roll)


def run_direction(speed_hz: np.ndarray, speed_change_hz: np.ndarray, rel: float = 1e-3) -> np.ndarray:
    """+1 run-up, −1 coast-down, 0 steady (``|change| ≤ rel × speed`` or unknown), per point.

    Examples
    --------
    >>> run_direction(np.array([1000.0, 1000.0, 1000.0]), np.array([5.0, -5.0, 0.5])).tolist()
    [1, -1, 0]
    """
    s = np.asarray(speed_hz, dtype=np.float64)
    ch = np.asarray(speed_change_hz, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        moving = np.isfinite(ch) & np.isfinite(s) & (np.abs(ch) > rel * s)
    return np.where(moving, np.sign(ch), 0.0).astype(np.int64)


def subtract_by_direction(
    test_speed_hz: np.ndarray,
    test_direction: np.ndarray,
    test_phasor: np.ndarray,
    base_speed_hz: np.ndarray,
    base_direction: np.ndarray,
    base_phasor: np.ndarray,
    *,
    tolerance_rpm: float = DEFAULT_TOLERANCE_RPM,
    method: Literal["interpolate", "nearest"] = "interpolate",
) -> tuple[np.ndarray, BaselineMatch]:
    """:func:`subtract_baseline` pairing run-up with run-up and coast-down with coast-down.

    A window swept through quickly is smeared differently each way, so a
    run-up test point (direction +1, :func:`run_direction`) is paired only
    with run-up or steady baseline points, a coast-down point (−1) with
    coast-down or steady ones, a steady point (0) with any.
    """
    ts = np.asarray(test_speed_hz, dtype=np.float64)
    tp = np.asarray(test_phasor, dtype=np.complex128)
    diff = np.full(ts.size, np.nan + 0j)
    bph = np.full(ts.size, np.nan + 0j)
    mism = np.full(ts.size, np.nan)
    used = np.full(ts.size, np.nan)
    meth = ["refused"] * ts.size
    why = ["test point has no speed"] * ts.size
    for sign in (-1, 0, 1):
        sel = np.flatnonzero(test_direction == sign)
        if sel.size == 0:
            continue
        ok_base = (base_direction == sign) | (base_direction == 0) | (sign == 0)
        d, m = subtract_baseline(ts[sel], tp[sel], base_speed_hz[ok_base], base_phasor[ok_base],
                                 tolerance_rpm=tolerance_rpm, method=method)
        diff[sel], bph[sel], mism[sel], used[sel] = d, m.phasor, m.mismatch_rpm, m.base_speed_rpm
        for j, i in enumerate(sel):
            meth[i], why[i] = m.method[j], m.reason[j]
    return diff, BaselineMatch(bph, mism, used, tuple(meth), tuple(why))
