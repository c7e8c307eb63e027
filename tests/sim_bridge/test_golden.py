"""Golden master: recompute the pinned reference results (regenerate with
``python -m sim_bridge.golden --regenerate`` and review the diff)."""

import pytest

from sim_bridge import golden


def _flatten(prefix, obj, out):
    if isinstance(obj, dict):
        for k, v in obj.items():
            _flatten(f"{prefix}.{k}", v, out)
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            _flatten(f"{prefix}[{i}]", v, out)
    else:
        out[prefix] = obj
    return out


def test_golden___recomputed_results___match_reference_file():
    ref = _flatten("", golden.load(), {})
    new = _flatten("", golden.compute(), {})
    assert ref.keys() == new.keys()
    for key, want in ref.items():
        got = new[key]
        if isinstance(want, str):
            assert got == want, key
        else:
            # deterministic numerics; 1e-7 relative leaves room for BLAS/compiler
            # differences between machines, far below any physical change
            assert got == pytest.approx(want, rel=1e-7, abs=1e-15), key
