"""``report.html``: every figure of a processed recording with its metadata and summary.

A single self-contained HTML page (figures referenced as the PNG files next
to it, so the folder can be zipped or served as is): the run's metadata and
options, what was processed and what failed (with reasons), the coast-down
fit, the onset/end speeds of sub-synchronous vibration, every figure, and the
list of output files.  The orbit views (gallery across speeds, nX-filtered
orbits, centerline in the clearance circle, polar with speed labels) are on
their own page, ``orbits.html``, linked from the report.

With an identification folder (``postproc process REC --out DIR --identified
IDDIR``, IDDIR written by ``rigsim identify``) the report gains an
"Identified model" section: its ``fit.json`` is read as data (this package
does not import the simulator), and its figures are copied to
``DIR/identified/`` so the report folder stays self-contained.
"""

from __future__ import annotations

import html
import json
import math
import shutil
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from postproc.model import PROBE_ROLES

if TYPE_CHECKING:  # pragma: no cover
    from postproc.results import ProcessResult

_CSS = """
body { font-family: system-ui, sans-serif; margin: 1.5em auto; max-width: 1300px; color: #222; }
h1 { font-size: 1.5em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: .2em; }
table { border-collapse: collapse; margin: .5em 0; font-size: .9em; }
td, th { border: 1px solid #ccc; padding: .25em .6em; text-align: left; vertical-align: top; }
th { background: #f2f2f2; }
.ok { color: #17702f; font-weight: bold; } .bad { color: #b00020; font-weight: bold; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: .9em; color: #555; }
"""

_CAPTIONS = {
    "bode": "Bode plot: amplitude (µm 0-pk) and phase relative to the imbalance (deg, negative = "
            "lag, after the sensor-orientation correction) vs speed; horizontal probe solid, "
            "vertical dashed, ellipse major axis dotted.",
    "polar": "Polar plot of the compensated phasors (lag clockwise), speed labels in krpm.",
    "cascade": "Cascade: spectra stacked against speed with order lines.",
    "waterfall": "Waterfall: spectra stacked against time with order lines.",
    "subsync": "Sub-synchronous peak amplitude and whirl-frequency ratio vs speed, with the "
               "threshold and the onset/end speeds.",
    "centerline": "Shaft average centerline, normalised to the highest-speed window after the "
                  "first.",
    "coastdown": "Speed vs time with the exponential coast-down fit.",
    "orbit_peak": "Orbit of the window with the largest 1X amplitude (the critical speed): raw "
                  "(2 revolutions), 1X filtered with the keyphasor dot and direction of travel, "
                  "and the sum of all estimated orders.",
    "orbit": "Orbit of the fastest clean window: raw (2 revolutions), 1X filtered with the "
             "keyphasor dot and direction of travel, and the sum of all estimated orders.",
    "fullspectrum": "Full spectrum of the plane (x + iy): backward whirl (against the rotation) "
                    "left of 0, forward whirl (with the rotation) right of it, order lines at "
                    "±nX.",
    "orbit_gallery": "1X orbits across speeds on one scale, keyphasor dot and direction of "
                     "travel (forward = counter-clockwise, the rotation's sense).",
    "orbit_nx": "One window's orbits: 1X, 2X, 1X+2X filtered, and the unfiltered orbit with its "
                "synchronous average.",
    "centerline_clearance": "Shaft centerline inside the bearing clearance circle (slowest "
                            "window placed at the bottom of the bearing).",
    "polar_speed": "Polar plot of the compensated 1X phasors with speed labels along the curve.",
}

ORBIT_VIEWS = ("orbit_gallery", "orbit_nx", "centerline_clearance", "polar_speed")
"""Figure stems shown on ``orbits.html`` rather than in the report."""

IDENTIFIED_DIR = "identified"
"""Subfolder of the report folder receiving the identification's files."""
IDENTIFIED_FILES = ("fit.json", "identified.toml", "fit_bode_front.png", "fit_bode_rear.png",
                    "misfit_map.png")
"""Files of a ``rigsim identify`` folder copied next to the report (those present)."""
_IDENTIFIED_CAPTIONS = {
    "fit_bode_front.png": "Front plane: measured 1X (±2σ), the prediction with the configured "
                          "values, the fitted model and the transient simulation at the fit.",
    "fit_bode_rear.png": "Rear plane: measured 1X (±2σ), the prediction with the configured "
                         "values, the fitted model and the transient simulation at the fit.",
    "misfit_map.png": "Misfit around the optimum over the two most influential parameters, "
                      "with the 1σ ellipse of the covariance.",
}


def _e(v: Any) -> str:
    if isinstance(v, float):
        return "—" if not math.isfinite(v) else f"{v:.6g}"
    return html.escape(str(v))


def _table(rows: Sequence[Sequence[Any]], header: Sequence[str] | None = None) -> str:
    out = ["<table>"]
    if header:
        out.append("<tr>" + "".join(f"<th>{_e(h)}</th>" for h in header) + "</tr>")
    for r in rows:
        out.append("<tr>" + "".join(f"<td>{_e(c)}</td>" for c in r) + "</tr>")
    out.append("</table>")
    return "\n".join(out)


def _figure(png: str) -> str:
    key = max((k for k in _CAPTIONS if png.startswith(k)), key=len, default="")
    cap = _CAPTIONS.get(key, "")
    return (f'<figure><a href="{html.escape(png)}"><img src="{html.escape(png)}" '
            f'alt="{html.escape(png)}"></a><figcaption>{html.escape(png)} — {html.escape(cap)}'
            "</figcaption></figure>")


def render_report(result: ProcessResult, pngs: Sequence[str], files: Sequence[str],
                  identified: dict[str, Any] | None = None) -> str:
    """The HTML text of the report (``identified``: :func:`load_identified`'s dict, whose
    figures are in the report folder's ``identified/``)."""
    from postproc.results import FAIL_FLAGS, summary_dict

    s = summary_dict(result)
    counts = s["status_counts"]
    verdict = ('<span class="ok">no failures</span>' if result.ok else
               f'<span class="bad">{result.n_failed} failure(s)</span>')
    meta = result.metadata
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        f"<title>postproc report — {_e(meta.get('test_id') or Path(result.source).name)}</title>",
        f"<style>{_CSS}</style></head><body>",
        f"<h1>Rotor rig post-processing report: {_e(meta.get('test_id') or Path(result.source).name)}</h1>",
        f"<p>Generated {datetime.now(UTC):%Y-%m-%d %H:%M} UTC by <code>postproc process</code>. "
        f"Result: {verdict}.</p>",
        "<h2>Recording and settings</h2>",
        _table([
            ("input", result.source), ("recording file", result.recording_path),
            ("source / device", f"{result.rec_source} / {result.device}"),
            ("sample rate", f"{result.sample_rate_hz:g} Hz"),
            ("duration", f"{result.duration_s:.3f} s"),
            ("windows", f"{len(result.windows)} ({result.mode})"),
            ("estimator", result.options.method),
            ("orders", ", ".join(f"{o:g}X" for o in result.options.orders)),
            ("probes", ", ".join(result.roles)),
            ("sensor angles ζ", ", ".join(f"{k}={v:g}°" for k, v in result.zeta_deg.items())),
            ("sub-synchronous threshold", f"{result.options.subsync_threshold_um:g} µm 0-pk"),
            ("processing time", f"{result.elapsed_s:.2f} s"),
        ]),
        "<h3>Rig metadata</h3>",
        _table([(k, v) for k, v in meta.items() if k != "extra"]
               + [(f"extra.{k}", v) for k, v in (meta.get("extra") or {}).items()]),
        "<h3>Probe channels</h3>",
        _table([(c["name"], c["physical_channel"], f"{c['probe_gain_v_per_m'] / 1000:.4f} V/mm",
                 f"{c['amp_gain']:g}", "INV" if c["inverted"] else "NOR",
                 c["calibration_id"] or "none")
                for c in result.channels if c["role"] in PROBE_ROLES],
               ("channel", "input", "probe gain", "amplifier gain", "phase",
                "calibration record")),
        "<h2>What was processed</h2>",
        _table([(k, v) for k, v in counts.items()], ("window status", "count")),
        "<p>ok: all computed; warning: computed with a note (e.g. bridged tach pulses); "
        "partial: some channels failed; skipped: rotor not turning (start/end of a continuous "
        "recording); failed: nothing synchronous could be computed.</p>",
    ]
    if result.errors:
        parts.append("<h3 class='bad'>Errors</h3><ul>"
                     + "".join(f"<li>{_e(e)}</li>" for e in result.errors) + "</ul>")
    if result.warnings:
        parts.append("<h3>Warnings</h3><ul>"
                     + "".join(f"<li>{_e(e)}</li>" for e in result.warnings) + "</ul>")
    bad = [w for w in result.windows if w.status in ("failed", "partial")]
    if bad:
        rows = []
        for w in bad[:200]:
            why = [f for f in w.flags if f in FAIL_FLAGS]
            chans = "; ".join(f"{r}: {','.join(c.flags)} {c.message}".strip()
                              for r, c in w.channels.items() if c.failed)
            rows.append((w.index, f"{w.time_s:.3f}", f"{w.speed_rpm:.0f}", w.status,
                         "; ".join(filter(None, [",".join(why), w.message, chans]))))
        parts.append("<h3>Failed windows</h3>"
                     + _table(rows, ("window", "time (s)", "speed (rpm)", "status", "reason")))
        if len(bad) > 200:
            parts.append(f"<p>… and {len(bad) - 200} more (summary.json).</p>")
    if result.baseline_requested:
        refused = result.baseline_refused()
        pairs = result.baseline.pairs() if result.baseline is not None else 0
        parts.append(f"<h3>Baseline subtraction</h3><p>{pairs - refused} "
                     f"row(s) subtracted, {refused} refused (outside ±"
                     f"{result.options.tolerance_rpm:g} rpm of any baseline point; "
                     f"pairing: {result.options.pairing}).</p>")
    fit = result.coastdown
    parts.append("<h2>Coast-down</h2>")
    if fit is not None and fit.ok:
        parts.append(_table([
            ("τ", f"{fit.tau_s:.3f} s ± {fit.tau_std_s:.3f} s (1σ, from the fit covariance)"),
            ("N0", f"{fit.n0_hz * 60:.0f} rpm at t0 = {fit.t0_s:.2f} s"),
            ("fitted range", f"{fit.t0_s:.2f}–{fit.t_end_s:.2f} s, {fit.n_points} points"),
            ("RMS residual", f"{fit.rms_residual_hz * 60:.1f} rpm"),
        ]))
    else:
        parts.append(f"<p>No fit: {_e(fit.message if fit else 'no windows')}</p>")
    parts.append("<h2>Sub-synchronous vibration</h2>")
    ev = [(r, f"{e.onset_rpm:.0f}" + (" (already on)" if e.open_start else ""),
           f"{e.end_rpm:.0f}" + (" (still on)" if e.open_end else ""),
           f"{e.onset_time_s:.2f}–{e.end_time_s:.2f}", f"{e.peak_amp * 1e6:.2f}")
          for r, evs in result.whirl.items() for e in evs]
    parts.append(_table(ev, ("probe", "onset (rpm)", "end (rpm)", "time (s)", "peak (µm)"))
                 if ev else f"<p>No stretch above {result.options.subsync_threshold_um:g} µm.</p>")
    if identified is not None:
        parts.append(render_identified(identified, result.source))
    parts.append("<h2>Figures</h2>")
    views = [p for p in pngs if p.startswith(ORBIT_VIEWS)]
    if views:
        parts.append('<p>Orbit views (gallery across speeds, nX-filtered orbits, centerline in '
                     'the clearance circle, polar with speed labels): '
                     '<a href="orbits.html">orbits.html</a>.</p>')
    parts += [_figure(p) for p in pngs if p not in views]
    parts.append("<h2>Output files</h2><ul>"
                 + "".join(f'<li><a href="{html.escape(f)}">{html.escape(f)}</a></li>' for f in files)
                 + "</ul></body></html>")
    return "\n".join(parts)


def write_report(result: ProcessResult, out_dir: str | Path,
                 identified: str | Path | None = None) -> Path:
    """Write ``report.html`` (and ``orbits.html``) showing every PNG the run wrote.

    ``identified``: a ``rigsim identify`` output folder; its files are copied to
    ``out_dir/identified/`` and the report gains the "Identified model" section.

    Raises
    ------
    ValueError
        ``identified`` is not a usable identification folder (names the file and field).
    """
    out = Path(out_dir)
    ident = None
    copied: list[str] = []
    if identified is not None:
        ident = load_identified(identified)
        copied = copy_identified(ident, out)
    files = list(dict.fromkeys([*result.outputs, *copied]))
    order = ("bode", "polar", "orbit", "cascade", "waterfall", "fullspectrum", "subsync",
             "centerline", "coastdown")
    pngs = sorted((f for f in files if f.endswith(".png") and f not in copied),
                  key=lambda f: (next((i for i, k in enumerate(order) if f.startswith(k)), 99), f))
    views = [p for p in pngs if p.startswith(ORBIT_VIEWS)]
    extra = [] if "report.html" in files else ["report.html"]
    if views:
        name = _e(result.metadata.get("test_id") or Path(result.source).name)
        page = ("<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
                f"<title>orbit views — {name}</title><style>{_CSS}</style></head><body>"
                f"<h1>Orbit views: {name}</h1><p><a href='report.html'>back to the report</a>"
                "</p>" + "\n".join(_figure(p) for p in views) + "</body></html>")
        (out / "orbits.html").write_text(page, encoding="utf-8")
        if "orbits.html" not in files:
            extra.append("orbits.html")
    path = out / "report.html"
    path.write_text(render_report(result, pngs, [*files, *extra], ident), encoding="utf-8")
    return path


# --------------------------------------------------------------------------- identified model


def load_identified(folder: str | Path) -> dict[str, Any]:
    """Read a ``rigsim identify`` output folder: its ``fit.json`` with ``folder`` and
    ``figures`` (the PNGs present) added.

    Raises
    ------
    ValueError
        The folder or its ``fit.json`` is missing, not JSON, or lacks a field the
        section shows (``parameters`` with ``value``/``sigma``/``bounds``, ``misfit``).
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise ValueError(f"--identified {folder}: not a folder (give the --out folder of "
                         "rigsim identify)")
    path = folder / "fit.json"
    if not path.is_file():
        raise ValueError(f"--identified {folder}: no fit.json in it (give the --out folder of "
                         "rigsim identify)")
    try:
        fit = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: not readable as JSON ({exc})") from None
    if not isinstance(fit, dict):
        raise ValueError(f"{path}: expected a JSON object, got {type(fit).__name__}")
    params = fit.get("parameters")
    if not isinstance(params, dict) or not params:
        raise ValueError(f"{path}: field 'parameters' missing or empty (not a rigsim identify "
                         "fit.json)")
    for key, p in params.items():
        if not isinstance(p, dict):
            raise ValueError(f"{path}: parameters.{key}: expected an object")
        for f in ("value", "sigma", "bounds"):
            if f not in p:
                raise ValueError(f"{path}: parameters.{key}.{f} missing")
        b = p["bounds"]
        if not (isinstance(b, list) and len(b) == 2
                and all(isinstance(v, int | float) for v in b)):
            raise ValueError(f"{path}: parameters.{key}.bounds must be [LO, HI] (numbers), "
                             f"got {b!r}")
        if not isinstance(p["value"], int | float):
            raise ValueError(f"{path}: parameters.{key}.value must be a number, got "
                             f"{p['value']!r}")
    if not isinstance(fit.get("misfit"), dict):
        raise ValueError(f"{path}: field 'misfit' missing (not a rigsim identify fit.json)")
    fit["folder"] = str(folder)
    fit["figures"] = [n for n in IDENTIFIED_FILES if n.endswith(".png") and (folder / n).is_file()]
    return fit


def copy_identified(ident: dict[str, Any], out_dir: str | Path) -> list[str]:
    """Copy the identification's files to ``out_dir/identified/``; their relative paths."""
    src = Path(ident["folder"])
    dst = Path(out_dir) / IDENTIFIED_DIR
    dst.mkdir(parents=True, exist_ok=True)
    done = []
    for name in IDENTIFIED_FILES:
        if (src / name).is_file():
            if (src / name).resolve() != (dst / name).resolve():
                shutil.copyfile(src / name, dst / name)
            done.append(f"{IDENTIFIED_DIR}/{name}")
    return done


def _pm(value: Any, sigma: Any) -> str:
    if not isinstance(value, int | float):
        return "—"
    if not isinstance(sigma, int | float) or not math.isfinite(sigma) or sigma <= 0:
        return f"{value:.6g}"
    # as many digits as the 1σ supports, two significant digits of σ
    digits = max(0, 1 - math.floor(math.log10(sigma)))
    return f"{value:.{digits}f} ± {sigma:.2g}"


def render_identified(fit: dict[str, Any], source: str = "") -> str:
    """The "Identified model" section of the report from a :func:`load_identified` dict."""
    measured = fit.get("measured") or {}
    rec = str(measured.get("recording") or "")
    parts = ["<h2>Identified model</h2>",
             f"<p>From <code>rigsim identify</code> ({_e(fit.get('folder', ''))}), fitted to "
             f"{_e(rec or 'a recording')}: {_e(measured.get('points', '?'))} 1X points of the "
             f"probes {_e(', '.join(measured.get('probes') or []))}"
             + (f", {len(measured.get('excluded') or [])} window(s) left out (listed in "
                "fit.json)" if measured.get("excluded") else "") + ". Values ± 1σ; the σ "
             "comes from the Jacobian at the optimum, scaled by max(1, χ²/dof).</p>"]
    if rec and source and Path(rec).name != Path(source).name:
        parts.append(f"<p class='bad'>The identification was made from {_e(Path(rec).name)}, "
                     f"not from this report's recording {_e(Path(source).name)}.</p>")
    rows = []
    for key, p in fit["parameters"].items():
        lo, hi = p["bounds"]
        if p.get("determined", True) is False:
            state = "not determined (configured value kept)"
        elif p.get("poorly_determined"):
            state = "poorly determined"
        else:
            state = "determined"
        ini = p.get("initial")
        rows.append((key, _pm(p.get("value"), p.get("sigma")),
                     f"{ini:.6g}" if isinstance(ini, int | float) else "—",
                     f"{lo:g} … {hi:g}", state, p.get("reason") or ""))
    parts.append(_table(rows, ("parameter", "value ± 1σ", "configured", "bounds", "status",
                               "reason")))
    poor = fit.get("poorly_determined") or [
        {"key": k, "why": p.get("reason", "")} for k, p in fit["parameters"].items()
        if p.get("poorly_determined")]
    if poor:
        parts.append("<p class='bad'>Poorly determined: "
                     + "; ".join(f"{_e(q.get('key'))} ({_e(q.get('why', ''))})" for q in poor)
                     + ".</p>")
    m = fit["misfit"]

    def chi(k: str) -> str:
        v = m.get(k)
        return "—" if not isinstance(v, int | float) else f"{v:.4g}"

    parts.append(_table([
        ("configured values (before)", chi("chi2_initial"), chi("reduced_chi2_initial")),
        ("fitted model (after)", chi("chi2_fit_surrogate"), chi("reduced_chi2_fit_surrogate")),
        ("plain linear model at the fit", chi("chi2_fit_linear"), chi("reduced_chi2_fit_linear")),
        ("transient simulation at the fit", chi("chi2_fit_transient"),
         chi("reduced_chi2_fit_transient")),
    ], ("misfit", "χ²", f"χ² / dof (dof = {_e(m.get('dof', '?'))})")))
    for name in fit.get("figures") or []:
        rel = f"{IDENTIFIED_DIR}/{name}"
        parts.append(f'<figure><a href="{html.escape(rel)}"><img src="{html.escape(rel)}" '
                     f'alt="{html.escape(rel)}"></a><figcaption>{html.escape(rel)} — '
                     f"{html.escape(_IDENTIFIED_CAPTIONS.get(name, ''))}</figcaption></figure>")
    return "\n".join(parts)


def _num(v: Any, fmt: str) -> str:
    return "—" if v is None else format(v, fmt)


def write_index(entries: Sequence[dict[str, Any]], out_dir: str | Path, *, figures: bool = True
                ) -> Path:
    """``index.html`` over several inputs: one summary table, a link to each report.

    ``entries`` are :func:`postproc.results.index_row` dicts with ``name``,
    ``input`` and ``failed`` added (``batch`` builds them).  Columns: peak 1X
    (ellipse major semi-axis, µm 0-pk) per plane and the speed it occurs at
    (the plane's critical speed), the lowest sub-synchronous onset speed, the
    coast-down τ, the window counts and the verdict.
    """
    out = Path(out_dir)
    planes = sorted({p for e in entries for p in (e.get("peak_1x") or {})})
    header = ["input", *[f"peak 1X {p} (µm @ rpm)" for p in planes], "whirl onset (rpm)",
              "τ (s)", "windows (ok/skipped/failed)", "result"]
    rows = []
    for e in entries:
        name = html.escape(str(e["name"]))
        link = (f'<a href="{name}/report.html">{name}</a>' if figures and not e.get("failed")
                and e.get("windows") is not None else name)
        peaks = []
        for p in planes:
            pk = (e.get("peak_1x") or {}).get(p)
            peaks.append("—" if not pk else
                         f"{_num(pk['amp_um'], '.2f')} @ {_num(pk['speed_rpm'], '.0f')}")
        c = e.get("status_counts") or {}
        counts = (f"{c.get('ok', 0) + c.get('warning', 0)}/{c.get('skipped', 0)}/"
                  f"{c.get('failed', 0) + c.get('partial', 0)}" if c else "—")
        verdict = ("could not be processed" if e.get("failed") and e.get("windows") is None
                   else "errors" if e.get("failed") else
                   "ok" if not e.get("n_flagged") else f"{e['n_flagged']} flagged")
        rows.append([link, *peaks, _num(e.get("whirl_onset_rpm"), ".0f"),
                     _num(e.get("tau_s"), ".3f"), counts, verdict])
    head = "<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in header) + "</tr>"
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
    text = (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>postproc index"
            f"</title><style>{_CSS}</style></head><body><h1>postproc process: {len(entries)} "
            f"input(s)</h1><table>{head}{body}</table>"
            "<p>Peak 1X: largest 1X ellipse major semi-axis of the plane and the speed it occurs "
            "at. Whirl onset: lowest speed at which a probe's sub-synchronous peak crossed the "
            "threshold. τ: coast-down time constant. index.json holds the same numbers.</p>"
            "</body></html>")
    path = out / "index.html"
    path.write_text(text, encoding="utf-8")
    return path
