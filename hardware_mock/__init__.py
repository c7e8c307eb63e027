"""The simulated rig: deterministic synthesis of what the NI PCI-4472 would deliver.

>>> from hardware_mock import SimulatedRig, Scenario, SCENARIOS, GroundTruth
>>> rig = SimulatedRig("coastdown", sample_rate_hz=100_000.0, seed=0)
>>> rig.channels[4].name, rig.n_channels
('TACH', 5)

* :class:`SimulatedRig` — ``read(start, n)`` (volts, random access,
  deterministic), ``stream(block)``, ``truth(t)``, ``tach_edge_times(t0, t1)``.
* :class:`Scenario` / :data:`SCENARIOS` — the test to simulate (frozen
  dataclass; ``dataclasses.replace`` makes variants).
* :class:`GroundTruth` — speed, rotor angle, per-probe phasors in the
  measurement convention of ``postproc``, whirl, DC position.

The sign conventions (rotor angle, tach, probe geometry, phasors) are written
down in :mod:`hardware_mock.response`.  This package never imports Qt.
"""

from hardware_mock.response import ORDERS, PROBE_ROLES
from hardware_mock.rig import TILE, GroundTruth, SimulatedRig
from hardware_mock.scenario import SCENARIOS, Scenario

__all__ = ["ORDERS", "PROBE_ROLES", "SCENARIOS", "TILE", "GroundTruth", "Scenario", "SimulatedRig"]
