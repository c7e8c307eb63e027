"""Shared fixtures of the engine tests: settings and the dangling-thread check."""

from __future__ import annotations

import threading

import pytest

from rigdaq.settings import AppSettings


@pytest.fixture
def settings(tmp_path) -> AppSettings:
    s = AppSettings()
    s.saving.folder = str(tmp_path)
    s.saving.pretrigger_s = 0.5
    return s


@pytest.fixture(autouse=True)
def _no_thread_left_running():
    """Fail a test that leaves an engine thread running (napari's dangling-thread check)."""
    before = {t.ident for t in threading.enumerate()}
    yield
    left = [
        t.name for t in threading.enumerate()
        if t.ident not in before and t.name.startswith("rigdaq-") and t.is_alive()
    ]
    assert not left, f"threads left running: {left}"
