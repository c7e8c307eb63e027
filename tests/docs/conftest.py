"""Doc tests: print how many documented code blocks ran."""

from __future__ import annotations


def pytest_terminal_summary(terminalreporter, exitstatus, config) -> None:  # noqa: ARG001
    try:
        from tests.docs.test_code_blocks import STATS
    except ImportError:  # pragma: no cover
        return
    if STATS["ran"] or STATS["not_run"]:
        terminalreporter.write_line(
            f"docs: {STATS['ran']} code block(s) ran in {STATS['seconds']:.1f} s, "
            f"{STATS['failed']} failed, {STATS['known_broken']} known broken (KNOWN_BROKEN), "
            f"{STATS['not_run']} marked not-run"
        )
