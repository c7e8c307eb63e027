"""The simulated rig: deterministic synthesis of what the NI PCI-4472 would deliver.

>>> from hardware_mock import SimulatedRig, Scenario, SCENARIOS, GroundTruth
>>> rig = SimulatedRig("coastdown", sample_rate_hz=100_000.0, seed=0)
>>> rig.channels[4].name, rig.n_channels
('TACH', 5)

* :class:`SimulatedRig` — ``read(start, n)`` (volts, random access,
  deterministic whatever the block sizes), ``stream(block, realtime=...)``,
  ``truth(t)``, ``tach_edge_times(t0, t1)``, ``tach_faults(t0, t1)``.
* :class:`Scenario` / :data:`SCENARIOS` — the test to simulate (frozen
  dataclass; ``dataclasses.replace`` makes variants).  Presets:
  ``coastdown`` (default: 10 s spin-up to 120 krpm, 3 s dwell, τ = 50 s
  coast-down to 6 krpm, rapid stop; 165 s), ``dwell`` (60 krpm, 20 s),
  ``runup`` (40 s to 120 krpm), ``coastdown_faults`` (missing and double tach
  pulses), ``saturation`` (FH clips at −10 V near the critical),
  ``coastdown_short`` (60 krpm, τ = 6 s, 19 s; for quick tests).
* :class:`GroundTruth` — speed, rotor angle, per-probe phasors, whirl, DC
  position at any times.

Conventions the ground truth relies on (details in :mod:`hardware_mock.response`):

* rotor angle θ = 0 (mod 2π) exactly at each tach rising edge, i.e. where the
  tach waveform crosses ``Scenario.tach_ref_level_v`` (−3.3 V, the default
  detector level); θ grows with the rotation (+Z, from +X toward +Y);
* the order-n component of a probe's displacement (m, +X / +Y, what
  ``ChannelInfo.to_displacement_m`` returns from ``rig.channels``) is
  ``Re(P · exp(1j·n·θ))`` with ``P = truth.phasor_m[role][n]``: ``|P|`` 0-pk,
  ``angle(P)`` = φ = −(lag from tach rising edge to the response peak);
* ``response_lag_deg`` is the rotor centre's lag behind the imbalance
  (0° → 90° at the critical → 180°); ψX = lag + 180°, ψY = lag + 270°;
* signal − ``truth.displacement_m(role)`` is white Gaussian noise of
  ``probe_noise_um`` rms wherever the board does not clip (±10 V).

This package never imports Qt.
"""

from hardware_mock.response import ORDERS, PROBE_ROLES
from hardware_mock.rig import TILE, GroundTruth, SimulatedRig
from hardware_mock.scenario import SCENARIOS, Scenario

__all__ = ["ORDERS", "PROBE_ROLES", "SCENARIOS", "TILE", "GroundTruth", "Scenario", "SimulatedRig"]
