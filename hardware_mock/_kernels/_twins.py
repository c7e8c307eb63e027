"""Plain twins of the compiled kernels, for tests and benchmarks only.

* :func:`synthesise_reference` — the vectorised numpy formulas of
  :mod:`hardware_mock.response` (which also define the ground truth),
  written independently of the kernel: the twin of
  :func:`hardware_mock._kernels.synth.synthesise`;
* :func:`synthesise_plain` — the kernel's own code run as plain Python
  (``py_func``), which checks the compilation rather than the formulas;
* :func:`add_bank_noise` — numpy twin of
  :func:`hardware_mock._kernels.noise.add_bank_noise`.

No production module imports this one (an import-linter contract in
``pyproject.toml``).
"""

from __future__ import annotations

import math

import numpy as np

from hardware_mock._kernels.synth import _air_array, _patterns, _synth_kernel, pack
from hardware_mock.response import RotorModel

__all__ = ["add_bank_noise", "synthesise_plain", "synthesise_reference"]


def synthesise_plain(
    model: RotorModel,
    t: np.ndarray,
    theta: np.ndarray,
    omega: np.ndarray,
    out: np.ndarray,
    air: np.ndarray | float | None = None,
) -> None:
    """:func:`~hardware_mock._kernels.synth.synthesise` run as plain Python (slow)."""
    p, tab = pack(model)
    air = _air_array(t, air)
    knots, knot0, missing, double, rev0 = _patterns(model, t, theta)
    _synth_kernel.py_func(t, theta, omega, air, p, tab, knots, knot0, missing, double, rev0, out)


def synthesise_reference(
    model: RotorModel,
    t: np.ndarray,
    theta: np.ndarray,
    omega: np.ndarray,
    out: np.ndarray,
    air: np.ndarray | float | None = None,
) -> None:
    """Same as :func:`~hardware_mock._kernels.synth.synthesise` by the numpy formulas of
    :mod:`hardware_mock.response`."""
    disp = model.displacement_m(t, theta, omega, _air_array(t, air))
    for r, pc in enumerate(model.probes):
        out[r] = model.probe_volts(disp[pc.role], r)
    out[4] = model.tach_volts(theta, omega)
    out[5:] = 0.0


def add_bank_noise(
    out: np.ndarray,
    bank: np.ndarray,
    o1: np.ndarray,
    o2: np.ndarray,
    sigma: np.ndarray,
    clip: float = math.inf,
) -> None:
    """Numpy twin of :func:`hardware_mock._kernels.noise.add_bank_noise` (whole rows at once)."""
    n = out.shape[1]
    idx = np.arange(n)
    o1 = np.asarray(o1, dtype=np.int64)[:, None]
    o2 = np.asarray(o2, dtype=np.int64)[:, None]
    s = np.asarray(sigma, dtype=np.float64)[:, None] * math.sqrt(0.5)
    np.clip(out + s * (bank[o1 + idx] + bank[o2 + idx]), -clip, clip, out=out)
