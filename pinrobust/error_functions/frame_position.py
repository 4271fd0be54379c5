"""Frame-position tracking error ``e = yd − p(q)`` (spec §2, second row of the table).

With this error K1 is resolved-acceleration control (Luh–Walker–Paul) and K2 its
robust complement. ``D1E0 = −J`` (translational Jacobian, world-aligned) must be
square, so the frame position has as many components as the robot has joints:
3 for a 3-joint arm, or 2 (a planar point, ``axes``) for a planar 2-link arm.
"""

from __future__ import annotations

from typing import Optional, Sequence

import numpy as np
import pinocchio as pin

from ..exceptions import FrameNotFoundError, InvalidParameterError
from ..robot import Robot
from . import _kinematics as _kin
from .base import ErrorFunction

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_fk = pin.forwardKinematics
_jacobians = pin.computeJointJacobians
_place = pin.updateFramePlacement
_jac = pin.getFrameJacobian
_acc = pin.getFrameClassicalAcceleration


class FramePosition(ErrorFunction):
    """``e = yd − p(q)[axes]``, ``D1E0 = −J[axes]``, ``g = ÿd − (J̇ q̇)[axes]``.

    ``p`` is the frame's origin in the world [m], ``J`` its world-aligned
    translational Jacobian, and ``J̇ q̇`` Pinocchio's classical acceleration of
    the frame at ``q̈ = 0`` (spec §2).

    Args:
        robot: The robot (its nominal model: the controller's error is computed on it).
        frame: Name of a frame of the model (a link, joint or fixed frame).
        axes: World axes tracked (0 = x, 1 = y, 2 = z); default ``(0, 1, 2)``.
            Their number must equal the number of joints.
        compiled: Compute ``p``, ``J`` and ``J̇q̇`` in one compiled pass
            (:mod:`._kinematics`, tested against Pinocchio to rounding) when every
            joint is revolute or prismatic; ``False`` (or another joint type) uses
            Pinocchio's frame functions (six calls, ~2 µs more per step).

    Raises:
        FrameNotFoundError: unknown frame (the message lists close names).
        InvalidParameterError: axes that are not distinct indices in 0..2, or a
            number of axes different from the number of joints.
    """

    #: the error is a position difference [m]
    units = "m"

    def __init__(self, robot: Robot, frame: str, axes: Optional[Sequence[int]] = None, compiled: bool = True):
        model = robot.model
        names = [f.name for f in model.frames]
        if frame not in names:
            raise FrameNotFoundError(frame, names)
        given = (0, 1, 2) if axes is None else axes
        if isinstance(given, (str, bytes)) or not hasattr(given, "__iter__") or not all(
            isinstance(a, (int, np.integer)) and not isinstance(a, bool) for a in given
        ):
            raise InvalidParameterError(
                f"axes must be distinct world axes among 0 (x), 1 (y), 2 (z), given as integers, got {axes!r}"
            )
        axes = tuple(int(a) for a in given)
        if len(set(axes)) != len(axes) or not all(0 <= a <= 2 for a in axes) or not axes:
            raise InvalidParameterError(f"axes must be distinct world axes among 0 (x), 1 (y), 2 (z), got {axes}")
        if len(axes) != robot.nv:
            raise InvalidParameterError(
                f"frame position on axes {axes} has {len(axes)} components but {robot.name!r} has "
                f"{robot.nv} joints: D1E0 must be square and nonsingular (Condition C.3). Lock joints "
                f"(e.g. load_robot('ur5', locked_joints=[wrist joints])) or choose {robot.nv} axes"
            )
        super().__init__(len(axes), robot.nv)
        self.robot = robot
        self.frame = frame
        self.frame_id = model.getFrameId(frame)
        self.axes = axes
        self._model = model
        self._data = robot.create_data()
        self._zero = np.zeros(robot.nv)
        self._idx = np.array(axes, dtype=np.int64)
        self._fidx = self._idx.astype(float)
        packed = _kin.pack(model, self.frame_id) if compiled and robot.euclidean else None
        self.compiled = packed is not None
        if packed is not None:
            #: everything the compiled pass needs (the controller fuses it with the law)
            self.fused_buffer = _kin.pack_flat(*packed, self._fidx)

    def evaluate(self, q, v, yd, yd_dot, yd_ddot) -> None:
        self.evaluate_into(q, v, yd, yd_dot, yd_ddot, self.e, self.e_dot, self.jacobian, self.g)

    def evaluate_into(self, q, v, yd, yd_dot, yd_ddot, e, e_dot, jacobian, g) -> None:
        if self.compiled:
            _kin.frame_error_flat(q, v, yd, yd_dot, yd_ddot, self.fused_buffer, e, e_dot, jacobian, g)
            return
        model, data, fid = self._model, self._data, self.frame_id
        _fk(model, data, q, v, self._zero)  # placements, velocities, accelerations at q̈ = 0
        _jacobians(model, data)  # joint Jacobians from those placements
        p = _place(model, data, fid).translation
        J6 = _jac(model, data, fid, _LWA)
        acc = _acc(model, data, fid, _LWA).linear  # J̇ q̇ (classical, world-aligned)
        _kin.fill_error(p, J6, acc, v, yd, yd_dot, yd_ddot, self._fidx, e, e_dot, jacobian, g)

    def position(self, q: np.ndarray) -> np.ndarray:
        """``p(q)[axes]`` [m]: where the frame is (a new array)."""
        pin.framesForwardKinematics(self._model, self._data, q)
        return self._data.oMf[self.frame_id].translation[self._idx].copy()

    def __repr__(self) -> str:
        return f"FramePosition({self.robot.name!r}, frame={self.frame!r}, axes={self.axes})"
