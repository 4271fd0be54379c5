"""The demo command, the robots listing and the runnable example."""

from __future__ import annotations

import io
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pinrobust as pr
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
    # the sampled law at 1 kHz, from rest on a reference that starts at rest: certified (every b_i∞ < 0.1 rad on this
    # set, docs/sampled-data.md) and held; the certificate's line says where its torque bound stands
    sampled = runs["sampled law, ZOH 1 kHz"]
    assert sampled.certificate is not None and sampled.verdict == "held"
    assert np.all(sampled.certificate.ultimate < 0.1) and sampled.max_component_ratio <= 1.0
    assert np.all(np.abs(sampled.u).max(axis=0) <= sampled.certificate.torque_bound())
    # Theorem 3 proven on top: every per-joint bound < 0.02 rad with a torque bound within the URDF effort limits
    pj = sampled.per_joint
    assert pj is not None and pj.proven and np.all(pj.ultimate < 0.02) and sampled.max_joint_bound == pj.ultimate.max()
    tb = pj.run_torque_bound(pj.start_Z(0.0))
    assert np.all(np.abs(sampled.u).max(axis=0) <= tb) and np.all(tb <= pr.load_robot("ur5").model.effortLimit)
    assert "sampled law at 1 kHz: proven certificate" in text and "within the URDF effort limits" in text
    assert "per joint (Theorem 3, proven) ẽ_i∞ = " in text
    noise = 0.01 * np.max(sampled.certificate.noise_torque_gain())
    assert f"A velocity error of 0.01 rad/s moves the torque by up to {noise:.0f} N·m" in text
    assert "It assumes exact measurements unless told noise bounds (certify(reference, velocity_noise=ε_v, " \
           "position_noise=ε_q)" in text
    assert np.allclose(sampled.q[0], pr.Sinusoid(ur5_q0(), 0.3, 0.3, phase=np.pi / 2)(0.0)[0])
    assert np.allclose(sampled.v[0], 0.0) and np.allclose(robust.v[0], 0.0)  # everything starts at rest


def ur5_q0():
    return np.array(pr.load_robot("ur5").q0)


def test_demo_takes_the_inertia_range_as_scale_lo_hi(capsys):
    assert cli.main(["demo", "--scale", "0.9", "1.2", "--duration", "0.3", "--seed", "2", "--no-certificate"]) == 0
    out = capsys.readouterr().out
    assert "declared set: factors in [0.9, 1.2]" in out and "computed torque, continuous" in out
    assert "sampled law, ZOH" not in out and "sampled law at" not in out
    for command in ("demo", "simulate", "tune"):
        assert cli.build_parser().parse_args([command, "--scale", "0.7", "1.3"] + (["--rate", "1"] if command == "tune"
                                                                                    else [])).scale == [0.7, 1.3]


def test_robots_command_lists_names(capsys):
    assert cli.main(["robots"]) == 0
    out = capsys.readouterr().out
    assert "planar_2link" in out and "ur5" in out


def test_bad_robot_name_is_a_one_line_error(capsys):
    assert cli.main(["demo", "--robot", "ur55"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("pinrobust: error: unknown robot 'ur55'") and "\n" not in err


@pytest.mark.parametrize("script", sorted(p.name for p in (ROOT / "examples").glob("*.py")))
def test_examples_run(script, tmp_path):
    """Each example runs headless from another folder; error_vs_bound.py writes its figure where it is told
    (not into the checkout's docs/img)."""
    extra = [str(tmp_path / "figure.png")] if script == "error_vs_bound.py" else []
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / script), *extra], capture_output=True, text=True,
                          timeout=300, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip()
    if extra:
        assert (tmp_path / "figure.png").stat().st_size > 10_000


def _simulate_args():
    return ["simulate", "--robot", "ur5", "--scale", "0.8", "1.3", "--seed", "3", "--duration", "0.6",
            "--dt", "2e-4", "--mode", "continuous", "--monitor-every", "10"]


def test_simulate_json_matches_the_python_api(capsys):
    import json

    import numpy as np

    import pinrobust as pr

    assert cli.main(_simulate_args() + ["--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    # the same run written with the Python API
    robot = pr.load_robot("ur5")
    plant = pr.perturb_inertia(robot, scale=(0.8, 1.3), seed=3)
    unc = pr.Uncertainty.from_scaling(robot, (0.8, 1.3))
    ref = pr.Sinusoid(center=np.array(robot.q0), amplitude=0.3, frequency=0.3)
    theta = pr.tune_theta(robot, 1 / 2e-4, ref, unc, -4.0, 4.0, duration=0.6).theta
    law = pr.RobustTracking(robot, -4.0, 4.0, theta, unc)
    res = pr.simulate(plant, law, ref, q0=np.array(robot.q0) + 0.05, duration=0.6, dt=2e-4, monitor_every=10)
    api = res.summary()
    for key in ("max_error", "ultimate_error", "ultimate_bound", "max_ratio", "max_gain_step", "max_r_actual"):
        assert summary[key] == pytest.approx(api[key], rel=1e-12), key
    for key in ("bound_held", "assumptions_held", "verdict", "mode", "dt"):
        assert summary[key] == api[key], key


def test_zoh_without_dt_picks_a_step_that_divides_the_period(capsys):
    """A zoh command at 2 kHz: the default 2e-4 s does not divide 5e-4 s, so 5e-4/3 is used;
    an explicit --dt that does not divide it is still refused (test_bad_cli_arguments...). With --mode zoh the
    default controller is the sampled-data law, its certificate proven (10 s) and Theorem 3 on top, and the run
    started at rest on a reference at rest, so the verdict is the certificate's (held); --no-per-joint keeps Theorem
    2's bounds only, --no-certify skips the proof (n/a), and
    --controller robust is the continuous law held for the period (sampled: no theorem covers it)."""
    import json

    from pinrobust.studies import default_step

    base = ["simulate", "--robot", "ur5", "--scale", "0.8", "1.4", "--mode", "zoh", "--rate", "2000", "--duration",
            "0.05", "--json"]  # (the docs' command has × [0.8, 1.3], on which Theorem 3's C7 fails: it warns)
    assert cli.main(base) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["control_period"] == pytest.approx(5e-4) and summary["dt"] == pytest.approx(5e-4 / 3)
    assert summary["controller"].startswith("SampledRobustTracking(") and summary["verdict"] == "held"
    assert summary["max_error"] < summary["ultimate_bound"] < 0.05
    # Theorem 3 proven on top by default (exact measurements): the bounds are its per-joint ones
    assert summary["per_joint_proven"] is True and summary["max_joint_bound"] < 0.01
    assert cli.main(base + ["--no-per-joint"]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert plain["per_joint_proven"] is False and plain["verdict"] == "held"
    assert plain["max_joint_bound"] > 3 * summary["max_joint_bound"]  # Theorem 2's alone: the light wrist sets it
    assert cli.main(base + ["--no-certify"]) == 0
    assert json.loads(capsys.readouterr().out)["verdict"] == "n/a"
    assert cli.main(base + ["--controller", "robust"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["controller"].startswith("RobustTracking(") and summary["verdict"] == "sampled"
    assert default_step("zoh", 1000.0) == pytest.approx(2e-4) and default_step("zoh", 3000.0) == pytest.approx(1 / 6000)
    assert default_step("continuous", None) == 2e-4


def test_simulate_writes_plot_and_summary(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    assert cli.main(_simulate_args() + ["--out", str(tmp_path), "--plot"]) == 0
    assert (tmp_path / "summary.png").stat().st_size > 10_000
    assert (tmp_path / "summary.json").is_file()
    assert "verdict" in capsys.readouterr().out


def test_json_output_stays_pure_json_when_files_are_written(tmp_path, capsys):
    """--json with --plot: stdout parses as one JSON document; the "wrote ..." lines go to stderr."""
    import json

    pytest.importorskip("matplotlib")
    assert cli.main(_simulate_args() + ["--out", str(tmp_path), "--plot", "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["verdict"] in ("held", "violated", "unresolved")
    assert f"wrote {tmp_path / 'summary.png'}" in captured.err


@pytest.mark.parametrize(
    "argv, message",
    [
        (["simulate", "--robot", "ur55"], "unknown robot 'ur55'"),
        (["simulate", "--mode", "zoh", "--rate", "-5"], "argument --rate: rate must be a finite number > 0, got -5"),
        (["simulate", "--theta", "0"], "theta must be > 0"),
        (["simulate", "--theta=-0.1,0.2"], "theta must be > 0"),
        (["simulate", "--mode", "zoh"], "--mode zoh needs --rate"),
        (["simulate", "--mode", "zoh", "--rate", "3000", "--dt", "2e-4"], "must be an integer multiple of dt"),
        (["tune", "--rate", "0"], "rate must be a finite number > 0"),
        (["simulate", "--scale", "0.3", "1.2"], "r0 = 0.7 is outside"),
        # with Φ = I, ±20 % link inertia gives ‖M̂⁻¹ΔM‖ ≈ 0.7 on the UR5: no guarantee (spec §6)
        (["simulate", "--phi", "identity"], "the sampled model error (estimated) makes ‖Φ⁻¹M̂⁻¹ΔMΦ‖ reach"),
        (["frobnicate"], "invalid choice: 'frobnicate'"),
        # the reliability review's findings
        (["simulate", "--seed", "-1"], "argument --seed: seed must be ≥ 0, got -1"),
        (["tune", "--rate", "1000", "--omega", "0"], "argument --omega: omega must be a finite number > 0, got 0"),
        (["compare", "--duration", "nan"], "argument --duration: duration must be a finite number > 0, got nan"),
        (["demo", "--dt", "-1"], "argument --dt: dt must be a finite number > 0, got -1"),
        # one spelling of the inertia range for every command: --scale LO HI
        (["demo", "--scale", "0", "1.2"], "argument --scale: scale must be a finite number > 0, got 0"),
        (["demo", "--lo", "0.9", "--hi", "1.2"], "unrecognized arguments: --lo 0.9 --hi 1.2"),
        (["simulate", "--amplitude", "nan"], "argument --amplitude: amplitude must be finite, got nan"),
        (["simulate", "--monitor-every", "-2"], "argument --monitor-every: monitor-every must be ≥ 0, got -2"),
        (["simulate", "--robot", "bravo7_gripper"], "move no mass"),
        (["simulate", "--out", "/proc/pinrobust-cannot-write"], "cannot be written"),
    ],
)
def test_bad_cli_arguments_are_one_line_errors(capsys, argv, message):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err, err
    assert err.startswith("pinrobust: error:") and message in err, err


def test_identity_phi_gets_bounds_estimated_for_identity(capsys):
    args = cli.build_parser().parse_args(["simulate", "--phi", "identity", "--scale", "0.95", "1.05"])
    built = cli.build_simulation(args)
    unc = built["uncertainty"]
    assert unc.phi.name == "identity" and not unc.proven and "ESTIMATED" in unc.description
    assert built["law"].phi.name == "identity"
    assert cli.main(["tune", "--law", "continuous", "--phi", "identity", "--scale", "0.95", "1.05", "--rate", "1000"]) == 0
    assert "phi = identity" in capsys.readouterr().out


def test_tune_prints_theta_and_bound(capsys):
    assert cli.main(["tune", "--law", "continuous", "--robot", "ur5", "--rate", "1000"]) == 0
    out = capsys.readouterr().out
    assert "theta per joint" in out and "guaranteed δ_H" in out


@pytest.mark.parametrize("command", ["demo", "robots", "simulate", "tune", "bench", "compare"])
def test_every_command_has_help_with_units(capsys, command):
    assert cli.main([command, "--help"]) == 0
    out = capsys.readouterr().out
    assert "usage: pinrobust" in out
    if command in ("simulate", "tune", "demo"):
        assert "[s]" in out or "[Hz]" in out


def test_out_pointing_at_a_file_is_refused_before_the_run(tmp_path, capsys):
    target = tmp_path / "a_file"
    target.write_text("keep me")
    assert cli.main(["simulate", "--duration", "5", "--out", str(target), "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == "", "nothing ran: the location is checked first"
    assert captured.err.strip() == (f"pinrobust: error: --out {str(target)!r} is a file; expected a folder "
                                    f"(it is created if missing)")
    assert target.read_text() == "keep me"


def test_zero_mass_urdf_is_a_one_line_error(tmp_path, capsys):
    text = (ROOT / "urdf" / "planar_2link.urdf").read_text().replace('<mass value="1.0"/>', '<mass value="0"/>')
    path = tmp_path / "massless.urdf"
    path.write_text(text)
    assert cli.main(["simulate", "--robot", str(path), "--duration", "0.01"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("pinrobust: error: robot 'massless': joints ['joint1', 'joint2'] move no mass")


def test_json_is_strict_for_computed_torque_and_monitor_off(tmp_path, capsys):
    import json

    for extra in (["--controller", "computed-torque"], ["--monitor-every", "0"]):
        out = tmp_path / extra[-1]
        assert cli.main(["simulate", "--duration", "0.05", "--dt", "1e-3", "--json", "--out", str(out), *extra]) == 0
        printed = capsys.readouterr().out
        for text in (printed, (out / "summary.json").read_text()):
            summary = json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} literal in strict JSON"))
        assert summary["verdict"] == ("n/a" if "computed-torque" in extra else "unchecked")
        assert not list(out.glob(".*")), "no temporary file left behind"
        mode = (out / "summary.json").stat().st_mode & 0o777
        umask = os.umask(0)
        os.umask(umask)
        assert mode == 0o666 & ~umask, oct(mode)  # the mode a plain write gives, not mkstemp's 0600


def test_robots_lists_only_those_that_load_and_says_how_many_are_left_out(capsys):
    from pinrobust.robot import robot_catalog

    entries = robot_catalog()
    loads = [e for e in entries if e.loads]
    floating = sum(e.kind == "floating base" for e in entries)
    assert cli.main(["robots"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines[:-1]] == [e.name for e in loads]
    assert "hector" not in " ".join(lines[:-1]) and "cassie" not in " ".join(lines[:-1])
    assert lines[-1].startswith(f"{len(loads)} robots load as fixed-base arms; {len(entries) - len(loads)} left out: "
                                f"{floating} floating base, 1 fails to build, 1 massless joints")
    assert lines[-1].endswith("(`pinrobust robots --all` lists them with the reason)")
    assert cli.main(["robots", "--all"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == len(entries) + 1
    hector = next(line for line in lines if line.startswith("hector "))
    assert "left out, floating base: example-robot-data gives it a free-flyer root joint" in hector
    assert any(line.startswith("cassie ") and "left out, fails to build" in line for line in lines)


def _snapshot(folder: Path) -> dict:
    return {p.name: p.stat().st_mtime_ns for p in folder.iterdir()} if folder.is_dir() else {}


def test_compare_writes_to_a_fresh_folder_by_default_not_bench_results(tmp_path, monkeypatch, capsys):
    from pinrobust.studies import comparison

    rows = [comparison.ComparisonRow("ur5", "exact", "1 kHz", c, 1e-3, 2e-3, 50.0, 40.0, 1e-3, None, None)
            for c in comparison.CONTROLLERS]
    seen = {}

    def fake(**kwargs):  # the grid is the study's own test; here: where its files go
        seen.update(kwargs)
        for i in range(len(rows)):
            kwargs["progress"](i + 1, len(rows))
        return rows

    monkeypatch.setattr(comparison, "controller_comparison", fake)
    monkeypatch.chdir(tmp_path)
    before = _snapshot(ROOT / "bench" / "results")
    assert cli.main(["compare", "--quick"]) == 0
    (out,) = tmp_path.glob("pinrobust-compare-*")
    assert sorted(p.name for p in out.iterdir()) == ["comparison.json", "comparison.md", "comparison.png"]
    printed = capsys.readouterr()
    assert printed.out.splitlines()[-1] == f"results in {out.relative_to(tmp_path)}"
    assert f"{len(rows)} runs in " in printed.out
    assert printed.err == "", "no bar when stderr is not a terminal"
    assert _snapshot(ROOT / "bench" / "results") == before
    assert seen["robots"] == ("ur5",)


def test_bench_writes_to_a_fresh_folder_by_default_and_to_out_when_asked(tmp_path, monkeypatch, capsys):
    calls = []

    def fake(out_dir, quick=False, log=print):
        calls.append(Path(out_dir))
        (Path(out_dir) / "results.md").write_text("table\n")

    monkeypatch.setattr(cli, "run_benchmarks", fake)
    monkeypatch.chdir(tmp_path)
    before = _snapshot(ROOT / "bench" / "results")
    assert cli.main(["bench", "--quick"]) == 0
    assert cli.main(["bench", "--quick"]) == 0  # twice in the same second: two folders
    first, second = calls
    assert first != second and first.parent == second.parent == Path(".")
    assert first.name.startswith("pinrobust-bench-") and (tmp_path / first / "results.md").is_file()
    assert capsys.readouterr().out.splitlines()[-1] == f"results in {second} (results.md, results.json)"
    assert cli.main(["bench", "--out", str(tmp_path / "mine")]) == 0
    assert calls[-1] == tmp_path / "mine"
    assert _snapshot(ROOT / "bench" / "results") == before


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_is_a_bar_on_a_terminal_and_nothing_otherwise(capsys):
    from pinrobust.studies.output import Progress

    piped = io.StringIO()
    bar = Progress("compare", unit="run", delay=0.0, stream=piped)
    for i in range(1, 4):
        bar(i, 3)
        bar.write(f"line {i}")
    assert piped.getvalue() == "" and not bar.shown
    assert capsys.readouterr().out == "line 1\nline 2\nline 3\n"  # the lines themselves, plainly

    term = _Terminal()
    bar = Progress("compare", unit="run", delay=0.0, leave=True, stream=term)
    bar(1, 3)
    assert bar.shown
    bar(3, 3)
    assert not bar.shown  # closed at the end, its last state left on the terminal
    text = term.getvalue()
    assert "compare" in text and "3/3" in text and "run" in text


@pytest.mark.slow
def test_first_import_says_it_compiles_and_a_cached_one_says_nothing(tmp_path):
    """Numba's cache in an empty folder (NUMBA_CACHE_DIR): the first import compiles (~20 s) and says so on
    stderr, in one line; the second finds the cache and prints nothing."""
    from pinrobust._compile_notice import MESSAGE

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba-cache")}
    env.pop("NUMBA_DISABLE_JIT", None)
    runs = [subprocess.run([sys.executable, "-c", "import pinrobust"], cwd=tmp_path, env=env, capture_output=True,
                           text=True, timeout=600) for _ in range(2)]
    assert [r.returncode for r in runs] == [0, 0], runs[0].stderr + runs[1].stderr
    assert runs[0].stderr == MESSAGE + "\n"
    assert runs[1].stderr == ""
    assert any((tmp_path / "numba-cache").rglob("_kernel.step_plain-*.nbi"))


@pytest.mark.parametrize("robot, reason", [
    ("planar_2link", "joint 0 (a root joint) changes the gravity torques"),
    ("double_pendulum_continuous", "the proof over a tube needs revolute joints"),
])
def test_demo_on_robots_the_certificate_does_not_cover_says_why(robot, reason):
    """The sampled law still runs (verdict n/a) and the note gives the tube proof's refusal; the demo's reference is
    in joint coordinates, so continuous joints ((cos, sin) pairs in q) run too (they failed with 'the reference has
    size 4, the robot 2 joints' before)."""
    out = io.StringIO()
    runs = cli.run_demo(robot, duration=0.2, out=out)
    sampled = runs["sampled law, ZOH 1 kHz"]
    assert sampled.certificate is None and sampled.verdict == "n/a" and sampled.stopped is None
    assert f"sampled law at 1 kHz: no certificate ({reason}" in out.getvalue()
    assert runs["robust, continuous (RK4 0.2 ms)"].verdict == "held"


def test_a_run_with_no_bound_does_not_print_bound_held_false(capsys):
    """An uncertified sampled-law run (--no-certify) has no bound: the table says so instead of 'False', which would
    read like a violation; the JSON keeps the boolean."""
    assert cli.main(["simulate", "--mode", "zoh", "--rate", "1000", "--no-certify", "--duration", "0.02"]) == 0
    out = capsys.readouterr().out
    assert "bound_held         — (no bound to hold)" in out and "verdict            n/a" in out
