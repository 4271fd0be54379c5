"""Payloads: a rigid body carried by a joint, remembered as its own part of the model.

:func:`add_payload` returns a copy of a robot carrying one; :func:`inertia_components`
splits a model's inertias into its parts (bodies, then payloads), which the
uncertainty sets scale and bound one by one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
import pinocchio as pin

from .._validation import float_array, positive_number
from ..exceptions import FrameNotFoundError, InvalidParameterError
from .model import Robot

__all__ = ["Payload", "add_payload", "inertia_components"]


@dataclass(frozen=True)
class Payload:
    """A rigid payload carried by a joint's body.

    Attributes:
        frame: The frame it was attached at.
        joint_id: The Pinocchio joint whose body carries it.
        inertia: Its spatial inertia expressed in that joint's frame.
    """

    frame: str
    joint_id: int
    inertia: pin.Inertia

    @property
    def mass(self) -> float:
        """Mass [kg]."""
        return float(self.inertia.mass)


def add_payload(
    robot: Robot,
    frame: str,
    mass: float,
    offset=(0.0, 0.0, 0.0),
    inertia: Optional[np.ndarray] = None,
    name: Optional[str] = None,
) -> Robot:
    """A copy of ``robot`` carrying a payload at ``frame``.

    The payload's inertia is added to the body of the frame's parent joint, and
    remembered (:attr:`Robot.payloads`) so that perturbations and uncertainty
    sets can treat it as its own part.

    Args:
        robot: The robot (left unchanged).
        frame: Frame the payload is attached to (e.g. the tool frame).
        mass: Payload mass [kg], > 0.
        offset: Payload centre of mass in ``frame`` coordinates [m].
        inertia: Rotational inertia about its centre of mass [kg·m²], 3×3
            (default zero: a point mass).
        name: Name of the returned robot.

    Raises:
        FrameNotFoundError: unknown frame.
        InvalidParameterError: non-positive or non-finite mass, bad offset or inertia.
    """
    model = robot.model
    names = [f.name for f in model.frames]
    if frame not in names:
        raise FrameNotFoundError(frame, names)
    mass = positive_number("payload mass", mass, "[kg]")
    offset = float_array("payload offset", offset)
    if offset.shape != (3,) or not np.all(np.isfinite(offset)):
        raise InvalidParameterError(f"payload offset must be a finite 3-vector [m], got {offset.tolist()}")
    rot = np.zeros((3, 3)) if inertia is None else float_array("payload inertia", inertia)
    if rot.shape != (3, 3) or not np.allclose(rot, rot.T) or np.min(np.linalg.eigvalsh(rot)) < -1e-12:
        raise InvalidParameterError("payload inertia must be a symmetric positive semi-definite 3×3 matrix [kg·m²]")
    f = model.frames[model.getFrameId(frame)]
    joint_id = int(f.parentJoint)
    if joint_id == 0:
        raise InvalidParameterError(f"frame {frame!r} is fixed to the base; a payload there does not move")
    in_joint = f.placement.act(pin.Inertia(float(mass), offset, rot))
    out = robot.copy(name=name or robot.name)
    out.model.inertias[joint_id] = out.model.inertias[joint_id] + in_joint
    out.payloads = robot.payloads + (Payload(frame, joint_id, in_joint),)
    return out


def inertia_components(robot: Robot) -> list[tuple[int, np.ndarray, str]]:
    """The parts whose inertias make up the model: bodies (without payloads), then payloads.

    Returns:
        ``(joint_id, dynamic parameters π (10,), label)`` per part, where
        ``Σ π`` over the parts of a joint is that joint's inertia in the model.
    """
    model = robot.model
    parts = []
    for j in range(1, model.njoints):
        pi = model.inertias[j].toDynamicParameters().copy()
        for p in robot.payloads:
            if p.joint_id == j:
                pi -= p.inertia.toDynamicParameters()
        parts.append((j, pi, model.names[j]))
    for p in robot.payloads:
        parts.append((p.joint_id, p.inertia.toDynamicParameters().copy(), f"payload@{p.frame}"))
    return parts
