"""``postproc process`` driver faults: what the batch driver must guarantee.

What the batch driver (:mod:`postproc.batch`, :mod:`postproc.cli`) guarantees:

* Ctrl-C / SIGTERM on a batch of several inputs: the finished inputs stay
  complete, the interrupted one leaves no half-written folder, one line says how
  many finished, exit 130 / 143, no traceback;
* ``summary.json`` is valid JSON (``null``, never a bare ``NaN``);
* an input that fails to open leaves no empty output folder.
"""

from __future__ import annotations

import json
import shutil
import signal
from pathlib import Path

import pytest

from .proc_tools import Child, run_cli, write_good_recording

N_INPUTS = 8  # enough that the batch cannot finish between the first "wrote" line and the signal


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("batch")
    write_good_recording(tmp / "in1.h5", snapshots=10)
    for k in range(2, N_INPUTS + 1):
        shutil.copy(tmp / "in1.h5", tmp / f"in{k}.h5")
    return tmp


@pytest.mark.timeout(300)
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_postproc_process___signal_during_a_batch___finished_inputs_kept_exit_128_plus_signal(
    inputs: Path, signum: int
) -> None:
    out = inputs / f"out_{signum}"
    names = [f"in{k}.h5" for k in range(1, N_INPUTS + 1)]
    child = Child("postproc", ["process", *names, "--out", str(out), "--no-figures",
                               "--no-progress"], cwd=inputs, merged=True)
    child.wait_for_line(f"to {out}/in1", timeout_s=240)  # "wrote N file(s) to OUT/in1"
    child.signal(signum)
    code = child.finish(timeout_s=60)
    text = child.err
    assert code == 128 + signum, text
    assert "Traceback" not in text
    last = text.strip().splitlines()[-1]
    assert last.startswith(f"postproc process: interrupted by {signal.Signals(signum).name} "
                           f"after ") and f"of {N_INPUTS} inputs" in last, last
    done = [d for d in sorted(out.iterdir()) if d.is_dir()]
    assert done and len(done) < N_INPUTS
    for d in done:  # every folder left is a finished input: tables complete
        assert (d / "sync.csv").is_file() and (d / "summary.json").is_file(), d
        json.loads((d / "summary.json").read_text())


def _strict_json(text: str) -> object:
    def refuse(name: str) -> None:
        raise ValueError(f"bare {name} in JSON")

    return json.loads(text, parse_constant=refuse)


def test_postproc_process___failed_windows___summary_json_is_strict_json(inputs: Path) -> None:
    """A window of two revolutions is skipped (too slow to analyse): its values are missing."""
    import h5py

    shutil.copy(inputs / "in1.h5", inputs / "short.h5")
    with h5py.File(inputs / "short.h5", "r+") as f:  # cut the last snapshot to 2 revolutions
        snaps = f["snapshots"][()]
        snaps[-1]["stop"] = snaps[-1]["start"] + 400
        f["snapshots"][...] = snaps
    res = run_cli("postproc", ["process", "short.h5", "--out", "strict", "--no-figures",
                               "--no-progress"], cwd=inputs, timeout_s=240)
    assert res.returncode in (0, 1), res.stderr
    assert "1 skipped" in res.stdout
    text = (inputs / "strict" / "summary.json").read_text()
    _strict_json(text)  # other tools' parsers reject NaN / Infinity


def test_postproc_process___input_that_cannot_be_opened___leaves_no_empty_folder(
    inputs: Path,
) -> None:
    (inputs / "broken.h5").write_bytes((inputs / "in1.h5").read_bytes()[:5000])
    res = run_cli("postproc", ["process", "broken.h5", "in1.h5", "--out", "mixed", "--no-figures",
                               "--no-progress"], cwd=inputs, timeout_s=240)
    assert res.returncode == 1
    assert "broken.h5: truncated recording" in res.stdout + res.stderr
    assert (inputs / "mixed" / "in1" / "sync.csv").is_file()
    assert not (inputs / "mixed" / "broken").exists()


class _SwallowedSignalStream:
    """A text stream that, on the first line it is given, takes a stop signal whose
    exception Python swallows: the handler runs inside a finaliser, as it does when
    the signal lands while the garbage collector runs a weakref callback (seen in CI:
    "Exception ignored in: <function WeakValueDictionary...>")."""

    def __init__(self, signum: int) -> None:
        self.signum, self.fired, self.text = signum, False, []

    def write(self, text: str) -> int:
        if not self.fired:
            self.fired = True
            from postproc.batch import on_stop_signal

            class _Finaliser:
                def __del__(inner) -> None:
                    on_stop_signal(self.signum, None)

            _Finaliser()  # finalised at once; its exception is printed and dropped
        self.text.append(text)
        return len(text)

    def flush(self) -> None:
        pass


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_postproc_process___stop_signal_swallowed_by_a_finaliser___batch_still_stops(
    inputs: Path, signum: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    import sys

    from postproc.batch import Terminated, process_inputs, stop_signals
    from postproc.results import ProcessOptions

    out = inputs / f"swallowed_{signum}"
    names = [str(inputs / f"in{k}.h5") for k in range(1, N_INPUTS + 1)]
    stream = _SwallowedSignalStream(signum)
    swallowed: list[BaseException | None] = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: swallowed.append(u.exc_value))
    with stop_signals(), pytest.raises(KeyboardInterrupt) as info:
        process_inputs(names, out, stream=stream, progress_bar=False,
                       options=ProcessOptions(figures=False))
    # an exception raised in __del__ can only reach sys.unraisablehook; stop_signals()
    # keeps the recorded stop from being printed ("Exception ignored ... Traceback")
    assert stream.fired and swallowed == []
    assert isinstance(info.value, Terminated) == (signum == signal.SIGTERM)
    assert (info.value.finished, info.value.total) == (1, N_INPUTS)
    done = [d.name for d in sorted(out.iterdir()) if d.is_dir()]
    assert done == ["in1"]


def test_quiet_recorded_stops___only_a_recorded_stop_is_kept_quiet(monkeypatch) -> None:
    """The helper ``postproc process`` and ``rigsim sweep`` share: a swallowed stop
    whose signal was recorded is not printed; anything else still is."""
    import sys

    from postproc.batch import quiet_recorded_stops

    seen: list[type] = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: seen.append(type(u.exc_value)))

    class _Raises:
        def __init__(self, exc: BaseException) -> None:
            self.exc = exc

        def __del__(self) -> None:
            raise self.exc

    hook = sys.unraisablehook
    received: list[int] = []
    with quiet_recorded_stops(received):
        _Raises(KeyboardInterrupt())            # no signal recorded: printed
        received.append(signal.SIGINT)
        _Raises(KeyboardInterrupt())            # recorded: quiet
        _Raises(ValueError("a real bug"))       # never quiet
    assert seen == [KeyboardInterrupt, ValueError]
    assert sys.unraisablehook is hook  # restored
