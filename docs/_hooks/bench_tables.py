"""MkDocs hook: include the measured tables of ``bench/results/*.md`` in the docs, verbatim.

A page writes ``<!-- include bench/results/NAME.md -->`` on a line of its own; the hook replaces
it with that file's text, so the site always shows the committed results. The tables write
norms as ``|e|``, which Markdown would read as column separators: inside table rows they are
escaped to ``\\|e\\|``.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
INCLUDE = re.compile(r"^<!-- include (bench/results/[\w.-]+\.md) -->$", re.MULTILINE)
# |x| with no space just inside either bar and no escaping backslash: a norm, not a separator
NORM = re.compile(r"(?<!\\)\|([^\s|\\][^\s|]*?)(?<!\\)\|")
SEPARATOR_ROW = re.compile(r"^\|[\s:|-]+\|$")


def escape_norms(text: str) -> str:
    """Escape the bars of ``|e|``-style norms in table rows; set tables off with blank lines."""
    out: list[str] = []
    for line in text.splitlines():
        row = line.startswith("|")
        previous_row = bool(out) and out[-1].startswith("|")
        if out and out[-1].strip() and line.strip() and row != previous_row:
            out.append("")  # a table needs a blank line before and after it
        if row and not SEPARATOR_ROW.match(line):
            line = NORM.sub(r"\\|\1\\|", line)
        out.append(line)
    return "\n".join(out)


def include(markdown: str) -> str:
    """Replace every include line of a page by the file it names (escaped)."""

    def replace(match: re.Match) -> str:
        path = ROOT / match.group(1)
        if not path.is_file():
            raise FileNotFoundError(f"docs include: {match.group(1)} does not exist")
        return escape_norms(path.read_text(encoding="utf-8"))

    return INCLUDE.sub(replace, markdown)


def on_page_markdown(markdown: str, **kwargs) -> str:
    return include(markdown)
