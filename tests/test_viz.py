"""The 3-D view: meshes, overlays and animation (no browser), then what a person sees in a real one.

The screenshots are taken by Debian's Chromium (``.ci/run`` installs it) with WebGL in software
(SwiftShader): page screenshots of 640×480, and captures of the live viewer's canvas (a 900×800
window). Pixels are classified by colour against a picture of the empty scene: the robot must be
*shaded* (several tones, not a black silhouette), the ghost orange, the desired path magenta, the
error tube green. Thresholds are about half of what the scenes give (stated at each check) and far
above what a scene without that element gives (no pixel of that class): the robot of the previous
version, drawn as a black silhouette on a blue sky, fails the shading check.
"""

from __future__ import annotations

import base64
import io
import os
import re
import shutil
import signal
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr

meshcat = pytest.importorskip("meshcat")
pytest.importorskip("trimesh")
from pinrobust import viz  # noqa: E402
from pinrobust.cli import main  # noqa: E402
from pinrobust.exceptions import InvalidParameterError  # noqa: E402
from pinrobust.viz.meshes import linear_to_srgb, vertex_normals  # noqa: E402
from pinrobust.viz.playback import _frame_position_overlays  # noqa: E402

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
needs_browser = pytest.mark.skipif(CHROMIUM is None,
                                   reason="no Chromium installed (.ci/run installs Debian's chromium)")


# ---------------------------------------------------------------- runs


@pytest.fixture(scope="module")
def ur5_run(robots):
    """Computed torque from 0.3 rad off a sinusoid, 0.25 s: at the end the robot still lags its ghost."""
    robot = robots["ur5"]
    ref = pr.Sinusoid(np.array([0, -1.2, 1.2, -1.0, -1.5, 0.0]), 0.5, 0.5)
    res = pr.simulate(robot, pr.ComputedTorque(robot), ref, q0=np.array(ref(0)[0]) + 0.3, duration=0.25, dt=1e-3)
    return robot, ref, res


@pytest.fixture(scope="module")
def frame_run():
    """UR5 with locked wrist tracking a 10 cm circle with ee_link under the robust law (bound held)."""
    arm = pr.load_robot("ur5", locked_joints=["wrist_1_joint", "wrist_2_joint", "wrist_3_joint"])
    fp = pr.FramePosition(arm, "ee_link")
    q0 = np.array(arm.q0) + np.array([0.2, -0.8, 1.2])
    ref = pr.Circle(fp.position(q0) - [0.1, 0, 0], 0.1, 0.5)
    law = pr.RobustTracking(arm, -4, 4, 0.3, pr.Uncertainty(0.1, 1.0), error=fp)
    res = pr.simulate(arm, law, ref, q0=q0 + 0.05, duration=0.5, dt=1e-3)
    assert res.bound_held
    return arm, fp, ref, res


# ---------------------------------------------------------------- meshes


def test_ur5_visual_meshes_are_read_with_their_materials_and_normals(robots):
    ur5 = robots["ur5"]
    assert all(str(g.meshPath).endswith(".dae") for g in ur5.visual_model.geometryObjects)
    parts = viz.load_mesh_parts(str(ur5.visual_model.geometryObjects[2].meshPath))  # upperarm.dae
    colours = {p.rgba for p in parts}
    assert len(colours) >= 3, colours  # grey tube, blue cap, dark rings
    for p in parts:
        assert p.rgba is not None
        assert p.faces.max() < len(p.vertices)
        np.testing.assert_allclose(np.linalg.norm(p.normals, axis=1), 1.0, atol=1e-5)
    # the blue cap (COLLADA diffuse 0.25088 0.34752 0.4096, linear) is shown in sRGB
    blue = linear_to_srgb(np.array([0.25088, 0.34752, 0.4096]))
    assert any(np.allclose(p.rgba[:3], blue, atol=2 / 255) for p in parts), colours
    vis = viz.viewer()
    scene = viz.Scene(vis, ur5, "robot")
    assert scene.geom is ur5.visual_model  # the DAE visuals, not the collision STLs


def test_unreadable_visual_meshes_fall_back_to_the_collision_meshes(robots, caplog):
    ur5 = robots["ur5"].copy()
    ur5.visual_model = ur5.visual_model.copy()
    for go in ur5.visual_model.geometryObjects:
        go.meshPath = "/nonexistent/base.dae"
    scene = viz.Scene(viz.viewer(), ur5, "robot")
    assert scene.geom is ur5.collision_model
    assert "could not draw ur5's visual geometry (mesh file '/nonexistent/base.dae' of geometry 'base_link_0' " \
        "does not exist" in caplog.text


def test_vertex_normals_of_a_cube_point_outwards():
    v = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    import trimesh

    cube = trimesh.convex.convex_hull(v)
    n = vertex_normals(cube.vertices, cube.faces)
    outward = (cube.vertices - 0.5) / np.linalg.norm(cube.vertices - 0.5, axis=1, keepdims=True)
    assert np.all(np.sum(n * outward, axis=1) > 0.5)


def test_linear_colours_become_srgb():
    np.testing.assert_allclose(linear_to_srgb([0.0, 0.0031308, 0.5, 1.0]), [0.0, 0.04045, 0.735357, 1.0], atol=1e-5)


def test_tube_mesh_is_at_the_radius_from_the_path():
    s = np.linspace(0, np.pi, 50)
    path = np.stack([np.cos(s), np.sin(s), 0.1 * s], axis=1)
    radii = np.linspace(0.01, 0.05, 50)
    tube = viz.tube_mesh(path, radii, sides=8)
    rings = tube.vertices.reshape(50, 8, 3)
    distance = np.linalg.norm(rings - path[:, None, :], axis=2)
    np.testing.assert_allclose(distance, np.broadcast_to(radii[:, None], (50, 8)), rtol=1e-5)
    with pytest.raises(InvalidParameterError, match="a tube needs at least 2 points, got 1"):
        viz.tube_mesh(path[:1], 0.01)


def test_geometry_choice_is_validated(robots):
    with pytest.raises(InvalidParameterError, match="geometry must be 'auto', 'visual', 'collision' or 'shapes'"):
        viz.pick_geometry(robots["ur5"], "meshes")
    assert viz.pick_geometry(robots["ur5"], "shapes") == []


# ---------------------------------------------------------------- overlays and animation


def test_animation_frames_follow_simulated_time(ur5_run):
    _, _, res = ur5_run
    idx, times = viz.animation_frames(res, fps=30.0, speed=0.5)
    assert idx[-1] == len(res.t) - 1
    np.testing.assert_allclose(times, (res.t[idx] - res.t[0]) / 0.5)
    # one key frame per 1/30 s of animation, up to one sample's rounding (dt / speed)
    assert np.all(np.diff(times) > 0) and np.max(np.diff(times)) <= 1 / 30 + res.dt / 0.5 + 1e-9
    with pytest.raises(InvalidParameterError, match=r"speed must be > 0 \(playback speed, 1 = real time\), got 0.0"):
        viz.animation_frames(res, fps=30.0, speed=0.0)


def test_joint_space_ghost_and_tool_path_are_drawn(ur5_run):
    robot, ref, res = ur5_run
    assert robot.model.frames[viz.tool_frame(robot.model)].name == "tool0"
    vis = viz.viewer()
    shown = viz.play(res, robot, reference=ref, vis=vis)
    html = shown._repr_html_()
    assert f'src="{shown.url}"' in html and "<iframe" in html  # a notebook cell shows the viewer
    commands = _static_commands(vis.static_html())
    drawn = {c["path"] for c in commands if c["type"] == "set_object"}
    assert any(p.startswith("/meshcat/ghost/") for p in drawn)
    assert "/meshcat/overlay/desired_path" in drawn
    anim = [c for c in commands if c["type"] == "set_animation"]
    assert len(anim) == 1
    clips = {a["path"]: a["clip"] for a in anim[0]["animations"]}
    ghost_clip = clips["/meshcat/ghost/wrist_3_link_0"]
    robot_clip = clips["/meshcat/robot/wrist_3_link_0"]
    assert len(ghost_clip["tracks"][0]["keys"]) == shown.frames == len(viz.animation_frames(res, 30.0, 1.0)[0])
    # the ghost is where the desired configuration puts the link, the robot where the simulated one does
    end_ghost = ghost_clip["tracks"][0]["keys"][-1]["value"]
    end_robot = robot_clip["tracks"][0]["keys"][-1]["value"]
    data, gdata = robot.create_data(), robot.visual_model.createData()
    for q, got in ((robot.q_from_coordinates(ref(res.t[-1])[0]), end_ghost), (res.q[-1], end_robot)):
        pin.forwardKinematics(robot.model, data, q)
        pin.updateGeometryPlacements(robot.model, data, robot.visual_model, gdata)
        where = gdata.oMg[robot.visual_model.getGeometryId("wrist_3_link_0")].translation
        np.testing.assert_allclose(got, where, atol=1e-6)
    assert np.linalg.norm(np.subtract(end_ghost, end_robot)) > 0.02  # the lag is visible


def test_export_options_reach_the_animation_panel(ur5_run, tmp_path):
    robot, ref, res = ur5_run
    for loop, autoplay in ((False, True), (True, False)):
        html = viz.export_html(res, robot, tmp_path / "p.html", reference=ref, speed=0.5, loop=loop, autoplay=autoplay)
        (anim,) = [c for c in _static_commands(html.read_text()) if c["type"] == "set_animation"]
        assert anim["options"] == {"play": autoplay, "repetitions": 1_000_000 if loop else 1}
        clip = anim["animations"][0]["clip"]
        last = max(k["time"] for k in clip["tracks"][0]["keys"]) / clip["fps"]
        assert last == pytest.approx(res.t[-1] / 0.5)  # at speed 0.5 the animation lasts twice the run


def test_frame_position_run_draws_the_error_tube(frame_run):
    arm, fp, ref, res = frame_run
    vis = viz.viewer()
    poses = dict(_frame_position_overlays(vis, arm, res, ref, path=True, tube=True)(len(res.t) - 1))
    T_held, T_broken = poses["overlay/ball_held"], poses["overlay/ball_broken"]
    # the ball around the desired point has the bound's radius; the "broken" one is hidden
    assert T_held[0, 0] == pytest.approx(res.bound[-1], rel=1e-9)
    assert T_broken[0, 0] < 1e-6
    np.testing.assert_allclose(T_held[:3, 3], ref(res.t[-1])[0])
    np.testing.assert_allclose(poses["overlay/actual"][:3, 3], fp.position(res.q[-1]))
    drawn = {c["path"] for c in _static_commands(vis.static_html()) if c["type"] == "set_object"}
    assert {"/meshcat/overlay/tube", "/meshcat/overlay/desired_path"} <= drawn
    # without a finite bound there is no tube to draw
    bare = viz.viewer()
    res_ct = pr.simulate(arm, pr.ComputedTorque(arm, error=fp), ref, q0=res.q[0], duration=0.05, dt=1e-3)
    assert not np.all(np.isfinite(res_ct.bound))
    poses = dict(_frame_position_overlays(bare, arm, res_ct, ref, path=True, tube=True)(0))
    assert set(poses) == {"overlay/actual"}


# ---------------------------------------------------------------- command line


def test_cli_meshcat_refuses_without_a_terminal(monkeypatch, capsys):
    monkeypatch.setattr("sys.stdin", io.StringIO(""))  # not a TTY
    code = main(["simulate", "--meshcat", "--duration", "0.01"])
    err = capsys.readouterr().err
    assert code == 2
    assert "--meshcat keeps a live viewer open until you press Enter" in err
    assert "stdin is not a TTY" in err and "--html --out DIR" in err
    assert "--out" not in err.split("write a playback file instead")[0]  # no demand for --out itself


def test_cli_meshcat_plays_and_waits_for_enter(monkeypatch, capsys):
    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    asked = []
    monkeypatch.setattr("sys.stdin", Terminal("\n"))
    monkeypatch.setattr("builtins.input", lambda prompt="": asked.append(prompt) or "")
    code = main(["simulate", "--meshcat", "--controller", "computed-torque", "--duration", "0.02"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert re.search(r"meshcat viewer: http://127\.0\.0\.1:\d+/static/", out)
    assert asked == ["press Enter (or Ctrl-C) to close the viewer "]


def test_cli_html_of_a_tracked_frame_draws_the_tube_and_the_path(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["simulate", "--robot", "ur5", "--lock", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint",
                 "--track", "ee_link", "--radius", "0.04", "--duration", "0.1", "--out", str(out), "--html"])
    assert code == 0, capsys.readouterr().err
    commands = _static_commands((out / "playback.html").read_text())
    drawn = {c["path"] for c in commands if c["type"] == "set_object"}
    assert {"/meshcat/overlay/tube", "/meshcat/overlay/desired_path", "/meshcat/overlay/ball_held"} <= drawn
    assert not any(p.startswith("/meshcat/ghost/") for p in drawn)
    # a joint-space run draws the ghost and the tool path instead
    code = main(["simulate", "--controller", "computed-torque", "--duration", "0.05", "--out", str(out), "--html"])
    assert code == 0
    drawn = {c["path"] for c in _static_commands((out / "playback.html").read_text()) if c["type"] == "set_object"}
    assert any(p.startswith("/meshcat/ghost/") for p in drawn) and "/meshcat/overlay/desired_path" in drawn
    assert "/meshcat/overlay/tube" not in drawn


def test_cli_track_needs_three_joints(capsys):
    code = main(["simulate", "--robot", "ur5", "--track", "ee_link", "--duration", "0.01"])
    assert code == 2
    assert "has 3 components but 'ur5' has 6 joints" in capsys.readouterr().err


# ---------------------------------------------------------------- in a browser


def _static_commands(html: str) -> list[dict]:
    """The meshcat commands a static HTML export replays (base64 msgpack blobs)."""
    import umsgpack

    return [umsgpack.unpackb(base64.b64decode(b)) for b in re.findall(r"base64,([A-Za-z0-9+/=]+)\"", html)]


def screenshot(url: str, out: Path, attempts: int = 3) -> np.ndarray:
    """Chromium's headless ``--screenshot`` of ``url``. It sometimes never exits (seen once in CI on 2026-12-25: 180 s
    on a page that takes ~10 s otherwise, and passed alone right after), which is the browser's, not what is tested:
    a hung attempt is killed after 90 s and retried, a finished one without a file still fails at once."""
    import matplotlib.image as mpimg

    for attempt in range(attempts):
        # (chromium's helper processes may still write into the profile as it exits: not what is tested)
        with tempfile.TemporaryDirectory(ignore_cleanup_errors=True) as profile:
            try:
                proc = subprocess.run(
                    [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--use-gl=angle",
                     "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-quic", "--no-first-run",
                     "--disable-background-networking", "--disable-component-update", "--disable-sync",
                     f"--user-data-dir={profile}", "--window-size=640,480", "--virtual-time-budget=10000",
                     f"--screenshot={out}", url],
                    capture_output=True, text=True, timeout=90,
                )
            except subprocess.TimeoutExpired:
                if attempt == attempts - 1:
                    raise
                continue
        assert out.is_file(), proc.stderr[-2000:]
        return mpimg.imread(out)[..., :3]
    raise AssertionError("unreachable")


def live_capture(vis, out: Path) -> np.ndarray:
    """What a browser connected to the live viewer draws, captured by meshcat itself.

    The browser handles the server's messages in order, so the capture comes after the whole
    scene and its animation (at time 0) were loaded: no race with the mesh transfer.
    """
    import zmq

    with tempfile.TemporaryDirectory(ignore_cleanup_errors=True) as profile:
        proc = subprocess.Popen(
            [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--use-gl=angle", "--use-angle=swiftshader",
             "--enable-unsafe-swiftshader", "--no-first-run", "--disable-background-networking",
             "--disable-component-update", "--disable-sync", f"--user-data-dir={profile}", "--window-size=900,800",
             "--remote-debugging-port=0", vis.url()],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
        )
        try:
            vis.window.zmq_socket.setsockopt(zmq.RCVTIMEO, 120_000)  # fail, not hang, if the browser never draws
            img = vis.get_image()
        finally:
            os.killpg(proc.pid, signal.SIGKILL)  # the browser's own process group: it and its helpers
            proc.wait()
    img.save(out)
    return np.asarray(img.convert("RGB"), dtype=float) / 255.0


def classify(img: np.ndarray, empty: np.ndarray) -> dict[str, np.ndarray]:
    """Masks of what is drawn: ``ghost`` (orange), ``path`` (magenta), ``tube`` (green), ``robot`` (the rest).

    Orange over grey stays red > green > blue with red − blue > 0.2; magenta has green lowest;
    green has green highest. The robot's greys, blues and blacks fit none of the three.
    """
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    changed = np.max(np.abs(img - empty), axis=-1) > 0.08
    ghost = changed & (r - b > 0.2) & (r > g) & (g > b)
    path = changed & (r - g > 0.3) & (b - g > 0.15)
    tube = changed & (g - r > 0.08) & (g - b > 0.04)
    robot = changed & ~ghost & ~path & ~tube
    return dict(changed=changed, ghost=ghost, path=path, tube=tube, robot=robot)


@pytest.fixture(scope="module")
def empty_scene(tmp_path_factory):
    """The empty scene (same camera), as a page screenshot and as a live capture (no menu bar)."""
    folder = tmp_path_factory.mktemp("empty")
    return dict(page=screenshot(viz.viewer().url(), folder / "empty.png"),
                live=live_capture(viz.viewer(), folder / "empty-live.png"))


def _check_shaded_robot(m: dict, img: np.ndarray, where: str) -> None:
    robot = img[m["robot"]]
    luminance = robot @ np.array([0.2126, 0.7152, 0.0722])
    # measured: the UR5 covers ~0.9-1.7 % of the image and its luminance spans 0.3 to 0.7 (10th to 90th
    # percentile: dark joints to lit tubes); a black silhouette spans ~0 with a median near 0
    assert m["robot"].mean() > 0.004, (where, m["robot"].mean())
    assert np.percentile(luminance, 90) - np.percentile(luminance, 10) > 0.2, where  # shaded, not a silhouette
    assert np.median(luminance) > 0.25, where  # and not black
    assert np.mean(robot[:, 2] - robot[:, 0]) > -0.02, where  # grey-blue, not orange


@pytest.mark.slow
@needs_browser
def test_live_viewer_and_static_html_show_a_shaded_robot_its_ghost_and_path(ur5_run, empty_scene, tmp_path):
    robot, ref, res = ur5_run
    vis = viz.viewer()
    viz.play(res, robot, reference=ref, vis=vis)
    live = live_capture(vis, tmp_path / "live.png")  # the animation's first frame: 0.3 rad behind the ghost
    html = viz.export_html(res, robot, tmp_path / "playback.html", reference=ref, vis=vis)
    static = screenshot(html.resolve().as_uri(), tmp_path / "static.png")  # played to the end
    for name, img, empty in (("live", live, empty_scene["live"]), ("static", static, empty_scene["page"])):
        m = classify(img, empty)
        _check_shaded_robot(m, img, name)
        # the ghost (measured ~1.2 % of the image) is orange, unlike the robot; the path is magenta
        assert m["ghost"].mean() > 0.004, (name, m["ghost"].mean())
        assert m["path"].sum() > 40, (name, m["path"].sum())
        ghost_rgb, robot_rgb = img[m["ghost"]].mean(axis=0), img[m["robot"]].mean(axis=0)
        assert np.linalg.norm(ghost_rgb - robot_rgb) > 0.2, (name, ghost_rgb, robot_rgb)


@pytest.mark.slow
@needs_browser
def test_static_html_of_a_frame_position_run_shows_the_tube(frame_run, empty_scene, tmp_path):
    arm, _, ref, res = frame_run
    html = viz.export_html(res, arm, tmp_path / "playback.html", reference=ref)
    img = screenshot(html.resolve().as_uri(), tmp_path / "tube.png")
    m = classify(img, empty_scene["page"])
    _check_shaded_robot(m, img, "frame position")
    assert m["tube"].mean() > 0.002, m["tube"].mean()  # measured: the tube covers ~0.4 % of the image
    assert m["ghost"].sum() < 20  # no ghost: a frame-position run has no desired configuration


@pytest.mark.slow
@needs_browser
def test_robot_without_meshes_still_shows(tmp_path, robots):
    arm = robots["planar_2link"]  # primitives only (boxes and cylinders)
    bare = arm.copy()
    bare.visual_model = bare.collision_model = None  # no geometry at all: spheres at the joints
    camera = dict(camera=(0.4, -2.5, 0.3), zoom=1.0)
    empty = screenshot(viz.viewer(**camera).url(), tmp_path / "empty.png")
    for robot, name in ((arm, "primitives"), (bare, "bare")):
        vis = viz.viewer(**camera)
        scene = viz.Scene(vis, robot, "robot")
        assert (scene.geom is None) == (name == "bare")
        scene.show(np.array([0.4, 0.8]))
        img = screenshot(vis.url(), tmp_path / f"{name}.png")
        assert classify(img, empty)["changed"].mean() > 0.001, name
