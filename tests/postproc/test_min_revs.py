"""How many revolutions each synchronous estimator needs (slow-roll snapshots).

A legacy 0.2 s snapshot at 1200 rpm (20 Hz) holds 4 periods: 3 whole revolutions
between its first and last tach edge.  The default estimator (least squares on the
revolution angle) needs 2 whole revolutions (``postproc.sync.MIN_REVS``: with fewer,
0.5X does not complete a period and cannot be told from the mean-position drift);
from there its error is the noise's.  The thesis method's error is set by its
band-pass start-up, which lasts a fixed number of revolutions whatever the speed:
−80 % at 4 revolutions, < 5 % from ~20, < 1 % from ~40.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from postproc import synth
from postproc.sync import MIN_REVS, sync_response
from postproc.tach import TachSettings, find_edges

FS = 100_000.0


def _errors(f_hz: float, n: int, seed: int, *, method: str = "default", noise: float = 0.02,
            tau_s: float = math.inf) -> tuple[int, bool, float, float]:
    """(whole revolutions, ok, amplitude error %, phase error °) of 1X in one window."""
    snap = synth.snapshot(f_hz, synth.thesis_mix(1.0, -90.0 - 37.0 * seed), noise=noise,
                          seed=seed, n=n, tau_s=tau_s)
    r = sync_response(snap.x, FS, find_edges(snap.tach_v, FS, TachSettings()), orders=(1,),
                      method=method)   # type: ignore[arg-type]
    truth = snap.phasors[1.0]
    p = r.phasors[1]
    amp = 100.0 * (p.amp - abs(truth)) / abs(truth)
    ph = (math.degrees(p.phase_rad - np.angle(truth)) + 180.0) % 360.0 - 180.0
    return r.n_revs, r.ok, amp, ph


def test_min_revs___default_estimator_needs_two() -> None:
    assert MIN_REVS == 2


@pytest.mark.parametrize("tau_s", [math.inf, 40.0], ids=["constant", "coastdown"])
def test_default___slow_roll_snapshot_0p2s_at_1200rpm___within_0p2pct_0p1deg(tau_s) -> None:
    # 3 whole revolutions between edges; noise σ = 2 % of 1X (a slow-roll's runout-level
    # signal).  The Cramér–Rao limit at this noise and 20 000 samples is 0.02 % / 0.011°
    # (1σ); over 3 revolutions the 0.5X…6X + drift fit is less well conditioned (measured
    # worst of 8: 0.034 % / 0.037°).  0.2 % / 0.1° is the slow-roll requirement.
    for seed in range(8):
        n_revs, ok, amp, ph = _errors(20.0, 20_000, seed, tau_s=tau_s)
        assert ok and n_revs == 3
        assert abs(amp) < 0.2 and abs(ph) < 0.1, (seed, amp, ph)


def test_default___two_revolutions___within_0p2pct_0p1deg() -> None:
    # 0.14 s at 20 Hz: 2.8 periods, 2 whole revolutions between edges for most start angles
    # (measured: 8 of 12, worst 0.077 % / 0.033°)
    seen = 0
    for seed in range(12):
        n_revs, ok, amp, ph = _errors(20.0, 14_000, seed)
        if n_revs != 2:
            continue
        seen += 1
        assert ok and abs(amp) < 0.2 and abs(ph) < 0.1, (seed, amp, ph)
    assert seen >= 4


def test_default___one_revolution___refused_with_reason() -> None:
    snap = synth.snapshot(20.0, synth.thesis_mix(), seed=1, n=8_000)   # 1.6 periods
    r = sync_response(snap.x, FS, find_edges(snap.tach_v, FS, TachSettings()), orders=(1,))
    assert not r.ok and "too few revolutions" in r.message and "need at least 2" in r.message


def test_default___noise_free_two_revolutions___method_error_negligible() -> None:
    for seed in range(6):
        n_revs, ok, amp, ph = _errors(20.0, 14_000, seed, noise=0.0)
        if ok:
            assert abs(amp) < 0.01 and abs(ph) < 0.01, (n_revs, amp, ph)


def _thesis_amp(f_hz: float, revs: float) -> float:
    n = int(round((revs + 0.5) / f_hz * FS))
    return float(np.mean([_errors(f_hz, n, s, method="thesis", noise=0.0)[2] for s in range(4)]))


def test_thesis___error_set_by_revolutions_not_speed() -> None:
    # the start-up of the 4th-order band-pass decays as exp(-0.13·revolutions): the same
    # number of revolutions gives the same error at 100 and 400 Hz (measured within 0.02 %)
    for revs in (4, 10, 20):
        assert _thesis_amp(100.0, revs) == pytest.approx(_thesis_amp(400.0, revs), abs=0.5)


@pytest.mark.parametrize(("revs", "lo", "hi"), [
    (4, -90.0, -60.0),    # measured −79 %: a slow-roll snapshot is far outside its accuracy
    (10, -40.0, -20.0),   # −31 %
    (20, 0.0, 5.0),       # +3.0 %: the thesis's "< 5 % above 100 Hz" (20 revolutions in 0.2 s)
    (40, -1.0, 1.0),      # +0.3 %: "< 1 % above 200 Hz"
])
def test_thesis___amplitude_error_vs_revolutions(revs, lo, hi) -> None:
    assert lo < _thesis_amp(200.0, revs) < hi
