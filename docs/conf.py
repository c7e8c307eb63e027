"""Sphinx configuration of the rotor-rig-tools documentation.

Build (from the repository root)::

    .venv/bin/python -m sphinx -W --keep-going -b html docs build/docs

Pages are Markdown (MyST); the API reference is autodoc with numpydoc; the
CLI, settings and output-table references are generated from the code by
``docs/_ext/rigdocs.py`` at build time.
"""

from __future__ import annotations

import os
import sys
import warnings
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(DOCS / "_ext"))
os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")  # the GUI modules import Qt

project = "rotor-rig-tools"
author = "the rotor-rig-tools authors"
copyright = "the rotor-rig-tools authors"  # noqa: A001 (Sphinx's name)
try:
    from importlib.metadata import version as _version

    release = _version("rotor-rig-tools")
except Exception:  # not installed: read it from pyproject
    import tomllib

    release = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "numpydoc",
    "rigdocs",
]

source_suffix = {".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "_ext", "Thumbs.db", ".DS_Store"]

myst_enable_extensions = ["colon_fence", "deflist", "dollarmath", "substitution"]
myst_heading_anchors = 3

autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_mock_imports: list[str] = []
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_validation_checks: set[str] = set()

html_theme = "furo"
html_title = f"rotor-rig-tools {release}"
html_static_path: list[str] = []
autosummary_generate = False

# Ambiguous short names (a type hint ``datetime`` also matches attributes of that
# name) still link to one target; the warning is noise here.
suppress_warnings = ["ref.python"]

# numpydoc parses each docstring once more for signatures and warns about the
# free-form headings some docstrings use (rendered as rubrics by rigdocs).
warnings.filterwarnings("ignore", message=r"(Unknown section|potentially wrong underline)",
                        category=UserWarning)
smartquotes = False  # options like --out must stay as typed
