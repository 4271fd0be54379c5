"""pinrobust.robot.payload: add_payload adds a point mass at a frame, remembered by the robot, and refuses bad ones."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr


def test_payload_is_added_and_remembered(ur5):
    loaded = pr.add_payload(ur5, "tool0", mass=2.0, offset=(0, 0, 0.05))
    j = loaded.payloads[0].joint_id
    assert loaded.model.names[j] == "wrist_3_joint"
    assert loaded.model.inertias[j].mass == pytest.approx(ur5.model.inertias[j].mass + 2.0)
    assert ur5.payloads == () and ur5.model.inertias[j].mass < loaded.model.inertias[j].mass
    # gravity torque grows by the payload's weight times its lever arm
    q = pin.neutral(ur5.model)
    g0 = pin.computeGeneralizedGravity(ur5.model, ur5.create_data(), q)
    g1 = pin.computeGeneralizedGravity(loaded.model, loaded.create_data(), q)
    assert np.linalg.norm(g1 - g0) > 1.0


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        (dict(frame="tool1", mass=1.0), pr.exceptions.FrameNotFoundError, r"frame 'tool1' is not in the model"),
        (dict(frame="tool0", mass=0.0), pr.exceptions.InvalidParameterError, r"payload mass must be > 0"),
        (dict(frame="tool0", mass=1.0, offset=(0, 0)), pr.exceptions.InvalidParameterError, r"offset must be a finite 3-vector"),
        (dict(frame="tool0", mass=1.0, inertia=-np.eye(3)), pr.exceptions.InvalidParameterError, r"positive semi-definite"),
        (dict(frame="base_link", mass=1.0), pr.exceptions.InvalidParameterError, r"fixed to the base"),
    ],
)
def test_bad_payloads(ur5, kwargs, error, message):
    with pytest.raises(error, match=message):
        pr.add_payload(ur5, **kwargs)
