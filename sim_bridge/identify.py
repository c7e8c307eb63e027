"""Identify model parameters from a measured coast-down (``rigsim identify``).

Given a recording and a rig description, find the values of chosen config keys
(the *free* parameters, each with bounds) for which the simulator reproduces
the measured synchronous (1X) response, with their uncertainty.

Measured side
    The recording is processed as ``postproc process`` does (default options,
    :func:`measured_from_recording`): per window and probe the 1X phasor in the
    measurement convention of :mod:`postproc.sync` (the 1X component of the probe
    is ``Re(P e^{iθ})``, θ the rotor angle from the tach's rising edge). Each
    phasor's standard error comes from the window's own noise: the least-squares
    estimator's error per real component is ``σ_n √(2/N)`` for white noise of
    rms σ_n over N samples, and the median of a Hann 0-pk amplitude spectrum of
    such noise is ``σ_n √(6 ln 2 / N)``, so ``σ_P = median / √(3 ln 2)`` with the
    median taken over the bins between the orders (1.15–1.85X, 2.15–2.85X,
    3.15–3.85X), which hold neither synchronous nor sub-synchronous content.
    :data:`SIGMA_FLOOR_M` bounds it from below. Windows with sub-synchronous
    vibration at or above postproc's whirl threshold are left out of the 1X
    misfit (the linear model has no limit cycle); windows whose probes failed are
    left out; every left-out window is listed with its reason.

Model side
    The linear imbalance response :func:`sim_bridge.linear.unbalance_response`
    (milliseconds per speed) is the inner model. It is exactly linear in the
    complex imbalance ``m e^{iφ}`` (``imbalance.mg_mm``, ``imbalance.phase_deg``)
    and the static equilibrium does not depend on it, so the response is computed
    once per value of the other free parameters for a unit imbalance and scaled;
    the derivatives with respect to the imbalance are analytic, the others are
    forward differences.

Objective
    ``χ² = Σ |P_model − P_meas|² / σ_P²`` over the chosen speeds and probes (real
    and imaginary parts as separate residuals); with ``targets`` including
    ``"subsync"`` also ``((n_onset,model − n_onset,meas) / σ_onset)²`` (the linear
    model's onset of instability against the lowest speed of the measured whirl;
    σ_onset = the measured speed spacing there / √12).

Method
    A scrambled Sobol' start set (:class:`scipy.stats.qmc.Sobol`, fixed seed)
    over the free parameters scaled to [0, 1]; at every start the complex
    imbalance is replaced by its closed-form best value (clipped to its bounds);
    the best ``n_local`` starts go to bounded least squares
    (:func:`scipy.optimize.least_squares`, ``trf``). The start set and the local
    fits are independent tasks run by :func:`sim_bridge.linear.run_tasks` (local
    processes or a Dask scheduler, as speed sweeps); the best fit (lowest χ², then
    lowest start index) is kept, so the result does not depend on the number of
    workers. Then a transient sweep (:func:`sim_bridge.sweep.run_sweep`, written
    as a recording by :mod:`sim_bridge.bridge` and processed by the same adapter)
    at the optimum confirms it. With ``corrections ≥ 1`` the ratio transient /
    linear at the optimum (per speed and probe) corrects the surrogate, the fit is
    repeated locally with the corrected surrogate and confirmed by a new transient
    sweep (output space mapping: the linear model's shape, the transient's
    amplitude- and phase-dependent corrections such as film nonlinearity near the
    critical speed).

Uncertainty
    ``cov = s² (JᵀJ)⁻¹`` from the Jacobian of the normalised residuals at the
    optimum, ``s² = max(1, χ²/dof)`` with χ² the larger of the surrogate's and the
    confirming transient's at the optimum (inflated when the misfit shows a model
    error larger than the noise). A parameter whose whole bound range changes the
    normalised residuals by less than 1 (``‖∂r/∂p‖·range < 1``) is *not
    determined by the data*: it keeps its configured value, gets no σ and is
    reported with its sensitivity; one whose 1σ exceeds a quarter of its range, or
    which is correlated with another beyond ``|ρ|`` = 0.98, is flagged *poorly
    determined* with the reason.

>>> from sim_bridge.identify import parse_free
>>> parse_free("bearing.clearance_um=31:35")
FreeParam(key='bearing.clearance_um', lo=31.0, hi=35.0)
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from postproc import cluster
from sim_bridge.params import SCHEMA, ConfigError, SimParams, apply_overrides, params_to_dict

__all__ = [
    "FreeParam",
    "Identification",
    "Measured",
    "ParameterFit",
    "SIGMA_FLOOR_M",
    "identify",
    "measured_from_recording",
    "parse_free",
    "parse_speed_range_krpm",
]

IMB_MAG = "imbalance.mg_mm"
IMB_PHASE = "imbalance.phase_deg"
UNIT_MG_MM = 1000.0
"""Imbalance of the unit response, mg·mm (the response is exactly linear in it)."""

SIGMA_FLOOR_M = 1e-9
"""Smallest 1X phasor standard error per component, m: no probe chain resolves the
1X to better than ~1 nm, and noise-free simulated data would otherwise weigh
round-off."""

TARGETS = ("1x", "subsync")
NOISE_BANDS = ((1.15, 1.85), (2.15, 2.85), (3.15, 3.85))
"""Bands (multiples of the speed) whose spectrum median gives a window's noise."""

NOT_DETERMINED = 1.0
"""A parameter whose whole range changes the normalised residuals by less than this
(in units of the noise) is not determined by the data."""
POOR_SIGMA_FRACTION = 0.25
POOR_CORRELATION = 0.98
WARM_SPEED_RPM = 20e3
"""Speed of the workers' warm-up computation (any speed the model can run)."""
FD_STEP = 1e-4
"""Forward-difference step in the scaled (0..1) parameter."""


# --------------------------------------------------------------------------- inputs


@dataclass(frozen=True)
class FreeParam:
    """A free config key (TOML units, e.g. ``bearing.clearance_um``) and its bounds."""

    key: str
    lo: float
    hi: float

    @property
    def span(self) -> float:
        return self.hi - self.lo


def parse_free(text: str) -> FreeParam:
    """``KEY=LO:HI`` → :class:`FreeParam` (the key must be a numeric config key)."""
    if "=" not in text or ":" not in text.split("=", 1)[1]:
        raise ConfigError(f"--free {text!r}: expected KEY=LO:HI, e.g. bearing.clearance_um=31:35")
    key, rng = (t.strip() for t in text.split("=", 1))
    lo_s, hi_s = (t.strip() for t in rng.split(":", 1))
    try:
        lo, hi = float(lo_s), float(hi_s)
    except ValueError:
        raise ConfigError(f"--free {key}={rng}: bounds must be numbers (got {lo_s!r}, {hi_s!r})"
                          ) from None
    return _check_free(FreeParam(key, lo, hi))


def _numeric_keys() -> list[str]:
    return sorted(f"{s}.{k}" for s, keys in SCHEMA.items() for k, v in keys.items()
                  if v[2] == "float")


def _check_free(fp: FreeParam) -> FreeParam:
    sec, _, k = fp.key.partition(".")
    if sec not in SCHEMA or k not in SCHEMA[sec]:
        raise ConfigError(f"--free {fp.key}: no such config key; numeric keys: "
                          f"{', '.join(_numeric_keys())}")
    if SCHEMA[sec][k][2] != "float":
        raise ConfigError(f"--free {fp.key}: not a scalar numeric key (kind {SCHEMA[sec][k][2]}); "
                          f"numeric keys: {', '.join(_numeric_keys())}")
    if not (math.isfinite(fp.lo) and math.isfinite(fp.hi)):
        raise ConfigError(f"--free {fp.key}={fp.lo:g}:{fp.hi:g}: bounds must be finite")
    if fp.hi < fp.lo:
        raise ConfigError(f"--free {fp.key}={fp.lo:g}:{fp.hi:g}: inverted bounds (HI < LO)")
    if fp.hi == fp.lo:
        raise ConfigError(f"--free {fp.key}={fp.lo:g}:{fp.hi:g}: empty bounds (LO = HI); "
                          "fix the value with the config or --set instead")
    return fp


def parse_speed_range_krpm(text: str) -> tuple[float, float]:
    """``A:B`` (krpm) → (A, B) in rpm, 0 <= A < B."""
    try:
        a, b = (float(v) for v in text.split(":"))
    except ValueError:
        raise ConfigError(f"--speeds-krpm {text!r}: expected A:B in krpm, e.g. 10:130") from None
    if not (0.0 <= a < b and math.isfinite(b)):
        raise ConfigError(f"--speeds-krpm {text!r}: need 0 <= A < B")
    return a * 1e3, b * 1e3


def _get(params: SimParams, key: str) -> float:
    sec, k = key.split(".")
    return float(params_to_dict(params)[sec][k])


def _set(params: SimParams, values: dict[str, float]) -> SimParams:
    if not values:
        return params
    return apply_overrides(params, [f"{k}={v!r}" for k, v in values.items()])


# --------------------------------------------------------------------------- measured side


@dataclass(frozen=True)
class Measured:
    """1X phasors of the usable windows of a recording (what the fit is made to).

    ``phasor_m[i, j]`` is window i's 1X phasor of probe ``roles[j]`` (measurement
    convention of :mod:`postproc.sync`, m), ``sigma_m[i, j]`` its standard error per
    real component; ``subsync_m[i]`` the largest sub-synchronous peak of the probes;
    ``excluded`` lists (speed_rpm, reason) of the windows left out of the 1X misfit;
    ``onset_rpm``/``onset_sigma_rpm`` the measured onset of sub-synchronous whirl
    (NaN when none).
    """

    source: str
    roles: tuple[str, ...]
    speeds_rpm: np.ndarray
    phasor_m: np.ndarray
    sigma_m: np.ndarray
    subsync_m: np.ndarray
    zeta_deg: dict[str, float]
    excluded: tuple[tuple[float, str], ...] = ()
    onset_rpm: float = math.nan
    onset_sigma_rpm: float = math.nan
    whirl_threshold_m: float = 1e-6

    @property
    def n_points(self) -> int:
        return int(self.speeds_rpm.size)


def _noise_sigma(x: np.ndarray, fs: float, speed_hz: float) -> float:
    """Standard error per component of a 1X least-squares phasor from ``x``'s noise."""
    from postproc.spectra import amplitude_spectrum

    freq, amp = amplitude_spectrum(np.asarray(x, dtype=np.float64), fs, window="hann")
    sel = np.zeros(freq.size, dtype=bool)
    for a, b in NOISE_BANDS:
        sel |= (freq >= a * speed_hz) & (freq <= b * speed_hz)
    vals = amp[sel & np.isfinite(amp)]
    if vals.size < 3:
        return math.nan
    return float(np.median(vals)) / math.sqrt(3.0 * math.log(2.0))


def measured_from_recording(path: str | Path, *, probes: Sequence[str] | None = None,
                            speed_range_rpm: tuple[float, float] | None = None,
                            include_whirl: bool = False,
                            sigma_floor_m: float = SIGMA_FLOOR_M) -> Measured:
    """Process a recording as ``postproc process`` does and collect the 1X points.

    This is the one place that calls postproc: ``postproc.process.process_recording``
    and ``postproc.results.ProcessOptions``, ``postproc.recording.open_recording`` (and
    ``Recording.read_window``) and ``postproc.spectra.amplitude_spectrum``.

    Raises
    ------
    ConfigError
        The file is missing or not a recording, a probe is not in it, or no window
        gives a usable 1X point in the speed range (names the file and the range).
    """
    from postproc.process import process_recording
    from postproc.recording import open_recording
    from postproc.results import ProcessOptions

    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"recording {str(path)!r} does not exist")
    try:
        rec = open_recording(path)
    except Exception as exc:  # noqa: BLE001 - any reader failure is a bad input file
        raise ConfigError(f"{path}: cannot be read as a recording ({exc})") from None
    with rec:
        avail = tuple(rec.probe_roles)
        roles = tuple(probes) if probes else avail
        bad = [r for r in roles if r not in avail]
        if bad:
            raise ConfigError(f"--probes {','.join(bad)}: not in {path} (it has "
                              f"{','.join(avail) or 'no probes'})")
        opts = ProcessOptions(orders=(1.0,), probes=roles, figures=False)
        result = process_recording(rec, None, opts)
        thr = result.options.subsync_threshold_um * 1e-6
        lo, hi = speed_range_rpm if speed_range_rpm else (0.0, math.inf)
        rows: list[tuple[float, list[complex], list[float], float]] = []
        excluded: list[tuple[float, str]] = []
        whirl_speeds: list[float] = []
        all_speeds: list[float] = []
        for w in result.windows:
            s = w.speed_rpm
            if not math.isfinite(s):
                continue
            if not lo <= s <= hi:
                continue
            chans = [w.channels.get(r) for r in roles]
            sub = max((c.subsync_amp_m for c in chans if c is not None
                       and math.isfinite(c.subsync_amp_m)), default=math.nan)
            all_speeds.append(s)
            if math.isfinite(sub) and sub >= thr:
                whirl_speeds.append(s)
            ph = [c.phasors.get(1.0, complex(math.nan)) if c is not None else complex(math.nan)
                  for c in chans]
            if w.status in ("failed", "skipped") or not all(np.isfinite(p) for p in ph):
                excluded.append((s, f"window {w.index}: no 1X ({w.status}"
                                 f"{'; ' + w.message if w.message else ''})"))
                continue
            if not include_whirl and math.isfinite(sub) and sub >= thr:
                excluded.append((s, f"window {w.index}: sub-synchronous whirl "
                                 f"{sub * 1e6:.2f} um >= {thr * 1e6:g} um"))
                continue
            data = rec.read_window(w.start, w.stop)
            sig = [max(_noise_sigma(data.probes_m[r], rec.sample_rate_hz, w.speed_hz),
                       sigma_floor_m) for r in roles]
            sig = [sigma_floor_m if not math.isfinite(v) else v for v in sig]
            rows.append((s, ph, sig, sub))
        zeta = dict(result.zeta_deg)
    span = (f"{lo / 1e3:g}..{hi / 1e3:g} krpm" if speed_range_rpm else "the whole recording")
    if not rows:
        raise ConfigError(f"{path}: no usable 1X points in {span} ({len(excluded)} window(s) "
                          "left out" + (f", e.g. {excluded[0][1]}" if excluded else "") + ")")
    rows.sort(key=lambda r: r[0])
    onset, onset_sig = math.nan, math.nan
    if whirl_speeds:
        ss = np.sort(np.asarray(all_speeds))
        onset = float(min(whirl_speeds))
        k = int(np.searchsorted(ss, onset))
        step = ss[k] - ss[k - 1] if k > 0 else (ss[1] - ss[0] if ss.size > 1 else onset * 0.05)
        onset_sig = float(max(step, 1.0) / math.sqrt(12.0))
    return Measured(
        source=str(path), roles=roles,
        speeds_rpm=np.array([r[0] for r in rows]),
        phasor_m=np.array([r[1] for r in rows], dtype=complex),
        sigma_m=np.array([r[2] for r in rows], dtype=float),
        subsync_m=np.array([r[3] for r in rows], dtype=float),
        zeta_deg={r: zeta.get(r, 0.0) for r in roles}, excluded=tuple(excluded),
        onset_rpm=onset, onset_sigma_rpm=onset_sig, whirl_threshold_m=thr)


# --------------------------------------------------------------------------- model side


@dataclass(frozen=True)
class _Correction:
    """Transient / linear ratio at the optimum, ``base + slope · dirᵀ(z − z0)``.

    With one transient sweep ``slope = 0``; with two, the secant between them
    (a rank-one update along the step, as Broyden's method)."""

    base: np.ndarray  # (n, k) complex
    slope: np.ndarray  # (n, k) complex
    direction: np.ndarray  # (npar,) Δz / |Δz|²
    z0: np.ndarray  # (npar,)

    def at(self, z: np.ndarray) -> np.ndarray:
        return self.base + self.slope * float(self.direction @ (np.asarray(z) - self.z0))


@dataclass(frozen=True)
class _Problem:
    """What the objective needs (picklable; the model is evaluated by tasks)."""

    params: SimParams
    free: tuple[FreeParam, ...]
    speeds_rpm: np.ndarray
    roles: tuple[str, ...]
    meas: np.ndarray  # (n, k) complex
    sigma: np.ndarray  # (n, k)
    targets: tuple[str, ...]
    onset_rpm: float
    onset_sigma_rpm: float
    onset_speeds_rpm: np.ndarray
    correction: _Correction | None = None

    @property
    def model_keys(self) -> tuple[int, ...]:
        return tuple(i for i, f in enumerate(self.free) if f.key not in (IMB_MAG, IMB_PHASE))

    @property
    def use_onset(self) -> bool:
        return "subsync" in self.targets and math.isfinite(self.onset_rpm)

    def values(self, z: np.ndarray) -> dict[str, float]:
        return {f.key: f.lo + float(zi) * f.span for f, zi in zip(self.free, z, strict=True)}

    def imbalance(self, vals: dict[str, float]) -> complex:
        mg = vals.get(IMB_MAG, _get(self.params, IMB_MAG))
        ph = vals.get(IMB_PHASE, _get(self.params, IMB_PHASE))
        return mg / UNIT_MG_MM * complex(math.cos(math.radians(ph)), math.sin(math.radians(ph)))

    def unit_params(self, model_vals: dict[str, float]) -> SimParams:
        vals = dict(model_vals)
        vals[IMB_MAG] = UNIT_MG_MM
        vals[IMB_PHASE] = 0.0
        return _set(self.params, vals)


# --------------------------------------------------------------------------- execution


class _Executor:
    """One pool for the whole identification: ``map(fn, items)`` in item order.

    In this process (``workers == 1``), on local ``spawn`` processes (as
    :func:`sim_bridge.sweep.run_sweep`) or on the Dask scheduler at ``scheduler``.
    Unlike a sweep, identification submits many small batches, so the pool is
    started once and kept (starting spawn workers costs seconds each time).
    ``fn`` must be a module-level function.
    """

    def __init__(self, workers: int | None, scheduler: str | None,
                 connect_timeout_s: float = 10.0, warm: SimParams | None = None) -> None:
        import os

        if workers is not None and (int(workers) != workers or workers < 1):
            raise ConfigError(f"--workers must be a positive integer (got {workers})")
        self.scheduler = scheduler
        self.n_workers = 1
        self._pool: Any = None
        self._client: Any = None
        if scheduler:
            self._client = cluster.connect(scheduler, connect_timeout_s)
            self.n_workers = max(1, len(self._client.scheduler_info().get("workers", {})))
        else:
            self.n_workers = int(workers or os.cpu_count() or 1)
            if warm is not None and self.n_workers > 1:
                # start the workers now: their imports and the loading of the compiled
                # kernels overlap with the caller's work until the first map
                self._start_pool(warm)

    def _start_pool(self, warm: SimParams | None = None) -> None:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        self._pool = ProcessPoolExecutor(max_workers=self.n_workers,
                                         mp_context=multiprocessing.get_context("spawn"),
                                         initializer=_warm_worker, initargs=(warm,))
        for _ in range(self.n_workers):  # one task each spawns every worker at once
            self._pool.submit(_noop)

    def map(self, fn: Any, items: Sequence[Any]) -> list[Any]:
        items = list(items)
        if not items:
            return []
        if self._client is not None:
            futures = self._client.map(fn, items, pure=False)
            return self._client.gather(futures)
        if self.n_workers == 1 or len(items) == 1:
            return [fn(it) for it in items]
        if self._pool is None:
            self._start_pool()
        return list(self._pool.map(fn, items))

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        if self._client is not None:
            self._client.close()
            self._client = None

    def __enter__(self) -> _Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _noop() -> None:
    """A task that only makes the pool start a worker."""


def _warm_worker(params: SimParams | None) -> None:
    """Worker start-up: import the models and load their compiled kernels (numba's
    on-disk cache) with one tiny linear response and one revolution of the transient
    solver, so the first real task does not pay for it."""
    from sim_bridge.linear import unbalance_response
    from sim_bridge.orbit import simulate_speed

    if params is None:
        return
    try:
        unbalance_response(params, [WARM_SPEED_RPM])
        simulate_speed(params, WARM_SPEED_RPM, revs=1, keep_revs=1)
    except Exception:  # noqa: BLE001 - only a warm-up: the real tasks report any failure
        pass


def _unit_task(task: tuple[SimParams, np.ndarray, tuple[str, ...]]) -> np.ndarray:
    """Probe phasors (n, k) of the linear response at ``speeds`` (NaN without equilibrium)."""
    from sim_bridge.linear import unbalance_response

    params, speeds, roles = task
    r = unbalance_response(params, speeds)
    return np.stack([r.probes_m[role] for role in roles], axis=1)


def _onset_task(task: tuple[SimParams, np.ndarray]) -> float:
    """Linear onset speed of instability (inf when stable over the speeds)."""
    from sim_bridge.linear import natural_frequencies

    params, speeds = task
    o = natural_frequencies(params, speeds, method="eigen").onset.onset_speed_rpm
    return math.inf if o is None else float(o)


def _transient_task(task: tuple[SimParams, float, int, int]) -> Any:
    """One speed of a confirming transient sweep: the sweep's own per-speed run."""
    from sim_bridge.sweep import run_sweep

    params, speed, revs, keep = task
    return run_sweep(params, [speed], revs=revs, keep_revs=keep, workers=1, progress=False)[0]


@dataclass(frozen=True)
class _Unit:
    """Unit-imbalance response at one value of the non-imbalance parameters."""

    phasor: np.ndarray  # (n, k) complex
    onset_rpm: float
    ok: bool


class _Evaluator:
    """Residuals and Jacobian of a problem; unit responses cached and computed in batches
    (speeds split over the workers; every speed is independent, so the numbers do not
    depend on the split)."""

    def __init__(self, problem: _Problem, executor: _Executor) -> None:
        self.p = problem
        self.ex = executor
        self.cache: dict[tuple[float, ...], _Unit] = {}
        self.evaluations = 0
        n, k = problem.meas.shape
        self.n_res = 2 * n * k + (1 if problem.use_onset else 0)

    def _key(self, z: np.ndarray) -> tuple[float, ...]:
        return tuple(float(z[i]) for i in self.p.model_keys)

    def units(self, zs: Sequence[np.ndarray]) -> list[_Unit]:
        todo: dict[tuple[float, ...], np.ndarray] = {}
        for z in zs:
            key = self._key(z)
            if key not in self.cache and key not in todo:
                todo[key] = np.asarray(z, dtype=float)
        if todo:
            n_chunks = max(1, min(self.ex.n_workers, self.p.speeds_rpm.size))
            chunks = np.array_split(np.arange(self.p.speeds_rpm.size), n_chunks)
            tasks, onset_tasks = [], []
            for z in todo.values():
                vals = self.p.values(z)
                up = self.p.unit_params({self.p.free[i].key: vals[self.p.free[i].key]
                                         for i in self.p.model_keys})
                tasks += [(up, self.p.speeds_rpm[c], self.p.roles) for c in chunks]
                if self.p.use_onset:
                    onset_tasks.append((up, self.p.onset_speeds_rpm))
            out = self.ex.map(_unit_task, tasks)
            onsets = self.ex.map(_onset_task, onset_tasks) if onset_tasks else []
            for j, key in enumerate(todo):
                ph = np.concatenate(out[j * n_chunks:(j + 1) * n_chunks], axis=0)
                on = onsets[j] if onsets else math.nan
                self.cache[key] = _Unit(ph, on, bool(np.all(np.isfinite(ph))))
                self.evaluations += 1
        return [self.cache[self._key(z)] for z in zs]

    def unit(self, z: np.ndarray) -> _Unit:
        return self.units([z])[0]

    def _corr(self, z: np.ndarray) -> np.ndarray | float:
        return 1.0 if self.p.correction is None else self.p.correction.at(z)

    def predicted(self, z: np.ndarray) -> np.ndarray:
        return self.unit(z).phasor * self._corr(z) * self.p.imbalance(self.p.values(z))

    def _res(self, z: np.ndarray, u: _Unit) -> np.ndarray:
        if not u.ok:
            return np.full(self.n_res, 1e3)
        pred = u.phasor * self._corr(z) * self.p.imbalance(self.p.values(z))
        d = (pred - self.p.meas) / self.p.sigma
        r = np.concatenate([d.real.ravel(), d.imag.ravel()])
        if self.p.use_onset:
            o = u.onset_rpm if math.isfinite(u.onset_rpm) else 1.5 * self.p.onset_speeds_rpm[-1]
            r = np.append(r, (o - self.p.onset_rpm) / self.p.onset_sigma_rpm)
        return r

    def residuals(self, z: np.ndarray) -> np.ndarray:
        return self._res(z, self.unit(z))

    def jacobian(self, z: np.ndarray) -> np.ndarray:
        z = np.asarray(z, dtype=float)
        steps = {}
        for i in self.p.model_keys:
            h = FD_STEP if z[i] + FD_STEP <= 1.0 else -FD_STEP
            zp = z.copy()
            zp[i] += h
            steps[i] = (h, zp)
        units = self.units([z] + [zp for _, zp in steps.values()])
        u = units[0]
        r0 = self._res(z, u)
        jac = np.zeros((self.n_res, z.size))
        vals = self.p.values(z)
        imb = self.p.imbalance(vals)
        corr = self._corr(z)
        n2 = 2 * self.p.meas.size
        for j, (i, (h, zp)) in enumerate(steps.items()):
            jac[:, i] = (self._res(zp, units[1 + j]) - r0) / h
        for i, f in enumerate(self.p.free):
            if f.key == IMB_MAG:
                dimb = self.p.imbalance({**vals, IMB_MAG: 1.0}) * f.span
            elif f.key == IMB_PHASE:
                dimb = 1j * imb * math.radians(f.span)
            else:
                continue
            d = u.phasor * corr * dimb
            if self.p.correction is not None:
                d = d + u.phasor * imb * self.p.correction.slope * self.p.correction.direction[i]
            d = d / self.p.sigma
            jac[:n2, i] = np.concatenate([d.real.ravel(), d.imag.ravel()])
        return jac

    def best_imbalance(self, z: np.ndarray, u: _Unit) -> np.ndarray:
        """``z`` with the imbalance parameters at their closed-form best values (clipped)."""
        z = np.array(z, dtype=float)
        keys = [f.key for f in self.p.free]
        if (IMB_MAG not in keys and IMB_PHASE not in keys) or not u.ok:
            return z
        w = 1.0 / self.p.sigma**2
        g = u.phasor * self._corr(z)
        c = np.sum(w * np.conj(g) * self.p.meas) / max(float(np.sum(w * np.abs(g) ** 2)), 1e-300)
        cur = self.p.imbalance(self.p.values(z))
        mag = abs(c) * UNIT_MG_MM
        ang = math.degrees(math.atan2(c.imag, c.real))
        if IMB_PHASE not in keys:  # angle fixed: the best magnitude along it
            unit_dir = cur / abs(cur) if cur != 0 else 1.0
            mag = max((c * np.conj(unit_dir)).real, 0.0) * UNIT_MG_MM
        for i, f in enumerate(self.p.free):
            if f.key == IMB_MAG:
                z[i] = np.clip((mag - f.lo) / f.span, 0.0, 1.0)
            elif f.key == IMB_PHASE:
                mid = 0.5 * (f.lo + f.hi)
                a = mid + ((ang - mid + 180.0) % 360.0) - 180.0  # the turn nearest the middle
                z[i] = np.clip((a - f.lo) / f.span, 0.0, 1.0)
        return z

    def chi2(self, z: np.ndarray) -> float:
        r = self.residuals(z)
        return float(r @ r)

    def fit(self, z0: np.ndarray, xtol: float) -> _LocalFit:
        """Bounded least squares from ``z0`` (scaled parameters in [0, 1])."""
        from scipy.optimize import least_squares

        res = least_squares(self.residuals, z0, jac=self.jacobian, bounds=(0.0, 1.0),
                            method="trf", x_scale=1.0, xtol=xtol, ftol=1e-10, gtol=1e-10,
                            max_nfev=50)
        z = np.clip(res.x, 0.0, 1.0)
        return _LocalFit(z, self.chi2(z), self.jacobian(z), int(res.nfev), int(res.status),
                         str(res.message))


@dataclass(frozen=True)
class _LocalFit:
    z: np.ndarray
    chi2: float
    jac: np.ndarray
    nfev: int
    status: int
    message: str


# --------------------------------------------------------------------------- result


@dataclass(frozen=True)
class ParameterFit:
    """One free parameter: fitted value (TOML units), 1σ, and how well it is determined.

    ``sensitivity`` = ‖∂r/∂p‖ (normalised residuals per unit of the parameter);
    ``range_effect`` = sensitivity × bound range. ``determined`` False: the data do
    not fix it (value = configured value, sigma None); ``poorly_determined`` True
    with ``reason`` when σ is large, it is strongly correlated with another, or it
    ends at a bound.
    """

    key: str
    value: float
    sigma: float | None
    lo: float
    hi: float
    initial: float
    sensitivity: float
    range_effect: float
    determined: bool
    poorly_determined: bool
    reason: str = ""
    at_bound: bool = False


@dataclass(frozen=True)
class Identification:
    """Result of :func:`identify` (values in TOML units, misfits as χ²).

    ``predicted_*_m`` are (n, k) probe phasors at the measured points: the
    configured parameters (linear), the fit (corrected linear surrogate) and the
    transient sweep at the fit (NaN where it whirled or failed).
    """

    params: SimParams = field(repr=False)
    initial_params: SimParams = field(repr=False)
    parameters: dict[str, ParameterFit]
    correlation: np.ndarray
    measured: Measured = field(repr=False)
    predicted_initial_m: np.ndarray = field(repr=False)
    predicted_fit_m: np.ndarray = field(repr=False)
    predicted_transient_m: np.ndarray | None = field(repr=False)
    chi2_initial: float
    chi2_surrogate: float
    chi2_linear: float
    chi2_transient: float | None
    dof: int
    evaluations: int
    transient_speeds: int
    wall_time_s: float
    stage_times_s: dict[str, float]
    free: tuple[FreeParam, ...]
    history: tuple[dict[str, Any], ...] = ()
    onset_model_rpm: float | None = None
    workers: int = 1
    chi2_scale: float = math.nan  # the χ² behind s² = max(1, χ²/dof) of the covariance
    problem: Any = field(default=None, repr=False)
    z_opt: np.ndarray | None = field(default=None, repr=False)
    cov_z: np.ndarray | None = field(default=None, repr=False)

    @property
    def values(self) -> dict[str, float]:
        return {k: v.value for k, v in self.parameters.items()}

    def misfit(self) -> dict[str, Any]:
        """χ² before and after (surrogate as fitted, plain linear model, transient)."""
        def red(c: float | None) -> float | None:
            return None if c is None or not math.isfinite(c) else c / max(self.dof, 1)

        return {"chi2_initial": self.chi2_initial, "chi2_fit_surrogate": self.chi2_surrogate,
                "chi2_fit_linear": self.chi2_linear, "chi2_fit_transient": self.chi2_transient,
                "dof": self.dof, "n_points": self.measured.n_points,
                "sigma_scale_s2": max(1.0, self.chi2_scale / max(self.dof, 1)),
                "reduced_chi2_initial": red(self.chi2_initial),
                "reduced_chi2_fit_surrogate": red(self.chi2_surrogate),
                "reduced_chi2_fit_linear": red(self.chi2_linear),
                "reduced_chi2_fit_transient": red(self.chi2_transient)}


# --------------------------------------------------------------------------- identify


def _check_bounds(params: SimParams, free: Sequence[FreeParam],
                  speeds_rpm: np.ndarray) -> None:
    """Every bound must give a bearing that can be simulated at every measured speed."""
    for f in free:
        for which, v in (("LO", f.lo), ("HI", f.hi)):
            try:
                p = _set(params, {f.key: v})
                for s in (speeds_rpm.min(), speeds_rpm.max()):
                    p.check_speed(float(s))
            except ConfigError as exc:
                raise ConfigError(f"--free {f.key}={f.lo:g}:{f.hi:g}: bound {which} = {v:g} makes "
                                  f"the bearing impossible: {exc}") from None


def _transient_phasors(params: SimParams, measured: Measured, ex: _Executor, *, revs: int,
                       keep_revs: int, out_path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Transient sweep at the measured speeds, written as a recording
    (:func:`sim_bridge.bridge.write_recording`) and read back through
    :func:`measured_from_recording`: (phasors (n, k), NaN where unusable; usable mask)."""
    from sim_bridge.bridge import write_recording

    runs = ex.map(_transient_task, [(params, float(s), revs, keep_revs)
                                    for s in measured.speeds_rpm])
    if out_path.exists():
        out_path.unlink()
    write_recording(runs, out_path, settings={"simulation": {
        "purpose": "identify: confirming transient sweep", "params": _jsonable(params)}})
    n, k = measured.phasor_m.shape
    out = np.full((n, k), complex(math.nan, math.nan))
    try:
        tm = measured_from_recording(out_path, probes=measured.roles)
    except ConfigError:
        return out, np.zeros(n, dtype=bool)
    for i, s in enumerate(measured.speeds_rpm):
        j = int(np.argmin(np.abs(tm.speeds_rpm - s)))
        if abs(tm.speeds_rpm[j] - s) <= 1e-3 * s:
            out[i] = tm.phasor_m[j]
    return out, np.all(np.isfinite(out), axis=1)


def _jsonable(params: SimParams) -> dict[str, Any]:
    d = params_to_dict(params)
    return {s: ({k: (str(v) if isinstance(v, float) and not math.isfinite(v) else v)
                 for k, v in sec.items()} if isinstance(sec, dict) else sec)
            for s, sec in d.items()}


def _chi2(pred: np.ndarray, meas: Measured, mask: np.ndarray | None = None) -> float:
    d = np.abs(pred - meas.phasor_m) ** 2 / meas.sigma_m**2
    if mask is not None:
        d = d[mask]
    return float(np.sum(d))


def _covariance(jac: np.ndarray, chi2: float, dof: int) -> tuple[np.ndarray, np.ndarray]:
    """(cov_z, determined mask) from the Jacobian of the normalised residuals (scaled z)."""
    npar = jac.shape[1]
    col = np.linalg.norm(jac, axis=0)
    det = col >= NOT_DETERMINED
    cov = np.full((npar, npar), math.nan)
    if det.any():
        _, s, vt = np.linalg.svd(jac[:, det], full_matrices=False)
        keep = s > s[0] * 1e-12
        inv = (vt[keep].T / s[keep] ** 2) @ vt[keep]
        cov[np.ix_(det, det)] = inv * max(1.0, chi2 / max(dof, 1))
    return cov, det


def identify(recording: str | Path | Measured, params: SimParams, *,
             free: Sequence[FreeParam | str], speed_range_rpm: tuple[float, float] | None = None,
             probes: Sequence[str] | None = None, targets: Sequence[str] = ("1x",),
             workers: int | None = 1, scheduler: str | None = None, n_starts: int = 8,
             n_local: int = 1, corrections: int = 3, correction_tol: float = 0.5,
             transient: bool = True,
             transient_revs: int = 40, transient_keep_revs: int = 10, seed: int = 12,
             xtol: float = 1e-6, include_whirl: bool = False,
             sigma_floor_m: float = SIGMA_FLOOR_M, work_dir: str | Path | None = None,
             progress: Any = None, connect_timeout_s: float = 10.0,
             onset_speeds_n: int = 7) -> Identification:
    """Fit the free parameters of ``params`` to a measured coast-down.

    Parameters
    ----------
    recording : path or Measured
        The measured recording (HDF5), or its 1X points (:func:`measured_from_recording`).
    params : SimParams
        The rig description; its values of the free keys give the initial prediction.
    free : sequence of FreeParam or "KEY=LO:HI"
        Free config keys (TOML units, e.g. ``bearing.clearance_um``) and bounds.
    speed_range_rpm : (lo, hi), optional
        Only windows in this speed range.
    probes : sequence of str, optional
        Probe roles (default: every probe of the recording).
    targets : {"1x", "subsync"}
        Misfit terms: the complex 1X misfit (always) and the onset of
        sub-synchronous whirl.
    workers, scheduler
        Local worker processes (default 1: this process) or a Dask scheduler
        address; the result does not depend on them.
    n_starts, n_local, seed
        Sobol' start set size (rounded up to a power of two), how many of its best
        points are refined by least squares, and the Sobol' seed.
    corrections, correction_tol : int, float
        At most this many transient-corrected refits (0: the linear surrogate only,
        then one confirming sweep); each costs one transient sweep. They stop once
        a refit moves every parameter by less than ``correction_tol`` of its σ (the
        last sweep is always at the reported values).
    transient : bool
        Run the transient sweeps at all (False: surrogate only).
    transient_revs, transient_keep_revs
        Revolutions simulated and kept per speed in the transient sweeps, each from
        static equilibrium. Away from the whirl band (10–30 krpm) the rig's 1X is
        within 1 nm of its settled value after 15–30 revolutions; next to it (34 and
        100–128 krpm) 30 revolutions still leave 10–35 nm and 40 revolutions 6–18 nm
        (``benchmarks/bench_identify.py --convergence``). A synthetic recording made
        with the same revolutions is matched exactly; a measured (settled) coast-down
        needs enough revolutions for that residue to fall below its noise.
    xtol
        Least-squares step tolerance in the scaled parameters (fraction of the range).
    include_whirl
        Keep windows with sub-synchronous whirl in the 1X misfit.
    sigma_floor_m
        Lower bound of a point's standard error.
    work_dir
        Where the transient sweeps' recordings are kept (default: a temporary
        folder, removed afterwards).
    progress
        Called with a line of text at each stage.
    onset_speeds_n
        Speeds (0.5–1.5 × the measured onset) of the linear onset of the ``subsync``
        target; each costs an eigen analysis (seconds) per model evaluation.

    Raises
    ------
    ConfigError
        Unknown free key, empty/inverted bounds, a bound that makes the bearing
        impossible, an unknown target, or no usable 1X point (names them).
    ConnectionError
        ``scheduler`` cannot be reached.
    """
    import tempfile

    from scipy.stats import qmc

    t_start = time.perf_counter()
    stages: dict[str, float] = {}
    say = progress or (lambda msg: None)
    free_t = tuple(parse_free(f) if isinstance(f, str) else _check_free(f) for f in free)
    if not free_t:
        raise ConfigError("--free: give at least one free parameter KEY=LO:HI")
    keys = [f.key for f in free_t]
    dup = sorted({k for k in keys if keys.count(k) > 1})
    if dup:
        raise ConfigError(f"--free {dup[0]}: given more than once")
    bad_t = [t for t in targets if t not in TARGETS]
    if bad_t or "1x" not in targets:
        raise ConfigError(f"--targets {','.join(targets)}: allowed 1x or 1x,subsync (the 1X "
                          "misfit is always part of the objective)")
    if corrections < 0 or n_starts < 1 or n_local < 1:
        raise ConfigError("corrections must be >= 0, n_starts and n_local >= 1")
    # the pool starts first: its workers get ready while this process reads the recording
    ex = _Executor(workers, scheduler, connect_timeout_s, warm=params)
    try:
        t0 = time.perf_counter()
        meas = recording if isinstance(recording, Measured) else measured_from_recording(
            recording, probes=probes, speed_range_rpm=speed_range_rpm,
            include_whirl=include_whirl, sigma_floor_m=sigma_floor_m)
        stages["measured"] = time.perf_counter() - t0
        _check_bounds(params, free_t, meas.speeds_rpm)
        for s in meas.speeds_rpm:
            params.check_speed(float(s))
    except BaseException:
        ex.close()
        raise
    use_onset = "subsync" in targets and math.isfinite(meas.onset_rpm)
    onset_speeds = np.zeros(0)
    if use_onset:
        onset_speeds = np.linspace(max(meas.speeds_rpm.min(), 0.5 * meas.onset_rpm),
                                   min(meas.speeds_rpm.max(), 1.5 * meas.onset_rpm),
                                   onset_speeds_n)
    problem = _Problem(params, free_t, meas.speeds_rpm, meas.roles, meas.phasor_m, meas.sigma_m,
                       tuple(targets), meas.onset_rpm, meas.onset_sigma_rpm, onset_speeds)
    initial_vals = {f.key: _get(params, f.key) for f in free_t}
    dof = 2 * meas.phasor_m.size + (1 if use_onset else 0) - len(free_t)
    evaluations = 0
    history: list[dict[str, Any]] = []
    if "subsync" in targets and not use_onset:
        history.append({"stage": "note", "text": "targets subsync: no window in the range shows "
                        "sub-synchronous whirl, so the onset term is left out"})
        say(history[-1]["text"])
    chi2_tr: float | None = None
    pred_tr: np.ndarray | None = None
    n_transient = 0
    with ex:
        ev = _Evaluator(problem, ex)
        # the initial prediction: configured values (they may lie outside the bounds)
        t0 = time.perf_counter()
        z_init = np.array([(initial_vals[f.key] - f.lo) / f.span for f in free_t])
        pred_init = ev.predicted(z_init)
        chi2_init = _chi2(pred_init, meas)
        # global: Sobol' start set with the imbalance at its best, the best refined
        m = max(0, math.ceil(math.log2(n_starts)))
        starts = qmc.Sobol(len(free_t), scramble=True, seed=seed).random_base2(m)
        say(f"start set: {starts.shape[0]} Sobol' points")
        units = ev.units(list(starts))
        screened = [ev.best_imbalance(z, u) for z, u in zip(starts, units, strict=True)]
        costs = [ev.chi2(z) for z in screened]
        order = sorted(range(len(screened)), key=lambda i: (costs[i], i))
        stages["start_set"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        say(f"least squares from the best {min(n_local, len(order))} start(s)")
        fits = [ev.fit(screened[i], xtol) for i in order[:n_local]]
        best = min(fits, key=lambda f: f.chi2)  # min keeps the first of equal ones
        stages["local_fit"] = time.perf_counter() - t0
        history.append({"stage": "linear surrogate", "values": problem.values(best.z),
                        "chi2_surrogate": best.chi2})
        tmp = None
        if transient:
            if work_dir is None:
                tmp = tempfile.TemporaryDirectory(prefix="identify_")
                wdir = Path(tmp.name)
            else:
                wdir = Path(work_dir)
                wdir.mkdir(parents=True, exist_ok=True)
            try:
                sweeps: list[tuple[np.ndarray, np.ndarray]] = []  # (z, ratio) per sweep
                converged = False
                for it in range(corrections + 1):
                    t0 = time.perf_counter()
                    p_opt = _set(params, problem.values(best.z))
                    say(f"transient sweep {it + 1} (at most {corrections + 1}) at "
                        f"{meas.n_points} speeds")
                    pred_tr, ok = _transient_phasors(
                        p_opt, meas, ex, revs=transient_revs, keep_revs=transient_keep_revs,
                        out_path=wdir / f"transient_{it + 1}.h5")
                    n_transient += meas.n_points
                    chi2_tr = _chi2(pred_tr, meas, ok) if ok.any() else None
                    history[-1].update(chi2_transient=chi2_tr, transient_points=int(ok.sum()))
                    stages[f"transient_{it + 1}"] = time.perf_counter() - t0
                    if it == corrections or converged:
                        break
                    t0 = time.perf_counter()
                    z_prev = best.z.copy()
                    vals = problem.values(best.z)
                    lin = ev.unit(best.z).phasor * problem.imbalance(vals)
                    ratio = np.ones_like(lin)
                    good = ok[:, None] & np.isfinite(lin) & (np.abs(lin) > 0)
                    ratio[good] = pred_tr[good] / lin[good]
                    sweeps.append((best.z.copy(), ratio))
                    if len(sweeps) == 1:
                        corr = _Correction(ratio, np.zeros_like(ratio), np.zeros(best.z.size),
                                           best.z.copy())
                    else:
                        (za, ra), (zb, rb) = sweeps[-2], sweeps[-1]
                        dz = zb - za
                        nrm = float(dz @ dz)
                        corr = _Correction(rb, rb - ra if nrm > 0 else np.zeros_like(rb),
                                           dz / nrm if nrm > 0 else np.zeros_like(dz), zb.copy())
                    problem = dataclasses.replace(problem, correction=corr)
                    ev2 = _Evaluator(problem, ex)
                    ev2.cache = ev.cache  # same unit responses; only the correction changed
                    ev2.evaluations = ev.evaluations
                    ev = ev2
                    best = ev.fit(best.z, xtol)
                    # converged when the refit moved every parameter by < correction_tol σ
                    cov_it, _ = _covariance(best.jac, max(best.chi2, chi2_tr or 0.0), dof)
                    sz = np.sqrt(np.clip(np.diag(cov_it), 0.0, None))
                    step = np.abs(best.z - z_prev) / np.where(np.isfinite(sz) & (sz > 0), sz,
                                                              np.inf)
                    converged = bool(np.all(step < correction_tol))
                    history.append({"stage": f"transient-corrected {it + 1}",
                                    "values": problem.values(best.z), "chi2_surrogate": best.chi2,
                                    "step_sigma": float(np.max(step))})
                    stages[f"corrected_fit_{it + 1}"] = time.perf_counter() - t0
            finally:
                if tmp is not None:
                    tmp.cleanup()
        # uncertainty and identifiability at the final optimum
        z_opt = best.z
        jac = best.jac
        pred_fit = ev.predicted(z_opt)
        lin_fit = ev.unit(z_opt).phasor * problem.imbalance(problem.values(z_opt))
        onset_model = None
        if use_onset:
            o = ev.unit(z_opt).onset_rpm
            onset_model = float(o) if math.isfinite(o) else None
        evaluations = ev.evaluations
        n_workers = ex.n_workers
    # the misfit scale: the surrogate's at the optimum, or the confirming transient's
    # when larger (a model error the surrogate does not see)
    chi2_scale = max(best.chi2, chi2_tr if chi2_tr is not None else 0.0)
    cov, det = _covariance(jac, chi2_scale, dof)
    sig_z = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr_m = cov / np.outer(sig_z, sig_z)
    vals = problem.values(z_opt)
    col = np.linalg.norm(jac, axis=0)
    pfits: dict[str, ParameterFit] = {}
    for i, f in enumerate(free_t):
        sens, eff = float(col[i] / f.span), float(col[i])
        if not det[i]:
            v = initial_vals[f.key]
            pfits[f.key] = ParameterFit(
                f.key, v, None, f.lo, f.hi, v, sens, eff, False, True,
                f"not determined by the data: over its whole range {f.lo:g}..{f.hi:g} it "
                f"changes the normalised residuals by {eff:.3g} (< {NOT_DETERMINED:g}, the "
                f"measurement noise; sensitivity {sens:.3g} per unit); kept at its configured "
                "value")
            continue
        s = float(sig_z[i] * f.span)
        reasons = []
        if s > POOR_SIGMA_FRACTION * f.span:
            reasons.append(f"1 sigma = {s:.3g} is {100 * s / f.span:.0f} % of its range")
        for j, g in enumerate(free_t):
            if j != i and det[j] and abs(corr_m[i, j]) > POOR_CORRELATION:
                reasons.append(f"correlated with {g.key} (rho = {corr_m[i, j]:+.3f})")
        at_b = bool(z_opt[i] <= 1e-6 or z_opt[i] >= 1.0 - 1e-6)
        if at_b:
            reasons.append("at a bound: the best value may lie outside the range")
        pfits[f.key] = ParameterFit(f.key, vals[f.key], s, f.lo, f.hi, initial_vals[f.key],
                                    sens, eff, True, bool(reasons), "; ".join(reasons), at_b)
    params_fit = _set(params, {k: p.value for k, p in pfits.items()})
    return Identification(
        params=params_fit, initial_params=params, parameters=pfits, correlation=corr_m,
        measured=meas, predicted_initial_m=pred_init, predicted_fit_m=pred_fit,
        predicted_transient_m=pred_tr, chi2_initial=chi2_init, chi2_surrogate=best.chi2,
        chi2_linear=_chi2(lin_fit, meas), chi2_transient=chi2_tr, dof=dof,
        evaluations=evaluations, transient_speeds=n_transient,
        wall_time_s=time.perf_counter() - t_start, stage_times_s=stages, free=free_t,
        history=tuple(history), onset_model_rpm=onset_model, workers=n_workers,
        chi2_scale=chi2_scale,
        problem=problem, z_opt=z_opt, cov_z=cov)


# --------------------------------------------------------------------------- synthetic data

PROBE_NOISE_M = 0.15e-6
"""White probe noise of a real probe chain, rms per sample at 100 kHz (the simulated
rig's default, :mod:`hardware_mock`): the noise the synthetic studies add."""


def add_probe_noise(path: str | Path, rms_m: float = PROBE_NOISE_M, *, seed: int = 0) -> None:
    """Add independent white Gaussian noise of ``rms_m`` to every probe of a simulated
    recording in place (probes stored in metres, as :mod:`sim_bridge.bridge` writes them)."""
    import h5py

    rng = np.random.default_rng(seed)
    with h5py.File(path, "r+") as f:
        for name in json_order(f):
            ds = f["channels"][name]
            if ds.attrs.get("units") != "m":
                continue
            x = ds[...].astype(np.float64)
            ds[...] = (x + rng.normal(0.0, rms_m, x.size)).astype(np.float32)


def json_order(f: Any) -> list[str]:
    """Channel names of an open recording file, in stored order."""
    import json

    return list(json.loads(f["channels"].attrs["order"]))
