"""``postproc process REC --out DIR --identified IDDIR``: the report's "Identified model" section.

Real files end to end: a simulated coast-down written through the bridge with probe
noise, ``rigsim identify`` on it (surrogate only, to keep the test short: the section
shows whatever fit.json holds), then ``postproc process`` with ``--identified``; the
section's numbers are read back from report.html and compared with fit.json.
"""

from __future__ import annotations

import html
import json
import re

import pytest

from sim_bridge.bridge import write_recording
from sim_bridge.identify import PROBE_NOISE_M, add_probe_noise
from sim_bridge.params import apply_overrides, load_config
from sim_bridge.sweep import run_sweep

FREE = ["bearing.clearance_um=31.5:35", "imbalance.mg_mm=500:900", "imbalance.phase_deg=-90:90",
        "shell.stiffness_n_per_m=1e11:1e12"]


@pytest.fixture(scope="module")
def identified(tmp_path_factory):
    """(recording, identify output folder): 4 speeds x 30 revolutions, truth C = 33.4 um,
    650 mg mm at 20 deg, a practically rigid shell whose stiffness is free (not determined)."""
    from sim_bridge.cli import main as rigsim

    d = tmp_path_factory.mktemp("ident_report")
    truth = apply_overrides(load_config("rig"), ["bearing.clearance_um=33.4", "imbalance.mg_mm=650",
                                                 "imbalance.phase_deg=20", "shell.mass_kg=0.2",
                                                 "shell.stiffness_n_per_m=5e11"])
    rec = d / "coast.h5"
    write_recording(run_sweep(truth, [12e3, 18e3, 24e3, 125e3], revs=30, keep_revs=10, workers=1,
                              progress=False), rec)
    add_probe_noise(rec, PROBE_NOISE_M, seed=5)
    iddir = d / "ident"
    args = ["identify", str(rec), "rig", "--set", "shell.mass_kg=0.2", "--set",
            "shell.stiffness_n_per_m=5e11", "--out", str(iddir), "--no-transient",
            "--map-grid", "0", "--starts", "4", "--workers", "1"]
    for f in FREE:
        args += ["--free", f]
    assert rigsim(args) == 0
    return rec, iddir


def _cells(page: str, first: str) -> list[str]:
    """The cells of the table row whose first cell is ``first`` (HTML unescaped)."""
    m = re.search(r"<tr><td>" + re.escape(html.escape(first)) + r"</td>(.*?)</tr>", page)
    assert m, f"no row {first!r} in the report"
    return [html.unescape(c) for c in re.findall(r"<td>(.*?)</td>", m.group(1))]


def test_postproc_identified___report_section_matches_fit_json_and_figures_are_copied(
        identified, tmp_path, capsys):
    from postproc.cli import main as postproc

    rec, iddir = identified
    out = tmp_path / "proc"
    rc = postproc(["process", str(rec), "--out", str(out), "--identified", str(iddir),
                   "--no-progress", "--figure-formats", "png"])
    assert rc == 0
    assert "with the identified model" in capsys.readouterr().out
    fit = json.loads((iddir / "fit.json").read_text())
    page = (out / "report.html").read_text(encoding="utf-8")
    assert page.count("<h2>Identified model</h2>") == 1
    # the section sits before the recording's own figures
    assert page.index("<h2>Identified model</h2>") < page.index("<h2>Figures</h2>")
    for key, p in fit["parameters"].items():
        cells = _cells(page, key)
        if p["sigma"] is None:  # not determined: configured value, no ±
            assert "±" not in cells[0] and float(cells[0]) == pytest.approx(p["value"], rel=1e-5)
            assert cells[3].startswith("not determined") and "not determined" in cells[4]
            continue
        val_s, sig_s = cells[0].split(" ± ")
        decimals = len(val_s.split(".")[1]) if "." in val_s else 0
        # value rounded to the σ's last digit, σ to two significant digits
        assert float(val_s) == pytest.approx(p["value"], abs=0.51 * 10.0 ** -decimals)
        assert float(sig_s) == pytest.approx(p["sigma"], rel=0.05)
        assert 10.0 ** -decimals <= p["sigma"]
        assert float(cells[1]) == pytest.approx(p["initial"], rel=1e-5)
        assert cells[3] == ("poorly determined" if p["poorly_determined"] else "determined")
    shell = fit["parameters"]["shell.stiffness_n_per_m"]
    assert shell["determined"] is False and shell["poorly_determined"] is True
    assert "Poorly determined: shell.stiffness_n_per_m" in html.unescape(page)
    mis = fit["misfit"]
    before = _cells(page, "configured values (before)")
    after = _cells(page, "fitted model (after)")
    assert float(before[1]) == pytest.approx(mis["reduced_chi2_initial"], rel=1e-3)
    assert float(after[1]) == pytest.approx(mis["reduced_chi2_fit_surrogate"], rel=1e-3)
    assert float(after[1]) < 0.01 * float(before[1])
    assert _cells(page, "transient simulation at the fit")[1] == "—"  # --no-transient
    for name in ("fit_bode_front.png", "fit_bode_rear.png"):
        copied = out / "identified" / name
        assert copied.read_bytes() == (iddir / name).read_bytes()
        assert page.count(f'<img src="identified/{name}"') == 1  # in the section only
    assert (out / "identified" / "fit.json").is_file()
    assert not (out / "identified" / "misfit_map.png").exists()  # --map-grid 0 wrote none
    # the output list names the copies once, the report itself once
    assert page.count('<li><a href="identified/fit.json">') == 1
    assert page.count('<li><a href="report.html">') == 1


@pytest.mark.parametrize("case, needle", [
    ("missing", "not a folder"),
    ("no_fit", "no fit.json in it"),
    ("bad_json", "fit.json: not readable as JSON"),
    ("no_params", "field 'parameters' missing"),
    ("bad_bounds", "parameters.imbalance.mg_mm.bounds must be [LO, HI]"),
    ("two_inputs", "give one INPUT and no --no-figures"),
    ("no_figures", "give one INPUT and no --no-figures"),
])
def test_postproc_identified___bad_folder_or_options___one_line_exit_2_before_processing(
        identified, tmp_path, capsys, case, needle):
    from postproc.cli import main as postproc

    rec, iddir = identified
    target = tmp_path / "ident"
    extra: list[str] = []
    if case == "missing":
        target = tmp_path / "nope"
    elif case == "no_fit":
        target.mkdir()
    elif case in ("bad_json", "no_params"):
        target.mkdir()
        (target / "fit.json").write_text("{not json" if case == "bad_json" else '{"misfit": {}}')
    elif case == "bad_bounds":  # the real fit.json with one field broken
        target.mkdir()
        fit = json.loads((iddir / "fit.json").read_text())
        fit["parameters"]["imbalance.mg_mm"]["bounds"] = "500:900"
        (target / "fit.json").write_text(json.dumps(fit))
    else:
        target = iddir
        extra = [str(rec)] if case == "two_inputs" else ["--no-figures"]
    out = tmp_path / "proc"
    rc = postproc(["process", str(rec), *extra, "--out", str(out), "--identified", str(target),
                   "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and needle in err, err
    assert not out.exists()  # refused before any processing
