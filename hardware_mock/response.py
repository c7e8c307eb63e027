"""Rotor response, probe and tach models of the simulated rig (vectorised numpy).

This module is the *definition* of the ground truth: :class:`RotorModel`
turns a :class:`~hardware_mock.scenario.Scenario` into SI constants and
evaluates, at any rotor angle θ and speed ω, the phasors, the whirl, the DC
position, the probe voltages and the tach voltage.  The fast synthesis kernel
(:mod:`hardware_mock._kernels.synth`) computes the same formulas sample by sample
and is tested against this module.

Geometry and sign conventions
-----------------------------
* Rig frame: X horizontal, Y vertical (up), rotation +Z (from +X toward +Y).
  Complex rotor position ``z = X + iY``.
* Rotor angle θ: angle of the tach mark measured from −X_rig in the direction
  of rotation, so the mark points along ``−e^{iθ}`` and θ ≡ 0 (mod 2π) at every
  tach rising edge (the sensor looks along −X_rig).
* Measurement convention (postproc): the order-n component of a probe's
  displacement is ``Re(P e^{inθ})``; ``|P|`` is the 0-pk amplitude and
  ``angle(P) = φ`` the measured phase, ``ψ = −φ`` the lag from the tach rising
  edge to the response peak.
* 1X response: the imbalance (at ``β = imbalance_angle_deg`` from the mark in
  the rotation direction) points along ``e^{i(θ+π+β)}``; the rotor centre is
  ``z₁ = e·g_p·H(Ω)·e^{i(θ+π+β)}`` with ``H = Ω²/(1 − Ω² + 2iζΩ)``, i.e. it lags
  the imbalance by the response lag ``φ_r = arg(1 − Ω² + 2iζΩ)`` (0° → 180°).
  The forward ellipse scales X by ``a_x`` and Y by ``a_y``::

      P_X = a_x c,   P_Y = −i a_y c,   c = e g_p H(Ω) e^{i(π+β)}

  so ψ_X = φ_r + 180°, ψ_Y = φ_r + 270° (mod 360°): lag 0°, 90°, 180° give
  ψ_X = 180°, 270°, 0° and ψ_Y = 270°, 0°, 90° (docs/background/methods.md).
* Runout: a surface profile ``h(ϑ) = ρ_n cos(n(ϑ − ϑ_n))`` fixed in the rotor
  (ϑ from the mark in the rotation direction, h > 0 = surface closer to the
  probe).  The horizontal probe sits at −X (it sees ϑ = −θ and reads
  ``x = −h``), the vertical probe at +Y (ϑ = −θ − π/2, reads ``y = +h``)::

      P_X,n = −ρ_n e^{inϑ_n},   P_Y,n = ρ_n e^{in(ϑ_n + π/2)}

* 2X and 6X: forward circular components fixed in the rotor frame,
  ``z_n = A_n g_p (N/120 krpm)² e^{i(nθ + γ_n)}``, ellipse-scaled like 1X.
* Whirl: forward, ``z_w = A_w g_p E(N) e^{iΦ}`` ellipse-scaled, with
  ``Φ = r θ + Φ_mod(t)`` (``r`` the whirl ratio, ``Φ_mod`` a smooth random
  phase modulation: a cubic B-spline through normal knots every
  ``whirl_jitter_time_s``) and ``E`` a speed window: 1 inside
  [whirl_start_rpm, whirl_end_rpm], smoothstep ramps of ``whirl_taper_rpm``
  centred on both ends.
* DC position: ``x_dc = s_x (N/120 krpm)²``, ``y_dc = l_y (N/120 krpm)`` per
  plane (0 at rest), plus the drive-air push ``drive_air_push_um`` × the air
  factor (1 while the turbine air is on, smooth ramps at switch-on and at the
  start of the coast-down).
* Probe voltage (proximitor output, negative and proportional to the gap;
  net amplifier gain 1).  Horizontal probes at −X: gap ``g₀ + x``; vertical
  probes at +Y: gap ``g₀ − y``; ``v = −k·gap``.  Hence ``v_H = −k(g₀ + x)``
  (channel ``inverted=True``) and ``v_V = −k(g₀ − y)``; the channels'
  ``dc_offset_m`` (−g₀ for H, +g₀ for V) makes
  :meth:`postproc.model.ChannelInfo.to_displacement_m` read +X/+Y
  displacement, 0 at rest.  The board clips at ±clip_v.
* Tach: idle level, the on level while the target (duty × 360° from the mark
  against the rotation, i.e. θ ∈ [0, 2π·duty)) passes.  The rising edge
  (:func:`rise_shape`, ``tach_edge_s`` long) is straight within
  ±``tach_edge_linear_s`` of the instant it crosses ``tach_ref_level_v``,
  and that instant is θ ≡ 0 exactly; so at ≥ 95 kS/s a linearly
  interpolated crossing of that level is exact but for noise.  The falling
  edge (:func:`edge_shape`, ``tach_fall_s``) is centred on θ ≡ 2π·duty.
  At zero speed the tach idles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hardware_mock._hashing import hash_normal, hash_uniform
from hardware_mock.scenario import REFERENCE_SPEED_RPM, Scenario
from hardware_mock.shapes import RiseShape, edge_shape, rise_shape, smoothstep

__all__ = ["ORDERS", "PROBE_ROLES", "RotorModel"]

PROBE_ROLES: tuple[str, str, str, str] = ("FH", "FV", "RH", "RV")
ORDERS: tuple[int, int, int] = (1, 2, 6)
TWO_PI = 2.0 * math.pi
RPM = TWO_PI / 60.0  # rad/s per rpm
UM = 1e-6

# hash streams (so different random patterns never share numbers)
STREAM_MISSING = 11
STREAM_WHIRL = 13
STREAM_NOISE = 17

_CHUNK = 8192  # pattern values are hashed and cached in chunks of this many indices

#: mean over x of Σ_k B3'(x − k)² for the cubic B-spline B3 (= ∫B3'² dx)
_BSPLINE_DERIV_POWER = 2.0 / 3.0


def _bspline3(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cubic B-spline B3(x) (support [−2, 2]) and its derivative."""
    a = np.abs(x)
    s = np.sign(x)
    inner = a < 1.0
    outer = (a >= 1.0) & (a < 2.0)
    b = np.where(inner, 2.0 / 3.0 - a * a + 0.5 * a**3, np.where(outer, (2.0 - a) ** 3 / 6.0, 0.0))
    db = np.where(inner, -2.0 * a + 1.5 * a * a, np.where(outer, -0.5 * (2.0 - a) ** 2, 0.0))
    return b, db * s


@dataclass(frozen=True)
class ProbeConstants:
    """SI constants of one probe channel (see the module docstring)."""

    role: str
    plane: int  # 0 front, 1 rear
    horizontal: bool
    k1: complex  # 1X response phasor at H = 1 (metres)
    r1: complex  # 1X runout phasor (m)
    r2: complex  # 2X runout phasor (m)
    k2: complex  # 2X forward harmonic phasor at 120 krpm (m)
    k6: complex  # 6X forward harmonic phasor at 120 krpm (m)
    w: complex  # whirl phasor inside the whirl range (m)
    dc2: float  # DC coefficient of s² (m)
    dc1: float  # DC coefficient of s (m)
    push: float  # displacement while the drive air is on (m)
    gain_v_per_m: float
    gap_m: float
    noise_m: float

    @property
    def sign(self) -> float:
        """dv/d(displacement) / gain: −1 for horizontal probes (at −X), +1 vertical."""
        return -1.0 if self.horizontal else 1.0

    @property
    def rest_v(self) -> float:
        """Voltage at the rest gap."""
        return -self.gain_v_per_m * self.gap_m


class RotorModel:
    """SI constants of a scenario and the vectorised ground-truth formulas.

    Parameters
    ----------
    scenario
        The scenario.
    """

    def __init__(self, scenario: Scenario) -> None:
        sc = scenario
        self.scenario = sc
        self.omega_n = sc.critical_speed_rpm * RPM
        self.zeta = sc.damping_ratio
        self.omega_ref = REFERENCE_SPEED_RPM * RPM
        beta = math.radians(sc.imbalance_angle_deg)
        ax, ay = sc.ellipse_xy
        probes = []
        for r, role in enumerate(PROBE_ROLES):
            plane, horiz = r // 2, r % 2 == 0
            gp = sc.plane_gain[plane]
            # forward circular component c·e^{inθ}: X = Re(a_x c ...), Y = Re(−i a_y c ...)
            fwd = ax if horiz else -1j * ay
            k1 = fwd * sc.imbalance_response_um * UM * gp * np.exp(1j * (math.pi + beta))
            rho1, rho2 = sc.runout_1x_um[plane] * UM, sc.runout_2x_um[plane] * UM
            v1 = math.radians(sc.runout_1x_angle_deg[plane])
            v2 = math.radians(sc.runout_2x_angle_deg[plane])
            if horiz:
                r1 = -rho1 * np.exp(1j * v1)
                r2 = -rho2 * np.exp(2j * v2)
            else:
                r1 = rho1 * np.exp(1j * (v1 + math.pi / 2))
                r2 = rho2 * np.exp(2j * (v2 + math.pi / 2))
            k2 = fwd * sc.harmonic_2x_um * UM * gp * np.exp(1j * math.radians(sc.harmonic_2x_angle_deg))
            k6 = fwd * sc.harmonic_6x_um * UM * gp * np.exp(1j * math.radians(sc.harmonic_6x_angle_deg))
            w = fwd * sc.whirl_amp_um * UM * gp
            dc2 = sc.dc_shift_x_um[plane] * UM if horiz else 0.0
            dc1 = 0.0 if horiz else sc.dc_lift_y_um[plane] * UM
            push = sc.drive_air_push_um[0 if horiz else 1] * UM
            probes.append(
                ProbeConstants(
                    role=role,
                    plane=plane,
                    horizontal=horiz,
                    k1=complex(k1),
                    r1=complex(r1),
                    r2=complex(r2),
                    k2=complex(k2),
                    k6=complex(k6),
                    w=complex(w),
                    dc2=dc2,
                    dc1=dc1,
                    push=push,
                    gain_v_per_m=sc.probe_gain_v_per_mm[r] * 1e3,
                    gap_m=sc.probe_gap_mm[r] * 1e-3,
                    noise_m=sc.probe_noise_um * UM,
                )
            )
        self.probes: tuple[ProbeConstants, ...] = tuple(probes)
        # whirl
        self.whirl_ratio = sc.whirl_ratio
        self.whirl_lo = sc.whirl_start_rpm * RPM
        self.whirl_hi = sc.whirl_end_rpm * RPM
        self.whirl_taper = sc.whirl_taper_rpm * RPM
        self.whirl_dt = sc.whirl_jitter_time_s
        # knot sigma giving the requested rms frequency deviation
        self.whirl_sigma = (
            TWO_PI * sc.whirl_jitter_time_s * sc.whirl_jitter_hz / math.sqrt(_BSPLINE_DERIV_POWER)
        )
        # tach
        self.tach_idle = sc.tach_idle_v
        self.tach_swing = sc.tach_on_v - sc.tach_idle_v
        p = (sc.tach_ref_level_v - sc.tach_idle_v) / self.tach_swing
        self.tach_rise = RiseShape.make(p, sc.tach_edge_s, sc.tach_edge_linear_s)
        self.tach_fall = sc.tach_fall_s
        self.tach_duty_rad = TWO_PI * sc.tach_duty
        self.tach_extra_rad = TWO_PI * sc.tach_double_offset_rev
        self.tach_extra_width_rad = TWO_PI * sc.tach_double_duty
        self.pattern_seed = sc.pattern_seed
        self._caches: dict[str, dict[int, np.ndarray]] = {}

    # ---------------------------------------------------------------- response
    def h1(self, omega: np.ndarray) -> np.ndarray:
        """Rigid-body response ratio ``H = Ω²/(1 − Ω² + 2iζΩ)`` (complex)."""
        om = np.asarray(omega, dtype=np.float64) / self.omega_n
        om2 = om * om
        return om2 / ((1.0 - om2) + 2j * self.zeta * om)

    def response_lag_rad(self, omega: np.ndarray) -> np.ndarray:
        """Lag of the rotor centre behind the imbalance, 0 → π."""
        om = np.asarray(omega, dtype=np.float64) / self.omega_n
        return np.arctan2(2.0 * self.zeta * om, 1.0 - om * om)

    def speed_ratio2(self, omega: np.ndarray) -> np.ndarray:
        """(N / 120 krpm)²."""
        s = np.asarray(omega, dtype=np.float64) / self.omega_ref
        return s * s

    def phasors(self, omega: np.ndarray) -> dict[str, dict[int, np.ndarray]]:
        """Order-1, 2, 6 phasors per probe (m, measurement convention)."""
        h = self.h1(omega)
        s2 = self.speed_ratio2(omega)
        out: dict[str, dict[int, np.ndarray]] = {}
        for pc in self.probes:
            out[pc.role] = {
                1: pc.k1 * h + pc.r1,
                2: pc.k2 * s2 + pc.r2,
                6: pc.k6 * s2 + 0j,
            }
        return out

    def whirl_envelope(self, omega: np.ndarray) -> np.ndarray:
        """Whirl amplitude factor in [0, 1] vs speed (smooth ramps at both ends)."""
        w = np.asarray(omega, dtype=np.float64)
        up = smoothstep((w - self.whirl_lo) / self.whirl_taper + 0.5)
        down = smoothstep((w - self.whirl_hi) / self.whirl_taper + 0.5)
        return up * (1.0 - down)

    def whirl_knots(self, k0: int, k1: int) -> np.ndarray:
        """Phase-modulation knot values for knots ``k0 .. k1`` inclusive (rad)."""
        if self.whirl_sigma == 0.0:
            return np.zeros(k1 - k0 + 1)
        return self.whirl_sigma * self._chunked(
            "knots", k0, k1, lambda k: hash_normal(self.pattern_seed, STREAM_WHIRL, k)
        )

    def _chunked(self, name: str, k0: int, k1: int, make) -> np.ndarray:
        """``make(arange(k0, k1 + 1))`` assembled from cached chunks (thread-safe)."""
        cache = self._caches.setdefault(name, {})
        c0, c1 = k0 // _CHUNK, k1 // _CHUNK
        parts = []
        for c in range(c0, c1 + 1):
            arr = cache.get(c)
            if arr is None:
                arr = make(np.arange(c * _CHUNK, (c + 1) * _CHUNK))
                if len(cache) > 256:
                    cache.clear()
                cache[c] = arr
            parts.append(arr)
        full = parts[0] if len(parts) == 1 else np.concatenate(parts)
        off = c0 * _CHUNK
        return full[k0 - off : k1 + 1 - off]

    def whirl_modulation(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Whirl phase modulation Φ_mod(t) (rad) and its derivative (rad/s)."""
        t = np.asarray(t_s, dtype=np.float64)
        x = t / self.whirl_dt
        base = np.floor(x).astype(np.int64)
        if t.size == 0:
            return np.zeros_like(t), np.zeros_like(t)
        k0, k1 = int(base.min()) - 1, int(base.max()) + 2
        g = self.whirl_knots(k0, k1)
        phi = np.zeros_like(t)
        dphi = np.zeros_like(t)
        for j in range(-1, 3):
            k = base + j
            b, db = _bspline3(x - k)
            gk = g[k - k0]
            phi += gk * b
            dphi += gk * db
        return phi, dphi / self.whirl_dt

    def whirl_phase(self, t_s: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """Whirl phase Φ = r θ + Φ_mod(t) (rad)."""
        return self.whirl_ratio * np.asarray(theta) + self.whirl_modulation(t_s)[0]

    def dc_m(self, omega: np.ndarray, air: np.ndarray | float = 0.0) -> dict[str, np.ndarray]:
        """Mean position per probe (m, 0 at rest): speed-dependent shift plus the
        drive-air push × ``air`` (the factor from
        :meth:`hardware_mock.profile.SpeedProfile.air`)."""
        s = np.asarray(omega, dtype=np.float64) / self.omega_ref
        return {pc.role: pc.dc2 * s * s + pc.dc1 * s + pc.push * air for pc in self.probes}

    # -------------------------------------------------------------- synthesis
    def displacement_m(
        self,
        t_s: np.ndarray,
        theta: np.ndarray,
        omega: np.ndarray,
        air: np.ndarray | float = 0.0,
    ) -> dict[str, np.ndarray]:
        """Noise-free probe displacement (m, +X/+Y) per role (``air``: drive-air factor)."""
        z = np.exp(1j * np.asarray(theta))
        z2 = z * z
        z6 = z2 * z2 * z2
        ph = self.phasors(omega)
        env = self.whirl_envelope(omega)
        zw = env * np.exp(1j * self.whirl_phase(t_s, theta))
        dc = self.dc_m(omega, air)
        out = {}
        for pc in self.probes:
            p = ph[pc.role]
            out[pc.role] = (p[1] * z + p[2] * z2 + p[6] * z6 + pc.w * zw).real + dc[pc.role]
        return out

    def probe_volts(self, disp_m: np.ndarray, r: int) -> np.ndarray:
        """Noise-free, unclipped voltage of probe ``r`` for displacement ``disp_m``."""
        pc = self.probes[r]
        return pc.rest_v + pc.sign * pc.gain_v_per_m * disp_m

    def tach_flags(self, k0: int, k1: int) -> tuple[np.ndarray, np.ndarray]:
        """(missing, double) booleans for revolutions ``k0 .. k1`` inclusive.

        Revolution k is the one whose mark passes the sensor at θ = 2πk.
        """
        sc = self.scenario
        k = np.arange(k0, k1 + 1)
        if sc.tach_missing_rate == 0.0 and sc.tach_double_rate == 0.0:
            z = np.zeros(k.size, dtype=bool)
            return z, z.copy()
        u = self._chunked(
            "tach", k0, k1, lambda kk: hash_uniform(self.pattern_seed, STREAM_MISSING, kk)
        )
        missing = u < sc.tach_missing_rate
        double = (u >= sc.tach_missing_rate) & (u < sc.tach_missing_rate + sc.tach_double_rate)
        return missing, double

    def tach_volts(self, theta: np.ndarray, omega: np.ndarray) -> np.ndarray:
        """Noise-free, unclipped tach voltage."""
        theta = np.asarray(theta, dtype=np.float64)
        omega = np.asarray(omega, dtype=np.float64)
        d = self.tach_duty_rad
        phi = theta - TWO_PI * np.floor(theta * (1.0 / TWO_PI))  # as the kernel does
        a = np.where(phi < math.pi + 0.5 * d, phi, phi - TWO_PI)  # angle from this rev's mark
        krev = np.floor((theta - a) * (1.0 / TWO_PI) + 0.5).astype(np.int64)
        moving = omega > 0.0
        with np.errstate(divide="ignore", invalid="ignore"):
            inv_w = np.where(moving, 1.0 / omega, 0.0)
        inv_f = inv_w / self.tach_fall
        rise = self.tach_rise
        pulse = rise_shape(a * inv_w, rise) - edge_shape((a - d) * inv_f + 0.5, 0.5)
        sc = self.scenario
        if sc.tach_missing_rate > 0.0 or sc.tach_double_rate > 0.0:
            kb = np.floor(theta * (1.0 / TWO_PI)).astype(np.int64)  # rev index counted from the mark
            k0 = int(min(krev.min(), kb.min())) if theta.size else 0
            k1 = int(max(krev.max(), kb.max())) if theta.size else 0
            missing, double = self.tach_flags(k0, k1)
            pulse = np.where(missing[krev - k0], 0.0, pulse)
            b = phi - self.tach_extra_rad
            bw = b - self.tach_extra_width_rad
            extra = rise_shape(b * inv_w, rise) - edge_shape(bw * inv_f + 0.5, 0.5)
            pulse = pulse + np.where(double[kb - k0], extra, 0.0)
        pulse = np.where(moving, pulse, 0.0)
        return self.tach_idle + self.tach_swing * pulse
