"""meshcat playback drawn in a real (headless) browser, and the static HTML export.

The screenshots are taken by Debian's Chromium (``.ci/run`` installs it) with
WebGL in software (SwiftShader). A check is a pixel comparison against the
empty scene: the robot must change a visible share of the image.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

import pinrobust as pr

meshcat = pytest.importorskip("meshcat")
from pinrobust import viz  # noqa: E402

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
needs_browser = pytest.mark.skipif(CHROMIUM is None, reason="no Chromium installed (.ci/run installs Debian's chromium)")


def screenshot(url: str, out: Path) -> np.ndarray:
    import matplotlib.image as mpimg

    with tempfile.TemporaryDirectory() as profile:
        proc = subprocess.run(
            [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--use-gl=angle", "--use-angle=swiftshader",
             "--enable-unsafe-swiftshader", "--disable-quic", "--no-first-run", "--disable-background-networking",
             "--disable-component-update", "--disable-sync", f"--user-data-dir={profile}", "--window-size=640,480",
             "--virtual-time-budget=10000", f"--screenshot={out}", url],
            capture_output=True, text=True, timeout=180,
        )
    assert out.is_file(), proc.stderr[-2000:]
    return mpimg.imread(out)[..., :3]


def changed(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.max(np.abs(a - b), axis=-1) > 0.08


@pytest.fixture(scope="module")
def empty_scene(tmp_path_factory):
    vis = viz.viewer()
    return screenshot(vis.url(), tmp_path_factory.mktemp("empty") / "empty.png")


@pytest.fixture(scope="module")
def ur5_run():
    robot = pr.load_robot("ur5")
    ref = pr.Sinusoid(np.array([0, -1.2, 1.2, -1.0, -1.5, 0.0]), 0.5, 0.5)
    res = pr.simulate(robot, pr.ComputedTorque(robot), ref, q0=np.array(ref(0)[0]) + 0.3, duration=0.3, dt=1e-3)
    return robot, ref, res


@pytest.mark.slow
@needs_browser
def test_live_viewer_and_static_html_show_the_robot(ur5_run, empty_scene, tmp_path):
    robot, ref, res = ur5_run
    vis = viz.viewer()
    viz.play(res, robot, reference=ref, vis=vis, wait=False)
    live = screenshot(vis.url(), tmp_path / "live.png")
    html = viz.export_html(res, robot, tmp_path / "playback.html", reference=ref, vis=vis)
    assert html.stat().st_size > 10_000
    static = screenshot(html.resolve().as_uri(), tmp_path / "static.png")
    live_mask, static_mask = changed(live, empty_scene), changed(static, empty_scene)
    # the robot (and its ghost) cover a visible part of the image...
    assert live_mask.mean() > 0.005, live_mask.mean()
    assert static_mask.mean() > 0.005, static_mask.mean()
    # ...and the export draws it where the live viewer does (same final pose)
    iou = (live_mask & static_mask).sum() / (live_mask | static_mask).sum()
    assert iou > 0.5, iou


@pytest.mark.slow
@needs_browser
def test_robot_without_meshes_still_shows(empty_scene, tmp_path, robots):
    arm = robots["planar_2link"]  # primitives only (boxes and cylinders)
    bare = arm.copy()
    bare.visual_model = bare.collision_model = None  # no geometry at all: spheres at the joints
    for robot, name in ((arm, "primitives"), (bare, "bare")):
        vis = viz.viewer(camera=(0.5, -3.5, 0.5))
        scene = viz.Scene(vis, robot, "robot")
        scene.show(np.array([0.4, 0.8]))
        img = screenshot(vis.url(), tmp_path / f"{name}.png")
        assert changed(img, empty_scene).mean() > 0.001, name


def test_frame_position_run_draws_an_error_tube(tmp_path):
    arm = pr.load_robot("ur5", locked_joints=["wrist_1_joint", "wrist_2_joint", "wrist_3_joint"])
    fp = pr.FramePosition(arm, "ee_link")
    q0 = np.array(arm.q0) + np.array([0.2, -0.8, 1.2])
    ref = pr.Circle(fp.position(q0) - [0.05, 0, 0], 0.05, 0.5)
    law = pr.RobustTracking(arm, -4, 4, 0.3, pr.Uncertainty(0.1, 1.0), error=fp)
    res = pr.simulate(arm, law, ref, q0=q0, duration=0.2, dt=1e-3)
    vis = viz.viewer()
    tube = viz._tube(vis, res, ref)
    assert tube is not None
    (held_node, T_held), (broken_node, T_broken) = tube(len(res.t) - 1)
    # the sphere around the desired point has the bound's radius; the "broken" one is hidden
    assert T_held[0, 0] == pytest.approx(res.bound[-1], rel=1e-9)
    assert T_broken[0, 0] < 1e-6
    np.testing.assert_allclose(T_held[:3, 3], ref(res.t[-1])[0])


def test_geometry_choice_is_validated(robots):
    with pytest.raises(pr.PinrobustError, match="geometry must be 'auto', 'visual', 'collision' or 'shapes'"):
        viz._pick_geometry(robots["ur5"], "meshes")
