"""pinrobust.robot (model, loading): names, shipped and user URDFs, locked joints, configurations,
refusals with messages.

The model checks at load are in test_checks.py, payloads in test_payload.py, URDF export in
test_urdf_writer.py.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr
from conftest import PANDA_FINGERS

ROOT = Path(__file__).resolve().parent.parent


def test_example_robot_data_by_name(robots):
    ur5 = robots["ur5"]
    assert (ur5.nq, ur5.nv) == (6, 6)
    assert ur5.joint_names[0] == "shoulder_pan_joint"
    assert ur5.urdf_path is not None and ur5.urdf_path.is_file()
    assert ur5.visual_model is not None and ur5.visual_model.ngeoms > 0


def test_panda_with_locked_fingers_is_a_7_joint_arm(robots):
    panda = robots["panda"]
    assert panda.nv == 7
    assert all("finger" not in n for n in panda.joint_names)
    assert panda.locked_joints == tuple(PANDA_FINGERS)
    full = pr.load_robot("panda")
    # the locked fingers' mass is carried by the last body
    total = lambda m: sum(m.inertias[i].mass for i in range(1, m.njoints))  # noqa: E731
    assert total(panda.model) == pytest.approx(total(full.model), rel=1e-12)
    # the reference posture of the remaining joints is kept
    np.testing.assert_array_equal(panda.q0, full.q0[:7])


def test_shipped_planar_arm_has_textbook_mass_matrix(robots):
    # Spong et al. §7.4, m = 1 kg, l = 1 m, lc = 0.5 m, I = 1/12 kg·m²:
    # d11 = m lc² + m (l² + lc² + 2 l lc cos q2) + 2I, d12 = m (lc² + l lc cos q2) + I, d22 = m lc² + I
    arm = robots["planar_2link"]
    assert arm.joint_names == ["joint1", "joint2"]
    for q2 in (-1.0, 0.0, 0.7, 2.5):
        q = np.array([0.3, q2])
        M = pin.crba(arm.model, arm.create_data(), q)
        c2 = np.cos(q2)
        d11 = 0.25 + (1 + 0.25 + c2) + 2 / 12
        d12 = 0.25 + 0.5 * c2 + 1 / 12
        d22 = 0.25 + 1 / 12
        np.testing.assert_allclose(M, [[d11, d12], [d12, d22]], rtol=1e-12)
    # gravity torque at q = 0 (arm horizontal): m g lc + m g (l + lc), m g lc, g = 9.81
    g = pin.computeGeneralizedGravity(arm.model, arm.create_data(), np.zeros(2))
    np.testing.assert_allclose(np.abs(g), [9.81 * 2.0, 9.81 * 0.5], rtol=1e-3)


def test_urdf_path_loads(tmp_path):
    src = pr.robot.shipped_urdf_dir() / "planar_2link.urdf"
    dst = tmp_path / "my_arm.urdf"
    dst.write_text(src.read_text())
    arm = pr.load_robot(str(dst))
    assert arm.name == "my_arm" and arm.nv == 2


def test_continuous_joints_are_supported():
    kinova = pr.load_robot("kinova")  # continuous joints: nq = 9, nv = 6
    assert (kinova.nq, kinova.nv) == (9, 6) and not kinova.euclidean
    x = np.array([3.0, 0.2, 1.0, -3.0, 0.5, 2.9])
    np.testing.assert_allclose(kinova.coordinates_from_q(kinova.q_from_coordinates(x)), x, atol=1e-12)


def test_unknown_name_suggests_close_names():
    with pytest.raises(pr.exceptions.UnknownRobotError, match=r"unknown robot 'ur55'.*Did you mean 'ur5'"):
        pr.load_robot("ur55")
    with pytest.raises(KeyError):  # also a KeyError
        pr.load_robot("not_a_robot_at_all")


def test_missing_urdf_file():
    with pytest.raises(pr.exceptions.URDFError, match=r"URDF file '/nonexistent/arm.urdf' does not exist"):
        pr.load_robot("/nonexistent/arm.urdf")


def test_locking_an_unknown_joint():
    with pytest.raises(pr.exceptions.JointNotFoundError, match=r"joint 'panda_finger_joint3' is not in the model.*close names"):
        pr.load_robot("panda", locked_joints=["panda_finger_joint3"])


def test_a_directory_is_not_called_missing(tmp_path):
    with pytest.raises(pr.exceptions.URDFError, match=r"is a directory; expected the path of a .urdf file"):
        pr.load_robot(str(tmp_path) + "/")


def test_continuous_joints_need_unit_cos_sin_pairs():
    dp = pr.load_robot("double_pendulum_continuous")
    msg = r"continuous joint 'joint1' has \(cos θ, sin θ\) = \[3.0, 0.0\] of norm 3; expected a unit vector"
    with pytest.raises(pr.exceptions.InvalidParameterError, match="q: " + msg):
        pr.ComputedTorque(dp).torque(np.array([3.0, 0, 1, 0]), np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2))
    with pytest.raises(pr.exceptions.InvalidParameterError, match="q0: " + msg):
        pr.simulate(dp, pr.ComputedTorque(dp), pr.Setpoint(np.zeros(2)), q0=np.array([3.0, 0, 1, 0]), duration=0.01)


# --- which names load (pinrobust.robot.catalog) ------------------------------------------------------

#: A few robots of each class, cheap to load (< 0.2 s each): what the catalog says must be what load_robot does.
FLOATING_SAMPLE = ["hector", "quadruped", "simple_humanoid"]
LOADABLE_SAMPLE = ["double_pendulum_simple", "finger_edu", "asr_twodof", "planar_2link"]


def test_catalog_lists_only_robots_that_load_by_default():
    names = pr.available_robots()
    assert names["planar_2link"] == "pinrobust urdf/" and names["ur5"] == "example-robot-data"
    every = pr.available_robots(include_refused=True)
    assert set(names) < set(every)
    import example_robot_data as erd

    assert set(every) == set(erd.ROBOTS) | {"planar_2link"}  # nothing lost, nothing invented
    for name in FLOATING_SAMPLE + list(pr.robot.catalog.REFUSED):
        assert name in every and name not in names, name


def test_catalog_classes_are_what_load_robot_does():
    """Every robot of the static table, and a few of each other class, loaded: the classification is right."""
    entries = {e.name: e for e in pr.robot.robot_catalog()}
    assert entries["cassie"].kind == "fails to build" and entries["bravo7_gripper"].kind == "massless joints"
    with pytest.raises(pr.exceptions.URDFError, match=r"example-robot-data cannot build 'cassie' here"):
        pr.load_robot("cassie")
    with pytest.raises(pr.exceptions.InertiaError,
                       match=r"joints \['bravo_finger1_joint', 'bravo_finger2_joint'\] move no mass"):
        pr.load_robot("bravo7_gripper")
    # the remedy the catalog gives works
    arm = pr.load_robot("bravo7_gripper", locked_joints=["bravo_finger1_joint", "bravo_finger2_joint"])
    assert arm.nv == 6 and "locked_joints=['bravo_finger1_joint', 'bravo_finger2_joint']" in entries[
        "bravo7_gripper"].reason
    for name in FLOATING_SAMPLE:
        assert entries[name].kind == pr.robot.catalog.FLOATING_BASE and not entries[name].loads
        with pytest.raises(pr.exceptions.FloatingBaseError, match=rf"robot '{name}' has a floating base"):
            pr.load_robot(name)
    for name in LOADABLE_SAMPLE:
        assert entries[name].loads and entries[name].reason == ""
        assert pr.load_robot(name).nv >= 1


@pytest.mark.slow
def test_every_robot_listed_as_loadable_loads():
    """All 31 (about 15 s): a new example-robot-data release with a robot that does not load fails here."""
    failed = {}
    for name in pr.available_robots():
        try:
            pr.load_robot(name)
        except pr.exceptions.RobotLoadError as err:
            failed[name] = str(err)
    assert not failed, failed


# --- Pinocchio objects: RobotWrapper and Robot.from_pinocchio ----------------------------------------


def test_load_robot_takes_a_robot_wrapper_from_example_robot_data(ur5):
    import example_robot_data as erd

    wrapper = erd.load("ur5")
    robot = pr.load_robot(wrapper)
    assert robot.name == "ur5" and robot.nv == 6 and robot.joint_names == ur5.joint_names
    assert robot.visual_model is wrapper.visual_model and robot.urdf_path is not None and robot.urdf_path.is_file()
    q = np.array([0.1, -0.7, 1.2, 0.3, -0.4, 0.5])
    np.testing.assert_allclose(pin.crba(robot.model, robot.create_data(), q),
                               pin.crba(ur5.model, ur5.create_data(), q), rtol=1e-12)
    locked = pr.load_robot(wrapper, locked_joints=["wrist_3_joint"])
    assert locked.nv == 5 and locked.locked_joints == ("wrist_3_joint",)


def test_load_robot_takes_a_sample_wrapper_and_refuses_a_floating_base():
    arm = pr.load_robot(pin.RobotWrapper(pin.buildSampleModelManipulator()))
    assert arm.nv == 6 and arm.name == "robot"  # the sample model has no name
    with pytest.raises(pr.exceptions.FloatingBaseError,
                       match=r"robot 'robot' has a floating base \(joint 'root_joint' is JointModelFreeFlyer\)"):
        pr.load_robot(pin.RobotWrapper(pin.buildSampleModelHumanoid()))


def test_from_pinocchio_builds_a_checked_robot_by_keyword():
    model = pin.buildSampleModelManipulator()
    geom = pin.buildSampleGeometryModelManipulator(model)
    q0 = np.linspace(-0.3, 0.3, model.nq)
    arm = pr.Robot.from_pinocchio(model, visual_model=geom, collision_model=geom, name="sample_arm", q0=q0)
    assert (arm.name, arm.nv, arm.visual_model, arm.urdf_path) == ("sample_arm", 6, geom, None)
    np.testing.assert_array_equal(arm.q0, q0)
    locked = pr.Robot.from_pinocchio(model, name="sample_arm", locked_joints=[model.names[6]])
    assert locked.nv == 5
    with pytest.raises(pr.exceptions.FloatingBaseError, match=r"robot 'humanoid' has a floating base"):
        pr.Robot.from_pinocchio(pin.buildSampleModelHumanoid(), name="humanoid")


def test_from_pinocchio_refuses_what_load_robot_refuses():
    model = pin.buildSampleModelManipulator()
    massless = model.copy()
    for j in range(1, massless.njoints):
        massless.inertias[j] = pin.Inertia.Zero()
    with pytest.raises(pr.exceptions.InertiaError, match=r"robot 'empty': joints \[.*\] move no mass"):
        pr.Robot.from_pinocchio(massless, name="empty")
    with pytest.raises(pr.exceptions.ShapeError, match=r"q0"):
        pr.Robot.from_pinocchio(model, q0=np.zeros(3))
    with pytest.raises(pr.exceptions.InvalidParameterError,
                       match=r"model must be a pinocchio.Model, got RobotWrapper; for a RobotWrapper use load_robot"):
        pr.Robot.from_pinocchio(pin.RobotWrapper(model))
    with pytest.raises(pr.exceptions.InvalidParameterError,
                       match=r"visual_model must be a pinocchio.GeometryModel or None, got str"):
        pr.Robot.from_pinocchio(model, visual_model="meshes/")


def test_load_robot_refuses_other_objects_by_type_not_repr():
    with pytest.raises(pr.exceptions.InvalidParameterError,
                       match=r"load_robot needs a robot name, a URDF path, a pinocchio.RobotWrapper or a "
                             r"pinocchio.Model; got a builtins.dict"):
        pr.load_robot({"name": "ur5"})


# --- the shipped URDFs are package data --------------------------------------------------------------


def test_shipped_urdfs_are_found_through_the_package_resources(tmp_path, monkeypatch):
    """load_robot finds shipped robots in the package ``pinrobust.urdf`` (importlib.resources), not in the
    checkout: with that package pointing at another folder, only that folder's robots are shipped ones."""
    import importlib.util
    import sys

    from pinrobust.robot import loading

    folder = tmp_path / "site-packages" / "pinrobust" / "urdf"
    folder.mkdir(parents=True)
    (folder / "__init__.py").write_text("")
    (folder / "elsewhere_arm.urdf").write_text((ROOT / "urdf" / "planar_2link.urdf").read_text())
    spec = importlib.util.spec_from_file_location(loading.URDF_PACKAGE, folder / "__init__.py",
                                                  submodule_search_locations=[str(folder)])
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    monkeypatch.setitem(sys.modules, loading.URDF_PACKAGE, module)

    assert pr.robot.shipped_urdf_dir() == folder
    arm = pr.load_robot("elsewhere_arm")
    assert arm.urdf_path == folder / "elsewhere_arm.urdf" and arm.nv == 2
    assert pr.available_robots()["elsewhere_arm"] == "pinrobust urdf/"
    with pytest.raises(pr.exceptions.UnknownRobotError):  # the checkout's urdf/ is not looked at
        pr.load_robot("planar_2link")


def test_pyproject_packages_every_subpackage_and_the_urdf_folder():
    tomllib = pytest.importorskip("tomllib")
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "pinrobust").rglob("__init__.py")}
    missing, stale = found - set(config["packages"]), set(config["packages"]) - found - {"pinrobust.urdf"}
    assert not missing and not stale, (f"pyproject.toml [tool.setuptools] packages: add {sorted(missing)}, "
                                       f"remove {sorted(stale)} (a package not listed is not installed)")
    assert config["package-dir"]["pinrobust.urdf"] == "urdf" and (ROOT / "urdf" / "__init__.py").is_file()
    assert config["package-data"]["pinrobust.urdf"] == ["*.urdf"]


@pytest.mark.slow
def test_a_wheel_ships_the_urdfs_and_loads_them_outside_the_checkout(tmp_path):
    """Build a wheel (from a copy of the sources: nothing is written into the checkout), unpack it and load
    ``planar_2link`` from it in a fresh interpreter whose working directory is outside the checkout."""
    import shutil
    import subprocess
    import sys
    import zipfile

    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(ROOT / name, src / name)
    for folder in ("pinrobust", "urdf"):
        shutil.copytree(ROOT / folder, src / folder, ignore=shutil.ignore_patterns("__pycache__"))
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path / "dist"),
                            str(src)], capture_output=True, text=True, timeout=600)
    if build.returncode and "setuptools" in build.stderr and "satisf" in build.stderr:
        pytest.skip(f"no setuptools>=77 to build with here: {build.stderr.strip()[-300:]}")
    assert build.returncode == 0, build.stderr
    (wheel,) = (tmp_path / "dist").glob("pinrobust-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "pinrobust/urdf/planar_2link.urdf" in names and "pinrobust/py.typed" in names
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    code = ("import pinrobust as pr; arm = pr.load_robot('planar_2link'); "
            "print(pr.__file__); print(arm.urdf_path); print(arm.nv)")
    env = {**os.environ, "PYTHONPATH": str(site), "NUMBA_DISABLE_JIT": "1"}  # loading needs no kernel
    run = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stderr
    package, urdf, nv = run.stdout.split()
    assert Path(package).is_relative_to(site) and Path(urdf) == site / "pinrobust" / "urdf" / "planar_2link.urdf"
    assert nv == "2"


def test_ur3_is_the_ur3_not_the_ur5_that_example_robot_data_maps_it_to():
    """Upstream, example-robot-data's ROBOTS["ur3"] is UR5Loader (ur5_robot.urdf): load_robot corrects it, so a
    "ur3" has the UR3's own masses (the UR5's are 3.7, 8.39, 2.28, ... kg)."""
    ur3, ur5 = pr.load_robot("ur3"), pr.load_robot("ur5")
    assert ur3.urdf_path.name == "ur3_robot.urdf" and ur5.urdf_path.name == "ur5_robot.urdf"
    m3 = [inertia.mass for inertia in ur3.model.inertias][1:]
    m5 = [inertia.mass for inertia in ur5.model.inertias][1:]
    assert ur3.nv == 6 and m3 != m5 and sum(m3) < sum(m5)
