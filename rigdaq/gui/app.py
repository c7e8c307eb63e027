"""Build the world of the ``rigdaq`` GUI and run it.

Here — and only here — the settings are loaded, the backend is chosen (the NI
card when its driver and device are present, else the simulated rig running
the coast-down), and the engine, the live model, the calibration store and
the factory of the calibration wizard are made and handed to
:class:`rigdaq.gui.main_window.MainWindow`.

::

    rigdaq                                   # NI card if present, else simulated rig
    rigdaq gui --backend mock --scenario dwell
    rigdaq gui --backend replay --replay run_0001.h5
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from calibration.records import CalibrationStore
from rigdaq.settings import AppSettings, SettingsError, default_config_path, push_gain_to_settings


@dataclass
class World:
    """Everything the window is given (returned by :func:`build_world`)."""

    settings: AppSettings
    settings_path: Path | None
    engine: Any
    live: Any
    calibration_store: CalibrationStore
    make_engine: Any
    notice: str = ""
    make_calibration_wizard: Callable[..., Any] | None = None


def calibration_wizard_factory(store: CalibrationStore) -> Callable[..., Any]:
    """The window's "Calibrate a probe…": the calibration wizard composed over the running rig.

    The returned callable takes ``engine`` (the running acquisition engine),
    ``settings`` (the settings in use), ``on_gain`` (called with the channel
    name after an accepted gain was set) and ``parent``, and returns a
    :class:`calibration.gui.CalibrationWizard` that reads its DAQ-method
    volts from the engine (:class:`rigdaq.probe_calibration.EngineVoltageSource`),
    keeps its records in ``store`` and puts an accepted gain into the settings
    in use (:func:`rigdaq.settings.push_gain_to_settings`), so the live views
    and the next acquisition use it; the window saves the settings as usual.
    """

    def make(*, engine: Any, settings: AppSettings, on_gain: Callable[[str], None],
             parent: Any = None) -> Any:
        from calibration.gui import CalibrationWizard
        from calibration.session import CalibrationSession
        from rigdaq.probe_calibration import EngineVoltageSource

        known = {c.name for c in settings.channels}
        names = [c.name for c in engine.channels if c.role != "tach" and c.name in known]
        if not names:
            raise ValueError("no probe channel of the settings is being acquired")
        source = EngineVoltageSource(engine, names[0])

        def pusher(record: Any, channel: str) -> str:
            text = push_gain_to_settings(record, channel, settings=settings)
            on_gain(channel)
            return text

        session = CalibrationSession(probe_id=settings.channel(names[0]).probe_id,
                                     operator=settings.metadata.operator)
        return CalibrationWizard(store, source=source, on_channel=source.select_channel,
                                 pusher=pusher, channels=names, session=session, parent=parent)

    return make


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rigdaq gui", description="The live acquisition window.")
    p.add_argument("--backend", choices=("mock", "nidaqmx", "replay"), default=None,
                   help="sample source (default: nidaqmx if the NI driver and device are "
                        "present, else the simulated rig running 'coastdown')")
    p.add_argument("--scenario", default="coastdown", help="mock: scenario of the simulated rig")
    p.add_argument("--replay", type=Path, default=None, help="replay: recording to play back")
    p.add_argument("--fast", action="store_true", help="mock/replay: as fast as possible")
    p.add_argument("--speed", type=float, default=None,
                   help="mock/replay: speed factor (1 = real time)")
    p.add_argument("--config", type=Path, default=None, help="settings file")
    p.add_argument("--headless-seconds", type=float, default=None, metavar="S",
                   help="run without a screen for S seconds (Qt offscreen), recording, then save a "
                        "screenshot of each view and exit; the default when no display is found")
    p.add_argument("--screenshots", type=Path, default=Path("rigdaq-headless"), metavar="DIR",
                   help="headless run: folder for the screenshots and the recording")
    return p


#: main views grabbed by a headless run
HEADLESS_VIEWS = ("Time traces", "Spectra", "Orbits", "Bode", "Cascade", "Centerline")


def no_display() -> bool:
    """True on Linux without an X11 or Wayland display (and no Qt platform chosen)."""
    return (
        sys.platform.startswith("linux")
        and not os.environ.get("QT_QPA_PLATFORM")
        and not os.environ.get("DISPLAY")
        and not os.environ.get("WAYLAND_DISPLAY")
    )


def build_world(
    args: argparse.Namespace, *, settings: AppSettings | None = None, live_kwargs: dict | None = None
) -> World:
    """Load settings, choose and build the backend, engine, live model, calibration store."""
    from rigdaq.backends import default_backend_name, open_backend
    from rigdaq.engine import AcquisitionEngine
    from rigdaq.live import LiveModel

    notice = ""
    path = args.config if args.config is not None else default_config_path()
    if settings is None:
        try:
            settings = AppSettings.load(path)
        except SettingsError as exc:
            notice = f"settings not loaded ({exc}); using the defaults"
            settings = AppSettings()
    problems = settings.validate()
    if problems:
        notice = "settings invalid (" + "; ".join(f"{f}: {m}" for f, m in problems) + \
            "); using the defaults"
        settings = AppSettings()
    name = args.backend
    if name is None:
        name, why = default_backend_name(settings)
        if name == "mock":
            notice = (notice + "; " if notice else "") + f"no NI device ({why}): simulated rig"

    def make_engine(s: AppSettings) -> Any:
        backend = open_backend(
            name, s, scenario=args.scenario, replay=args.replay, fast=args.fast,
            speed=args.speed,
        )
        return AcquisitionEngine(backend, s)

    engine = make_engine(settings)
    live = LiveModel(
        engine,
        settings.tach,
        max_speed_krpm=max(10.0, math.ceil(settings.target_speed_krpm * 1.1)),
        **(live_kwargs or {}),
    )
    store = CalibrationStore()
    return World(settings, path, engine, live, store, make_engine, notice,
                 calibration_wizard_factory(store))


def make_window(world: World, **kwargs: Any) -> Any:
    """The main window over ``world`` (acquisition not started)."""
    from rigdaq.gui.main_window import MainWindow

    window = MainWindow(
        world.engine,
        world.live,
        world.settings,
        settings_path=world.settings_path,
        calibration_store=world.calibration_store,
        restart_engine=world.make_engine,
        calibration_wizard=world.make_calibration_wizard,
        **kwargs,
    )
    if world.notice:
        window.statusBar().showMessage(world.notice)
    return window


def main(argv: Sequence[str] | None = None) -> int:
    """Run the GUI until its window is closed; returns the exit code."""
    args = parser().parse_args(list(argv) if argv is not None else None)
    if args.headless_seconds is None and no_display():
        args.headless_seconds = 30.0
        if args.speed is None and args.backend in (None, "mock") and not args.fast:
            args.speed = 4.0  # spin-up and coast-down past the critical in the 30 s
        print(
            "rigdaq: no display found (DISPLAY and WAYLAND_DISPLAY are unset), so the window "
            f"runs offscreen for {args.headless_seconds:g} s, records, and saves a screenshot of "
            f"each view to {args.screenshots}/. On a desktop (or with ssh -X, or xvfb-run) "
            "the window opens normally.",
            file=sys.stderr,
        )
    if args.headless_seconds is not None:
        os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
        return _run_headless(args)
    from PySide6 import QtCore, QtWidgets

    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(sys.argv[:1])
    world = build_world(args)
    window = make_window(world)
    # Ctrl+C in the terminal closes the window the normal way (engine stopped, file closed)
    previous = signal.getsignal(signal.SIGINT)
    signal.signal(signal.SIGINT, lambda *_: QtCore.QTimer.singleShot(0, window.close))
    window.start_acquisition(restart=False)
    window.show()
    try:
        return int(app.exec())
    finally:
        window.shutdown()
        signal.signal(signal.SIGINT, previous)


def _run_headless(args: argparse.Namespace) -> int:
    """The real window offscreen: acquire and record, then grab every view."""
    from PySide6 import QtWidgets

    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(sys.argv[:1])
    out = args.screenshots.resolve()
    out.mkdir(parents=True, exist_ok=True)
    world = build_world(args)
    world.settings.saving.folder = str(out)  # this run only: never saved to the settings file
    world.settings_path = None
    window = make_window(world)
    window.resize(1400, 860)
    window.show()
    window.start_acquisition(restart=False)
    print(f"rigdaq: {world.engine.status().backend_description}", file=sys.stderr)
    t0 = time.monotonic()
    next_report = t0
    try:
        window.start_recording()
        while time.monotonic() - t0 < args.headless_seconds:
            app.processEvents()
            time.sleep(0.005)
            if time.monotonic() >= next_report:
                next_report += 5.0
                st, live = world.engine.status(), window.live.latest()
                speed = f"{live.speed_krpm:6.1f} krpm" if live is not None else "   --- krpm"
                print(f"  {time.monotonic() - t0:5.1f} s  {speed}  {st.recorded_samples:>10d} samples "
                      f"recorded  {len(st.gaps)} gaps", file=sys.stderr)
        window.live.stop()
        for view in HEADLESS_VIEWS:
            window.show_view(view)
            for _ in range(20):
                app.processEvents()
                time.sleep(0.01)
            window._refresh_view(force=True)
            app.processEvents()
            path = out / ("rigdaq_" + view.lower().replace(" ", "_") + ".png")
            window.grab().save(str(path))
            print(f"  saved {path}", file=sys.stderr)
    finally:
        window.shutdown()
    st = world.engine.status()
    print(f"rigdaq: recorded {st.recorded_samples} samples per channel, {len(st.gaps)} gaps, "
          f"{len(st.snapshots)} snapshots to {st.recording_path}", file=sys.stderr)
    return 0 if not st.last_error else 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
