"""Documentation that runs: examples/walkthrough.ipynb executed headless (nbclient, a python3 kernel of this
environment) with its outputs checked, and the package docstring's "typical use" executed as written."""

from __future__ import annotations

import contextlib
import importlib.util
import io
import re
import sys
import textwrap
from pathlib import Path

import pytest

import pinrobust as pr

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK = ROOT / "examples" / "walkthrough.ipynb"


def _docstring_example() -> str:
    """The indented block after "Typical use::" in ``pinrobust.__doc__``."""
    match = re.search(r"Typical use::\n\n((?:    .*\n|\n)+)", pr.__doc__)
    assert match, "pinrobust's docstring has no 'Typical use::' block"
    return textwrap.dedent(match.group(1))


@pytest.mark.slow
def test_package_docstring_example_runs_and_ends_held():
    namespace: dict = {}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(_docstring_example(), "pinrobust.__doc__", "exec"), namespace)
    res = namespace["res"]
    assert res.verdict == "held", res.summary()
    printed = out.getvalue().splitlines()
    assert printed[0] == repr(res) and printed[0].endswith("verdict 'held'>")
    assert printed[1] == str(res.summary()).splitlines()[0]  # the table follows


def _load_generator():
    spec = importlib.util.spec_from_file_location("make_walkthrough", ROOT / "examples" / "make_walkthrough.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_notebook_is_stored_stripped_and_matches_its_generator():
    nbformat = pytest.importorskip("nbformat")
    stored = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(stored)
    for cell in stored.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, cell.source[:60]
    built = _load_generator().build()
    assert [c.source for c in stored.cells] == [c.source for c in built.cells], (
        "examples/walkthrough.ipynb differs from examples/make_walkthrough.py: run python examples/make_walkthrough.py")
    assert "viewer(" not in "".join(c.source for c in stored.cells if c.cell_type == "code")  # no meshcat here


def _text(output) -> str:
    if output.output_type == "stream":
        return output.text
    return output.get("data", {}).get("text/plain", "")


@pytest.mark.slow
def test_walkthrough_notebook_executes_headless_and_shows_the_guarantee():
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    pytest.importorskip("matplotlib")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nb.cells.append(nbformat.v4.new_code_cell("import sys; print(sys.executable)"))  # which Python ran it
    client = nbclient.NotebookClient(nb, timeout=120, kernel_name="python3",
                                     resources={"metadata": {"path": str(ROOT)}})
    client.execute()  # raises CellExecutionError (with the traceback) if a cell fails

    code = {c.source: c for c in nb.cells if c.cell_type == "code"}

    def cell(prefix: str):
        found = [c for src, c in code.items() if src.startswith(prefix)]
        assert len(found) == 1, prefix
        return found[0]

    assert all(o.output_type != "error" for c in code.values() for o in c.outputs)
    # the kernel is this environment's Python (the venv with pinrobust installed)
    assert Path(nb.cells[-1].outputs[0].text.strip()).resolve() == Path(sys.executable).resolve()
    # res: an HTML table with the verdict
    res_out = [o for o in cell("law = pr.RobustTracking").outputs if o.output_type == "execute_result"]
    assert len(res_out) == 1
    html = res_out[0]["data"]["text/html"]
    assert html.startswith("<table>") and "<td>held</td>" in html and " rad</td>" in html
    assert res_out[0]["data"]["text/plain"].startswith("<SimulationResult RobustTracking on 'ur5-perturbed'")
    # the one-line print and the summary's keys
    printed = "".join(_text(o) for o in cell("print(res)").outputs).splitlines()
    assert printed[0].endswith("verdict 'held'>") and printed[1].startswith("held ") and printed[1].endswith(" rad")
    # the verdict cell prints held, then what it means
    verdict = "".join(_text(o) for o in cell("print(res.verdict)").outputs).splitlines()
    assert verdict[0] == "held" and verdict[1] == pr.simulation.VERDICTS["held"]
    # each plot is shown inline, once, as a PNG (not as "<Figure ...>" text only)
    for prefix in ("plots.plot_error(res)", "ct_law = pr.ComputedTorque"):
        images = [o for o in cell(prefix).outputs if "image/png" in o.get("data", {})]
        assert len(images) == 1, (prefix, [o.output_type for o in cell(prefix).outputs])
        assert len(images[0]["data"]["image/png"]) > 10_000  # base64 of a real figure
    ct_text = "".join(_text(o) for o in cell("ct_law = pr.ComputedTorque").outputs)
    assert "ComputedTorque on 'ur5-perturbed'" in ct_text and "bound none, verdict 'n/a'" in ct_text
    ratio = float(re.search(r"computed torque / robust law: (\d+)", ct_text).group(1))
    assert ratio > 10  # what the markdown says: far above the robust law's error
