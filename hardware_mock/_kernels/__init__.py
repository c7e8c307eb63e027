"""Compiled kernels of the simulated rig, by domain, and the registry of their twins.

Modules: :mod:`~hardware_mock._kernels.synth` (probe and tach volts) and
:mod:`~hardware_mock._kernels.noise` (bank noise and clipping); their plain
twins are in :mod:`~hardware_mock._kernels._twins`.

Rules, true of every compiled function here (``tests/hardware_mock/test_mock_kernels.py``
checks the last three):

* numba ``@njit(cache=True, error_model="numpy")``: the compile cost is paid
  once per machine, and a division by zero gives inf/nan as numpy does;
* arguments are float64, int64 or uint8 arrays and Python floats/ints, never
  Python objects (:func:`~hardware_mock._kernels.synth.pack` flattens the
  model), and all arithmetic is float64;
* ``fastmath`` only in the probe pass of the synthesis kernel, and only the
  flags ``contract, reassoc, nsz, arcp`` (no ``nnan``/``ninf``: NaN and inf
  stay IEEE-correct);
* every compiled function belongs to an entry point registered in
  :data:`TWINS` with a plain twin written independently of it, and the two
  agree to rounding; a compiled function no entry point claims fails the
  suite;
* production code calls the entry points (or their compiled kernels) and
  never a twin: only tests and benchmarks import ``_twins`` (an
  import-linter contract).

The synthesis kernel exists because the vectorised numpy form (its twin) makes
5 channels at 100 kS/s only about 15× faster than real time per CPU second,
short of the 100× the simulated rig needs; the kernel is about ten times
faster (``benchmarks/bench_mock.py`` measures both in the same run).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from hardware_mock._kernels import noise, synth
from hardware_mock._kernels.noise import add_bank_noise
from hardware_mock._kernels.synth import pack, synthesise

__all__ = ["TWINS", "Twin", "add_bank_noise", "pack", "synthesise"]


@dataclass(frozen=True)
class Twin:
    """An entry point, the compiled functions it runs, and where its twin is.

    Attributes
    ----------
    entry
        The function production code calls.
    compiled
        Every numba function the entry point runs (its kernel and the helpers
        inlined into it).
    twin
        Name of the function in :mod:`hardware_mock._kernels._twins` with the
        entry point's signature (a name, so importing the kernels never
        imports the twins).
    """

    entry: Callable[..., Any]
    compiled: tuple[Any, ...]
    twin: str


TWINS: dict[str, Twin] = {
    "synthesise": Twin(
        synthesise,
        (synth._synth_kernel, synth._probe_pass, synth._smoothstep, synth._rise, synth._edge,
         synth._whirl_cubic),
        "synthesise_reference",
    ),
    "add_bank_noise": Twin(add_bank_noise, (noise._add_bank_noise,), "add_bank_noise"),
}
"""Entry point name -> :class:`Twin`."""
