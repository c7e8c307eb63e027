"""Figures and report.html of ``postproc process`` (rendered offscreen with Agg, no pyplot)."""

from __future__ import annotations

import io
import re
from dataclasses import replace

import numpy as np
import pytest

from hardware_mock import SCENARIOS, SimulatedRig
from postproc import plots, report
from postproc.batch import process_inputs
from postproc.model import rig_channels
from postproc.recording import RecordingWriter
from postproc.results import ProcessOptions
from postproc.spectra import read_cascade

FS = 50_000.0  # 60 krpm = 1 kHz: 25 kHz Nyquist still shows 6X; halves the test's samples


def _record(path, scenario, channels=None):
    rig = SimulatedRig(scenario, sample_rate_hz=FS, seed=5)
    chans = channels or rig.channels
    keep = [i for i, c in enumerate(rig.channels) if c.name in {ch.name for ch in chans}]
    with RecordingWriter(path, chans, FS, source="mock", device="Simulated rig") as w:
        for _, block in rig.stream(int(FS * 0.5)):
            w.append(block[keep])


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    d = tmp_path_factory.mktemp("plots")
    sc = replace(SCENARIOS["coastdown_short"], spinup_s=5.0, duration_s=10.0)
    _record(d / "run.h5", sc)
    # every figure, PNG only (the default format; the report shows PNGs); the SVG path
    # is tested on one figure below
    status, (res,) = process_inputs([d / "run.h5"], d / "out",
                                    ProcessOptions(orders=(1.0,), figure_set="all"),
                                    stream=io.StringIO())
    return d / "out", res


EXPECTED = ("bode_1X", "polar_1X", "cascade_FH", "cascade_FV", "cascade_RH", "cascade_RV",
            "waterfall", "subsync", "centerline", "coastdown", "orbit", "orbit_peak",
            "fullspectrum_cascade_Front", "fullspectrum_cascade_Rear",
            "fullspectrum_waterfall_Front", "fullspectrum_waterfall_Rear")
ORBIT_PAGE = ("orbit_gallery_Front", "orbit_gallery_Rear", "polar_speed_Front",
              "polar_speed_Rear")


def test_write_figures___every_figure___png_written(rendered):
    out, res = rendered
    for stem in EXPECTED:
        png = out / f"{stem}.png"
        assert png.stat().st_size > 20_000, stem  # a drawn figure, not an empty canvas
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(out.glob("*.svg"))


def test_save___default_formats___png_and_svg_and_pdf_on_request(rendered, tmp_path):
    _, res = rendered
    paths = plots.save(plots.coastdown_figure(res), tmp_path, "c")
    assert [p.name for p in paths] == ["c.png", "c.svg"]
    assert paths[1].read_text(encoding="utf-8").lstrip().startswith("<?xml")
    pdf = plots.save(plots.coastdown_figure(res), tmp_path, "d", formats=("pdf",))[0]
    assert pdf.read_bytes()[:5] == b"%PDF-"
    with pytest.raises(ValueError, match="figure formats \\['eps'\\] are not among"):
        plots.save(plots.coastdown_figure(res), tmp_path, "e", formats=("eps",))


def test_report_html___shows_every_png_with_metadata_and_summary(rendered):
    out, res = rendered
    html = (out / "report.html").read_text(encoding="utf-8")
    shown = set(re.findall(r'<img src="([^"]+)"', html))
    assert shown == {f"{s}.png" for s in EXPECTED}
    for needle in ("Simulated rig", "50000 Hz", "What was processed", "Coast-down", "τ",
                   "Sub-synchronous vibration", "sync.csv", "major_axis.csv", "spectra.h5"):
        assert needle in html, needle
    assert f"windows</td><td>{len(res.windows)} (continuous)" in html
    assert 'href="orbits.html"' in html
    page = (out / "orbits.html").read_text(encoding="utf-8")
    assert set(re.findall(r'<img src="([^"]+)"', page)) == {f"{s}.png" for s in ORBIT_PAGE}


def test_report_html___probe_channels___gain_amplifier_phase_and_calibration_record(rendered):
    out, res = rendered
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "<h3>Probe channels</h3>" in html
    probes = [c for c in res.channels if c["role"] in ("FH", "FV", "RH", "RV")]
    assert len(probes) == 4
    for c in probes:
        # the gain exactly as the recording stores it, in V/mm, and its record (none for the mock)
        cell = (f"<td>{c['name']}</td><td>{c['physical_channel']}</td>"
                f"<td>{c['probe_gain_v_per_m'] / 1000:.4f} V/mm</td>")
        assert cell in html, cell
        assert ("INV" if c["inverted"] else "NOR") in html
    assert html.count("<td>none</td>") >= 4


def test_bode_figure___axes___krpm_units_legends_and_plane_colours(rendered):
    _, res = rendered
    fig = plots.bode_figure(res, 1.0)
    axes = fig.axes
    assert [a.get_title() for a in axes[:2]] == ["Front plane, 1X", "Rear plane, 1X"]
    for ax in axes:
        assert ax.get_xlabel() in ("", "speed (krpm)")
        assert "µm" in ax.get_ylabel() or "deg" in ax.get_ylabel()
        assert ax.get_legend() is not None
    front = [ln for ln in axes[0].get_lines() if ln.get_label()[:2] in ("FH", "FV")]
    rear = [ln for ln in axes[1].get_lines() if ln.get_label()[:2] in ("RH", "RV")]
    assert front and all(ln.get_color() == plots.PLANE_COLOUR["Front"] for ln in front)
    assert rear and all(ln.get_color() == plots.PLANE_COLOUR["Rear"] for ln in rear)
    labels = {ln.get_label() for ln in axes[0].get_lines()}
    assert {"FH (front horizontal)", "FV (front vertical)", "Front major axis"} <= labels
    # the plotted amplitudes are the result's 1X amplitudes (µm) at its speeds (krpm),
    # point for point, and the main curve reaches the top speed
    main = next(ln for ln in axes[0].get_lines() if ln.get_label() == "FH (front horizontal)")
    x, y = (np.asarray(v) for v in main.get_data())
    speed = res.speed_hz * 0.06
    amp = np.abs(res.phasors("FH", 1.0)) * 1e6
    idx = np.array([int(np.flatnonzero(speed == v)[0]) for v in x])
    np.testing.assert_array_equal(y, amp[idx])
    assert np.max(x) == np.nanmax(speed)
    # the phase curve is the display convention: continuous along speed, no ±360° jumps
    # (0.2 s windows of a τ = 6 s coast-down are ~3 % of speed apart, where the 1X phase
    # moves by far less than 90° even through the critical)
    ph = next(ln for ln in axes[2].get_lines() if ln.get_label() == "FH (front horizontal)")
    xp, yp = (np.asarray(v) for v in ph.get_data())
    assert xp.size == x.size and np.max(np.abs(np.diff(yp))) < 90.0
    assert -360.0 < yp[np.argmax(xp)] <= 0.0


def test_cascade_figure___order_lines_at_n_times_speed(rendered):
    out, res = rendered
    cas = read_cascade(out / "spectra.h5")
    fig = plots.cascade_figure(cas, "FH")
    ax = fig.axes[0]
    assert ax.get_xlabel() == "frequency (Hz)" and ax.get_ylabel() == "speed (krpm)"
    lines = ax.get_lines()
    assert len(lines) == len(plots.ORDER_LINES)
    for o, ln in zip(plots.ORDER_LINES, lines, strict=True):
        f, s = ln.get_data()
        assert f[-1] == pytest.approx(o * s[-1] / 0.06)
    assert {t.get_text() for t in ax.texts} >= {"0.5X", "1X", "2X"}


def test_figures___recording_without_tach___drawn_without_crash(tmp_path):
    sc = replace(SCENARIOS["dwell"], duration_s=0.6)
    _record(tmp_path / "nt.h5", sc, channels=tuple(c for c in rig_channels() if c.role != "tach"))
    status, (res,) = process_inputs([tmp_path / "nt.h5"], tmp_path / "o",
                                    ProcessOptions(orders=(1.0,), figures=False),
                                    stream=io.StringIO())
    assert status == 1  # nothing synchronous could be computed
    # every figure of a run without speed or phase still draws (empty curves, no exception)
    for fig in (plots.bode_figure(res), plots.polar_figure(res), plots.centerline_figure(res),
                plots.cascade_figure(read_cascade(tmp_path / "o" / "spectra.h5"), "FH")):
        fig.savefig(io.BytesIO(), format="png", dpi=30)
    assert plots.orbit_figure(res) is None  # no clean window to draw an orbit from
    html = report.render_report(res, [], [])
    assert "no_tach_channel" in html and "Failed windows" in html
