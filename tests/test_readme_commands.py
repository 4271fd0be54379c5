"""Every command and code block of the README and of docs/ runs as pasted.

The ```bash blocks are split into commands (one per line, ``\\`` continues a line) and the
```python blocks are run whole, each as a fresh process. A page's commands and blocks run in
the page's order in one temporary directory of the page's own holding a copy of ``examples/``
and ``urdf/`` (what a fresh clone has next to the README), with the checkout's environment
(its ``python`` and ``pinrobust`` first on ``PATH``); one test per page, so a later command may
read what an earlier one wrote and no order across tests matters. Each must exit with status 0. Where the README shows output (the demo's table), the printed columns and
verdicts must match it.

Commands that install things, or that are not quick, are recognised and skipped with the
reason (``pytest -ra`` lists them); a command of an unknown kind fails, so a new one is
either run here or given a reason. Identical commands that appear in several places run
once, on the first page that shows them.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
TIMEOUT_S = 300

FENCE = re.compile(r"^```(\w*)[^\n]*\n(.*?)^```\s*$", re.MULTILINE | re.DOTALL)
#: The two setup chains of the README: create and activate a venv, install, then run something.
SETUP = re.compile(r"^python3 -m venv \.venv && \. \.venv/bin/activate && pip install -e \S+ && (?P<rest>.+)$")

#: Commands recognised but not run, by a regular expression on the command, and why.
SKIPPED = [
    (r"^python -m pytest -q -n auto$",
     "the whole test suite, which this test is part of (.ci/run runs it)"),
    (r"^pip install ",
     "installs packages; the checkout's environment already has what the docs use"),
    (r"^mkdocs build --strict$", "tests/test_docs.py builds the site"),
    (r"^mkdocs serve$", "a web server that runs until it is stopped"),
    (r"^pinrobust bench$",
     ("the timing benchmarks take minutes and measure the machine, not correctness; "
      "tests/test_cli.py runs the command's --help")),
    (r"^python bench/\w+\.py$",
     "regenerates bench/results/ (minutes); the studies it runs have their own tests"),
    (r"^python examples/\w+\.py$",
     "tests/test_cli.py::test_examples_run runs every example, as pasted, from another folder"),
    (r"^PINROBUST_FUZZ=long ",
     "the long fuzzing profile (minutes, random); the suite runs the CI profile of tests/test_properties.py"),
]
#: Commands run here: the package's own command line and scripts, with the checkout's Python.
DEMO_HEADER = re.compile(r"^controller +ultimate\|e\| .* verdict$", re.MULTILINE)
RUN = re.compile(r"^(pinrobust( |$)|python (examples/\S+\.py|-m pinrobust)( |$))")


@dataclass
class Snippet:
    kind: str  # "bash" or "python"
    text: str
    where: list[str] = field(default_factory=list)
    expected_output: list[str] = field(default_factory=list)  # shown output blocks, if any


def _line(text: str, offset: int) -> int:
    return text.count("\n", 0, offset) + 1


def _bash_commands(body: str) -> list[str]:
    commands, current = [], ""
    for raw in body.splitlines():
        line = raw.strip()
        if current:
            line = current + " " + line
            current = ""
        if line.endswith("\\"):
            current = line[:-1].strip()
            continue
        if line and not line.startswith("#"):
            commands.append(line)
    return commands


def collect() -> list[Snippet]:
    """The bash commands and python blocks of every page, merged by text."""
    found: dict[tuple[str, str], Snippet] = {}
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        name = page.relative_to(ROOT).as_posix()
        blocks = list(FENCE.finditer(text))
        # an untagged block with the demo's header is what `pinrobust demo` prints on this page
        shown = [b.group(2) for b in blocks if not b.group(1) and DEMO_HEADER.search(b.group(2))]
        for block in blocks:
            lang, body = block.group(1), block.group(2)
            where = f"{name}:{_line(text, block.start())}"
            if lang == "python":
                items = [("python", body)]
            elif lang == "bash":
                items = [("bash", c) for c in _bash_commands(body)]
            else:
                continue
            for kind, snippet in items:
                item = found.setdefault((kind, snippet), Snippet(kind, snippet))
                item.where.append(where)
                if kind == "bash" and re.search(r"(^|&& )pinrobust demo$", snippet):
                    item.expected_output.extend(shown)
    return list(found.values())


SNIPPETS = collect()


def _id(s: Snippet) -> str:
    first = s.text.strip().splitlines()[0] if s.kind == "python" else s.text
    setup = SETUP.match(first)
    if setup:
        first = "(venv, install) && " + setup.group("rest")
    return f"{s.where[0]} {first[:60]}"


def _classify(s: Snippet) -> tuple[str | None, str | None]:
    """(what to run, why it is skipped) for a bash command: (None, None) when it is of no known kind."""
    command = s.text
    setup = SETUP.match(command)
    if setup:
        command = setup.group("rest")  # the install part: the checkout's environment has it
    for pattern, reason in SKIPPED:
        if re.search(pattern, command):
            return None, reason
    return (command, None) if RUN.match(command) else (None, None)


def _page(s: Snippet) -> str:
    return s.where[0].split(":")[0]


#: The snippets each page runs, in the page's order (a command shown on several pages runs on the first).
PAGE_RUNS: dict[str, list[Snippet]] = {}
for _s in SNIPPETS:
    if _s.kind == "python" or _classify(_s)[0] is not None:
        PAGE_RUNS.setdefault(_page(_s), []).append(_s)


def _clone(root: Path) -> Path:
    """``root`` with what a fresh clone has next to the README that the commands use."""
    for folder in ("examples", "urdf"):
        shutil.copytree(ROOT / folder, root / folder)
    return root


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    env["MPLBACKEND"] = "Agg"  # figures to files, no window
    env.pop("PYTHONPATH", None)
    return env


def _run(args: list[str], cwd: Path, where) -> str:
    try:
        done = subprocess.run(args, check=False, cwd=cwd, env=_env(), capture_output=True, text=True, timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{where}: did not finish in {TIMEOUT_S} s")
    assert done.returncode == 0, (
        f"{where}: exit status {done.returncode}\n--- stdout\n{done.stdout[-4000:]}\n--- stderr\n{done.stderr[-4000:]}"
    )
    return done.stdout


NUMBER = re.compile(r"^-?\d+(\.\d+)?(e[-+]?\d+)?$")


def _table_rows(text: str) -> dict[str, list[str]]:
    """The demo table's rows by controller label (the words before the first number), and its header."""
    rows = {}
    lines = [ln.rstrip() for ln in text.splitlines()]
    start = next(i for i, ln in enumerate(lines) if ln.lstrip().startswith("controller") and "verdict" in ln)
    rows["header"] = lines[start].split()
    for ln in lines[start + 2:]:
        if not ln.strip():
            break
        tokens = ln.split()
        k = next(i for i, t in enumerate(tokens) if NUMBER.match(t))
        rows[" ".join(tokens[:k])] = tokens[k:]
    return rows


def check_demo_output(printed: str, shown: str) -> None:
    """Same header, same rows in the same order, same verdicts; numbers within 5 %.

    The demo is deterministic, but another CPU or libm may move the last printed digit of a
    3-significant-digit number; 5 % is far below any change of behaviour (the rows differ by
    factors of 3 to 50).
    """
    got, want = _table_rows(printed), _table_rows(shown)
    assert list(got) == list(want), f"rows differ:\nprinted {list(got)}\nshown   {list(want)}"
    for label, cells in want.items():
        out = got[label]
        assert len(out) == len(cells), f"{label}: printed {out}, shown {cells}"
        for a, b in zip(out, cells):
            if NUMBER.match(b) and NUMBER.match(a):
                assert abs(float(a) - float(b)) <= 0.05 * abs(float(b)), f"{label}: printed {out}, shown {cells}"
            else:
                assert a == b, f"{label}: printed {out}, shown {cells}"  # verdicts, 'yes', '—', header words


@pytest.mark.parametrize("snippet", [s for s in SNIPPETS if s.kind == "bash"], ids=_id)
def test_command_is_run_or_skipped_with_a_reason(snippet: Snippet):
    """Every bash command is of a known kind: run by its page's test below, or skipped here with the reason."""
    command, reason = _classify(snippet)
    if reason:
        pytest.skip(f"{snippet.text!r}: {reason}")
    assert command is not None, (
        f"{snippet.where}: unrecognised command {snippet.text!r}: run it here (RUN) or skip it with a reason (SKIPPED)"
    )
    assert any(snippet is s for s in PAGE_RUNS[_page(snippet)])


@pytest.mark.parametrize("page", list(PAGE_RUNS))
def test_page_runs_as_pasted(page: str, tmp_path: Path):
    """A page's commands and python blocks, in the page's order, in one folder of its own: a later one may read what
    an earlier one wrote (``pinrobust identify`` the log of ``pinrobust excite`` in docs/identification.md), and a
    page is the unit a reader pastes, so under pytest-xdist each page is one test and no order across tests matters."""
    folder = _clone(tmp_path / "clone")
    for snippet in PAGE_RUNS[page]:
        if snippet.kind == "python":
            script = tmp_path / "block.py"
            script.write_text(snippet.text, encoding="utf-8")
            _run([sys.executable, str(script)], folder, snippet.where)
            continue
        printed = _run(["bash", "-c", _classify(snippet)[0]], folder, snippet.where)
        for shown in snippet.expected_output:
            check_demo_output(printed, shown)


def test_the_pages_have_commands_and_blocks():
    """The collector finds what the README shows: the two setup commands and the example."""
    readme = [s for s in SNIPPETS if any(w.startswith("README.md:") for w in s.where)]
    assert sum(s.kind == "bash" for s in readme) >= 2
    assert sum(s.kind == "python" for s in readme) >= 1
    demo = [s for s in readme if s.text.endswith("&& pinrobust demo")]
    assert demo and demo[0].expected_output, "the README's demo command and the table it prints"


def test_the_demo_check_catches_a_changed_verdict():
    """The output check is not vacuous: a different verdict or number is reported."""
    shown = next(s for s in SNIPPETS if s.expected_output).expected_output[0]
    check_demo_output(shown, shown)
    with pytest.raises(AssertionError):
        check_demo_output(shown.replace("held", "violated", 1), shown)
    assert "0.00204" in shown, "the README's demo row changed: update this test's number"
    with pytest.raises(AssertionError):
        check_demo_output(shown.replace("0.00204", "0.00404", 1), shown)
