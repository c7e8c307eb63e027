"""The ``rigdaq`` command: the live GUI (default) or ``rigdaq record`` without a GUI.

::

    rigdaq                                   # the GUI (NI card if present, else simulated rig)
    rigdaq gui --backend mock --scenario dwell   # also: rigdaq --backend mock ...
    rigdaq record --backend mock --scenario coastdown --duration 30 --out run.h5 --fast
    rigdaq record --backend replay --replay run.h5 --duration 10 --out copy.h5
    rigdaq record --backend nidaqmx --duration 600 --out coast_0001.h5 \\
        --test-id coast-07 --operator "A. Lab" --notes "new rear bearing, 30 mg·mm at 0°"

``record`` runs the same engine as the GUI, records the first ``--duration``
seconds of the stream (exactly that many samples, at any speed factor),
marks snapshots by speed step (and by timed save with ``--timed``), and
prints the samples acquired, the gaps and the snapshots at the end.
``--test-id``, ``--operator`` and ``--notes`` replace those fields of the
settings' test metadata for this recording (the settings file is not
changed); ``postproc process`` shows them in its report.  The channels, with
each probe's gain and the calibration record it came from, are printed
before the recording starts.

Exit status of ``record``: 0 done; 1 the recording stopped on an error (disk
full, backend failure; the file keeps what reached the disk); 2 bad arguments
or a source that cannot start (no file is written); 128 + signal number when
interrupted by SIGINT (130), SIGTERM (143) or SIGHUP (129) — the recording is
then closed cleanly and complete up to the interrupt.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import math
import signal
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TextIO

from postproc.model import ChannelInfo, RigMetadata
from rigdaq.settings import METADATA_TEXT_LIMITS, AppSettings, SettingsError, metadata_problems

__all__ = ["main", "record"]


def _add_backend_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--backend", choices=("mock", "nidaqmx", "replay"), default=None,
                   help="sample source (default: nidaqmx if the NI driver and device are "
                        "present, else the simulated rig running 'coastdown')")
    p.add_argument("--scenario", default="coastdown",
                   help="mock backend: scenario of the simulated rig (default coastdown)")
    p.add_argument("--replay", type=Path, default=None,
                   help="replay backend: recording (.h5) to play back")
    p.add_argument("--fast", action="store_true",
                   help="mock/replay: as fast as possible instead of real time")
    p.add_argument("--speed", type=float, default=None,
                   help="mock/replay: speed factor (1 = real time; overrides --fast)")
    p.add_argument("--config", type=Path, default=None,
                   help="settings file (default $RIGDAQ_CONFIG_DIR/settings.json or "
                        "~/.config/rigdaq/settings.json)")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="rigdaq",
        description="Live acquisition for the gas-bearing rotor rig (NI PCI-4472, simulated "
                    "rig or replay). Without a subcommand: the GUI.",
    )
    sub = p.add_subparsers(dest="command")
    g = sub.add_parser("gui", help="the live acquisition window (default)")
    _add_backend_args(g)
    r = sub.add_parser("record", help="record without the GUI through the same engine")
    _add_backend_args(r)
    r.add_argument("--duration", type=float, required=True, metavar="S",
                   help="seconds of signal to record")
    r.add_argument("--out", type=Path, required=True, metavar="FILE.h5",
                   help="recording to write (must not exist)")
    r.add_argument("--timed", action="store_true",
                   help="timed save on for the whole run (settings' wait time)")
    r.add_argument("--seed", type=int, default=0, help="mock: noise seed")
    r.add_argument("--min-free-mb", type=float, default=200.0, metavar="MB",
                   help="stop the recording when the disk has less free space (default 200)")
    for option, what in _METADATA_OPTIONS.items():
        limit = METADATA_TEXT_LIMITS[option[2:].replace("-", "_")]
        r.add_argument(option, default=None, metavar="TEXT",
                       help=f"{what} stored in the recording's metadata, at most {limit} "
                            "printable characters (default: the settings' Test info)")
    return p


#: ``rigdaq record`` options that set a text field of the recording's metadata
_METADATA_OPTIONS = {
    "--test-id": "test id",
    "--operator": "operator's name",
    "--notes": "free-text notes",
}


def _metadata(args: argparse.Namespace, settings: AppSettings) -> RigMetadata:
    """The settings' metadata with the ``--test-id/--operator/--notes`` given.

    Raises ``ValueError`` naming the option whose text is refused
    (:func:`rigdaq.settings.metadata_problems`: length, printable).
    """
    given = {opt[2:].replace("-", "_"): getattr(args, opt[2:].replace("-", "_"))
             for opt in _METADATA_OPTIONS}
    meta = dataclasses.replace(settings.metadata,
                               **{k: v for k, v in given.items() if v is not None})
    for field, message in metadata_problems(meta):
        name = field.removeprefix("metadata.")
        if given.get(name) is not None:
            raise ValueError(f"--{name.replace('_', '-')}: {message}")
    return meta


def _channel_lines(channels: Sequence[ChannelInfo]) -> list[str]:
    """One line per probe channel: its gain and the calibration record it came from."""
    return [
        f"  {c.name:<4} {c.physical_channel:<10} {c.probe_gain_v_per_m / 1000:.4f} V/mm, "
        f"amp ×{c.amp_gain:g} {'INV' if c.inverted else 'NOR'}, "
        + (f"calibration {c.calibration_id}" if c.calibration_id else "no calibration record")
        for c in channels if c.is_probe
    ]


#: Signals that end ``rigdaq record`` with the recording closed cleanly.
_STOP_SIGNALS = tuple(
    getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n)
)


@contextlib.contextmanager
def _interruptible() -> Iterator[list[int]]:
    """While active, SIGINT/SIGTERM/SIGHUP only note the signal (the list it yields).

    The recording loop polls the list and closes the file before returning, so
    an interrupt never cuts a write short.  Outside the main thread (tests
    calling :func:`record` from a worker) nothing is installed.
    """
    got: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield got
        return
    previous = {}
    for sig in _STOP_SIGNALS:
        previous[sig] = signal.signal(sig, lambda signum, _frame: got.append(signum))
    try:
        yield got
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _load_settings(path: Path | None) -> AppSettings:
    s = AppSettings.load(path)
    problems = s.validate()
    if problems:
        raise SettingsError(
            "settings are invalid: " + "; ".join(f"{f}: {m}" for f, m in problems)
        )
    return s


def record(args: argparse.Namespace, out: TextIO | None = None) -> int:
    """Run ``rigdaq record``; returns the exit code (see the module docstring)."""
    with _interruptible() as signals:
        return _record(args, out if out is not None else sys.stdout, signals)


def _record(args: argparse.Namespace, out: TextIO, signals: list[int]) -> int:
    from rigdaq.backends import default_backend_name, open_backend
    from rigdaq.engine import AcquisitionEngine

    if not (math.isfinite(args.duration) and args.duration > 0):
        raise ValueError(f"--duration must be > 0 s, got {args.duration}")
    if not (math.isfinite(args.min_free_mb) and args.min_free_mb >= 0):
        raise ValueError(f"--min-free-mb must be >= 0, got {args.min_free_mb}")
    if args.out.exists():
        raise ValueError(f"--out {args.out}: file exists; recordings are never overwritten")
    settings = _load_settings(args.config)
    meta = _metadata(args, settings)
    name = args.backend
    if name is None:
        name, why = default_backend_name(settings)
        print(f"backend: {name} ({why})", file=out)
    if name == "replay" and args.replay is None:
        raise ValueError("--backend replay needs --replay FILE")
    backend = open_backend(name, settings, scenario=args.scenario, replay=args.replay,
                           fast=args.fast, speed=args.speed,
                           duration_s=args.duration if name == "mock" else None,
                           seed=args.seed)
    eng = AcquisitionEngine(backend, settings, min_free_bytes=args.min_free_mb * 1e6)
    t0 = time.perf_counter()
    eng.start()
    try:
        # the first --duration seconds of the stream: from stream index 0 to exactly `target`
        target = round(args.duration * eng.sample_rate_hz)
        eng.start_recording(args.out, meta, start_index=0, stop_index=target)
        if args.timed:
            eng.start_timed_save()
        print(f"recording {args.duration:g} s from {backend.description} "
              f"at {eng.sample_rate_hz:.6g} Hz to {args.out}", file=out)
        test = ", ".join(f"{k} {v!r}" for k, v in (("test id", meta.test_id),
                                                   ("operator", meta.operator)) if v)
        print(f"test:             {test or 'no test id or operator set'}", file=out)
        print("probes:", file=out)
        for line in _channel_lines(eng.channels):
            print(line, file=out)
        while not signals and eng.recording:
            time.sleep(0.02)
        eng.stop_recording(extend=False)
    finally:
        eng.stop()
    wall = time.perf_counter() - t0
    st = eng.status()
    print(f"backend:          {st.backend_description}", file=out)
    print(f"sample rate:      {st.sample_rate_hz:.6f} Hz (requested "
          f"{backend.requested_rate_hz:.6f} Hz)", file=out)
    print(f"samples acquired: {st.samples_acquired} per channel "
          f"({st.samples_acquired / st.sample_rate_hz:.2f} s in {wall:.2f} s wall)", file=out)
    print(f"samples recorded: {st.recorded_samples} per channel in {st.recording_path}", file=out)
    print(f"gaps:             {len(st.gaps)} ({st.lost_samples} samples lost)", file=out)
    for g in st.gaps:
        print(f"  at {g.index}: {g.lost_samples} samples, {g.reason}", file=out)
    print(f"snapshots:        {len(st.snapshots)}", file=out)
    for i, sn in enumerate(st.snapshots):
        what = sn.label or (f"{sn.sync_hz * 60:.0f} rpm" if math.isfinite(sn.sync_hz) else "")
        print(f"  {i}: [{sn.start}, {sn.stop}) {sn.reason} {what}".rstrip(), file=out)
    if st.last_error:  # already reported once on stderr by the engine's log
        print(f"error: {st.last_error}", file=out)
        return 1
    if signals:
        sig = signal.Signals(signals[0])
        print(f"rigdaq record: interrupted by {sig.name}: the recording is closed, "
              f"{st.recording_s:.2f} s kept in {st.recording_path}", file=sys.stderr)
        return 128 + int(sig)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rigdaq`` command."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] == "gui" or (argv[0].startswith("-") and argv[0] not in
                                          ("-h", "--help")):
        # `rigdaq`, `rigdaq gui ...` and `rigdaq --backend mock ...`: the GUI parses the rest.
        from rigdaq.gui.app import main as gui_main

        return int(gui_main(argv[1:] if argv and argv[0] == "gui" else argv) or 0)
    args = _parser().parse_args(argv)
    from rigdaq.backends import BackendError
    from rigdaq.engine import EngineError

    try:
        return record(args)
    except (ValueError, OSError, BackendError, EngineError) as exc:
        text = " ".join(str(exc).split())  # one line, whatever the source said
        print(f"rigdaq record: error: {text}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
