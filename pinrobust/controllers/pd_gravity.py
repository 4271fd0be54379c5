"""PD plus gravity compensation (Takegaki & Arimoto, 1981): the model-light baseline.

M. Takegaki and S. Arimoto, "A new feedback method for dynamic control of
manipulators", J. Dyn. Syst. Meas. Control 103(2), 1981. Globally
asymptotically stable for a set-point with an exact gravity model; it is not
meant to track a moving reference exactly.
"""

from __future__ import annotations

from typing import Optional

import numpy as np
import pinocchio as pin

from ..error_functions import JointSpaceError
from ..exceptions import InvalidParameterError
from .._validation import broadcast_parameter
from ..robot import Robot
from .base import TrackingController

__all__ = ["PDGravity"]


class PDGravity(TrackingController):
    """``u = Kp e + Kd ė + Ĝ(q)`` in joint space, ``e = yd − q``.

    By default the gains give each joint the poles ``σ ± jω`` for its own
    inertia at ``q_ref``: ``Kp_i = M̂_ii(q_ref)(σ² + ω²)`` [N·m/rad],
    ``Kd_i = −2σ M̂_ii(q_ref)`` [N·m·s/rad] (the same nominal poles as the
    model-based controllers, decoupled).

    Args:
        robot: Nominal model (Ĝ from it).
        sigma: Real part of the poles used to set the default gains [1/s].
        omega: Imaginary part of those poles [rad/s].
        kp: Explicit proportional gains (override the pole rule), > 0.
        kd: Explicit derivative gains (override the pole rule), > 0.
        q_ref: Configuration where the inertias are taken (default ``robot.q0``).
    """

    def __init__(self, robot: Robot, sigma=-4.0, omega=4.0, kp=None, kd=None, q_ref: Optional[np.ndarray] = None):
        super().__init__(robot, sigma, omega, JointSpaceError(robot))
        q_ref = np.asarray(robot.q0 if q_ref is None else q_ref, dtype=float)
        Mii = np.diag(pin.crba(robot.model, robot.create_data(), q_ref))
        self.kp = broadcast_parameter("kp", Mii * (self.sigma**2 + self.omega**2) if kp is None else kp, self.m)
        self.kd = broadcast_parameter("kd", -2.0 * self.sigma * Mii if kd is None else kd, self.m)
        if np.any(self.kp <= 0) or np.any(self.kd <= 0):
            raise InvalidParameterError(
                f"kp and kd must be > 0 [N·m/rad], [N·m·s/rad], got kp={self.kp.tolist()}, kd={self.kd.tolist()}"
            )
        self._gdata = robot.create_data()
        self._extra_acceleration = None

    def torque(self, q, v, yd, yd_dot, yd_ddot, t: float = 0.0) -> np.ndarray:
        """``u = Kp e + Kd ė + Ĝ(q)`` [N·m]; inputs are checked as for the other controllers."""
        super().torque(q, v, yd, yd_dot, yd_ddot, t)  # validates, fills e, ė (and a K1 we discard)
        last = self._last
        u = pin.computeGeneralizedGravity(self._model, self._gdata, q) + self.kp * last.e + self.kd * last.e_dot
        self._u = u
        return u

    def _k1_of_last(self) -> np.ndarray:
        return np.asarray(self._u)  # the whole torque: PD + gravity has no robust term

    def __repr__(self) -> str:
        return f"PDGravity({self.robot.name!r}, kp={np.round(self.kp, 3).tolist()}, kd={np.round(self.kd, 3).tolist()})"
