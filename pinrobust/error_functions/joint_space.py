"""Joint-space tracking error ``e = yd − q`` (spec §2, first row of the table)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..robot import Robot
from .base import ErrorFunction


def joint_units(model: pin.Model) -> str:
    """Unit of a joint-space error on ``model``: ``"rad"`` (revolute, continuous and helical
    joints), ``"m"`` (prismatic joints) or ``"rad, m"`` when the robot has both."""
    kinds = set()
    for joint in model.joints[1:]:
        name = joint.shortname()
        prismatic = name.startswith("JointModelP") and not name.startswith("JointModelPlanar")
        kinds.add("m" if prismatic else "rad")
    return ", ".join(u for u in ("rad", "m") if u in kinds) or "rad"


class JointSpaceError(ErrorFunction):
    """``e = yd ⊖ q``: ``D1E0 = −I``, ``ė = ẏd − q̇``, ``g = ÿd``.

    The reference ``yd`` is in joint coordinates [rad] or [m] (size ``nv``). For
    robots with continuous joints (``nq ≠ nv``) the difference is taken on the
    configuration manifold with ``pin.difference``, so an angle error is wrapped
    to (−π, π]; for the 1-DoF joints pinrobust supports the derivative of that
    difference is still exactly −I.
    """

    minus_identity = True

    def __init__(self, robot: Robot):
        super().__init__(robot.nv, robot.nv)
        self._model = robot.model
        #: [rad] for revolute joints, [m] for prismatic ones (``"rad, m"`` for a mix)
        self.units = joint_units(robot.model)
        self._euclidean = robot.euclidean
        self._neutral = pin.neutral(robot.model)
        np.copyto(self.jacobian, -np.eye(robot.nv))
        self.jacobian.setflags(write=False)

    def evaluate(self, q, v, yd, yd_dot, yd_ddot) -> None:
        if self._euclidean:
            np.subtract(yd, q, out=self.e)
        else:
            qd = pin.integrate(self._model, self._neutral, yd)
            self.e[:] = pin.difference(self._model, q, qd)
        np.subtract(yd_dot, v, out=self.e_dot)
        self.g[:] = yd_ddot
