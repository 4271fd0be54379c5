"""The meshcat viewer and what is drawn in it: robots (:class:`Scene`), paths and the error tube.

Conventions: the robot's world is z-up (meshcat's scene is rotated to match);
transforms are 4×4 homogeneous matrices in metres; colours are RGBA in [0, 1].
"""

from __future__ import annotations

import contextlib
import io
import logging
from typing import Any, Optional, Sequence

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidParameterError, PinrobustError
from ..robot import Robot
from .meshes import meshcat_objects, phong, require_meshcat, shaded_mesh

__all__ = ["Scene", "viewer", "pick_geometry", "tube_mesh", "GHOST_RGBA", "PATH_RGBA", "TUBE_RGBA", "BROKEN_RGBA",
           "BACKGROUND"]

logger = logging.getLogger(__name__)

#: The desired configuration's ghost: translucent orange, unlike any robot's grey, blue or black.
GHOST_RGBA = (1.0, 0.5, 0.0, 0.45)
#: The desired path: magenta, against the grey background, the grey-blue robot and the orange ghost.
PATH_RGBA = (0.85, 0.0, 0.6, 1.0)
#: The guaranteed-error tube (2.24) while the bound holds: translucent green.
TUBE_RGBA = (0.1, 0.75, 0.25, 0.3)
#: The ball of radius (2.24) around the desired point when the bound is exceeded: translucent red.
BROKEN_RGBA = (0.9, 0.1, 0.1, 0.45)
#: Background gradient (top, bottom): a neutral studio grey instead of meshcat's default blue sky.
BACKGROUND = ((0.93, 0.93, 0.95), (0.55, 0.57, 0.62))


def viewer(zmq_url: Optional[str] = None, camera: Sequence[float] = (1.5, -1.3, 0.45), zoom: float = 1.4):
    """A meshcat ``Visualizer`` with a grey background and the camera placed: connect to ``zmq_url`` or
    start a server on loopback.

    Args:
        zmq_url: Address of a running meshcat server (default: start one).
        camera: Camera position [m] in the robot's z-up world; it looks at, and orbits around, the origin.
        zoom: Camera zoom factor (1: meshcat's 75° field of view; 1.4 frames a 1 m arm).
    """
    meshcat = require_meshcat()
    with contextlib.redirect_stdout(io.StringIO()):
        vis = meshcat.Visualizer(zmq_url=zmq_url) if zmq_url else meshcat.Visualizer()
    x, y, z = (float(c) for c in camera)
    vis["/Cameras/default/rotated/<object>"].set_property("position", [x, z, -y])  # meshcat's camera node is y-up
    vis["/Cameras/default/rotated/<object>"].set_property("zoom", float(zoom))
    top, bottom = BACKGROUND
    vis["/Background"].set_property("top_color", list(top))
    vis["/Background"].set_property("bottom_color", list(bottom))
    # meshcat's grid is 20 m wide in 0.5 m cells, seen as a far horizon; scaled: a 4 m floor, 10 cm cells
    vis["/Grid"].set_transform(np.diag([0.2, 0.2, 0.2, 1.0]))
    vis["/Lights/AmbientLight/<object>"].set_property("intensity", 0.55)
    vis["/Lights/FillLight/<object>"].set_property("intensity", 0.6)
    return vis


def _usable(geom) -> bool:
    return geom is not None and geom.ngeoms > 0


def pick_geometry(robot: Robot, geometry: str = "auto") -> list:
    """The geometry models to try, best first: ``"visual"``, ``"collision"``, ``"shapes"`` (none) or ``"auto"``.

    ``"auto"`` tries the visual model (the URDF's ``<visual>`` meshes with their materials), then the
    collision model, then spheres at the joints (an empty list).

    Raises:
        InvalidParameterError: ``geometry`` is none of the four names.
    """
    if geometry not in ("auto", "visual", "collision", "shapes"):
        raise InvalidParameterError(f"geometry must be 'auto', 'visual', 'collision' or 'shapes', got {geometry!r}")
    wanted = {"auto": (robot.visual_model, robot.collision_model), "visual": (robot.visual_model,),
              "collision": (robot.collision_model,), "shapes": ()}[geometry]
    return [g for g in wanted if _usable(g)]


class Scene:
    """One robot drawn in a meshcat viewer under the node ``root``; :meth:`transforms` poses it.

    Every geometry object becomes a node ``root/<name>`` (its pose) holding one lit mesh per material.

    Args:
        vis: The meshcat visualizer.
        robot: The robot to draw.
        root: Name of the scene node (e.g. ``"robot"``, ``"ghost"``).
        color: RGBA override of every material (e.g. :data:`GHOST_RGBA`), or None for the robot's own.
        geometry: Which geometry to draw (see :func:`pick_geometry`).
        moving_only: Leave out the geometry fixed to the world (a ghost's base would coincide with the
            robot's and flicker).

    Attributes:
        geom: The geometry model drawn, or None when the robot is drawn as a stick figure (a sphere
            per joint, a cylinder per link).
    """

    def __init__(self, vis: Any, robot: Robot, root: str, color: Optional[Sequence[float]] = None,
                 geometry: str = "auto", moving_only: bool = False):
        self.vis, self.robot, self.root = vis, robot, root
        self.model = robot.model
        self.data = robot.create_data()
        self.geom = None
        self.nodes: list[str] = []
        vis[root].delete()
        for geom in pick_geometry(robot, geometry):
            try:
                translucent = color is not None and len(color) > 3 and color[3] < 1
                self._load_meshes(geom, color, moving_only, behind=translucent)
                self.geom = geom
                break
            except PinrobustError as err:  # a missing or unreadable mesh file: try the next model
                logger.warning("could not draw %s's %s geometry (%s); trying the next one", robot.name,
                               "visual" if geom is robot.visual_model else "collision", err)
                vis[root].delete()
                self.nodes = []
        if self.geom is None:
            self._load_shapes(color)
        else:
            self.geom_data = self.geom.createData()
            self._scales = [np.diag(np.append(np.asarray(self.geom.geometryObjects[i].meshScale, dtype=float), 1.0))
                            for i in self._ids]

    def _load_meshes(self, geom, color, moving_only: bool, behind: bool) -> None:
        self._ids = [i for i, go in enumerate(geom.geometryObjects) if not (moving_only and go.parentJoint == 0)]
        drawn = [geom.geometryObjects[i] for i in self._ids]
        objects = [meshcat_objects(go, color, behind) for go in drawn]  # all read before drawing any
        for go, parts in zip(drawn, objects):
            node = f"{self.root}/{go.name}"
            for i, (obj, material) in enumerate(parts):
                self.vis[f"{node}/{i}"].set_object(obj, material)
            self.nodes.append(node)

    def _load_shapes(self, color) -> None:
        """A stick figure: a sphere at every joint, a cylinder from each joint to its parent's."""
        g = require_meshcat().geometry
        mat = phong((0.6, 0.62, 0.7, 1.0) if color is None else color)
        self._sticks: list[tuple[int, np.ndarray]] = []  # (parent joint, pose in the parent's frame)
        sticks: list[str] = []
        for j in range(1, self.model.njoints):
            node = f"{self.root}/joint_{j}"
            self.vis[node].set_object(g.Sphere(0.04), mat)
            self.nodes.append(node)
            offset = np.asarray(self.model.jointPlacements[j].translation, dtype=float)
            length = float(np.linalg.norm(offset))
            if self.model.parents[j] == 0 or length < 1e-6:
                continue
            y = offset / length  # meshcat's cylinder runs along its y axis, centred on its origin
            x = np.cross(y, (0.0, 0.0, 1.0)) if abs(y[2]) < 0.9 else np.cross(y, (1.0, 0.0, 0.0))
            x /= np.linalg.norm(x)
            local = np.eye(4)
            local[:3, :3] = np.column_stack([x, y, np.cross(x, y)])
            local[:3, 3] = offset / 2
            stick = f"{self.root}/link_{j}"
            self.vis[stick].set_object(g.Cylinder(length, 0.02), mat)
            self._sticks.append((int(self.model.parents[j]), local))
            sticks.append(stick)
        self.nodes += sticks  # joints first, then sticks: the order of :meth:`transforms`

    def transforms(self, q: np.ndarray) -> list[tuple[str, np.ndarray]]:
        """``(node path, 4×4 world transform)`` of every drawn node at ``q`` [rad] (mesh scale included)."""
        pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        if self.geom is None:
            joints = [self.data.oMi[j].homogeneous for j in range(1, self.model.njoints)]
            sticks = [self.data.oMi[p].homogeneous @ local for p, local in self._sticks]
            return list(zip(self.nodes, joints + sticks))
        pin.updateGeometryPlacements(self.model, self.data, self.geom, self.geom_data)
        oMg = self.geom_data.oMg
        return [(node, oMg[i].homogeneous @ scale) for node, i, scale in zip(self.nodes, self._ids, self._scales)]

    def show(self, q: np.ndarray) -> None:
        """Pose the robot at ``q`` [rad] now."""
        for node, T in self.transforms(q):
            self.vis[node].set_transform(T)


def tube_mesh(points: np.ndarray, radii, sides: int = 12):
    """A lit tube along the polyline ``points`` ``(n, 3)`` [m] with radius ``radii`` (scalar or ``(n,)``) [m].

    The cross-sections are carried along the path by parallel transport, so the tube does not twist.
    """
    p = np.asarray(points, dtype=float)
    n = len(p)
    r = np.broadcast_to(np.asarray(radii, dtype=float), (n,))
    if n < 2:
        raise InvalidParameterError(f"a tube needs at least 2 points, got {n}")
    tangent = np.gradient(p, axis=0)
    length = np.linalg.norm(tangent, axis=1)
    tangent = np.where(length[:, None] > 0, tangent / np.where(length > 0, length, 1)[:, None], (1.0, 0.0, 0.0))
    u = np.cross(tangent[0], (0.0, 0.0, 1.0))
    if np.linalg.norm(u) < 1e-6:
        u = np.cross(tangent[0], (1.0, 0.0, 0.0))
    u /= np.linalg.norm(u)
    us = np.empty_like(p)
    for i in range(n):  # parallel transport of the section's first axis
        u = u - tangent[i] * (u @ tangent[i])
        norm = np.linalg.norm(u)
        u = us[i - 1] if norm < 1e-9 else u / norm
        us[i] = u
    vs = np.cross(tangent, us)
    angle = np.linspace(0.0, 2 * np.pi, sides, endpoint=False)
    ring = np.cos(angle)[None, :, None] * us[:, None, :] + np.sin(angle)[None, :, None] * vs[:, None, :]
    vertices = (p[:, None, :] + r[:, None, None] * ring).reshape(-1, 3)
    normals = ring.reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n - 1), np.arange(sides), indexing="ij")
    a, b = i * sides + j, i * sides + (j + 1) % sides
    c, d = a + sides, b + sides
    faces = np.concatenate([np.stack([a, b, d], -1).reshape(-1, 3), np.stack([a, d, c], -1).reshape(-1, 3)])
    return shaded_mesh(vertices, faces, normals)

