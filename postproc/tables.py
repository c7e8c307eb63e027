"""The CSV tables of ``postproc process``, built column-wise from a :class:`ProcessResult`.

One path for every table: each is a mapping of column name to a column of
values over its rows (NumPy arrays or lists, built vectorised over windows ×
probes × orders), written by :func:`write_table`: floats as ``{:.10g}``
(``nan`` for NaN), booleans as 0/1, integers and strings as they are.  The
columns are documented in ``docs/postproc-process.md``.
"""

from __future__ import annotations

import csv
import itertools
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from postproc.fullspectrum import phasor_components
from postproc.model import PLANES
from postproc.orbit import Ellipse
from postproc.phase import compensate_phase_deg, phasor_phase_deg
from postproc.results import FAIL_FLAGS, PhasorCorrection, ProcessResult, flag_text

__all__ = [
    "BASELINE_COLUMNS",
    "SYNC_COLUMNS",
    "read_csv",
    "sync_table",
    "write_table",
    "write_tables",
]

SYNC_COLUMNS = ("snapshot", "time_s", "speed_rpm", "channel", "order", "amp_um", "phase_deg",
                "phase_comp_deg", "phase_unc_deg", "method", "n_revs", "status", "flag")
BASELINE_COLUMNS = (*SYNC_COLUMNS, "speed_mismatch_rpm", "baseline_speed_rpm", "pairing")
SLOW_ROLL_COLUMNS = (*SYNC_COLUMNS, "slow_roll_amp_um", "slow_roll_phase_deg", "slow_roll_points")

_CHUNK = 4096


def _float_cells(a: np.ndarray) -> list[str]:
    """``{:.10g}`` of every value of the 1-D float array ``a`` (``nan``, ``inf`` as Python writes them).

    Each run of bitwise-equal neighbours is formatted once (the per-window
    columns repeat each window's value for every probe and order) and the
    runs' values in one ``%`` operation, ``%.10g`` being the same conversion
    as ``{:.10g}`` for a float.
    """
    n = a.size
    if n == 0:
        return []
    if a.itemsize in (2, 4, 8):
        bits = np.ascontiguousarray(a).view(f"i{a.itemsize}")
        starts = np.flatnonzero(bits[1:] != bits[:-1]) + 1
        starts = np.concatenate(([0], starts))
    else:
        starts = np.arange(n)
    vals = a[starts].tolist()
    text = ("%.10g\0" * len(vals)) % tuple(vals)
    cells = text.split("\0")[:-1]
    if len(vals) == n:
        return cells
    runs = np.diff(np.append(starts, n))
    return np.repeat(np.array(cells, dtype=object), runs).tolist()


def _cells(values: Any) -> list[Any]:
    """One column's cells as the csv writer should see them."""
    a = np.asarray(values)
    if a.dtype == bool:
        return a.astype(np.int64).tolist()
    if a.dtype.kind == "f":
        return _float_cells(a.ravel())
    return a.tolist()


def write_table(path: str | Path, table: Mapping[str, Any]) -> Path:
    """Write ``table`` (column -> values, all of one length) as CSV; returns the path."""
    path = Path(path)
    cols = [_cells(v) for v in table.values()]
    n = {len(c) for c in cols}
    if len(n) > 1:
        raise ValueError(f"{path.name}: columns of different lengths {sorted(n)}")
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(table.keys())
        rows = zip(*cols, strict=True)
        while chunk := list(itertools.islice(rows, _CHUNK)):
            w.writerows(chunk)
    return path


def read_csv(path: str | Path) -> list[dict[str, str]]:
    """Read a table written by :func:`write_table` (strings; convert as needed)."""
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


# --------------------------------------------------------------------------- per-window columns


def _window_cols(result: ProcessResult, per: int) -> dict[str, Any]:
    """snapshot, time_s, speed_rpm of every window, each repeated ``per`` times."""
    w = result.windows
    return {
        "snapshot": np.repeat(np.array([x.index for x in w], dtype=np.int64), per),
        "time_s": np.repeat(result.time_s, per),
        "speed_rpm": np.repeat(result.speed_hz * 60.0, per),
    }


def _phasor_cube(result: ProcessResult, source: PhasorCorrection | None = None) -> np.ndarray:
    """``(n_windows, n_roles, n_orders)`` phasors (or the corrected ones of ``source``)."""
    nw, nr, no = len(result.windows), len(result.roles), len(result.options.orders)
    if source is not None:
        cube = np.full((nw, nr, no), np.nan + 0j)
        for j, r in enumerate(result.roles):
            if r in source.phasors:
                cube[:, j, :] = source.phasors[r]
        return cube
    return np.array([[[w.channels[r].phasors[o] for o in result.options.orders]
                      for r in result.roles] for w in result.windows],
                    dtype=np.complex128).reshape(nw, nr, no)


def sync_table(result: ProcessResult, source: PhasorCorrection | None = None) -> dict[str, Any]:
    """``sync.csv``: one row per window × probe × order (``source``: corrected phasors)."""
    roles, orders = result.roles, result.options.orders
    nr, no = len(roles), len(orders)
    p = _phasor_cube(result, source).ravel()
    ph = phasor_phase_deg(p)
    zeta = np.tile(np.repeat([result.zeta_deg[r] for r in roles], no), len(result.windows))
    flags = [flag_text(w.flags + w.channels[r].flags,
                       "; ".join(filter(None, [w.message, w.channels[r].message])))
             for w in result.windows for r in roles]
    n = p.size
    raw = _phasor_cube(result).ravel() if source is not None else p
    unc = np.array([[[w.channels[r].phase_unc.get(o, np.nan) for o in orders] for r in roles]
                    for w in result.windows], dtype=np.float64).reshape(-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        # a corrected phasor carries the test window's spread in metres (u·|P|)
        unc = unc * np.abs(raw) / np.abs(p) if source is not None else unc
    return {
        **_window_cols(result, nr * no),
        "channel": np.tile(np.repeat(np.array(roles, dtype=object), no), len(result.windows)),
        "order": np.tile(np.array(orders, dtype=np.float64), len(result.windows) * nr),
        "amp_um": np.abs(p) * 1e6,
        "phase_deg": ph,
        "phase_comp_deg": compensate_phase_deg(ph, zeta) if n else np.zeros(0),
        "phase_unc_deg": np.degrees(unc),
        "method": [result.options.method] * n,
        "n_revs": np.repeat(np.array([w.n_revs for w in result.windows], dtype=np.int64), nr * no),
        "status": np.repeat(np.array([w.status for w in result.windows], dtype=object), nr * no),
        "flag": np.repeat(np.array(flags, dtype=object), no),
    }


def major_table(result: ProcessResult) -> dict[str, Any]:
    """``major_axis.csv``: one row per window × plane × order."""
    orders = result.options.orders
    planes = [(pl, rx, ry) for pl, (rx, ry) in PLANES.items()
              if rx in result.roles and ry in result.roles]
    no, npl = len(orders), len(planes)
    nw = len(result.windows)
    shape = (nw, npl, no)
    major, minor, angle, prec = (np.full(shape, np.nan) for _ in range(4))
    for j, (pl, _, _) in enumerate(planes):
        e = result.ellipses(pl)
        major[:, j], minor[:, j], angle[:, j], prec[:, j] = e.major, e.minor, e.angle_rad, e.precession
    flags = [flag_text(w.flags + w.channels[rx].flags + w.channels[ry].flags, w.message)
             for w in result.windows for _, rx, ry in planes]
    ok = np.isfinite(major)
    direction = np.where(ok, Ellipse(major, minor, prec, angle).direction, "").astype(object)
    fwd, bwd = np.full(shape, np.nan), np.full(shape, np.nan)
    for j, (_, rx, ry) in enumerate(planes):
        px = np.array([[w.channels[rx].phasors[o] for o in orders] for w in result.windows],
                      dtype=np.complex128).reshape(nw, no)
        py = np.array([[w.channels[ry].phasors[o] for o in orders] for w in result.windows],
                      dtype=np.complex128).reshape(nw, no)
        fwd[:, j], bwd[:, j] = phasor_components(px, py)
    return {
        **_window_cols(result, npl * no),
        "plane": np.tile(np.repeat(np.array([p[0] for p in planes], dtype=object), no), nw),
        "order": np.tile(np.array(orders, dtype=np.float64), nw * npl),
        "major_um": (major * 1e6).ravel(),
        "minor_um": np.where(ok, minor * 1e6, np.nan).ravel(),
        "precession": direction.ravel(),
        "major_angle_deg": np.where(ok, np.degrees(angle), np.nan).ravel(),
        "forward_um": (fwd * 1e6).ravel(),
        "backward_um": (bwd * 1e6).ravel(),
        "flag": np.repeat(np.array(flags, dtype=object), no),
    }


def centerline_table(result: ProcessResult) -> dict[str, Any]:
    """``centerline.csv``: one row per window × plane (mean and normalised positions)."""
    cl = result.centerline
    planes = [] if cl is None else [(pl, rx, ry) for pl, (rx, ry) in PLANES.items()
                                    if rx in cl.position_m and ry in cl.position_m]
    nw, npl = len(result.windows), len(planes)
    if cl is None or not planes:
        return {c: [] for c in ("snapshot", "time_s", "speed_rpm", "plane", "x_um", "y_um",
                                "x_norm_um", "y_norm_um", "is_reference", "flag")}

    def col(d: dict[str, np.ndarray], axis: int) -> np.ndarray:
        return np.stack([d[p[1 + axis]] for p in planes], axis=1).ravel() * 1e6

    keep = ("clipped", "nan_samples")
    return {
        **_window_cols(result, npl),
        "plane": np.tile(np.array([p[0] for p in planes], dtype=object), nw),
        "x_um": col(cl.position_m, 0), "y_um": col(cl.position_m, 1),
        "x_norm_um": col(cl.normalised_m, 0), "y_norm_um": col(cl.normalised_m, 1),
        "is_reference": np.repeat(np.arange(nw) == cl.reference, npl),
        "flag": [flag_text([f for f in w.channels[rx].flags + w.channels[ry].flags if f in keep], "")
                 for w in result.windows for _, rx, ry in planes],
    }


def subsync_table(result: ProcessResult) -> dict[str, Any]:
    """``subsync.csv``: one row per window × probe (largest sub-synchronous peak)."""
    roles, nw = result.roles, len(result.windows)
    thr = result.options.subsync_threshold_um
    cols = [result.subsync(r) for r in roles]

    def stack(k: int) -> np.ndarray:
        return np.stack([c[k] for c in cols], axis=1).ravel() if cols else np.zeros(0)

    amp_um = stack(1) * 1e6
    keep = ("no_speed", "stuck_tach", "no_tach_channel", "nan_samples", "clipped")
    with np.errstate(invalid="ignore"):
        above = np.isfinite(amp_um) & (amp_um > thr)
    # the plane's full-spectrum peak (x + iy), repeated on both probes of the plane
    plane_of = {r: pl for pl, pair in PLANES.items() for r in pair}
    by_plane = {pl: result.whirl_direction(pl) for pl in {plane_of[r] for r in roles}}
    nan = np.full(nw, np.nan)
    empty = [""] * nw

    def plane_col(k: int, fill: Any) -> list[Any]:
        cols_p = [by_plane[plane_of[r]][k] if _both(result, plane_of[r]) else fill
                  for r in roles]
        return [c[i] for i in range(nw) for c in cols_p]

    return {
        **_window_cols(result, len(roles)),
        "channel": np.tile(np.array(roles, dtype=object), nw),
        "peak_hz": stack(0), "amp_um": amp_um, "whirl_ratio": stack(2),
        "above_threshold": above,
        "plane": np.tile(np.array([plane_of[r] for r in roles], dtype=object), nw),
        "whirl_direction": plane_col(3, empty),
        "full_peak_hz": np.array(plane_col(0, nan), dtype=np.float64),
        "forward_um": np.array(plane_col(1, nan), dtype=np.float64) * 1e6,
        "backward_um": np.array(plane_col(2, nan), dtype=np.float64) * 1e6,
        "flag": [flag_text([f for f in w.flags + w.channels[r].flags if f in keep], "")
                 for w in result.windows for r in roles],
    }


def _both(result: ProcessResult, plane: str) -> bool:
    rx, ry = PLANES[plane]
    return rx in result.roles and ry in result.roles


def coastdown_table(result: ProcessResult) -> dict[str, Any]:
    """``coastdown.csv``: the speed of every window with the fitted speed."""
    fit = result.coastdown
    ok = fit is not None and fit.ok
    t, s = result.time_s, result.speed_hz
    fitted = fit.speed_hz(t) * 60.0 if ok and t.size else np.full(t.size, np.nan)
    keep = ("no_speed", "stuck_tach", "no_tach_channel")
    in_fit = (np.zeros(t.size, dtype=bool) if not ok
              else (fit.t0_s <= t) & (t <= fit.t_end_s) & np.isfinite(s))
    return {
        **_window_cols(result, 1),
        "speed_change_rpm": np.array([w.speed_change_hz for w in result.windows]) * 60.0,
        "speed_method": [w.speed_method for w in result.windows],
        "fit_rpm": fitted, "in_fit": in_fit,
        "flag": [flag_text([f for f in w.flags if f in keep], "") for w in result.windows],
    }


def coastdown_fit_table(result: ProcessResult) -> dict[str, Any]:
    """``coastdown_fit.csv``: the fit (one row)."""
    fit = result.coastdown
    return {"n0_rpm": [fit.n0_hz * 60], "tau_s": [fit.tau_s], "tau_std_s": [fit.tau_std_s],
            "t0_s": [fit.t0_s], "t_end_s": [fit.t_end_s], "n_points": [fit.n_points],
            "rms_residual_rpm": [fit.rms_residual_hz * 60], "ok": [fit.ok],
            "message": [fit.message]}


def whirl_table(result: ProcessResult) -> dict[str, Any]:
    """``subsync_events.csv``: each stretch of sub-synchronous vibration above the threshold."""
    ev = [(r, e) for r, evs in result.whirl.items() for e in evs]
    return {
        "channel": [r for r, _ in ev],
        "onset_rpm": np.array([e.onset_rpm for _, e in ev], dtype=np.float64),
        "end_rpm": np.array([e.end_rpm for _, e in ev], dtype=np.float64),
        "onset_time_s": np.array([e.onset_time_s for _, e in ev], dtype=np.float64),
        "end_time_s": np.array([e.end_time_s for _, e in ev], dtype=np.float64),
        "peak_amp_um": np.array([e.peak_amp * 1e6 for _, e in ev], dtype=np.float64),
        "open_start": np.array([e.open_start for _, e in ev], dtype=bool),
        "open_end": np.array([e.open_end for _, e in ev], dtype=bool),
        "threshold_um": np.full(len(ev), result.options.subsync_threshold_um),
    }


def baseline_table(result: ProcessResult) -> dict[str, Any]:
    """``sync_minus_baseline.csv``: the columns of ``sync.csv`` after baseline subtraction."""
    corr = result.baseline
    roles = tuple(r for r in result.roles if corr is not None and r in corr.match)
    sub = _subset(result, roles)
    t = sync_table(sub, corr)
    nw, no = len(result.windows), len(result.options.orders)
    shape = (nw, len(roles), no)
    mism, used = np.full(shape, np.nan), np.full(shape, np.nan)
    meth = np.full(shape, "refused", dtype=object)
    why = np.full(shape, "", dtype=object)
    for j, r in enumerate(roles):
        for k, o in enumerate(result.options.orders):
            m = corr.match[r].get(o)
            if m is not None:
                mism[:, j, k], used[:, j, k] = m.mismatch_rpm, m.base_speed_rpm
                meth[:, j, k], why[:, j, k] = m.method, m.reason
    flags = []
    for i, w in enumerate(result.windows):
        for j, r in enumerate(roles):
            c = w.channels[r]
            base_flags = w.flags + c.flags
            base_msg = "; ".join(filter(None, [w.message, c.message]))
            for k in range(no):
                f, msg = base_flags, base_msg
                if meth[i, j, k] == "refused" and not (set(f) & FAIL_FLAGS):
                    f = ["no_baseline"] + f
                    msg = "; ".join(filter(None, [why[i, j, k], msg]))
                if corr.rate_note:
                    f = f + ["baseline_rate"]
                    msg = "; ".join(filter(None, [msg, corr.rate_note]))
                flags.append(flag_text(f, msg))
    t["flag"] = flags
    t["speed_mismatch_rpm"] = mism.ravel()
    t["baseline_speed_rpm"] = used.ravel()
    t["pairing"] = meth.ravel()
    return _sorted(t)


def slow_roll_table(result: ProcessResult) -> dict[str, Any]:
    """``sync_slow_roll.csv``: the columns of ``sync.csv`` after slow-roll compensation."""
    corr = result.slow_roll
    t = sync_table(result, corr)
    roles, orders = result.roles, result.options.orders
    ref = [[corr.reference[r][o] for o in orders] for r in roles]
    sr = np.array([[p for p, _ in row] for row in ref], dtype=np.complex128).ravel()
    npts = np.array([[n for _, n in row] for row in ref], dtype=np.int64).ravel()
    nw = len(result.windows)
    missing = {(r, o) for r in roles for o in orders if corr.reference[r][o][1] == 0}
    if missing:
        flags = []
        for w in result.windows:
            for r in roles:
                c = w.channels[r]
                msg = "; ".join(filter(None, [w.message, c.message]))
                for o in orders:
                    extra = ["no_slow_roll"] if (r, o) in missing else []
                    flags.append(flag_text(w.flags + c.flags + extra, msg))
        t["flag"] = flags
    t["slow_roll_amp_um"] = np.tile(np.abs(sr) * 1e6, nw)
    t["slow_roll_phase_deg"] = np.tile(phasor_phase_deg(sr), nw)
    t["slow_roll_points"] = np.tile(npts, nw)
    return _sorted(t)


def _subset(result: ProcessResult, roles: tuple[str, ...]) -> ProcessResult:
    from dataclasses import replace

    return replace(result, roles=roles)


def _sorted(t: dict[str, Any]) -> dict[str, Any]:
    """Rows in (snapshot, channel, order) order, as the corrected tables are documented."""
    n = len(t["snapshot"])
    if n == 0:
        return t
    key = np.lexsort((np.asarray(t["order"], dtype=np.float64),
                      np.asarray(t["channel"], dtype=str), np.asarray(t["snapshot"])))
    return {c: np.asarray(v, dtype=object if not isinstance(v, np.ndarray) else v.dtype)[key]
            for c, v in t.items()}


def write_tables(result: ProcessResult, out_dir: str | Path) -> list[Path]:
    """Write every CSV table of ``result`` into ``out_dir``; returns the paths."""
    out = Path(out_dir)
    files = [
        write_table(out / "sync.csv", sync_table(result)),
        write_table(out / "major_axis.csv", major_table(result)),
        write_table(out / "centerline.csv", centerline_table(result)),
        write_table(out / "subsync.csv", subsync_table(result)),
        write_table(out / "coastdown.csv", coastdown_table(result)),
    ]
    if result.coastdown is not None:
        files.append(write_table(out / "coastdown_fit.csv", coastdown_fit_table(result)))
    files.append(write_table(out / "subsync_events.csv", whirl_table(result)))
    if result.baseline is not None or result.baseline_requested:
        files.append(write_table(out / "sync_minus_baseline.csv", baseline_table(result)
                                 if result.baseline is not None else dict.fromkeys(BASELINE_COLUMNS, [])))
    if result.options.slow_roll_rpm is not None and result.slow_roll is not None:
        files.append(write_table(out / "sync_slow_roll.csv", slow_roll_table(result)))
    return files
