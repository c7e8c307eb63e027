"""The documentation site builds with warnings as errors, and its generated pages are complete.

The site is built once per session exactly as the README says
(``python -m sphinx -W --keep-going -b html docs OUT``).  The generated
references are then checked against the code they come from: every option of
every command documented, every output table listed, every public module in
the API reference.
"""

from __future__ import annotations

import html
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from tests.docs.blocks import ROOT

sys.path.insert(0, str(ROOT / "docs" / "_ext"))
import rigdocs  # noqa: E402

#: Sphinx warnings caused by docstrings in code other helpers own, by location prefix.
#: Strict: an entry whose warning no longer appears must be removed.
KNOWN_WARNINGS: dict[str, str] = {}


@pytest.fixture(scope="session")
def site(tmp_path_factory: pytest.TempPathFactory, sample_data: Path) -> tuple[Path, list[str], int]:
    out = tmp_path_factory.mktemp("site")
    env = {**os.environ, "PYTHONPATH": str(ROOT), "RIGDOCS_SAMPLE_DATA": str(sample_data)}
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
         "-d", str(out / ".doctrees"), str(ROOT / "docs"), str(out / "html")],
        capture_output=True, text=True, timeout=600, cwd=ROOT, env=env,
    )
    warnings = [ln for ln in proc.stderr.splitlines()
                if re.search(r"\b(WARNING|ERROR|CRITICAL)\b", ln)]
    return out / "html", warnings, proc.returncode


def _text(page: Path) -> str:
    return html.unescape(re.sub(r"<[^>]+>", "", page.read_text(encoding="utf-8")))


def test_site___builds_with_warnings_as_errors(site) -> None:
    html_dir, warnings, rc = site
    rel = [w.replace(str(ROOT) + os.sep, "") for w in warnings]
    unknown = [w for w in rel if not any(w.startswith(k) for k in KNOWN_WARNINGS)]
    assert not unknown, "Sphinx warnings:\n" + "\n".join(unknown)
    gone = [k for k in KNOWN_WARNINGS if not any(w.startswith(k) for w in rel)]
    assert not gone, f"fixed, remove from KNOWN_WARNINGS: {gone}"
    assert rc == (1 if rel else 0)
    assert (html_dir / "index.html").exists() and (html_dir / "quickstart.html").exists()


def _cli_specs() -> list[tuple[str, dict[str, str]]]:
    text = (ROOT / "docs/reference/cli.md").read_text(encoding="utf-8")
    specs = []
    for m in re.finditer(r"^`{3,}\{rigdocs\}\s+cli\s+(.+)$", text, re.M):
        spec, *rest = shlex.split(m.group(1))
        specs.append((spec, dict(a.split("=", 1) for a in rest if "=" in a)))
    return specs


def test_cli_reference___lists_every_command_and_option(site) -> None:
    html_dir, _, _ = site
    page = _text(html_dir / "reference/cli.html")
    specs = _cli_specs()
    assert {s for s, _ in specs} >= {"postproc.cli", "sim_bridge.cli", "calibration.cli",
                                     "rigdaq.cli"}
    missing = []
    for spec, kw in specs:
        parser = rigdocs.find_parser(spec)
        prog = kw.get("prog", parser.prog)
        for command, option in rigdocs.iter_options(parser, prog):
            if command not in page or option not in page:
                missing.append(f"{command} {option}")
    assert not missing, f"not in the CLI reference: {missing}"


def test_output_reference___lists_every_columns_constant(site) -> None:
    html_dir, _, _ = site
    page = _text(html_dir / "reference/outputs.html")
    tables = rigdocs.find_column_tables(["postproc", "sim_bridge"])
    assert any(name == "SYNC_COLUMNS" for _, name, _, _ in tables)
    for _, name, cols, _ in tables:
        assert name in page and all(c in page for c in cols), name


def test_api_reference___has_every_public_module(site) -> None:
    html_dir, _, _ = site
    for package in ("postproc", "rigdaq", "calibration", "sim_bridge", "hardware_mock"):
        text = (html_dir / f"reference/api-{package}.html").read_text(encoding="utf-8")
        for name in rigdocs.public_modules(package):
            assert f'id="module-{name}"' in text, name


def test_settings_reference___every_field_of_every_settings_class(site) -> None:
    import dataclasses

    from rigdaq.settings import AppSettings

    html_dir, _, _ = site
    page = _text(html_dir / "reference/settings.html")
    s = AppSettings()
    for section in dataclasses.fields(AppSettings):
        value = getattr(s, section.name)
        if isinstance(value, list):
            value = value[0]
        subs = dataclasses.fields(value) if dataclasses.is_dataclass(value) else []
        assert section.name in page
        for f in subs:
            key = f"{section.name}[].{f.name}" if section.name == "channels" else \
                f"{section.name}.{f.name}"
            assert key in page, key
