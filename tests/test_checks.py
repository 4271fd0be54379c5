"""pinrobust.robot.checks: the model checks at load (fixed base, parsable URDF, physical inertias).

(The finite-difference check of error functions, pinrobust.error_functions.checks, is in test_error_functions.py.)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr

DATA = Path(__file__).parent / "data"


def _urdf_variant(tmp_path, name, old, new, count=1):
    text = (pr.robot.shipped_urdf_dir() / "planar_2link.urdf").read_text()
    assert text.count(old) >= count
    path = tmp_path / f"{name}.urdf"
    path.write_text(text.replace(old, new, count))
    return path


@pytest.mark.parametrize(
    "name, old, new, count, message",
    [
        ("nan_mass", '<mass value="1.0"/>', '<mass value="nan"/>', 1,
         r"links with a non-numeric, non-finite or negative inertial value: link1 \(<mass value=\"nan\">\)"),
        ("negative_mass", '<mass value="1.0"/>', '<mass value="-2.0"/>', 1,
         r"link1 \(<mass value=\"-2.0\">\); expected finite numbers, a mass ≥ 0 \[kg\]"),
        ("zero_mass", '<mass value="1.0"/>', '<mass value="0.0"/>', 2,
         r"joints \['joint1', 'joint2'\] move no mass .*lock them, e\.g\. load_robot\("),
        ("triangle", 'ixx="0.0001"', 'ixx="0.5"', 1,
         r"rotational inertia is not physical: joint1 \(principal moments .*triangle inequality I_a \+ I_b ≥ I_c"),
        ("negative_inertia", 'izz="0.0833333333333333"', 'izz="-0.0833333333333333"', 1,
         r"joint1 .*expected a symmetric positive semi-definite matrix"),
    ],
)
def test_unphysical_inertias_are_refused_at_load(tmp_path, name, old, new, count, message):
    path = _urdf_variant(tmp_path, name, old, new, count)
    with pytest.raises(pr.exceptions.InertiaError, match=message) as info:
        pr.load_robot(path)
    assert {"joint1", "link1"} & set(info.value.bodies) and info.value.robot == name


def test_negative_mass_in_a_model_is_refused(ur5):
    """Models built in Python (not from a URDF) get the same check, on the Pinocchio inertias."""
    model = ur5.model.copy()
    model.inertias[2] = pin.Inertia(-1.0, np.zeros(3), np.eye(3) * 1e-3)
    with pytest.raises(pr.exceptions.InertiaError, match=r"bodies with a negative or non-finite mass .*shoulder_lift_joint \(mass -1.0 kg"):
        pr.robot.check_inertias(model, "edited")


def test_massless_fingers_name_the_joints_to_lock():
    with pytest.raises(pr.exceptions.InertiaError, match=r"joints \['bravo_finger1_joint', 'bravo_finger2_joint'\] move no mass"):
        pr.load_robot("bravo7_gripper")
    arm = pr.load_robot("bravo7_gripper", locked_joints=["bravo_finger1_joint", "bravo_finger2_joint"])
    assert arm.nv == 6


def test_malformed_urdf_says_so():
    with pytest.raises(pr.exceptions.URDFError, match=r"could not parse URDF .*malformed.urdf.*expected a well-formed URDF"):
        pr.load_robot(DATA / "malformed.urdf")


def test_floating_base_is_refused():
    with pytest.raises(pr.exceptions.FloatingBaseError, match=r"robot 'hector' has a floating base .*fixed-base, fully actuated"):
        pr.load_robot("hector")


def test_floating_joint_in_urdf_is_refused():
    with pytest.raises(pr.exceptions.RobotLoadError, match=r"floating.*(floating base|1-DoF joints only)"):
        pr.load_robot(DATA / "floating.urdf")
