"""Structural (hysteretic) damping of the shell support and the behind-pad damper.

Two models, selected per section by ``damping_model`` (``[pads]`` and ``[shell]``):

``"maxwell"`` (default) — a causal constant-loss model
    The frequency-domain model of a structural support is ``k (1 + iη)``. Exactly
    constant loss with a constant real part is not causal (Kramers–Kronig): a
    causal support with loss factor η at every frequency has the impedance of the
    constant-Q model ``Z(ω) = k √(1 + η²) (iω/ω_r)^α``, ``α = (2/π) atan η``, which
    equals ``k (1 + iη)`` at the reference frequency ω_r = 2π·``loss_ref_hz`` and
    whose real part drifts as ``(ω/ω_r)^α`` away from it (for η = 0.25, ±25 %
    across 100 Hz–3 kHz). That model is approximated by a spring ``k0`` in
    parallel with :data:`N_ELEMENTS` Maxwell elements (spring ``k_i`` in series with
    a dashpot ``c_i = k_i τ_i``), ``Z(s) = k0 + Σ k_i s τ_i / (1 + s τ_i)``, with the
    relaxation times log-spaced over ``BAND_HZ`` widened by 3× and the stiffnesses
    fitted (non-negative least squares, relative complex error) over the band
    widened by 1.5×. Each element has an internal coordinate u (its spring–dashpot
    node, ``c_i u̇ = k_i (x − u)``), integrated with the mechanics like any other
    DOF. Its error over 100 Hz–3 kHz (:func:`fit_error`): loss factor within 1.4 %
    of η and impedance within 0.35 % of the constant-Q model for η ≤ 0.25 (2 % and
    0.9 % at η = 0.5). The static stiffness is ``k0`` (0.53 k at η = 0.25): the
    elements carry no static load.
``"reference"`` — the viscous model ``c = η k / ω_r``
    Equal to ``k (1 + iη)`` at ω_r only (loss ∝ ω elsewhere); kept for comparison.

The linear analysis (:mod:`sim_bridge.linear`) uses the exact impedance of the
selected model (the internal coordinates are condensed like every other DOF).

>>> k0, k, tau = maxwell_fit(0.25, 500.0)
>>> round(float(k0), 3), len(k)
(0.53, 5)
"""

from __future__ import annotations

import functools
import math

import numpy as np

__all__ = ["BAND_HZ", "N_ELEMENTS", "constant_q", "fit_error", "maxwell_fit",
           "maxwell_impedance"]

BAND_HZ = (100.0, 3000.0)
"""Band over which the Maxwell model holds the loss factor (where the modes live)."""

N_ELEMENTS = 5
"""Maxwell elements per damped coordinate."""


def constant_q(eta: float, f_ref_hz: float, f_hz: np.ndarray) -> np.ndarray:
    """Causal constant-loss impedance per unit k, equal to 1 + iη at ``f_ref_hz``."""
    alpha = 2.0 / math.pi * math.atan(eta)
    return math.sqrt(1.0 + eta * eta) * (1j * np.asarray(f_hz) / f_ref_hz) ** alpha


@functools.lru_cache(maxsize=64)
def maxwell_fit(eta: float, f_ref_hz: float) -> tuple[float, np.ndarray, np.ndarray]:
    """Spring ``k0`` and Maxwell elements (``k_i``, ``τ_i``) per unit stiffness.

    Returns
    -------
    k0 : float
        Parallel spring / k (the static stiffness ratio).
    k : (N_ELEMENTS,) array
        Element springs / k.
    tau : (N_ELEMENTS,) array
        Relaxation times c_i / k_i, s.
    """
    from scipy.optimize import nnls

    lo, hi = BAND_HZ
    f = np.logspace(math.log10(lo / 1.5), math.log10(hi * 1.5), 120)
    tau = 1.0 / (2.0 * math.pi * np.logspace(math.log10(lo / 3.0), math.log10(hi * 3.0),
                                             N_ELEMENTS))
    target = constant_q(eta, f_ref_hz, f)
    wt = 2.0 * math.pi * f[:, None] * tau[None, :]
    cols = np.hstack([np.ones((f.size, 1)), 1j * wt / (1.0 + 1j * wt)]) / np.abs(target)[:, None]
    rhs = target / np.abs(target)
    x, _ = nnls(np.vstack([cols.real, cols.imag]), np.concatenate([rhs.real, rhs.imag]))
    return float(x[0]), x[1:].copy(), tau


def maxwell_impedance(eta: float, f_ref_hz: float, s: np.ndarray) -> np.ndarray:
    """Impedance per unit k of the fitted model at Laplace ``s`` (1/s)."""
    k0, k, tau = maxwell_fit(eta, f_ref_hz)
    s = np.asarray(s, dtype=complex)
    return k0 + np.sum(k * s[..., None] * tau / (1.0 + s[..., None] * tau), axis=-1)


def fit_error(eta: float, f_ref_hz: float = 500.0, n: int = 200) -> dict[str, float]:
    """Largest errors of the Maxwell model over :data:`BAND_HZ`.

    ``loss``: relative error of the loss factor Im Z / Re Z vs η; ``constant_q``:
    relative complex error vs :func:`constant_q`; ``vs_hysteretic``: relative
    complex error vs ``1 + iη`` (the non-causal frequency-domain model; set by
    Kramers–Kronig, not by the fit); ``real_min``/``real_max``: range of Re Z / k.
    """
    f = np.logspace(math.log10(BAND_HZ[0]), math.log10(BAND_HZ[1]), n)
    z = maxwell_impedance(eta, f_ref_hz, 2j * math.pi * f)
    zq = constant_q(eta, f_ref_hz, f)
    return {
        "loss": float(np.abs(z.imag / z.real / eta - 1.0).max()) if eta > 0 else 0.0,
        "constant_q": float(np.abs(z / zq - 1.0).max()),
        "vs_hysteretic": float(np.abs(z / (1.0 + 1j * eta) - 1.0).max()),
        "real_min": float(z.real.min()),
        "real_max": float(z.real.max()),
    }
