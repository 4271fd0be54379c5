"""pinrobust.robot.urdf_writer: write_urdf round-trips a (perturbed) robot's inertial parameters."""

from __future__ import annotations

import numpy as np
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


def test_write_urdf_refuses_locked_joints(robots, tmp_path):
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"has locked joints .*needs the full model"):
        pr.write_urdf(robots["panda"], tmp_path / "x.urdf")
