"""Full-spectrum cascade and waterfall figures: built from arrays, rendered without pyplot."""

from __future__ import annotations

import io

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg

from postproc.fullspectrum import full_spectrum
from postproc.fullspectrum_plots import _two_sided_pool, full_cascade_figure, full_waterfall_figure

FS = 20_000.0
N = 4_000


def _stack(speeds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(N) / FS
    amps = []
    for s in speeds:
        z = 5e-6 * np.exp(2j * np.pi * s * t) + 1e-6 * np.exp(-2j * np.pi * 0.4 * s * t)
        spec = full_spectrum(z.real, z.imag, FS)
        amps.append(spec.amp)
    return spec.freq_hz, np.stack(amps)


def _png(fig) -> bytes:
    buf = io.BytesIO()
    FigureCanvasAgg(fig).print_png(buf)
    return buf.getvalue()


def test_full_cascade___two_sided_axis_symmetric_with_order_labels_both_sides() -> None:
    speeds = np.linspace(200.0, 1000.0, 30)
    freq, amp = _stack(speeds)
    fig = full_cascade_figure(freq, amp, speeds, plane="Rear")
    ax = fig.axes[0]
    lo, hi = ax.get_xlim()
    assert lo == -hi and hi == 2.5 * 1000.0
    texts = {t.get_text() for t in ax.texts}
    assert {"1X", "−1X", "0.5X", "−0.5X", "2X", "−2X"} <= texts
    assert "backward" in ax.get_xlabel() and "forward" in ax.get_xlabel()
    assert ax.get_ylim() == (200.0 * 0.06, 1000.0 * 0.06)
    assert _png(fig)[:4] == b"\x89PNG"


def test_full_cascade___pooled_columns_keep_peak_heights_on_both_sides() -> None:
    speeds = np.array([500.0, 600.0])
    freq, amp = _stack(speeds)
    fig = full_cascade_figure(freq, amp, speeds, max_bins=100)
    image = fig.axes[0].images[0]
    shown = np.asarray(image.get_array()).reshape(2, -1)
    assert shown.max() == np.float64(amp.max() * 1e6)
    # the backward 0.4X peak (1 µm) survives pooling too (columns: the pooled display bins)
    edges, _ = _two_sided_pool(freq, amp * 1e6, fig.axes[0].get_xlim()[1], 100)
    left = shown[:, (edges[:-1] + edges[1:]) / 2 < 0]
    assert left.max() > 0.9


def test_full_waterfall___time_axis_and_no_speed_without_order_lines() -> None:
    speeds = np.linspace(1000.0, 300.0, 12)
    freq, amp = _stack(speeds)
    fig = full_waterfall_figure(freq, amp, np.arange(12.0), None, plane="Front")
    ax = fig.axes[0]
    assert ax.get_ylabel() == "time (s)" and not ax.texts
    assert _png(fig)[:4] == b"\x89PNG"
    fig = full_waterfall_figure(freq, amp, np.arange(12.0), speeds)
    assert "1X" in {t.get_text() for t in fig.axes[0].texts}


def test_full_cascade___no_speed___says_so() -> None:
    freq, amp = _stack(np.array([500.0]))
    fig = full_cascade_figure(freq, amp, np.array([np.nan]))
    assert fig.axes[0].texts[0].get_text() == "no window with a speed"
