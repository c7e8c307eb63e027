"""The package layering of docs/architecture.md, enforced.

``postproc``, ``sim_bridge`` and the calibration core must never import Qt,
nidaqmx or the acquisition app; runtime code never imports ``hardware_mock``
at import time.  Checked two ways: statically over every module's import
statements (catches imports inside functions too), and dynamically by
importing the packages in a fresh interpreter and looking at ``sys.modules``.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
QT_AND_DRIVER = ("PySide6", "pyqtgraph", "nidaqmx", "shiboken6")

#: package -> top-level modules it must never import (anywhere in its code)
FORBIDDEN: dict[str, tuple[str, ...]] = {
    "postproc": (*QT_AND_DRIVER, "rigdaq", "hardware_mock", "calibration", "sim_bridge"),
    "sim_bridge": (*QT_AND_DRIVER, "rigdaq", "hardware_mock", "calibration"),
    "hardware_mock": ("PySide6", "pyqtgraph", "shiboken6", "rigdaq", "calibration"),
}
#: calibration's Qt modules are allowed Qt; everything else in it is core
CALIBRATION_QT_MODULES = {"wizard.py", "cli.py", "gui"}


def _imported_top_levels(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


def _violations(package: str, forbidden: tuple[str, ...], skip: set[str] = frozenset()) -> list[str]:
    found = []
    for path in sorted((ROOT / package).rglob("*.py")):
        rel = path.relative_to(ROOT / package)
        if rel.parts[0] in skip:
            continue
        bad = _imported_top_levels(path) & set(forbidden)
        found += [f"{path.relative_to(ROOT)} imports {name}" for name in sorted(bad)]
    return found


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_layering___package_sources___import_nothing_forbidden(package: str) -> None:
    assert _violations(package, FORBIDDEN[package]) == []


def test_layering___calibration_core___imports_no_qt_or_driver() -> None:
    forbidden = (*QT_AND_DRIVER, "rigdaq", "hardware_mock")
    assert _violations("calibration", forbidden, skip=CALIBRATION_QT_MODULES) == []


def test_layering___rigdaq_runtime___imports_hardware_mock_only_inside_functions() -> None:
    offenders = []
    for path in sorted((ROOT / "rigdaq").rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in tree.body:  # module level only
            mods: list[str] = []
            if isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                mods = [node.module]
            offenders += [f"{path.relative_to(ROOT)}: {m}" for m in mods
                          if m.split(".")[0] == "hardware_mock"]
    assert offenders == []


def test_layering___importing_pure_packages___loads_no_qt_or_nidaqmx() -> None:
    code = (
        "import importlib, pkgutil, sys\n"
        "for pkg in ('postproc', 'sim_bridge', 'hardware_mock'):\n"
        "    mod = importlib.import_module(pkg)\n"
        "    for info in pkgutil.walk_packages(mod.__path__, pkg + '.'):\n"
        "        if not info.name.endswith('__main__'):  # entry points run on import\n"
        "            importlib.import_module(info.name)\n"
        f"bad = sorted(m for m in sys.modules if m.split('.')[0] in {QT_AND_DRIVER!r})\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                         timeout=240)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == ""
