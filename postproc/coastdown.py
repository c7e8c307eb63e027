"""Coast-down time constant: fit ``N(t) = N0 · exp(−(t − t0)/τ)`` (docs/postproc-process.md, "Methods").

Method
------
Unweighted non-linear least squares on the speed itself
(Levenberg–Marquardt on the two parameters, :func:`_levenberg_marquardt`;
the same minimum and covariance as :func:`scipy.optimize.curve_fit`, which
the tests check, without importing scipy.optimize into every command),
started from a straight-line fit of ``ln N`` vs t.  ``t0`` is the first time
of the fitted range, so ``N0`` is the fitted speed there and N0 and τ are
nearly uncorrelated.

Uncertainty
-----------
``tau_std_s`` is the 1-σ standard error of τ from the fit covariance,
scaled by the residual variance (``curve_fit``'s ``absolute_sigma=False``): it assumes
independent residuals.  Real coast-downs depart from a pure exponential
smoothly (drag is not purely viscous), so their residuals are correlated and
this figure is a lower bound on the true uncertainty; ``rms_residual_hz``
and the plot show how well the model fits.

Fitted range
------------
Unless given explicitly (``t_range_s``), the range starts at the first point
after the speed peak where the speed has fallen below ``start_fraction`` of
the peak (so a dwell at top speed with the drive air still on is excluded)
and ends at the last point above ``min_speed_hz`` (default 10 krpm, above the
6–10 krpm touch-down where rubbing changes the drag).  NaN speeds are dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CoastdownFit:
    """Result of :func:`fit_coastdown`.

    Attributes
    ----------
    n0_hz
        Fitted speed at ``t0_s``.
    tau_s, tau_std_s
        Time constant and its 1-σ standard error (see the module notes).
    t0_s, t_end_s
        The fitted time range (recording time).
    n_points
        Points used.
    rms_residual_hz
        RMS of the fit residuals.
    ok, message
        False with the reason when no fit could be made (then NaNs).
    """

    n0_hz: float
    tau_s: float
    tau_std_s: float
    t0_s: float
    t_end_s: float
    n_points: int
    rms_residual_hz: float
    ok: bool = True
    message: str = ""

    def speed_hz(self, t_s: np.ndarray) -> np.ndarray:
        """Fitted speed at times ``t_s``."""
        return self.n0_hz * np.exp(-(np.asarray(t_s, dtype=np.float64) - self.t0_s) / self.tau_s)


def no_fit(msg: str) -> CoastdownFit:
    """A :class:`CoastdownFit` that says why there is none (``ok=False``, NaNs)."""
    nan = float("nan")
    return CoastdownFit(nan, nan, nan, nan, nan, 0, nan, ok=False, message=msg)


def fit_range(
    t_s: np.ndarray, speed_hz: np.ndarray, *, start_fraction: float = 0.98,
    min_speed_hz: float = 10_000.0 / 60.0,
) -> tuple[float, float]:
    """Automatic fitted range (see the module notes); NaNs if there is none."""
    t = np.asarray(t_s, dtype=np.float64)
    s = np.asarray(speed_hz, dtype=np.float64)
    ok = np.isfinite(t) & np.isfinite(s)
    t, s = t[ok], s[ok]
    if t.size < 3:
        return float("nan"), float("nan")
    order = np.argsort(t)
    t, s = t[order], s[order]
    ipk = int(np.argmax(s))
    after = np.flatnonzero((np.arange(s.size) > ipk) & (s < start_fraction * s[ipk]))
    if after.size == 0:
        return float("nan"), float("nan")
    i0 = int(after[0])
    # End at the last point (after i0) above min speed, before the speed first drops below it.
    below = np.flatnonzero((np.arange(s.size) >= i0) & (s < min_speed_hz))
    i1 = (int(below[0]) - 1) if below.size else s.size - 1
    if i1 <= i0:
        return float("nan"), float("nan")
    return float(t[i0]), float(t[i1])


def fit_coastdown(
    t_s: np.ndarray,
    speed_hz: np.ndarray,
    *,
    t_range_s: tuple[float, float] | None = None,
    start_fraction: float = 0.98,
    min_speed_hz: float = 10_000.0 / 60.0,
) -> CoastdownFit:
    """Fit an exponential coast-down ``N(t) = N0·exp(−(t − t0)/τ)``.

    Parameters
    ----------
    t_s, speed_hz
        Time (s) and speed (Hz) of the points (snapshot centres).
    t_range_s
        Fit only points with ``t0 <= t <= t1``; default: automatic range.
    start_fraction, min_speed_hz
        Parameters of the automatic range.

    Returns
    -------
    CoastdownFit
        ``ok=False`` with a message (never an exception) when fewer than 3
        usable points exist or the fit fails.

    Examples
    --------
    >>> t = np.linspace(0.0, 40.0, 81)
    >>> fit = fit_coastdown(t, 2000.0 * np.exp(-t / 50.0), t_range_s=(0.0, 40.0))
    >>> round(fit.tau_s, 6), round(fit.n0_hz, 6)
    (50.0, 2000.0)
    """
    t = np.asarray(t_s, dtype=np.float64)
    s = np.asarray(speed_hz, dtype=np.float64)
    if t.shape != s.shape:
        raise ValueError(f"t_s and speed_hz must have equal shapes, got {t.shape} and {s.shape}")
    if t_range_s is None:
        t0, t1 = fit_range(t, s, start_fraction=start_fraction, min_speed_hz=min_speed_hz)
        if not np.isfinite(t0):
            return no_fit("no coast-down found (speed never falls below "
                           f"{start_fraction:.0%} of its peak above {min_speed_hz * 60:.0f} rpm)")
    else:
        t0, t1 = (float(v) for v in t_range_s)
    sel = np.isfinite(t) & np.isfinite(s) & (s > 0) & (t >= t0) & (t <= t1)
    tt, ss = t[sel], s[sel]
    if tt.size < 3:
        return no_fit(f"only {tt.size} valid points in the fitted range {t0:.3g}..{t1:.3g} s")
    t0 = float(tt.min())
    x = tt - t0
    slope, icpt = np.polyfit(x, np.log(ss), 1)
    if not slope < 0:
        return no_fit("speed does not decay over the fitted range")
    p0 = (float(np.exp(icpt)), float(-1.0 / slope))

    try:
        (n0, tau), pcov = _levenberg_marquardt(x, ss, p0)
    except RuntimeError as exc:
        return no_fit(f"exponential fit failed: {exc}")
    resid = ss - n0 * np.exp(-x / tau)
    # A perfect fit gives a zero covariance; an undetermined one inf.
    tau_std = float(np.sqrt(pcov[1, 1])) if np.isfinite(pcov[1, 1]) else float("nan")
    return CoastdownFit(
        n0_hz=n0, tau_s=tau, tau_std_s=tau_std, t0_s=t0, t_end_s=float(tt.max()),
        n_points=int(tt.size), rms_residual_hz=float(np.sqrt(np.mean(resid**2))),
    )


def _levenberg_marquardt(x: np.ndarray, y: np.ndarray, p0: tuple[float, float], *,
                         max_iter: int = 200, rtol: float = 1e-12
                         ) -> tuple[tuple[float, float], np.ndarray]:
    """Least-squares ``(n0, tau)`` of ``y ≈ n0·exp(−x/tau)`` and their covariance.

    Levenberg–Marquardt with Marquardt's diagonal scaling, from ``p0``;
    converged when a step changes each parameter by less than ``rtol``
    relative.  The covariance is ``(JᵀJ)⁻¹ · SSR/(n − 2)`` at the solution
    (as :func:`scipy.optimize.curve_fit` with ``absolute_sigma=False``);
    ``inf`` where ``JᵀJ`` is singular.

    Raises
    ------
    RuntimeError
        When no step reduces the residual from a non-finite start, or the
        iteration does not converge in ``max_iter`` steps.
    """
    def residual(p: np.ndarray) -> np.ndarray:
        return y - p[0] * np.exp(-x / p[1])

    def jacobian(p: np.ndarray) -> np.ndarray:
        e = np.exp(-x / p[1])
        return np.column_stack((e, p[0] * x / p[1] ** 2 * e))

    p = np.array(p0, dtype=np.float64)
    r = residual(p)
    ssr = float(r @ r)
    if not np.isfinite(ssr):
        raise RuntimeError("the start values give a non-finite residual")
    lam = 1e-3
    for _ in range(max_iter):
        jac = jacobian(p)
        jtj, g = jac.T @ jac, jac.T @ r
        while True:
            a = jtj + lam * np.diag(np.diag(jtj))
            try:
                step = np.linalg.solve(a, g)
            except np.linalg.LinAlgError:
                step = np.full(2, np.nan)
            trial = p + step
            r_t = residual(trial) if trial[1] > 0 else np.full_like(r, np.nan)
            ssr_t = float(r_t @ r_t)
            if np.isfinite(ssr_t) and ssr_t <= ssr:
                break
            lam *= 10.0
            if lam > 1e16:   # no step reduces the residual: p is the minimum
                return (float(p[0]), float(p[1])), _covariance(jtj, ssr, x.size)
        p, r, ssr = trial, r_t, ssr_t
        lam = max(lam / 10.0, 1e-12)
        if np.all(np.abs(step) <= rtol * np.abs(p)):
            jac = jacobian(p)
            return (float(p[0]), float(p[1])), _covariance(jac.T @ jac, ssr, x.size)
    raise RuntimeError(f"no convergence in {max_iter} iterations")


def _covariance(jtj: np.ndarray, ssr: float, n: int) -> np.ndarray:
    try:
        inv = np.linalg.inv(jtj)
    except np.linalg.LinAlgError:
        return np.full((2, 2), np.inf)
    return inv * (ssr / (n - 2)) if n > 2 else np.full((2, 2), np.inf)
