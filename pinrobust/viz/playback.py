"""A simulation result as a meshcat animation: live in a viewer (:func:`play`) or a static HTML file
(:func:`export_html`), with meshcat's animation panel (play, pause, reset, a time scrubber, a speed
factor ``timeScale``).

What is drawn:

* the true robot with its visual meshes and materials;
* joint-space runs: a translucent orange ghost at the desired configuration and, in magenta, the
  path the desired configuration traces with the tool frame;
* frame-position runs: the desired path in magenta, the guaranteed-error tube (2.24) swept along
  it in translucent green (its radius is the bound at each instant), a ball of that radius around
  the current desired point (green while ``|e| ≤`` bound, red where the bound is exceeded) and a
  black dot at the frame's actual position.
"""

from __future__ import annotations

import html
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Optional, Union

import numpy as np
import pinocchio as pin

from .._validation import positive_number
from ..error_functions import FramePosition
from ..exceptions import InvalidParameterError
from ..references import Reference
from ..robot import Robot
from ..simulation import BOUND_RTOL, SimulationResult
from ..uncertainty import TruePlant
from .meshes import phong, require_meshcat
from .scene import (
    BROKEN_RGBA,
    GHOST_RGBA,
    PATH_RGBA,
    TUBE_RGBA,
    Scene,
    tube_mesh,
    viewer,
)

__all__ = ["Playback", "play", "export_html", "show_configuration", "animation_frames", "tool_frame"]

logger = logging.getLogger(__name__)

#: Radius [m] of the tube that draws a path (meshcat's lines are one pixel wide).
PATH_RADIUS = 0.006
#: Radius [m] of the dot at the tracked frame's actual position.
ACTUAL_RADIUS = 0.008
#: Most points of a drawn path or tube (the result is subsampled).
PATH_POINTS = 600
#: Repetitions of a looping animation (meshcat has no "forever").
LOOP_REPETITIONS = 1_000_000


@dataclass(frozen=True)
class Playback:
    """A result loaded into a meshcat viewer as an animation (returned by :func:`play`).

    In a Jupyter notebook, a cell ending with ``play(...)`` shows the viewer in the cell (an iframe
    on the viewer's URL, which the notebook's browser must reach; for a remote kernel use
    ``playback.vis.render_static()`` or :func:`export_html`).

    Attributes:
        vis: The meshcat visualizer.
        url: The viewer's address (open it in a browser).
        duration: Length of the animation at ``timeScale`` 1 [s of wall time]: the run's duration / speed.
        frames: Number of animation key frames.
    """

    vis: Any
    url: str
    duration: float
    frames: int

    def __str__(self) -> str:
        return self.url

    def _repr_html_(self) -> str:
        return self.html()

    def html(self, height: int = 480) -> str:
        """An iframe (``height`` [px]) showing the live viewer, for a notebook or a web page."""
        return (f'<div style="height: {int(height)}px; width: 100%; overflow: hidden; resize: both">'
                f'<iframe src="{html.escape(self.url, quote=True)}" style="width: 100%; height: 100%; '
                f'border: none"></iframe></div>')


def _drawn(robot: Union[Robot, TruePlant]) -> Robot:
    """The rigid-body model to draw: a :class:`Robot`, or the one a :class:`~pinrobust.TruePlant` wraps."""
    return robot.robot if isinstance(robot, TruePlant) else robot


def animation_frames(res: SimulationResult, fps: float, speed: float) -> tuple[np.ndarray, np.ndarray]:
    """The samples shown and their animation times: ``(indices, times [s of wall time])``.

    One sample per ``speed / fps`` seconds of simulated time, the last sample always included; a
    sample at simulated time ``t`` plays at ``t / speed`` (so at ``speed = 1`` the scrubber reads
    simulated time).
    """
    fps = positive_number("fps", fps, "animation frames per second, [1/s]")
    speed = positive_number("speed", speed, "playback speed, 1 = real time")
    if len(res.t) == 0:
        raise InvalidParameterError("the result has no samples to play (expected a run of at least one step)")
    t0 = float(res.t[0])
    wanted = t0 + np.arange(0.0, float(res.t[-1]) - t0 + 1e-12, speed / fps)
    idx = np.unique(np.append(np.clip(np.searchsorted(res.t, wanted), 0, len(res.t) - 1), len(res.t) - 1))
    return idx, (np.asarray(res.t)[idx] - t0) / speed


def tool_frame(model: pin.Model) -> int:
    """Id of the frame whose desired path is drawn for a joint-space run: ``tool0`` or ``ee_link`` when the
    model has one, else the last frame attached to the last joint."""
    for name in ("tool0", "ee_link"):
        if model.existFrame(name):
            return model.getFrameId(name)
    last = model.njoints - 1
    ids = [i for i, f in enumerate(model.frames) if f.parentJoint == last]
    return ids[-1] if ids else len(model.frames) - 1


def _subsample(n: int) -> np.ndarray:
    return np.unique(np.linspace(0, n - 1, min(n, PATH_POINTS)).round().astype(int))


Poses = Callable[[int], list]


def _no_overlay(k: int) -> list:
    return []


def _joint_space_overlays(vis, robot: Robot, res: SimulationResult, reference, ghost: bool, path: bool) -> Poses:
    """Ghost at the desired configuration and the desired tool path; returns sample → node poses."""
    desired = [robot.q_from_coordinates(np.asarray(reference(float(t))[0])) for t in res.t[_subsample(len(res.t))]]
    if path:
        data, fid = robot.create_data(), tool_frame(robot.model)
        points = []
        for q in desired:
            pin.framesForwardKinematics(robot.model, data, q)
            points.append(data.oMf[fid].translation.copy())
        points = np.array(points)
        if len(points) >= 2 and np.ptp(points, axis=0).max() > 1e-6:
            vis["overlay/desired_path"].set_object(tube_mesh(points, PATH_RADIUS), phong(PATH_RGBA))
    scene = Scene(vis, robot, "ghost", color=GHOST_RGBA, moving_only=True) if ghost else None

    def poses(k: int) -> list:
        if scene is None:
            return []
        return scene.transforms(robot.q_from_coordinates(np.asarray(reference(float(res.t[k]))[0])))

    return poses


def _frame_position_overlays(vis, robot: Robot, res: SimulationResult, reference, path: bool, tube: bool) -> Poses:
    """Desired path, error tube, the ball around the desired point and the actual-position dot."""
    g = require_meshcat().geometry
    err: FramePosition = res.error_function
    axes = list(err.axes)
    data = robot.create_data()

    def actual(k: int) -> np.ndarray:
        pin.framesForwardKinematics(robot.model, data, res.q[k])
        return data.oMf[err.frame_id].translation.copy()

    def desired(k: int) -> np.ndarray:
        p = actual(k)  # untracked axes: where the frame is
        p[axes] = np.asarray(reference(float(res.t[k]))[0])
        return p

    sub = _subsample(len(res.t))
    points = np.array([desired(k) for k in sub])
    bound = np.asarray(res.bound, dtype=float)
    has_bound = bool(np.all(np.isfinite(bound)))
    if path and len(points) >= 2:
        vis["overlay/desired_path"].set_object(tube_mesh(points, PATH_RADIUS), phong(PATH_RGBA))
    if tube and has_bound and len(points) >= 2:
        vis["overlay/tube"].set_object(tube_mesh(points, np.maximum(bound[sub], 1e-4), sides=24), phong(TUBE_RGBA))
    vis["overlay/actual"].set_object(g.Sphere(ACTUAL_RADIUS), phong((0.05, 0.05, 0.05, 1.0)))
    if tube and has_bound:
        vis["overlay/ball_held"].set_object(g.Sphere(1.0), phong(TUBE_RGBA))
        vis["overlay/ball_broken"].set_object(g.Sphere(1.0), phong(BROKEN_RGBA))

    def poses(k: int) -> list:
        dot = np.eye(4)
        dot[:3, 3] = actual(k)
        out = [("overlay/actual", dot)]
        if tube and has_bound:
            c, r = desired(k), max(float(bound[k]), 1e-4)
            held = res.error_norm[k] <= bound[k] * (1 + BOUND_RTOL)
            on, off = np.diag([r, r, r, 1.0]), np.diag([1e-9, 1e-9, 1e-9, 1.0])
            on[:3, 3] = off[:3, 3] = c
            out += [("overlay/ball_held", on if held else off), ("overlay/ball_broken", off if held else on)]
        return out

    return poses


def _load(res: SimulationResult, robot, reference, speed: float, fps: float, ghost: bool, path: bool, tube: bool,
          loop: bool, autoplay: bool, vis) -> Playback:
    """Draw the scene in ``vis`` and send the animation; what :func:`play` and :func:`export_html` share."""
    meshcat = require_meshcat()
    robot = _drawn(robot)
    idx, times = animation_frames(res, fps, speed)
    vis = vis if vis is not None else viewer()
    vis["overlay"].delete()
    vis["ghost"].delete()
    scene = Scene(vis, robot, "robot")
    overlays: Poses = _no_overlay
    if reference is None:
        pass
    elif isinstance(res.error_function, FramePosition):
        overlays = _frame_position_overlays(vis, robot, res, reference, path, tube)
    elif res.joint_space:
        overlays = _joint_space_overlays(vis, robot, res, reference, ghost, path)
    else:
        logger.info("no overlay for error function %r: only the robot is drawn", res.error_function)

    def poses(k: int) -> list:
        return scene.transforms(res.q[k]) + overlays(k)

    for node, T in poses(int(idx[0])):  # the still scene: the first frame
        vis[node].set_transform(T)
    anim = meshcat.animation.Animation(default_framerate=fps)
    for k, t in zip(idx, times):
        with anim.at_frame(vis, float(t) * fps) as frame:  # key times are in frames, played at ``fps``
            for node, T in poses(int(k)):
                frame[node].set_transform(T)
    vis.set_animation(anim, play=autoplay, repetitions=LOOP_REPETITIONS if loop else 1)
    return Playback(vis=vis, url=vis.url(), duration=float(times[-1]), frames=len(idx))


def play(res: SimulationResult, robot: Union[Robot, TruePlant], reference: Optional[Reference] = None,
         speed: float = 1.0, fps: float = 30.0, ghost: bool = True, path: bool = True, tube: bool = True,
         loop: bool = False, autoplay: bool = True, vis: Optional[Any] = None) -> Playback:
    """Load a result into a meshcat viewer as an animation and start it.

    The browser plays it; meshcat's panel (top right, "Animations") pauses, resets, scrubs
    (``time`` [s]) and changes the speed (``timeScale``). This returns at once: keep the Python
    process (the meshcat server) alive while the page is watched. In a Jupyter notebook, end a cell
    with ``play(...)`` to show the viewer in the cell (see :class:`Playback`).

    Args:
        res: The simulation result.
        robot: The robot that was simulated (the true plant: a Robot or a TruePlant).
        reference: The reference; without it no ghost, path or tube is drawn.
        speed: Playback speed (0.25 = four times slower than real time); the scrubber reads
            simulated time / speed [s].
        fps: Key frames per second of animation [1/s] (the browser interpolates between them).
        ghost: Draw the desired configuration (joint-space runs).
        path: Draw the desired path (the tool frame's, for a joint-space run).
        tube: Draw the guaranteed-error tube and ball (frame-position runs with a bound).
        loop: Repeat the animation instead of stopping at the end.
        autoplay: Start playing when the page opens (False: show the first frame until "play").
        vis: An existing visualizer (default: :func:`~pinrobust.viz.viewer` starts a server on loopback).

    Returns:
        The :class:`Playback` (its ``url``; shown in a notebook cell).

    Raises:
        InvalidParameterError: ``speed`` or ``fps`` not finite and > 0, or a result with no samples.
    """
    return _load(res, robot, reference, speed, fps, ghost, path, tube, loop, autoplay, vis)


def export_html(res: SimulationResult, robot: Union[Robot, TruePlant], path: Union[str, Path],
                reference: Optional[Reference] = None, speed: float = 1.0, fps: float = 30.0, ghost: bool = True,
                draw_path: bool = True, tube: bool = True, loop: bool = False, autoplay: bool = True,
                vis: Optional[Any] = None) -> Path:
    """Write a self-contained HTML file that replays the result with meshcat's animation panel.

    The file needs no server: open it in a browser; it plays once on load (or loops with ``loop``,
    or waits for "play" without ``autoplay``) and the panel pauses, scrubs and changes the speed.
    Arguments as :func:`play`; ``path`` is the file written and ``draw_path`` draws the desired path.

    Returns:
        The path written.
    """
    shown = _load(res, robot, reference, speed, fps, ghost, draw_path, tube, loop, autoplay, vis)
    out = Path(path)
    out.write_text(shown.vis.static_html())
    logger.debug("wrote %s (%d frames, %.3g s)", out, shown.frames, shown.duration)
    return out


def show_configuration(robot: Union[Robot, TruePlant], q: Optional[np.ndarray] = None, vis: Optional[Any] = None):
    """Draw ``robot`` (a Robot or a TruePlant) at ``q`` [rad] (default its ``q0``) and return the visualizer."""
    robot = _drawn(robot)
    vis = vis if vis is not None else viewer()
    Scene(vis, robot, "robot").show(np.asarray(robot.q0 if q is None else q, dtype=float))
    return vis
