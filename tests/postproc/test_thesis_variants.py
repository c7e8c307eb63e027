"""The thesis method's variants on the thesis's own accuracy study, against its report."""

from __future__ import annotations

import math

import numpy as np
import pytest

from postproc import synth
from postproc.sync import THESIS_VARIANT, THESIS_VARIANTS, sync_response
from postproc.tach import TachSettings, find_edges

FS = 100_000.0
AMPS = (0.2, 0.6, 1.0, 1.4, 1.8)                      # Test 1: 1X amplitude at −90°
PHASES = (-5.0, -75.0, -145.0, -215.0, -285.0, -355.0)  # Test 2: 1X phase at amplitude 1


def _study(f_hz: float, variant: str) -> tuple[float, float]:
    """Test 1 mean amplitude error (%) and Test 2 2σ phase error (°), noise 0.25·rand."""
    amp_err, ph_err = [], []
    specs = [(1, a, -90.0) for a in AMPS] + [(2, 1.0, p) for p in PHASES]
    for j, (test, a, p) in enumerate(specs):
        seed = 10_000 * test + 100 * j + int(f_hz)
        snap = synth.snapshot(f_hz, synth.thesis_mix(a, p), seed=seed)
        x = snap.x + 0.25 * np.random.default_rng(seed + 1).random(snap.x.size)
        edges = find_edges(snap.tach_v, FS, TachSettings())
        r = sync_response(x, FS, edges, orders=(1,), method="thesis", thesis_variant=variant)
        truth = snap.phasors[1.0]
        if test == 1:
            amp_err.append(100.0 * (r.phasors[1].amp - a) / a)
        else:
            ph_err.append((math.degrees(r.phasors[1].phase_rad - np.angle(truth)) + 180) % 360 - 180)
    return float(np.mean(amp_err)), 2.0 * float(np.sqrt(np.mean(np.square(ph_err))))


def test_thesis_default_variant___is_causal_prototype_order_2():
    spec = THESIS_VARIANTS[THESIS_VARIANT]
    assert THESIS_VARIANT == "causal" and spec.causal and spec.prototype_order == 2


@pytest.mark.parametrize(("f_hz", "amp_lo", "amp_hi", "phase_max"), [
    # the report: < 5 % above 100 Hz, < 1 % above 200 Hz, phase < 3° (2σ) above 80 Hz.
    # Measured (benchmark, 9 + 11 windows): +2.7 % / 3.4°, +3.2 % / 3.4°, +0.3 % / 1.8°;
    # the residual start-up transient of the 4th-order band-pass (2 revolutions kept at
    # 101–151 Hz) costs the phase ~0.5° over the report there.
    (101.0, 0.5, 5.0, 4.5),
    (151.0, 0.5, 5.0, 4.5),
    (204.0, -1.0, 1.0, 3.0),
])
def test_thesis_default___thesis_study___reproduces_the_reported_accuracy(f_hz, amp_lo, amp_hi,
                                                                          phase_max):
    amp, phase = _study(f_hz, THESIS_VARIANT)
    assert amp_lo < amp < amp_hi
    assert phase < phase_max


def test_thesis_forward_backward___selectable___keeps_its_large_low_speed_error():
    # the zero-phase variant (the earlier default) is what the report does not match:
    # −20 % at 101 Hz, −8 % at 151 Hz, −3 % at 204 Hz
    amps = [_study(f, "forward-backward")[0] for f in (101.0, 151.0, 204.0)]
    assert amps[0] < -15.0 and -10.0 < amps[1] < -5.0 and -4.5 < amps[2] < -2.0


def test_thesis_variant___unknown___refused_naming_the_choices():
    snap = synth.snapshot(300.0, synth.thesis_mix(), seed=1)
    with pytest.raises(ValueError, match=r"thesis_variant must be one of \('causal', "):
        sync_response(snap.x, FS, snap.edges_s, method="thesis",
                      thesis_variant="zero-phase")  # type: ignore[arg-type]


@pytest.mark.parametrize("variant", sorted(THESIS_VARIANTS))
def test_thesis_every_variant___clean_500hz_tone___amplitude_and_phase_close(variant):
    f = 500.0
    edges = np.arange(0.0, 0.2, 1 / f) + 0.37e-5
    t = np.arange(20_000) / FS
    x = 1.5 * np.cos(2 * np.pi * f * (t - edges[0]) - math.radians(70.0))
    r = sync_response(x, FS, edges, orders=(1,), method="thesis", thesis_variant=variant)
    # forward-backward-o2 skips 2/B, too short for the slower prototype-2 start-up:
    # measured +4 % at 500 Hz (the reason it is not the default)
    assert r.phasors[1].amp == pytest.approx(1.5, rel=0.05 if variant == "forward-backward-o2"
                                             else 0.01)
    assert abs(r.phasors[1].phase_deg + 70.0) < 2 * 360 * f / FS   # two samples
