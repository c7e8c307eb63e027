"""Synchronous (order) response: amplitude and phase of 0.5X, 1X, 2X, … per window.

Two estimators, both returning the phasor ``P = A·exp(iφ)`` of each order
``n`` such that the order-``n`` component of the signal is
``Re(P · exp(i n θ(t)))``, where ``θ(t)`` is the rotor angle, 0 at each tach
rising edge.  ``A`` is the 0-pk amplitude in the units of ``x``; the phase
``φ = −(lag from a tach rising edge to the next response peak)`` in radians,
wrapped to ``(−2π, 0]`` (negative = lag; a cosine peaking a quarter
revolution after the edge has φ = −π/2).  Fractional orders (0.5X) are
referred to the first tach edge of the window (revolution 0) and to every
second edge after it.

``method="default"`` -- least squares on the revolution angle
    The cleaned, sub-sample tach edges (revolution numbers bridging any
    missing pulse) are fitted with a smooth polynomial ``k(t)`` (Chebyshev
    series in scaled time; degree 1 with < 4 edges, 2 with < 8, else 3,
    raised when the edges demand it), so
    ``θ(t) = 2π k(t)`` follows the coast-down's speed change inside the
    window and averages the edge jitter.  The signal is then fitted, by
    linear least squares over every sample, with ``cos nθ`` and ``sin nθ``
    for every requested order *and* the model orders (0.5X…6X by default:
    an unmodelled strong order leaks into the others when a window holds few
    revolutions) plus a quadratic drift of the mean position.  Orders at or
    above 0.45·fs are left out (NaN).  With white noise this is the
    maximum-likelihood estimate; at σ = 0.1·A and 20 000 samples its
    standard error is ≈ 0.1 % in amplitude and 0.06° in phase.  The design
    (float32) is generated block by block by a compiled kernel straight into
    its Gram matrix and the projections of every channel of the window, so the
    four probes of a snapshot share one pass; :func:`sync_response`,
    :func:`sync_response_multi` and :func:`sync_phasors_multi` are the same
    fit (the first two wrap the last).

``method="thesis"`` -- the old MATLAB program, reproduced
    The variant (``thesis_variant``, :data:`THESIS_VARIANTS`; the default
    :data:`THESIS_VARIANT` is the one closest to the thesis's own accuracy
    report, ``docs/thesis-method.md`` gives the comparison):

    * Butterworth band-pass, pass band ``[0.97, 1.03]·n·f`` (±3 %), second-
      order sections, on ``x − mean(x)``.  ``"causal"``: prototype order 2
      (a 4th-order band-pass), run forward only from zero initial state
      (``scipy.signal.sosfilt``, MATLAB's ``filter``), so the filtered signal
      "is only accurate after a sufficient number of data points": the
      start-up ``min(4 / B, T − 2 revolutions of the order)`` is skipped
      (``B = 0.06·n·f`` the pass-band width; the envelope of the prototype's
      slowest pole decays as ``exp(−π B sin(π/4) t)``, to 0.01 % after
      4/B), and the rest of the record is used.  ``"forward-backward"``:
      prototype order 1, zero-phase (``sosfiltfilt``), ``min(2 / B, T/4)``
      skipped at each end.  The other variants change one of these choices.
    * Amplitude ``A = ½ (max a − min a)`` over the kept part (``"causal-rev-mean"``:
      the mean over the kept revolutions of each one's ½ (max − min)).
    * Phase: for each tach rising edge in the kept part, taken at whole
      samples as the old pulse train did (the first sample above threshold,
      ``floor(t·fs) + 1``), the next peak of ``a`` at the nearest sample
      (the largest sample in the following period of the order), lag
      ``Δt``, ``φ = −2π n f Δt``; the per-revolution phases are averaged as
      unit vectors (a circular mean, so lags near 0°/360° do not average to
      180°).  The whole-sample edges and peaks give the old program's
      resolution: 7.2° at 2 kHz (120 krpm) and 100 kHz per sample.  A causal
      Butterworth band-pass has zero phase at the centre of its band, so the
      lag is the signal's.
    * ``f`` is the mean speed from the edges.
    * The accuracy depends on the revolutions in the window, not on the
      speed: the start-up decays as ``exp(−0.13 · revolutions)``, so the
      thesis's "< 5 % above 100 Hz, < 1 % above 200 Hz" for 0.2 s windows
      means ~20 and ~40 revolutions.

Measured (``benchmarks/bench_sync_accuracy.py``: the thesis's 0.5X…4X mix,
100 kHz, 0.2 s windows, 20 Hz–2 kHz, noise σ = 0.1·A₁ₓ, edges found by
:func:`postproc.tach.find_edges` on a synthetic band-limited tach): the
default estimator's errors have the spread of the Cramér–Rao bound (0.10 %,
0.057°) and a mean below 0.02 % and 0.01° over 310 windows, at constant
speed and during a 40 s coast-down; without noise its error is < 4e-4 %
and < 0.008°.  The thesis
method (variant ``"causal"``, same study, ``--quick`` sweep): mean amplitude
error > 5 % below ~100 Hz (80 % at 20 Hz), 0.2–1.3 % from 200 Hz up; worst
phase error 1–5° above 100 Hz; on the thesis's own study (noise
``0.25·rand``) its errors are tabled per variant in ``docs/thesis-method.md``
(``benchmarks/bench_thesis_variants.py``).  Cost per 0.2 s window, 4 probes,
1X and 2X, tach included: ~1.8 ms CPU (default, one core) vs ~3.4 ms (thesis, band-pass
designs cached: the four probes share them; a window at a new speed adds ~0.7 ms
per order to design its band-pass).

Examples
--------
>>> import numpy as np
>>> fs, f = 100_000.0, 500.0
>>> t = np.arange(20_000) / fs
>>> edges = np.arange(0.0, 0.2, 1 / f)
>>> x = 2.0 * np.cos(2 * np.pi * f * t - np.pi / 2)   # peaks a quarter rev after each edge
>>> r = sync_response(x, fs, edges, orders=(1,))
>>> round(r.phasors[1].amp, 6), round(r.phasors[1].phase_deg, 4)
(2.0, -90.0)
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Literal

import numpy as np

from postproc._kernels.sync import angle_fit, design_fit, fit_phasors
from postproc.tach import TachEdges

__all__ = [
    "MIN_REVS",
    "MODEL_ORDERS",
    "THESIS_MIN_REVS",
    "THESIS_VARIANT",
    "THESIS_VARIANTS",
    "OrderPhasor",
    "SyncResult",
    "sync_response",
    "MultiSync",
    "sync_phasors_multi",
    "sync_response_multi",
    "subsync_residual",
    "wrap_phase",
    "min_revs_for",
    "ThesisVariant",
]

MODEL_ORDERS: tuple[float, ...] = (0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
"""Orders always modelled by the default estimator besides the requested ones."""

NYQUIST_FRACTION = 0.45
"""Orders whose frequency is at or above this fraction of fs are not estimated."""

THESIS_HALF_BAND = 0.03
"""Half-width of the thesis band-pass, as a fraction of the order's frequency."""

ThesisVariant = Literal["causal", "causal-o1", "causal-o3", "causal-rev-mean",
                        "forward-backward", "forward-backward-o2"]
"""Selectable variants of the thesis method (``docs/thesis-method.md``)."""


@dataclass(frozen=True)
class _ThesisSpec:
    """One variant: filtering direction, prototype order, skipped start-up, amplitude rule."""

    causal: bool
    prototype_order: int
    skip_per_band: float     # start-up skipped = skip_per_band / B, capped (see _thesis_part)
    rev_mean_amp: bool = False


THESIS_VARIANTS: dict[str, _ThesisSpec] = {
    "causal": _ThesisSpec(True, 2, 4.0),
    "causal-o1": _ThesisSpec(True, 1, 4.0),
    "causal-o3": _ThesisSpec(True, 3, 4.0),
    "causal-rev-mean": _ThesisSpec(True, 2, 4.0, rev_mean_amp=True),
    "forward-backward": _ThesisSpec(False, 1, 2.0),
    "forward-backward-o2": _ThesisSpec(False, 2, 2.0),
}
"""Every :data:`ThesisVariant` and what it does."""

THESIS_VARIANT: ThesisVariant = "causal"
"""The variant closest to the thesis's accuracy report: causal, prototype order 2."""

THESIS_CAUSAL_KEEP_REVS = 2
"""A causal variant keeps at least this many periods of the order at the end of the window."""

THESIS_PROTOTYPE_ORDER = THESIS_VARIANTS[THESIS_VARIANT].prototype_order
"""Butterworth prototype order of the default thesis variant (a band-pass of twice this order)."""

MIN_REVS = 2
"""Fewest whole revolutions between the first and last edge for an estimate (the default
estimator's minimum: with fewer, 0.5X does not complete a period and cannot be told from
the drift of the mean position)."""

THESIS_MIN_REVS = 4
"""The thesis method's minimum: its band-pass start-up lasts a fixed number of
revolutions, so below 4 the kept part holds less than two periods of 1X to read."""


def min_revs_for(method: str) -> int:
    """The fewest whole revolutions ``method`` needs (``"default"``: 2, ``"thesis"``: 4)."""
    return THESIS_MIN_REVS if method == "thesis" else MIN_REVS

_MAX_DENOMINATOR = 12


@dataclass(frozen=True)
class OrderPhasor:
    """Amplitude and phase of one order.

    Attributes
    ----------
    amp
        0-pk amplitude in the units of the signal (``nan`` = not estimated).
    phase_rad
        φ in (−2π, 0] rad (negative = lag from the tach rising edge).
    complex
        ``amp · exp(i · phase_rad)``.
    """

    amp: float
    phase_rad: float
    complex: complex

    @property
    def phase_deg(self) -> float:
        """φ in degrees, in (−360, 0]."""
        return math.degrees(self.phase_rad)

    @classmethod
    def from_complex(cls, p: complex) -> OrderPhasor:
        """Phasor from its complex value (phase wrapped to (−2π, 0])."""
        if not (math.isfinite(p.real) and math.isfinite(p.imag)):
            return _NAN_PHASOR
        phase = float(wrap_phase(math.atan2(p.imag, p.real)))
        amp = abs(p)
        return cls(amp, phase, complex(amp * math.cos(phase), amp * math.sin(phase)))


_NAN_PHASOR = OrderPhasor(math.nan, math.nan, complex(math.nan, math.nan))


@dataclass(frozen=True)
class SyncResult:
    """Synchronous response of one signal in one window.

    Attributes
    ----------
    phasors
        ``{order: OrderPhasor}`` for every requested order (NaN phasors when
        not estimated).
    speed_hz
        Mean speed in the window, from the edges (nan if unknown).
    n_revs
        Whole revolutions between the first and the last edge used.
    method
        ``"default"`` or ``"thesis"``.
    ok
        False when no estimate could be made (the phasors are NaN); see
        ``message``.
    message
        Why not, or what was unusual ("" when all is well).
    """

    phasors: dict[float, OrderPhasor]
    speed_hz: float
    n_revs: int
    method: str
    ok: bool
    message: str = ""


_TWO_PI = 2.0 * math.pi
_WRAP_EPS = 1e-7
"""Lags this close (rad) to a full turn are 0: the float32 fit resolves phase to ~1e-8 rad,
so a response peaking at the edge must not read −360°."""


def wrap_phase(phase_rad: float | np.ndarray) -> float | np.ndarray:
    """Wrap a phase to (−2π, 0] (lags within 1e-7 rad of a full turn give 0).

    Examples
    --------
    >>> round(math.degrees(wrap_phase(math.radians(90.0))), 9)
    -270.0
    >>> wrap_phase(0.0)
    0.0
    """
    if isinstance(phase_rad, float | int):
        lag = math.fmod(-float(phase_rad), _TWO_PI)
        if lag < 0.0:
            lag += _TWO_PI
        # a lag within the fit's resolution of a full turn is no lag: 0, not −2π
        return 0.0 if (lag >= _TWO_PI - _WRAP_EPS or lag == 0.0) else -lag
    lag = np.mod(-np.asarray(phase_rad, dtype=np.float64), _TWO_PI)
    out = np.where(lag >= _TWO_PI - _WRAP_EPS, 0.0, -lag) + 0.0  # + 0.0 turns −0.0 into 0.0
    return float(out) if np.ndim(out) == 0 else out


# --------------------------------------------------------------------------- input handling


def _edges_and_revs(edges_s: np.ndarray | TachEdges, t_end: float
                    ) -> tuple[np.ndarray, np.ndarray, str]:
    """Edge times inside the window and their revolution numbers (first = 0)."""
    if isinstance(edges_s, TachEdges):
        t = np.asarray(edges_s.times_s, dtype=np.float64)
        r = np.asarray(edges_s.revs, dtype=np.int64)
        if r.shape != t.shape:
            raise ValueError(
                f"edges_s: TachEdges.revs shape {r.shape} differs from times_s {t.shape}")
    else:
        t = np.asarray(edges_s, dtype=np.float64).ravel()
        r = np.zeros(0, dtype=np.int64)
    note = ""
    if r.size and t.size and 0.0 <= t[0] and t[-1] <= t_end:
        # TachEdges: increasing finite times; both ends inside = all inside
        return t, r - r[0], note
    keep = np.isfinite(t) & (t >= 0.0) & (t <= t_end)
    if not keep.all():
        note = f"{int((~keep).sum())} edge(s) outside the window ignored"
    if r.size:
        t, r = t[keep], r[keep]
    else:
        t = t[keep]
        if t.size and np.any(np.diff(t) <= 0):
            raise ValueError("edges_s must be strictly increasing times in seconds")
        if t.size >= 2:
            dt = np.diff(t)
            period = float(np.median(dt))
            steps = np.maximum(np.rint(dt / period), 1).astype(np.int64)
            r = np.concatenate(([0], np.cumsum(steps)))
        else:
            r = np.arange(t.size, dtype=np.int64)
    if r.size:
        r = r - r[0]
    return t, r, note


def _check_inputs(x: np.ndarray, fs: float, orders: Sequence[float], method: str
                  ) -> tuple[np.ndarray, tuple[float, ...]]:
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim != 1:
        raise ValueError(f"x must be 1-D (one channel), got shape {arr.shape}")
    if not (isinstance(fs, int | float | np.floating) and math.isfinite(fs) and fs > 0):
        raise ValueError(f"sample rate fs must be > 0 and finite, got {fs!r}")
    if method not in ("default", "thesis"):
        raise ValueError(f"method must be 'default' or 'thesis', got {method!r}")
    ords = tuple(float(o) for o in orders)
    return arr, _valid_orders(ords)


@functools.lru_cache(maxsize=64)
@functools.lru_cache(maxsize=64)
def _valid_orders(ords: tuple[float, ...]) -> tuple[float, ...]:
    """``ords`` if every order is a positive small-integer ratio, else ValueError.

    Cached: a batch checks the same orders in every window, and ``Fraction``
    costs microseconds per order.
    """
    if not ords:
        raise ValueError("orders must name at least one order, e.g. (1,)")
    for o in ords:
        if not (math.isfinite(o) and o > 0):
            raise ValueError(f"orders must be > 0 and finite, got {o!r}")
        frac = Fraction(o).limit_denominator(_MAX_DENOMINATOR)
        if abs(float(frac) - o) > 1e-9:
            raise ValueError(
                f"order {o!r} is not a ratio of small integers (denominator <= "
                f"{_MAX_DENOMINATOR}), e.g. 0.5, 1, 2, 1/3")
    return ords


@functools.lru_cache(maxsize=256)
def _denominator(order: float) -> int:
    return Fraction(order).limit_denominator(_MAX_DENOMINATOR).denominator


def _failed(orders: tuple[float, ...], method: str, message: str, speed_hz: float = math.nan,
            n_revs: int = 0) -> SyncResult:
    return SyncResult({o: _NAN_PHASOR for o in orders}, speed_hz, n_revs, method, False, message)


# --------------------------------------------------------------------------- default estimator


_ANGLE_FIT_RMS_REV = 0.002
"""Edge-fit RMS residual (revolutions, 0.7°) above which the angle fit's degree is raised."""

_ANGLE_FIT_MAX_DEGREE = 9


@dataclass(frozen=True)
class _AngleFit:
    coef: np.ndarray   # Chebyshev series of the revolution count in u = (t − tc) / half
    tc: float
    half: float
    degree: int
    speed_hz: float
    note: str

    def revs_at(self, t_s: np.ndarray) -> np.ndarray:
        """Fitted revolution count at times ``t_s``."""
        return np.polynomial.chebyshev.chebval((t_s - self.tc) / self.half, self.coef)


def _angle_fit(t: np.ndarray, r: np.ndarray) -> _AngleFit:
    """Smooth fit of revolution number vs edge time (:func:`postproc._kernels.sync.angle_fit`).

    Chebyshev series in the scaled time ``u ∈ [−1, 1]`` between the first
    and last edge: degree 1 with < 4 edges, 2 with < 8, else 3 (a 40 s
    coast-down over 0.2 s leaves < 1e-4 rev of misfit at degree 3).  Should
    the RMS residual exceed 0.002 rev (a run-up, a long window) the degree
    is raised, up to 9 and at most a quarter of the edge count.
    """
    coef, tc, half, rms = angle_fit(np.asarray(t, dtype=np.float64), np.asarray(r, dtype=np.int64),
                                    _ANGLE_FIT_RMS_REV, _ANGLE_FIT_MAX_DEGREE)
    deg = coef.size - 1
    note = ""
    if rms > _ANGLE_FIT_RMS_REV:
        note = (f"speed not smooth in the window: edge-fit RMS residual {rms * 360:.2f} deg "
                f"(degree-{deg} fit)")
    speed = float((r[-1] - r[0]) / (t[-1] - t[0]))
    return _AngleFit(coef, float(tc), float(half), deg, speed, note)


# --------------------------------------------------------------------------- thesis estimator


def _thesis_bandpass(lo_hz: float, hi_hz: float, fs: float, prototype_order: int = 1
                     ) -> np.ndarray:
    """The thesis band-pass in second-order sections.

    Identical to ``scipy.signal.butter(prototype_order, [lo_hz, hi_hz],
    "bandpass", output="sos", fs=fs)``.  Prototype order 1 (the bilinear
    transform of ``H(s) = B s / (s² + B s + ω0²)`` with pre-warped band
    edges) is written out because ``butter``'s general machinery costs
    ~0.5 ms per call and the band moves with the speed in every window.
    """
    if prototype_order != 1:
        return _butter_bandpass(prototype_order, lo_hz, hi_hz, fs)
    k = 2.0 * fs
    wl = k * math.tan(math.pi * lo_hz / fs)
    wh = k * math.tan(math.pi * hi_hz / fs)
    bw = wh - wl
    w0sq = wl * wh
    a0 = k * k + bw * k + w0sq
    b0 = bw * k / a0
    a1 = (2.0 * w0sq - 2.0 * k * k) / a0
    a2 = (k * k - bw * k + w0sq) / a0
    return np.array([[b0, 0.0, -b0, 1.0, a1, a2]])


@functools.lru_cache(maxsize=64)
def _butter_bandpass(order: int, lo_hz: float, hi_hz: float, fs: float) -> np.ndarray:
    """``scipy.signal.butter`` band-pass SOS, cached: the probes of a window share one band.

    ``sosfilt`` needs a writable array and does not modify it; callers must not either.
    """
    from scipy import signal  # imported on first use: ~1 s, only the thesis method needs it

    return signal.butter(order, (lo_hz, hi_hz), btype="bandpass", output="sos", fs=fs)


def _thesis_part(spec: _ThesisSpec, n: int, fs: float, fc: float) -> tuple[int, int]:
    """Samples ``[lo, hi)`` of the filtered signal the variant measures on.

    Causal: the start-up ``min(k / B, T − 2 periods)`` is skipped and the rest
    kept.  Forward-backward: ``min(k / B, T/4)`` is skipped at each end.
    """
    band = 2.0 * THESIS_HALF_BAND * fc
    duration = n / fs
    if spec.causal:
        skip = min(spec.skip_per_band / band, duration - THESIS_CAUSAL_KEEP_REVS / fc)
        return int(round(max(skip, 0.0) * fs)), n
    skip = int(round(min(spec.skip_per_band / band, 0.25 * duration) * fs))
    return skip, n - skip


def _check_variant(variant: str) -> _ThesisSpec:
    spec = THESIS_VARIANTS.get(variant)
    if spec is None:
        raise ValueError(f"thesis_variant must be one of {tuple(THESIS_VARIANTS)}, got {variant!r}")
    return spec


def _thesis(x: np.ndarray, fs: float, t: np.ndarray, r: np.ndarray, orders: tuple[float, ...],
            *, variant: ThesisVariant = THESIS_VARIANT
            ) -> tuple[dict[float, OrderPhasor], float, list[str]]:
    from scipy import signal  # imported on first use (~1 s)

    spec = _check_variant(variant)
    n = x.size
    speed = float((r[-1] - r[0]) / (t[-1] - t[0]))
    xc = x - x.mean()
    edge_idx = np.floor(t * fs).astype(np.int64) + 1   # first sample of the old pulse train
    notes: list[str] = []
    out: dict[float, OrderPhasor] = {}
    for o in orders:
        fc = o * speed
        if fc * (1 + THESIS_HALF_BAND) >= NYQUIST_FRACTION * fs:
            out[o] = _NAN_PHASOR
            notes.append(f"{o:g}X at {fc:.0f} Hz is above {NYQUIST_FRACTION:g}·fs")
            continue
        band = (fc * (1 - THESIS_HALF_BAND), fc * (1 + THESIS_HALF_BAND))
        sos = _thesis_bandpass(band[0], band[1], fs, spec.prototype_order)
        a = signal.sosfilt(sos, xc) if spec.causal else signal.sosfiltfilt(sos, xc)
        lo, hi = _thesis_part(spec, n, fs, fc)
        period = fs / fc                                    # samples per period of the order
        span = int(math.ceil(period)) + 1
        q = _denominator(o)
        use = (r % q == 0) & (edge_idx >= lo) & (edge_idx + span <= hi)
        ei = edge_idx[use]
        win = ei[:, None] + np.arange(span)[None, :]
        if spec.rev_mean_amp and ei.size:
            seg = a[win]
            amp = float(np.mean(0.5 * (seg.max(axis=1) - seg.min(axis=1))))
        else:
            amp = 0.5 * float(a[lo:hi].max() - a[lo:hi].min())
        if ei.size == 0:
            out[o] = OrderPhasor(amp, math.nan, complex(math.nan, math.nan))
            notes.append(f"{o:g}X: no tach edge in the settled part of the filtered signal")
            continue
        peak = ei + np.argmax(a[win], axis=1)
        lag = 2 * np.pi * fc * (peak - ei) / fs            # the old program's phase lag
        mean = np.mean(np.exp(-1j * lag))
        out[o] = OrderPhasor.from_complex(complex(amp * mean / abs(mean)))
    return out, speed, notes


# --------------------------------------------------------------------------- public API


def _window_edges(n: int, fs: float, edges_s: np.ndarray | TachEdges
                  ) -> tuple[np.ndarray, np.ndarray, str, int, float] | tuple[str, int]:
    """Edges and revolution numbers of an ``n``-sample window, or why it cannot be fitted.

    Returns ``(t, r, note, n_revs, speed_hz)``, or ``(message, n_revs)`` when
    the window is too short, has no or irregular edges, or too few revolutions.
    """
    if n < 2:
        return f"window too short ({n} samples)", 0
    if isinstance(edges_s, TachEdges) and edges_s.irregular:
        return (f"tach edges irregular ({edges_s.n_missing} missing, "
                f"{edges_s.n_extra} extra in {edges_s.n_revs} revolutions)", 0)
    t, r, note = _edges_and_revs(edges_s, (n - 1) / fs)
    if t.size == 0:
        return "no tach edges in the window", 0
    n_revs = int(r[-1] - r[0])
    if n_revs < MIN_REVS or t.size < 2:
        return (f"too few revolutions: {n_revs} between {t.size} tach edge(s), "
                f"need at least {MIN_REVS}", n_revs)
    return t, r, note, n_revs, float((r[-1] - r[0]) / (t[-1] - t[0]))


def sync_response(x: np.ndarray, fs: float, edges_s: np.ndarray | TachEdges, *,
                  orders: Sequence[float] = (0.5, 1, 2, 3),
                  method: Literal["default", "thesis"] = "default",
                  model_orders: Sequence[float] = MODEL_ORDERS,
                  thesis_variant: ThesisVariant = THESIS_VARIANT) -> SyncResult:
    """Amplitude and phase of the orders of ``x`` referred to the tach.

    Parameters
    ----------
    x
        One channel's samples over the window (e.g. metres), 1-D.
    fs
        Sample rate in Hz.
    edges_s
        Tach rising-edge times in seconds from the first sample of ``x``
        (sub-sample, e.g. ``find_edges(...).times_s``), or the
        :class:`~postproc.tach.TachEdges` itself -- preferred, because its
        revolution numbers bridge missing pulses.  From a bare array the
        revolution numbers are inferred by rounding intervals to the median
        period.  Edges outside the window are ignored.
    orders
        Orders to report (0.5, 1, 2, 3, …; small-integer ratios).
    method
        ``"default"`` (least squares on the revolution angle) or
        ``"thesis"`` (the old band-pass program); see the module docstring.
    model_orders
        Default method only: orders modelled in the fit besides ``orders``.
    thesis_variant
        Thesis method only: which variant (:data:`THESIS_VARIANTS`).

    Returns
    -------
    SyncResult
        ``ok=False`` with NaN phasors and a message when there are fewer
        than two whole revolutions between edges, no edges, irregular edges
        (``TachEdges.irregular``) or NaN samples.

    Raises
    ------
    ValueError
        For malformed arguments (wrong shape, bad fs, unknown method, bad
        orders) -- not for valid-but-empty windows.
    """
    arr, ords = _check_inputs(x, fs, orders, method)
    if method == "default":
        # the one default estimator: the multi-channel fit with one row
        return sync_response_multi(arr[None, :], fs, edges_s, orders=ords,
                                   model_orders=model_orders)[0]
    _check_variant(thesis_variant)
    prep = _window_edges(arr.size, fs, edges_s)
    if len(prep) == 2:
        return _failed(ords, method, prep[0], n_revs=prep[1])
    t, r, note, n_revs, speed = prep
    n_nan = 0 if math.isfinite(float(np.sum(arr))) else int(np.count_nonzero(~np.isfinite(arr)))
    if n_nan:
        return _failed(ords, method, f"x contains {n_nan} NaN/inf sample(s)", speed, n_revs)
    notes = [note] if note else []
    ph, speed, tnotes = _thesis(arr, fs, t, r, ords, variant=thesis_variant)
    notes.extend(tnotes)
    return SyncResult(ph, speed, n_revs, method, True, "; ".join(notes))


@dataclass(frozen=True)
class MultiSync:
    """Phasors of several channels of one window (:func:`sync_phasors_multi`).

    Attributes
    ----------
    orders
        The requested orders, in the order of ``phasors``' columns.
    phasors
        Complex ``(k, len(orders))``, ``Re((a − i b) e^{i n θ})`` convention as
        :attr:`OrderPhasor.complex`; NaN where a row failed or an order was
        not estimated.
    ok
        Per row: estimated (False for a failed window or a row with NaN samples).
    speed_hz, n_revs
        Mean speed from the edges and whole revolutions used (as :class:`SyncResult`).
    message
        The window's note or, when no row could be fitted, why not.
    row_messages
        Per row: why that row failed ("" for the others).
    angle
        The rotor-angle fit the phasors refer to (``None`` when the window
        could not be fitted); :meth:`revs_at` gives the revolution count.
    """

    orders: tuple[float, ...]
    phasors: np.ndarray
    ok: np.ndarray
    speed_hz: float
    n_revs: int
    message: str
    row_messages: tuple[str, ...]
    angle: _AngleFit | None = None

    def revs_at(self, t_s: np.ndarray) -> np.ndarray:
        """Fitted revolution count (0 at the window's first tach edge) at times ``t_s``."""
        if self.angle is None:
            return np.full(np.shape(t_s), np.nan)
        return self.angle.revs_at(np.asarray(t_s, dtype=np.float64))


def sync_phasors_multi(x: np.ndarray, fs: float, edges_s: np.ndarray | TachEdges, *,
                       orders: Sequence[float] = (0.5, 1, 2, 3),
                       model_orders: Sequence[float] = MODEL_ORDERS) -> MultiSync:
    """The default estimator for the ``(k, n)`` channels ``x`` of one window, as arrays.

    What :func:`sync_response_multi` computes for ``method="default"``,
    without building an :class:`OrderPhasor` per value: the entry point of
    :func:`postproc.window.analyse_window` (batch and live view).  A row
    with NaN samples is found from its projections (a NaN makes them NaN)
    rather than by a separate pass over the samples.
    """
    arr = np.asarray(x)
    if arr.ndim != 2:
        raise ValueError(f"x must be 2-D (channels × samples), got shape {arr.shape}")
    if not (isinstance(fs, int | float | np.floating) and math.isfinite(fs) and fs > 0):
        raise ValueError(f"sample rate fs must be > 0 and finite, got {fs!r}")
    ords = _valid_orders(tuple(float(o) for o in orders))
    mords = tuple(float(o) for o in model_orders)
    k, n = arr.shape
    prep = _window_edges(n, fs, edges_s)
    if len(prep) == 2:
        return MultiSync(ords, np.full((k, len(ords)), complex(math.nan, math.nan)),
                         np.zeros(k, dtype=bool), math.nan, prep[1], prep[0], ("",) * k)
    t, r, note, n_revs, speed = prep
    if k == 0:
        return MultiSync(ords, np.zeros((0, len(ords)), dtype=complex), np.zeros(0, dtype=bool),
                         speed, n_revs, note, ())
    if arr.dtype == np.float32:
        # already float32: centring could not give back what the storage rounded;
        # contiguous for the kernel (a window's view of a longer block is strided)
        xs = np.ascontiguousarray(arr)
    else:
        # the mean only moves the drift terms (not reported): centred, a large DC
        # position costs no precision in float32
        xs = (arr - arr.mean(axis=1, dtype=np.float64)[:, None]).astype(np.float32)
    fit = _angle_fit(t, r)
    plan = _fit_plan(ords, mords, fit.speed_hz * 1.05, NYQUIST_FRACTION * fs)
    g = np.empty((plan.m, plan.m + k))
    design_fit(fit.coef, fit.tc, fit.half, 1.0 / fs, plan.steps, plan.q, xs, g)
    # G (symmetric positive definite) solved and the requested phasors assembled
    ph = np.empty((k, len(ords)), dtype=complex)
    fit_phasors(g, plan.m, plan.cos_rows, ph)
    notes = [v for v in (note, fit.note) if v]
    if plan.skipped_note:
        notes.append(plan.skipped_note)
    if plan.missing.size:
        ph[:, plan.missing] = complex(math.nan, math.nan)
    ok = np.isfinite(g[0, plan.m:])   # the P0 projection is the sum: a NaN sample makes it NaN
    row_msgs: tuple[str, ...] = ("",) * k
    if not ok.all():
        msgs = list(row_msgs)
        for i in np.flatnonzero(~ok):
            n_nan = int(np.count_nonzero(~np.isfinite(arr[i])))
            msgs[i] = f"x contains {n_nan} NaN/inf sample(s)"
            ph[i] = complex(math.nan, math.nan)
        row_msgs = tuple(msgs)
    return MultiSync(ords, ph, ok, fit.speed_hz, n_revs, "; ".join(notes), row_msgs, fit)


@dataclass(frozen=True)
class _FitPlan:
    """Which orders a window's fit models, and where the requested ones sit in it."""

    steps: np.ndarray        # harmonic of the base angle θ/q of each modelled order
    q: int
    m: int                   # design rows: 3 drift + 2 per modelled order
    cos_rows: np.ndarray     # design row of each requested order's cosine (sine: +1)
    missing: np.ndarray      # requested orders not estimated (at or above the limit)
    skipped_note: str


def _fit_plan(ords: tuple[float, ...], mords: tuple[float, ...], f_top: float, limit_hz: float
              ) -> _FitPlan:
    """The plan for the orders ``o`` with ``o · f_top < limit_hz`` (``f_top`` = 1.05 × speed).

    Plans are cached by the set of orders kept (a prefix of the sorted orders).
    """
    every = _sorted_orders(ords, mords)
    kept = sum(1 for o in every if o * f_top < limit_hz)
    return _plan_for(ords, mords, kept)


@functools.lru_cache(maxsize=64)
def _sorted_orders(ords: tuple[float, ...], mords: tuple[float, ...]) -> tuple[float, ...]:
    return tuple(sorted({*ords, *mords}))


@functools.lru_cache(maxsize=256)
def _plan_for(ords: tuple[float, ...], mords: tuple[float, ...], kept: int) -> _FitPlan:
    fit_orders = _sorted_orders(ords, mords)[:kept]
    q = math.lcm(*(_denominator(o) for o in fit_orders)) if fit_orders else 1
    steps = np.array([round(o * q) for o in fit_orders], dtype=np.int64)
    steps.setflags(write=False)
    # a requested order not kept points at row 0 (its value is overwritten with NaN)
    cos_rows = np.array([3 + 2 * fit_orders.index(o) if o in fit_orders else 0 for o in ords],
                        dtype=np.intp)
    missing = np.array([i for i, o in enumerate(ords) if o not in fit_orders], dtype=np.intp)
    skipped = [o for o in ords if o not in fit_orders]
    note = ("not estimated (at or above "
            f"{NYQUIST_FRACTION:g}·fs): " + ", ".join(f"{o:g}X" for o in skipped)) if skipped else ""
    return _FitPlan(steps, q, 3 + 2 * steps.size, cos_rows, missing, note)


def sync_response_multi(x: np.ndarray, fs: float, edges_s: np.ndarray | TachEdges, *,
                        orders: Sequence[float] = (0.5, 1, 2, 3),
                        method: Literal["default", "thesis"] = "default",
                        model_orders: Sequence[float] = MODEL_ORDERS,
                        thesis_variant: ThesisVariant = THESIS_VARIANT) -> list[SyncResult]:
    """:func:`sync_response` for several channels of one window sharing its tach edges.

    Parameters
    ----------
    x
        ``(k, n)`` samples, one row per channel (e.g. the four probes of a
        snapshot), float32 or float64.
    fs, edges_s, orders, method, model_orders, thesis_variant
        As for :func:`sync_response`.

    Returns
    -------
    list of SyncResult
        One per row, as :func:`sync_response` would give it (a row with NaN
        samples fails alone).

    Notes
    -----
    The default method generates the design once and fits every row in the
    same pass (:func:`postproc._kernels.design_fit`: the Gram matrix and the
    ``k`` projections accumulated block by block, the design never stored);
    float64 rows are fitted as float32 after removing each row's mean (the
    mean only moves the drift terms, which are not reported), so a large DC
    position costs no precision; float32 rows are used as they are.  The phasors agree with
    :func:`sync_response` to ~1e-7 relative (the float32 sums).  The thesis
    method runs :func:`sync_response` row by row.
    """
    arr = np.asarray(x)
    if arr.ndim != 2:
        raise ValueError(f"x must be 2-D (channels × samples), got shape {arr.shape}")
    if method == "thesis" or arr.shape[0] == 0:
        return [sync_response(row, fs, edges_s, orders=orders, method=method,
                              model_orders=model_orders, thesis_variant=thesis_variant)
                for row in arr]
    _check_inputs(arr[0, :1], fs, orders, method)   # the method's validation
    res = sync_phasors_multi(arr, fs, edges_s, orders=orders, model_orders=model_orders)
    out = []
    for i in range(arr.shape[0]):
        if not res.ok[i]:
            msg = res.row_messages[i] or res.message
            out.append(_failed(res.orders, method, msg, res.speed_hz, res.n_revs))
            continue
        ph = {o: OrderPhasor.from_complex(complex(res.phasors[i, j]))
              for j, o in enumerate(res.orders)}
        out.append(SyncResult(ph, res.speed_hz, res.n_revs, method, True, res.message))
    return out


def subsync_residual(x: np.ndarray, fs: float, edges_s: np.ndarray | TachEdges) -> np.ndarray:
    """The part of ``x`` below 1X: synchronous orders and everything above 1X removed.

    The integer orders 1X…6X (up to 0.45·fs) are fitted by the default
    estimator's least squares on the revolution angle and subtracted exactly
    (0.5X and the mean are kept), then a zero-phase Butterworth low-pass
    (prototype order 4, applied forward-backward: −6 dB at 1X, −48 dB at
    2X) at the 1X frequency removes the non-synchronous content above 1X.
    Sub-synchronous whirl, 0.5X and the mean position remain.

    Returns
    -------
    ndarray
        Same shape as ``x``; all NaN when the window has no usable speed
        (fewer than two revolutions between edges, no edges, irregular
        edges) or NaN samples.
    """
    arr, _ = _check_inputs(x, fs, (1.0,), "default")
    n = arr.size
    integer = tuple(o for o in MODEL_ORDERS if o >= 1.0 and o == int(o))
    fit = sync_phasors_multi(arr[None, :], fs, edges_s, orders=integer, model_orders=MODEL_ORDERS)
    if not fit.ok[0]:
        return np.full(n, np.nan)
    # the fitted synchronous orders, rebuilt on the fitted rotor angle and subtracted
    theta = 2.0 * np.pi * fit.revs_at(np.arange(n) / fs)
    resid = arr.copy()
    for j, o in enumerate(fit.orders):
        p = complex(fit.phasors[0, j])
        if math.isfinite(p.real):
            resid -= np.real(p * np.exp(1j * o * theta))
    cutoff = fit.speed_hz
    if cutoff >= NYQUIST_FRACTION * fs:
        return resid
    from scipy import signal  # imported on first use (~1 s)

    sos = signal.butter(4, cutoff, btype="lowpass", output="sos", fs=fs)
    return signal.sosfiltfilt(sos, resid)
