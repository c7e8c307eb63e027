"""Edge and window shapes of the simulated rig's signals (vectorised numpy).

Their scalar forms, compiled, are in :mod:`hardware_mock._kernels.synth`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["RiseShape", "edge_shape", "rise_shape", "smoothstep"]


def smoothstep(x: np.ndarray) -> np.ndarray:
    """Cubic smoothstep ``3x² − 2x³`` on [0, 1], clamped outside."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


@dataclass(frozen=True)
class RiseShape:
    """Constants of the tach's rising edge (see :func:`rise_shape`).

    ``p`` level fraction at the true edge, ``slope`` (1/s) of the straight
    core, ``core`` its half-width (s), ``t_low`` / ``t_high`` the durations of
    the parabolic blends below and above it (s).
    """

    p: float
    slope: float
    core: float
    t_low: float
    t_high: float

    @classmethod
    def make(cls, p: float, rise_s: float, core_s: float) -> RiseShape:
        """Edge of total duration ``rise_s`` crossing ``p`` mid-way along a straight core."""
        slope = 2.0 / (rise_s + 2.0 * core_s)
        lo = p - slope * core_s
        hi = 1.0 - p - slope * core_s
        if lo <= 0.0 or hi <= 0.0:
            raise ValueError(
                f"tach edge: a straight core of ±{core_s:g} s does not fit a {rise_s:g} s rise "
                f"crossing the reference at {p:.3f} of the swing; lengthen tach_edge_s or "
                f"shorten tach_edge_linear_s"
            )
        return cls(p, slope, core_s, 2.0 * lo / slope, 2.0 * hi / slope)

    @property
    def before_s(self) -> float:
        """How long before the true edge the rise starts."""
        return self.core + self.t_low

    @property
    def after_s(self) -> float:
        """How long after the true edge the rise ends."""
        return self.core + self.t_high


def rise_shape(tau: np.ndarray, r: RiseShape) -> np.ndarray:
    """Rising tach edge 0 → 1 vs time ``tau`` (s) from the true edge (level ``r.p`` at 0).

    Straight (``p + slope·τ``) for ``|τ| ≤ core``, parabolic blends to 0 and 1
    (continuous slope), 0 before ``−core − t_low`` and 1 after ``core + t_high``.
    """
    tau = np.asarray(tau, dtype=np.float64)
    lo = tau + (r.core + r.t_low)
    hi = (r.core + r.t_high) - tau
    return np.where(
        tau <= -r.core,
        np.where(lo > 0.0, (0.5 * r.slope / r.t_low) * lo * lo, 0.0),
        np.where(
            tau < r.core,
            r.p + r.slope * tau,
            np.where(hi > 0.0, 1.0 - (0.5 * r.slope / r.t_high) * hi * hi, 1.0),
        ),
    )


def edge_shape(x: np.ndarray, p: float) -> np.ndarray:
    """Smooth edge from 0 to 1 over ``x`` in [0, 1], crossing ``p`` at ``x = p``.

    Two cubic halves, ``p·q(x/p)`` below and ``1 − (1−p)·q((1−x)/(1−p))``
    above, with ``q(y) = 1.5y² − 0.5y³``: zero slope at both ends, the same
    slope (1.5) on both sides of ``x = p`` and zero curvature there.  The
    tach's falling edge uses it with ``p = 0.5`` (a symmetric S-curve); the
    rising edge, whose crossing instant is the phase reference, uses
    :func:`rise_shape`.
    """
    x = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)
    lo = x / p
    hi = (1.0 - x) / (1.0 - p)
    return np.where(
        x < p,
        p * lo * lo * (1.5 - 0.5 * lo),
        1.0 - (1.0 - p) * hi * hi * (1.5 - 0.5 * hi),
    )
