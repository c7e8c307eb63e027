"""Code blocks of the documentation, as the doc tests run them.

Every fenced block tagged ``sh``, ``console`` or ``python`` in ``README.md``
and ``docs/**/*.md`` is executed.  A block that cannot run on a test machine
is marked by an HTML comment on the line(s) just before its fence, which the
rendered page does not show::

    <!-- not-run: needs an NI card -->
    ```sh
    rigdaq record --backend nidaqmx --duration 600 --out coast.h5
    ```

A block whose documented exit status is not 0 says so the same way:
``<!-- exit: 1 -->``.  Blocks of one page run in order in one folder, so a
later block can use what an earlier one wrote.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RUN_LANGUAGES = ("sh", "bash", "console", "python")
_FENCE = re.compile(r"^(?P<indent>[ ]{0,3})(?P<fence>`{3,}|~{3,})(?P<info>[^`\n]*)$")
_MARKER = re.compile(r"^\s*<!--\s*(?P<key>not-run|exit)\s*:\s*(?P<value>.*?)\s*-->\s*$")


@dataclass(frozen=True)
class Block:
    """One fenced code block of a Markdown page."""

    path: Path
    line: int  # 1-based line of the opening fence
    language: str
    code: str
    not_run: str | None = None
    exit_code: int = 0

    @property
    def page(self) -> str:
        return self.path.relative_to(ROOT).as_posix()

    @property
    def id(self) -> str:
        return f"{self.page}:{self.line}"

    @property
    def runs(self) -> bool:
        return self.language in RUN_LANGUAGES and self.not_run is None

    def script(self) -> str:
        """The text to execute (``console``: the ``$ `` lines and their continuations)."""
        if self.language != "console":
            return self.code
        out: list[str] = []
        cont = False
        for line in self.code.splitlines():
            if line.startswith("$ "):
                out.append(line[2:])
                cont = line.rstrip().endswith("\\")
            elif cont:
                out.append(line)
                cont = line.rstrip().endswith("\\")
        return "\n".join(out) + "\n"


def doc_pages() -> list[Path]:
    """README.md and every Markdown page of docs/ (build folders excluded)."""
    pages = [ROOT / "README.md"]
    pages += sorted(p for p in (ROOT / "docs").rglob("*.md")
                    if not any(part.startswith(("_", ".")) for part in
                               p.relative_to(ROOT / "docs").parts[:-1]))
    return pages


def parse_blocks(path: Path) -> list[Block]:
    """The fenced blocks of one page with their markers."""
    lines = path.read_text(encoding="utf-8").splitlines()
    blocks: list[Block] = []
    i = 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        fence, info = m.group("fence"), m.group("info").strip()
        start = i
        body: list[str] = []
        i += 1
        while i < len(lines) and not re.match(rf"^\s{{0,3}}{re.escape(fence[0])}{{{len(fence)},}}\s*$",
                                              lines[i]):
            body.append(lines[i])
            i += 1
        i += 1
        language = info.split()[0].lower() if info else ""
        markers: dict[str, str] = {}
        j = start - 1
        while j >= 0 and lines[j].strip():
            mm = _MARKER.match(lines[j])
            if not mm:
                break
            markers.setdefault(mm.group("key"), mm.group("value"))
            j -= 1
        blocks.append(Block(
            path=path, line=start + 1, language=language, code="\n".join(body) + "\n",
            not_run=markers.get("not-run"), exit_code=int(markers.get("exit", "0")),
        ))
    return blocks


def all_blocks() -> list[Block]:
    """Every executable-language block of every page, in page order."""
    return [b for page in doc_pages() for b in parse_blocks(page) if b.language in RUN_LANGUAGES]
