"""Generated robots (pinrobust.robot.generated): serial chains and branched trees written as URDFs.

What is checked: the masses and joint axes are the ones documented; every body's inertia is
physical (positive definite, triangle inequality) and is the solid cylinder's; the file reloads
through ``load_robot`` to the same dynamics (and round-trips through ``write_urdf``); MuJoCo's
own import of the file has the same mass matrix (the peer of the scale benchmark); arguments
out of range are refused with the argument named.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr
from pinrobust.exceptions import InvalidParameterError
from pinrobust.robot import branched_tree, serial_chain
from pinrobust.robot.generated import MASS_DECAY, chain_urdf, cylinder_inertia, link_mass

from conftest import assert_close

#: Masses and inertias are written with repr() of the float, so they reload exactly up to the last bit
#: of Pinocchio's own arithmetic on them (it stores inertias about the joint, not the centre of mass).
RTOL = 1e-12


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("generated")


@pytest.fixture(scope="module")
def chain7(folder) -> pr.Robot:
    return serial_chain(7, directory=folder)


@pytest.fixture(scope="module")
def tree(folder) -> pr.Robot:
    return branched_tree(2, 3, directory=folder)


def _axis(robot: pr.Robot, jid: int) -> str:
    """``"x"``, ``"y"`` or ``"z"`` from Pinocchio's joint type (``JointModelRX`` ...)."""
    return robot.model.joints[jid].shortname()[-1].lower()


def _random_q(robot: pr.Robot, rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(-np.pi, np.pi, robot.nv)


def test_chain_masses_axes_and_names(chain7):
    model = chain7.model
    assert chain7.nv == 7 and chain7.name == "chain7"
    assert list(model.parents)[1:] == list(range(7))  # a serial chain
    assert [_axis(chain7, j) for j in range(1, 8)] == list("xyzxyzx")
    masses = [model.inertias[j].mass for j in range(1, 8)]
    assert_close(masses, [1.0 / (1.0 + 0.05 * i) for i in range(7)], rtol=RTOL, what="link masses [kg]")
    assert MASS_DECAY == 0.05 and link_mass(20) == 0.5
    assert list(model.names)[1:] == [f"joint{i}" for i in range(1, 8)]


def test_inertias_are_the_cylinders_and_physical(chain7):
    length, radius = 0.2, 0.03  # the defaults [m]
    for j in range(1, chain7.nv + 1):
        body = chain7.model.inertias[j]
        assert_close(body.lever, [0.0, 0.0, length / 2], rtol=0, atol=1e-15, what=f"centre of mass of body {j} [m]")
        assert_close(body.inertia, cylinder_inertia(body.mass, length, radius), rtol=RTOL, atol=1e-18,
                     what=f"inertia of body {j} about its centre of mass [kg·m²]")
        w = np.linalg.eigvalsh(body.inertia)
        assert w[0] > 0 and w[0] + w[1] >= w[2], (j, w)  # positive definite, triangle inequality
    pr.robot.check_inertias(chain7.model, chain7.name)  # the load-time check, again


def test_cylinder_inertia_formula():
    # a thin rod (r → 0): m ℓ²/12 about the normal axes; a disc (ℓ → 0): m r²/4, m r²/2
    assert_close(np.diag(cylinder_inertia(2.0, 1.5, 0.0)), [2.0 * 1.5**2 / 12, 2.0 * 1.5**2 / 12, 0.0], rtol=1e-15)
    assert_close(np.diag(cylinder_inertia(2.0, 0.0, 0.5)), [2.0 * 0.25 / 4, 2.0 * 0.25 / 4, 2.0 * 0.25 / 2], rtol=1e-15)


def test_urdf_reloads_to_the_same_dynamics(chain7, tree, tmp_path, rng):
    for robot in (chain7, tree):
        again = pr.load_robot(robot.urdf_path)
        written = pr.load_robot(pr.write_urdf(robot, tmp_path / f"{robot.name}-written.urdf"))
        for q in (_random_q(robot, rng) for _ in range(5)):
            M = pin.crba(robot.model, robot.create_data(), q)
            for other in (again, written):
                assert_close(pin.crba(other.model, other.create_data(), q), M, rtol=RTOL, atol=1e-15,
                             what=f"M(q) of {other.name} reloaded")
            lam = np.linalg.eigvalsh(np.triu(M) + np.triu(M, 1).T)[0]
            assert lam > 0, lam


def test_the_file_is_written_once_and_names_the_robot(folder, chain7):
    path = chain7.urdf_path
    assert path.parent == folder and path.name == "chain7.urdf"
    assert path.read_text() == chain_urdf(7)
    mtime = path.stat().st_mtime_ns
    assert serial_chain(7, directory=folder).urdf_path == path and path.stat().st_mtime_ns == mtime
    named = serial_chain(2, directory=folder, name="my-arm")
    assert named.name == "my-arm" and named.urdf_path == folder / "my-arm.urdf"


def test_branched_tree_structure_masses_and_axes(tree, folder):
    model = tree.model
    assert tree.nv == 1 + 2 * 3 and tree.name == "tree2x3"
    names = list(model.names)[1:]
    assert names == ["trunk_joint1"] + [f"arm{k}_joint{j}" for k in (1, 2) for j in (1, 2, 3)]
    parents = [model.names[p] for p in list(model.parents)[1:]]
    assert parents == ["universe", "trunk_joint1", "arm1_joint1", "arm1_joint2", "trunk_joint1", "arm2_joint1",
                       "arm2_joint2"]  # two arms on the trunk
    assert [_axis(tree, j) for j in range(1, 8)] == list("zxyzxyz")  # the trunk turns about z first
    depth = [0, 1, 2, 3, 1, 2, 3]
    assert_close([model.inertias[j].mass for j in range(1, 8)], [link_mass(d) for d in depth], rtol=RTOL)
    # the shoulders sit at shoulder_offset from the trunk's axis, on opposite sides
    shoulders = [model.jointPlacements[model.getJointId(f"arm{k}_joint1")].translation for k in (1, 2)]
    assert_close(shoulders[0], [0.15, 0.0, 0.2], rtol=0, atol=1e-15)
    assert_close(shoulders[1], [-0.15, 0.0, 0.2], rtol=0, atol=1e-15)
    bare = branched_tree(3, 2, trunk_joints=0, directory=folder)
    assert bare.name == "tree3x2_trunk0" and list(bare.model.parents)[1:] == [0, 1, 0, 3, 0, 5]


def test_mujoco_imports_the_same_robot(chain7, tree, rng):
    mujoco = pytest.importorskip("mujoco")
    from pinrobust.simulation.mujoco_plant import load_mujoco_model

    for robot in (chain7, tree):
        m = load_mujoco_model(robot)  # MuJoCo's own reading of the file's inertias
        d = mujoco.MjData(m)
        for _ in range(3):
            q = _random_q(robot, rng)
            d.qpos[:] = q
            mujoco.mj_forward(m, d)
            Mm = np.zeros((m.nv, m.nv))
            mujoco.mj_fullM(m, d, Mm) if mujoco.__version__ >= "4" else mujoco.mj_fullM(m, Mm, d.qM)
            assert_close(Mm, pin.crba(robot.model, robot.create_data(), q), rtol=1e-12, atol=1e-14,
                         what=f"MuJoCo's M(q) of {robot.name}")


@pytest.mark.parametrize("call, message", [
    (lambda: serial_chain(0), r"n must be ≥ 1 \(joints of the chain\), got 0"),
    (lambda: serial_chain(2.0), r"n must be an integer \(joints of the chain\), got float 2.0"),
    (lambda: serial_chain(3, link_length=0.0), r"link_length must be > 0 .*got 0.0"),
    (lambda: serial_chain(3, link_radius=float("nan")), r"link_radius must be a finite number"),
    (lambda: serial_chain(3, name="../x"), r"name must be a file stem .*got '../x'"),
    (lambda: branched_tree(0, 3), r"arms must be ≥ 1 \(arms of the tree\), got 0"),
    (lambda: branched_tree(2, 3, trunk_joints=-1), r"trunk_joints must be ≥ 0"),
    (lambda: branched_tree(2, 3, shoulder_offset=-0.1), r"shoulder_offset must be ≥ 0"),
])
def test_arguments_out_of_range_are_refused(call, message):
    with pytest.raises(InvalidParameterError, match=message):
        call()
