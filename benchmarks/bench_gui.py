"""GUI frame rate while recording, and CPU use of the whole app, on the simulated rig.

The real window (offscreen) runs on the mock backend at real time, recording
the coast-down to a temporary HDF5 file with speed-step snapshots on.  Each main
view is brought to the front in turn and measured for ``--seconds``:

* **fps** — repaints of the view's plot canvas per second, each one showing
  new data (the sampled traces scroll at the live worker's 25 Hz; spectra,
  Bode, cascade and centerline change when a new DAQ block has been analysed);
* **states/s** — new LiveStates copied into the view per second; the history
  views (Bode, centerline) redraw only when a point was added, so their fps is
  the rate of new points (one per analysed DAQ block at most);
* **GUI ms** — CPU time of the GUI thread per frame (copy + render), and the
  frame rate it would sustain with a core to itself ("sustain" = 1000 / GUI ms;
  this figure does not depend on how loaded the shared machine is);
* **live ms** — CPU time of the live-computation thread per LiveState;
* CPU of the process (all threads) in % of one core, and per thread
  (GUI, reader, recorder, live) from ``psutil``.

Ratios are printed against the target (20 fps) and against wall time, so the
noise of the shared machine cancels.

::

    .venv/bin/python benchmarks/bench_gui.py            # 5 s per view
    .venv/bin/python benchmarks/bench_gui.py --seconds 10 --speed 1
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TARGET_FPS = 20.0


def measure(
    seconds: float = 5.0,
    speed: float = 1.0,
    views: list[str] | None = None,
    *,
    block_s: float | None = None,
    refresh_ms: int = 30,
) -> dict:
    """Run the window recording the mock coast-down; return fps/CPU per view.

    ``block_s``: DAQ block length (the number of new windows per second is
    bounded by the reads per second, 1 / block_s).
    """
    import psutil
    from PySide6 import QtCore, QtWidgets

    from rigdaq.gui.app import build_world, make_window, parser
    from rigdaq.gui.main_window import VIEW_NAMES
    from rigdaq.settings import AppSettings

    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication([])
    # compile the simulated rig's kernels before the clock starts: the mock backend
    # paces itself from when it opens, and would rush through the first seconds
    from hardware_mock import SimulatedRig

    SimulatedRig("coastdown").read(0, 1000)
    tmp = Path(tempfile.mkdtemp(prefix="rigdaq-bench-"))
    settings = AppSettings()
    settings.saving.folder = str(tmp)
    if block_s is not None:
        settings.daq.block_s = block_s
    world = build_world(
        parser().parse_args(["--backend", "mock", "--scenario", "coastdown",
                             "--speed", str(speed)]),
        settings=settings,
    )
    world.settings_path = None
    window = make_window(world, refresh_ms=refresh_ms)
    window.resize(1400, 860)
    window.show()
    window.start_acquisition(restart=False)

    class PaintCounter(QtCore.QObject):
        def __init__(self) -> None:
            super().__init__()
            self.count = 0

        def eventFilter(self, obj, event):  # noqa: N802 - Qt API
            if event.type() == QtCore.QEvent.Type.Paint:
                self.count += 1
            return False

    def pump(s: float) -> None:
        end = time.monotonic() + s
        while time.monotonic() < end:
            app.processEvents(QtCore.QEventLoop.ProcessEventsFlag.AllEvents, 5)
            time.sleep(0.001)

    proc = psutil.Process()
    # warm up: the first blocks can take a while (numba compiles the rig's kernel once)
    deadline = time.monotonic() + 120.0
    while window.live.n_computed < 10 and time.monotonic() < deadline:
        pump(0.1)
    path = window.start_recording()
    results = {"file": str(path), "views": {}}
    try:
        for name in views or list(VIEW_NAMES):
            window.show_view(name)
            view = window.views[name]
            canvas = view.layout_widget.viewport()
            counter = PaintCounter()
            canvas.installEventFilter(counter)
            pump(0.5)
            counter.count = 0
            f0 = window.frames
            n0 = window.live.n_computed
            h0 = window.live.latest().history.n_points
            threads0 = {t.id: t.user_time + t.system_time for t in proc.threads()}
            cpu0 = proc.cpu_times()
            t0 = time.perf_counter()
            pump(seconds)
            dt = time.perf_counter() - t0
            cpu1 = proc.cpu_times()
            threads1 = {t.id: t.user_time + t.system_time for t in proc.threads()}
            canvas.removeEventFilter(counter)
            names = {t.native_id: t.name for t in threading.enumerate()}
            per_thread: dict[str, float] = {}
            for tid, tot in threads1.items():
                label = names.get(tid, "other (Qt/numba/BLAS)")
                if label == "MainThread":
                    label = "GUI (main)"
                per_thread[label] = per_thread.get(label, 0.0) + (tot - threads0.get(tid, 0.0))
            gui_cpu = per_thread.get("GUI (main)", 0.0)
            live_cpu = per_thread.get("rigdaq-live", 0.0)
            n_comp = window.live.n_computed - n0
            results["views"][name] = {
                "hist_per_s": (window.live.latest().history.n_points - h0) / dt,
                "fps": counter.count / dt,
                "gui_ms_per_frame": 1e3 * gui_cpu / max(counter.count, 1),
                "live_ms_per_state": 1e3 * live_cpu / max(n_comp, 1),
                "states_per_s": (window.frames - f0) / dt,
                "computed_per_s": (window.live.n_computed - n0) / dt,
                "cpu_pct": 100.0 * ((cpu1.user - cpu0.user) + (cpu1.system - cpu0.system)) / dt,
                "threads_pct": {k: 100.0 * v / dt for k, v in sorted(per_thread.items())},
            }
        st = window.engine.status()
        results["gaps"] = len(st.gaps)
        results["recorded_s"] = st.recording_s
        results["compute_ms"] = 1e3 * window.live.latest().compute_s
        results["block_s"] = settings.daq.block_s
    finally:
        window.shutdown()
        window.close()
    return results


#: views whose content is the coast-down history: they change once per new point
HISTORY_VIEWS = ("Bode", "Centerline")


def _report(title: str, r: dict) -> float:
    print(title)
    print(f"  {'view':<12} {'fps':>5} {'fps/target':>10} {'states/s':>8} {'GUI ms':>7} "
          f"{'sustain':>7} {'live ms':>7} {'CPU %':>6}  per thread (% of one core)")
    for name, v in r["views"].items():
        threads = ", ".join(f"{k} {p:.0f}" for k, p in v["threads_pct"].items() if p >= 0.5)
        sustain = 1e3 / max(v["gui_ms_per_frame"], 1e-3)
        print(f"  {name:<12} {v['fps']:5.1f} {v['fps'] / TARGET_FPS:10.2f} "
              f"{v['states_per_s']:8.1f} {v['gui_ms_per_frame']:7.1f} {sustain:7.0f} "
              f"{v['live_ms_per_state']:7.1f} {v['cpu_pct']:6.0f}  {threads}")
    live_views = {k: v for k, v in r["views"].items() if k not in HISTORY_VIEWS}
    worst_name = min(live_views, key=lambda k: live_views[k]["fps"])
    worst = live_views[worst_name]["fps"]
    worst_sustain = min(1e3 / max(v["gui_ms_per_frame"], 1e-3) for v in r["views"].values())
    hist = ", ".join(
        f"{k} {r['views'][k]['fps']:.1f} fps for {r['views'][k]['hist_per_s']:.1f} new points/s"
        for k in HISTORY_VIEWS if k in r["views"]
    )
    print(f"  live-signal views: worst {worst:.1f} fps ({worst_name}) = "
          f"{worst / TARGET_FPS:.2f}× the {TARGET_FPS:g} fps target; GUI-thread CPU per frame "
          f"allows {worst_sustain:.0f} fps = {worst_sustain / TARGET_FPS:.1f}× target (any view)")
    print(f"  history views redraw when a point is added: {hist}")
    print(f"  recorded {r['recorded_s']:.1f} s, {r['gaps']} gaps")
    return worst


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="GUI frame rate and CPU while recording")
    p.add_argument("--seconds", type=float, default=5.0, help="measuring time per view")
    p.add_argument("--speed", type=float, default=1.0, help="mock speed (1 = real time)")
    args = p.parse_args(argv)
    print(f"rigdaq GUI while recording the simulated coast-down at {args.speed:g}× real time "
          f"({os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f})")
    data = measure(args.seconds, args.speed)
    worst = _report("1) default settings (0.1 s DAQ blocks = 10 reads/s; live worker every "
                    "40 ms, GUI timer 30 ms):", data)
    fast = measure(args.seconds, args.speed, block_s=0.04)
    worst_fast = _report("2) 0.04 s DAQ blocks (25 reads/s):", fast)
    return 0 if min(worst, worst_fast) >= TARGET_FPS else 1


if __name__ == "__main__":
    sys.exit(main())
