"""Synthetic tach and probe signals with known ground truth (for tests and benchmarks).

Independent of the simulated rig (``hardware_mock``): just the rotor angle,
a tach with band-limited edges and probe signals made of orders.

Conventions (the measurement convention of :mod:`postproc.sync`):

* the rotor angle ``θ(t)`` is 0 (mod 2π) at every tach rising edge, where
  the rising edge is the instant the *continuous* tach signal crosses the
  trigger level ``threshold_v - offset_v``;
* the order-``n`` component of a probe is ``Re(P · exp(i n θ(t)))``: ``|P|``
  is its 0-pk amplitude and ``angle(P)`` its phase φ (negative = the peak
  comes after the tach edge);
* speed ``f(t) = f0 · exp(-t / τ)`` (``τ = inf`` for constant speed).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy.special import ndtr, ndtri

from postproc.tach import TachSettings

__all__ = [
    "TACH_DUTY",
    "TACH_IDLE_V",
    "TACH_ON_V",
    "TACH_RISE_SIGMA_S",
    "TACH_TRIGGER_V",
    "THESIS_TEST1",
    "SynthSnapshot",
    "snapshot",
    "angle",
    "edge_times",
    "tach_at",
    "tach_from_edges",
    "tach_signal",
    "order_signal",
    "thesis_mix",
]


def angle(t_s: np.ndarray, f0_hz: float, tau_s: float = math.inf, theta0_rad: float = 0.0
          ) -> np.ndarray:
    """Rotor angle θ(t) = θ0 + 2π ∫₀ᵗ f0·exp(−s/τ) ds (rad)."""
    t = np.asarray(t_s, dtype=np.float64)
    if math.isinf(tau_s):
        return theta0_rad + 2 * np.pi * f0_hz * t
    return theta0_rad + 2 * np.pi * f0_hz * tau_s * (-np.expm1(-t / tau_s))


def edge_times(t_end_s: float, f0_hz: float, tau_s: float = math.inf,
               theta0_rad: float = 0.0, *, angle_offset_rad: float = 0.0) -> np.ndarray:
    """Times in [0, t_end] at which θ(t) = 2π m + angle_offset (ascending)."""
    th_end = float(angle(np.array([t_end_s]), f0_hz, tau_s, theta0_rad)[0])
    m0 = math.ceil((theta0_rad - angle_offset_rad) / (2 * np.pi))
    m1 = math.floor((th_end - angle_offset_rad) / (2 * np.pi))
    target = 2 * np.pi * np.arange(m0, m1 + 1) + angle_offset_rad - theta0_rad
    if math.isinf(tau_s):
        t = target / (2 * np.pi * f0_hz)
    else:
        t = -tau_s * np.log1p(-target / (2 * np.pi * f0_hz * tau_s))
    return t[(t >= 0) & (t <= t_end_s)]


_DETECTOR = TachSettings()

TACH_IDLE_V = -4.78
"""Raw tach level with no target in front of the sensor: the rig's sensor idles
near −4.78 V (the old VI manual's worked example: raw 0.0 V / −4.78 V, shifted by
the +4.8 V offset to 4.8 V / 0.02 V)."""

TACH_ON_V = 0.0
"""Raw tach level while the target passes."""

TACH_DUTY = 0.15
"""Fraction of a revolution the tach target covers (the rig's ~60° black marker)."""

TACH_TRIGGER_V = _DETECTOR.threshold_v - _DETECTOR.offset_v
"""Raw level (−3.3 V) at which the default :class:`~postproc.tach.TachSettings`
fire on a rising signal (threshold − offset; hysteresis only moves the falling
threshold): the synthetic edge is placed so the continuous signal crosses it
exactly at the true edge."""

TACH_RISE_SIGMA_S = 10e-6
"""Standard deviation of the Gaussian-smoothed edges: 10 µs, a 26 µs 10–90 %
rise whose spectrum is 43 dB down at 50 kHz (one sample at 100 kHz)."""


def tach_at(t_s: np.ndarray, f0_hz: float, tau_s: float = math.inf, theta0_rad: float = 0.0,
            *, duty: float = TACH_DUTY, low_v: float = TACH_IDLE_V, high_v: float = TACH_ON_V,
            trigger_v: float = TACH_TRIGGER_V, rise_sigma_s: float = TACH_RISE_SIGMA_S
            ) -> tuple[np.ndarray, np.ndarray]:
    """Raw tach voltage at times ``t_s``, with Gaussian-smoothed (band-limited) edges.

    The signal idles at ``low_v`` and sits at ``high_v`` while the target
    passes (``duty`` of a revolution, from θ = 0 mod 2π of :func:`angle`).
    Each transition is a normal-CDF step of standard deviation
    ``rise_sigma_s``, placed so that the continuous signal crosses
    ``trigger_v`` exactly at the true rising edge (and at the end of the
    target, falling).

    Returns
    -------
    raw_v, true_edges_s
        Volts, same shape as ``t_s``, and the rising-edge times within
        ``[min(t_s), max(t_s)]``.

    Examples
    --------
    >>> v, edges = tach_at(np.array([0.0, 0.075e-3, 0.5e-3]), 1000.0)
    >>> [round(float(x), 3) + 0.0 for x in v], edges
    ([-3.3, 0.0, -4.78], array([0.]))
    """
    t = np.asarray(t_s, dtype=np.float64)
    if not 0 < duty < 1:
        raise ValueError(f"duty must be 0 < duty < 1, got {duty}")
    if t.size == 0:
        return np.zeros(0), np.zeros(0)
    t_lo, t_hi = float(t.min()), float(t.max())
    # a revolution and a half of margin at the slowest speed in the span, so every
    # pulse that overlaps it is drawn whole
    slowest = f0_hz * (math.exp(-t_hi / tau_s) if math.isfinite(tau_s) else 1.0)
    ext = 1.5 / max(slowest, 1e-9) + 10 * rise_sigma_s
    th_lo, th_hi = (float(x) for x in angle(np.array([t_lo - ext, t_hi + ext]), f0_hz, tau_s,
                                                 theta0_rad))
    m = np.arange(math.ceil(th_lo / (2 * np.pi)), math.floor(th_hi / (2 * np.pi)) + 1)
    rises = _angle_times(2 * np.pi * m - theta0_rad, f0_hz, tau_s)
    falls = _angle_times(2 * np.pi * (m + duty) - theta0_rad, f0_hz, tau_s)
    raw = tach_from_edges(t, rises, falls, low_v=low_v, high_v=high_v, trigger_v=trigger_v,
                          rise_sigma_s=rise_sigma_s)
    return raw, rises[(rises >= t_lo) & (rises <= t_hi)]


def tach_from_edges(t_s: np.ndarray, rises_s: np.ndarray, falls_s: np.ndarray, *,
                    low_v: float = TACH_IDLE_V, high_v: float = TACH_ON_V,
                    trigger_v: float = TACH_TRIGGER_V, rise_sigma_s: float = TACH_RISE_SIGMA_S
                    ) -> np.ndarray:
    """Raw tach voltage at times ``t_s`` for given target passages.

    Pulse ``k`` rises at ``rises_s[k]`` and falls at ``falls_s[k]`` (both
    ascending, ``rises_s[k] < falls_s[k] < rises_s[k + 1]``; a fall may be
    ``inf``).  Each transition is a normal-CDF step of standard deviation
    ``rise_sigma_s`` placed so the continuous signal crosses ``trigger_v`` at
    the given instants; the lists must cover every pulse that overlaps the
    span of ``t_s`` (the signal is ``low_v`` before the first rise).
    """
    p = (trigger_v - low_v) / (high_v - low_v)
    if not 0 < p < 1:
        raise ValueError(f"trigger_v {trigger_v} must lie between low_v and high_v")
    rises = np.asarray(rises_s, dtype=np.float64)
    falls = np.asarray(falls_s, dtype=np.float64)
    if rises.shape != falls.shape or np.any(falls <= rises):
        raise ValueError("each rise needs its own later fall (equal-length arrays)")
    shift = rise_sigma_s * float(ndtri(p))
    t = np.asarray(t_s, dtype=np.float64)
    # each rise is paired with its own fall, so the difference of the two counts is
    # the pulse indicator wherever the span starts
    level = (_smooth_count(t, rises - shift, rise_sigma_s)
             - _smooth_count(t, falls + shift, rise_sigma_s))
    return low_v + (high_v - low_v) * level


def tach_signal(n: int, fs: float, f0_hz: float, tau_s: float = math.inf,
                theta0_rad: float = 0.0, *, duty: float = TACH_DUTY, low_v: float = TACH_IDLE_V,
                high_v: float = TACH_ON_V, trigger_v: float = TACH_TRIGGER_V,
                rise_sigma_s: float = TACH_RISE_SIGMA_S, noise_v: float = 0.0,
                rng: np.random.Generator | None = None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`tach_at` sampled at ``t = i / fs`` (``i < n``), plus white noise of ``noise_v`` rms.

    Returns
    -------
    raw_v, true_edges_s
        Samples and the true rising-edge times.
    """
    raw, true = tach_at(np.arange(n) / fs, f0_hz, tau_s, theta0_rad, duty=duty, low_v=low_v,
                        high_v=high_v, trigger_v=trigger_v, rise_sigma_s=rise_sigma_s)
    if noise_v > 0:
        rng = rng if rng is not None else np.random.default_rng(0)
        raw = raw + rng.normal(0.0, noise_v, n)
    return raw, true


def _angle_times(target_rad: np.ndarray, f0: float, tau: float) -> np.ndarray:
    """Times at which θ(t) − θ0 = ``target_rad`` (+inf beyond the coast-down's last angle)."""
    if math.isinf(tau):
        return target_rad / (2 * np.pi * f0)
    arg = -target_rad / (2 * np.pi * f0 * tau)
    out = np.full(target_rad.shape, np.inf)
    ok = arg > -1.0
    out[ok] = -tau * np.log1p(arg[ok])
    return out


def _smooth_count(t: np.ndarray, centres: np.ndarray, sigma: float) -> np.ndarray:
    """Σ_k Φ((t − c_k)/σ) for sorted centres, evaluating only the two nearest exactly."""
    i = np.searchsorted(centres, t)
    out = np.maximum(i - 1, 0).astype(np.float64)
    for j in (i - 1, i):
        valid = (j >= 0) & (j < centres.size)
        jj = np.clip(j, 0, max(centres.size - 1, 0))
        if centres.size:
            out += np.where(valid, ndtr((t - centres[jj]) / sigma), 0.0)
    return out


def order_signal(theta_rad: np.ndarray, phasors: Mapping[float, complex], *,
                 dc: float = 0.0, noise: float = 0.0, rng: np.random.Generator | None = None
                 ) -> np.ndarray:
    """``dc + Σ_n Re(P_n · exp(i n θ)) + N(0, noise²)``."""
    x = np.full(theta_rad.shape, float(dc))
    for order, p in phasors.items():
        x += np.real(complex(p) * np.exp(1j * float(order) * theta_rad))
    if noise > 0:
        rng = rng if rng is not None else np.random.default_rng(0)
        x += rng.normal(0.0, noise, theta_rad.shape)
    return x


def _p(amp: float, phase_deg: float) -> complex:
    return amp * complex(math.cos(math.radians(phase_deg)), math.sin(math.radians(phase_deg)))


THESIS_TEST1: dict[float, complex] = {
    0.5: _p(0.5, -180.0),
    1.0: _p(1.0, -90.0),
    2.0: _p(1.0, -45.0),
    3.0: _p(1.0, -135.0),
    4.0: _p(0.5, -90.0),
}
"""The thesis's accuracy-study mix (docs/background/methods.md), 1X at its Test 1 phase."""


def thesis_mix(amp_1x: float = 1.0, phase_1x_deg: float = -90.0) -> dict[float, complex]:
    """The §7 mix with the 1X amplitude (Test 1) or phase (Test 2) changed."""
    mix = dict(THESIS_TEST1)
    mix[1.0] = _p(amp_1x, phase_1x_deg)
    return mix


@dataclass(frozen=True)
class SynthSnapshot:
    """One synthetic window: a probe signal, the raw tach and the truth.

    Attributes
    ----------
    x
        Probe signal (arbitrary units).
    tach_v
        Raw tach voltage (:data:`TACH_IDLE_V` idle, :data:`TACH_ON_V` on the target).
    edges_s
        True tach rising-edge times (s from the first sample).
    theta_rad
        True rotor angle at every sample (0 at each rising edge; the first
        edge in the window is revolution 0).
    phasors
        True phasors ``{order: P}`` of ``x``.
    f_centre_hz
        Speed at the window centre.
    """

    x: np.ndarray
    tach_v: np.ndarray
    edges_s: np.ndarray
    theta_rad: np.ndarray
    phasors: dict[float, complex]
    f_centre_hz: float


def snapshot(f_centre_hz: float, phasors: Mapping[float, complex], *, tau_s: float = math.inf,
             noise: float = 0.0, seed: int = 0, n: int = 20_000, fs: float = 100_000.0,
             rise_sigma_s: float = 10e-6, tach_noise_v: float = 0.002) -> SynthSnapshot:
    """A window of ``n`` samples at speed ``f_centre_hz`` at its centre.

    The start angle is random in (−2π, 0) (from ``seed``) so edges fall at
    arbitrary sub-sample positions; the speed decays as ``exp(−t/τ)``.
    """
    rng = np.random.default_rng(seed)
    t_mid = 0.5 * (n - 1) / fs
    f0 = f_centre_hz * (math.exp(t_mid / tau_s) if math.isfinite(tau_s) else 1.0)
    theta0 = -float(rng.uniform(0.05, 2 * np.pi - 0.05))
    t = np.arange(n) / fs
    theta = angle(t, f0, tau_s, theta0)
    tach, edges = tach_signal(n, fs, f0, tau_s, theta0, rise_sigma_s=rise_sigma_s,
                              noise_v=tach_noise_v, rng=rng)
    x = order_signal(theta, phasors, noise=noise, rng=rng)
    return SynthSnapshot(x, tach, edges, theta, dict(phasors), f_centre_hz)
