"""Robot loading: example-robot-data robots by name, shipped or user URDF files, Pinocchio models."""

from __future__ import annotations

import contextlib
import io
import logging
import os
from importlib import resources
from pathlib import Path
from typing import Optional, Sequence

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidParameterError, UnknownRobotError, URDFError

from .catalog import RobotEntry, classify_robots
from .checks import check_urdf_inertials
from .model import Robot

__all__ = ["load_robot", "available_robots", "robot_catalog", "shipped_urdf_dir", "RobotEntry"]

logger = logging.getLogger(__name__)

#: The package whose data are the shipped URDFs: the repository's top-level ``urdf/`` folder,
#: mapped to ``pinrobust.urdf`` by ``[tool.setuptools.package-dir]`` in pyproject.toml.
URDF_PACKAGE = "pinrobust.urdf"


def _resource_dir() -> Optional[Path]:
    """The folder of :data:`URDF_PACKAGE` found through ``importlib.resources``, or ``None``."""
    try:
        folder = resources.files(URDF_PACKAGE)
    except ModuleNotFoundError:
        return None
    path = Path(str(folder))
    return path if path.is_dir() else None


def shipped_urdf_dir() -> Path:
    """Folder holding the URDF files that pinrobust ships.

    The package data ``pinrobust.urdf`` (found through ``importlib.resources``: in a wheel,
    ``site-packages/pinrobust/urdf``); in a source checkout whose editable install predates that
    package, the checkout's top-level ``urdf/`` folder.
    """
    return _resource_dir() or Path(__file__).resolve().parents[2] / "urdf"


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


def available_robots(include_refused: bool = False) -> dict[str, str]:
    """Names :func:`load_robot` loads as fixed-base robots, mapped to where they come from.

    The names are the URDF files shipped in ``urdf/`` (``"pinrobust urdf/"``) and
    example-robot-data's robots (``"example-robot-data"``) that load as fixed-base arms; no robot
    is loaded to find out (:func:`robot_catalog` says how, and why the others are left out).

    Args:
        include_refused: Also list the robots :func:`load_robot` refuses (floating base, ...).
    """
    return {e.name: e.source for e in robot_catalog() if include_refused or e.loads}


def robot_catalog() -> list[RobotEntry]:
    """Every robot name pinrobust knows, sorted, with whether :func:`load_robot` loads it and why not.

    Costs no loading (a few milliseconds): see :mod:`pinrobust.robot.catalog` for how robots are
    classified, and how the tests keep that right.
    """
    return classify_robots(tuple(_shipped_robots()))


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


#: example-robot-data names whose entry loads another robot's URDF, and the loader class that loads the named one
#: (upstream maps "ur3" to UR5Loader, i.e. ur5_robot.urdf: a "ur3" would silently be a UR5, masses and limits).
_ERD_CORRECTIONS = {"ur3": "UR3Loader"}


def _erd_loader_class(erd, name: str):
    """``erd.ROBOTS[name]``, or the loader that loads the named robot where the upstream entry does not."""
    cls = erd.ROBOTS[name]
    fix = _ERD_CORRECTIONS.get(name)
    if fix is not None:
        from example_robot_data import robots_loader

        right = getattr(robots_loader, fix, None)
        if right is not None and cls is not right:
            logger.info("example-robot-data maps %r to %s (%s); loading %s (%s) instead", name, cls.__name__,
                        getattr(cls, "urdf_filename", "?"), fix, getattr(right, "urdf_filename", "?"))
            cls = right
    return cls


def _load_erd(name: str) -> Robot:
    import example_robot_data as erd

    try:
        loader = _erd_loader_class(erd, name)()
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


def _from_wrapper(wrapper: pin.RobotWrapper) -> Robot:
    """The unchecked robot of a Pinocchio ``RobotWrapper`` (its model, geometry, ``q0`` and URDF if known)."""
    model = wrapper.model
    q0 = getattr(wrapper, "q0", None)
    q0 = np.asarray(q0, dtype=float) if q0 is not None and np.shape(q0) == (model.nq,) else pin.neutral(model)
    urdf = getattr(wrapper, "urdf", None)  # example-robot-data sets it
    urdf_path = Path(urdf) if isinstance(urdf, (str, Path)) and Path(urdf).is_file() else None
    return Robot(
        name=model.name or "robot",
        model=model,
        visual_model=getattr(wrapper, "visual_model", None),
        collision_model=getattr(wrapper, "collision_model", None),
        urdf_path=urdf_path,
        q0=q0,
    )


def load_robot(
    name_or_path: str | os.PathLike | pin.RobotWrapper | pin.Model,
    locked_joints: Sequence[str] = (),
    package_dirs: Sequence[str] = (),
) -> Robot:
    """Load a fixed-base robot by example-robot-data name, shipped name, URDF path or Pinocchio object.

    Args:
        name_or_path: ``"ur5"``, ``"panda"``, ... (example-robot-data; ``pinrobust robots`` lists
            those that load), the stem of a URDF shipped with pinrobust (e.g. ``"planar_2link"``),
            a path to a ``.urdf`` file, a ``pinocchio.RobotWrapper`` (e.g. from
            ``example_robot_data.load(name)``) or a ``pinocchio.Model``
            (:meth:`Robot.from_pinocchio` takes the geometry and a name too).
        locked_joints: Joint names to lock at the robot's reference posture ``q0``
            (e.g. the Panda's ``panda_finger_joint1``/``2`` to get a 7-joint arm).
        package_dirs: Folders where ``package://`` mesh paths of a user URDF are
            resolved (display only).

    Returns:
        The robot, with a model of ``nv`` actuated 1-DoF joints.

    Raises:
        UnknownRobotError: not a path, a shipped URDF or an example-robot-data name.
        InvalidParameterError: neither a name, a path nor a Pinocchio ``RobotWrapper`` / ``Model``.
        URDFError: the file is missing or malformed.
        FloatingBaseError: the model has a floating base.
        UnsupportedJointError: a joint with more than one degree of freedom.
        InertiaError: non-physical inertias, or joints that move no mass.
        JointNotFoundError: a ``locked_joints`` entry is not in the model.
    """
    if isinstance(name_or_path, pin.RobotWrapper):
        robot = _from_wrapper(name_or_path)
    elif isinstance(name_or_path, pin.Model):
        robot = Robot(name=name_or_path.name or "robot", model=name_or_path)
    elif isinstance(name_or_path, (str, os.PathLike)):
        robot = _by_name_or_path(name_or_path, package_dirs)
    else:
        raise InvalidParameterError(
            f"load_robot needs a robot name, a URDF path, a pinocchio.RobotWrapper or a pinocchio.Model; "
            f"got a {type(name_or_path).__module__}.{type(name_or_path).__qualname__} "
            f"(`pinrobust robots` lists the names)")
    robot = robot._checked(locked_joints)
    logger.debug("loaded %r", robot)
    return robot


def _by_name_or_path(name_or_path: str | os.PathLike, package_dirs: Sequence[str]) -> Robot:
    text = os.fspath(name_or_path)
    shipped = _shipped_robots()
    if not isinstance(name_or_path, str) or text.endswith(".urdf") or "/" in text:
        return _load_urdf(Path(text).expanduser(), package_dirs)
    if text in shipped:
        return _load_urdf(shipped[text], package_dirs)
    if text in _erd_robots():
        return _load_erd(text)
    raise UnknownRobotError(text, available_robots(include_refused=True))
