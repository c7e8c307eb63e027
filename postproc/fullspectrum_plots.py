"""Full-spectrum cascade and waterfall figures of one plane (matplotlib object API).

The functions take arrays (a :class:`postproc.fullspectrum.FullSpectrum`'s
``freq_hz`` and a stack of its ``amp`` rows, one row per window) and return
a :class:`matplotlib.figure.Figure`; nothing is computed here beyond sorting
and unit scaling.  The frequency axis is two-sided: **backward** whirl (against
the rotation) left of 0, **forward** right of it (``docs/views.md``).
Order lines are drawn on both sides (solid-dashed forward ``+nX``, dotted
backward ``−nX``); a cascade is against speed, a waterfall against time.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure

from postproc.plots import (
    ORDER_LINES,
    PLANE_COLOUR,
    _norm,
    _order_label,
    cell_edges,
    fixed_layout,
    log_colorbar,
    set_title,
    spectra_image,
)

__all__ = ["full_cascade_figure", "full_waterfall_figure"]


def _two_sided_pool(freq: np.ndarray, amp: np.ndarray, fmax: float, max_bins: int
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Max-pooled display bins over ``[−fmax, fmax]`` (bin edges, amplitudes).

    Groups of ``k`` bins are counted outward from the DC bin, so both sides
    pool alike and a peak narrower than a pixel keeps its height.
    """
    df = float(freq[1] - freq[0])
    k0 = int(np.argmin(np.abs(freq)))
    n_side = min(int(fmax / df), k0, freq.size - 1 - k0)
    k = max(int(np.ceil((2 * n_side + 1) / max_bins)), 1)
    groups = max(n_side // k, 1)
    lo = k0 - groups * k
    hi = k0 + groups * k + k          # the DC group [k0, k0 + k) plus `groups` groups beyond
    lo, hi = max(lo, 0), min(hi, freq.size)
    m = (hi - lo) // k * k
    block = amp[:, lo:lo + m]
    pooled = block.reshape(amp.shape[0], -1, k).max(axis=2) if k > 1 else block
    edges = np.append(freq[lo:lo + m:k], freq[lo + m - 1] + df) - 0.5 * df
    return edges, pooled


def _fmax(freq: np.ndarray, speed_hz: np.ndarray, max_order: float) -> float:
    s = speed_hz[np.isfinite(speed_hz)]
    top = max_order * float(s.max()) if s.size else float(freq[-1])
    return min(top, float(freq[-1]))


def _draw(fig: Figure, ax, freq: np.ndarray, amp: np.ndarray, scale: float, yval: np.ndarray,
          line_speed_hz: np.ndarray, line_y: np.ndarray, fmax: float, orders: Sequence[float],
          unit_label: str, max_bins: int) -> None:
    # pooled first, scaled after: only the displayed band [-fmax, fmax] is converted
    f_edges, pooled = _two_sided_pool(freq, amp, fmax, max_bins)
    mesh = spectra_image(ax, f_edges, cell_edges(yval), pooled.astype(np.float64) * scale,
                         _norm(amp, scale=scale))
    log_colorbar(fig, mesh, ax=ax, label=f"amplitude ({unit_label}, 0-pk radius)", pad=0.01)
    # order labels where the lines are fastest inside the plot (near its top for a cascade)
    ok = np.isfinite(line_speed_hz) & (line_y <= yval.min() + 0.92 * (yval.max() - yval.min()))
    j_top = np.flatnonzero(ok)[np.argmax(line_speed_hz[ok])] if ok.any() else None
    for o in orders:
        for sign, style in ((1.0, "--"), (-1.0, ":")):
            ax.plot(sign * o * line_speed_hz, line_y, style, color="white", lw=0.9, alpha=0.6)
            if j_top is not None and o * line_speed_hz[j_top] < 0.97 * fmax:
                ax.annotate(("" if sign > 0 else "−") + _order_label(o),
                            (sign * o * line_speed_hz[j_top], line_y[j_top]), color="white",
                            fontsize=9, fontweight="bold", ha="center", va="bottom",
                            xytext=(0, 2), textcoords="offset points")
    ax.axvline(0.0, color="white", lw=0.8, alpha=0.8)
    ax.set_xlim(-fmax, fmax)
    ax.set_xlabel("frequency (Hz):  ← backward (against rotation)  |  forward (with rotation) →")
    ax.set_ylim(yval.min(), yval.max())


def full_cascade_figure(freq_hz: np.ndarray, amp: np.ndarray, speed_hz: np.ndarray, *,
                        plane: str = "Front", scale: float = 1e6, unit_label: str = "µm",
                        orders: Sequence[float] = ORDER_LINES, max_order: float = 2.5,
                        max_bins: int = 900, title: str = "") -> Figure:
    """Full-spectrum cascade: two-sided spectra of one plane stacked against speed (krpm).

    Parameters
    ----------
    freq_hz
        Two-sided ascending bin frequencies (``FullSpectrum.freq_hz``).
    amp
        ``(windows, bins)`` amplitudes in the input's units (e.g. m).
    speed_hz
        Speed of each window (NaN rows are left out).
    plane
        Plane name for the title and colour.
    scale, unit_label
        Display scaling of ``amp`` (default m → µm).
    orders
        Order lines drawn at ±n·speed.
    max_order
        Frequency axis limit in orders of the top speed.
    max_bins
        Display columns (spectra are max-pooled so narrow peaks stay visible).
    """
    fig = Figure(figsize=(10.0, 6.5))
    ax = fig.subplots()
    fixed_layout(fig, left=0.75, right=0.2, bottom=0.55, top=0.4)
    spd = np.asarray(speed_hz, dtype=np.float64)
    ok = np.isfinite(spd)
    order = np.argsort(spd[ok], kind="stable")
    s = spd[ok][order]
    a = np.asarray(amp)[np.flatnonzero(ok)[order]]
    if s.size:
        fmax = _fmax(freq_hz, s, max_order)
        line = np.linspace(0.0, s.max() * 1.02, 60)
        _draw(fig, ax, freq_hz, a, scale, s * 0.06, line, line * 0.06, fmax, orders, unit_label,
              max_bins)
    else:
        ax.text(0.5, 0.5, "no window with a speed", ha="center", transform=ax.transAxes)
    ax.set_ylabel("speed (krpm)")
    set_title(ax, title or f"Full-spectrum cascade, {plane} plane (X + iY)",
              color=PLANE_COLOUR.get(plane, "black"))
    return fig


def full_waterfall_figure(freq_hz: np.ndarray, amp: np.ndarray, time_s: np.ndarray,
                          speed_hz: np.ndarray | None = None, *, plane: str = "Front",
                          scale: float = 1e6, unit_label: str = "µm",
                          orders: Sequence[float] = ORDER_LINES, max_order: float = 2.5,
                          max_bins: int = 900, title: str = "") -> Figure:
    """Full-spectrum waterfall: two-sided spectra of one plane stacked against time (s).

    Parameters as :func:`full_cascade_figure`, with ``time_s`` per window;
    ``speed_hz`` (optional, per window) draws the order lines.
    """
    fig = Figure(figsize=(10.0, 6.5))
    ax = fig.subplots()
    fixed_layout(fig, left=0.75, right=0.2, bottom=0.55, top=0.4)
    t = np.asarray(time_s, dtype=np.float64)
    order = np.argsort(t, kind="stable")
    t = t[order]
    a = np.asarray(amp)[order]
    spd = (np.full(t.size, np.nan) if speed_hz is None
           else np.asarray(speed_hz, dtype=np.float64)[order])
    if t.size:
        fmax = _fmax(freq_hz, spd, max_order)
        _draw(fig, ax, freq_hz, a, scale, t, spd, t, fmax,
              orders if speed_hz is not None else (), unit_label, max_bins)
    else:
        ax.text(0.5, 0.5, "no windows", ha="center", transform=ax.transAxes)
    ax.set_ylabel("time (s)")
    set_title(ax, title or f"Full-spectrum waterfall, {plane} plane (X + iY)",
              color=PLANE_COLOUR.get(plane, "black"))
    return fig
