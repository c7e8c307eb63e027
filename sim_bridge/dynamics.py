"""Assembly of the film grids and mechanical matrices handed to the kernels.

Mechanical unknowns (generalised coordinates, model frame, SI)::

    q = [x_R, y_R, x_BS, y_BS, φ_1..φ_N, δ_1..δ_N]

The pad's radial coordinate δ is relative to the shell, and a pad moves with the
shell transversely. With these coordinates the kinetic energy gives the mass
matrix ``M[BS,BS] = (m_BS + N m_p) I``, ``M[BS,δ_p] = m_p e_r(p)``, ``M[δ_p,δ_p] = m_p``;
eliminating δ̈ from the shell row reproduces the thesis's shell equation with
``m_BS I + m_p Σ e_t e_tᵀ`` (the thesis's eqs. V-11/12). Every film
force is the virtual-work force ``Q_q = pa R² ∬ (P − 1) ∂h/∂q dθ dZ`` with::

    h = C − (x_R − x_BS) cos θ − (y_R − y_BS) sin θ − r_g − (rp − δ) cos(θ − θp)
        − R φ sin(θ − θp) + ½ d |cos θ|,

so the pad transverse force and the holding force on the shell come out of the
same integral (∂h/∂x_BS = cos θ = cos θp cos(θ−θp) − sin θp sin(θ−θp)).
DOFs of a fixed shell (k_BS = inf) or a rigid pad (k_δ = inf) are held at zero.

Structural damping with ``damping_model = "maxwell"`` (:mod:`sim_bridge.damping`)
appends the Maxwell elements' internal coordinates after the pad DOFs: for
element i on coordinate x (shell x̃/ỹ, or pad δ_p) with spring k_i and relaxation
time τ_i, ``K[x,x] += k_i, K[x,u] = K[u,x] = −k_i, K[u,u] = k_i, C[u,u] = k_i τ_i``
(massless: ``c_i u̇ = k_i (x − u)``), and the parallel spring of x is ``k0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim_bridge.damping import maxwell_fit
from sim_bridge.params import SimParams

__all__ = ["Model", "build_model"]


@dataclass(frozen=True)
class Model:
    """Arrays for the kernels at one speed (see :mod:`sim_bridge._kernels`)."""

    npad: int
    theta: np.ndarray  # (npad, nt) node angles, rad
    zeta: np.ndarray  # (nz,) Z = z/R from the mid-plane
    Hb: np.ndarray  # (npad, nt, nz) H at q = 0
    dH: np.ndarray  # (npad, nt, nz, 4) ∂H/∂s, s = (x_R − x_BS, y_R − y_BS, φ, δ)
    A: np.ndarray  # (nt, nz) control-volume / trapezoid weights
    shr: np.ndarray  # (npad, nt, nz) shear projections × A
    shx: np.ndarray
    shy: np.ndarray
    Tm: np.ndarray  # (npad, 4, nq) local pad coordinates from q
    M: np.ndarray
    Cm: np.ndarray
    K: np.ndarray
    act: np.ndarray  # (nq,) 1 = active DOF
    Fc: np.ndarray  # (nq,) constant forces (gravity, external load)
    imb: float  # imbalance moment m_R·u, kg m
    omega: float
    lam: float  # bearing number Λ
    kt: float  # κ = 2Λ/ω = 12 μ R²/(pa C²), s
    dth: float
    dz: float
    fs: float  # 2 pa R² C: force of ∬(P−1)∂H/∂s over both half pads
    cs: float  # 2 μ ω R³ / C: Couette shear scale (0 if off)
    clearance: float
    growth: float  # r_g, m
    qscale: np.ndarray  # (nq,) length per unit of each coordinate (1 m/m, R m/rad)
    mix: np.ndarray  # (npad, 2, 2): ∂H/∂φ, ∂H/∂δ = mix @ (∂H/∂s0, ∂H/∂s1)
    owner: np.ndarray  # (nq,) body of each DOF: -2 rotor, -1 shell, p = pad p (Maxwell too)

    @property
    def nq(self) -> int:
        return self.act.shape[0]


def pad_grid(params: SimParams) -> tuple[np.ndarray, np.ndarray, float, float, np.ndarray]:
    """Node angles (npad, nt), Z nodes, steps and trapezoid weights of the half pads."""
    b, g = params.bearing, params.grid
    nt, nz = g.n_theta, g.n_z
    lead = np.asarray(b.leading_edges())
    frac = np.linspace(0.0, 1.0, nt)
    theta = lead[:, None] + b.pad_arc * frac[None, :]
    ze = b.length / (2.0 * params.rotor.radius)
    zeta = np.linspace(0.0, ze, nz)
    dth = b.pad_arc / (nt - 1)
    dz = ze / (nz - 1)
    wt = np.full(nt, dth)
    wt[[0, -1]] *= 0.5
    wz = np.full(nz, dz)
    wz[[0, -1]] *= 0.5
    return theta, zeta, dth, dz, np.outer(wt, wz)


def build_model(params: SimParams, speed_rpm: float) -> Model:
    """Everything the kernels need at ``speed_rpm`` (validates the speed first)."""
    params.check_speed(speed_rpm)
    r, b, pads, sh, gas, ld = (params.rotor, params.bearing, params.pads, params.shell,
                               params.gas, params.load)
    npad, nt, nz = b.n_pads, params.grid.n_theta, params.grid.n_z
    R, C = r.radius, b.clearance
    omega = params.omega(speed_rpm)
    rg = r.growth_m(omega)
    theta, zeta, dth, dz, A = pad_grid(params)
    thp = np.asarray(b.pivot_angles())
    rel = theta - thp[:, None]
    h0 = (C - rg - b.preload * np.cos(rel) + 0.5 * b.shim * np.abs(np.cos(theta))) / C
    Hb = np.repeat(h0[:, :, None], nz, axis=2)
    dH = np.empty((npad, nt, nz, 4))
    dH[..., 0] = (-np.cos(theta) / C)[:, :, None]
    dH[..., 1] = (-np.sin(theta) / C)[:, :, None]
    dH[..., 2] = (-R * np.sin(rel) / C)[:, :, None]
    dH[..., 3] = (np.cos(rel) / C)[:, :, None]
    shr = -np.sin(rel)[:, :, None] * A[None]
    shx = -np.sin(theta)[:, :, None] * A[None]
    shy = np.cos(theta)[:, :, None] * A[None]

    # Maxwell elements: (coordinate, k_total_damped, eta, f_ref) per damped coordinate
    maxwell: list[tuple[int, float, float, float]] = []
    kd_base = list(pads.k_delta())
    k_shell = sh.stiffness
    if not sh.fixed and sh.damping_model == "maxwell" and sh.loss_factor > 0.0:
        k0, _, _ = maxwell_fit(sh.loss_factor, sh.loss_ref_hz)
        for c in (2, 3):
            maxwell.append((c, sh.stiffness, sh.loss_factor, sh.loss_ref_hz))
        k_shell = sh.stiffness * k0
    if pads.damping_model == "maxwell":
        for p in range(npad):
            kdmp, eta = pads.damper_stiffness[p], pads.damper_loss_factor[p]
            if math.isfinite(kd_base[p]) and kdmp > 0.0 and eta > 0.0:
                k0, _, _ = maxwell_fit(eta, pads.loss_ref_hz)
                maxwell.append((4 + npad + p, kdmp, eta, pads.loss_ref_hz))
                kd_base[p] = pads.radial_stiffness[p] + kdmp * k0
    elements = []  # (coordinate, k_i, c_i)
    for c, kref, eta, fref in maxwell:
        _, kel, tau = maxwell_fit(eta, fref)
        elements += [(c, ki * kref, ki * kref * ti) for ki, ti in zip(kel, tau, strict=True)
                     if ki > 1e-9]
    nq = 4 + 2 * npad + len(elements)
    iphi = 4 + np.arange(npad)
    idel = 4 + npad + np.arange(npad)
    Tm = np.zeros((npad, 4, nq))
    for p in range(npad):
        Tm[p, 0, 0], Tm[p, 0, 2] = 1.0, -1.0
        Tm[p, 1, 1], Tm[p, 1, 3] = 1.0, -1.0
        Tm[p, 2, iphi[p]] = 1.0
        Tm[p, 3, idel[p]] = 1.0
    M = np.zeros((nq, nq))
    Cm = np.zeros((nq, nq))
    K = np.zeros((nq, nq))
    act = np.zeros(nq)
    Fc = np.zeros(nq)
    M[0, 0] = M[1, 1] = r.mass
    act[0:2] = 1.0
    Fc[0] = r.mass * ld.gravity + ld.force_x
    Fc[1] = ld.force_y
    M[2, 2] = M[3, 3] = sh.mass + npad * pads.mass
    if not sh.fixed:
        act[2:4] = 1.0
        K[2, 2] = K[3, 3] = k_shell
        Cm[2, 2] = Cm[3, 3] = sh.c_shell()
        Fc[2] = (sh.mass + npad * pads.mass) * ld.gravity
    kd, cd = kd_base, pads.c_delta()
    for p in range(npad):
        M[iphi[p], iphi[p]] = pads.tilt_inertia
        K[iphi[p], iphi[p]] = pads.tilt_stiffness
        act[iphi[p]] = 1.0
        i = idel[p]
        M[i, i] = pads.mass
        M[2, i] = M[i, 2] = pads.mass * math.cos(thp[p])
        M[3, i] = M[i, 3] = pads.mass * math.sin(thp[p])
        if math.isfinite(kd[p]):
            act[i] = 1.0
            K[i, i] = kd[p]
            Cm[i, i] = cd[p]
            Fc[i] = pads.mass * ld.gravity * math.cos(thp[p])
    # ∂H/∂φ = −R sin(θ−θp)/C = −R sin θp ∂H/∂s0 + R cos θp ∂H/∂s1 and
    # ∂H/∂δ = cos(θ−θp)/C = −cos θp ∂H/∂s0 − sin θp ∂H/∂s1 (∂H/∂s0 = −cos θ/C, ...)
    mix = np.empty((npad, 2, 2))
    mix[:, 0, 0], mix[:, 0, 1] = -R * np.sin(thp), R * np.cos(thp)
    mix[:, 1, 0], mix[:, 1, 1] = -np.cos(thp), -np.sin(thp)
    owner = np.full(nq, -2, dtype=np.int64)
    owner[2:4] = -1
    owner[iphi] = np.arange(npad)
    owner[idel] = np.arange(npad)
    u = 4 + 2 * npad
    for c, ki, ci in elements:
        K[c, c] += ki
        K[c, u] = K[u, c] = -ki
        K[u, u] = ki
        Cm[u, u] = ci
        act[u] = 1.0
        owner[u] = owner[c]
        u += 1
    qscale = np.ones(nq)
    qscale[iphi] = R
    lam = params.bearing_number(speed_rpm)
    kt = 12.0 * gas.viscosity * R**2 / (gas.ambient_pressure * C**2)
    cs = 2.0 * gas.viscosity * omega * R**3 / C if params.solver.couette_shear else 0.0
    return Model(npad=npad, theta=theta, zeta=zeta, Hb=np.ascontiguousarray(Hb), dH=dH, A=A,
                 shr=np.ascontiguousarray(shr), shx=np.ascontiguousarray(shx),
                 shy=np.ascontiguousarray(shy), Tm=Tm, M=M, Cm=Cm, K=K, act=act, Fc=Fc,
                 imb=params.imbalance.moment, omega=omega, lam=lam, kt=kt, dth=dth, dz=dz,
                 fs=2.0 * gas.ambient_pressure * R**2 * C, cs=cs, clearance=C, growth=rg,
                 qscale=qscale, mix=mix, owner=owner)
