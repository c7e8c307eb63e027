"""Phase of the response relative to the imbalance (sensor-orientation correction).

Two phase definitions meet here (docs/postproc-process.md, "Methods"):

* the **measured phase** ``φ_meas`` that the synchronous estimators return:
  the phase angle of ``x(t) = A cos(nθ(t) + φ_meas)`` with the rotor angle θ
  equal to 0 at each tach rising edge; ``φ_meas = −ψ`` where ψ is the
  measured phase *lag* from the tach rising edge to the response peak;
* the **response lag angle** ``φ_resp`` of the rotor-centre vector behind the
  imbalance mass, 0° well below the critical speed and 180° well above it:

      φ_resp = ψ + ζ − φcorr,   φcorr = 0° if ψ + ζ < 360°, else 360°

  i.e. ``φ_resp = (ψ + ζ) mod 360°`` with ζ the angle of the tach sensor
  measured from the probe's positive direction (this rig: ζX = 180°,
  ζY = 90°, :data:`postproc.model.RIG_ZETA_DEG`).

Sign convention of the outputs
------------------------------
The batch tables write every phase as an angle *angle* with **negative = lag**,
in (−360°, 0]: ``phase_deg = φ_meas`` and ``phase_comp_deg = −φ_resp``.
So a rigid symmetric rotor well above its critical speed reads
``phase_comp_deg → −180°`` and well below it ``0°``.  The formula gives
the positive lag φ_resp; :func:`compensate_phase_deg` returns its negative.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def wrap_lag_deg(angle_deg: ArrayLike) -> np.ndarray:
    """Wrap angles to the lag interval (−360°, 0].

    Examples
    --------
    >>> wrap_lag_deg([0.0, 10.0, -360.0, -370.0]).tolist()
    [0.0, -350.0, 0.0, -10.0]
    """
    a = np.asarray(angle_deg, dtype=np.float64)
    out = -np.mod(-a, 360.0)
    # -0.0 and values that round to -360 map to 0 (the interval is open at -360).
    out = np.where(out <= -360.0, 0.0, out) + 0.0
    return out


def measured_lag_deg(phase_deg: ArrayLike) -> np.ndarray:
    """Measured phase lag ψ = −φ_meas in [0°, 360°)."""
    return np.mod(-np.asarray(phase_deg, dtype=np.float64), 360.0)


def response_lag_deg(phase_deg: ArrayLike, zeta_deg: ArrayLike) -> np.ndarray:
    """Response lag angle φ_resp in [0°, 360°) (the formula above, positive = lag).

    Parameters
    ----------
    phase_deg
        Measured phase angle φ_meas (negative = lag), any range.
    zeta_deg
        Sensor angle ζ of the tach from the probe's positive direction.

    Examples
    --------
    >>> float(response_lag_deg(-180.0, 180.0)[()])   # ψX = 180° -> φ = 0°
    0.0
    """
    psi = measured_lag_deg(phase_deg)
    total = psi + np.asarray(zeta_deg, dtype=np.float64)
    corr = np.where(total >= 360.0, 360.0, 0.0)
    # ζ outside [0, 360) is allowed as a setting; the final mod keeps the result in range.
    return np.mod(total - corr, 360.0)


def compensate_phase_deg(phase_deg: ArrayLike, zeta_deg: ArrayLike) -> np.ndarray:
    """Phase after the sensor-orientation correction, negative = lag, in (−360°, 0].

    ``phase_comp_deg = −φ_resp`` with φ_resp from :func:`response_lag_deg`.
    NaN inputs give NaN.

    Parameters
    ----------
    phase_deg
        Measured phase angle φ_meas in degrees (negative = lag from the tach
        rising edge to the response peak).
    zeta_deg
        Sensor angle ζ of the tach from the probe's positive direction, degrees.

    Returns
    -------
    ndarray
        Compensated phase in (−360°, 0]; → −180° for a rigid symmetric rotor well
        above its critical speed.

    Examples
    --------
    >>> float(compensate_phase_deg(-270.0, 180.0)[()])   # ψX = 270° -> φ = 90° lag
    -90.0
    """
    return wrap_lag_deg(-response_lag_deg(phase_deg, zeta_deg))


def phasor_phase_deg(phasor: ArrayLike) -> np.ndarray:
    """Measured phase φ of complex phasors in degrees, in (−360°, 0] (NaN stays NaN).

    Examples
    --------
    >>> phasor_phase_deg([1j, -1.0, complex("nan")]).tolist()
    [-270.0, -180.0, nan]
    """
    p = np.asarray(phasor, dtype=np.complex128)
    with np.errstate(invalid="ignore"):
        return np.where(np.isfinite(p), wrap_lag_deg(np.degrees(np.angle(p))), np.nan)


def split_runs(speed: ArrayLike) -> list[np.ndarray]:
    """The points (time order) of each run: up to the top speed, and from it on.

    A coast-down test has a short run-up before the top speed and the
    coast-down after it; every curve along speed (the Bode figures, the live
    centerline vs speed, :func:`display_unwrap`) draws each run on its own so
    the two are not joined across the speed range.  The top-speed point
    belongs to both; NaN speeds are kept in place (callers drop them).  Runs
    of fewer than two points are left out unless nothing else remains.

    Examples
    --------
    >>> [r.tolist() for r in split_runs([100.0, 900.0, 600.0, 300.0])]
    [[0, 1], [1, 2, 3]]
    """
    s = np.asarray(speed, dtype=np.float64)
    idx = np.arange(s.size)
    ok = np.isfinite(s)
    if not ok.any():
        return [idx]
    top = int(idx[ok][np.argmax(s[ok])])
    parts = [p for p in (idx[: top + 1], idx[top:]) if p.size >= 2]
    return parts or [idx]


def runs_with_main(speed: ArrayLike) -> list[tuple[np.ndarray, bool]]:
    """:func:`split_runs` with the main run marked: ``(indices, is_main)`` pairs.

    The main run is the one with the most finite speeds (the coast-down of a
    coast-down test); curves along speed draw it in full colour and in the
    legend, the other run faint.  Used by the batch figures and the live Bode
    view, so both show a test the same way.

    Examples
    --------
    >>> [(r.tolist(), m) for r, m in runs_with_main([100.0, 900.0, 600.0, 300.0])]
    [([0, 1], False), ([1, 2, 3], True)]
    """
    s = np.asarray(speed, dtype=np.float64)
    parts = split_runs(s)
    main = max(range(len(parts)), key=lambda i: int(np.isfinite(s[parts[i]]).sum()))
    return [(p, i == main) for i, p in enumerate(parts)]


def display_unwrap(phase_deg: ArrayLike, speed: ArrayLike) -> np.ndarray:
    """The one display convention for phase curves: continuous along speed, per run.

    Tables keep every phase in (−360°, 0]; a Bode plot drawn from those values
    jumps by 360° wherever the phase crosses 0° (e.g. a small lead at low
    speed from runout, or the lag passing −360° above a second critical).
    For display the points (in time order) are split at the top speed into
    the run-up before it and the coast-down after it; each run, ordered by
    speed, is unwrapped (no step larger than 180° between neighbours) and
    shifted by whole turns so that its fastest point lies in (−360°, 0].
    Used by the batch figures, ``postproc compare`` and the live Bode view.

    Parameters
    ----------
    phase_deg
        Phases in degrees (any range), one per point, in time order.
    speed
        Speed of each point (any unit); NaN points are left NaN.

    Returns
    -------
    ndarray
        Display phases, same shape; NaN where the phase or the speed is NaN.

    Examples
    --------
    A coast-down from above a critical (−170° at the top) to a runout lead of
    +10° at low speed, stored as −350°:

    >>> display_unwrap([-170.0, -90.0, -20.0, -350.0], [900.0, 600.0, 300.0, 100.0]).tolist()
    [-170.0, -90.0, -20.0, 10.0]
    """
    p = np.asarray(phase_deg, dtype=np.float64)
    s = np.asarray(speed, dtype=np.float64)
    if p.shape != s.shape:
        raise ValueError(f"display_unwrap: phase_deg shape {p.shape} differs from speed {s.shape}")
    out = np.full(p.shape, np.nan)
    idx = np.flatnonzero(np.isfinite(p) & np.isfinite(s))
    if idx.size == 0:
        return out
    good = np.isfinite(p) & np.isfinite(s)
    for part in split_runs(np.where(good, s, np.nan)):
        run = part[good[part]]
        if run.size == 0:
            continue
        order = run[np.argsort(s[run], kind="stable")]
        u = np.degrees(np.unwrap(np.radians(p[order])))
        u -= 360.0 * np.ceil(u[-1] / 360.0)   # the fastest point into (−360, 0]
        out[order] = u + 0.0
    return out


def zeta_from_text(text: str, roles: tuple[str, ...] = ("FH", "FV", "RH", "RV")) -> dict[str, float]:
    """Parse ``"FH=180,FV=90,RH=180,RV=90"`` into a dict.

    Raises
    ------
    ValueError
        Naming the entry that is wrong and what is allowed.
    """
    out: dict[str, float] = {}
    for item in filter(None, (p.strip() for p in text.split(","))):
        if "=" not in item:
            raise ValueError(f"--zeta entry {item!r} must look like ROLE=DEGREES, e.g. FH=180")
        role, value = (s.strip() for s in item.split("=", 1))
        if role not in roles:
            raise ValueError(f"--zeta entry {item!r}: role {role!r} is not one of {roles}")
        try:
            deg = float(value)
        except ValueError:
            raise ValueError(f"--zeta entry {item!r}: {value!r} is not a number of degrees") from None
        if not np.isfinite(deg):
            raise ValueError(f"--zeta entry {item!r}: degrees must be finite")
        out[role] = deg
    return out
