"""The "true" robot: a copy of the nominal model with perturbed inertial parameters.

The controller is given the nominal :class:`~pinrobust.robot.Robot`; the
simulator integrates a perturbed copy built here. The nominal model is never
modified.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Mapping, Optional, Sequence, Union

import numpy as np
import pinocchio as pin

from dataclasses import dataclass

from .exceptions import FrameNotFoundError, InvalidParameterError, JointNotFoundError, ShapeError, _float_array, positive_number, seed_value
from .robot import Robot

__all__ = ["perturb_inertia", "add_payload", "Payload", "inertia_components", "write_urdf"]

logger = logging.getLogger(__name__)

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
    offset = _float_array("payload offset", offset)
    if offset.shape != (3,) or not np.all(np.isfinite(offset)):
        raise InvalidParameterError(f"payload offset must be a finite 3-vector [m], got {offset.tolist()}")
    rot = np.zeros((3, 3)) if inertia is None else _float_array("payload inertia", inertia)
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


Scale = Union[tuple[float, float], Sequence[float], np.ndarray, Mapping[str, float]]


def _factors(robot: Robot, scale: Scale, rng: np.random.Generator) -> np.ndarray:
    names = robot.body_names
    nb = len(names)
    if isinstance(scale, Mapping):
        factors = np.ones(nb)
        for body, value in scale.items():
            if body not in names:
                raise JointNotFoundError(body, names)
            factors[names.index(body)] = float(_float_array(f"scale[{body!r}]", value))
        return factors
    if isinstance(scale, tuple) and len(scale) == 2:
        lo, hi = (float(x) for x in _float_array("scale", scale))
        if not (0.0 < lo <= hi) or not np.isfinite(hi):
            raise InvalidParameterError(
                f"scale range {scale!r} must satisfy 0 < lo ≤ hi (factors multiply masses and inertias)"
            )
        return rng.uniform(lo, hi, size=nb)
    arr = _float_array("scale", scale)
    if arr.ndim == 0:
        return np.full(nb, float(arr))
    if arr.shape != (nb,):
        raise ShapeError(
            "scale",
            f"a (lo, hi) tuple, a scalar, a mapping body -> factor, or ({nb},) factors for bodies {names}",
            arr.shape,
        )
    return arr.copy()


def perturb_inertia(
    robot: Robot,
    scale: Scale = (0.8, 1.2),
    seed: Optional[int] = None,
    name: Optional[str] = None,
    payload_scale: Optional[Union[tuple[float, float], Sequence[float], float]] = None,
) -> Robot:
    """A true plant whose bodies' spatial inertias are scaled.

    Body ``k``'s mass and its rotational inertia about its centre of mass are
    multiplied by the same factor ``s_k`` (the centre of mass does not move), so
    its whole spatial inertia becomes ``s_k I_k``. This is the set that
    :meth:`pinrobust.Uncertainty.from_scaling` bounds exactly.

    Args:
        robot: The nominal robot (left unchanged).
        scale: ``(lo, hi)`` tuple: factors drawn uniformly per body (a 2-tuple is
            always read as a range); a scalar: one factor for every body; a sequence of
            one factor per body (in :attr:`Robot.body_names` order); or a mapping
            ``{body_name: factor}`` (others keep factor 1).
        seed: Seed of the random generator used for a range (reproducible plants).
        name: Name of the returned robot (default ``"<name>-perturbed"``).
        payload_scale: Factors for the robot's payloads (:func:`add_payload`), in
            the same forms as ``scale`` (default: payloads unchanged). The body
            factors then apply to each body without its payload.

    Returns:
        A new robot with an independent, perturbed model.

    Raises:
        InvalidParameterError: non-positive or non-finite factors.
        ShapeError: a factor vector of the wrong length.
        JointNotFoundError: an unknown body name in a mapping.
    """
    if seed is not None:
        seed = seed_value("seed", seed)
    rng = np.random.default_rng(seed)
    factors = _factors(robot, scale, rng)
    if not np.all(np.isfinite(factors)) or np.any(factors <= 0):
        raise InvalidParameterError(
            f"inertia scale factors must be finite and > 0, got {factors.tolist()}"
        )
    np_ = len(robot.payloads)
    if payload_scale is None:
        pfactors = np.ones(np_)
    elif isinstance(payload_scale, tuple) and len(payload_scale) == 2:
        lo, hi = (float(x) for x in _float_array("payload_scale", payload_scale))
        if not (0.0 < lo <= hi) or not np.isfinite(hi):
            raise InvalidParameterError(f"payload_scale range {payload_scale!r} must satisfy 0 < lo ≤ hi")
        pfactors = rng.uniform(lo, hi, size=np_)
    else:
        pfactors = _float_array("payload_scale", payload_scale)
        if pfactors.ndim == 0:
            pfactors = np.full(np_, float(pfactors))
        elif pfactors.shape != (np_,):
            raise ShapeError("payload_scale", f"a (lo, hi) tuple, a scalar or ({np_},) factors", pfactors.shape)
    if not np.all(np.isfinite(pfactors)) or np.any(pfactors <= 0):
        raise InvalidParameterError(f"payload scale factors must be finite and > 0, got {pfactors.tolist()}")
    plant = robot.copy(name=name or f"{robot.name}-perturbed")
    model = plant.model
    parts = inertia_components(robot)
    total = {j: np.zeros(10) for j in range(1, model.njoints)}
    nb = model.njoints - 1
    for i, (j, pi, _) in enumerate(parts):
        total[j] += (factors[i] if i < nb else pfactors[i - nb]) * pi
    for j, pi in total.items():
        model.inertias[j] = pin.Inertia.FromDynamicParameters(pi)
    plant.inertia_scales = factors
    plant.payload_scales = pfactors
    logger.debug("perturbed %s with factors %s", robot.name, factors)
    return plant


def write_urdf(robot: Robot, path) -> Path:
    """Write ``robot`` (e.g. a true plant) as a URDF file with its current inertial parameters.

    The robot's own URDF is read with yourdfpy and each moving joint's child link
    gets the body inertia of the model (which includes the links fixed to it and
    any payload); the links fixed to it get no inertial, so that reloading the file
    with :func:`pinrobust.load_robot` gives the same inertial parameters.

    Raises:
        InvalidParameterError: the robot has no URDF, or has locked joints (their
            subtree is merged in the model but still moves in the file).
    """
    import yourdfpy

    if robot.urdf_path is None:
        raise InvalidParameterError(f"robot {robot.name!r} was not built from a URDF; nothing to write back")
    if robot.locked_joints:
        raise InvalidParameterError(
            f"robot {robot.name!r} has locked joints {list(robot.locked_joints)}; write_urdf needs the full model"
        )
    urdf = yourdfpy.URDF.load(str(robot.urdf_path), build_scene_graph=False, load_meshes=False,
                              load_collision_meshes=False)
    model = robot.model
    moving = {}
    for j in range(1, model.njoints):
        moving[model.names[j]] = model.inertias[j]
    children = {jn.name: jn.child for jn in urdf.robot.joints}
    kept = set()
    for jname, inertia in moving.items():
        link = urdf.link_map[children[jname]]
        origin = np.eye(4)
        origin[:3, 3] = inertia.lever
        link.inertial = yourdfpy.Inertial(origin=origin, mass=float(inertia.mass), inertia=np.array(inertia.inertia))
        kept.add(link.name)
    for link in urdf.robot.links:  # everything else is carried by a moving body in the model
        if link.name not in kept:
            link.inertial = None
    path = Path(path)
    urdf.write_xml_file(str(path))
    return path
