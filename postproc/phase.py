"""Phase of the response relative to the imbalance (sensor-orientation correction).

Two phase definitions meet here (postprocessing.md §5):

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
``phase_comp_deg → −180°`` and well below it ``0°``.  The spec's formula gives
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
    """Response lag angle φ_resp in [0°, 360°) (spec §5 formula, positive = lag).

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
