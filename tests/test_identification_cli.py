"""``pinrobust excite`` and ``pinrobust identify``: from a designed excitation and a simulated log to an identified
model, its measured uncertainty set and the guarantee it gives, against the a-priori set."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import numpy as np
import pytest

import pinrobust as pr
from pinrobust import cli
from pinrobust.identification import read_log
from pinrobust.studies.identification import read_excitation, read_true_plant

#: A short excitation: one period of 20 s (base frequency 0.05 Hz), 4 harmonics.
EXCITE = ["excite", "--robot", "ur5", "--duration", "20", "--base-frequency", "0.05", "--harmonics", "4",
          "--simulate", "--plant-seed", "3"]


def _run(argv) -> tuple[int, str, str]:
    """``cli.main(argv)`` in-process: (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main(argv)
    return code, out.getvalue(), err.getvalue()


def _one_line_error(code: int, out: str, err: str) -> str:
    assert code == 2, (code, out, err)
    assert out == "", "an error prints nothing on stdout"
    lines = [line for line in err.splitlines() if not line.endswith("...")]  # progress lines end with "..."
    assert len(lines) == 1 and lines[0].startswith("pinrobust: error: ") and "Traceback" not in err, err
    return lines[0]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """One ``excite --simulate`` (text output) and one ``identify --json`` on its log."""
    root = tmp_path_factory.mktemp("ident_cli")
    sim = root / "sim"
    excite = _run(EXCITE + ["--out", str(sim)])
    assert excite[0] == 0, excite
    ident = _run(["identify", str(sim / "log.csv"), "--robot", "ur5", "--out", str(root / "ident"), "--json"])
    assert ident[0] == 0, ident
    return {"root": root, "sim": sim, "out": root / "ident", "excite": excite, "identify": ident}


def test_excite_prints_the_design_and_writes_trajectory_log_and_true_plant(runs):
    sim, (_, out, err) = runs["sim"], runs["excite"]
    assert "designing an excitation for ur5" in err and "simulating 20 s of log at 1000 Hz" in err
    assert "Excitation for ur5: 4 harmonics of 0.05 Hz (period 20 s), log 1 period(s) = 20 s" in out
    assert "condition number" in out and "limits (reached on the check grid" in out
    for name in ("excitation.npz", "log.csv", "true_plant.urdf", "true_plant.json"):
        assert f"wrote {sim / name}" in out
    with np.load(sim / "excitation.npz") as npz:
        assert set(npz.files) >= {"a", "b", "base_frequency", "center", "joint_names", "duration"}
        assert npz["a"].shape == (6, 4) and float(npz["base_frequency"]) == 0.05 and float(npz["duration"]) == 20.0
        assert list(npz["joint_names"]) == list(pr.load_robot("ur5").joint_names)
    # the saved trajectory is the one the log followed (to the encoders' noise)
    log = read_log(sim / "log.csv")
    traj = read_excitation(sim / "excitation.npz")
    q, _, _ = traj.sample_many(log.t[::500])
    assert np.max(np.abs(q - log.q[::500])) < 1e-4 and log.duration == pytest.approx(20.0)
    meta = json.loads((sim / "true_plant.json").read_text())
    assert meta["seed"] == 3 and len(meta["viscous"]) == len(meta["coulomb"]) == 6
    plant = read_true_plant(sim)
    assert plant.seed == 3 and np.allclose(plant.viscous, meta["viscous"])
    masses = [plant.robot.model.inertias[j].mass for j in range(1, 7)]
    assert np.allclose(masses, list(meta["masses"].values()), rtol=1e-12)
    assert not np.allclose(masses, [pr.load_robot("ur5").model.inertias[j].mass for j in range(1, 7)])


def test_identify_json_is_pure_and_carries_the_set_and_the_guarantee(runs):
    _, out, err = runs["identify"]
    data = json.loads(out)  # stdout is the JSON only; progress went to stderr
    assert "identifying ur5 from 20001 samples" in err
    assert data == json.loads((runs["out"] / "identification.json").read_text())
    assert data["confidence"] == 0.95 and data["base_parameters"] == 48 and data["robot"] == "ur5"
    g = data["guarantee"]
    ident, prior = g["identified"], g["apriori"]
    assert g["rate"] == 1000.0 and ident["confidence"] == 0.95 and prior["confidence"] is None
    assert 0 < ident["r0"] < 0.5 and prior["r0"] == pytest.approx(0.4)
    assert ident["check_resolved"] and ident["psi_margin"] in (2.0, 4.0, 8.0, 16.0)
    assert [r["psi_margin"] for r in ident["check_runs"]][-1] == ident["psi_margin"]
    assert prior["psi_margin"] == 2.0
    # the identified set guarantees a smaller ultimate error than the a-priori one
    assert 0 < ident["ultimate_bound"] < prior["ultimate_bound"]
    assert g["ratio"] == pytest.approx(prior["ultimate_bound"] / ident["ultimate_bound"], rel=1e-12)
    # each bound is Theorem 2.1's δ_H for its θ and γ (what a simulation's ultimate_bound reports)
    for s in (ident, prior):
        assert s["gamma"] == pytest.approx((1 - 2 * s["r0"]) / (1 - s["r0"]), rel=1e-12)
        guar = pr.Guarantee(np.full(6, -4.0), np.full(6, 4.0), np.array(s["theta"]), s["gamma"], 1.0)
        assert guar.ultimate == pytest.approx(s["ultimate_bound"], rel=1e-12)
    assert ("ESTIMATED over the region" in ident["description"]) != ident["r0_proven"]
    # r0 proven over the 0.1 rad tube around the reference (Proposition 4): proven, and below the proof for every
    # configuration
    tube = g["proven_over_tube"]
    assert g["tube_refusal"] is None and tube["width"] == 0.1 and tube["r0_proven"]
    assert "proven over the tube |q − yd(t)|∞ ≤ 0.1 rad for t ∈ [0, 3] s" in tube["description"]
    assert tube["r0"] < g["proven_every_configuration"]["r0"]
    assert tube["ultimate_bound"] < g["proven_every_configuration"]["ultimate_bound"]


def test_true_plant_is_reported_inside_the_set(runs):
    data = json.loads(runs["identify"][1])
    check = data["true_plant_check"]
    assert check["inside"] is True and check["seed"] == 3
    assert check["mahalanobis2"] <= check["chi2_radius"]
    assert "simulated logs" in check["note"]
    text = (runs["out"] / "summary.txt").read_text()
    assert "true-plant check (simulated logs only" in text and "are INSIDE the 0.95 set" in text


def test_summary_text_has_the_set_r0_and_both_guarantees(runs):
    text = (runs["out"] / "summary.txt").read_text()
    data = json.loads(runs["identify"][1])
    g = data["guarantee"]
    assert text.startswith("identified ur5: 48 base parameters")
    assert "confidence set: ellipsoid of 48 base parameters at 0.95" in text and "friction: shoulder_pan_joint F_v" in text
    assert f"r0 = {g['identified']['r0']:.3g} " in text
    assert ("PROVEN at every configuration" in text) == g["identified"]["r0_proven"]
    assert "guarantee at 1000 Hz" in text
    assert f"{g['identified']['ultimate_bound']:10.4g} rad" in text and f"{g['apriori']['ultimate_bound']:10.4g} rad" in text
    assert f"ratio a-priori / identified: {g['ratio']:.3g}" in text
    assert "a-priori ×[0.8, 1.4]" in text
    assert "identified, r0 proven over tube" in text and f"{g['proven_over_tube']['ultimate_bound']:10.4g} rad" in text
    assert "(r0 proven over the tube: for runs started on the reference at its velocity" in text
    tube_ratio = g["apriori"]["ultimate_bound"] / g["proven_over_tube"]["ultimate_bound"]
    assert f"with r0 proven over the tube: {tube_ratio:.3g})" in text


def test_identified_urdf_reloads_with_the_identified_masses_and_friction(runs):
    data = json.loads(runs["identify"][1])
    robot = pr.load_robot(runs["out"] / "identified.urdf")
    assert list(robot.joint_names) == data["joints"]
    masses = [robot.model.inertias[j].mass for j in range(1, robot.model.njoints)]
    assert masses == pytest.approx(data["masses"], rel=1e-9)
    friction = pr.urdf_friction(robot)
    assert friction.viscous == pytest.approx(data["viscous"], rel=1e-9)
    assert friction.coulomb == pytest.approx(data["coulomb"], rel=1e-9)


def test_a_log_missing_a_joint_is_a_one_line_error_naming_it(runs, tmp_path):
    log = read_log(runs["sim"] / "log.csv")
    keep = [n for n in log.joint_names if n != "wrist_3_joint"]
    path = log.select(keep).save(tmp_path / "five.csv")
    out = tmp_path / "out"
    line = _one_line_error(*_run(["identify", str(path), "--robot", "ur5", "--out", str(out)]))
    assert "wrist_3_joint" in line and str(path) in line
    assert not out.exists(), "the log is checked before the results folder is made"


@pytest.mark.parametrize("extra, message", [
    (["--confidence", "1.5"], "confidence must be a probability strictly between 0 and 1 (e.g. 0.95), got 1.5"),
    (["--confidence", "0"], "confidence must be a probability strictly between 0 and 1 (e.g. 0.95), got 0.0"),
    (["--robot", "ur55"], "unknown robot 'ur55'"),
    (["--disturbance", "noise"], "argument --disturbance: disturbance must be a number, got 'noise'"),
    (["--disturbance", "-1"], "argument --disturbance: disturbance must be ≥ 0 [N·m] or 'residual', got -1"),
    (["--rate", "0"], "argument --rate: rate must be a finite number > 0, got 0"),
    (["--tube", "-0.1"], "argument --tube: tube must be a finite number ≥ 0, got -0.1"),
    (["--topic", "/joint_states"], "topic='/joint_states' applies to ROS 2 bags only"),
])
def test_bad_identify_arguments_are_one_line_errors(runs, tmp_path, extra, message):
    out = tmp_path / "out"
    line = _one_line_error(*_run(["identify", str(runs["sim"] / "log.csv"), "--robot", "ur5", "--out", str(out)]
                                 + extra))
    assert message in line, line
    assert not out.exists()


def test_bad_logs_are_one_line_errors(tmp_path):
    missing = tmp_path / "nope.csv"
    line = _one_line_error(*_run(["identify", str(missing), "--robot", "ur5", "--out", str(tmp_path / "o")]))
    assert f"no joint log at {missing}: the path does not exist" in line
    garbage = tmp_path / "garbage.csv"
    garbage.write_text("time,position\n0,1\n")
    line = _one_line_error(*_run(["identify", str(garbage), "--robot", "ur5", "--out", str(tmp_path / "o")]))
    assert "has no column 't'" in line and str(garbage) in line
    other = tmp_path / "run.txt"
    other.write_text("1 2 3\n")
    line = _one_line_error(*_run(["identify", str(other), "--robot", "ur5", "--out", str(tmp_path / "o")]))
    assert "cannot read" in line and "supported:" in line


def test_a_bag_is_read_with_its_topic(runs, tmp_path):
    """ROS 2 bags go through read_log with --topic: a wrong topic is named with those found."""
    from pinrobust.identification import JointLog, write_rosbag

    log = read_log(runs["sim"] / "log.csv")
    short = JointLog(log.t[:50], log.q[:50], log.v[:50], log.tau[:50], log.joint_names)
    bag = write_rosbag(short, tmp_path / "bag", topic="/arm/joint_states")
    line = _one_line_error(*_run(["identify", str(bag), "--robot", "ur5", "--topic", "/joint_states",
                                  "--out", str(tmp_path / "o")]))
    assert "has no topic '/joint_states'" in line and "/arm/joint_states" in line


def test_identify_text_output_and_its_options_on_a_two_link_arm(tmp_path):
    """Without --json: the summary on stdout; --confidence, --disturbance residual and --rate reach the result."""
    code, out, err = _run(["excite", "--robot", "planar_2link", "--duration", "10", "--simulate", "--out",
                           str(tmp_path / "sim")])
    assert code == 0, err
    code, out, err = _run(["identify", str(tmp_path / "sim" / "log.csv"), "--robot", "planar_2link", "--out",
                           str(tmp_path / "id"), "--confidence", "0.9", "--disturbance", "residual", "--rate", "2000"])
    assert code == 0, err
    assert out.strip() == (tmp_path / "id" / "summary.txt").read_text().strip()
    data = json.loads((tmp_path / "id" / "identification.json").read_text())
    assert data["confidence"] == 0.9 and data["guarantee"]["rate"] == 2000.0
    assert data["disturbance"] == data["residual_bound"] > 0
    assert out.startswith("identified planar_2link: 10 base parameters")
    assert f"at confidence 0.9, d = {data['residual_bound']:.3g} N·m" in out and "guarantee at 2000 Hz" in out
    assert "are INSIDE the 0.9 set" in out
    assert 0 < data["guarantee"]["identified"]["ultimate_bound"] < data["guarantee"]["apriori"]["ultimate_bound"]


def test_lock_reaches_excite_and_identify_and_the_identified_urdf_is_the_locked_arm(tmp_path):
    """``--lock`` (a gripper's fingers on a real arm; here the UR5's last wrist joint): the design, the log and the
    identification have the other joints only, identified.urdf reloads as the locked arm (the locked joint fixed),
    and identify without ``--lock`` names the joint the log lacks; ``--effort-noise`` sets the simulated log's
    effort noise (a torque-sensor arm's 0.05 %), and a negative one is refused."""
    code, out, err = _run(["excite", "--robot", "ur5", "--lock", "wrist_3_joint", "--duration", "10",
                           "--base-frequency", "0.1", "--harmonics", "3", "--simulate", "--effort-noise", "0.0005",
                           "--out", str(tmp_path / "sim")])
    assert code == 0, err
    assert "effort noise 0.05 % of each joint's limit" in out
    log = tmp_path / "sim" / "log.csv"
    header = log.read_text().splitlines()[0]
    assert "q_wrist_2_joint" in header and "wrist_3_joint" not in header
    code, out, err = _run(["identify", str(log), "--robot", "ur5", "--lock", "wrist_3_joint", "--tube", "0",
                           "--out", str(tmp_path / "id"), "--json"])
    assert code == 0, err
    back = pr.load_robot(tmp_path / "id" / "identified.urdf")
    assert back.joint_names == ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
                                "wrist_2_joint"]
    line = _one_line_error(*_run(["identify", str(log), "--robot", "ur5", "--tube", "0", "--out", str(tmp_path / "x")]))
    assert "wrist_3_joint" in line
    line = _one_line_error(*_run(["excite", "--robot", "ur5", "--effort-noise", "-1", "--out", str(tmp_path / "y")]))
    assert "argument --effort-noise: effort-noise must be a finite number ≥ 0, got -1" in line and not (tmp_path / "y").exists()


def test_a_broken_true_plant_beside_the_log_is_refused_before_the_work(tmp_path):
    (tmp_path / "log.csv").write_text("t\n")  # never read: the side files are checked first
    (tmp_path / "true_plant.json").write_text("{not json")
    line = _one_line_error(*_run(["identify", str(tmp_path / "log.csv"), "--robot", "ur5", "--out",
                                  str(tmp_path / "o")]))
    assert "true_plant.json is not the true plant `pinrobust excite --simulate` writes" in line
    (tmp_path / "true_plant.json").write_text(json.dumps({"joints": ["a"], "viscous": [1.0], "coulomb": [1.0]}))
    line = _one_line_error(*_run(["identify", str(tmp_path / "log.csv"), "--robot", "ur5", "--out",
                                  str(tmp_path / "o")]))
    assert "true_plant.urdf is not; expected both from `pinrobust excite --simulate`" in line


def test_excite_defaults_to_a_fresh_folder_and_refuses_bad_designs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = _run(["excite", "--robot", "planar_2link", "--duration", "10", "--json"])
    assert code == 0, err
    data = json.loads(out)
    folder = Path(data["files"]["excitation"]).parent
    assert folder.name.startswith("pinrobust-excite-") and folder.parent == Path(".")
    assert (tmp_path / folder / "excitation.npz").is_file() and "log" not in data["files"] and "simulated" not in data
    assert data["robot"] == "planar_2link" and data["periods"] == 1 and data["limits_satisfied"]
    line = _one_line_error(*_run(["excite", "--robot", "ur5", "--duration", "5", "--out", str(tmp_path / "x")]))
    assert "duration = 5 s is shorter than one period of the excitation (1/base_frequency = 10 s)" in line
    line = _one_line_error(*_run(["excite", "--robot", "ur5", "--harmonics", "1"]))
    assert "argument --harmonics: harmonics must be ≥ 2, got 1" in line
    line = _one_line_error(*_run(["excite", "--out", str(tmp_path / "y")]))
    assert "the following arguments are required: --robot" in line


def test_commands_have_help_with_units(capsys):
    for command in ("excite", "identify"):
        assert cli.main([command, "--help"]) == 0
        text = capsys.readouterr().out
        assert f"usage: pinrobust {command}" in text and "[Hz]" in text


def test_guarantee_raises_psi_margin_until_the_check_run_is_resolved():
    """psi_margin 1 leaves the planar arm's transient unresolved at 1 kHz; 2 resolves it, and θ (so δ_H) doubles."""
    from pinrobust.studies.identification import demo_reference, guarantee_for

    robot = pr.load_robot("planar_2link")
    ref, unc = demo_reference(robot), pr.Uncertainty.from_scaling(robot, (0.8, 1.4))
    once = guarantee_for(robot, unc, ref, 1000.0, (1.0,), "a-priori")
    assert once.tried == ((1.0, "unresolved"),) and not once.resolved and once.max_gain_step > 0.5
    twice = guarantee_for(robot, unc, ref, 1000.0, (1.0, 2.0), "a-priori")
    assert twice.tried == ((1.0, "unresolved"), (2.0, "held")) and twice.resolved and twice.psi_margin == 2.0
    assert twice.ultimate_bound == pytest.approx(2 * once.ultimate_bound, rel=1e-12)
    assert twice.to_json()["check_runs"] == [{"psi_margin": 1.0, "verdict": "unresolved"},
                                             {"psi_margin": 2.0, "verdict": "held"}]
    with pytest.raises(pr.exceptions.InvalidParameterError, match="psi_margins is empty; expected at least one"):
        guarantee_for(robot, unc, ref, 1000.0, ())
