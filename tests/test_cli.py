"""The demo command, the robots listing and the runnable example."""

from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path

import pytest

from pinrobust import cli

ROOT = Path(__file__).resolve().parent.parent


def test_demo_prints_achieved_vs_guaranteed_and_beats_computed_torque():
    out = io.StringIO()
    runs = cli.run_demo(duration=1.5, out=out)
    text = out.getvalue()
    robust = runs["robust, continuous (RK4 0.2 ms)"]
    ct = runs["computed torque, continuous"]
    assert robust.verdict == "held"
    assert robust.ultimate_error < ct.ultimate_error
    assert "ultimate|e|" in text and "guaranteed" in text and "computed torque" in text
    assert f"{robust.ultimate_error:.3g}" in text and f"{robust.ultimate_bound:.3g}" in text


def test_robots_command_lists_names(capsys):
    assert cli.main(["robots"]) == 0
    out = capsys.readouterr().out
    assert "planar_2link" in out and "ur5" in out


def test_bad_robot_name_is_a_one_line_error(capsys):
    assert cli.main(["demo", "--robot", "ur55"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("pinrobust: error: unknown robot 'ur55'") and "\n" not in err


@pytest.mark.parametrize("script", sorted(p.name for p in (ROOT / "examples").glob("*.py")))
def test_examples_run(script):
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / script)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip()
