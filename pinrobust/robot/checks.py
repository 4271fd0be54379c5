"""Load-time checks of a model: fixed base, 1-DoF joints, physical inertias, readable URDF inertials."""

from __future__ import annotations

import functools
import logging
import math
from pathlib import Path
from typing import Optional

import numpy as np
import pinocchio as pin

from ..exceptions import FloatingBaseError, InertiaError, UnsupportedJointError, URDFError

__all__ = ["check_model", "check_inertias", "check_fixed_base", "check_urdf_inertials", "INERTIA_RTOL"]

logger = logging.getLogger(__name__)

#: Joints the law handles: 1-DoF joints (revolute, prismatic, helical) and
#: continuous (unbounded revolute, nq = 2, nv = 1) joints.
_ONE_DOF_NV = 1


def check_model(model: pin.Model, name: str, q: Optional[np.ndarray] = None) -> None:
    """Every load-time check of a model, whatever it was built from (URDF, example-robot-data, a
    ``RobotWrapper`` or a ``pinocchio.Model``): a fixed base with 1-DoF joints
    (:func:`check_fixed_base`), at least one moving joint, physical inertias and ``M̂(q)`` positive
    definite (:func:`check_inertias`, at ``q``, default the neutral configuration).

    Joint ``damping``/``friction`` declared in the model are ignored by Pinocchio's dynamics: that is
    logged (info), not refused.

    Raises:
        FloatingBaseError, UnsupportedJointError, InertiaError: with the offending joints or bodies named.
    """
    check_fixed_base(model, name)
    if model.nv == 0:
        raise UnsupportedJointError(f"robot {name!r} has no moving joint left; expected at least one 1-DoF joint")
    check_inertias(model, name, q)
    if np.any(np.asarray(model.damping) != 0) or np.any(np.asarray(model.friction) != 0):
        logger.info(
            "%s: the model declares joint damping %s and friction %s; Pinocchio's dynamics ignore them "
            "(simulate them with disturbance=pinrobust.urdf_friction(robot))",
            name, np.asarray(model.damping).tolist(), np.asarray(model.friction).tolist(),
        )


def check_fixed_base(model: pin.Model, name: str) -> None:
    """Refuse a floating base (a free-flyer root, or a planar root joint) and joints of more than one DoF."""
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


@functools.lru_cache(maxsize=None)
def _strictly_lower(n: int) -> tuple[np.ndarray, np.ndarray]:
    return np.tril_indices(n, -1)


def full_mass_matrix(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """``M(q)`` [kg·m², kg], both triangles, a new array: ``pin.crba`` fills the upper one only, this mirrors it
    (by cached indices: 4× faster than ``triu`` sums, which the tube proof calls ~10⁶ times)."""
    M = pin.crba(model, data, q).copy()
    lower = _strictly_lower(M.shape[0])
    M[lower] = M.T[lower]
    return M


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
    M = full_mass_matrix(model, model.createData(), q)
    lam = float(np.linalg.eigvalsh(M)[0]) if np.all(np.isfinite(M)) else math.nan
    if not lam > 0:
        raise InertiaError(
            name, [],
            f"robot {name!r}: the mass matrix M̂(q) is not positive definite at q = "
            f"{np.array2string(q, precision=4)} (smallest eigenvalue {lam:.3g}); expected every joint to move "
            f"some inertia about its axis (a joint whose axis passes through point masses only moves none)")


def check_urdf_inertials(path: Path) -> None:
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
