"""The :class:`Robot`: a Pinocchio model with its geometry and where it came from.

The model is shared; every user (controller, plant, monitor) creates its own ``Data``.
Units are SI throughout: joint positions in [rad] or [m], velocities in [rad/s]
or [m/s], torques in [N·m] or [N].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional, Sequence

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidParameterError, JointNotFoundError
from .._validation import check_vector
from .checks import check_model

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
        locked_positions: Their configuration coordinates at the lock, one tuple per locked joint.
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
    locked_positions: tuple[tuple[float, ...], ...] = ()
    package_dirs: tuple[str, ...] = ()
    payloads: tuple = ()

    def __post_init__(self) -> None:
        if self.q0.shape != (self.model.nq,):
            self.q0 = pin.neutral(self.model)
        self.q0 = np.array(self.q0, dtype=float)
        self.q0.setflags(write=False)

    @classmethod
    def from_pinocchio(
        cls,
        model: pin.Model,
        visual_model: Optional[pin.GeometryModel] = None,
        collision_model: Optional[pin.GeometryModel] = None,
        *,
        name: Optional[str] = None,
        q0: Optional[np.ndarray] = None,
        locked_joints: Sequence[str] = (),
        urdf_path: Optional[Path | str] = None,
        package_dirs: Sequence[str] = (),
    ) -> "Robot":
        """A robot from a Pinocchio model built elsewhere, with the checks :func:`~pinrobust.load_robot` makes.

        The model is used as is (not copied): a fixed base, 1-DoF joints, physical inertias and a
        positive-definite ``M̂(q0)`` are checked exactly as for a URDF.

        Args:
            model: The rigid-body model (kinematics and inertial parameters, SI units).
            visual_model: Its visual geometry, for display only (or ``None``).
            collision_model: Its collision geometry, for display only (or ``None``).
            name: Robot name (default: ``model.name``, or ``"robot"`` when that is empty).
            q0: Reference configuration of size ``nq`` [rad] or [m] (default: ``pin.neutral(model)``).
            locked_joints: Joint names to lock at ``q0`` (as in :func:`~pinrobust.load_robot`).
            urdf_path: The URDF the model came from, if any (used by exports and the MuJoCo peer).
            package_dirs: Folders searched for ``package://`` mesh paths.

        Raises:
            InvalidParameterError: ``model`` is not a ``pinocchio.Model`` or a geometry is not a
                ``pinocchio.GeometryModel``.
            ShapeError, NonFiniteError: ``q0`` of the wrong size or not finite.
            FloatingBaseError, UnsupportedJointError, InertiaError, JointNotFoundError: as
                :func:`~pinrobust.load_robot`.
        """
        if not isinstance(model, pin.Model):
            raise InvalidParameterError(
                f"model must be a pinocchio.Model, got {type(model).__name__}; for a RobotWrapper "
                f"use load_robot(wrapper) or Robot.from_pinocchio(wrapper.model, wrapper.visual_model, "
                f"wrapper.collision_model)")
        for label, geometry in (("visual_model", visual_model), ("collision_model", collision_model)):
            if geometry is not None and not isinstance(geometry, pin.GeometryModel):
                raise InvalidParameterError(
                    f"{label} must be a pinocchio.GeometryModel or None, got {type(geometry).__name__}")
        name = str(name or model.name or "robot")
        q0 = pin.neutral(model) if q0 is None else check_vector("q0", q0, model.nq)
        robot = cls(
            name=name,
            model=model,
            visual_model=visual_model,
            collision_model=collision_model,
            urdf_path=Path(urdf_path) if urdf_path is not None else None,
            q0=q0,
            package_dirs=tuple(str(d) for d in package_dirs),
        )
        robot.check_configuration("q0", robot.q0)
        return robot._checked(locked_joints)

    def _checked(self, locked_joints: Sequence[str] = ()) -> "Robot":
        """This robot with ``locked_joints`` locked at ``q0``, after every load-time check
        (:func:`~pinrobust.robot.checks.check_model`): the one path of URDFs, example-robot-data
        robots and Pinocchio models alike."""
        robot = self._with_locked_joints(list(locked_joints)) if locked_joints else self
        check_model(robot.model, robot.name, robot.q0)
        return robot

    def _with_locked_joints(self, locked_joints: Sequence[str]) -> "Robot":
        """A reduced robot with ``locked_joints`` fixed at ``q0`` (their bodies' inertia carried by
        their parents), keeping the reference posture of the remaining joints."""
        model = self.model
        ids = []
        for jname in locked_joints:
            if not model.existJointName(jname):
                raise JointNotFoundError(jname, [model.names[i] for i in range(1, model.njoints)])
            ids.append(model.getJointId(jname))
        geoms = [g for g in (self.visual_model, self.collision_model) if g is not None]
        if geoms:
            reduced, reduced_geoms = pin.buildReducedModel(model, geoms, ids, np.asarray(self.q0))
            reduced_geoms = list(reduced_geoms)
        else:
            reduced = pin.buildReducedModel(model, ids, np.asarray(self.q0))
            reduced_geoms = []
        visual = reduced_geoms.pop(0) if self.visual_model is not None else None
        collision = reduced_geoms.pop(0) if self.collision_model is not None else None
        full_q0 = np.asarray(self.q0)

        def coordinates(joint_id: int) -> np.ndarray:
            joint = model.joints[joint_id]
            return full_q0[joint.idx_q : joint.idx_q + joint.nq]

        parts = [coordinates(model.getJointId(reduced.names[j])) for j in range(1, reduced.njoints)]
        q0 = np.concatenate(parts) if parts else np.zeros(0)
        locked_positions = tuple(tuple(float(x) for x in coordinates(i)) for i in ids)
        return Robot(
            name=self.name,
            model=reduced,
            visual_model=visual,
            collision_model=collision,
            urdf_path=self.urdf_path,
            q0=q0,
            locked_joints=tuple(locked_joints),
            locked_positions=locked_positions,
            package_dirs=self.package_dirs,
        )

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
            locked_positions=self.locked_positions,
            package_dirs=self.package_dirs,
            payloads=self.payloads,
        )

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, nq={self.nq}, nv={self.nv}, joints={self.joint_names})"
