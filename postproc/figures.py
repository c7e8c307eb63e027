"""The figures of a processed recording: which ones, drawn and saved, in parallel processes.

:func:`figure_jobs` lists the figures of a :class:`~postproc.results.ProcessResult`
in a figure set.  The default set (:data:`DEFAULT_FIGURES`) is what every run
needs; ``"all"`` adds Bode and polar per order, the cascade of each probe, the
full-spectrum waterfall per plane, the orbit of the fastest clean window and
the orbit views (a 1X orbit gallery across speeds per plane, nX-filtered
orbits of the largest-1X and the fastest window, the centerline in the
clearance circle when the recording's metadata give ``clearance_m``, a polar
plot with speed labels along the curve).  :func:`write_figures` saves them as
PNG plus the options' formats; with ``workers > 1`` the jobs are split by
their cost between this process and forked children (each draws and saves
its share; nothing is pickled), so the figures take about 1/workers of the
time on that many cores.  Dense layers (the spectra images, curves of many
points) are rasterised in SVG/PDF by the figure functions, so a vector file
stays small and quick to write.

Nothing is redrawn that did not change: ``figures.json`` in the output folder
records a key of what the figures were drawn from (the result's numbers and
options, the recording file's size and time, the figure code) and the files
of each figure; processing the same recording with the same options into the
same folder again keeps every figure already there in the wanted formats and
draws only the missing ones (e.g. ``--figure-set all`` after a default run).
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import multiprocessing
import os
import signal
import sys
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from postproc import fullspectrum_plots, orbit_views, plots
from postproc.cluster import can_fork
from postproc.model import PLANES
from postproc.phase import compensate_phase_deg, phasor_phase_deg
from postproc.results import ProcessResult, result_text
from postproc.spectra import Cascade, read_cascade

__all__ = ["DEFAULT_FIGURES", "FIGURE_SETS", "FigureJob", "GALLERY_PANELS", "figure_jobs",
           "warm_up", "write_figures"]

GALLERY_PANELS = 16
"""Most orbits on one gallery page (snapshots evenly spread over the speed range)."""


@dataclass(frozen=True)
class FigureJob:
    """One figure: file stem, how to draw it (``None``: nothing to draw), relative cost
    (about 4 per CPU second of a 600-window recording's figure, to split the jobs
    evenly between processes), whether it is in the default set (:data:`DEFAULT_FIGURES`)."""

    stem: str
    draw: Callable[[], Figure | None]
    cost: float = 1.0
    default: bool = False


def _tag(order: float) -> str:
    return f"{order:g}X".replace(".", "p")


def _planes_with_both(result: ProcessResult) -> list[str]:
    return [p for p, (x, y) in PLANES.items() if x in result.roles and y in result.roles]


def _gallery(result: ProcessResult, plane: str) -> Figure | None:
    rx, ry = PLANES[plane]
    wins = [w for w in result.windows if w.status in ("ok", "warning")
            and math.isfinite(w.speed_hz) and np.isfinite(w.channels[rx].phasors.get(1.0, np.nan))
            and np.isfinite(w.channels[ry].phasors.get(1.0, np.nan))]
    if not wins:
        return None
    if len(wins) > GALLERY_PANELS:
        order = np.argsort([w.speed_hz for w in wins])
        pick = np.unique(np.round(np.linspace(0, len(wins) - 1, GALLERY_PANELS)).astype(int))
        wins = [wins[order[i]] for i in pick]
    return orbit_views.orbit_gallery_figure(
        [w.speed_hz for w in wins], [w.channels[rx].phasors for w in wins],
        [w.channels[ry].phasors for w in wins], plane=plane,
        title=f"1X orbit gallery, {plane} plane — {plots._title(result, '')[3:]}")


def _nx(result: ProcessResult, which: str, plane: str) -> Figure | None:
    ow = result.peak_window if which == "peak" else result.orbit_window
    rx, ry = PLANES[plane]
    if ow is None or rx not in ow["phasors"] or ry not in ow["phasors"]:
        return None
    px, py = ow["phasors"][rx], ow["phasors"][ry]
    if not all(np.isfinite(p.get(o, np.nan)) for p in (px, py) for o in (1.0, 2.0)):
        return None
    what = "largest 1X" if which == "peak" else "fastest clean window"
    return orbit_views.nx_orbit_figure(
        px, py, ow["speed_hz"], x=ow["probes_m"][rx], y=ow["probes_m"][ry], fs=ow["fs"],
        edges_s=ow["edges_s"], plane=plane,
        title=f"{plane} plane, window {ow['index']} at {ow['speed_hz'] * 0.06:.1f} krpm ({what})")


def _clearance(result: ProcessResult, plane: str, clearance_m: float) -> Figure | None:
    cl = result.centerline
    rx, ry = PLANES[plane]
    if cl is None or rx not in cl.position_m or ry not in cl.position_m:
        return None
    x, y = cl.position_m[rx], cl.position_m[ry]
    if not (np.isfinite(x) & np.isfinite(y) & np.isfinite(result.speed_hz)).any():
        return None
    return orbit_views.centerline_clearance_figure(x, y, result.speed_hz, clearance_m,
                                                   plane=plane)


def _polar_speed(result: ProcessResult, plane: str) -> Figure | None:
    curves = {}
    for role in PLANES[plane]:
        if role in result.roles:
            p = result.phasors(role, 1.0)
            comp = compensate_phase_deg(phasor_phase_deg(p), result.zeta_deg[role])
            curves[plots.ROLE_LABEL[role]] = np.abs(p) * np.exp(1j * np.deg2rad(comp))
    if not curves:
        return None
    return orbit_views.polar_speed_figure(
        result.speed_hz, curves, colours={plots.ROLE_LABEL[r]: plots.PLANE_COLOUR[plane]
                                          for r in PLANES[plane]},
        styles={plots.ROLE_LABEL[r]: plots.ROLE_STYLE[r] for r in PLANES[plane]},
        title=f"{plane} plane 1X vs speed (compensated; labels: krpm)")


def _full(read: Callable[[], Cascade | None], plane: str, kind: str) -> Figure | None:
    cas = read()
    if cas is None or plane not in cas.amp:
        return None
    if kind == "cascade":
        return fullspectrum_plots.full_cascade_figure(cas.freq_hz, cas.amp[plane], cas.speed_hz,
                                                      plane=plane)
    return fullspectrum_plots.full_waterfall_figure(cas.freq_hz, cas.amp[plane], cas.time_s,
                                                    cas.speed_hz, plane=plane)


DEFAULT_FIGURES = ("bode_1X", "polar_1X", "waterfall", "fullspectrum_cascade_<Plane>", "subsync",
                   "centerline", "coastdown", "orbit_peak")
"""The figures of every run (``figure_set="default"``), the ones a rotordynamics
engineer reads first: Bode and polar of 1X (of the first order when 1 is not
among the orders), the waterfall of every probe, the full-spectrum cascade of
each plane, sub-synchronous whirl, shaft centerline, coast-down and the orbit
of the window with the largest 1X (the critical speed).  ``figure_set="all"``
adds Bode and polar of the other orders, the cascade of each probe, the
full-spectrum waterfalls, the orbit of the fastest clean window and the orbit
views (gallery, nX orbits, centerline in the clearance, polar with speed labels)."""

FIGURE_SETS = ("default", "all")


def figure_jobs(result: ProcessResult, out_dir: str | Path, figure_set: str = "all"
                ) -> list[FigureJob]:
    """The figures of ``result`` (spectra read from ``out_dir``) in ``figure_set``, report order."""
    if figure_set not in FIGURE_SETS:
        raise ValueError(f"figure set {figure_set!r} is not one of {FIGURE_SETS}")
    out = Path(out_dir)
    orders = result.options.orders
    main = 1.0 if 1.0 in orders else orders[0]
    jobs: list[FigureJob] = []
    for o in orders:
        jobs.append(FigureJob(f"bode_{_tag(o)}", lambda o=o: plots.bode_figure(result, o), 1.4,
                              o == main))
        jobs.append(FigureJob(f"polar_{_tag(o)}", lambda o=o: plots.polar_figure(result, o), 1.2,
                              o == main))
    holder: dict[str, Cascade | None] = {}
    speeds = result.speed_hz[np.isfinite(result.speed_hz)]
    # the one-sided spectra are drawn up to SPECTRA_MAX_ORDER x the top speed: read
    # only those columns (a 0.1 % margin keeps the view exactly as with every column)
    one_sided_top = (plots.SPECTRA_MAX_ORDER * float(speeds.max()) * 1.001 if speeds.size
                     else None)

    def cached(name: str) -> Cascade | None:
        """``out/name`` read once per process (the jobs of one file share it)."""
        if name not in holder:
            path = out / name
            top = one_sided_top if name == "spectra.h5" else None
            holder[name] = (read_cascade(path, max_rows=800, max_freq_hz=top)
                            if path.exists() else None)
        return holder[name]

    spectra = out / "spectra.h5"
    if spectra.exists():
        def cascade() -> Cascade:
            return cached("spectra.h5")

        for role in result.roles:
            jobs.append(FigureJob(f"cascade_{role}",
                                  lambda r=role: plots.cascade_figure(cascade(), r), 1.0))
        jobs.append(FigureJob("waterfall",
                              lambda: plots.waterfall_figure(cascade(), result.roles), 2.2, True))
    planes = _planes_with_both(result)

    def full() -> Cascade | None:
        return cached("fullspectra.h5")

    for plane in planes:
        jobs.append(FigureJob(f"fullspectrum_cascade_{plane}",
                              lambda p=plane: _full(full, p, "cascade"), 0.85, True))
        jobs.append(FigureJob(f"fullspectrum_waterfall_{plane}",
                              lambda p=plane: _full(full, p, "waterfall"), 0.9))
    jobs += [FigureJob("subsync", lambda: plots.subsync_figure(result), 1.0, True),
             FigureJob("centerline", lambda: plots.centerline_figure(result), 1.1, True),
             FigureJob("coastdown", lambda: plots.coastdown_figure(result), 0.4, True),
             FigureJob("orbit_peak", lambda: plots.orbit_figure(result, "peak"), 0.8, True),
             FigureJob("orbit", lambda: plots.orbit_figure(result), 0.85)]
    if 1.0 in orders:
        clearance = result.metadata.get("clearance_m", math.nan)
        clearance = float(clearance) if isinstance(clearance, int | float) else math.nan
        for plane in planes:
            jobs.append(FigureJob(f"orbit_gallery_{plane}",
                                  lambda p=plane: _gallery(result, p), 4.7))
            if 2.0 in orders:
                jobs.append(FigureJob(f"orbit_nx_{plane}_peak",
                                      lambda p=plane: _nx(result, "peak", p), 1.8))
                jobs.append(FigureJob(f"orbit_nx_{plane}_fastest",
                                      lambda p=plane: _nx(result, "fastest", p), 1.8))
            if math.isfinite(clearance) and clearance > 0:
                jobs.append(FigureJob(f"centerline_clearance_{plane}",
                                      lambda p=plane: _clearance(result, p, clearance), 0.8))
            jobs.append(FigureJob(f"polar_speed_{plane}", lambda p=plane: _polar_speed(result, p),
                                  0.9))
    return jobs if figure_set == "all" else [j for j in jobs if j.default]


def _formats(result: ProcessResult) -> tuple[str, ...]:
    formats = tuple(result.options.figure_formats)
    return formats if "png" in formats else ("png", *formats)   # the report shows the PNGs


def _render(jobs: list[FigureJob], out: Path, formats: tuple[str, ...]) -> list[Path]:
    files: list[Path] = []
    for job in jobs:
        fig = job.draw()
        if fig is not None:
            files += plots.save(fig, out, job.stem, formats=formats)
    return files


def _split(jobs: list[FigureJob], n: int) -> list[list[FigureJob]]:
    """``n`` groups of about equal cost (largest first onto the lightest group)."""
    groups: list[list[FigureJob]] = [[] for _ in range(n)]
    load = [0.0] * n
    for job in sorted(jobs, key=lambda j: -j.cost):
        k = load.index(min(load))
        groups[k].append(job)
        load[k] += job.cost
    return groups


def _child(jobs: list[FigureJob], out: Path, formats: tuple[str, ...], conn) -> None:
    # Ctrl-C reaches the whole process group: the parent stops the run, the child
    # must not print a traceback of its own; SIGTERM back to the default (exit)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    conn.send([str(p) for p in _render(jobs, out, formats)])
    conn.close()


def warm_up() -> None:
    """Draw and encode one small figure in memory: fonts, text layout and Agg loaded once.

    A process that will draw figures calls this while it waits for its first
    result (:mod:`postproc.figure_server`), so the first real figure does not
    pay these one-time costs.
    """
    fig = Figure(figsize=(4.0, 3.0))
    ax = fig.add_subplot()
    ax.plot([0.0, 1.0, 2.0], [1.0, 3.0, 2.0], "o-", label="warm-up")
    ax.imshow(np.ones((4, 4), dtype=np.float32), extent=(0.0, 2.0, 1.0, 3.0), aspect="auto")
    ax.set_xlabel("Speed (krpm)")
    ax.set_ylabel("Amplitude (µm 0-pk)")
    ax.set_title("warm-up")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.savefig(io.BytesIO(), format="png", dpi=110, pil_kwargs={"compress_level": 1})


CACHE_FILE = "figures.json"
"""Where :func:`write_figures` records what the figures in a folder were drawn from."""


def figures_key(result: ProcessResult, text: str | None = None) -> str:
    """Hash of everything the figures are drawn from (see the module notes).

    ``text``: :func:`result_text` of ``result`` when the caller has it already
    (serialising 600 windows again costs a few tenths of a second).  The
    figure set and the file formats are not part of the key: they choose
    which files are wanted, not what a figure looks like.
    """
    h = hashlib.sha256()
    h.update((text if text is not None else result_text(result)).encode())
    h.update(repr(replace(result.options, figure_formats=(), figure_set="default")).encode())
    try:
        st = os.stat(result.recording_path)
        h.update(f"{st.st_size}:{st.st_mtime_ns}".encode())
    except OSError:
        h.update(b"no recording file")
    for mod in (plots, fullspectrum_plots, orbit_views, sys.modules[__name__]):
        h.update(Path(mod.__file__).read_bytes())
    return h.hexdigest()


def _cached(out: Path, key: str) -> dict[str, list[str]]:
    """File names per figure stem already drawn in ``out`` from the data of ``key``."""
    try:
        rec = json.loads((out / CACHE_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    drawn = rec.get("figures") if isinstance(rec, dict) and rec.get("key") == key else None
    if not isinstance(drawn, dict):
        return {}
    return {stem: names for stem, names in drawn.items()
            if isinstance(names, list) and all((out / n).is_file() for n in names)}


def write_figures(result: ProcessResult, out_dir: str | Path, *, workers: int = 1,
                  text: str | None = None, meanwhile: Callable[[], None] | None = None
                  ) -> list[Path]:
    """Draw and save the figures of ``result`` into ``out_dir``; returns the files, job order.

    Which figures: ``result.options.figure_set`` (:data:`DEFAULT_FIGURES` or
    all), as PNG plus ``result.options.figure_formats``.  ``workers`` > 1
    forks ``workers − 1`` children to draw their share (POSIX ``fork``;
    elsewhere, or inside a daemon worker, everything is drawn here).  A child
    that fails makes this raise ``RuntimeError``.  A figure already in
    ``out_dir`` in every wanted format, drawn from the same data, is kept, not
    redrawn (:data:`CACHE_FILE`).  ``text``: as in :func:`figures_key`.
    ``meanwhile``: work of this process done while the children draw (the
    tables), before this process draws its own share; an exception from it
    stops the children and propagates.
    """
    out = Path(out_dir)
    key = figures_key(result, text)
    drawn = _cached(out, key)
    jobs = figure_jobs(result, out, result.options.figure_set)
    formats = _formats(result)

    def wanted(stem: str, names: list[str]) -> list[Path]:
        return [out / f"{stem}.{f}" for f in formats if f"{stem}.{f}" in names]

    todo = [j for j in jobs if j.stem not in drawn
            or (drawn[j.stem] and len(wanted(j.stem, drawn[j.stem])) < len(formats))]
    (out / CACHE_FILE).unlink(missing_ok=True)
    written = {p.name for p in _draw_all(todo, out, formats, workers, meanwhile)}
    for job in todo:
        drawn[job.stem] = sorted(n for n in written if n.rsplit(".", 1)[0] == job.stem)
    (out / CACHE_FILE).write_text(json.dumps({"key": key, "figures": drawn}), encoding="utf-8")
    return [p for j in jobs for p in wanted(j.stem, drawn[j.stem])]


def _draw_all(jobs: list[FigureJob], out: Path, formats: tuple[str, ...], workers: int,
              meanwhile: Callable[[], None] | None = None) -> list[Path]:
    n = min(max(int(workers), 1), len(jobs))
    if n <= 1 or not can_fork():
        if meanwhile is not None:
            meanwhile()
        files = _render(jobs, out, formats)
    else:
        groups = _split(jobs, n)
        ctx = multiprocessing.get_context("fork")
        pipes = [ctx.Pipe(duplex=False) for _ in groups[1:]]
        children = [ctx.Process(target=_child, args=(g, out, formats, w), daemon=True)
                    for g, (_, w) in zip(groups[1:], pipes, strict=True)]
        for c, (_, w) in zip(children, pipes, strict=True):
            c.start()
            w.close()   # the child holds the write end: EOF here if it dies
        written: set[str] = set()
        try:
            if meanwhile is not None:
                meanwhile()
            written |= {str(p) for p in _render(groups[0], out, formats)}
            for r, _ in pipes:
                if r.poll(None):
                    try:
                        written |= set(r.recv())
                    except EOFError:
                        pass
        except BaseException:
            for c in children:      # interrupted: the children's figures are not wanted
                c.terminate()
            raise
        finally:
            for c in children:
                c.join()
        bad = [c.exitcode for c in children if c.exitcode != 0]
        if bad:
            raise RuntimeError(f"figure worker(s) failed with exit code(s) {bad}")
        files = [out / f"{j.stem}.{f}" for j in jobs for f in formats
                 if str(out / f"{j.stem}.{f}") in written]
    return files
