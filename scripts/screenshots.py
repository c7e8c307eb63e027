"""Render a screenshot of each main view of ``rigdaq`` into ``docs/images/``.

The real window runs offscreen on the simulated rig (coast-down scenario),
faster than real time: recording starts near the top of the spin-up (which
also clears the live history, as an operator would), the rotor coasts
down through the whirl band (45–90 krpm) and the critical speed (~20 krpm),
and at ``--until-krpm`` the acquisition is stopped and every view is grabbed.

::

    .venv/bin/python scripts/screenshots.py            # -> docs/images/rigdaq_*.png
    .venv/bin/python scripts/screenshots.py --speed 4 --until-krpm 30
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

#: file stem -> view (main tab or settings sub-tab)
SHOTS = {
    "rigdaq_time_traces": "Time traces",
    "rigdaq_spectra": "Spectra",
    "rigdaq_orbits": "Orbits",
    "rigdaq_bode": "Bode",
    "rigdaq_cascade": "Cascade",
    "rigdaq_centerline": "Centerline",
    "rigdaq_probes": "Probes",
    "rigdaq_tachometer": "Tachometer",
    "rigdaq_daq": "DAQ",
    "rigdaq_test_info": "Test info",
}
#: plus ``rigdaq_spectra_whirl.png``: the spectra inside the whirl band (~65 krpm)


def _wait(app, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        app.processEvents()
        time.sleep(0.005)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "images")
    p.add_argument("--speed", type=float, default=8.0, help="mock speed (× real time)")
    p.add_argument("--until-krpm", type=float, default=12.0,
                   help="stop the coast-down at this speed and take the screenshots")
    p.add_argument("--size", default="1400x860", help="window size WxH (pixels)")
    p.add_argument("--timeout", type=float, default=240.0, help="give up after this (s wall)")
    args = p.parse_args(argv)

    from PySide6 import QtWidgets

    from rigdaq.gui.app import build_world, make_window, parser
    from rigdaq.settings import AppSettings

    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication([])
    # compile the simulated rig's kernels before the clock starts: the mock backend
    # paces itself from when it opens, and would rush through the first seconds
    from hardware_mock import SimulatedRig

    SimulatedRig("coastdown").read(0, 1000)
    tmp = Path(tempfile.mkdtemp(prefix="rigdaq-shots-"))
    settings = AppSettings()
    settings.saving.folder = str(tmp)
    settings.saving.prefix = "coastdown"
    settings.metadata = type(settings.metadata)(
        test_id="coast-07", operator="A. Operator",
        notes="simulated rig, coast-down scenario (screenshot run)")
    world = build_world(
        parser().parse_args(["--backend", "mock", "--scenario", "coastdown",
                             "--speed", str(args.speed)]),
        settings=settings,
    )
    world.settings_path = None
    w, h = (int(v) for v in args.size.split("x"))
    window = make_window(world)
    window.resize(w, h)
    window.show()
    window.start_acquisition(restart=False)
    t_start = time.monotonic()
    phase = "spin-up"
    top = 0.0
    n_snap = 0
    whirl_shot = False
    try:
        while True:
            _wait(app, 0.05)
            st = window.live.latest()
            if time.monotonic() - t_start > args.timeout:
                print(f"timeout in phase {phase}", file=sys.stderr)
                return 1
            if st is None or st.speed_hz != st.speed_hz:
                continue
            krpm = st.speed_krpm
            top = max(top, krpm)
            if phase == "spin-up" and krpm > 110.0:
                window.start_recording()  # near the top: save everything from here on
                phase = "coast-down"
            elif phase == "coast-down" and krpm < 70.0 and not whirl_shot:
                # inside the whirl band: the sub-synchronous indicator and the 0.42X
                # peak in the spectra (grabbed on the fly, the run goes on)
                window.show_view("Spectra")
                _wait(app, 0.15)
                path = args.out / "rigdaq_spectra_whirl.png"
                args.out.mkdir(parents=True, exist_ok=True)
                window.grab().save(str(path))
                shown = window._state.speed_krpm if window._state is not None else krpm
                print(f"{path.relative_to(ROOT)}  {path.stat().st_size / 1000:.0f} kB "
                      f"at {shown:.1f} krpm")
                window.show_view("Time traces")
                whirl_shot = True
            elif phase == "coast-down":
                # a manual snapshot every ~10 krpm, like an operator would
                if krpm < 110.0 - 10.0 * n_snap:
                    window.save_snapshot()
                    n_snap += 1
                if krpm <= args.until_krpm:
                    break
        window.live.stop()  # freeze the views at this speed; the recording goes on
        _wait(app, 0.3)
        window.refresh_status()
        window._status_every = 10**9  # and freeze the status panel at the same moment
        args.out.mkdir(parents=True, exist_ok=True)
        for stem, view in SHOTS.items():
            window.show_view(view)
            _wait(app, 0.2)
            window._refresh_view(force=True)
            _wait(app, 0.2)
            path = args.out / f"{stem}.png"
            window.grab().save(str(path))
            print(f"{path.relative_to(ROOT)}  {path.stat().st_size / 1000:.0f} kB")
        st = window.live.latest()
        print(f"stopped at {st.speed_krpm:.1f} krpm, {st.history.n_points} Bode points, "
              f"{st.history.cascade_rows} cascade rows, {n_snap} snapshots, "
              f"{time.monotonic() - t_start:.1f} s wall")
    finally:
        window.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
