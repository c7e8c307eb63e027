"""Least-squares fit over the linear range, the automatic range rule, and acceptance.

The rules are written out with their reasons in ``docs/calibration.md``; in
short:

Linear range
    Given by the user as a gap interval or as points to drop at either end, or
    found automatically (:func:`auto_range`): take the straight run of
    ``max(4, n // 3)`` points whose slope is the median of all such runs, and
    grow it one point at a time while the next point beyond either end lies
    within a tolerance of the line fitted to the range so far.  The tolerance
    is one micrometer division (5 µm) of gap expressed in volts
    (``0.005 mm × |slope|``, ≈ 55 mV at 11 V/mm) or four times the point
    noise, whichever is larger.  The near-contact points (below the line)
    and the saturated points (flattening toward the supply) leave the line by
    more than that and stay out; the micrometer cannot set the gap more
    finely than a division, so smaller departures cannot be told from
    reading error.

Acceptance (:class:`Criteria`)
    At least 5 points and 0.5 mm of gap in the range, R² ≥ 0.9998, and two
    linearity tolerances shaped like the transducer standards' (deviation
    from the best-fit straight line, and incremental scale factor):

    * worst residual ≤ ``max(floor, 1.25 % of the range's span)`` of gap,
      where ``floor = 2 vernier divisions + 3 σ_V / gain`` (10 µm at
      multimeter precision; ``σ_V`` is the reading's own voltage
      uncertainty: display resolution / √12, or the DAQ block's std / √n);
    * the incremental gain of a quadratic fit stays within ±5 % of the
      line's gain over the range (an end-to-end change of at most 10 %), or
      the change is within 3 standard errors of zero.

Sign
    Voltages are fitted as given: a raw proximitor (negative output) gives a
    negative ``slope_v_per_mm``.  The probe *gain* used by the acquisition is
    ``gain_v_per_mm = |slope_v_per_mm|``; "below the line" means smaller in
    magnitude.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from calibration.points import CalibrationInputError, CalPoint, Method

__all__ = [
    "VERNIER_MM",
    "CalibrationResult",
    "Check",
    "Comparison",
    "Criteria",
    "Decision",
    "LineFit",
    "RangeChoice",
    "auto_range",
    "calibrate",
    "compare_gain",
    "decide",
    "fit_line",
    "range_from_drop",
    "range_from_gaps",
    "suspect_points",
]

VERNIER_MM = 0.005
"""Resolution of the stage's micrometer vernier (one division, mm)."""

MIN_LINE_POINTS = 3
"""Fewer points than this cannot define a line with a residual: refused as bad input."""

GAIN_CHANGE_WARN_PCT = 3.0
"""A gain that moved more than this from the previous accepted calibration is flagged."""


@dataclass(frozen=True)
class LineFit:
    """Least-squares line ``volts = slope · gap + intercept``.

    Attributes
    ----------
    slope_v_per_mm, intercept_v
        The line (V/mm, V), signed as the voltages were given.
    r2
        Coefficient of determination over the fitted points.
    residuals_v
        ``volts - line`` at each fitted point (V).
    n
        Number of fitted points.
    """

    slope_v_per_mm: float
    intercept_v: float
    r2: float
    residuals_v: tuple[float, ...]
    n: int

    @property
    def gain_v_per_mm(self) -> float:
        """Probe sensitivity, ``|slope|`` (V/mm)."""
        return abs(self.slope_v_per_mm)

    @property
    def rms_residual_v(self) -> float:
        """RMS of the residuals (V)."""
        return float(np.sqrt(np.mean(np.square(self.residuals_v))))

    @property
    def worst_residual_v(self) -> float:
        """Largest residual magnitude (V)."""
        return float(np.max(np.abs(self.residuals_v)))

    def predict(self, gap_mm: np.ndarray | float) -> np.ndarray:
        """Line value at ``gap_mm`` (V)."""
        return self.slope_v_per_mm * np.asarray(gap_mm, dtype=np.float64) + self.intercept_v


def fit_line(gap_mm: Sequence[float] | np.ndarray, volts: Sequence[float] | np.ndarray) -> LineFit:
    """Least-squares line through ``(gap_mm, volts)``.

    Examples
    --------
    >>> f = fit_line([0.1, 0.2, 0.3], [1.2, 2.3, 3.4])
    >>> round(f.slope_v_per_mm, 6), round(f.intercept_v, 6), round(f.r2, 6)
    (11.0, 0.1, 1.0)
    """
    g = np.asarray(gap_mm, dtype=np.float64)
    v = np.asarray(volts, dtype=np.float64)
    if g.shape != v.shape or g.ndim != 1:
        raise ValueError(f"gap_mm and volts must be 1-D of equal length, got {g.shape} and {v.shape}")
    if g.size < 2:
        raise CalibrationInputError(f"a line needs at least 2 points, got {g.size}")
    gm, vm = g.mean(), v.mean()
    sxx = float(np.sum((g - gm) ** 2))
    if sxx == 0:
        raise CalibrationInputError("all gaps are equal; a line cannot be fitted")
    slope = float(np.sum((g - gm) * (v - vm)) / sxx)
    intercept = float(vm - slope * gm)
    res = v - (slope * g + intercept)
    sst = float(np.sum((v - vm) ** 2))
    r2 = 1.0 - float(np.sum(res**2)) / sst if sst > 0 else 0.0
    return LineFit(slope, intercept, r2, tuple(float(r) for r in res), int(g.size))


RangeMode = Literal["auto", "gap", "drop"]


@dataclass(frozen=True)
class RangeChoice:
    """Which points (positions ``first..last`` inclusive, 0-based) form the linear range.

    Attributes
    ----------
    mode
        ``"auto"``, ``"gap"`` (interval given) or ``"drop"`` (points dropped at the ends).
    first, last
        Positions of the first and last point in the range.
    gap_min_mm, gap_max_mm
        Gaps of those points.
    rule
        The rule in words, with its numbers (kept in the record).
    tolerance_v, noise_v
        For ``"auto"``: the tolerance used and the noise estimate (NaN otherwise).
    """

    mode: RangeMode
    first: int
    last: int
    gap_min_mm: float
    gap_max_mm: float
    rule: str
    tolerance_v: float = math.nan
    noise_v: float = math.nan

    @property
    def n_points(self) -> int:
        """Points in the range."""
        return self.last - self.first + 1

    @property
    def span_mm(self) -> float:
        """Gap span of the range (mm)."""
        return self.gap_max_mm - self.gap_min_mm

    def contains(self, position: int) -> bool:
        """True if the point at ``position`` is in the range."""
        return self.first <= position <= self.last


def _arrays(points: Sequence[CalPoint]) -> tuple[np.ndarray, np.ndarray]:
    if len(points) < MIN_LINE_POINTS:
        raise CalibrationInputError(
            f"{len(points)} calibration point(s): at least {MIN_LINE_POINTS} are needed for a line"
        )
    g = np.array([p.gap_mm for p in points], dtype=np.float64)
    v = np.array([p.volts for p in points], dtype=np.float64)
    if np.any(np.diff(g) <= 0):
        i = int(np.argmax(np.diff(g) <= 0)) + 1
        raise CalibrationInputError(
            f"{points[i].label}: gap {g[i]:g} mm does not increase from {points[i - 1].label} "
            f"({g[i - 1]:g} mm); points must be in order of increasing gap"
        )
    return g, v


def _too_few(points: Sequence[CalPoint], first: int, last: int, what: str) -> CalibrationInputError:
    n = max(last - first + 1, 0)
    which = (
        f" ({points[first].label} to {points[last].label})" if n >= 2
        else f" ({points[first].label})" if n == 1 else ""
    )
    return CalibrationInputError(
        f"linear range {what} holds {n} point(s){which}; at least {MIN_LINE_POINTS} are "
        "needed to fit a line"
    )


def range_from_gaps(points: Sequence[CalPoint], gap_min_mm: float, gap_max_mm: float) -> RangeChoice:
    """The points whose gap lies in ``[gap_min_mm, gap_max_mm]`` (1 nm slack for rounding)."""
    g, _ = _arrays(points)
    if not (math.isfinite(gap_min_mm) and math.isfinite(gap_max_mm)) or gap_min_mm >= gap_max_mm:
        raise CalibrationInputError(
            f"linear range {gap_min_mm}–{gap_max_mm} mm: need finite MIN < MAX"
        )
    inside = np.flatnonzero((g >= gap_min_mm - 1e-6) & (g <= gap_max_mm + 1e-6))
    what = f"{gap_min_mm:g}–{gap_max_mm:g} mm"
    if inside.size < MIN_LINE_POINTS:
        if inside.size == 0:
            raise CalibrationInputError(
                f"linear range {what} holds 0 points (measured gaps {g[0]:.4f}–{g[-1]:.4f} mm); "
                f"at least {MIN_LINE_POINTS} are needed to fit a line"
            )
        raise _too_few(points, int(inside[0]), int(inside[-1]), what)
    first, last = int(inside[0]), int(inside[-1])
    return RangeChoice("gap", first, last, float(g[first]), float(g[last]),
                       f"gap interval {what} given by the user")


def range_from_drop(points: Sequence[CalPoint], drop_first: int, drop_last: int) -> RangeChoice:
    """All points but the first ``drop_first`` and the last ``drop_last``."""
    g, _ = _arrays(points)
    if drop_first < 0 or drop_last < 0:
        raise CalibrationInputError(
            f"--drop-first/--drop-last must be >= 0, got {drop_first} and {drop_last}"
        )
    first, last = drop_first, len(points) - 1 - drop_last
    what = f"after dropping the first {drop_first} and last {drop_last} of {len(points)} points"
    if last - first + 1 < MIN_LINE_POINTS:
        if last < first:
            raise CalibrationInputError(
                f"linear range {what} holds 0 points; at least {MIN_LINE_POINTS} are needed"
            )
        raise _too_few(points, first, last, what)
    return RangeChoice("drop", first, last, float(g[first]), float(g[last]),
                       f"dropped the first {drop_first} and last {drop_last} points (user)")


def auto_range(
    points: Sequence[CalPoint],
    *,
    resolution_mm: float = VERNIER_MM,
    noise_factor: float = 4.0,
) -> RangeChoice:
    """Find the linear range: grow a straight core while the next point stays on its line.

    2. **Cores**: every run of ``m = max(4, n // 3)`` consecutive points
       whose slope is at least half the steepest such run (so a flat
       saturated plateau is never a core).  The noise σ is the median rms
       residual of the cores (× sqrt(m / (m − 2)) for the fitted line).
    3. **Reference core**: the core of median slope.  Near-contact cores are
       steeper than the line (the droop fades), saturating ones flatter, so
       the median is a core of the linear part as long as most cores are.
    4. **Grow** it: predict the next point beyond each end from the
       range's least-squares line; a point joins when its departure from the
       prediction is within ``max(resolution_mm · |slope|,
       noise_factor · σ · sqrt(1 + h))`` (``h`` the leverage of the
       extrapolation).  The end whose candidate departs least is tried first;
       growth stops when neither candidate joins.

    Because each candidate is judged against a line it did not pull, the
    near-contact points (below the line) and the saturation knee are left out
    as soon as they depart by more than one micrometer division (or the noise).

    Parameters
    ----------
    points
        Calibration points in order of increasing gap (at least 3).
    resolution_mm
        Gap resolution of the stage (one vernier division, 5 µm).
    noise_factor
        Multiple of the noise estimate below which a departure is noise.

    Returns
    -------
    RangeChoice
        With ``mode="auto"``, the tolerance (at the final slope) and the noise.

    Examples
    --------
    >>> from calibration.points import points_from_gaps
    >>> g = [0.0127 + 0.1 * k for k in range(12)]
    >>> v = [11 * x for x in g]
    >>> v[0] -= 0.4; v[-1] -= 0.5                 # contact droop, saturation
    >>> r = auto_range(points_from_gaps(g, v))
    >>> r.first, r.last
    (1, 10)
    """
    g, v = _arrays(points)
    n = g.size

    def line(i: int, j: int) -> tuple[float, float, float, float]:
        gw, vw = g[i : j + 1], v[i : j + 1]
        gm, vm = float(gw.mean()), float(vw.mean())
        sxx = float(np.dot(gw - gm, gw - gm))
        slope = float(np.dot(gw - gm, vw - vm) / sxx)
        rms = float(np.sqrt(np.mean((vw - vm - slope * (gw - gm)) ** 2)))
        return slope, gm, vm, rms

    core_len = min(n, max(4, n // 3))
    cores = [(i, *line(i, i + core_len - 1)) for i in range(n - core_len + 1)]
    steepest = max(abs(c[1]) for c in cores)
    candidates = [c for c in cores if abs(c[1]) >= 0.5 * steepest and c[1] != 0]
    if not candidates:
        raise CalibrationInputError(
            f"the voltage does not change with the gap ({points[0].label} to "
            f"{points[-1].label} all read {v[0]:+.3f} V): is the probe connected?"
        )
    dof = math.sqrt(core_len / (core_len - 2)) if core_len > 2 else 1.0
    noise = float(np.median([c[4] for c in candidates])) * dof

    def departure(i: int, j: int, k: int) -> tuple[float, float]:
        slope, gm, vm, _ = line(i, j)
        gw = g[i : j + 1]
        m = j - i + 1
        lever = 1.0 / m + (g[k] - gm) ** 2 / float(np.dot(gw - gm, gw - gm))
        tol = max(resolution_mm * abs(slope), noise_factor * noise * math.sqrt(1.0 + lever))
        return abs(v[k] - (vm + slope * (g[k] - gm))), tol

    def grow(first: int, last: int) -> tuple[int, int]:
        while True:
            options = []
            if first > 0:
                dep, tol = departure(first, last, first - 1)
                if dep <= tol:
                    options.append((dep / tol, first - 1, last))
            if last < n - 1:
                dep, tol = departure(first, last, last + 1)
                if dep <= tol:
                    options.append((dep / tol, first, last + 1))
            if not options:
                return first, last
            _, first, last = min(options)

    by_slope = sorted(candidates, key=lambda c: abs(c[1]))
    core = by_slope[(len(by_slope) - 1) // 2]
    first, last = grow(core[0], core[0] + core_len - 1)
    slope, *_ = line(first, last)
    tol = max(resolution_mm * abs(slope), noise_factor * noise)
    rule = (
        f"automatic: grown from the median-slope {core_len}-point core while the next point lies within "
        f"{tol * 1e3:.0f} mV of the range's line (max of {resolution_mm * 1e3:g} µm of gap × "
        f"slope and {noise_factor:g} × noise {noise * 1e3:.1f} mV, widened for extrapolation)"
    )
    return RangeChoice("auto", first, last, float(g[first]), float(g[last]), rule, tol, noise)


@dataclass(frozen=True)
class Criteria:
    """Acceptance thresholds (docs/calibration.md gives the reasons).

    Parameters
    ----------
    min_r2
        Smallest R² accepted; good probes reach ≥ 0.9999.
    residual_span_frac
        Worst residual accepted, as a fraction of the range's gap span
        (1.25 %: 25 µm over a 2 mm range, the order of the ±25 µm
        straight-line deviation transducer standards allow over 2 mm).
    residual_divisions
        Floor of the worst-residual limit in vernier divisions of gap: what the
        stage's own reading error can produce however short the range.
    resolution_mm
        One vernier division of the stage (mm).
    multimeter_resolution_v
        Display resolution of the multimeter (V), for typed voltages; DAQ
        points carry their own block statistics.
    reading_sigma
        Multiple of the per-point voltage uncertainty (as gap) added to the floor.
    min_span_mm
        Shortest linear range accepted (the rig uses 0.1–0.9 mm at ~0.45 mm set gap).
    min_points
        Fewest points in the linear range that can show it is linear.
    max_gain_change_pct
        Largest change of incremental gain from one end of the range to the
        other (quadratic fit), in % of the line's gain, accepted when that
        change is statistically significant: 10 % is a local gain within ±5 %
        of the line's (the incremental-scale-factor tolerance).
    bend_sigma
        Significance (standard errors) needed before a bend rejects.
    """

    min_r2: float = 0.9998
    residual_span_frac: float = 0.0125
    residual_divisions: float = 2.0
    resolution_mm: float = VERNIER_MM
    multimeter_resolution_v: float = 0.001
    reading_sigma: float = 3.0
    min_span_mm: float = 0.5
    min_points: int = 5
    max_gain_change_pct: float = 10.0
    bend_sigma: float = 3.0

    def residual_limit_mm(self, span_mm: float, gain_v_per_mm: float,
                          volt_sigma_v: float) -> tuple[float, str]:
        """Worst-residual limit (mm of gap) for a range, and which term set it.

        ``max(residual_divisions · resolution_mm + reading_sigma · σ_V / gain,
        residual_span_frac · span_mm)``.
        """
        reading_mm = self.reading_sigma * volt_sigma_v / gain_v_per_mm if gain_v_per_mm > 0 else 0.0
        floor = self.residual_divisions * self.resolution_mm + reading_mm
        scaled = self.residual_span_frac * span_mm
        if scaled >= floor:
            return scaled, f"{100 * self.residual_span_frac:g} % of the {span_mm:.3f} mm range"
        return floor, (f"{self.residual_divisions:g} divisions of {self.resolution_mm * 1e3:g} µm"
                       f" + {self.reading_sigma:g} × reading σ {reading_mm * 1e3:.2f} µm")

    def volt_sigma_v(self, points: Sequence[CalPoint]) -> float:
        """Per-point voltage uncertainty (V): median DAQ std/√n, else display resolution/√12."""
        daq = [p.std_v / math.sqrt(p.n_samples) for p in points
               if p.std_v is not None and p.n_samples]
        if daq:
            return float(np.median(daq))
        return self.multimeter_resolution_v / math.sqrt(12.0)


@dataclass(frozen=True)
class Check:
    """One acceptance check: its name, value, limit, pass/fail and a sentence."""

    name: str
    passed: bool
    value: float
    limit: float
    text: str


@dataclass(frozen=True)
class Decision:
    """Accept or reject, with the reason in words and every check."""

    accepted: bool
    reason: str
    checks: tuple[Check, ...]


def _gain_change(g: np.ndarray, v: np.ndarray, slope: float) -> tuple[float, float]:
    """Change of incremental gain across the range (% of |slope|) and its standard error."""
    n = g.size
    if n < 4:
        return 0.0, math.inf
    x = (g - g.mean()) / (g.max() - g.min())
    a_mat = np.column_stack([x**2, x, np.ones_like(x)])
    coef, _, _, _ = np.linalg.lstsq(a_mat, v, rcond=None)
    res = v - a_mat @ coef
    dof = n - 3
    s2 = float(res @ res) / dof if dof > 0 else math.inf
    cov = s2 * np.linalg.inv(a_mat.T @ a_mat)
    width = g.max() - g.min()
    # d v / d g = (2 a x + b) / width; over x in [x_min, x_max] the change is 2 a (x_max-x_min)/width
    span_x = x.max() - x.min()
    change = 2.0 * coef[0] * span_x / width
    se = 2.0 * math.sqrt(max(cov[0, 0], 0.0)) * span_x / width
    scale = slope / 100.0  # signed: a falling gain reads negative whatever the polarity
    return float(change / scale), float(se / abs(scale)) if math.isfinite(se) else math.inf


def suspect_points(points: Sequence[CalPoint], gain_v_per_mm: float, *,
                   resolution_mm: float = VERNIER_MM) -> list[tuple[CalPoint, float]]:
    """Points that stick out from both neighbours like a mistyped entry.

    Each interior point is compared with the chord through its neighbours.
    A spike departs by ``e`` while both neighbours depart the other way (by
    about ``e/2``); curvature (near contact, saturation) moves neighbours the
    same way.  Flagged: both neighbours depart the other way by at least
    ``|e|/4``, and ``|e|`` is above both 4 vernier divisions (20 µm of gap)
    and 6 × the robust scale of all departures.  The first two and last two
    points are not judged (their neighbours lack a chord).

    Returns ``(point, departure_v)`` pairs.
    """
    if len(points) < 4:
        return []
    g = np.array([p.gap_mm for p in points])
    v = np.array([p.volts for p in points])
    w = (g[2:] - g[1:-1]) / (g[2:] - g[:-2])
    e = v[1:-1] - (w * v[:-2] + (1.0 - w) * v[2:])
    scale = 1.4826 * float(np.median(np.abs(e))) / math.sqrt(1.5)
    limit = max(4 * resolution_mm * gain_v_per_mm, 6.0 * scale)
    out = []
    for k in range(1, e.size - 1):  # points 3 … n-2: both neighbours have a chord too
        spike = all(-e[j] * np.sign(e[k]) >= 0.25 * abs(e[k]) for j in (k - 1, k + 1))
        if abs(e[k]) > limit and spike:
            out.append((points[k + 1], float(e[k])))
    return out


def decide(points: Sequence[CalPoint], rng: RangeChoice, fit: LineFit,
           criteria: Criteria = Criteria()) -> Decision:
    """Apply the acceptance :class:`Criteria` to a fitted range."""
    g = np.array([p.gap_mm for p in points[rng.first : rng.last + 1]])
    v = np.array([p.volts for p in points[rng.first : rng.last + 1]])
    gain = fit.gain_v_per_mm
    worst_pos = int(np.argmax(np.abs(fit.residuals_v)))
    worst_pt = points[rng.first + worst_pos]
    worst_mm = fit.worst_residual_v / gain if gain > 0 else math.inf
    used = points[rng.first : rng.last + 1]
    limit_mm, limit_why = criteria.residual_limit_mm(rng.span_mm, gain, criteria.volt_sigma_v(used))
    change, change_se = _gain_change(g, v, fit.slope_v_per_mm)
    bend_significant = math.isfinite(change_se) and abs(change) > criteria.bend_sigma * change_se
    bend_ok = abs(change) <= criteria.max_gain_change_pct or not bend_significant
    checks = (
        Check("points", fit.n >= criteria.min_points, fit.n, criteria.min_points,
              f"{fit.n} points in the linear range"
              + ("" if fit.n >= criteria.min_points else f" (< {criteria.min_points} needed)")),
        Check("span_mm", rng.span_mm >= criteria.min_span_mm - 1e-9, rng.span_mm,
              criteria.min_span_mm,
              f"linear range {rng.gap_min_mm:.3f}–{rng.gap_max_mm:.3f} mm spans "
              f"{rng.span_mm:.3f} mm"
              + ("" if rng.span_mm >= criteria.min_span_mm - 1e-9
                 else f" (< {criteria.min_span_mm:g} mm needed)")),
        Check("r2", fit.r2 >= criteria.min_r2, fit.r2, criteria.min_r2,
              f"R² {fit.r2:.5f} {'≥' if fit.r2 >= criteria.min_r2 else '<'} {criteria.min_r2:g}"),
        Check("worst_residual_mm", worst_mm <= limit_mm, worst_mm, limit_mm,
              f"worst residual {fit.worst_residual_v * 1e3:.0f} mV = {worst_mm * 1e3:.1f} µm of gap "
              f"at {worst_pt.label} "
              f"{'≤' if worst_mm <= limit_mm else '>'} {limit_mm * 1e3:.1f} µm ({limit_why})"),
        Check("gain_change_pct", bend_ok, change, criteria.max_gain_change_pct,
              f"gain changes {change:+.1f} % ± {change_se:.1f} % across the range"
              + ("" if bend_ok else
                 f" (> {criteria.max_gain_change_pct:g} %, local gain beyond "
                 f"±{criteria.max_gain_change_pct / 2:g} %: the probe bends)")),
    )
    failed = [c for c in checks if not c.passed]
    if failed:
        reason = "rejected: " + "; ".join(c.text for c in failed)
    else:
        reason = "accepted: " + "; ".join(c.text for c in checks)
    for p, dep in suspect_points(points, gain):
        reason += (f"; note: {p.label} departs from its neighbours by {dep:+.3f} V "
                   f"({abs(dep) / gain * 1e3:.0f} µm of gap): mistyped or misread?")
    return Decision(not failed, reason, checks)


@dataclass(frozen=True)
class Comparison:
    """Change of gain from the probe's previous accepted calibration."""

    previous_id: str
    previous_date: str
    previous_gain_v_per_mm: float
    change_pct: float
    warning: bool
    text: str


def compare_gain(gain_v_per_mm: float, previous_gain_v_per_mm: float, *, previous_id: str,
                 previous_date: str = "", warn_pct: float = GAIN_CHANGE_WARN_PCT) -> Comparison:
    """Percent change of gain from a previous calibration.

    Examples
    --------
    >>> compare_gain(11.0, 10.0, previous_id="FH-1").change_pct
    10.0
    """
    change = 100.0 * (gain_v_per_mm - previous_gain_v_per_mm) / previous_gain_v_per_mm
    warning = abs(change) > warn_pct
    text = (
        f"gain {gain_v_per_mm:.3f} V/mm vs {previous_gain_v_per_mm:.3f} V/mm in {previous_id}"
        f"{' (' + previous_date[:10] + ')' if previous_date else ''}: {change:+.2f} %"
        + (f" — more than ±{warn_pct:g} %, check the probe and its cable" if warning else "")
    )
    return Comparison(previous_id, previous_date, previous_gain_v_per_mm, change, warning, text)


@dataclass(frozen=True)
class CalibrationResult:
    """Points, range, fit and decision of one calibration (no identity; see records)."""

    points: tuple[CalPoint, ...]
    method: Method
    range: RangeChoice
    fit: LineFit
    decision: Decision
    residuals_all_v: tuple[float, ...] = field(default=())
    comparison: Comparison | None = None

    @property
    def used_points(self) -> tuple[CalPoint, ...]:
        """The points of the linear range."""
        return self.points[self.range.first : self.range.last + 1]


def calibrate(
    points: Sequence[CalPoint],
    *,
    method: Method = "multimeter",
    range_mm: tuple[float, float] | None = None,
    drop: tuple[int, int] | None = None,
    criteria: Criteria = Criteria(),
    previous: tuple[str, str, float] | None = None,
) -> CalibrationResult:
    """Choose the range (given or automatic), fit it, and decide.

    Parameters
    ----------
    points
        Points in order of increasing gap.
    method
        How the voltages were read (kept in the result).
    range_mm
        ``(min, max)`` gap interval of the linear range, or ``None``.
    drop
        ``(first, last)`` numbers of points to drop, or ``None``.  With neither,
        the range is found by :func:`auto_range`.
    criteria
        Acceptance thresholds.
    previous
        ``(record_id, date, gain_v_per_mm)`` of the probe's previous accepted
        calibration, for the comparison.
    """
    if range_mm is not None and drop is not None:
        raise CalibrationInputError("give the linear range as a gap interval or as points to "
                                    "drop, not both")
    points = tuple(points)
    if range_mm is not None:
        rng = range_from_gaps(points, *range_mm)
    elif drop is not None:
        rng = range_from_drop(points, *drop)
    else:
        rng = auto_range(points)
    used = points[rng.first : rng.last + 1]
    fit = fit_line([p.gap_mm for p in used], [p.volts for p in used])
    decision = decide(points, rng, fit, criteria)
    residuals_all = tuple(float(p.volts - fit.predict(p.gap_mm)) for p in points)
    comparison = None
    if previous is not None:
        comparison = compare_gain(fit.gain_v_per_mm, previous[2], previous_id=previous[0],
                                  previous_date=previous[1])
    return CalibrationResult(points, method, rng, fit, decision, residuals_all, comparison)
