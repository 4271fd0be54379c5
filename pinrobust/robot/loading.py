"""Robot loading: example-robot-data robots by name, shipped or user URDF files."""

from __future__ import annotations

import contextlib
import io
import logging
from pathlib import Path
from typing import Sequence

import numpy as np
import pinocchio as pin

from ..exceptions import JointNotFoundError, UnknownRobotError, UnsupportedJointError, URDFError

from .checks import check_fixed_base, check_inertias, check_urdf_inertials
from .model import Robot

__all__ = ["load_robot", "available_robots", "shipped_urdf_dir"]

logger = logging.getLogger(__name__)


def shipped_urdf_dir() -> Path:
    """Folder holding the URDF files that pinrobust ships (``urdf/``)."""
    inside = Path(__file__).resolve().parent.parent / "urdf"
    if inside.is_dir():
        return inside
    return Path(__file__).resolve().parent.parent.parent / "urdf"


def _shipped_robots() -> dict[str, Path]:
    folder = shipped_urdf_dir()
    if not folder.is_dir():
        return {}
    return {p.stem: p for p in sorted(folder.glob("*.urdf"))}


def _erd_robots() -> list[str]:
    try:
        import example_robot_data as erd
    except ImportError:  # pragma: no cover - it is a hard dependency
        return []
    return list(erd.ROBOTS.keys())


def available_robots() -> dict[str, str]:
    """Names accepted by :func:`load_robot`, mapped to where they come from.

    The names are the URDF files shipped in ``urdf/`` and example-robot-data's
    robots. Floating-base robots are listed by example-robot-data but refused by
    :func:`load_robot`.
    """
    names = {name: "pinrobust urdf/" for name in _shipped_robots()}
    for name in _erd_robots():
        names.setdefault(name, "example-robot-data")
    return names


def _lock(robot: Robot, locked_joints: Sequence[str]) -> Robot:
    model = robot.model
    ids = []
    for jname in locked_joints:
        if not model.existJointName(jname):
            raise JointNotFoundError(jname, [model.names[i] for i in range(1, model.njoints)])
        ids.append(model.getJointId(jname))
    geoms = [g for g in (robot.visual_model, robot.collision_model) if g is not None]
    if geoms:
        reduced, reduced_geoms = pin.buildReducedModel(model, geoms, ids, np.asarray(robot.q0))
        reduced_geoms = list(reduced_geoms)
    else:
        reduced = pin.buildReducedModel(model, ids, np.asarray(robot.q0))
        reduced_geoms = []
    visual = reduced_geoms.pop(0) if robot.visual_model is not None else None
    collision = reduced_geoms.pop(0) if robot.collision_model is not None else None
    # Keep the reference posture of the remaining joints.
    parts = []
    for j in range(1, reduced.njoints):
        original = model.joints[model.getJointId(reduced.names[j])]
        parts.append(np.asarray(robot.q0)[original.idx_q : original.idx_q + original.nq])
    q0 = np.concatenate(parts) if parts else np.zeros(0)
    return Robot(
        name=robot.name,
        model=reduced,
        visual_model=visual,
        collision_model=collision,
        urdf_path=robot.urdf_path,
        q0=q0,
        locked_joints=tuple(locked_joints),
        package_dirs=robot.package_dirs,
    )


def _load_urdf(path: Path, package_dirs: Sequence[str]) -> Robot:
    if path.is_dir():
        raise URDFError(f"{str(path)!r} is a directory; expected the path of a .urdf file")
    if not path.is_file():
        raise URDFError(f"URDF file {str(path)!r} does not exist")
    check_urdf_inertials(path)
    dirs = [str(p) for p in package_dirs] or [str(path.parent), str(path.parent.parent)]
    try:
        model = pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError) as err:
        raise URDFError(
            f"could not parse URDF {str(path)!r}: {str(err).strip()} "
            f"(expected a well-formed URDF robot description)"
        ) from err
    visual = collision = None
    try:
        # Geometry is only needed for display: a robot whose meshes cannot be
        # found still loads, and is drawn with simple shapes or not at all.
        with contextlib.redirect_stderr(io.StringIO()):
            collision = pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.COLLISION, package_dirs=dirs)
            visual = pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.VISUAL, package_dirs=dirs)
    except (RuntimeError, ValueError, OSError) as err:
        logger.info("geometry of %s not loaded (%s); dynamics are unaffected", path, err)
    return Robot(
        name=path.stem,
        model=model,
        visual_model=visual,
        collision_model=collision,
        urdf_path=path,
        package_dirs=tuple(dirs),
    )


def _load_erd(name: str) -> Robot:
    import example_robot_data as erd

    try:
        loader = erd.ROBOTS[name]()
    except ImportError as err:
        raise URDFError(f"example-robot-data cannot build {name!r} here: {err}") from err
    wrapper = loader.robot
    return Robot(
        name=name,
        model=wrapper.model,
        visual_model=wrapper.visual_model,
        collision_model=wrapper.collision_model,
        urdf_path=Path(loader.df_path) if getattr(loader, "df_path", None) else None,
        q0=np.asarray(wrapper.q0, dtype=float),
        package_dirs=(str(Path(loader.model_path) / "../.."),),
    )


def load_robot(
    name_or_path: str | Path,
    locked_joints: Sequence[str] = (),
    package_dirs: Sequence[str] = (),
) -> Robot:
    """Load a fixed-base robot by example-robot-data name, shipped name or URDF path.

    Args:
        name_or_path: ``"ur5"``, ``"panda"``, ... (example-robot-data), the stem of a
            URDF shipped in pinrobust's ``urdf/`` folder (e.g. ``"planar_2link"``), or
            a path to a ``.urdf`` file.
        locked_joints: Joint names to lock at the robot's reference posture ``q0``
            (e.g. the Panda's ``panda_finger_joint1``/``2`` to get a 7-joint arm).
        package_dirs: Folders where ``package://`` mesh paths of a user URDF are
            resolved (display only).

    Returns:
        The robot, with a model of ``nv`` actuated 1-DoF joints.

    Raises:
        UnknownRobotError: not a path, a shipped URDF or an example-robot-data name.
        URDFError: the file is missing or malformed.
        FloatingBaseError: the model has a floating base.
        UnsupportedJointError: a joint with more than one degree of freedom.
        JointNotFoundError: a ``locked_joints`` entry is not in the model.
    """
    text = str(name_or_path)
    shipped = _shipped_robots()
    if isinstance(name_or_path, Path) or text.endswith(".urdf") or "/" in text:
        robot = _load_urdf(Path(text).expanduser(), package_dirs)
    elif text in shipped:
        robot = _load_urdf(shipped[text], package_dirs)
    elif text in _erd_robots():
        robot = _load_erd(text)
    else:
        raise UnknownRobotError(text, available_robots())
    if locked_joints:
        robot = _lock(robot, list(locked_joints))
    check_fixed_base(robot.model, robot.name)
    if robot.model.nv == 0:
        raise UnsupportedJointError(f"robot {robot.name!r} has no moving joint left")
    check_inertias(robot.model, robot.name, robot.q0)
    model = robot.model
    if np.any(np.asarray(model.damping) != 0) or np.any(np.asarray(model.friction) != 0):
        logger.info(
            "%s: the URDF declares joint damping %s and friction %s; Pinocchio's dynamics ignore them "
            "(simulate them with disturbance=pinrobust.urdf_friction(robot))",
            robot.name, np.asarray(model.damping).tolist(), np.asarray(model.friction).tolist(),
        )
    logger.debug("loaded %r", robot)
    return robot
