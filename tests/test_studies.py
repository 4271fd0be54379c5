"""Sampled-data control (spec §8): tune_theta keeps the loop resolved and inside (2.24) at every rate;
the studies package's layout."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

import pinrobust as pr
from pinrobust.studies import SampledRow, sampled_data_markdown, sampled_data_study

ROOT = Path(__file__).resolve().parent.parent


def test_tuned_theta_stays_within_the_bound_at_every_rate(ur5):
    rows = sampled_data_study(ur5, scale=(0.7, 1.3), rates=(1000.0, 2000.0, 5000.0, 10000.0),
                              duration=1.0, dt=2e-5, rules=("tuned",))
    assert [r.rate_hz for r in rows] == [1000.0, 2000.0, 5000.0, 10000.0]
    for r in rows:
        assert r.gain_step <= 0.5, r  # the rate resolves the boundary layer
        assert r.within_bound, r  # |e(t)| ≤ (2.24) at every step
        assert r.max_component_ratio <= 1.0, r  # and per joint (Remark 3.2)
    # a faster rate supports a smaller θ, hence a tighter guarantee
    bounds = [r.ultimate_bound for r in rows]
    assert bounds == sorted(bounds, reverse=True)


def test_default_theta_at_1khz_is_flagged_unresolved(ur5):
    (row,) = sampled_data_study(ur5, scale=(0.7, 1.3), rates=(1000.0,), duration=0.3, dt=1e-4, rules=("default",))
    assert row.gain_step > 0.5 * 100  # θ = 0.05 at 1 kHz: two orders of magnitude past the safe limit


def test_sampled_data_markdown_has_one_line_per_row():
    rows = [SampledRow(1000.0, "tune_theta", 0.1, 0.5, 0.2, 1e-3, 2e-2, 0.05, True, 0.3),
            SampledRow(2000.0, "default θ = 0.05", 0.05, 0.05, 900.0, 3e-2, 1e-2, 3.0, False, 4.0)]
    md = sampled_data_markdown(rows, duration=1.5)
    lines = md.splitlines()
    assert "ZOH, 1.5 s" in lines[0] and len(lines) == 4 + len(rows)
    assert lines[-2] == "| 1 kHz | tune_theta | 0.1 … 0.5 | 0.2 | 0.001 | 0.02 | 0.05 | yes |"
    assert lines[-1].endswith("| NO |")
    assert json.loads(json.dumps([r.as_dict() for r in rows]))[0]["rate_hz"] == 1000.0


def test_every_study_is_importable_from_the_package():
    import importlib

    import pinrobust.studies as studies

    for name in studies.__all__:
        assert getattr(studies, name) is not None, name
    for module in studies.LAZY_MODULES:  # imported on first use: every name still reachable from the package
        for name in importlib.import_module(f"pinrobust.studies.{module}").__all__:
            assert getattr(studies, name) is not None, (module, name)
    for module in ("sampled_data", "comparison", "benchmarks", "benchmark_report", "campaign", "demo", "single_run",
                   "output", "identification", "identification_campaign", "sampled_certificate", "per_joint"):
        mod = importlib.import_module(f"pinrobust.studies.{module}")
        assert f":mod:`.{module}`" in studies.__doc__, module
        for name in mod.__all__:
            assert hasattr(mod, name), (module, name)


def test_the_command_line_does_not_import_identification():
    """`pinrobust demo` and the other commands start without scipy's optimisers: the identification studies are
    imported on first use (a fresh interpreter, so no other test has imported them)."""
    import subprocess
    import sys

    code = ("import sys, pinrobust.cli; "
            "print(sorted(m for m in sys.modules if m.startswith('pinrobust.identification') "
            "or m.startswith('pinrobust.studies.identification')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]", out


def test_joint_targeted_study_rows_and_table():
    """A short run of spec §9.2's measurement: one row per joint, finite ratios below 1, a table of them."""
    from pinrobust.studies.adversarial import adversarial_markdown, joint_targeted_study

    rows = joint_targeted_study(poles=(4.0,), duration=0.3)
    assert [r.joint for r in rows] == pr.load_robot("ur5").joint_names
    assert all(0 < r.ratio < 1 and not r.stopped for r in rows)  # the rough scale is not crossed here
    table = adversarial_markdown(rows)
    assert "**not a proven bound**" in table and table.count("| ur5 |") == 6


def test_comparison_reports_progress_after_every_cell():
    from pinrobust.studies import CONTROLLERS, controller_comparison

    calls = []
    rows = controller_comparison(robots=("ur5",), levels=("exact",), rates=(1000.0,), duration=0.2,
                                 transient=0.1, progress=lambda done, total: calls.append((done, total)))
    assert len(rows) == len(CONTROLLERS)
    assert calls == [(i, len(CONTROLLERS)) for i in range(1, len(CONTROLLERS) + 1)]


@pytest.mark.parametrize("script, study, function", [
    ("compare_controllers.py", "compare", "run_comparison"),
    ("step_and_simulation.py", "bench", "run_benchmarks"),
    ("sampled_data.py", "sampled-data", "run_sampled_data"),
    ("sampled_adversarial.py", "sampled-adversarial", "run_joint_targeted"),
    ("scale.py", "scale", "run_scale"),
    ("sampled_certificate.py", "sampled-certificate", "run_certified_campaign"),
])
def test_bench_scripts_write_to_a_fresh_folder_unless_told(script, study, function, tmp_path, monkeypatch, capsys):
    """Each bench/*.py script, run as a script with its study replaced by a recorder: the folder it is given."""
    import runpy
    import sys

    import pinrobust.studies as studies
    import pinrobust.studies.adversarial as adversarial

    seen = []
    module = adversarial if function == "run_joint_targeted" else studies
    monkeypatch.setattr(module, function, lambda out, *a, **k: seen.append(Path(out)) or "table")
    monkeypatch.chdir(tmp_path)
    before = sorted((ROOT / "bench" / "results").iterdir())
    for argv in ([], ["--out", str(tmp_path / "asked")]):
        monkeypatch.setattr(sys, "argv", [script, *argv])
        runpy.run_path(str(ROOT / "bench" / script), run_name="__main__")
    default, asked = seen
    assert default.parent == Path(".") and default.name.startswith(f"pinrobust-{study}-") and default.is_dir()
    assert asked == tmp_path / "asked"
    assert f"results in {default}" in capsys.readouterr().out
    assert sorted((ROOT / "bench" / "results").iterdir()) == before


def test_scale_benchmark_writes_a_row_per_robot_with_finite_ratios(tmp_path):
    """A smoke run of bench/scale.py's study (tiny rounds, the 3-joint chain): structure and finiteness, no timing."""
    import math

    from pinrobust.robot import serial_chain
    from pinrobust.studies import run_scale, scale_columns

    robot = serial_chain(3, directory=tmp_path)
    results = run_scale(tmp_path / "out", robots=[robot], rounds=2, calls=5, log=lambda message: None)
    saved = json.loads((tmp_path / "out" / "scale.json").read_text())
    assert saved == results and list(saved["columns"]) == list(scale_columns())
    (row,) = saved["robots"]
    assert (row["robot"], row["nv"], row["branched"]) == ("chain3", 3, False)
    mujoco = importlib.util.find_spec("mujoco") is not None
    expected = {"reference", *scale_columns()} - (set() if mujoco else {"mujoco"})
    assert set(row["columns"]) == expected
    assert row["columns"]["reference"]["ratio"] == 1.0
    for key, cell in row["columns"].items():
        for field in ("ratio", "ratio_p50", "p50_us", "p99_us", "p99_over_p50"):
            assert math.isfinite(cell[field]) and cell[field] > 0, (key, field, cell)
        assert cell["p99_over_p50"] >= 1.0, (key, cell)
    md = (tmp_path / "out" / "scale.md").read_text()
    lines = md.splitlines()
    tables = [i for i, line in enumerate(lines) if line.startswith("| joints |")]
    assert len(tables) == 2  # ratios, then p99/p50
    for i in tables:
        header, _, data = lines[i], lines[i + 1], lines[i + 2]
        assert header.count("|") == data.count("|") == 3 + len(scale_columns()) + 1
        assert data.startswith("| 3 | chain3 |")
    assert ("—" in lines[tables[0] + 2]) == (not mujoco)  # a missing peer is a dash, not a number
    assert "Φ = Cholesky" in lines[tables[0]] and "MuJoCo computed torque (peer)" in lines[tables[0]]


def test_certified_campaign_closes_at_10_khz_and_every_run_holds(tmp_path):
    """A smoke run of bench/sampled_certificate.py's study at one rate (one plant, 0.1 s runs): the tube closes,
    every run is held, the tables have the row and strict JSON."""
    from pinrobust.studies import run_certified_campaign

    text = run_certified_campaign(str(tmp_path), plants=1, duration=0.1, rates=(10000.0,))
    row = json.loads((tmp_path / "sampled_certificate.json").read_text())[0]
    assert row["closed"] and row["runs"] == 11 and row["held"] == 11 and row["violated"] == 0
    assert max(row["ultimate"]) < 0.05
    # every run's peak torque lies inside the certificate's torque bound (the runs are not clipped)
    assert len(row["torque_bound"]) == len(row["effort_limit"]) == len(row["peak_torque"]) == 6
    assert all(0 < p <= b for p, b in zip(row["peak_torque"], row["torque_bound"]))
    assert "| 10 kHz | yes |" in text and (tmp_path / "sampled_certificate.md").read_text() == text


def test_certified_campaign_with_measurement_noise_holds_every_noisy_run(tmp_path):
    """The same smoke run with velocity noise (1e-3 rad/s at 1 kHz → 1e-4 at 10 kHz) and position noise (1e-5 rad): the
    certificate is proven for both, every run (random and adversarial noise of the full size) is held, into
    sampled_certificate_noise.*."""
    from pinrobust.studies import run_certified_campaign

    text = run_certified_campaign(str(tmp_path), plants=1, duration=0.1, rates=(10000.0,), velocity_noise=1e-3,
                                  position_noise=1e-5)
    row = json.loads((tmp_path / "sampled_certificate_noise.json").read_text())[0]
    assert row["velocity_noise"] == pytest.approx(1e-4) and row["position_noise"] == 1e-5
    assert row["closed"] and row["runs"] == 11 and row["held"] == 11 and row["violated"] == 0
    assert "With measurement noise" in text and "10 kHz 0.0001 rad/s and 1e-05 rad" in text
    assert not (tmp_path / "sampled_certificate.md").exists()
