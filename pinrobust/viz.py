"""3-D playback of a simulation in the browser (meshcat), live or as a static HTML file.

The true robot is drawn with its meshes (from example-robot-data or the URDF's
package paths, loaded by Pinocchio's meshcat visualizer) and a translucent
"ghost" shows the desired configuration (joint-space runs). For a
frame-position run the desired path is drawn as a line and a sphere around the
desired point shows the guaranteed bound (2.24) at that instant — the error
tube — green while the bound holds, red if it is exceeded. A robot without
geometry is drawn with simple shapes (a sphere per joint) instead of failing.

meshcat is an optional extra: ``pip install pinrobust[viz]``.
"""

from __future__ import annotations

import contextlib
import io
import logging
import time
from pathlib import Path
from typing import Optional

import numpy as np
import pinocchio as pin

from .exceptions import PinrobustError
from .robot import Robot
from .simulation import SimulationResult
from .uncertainty import TruePlant

__all__ = ["Scene", "viewer", "play", "export_html", "show_configuration"]

logger = logging.getLogger(__name__)

GHOST_RGBA = np.array([0.2, 0.8, 0.3, 0.35])


def _meshcat():
    try:
        import meshcat
        import meshcat.geometry
        import meshcat.transformations
    except ImportError as err:
        raise PinrobustError("meshcat is not installed; pip install pinrobust[viz]") from err
    return meshcat


def viewer(zmq_url: Optional[str] = None, camera=(1.2, -1.4, 0.9)):
    """A meshcat ``Visualizer``: connect to ``zmq_url`` or start a server on loopback.

    Args:
        zmq_url: Address of a running meshcat server (default: start one).
        camera: Camera position [m] (looking at the origin; meshcat's y-up frame
            is handled here: give it in the robot's z-up world).
    """
    meshcat = _meshcat()
    with contextlib.redirect_stdout(io.StringIO()):
        vis = meshcat.Visualizer(zmq_url=zmq_url) if zmq_url else meshcat.Visualizer()
    x, y, z = camera
    vis["/Cameras/default/rotated/<object>"].set_property("position", [float(x), float(z), float(-y)])
    return vis


class Scene:
    """One robot drawn in a meshcat viewer under ``root``; :meth:`transforms` poses it.

    Args:
        vis: The meshcat visualizer.
        robot: The robot to draw.
        root: Name of the scene node (e.g. ``"robot"``, ``"ghost"``).
        color: RGBA override of every visual (e.g. a translucent ghost), or None.
    """

    def __init__(self, vis, robot: Robot, root: str, color: Optional[np.ndarray] = None, geometry: str = "auto"):
        self.vis, self.robot, self.root = vis, robot, root
        self.model = robot.model
        self.data = robot.create_data()
        self.geom = _pick_geometry(robot, geometry)
        if color is None and self.geom is not None and self.geom is robot.collision_model:
            color = np.array([0.72, 0.74, 0.78, 1.0])  # collision meshes carry no material
        self.nodes: list[str] = []
        if self.geom is not None:
            try:
                self._load_meshes(color)
            except Exception as err:  # missing mesh files, unsupported formats: fall back
                logger.warning("could not load %s's meshes (%s); drawing simple shapes", robot.name, err)
                self.geom = None
        if self.geom is None:
            self._load_shapes(color)

    def _load_meshes(self, color) -> None:
        from pinocchio.visualize import MeshcatVisualizer

        viz = MeshcatVisualizer(self.model, self.geom, self.geom)
        viz.initViewer(viewer=self.vis)
        with contextlib.redirect_stdout(io.StringIO()):
            viz.loadViewerModel(rootNodeName=self.root, visual_color=None if color is None else list(color))
        self.geom_data = self.geom.createData()
        self.nodes = [viz.getViewerNodeName(g, pin.GeometryType.VISUAL) for g in self.geom.geometryObjects]

    def _load_shapes(self, color) -> None:
        meshcat = _meshcat()
        g = meshcat.geometry
        rgba = np.array([0.6, 0.6, 0.7, 1.0]) if color is None else np.asarray(color)
        mat = g.MeshLambertMaterial(color=int(rgba[0] * 255) << 16 | int(rgba[1] * 255) << 8 | int(rgba[2] * 255),
                                    opacity=float(rgba[3]), transparent=bool(rgba[3] < 1))
        for j in range(1, self.model.njoints):
            node = f"{self.root}/joint_{j}"
            self.vis[node].set_object(g.Sphere(0.05), mat)
            self.nodes.append(node)

    def transforms(self, q: np.ndarray) -> list[tuple[str, np.ndarray]]:
        """``(node path, 4×4 world transform)`` of every drawn node at ``q``."""
        pin.forwardKinematics(self.model, self.data, q)
        if self.geom is not None:
            pin.updateGeometryPlacements(self.model, self.data, self.geom, self.geom_data)
            out = []
            for node, go, placement in zip(self.nodes, self.geom.geometryObjects, self.geom_data.oMg):
                T = placement.homogeneous.copy()
                scale = np.asarray(getattr(go, "meshScale", np.ones(3)), dtype=float)
                T[:3, :3] = T[:3, :3] @ np.diag(scale)
                out.append((node, T))
            return out
        return [(node, self.data.oMi[j].homogeneous.copy()) for j, node in enumerate(self.nodes, start=1)]

    def show(self, q: np.ndarray) -> None:
        """Pose the robot at ``q`` now."""
        for node, T in self.transforms(q):
            self.vis[node].set_transform(T)


def _has_dae(geom) -> bool:
    return any(str(g.meshPath).lower().endswith(".dae") for g in geom.geometryObjects)


def _pick_geometry(robot: Robot, geometry: str):
    """The geometry model drawn: ``"visual"``, ``"collision"``, ``"shapes"`` or ``"auto"``.

    ``"auto"`` takes the visual meshes unless they are COLLADA (``.dae``) files
    and STL/OBJ collision meshes exist: meshcat loads COLLADA asynchronously and
    some browsers (headless Chromium among them) never draw them, and they make
    an HTML export tens of MB.
    """
    if geometry not in ("auto", "visual", "collision", "shapes"):
        raise PinrobustError(f"geometry must be 'auto', 'visual', 'collision' or 'shapes', got {geometry!r}")
    vis_ok = robot.visual_model is not None and robot.visual_model.ngeoms > 0
    col_ok = robot.collision_model is not None and robot.collision_model.ngeoms > 0
    if geometry == "shapes":
        return None
    if geometry == "visual":
        return robot.visual_model if vis_ok else None
    if geometry == "collision":
        return robot.collision_model if col_ok else None
    if vis_ok and not (_has_dae(robot.visual_model) and col_ok and not _has_dae(robot.collision_model)):
        return robot.visual_model
    return robot.collision_model if col_ok else None


def _tube(vis, res: SimulationResult, reference):
    """Desired path line and error-tube spheres for a frame-position run (else None)."""
    from .error_functions import FramePosition

    err = res.error_function
    if not isinstance(err, FramePosition) or reference is None:
        return None
    meshcat = _meshcat()
    g = meshcat.geometry
    axes = list(err.axes)

    def world(y):
        p = np.zeros(3)
        p[axes] = y
        return p

    path = np.array([world(reference(t)[0]) for t in np.linspace(res.t[0], res.t[-1], 400)]).T
    vis["tube/path"].set_object(g.Line(g.PointsGeometry(path), g.LineBasicMaterial(color=0x2060ff, linewidth=2)))
    vis["tube/held"].set_object(g.Sphere(1.0), g.MeshLambertMaterial(color=0x30c040, opacity=0.3, transparent=True))
    vis["tube/broken"].set_object(g.Sphere(1.0), g.MeshLambertMaterial(color=0xe03030, opacity=0.4, transparent=True))
    bound = res.bound if np.all(np.isfinite(res.bound)) else res.error_norm

    def at(k: int) -> list[tuple[str, np.ndarray]]:
        c = world(reference(res.t[k])[0])
        r = max(float(bound[k]), 1e-4)
        held = res.error_norm[k] <= bound[k] * (1 + 1e-6)
        T_on, T_off = np.eye(4), np.eye(4)
        T_on[:3, :3] *= r
        T_on[:3, 3] = c
        T_off[:3, :3] *= 1e-9
        T_off[:3, 3] = c
        return [("tube/held", T_on if held else T_off), ("tube/broken", T_off if held else T_on)]

    return at


def _frames(res: SimulationResult, fps: float, speed: float) -> np.ndarray:
    """Indices of the result's samples shown at ``fps`` frames per second of wall time."""
    step = max(1, int(round(speed / (fps * max(res.dt, 1e-12)))))
    return np.arange(0, len(res.t), step)


def _desired_q(robot: Robot, res: SimulationResult, reference, k: int) -> Optional[np.ndarray]:
    if reference is None or not res.joint_space:
        return None
    return robot.q_from_coordinates(reference(res.t[k])[0])


def _drawn(robot) -> Robot:
    """The rigid-body model to draw: a :class:`Robot`, or the one a :class:`~pinrobust.TruePlant` wraps."""
    return robot.robot if isinstance(robot, TruePlant) else robot


def show_configuration(robot: Robot, q: Optional[np.ndarray] = None, vis=None):
    """Draw ``robot`` (a Robot or a TruePlant) at ``q`` (default its ``q0``) and return the visualizer."""
    robot = _drawn(robot)
    vis = vis or viewer()
    scene = Scene(vis, robot, "robot")
    scene.show(np.asarray(robot.q0 if q is None else q, dtype=float))
    return vis


def play(res: SimulationResult, robot: Robot, reference=None, speed: float = 1.0, fps: float = 30.0,
         ghost: bool = True, vis=None, wait: bool = True) -> str:
    """Play a result in a meshcat viewer: real time at ``speed = 1``, slowed down below 1.

    Args:
        res: The simulation result.
        robot: The robot that was simulated (the true plant: a Robot or a TruePlant).
        reference: The reference (for the ghost and the error tube).
        speed: Playback speed (0.25 = four times slower than real time).
        fps: Frames per second of wall time.
        ghost: Draw the desired configuration (joint-space runs).
        vis: An existing visualizer (default: start a server on loopback).
        wait: Actually sleep between frames (False: pose every frame at once, for tests).

    Returns:
        The viewer's URL.
    """
    robot = _drawn(robot)
    vis = vis or viewer()
    scene = Scene(vis, robot, "robot")
    ghost_scene = Scene(vis, robot, "ghost", color=GHOST_RGBA) if ghost and reference is not None and res.joint_space else None
    tube = _tube(vis, res, reference)
    period = 1.0 / fps
    for k in _frames(res, fps, speed):
        t0 = time.perf_counter()
        scene.show(res.q[k])
        if ghost_scene is not None:
            ghost_scene.show(_desired_q(robot, res, reference, k))
        if tube is not None:
            for node, T in tube(k):
                vis[node].set_transform(T)
        if wait:
            time.sleep(max(0.0, period - (time.perf_counter() - t0)))
    return vis.url()


def export_html(res: SimulationResult, robot: Robot, path, reference=None, speed: float = 1.0, fps: float = 30.0,
                ghost: bool = True, vis=None) -> Path:
    """Write a self-contained HTML file that replays the result (no server needed to view it).

    Returns:
        The path written.
    """
    robot = _drawn(robot)
    meshcat = _meshcat()
    from meshcat.animation import Animation

    vis = vis or viewer()
    scene = Scene(vis, robot, "robot")
    ghost_scene = Scene(vis, robot, "ghost", color=GHOST_RGBA) if ghost and reference is not None and res.joint_space else None
    tube = _tube(vis, res, reference)
    anim = Animation(default_framerate=fps)
    frames = _frames(res, fps, speed)
    scene.show(res.q[0])  # the static scene shows the first frame (and is what a non-animating viewer draws)
    if ghost_scene is not None:
        ghost_scene.show(_desired_q(robot, res, reference, 0))
    if tube is not None:
        for node, T in tube(0):
            vis[node].set_transform(T)
    for i, k in enumerate(frames):
        with anim.at_frame(vis, i) as frame:
            for node, T in scene.transforms(res.q[k]):
                frame[node].set_transform(T)
            if ghost_scene is not None:
                for node, T in ghost_scene.transforms(_desired_q(robot, res, reference, k)):
                    frame[node].set_transform(T)
            if tube is not None:
                for node, T in tube(k):
                    frame[node].set_transform(T)
    vis.set_animation(anim, play=True, repetitions=1)
    html = vis.static_html()
    path = Path(path)
    path.write_text(html)
    del meshcat
    return path
