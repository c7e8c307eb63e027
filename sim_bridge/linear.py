"""Linear (perturbation) analysis on the transient solver's own discretisation.

About the static equilibrium at a running speed ω (:func:`sim_bridge.orbit.static_state`),
the semi-discrete equations the transient solver integrates — the finite-volume
Reynolds equation of every half pad (:mod:`sim_bridge._kernels`) and the mechanics
``M q̈ + C q̇ + K q = Q_film + Q_shear + F`` (:mod:`sim_bridge.dynamics`) — are
linearised exactly. For a pad with unknown pressures P and local coordinates
``s = (x_R − x_BS, y_R − y_BS, φ, δ)`` the film equation is
``κ A (H Ṗ + P Ḣ) + F(P, H) = 0``; a perturbation ``(P̂, ŝ) e^{st}`` obeys

    (J_P + s D_H) P̂ = −(J_s + s D_P) ŝ,    D_H = κ A H0,  D_P = κ A P0 ∂H/∂s,

with ``J_P = ∂F/∂P`` and ``J_s = ∂F/∂s`` the steady Jacobians the static solver
assembles. The film force ``Q = B (P − 1)`` (``B = 2 pa R² C A ∂H/∂s``) gives the
pad's film impedance ``z(s) = B (J_P + s D_H)⁻¹ (J_s + s D_P)`` (4 × 4, N/m, force
per unit coordinate, sign of a stiffness). At ``s = iΩ``, ``Ω = ν ω``, this is the
thesis's perturbed Reynolds equation (docs/simulator.md, "Linear analysis") on the
solver's grid. Nothing is re-discretised, so linear and transient results can be compared
number for number.

The whole system impedance at ``s`` is

    D(s) = s² M + s C + K + Σ_p T_pᵀ z_p(s) T_p + K_shear      (active DOFs)

with the damping of the selected structural model (:mod:`sim_bridge.damping`:
Maxwell internal coordinates are DOFs of ``M, C, K`` like the others). Condensing
all but the rotor (shell held fixed, rotor inertia left out) gives the bearing
impedance ``Z_B(ν) = K(ν) + iΩ C(ν)``; condensing onto rotor and shell gives the
two-mass impedance of the modal-stiffness method.

Public API
----------
:func:`linearize`, :func:`impedance`, :func:`unbalance_response`,
:func:`natural_frequencies`, :func:`stability_map`, :func:`root_mode`, :func:`root_near` (see each
docstring and docs/simulator.md).

>>> from sim_bridge.params import load_config
>>> imp = impedance(load_config("rig"), 60_000.0, [0.5, 1.0])
>>> imp.status, bool(imp.k_n_per_m[1, 0, 0] > 0)
('ok', True)
"""

from __future__ import annotations

import cmath
import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from sim_bridge import _kernels as kn
from sim_bridge.dynamics import Model, build_model
from sim_bridge.params import ConfigError, SimParams, parse_grid_values

__all__ = [
    "CriticalSpeed",
    "DEFAULT_FREQ_RATIOS",
    "Impedance",
    "Linearization",
    "Mode",
    "NaturalFrequencies",
    "Onset",
    "SpeedModes",
    "StabilityMap",
    "StabilityPoint",
    "UnbalanceResponse",
    "check_freq_ratios",
    "condense",
    "eigen_modes",
    "impedance",
    "linearize",
    "modal_stiffness_roots",
    "natural_frequencies",
    "oscillatory_roots",
    "parse_freq_ratios",
    "plain_journal_coefficients",
    "root_mode",
    "root_near",
    "run_tasks",
    "stability_map",
    "two_mass_impedance",
    "unbalance_response",
]


# --------------------------------------------------------------------------- linearisation


@dataclass(frozen=True)
class PadFilm:
    """Linearised film of one pad (unknown nodes only, θ-major order as the kernel)."""

    jp: np.ndarray  # (nu, nu) ∂F/∂P at (P0, H0), steady
    js: np.ndarray  # (nu, 4) ∂F/∂s
    dh: np.ndarray  # (nu,) κ A H0: coefficient of Ṗ
    dp: np.ndarray  # (nu, 4) κ A P0 ∂H/∂s: coefficient of ṡ
    b: np.ndarray  # (4, nu) force per unit pressure perturbation


@dataclass(frozen=True)
class Linearization:
    """The linearised system at one speed (see the module docstring).

    ``status`` is ``"ok"``, or ``"no_equilibrium"`` (static solution not found) /
    ``"contact"`` (the film closes) with ``message``; the arrays are then empty.
    """

    params: SimParams = field(repr=False)
    speed_rpm: float
    status: str
    message: str
    model: Model | None = field(default=None, repr=False)
    q0: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    pads: tuple[PadFilm, ...] = field(default=(), repr=False)
    k_shear: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)
    min_film_m: float = math.nan

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def omega(self) -> float:
        return self.speed_rpm * math.pi / 30.0

    @property
    def active(self) -> np.ndarray:
        """Indices of the active generalised coordinates."""
        return np.flatnonzero(self.model.act)

    # ------------------------------------------------------------------ film
    def film_impedance(self, s: np.ndarray | complex) -> np.ndarray:
        """Local film impedance of every pad, ``(..., npad, 4, 4)`` complex, at Laplace ``s``.

        ``z[..., p, a, c] = −∂Q_a/∂s_c`` for pad p (N/m, N/rad, N·m/m, N·m/rad):
        the film's force on local coordinate a per unit harmonic motion of c.
        """
        s = np.asarray(s, dtype=complex)
        out = np.empty(s.shape + (len(self.pads), 4, 4), dtype=complex)
        sv = s.reshape(-1)
        flat = out.reshape(sv.size, len(self.pads), 4, 4)
        for p, f in enumerate(self.pads):
            a = f.jp[None, :, :] + sv[:, None, None] * np.diag(f.dh)[None, :, :]
            rhs = f.js[None, :, :] + sv[:, None, None] * f.dp[None, :, :]
            x = np.linalg.solve(a, rhs)
            flat[:, p] = f.b[None] @ x
        return out

    def system_matrix(self, s: np.ndarray | complex, *, inertia: bool = True) -> np.ndarray:
        """``D(s)`` over the active DOFs, ``(..., na, na)`` complex.

        ``inertia=False`` leaves out ``s² M`` (an impedance of the supports and film only).
        """
        m = self.model
        s = np.asarray(s, dtype=complex)
        z = self.film_impedance(s)
        d = np.zeros(s.shape + (m.nq, m.nq), dtype=complex)
        d += m.K + self.k_shear
        d += s[..., None, None] * m.Cm
        if inertia:
            d += (s * s)[..., None, None] * m.M
        for p in range(len(self.pads)):
            t = m.Tm[p]
            d += np.einsum("ar,...ac,cw->...rw", t, z[..., p, :, :], t)
        a = self.active
        return d[..., a[:, None], a[None, :]]

    def state_matrix(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """First-order form ``ẋ = A x`` of the linearised semi-discrete equations.

        ``x = [q_a, v_m, P̂_1 .. P̂_N]``: the active coordinates, the velocities of
        the massive ones, and the pressure perturbations of every pad's unknown
        nodes. Massless coordinates (Maxwell element nodes) are first order,
        ``C_uu u̇ = −K_u q``.

        Returns
        -------
        a : (n, n) array
        act : (na,) global indices of q_a
        massive : (nm,) positions of the massive DOFs within q_a
        """
        m = self.model
        act = self.active
        na = act.size
        mdiag = np.abs(m.M[act][:, act]).sum(axis=1)
        massive = np.flatnonzero(mdiag > 0.0)
        massless = np.flatnonzero(mdiag == 0.0)
        nm = massive.size
        npad = m.npad
        nu = self.pads[0].jp.shape[0] if self.pads else 0
        n = na + nm + npad * nu
        a = np.zeros((n, n))
        kk = (m.K + self.k_shear)[act][:, act]
        cc = m.Cm[act][:, act]
        mm = m.M[act][:, act]
        iv = na + np.arange(nm)
        a[massive, iv] = 1.0
        if massless.size:
            cu = np.diag(cc[massless][:, massless])
            a[massless, :na] = -kk[massless] / cu[:, None]
        minv = np.linalg.inv(mm[np.ix_(massive, massive)])
        a[np.ix_(iv, np.arange(na))] = -minv @ kk[massive]
        a[np.ix_(iv, iv)] = -minv @ cc[np.ix_(massive, massive)]
        act_m = act[massive]
        for p, f in enumerate(self.pads):
            ip = na + nm + p * nu + np.arange(nu)
            t = m.Tm[p][:, act]  # (4, na)
            tm = m.Tm[p][:, act_m]  # (4, nm)
            a[np.ix_(iv, ip)] = minv @ (t[:, massive].T @ f.b)
            inv_dh = 1.0 / f.dh
            a[np.ix_(ip, ip)] = -inv_dh[:, None] * f.jp
            a[np.ix_(ip, np.arange(na))] = -inv_dh[:, None] * (f.js @ t)
            a[np.ix_(ip, iv)] = -inv_dh[:, None] * (f.dp @ tm)
        return a, act, massive

    def local_index(self, global_dofs: Sequence[int]) -> np.ndarray:
        """Positions of generalised coordinates among the active DOFs (all must be active)."""
        a = list(self.active)
        return np.array([a.index(g) for g in global_dofs], dtype=int)


def _band_to_dense(band: np.ndarray) -> np.ndarray:
    nu = band.shape[0]
    bw = (band.shape[1] - 1) // 2
    dense = np.zeros((nu, nu))
    for off in range(-bw, bw + 1):
        k = np.arange(max(0, -off), min(nu, nu - off))
        dense[k, k + off] = band[k, bw + off]
    return dense


def linearize(params: SimParams, speed_rpm: float) -> Linearization:
    """Static equilibrium at ``speed_rpm`` and the exact linearisation about it.

    Raises
    ------
    ConfigError
        A speed outside what growth allows (``rotor.growth``), or not > 0.
    """
    from sim_bridge.orbit import static_state

    model = build_model(params, speed_rpm)
    st = static_state(params, speed_rpm, model=model)
    hmin = float(st.film_m.min())
    if not st.ok:
        if hmin < 0.05 * model.clearance:
            return Linearization(params, float(speed_rpm), "contact",
                                 f"no static equilibrium at {speed_rpm / 1e3:.2f} krpm: the film "
                                 f"closes (min film {hmin * 1e6:.2f} um)", min_film_m=hmin)
        return Linearization(params, float(speed_rpm), "no_equilibrium",
                             f"static equilibrium not found at {speed_rpm / 1e3:.2f} krpm",
                             min_film_m=hmin)
    npad, nt, nz = st.pressure.shape
    bw = nz - 1
    nu = (nt - 2) * bw
    H = st.film_m / model.clearance
    G, band, jps = np.empty(nu), np.empty((nu, 2 * bw + 1)), np.empty((nu, 4))
    zero = np.zeros((nt, nz))
    inner = (slice(1, nt - 1), slice(0, bw))
    pads = []
    for p in range(npad):
        kn.assemble_pad(st.pressure[p], H[p], zero, 0.0, model.kt, model.lam, model.dth,
                        model.dz, model.dH[p], model.A, G, band, jps, 4)
        a_in = model.A[inner].ravel()
        dh_in = model.dH[p][inner].reshape(nu, 4)
        pads.append(PadFilm(
            jp=_band_to_dense(band), js=jps.copy(),
            dh=model.kt * a_in * H[p][inner].ravel(),
            dp=(model.kt * a_in * st.pressure[p][inner].ravel())[:, None] * dh_in,
            b=(model.fs * a_in[:, None] * dh_in).T.copy()))
    k_shear = np.zeros((model.nq, model.nq))
    if model.cs != 0.0:
        ih2 = 1.0 / H**2
        for p in range(npad):
            # Q_shear = cs Σ proj / H  →  −∂Q/∂s_c = cs Σ proj ∂H/∂s_c / H²
            rows = ((4 + npad + p, model.shr[p]), (2, model.shx[p]), (3, model.shy[p]))
            for r, proj in rows:
                g = model.cs * np.einsum("ij,ijc->c", proj * ih2[p], model.dH[p])
                k_shear[r] += g @ model.Tm[p]
    return Linearization(params, float(speed_rpm), "ok", "", model=model, q0=st.q.copy(),
                         pads=tuple(pads), k_shear=k_shear, min_film_m=hmin)


def condense(d: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """Dynamic condensation ``D_kk − D_ko D_oo⁻¹ D_ok`` onto the positions ``keep``."""
    n = d.shape[-1]
    other = np.setdiff1d(np.arange(n), keep)
    dkk = d[..., keep[:, None], keep[None, :]]
    if other.size == 0:
        return dkk
    dko = d[..., keep[:, None], other[None, :]]
    dok = d[..., other[:, None], keep[None, :]]
    doo = d[..., other[:, None], other[None, :]]
    return dkk - dko @ np.linalg.solve(doo, dok)


# --------------------------------------------------------------------------- inputs


def check_freq_ratios(nu: Sequence[float] | np.ndarray, *, name: str = "--freq-ratios"
                      ) -> np.ndarray:
    """Validated frequency ratios ν = Ω/ω (non-empty, finite, > 0)."""
    arr = np.atleast_1d(np.asarray(nu, dtype=float))
    if arr.size == 0:
        raise ConfigError(f"{name}: the range of frequency ratios is empty (need at least one "
                          "ratio > 0)")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0.0):
        raise ConfigError(f"{name}: every frequency ratio must be finite and > 0 (the limit), "
                          f"got {arr[~(np.isfinite(arr) & (arr > 0))][:3].tolist()}")
    return arr


def parse_freq_ratios(text: str) -> np.ndarray:
    """``START:STOP:STEP`` (STOP included when on the grid) or a comma list → ν array.

    >>> parse_freq_ratios("0.2:1.0:0.2").round(3).tolist()
    [0.2, 0.4, 0.6, 0.8, 1.0]
    """
    return check_freq_ratios(parse_grid_values(text, "--freq-ratios"))


# --------------------------------------------------------------------------- impedance


@dataclass(frozen=True)
class Impedance:
    """Bearing impedance ``Z_B(ν) = K(ν) + iΩ C(ν)`` at one speed (model frame x̃, ỹ).

    ``k_n_per_m[i, a, b]``, ``c_n_s_per_m[i, a, b]`` (a, b in x̃, ỹ) at ``nu[i]``:
    rotor force per unit rotor motion with the pads' dynamics condensed out and the
    shell held fixed; ``pad_k_n_per_m[i, p]``, ``pad_c_n_s_per_m[i, p]`` are pad p's
    share (Lund's pad assembly ``z3 − z4 (z2 + z_p − Ω² m_p)⁻¹ z1``; they sum to the
    bearing). ``status`` as :class:`Linearization`.
    """

    speed_rpm: float
    nu: np.ndarray
    k_n_per_m: np.ndarray
    c_n_s_per_m: np.ndarray
    pad_k_n_per_m: np.ndarray
    pad_c_n_s_per_m: np.ndarray
    status: str = "ok"
    message: str = ""

    @property
    def z(self) -> np.ndarray:
        """Complex ``Z_B`` (n_nu, 2, 2), N/m."""
        om = (self.nu * self.speed_rpm * math.pi / 30.0)[:, None, None]
        return self.k_n_per_m + 1j * om * self.c_n_s_per_m


def _bearing_z(lin: Linearization, s: np.ndarray, *, per_pad: bool = False) -> np.ndarray:
    """Z_B at Laplace s (shell fixed, rotor inertia out): (..., 2, 2) or (..., npad, 2, 2)."""
    m = lin.model
    npad = m.npad
    s = np.asarray(s, dtype=complex)
    z = lin.film_impedance(s)
    act = m.act.astype(bool)
    out_shape = s.shape + ((npad,) if per_pad else ()) + (2, 2)
    zb = np.zeros(out_shape, dtype=complex)
    for p in range(npad):
        # pad p's own DOFs (tilt, radial and its Maxwell coordinates) and the rotor;
        # shell fixed: local s0 = x_R, s1 = y_R
        own = [4 + p, 4 + npad + p] + [i for i in range(4 + 2 * npad, m.nq)
                                        if m.owner[i] == p]
        own = [i for i in own if act[i]]
        dofs = np.array([0, 1] + own)
        n = len(dofs)
        d = np.zeros(s.shape + (n, n), dtype=complex)
        # mechanical part of the pad's own DOFs (rotor: none, its inertia is left out)
        sub = np.ix_(dofs, dofs)
        kk, cc, mm = m.K[sub].copy(), m.Cm[sub].copy(), m.M[sub].copy()
        kk[:2, :2] = cc[:2, :2] = mm[:2, :2] = 0.0
        d += kk + lin.k_shear[sub]
        d += s[..., None, None] * cc
        d += (s * s)[..., None, None] * mm
        t = m.Tm[p][:, dofs]
        d += np.einsum("ar,...ac,cw->...rw", t, z[..., p, :, :], t)
        zp = condense(d, np.array([0, 1]))
        if per_pad:
            zb[..., p, :, :] = zp
        else:
            zb += zp
    return zb


def impedance(params: SimParams, speed_rpm: float, nu: Sequence[float] | np.ndarray
              ) -> Impedance:
    """Bearing stiffness and damping coefficients vs frequency ratio at one speed.

    Parameters
    ----------
    params : SimParams
        Validated rig description.
    speed_rpm : float
        Running speed ω, rpm.
    nu : sequence of float
        Frequency ratios ν = Ω/ω (> 0); ν = 1 gives the synchronous coefficients.

    Returns
    -------
    Impedance
        ``k_n_per_m`` (n_nu, 2, 2) N/m and ``c_n_s_per_m`` (n_nu, 2, 2) N·s/m in the
        model frame (x̃ down, ỹ horizontal), bearing and per pad. A speed without
        static equilibrium gives ``status`` ≠ "ok" and NaN coefficients.

    Raises
    ------
    ConfigError
        Empty or non-positive ν, or a speed outside what growth allows.
    """
    nu = check_freq_ratios(nu, name="nu")
    lin = linearize(params, speed_rpm)
    npad = params.bearing.n_pads
    if not lin.ok:
        nan2 = np.full((nu.size, 2, 2), math.nan)
        nanp = np.full((nu.size, npad, 2, 2), math.nan)
        return Impedance(float(speed_rpm), nu, nan2, nan2, nanp, nanp, lin.status, lin.message)
    om = nu * lin.omega
    zp = _bearing_z(lin, 1j * om, per_pad=True)
    zb = zp.sum(axis=1)
    return Impedance(float(speed_rpm), nu, zb.real, zb.imag / om[:, None, None], zp.real,
                     zp.imag / om[:, None, None, None])


# --------------------------------------------------------------------------- 1X response


@dataclass(frozen=True)
class UnbalanceResponse:
    """Synchronous linear imbalance response vs speed.

    Attributes
    ----------
    speeds_rpm : (n,) float
    rotor_x_m, rotor_y_m : (n,) complex
        Rotor 1X phasors in the MODEL frame (x̃ down, ỹ horizontal), metres:
        ``x̃(t) = Re(rotor_x_m · e^{iωt})`` with t = 0 when the imbalance points along +x̃.
    shell_x_m, shell_y_m : (n,) complex
        The same for the bearing shell (0 for a fixed shell).
    probes_m : dict role → (n,) complex
        Probe phasors FH, FV, RH, RV (rig frame, X_rig = ỹ, Y_rig = −x̃) in the
        measurement convention of :mod:`postproc.sync`: the 1X component of the
        probe is ``Re(P · e^{iθ})`` with θ the rotor angle from the tach's rising
        edge (the tach fires when the imbalance points at −X_rig, ωt = 3π/2). The
        motion is cylindrical: the rear plane equals the front plane.
    status : (n,) str
        "ok", or "contact" / "no_equilibrium" (then the phasors are NaN).
    """

    speeds_rpm: np.ndarray
    rotor_x_m: np.ndarray
    rotor_y_m: np.ndarray
    shell_x_m: np.ndarray
    shell_y_m: np.ndarray
    probes_m: dict[str, np.ndarray]
    status: np.ndarray

    def amplitude_m(self, role: str = "FH") -> np.ndarray:
        """0-pk 1X amplitude of a probe, m."""
        return np.abs(self.probes_m[role])


TACH_ANGLE_RAD = 1.5 * math.pi
"""Rotor angle ωt (from +x̃) at which the synthetic tach fires (see sim_bridge.bridge)."""


def unbalance_response(params: SimParams, speeds_rpm: Sequence[float] | np.ndarray
                       ) -> UnbalanceResponse:
    """Linear 1X imbalance response ``(−ω²M + Z(ν = 1)) q = F_imb`` at every speed.

    ``unbalance_response(params, speeds_rpm) -> UnbalanceResponse`` (stable API).
    Same model as the transient solver (static equilibrium, film, pads, shell and
    the selected structural damping model, all linearised exactly); the imbalance
    force is ``m_R u ω² (cos(ωt + φ), sin(ωt + φ))`` on the rotor (``imbalance.mg_mm``,
    φ = ``imbalance.phase_deg``).
    Costs one static solution and one ν = 1 impedance per speed (a few ms).

    Parameters
    ----------
    params : SimParams
        Validated rig description (:func:`sim_bridge.params.load_config`).
    speeds_rpm : sequence of float
        Running speeds, rpm (each > 0 and within what growth allows).

    Returns
    -------
    UnbalanceResponse
        ``speeds_rpm``, complex model-frame rotor and shell phasors (m), the probe
        phasors ``probes_m["FH" | "FV" | "RH" | "RV"]`` in postproc's measurement
        convention, and a per-speed ``status``.

    Raises
    ------
    ConfigError
        A speed that is not finite and > 0, or at which growth closes the clearance
        (checked for every speed before any is computed).

    Examples
    --------
    >>> from sim_bridge.params import load_config
    >>> r = unbalance_response(load_config("rig"), [90_000.0])
    >>> 1.5e-6 < float(r.amplitude_m("FH")[0]) < 2.2e-6
    True
    """
    speeds = np.atleast_1d(np.asarray(speeds_rpm, dtype=float))
    if speeds.size == 0:
        raise ConfigError("speeds_rpm: no speed given")
    for s in speeds:
        params.check_speed(float(s))
    n = speeds.size
    nanc = complex(math.nan, math.nan)
    rx, ry, sx, sy = (np.full(n, nanc) for _ in range(4))
    status = np.empty(n, dtype=object)
    for i, s in enumerate(speeds):
        lin = linearize(params, float(s))
        status[i] = lin.status
        if not lin.ok:
            continue
        w = lin.omega
        d = lin.system_matrix(1j * w)
        f = np.zeros(lin.model.nq, dtype=complex)
        fimb = params.imbalance.moment * w * w * cmath.exp(1j * params.imbalance.phase)
        f[0], f[1] = fimb, -1j * fimb
        q = np.zeros(lin.model.nq, dtype=complex)
        q[lin.active] = np.linalg.solve(d, f[lin.active])
        rx[i], ry[i], sx[i], sy[i] = q[0], q[1], q[2], q[3]
    rot = complex(math.cos(TACH_ANGLE_RAD), math.sin(TACH_ANGLE_RAD))
    xr, yr = ry * rot, -rx * rot
    probes = {"FH": xr, "FV": yr, "RH": xr.copy(), "RV": yr.copy()}
    return UnbalanceResponse(speeds, rx, ry, sx, sy, probes, status.astype(str))


# --------------------------------------------------------------------------- plain journal


def plain_journal_coefficients(bearing_number: float, eccentricity: float, l_over_d: float,
                               nu: Sequence[float] | np.ndarray, *, n_theta: int = 72,
                               n_z: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """Dimensionless perturbation coefficients of a plain 360° gas journal.

    The same linearisation as the pads (steady Jacobians of the finite-volume scheme,
    squeeze term ``σ ∂(PH)/∂τ`` with σ = 2Λ and ``∂/∂τ → iν``), about the steady
    solution of :func:`sim_bridge.journal.plain_journal` (journal displaced toward
    θ = 0, rotation +θ).

    Returns
    -------
    k, c : (n_nu, 2, 2) arrays
        ``K̄ = K C / (pa L D)`` and ``C̄ = C ω C / (pa L D)`` in (x toward θ = 0, y):
        the film force on the journal is ``−pa L D (K̄ + iν C̄) Δε``.
    """
    from sim_bridge.film_sparse import assemble_sparse
    from sim_bridge.journal import plain_journal

    nu = check_freq_ratios(nu, name="nu")
    res = plain_journal(bearing_number, eccentricity, l_over_d, n_theta=n_theta, n_z=n_z)
    theta, zeta, P = res.theta, res.zeta, res.pressure
    dth, dz = 2.0 * math.pi / n_theta, zeta[1] - zeta[0]
    wz = np.full(n_z, dz)
    wz[[0, -1]] *= 0.5
    A = np.outer(np.full(n_theta, dth), wz)
    H = np.repeat((1.0 - eccentricity * np.cos(theta))[:, None], n_z, axis=1)
    lam = bearing_number
    _, J, JH, mask = assemble_sparse(P, H, np.zeros_like(H), 0.0, 0.0, lam, dth, dz, A,
                                 periodic=True)
    dh = np.stack([-np.cos(theta), -np.sin(theta)], axis=1)  # ∂H/∂ε (nt, 2)
    dH = np.repeat(dh[:, None, :], n_z, axis=1)  # (nt, nz, 2)
    js = JH @ dH.reshape(-1, 2)
    kt = 2.0 * lam  # σ with τ = ωt
    a_u, h_u, p_u = A[mask], H[mask], P[mask]
    dhs = kt * a_u * h_u
    dps = (kt * a_u * p_u)[:, None] * dH[mask]
    cs = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    b = 2.0 * (a_u[:, None] * np.repeat(cs[:, None, :], n_z, axis=1)[mask]).T / (4.0 * l_over_d)
    jd = J.toarray()
    z = np.empty((nu.size, 2, 2), dtype=complex)
    for i, v in enumerate(nu):
        x = np.linalg.solve(jd + 1j * v * np.diag(dhs), js + 1j * v * dps)
        z[i] = -b @ x  # w_a = 2ΣA(P−1)c_a, ΔP = −x Δε; K̄ = ∂w/∂ε / (4 L/D)
    return z.real, z.imag / nu[:, None, None]


# --------------------------------------------------------------------------- natural frequencies

BODIES = ("rotor", "shell", "pads")
DEFAULT_FREQ_RATIOS = tuple(round(0.2 * k, 10) for k in range(1, 21))
"""ν = 0.2, 0.4, …, 4.0: the thesis's grid for the modal-stiffness method."""


@dataclass(frozen=True)
class Mode:
    """One damped mode at one speed.

    ``eigenvalue`` s = −ζ ω_n + i ω_d (1/s); ``freq_hz`` = ω_d / 2π (the whirl
    frequency); ``damping_ratio`` ζ = ``−Re s / |s|``; ``log_dec`` = 2π ζ / √(1 − ζ²);
    ``whirl`` "forward"/"backward" (from the dominant body's x̃, ỹ motion, or the
    rotor's for pad modes); ``body`` the body with the largest share of the mode's
    kinetic energy; ``shares`` that share per body.
    """

    eigenvalue: complex
    freq_hz: float
    damping_ratio: float
    log_dec: float
    whirl: str
    body: str
    shares: tuple[float, float, float]


def _whirl(x: complex, y: complex) -> str:
    """Whirl direction of ``x̃ = Re(x e^{iΩt})``, ``ỹ = Re(y e^{iΩt})`` (Ω > 0).

    Forward (x̃ toward ỹ) when ``c = Re(y) Im(x) − Re(x) Im(y) > 0``. A straight-line
    mode (|c| ≤ 1e-9 |x|² + |y|², the degenerate pairs of an isotropic undamped
    system, forward and backward at once) counts as forward.
    """
    c = y.real * x.imag - x.real * y.imag
    return "forward" if c > -1e-9 * (abs(x) ** 2 + abs(y) ** 2) else "backward"


def _mode_from(lam: complex, q: np.ndarray, model: Model) -> Mode:
    """Classify a mode from its eigenvalue and full mechanical shape q (nq,)."""
    md = np.diag(model.M)
    ke = md * np.abs(q) ** 2
    # pads move with the shell: their translational mass counts to the shell
    shares = np.array([ke[model.owner == -2].sum(), ke[model.owner == -1].sum(),
                       ke[model.owner >= 0].sum()])
    if not model.act[2]:
        shares[1] = 0.0
    tot = shares.sum()
    shares = shares / tot if tot > 0 else shares
    body = BODIES[int(np.argmax(shares))]
    pair = (2, 3) if body == "shell" else (0, 1)
    wn = abs(lam)
    zeta = -lam.real / wn if wn > 0 else 1.0
    logdec = 2 * math.pi * zeta / math.sqrt(max(1.0 - zeta * zeta, 1e-300))
    return Mode(complex(lam), float(abs(lam.imag)) / (2 * math.pi), float(zeta), float(logdec),
                _whirl(q[pair[0]], q[pair[1]]), body, tuple(float(v) for v in shares))


MAX_MODE_DAMPING = 0.9
"""Oscillatory roots with ζ above this are treated as film relaxation, not modes."""


def eigen_modes(lin: Linearization) -> list[Mode]:
    """Damped complex modes of the linearised rotor–pad–shell–film system.

    The eigenvalues of :meth:`Linearization.state_matrix` (film pressures as
    states: no sampling in ν). Of the oscillatory roots (Im s > 0, ζ <
    :data:`MAX_MODE_DAMPING`) the ``n_m`` (number of massive DOFs) with the
    largest mechanical share ``‖q/C‖² / (‖q/C‖² + ‖P̂‖²/n_P)`` are the mechanical
    modes; the others are film modes. Sorted by frequency.
    """
    a, act, massive = lin.state_matrix()
    lam, vec = np.linalg.eig(a)
    na, nm = act.size, massive.size
    m = lin.model
    scale = m.qscale[act] / m.clearance
    npress = a.shape[0] - na - nm
    cand = []
    for k in np.flatnonzero(lam.imag > 1e-9 * np.abs(lam)):
        zeta = -lam[k].real / abs(lam[k])
        if zeta >= MAX_MODE_DAMPING:
            continue
        qn = np.sum(np.abs(vec[:na, k] * scale) ** 2)
        pn = np.sum(np.abs(vec[na + nm:, k]) ** 2) / max(npress, 1)
        cand.append((qn / (qn + pn), k))
    cand.sort(reverse=True)
    modes = []
    for _share, k in cand[:nm]:
        q = np.zeros(m.nq, dtype=complex)
        q[act] = vec[:na, k]
        modes.append(_mode_from(lam[k], q, m))
    modes.sort(key=lambda md: md.freq_hz)
    return modes


def two_mass_impedance(lin: Linearization, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``Z'(s)`` condensed onto rotor (and shell, when it is free), their inertia left out.

    Returns (Z' (..., n, n), M' (n,)) with n = 2 (fixed shell) or 4.
    """
    m = lin.model
    keep_g = [0, 1] + ([2, 3] if m.act[2] else [])
    keep = lin.local_index(keep_g)
    d = lin.system_matrix(s)
    z = condense(d, keep)
    mk = m.M[np.ix_(keep_g, keep_g)]
    z = z - (np.asarray(s, dtype=complex) ** 2)[..., None, None] * mk
    return z, np.diag(mk).copy()


@dataclass(frozen=True)
class ModalStiffnessRoot:
    """A natural frequency of the modal-stiffness method at one speed."""

    freq_hz: float
    nu: float
    damping_ratio: float  # Im λ / (2 Ω_n²): equivalent viscous modal damping
    body: str


def modal_stiffness_roots(zfun, masses: np.ndarray, omega: float,
                          nu: np.ndarray) -> list[ModalStiffnessRoot]:
    """Roots of ``f_K(ν) = Re λ_K(ν) − ν² ω²`` (the modal-stiffness method of Kim et al.).

    ``zfun(Ω)`` gives Z'(iΩ) (n_nu, n, n) for the rotor (–shell) system of
    ``masses`` (n,). At every ν the eigenvalues λ of ``M′⁻¹ Z′`` are computed;
    forward-whirl ones (c = Re(y) Im(x) − Re(x) Im(y) > 0 on the dominant body's
    pair) are ranked by Re λ and each rank's f_K is searched for sign changes,
    interpolated linearly in ν² (exact when the impedance does not depend on ν).
    """
    om = nu * omega
    z = zfun(om)
    lam, vec = np.linalg.eig(z / masses[None, :, None])
    nb = masses.size // 2
    fwd: list[list[tuple[complex, str]]] = []
    for i in range(nu.size):
        row = []
        for k in range(masses.size):
            v = vec[i, :, k]
            amp = [np.sum(masses[2 * b:2 * b + 2] * np.abs(v[2 * b:2 * b + 2]) ** 2)
                   for b in range(nb)]
            b = int(np.argmax(amp))
            if _whirl(v[2 * b], v[2 * b + 1]) == "forward":
                row.append((lam[i, k], BODIES[b]))
        row.sort(key=lambda t: t[0].real)
        fwd.append(row)
    nrank = min(len(r) for r in fwd)
    roots = []
    for r in range(nrank):
        lr = np.array([fwd[i][r][0] for i in range(nu.size)])
        f = lr.real - om**2
        for i in range(nu.size - 1):
            if f[i] == 0.0 or f[i] * f[i + 1] < 0.0:
                x0, x1 = nu[i] ** 2, nu[i + 1] ** 2
                t = 0.0 if f[i] == 0.0 else f[i] / (f[i] - f[i + 1])
                nu2 = x0 + t * (x1 - x0)
                lam_r = lr[i] + t * (lr[i + 1] - lr[i])
                wn2 = nu2 * omega**2
                roots.append(ModalStiffnessRoot(
                    freq_hz=math.sqrt(nu2) * omega / (2 * math.pi), nu=math.sqrt(nu2),
                    damping_ratio=float(lam_r.imag / (2.0 * wn2)),
                    body=fwd[i][r][1] if t < 0.5 else fwd[i + 1][r][1]))
    roots.sort(key=lambda rt: rt.freq_hz)
    return roots


@dataclass(frozen=True)
class SpeedModes:
    """Natural frequencies at one speed (``status`` as :class:`Linearization`)."""

    speed_rpm: float
    status: str
    message: str
    modes: tuple[Mode, ...]


@dataclass(frozen=True)
class CriticalSpeed:
    mode: str
    body: str
    critical_speed_rpm: float


@dataclass(frozen=True)
class Onset:
    """Lowest speed where a mode's damping ratio turns negative (None: stable)."""

    onset_speed_rpm: float | None
    whirl_ratio: float | None
    mode: str


@dataclass(frozen=True)
class NaturalFrequencies:
    """Result of :func:`natural_frequencies`.

    ``labels[i][k]`` names mode k at speed i (``"rotor-forward-1"``: body and whirl
    where the track starts, and a count; the label follows a mode from speed to
    speed, :func:`_track`). ``critical_speeds`` are the crossings of the 1X line by
    forward modes (a mode may cross twice); ``onset`` the instability threshold.
    """

    method: str
    speeds: tuple[SpeedModes, ...]
    labels: tuple[tuple[str, ...], ...]
    critical_speeds: tuple[CriticalSpeed, ...]
    onset: Onset

    def curves(self) -> dict[str, dict[str, np.ndarray]]:
        """Label → ``speed_rpm``, ``freq_hz``, ``damping_ratio``, ``whirl``, ``body`` arrays."""
        out: dict[str, dict[str, list]] = {}
        for sm, labs in zip(self.speeds, self.labels, strict=True):
            for md, lab in zip(sm.modes, labs, strict=True):
                c = out.setdefault(lab, {"speed_rpm": [], "freq_hz": [], "damping_ratio": [],
                                         "whirl": [], "body": []})
                c["speed_rpm"].append(sm.speed_rpm)
                c["freq_hz"].append(md.freq_hz)
                c["damping_ratio"].append(md.damping_ratio)
                c["whirl"].append(md.whirl)
                c["body"].append(md.body)
        return {k: {n: np.asarray(v) for n, v in c.items()} for k, c in out.items()}


TRACK_COST = 0.5
"""Largest relative eigenvalue change ``|Δs|/|s|`` between neighbouring speeds for which
a mode keeps its label (else it is a new mode)."""


def _track(speeds: Sequence[SpeedModes]) -> tuple[tuple[str, ...], ...]:
    """Label every mode, following each from speed to speed.

    Modes at neighbouring speeds are paired by least total relative eigenvalue
    change (``scipy.optimize.linear_sum_assignment``) among pairs with the same
    whirl direction; a pair changing by more than :data:`TRACK_COST` breaks the
    track. A new track is named after its body, whirl and the number of tracks
    of that kind so far (``"rotor-forward-1"``).
    """
    from scipy.optimize import linear_sum_assignment

    count: dict[tuple[str, str], int] = {}
    labels: list[tuple[str, ...]] = []
    prev: tuple[Mode, ...] = ()
    prev_labels: tuple[str, ...] = ()

    def new(md: Mode) -> str:
        key = (md.body, md.whirl)
        count[key] = count.get(key, 0) + 1
        return f"{md.body}-{md.whirl}-{count[key]}"

    for sm in speeds:
        cur = sm.modes
        labs: list[str | None] = [None] * len(cur)
        if prev and cur:
            cost = np.full((len(prev), len(cur)), 1e6)
            for i, a in enumerate(prev):
                for j, b in enumerate(cur):
                    if a.whirl == b.whirl:
                        cost[i, j] = abs(b.eigenvalue - a.eigenvalue) / abs(a.eigenvalue)
            rows, cols = linear_sum_assignment(cost)
            for i, j in zip(rows, cols, strict=True):
                if cost[i, j] <= TRACK_COST:
                    labs[j] = prev_labels[i]
        order = sorted(range(len(cur)), key=lambda j: cur[j].freq_hz)
        for j in order:
            if labs[j] is None:
                labs[j] = new(cur[j])
        labels.append(tuple(labs))  # type: ignore[arg-type]
        if cur or sm.status != "ok":
            prev, prev_labels = cur, tuple(labs)  # type: ignore[assignment]
    return tuple(labels)


def _crossings(curves: dict[str, dict[str, np.ndarray]]) -> list[CriticalSpeed]:
    out = []
    for lab, c in curves.items():
        s, f = c["speed_rpm"], c["freq_hz"] * 60.0
        if c["whirl"].size == 0 or c["whirl"][0] != "forward":
            continue
        g = f - s
        for i in range(s.size - 1):
            if g[i] == 0.0 or g[i] * g[i + 1] < 0.0:
                t = 0.0 if g[i] == 0.0 else g[i] / (g[i] - g[i + 1])
                out.append(CriticalSpeed(lab, str(c["body"][i]),
                                         float(s[i] + t * (s[i + 1] - s[i]))))
    out.sort(key=lambda cs: cs.critical_speed_rpm)
    return out


def _onset(curves: dict[str, dict[str, np.ndarray]]) -> Onset:
    best: tuple[float, float, str] | None = None
    for lab, c in curves.items():
        s, z, f = c["speed_rpm"], c["damping_ratio"], c["freq_hz"]
        for i in range(s.size):
            if z[i] >= 0.0:
                continue
            if i == 0:
                sp, fr = s[0], f[0]
            else:
                t = z[i - 1] / (z[i - 1] - z[i])
                sp = s[i - 1] + t * (s[i] - s[i - 1])
                fr = f[i - 1] + t * (f[i] - f[i - 1])
            if best is None or sp < best[0]:
                best = (float(sp), float(fr * 60.0 / sp), lab)
            break
    if best is None:
        return Onset(None, None, "")
    return Onset(best[0], best[1], best[2])


def _modes_at(params: SimParams, speed_rpm: float, method: str,
              freq_ratios: np.ndarray) -> SpeedModes:
    lin = linearize(params, speed_rpm)
    if not lin.ok:
        return SpeedModes(float(speed_rpm), lin.status, lin.message, ())
    if method == "eigen":
        return SpeedModes(float(speed_rpm), "ok", "", tuple(eigen_modes(lin)))
    _, masses = two_mass_impedance(lin, np.array([1j]))
    roots = modal_stiffness_roots(lambda om: two_mass_impedance(lin, 1j * om)[0], masses,
                                  lin.omega, freq_ratios)
    modes = []
    for r in roots:
        z = r.damping_ratio
        wn = 2 * math.pi * r.freq_hz
        lam = complex(-z * wn, wn)
        logdec = 2 * math.pi * z / math.sqrt(max(1.0 - z * z, 1e-300))
        modes.append(Mode(lam, r.freq_hz, z, logdec, "forward", r.body,
                          tuple(1.0 if b == r.body else 0.0 for b in BODIES)))
    msg = "" if modes else (f"no root of f_K(nu) on the nu grid {freq_ratios[0]:g}.."
                            f"{freq_ratios[-1]:g}")
    return SpeedModes(float(speed_rpm), "ok", msg, tuple(modes))


def _modes_task(task: tuple[SimParams, float, str, np.ndarray]) -> SpeedModes:
    return _modes_at(*task)


METHODS = ("eigen", "modal-stiffness")


def natural_frequencies(params: SimParams, speeds_rpm: Sequence[float] | np.ndarray, *,
                        method: str = "eigen",
                        freq_ratios: Sequence[float] | np.ndarray = DEFAULT_FREQ_RATIOS,
                        workers: int | None = 1, scheduler: str | None = None
                        ) -> NaturalFrequencies:
    """Natural frequencies, damping, critical speeds and onset of instability vs speed.

    Parameters
    ----------
    params : SimParams
        Validated rig description.
    speeds_rpm : sequence of float
        Running speeds, rpm (ascending for critical speeds and onset).
    method : {"eigen", "modal-stiffness"}
        ``"eigen"``: damped complex eigenvalues of the linearised system
        (:func:`eigen_modes`, every mode: rotor, shell, pads, forward and backward).
        ``"modal-stiffness"``: the thesis's method (:func:`modal_stiffness_roots`,
        forward modes of the rotor–shell system only) on ``freq_ratios``.
    freq_ratios : sequence of float
        ν grid of the modal-stiffness method (default 0.2, 0.4, …, 4.0).
    workers, scheduler
        Parallel execution over speeds on the executor of
        :func:`sim_bridge.sweep.run_sweep` (:func:`run_tasks`): ``workers=1`` (default)
        in this process, N local processes, or a Dask scheduler address.

    Raises
    ------
    ConfigError
        Unknown method, empty or non-positive ν grid, or a speed outside what growth
        allows (all checked before computing).
    """
    if method not in METHODS:
        raise ConfigError(f"--method {method!r}: allowed {list(METHODS)}")
    nu = check_freq_ratios(freq_ratios)
    speeds = np.atleast_1d(np.asarray(speeds_rpm, dtype=float))
    if speeds.size == 0:
        raise ConfigError("speeds_rpm: no speed given")
    for s in speeds:
        params.check_speed(float(s))
    tasks = [(params, float(s), method, nu) for s in speeds]
    results = run_tasks(_modes_task, tasks, workers=workers, scheduler=scheduler)
    labels = _track(results)
    out = NaturalFrequencies(method, tuple(results), labels, (), Onset(None, None, ""))
    curves = out.curves()
    return dataclasses.replace(out, critical_speeds=tuple(_crossings(curves)),
                               onset=_onset(curves))


# --------------------------------------------------------------------------- parallel


@dataclass(frozen=True)
class _TaskResult:
    """What :func:`sim_bridge.sweep.run_sweep`'s progress reporting reads."""

    value: object
    speed_rpm: float = 0.0
    status: str = "ok"


@dataclass(frozen=True)
class _Tasks:
    fn: object
    items: tuple


def _run_task(tasks: _Tasks, index: float, revs: int = 1, keep_revs: int = 1,
              samples_per_rev: int | None = None) -> _TaskResult:
    return _TaskResult(tasks.fn(tasks.items[int(index) - 1]))


def run_tasks(fn, items: Sequence, *, workers: int | None = 1, scheduler: str | None = None,
              connect_timeout_s: float = 10.0) -> list:
    """``[fn(item) for item in items]`` on the executor of speed sweeps.

    Local worker processes (``spawn``) or a Dask scheduler, exactly as
    :func:`sim_bridge.sweep.run_sweep` (which runs them: task k is its "speed" k).
    ``fn`` must be a module-level function and the items picklable. ``workers=1``
    runs in this process; ``None`` uses one worker per CPU core.
    """
    items = tuple(items)
    if not items:
        return []
    if scheduler is None and workers == 1:
        return [fn(it) for it in items]
    from sim_bridge.sweep import run_sweep

    res = run_sweep(_Tasks(fn, items), [float(k + 1) for k in range(len(items))], revs=1,
                    keep_revs=1, workers=workers, scheduler=scheduler, progress=False,
                    simulate=_run_task, connect_timeout_s=connect_timeout_s)
    return [r.value for r in res]


# --------------------------------------------------------------------------- stability maps


@dataclass(frozen=True)
class StabilityPoint:
    """Stability at one parameter combination over the speed range.

    ``onset_bracket_rpm`` is the width of the speed interval (stable at its lower end,
    unstable at its upper end) inside which the onset was interpolated: the onset's
    resolution (None when stable in range, or when unstable already at the first speed).
    ``min_damping_ratio`` is the lowest modal damping ratio at the scan speeds up to and
    including the first unstable one (all of them for a point stable in range).
    """

    values: tuple[float, ...]
    onset_speed_rpm: float | None
    whirl_ratio: float | None
    mode: str  # body and whirl of the mode that goes unstable ("rotor-forward")
    min_damping_ratio: float
    status: str  # "ok", or why some speeds had no equilibrium ("contact at 3 speeds")
    onset_bracket_rpm: float | None = None


@dataclass(frozen=True)
class StabilityMap:
    """Result of :func:`stability_map` (``resolution_rpm`` as requested, None: scan step)."""

    keys: tuple[str, ...]
    axes: tuple[np.ndarray, ...]
    speeds_rpm: np.ndarray
    points: tuple[StabilityPoint, ...]  # row-major over the axes (last key fastest)
    resolution_rpm: float | None = None

    def onset_grid(self) -> np.ndarray:
        """Onset speed (rpm, NaN where stable) shaped like the axes."""
        v = [math.nan if p.onset_speed_rpm is None else p.onset_speed_rpm for p in self.points]
        return np.array(v).reshape([a.size for a in self.axes])


def oscillatory_roots(lin: Linearization) -> np.ndarray:
    """Oscillatory eigenvalues (Im s > 0, ζ < :data:`MAX_MODE_DAMPING`) of the system.

    From the eigenvalues alone (no eigenvectors, no mode selection): film relaxation
    roots are dissipative, so the system is unstable exactly when one of these has
    Re s > 0.
    """
    import scipy.linalg as sla

    a, _, _ = lin.state_matrix()
    lam = sla.eigvals(a, overwrite_a=True, check_finite=False)
    osc = lam[lam.imag > 1e-9 * np.abs(lam)]
    return osc[-osc.real / np.abs(osc) < MAX_MODE_DAMPING]


def _inverse_iteration(a: np.ndarray, shift: complex, iters: int) -> np.ndarray:
    """Unit eigenvector of ``a`` for the eigenvalue nearest ``shift`` (shift-invert
    power iteration: one complex LU of ``a − shift·I``, ``iters`` solves)."""
    import scipy.linalg as sla

    n = a.shape[0]
    shifted = a.astype(complex)
    shifted[np.diag_indices(n)] -= shift
    lu = sla.lu_factor(shifted, overwrite_a=True, check_finite=False)
    x = np.random.default_rng(0).standard_normal(n) + 0j
    for _ in range(iters):
        x = sla.lu_solve(lu, x, check_finite=False)
        x /= np.linalg.norm(x)
    return x


def root_mode(lin: Linearization, lam: complex) -> Mode:
    """The mode of one known eigenvalue ``lam`` of :meth:`Linearization.state_matrix`.

    Its eigenvector by inverse iteration (one complex LU of ``A − λI``, three solves)
    instead of the full eigen-decomposition :func:`eigen_modes` needs; classified as
    there (body by kinetic-energy share, whirl of the dominant body).
    """
    a, act, _ = lin.state_matrix()
    x = _inverse_iteration(a, lam * (1.0 + 1e-12), 3)
    q = np.zeros(lin.model.nq, dtype=complex)
    q[act] = x[:act.size]
    return _mode_from(lam, q, lin.model)


ROOT_TOL = 1e-8
"""Relative residual ``‖A x − λ x‖ / |λ|`` below which :func:`root_near` accepts a root."""


def root_near(lin: Linearization, guess: complex) -> complex:
    """The eigenvalue of :meth:`Linearization.state_matrix` nearest ``guess``.

    Shift-invert iteration from ``guess`` (six solves on one complex LU, ~1/6 of the
    cost of all eigenvalues for the rig) and the Rayleigh quotient; when that does not
    converge (residual above :data:`ROOT_TOL`), the nearest of all eigenvalues.
    """
    a, _, _ = lin.state_matrix()
    x = _inverse_iteration(a, guess, 6)
    ax = a @ x
    lam = complex(np.vdot(x, ax))
    if np.linalg.norm(ax - lam * x) <= ROOT_TOL * abs(lam):
        return lam
    import scipy.linalg as sla

    every = sla.eigvals(a, overwrite_a=True, check_finite=False)
    return complex(every[np.argmin(np.abs(every - guess))])


MAX_BRACKET_STEPS = 60
"""Bound on the narrowing steps of an onset bracket (each at least halves it)."""


def _least_damped(roots: np.ndarray) -> complex:
    return complex(roots[np.argmax(roots.real / np.abs(roots))])


def _zeta(lam: complex) -> float:
    return -lam.real / abs(lam)


def _stability_task(task: tuple[SimParams, tuple[float, ...], np.ndarray, float | None]
                    ) -> StabilityPoint:
    """Onset of instability at one grid point.

    The scan speeds are taken in ascending order up to the first with an unstable
    oscillatory root (Re s > 0). The least damped root there and the nearest root
    (relative |Δs|) at the scan speed before bound the bracket; it is narrowed on the
    sign of that root's real part until at most ``resolution`` wide, the root followed
    to each trial speed by :func:`root_near` from its value interpolated between the
    ends, the trials placed where ζ interpolates to zero (a bisection step whenever
    that did not halve the bracket). The onset is where ζ of that root interpolates
    linearly to zero between the ends; the mode is named at the upper end
    (:func:`root_mode`).
    """
    params, values, speeds, resolution = task
    bad: list[str] = []
    zmins: list[float] = []

    def roots_at(s: float) -> np.ndarray | None:
        lin = linearize(params, float(s))
        if not lin.ok:
            bad.append(lin.status)
            return None
        return oscillatory_roots(lin)

    def unstable(r: np.ndarray | None) -> bool:
        return r is not None and r.size > 0 and bool(np.any(r.real > 0))

    first = None
    prev: np.ndarray | None = None
    for i, s in enumerate(speeds):
        r = roots_at(s)
        if r is not None and r.size:
            zmins.append(float(np.min(-r.real / np.abs(r))))
        if unstable(r):
            first = i
            break
        prev = r
    status = "ok" if not bad else f"{bad[0]} at {len(bad)} of {speeds.size} speeds"
    zmin = min(zmins) if zmins else math.nan
    if first is None:
        return StabilityPoint(values, None, None, "", zmin, status)
    hi, r_hi = float(speeds[first]), r
    lam_hi = _least_damped(r_hi)
    if first == 0 or prev is None or not prev.size:
        onset, whirl, bracket = hi, lam_hi.imag / (2 * math.pi) * 60.0 / hi, None
    else:
        lo, r_lo = float(speeds[first - 1]), prev

        lam_lo = complex(r_lo[np.argmin(np.abs(r_lo - lam_hi) / abs(lam_hi))])

        def crossing(lo: float, lam_lo: complex, hi: float, lam_hi: complex
                     ) -> tuple[float, float]:
            z_lo, z_hi = _zeta(lam_lo), _zeta(lam_hi)
            t = z_lo / (z_lo - z_hi) if z_lo > 0 else 1.0
            return lo + t * (hi - lo), t

        def follow(s: float) -> complex | None:
            """The bracketed root at trial speed s (None: no equilibrium there)."""
            lin = linearize(params, float(s))
            if not lin.ok:
                return None
            t = (s - lo) / (hi - lo)
            return root_near(lin, lam_lo + t * (lam_hi - lam_lo))

        def narrow(s: float) -> bool:
            """Move one end of the bracket to trial speed s (False: no equilibrium)."""
            nonlocal lo, hi, lam_lo, lam_hi
            lam = follow(s)
            if lam is None:
                return False
            if lam.real > 0:
                hi, lam_hi = s, lam
            else:
                lo, lam_lo = s, lam
            return True

        for _ in range(MAX_BRACKET_STEPS if resolution is not None else 0):
            width = hi - lo
            if width <= resolution:
                break
            est, _ = crossing(lo, lam_lo, hi, lam_hi)
            a = min(max(est - 0.5 * resolution, lo + 0.05 * width), hi - 0.05 * width)
            if not narrow(a):
                break  # no equilibrium inside the bracket: keep what we have
            b = min(a + resolution, hi - 0.05 * width)
            if lo == a and hi - lo > resolution and lo < b < hi and not narrow(b):
                break
            if hi - lo > max(0.5 * width, resolution) and not narrow(0.5 * (lo + hi)):
                break
        onset, t = crossing(lo, lam_lo, hi, lam_hi)
        fr = (lam_lo.imag + t * (lam_hi.imag - lam_lo.imag)) / (2 * math.pi)
        whirl, bracket = fr * 60.0 / onset, hi - lo
    md = root_mode(linearize(params, hi), lam_hi)
    return StabilityPoint(values, float(onset), float(whirl), f"{md.body}-{md.whirl}", zmin,
                          status, bracket)


def stability_map(params: SimParams, vary: Sequence[tuple[str, Sequence[float]]],
                  speeds_rpm: Sequence[float] | np.ndarray, *,
                  resolution_rpm: float | None = None, workers: int | None = 1,
                  scheduler: str | None = None) -> StabilityMap:
    """Onset speed of instability and lowest modal damping over a parameter grid.

    Parameters
    ----------
    params : SimParams
        Base rig description.
    vary : sequence of (key, values)
        One or two config keys (``"bearing.clearance_um"``, TOML units) and their
        values; the grid is their outer product.
    speeds_rpm : sequence of float
        Scan speeds (ascending). At every grid point the eigenvalues are computed at
        these speeds up to the first unstable one; the onset lies between it and the
        scan speed before (see ``resolution_rpm``). A window of instability narrower
        than the scan step can be missed, as with any speed list.
    resolution_rpm : float, optional
        Width, rpm, to which that bracket is narrowed before the onset is interpolated
        in ζ inside it: trial speeds on the sign of the least damped root's real part,
        placed where ζ interpolates to zero (≈ 2 eigenvalue solutions per point when
        ζ is close to linear). The onset then agrees with the one a scan at a step of
        ``resolution_rpm`` finds to within ``resolution_rpm`` (tested). None (default):
        interpolate within the scan step. Each point reports its bracket width
        (``onset_bracket_rpm``).
    workers, scheduler
        As :func:`natural_frequencies` (one task per grid point).

    Raises
    ------
    ConfigError
        Unknown key, no values, a value that makes the bearing impossible, or a speed
        outside what growth allows at some grid point — all checked before computing.
    """
    from sim_bridge.params import apply_overrides

    if not 1 <= len(vary) <= 2:
        raise ConfigError(f"--vary: give one or two keys (got {len(vary)})")
    keys = tuple(k for k, _ in vary)
    axes = tuple(np.atleast_1d(np.asarray(v, dtype=float)) for _, v in vary)
    for k, a in zip(keys, axes, strict=True):
        if a.size == 0:
            raise ConfigError(f"--vary {k}: the range is empty")
    speeds = np.atleast_1d(np.asarray(speeds_rpm, dtype=float))
    if speeds.size == 0:
        raise ConfigError("speeds_rpm: no speed given")
    if np.any(np.diff(speeds) <= 0.0):
        raise ConfigError("speeds_rpm: the scan speeds must be strictly ascending")
    if resolution_rpm is not None and not (math.isfinite(resolution_rpm)
                                           and resolution_rpm > 0.0):
        raise ConfigError(f"resolution_rpm: must be finite and > 0, got {resolution_rpm!r}")
    res = None if resolution_rpm is None else float(resolution_rpm)
    grids = np.meshgrid(*axes, indexing="ij")
    tasks = []
    for idx in np.ndindex(grids[0].shape):
        vals = tuple(float(g[idx]) for g in grids)
        over = [f"{k}={v!r}" for k, v in zip(keys, vals, strict=True)]
        try:
            p = apply_overrides(params, over)
            for s in speeds:
                p.check_speed(float(s))
        except ConfigError as exc:
            where = ", ".join(f"{k} = {v:g}" for k, v in zip(keys, vals, strict=True))
            raise ConfigError(f"--vary at {where}: {exc}") from None
        tasks.append((p, vals, speeds, res))
    points = run_tasks(_stability_task, tasks, workers=workers, scheduler=scheduler)
    return StabilityMap(keys, axes, speeds, tuple(points), res)
