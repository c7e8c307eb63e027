"""The examples in the simulator's docstrings run and print what they say."""

import doctest

import pytest

import sim_bridge.damping
import sim_bridge.journal
import sim_bridge.linear
import sim_bridge.orbit
import sim_bridge.params


@pytest.mark.parametrize("module", [sim_bridge.params, sim_bridge.orbit, sim_bridge.journal,
                                    sim_bridge.linear, sim_bridge.damping])
def test_docstring_examples___run___as_written(module):
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0
