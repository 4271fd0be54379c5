"""The :class:`Robot`: a Pinocchio model with its geometry and where it came from.

The model is shared; every user (controller, plant, monitor) creates its own ``Data``.
Units are SI throughout: joint positions in [rad] or [m], velocities in [rad/s]
or [m/s], torques in [N·m] or [N].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidParameterError
from .._validation import check_vector

__all__ = ["Robot"]


@dataclass
class Robot:
    """A fixed-base, fully actuated robot model.

    Attributes:
        name: Robot name (example-robot-data name or URDF file stem).
        model: Pinocchio model: kinematics and inertial parameters.
        visual_model: Geometry for display, or ``None``.
        collision_model: Collision geometry, or ``None``.
        urdf_path: The URDF the model was built from, or ``None``.
        q0: A reference configuration of size ``nq`` (the SRDF's posture when there is one).
        locked_joints: Names of joints removed by locking them at ``q0``.
        package_dirs: Folders searched for ``package://`` mesh paths.
        payloads: Payloads added with :func:`pinrobust.add_payload`
            (:class:`pinrobust.robot.payload.Payload`); their inertia is part of the model.
    """

    name: str
    model: pin.Model
    visual_model: Optional[pin.GeometryModel] = None
    collision_model: Optional[pin.GeometryModel] = None
    urdf_path: Optional[Path] = None
    q0: np.ndarray = field(default_factory=lambda: np.zeros(0))
    locked_joints: tuple[str, ...] = ()
    package_dirs: tuple[str, ...] = ()
    payloads: tuple = ()

    def __post_init__(self) -> None:
        if self.q0.shape != (self.model.nq,):
            self.q0 = pin.neutral(self.model)
        self.q0 = np.array(self.q0, dtype=float)
        self.q0.setflags(write=False)

    @property
    def nq(self) -> int:
        """Size of the configuration vector."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Number of degrees of freedom (= actuated joints = size of ``e`` in joint space)."""
        return int(self.model.nv)

    @property
    def joint_names(self) -> list[str]:
        """Names of the moving joints, in velocity order."""
        return [self.model.names[i] for i in range(1, self.model.njoints)]

    @property
    def body_names(self) -> list[str]:
        """Names of the bodies carried by each joint (the joint names, as in Pinocchio)."""
        return self.joint_names

    @property
    def euclidean(self) -> bool:
        """True when ``nq == nv`` (no continuous joints): ``q`` can be subtracted directly."""
        return self.model.nq == self.model.nv

    def check_configuration(self, name: str, q) -> np.ndarray:
        """``q`` as a finite float vector of size ``nq``; continuous joints' ``(cos, sin)`` pairs of unit norm.

        Raises:
            ShapeError, NonFiniteError: wrong size, NaN or infinite entries.
            InvalidParameterError: a continuous joint's ``(cos θ, sin θ)`` pair that is not of unit norm
                (to 1e-6), with the joint named.
        """
        q = check_vector(name, q, self.nq)
        if not self.euclidean:
            model = self.model
            for j in range(1, model.njoints):
                joint = model.joints[j]
                if joint.nq == 2:
                    pair = q[joint.idx_q : joint.idx_q + 2]
                    if abs(math.hypot(pair[0], pair[1]) - 1.0) > 1e-6:
                        raise InvalidParameterError(
                            f"{name}: continuous joint {model.names[j]!r} has (cos θ, sin θ) = {pair.tolist()} "
                            f"of norm {math.hypot(pair[0], pair[1]):.6g}; expected a unit vector "
                            f"(use robot.q_from_coordinates(angles) to build q)"
                        )
        return q

    def create_data(self) -> pin.Data:
        """A fresh Pinocchio workspace for this model."""
        return self.model.createData()

    def q_from_coordinates(self, x: np.ndarray) -> np.ndarray:
        """Configuration (size ``nq``) from joint coordinates (size ``nv``, [rad] or [m]).

        Joint coordinates are the tangent coordinates from the neutral
        configuration; for revolute and prismatic joints they are the joint
        positions themselves, for a continuous joint its angle.
        """
        if self.euclidean:
            return np.asarray(x, dtype=float).copy()
        return pin.integrate(self.model, pin.neutral(self.model), np.asarray(x, dtype=float))

    def coordinates_from_q(self, q: np.ndarray) -> np.ndarray:
        """Joint coordinates (size ``nv``) of a configuration; inverse of :meth:`q_from_coordinates`."""
        if self.euclidean:
            return np.asarray(q, dtype=float).copy()
        return pin.difference(self.model, pin.neutral(self.model), np.asarray(q, dtype=float))

    def mass_matrix_blocks(self) -> list[int]:
        """End indices (in velocity order) of the diagonal blocks of ``M(q)``.

        Joints in different subtrees of the fixed base never couple, so ``M`` is
        block diagonal with one block per subtree (e.g. Baxter: head, right arm, left
        arm). Pinocchio numbers joints depth first, so each subtree is a contiguous
        range; if it were not, one block is returned.
        """
        model = self.model
        ends: list[int] = []
        covered = 0
        for j in range(1, model.njoints):
            if model.parents[j] == 0 and covered > 0:
                ends.append(covered)
            joint = model.joints[j]
            if joint.idx_v != covered:
                return [self.nv]
            covered += joint.nv
        ends.append(covered)
        return ends

    def copy(self, name: Optional[str] = None) -> "Robot":
        """An independent copy (deep-copied model) sharing nothing mutable with this one."""
        return Robot(
            name=name or self.name,
            model=self.model.copy(),
            visual_model=self.visual_model,
            collision_model=self.collision_model,
            urdf_path=self.urdf_path,
            q0=np.array(self.q0),
            locked_joints=self.locked_joints,
            package_dirs=self.package_dirs,
            payloads=self.payloads,
        )

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, nq={self.nq}, nv={self.nv}, joints={self.joint_names})"
