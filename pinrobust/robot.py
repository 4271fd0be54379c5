"""Robot loading: example-robot-data robots by name, shipped or user URDF files.

A :class:`Robot` bundles a Pinocchio ``Model`` (the rigid-body dynamics the law
uses) with its geometry models (for display) and where it came from. The model
is shared; every user (controller, plant, monitor) creates its own ``Data``.

Units are SI throughout: joint positions in [rad] or [m], velocities in [rad/s]
or [m/s], torques in [N·m] or [N].
"""

from __future__ import annotations

import contextlib
import io
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional, Sequence

import numpy as np
import pinocchio as pin

from .exceptions import (
    FloatingBaseError,
    InertiaError,
    InvalidParameterError,
    JointNotFoundError,
    UnknownRobotError,
    UnsupportedJointError,
    URDFError,
    check_vector,
)

__all__ = ["Robot", "load_robot", "available_robots", "shipped_urdf_dir", "check_inertias"]

logger = logging.getLogger(__name__)

#: Joints the law handles: 1-DoF joints (revolute, prismatic, helical) and
#: continuous (unbounded revolute, nq = 2, nv = 1) joints.
_ONE_DOF_NV = 1


def shipped_urdf_dir() -> Path:
    """Folder holding the URDF files that pinrobust ships (``urdf/``)."""
    inside = Path(__file__).resolve().parent / "urdf"
    if inside.is_dir():
        return inside
    return Path(__file__).resolve().parent.parent / "urdf"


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
        inertia_scales: For a perturbed plant, the per-body factors applied to
            the nominal spatial inertias; ``None`` for a nominal model.
        payloads: Payloads added with :func:`pinrobust.add_payload`
            (:class:`pinrobust.plant.Payload`); their inertia is part of the model.
        payload_scales: For a perturbed plant, the factors applied to the payloads.
    """

    name: str
    model: pin.Model
    visual_model: Optional[pin.GeometryModel] = None
    collision_model: Optional[pin.GeometryModel] = None
    urdf_path: Optional[Path] = None
    q0: np.ndarray = field(default_factory=lambda: np.zeros(0))
    locked_joints: tuple[str, ...] = ()
    package_dirs: tuple[str, ...] = ()
    inertia_scales: Optional[np.ndarray] = None
    payloads: tuple = ()
    payload_scales: Optional[np.ndarray] = None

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
            inertia_scales=None if self.inertia_scales is None else np.array(self.inertia_scales),
            payloads=self.payloads,
            payload_scales=None if self.payload_scales is None else np.array(self.payload_scales),
        )

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, nq={self.nq}, nv={self.nv}, joints={self.joint_names})"


def _check_fixed_base(model: pin.Model, name: str) -> None:
    for jid in range(1, model.njoints):
        joint = model.joints[jid]
        kind = joint.shortname()
        if "FreeFlyer" in kind or (jid == 1 and "Planar" in kind):
            raise FloatingBaseError(
                f"robot {name!r} has a floating base (joint {model.names[jid]!r} is "
                f"{kind}); the Ha–Gilbert law needs a fixed-base, fully actuated robot "
                f"(M(q) q̈ + N = u with one actuator per degree of freedom)"
            )
        if joint.nv != _ONE_DOF_NV:
            raise UnsupportedJointError(
                f"robot {name!r}: joint {model.names[jid]!r} is {kind} with nq={joint.nq}, "
                f"nv={joint.nv}; pinrobust supports 1-DoF joints only (revolute, "
                f"prismatic, continuous). Lock it with locked_joints=[...] or use another model"
            )


#: Relative tolerance of the inertia checks (eigenvalues, triangle inequality): URDF
#: inertias are written with a few significant digits, so 1e-6 of the largest
#: principal moment passes rounding and still refuses a real violation.
INERTIA_RTOL = 1e-6


def _listing(problems: dict) -> str:
    """``name (what is wrong); ...`` for an error message."""
    return "; ".join(f"{name} ({what})" for name, what in problems.items())


def check_inertias(model: pin.Model, name: str, q: Optional[np.ndarray] = None) -> None:
    """Refuse a model whose inertial parameters are not physical, naming the bodies.

    Checks every moving body (named after the joint that carries it): a finite mass
    ``≥ 0``; a rotational inertia about the centre of mass that is finite, symmetric
    positive semi-definite and satisfies the triangle inequality ``I_a + I_b ≥ I_c``
    of its principal moments (to :data:`INERTIA_RTOL`); and that ``M̂(q)`` is positive
    definite at ``q`` (default: the neutral configuration). A body of zero mass is
    allowed when the bodies it carries move some mass (a massless link between two
    joints); joints that carry no mass at all make ``M̂`` singular and are named, with
    the ``locked_joints`` call that removes them.

    Raises:
        InertiaError: with :attr:`~pinrobust.exceptions.InertiaError.bodies` the offending bodies.
    """
    bad_mass, bad_rot = {}, {}  # body name -> what is wrong with it
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        mass, lever, rot = float(inertia.mass), np.asarray(inertia.lever), np.asarray(inertia.inertia)
        body = model.names[j]
        if not (math.isfinite(mass) and mass >= 0 and np.all(np.isfinite(lever))):
            bad_mass[body] = f"mass {mass!r} kg, centre of mass {lever.tolist()}"
            continue
        if not np.all(np.isfinite(rot)):
            bad_rot[body] = f"inertia {rot.tolist()}"
            continue
        w = np.linalg.eigvalsh(0.5 * (rot + rot.T))
        tol = INERTIA_RTOL * max(abs(w[-1]), 1e-12)
        asym = np.max(np.abs(rot - rot.T)) > tol
        if asym or w[0] < -tol or w[0] + w[1] < w[2] - tol:
            bad_rot[body] = f"principal moments {np.array2string(w, precision=4)} kg·m²"
    if bad_mass:
        raise InertiaError(name, list(bad_mass),
                           f"robot {name!r}: bodies with a negative or non-finite mass or centre of mass: "
                           f"{_listing(bad_mass)}; expected a finite mass ≥ 0 [kg] (check the URDF's <mass>)")
    if bad_rot:
        raise InertiaError(name, list(bad_rot),
                           f"robot {name!r}: bodies whose rotational inertia is not physical: {_listing(bad_rot)}; "
                           f"expected a symmetric positive semi-definite matrix whose principal moments satisfy "
                           f"the triangle inequality I_a + I_b ≥ I_c (check the URDF's <inertia>)")
    # joints that carry no mass at all (their body and every body below it massless)
    subtree_mass = np.zeros(model.njoints)
    for j in range(model.njoints - 1, 0, -1):
        subtree_mass[j] += model.inertias[j].mass
        subtree_mass[model.parents[j]] += subtree_mass[j]
    massless = [model.names[j] for j in range(1, model.njoints) if subtree_mass[j] <= 0]
    if massless:
        raise InertiaError(
            name, massless,
            f"robot {name!r}: joints {massless} move no mass (their links and everything they carry are "
            f"massless), so M̂(q) is singular and no torque law can be computed; expected every joint to move "
            f"some mass: lock them, e.g. load_robot({name!r}, locked_joints={massless})")
    q = pin.neutral(model) if q is None else np.asarray(q, dtype=float)
    M = pin.crba(model, model.createData(), q)
    M = np.triu(M) + np.triu(M, 1).T
    lam = float(np.linalg.eigvalsh(M)[0]) if np.all(np.isfinite(M)) else math.nan
    if not lam > 0:
        raise InertiaError(
            name, [],
            f"robot {name!r}: the mass matrix M̂(q) is not positive definite at q = "
            f"{np.array2string(q, precision=4)} (smallest eigenvalue {lam:.3g}); expected every joint to move "
            f"some inertia about its axis (a joint whose axis passes through point masses only moves none)")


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


def _check_urdf_inertials(path: Path) -> None:
    """Read every link's ``<inertial>`` as text: urdfdom silently drops one it cannot parse (``mass="nan"``
    becomes a massless link), so a bad number is refused here, with the link named."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as err:
        raise URDFError(f"could not parse URDF {str(path)!r}: {err} (expected a well-formed URDF robot description)") from err
    bad = {}  # link name -> the offending element
    for link in root.iter("link"):
        for inertial in link.findall("inertial"):
            fields = [("mass", "value", inertial.find("mass"))]
            fields += [("inertia", k, inertial.find("inertia")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")]
            for tag, attr, elem in fields:
                text = None if elem is None else elem.get(attr)
                if text is None:
                    continue
                try:
                    value = float(text)
                except ValueError:
                    value = math.nan
                if not math.isfinite(value) or (tag == "mass" and value < 0):
                    where = f"<{tag} {attr}=\"{text}\">"
                    bad[link.get("name")] = f"{bad[link.get('name')]}, {where}" if link.get("name") in bad else where
    if bad:
        name = path.stem
        raise InertiaError(name, list(bad),
                           f"robot {name!r}: links with a non-numeric, non-finite or negative inertial value: "
                           f"{_listing(bad)}; expected finite numbers, a mass ≥ 0 [kg] and inertias [kg·m²]")


def _load_urdf(path: Path, package_dirs: Sequence[str]) -> Robot:
    if path.is_dir():
        raise URDFError(f"{str(path)!r} is a directory; expected the path of a .urdf file")
    if not path.is_file():
        raise URDFError(f"URDF file {str(path)!r} does not exist")
    _check_urdf_inertials(path)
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
    _check_fixed_base(robot.model, robot.name)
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
