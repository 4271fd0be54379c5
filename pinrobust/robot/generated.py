"""Generated robots for benchmarks at scale: a serial chain of any length and a branched (multi-arm) tree.

Both are written as real URDF files and loaded through :func:`~pinrobust.load_robot`, so they pass
the same load-time checks as any robot and MuJoCo's URDF importer reads the same file (the peer of
the benchmarks).

Every moving link is a uniform solid cylinder along its own ``z`` axis, from its joint to the next
joint:

* joint axes alternate ``x``, ``y``, ``z`` (``x`` for the first joint of a chain or an arm);
* the link at depth ``d`` (``d = 0`` for the first joint from the base) has mass
  :func:`link_mass` ``= 1 / (1 + 0.05 d)`` [kg];
* length ``link_length`` [m] (the next joint sits at ``z = link_length`` of the link frame), radius
  ``link_radius`` [m], centre of mass at mid-length;
* rotational inertia about the centre of mass (:func:`cylinder_inertia`):
  ``I_xx = I_yy = m (3 r² + ℓ²) / 12``, ``I_zz = m r² / 2`` [kg·m²], positive definite and
  satisfying the triangle inequality for every ``r, ℓ > 0``;
* revolute joints with limits ±π [rad], effort 100 [N·m], velocity 10 [rad/s]; the base link is
  fixed to the world and carries no mass; gravity is Pinocchio's default, −9.81 m/s² along ``z``.

At the neutral configuration a chain stands straight up along ``z``; :func:`branched_tree` puts a
trunk of ``trunk_joints`` such links on the base and ``arms`` chains on top of it, spread evenly
around ``z`` at ``shoulder_offset`` from its axis.

Units: lengths [m], masses [kg], inertias [kg·m²], angles [rad].
"""

from __future__ import annotations

import math
import os
import re
import tempfile
from pathlib import Path
from typing import Optional

import numpy as np

from .._validation import count, nonnegative_number, positive_number
from ..exceptions import InvalidParameterError
from .loading import load_robot
from .model import Robot

__all__ = ["serial_chain", "branched_tree", "link_mass", "cylinder_inertia", "chain_urdf", "tree_urdf",
           "MASS_DECAY", "AXES"]

#: ``link_mass(d) = 1 / (1 + MASS_DECAY · d)`` [kg] at depth ``d``.
MASS_DECAY = 0.05

#: The joint axes, in turn along a chain or an arm.
AXES = ("1 0 0", "0 1 0", "0 0 1")


def link_mass(depth: int) -> float:
    """Mass of the generated link at ``depth`` joints from the base (0 for the first): ``1 / (1 + 0.05 depth)`` [kg]."""
    return 1.0 / (1.0 + MASS_DECAY * depth)


def cylinder_inertia(mass: float, length: float, radius: float) -> np.ndarray:
    """Rotational inertia [kg·m²] about the centre of mass of a uniform solid cylinder along ``z``.

    Args:
        mass: [kg].
        length: [m].
        radius: [m].

    Returns:
        ``diag(m (3r² + ℓ²)/12, m (3r² + ℓ²)/12, m r²/2)``.
    """
    side = mass * (3.0 * radius**2 + length**2) / 12.0
    return np.diag([side, side, 0.5 * mass * radius**2])


def _name(name: Optional[str], default: str) -> str:
    """The robot's name: also the file's stem, so letters, digits, ``_``, ``-`` and ``.`` only."""
    if name is None:
        return default
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_][\w.-]*", name):
        raise InvalidParameterError(f"name must be a file stem of letters, digits, '_', '-' or '.', got {name!r}")
    return name


def _link(name: str, depth: int, length: float, radius: float) -> str:
    m = link_mass(depth)
    ixx, iyy, izz = (float(x) for x in np.diag(cylinder_inertia(m, length, radius)))
    half = 0.5 * length
    return (f'  <link name="{name}">\n'
            f'    <inertial>\n'
            f'      <origin xyz="0 0 {half!r}" rpy="0 0 0"/>\n'
            f'      <mass value="{m!r}"/>\n'
            f'      <inertia ixx="{ixx!r}" ixy="0" ixz="0" iyy="{iyy!r}" iyz="0" izz="{izz!r}"/>\n'
            f'    </inertial>\n'
            f'    <visual>\n'
            f'      <origin xyz="0 0 {half!r}" rpy="0 0 0"/>\n'
            f'      <geometry><cylinder radius="{radius!r}" length="{length!r}"/></geometry>\n'
            f'    </visual>\n'
            f'  </link>\n')


def _joint(name: str, parent: str, child: str, axis: str, xyz: str, rpy: str = "0 0 0") -> str:
    return (f'  <joint name="{name}" type="revolute">\n'
            f'    <parent link="{parent}"/>\n'
            f'    <child link="{child}"/>\n'
            f'    <origin xyz="{xyz}" rpy="{rpy}"/>\n'
            f'    <axis xyz="{axis}"/>\n'
            f'    <limit lower="{-math.pi!r}" upper="{math.pi!r}" effort="100" velocity="10"/>\n'
            f'  </joint>\n')


def _branch(prefix: str, parent: str, n: int, depth0: int, length: float, radius: float, first_xyz: str,
            first_rpy: str = "0 0 0", axis0: int = 0) -> tuple[str, str]:
    """``n`` links named ``{prefix}link{i}`` below ``parent``; returns the text and the last link's name."""
    text = ""
    for i in range(n):
        link = f"{prefix}link{i + 1}"
        xyz, rpy = (first_xyz, first_rpy) if i == 0 else (f"0 0 {length!r}", "0 0 0")
        text += _joint(f"{prefix}joint{i + 1}", parent, link, AXES[(axis0 + i) % 3], xyz, rpy)
        text += _link(link, depth0 + i, length, radius)
        parent = link
    return text, parent


def _robot_text(name: str, body: str, comment: str) -> str:
    return (f'<?xml version="1.0"?>\n<!-- {comment} (generated by pinrobust.robot.generated; units m, kg, '
            f'kg·m², rad) -->\n<robot name="{name}">\n  <link name="base_link"/>\n{body}</robot>\n')


def chain_urdf(n: int, link_length: float = 0.2, link_radius: float = 0.03, name: Optional[str] = None) -> str:
    """The URDF text of :func:`serial_chain` (joints ``joint1`` … ``joint{n}``, links ``link1`` …)."""
    n = count("n", n, "joints of the chain")
    length = positive_number("link_length", link_length, "length of a link, joint to joint [m]")
    radius = positive_number("link_radius", link_radius, "radius of a link [m]")
    name = _name(name, f"chain{n}")
    body, _ = _branch("", "base_link", n, 0, length, radius, "0 0 0")
    return _robot_text(name, body, f"serial chain of {n} revolute joints, axes x/y/z in turn")


def tree_urdf(arms: int = 2, joints_per_arm: int = 7, trunk_joints: int = 1, link_length: float = 0.2,
              link_radius: float = 0.03, shoulder_offset: float = 0.15, name: Optional[str] = None) -> str:
    """The URDF text of :func:`branched_tree` (joints ``trunk_joint{i}`` and ``arm{k}_joint{j}``)."""
    arms = count("arms", arms, "arms of the tree")
    per_arm = count("joints_per_arm", joints_per_arm, "joints of each arm")
    trunk = count("trunk_joints", trunk_joints, "joints of the trunk the arms share", minimum=0)
    length = positive_number("link_length", link_length, "length of a link, joint to joint [m]")
    radius = positive_number("link_radius", link_radius, "radius of a link [m]")
    offset = nonnegative_number("shoulder_offset", shoulder_offset, "distance of a shoulder from the trunk's axis [m]")
    name = _name(name, f"tree{arms}x{per_arm}" + (f"_trunk{trunk}" if trunk != 1 else ""))
    # the trunk turns about z first (a torso yaw), then x, y, ...
    body, top = _branch("trunk_", "base_link", trunk, 0, length, radius, "0 0 0", axis0=2)
    top_z = length if trunk else 0.0
    for k in range(arms):
        angle = 2.0 * math.pi * k / arms
        xyz = f"{offset * math.cos(angle)!r} {offset * math.sin(angle)!r} {top_z!r}"
        text, _ = _branch(f"arm{k + 1}_", top, per_arm, trunk, length, radius, xyz, f"0 0 {angle!r}")
        body += text
    return _robot_text(name, body, f"{arms} arms of {per_arm} revolute joints on a trunk of {trunk}")


def _stem(text: str) -> str:
    """The robot's name in a generated URDF text (the file's stem, which :func:`load_robot` takes as its name)."""
    return text.split('<robot name="', 1)[1].split('"', 1)[0]


def _write(text: str, filename: str, directory) -> Path:
    """Write ``text`` to ``directory/filename`` atomically (two processes may generate the same robot)."""
    folder = Path(directory) if directory is not None else Path(tempfile.gettempdir()) / "pinrobust-generated"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / filename
    if path.is_file() and path.read_text() == text:
        return path
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{filename}.")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def serial_chain(n: int, link_length: float = 0.2, link_radius: float = 0.03, directory=None,
                 name: Optional[str] = None) -> Robot:
    """A serial chain of ``n`` revolute joints (axes ``x``, ``y``, ``z`` in turn), written as a URDF and loaded.

    Link ``i`` (``i = 0`` next to the base) is a uniform solid cylinder of mass ``1 / (1 + 0.05 i)``
    [kg] (see the module's description for the inertias and the kinematics).

    Args:
        n: Number of joints (≥ 1).
        link_length: Length of every link, joint to joint [m].
        link_radius: Radius of every link [m].
        directory: Where the URDF file goes (created if missing; default
            ``<tempdir>/pinrobust-generated``). The file is ``<name>.urdf``.
        name: The robot's name (default ``chain<n>``).

    Returns:
        The robot, as :func:`~pinrobust.load_robot` loads the file (``robot.urdf_path`` is the file).

    Raises:
        InvalidParameterError: ``n`` is not an integer ≥ 1, a length is not positive, or ``name`` is not a file stem.
    """
    text = chain_urdf(n, link_length, link_radius, name)
    return load_robot(_write(text, f"{_stem(text)}.urdf", directory))


def branched_tree(arms: int = 2, joints_per_arm: int = 7, trunk_joints: int = 1, link_length: float = 0.2,
                  link_radius: float = 0.03, shoulder_offset: float = 0.15, directory=None,
                  name: Optional[str] = None) -> Robot:
    """A branched tree: a trunk of ``trunk_joints`` links, then ``arms`` serial arms of ``joints_per_arm`` joints.

    ``branched_tree(2, 7)`` is a dual-arm robot of 15 joints (a torso yaw and two 7-joint arms).
    The trunk's joints turn about ``z``, ``x``, ``y``, ...; each arm's about ``x``, ``y``, ``z``, ...
    in its shoulder frame, which is turned by ``2πk / arms`` about ``z``. A link at depth ``d``
    joints from the base has mass ``1 / (1 + 0.05 d)`` [kg], as in :func:`serial_chain`; with
    ``trunk_joints = 0`` the arms stand on the fixed base.

    Args:
        arms: Number of arms (≥ 1).
        joints_per_arm: Joints of each arm (≥ 1).
        trunk_joints: Joints of the trunk the arms share (≥ 0).
        link_length: Length of every link [m].
        link_radius: Radius of every link [m].
        shoulder_offset: Distance of each arm's first joint from the trunk's axis [m].
        directory: Where the URDF file goes (default ``<tempdir>/pinrobust-generated``).
        name: The robot's name (default ``tree<arms>x<joints_per_arm>``, with ``_trunk<k>`` unless
            ``trunk_joints`` is 1).

    Returns:
        The robot, as :func:`~pinrobust.load_robot` loads the file.

    Raises:
        InvalidParameterError: a count out of range, a length not positive, or ``name`` not a file stem.
    """
    text = tree_urdf(arms, joints_per_arm, trunk_joints, link_length, link_radius, shoulder_offset, name)
    return load_robot(_write(text, f"{_stem(text)}.urdf", directory))
