"""Shared fixtures: robots are loaded once per session (loading parses URDFs and meshes)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr

PANDA_FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]

#: Three example-robot-data arms (6 and 7 joints, different mass distributions)
#: and the planar arm shipped in urdf/.
ARMS = {
    "ur5": dict(),
    "panda": dict(locked_joints=PANDA_FINGERS),
    "talos_arm": dict(),
}


@pytest.fixture(scope="session")
def robots() -> dict[str, pr.Robot]:
    loaded = {name: pr.load_robot(name, **kw) for name, kw in ARMS.items()}
    loaded["planar_2link"] = pr.load_robot("planar_2link")
    return loaded


@pytest.fixture(scope="session")
def ur5(robots) -> pr.Robot:
    return robots["ur5"]


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


def assert_close(actual, expected, rtol: float, atol: float = 0.0, what: str = "") -> None:
    """``|actual − expected| ≤ atol + rtol·|expected|`` elementwise, printing both on failure."""
    actual = np.asarray(actual, dtype=float)
    expected = np.asarray(expected, dtype=float)
    ok = np.abs(actual - expected) <= atol + rtol * np.abs(expected)
    if not np.all(ok):
        raise AssertionError(
            f"{what} mismatch (rtol={rtol}, atol={atol}):\n actual   = {actual!r}\n expected = {expected!r}\n"
            f" |diff|   = {np.abs(actual - expected)!r}"
        )


def random_state(robot, rng, scale_e):
    """A random state ``(q, v)`` and a reference ``(yd, ẏd, ÿd)`` at error size ``|e| = scale_e``."""
    model = robot.model
    lo = np.maximum(model.lowerPositionLimit, -np.pi)
    hi = np.minimum(model.upperPositionLimit, np.pi)
    q = rng.uniform(lo, hi) if robot.euclidean else pin.randomConfiguration(model)
    v = rng.normal(0, 1.0, robot.nv)
    e = rng.normal(0, 1, robot.nv)
    e *= scale_e / np.linalg.norm(e)
    yd = robot.coordinates_from_q(q) + e
    yd_dot = v + rng.normal(0, scale_e, robot.nv)
    yd_ddot = rng.normal(0, 2.0, robot.nv)
    return q, v, yd, yd_dot, yd_ddot

