"""pinrobust.robot (model, loading): names, shipped and user URDFs, locked joints, configurations,
refusals with messages.

The model checks at load are in test_checks.py, payloads in test_payload.py, URDF export in
test_urdf_writer.py.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr
from conftest import PANDA_FINGERS


def test_example_robot_data_by_name(robots):
    ur5 = robots["ur5"]
    assert (ur5.nq, ur5.nv) == (6, 6)
    assert ur5.joint_names[0] == "shoulder_pan_joint"
    assert ur5.urdf_path is not None and ur5.urdf_path.is_file()
    assert ur5.visual_model is not None and ur5.visual_model.ngeoms > 0


def test_panda_with_locked_fingers_is_a_7_joint_arm(robots):
    panda = robots["panda"]
    assert panda.nv == 7
    assert all("finger" not in n for n in panda.joint_names)
    assert panda.locked_joints == tuple(PANDA_FINGERS)
    full = pr.load_robot("panda")
    # the locked fingers' mass is carried by the last body
    total = lambda m: sum(m.inertias[i].mass for i in range(1, m.njoints))  # noqa: E731
    assert total(panda.model) == pytest.approx(total(full.model), rel=1e-12)
    # the reference posture of the remaining joints is kept
    np.testing.assert_array_equal(panda.q0, full.q0[:7])


def test_shipped_planar_arm_has_textbook_mass_matrix(robots):
    # Spong et al. §7.4, m = 1 kg, l = 1 m, lc = 0.5 m, I = 1/12 kg·m²:
    # d11 = m lc² + m (l² + lc² + 2 l lc cos q2) + 2I, d12 = m (lc² + l lc cos q2) + I, d22 = m lc² + I
    arm = robots["planar_2link"]
    assert arm.joint_names == ["joint1", "joint2"]
    for q2 in (-1.0, 0.0, 0.7, 2.5):
        q = np.array([0.3, q2])
        M = pin.crba(arm.model, arm.create_data(), q)
        c2 = np.cos(q2)
        d11 = 0.25 + (1 + 0.25 + c2) + 2 / 12
        d12 = 0.25 + 0.5 * c2 + 1 / 12
        d22 = 0.25 + 1 / 12
        np.testing.assert_allclose(M, [[d11, d12], [d12, d22]], rtol=1e-12)
    # gravity torque at q = 0 (arm horizontal): m g lc + m g (l + lc), m g lc, g = 9.81
    g = pin.computeGeneralizedGravity(arm.model, arm.create_data(), np.zeros(2))
    np.testing.assert_allclose(np.abs(g), [9.81 * 2.0, 9.81 * 0.5], rtol=1e-3)


def test_urdf_path_loads(tmp_path):
    src = pr.robot.shipped_urdf_dir() / "planar_2link.urdf"
    dst = tmp_path / "my_arm.urdf"
    dst.write_text(src.read_text())
    arm = pr.load_robot(str(dst))
    assert arm.name == "my_arm" and arm.nv == 2


def test_continuous_joints_are_supported():
    kinova = pr.load_robot("kinova")  # continuous joints: nq = 9, nv = 6
    assert (kinova.nq, kinova.nv) == (9, 6) and not kinova.euclidean
    x = np.array([3.0, 0.2, 1.0, -3.0, 0.5, 2.9])
    np.testing.assert_allclose(kinova.coordinates_from_q(kinova.q_from_coordinates(x)), x, atol=1e-12)


def test_unknown_name_suggests_close_names():
    with pytest.raises(pr.exceptions.UnknownRobotError, match=r"unknown robot 'ur55'.*Did you mean 'ur5'"):
        pr.load_robot("ur55")
    with pytest.raises(KeyError):  # also a KeyError
        pr.load_robot("not_a_robot_at_all")


def test_missing_urdf_file():
    with pytest.raises(pr.exceptions.URDFError, match=r"URDF file '/nonexistent/arm.urdf' does not exist"):
        pr.load_robot("/nonexistent/arm.urdf")


def test_locking_an_unknown_joint():
    with pytest.raises(pr.exceptions.JointNotFoundError, match=r"joint 'panda_finger_joint3' is not in the model.*close names"):
        pr.load_robot("panda", locked_joints=["panda_finger_joint3"])


def test_available_robots_lists_shipped_and_erd():
    names = pr.available_robots()
    assert names["planar_2link"] == "pinrobust urdf/"
    assert names["ur5"] == "example-robot-data"


def test_a_directory_is_not_called_missing(tmp_path):
    with pytest.raises(pr.exceptions.URDFError, match=r"is a directory; expected the path of a .urdf file"):
        pr.load_robot(str(tmp_path) + "/")


def test_continuous_joints_need_unit_cos_sin_pairs():
    dp = pr.load_robot("double_pendulum_continuous")
    msg = r"continuous joint 'joint1' has \(cos θ, sin θ\) = \[3.0, 0.0\] of norm 3; expected a unit vector"
    with pytest.raises(pr.exceptions.InvalidParameterError, match="q: " + msg):
        pr.ComputedTorque(dp).torque(np.array([3.0, 0, 1, 0]), np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2))
    with pytest.raises(pr.exceptions.InvalidParameterError, match="q0: " + msg):
        pr.simulate(dp, pr.ComputedTorque(dp), pr.Setpoint(np.zeros(2)), q0=np.array([3.0, 0, 1, 0]), duration=0.01)
