"""Writing a model back as a URDF file (e.g. a sampled true plant, to load it elsewhere)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidParameterError
from .model import Robot

__all__ = ["write_urdf"]


def write_urdf(robot: Robot, path, damping=None, friction=None) -> Path:
    """Write ``robot`` (e.g. a true plant) as a URDF file with its current inertial parameters.

    ``damping`` [N·m·s/rad] and ``friction`` [N·m] (one per joint, optional) are written as each joint's
    ``<dynamics>`` (e.g. identified friction; :func:`pinrobust.urdf_friction` reads them back).

    The robot's own URDF is read with yourdfpy and each moving joint's child link
    gets the body inertia of the model (which includes the links fixed to it and
    any payload); the links fixed to it get no inertial, so that reloading the file
    with :func:`pinrobust.load_robot` gives the same inertial parameters. A locked
    joint (``load_robot(..., locked_joints=...)``) is written as a fixed joint at its
    locked position, so the file reloads as the locked model.

    Raises:
        InvalidParameterError: the robot has no URDF, or a locked joint is not a revolute,
            continuous or prismatic joint of the file.
    """
    import yourdfpy

    if robot.urdf_path is None:
        raise InvalidParameterError(f"robot {robot.name!r} was not built from a URDF; nothing to write back")
    urdf = yourdfpy.URDF.load(str(robot.urdf_path), build_scene_graph=False, load_meshes=False,
                              load_collision_meshes=False)
    _fix_locked_joints(robot, urdf)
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
    if damping is not None or friction is not None:
        names = robot.joint_names
        damping = np.zeros(len(names)) if damping is None else np.asarray(damping, dtype=float)
        friction = np.zeros(len(names)) if friction is None else np.asarray(friction, dtype=float)
        if damping.shape != (len(names),) or friction.shape != (len(names),):
            raise InvalidParameterError(
                f"damping and friction need one value per joint ({len(names)}: {', '.join(names)}), got shapes "
                f"{damping.shape} and {friction.shape}")
        joints = {jn.name: jn for jn in urdf.robot.joints}
        for name, dv, fv in zip(names, damping, friction):
            joints[name].dynamics = yourdfpy.Dynamics(damping=float(dv), friction=float(fv))
    for link in urdf.robot.links:  # everything else is carried by a moving body in the model
        if link.name not in kept:
            link.inertial = None
    path = Path(path)
    urdf.write_xml_file(str(path))
    return path


def _fix_locked_joints(robot: Robot, urdf) -> None:
    """Turn each of ``robot``'s locked joints into a fixed joint of ``urdf`` at its locked position: its origin
    composed with the joint's motion there (a rotation about its axis, or a translation along it)."""
    joints = {jn.name: jn for jn in urdf.robot.joints}
    if len(robot.locked_positions) != len(robot.locked_joints):
        raise InvalidParameterError(
            f"robot {robot.name!r} has locked joints {list(robot.locked_joints)} but no record of where they were "
            f"locked ({len(robot.locked_positions)} positions); expected a robot from load_robot(..., locked_joints=...)")
    for name, position in zip(robot.locked_joints, robot.locked_positions):
        joint = joints.get(name)
        if joint is None or joint.type not in ("revolute", "continuous", "prismatic", "fixed"):
            kind = "absent" if joint is None else joint.type
            raise InvalidParameterError(
                f"locked joint {name!r} is {kind} in {robot.urdf_path}; write_urdf can fix revolute, continuous "
                f"and prismatic joints")
        if joint.type == "fixed":
            continue
        x = np.asarray(position, dtype=float)
        angle_or_shift = float(np.arctan2(x[1], x[0])) if x.size == 2 else float(x[0])  # (cos, sin) or one number
        axis = np.asarray(joint.axis if joint.axis is not None else (1.0, 0.0, 0.0), dtype=float)
        axis = axis / np.linalg.norm(axis)
        motion = np.eye(4)
        if joint.type == "prismatic":
            motion[:3, 3] = axis * angle_or_shift
        else:
            motion[:3, :3] = pin.AngleAxis(angle_or_shift, axis).matrix()
        origin = np.eye(4) if joint.origin is None else np.asarray(joint.origin, dtype=float)
        joint.origin = origin @ motion
        joint.type = "fixed"
        joint.limit = None
        joint.dynamics = None
        joint.mimic = None
