"""The documentation: the site builds with warnings as errors, and the README stays in step.

``mkdocs build --strict`` fails on a broken link or anchor, a missing image, a page left out
of the navigation, and on every docstring warning griffe reports while generating the API
reference. The other tests check what MkDocs cannot: that the README's layout table lists
every module of the package once, that its links resolve, that its two commands are the ones
``.ci/run`` runs, that every public name has an API entry, and that the citation file
parses.
"""

from __future__ import annotations

import html
import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

import pinrobust

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
DOC_PAGES = sorted((ROOT / "docs").rglob("*.md"))


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("site")
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
                          check=False, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, f"mkdocs build --strict failed:\n{done.stdout}\n{done.stderr}"
    return out


def test_site_builds_strict(site: Path):
    assert (site / "index.html").is_file()
    assert (site / "api" / "controllers" / "index.html").is_file()


def test_api_pages_render_the_docstrings(site: Path):
    page = (site / "api" / "controllers" / "index.html").read_text(encoding="utf-8")
    text = html.unescape(re.sub(r"<[^>]+>", " ", page))
    assert "Ha–Gilbert robust tracking law" in text  # RobustTracking's docstring, not just its name
    assert "Real part of the poles" in text or "real part of the poles" in text


def test_bench_tables_are_included_as_tables(site: Path):
    """bench/results/*.md write norms as |e|: the include hook escapes them, so columns stay columns."""
    page = (site / "comparison" / "index.html").read_text(encoding="utf-8")
    header = re.search(r"<thead>(.*?)</thead>", page, re.DOTALL).group(1)
    assert header.count("<th") == 10, header
    assert "RMS |e| [rad]" in html.unescape(re.sub(r"<[^>]+>", "", header))
    included = set()
    for page in DOC_PAGES:
        included |= set(re.findall(r"^<!-- include (bench/results/[\w.-]+\.md) -->$", page.read_text(encoding="utf-8"), re.MULTILINE))
    results = {p.relative_to(ROOT).as_posix() for p in (ROOT / "bench" / "results").glob("*.md")}
    assert results <= included, f"bench results no docs page includes: {sorted(results - included)}"
    speed = (site / "speed" / "index.html").read_text(encoding="utf-8")
    assert speed.count("<table") >= 8  # step tables per robot, latency, simulation, sampled data, adversaries


def _documented() -> set[str]:
    names = set()
    for page in (ROOT / "docs" / "api").glob("*.md"):
        names |= set(re.findall(r"^::: ([\w.]+)", page.read_text(encoding="utf-8"), re.MULTILINE))
    return names


def _is_module(name: str) -> bool:
    """``name`` is an importable module (``pinrobust.tuning.SampledTuning`` is a class in one: find_spec raises)."""
    try:
        return importlib.util.find_spec(name) is not None
    except ModuleNotFoundError:
        return False


def test_every_public_name_has_an_api_entry():
    documented = _documented()
    modules = {n for n in documented if _is_module(n)}  # `::: pinrobust.phi` etc.
    missing = []
    for name in pinrobust.__all__:
        obj = getattr(pinrobust, name)
        module = getattr(obj, "__name__", None) if name in ("phi", "exceptions") else getattr(obj, "__module__", "")
        if f"pinrobust.{name}" in documented:
            continue
        if module and any(module == m or module.startswith(m + ".") for m in modules):
            continue
        missing.append(name)
    assert not missing, f"public names with no API entry (add `::: pinrobust.NAME` to a docs/api page): {missing}"
    for module in ("pinrobust.phi", "pinrobust.uncertainty", "pinrobust.exceptions", "pinrobust.viz"):
        assert module in documented


def _layout_table() -> dict[str, list[str]]:
    section = README.split("## Layout", 1)[1].split("\n## ", 1)[0]
    rows = {}
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) >= 2 and cells[0].startswith("`"):
            rows[cells[0].strip("`")] = re.findall(r"`(\w+)\.py`", cells[1])
    return rows


def test_readme_layout_lists_every_module_once():
    rows = _layout_table()
    assert "pinrobust/" in rows
    listed, actual = [], []
    for folder, modules in rows.items():
        listed += [(folder, m) for m in modules]
    for path in sorted((ROOT / "pinrobust").rglob("*.py")):
        if path.name == "__init__.py":
            continue
        rel = path.relative_to(ROOT / "pinrobust")
        folder = "pinrobust/" if len(rel.parts) == 1 else rel.parts[0] + "/"
        actual.append((folder, path.stem))
    twice = sorted({x for x in listed if listed.count(x) > 1})
    assert not twice, f"listed more than once in the README's layout table: {twice}"
    assert sorted(listed) == sorted(actual), (
        f"README layout table out of step with pinrobust/: missing {sorted(set(actual) - set(listed))}, "
        f"not in the package {sorted(set(listed) - set(actual))}"
    )


LINK = re.compile(r"\]\(([^)\s]+)\)")


def test_readme_links_resolve():
    for target in LINK.findall(README):
        if re.match(r"[a-z]+:", target):
            continue
        path = target.split("#", 1)[0]
        assert (ROOT / path).exists(), f"README links to {target}, which is not in the repository"


def test_no_link_leaves_the_repository():
    """The repository stands alone: no page points at files outside it."""
    for page in [ROOT / "README.md", ROOT / "mkdocs.yml", *DOC_PAGES]:
        text = page.read_text(encoding="utf-8")
        assert "../shared" not in text and "/work/" not in text, f"{page.relative_to(ROOT)} links outside the repository"


def test_readme_commands_are_the_ones_ci_runs():
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8").strip().splitlines()[-1]
    ci = ci.replace("pip install -q ", "pip install ")  # .ci/run only keeps pip quiet
    assert f"```bash\n{ci}\n```" in README, "the README's test command must be .ci/run's"
    demo = 'python3 -m venv .venv && . .venv/bin/activate && pip install -e . && pinrobust demo'
    assert f"```bash\n{demo}\n```" in README


def test_citation_file_parses_and_cites_the_report():
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))
    assert cff["cff-version"] == "1.2.0"
    assert cff["license"] == "BSD-3-Clause" and cff["version"] == pinrobust.__version__
    report = cff["preferred-citation"]
    assert report["type"] == "report" and report["number"] == "RSD-TR-11-84" and report["year"] == 1984
    assert [a["family-names"] for a in report["authors"]] == ["Ha", "Gilbert"]
    assert "Copyright (c) 2026, the pinrobust developers" in (ROOT / "LICENSE").read_text(encoding="utf-8")
