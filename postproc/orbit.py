"""Orbits: the nX ellipse of an orthogonal probe pair, filtered and raw orbits.

Conventions (docs/postproc-process.md, "Methods", the measurement convention of
:mod:`postproc.sync`): a probe's order-n component is
``x(t) = X cos(nθ(t) + φx)`` with θ the rotor angle, 0 at each tach rising
edge, and ``φx`` the measured phase (negative = lag).  Writing
``x = xc cos nθ + xs sin nθ`` (and likewise for y)::

    xc = X cos φx,  xs = −X sin φx,  yc = Y cos φy,  ys = −Y sin φy
    A = (xc² + yc² + xs² + ys²) / 2
    B = (xc² + yc² − xs² − ys²) / 2
    C = xc·xs + yc·ys
    major = sqrt(A + sqrt(B² + C²)),  minor = sqrt(A − sqrt(B² + C²))

(Childs, *Turbomachinery Rotordynamics*, 1993).  Precession is forward (in the
direction of rotation, +X toward +Y) when ``xc·ys − xs·yc > 0``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike


@dataclass(frozen=True)
class Ellipse:
    """The ellipse(s) traced by one order of an orthogonal probe pair.

    Scalars for scalar inputs of :func:`ellipse`, arrays (the inputs'
    broadcast shape) for array inputs.

    Attributes
    ----------
    major, minor
        Semi-axes (0-peak amplitudes) in the units of the inputs; ``minor >= 0``.
    precession
        ``xc·ys − xs·yc``, signed (units²); 0 = straight line.
    angle_rad
        Direction of the major axis from +X toward +Y, in (−π/2, π/2].
    """

    major: Any
    minor: Any
    precession: Any
    angle_rad: Any

    @property
    def forward(self) -> Any:
        """Forward precession (``xc·ys − xs·yc > 0``); a straight line is not forward."""
        out = np.asarray(self.precession) > 0
        return bool(out) if out.ndim == 0 else out

    @property
    def direction(self) -> Any:
        """``"forward"``, ``"backward"`` or ``"line"`` (an array of them for arrays)."""
        prec = np.asarray(self.precession)
        scale = np.asarray(self.major) ** 2
        with np.errstate(invalid="ignore"):
            line = (scale == 0) | (np.abs(prec) <= 1e-12 * scale)
        out = np.where(line, "line", np.where(prec > 0, "forward", "backward"))
        return str(out) if out.ndim == 0 else out


def ellipse(x_amp: ArrayLike, phase_x_rad: ArrayLike, y_amp: ArrayLike,
            phase_y_rad: ArrayLike) -> Ellipse:
    """Major/minor semi-axes, precession and major-axis angle of one order (Childs).

    Array-first: every argument may be an array (broadcast together); NaN
    inputs give NaN outputs.

    Parameters
    ----------
    x_amp, phase_x_rad
        0-peak amplitude and measured phase of the horizontal (X) probe.
    y_amp, phase_y_rad
        The same for the vertical (Y) probe of the same plane.

    Returns
    -------
    Ellipse

    Examples
    --------
    A forward circle of radius 2: x = 2 cos θ, y = 2 sin θ = 2 cos(θ − 90°).

    >>> e = ellipse(2.0, 0.0, 2.0, -np.pi / 2)
    >>> round(e.major, 12), round(e.minor, 12), e.forward
    (2.0, 2.0, True)

    A line at 45°: both probes in phase with equal amplitudes.

    >>> round(float(np.degrees(ellipse(1.0, 0.3, 1.0, 0.3).angle_rad)), 9)
    45.0
    """
    xa, px = np.asarray(x_amp, dtype=np.float64), np.asarray(phase_x_rad, dtype=np.float64)
    ya, py = np.asarray(y_amp, dtype=np.float64), np.asarray(phase_y_rad, dtype=np.float64)
    return _childs(xa * np.cos(px), -xa * np.sin(px), ya * np.cos(py), -ya * np.sin(py))


def _childs(xc: np.ndarray, xs: np.ndarray, yc: np.ndarray, ys: np.ndarray) -> Ellipse:
    """The ellipse from the cosine/sine coefficients (module notes), array-first."""
    a = (xc * xc + yc * yc + xs * xs + ys * ys) / 2.0
    b = (xc * xc + yc * yc - xs * xs - ys * ys) / 2.0
    c = xc * xs + yc * ys
    r = np.hypot(b, c)
    major = np.sqrt(a + r)
    minor = np.sqrt(np.maximum(a - r, 0.0))  # a >= r analytically; clamp rounding
    prec = xc * ys - xs * yc
    # Direction of the major axis: the point (x, y) at the angle nθ* that maximises
    # x² + y²; 2nθ* = atan2(C, B).
    t = 0.5 * np.arctan2(c, b)
    ct, st = np.cos(t), np.sin(t)
    with np.errstate(invalid="ignore"):
        ang = np.arctan2(yc * ct + ys * st, xc * ct + xs * st)
        ang = np.where(major > 0, ang, np.where(np.isnan(major), np.nan, 0.0))
        ang = np.where(ang > np.pi / 2, ang - np.pi, np.where(ang <= -np.pi / 2, ang + np.pi, ang))
    if major.ndim == 0:
        return Ellipse(float(major), float(minor), float(prec), float(ang))
    return Ellipse(major, minor, prec, ang)


def ellipse_from_phasors(px: ArrayLike, py: ArrayLike) -> Ellipse:
    """:func:`ellipse` from complex phasors ``A·e^{iφ}`` of X and Y (scalars or arrays).

    ``xc = Re(px)``, ``xs = −Im(px)`` (and likewise for Y): no trigonometry.

    Examples
    --------
    >>> e = ellipse_from_phasors(2.0 + 0j, -2j)   # the forward circle of :func:`ellipse`
    >>> round(e.major, 12), round(e.minor, 12), e.forward
    (2.0, 2.0, True)
    """
    px, py = np.asarray(px, dtype=np.complex128), np.asarray(py, dtype=np.complex128)
    return _childs(px.real, -px.imag, py.real, -py.imag)


@dataclass(frozen=True)
class Orbit:
    """An orbit (X, Y) over one or more revolutions with its keyphasor marks.

    Attributes
    ----------
    t_s
        Time of each point from the recording start (filtered orbits from
        phasors: time of one revolution at the given speed, from the edge).
    x, y
        Displacement along +X and +Y, units of the input.
    key_t_s
        Times of the tach rising edges inside the orbit.
    key_index
        Sample index (fractional) of each edge within the orbit arrays.
    key_x, key_y
        Orbit point at each edge (linear interpolation between samples).
    kind
        ``"raw"`` or ``"filtered"`` (with the orders in ``orders``).
    orders
        Orders summed into a filtered orbit; empty for raw.
    """

    t_s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    key_t_s: np.ndarray
    key_index: np.ndarray
    key_x: np.ndarray
    key_y: np.ndarray
    kind: str
    orders: tuple[float, ...] = ()


def filtered_orbit(
    phasors_x: Mapping[float, complex],
    phasors_y: Mapping[float, complex],
    *,
    orders: tuple[float, ...] = (1.0,),
    speed_hz: float = 1.0,
    revs: int = 1,
    points_per_rev: int = 360,
) -> Orbit:
    """Orbit rebuilt from nX phasors, ``x(θ) = Σ Re(P_n e^{inθ})``.

    The keyphasor (θ = 0, tach rising edge) is the first point of each
    revolution.  Sub-synchronous orders (0.5X) repeat every two revolutions,
    so ask for ``revs=2`` to see them close.

    Parameters
    ----------
    phasors_x, phasors_y
        Complex phasors by order (measurement convention), e.g.
        ``{1: SyncResult.phasors[1].complex}``.
    orders
        Orders to sum; each must be present in both mappings.
    speed_hz
        Rotor speed used only to put a time axis on the points (> 0).
    revs, points_per_rev
        Length and resolution of the orbit.

    Examples
    --------
    >>> o = filtered_orbit({1: 1.0 + 0j}, {1: -1j})   # forward unit circle
    >>> round(float(o.key_x[0]), 9), round(float(o.key_y[0]), 9)
    (1.0, 0.0)
    """
    if revs < 1 or points_per_rev < 4:
        raise ValueError(f"revs must be >= 1 and points_per_rev >= 4, got {revs}, {points_per_rev}")
    if not (np.isfinite(speed_hz) and speed_hz > 0):
        raise ValueError(f"speed_hz must be > 0 and finite, got {speed_hz}")
    for n in orders:
        if n not in phasors_x or n not in phasors_y:
            raise ValueError(f"order {n} missing from the phasors (have {sorted(phasors_x)})")
    theta = 2 * np.pi * np.arange(revs * points_per_rev + 1) / points_per_rev
    x = np.zeros_like(theta)
    y = np.zeros_like(theta)
    for n in orders:
        e = np.exp(1j * n * theta)
        x += np.real(complex(phasors_x[n]) * e)
        y += np.real(complex(phasors_y[n]) * e)
    t = theta / (2 * np.pi * speed_hz)
    key_idx = np.arange(revs + 1, dtype=np.float64) * points_per_rev
    ki = key_idx.astype(int)
    return Orbit(
        t_s=t, x=x, y=y, key_t_s=t[ki], key_index=key_idx, key_x=x[ki], key_y=y[ki],
        kind="filtered", orders=tuple(float(n) for n in orders),
    )


def raw_orbit(
    x: np.ndarray,
    y: np.ndarray,
    fs: float,
    edges_s: np.ndarray,
    *,
    revs: int = 1,
    first_edge: int = 0,
    t0_s: float = 0.0,
    remove_mean: bool = True,
) -> Orbit:
    """The measured orbit from one tach edge over ``revs`` revolutions.

    Parameters
    ----------
    x, y
        Probe samples of one plane (same length).
    fs
        Sample rate, Hz.
    edges_s
        Tach rising-edge times from the first sample, seconds (sub-sample).
    revs
        Revolutions to include; needs ``first_edge + revs`` edges.
    first_edge
        Which edge to start from.
    t0_s
        Time of the first sample from the recording start (for ``t_s``).
    remove_mean
        Subtract the mean of each signal over the orbit span (so the orbit is
        centred; the mean position belongs to the centerline).

    Returns
    -------
    Orbit
        Samples from the last sample at or before the starting edge to the first
        sample at or after the closing edge, with every edge in the span marked.

    Raises
    ------
    ValueError
        If there are not enough edges inside the signal.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.shape != y.shape or x.ndim != 1:
        raise ValueError(f"x and y must be 1-D of equal length, got {x.shape} and {y.shape}")
    edges = np.asarray(edges_s, dtype=np.float64)
    last = first_edge + revs
    if revs < 1 or first_edge < 0 or last >= edges.size:
        raise ValueError(
            f"raw_orbit needs edges {first_edge}..{last} but only {edges.size} tach edges were given"
        )
    e = edges[first_edge : last + 1] * fs  # fractional sample positions
    i0 = max(int(np.floor(e[0])), 0)
    i1 = min(int(np.ceil(e[-1])) + 1, x.size)
    if i0 >= x.size or i1 - i0 < 2:
        raise ValueError("raw_orbit: tach edges fall outside the signal")
    xs = x[i0:i1].copy()
    ys = y[i0:i1].copy()
    if remove_mean:
        xs -= xs.mean()
        ys -= ys.mean()
    n = np.arange(i0, i1, dtype=np.float64)
    inside = e[e <= i1 - 1]
    key_x = np.interp(inside, n, xs)
    key_y = np.interp(inside, n, ys)
    return Orbit(
        t_s=t0_s + n / fs, x=xs, y=ys, key_t_s=t0_s + inside / fs, key_index=inside - i0,
        key_x=key_x, key_y=key_y, kind="raw",
    )
