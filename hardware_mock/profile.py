"""Closed-form speed profile and rotor angle of a scenario.

The rotor angle θ(t) is the integral of the speed, written in closed form for
every phase, so the ground-truth phase is exact (no numerical integration, no
drift).  θ is the angle of the tach mark (and of the default imbalance) from
the −X_rig direction, measured in the direction of rotation (+Z, from +X
toward +Y): θ ≡ 0 (mod 2π) exactly when the mark points at −X_rig, which is
when the tach (looking along −X_rig) fires.

Phases (``kind``) and their closed forms, with ``d = t − t_start``:

* ``rest``:     ω = 0,                      θ = θ_s
* ``spinup``:   ω = ω_m (2u − u²), u = d/T, θ = θ_s + ω_m T (u² − u³/3)
* ``dwell``:    ω = ω_m,                    θ = θ_s + ω_m d
* ``coast``:    ω = ω_m e^{−d/τ},           θ = θ_s + ω_m τ (1 − e^{−d/τ})
* ``stop``:     ω = ω_td (1 − d/T),         θ = θ_s + ω_td (d − d²/(2T))

The inverse (time at a given angle, used for the true tach edge times) is
closed form as well, except for the spin-up cubic, which is solved by a
safeguarded Newton iteration to machine precision.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from hardware_mock.scenario import Scenario

__all__ = ["Segment", "SpeedProfile"]

TWO_PI = 2.0 * math.pi
RPM_TO_RAD_S = TWO_PI / 60.0


@dataclass(frozen=True)
class Segment:
    """One phase of the profile (see the module docstring)."""

    kind: str
    t0: float
    t1: float
    theta0: float
    omega0: float  # speed at t0 (ω_m for spinup/dwell/coast; ω_td for stop)
    param: float  # T for spinup/stop, τ for coast, unused otherwise

    @property
    def theta1(self) -> float:
        """Angle at the segment end."""
        return float(_angle(self, np.array([self.t1]))[0])


def _angle(seg: Segment, t: np.ndarray) -> np.ndarray:
    d = t - seg.t0
    k = seg.kind
    if k == "rest":
        return np.full_like(d, seg.theta0)
    if k == "dwell":
        return seg.theta0 + seg.omega0 * d
    if k == "spinup":
        T = seg.param
        u = d / T
        return seg.theta0 + seg.omega0 * T * (u * u * (1.0 - u / 3.0))
    if k == "coast":
        tau = seg.param
        return seg.theta0 - seg.omega0 * tau * np.expm1(-d / tau)
    if k == "stop":
        T = seg.param
        return seg.theta0 + seg.omega0 * d * (1.0 - d / (2.0 * T))
    raise AssertionError(k)


def _speed(seg: Segment, t: np.ndarray) -> np.ndarray:
    d = t - seg.t0
    k = seg.kind
    if k == "rest":
        return np.zeros_like(d)
    if k == "dwell":
        return np.full_like(d, seg.omega0)
    if k == "spinup":
        u = d / seg.param
        return seg.omega0 * u * (2.0 - u)
    if k == "coast":
        return seg.omega0 * np.exp(-d / seg.param)
    if k == "stop":
        return seg.omega0 * (1.0 - d / seg.param)
    raise AssertionError(k)


def _time_at(seg: Segment, theta: np.ndarray) -> np.ndarray:
    """Inverse of :func:`_angle` on a moving segment (theta within the segment)."""
    dth = theta - seg.theta0
    k = seg.kind
    if k == "dwell":
        return seg.t0 + dth / seg.omega0
    if k == "coast":
        tau = seg.param
        return seg.t0 - tau * np.log1p(-dth / (seg.omega0 * tau))
    if k == "stop":
        T = seg.param
        a = seg.omega0 / T
        disc = np.maximum(seg.omega0 * seg.omega0 - 2.0 * a * dth, 0.0)
        return seg.t0 + 2.0 * dth / (seg.omega0 + np.sqrt(disc))
    if k == "spinup":
        T = seg.param
        c = np.clip(dth / (seg.omega0 * T), 0.0, 2.0 / 3.0)  # g(u) = u² − u³/3 on [0, 1]
        u = np.sqrt(1.5 * c)  # start between the small-u (u²) and u=1 behaviours
        u = np.clip(u, 0.0, 1.0)
        lo = np.zeros_like(u)
        hi = np.ones_like(u)
        for _ in range(60):
            g = u * u * (1.0 - u / 3.0) - c
            lo = np.where(g < 0, u, lo)
            hi = np.where(g >= 0, u, hi)
            dg = u * (2.0 - u)
            with np.errstate(divide="ignore", invalid="ignore"):
                step = np.where(dg > 0, g / dg, 0.0)
            un = u - step
            bad = ~((un > lo) & (un < hi))
            un = np.where(bad, 0.5 * (lo + hi), un)
            if np.all(np.abs(un - u) <= 1e-16 + 1e-15 * np.abs(u)):
                u = un
                break
            u = un
        return seg.t0 + u * T
    raise ValueError(f"no inverse on a {k!r} segment")


class SpeedProfile:
    """Piecewise closed-form speed ω(t) and angle θ(t) of a :class:`Scenario`.

    Parameters
    ----------
    scenario
        The scenario whose speed profile to build.

    Attributes
    ----------
    segments
        The phases, contiguous in time from 0 to :attr:`end_s`.
    natural_end_s
        Natural end of the profile (every phase run to its end).
    end_s
        End of the motion: ``natural_end_s``, or ``scenario.duration_s`` if that
        is shorter (the motion is cut there).  From then on the rotor rests at
        :attr:`final_angle`.

    Examples
    --------
    >>> from hardware_mock.scenario import SCENARIOS
    >>> p = SpeedProfile(SCENARIOS["dwell"])
    >>> round(float(p.speed(np.array([1.0]))[0]) * 60 / (2 * np.pi), 6)
    60000.0
    """

    def __init__(self, scenario: Scenario) -> None:
        sc = scenario
        w_max = sc.max_speed_rpm * RPM_TO_RAD_S
        th = math.radians(sc.initial_angle_deg)
        t = 0.0
        segs: list[Segment] = []

        def add(kind: str, dur: float, omega0: float, param: float) -> None:
            nonlocal t, th
            if dur <= 0:
                return
            seg = Segment(kind, t, t + dur, th, omega0, param)
            segs.append(seg)
            th = seg.theta1
            t = seg.t1

        add("rest", sc.pre_roll_s, 0.0, 0.0)
        add("spinup", sc.spinup_s, w_max, sc.spinup_s)
        add("dwell", sc.dwell_s, w_max, 0.0)
        if sc.coastdown:
            w_td = sc.touchdown_rpm * RPM_TO_RAD_S
            add("coast", sc.coastdown_tau_s * math.log(w_max / w_td), w_max, sc.coastdown_tau_s)
            # Linear stop; lengthen it (by < 4π/ω_td, one revolution of travel) so the
            # mark ends at θ ≡ π: half a turn from the sensor, tach idle at rest.
            travel = 0.5 * w_td * sc.stop_s
            extra = (math.pi - (th + travel)) % TWO_PI
            stop_T = 2.0 * (travel + extra) / w_td
            add("stop", stop_T, w_td, stop_T)
            add("rest", sc.post_roll_s, 0.0, 0.0)
        self.natural_end_s: float = t
        # drive air: on at the start of the motion, off when the coast-down begins
        moving = [s for s in segs if s.kind != "rest"]
        coast = [s for s in segs if s.kind == "coast"]
        self.air_on_s: float = moving[0].t0 if moving else math.inf
        self.air_off_s: float = coast[0].t0 if coast else math.inf
        self.air_release_s: float = sc.drive_air_release_s
        if sc.duration_s is not None and sc.duration_s < t:
            # truncate: the motion stops dead at duration_s (the record ends there)
            cut = sc.duration_s
            keep = [s for s in segs if s.t0 < cut]
            last = keep[-1]
            keep[-1] = Segment(last.kind, last.t0, cut, last.theta0, last.omega0, last.param)
            segs = keep
            t = cut
            th = keep[-1].theta1
        self.segments: tuple[Segment, ...] = tuple(segs)
        self.end_s: float = t
        self.final_angle: float = th
        self._t0 = np.array([s.t0 for s in segs] or [0.0])
        self._w_max = w_max
        self._q_cache: dict[tuple[int, float, float], np.ndarray] = {}
        self._arange: dict[int, np.ndarray] = {}
        self._t0_list = [s.t0 for s in segs]

    # ------------------------------------------------------------ evaluation
    def _index(self, t: np.ndarray) -> np.ndarray:
        return np.searchsorted(self._t0, t, side="right") - 1

    def angle_speed(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rotor angle θ (rad, unwrapped) and speed ω (rad/s) at times ``t_s``.

        Before 0 and after :attr:`end_s` the rotor is at rest.
        """
        t = np.asarray(t_s, dtype=np.float64)
        theta = np.empty_like(t)
        omega = np.zeros_like(t)
        if not self.segments:
            theta.fill(self.final_angle)
            return theta, omega
        if t.size:
            tmin, tmax = float(t.min()), float(t.max())
            i0 = int(np.searchsorted(self._t0, tmin, side="right")) - 1
            i1 = int(np.searchsorted(self._t0, tmax, side="right")) - 1
            if i0 == i1 and i0 >= 0 and tmax < self.end_s:  # the usual case: one segment
                seg = self.segments[i0]
                return _angle(seg, t), _speed(seg, t)
        first = self.segments[0]
        theta[...] = first.theta0
        idx = self._index(t)
        after = t >= self.end_s
        theta[after] = self.final_angle
        lo = int(idx.min()) if idx.size else 0
        hi = int(idx.max()) if idx.size else -1
        for i in range(max(lo, 0), hi + 1):
            seg = self.segments[i]
            m = (idx == i) & ~after
            if m.any():
                theta[m] = _angle(seg, t[m])
                omega[m] = _speed(seg, t[m])
        return theta, omega

    def angle_speed_grid(
        self, i0: int, n: int, fs: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Times ``(i0 + arange(n)) / fs`` with their angle and speed (fast path).

        Same values as :meth:`angle_speed` to ~1e-10 rad.  When the whole grid
        lies in one segment the closed form is evaluated directly; inside a
        coast-down ``e^{−t/τ}`` comes from a cached geometric sequence instead
        of one exponential per sample.
        """
        ar = self._arange.get(n)
        if ar is None:
            ar = np.arange(n, dtype=np.float64)
            self._arange = {n: ar}
        t = (i0 + ar) / fs
        if n == 0 or not self.segments:
            theta, omega = self.angle_speed(t)
            return t, theta, omega
        t_a, t_b = float(t[0]), float(t[-1])
        i_a = bisect.bisect_right(self._t0_list, t_a) - 1
        i_b = bisect.bisect_right(self._t0_list, t_b) - 1
        if i_a != i_b or i_a < 0 or t_b >= self.end_s:
            theta, omega = self.angle_speed(t)
            return t, theta, omega
        seg = self.segments[i_a]
        k = seg.kind
        if k == "coast":
            tau = seg.param
            key = (n, fs, tau)
            q = self._q_cache.get(key)
            if q is None:
                q = np.exp(-ar / (fs * tau))
                self._q_cache = {key: q}
            e = math.exp(-(i0 / fs - seg.t0) / tau) * q
            return t, seg.theta0 + (seg.omega0 * tau) * (1.0 - e), seg.omega0 * e
        if k == "dwell":
            return t, seg.theta0 + seg.omega0 * (t - seg.t0), np.full(n, seg.omega0)
        if k == "rest":
            return t, np.full(n, seg.theta0), np.zeros(n)
        return t, _angle(seg, t), _speed(seg, t)

    def air(self, t_s: np.ndarray) -> np.ndarray:
        """Drive-air factor in [0, 1]: smoothstep ramps of ``drive_air_release_s``
        starting when the air goes on (start of the motion; already on if the
        record starts in motion) and off (start of the coast-down); 0 at rest
        after the end of the motion."""
        t = np.asarray(t_s, dtype=np.float64)
        tr = self.air_release_s
        if self.air_on_s == math.inf:
            return np.zeros_like(t)
        if self.air_on_s <= 0.0:
            up = np.ones_like(t)
        else:
            up = np.clip((t - self.air_on_s) / tr, 0.0, 1.0)
            up = up * up * (3.0 - 2.0 * up)
        if self.air_off_s < math.inf:
            dn = np.clip((t - self.air_off_s) / tr, 0.0, 1.0)
            up = up * (1.0 - dn * dn * (3.0 - 2.0 * dn))
        return np.where(t < self.end_s, up, 0.0)

    def air_sorted(self, t_s: np.ndarray) -> np.ndarray:
        """:meth:`air` for increasing times (a constant array unless a ramp or the end
        of the motion falls inside)."""
        t = np.asarray(t_s, dtype=np.float64)
        if t.size == 0:
            return np.zeros(0)
        a, b = float(t[0]), float(t[-1])
        tr = self.air_release_s
        on, off, end = self.air_on_s, self.air_off_s, self.end_s
        for lo, hi in ((on, on + tr), (off, off + tr), (end, end)):
            if lo <= b and a <= hi:
                return self.air(t)
        return np.full(t.size, float(self.air(np.array([a]))[0]))

    def speed(self, t_s: np.ndarray) -> np.ndarray:
        """Speed ω (rad/s) at times ``t_s``."""
        return self.angle_speed(t_s)[1]

    def angle(self, t_s: np.ndarray) -> np.ndarray:
        """Unwrapped rotor angle θ (rad) at times ``t_s``."""
        return self.angle_speed(t_s)[0]

    def times_at_angles(self, theta: np.ndarray) -> np.ndarray:
        """First time at which the rotor reaches each angle (sorted input not needed).

        Angles outside the swept range give NaN.
        """
        theta = np.asarray(theta, dtype=np.float64)
        out = np.full(theta.shape, np.nan)
        for seg in self.segments:
            if seg.kind == "rest":
                continue
            th1 = seg.theta1
            m = (theta >= seg.theta0) & (theta < th1) & np.isnan(out)
            if m.any():
                out[m] = np.clip(_time_at(seg, theta[m]), seg.t0, seg.t1)
        return out
