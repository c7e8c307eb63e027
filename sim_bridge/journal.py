"""Steady film of a plain 360° gas journal and of an infinitely long slider.

Both use the simulator's finite-volume Reynolds scheme (the sparse assembly
:mod:`sim_bridge.film_sparse`, the compiled kernels' reference), so their checks against published and
analytic results (tests/sim_bridge/test_journal.py) check the film solver itself.

Journal convention: the journal is displaced by e = ε C toward θ = 0, so
``H = 1 − ε cos θ``; rotation is +θ. ``load = W / (pa L D)`` and the attitude
angle is measured from the line of centres to the load line, positive with
the rotation (≈ 90° at small Λ, falling toward 0 as Λ grows).

>>> r = plain_journal(1.0, 0.5, 1.0)
>>> 0.2 < r.load < 0.4 and 40.0 < r.attitude_deg < 70.0
True
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse.linalg as spla

from sim_bridge import _kernels as kn
from sim_bridge.film_sparse import assemble_sparse

__all__ = ["JournalResult", "parse_grid", "plain_journal", "slider_pressure"]


@dataclass(frozen=True)
class JournalResult:
    bearing_number: float
    eccentricity: float
    l_over_d: float
    load: float  # W / (pa L D)
    attitude_deg: float
    theta: np.ndarray  # (nt,) rad
    zeta: np.ndarray  # (nz,) Z = z/R from the mid-plane
    pressure: np.ndarray  # (nt, nz) P = p/pa
    iterations: int


def parse_grid(text: str) -> tuple[int, int]:
    """``"72x12"`` → (72, 12); a clear ValueError otherwise."""
    try:
        a, b = text.lower().split("x")
        n, m = int(a), int(b)
    except ValueError:
        raise ValueError(f"--grid must look like NxM, e.g. 72x12 (got {text!r})") from None
    if n < 8 or m < 3:
        raise ValueError(f"--grid needs N >= 8 (theta nodes) and M >= 3 (Z nodes); got {text!r}")
    return n, m


def plain_journal(bearing_number: float, eccentricity: float, l_over_d: float, *,
                  n_theta: int = 72, n_z: int = 12, tol: float = 1e-11,
                  max_iter: int = 100) -> JournalResult:
    """Steady compressible Reynolds solution of a plain journal (θ periodic, half length).

    Parameters
    ----------
    bearing_number : float
        Λ = (6 μ ω / pa)(R/C)² (> 0).
    eccentricity : float
        ε = e/C in [0, 1).
    l_over_d : float
        L/D (> 0).
    n_theta, n_z : int
        Nodes around the journal and over the half length (mid-plane to end).
    """
    if not (bearing_number > 0.0 and math.isfinite(bearing_number)):
        raise ValueError(f"bearing_number must be finite and > 0 (got {bearing_number})")
    if not 0.0 <= eccentricity < 1.0:
        raise ValueError(f"eccentricity must be in [0, 1) (got {eccentricity})")
    if not (l_over_d > 0.0 and math.isfinite(l_over_d)):
        raise ValueError(f"l_over_d must be finite and > 0 (got {l_over_d})")
    theta = 2.0 * math.pi * np.arange(n_theta) / n_theta
    ze = l_over_d  # Z_end = (L/2)/R = L/D
    zeta = np.linspace(0.0, ze, n_z)
    dth, dz = 2.0 * math.pi / n_theta, ze / (n_z - 1)
    wz = np.full(n_z, dz)
    wz[[0, -1]] *= 0.5
    A = np.outer(np.full(n_theta, dth), wz)
    H = np.repeat((1.0 - eccentricity * np.cos(theta))[:, None], n_z, axis=1)
    P = np.ones_like(H)
    zero = np.zeros_like(H)
    its = 0
    for its in range(1, max_iter + 1):  # noqa: B007
        G, J, _JH, mask = assemble_sparse(P, H, zero, 0.0, 0.0, bearing_number, dth, dz, A,
                                      periodic=True)
        dP = -spla.spsolve(J.tocsc(), G)
        alpha = 1.0
        pu = P[mask]
        while np.min(pu + alpha * dP) <= 0.05 * np.min(pu):
            alpha *= 0.5
        P[mask] = pu + alpha * dP
        if np.max(np.abs(dP)) < tol and alpha == 1.0:
            break
    else:
        raise RuntimeError(f"plain journal Newton did not converge in {max_iter} iterations")
    wx = 2.0 * np.sum(A * (P - 1.0) * np.cos(theta)[:, None])
    wy = 2.0 * np.sum(A * (P - 1.0) * np.sin(theta)[:, None])
    # film force on the journal F = -pa R² (wx, wy); load W = -F; /(pa L D) = |w| / (4 L/D)
    load = math.hypot(wx, wy) / (4.0 * l_over_d)
    attitude = math.degrees(math.atan2(-wy, wx))
    return JournalResult(bearing_number=bearing_number, eccentricity=eccentricity,
                         l_over_d=l_over_d, load=load, attitude_deg=attitude, theta=theta,
                         zeta=zeta, pressure=P, iterations=its)


def slider_pressure(film: Callable[[np.ndarray], np.ndarray], bearing_number: float, span: float,
                    *, n_theta: int = 201, tol: float = 1e-12,
                    max_iter: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """Steady pressure under an infinitely long slider, with the compiled pad kernel.

    ``film(θ)`` gives H on ``0 <= θ <= span``; P = 1 at both ends. The axial
    direction is one control volume with its end at Z = 1e6, so side leakage is
    ~1e-6 of the θ flux (an infinitely long pad).
    """
    theta = np.linspace(0.0, span, n_theta)
    nz = 2
    dth, dz = span / (n_theta - 1), 1e6
    H = np.repeat(np.asarray(film(theta), dtype=float)[:, None], nz, axis=1)
    wt = np.full(n_theta, dth)
    wt[[0, -1]] *= 0.5
    A = np.outer(wt, np.array([0.5 * dz, 0.5 * dz]))
    P = np.ones_like(H)
    zero = np.zeros_like(H)
    dH = np.zeros((n_theta, nz, 4))
    nu = (n_theta - 2) * (nz - 1)
    G, band, jps = np.empty(nu), np.empty((nu, 3)), np.empty((nu, 4))
    for _ in range(max_iter):
        kn.assemble_pad(P, H, zero, 0.0, 0.0, bearing_number, dth, dz, dH, A, G, band, jps)
        rhs = G[:, None].copy()
        kn.band_solve(band, rhs)
        dP = -rhs[:, 0]
        alpha = 1.0
        while np.min(P[1:-1, 0] + alpha * dP) <= 0.0:
            alpha *= 0.5
        P[1:-1, 0] += alpha * dP
        if np.max(np.abs(dP)) < tol:
            return theta, P[:, 0].copy()
    raise RuntimeError(f"slider Newton did not converge in {max_iter} iterations")
