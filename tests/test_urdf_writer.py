"""pinrobust.robot.urdf_writer: write_urdf round-trips a (perturbed) robot's inertial parameters."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr


def params(robot):
    return np.concatenate([robot.model.inertias[j].toDynamicParameters() for j in range(1, robot.model.njoints)])


@pytest.mark.parametrize("name", ["ur5", "planar_2link", "talos_arm"])
def test_urdf_round_trip_preserves_inertial_parameters(robots, tmp_path, name):
    robot = robots[name]
    uset = pr.UncertaintySet(robot, mass=(0.7, 1.3), inertia=(0.6, 1.4), com_offset=0.02)
    plant = uset.sample(11).robot
    back = pr.load_robot(pr.write_urdf(plant, tmp_path / "true.urdf"))
    a, b = params(plant), params(back)
    assert not np.allclose(a, params(robot))  # it is a perturbed plant
    np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-12 * np.max(np.abs(a)))


def _same_dynamics(a, b, frame, seed):
    """M(q), RNEA(q, v, v) and a frame's placement agree at a random state (1e-12 relative: the same physics
    through two models)."""
    rng = np.random.default_rng(seed)
    q, v = rng.uniform(-1, 1, a.nq), rng.normal(size=a.nv)
    da, db = a.model.createData(), b.model.createData()
    Ma, Mb = pin.crba(a.model, da, q), pin.crba(b.model, db, q)
    np.testing.assert_allclose(Mb, Ma, rtol=0, atol=1e-12 * np.abs(Ma).max())
    ta, tb = pin.rnea(a.model, da, q, v, v), pin.rnea(b.model, db, q, v, v)
    np.testing.assert_allclose(tb, ta, rtol=0, atol=1e-12 * np.abs(ta).max())
    pin.framesForwardKinematics(a.model, da, q)
    pin.framesForwardKinematics(b.model, db, q)
    np.testing.assert_allclose(db.oMf[b.model.getFrameId(frame)].homogeneous,
                               da.oMf[a.model.getFrameId(frame)].homogeneous, atol=1e-12)


def test_locked_joints_are_written_as_fixed_joints_at_their_lock(robots, tmp_path):
    """A perturbed Panda with its fingers locked (finger 1 at 1 mm) reloads as the same 7-joint arm: the same
    joints, inertial parameters, M, RNEA and fingertip frame; a UR5 with its elbow locked at 0.7 rad likewise."""
    panda = robots["panda"]
    assert panda.locked_joints and panda.locked_positions[0] == (0.001,)
    plant = pr.UncertaintySet(panda, mass=(0.7, 1.3), inertia=(0.6, 1.4), com_offset=0.02).sample(4).robot
    back = pr.load_robot(pr.write_urdf(plant, tmp_path / "panda.urdf"))
    assert back.joint_names == plant.joint_names and not back.locked_joints
    np.testing.assert_allclose(params(back), params(plant), rtol=1e-12, atol=1e-12 * np.max(np.abs(params(plant))))
    _same_dynamics(plant, back, "panda_leftfinger", 0)
    ur5 = robots["ur5"]
    q0 = ur5.q0.copy()
    q0[ur5.model.joints[ur5.model.getJointId("elbow_joint")].idx_q] = 0.7
    bent = pr.Robot.from_pinocchio(ur5.model.copy(), q0=q0, locked_joints=["elbow_joint"], urdf_path=ur5.urdf_path)
    assert bent.locked_positions == ((0.7,),)
    back = pr.load_robot(pr.write_urdf(bent, tmp_path / "bent.urdf"))
    assert back.nv == 5
    _same_dynamics(bent, back, "tool0", 1)


def test_write_urdf_refuses_a_locked_joint_the_file_lacks(robots, tmp_path):
    ur5 = robots["ur5"]
    other = pr.Robot.from_pinocchio(ur5.model.copy(), locked_joints=["elbow_joint"],
                                    urdf_path=robots["planar_2link"].urdf_path)
    with pytest.raises(pr.exceptions.InvalidParameterError,
                       match=r"locked joint 'elbow_joint' is absent in .*planar_2link.*; write_urdf can fix revolute"):
        pr.write_urdf(other, tmp_path / "x.urdf")
