"""Orbit simulation at one constant speed (contract §6).

>>> from sim_bridge.params import load_config
>>> from sim_bridge.orbit import simulate_speed
>>> run = simulate_speed(load_config("rig"), 90_000.0, revs=40, keep_revs=5)
>>> run.status
'ok'
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sim_bridge import _kernels as kn
from sim_bridge.dynamics import Model, build_model
from sim_bridge.params import SimParams

__all__ = ["RampRun", "SpeedRun", "StaticState", "simulate_ramp", "simulate_speed", "static_state",
           "steps_per_rev"]


@dataclass(frozen=True)
class StaticState:
    """Static equilibrium under the constant loads (gravity, external load)."""

    ok: bool
    iterations: int
    q: np.ndarray  # (nq,) generalised coordinates
    pressure: np.ndarray  # (npad, nt, nz) P = p/pa on the half pads
    film_m: np.ndarray  # (npad, nt, nz) h
    pad_load_n: np.ndarray  # (npad,) film force on each pad along its pivot direction
    model: Model = field(repr=False)

    @property
    def rotor_m(self) -> tuple[float, float]:
        return float(self.q[0]), float(self.q[1])


@dataclass(frozen=True)
class SpeedRun:
    """Result of :func:`simulate_speed` (small and picklable).

    Rotor and shell motion are in the MODEL frame (x̃ down, ỹ horizontal), metres;
    the rotor's 0° mark is at angle ω·t (along +x̃ at t = 0), the imbalance at
    ω·t + ``imbalance.phase_deg``. ``t_s`` covers the kept
    revolutions with ``samples_per_rev`` uniform samples per revolution.
    """

    speed_rpm: float
    t_s: np.ndarray
    rotor_x_m: np.ndarray
    rotor_y_m: np.ndarray
    shell_x_m: np.ndarray
    shell_y_m: np.ndarray
    pad_tilt_rad: np.ndarray  # (n_pads, n)
    pad_defl_m: np.ndarray  # (n_pads, n)
    min_film_m: float  # over the kept revolutions
    growth_m: float
    status: str  # "ok" | "contact" | "unstable" | "error"
    message: str
    samples_per_rev: int = 0
    revs_done: float = 0.0
    bearing_number: float = 0.0
    static_rotor_m: tuple[float, float] = (0.0, 0.0)
    min_film_history_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    pressure: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)))  # final P, half pads
    film_m: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)))  # final h, half pads
    newton_per_step: float = 0.0

    @property
    def speed_krpm(self) -> float:
        return self.speed_rpm / 1e3

    @property
    def sample_rate_hz(self) -> float:
        return self.samples_per_rev * self.speed_rpm / 60.0


def steps_per_rev(params: SimParams, speed_rpm: float, samples_per_rev: int | None = None) -> int:
    """Implicit steps per revolution: ``solver.steps_per_rev``, more if the step
    would exceed ``solver.max_step_us`` (keeps the pad modes resolved at low speed)."""
    if samples_per_rev is not None:
        if int(samples_per_rev) < 8:
            raise ValueError(f"samples_per_rev must be >= 8 (got {samples_per_rev})")
        return int(samples_per_rev)
    t_rev = 60.0 / speed_rpm
    return max(params.solver.steps_per_rev, math.ceil(t_rev / params.solver.max_step))


def _film_m(model: Model, q: np.ndarray) -> np.ndarray:
    H = np.empty_like(model.Hb)
    kn._film_h(model.Hb, model.dH, q, model.npad, H)
    return H * model.clearance


def static_state(params: SimParams, speed_rpm: float, *, model: Model | None = None) -> StaticState:
    """Steady film and static equilibrium of rotor, pads and shell (imbalance off)."""
    m = model if model is not None else build_model(params, speed_rpm)
    P = np.ones_like(m.Hb)
    q = np.zeros(m.nq)
    status, its, _hmin = kn.static_equilibrium(
        m.Hb, m.dH, m.A, m.shr, m.shx, m.shy, P, q, m.K, m.act, m.Fc, m.Tm, m.mix, m.kt, m.lam,
        m.dth, m.dz, m.fs, m.cs, m.clearance, m.qscale, 1e-11, 400, 30.0)
    idel = 4 + m.npad + np.arange(m.npad)
    # film force along each pad's pivot direction (the pad's radial generalised force)
    rel = m.dH[..., 3] * m.clearance  # cos(θ − θp)
    load = m.fs / m.clearance * np.einsum("pij,ij,pij->p", P - 1.0, m.A, rel)
    del idel
    return StaticState(ok=status == kn.STATUS_OK, iterations=int(its), q=q, pressure=P,
                       film_m=_film_m(m, q), pad_load_n=load, model=m)


def _instability(rmax: np.ndarray, clearance: float) -> str:
    """Message if the orbit is still growing at the end of the run, else ''.

    ``rmax`` is the largest rotor excursion from the static position in every
    revolution of the whole run. Still growing when the maximum over the last
    third of the run exceeds that over the middle third by 10 % and by more
    than 0.02 C. Windows of ≥ 1/3 of the run span the slow beating of a bounded
    sub-synchronous limit cycle with 1X, so such orbits are not flagged.
    """
    third = len(rmax) // 3
    if third < 2:
        return ""
    mid = rmax[-2 * third:-third].max()
    last = rmax[-third:].max()
    if last > 1.1 * mid and last - mid > 0.02 * clearance:
        return (f"orbit still growing: largest excursion {mid * 1e6:.2f} -> {last * 1e6:.2f} um "
                "(middle -> last third of the run)")
    return ""


def _integrate(model: Model, params: SimParams, P, q, v, dt, nsteps, keep_from, out_q, out_h,
               angle0: float = 0.0, spr: int = 1, out_rmax: np.ndarray | None = None):
    """One call of the compiled integrator; ``angle0`` is the rotor (tach mark) angle at
    the start, the imbalance leads it by ``imbalance.phase_deg``."""
    if out_rmax is None:
        out_rmax = np.zeros(0)
    return kn.integrate(
        model.Hb, model.dH, model.A, model.shr, model.shx, model.shy, P, q, v, model.M,
        model.Cm, model.K, model.act, model.Fc, model.Tm, model.mix, model.imb, model.omega,
        angle0 + params.imbalance.phase, dt, nsteps, keep_from, model.kt, model.lam, model.dth,
        model.dz, model.fs,
        model.cs, model.clearance, model.qscale, params.solver.newton_tol,
        params.solver.newton_max_iter, out_q, out_h, spr, out_rmax)


def simulate_speed(params: SimParams, speed_rpm: float, *, revs: int = 200, keep_revs: int = 20,
                   samples_per_rev: int | None = None) -> SpeedRun:
    """Simulate ``revs`` revolutions at constant speed from static equilibrium.

    Parameters
    ----------
    params : SimParams
        Validated rig description.
    speed_rpm : float
        Rotor speed, rpm (> 0).
    revs, keep_revs : int
        Revolutions simulated and kept at the end (keep_revs <= revs).
    samples_per_rev : int, optional
        Implicit time steps (= output samples) per revolution; by default
        :func:`steps_per_rev`.

    Returns
    -------
    SpeedRun
        status "contact" when the film closes (min h <= 0, reported with the
        speed), "unstable" when the orbit grows without bound, "error" when the
        Newton iteration fails for another reason; never NaN data.

    Raises
    ------
    ValueError
        Bad arguments, or growth that closes the clearance at this speed.
    """
    if int(revs) < 1 or int(keep_revs) < 1 or int(keep_revs) > int(revs):
        raise ValueError(f"need 1 <= keep_revs <= revs (got revs={revs}, keep_revs={keep_revs})")
    model = build_model(params, speed_rpm)
    spr = steps_per_rev(params, speed_rpm, samples_per_rev)
    dt = 60.0 / speed_rpm / spr
    nsteps = int(revs) * spr
    nkeep = int(keep_revs) * spr
    keep_from = nsteps - nkeep
    npad = model.npad
    st = static_state(params, speed_rpm, model=model)
    base = dict(speed_rpm=float(speed_rpm), growth_m=model.growth, samples_per_rev=spr,
                bearing_number=model.lam, static_rotor_m=st.rotor_m)

    def empty(status: str, message: str, hmin: float, revs_done: float) -> SpeedRun:
        z = np.zeros(0)
        return SpeedRun(t_s=z, rotor_x_m=z, rotor_y_m=z, shell_x_m=z, shell_y_m=z,
                        pad_tilt_rad=np.zeros((npad, 0)), pad_defl_m=np.zeros((npad, 0)),
                        min_film_m=hmin, status=status, message=message, revs_done=revs_done,
                        pressure=st.pressure, film_m=st.film_m, **base)

    if not st.ok:
        hmin = float(st.film_m.min())
        if hmin < 0.05 * model.clearance:
            return empty("contact", f"no static equilibrium at {speed_rpm / 1e3:.2f} krpm: the "
                         f"film closes (min film {hmin * 1e6:.2f} um)", hmin, 0.0)
        return empty("error", f"static equilibrium did not converge at {speed_rpm / 1e3:.2f} krpm",
                     hmin, 0.0)
    P = st.pressure.copy()
    q = st.q.copy()
    v = np.zeros(model.nq)
    out_q = np.zeros((nkeep, model.nq))
    out_h = np.zeros(nkeep)
    rmax = np.zeros(int(revs))
    status, done, its, hmin_all = _integrate(model, params, P, q, v, dt, nsteps, keep_from,
                                             out_q, out_h, 0.0, spr, rmax)
    C = model.clearance
    revs_done = done / spr
    if status == kn.STATUS_CONTACT:
        return empty("contact", f"contact (min film <= 0) at {speed_rpm / 1e3:.2f} krpm after "
                     f"{revs_done:.1f} revolutions", min(float(hmin_all) * C, 0.0), revs_done)
    if status != kn.STATUS_OK:
        return empty("error" if hmin_all > 0.05 else "contact",
                     f"Newton iteration failed at {speed_rpm / 1e3:.2f} krpm after "
                     f"{revs_done:.1f} revolutions (min film {hmin_all * C * 1e6:.2f} um)",
                     float(hmin_all) * C, revs_done)
    t = (keep_from + 1 + np.arange(nkeep)) * dt
    x, y = out_q[:, 0].copy(), out_q[:, 1].copy()
    msg = _instability(rmax, C)
    if not msg and np.hypot(x, y).max() > 5.0 * C:
        msg = "rotor excursion exceeds 5 clearances"
    status_s = "unstable" if msg else "ok"
    return SpeedRun(t_s=t, rotor_x_m=x, rotor_y_m=y, shell_x_m=out_q[:, 2].copy(),
                    shell_y_m=out_q[:, 3].copy(),
                    pad_tilt_rad=out_q[:, 4:4 + npad].T.copy(),
                    pad_defl_m=out_q[:, 4 + npad:4 + 2 * npad].T.copy(),
                    min_film_m=float(out_h.min() * C), status=status_s,
                    message=msg or f"{revs} revolutions at {speed_rpm / 1e3:.2f} krpm",
                    revs_done=revs_done, min_film_history_m=out_h * C, pressure=P,
                    film_m=_film_m(model, q), newton_per_step=its / max(done, 1), **base)


@dataclass(frozen=True)
class RampRun:
    """Run-up or coast-down: the speed changes once per revolution (model frame, SI).

    ``angle_rad`` is the imbalance (rotor) angle at every sample, continuous over
    the whole run (0 at t = 0 along +x̃), for a tach synthesised from it.
    """

    t_s: np.ndarray
    speed_rpm: np.ndarray
    angle_rad: np.ndarray
    rotor_x_m: np.ndarray
    rotor_y_m: np.ndarray
    shell_x_m: np.ndarray
    shell_y_m: np.ndarray
    min_film_m: np.ndarray  # per sample
    status: str
    message: str


def simulate_ramp(params: SimParams, start_rpm: float, stop_rpm: float, *, revs: int,
                  samples_per_rev: int | None = None) -> RampRun:
    """Speed varying linearly from ``start_rpm`` to ``stop_rpm`` over ``revs`` revolutions.

    Each revolution runs at its own constant speed (bearing number, growth,
    imbalance force and Couette shear updated per revolution; the time step
    restarts with one backward-Euler step), starting from static equilibrium at
    ``start_rpm``; the state carries over continuously. Stops at the first
    contact or Newton failure (status and message say where).

    Raises
    ------
    ValueError
        Bad arguments, or growth closing the clearance at a speed of the ramp.
    """
    if int(revs) < 1:
        raise ValueError(f"revs must be >= 1 (got {revs})")
    seg_speeds = start_rpm + (stop_rpm - start_rpm) * (np.arange(int(revs)) + 0.5) / int(revs)
    params.check_speed(start_rpm)
    params.check_speed(stop_rpm)
    st = static_state(params, float(start_rpm))
    if not st.ok:
        raise ValueError(f"no static equilibrium at the ramp start {start_rpm / 1e3:.2f} krpm")
    P, q = st.pressure.copy(), st.q.copy()
    v = np.zeros_like(q)
    chunks: list[tuple[np.ndarray, ...]] = []
    t0, angle, status, message = 0.0, 0.0, "ok", ""
    for s in seg_speeds:
        model = build_model(params, float(s))
        spr = steps_per_rev(params, float(s), samples_per_rev)
        dt = 60.0 / s / spr
        out_q = np.zeros((spr, model.nq))
        out_h = np.zeros(spr)
        code, done, _its, hmin = _integrate(model, params, P, q, v, dt, spr, 0, out_q, out_h,
                                            angle)
        k = np.arange(1, done + 1)
        chunks.append((t0 + k * dt, np.full(done, s), angle + model.omega * k * dt,
                       out_q[:done, 0], out_q[:done, 1], out_q[:done, 2], out_q[:done, 3],
                       out_h[:done] * model.clearance))
        if code != kn.STATUS_OK:
            status = "contact" if code == kn.STATUS_CONTACT or hmin < 0.05 else "error"
            message = (f"{status} at {s / 1e3:.2f} krpm "
                       f"(t = {t0 + done * dt:.4f} s, min film {hmin * model.clearance * 1e6:.2f} um)")
            break
        t0 += spr * dt
        angle = (angle + model.omega * spr * dt) % (2.0 * math.pi)
    cols = [np.concatenate(c) for c in zip(*chunks, strict=True)]
    return RampRun(t_s=cols[0], speed_rpm=cols[1], angle_rad=cols[2], rotor_x_m=cols[3],
                   rotor_y_m=cols[4], shell_x_m=cols[5], shell_y_m=cols[6], min_film_m=cols[7],
                   status=status,
                   message=message or f"{revs} revolutions from {start_rpm / 1e3:.2f} to "
                   f"{stop_rpm / 1e3:.2f} krpm")
