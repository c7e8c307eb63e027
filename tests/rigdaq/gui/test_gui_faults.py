"""Faults in the live window (pytest-qt, offscreen): a backend dying mid-run, a
corrupted settings file, many stop/start/record cycles, refused settings.

Each test is bounded by a timeout so a hang fails fast.
"""

from __future__ import annotations

import gc
import json
import threading
import weakref

import psutil
import pytest
from PySide6 import QtCore, QtWidgets

from postproc.recording import open_recording
from rigdaq.backends import MockBackend
from rigdaq.engine import AcquisitionEngine
from rigdaq.gui.app import build_world, make_window, parser
from rigdaq.settings import AppSettings

WAIT_MS = 15_000

# the offscreen platform warns that it cannot propagate size hints when a window is shown
pytestmark = pytest.mark.qt_log_ignore("propagateSizeHints")


class _UnpluggableBackend(MockBackend):
    """The simulated rig until ``unplug`` is set; then the next read fails like NI-DAQmx."""

    def __init__(self, *a, unplug: threading.Event, **kw):
        super().__init__(*a, **kw)
        self.unplug = unplug

    def read(self):
        if self.unplug.is_set():
            raise RuntimeError("NI-DAQmx error -201003: device cannot be accessed")
        return super().read()


def _window(qtbot, tmp_path, *, settings=None, make_engine=None, config=None):
    s = settings or AppSettings()
    s.saving.folder = str(tmp_path / "data")
    s.saving.pretrigger_s = 0.0
    args = ["--backend", "mock", "--scenario", "dwell", "--speed", "4"]
    if config is not None:
        args += ["--config", str(config)]
    world = build_world(parser().parse_args(args), settings=s if config is None else None,
                        live_kwargs={"period_s": 0.03})
    if config is None:
        world.settings_path = None
    if make_engine is not None:
        world.engine = make_engine(world.settings)
        world.live.set_source(world.engine)
        world.make_engine = make_engine
    w = make_window(world, refresh_ms=30, status_every=2)
    qtbot.addWidget(w)
    return w


def _live_speed_shown(w) -> bool:
    return w.speed_panel.krpm.text() != "— krpm"


@pytest.mark.timeout(90)
def test_backend_dies_mid_recording___live_values_blanked_error_and_file_kept_restart_works(
    qtbot, tmp_path
):
    unplug = threading.Event()
    fail_restart = {"on": False}

    def make_engine(s):
        if fail_restart["on"]:
            raise RuntimeError("NI-DAQmx error -201003: device cannot be accessed")
        return AcquisitionEngine(
            _UnpluggableBackend(s, scenario="dwell", speed=4.0, unplug=unplug), s)

    w = _window(qtbot, tmp_path, make_engine=make_engine)
    try:
        w.start_acquisition(restart=False)
        qtbot.waitUntil(lambda: _live_speed_shown(w), timeout=WAIT_MS)
        assert w.subsync.isEnabled() and w.speed_panel.isEnabled()
        path = w.start_recording()
        assert path is not None
        qtbot.waitUntil(lambda: w.engine.status().recorded_samples > 50_000, timeout=WAIT_MS)
        unplug.set()
        qtbot.waitUntil(lambda: not w.engine.status().running, timeout=WAIT_MS)
        qtbot.waitUntil(lambda: not _live_speed_shown(w), timeout=WAIT_MS)
        # every live value blank (and shown as stale), the traces emptied
        assert w.speed_panel.hz.text() == "— Hz" and w.speed_panel.bar.value() == 0
        assert w.subsync.amp.text() == "— µm" and not w.subsync.light.is_on
        assert "acquisition stopped" in w.subsync.detail.text()
        assert not w.speed_panel.isEnabled() and not w.subsync.isEnabled()  # greyed
        trace = w.views["Time traces"].sampled_curves["FH"]
        assert trace.yData is None or len(trace.yData) == 0
        assert "stopped" in w.live_message.text()
        # the error and the file just written stay visible; "Recording to" is gone
        assert "-201003" in w.status_panel.values["error"].text()
        assert str(path) in w.status_panel.values["file"].text()
        qtbot.waitUntil(lambda: not w.saving.message.text().startswith("Recording to"),
                        timeout=WAIT_MS)
        assert not w.saving.record_light.is_on
        assert str(path) in w.saving.message.text()
        with open_recording(path) as rec:
            assert rec.n_samples > 50_000

        # a refused restart keeps the old error and file in view
        fail_restart["on"] = True
        w.start_acquisition()
        assert "cannot start" in w.status_panel.values["error"].text()
        assert "-201003" in w.status_panel.values["error"].text()
        assert str(path) in w.status_panel.values["file"].text()

        # a restart that works: live values come back, the stale message goes
        fail_restart["on"] = False
        unplug.clear()
        w.start_acquisition()
        qtbot.waitUntil(lambda: w.engine.status().running and _live_speed_shown(w),
                        timeout=WAIT_MS)
        assert "acquisition stopped" not in w.statusBar().currentMessage()
        assert "stopped" not in w.live_message.text()
        assert str(path) in w.status_panel.values["file"].text()  # until the user acts
        w.status_panel.dismiss.click()
        assert w.status_panel.values["error"].text() == "none"
    finally:
        w.close()


@pytest.mark.timeout(60)
@pytest.mark.parametrize(
    ("content", "field"),
    [
        ('{"daq": {"rate_hz": 51200.0}, "target_speed_krpm": 9', "not valid JSON"),
        ('{"daq": {"rate_hz": "fast"}, "target_speed_krpm": 95.0}', "daq.rate_hz"),
        ('{"daq": {"rate_hz": 51200.0}, "target_speed_krpm": -95.0}', "target_speed_krpm"),
    ],
    ids=["truncated", "wrong-type", "out-of-range"],
)
def test_corrupted_settings___backup_kept_field_named_nothing_overwritten(
    qtbot, tmp_path, content, field
):
    cfg = tmp_path / "settings.json"
    cfg.write_text(content)
    w = _window(qtbot, tmp_path, config=cfg)
    try:
        w.show()
        assert w.settings_banner.isVisible()
        text = w.settings_banner.text.text()
        assert field in text and str(cfg) in text
        backups = [p for p in tmp_path.iterdir() if p.name.startswith("settings.json.unreadable")]
        assert len(backups) == 1 and backups[0].read_text() == content
        assert backups[0].name in text
    finally:
        w.close()
    assert cfg.read_text() == content  # the user's file is not overwritten with defaults
    # a second start does not pile up backups of the same file
    w2 = _window(qtbot, tmp_path, config=cfg)
    try:
        assert len([p for p in tmp_path.iterdir() if ".unreadable" in p.name]) == 1
        # the user chooses to replace it with the settings in use
        w2.settings_banner.replace.click()
        assert AppSettings.load(cfg).validate() == []
        assert not w2.settings_banner.isVisibleTo(w2)
    finally:
        w2.close()
    json.loads(cfg.read_text())


def _rss_mb() -> float:
    return psutil.Process().memory_info().rss / 1e6


@pytest.mark.timeout(120)
def test_twenty_stop_start_record_cycles___no_engine_left_alive_rss_flat(qtbot, tmp_path):
    w = _window(qtbot, tmp_path)
    w._gc._timer.stop()  # no collection at all: a stopped engine must go by reference count
    refs: list[weakref.ref] = []
    rss: list[float] = []
    try:
        w.start_acquisition(restart=False)
        for _ in range(20):
            refs.append(weakref.ref(w.engine))
            assert w.start_recording() is not None
            qtbot.waitUntil(lambda: w.engine.status().recorded_samples > 20_000, timeout=WAIT_MS)
            w.stop_recording()
            w.stop_acquisition()
            w.start_acquisition()  # a new engine, as after a DAQ settings change
            alive = [r for r in refs if r() is not None]
            assert alive == [], f"{len(alive)} stopped engine(s) still alive"
            rss.append(_rss_mb())
    finally:
        w.close()
    # one engine's ring is 60 MB: growth over 15 cycles must stay well below one ring
    print("RSS MB per cycle:", [round(x) for x in rss])
    assert rss[-1] - rss[4] < 40.0, [round(x) for x in rss]
    gc.collect()


@pytest.mark.timeout(60)
def test_speed_step_zero___save_every_speed_step_light_stays_off(qtbot, tmp_path):
    s = AppSettings()
    s.saving.speed_step_rpm = 0.0
    w = _window(qtbot, tmp_path, settings=s)
    try:
        w.start_acquisition(restart=False)
        w.saving.step_button.setChecked(True)
        assert w.start_recording() is not None
        qtbot.waitUntil(lambda: w.saving.record_light.is_on, timeout=WAIT_MS)
        w.refresh_status()
        assert not w.saving.step_light.is_on
        assert "0" in w.saving.message.text() and "off" in w.saving.message.text()
    finally:
        w.close()


def _overlaps(panel: QtWidgets.QWidget) -> list[str]:
    """Visible child widgets of the panel's rows whose rectangles intersect."""
    boxes = []
    for child in panel.findChildren(QtWidgets.QWidget):
        if not child.isVisibleTo(panel) or child.parentWidget() is not panel:
            continue
        boxes.append((child, QtCore.QRect(child.pos(), child.size())))
    bad = []
    for i, (a, ra) in enumerate(boxes):
        for b, rb in boxes[i + 1:]:
            if ra.intersects(rb):
                bad.append(f"{type(a).__name__}({getattr(a, 'text', lambda: '')()[:30]!r}) "
                           f"overlaps {type(b).__name__}")
    return bad


def _layout_problems(panel: QtWidgets.QWidget) -> list[str]:
    """Rows that overlap, and wrapped texts that are cut short or cut off by their parent."""
    bad = _overlaps(panel)
    for lab in panel.findChildren(QtWidgets.QLabel):
        if lab.isVisible() and lab.wordWrap() and lab.text():
            if lab.height() < lab.heightForWidth(lab.width()):
                bad.append(f"{lab.text()[:40]!r}: {lab.height()} px < its text's "
                           f"{lab.heightForWidth(lab.width())} px")
            if lab.y() + lab.height() > lab.parentWidget().height():
                bad.append(f"{lab.text()[:40]!r}: cut off by its parent")
    return bad


@pytest.fixture
def qt_style(qapp, request):
    """Run the test under the named Qt style (the rig PC uses Windows'), then restore."""
    before = qapp.style().name()
    qapp.setStyle(request.param)
    yield request.param
    qapp.setStyle(before)


@pytest.mark.timeout(60)
@pytest.mark.parametrize("height", [900, 600])
@pytest.mark.parametrize("qt_style", ["Windows", "Fusion"], indirect=True)
def test_saving_panel___refusal_texts___never_overlap_the_next_rows(
    qtbot, tmp_path, height, qt_style
):
    w = _window(qtbot, tmp_path)
    try:
        w.resize(1400, height)
        w.show()
        p = w.saving
        p.prefix.setText("bad/prefix with a rather long name that goes on and on " * 2)
        p._prefix_edited()
        p.folder.setText("")
        p._folder_edited()
        for field, value in ((p.snapshot_len, -3.0), (p.pretrigger, -1.0), (p.timed_wait, -2.0),
                             (p.timed_duration, -5.0), (p.speed_step, -100.0)):
            assert field.set_value(value)
        for refused_recording in (False, True):
            if refused_recording:
                w.start_recording()  # refused: the message row shows as well
            # the layout settles within a few event-loop passes; wait for that, not longer
            try:
                qtbot.waitUntil(lambda: not _layout_problems(p), timeout=2000)
            except qtbot.TimeoutError:
                pass
            path = tmp_path / f"saving_panel_{qt_style}_{height}_{refused_recording}.png"
            p.grab().save(str(path))
            assert _layout_problems(p) == [], path
    finally:
        w.close()
