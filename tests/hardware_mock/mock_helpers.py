"""Independent estimators used by the mock's tests (no postproc signal processing).

These are deliberately plain: a least-squares fit on the rotor angle and a
linearly interpolated threshold crossing, so a test failure points at the mock,
not at an estimator under development elsewhere.
"""

from __future__ import annotations

import numpy as np

from hardware_mock import SimulatedRig


def window(rig: SimulatedRig, t0_s: float, dur_s: float) -> tuple[np.ndarray, np.ndarray, int]:
    """Sample times, volts and first index of a window."""
    fs = rig.sample_rate_hz
    i0 = int(round(t0_s * fs))
    n = int(round(dur_s * fs))
    return (i0 + np.arange(n)) / fs, rig.read(i0, n), i0


def fit_orders(
    x: np.ndarray, angle: np.ndarray, orders=(1, 2, 6), extra: dict[str, np.ndarray] | None = None
) -> dict:
    """Least squares of ``x`` on 1, cos/sin(n·angle) (and extra complex regressors).

    Returns ``{n: P}`` with ``x ≈ c0 + Σ Re(P e^{inθ}) + Σ Re(Q_k e^{iΦ_k})``
    (extra regressor ``e^{iΦ}`` given as its phase array), plus key ``"dc"``.
    """
    cols = [np.ones_like(x)]
    for n in orders:
        cols += [np.cos(n * angle), -np.sin(n * angle)]
    extra = extra or {}
    for ph in extra.values():
        cols += [np.cos(ph), -np.sin(ph)]
    a = np.column_stack(cols)
    coef, *_ = np.linalg.lstsq(a, x, rcond=None)
    out: dict = {"dc": coef[0]}
    for k, n in enumerate(orders):
        out[n] = coef[1 + 2 * k] + 1j * coef[2 + 2 * k]
    base = 1 + 2 * len(orders)
    for k, name in enumerate(extra):
        out[name] = coef[base + 2 * k] + 1j * coef[base + 2 * k + 1]
    return out


def rising_crossings(t: np.ndarray, v: np.ndarray, level: float) -> np.ndarray:
    """Linearly interpolated upward crossings of ``level``."""
    i = np.nonzero((v[:-1] < level) & (v[1:] >= level))[0]
    dt = t[1] - t[0]
    return t[i] + (level - v[i]) / (v[i + 1] - v[i]) * dt
