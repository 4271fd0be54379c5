"""Joint-space tracking error ``e = yd − q`` (spec §2, first row of the table)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..robot import Robot
from .base import ErrorFunction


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
