"""The package layering of docs/architecture.md, enforced.

The rules between packages are import-linter contracts in ``pyproject.toml``
(``[tool.importlinter]``, names starting ``packages:``); they are the source
of truth and this module runs them.  Import-linter sees every import
statement, inside functions too, and follows indirect chains.

Two rules it cannot express are checked here:

* ``rigdaq`` never imports ``hardware_mock`` *at import time* (the mock
  backend imports it when it opens): an AST walk over every statement that
  runs when a module is imported, including those nested in ``try``/``if``/
  ``with`` blocks and class bodies;
* importing the pure packages loads no Qt and no driver, checked by importing
  them in a fresh interpreter and looking at ``sys.modules``.
"""

from __future__ import annotations

import ast
import os
import pkgutil
import subprocess
import sys
import tomllib
from collections.abc import Iterator
from pathlib import Path

import pytest

import calibration

ROOT = Path(__file__).resolve().parents[1]
QT_AND_DRIVER = ("PySide6", "pyqtgraph", "nidaqmx", "shiboken6")
#: calibration modules outside the core: the wizard (Qt) and the command that composes it
CALIBRATION_NOT_CORE = ("calibration.gui", "calibration.cli")


def _contracts() -> list[dict]:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    return config["tool"]["importlinter"]["contracts"]


def _core_contract() -> dict:
    (contract,) = [c for c in _contracts() if c["name"].startswith("packages: the calibration core")]
    return contract


def _run(code: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                          env=env, timeout=240)


def test_layering___import_linter_contracts___all_kept() -> None:
    out = _run("import sys\nfrom importlinter.cli import lint_imports\n"
               "sys.exit(lint_imports(no_cache=True, no_logo=True))\n")
    assert out.returncode == 0, out.stdout + out.stderr
    names = [c["name"] for c in _contracts() if c["name"].startswith("packages:")]
    assert len(names) >= 4 and all(f"{n} KEPT" in out.stdout for n in names), out.stdout


def test_layering___calibration_core_contract___names_every_core_module() -> None:
    modules = {"calibration"} | {
        info.name for info in pkgutil.walk_packages(calibration.__path__, "calibration.")
        if not info.name.startswith(CALIBRATION_NOT_CORE)
    }
    assert set(_core_contract()["source_modules"]) == modules


def _import_time_imports(body: list[ast.stmt]) -> Iterator[ast.Import | ast.ImportFrom]:
    """Import statements that run when a module with this body is imported."""
    for node in body:
        if isinstance(node, ast.Import | ast.ImportFrom):
            yield node
        elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            continue  # runs when called, not on import
        elif isinstance(node, ast.If) and ast.unparse(node.test) in ("TYPE_CHECKING",
                                                                      "typing.TYPE_CHECKING"):
            yield from _import_time_imports(node.orelse)  # the body never runs
        else:
            for field in ("body", "orelse", "finalbody", "handlers", "cases"):
                for child in getattr(node, field, ()):
                    if isinstance(child, ast.ExceptHandler | ast.match_case):
                        yield from _import_time_imports(child.body)
                    elif isinstance(child, ast.stmt):
                        yield from _import_time_imports([child])


def _imports_at_import_time(source: str, package: str) -> list[str]:
    found = []
    for node in _import_time_imports(ast.parse(source).body):
        mods = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
        found += [f"line {node.lineno}: {m}" for m in mods if m.split(".")[0] == package]
    return found


def test_import_time_walk___nested_blocks___found_and_function_bodies_ignored() -> None:
    source = (
        "import os\n"
        "try:\n    import hardware_mock\nexcept ImportError:\n    from hardware_mock import rig\n"
        "if os.name:\n    with open(os.devnull):\n        from hardware_mock.rig import X\n"
        "class A:\n    import hardware_mock.scenario\n"
        "if TYPE_CHECKING:\n    import hardware_mock.typing_only\n"
        "def f():\n    import hardware_mock.lazy\n"
    )
    assert _imports_at_import_time(source, "hardware_mock") == [
        "line 3: hardware_mock", "line 5: hardware_mock", "line 8: hardware_mock.rig",
        "line 10: hardware_mock.scenario",
    ]


def test_layering___rigdaq___imports_hardware_mock_only_when_a_backend_opens() -> None:
    offenders = []
    for path in sorted((ROOT / "rigdaq").rglob("*.py")):
        found = _imports_at_import_time(path.read_text(encoding="utf-8"), "hardware_mock")
        offenders += [f"{path.relative_to(ROOT)} {f}" for f in found]
    assert offenders == []


@pytest.mark.parametrize("packages", [("postproc", "sim_bridge", "hardware_mock"), ("calibration",)])
def test_layering___importing_pure_packages___loads_no_qt_or_nidaqmx(packages) -> None:
    core = list(_core_contract()["source_modules"]) if packages == ("calibration",) else []
    code = (
        "import importlib, pkgutil, sys\n"
        f"for pkg in {packages!r}:\n"
        "    mod = importlib.import_module(pkg)\n"
        "    if pkg == 'calibration':\n"
        "        continue\n"
        "    for info in pkgutil.walk_packages(mod.__path__, pkg + '.'):\n"
        "        if not info.name.endswith('__main__'):  # entry points run on import\n"
        "            importlib.import_module(info.name)\n"
        f"for name in {core!r}:\n"
        "    importlib.import_module(name)\n"
        f"bad = sorted(m for m in sys.modules if m.split('.')[0] in {QT_AND_DRIVER!r})\n"
        "print(','.join(bad))\n"
    )
    out = _run(code)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == ""
