"""The simulated rig: what the NI PCI-4472 would deliver, in volts, with ground truth.

:class:`SimulatedRig` synthesises the probe, tach and spare channels of a
:class:`~hardware_mock.scenario.Scenario` on demand.  Samples are generated in
fixed tiles of :data:`TILE` samples (tile ``m`` covers sample indices
``m·TILE … (m+1)·TILE − 1``), each a pure function of ``(scenario, seed,
sample rate, m)``, so :meth:`SimulatedRig.read` gives identical values for the
same indices whatever the block sizes or the order of reads.

Ground truth (:meth:`SimulatedRig.truth`) is evaluated from the same closed
forms as the signals (:mod:`hardware_mock.response`, where every sign
convention is written down): rotor angle and speed are exact, and the probe
displacement ``ChannelInfo.to_displacement_m(volts)`` equals
``GroundTruth.displacement_m()`` plus white Gaussian noise, except where the
board clips.

Noise
-----
``noise="bank"`` (default, fast): each (tile, channel) takes the sum of two
pseudo-randomly placed, non-overlapping windows (offsets hashed from seed,
tile and channel) of a per-seed bank of 2²⁰ standard normal numbers (PCG64
seeded through :class:`numpy.random.SeedSequence`, then standardised to mean 0
and std 1 exactly), scaled by 1/√2: Gaussian and white within a tile.  Two tiles/channels share a component at
zero lag only if two offsets coincide (~4e-6 per pair); one of their
components overlaps at some time lag (correlation ≤ 0.5 over the overlap)
with ~12 % probability per pair, which no spectrum or order analysis sees.
``noise="independent"``: a fresh PCG64 stream per (seed, tile, channel) —
about 3× slower in all (the normal generator then dominates), for
statistics that must never repeat.  Spare channels carry white noise only.
"""

from __future__ import annotations

import math
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Literal

import numpy as np

from hardware_mock import _kernels
from hardware_mock._hashing import hash_u64_scalar
from hardware_mock.profile import SpeedProfile
from hardware_mock.response import ORDERS, STREAM_NOISE, TWO_PI, RotorModel
from hardware_mock.scenario import SCENARIOS, Scenario
from postproc.model import ChannelInfo, rig_channels

__all__ = ["TILE", "GroundTruth", "SimulatedRig"]

TILE = 16384
"""Samples per synthesis tile (the unit of determinism and caching)."""

_BANK_BITS = 20
_CACHE_TILES = 6


@dataclass(frozen=True)
class GroundTruth:
    """What the rotor really did at the requested times (arrays over ``t_s``).

    Attributes
    ----------
    t_s
        Times (s from the first sample, sample ``i`` is at ``i / fs``).
    speed_hz
        Rotor speed.
    angle_rad
        Unwrapped rotor angle θ: 0 mod 2π exactly at each tach rising edge
        (the mark points at −X_rig), increasing with the rotation (+Z).
    phasor_m
        ``phasor_m[role][n]`` for probe roles FH, FV, RH, RV and orders 1, 2, 6:
        complex P such that the order-n component of the probe displacement
        (m, +X / +Y) is ``Re(P · exp(1j·n·angle_rad))``; ``|P|`` is 0-pk and
        ``angle(P)`` the measured phase φ = −(lag from tach rising edge to peak).
        Order 1 includes the 1X runout, order 2 the 2X runout.
    runout_1x_m
        1X runout phasor per role (same convention, constant with speed).
    response_lag_deg
        Response lag angle of the rotor centre behind the imbalance
        (docs/background/methods.md φ): 0° well below the critical, 90° at it,
        → 180° above.
    whirl_hz
        Instantaneous frequency of the sub-synchronous whirl (defined at every
        speed; the whirl exists where ``whirl_amp_m > 0``).
    whirl_amp_m
        Whirl amplitude (0-pk) seen by each probe.
    whirl_phase_rad
        Whirl phase Φ; the whirl component of a probe is
        ``Re(whirl_phasor_m[role] · exp(1j·whirl_phase_rad))``.
    whirl_phasor_m
        Complex whirl amplitude per role (see ``whirl_phase_rad``).
    dc_m
        Mean probe position per role (m, +X/+Y, 0 at rest), what a shaft
        centerline should show (includes the drive-air push while the
        turbine air is on).
    """

    t_s: np.ndarray
    speed_hz: np.ndarray
    angle_rad: np.ndarray
    phasor_m: dict[str, dict[int, np.ndarray]]
    runout_1x_m: dict[str, np.ndarray]
    response_lag_deg: np.ndarray
    whirl_hz: np.ndarray
    whirl_amp_m: dict[str, np.ndarray]
    whirl_phase_rad: np.ndarray
    whirl_phasor_m: dict[str, np.ndarray]
    dc_m: dict[str, np.ndarray]

    @property
    def speed_rpm(self) -> np.ndarray:
        """Rotor speed in rev/min."""
        return self.speed_hz * 60.0

    @property
    def whirl_ratio(self) -> np.ndarray:
        """Whirl frequency / spin frequency (NaN at rest)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.speed_hz > 0, self.whirl_hz / self.speed_hz, np.nan)

    def displacement_m(self, role: str) -> np.ndarray:
        """Noise-free displacement of one probe (m, +X/+Y) rebuilt from the truth."""
        ph = self.phasor_m[role]
        x = self.dc_m[role].copy()
        for n in ORDERS:
            x += (ph[n] * np.exp(1j * n * self.angle_rad)).real
        x += (self.whirl_phasor_m[role] * np.exp(1j * self.whirl_phase_rad)).real
        return x


def _scenario(s: Scenario | str) -> Scenario:
    if isinstance(s, Scenario):
        return s
    if isinstance(s, str):
        try:
            return SCENARIOS[s]
        except KeyError:
            raise ValueError(f"unknown scenario {s!r}; choose one of {sorted(SCENARIOS)}") from None
    raise ValueError(f"scenario must be a Scenario or a preset name, got {type(s).__name__}")


class SimulatedRig:
    """Deterministic, seedable synthesis of the rig's DAQ channels for a scenario.

    Parameters
    ----------
    scenario
        A :class:`Scenario` or the name of a preset in :data:`SCENARIOS`.
    sample_rate_hz
        Sample rate (used as given: coercion to a real board's rates is the
        DAQ stand-in's job).
    spare_channels
        Number of spare channels ai5… (0–3), white noise only.
    seed
        Noise seed.  It changes the noise only: the rotor motion, the tach
        pattern and the whirl modulation depend on the scenario alone.
    noise
        ``"bank"`` (fast, default) or ``"independent"`` (see the module docstring).
    synthesise
        What fills a tile with noise-free volts, with the signature of
        :func:`hardware_mock._kernels.synthesise` (the compiled kernel, the
        default); tests and the benchmark pass its numpy twin
        ``hardware_mock._kernels._twins.synthesise_reference``.

    Attributes
    ----------
    channels
        ``postproc.model.rig_channels(spare=spare_channels)`` with each probe's
        true gain and a ``dc_offset_m`` that makes the displacement read 0 at
        rest (−gap for the inverted horizontal probes, +gap for vertical ones).
    duration_s
        Length of the scenario (after it the rotor is at rest).
    n_samples
        ``round(duration_s · sample_rate_hz)``.

    Examples
    --------
    >>> rig = SimulatedRig("dwell", sample_rate_hz=100_000.0)
    >>> block = rig.read(0, 1000)
    >>> block.shape
    (5, 1000)
    >>> x = rig.channels[0].to_displacement_m(block[0])   # FH, +X metres
    >>> tr = rig.truth(np.arange(1000) / rig.sample_rate_hz)
    >>> float(np.std(x - tr.displacement_m("FH"))) < 1e-6
    True
    """

    def __init__(
        self,
        scenario: Scenario | str = "coastdown",
        *,
        sample_rate_hz: float = 100_000.0,
        spare_channels: int = 0,
        seed: int = 0,
        noise: Literal["bank", "independent"] = "bank",
        synthesise: Callable[..., None] = _kernels.synthesise,
    ) -> None:
        self.scenario: Scenario = _scenario(scenario)
        fs = float(sample_rate_hz)
        if not (math.isfinite(fs) and 100.0 <= fs <= 1e6):
            raise ValueError(f"sample_rate_hz must be in [100, 1e6] Hz, got {sample_rate_hz}")
        if not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed must be an int >= 0, got {seed!r}")
        if noise not in ("bank", "independent"):
            raise ValueError(f"noise must be 'bank' or 'independent', got {noise!r}")
        self.sample_rate_hz: float = fs
        self.seed: int = int(seed)
        self.noise: str = noise
        self._synthesise = synthesise
        base = rig_channels(spare=spare_channels)  # validates spare_channels
        self.model = RotorModel(self.scenario)
        self.profile = SpeedProfile(self.scenario)
        chans = []
        for ch in base:
            if ch.is_probe:
                pc = self.model.probes[("FH", "FV", "RH", "RV").index(ch.role)]
                ch = ch.with_(
                    probe_gain_v_per_m=pc.gain_v_per_m,
                    dc_offset_m=-pc.gap_m if ch.inverted else pc.gap_m,
                )
                if ch.inverted != pc.horizontal:
                    raise AssertionError("rig_channels inversion differs from the mock's geometry")
            chans.append(ch)
        self.channels: tuple[ChannelInfo, ...] = tuple(chans)
        self.n_channels: int = len(chans)
        sc = self.scenario
        self.duration_s: float = (
            float(sc.duration_s) if sc.duration_s is not None else self.profile.natural_end_s
        )
        if self.duration_s <= 0:
            raise ValueError(
                f"scenario {sc.name!r} has zero length: give duration_s or a phase with a duration"
            )
        self.n_samples: int = int(round(self.duration_s * fs))
        self._noise_sigma = np.array(
            [pc.noise_m * pc.gain_v_per_m for pc in self.model.probes]
            + [sc.tach_noise_v]
            + [sc.spare_noise_v] * spare_channels
        )
        self._bank: np.ndarray | None = None
        self._cache: OrderedDict[int, np.ndarray] = OrderedDict()
        self._lock = threading.Lock()

    def __repr__(self) -> str:
        return (
            f"SimulatedRig({self.scenario.name!r}, sample_rate_hz={self.sample_rate_hz}, "
            f"n_channels={self.n_channels}, seed={self.seed}, duration_s={self.duration_s:.3f})"
        )

    # ------------------------------------------------------------------ truth
    def truth(self, t_s: np.ndarray) -> GroundTruth:
        """Ground truth at times ``t_s`` (s from sample 0), vectorised.

        Outside ``[0, duration_s)`` the rotor is at rest.
        """
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        if not np.all(np.isfinite(t)):
            raise ValueError("truth(): t_s must be finite")
        m = self.model
        theta, omega = self.profile.angle_speed(t)
        ph = m.phasors(omega)
        env = m.whirl_envelope(omega)
        mod, dmod = m.whirl_modulation(t)
        wphase = m.whirl_ratio * theta + mod
        whz = (m.whirl_ratio * omega + dmod) / TWO_PI
        ones = np.ones_like(t)
        return GroundTruth(
            t_s=t,
            speed_hz=omega / TWO_PI,
            angle_rad=theta,
            phasor_m=ph,
            runout_1x_m={pc.role: pc.r1 * ones for pc in m.probes},
            response_lag_deg=np.degrees(m.response_lag_rad(omega)),
            whirl_hz=whz,
            whirl_amp_m={pc.role: abs(pc.w) * env for pc in m.probes},
            whirl_phase_rad=wphase,
            whirl_phasor_m={pc.role: pc.w * env for pc in m.probes},
            dc_m=m.dc_m(omega, self.profile.air(t)),
        )

    def tach_edge_times(
        self, t0_s: float, t1_s: float, *, include_missing: bool = True
    ) -> np.ndarray:
        """True tach rising-edge times in ``[t0_s, t1_s)``: where θ ≡ 0 (mod 2π).

        With ``include_missing=False`` the revolutions whose pulse the fault
        pattern removed are left out (the edges a perfect detector would see).
        """
        k, t = self._mark_times(t0_s, t1_s)
        if not include_missing and k.size:
            missing, _ = self.model.tach_flags(int(k[0]), int(k[-1]))
            t = t[~missing]
        return t

    def tach_faults(self, t0_s: float, t1_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Times of the missing pulses and of the false (double) rising edges.

        Returns ``(missing_s, extra_s)``: the true edge times whose pulse is
        absent, and the rising-edge times of the extra pulses, in ``[t0_s, t1_s)``.
        """
        k, t = self._mark_times(t0_s - 1.0, t1_s)
        if k.size == 0:
            return np.empty(0), np.empty(0)
        missing, double = self.model.tach_flags(int(k[0]), int(k[-1]))
        miss_t = t[missing]
        extra_theta = TWO_PI * k[double] + self.model.tach_extra_rad
        extra_t = self.profile.times_at_angles(extra_theta)
        extra_t = extra_t[np.isfinite(extra_t)]
        sel = lambda x: x[(x >= t0_s) & (x < t1_s)]  # noqa: E731
        return sel(miss_t), sel(extra_t)

    def _mark_times(self, t0_s: float, t1_s: float) -> tuple[np.ndarray, np.ndarray]:
        if not (math.isfinite(t0_s) and math.isfinite(t1_s)):
            raise ValueError("tach edge window must be finite")
        if t1_s <= t0_s:
            return np.empty(0, dtype=np.int64), np.empty(0)
        a = max(t0_s, 0.0)
        b = min(t1_s, self.profile.end_s)
        if b <= a:
            return np.empty(0, dtype=np.int64), np.empty(0)
        th0, th1 = self.profile.angle(np.array([a, b]))
        k = np.arange(math.ceil(th0 / TWO_PI), math.floor(th1 / TWO_PI) + 1, dtype=np.int64)
        t = self.profile.times_at_angles(TWO_PI * k)
        ok = np.isfinite(t) & (t >= t0_s) & (t < t1_s)
        return k[ok], t[ok]

    # -------------------------------------------------------------- sampling
    def read(self, start: int, n: int, *, clip: bool = True) -> np.ndarray:
        """Samples ``start … start+n−1`` of every channel, volts, shape ``(n_channels, n)``.

        Deterministic: the same indices give the same values whatever the
        block sizes.  Indices beyond :attr:`n_samples` read the rig at rest.
        ``clip=False`` returns what the board would see without its ±clip_v
        saturation (for tests; not cached, slower).
        """
        if isinstance(start, bool) or not isinstance(start, (int, np.integer)) or start < 0:
            raise ValueError(f"read(): start must be an int >= 0, got {start!r}")
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ValueError(f"read(): n must be an int >= 0, got {n!r}")
        start, n = int(start), int(n)
        out = np.empty((self.n_channels, n))
        pos = start
        end = start + n
        while pos < end:
            m = pos // TILE
            tile = self._tile(m) if clip else self._synth_tile(m, clip=False)
            a = pos - m * TILE
            b = min(end - m * TILE, TILE)
            out[:, pos - start : pos - start + (b - a)] = tile[:, a:b]
            pos += b - a
        return out

    def stream(
        self,
        block_samples: int,
        *,
        realtime: bool = False,
        start: int = 0,
        stop: int | None = None,
    ) -> Iterator[tuple[int, np.ndarray]]:
        """Yield ``(start_index, block)`` from ``start`` to ``stop`` (default: the end).

        With ``realtime=True`` each block is released when its last sample
        would have been acquired, timed against one ``time.monotonic()``
        reference taken when the first block is ready (no drift accumulates;
        after a delay the stream catches up).  The last block may be shorter.
        """
        if isinstance(block_samples, bool) or not isinstance(block_samples, (int, np.integer)):
            raise ValueError(f"stream(): block_samples must be an int, got {block_samples!r}")
        if block_samples <= 0:
            raise ValueError(f"stream(): block_samples must be > 0, got {block_samples}")
        stop = self.n_samples if stop is None else int(stop)
        if start < 0 or stop < start:
            raise ValueError(f"stream(): need 0 <= start <= stop, got start={start}, stop={stop}")
        pos = int(start)
        t_ref = 0.0
        while pos < stop:
            n = min(int(block_samples), stop - pos)
            block = self.read(pos, n)
            if realtime:
                if pos == start:
                    # the reference is taken once the first block exists, so one-time
                    # costs (kernel cache load, noise bank) do not start a backlog
                    t_ref = time.monotonic()
                delay = t_ref + (pos + n - start) / self.sample_rate_hz - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            yield pos, block
            pos += n

    # ------------------------------------------------------------- internals
    def _tile(self, m: int) -> np.ndarray:
        with self._lock:
            tile = self._cache.get(m)
            if tile is not None:
                self._cache.move_to_end(m)
                return tile
        tile = self._synth_tile(m)
        with self._lock:
            self._cache[m] = tile
            while len(self._cache) > _CACHE_TILES:
                self._cache.popitem(last=False)
        return tile

    def _noise_tile(self, m: int, ch: int) -> np.ndarray:
        """Unit-variance white Gaussian noise of tile ``m``, channel ``ch`` (for tests)."""
        out = np.zeros((self.n_channels, TILE))
        sigma = np.zeros(self.n_channels)
        sigma[ch] = 1.0
        self._add_noise(out, m, sigma)
        return out[ch]

    def _add_noise(
        self, out: np.ndarray, m: int, sigma: np.ndarray, clip: float = math.inf
    ) -> None:
        """Add ``sigma[c]`` × the noise of tile ``m``, channel ``c`` to ``out[c]``, clip to ±clip."""
        if self.noise == "independent":
            for c in range(out.shape[0]):
                if sigma[c] > 0:
                    ss = np.random.SeedSequence([self.seed, STREAM_NOISE, m, c])
                    gen = np.random.Generator(np.random.PCG64(ss))
                    out[c] += sigma[c] * gen.standard_normal(TILE)
            if math.isfinite(clip):
                np.clip(out, -clip, clip, out=out)
            return
        if self._bank is None:
            ss = np.random.SeedSequence([self.seed, STREAM_NOISE])
            bank = np.random.Generator(np.random.PCG64(ss)).standard_normal((1 << _BANK_BITS) + TILE)
            # standardised exactly (mean 0, std 1): windows reuse the bank's numbers, and a
            # zero-mean bank keeps long averages shrinking like those of independent noise
            bank -= bank.mean()
            bank /= bank.std()
            with self._lock:
                if self._bank is None:
                    self._bank = bank
        size = 1 << _BANK_BITS
        hs = [hash_u64_scalar(self.seed, STREAM_NOISE, m * 16 + c) for c in range(out.shape[0])]
        # second window at least TILE away from the first (circularly), so the two
        # windows of one tile never share a number
        o1 = [h & (size - 1) for h in hs]
        o2 = [
            (a + TILE + ((h >> _BANK_BITS) % (size - 2 * TILE))) % size
            for a, h in zip(o1, hs, strict=True)
        ]
        offsets = np.array([o1, o2], dtype=np.int64)
        # offsets < 2**20 and the bank holds 2**20 + TILE numbers: always in range
        _kernels.noise._add_bank_noise(out, self._bank, offsets[0], offsets[1], sigma, float(clip))

    def _synth_tile(self, m: int, *, clip: bool = True) -> np.ndarray:
        """All channels of tile ``m`` (volts with noise, clipped to the board's range)."""
        t, theta, omega = self.profile.angle_speed_grid(m * TILE, TILE, self.sample_rate_hz)
        out = np.empty((self.n_channels, TILE))
        air = self.profile.air_sorted(t)
        self._synthesise(self.model, t, theta, omega, out, air)
        self._add_noise(out, m, self._noise_sigma, self.scenario.clip_v if clip else math.inf)
        return out
