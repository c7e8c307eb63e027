"""60 s real-time soak of the engine (10 minutes: benchmarks/bench_engine.py --soak-s 600)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

_BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_engine.py"


def _bench():
    spec = importlib.util.spec_from_file_location("bench_engine", _BENCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.slow
@pytest.mark.timeout(240)
def test_soak_real_time___60s_record_and_live___zero_loss_truth_in_file_memory_flat(tmp_path):
    bench = _bench()
    r = bench.soak(60.0, tmp_path)
    assert r["last_error"] == ""
    assert r["samples"] == 6_000_000
    assert r["gaps"] == 0 and r["lost"] == 0
    assert r["complete"]
    assert r["recorded"] == r["samples"] - r["recording_start_index"]
    # every stored sample equals the rig's truth at the same index, to float32 rounding
    assert r["max_abs_diff_v"] <= bench.F32_ATOL
    # memory flat: the ring (30 s, 60 MB) and caches are allocated in the warm-up; after
    # it, growth stays below 25 MB (HDF5 chunk cache, Python heap noise) over 48 s
    assert len(r["rss_mb"]) >= 55
    assert r["rss_growth_mb"] < 25.0, r["rss_mb"]
