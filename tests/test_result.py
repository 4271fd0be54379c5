"""SimulationResult as a person reads it: a one-line repr, a summary table, an HTML table, the error's units,
and which bound covers a run (exact_bound_applies)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr
from pinrobust.error_functions.joint_space import joint_units
from pinrobust.simulation import VERDICTS
from pinrobust.simulation.result import RunSummary


@pytest.fixture(scope="module")
def ur5():
    return pr.load_robot("ur5")


@pytest.fixture(scope="module")
def held(ur5):
    """A resolved, monitored, 0.6 s run of the robust law on a perturbed UR5 (verdict held)."""
    unc = pr.Uncertainty.from_scaling(ur5, (0.8, 1.2))
    ref = pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3)
    law = pr.RobustTracking(ur5, -4, 4, pr.tune_theta(ur5, 5000, ref, unc, duration=0.6).theta, unc)
    plant = pr.perturb_inertia(ur5, (0.8, 1.2), seed=0)
    res = pr.simulate(plant, law, ref, q0=np.array(ur5.q0) + 0.05, duration=0.6, dt=2e-4, monitor_every=20)
    assert res.verdict == "held"
    return res


def test_repr_is_one_short_line_with_units_and_verdict(held):
    text = repr(held)
    assert "\n" not in text and len(text) < 250, text
    assert "array" not in text and "[" not in text  # no arrays dumped
    for part in ("RobustTracking", "'ur5-perturbed'", "continuous", "0.6 s", "3000 steps", "verdict 'held'"):
        assert part in text, (part, text)
    assert f"ultimate |e| = {held.ultimate_error:.3g} rad" in text
    assert f"bound {held.ultimate_bound:.3g} rad" in text
    assert str(held) == text  # print(res) shows the same line


def test_summary_is_the_json_dict_and_prints_as_a_table(held):
    s = held.summary()
    assert isinstance(s, RunSummary) and isinstance(s, dict)
    assert json.loads(json.dumps(s, allow_nan=False)) == dict(s)  # still strict JSON, key for key
    assert s["units"] == "rad" and s["verdict"] == "held" and s["duration"] == pytest.approx(0.6)
    table = str(s)
    assert repr(s) == table
    lines = table.splitlines()
    assert lines[0] == "RobustTracking on 'ur5-perturbed': continuous, 0.6 s (3000 steps)"
    assert len(lines) <= 12 and all(len(line) <= 100 for line in lines), table
    assert f"ultimate |e| (end of run)       {held.ultimate_error:.3g} rad" in table
    assert f"guaranteed ultimate bound       {held.ultimate_bound:.3g} rad" in table
    assert "Theorem 2.1 verdict             held" in table
    # the verdict's meaning, wrapped
    assert " ".join(line.strip() for line in lines[-3:]).endswith(VERDICTS["held"][-40:])


def test_html_table_for_notebooks(held):
    html = held._repr_html_()
    assert html.startswith("<table>") and html.endswith("</table>")
    assert html.count("<tr>") == len(RunSummary.ROWS) + 1  # the rows and the verdict's meaning
    assert f"<td>{held.ultimate_error:.3g} rad</td>" in html
    assert "<th style='text-align:left'>Theorem 2.1 verdict</th><td>held</td>" in html
    assert "&#x27;ur5-perturbed&#x27;" in html  # escaped, not raw


def test_summary_table_of_a_run_without_a_bound(ur5):
    ref = pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3)
    res = pr.simulate(ur5, pr.ComputedTorque(ur5), ref, duration=0.02, dt=1e-3)
    table = str(res.summary())
    assert "guaranteed ultimate bound       —" in table and "Theorem 2.1 verdict             n/a" in table
    assert "declared bounds held (monitor)  — (not monitored)" in table
    assert "bound none, verdict 'n/a'" in repr(res)


def test_units_of_each_error_function(ur5):
    assert pr.JointSpaceError(ur5).units == "rad"
    arm = pr.load_robot("ur5", locked_joints=["wrist_1_joint", "wrist_2_joint", "wrist_3_joint"])
    assert pr.FramePosition(arm, "tool0").units == "m"

    class Bare(pr.ErrorFunction):
        def evaluate(self, q, v, yd, yd_dot, yd_ddot):
            pass

    assert Bare(2, 2).units == "units of e"  # a user's error function says nothing it does not know


def test_joint_units_follow_the_joint_types():
    def chain(*joints):
        model = pin.Model()
        parent = 0
        for i, joint in enumerate(joints):
            parent = model.addJoint(parent, joint, pin.SE3.Identity(), f"j{i}")
        return model

    assert joint_units(chain(pin.JointModelRZ(), pin.JointModelRY())) == "rad"
    assert joint_units(chain(pin.JointModelPX(), pin.JointModelPZ())) == "m"
    assert joint_units(chain(pin.JointModelPX(), pin.JointModelRZ())) == "rad, m"
    assert joint_units(chain(pin.JointModelRUBZ())) == "rad"  # continuous joint: an angle


def test_result_units_of_a_frame_position_run():
    arm = pr.load_robot("planar_2link")
    tool = pr.FramePosition(arm, "tool", axes=(0, 2))
    q0 = np.array([0.3, 0.6])
    law = pr.ComputedTorque(arm, -4.0, 4.0, error=tool)
    res = pr.simulate(arm, law, pr.Setpoint(tool.position(q0)), q0=q0, duration=0.01, dt=1e-3)
    assert res.units == "m" and res.summary()["units"] == "m" and " m, bound none" in repr(res)


def test_exact_bound_applies_only_when_the_plant_is_the_model(ur5):
    ref = pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3)
    ct = pr.ComputedTorque(ur5)
    q0 = np.array(ur5.q0) + 0.05

    def run(plant, law=ct, **kw):
        return pr.simulate(plant, law, ref, q0=q0, duration=0.01, dt=1e-3, **kw)

    assert run(ur5).exact_bound_applies is True
    assert run(pr.perturb_inertia(ur5, scale=1.0)).exact_bound_applies is True  # a copy, same inertias
    assert run(pr.perturb_inertia(ur5, scale=1.1)).exact_bound_applies is False
    assert run(pr.TruePlant(ur5, viscous=np.full(6, 0.1))).exact_bound_applies is False  # friction
    assert run(ur5, disturbance=lambda t, q, v: np.full(6, 0.1)).exact_bound_applies is False
    assert run(ur5, mode="zoh", control_rate=500.0).exact_bound_applies is False  # sampled loop
    assert run(ur5, law=pr.PDGravity(ur5)).exact_bound_applies is False  # no theorem
    unc = pr.Uncertainty.from_scaling(ur5, (0.8, 1.2))
    law = pr.RobustTracking(ur5, -4, 4, 0.5, unc)
    assert run(ur5, law=law, warn=False).exact_bound_applies is True
    # a result built by hand does not know
    built = dataclasses.replace(run(ur5), exact_bound_applies=None)
    assert built.exact_bound_applies is None

