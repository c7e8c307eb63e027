"""Sphinx extension: reference pages generated from the code at build time.

A page asks for generated content with a fenced block whose info string is
``{rigdocs}`` followed by a kind and its arguments::

    ```{rigdocs} cli postproc.cli
    ```

Before MyST parses the page (Sphinx's ``source-read`` event) the block is
replaced by Markdown made from the code, so the reference follows the code
without anybody editing it.  Kinds:

``cli MODULE[:FUNCTION] [level=N] [prog=NAME]``
    Every subcommand and option of an ``argparse`` parser.  Without
    ``FUNCTION`` the module's parser factory is found by name
    (:data:`PARSER_FACTORIES`).
``settings MODULE:CLASS [level=N] [fallback=MODULE:CLASS,...]``
    A table of every field of a settings dataclass and of the dataclasses it
    nests, with type, default and the description from the docstrings.
``settings-json MODULE:CLASS``
    The JSON of the default settings (``CLASS().to_dict()``).
``channel-map MODULE:CLASS``
    The default channel map (the ``channels`` of ``CLASS()``).
``columns PACKAGE[,PACKAGE...]``
    Every output table: module-level names ending in ``_COLUMNS`` holding a
    tuple of column names, found by scanning every module of the packages.
``api PACKAGE``
    ``automodule`` of every public module of the package (``pkgutil``), so a
    new module appears in the API reference by itself.
``toml-keys MODULE:FUNCTION CONFIG``
    The sections and keys of a bundled TOML rig description (loaded with
    ``FUNCTION(CONFIG)``, the file shown as it is shipped).
``docstring MODULE[:NAME]``
    A docstring, as a literal block (for formats documented in the code).
``list MODULE:NAME``
    A tuple of strings as a bullet list (e.g. the GUI's checklist).
``scenarios MODULE:NAME``
    The simulated rig's named scenarios with their description and length.
``toml-schema MODULE:NAME``
    Every section and key of the simulator's TOML schema with its default.

At the start of every build the sample coast-down is processed and its
figures copied to ``docs/_generated/figures/`` (config value
``rigdocs_sample_figures``), so the guide's plots are those of the current
code.  The sample set is written for it, or taken from the folder in the
environment variable ``RIGDOCS_SAMPLE_DATA``.

The generators are plain functions of this module (``generate(kind, args)``),
so the test suite can call them without Sphinx.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import inspect
import json
import math
import os
import pkgutil
import re
import shlex
import typing
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

PARSER_FACTORIES = ("build_parser", "make_parser", "parser", "_parser", "_build_parser")
"""Names tried, in order, for a module's argument-parser factory."""

_BLOCK_RE = re.compile(
    r"^(?P<fence>`{3,})\{rigdocs\}[ \t]+(?P<args>[^\n]*)\n(?P<body>.*?)^(?P=fence)[ \t]*$",
    re.M | re.S)

_UNITS = {"_um": "µm", "_mm": "mm", "_m": "m", "_rpm": "rpm", "_krpm": "krpm", "_s": "s",
          "_hz": "Hz", "_deg": "deg", "_v": "V", "_pct": "%", "_v_per_m": "V/m",
          "_v_per_mm": "V/mm", "_kg_m": "kg·m", "_n_per_m": "N/m", "_n_s_per_m": "N·s/m",
          "_gpa": "GPa", "_pa_s": "Pa·s", "_pa": "Pa", "_kg_m2": "kg·m²",
          "_n_m_per_rad": "N·m/rad", "_kg_per_m3": "kg/m³", "_m_per_s2": "m/s²", "_n": "N",
          "_kg": "kg", "_us": "µs", "_mg_mm": "mg·mm"}


# ---------------------------------------------------------------- utilities
def _resolve(spec: str) -> Any:
    """``"pkg.mod:Name"`` → the object; ``"pkg.mod"`` → the module."""
    mod_name, _, attr = spec.partition(":")
    obj: Any = importlib.import_module(mod_name)
    for part in filter(None, attr.split(".")):
        obj = getattr(obj, part)
    return obj


def _cell(text: Any) -> str:
    """One Markdown table cell: one line, pipes escaped."""
    s = " ".join(str(text).split())
    return s.replace("|", "\\|")


def _code(text: Any) -> str:
    s = str(text)
    fence = "``" if "`" in s else "`"
    pad = " " if s.startswith("`") or s.endswith("`") else ""
    return f"{fence}{pad}{s}{pad}{fence}"


def _unit(name: str) -> str:
    for suffix in sorted(_UNITS, key=len, reverse=True):
        if name.endswith(suffix):
            return _UNITS[suffix]
    return ""


def _heading(level: int, text: str) -> str:
    return "#" * max(1, min(level, 6)) + " " + text


def _doc_sections(doc: str | None) -> dict[str, str]:
    """Numpydoc ``Parameters`` / ``Attributes`` entries: name → description."""
    out: dict[str, str] = {}
    if not doc:
        return out
    lines = inspect.cleandoc(doc).splitlines()
    i = 0
    while i < len(lines) - 1:
        if lines[i].strip() in ("Parameters", "Attributes", "Other Parameters") and \
                set(lines[i + 1].strip()) == {"-"}:
            i += 2
            while i < len(lines):
                line = lines[i]
                if i + 1 < len(lines) and line.strip() and set(lines[i + 1].strip()) == {"-"} \
                        and not line.startswith(" "):
                    break  # next section
                if line and not line.startswith(" "):
                    names = [n.strip() for n in line.split(":")[0].split(",")]
                    desc: list[str] = []
                    i += 1
                    while i < len(lines) and (not lines[i] or lines[i].startswith(" ")):
                        desc.append(lines[i].strip())
                        i += 1
                    text = " ".join(d for d in desc if d)
                    for n in names:
                        out.setdefault(n, text)
                    continue
                i += 1
            continue
        i += 1
    return out


def _rst_to_md(text: str) -> str:
    """Inline reST roles and literals → Markdown code spans (for table cells)."""
    text = re.sub(r":[a-z]+:`~?([^`]+)`", lambda m: _code(m.group(1).split(".")[-1]
                                                        if m.group(0).count("~") else m.group(1)),
                  text)
    return re.sub(r"``([^`]+)``", lambda m: _code(m.group(1)), text)


def _summary(doc: str | None) -> str:
    if not doc:
        return ""
    return inspect.cleandoc(doc).split("\n\n", 1)[0].replace("\n", " ")


# ---------------------------------------------------------------------- cli
def find_parser(spec: str) -> argparse.ArgumentParser:
    """The parser of ``MODULE[:FUNCTION]`` (factory found by name without FUNCTION)."""
    mod_name, _, func = spec.partition(":")
    module = importlib.import_module(mod_name)
    names = (func,) if func else PARSER_FACTORIES
    for name in names:
        factory = getattr(module, name, None)
        if callable(factory):
            parser = factory()
            if isinstance(parser, argparse.ArgumentParser):
                return parser
    raise LookupError(f"{mod_name}: no argument-parser factory (tried {', '.join(names)})")


def _action_name(action: argparse.Action) -> str:
    if action.option_strings:
        return ", ".join(action.option_strings)
    return str(action.metavar or action.dest)


def _action_value(action: argparse.Action) -> str:
    if action.nargs == 0:
        return ""
    if action.choices is not None and not isinstance(action, argparse._SubParsersAction):
        return "{" + ",".join(str(c) for c in action.choices) + "}"
    metavar = action.metavar
    if isinstance(metavar, tuple):
        return " ".join(metavar)
    if metavar:
        value = str(metavar)
    else:
        value = action.dest.upper() if action.option_strings else ""
    if action.nargs in ("*", "+"):
        value += " ..."
    elif isinstance(action.nargs, int) and action.nargs > 1:
        value = " ".join([value] * action.nargs)
    return value


def _action_help(parser: argparse.ArgumentParser, action: argparse.Action) -> str:
    if action.help in (None, argparse.SUPPRESS):
        text = ""
    else:
        fmt = parser._get_formatter()
        try:
            text = fmt._expand_help(action)
        except (KeyError, TypeError, ValueError):
            text = str(action.help)
    extras = []
    if action.required and action.option_strings:
        extras.append("required")
    if isinstance(action, argparse._AppendAction):
        extras.append("may be repeated")
    default = action.default
    if (action.option_strings and action.nargs != 0 and default not in (None, argparse.SUPPRESS)
            and default not in ([], "") and "%(default)" not in str(action.help or "")
            and "default" not in text.lower()):
        extras.append(f"default {default}")
    if extras:
        text = (text + " " if text else "") + "(" + "; ".join(extras) + ")"
    return text


def _subparsers(parser: argparse.ArgumentParser) -> list[tuple[str, str, argparse.ArgumentParser]]:
    out = []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help or "" for a in action._choices_actions}
            seen: set[int] = set()
            for name, sub in action.choices.items():
                if id(sub) in seen:  # aliases
                    continue
                seen.add(id(sub))
                out.append((name, helps.get(name, ""), sub))
    return out


def render_parser(parser: argparse.ArgumentParser, *, level: int = 2, prog: str | None = None,
                  title: str | None = None, intro: str = "") -> str:
    """Markdown for one parser and, recursively, its subcommands."""
    prog = prog or parser.prog
    parser.prog = prog
    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "96"  # a fixed width: the page must not depend on the terminal
    try:
        usage = parser.format_usage().strip()
    finally:
        if old is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old
    usage = re.sub(r"^usage:\s*", "", usage)
    parts = [_heading(level, _code(title or prog)), ""]
    if intro:
        parts += [intro, ""]
    if parser.description:
        parts += [_cell(parser.description), ""]
    parts += ["```text", usage, "```", ""]
    rows = []
    for action in parser._actions:
        if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
            continue
        if action.help == argparse.SUPPRESS:
            continue
        name = _action_name(action)
        value = _action_value(action)
        rows.append((_code(name + (" " + value if value else "")), _action_help(parser, action)))
    if rows:
        parts += ["| argument | meaning |", "|---|---|"]
        parts += [f"| {_cell(a)} | {_cell(h) or '—'} |" for a, h in rows]
        parts.append("")
    if parser.epilog:
        parts += [_cell(parser.epilog), ""]
    subs = _subparsers(parser)
    if subs:
        parts += ["| command | what it does |", "|---|---|"]
        parts += [f"| {_code(prog + ' ' + name)} | {_cell(h) or '—'} |" for name, h, _ in subs]
        parts.append("")
        for name, help_text, sub in subs:
            parts.append(render_parser(sub, level=level + 1, prog=f"{prog} {name}",
                                       intro=_cell(help_text).capitalize() if help_text and
                                       not sub.description else ""))
    return "\n".join(parts)


def iter_options(parser: argparse.ArgumentParser, prog: str | None = None
                 ) -> Iterable[tuple[str, str]]:
    """``(command, option)`` for every option of the parser and its subcommands (for tests)."""
    prog = prog or parser.prog
    for action in parser._actions:
        if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
            continue
        if action.help != argparse.SUPPRESS:
            yield prog, _action_name(action)
    for name, _, sub in _subparsers(parser):
        yield from iter_options(sub, f"{prog} {name}")


def gen_cli(spec: str, level: str = "2", prog: str | None = None, title: str | None = None) -> str:
    return render_parser(find_parser(spec), level=int(level), prog=prog, title=title)


# ----------------------------------------------------------------- settings
def _type_name(tp: Any) -> str:
    if isinstance(tp, str):
        return tp
    if getattr(tp, "__origin__", None) is not None:
        return str(tp).replace("typing.", "")
    return getattr(tp, "__name__", str(tp))


def _default_of(f: dataclasses.Field) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
        return f.default_factory()  # type: ignore[misc]
    return dataclasses.MISSING


def _fmt_default(value: Any) -> str:
    if value is dataclasses.MISSING:
        return "(required)"
    if dataclasses.is_dataclass(value):
        return "(see below)"
    if isinstance(value, float) and math.isnan(value):
        return "NaN (unknown)"
    if isinstance(value, list) and value and dataclasses.is_dataclass(value[0]):
        return f"{len(value)} entries (see below)"
    return _code(json.dumps(value, ensure_ascii=False, allow_nan=True))


def _describe_fields(cls: type, fallbacks: list[type]) -> dict[str, str]:
    desc = _doc_sections(cls.__doc__)
    for other in fallbacks:
        for k, v in _doc_sections(other.__doc__).items():
            desc.setdefault(k, v)
    return desc


def render_settings(cls: type, *, prefix: str = "", level: int = 3,
                    fallbacks: list[type] | None = None, seen: set[type] | None = None) -> str:
    """A field table for ``cls`` and every dataclass it nests."""
    fallbacks = fallbacks or []
    seen = set() if seen is None else seen
    seen.add(cls)
    hints = typing.get_type_hints(cls)
    desc = _describe_fields(cls, fallbacks)
    title = _code(prefix) if prefix else "Top level"
    parts = [_heading(level, title + f" ({_code(cls.__qualname__)}, {_code(cls.__module__)})"), ""]
    summary = _summary(cls.__doc__)
    if summary:
        parts += [_rst_to_md(summary), ""]
    parts += ["| field | type | default | unit | meaning |", "|---|---|---|---|---|"]
    nested: list[tuple[str, type]] = []
    for f in dataclasses.fields(cls):
        default = _default_of(f)
        key = f"{prefix}.{f.name}" if prefix else f.name
        text = desc.get(f.name, "")
        sub_cls = None
        if dataclasses.is_dataclass(default):
            sub_cls = type(default)
        elif isinstance(default, list) and default and dataclasses.is_dataclass(default[0]):
            sub_cls = type(default[0])
            key_sub = f"{key}[]"
        if sub_cls is not None and sub_cls not in seen:
            nested.append((key_sub if isinstance(default, list) else key, sub_cls))
        parts.append(f"| {_code(key)} | {_cell(_type_name(hints.get(f.name, f.type)))} | "
                     f"{_cell(_fmt_default(default))} | {_unit(f.name) or '—'} | "
                     f"{_cell(_rst_to_md(text)) or '—'} |")
    parts.append("")
    for key, sub_cls in nested:
        parts.append(render_settings(sub_cls, prefix=key, level=level, fallbacks=fallbacks,
                                     seen=seen))
    return "\n".join(parts)


def gen_settings(spec: str, level: str = "3", fallback: str = "") -> str:
    cls = _resolve(spec)
    fallbacks = [_resolve(s) for s in fallback.split(",") if s]
    return render_settings(cls, level=int(level), fallbacks=fallbacks)


def gen_settings_json(spec: str) -> str:
    obj = _resolve(spec)()
    text = json.dumps(obj.to_dict(), indent=2, ensure_ascii=False, allow_nan=True)
    home = str(Path.home())
    text = text.replace(home, "~")
    return "```text\n" + text + "\n```\n"


def gen_channel_map(spec: str) -> str:
    settings = _resolve(spec)()
    enabled = set(settings.daq.channels)
    rows = ["| line | name | role | inverted (INV) | ζ sensor angle (deg) | probe gain (V/mm) "
            "| acquired by default |", "|---|---|---|---|---|---|---|"]
    for ch in settings.channels:
        probe = ch.role in ("FH", "FV", "RH", "RV")
        rows.append(
            f"| {ch.line} | {ch.name} | {ch.role} | {'INV' if ch.inverted else 'NOR'} | "
            f"{f'{ch.sensor_angle_deg:g}' if probe else '—'} | "
            f"{f'{ch.probe_gain_v_per_m / 1000:g}' if probe else '—'} | "
            f"{'yes' if ch.line in enabled else 'no'} |")
    return "\n".join(rows) + "\n"


# ------------------------------------------------------------------ columns
def _walk(package: str) -> list[Any]:
    pkg = importlib.import_module(package)
    mods = [pkg]
    for info in pkgutil.walk_packages(pkg.__path__, package + "."):
        if info.name.rsplit(".", 1)[-1] == "__main__":
            continue
        try:
            mods.append(importlib.import_module(info.name))
        except ImportError:
            continue
    return mods


def find_column_tables(packages: Iterable[str]) -> list[tuple[str, str, tuple[str, ...], str]]:
    """``(module, NAME, columns, file name or "")`` for every ``*_COLUMNS`` tuple of strings.

    A constant re-exported by several modules is listed once, under the module
    whose source assigns it; the file it is written to is found in the source
    as ``"name.csv", NAME``.
    """
    found: dict[tuple[str, tuple[str, ...]], tuple[str, str, tuple[str, ...], str, int]] = {}
    for package in packages:
        for mod in _walk(package):
            try:
                src = inspect.getsource(mod)
            except (OSError, TypeError):
                src = ""
            for name, value in vars(mod).items():
                if not name.endswith("_COLUMNS") or not isinstance(value, (tuple, list)):
                    continue
                if not value or not all(isinstance(c, str) for c in value):
                    continue
                cols = tuple(value)
                key = (name, cols)
                defines = re.search(rf"^{name}\s*(:[^=]*)?=", src, re.M) is not None
                if key in found and not defines:
                    continue
                m = re.search(rf"[\"']([\w.]+\.(?:csv|json|h5))[\"']\s*,\s*{name}\b", src)
                fname = m.group(1) if m else (found[key][3] if key in found else "")
                pos = src.find(f"\n{name}") if defines else len(src)
                found[key] = (mod.__name__, name, cols, fname, pos)
    rows = sorted(found.values(), key=lambda r: (r[0], r[4]))
    return [r[:4] for r in rows]


def gen_columns(packages: str, level: str = "3") -> str:
    parts = []
    for module, name, cols, fname in find_column_tables(packages.split(",")):
        title = _code(fname) if fname else _code(name)
        parts += [_heading(int(level), title), "",
                  f"Columns of {_code(name)} in {_code(module)}, in file order:", "",
                  "| column | unit |", "|---|---|"]
        parts += [f"| {_code(c)} | {_unit(c) or '—'} |" for c in cols]
        parts.append("")
    if not parts:
        raise LookupError(f"no *_COLUMNS tuples found in {packages}")
    return "\n".join(parts)


# ---------------------------------------------------------------------- api
def public_modules(package: str) -> list[str]:
    """The package and its modules whose dotted names have no part starting with ``_``."""
    pkg = importlib.import_module(package)
    names = [package]
    for info in pkgutil.walk_packages(pkg.__path__, package + "."):
        if any(p.startswith("_") for p in info.name.split(".")):
            continue
        names.append(info.name)
    return sorted(names)


def gen_api(package: str, level: str = "2") -> str:
    parts = []
    for name in public_modules(package):
        parts += [_heading(int(level), _code(name)), "", "```{eval-rst}",
                  f".. automodule:: {name}", "   :members:", "   :ignore-module-all:",
                  "   :show-inheritance:", "```", ""]
    return "\n".join(parts)


# --------------------------------------------------------------------- toml
def gen_toml_keys(spec: str, config: str) -> str:
    module = _resolve(spec.partition(":")[0])
    path = Path(module.__file__).parent / "configs" / f"{config}.toml"
    text = path.read_text(encoding="utf-8")
    return f"`{module.__name__.split('.')[0]}/configs/{config}.toml`:\n\n```toml\n{text.strip()}\n```\n"


# --------------------------------------------------------------- docstring
def gen_docstring(spec: str) -> str:
    doc = inspect.getdoc(_resolve(spec)) or ""
    return "```text\n" + doc + "\n```\n"


# -------------------------------------------------------------- misc lists
def gen_list(spec: str) -> str:
    """A tuple of strings as a bullet list."""
    return "\n".join(f"- {_rst_to_md(str(item))}" for item in _resolve(spec)) + "\n"


def gen_scenarios(spec: str) -> str:
    """The named scenarios of the simulated rig: name, what it plays, length."""
    scenarios = _resolve(spec)
    from hardware_mock.rig import SimulatedRig

    rows = ["| scenario | what the simulated rig plays | length (s) |", "|---|---|---|"]
    for name, sc in scenarios.items():
        length = SimulatedRig(sc, sample_rate_hz=1000.0).duration_s
        rows.append(f"| {_code(name)} | {_cell(sc.description)} | {length:.0f} |")
    return "\n".join(rows) + "\n"


def gen_toml_schema(spec: str) -> str:
    """Every section and key a TOML rig description may hold, with its default."""
    schema = _resolve(spec)
    rows = ["| section | key | type | default | unit |", "|---|---|---|---|---|"]
    for section, keys in schema.items():
        for key, (_attr, _factor, kind, default) in keys.items():
            if default is None:
                shown = "(required)"
            elif isinstance(default, float) and math.isinf(default):
                shown = "`inf`"
            else:
                shown = _code(json.dumps(default))
            kind_text = "number or list (one per pad)" if kind == "pads" else kind
            unit = _unit(key)
            if key == "mg_mm":
                unit = "mg·mm"
            rows.append(f"| `[{section}]` | {_code(key)} | {kind_text} | {shown} | {unit or '—'} |")
    return "\n".join(rows) + "\n"


GENERATORS: dict[str, Callable[..., str]] = {
    "list": gen_list,
    "scenarios": gen_scenarios,
    "toml-schema": gen_toml_schema,
    "cli": gen_cli,
    "settings": gen_settings,
    "settings-json": gen_settings_json,
    "channel-map": gen_channel_map,
    "columns": gen_columns,
    "api": gen_api,
    "toml-keys": gen_toml_keys,
    "docstring": gen_docstring,
}


def generate(kind: str, args: list[str]) -> str:
    """Markdown for one ``{rigdocs}`` block: ``args`` are positional and ``key=value``."""
    if kind not in GENERATORS:
        raise ValueError(f"unknown rigdocs kind {kind!r}; allowed: {sorted(GENERATORS)}")
    pos = [a for a in args if "=" not in a]
    kw = dict(a.split("=", 1) for a in args if "=" in a)
    return GENERATORS[kind](*pos, **kw)


def expand(text: str, where: str = "") -> str:
    """Replace every ``{rigdocs}`` block of a page by its generated Markdown."""
    def repl(m: re.Match[str]) -> str:
        kind, *args = shlex.split(m.group("args"))
        try:
            return generate(kind, args)
        except Exception as exc:  # a build error naming the page and the block
            raise RuntimeError(f"{where}: {{rigdocs}} {m.group('args')}: "
                               f"{type(exc).__name__}: {exc}") from exc
    return _BLOCK_RE.sub(repl, text)


# -------------------------------------------------------------------- sphinx
def _source_read(app: Any, docname: str, source: list[str]) -> None:
    if "{rigdocs}" in source[0]:
        source[0] = expand(source[0], docname)


def _rubric_sections(app: Any, what: str, name: str, obj: Any, options: Any,
                     lines: list[str]) -> None:
    """Turn free-form ``Title / -----`` headings inside docstrings into rubrics.

    Module docstrings here use section-like headings (``Files``, ``Speed
    profile``) that are not numpydoc sections; reST forbids section titles
    inside a directive, so they become ``.. rubric::`` lines.  In module
    docstrings the numpydoc names become rubrics too: numpydoc leaves them
    as sections there, whose ids ("examples") clash between modules.
    """
    known = {"parameters", "returns", "yields", "receives", "other parameters", "raises",
             "warns", "warnings", "see also", "notes", "references", "examples",
             "attributes", "methods"}
    i = 0
    while i < len(lines) - 1:
        title, under = lines[i], lines[i + 1]
        if (title.strip() and under.strip() and set(under.strip()) <= set("-=~^")
                and len(under.strip()) >= max(3, len(title.strip()) - 1)
                and (what == "module" or title.strip().lower() not in known)):
            indent = title[: len(title) - len(title.lstrip())]
            lines[i: i + 2] = [f"{indent}.. rubric:: {title.strip()}", ""]
        i += 1


def make_sample_figures(out_dir: Path, sample_data: Path | None = None) -> list[Path]:
    """Process the sample coast-down and copy its PNG figures to ``out_dir``.

    The guide shows these, so its figures are those of the current code.
    ``sample_data`` is an existing sample set to use (default: write one).
    """
    import contextlib
    import io
    import shutil
    import tempfile

    from hardware_mock.sample_data import write_sample_data
    from postproc.cli import main as postproc_main

    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="rigdocs-") as tmp:
        data = sample_data
        if data is None:
            data = Path(tmp) / "sample-data"
            write_sample_data(data)
        results = Path(tmp) / "results"
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            status = postproc_main(["process", str(data / "coastdown.h5"), "--out", str(results),
                                    "--figure-set", "all", "--no-progress"])
        if status != 0:
            raise RuntimeError(f"processing the sample coast-down failed (exit {status})")
        copied = []
        for png in sorted(results.glob("*.png")):
            copied.append(Path(shutil.copy2(png, out_dir / png.name)))
    return copied


def _builder_inited(app: Any) -> None:
    folder = app.config.rigdocs_sample_figures
    if folder:
        # RIGDOCS_SAMPLE_DATA: a sample set already written (the doc tests share theirs)
        given = os.environ.get("RIGDOCS_SAMPLE_DATA")
        make_sample_figures(Path(app.srcdir) / folder, Path(given) if given else None)


def setup(app: Any) -> dict[str, Any]:
    app.add_config_value("rigdocs_sample_figures", "_generated/figures", "env")
    app.connect("builder-inited", _builder_inited)
    app.connect("source-read", _source_read)
    app.connect("autodoc-process-docstring", _rubric_sections, priority=100)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
