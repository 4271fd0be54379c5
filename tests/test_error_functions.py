"""pinrobust.error_functions: frame-position errors (task-space tracking), their finite-difference check,
the compiled frame kinematics, resolved acceleration and singularities."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr
from conftest import assert_close
from oracle import general_form
from pinrobust.error_functions import ErrorFunction

UR5_WRIST = ["wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]
TALOS_WRIST = ["arm_left_4_joint", "arm_left_5_joint", "arm_left_6_joint", "arm_left_7_joint"]
SIGMA, OMEGA = -4.0, 4.0

#: Central differences: ė and D1E0 use h = 1e-6 (truncation ~1e-12, rounding ~1e-10);
#: g uses a second difference with h = 1e-4 (truncation ~1e-8, rounding ε/h² ~ 2e-8).
#: A correct implementation stays below ~1e-7; a missing or wrong term is O(1e-2) or more.
FD_TOL = 1e-6


@pytest.fixture(scope="module")
def ur5_3():
    return pr.load_robot("ur5", locked_joints=UR5_WRIST)


@pytest.fixture(scope="module")
def talos_3():
    return pr.load_robot("talos_arm", locked_joints=TALOS_WRIST)


def q_start(robot):
    return np.array(robot.q0) + np.array([0.2, -0.8, 1.2])[: robot.nv]


def test_fd_checks_on_three_robots(ur5_3, talos_3, robots):
    arm = robots["planar_2link"]
    cases = [
        (pr.FramePosition(ur5_3, "ee_link"), ur5_3, q_start(ur5_3)),
        (pr.FramePosition(talos_3, "arm_left_4_link"), talos_3, np.array([0.4, 0.3, -0.5])),
        (pr.FramePosition(arm, "tool", axes=(0, 2)), arm, np.array([0.3, 0.8])),
    ]
    for err, robot, q in cases:
        report = pr.check_error_function(err, robot, err.position(q), q_center=q, samples=25)
        assert report.ok(FD_TOL), (err, str(report))


class MissingDrift(ErrorFunction):
    """A wrong user error function: forgets the J̇ q̇ term of g."""

    def __init__(self, inner):
        super().__init__(inner.size, inner.jacobian.shape[1])
        self.inner = inner

    def evaluate(self, q, v, yd, yd_dot, yd_ddot):
        self.inner.evaluate(q, v, yd, yd_dot, yd_ddot)
        self.e[:], self.e_dot[:], self.jacobian[:] = self.inner.e, self.inner.e_dot, self.inner.jacobian
        self.g[:] = yd_ddot


def test_fd_check_catches_a_wrong_drift_term(ur5_3):
    err = MissingDrift(pr.FramePosition(ur5_3, "ee_link"))
    report = pr.check_error_function(err, ur5_3, err.inner.position(q_start(ur5_3)), q_center=q_start(ur5_3))
    assert report.e_dot < FD_TOL and report.jacobian < FD_TOL
    assert report.g > 1e-3 and not report.ok(FD_TOL)


@pytest.mark.parametrize("phi", ["identity", "cholesky"])
def test_task_space_law_matches_general_form(ur5_3, rng, phi):
    """The oracle evaluates ‖Φ⁻¹‖ exactly (√λ_max(M̂)), so the law is built with Cholesky(norm="exact");
    the default certified bound is checked against plain numpy in tests/test_kernel.py."""
    fp = pr.FramePosition(ur5_3, "ee_link")
    law_phi = pr.phi.Cholesky(norm="exact") if phi == "cholesky" else phi
    law = pr.RobustTracking(ur5_3, [-3.0, -4.0, -5.0], 4.0, [0.02, 0.05, 0.1], pr.Uncertainty(0.3, 2.0),
                            phi=law_phi, error=fp)
    for _ in range(50):
        q = q_start(ur5_3) + rng.normal(0, 0.3, 3)
        v = rng.normal(0, 1, 3)
        p = fp.position(q)
        yd, yd_dot, yd_ddot = p + rng.normal(0, 10 ** rng.uniform(-5, -2), 3), rng.normal(0, 0.1, 3), rng.normal(0, 1, 3)
        u = np.array(law.torque(q, v, yd, yd_dot, yd_ddot))
        fp.evaluate(q, v, yd, yd_dot, yd_ddot)
        u_ref, k1, k2, W, psi = general_form(
            ur5_3.model, q, v, fp.e.copy(), fp.e_dot.copy(), fp.jacobian.copy(), fp.g.copy(),
            [-3.0, -4.0, -5.0], [4.0] * 3, [0.02, 0.05, 0.1], 0.3, 2.0, phi,
        )
        assert_close(u, u_ref, rtol=0, atol=1e-9 * np.linalg.norm(u_ref), what="u (task space)")
        assert_close(law.last.k1, k1, rtol=0, atol=1e-9 * np.linalg.norm(k1), what="K1 (resolved acceleration)")
        assert 1 <= law.condition_number < 1e3


def circle_for(robot, fp, q0, radius=0.08):
    p0 = fp.position(q0)
    return pr.Circle(p0 - np.array([radius, 0, 0])[: fp.size], radius, 0.3)


def test_exact_model_task_space_obeys_2_25(ur5_3):
    fp = pr.FramePosition(ur5_3, "ee_link")
    q0 = q_start(ur5_3)
    ref = circle_for(ur5_3, fp, q0)
    unc = pr.Uncertainty.from_scaling(ur5_3, (0.8, 1.25))
    theta = pr.tune_theta(ur5_3, 5000.0, ref, unc, SIGMA, OMEGA, error=fp, q0=q0).theta
    for law in (pr.ComputedTorque(ur5_3, SIGMA, OMEGA, error=fp),
                pr.RobustTracking(ur5_3, SIGMA, OMEGA, theta, unc, error=fp)):
        res = pr.simulate(ur5_3, law, ref, q0=q0, duration=3.0, dt=2e-4, monitor_every=0)
        assert res.stopped is None
        assert res.exact_bound_held, np.max(res.error_norm / res.exact_bound)
        assert res.error_norm[-1] < 1e-3 * np.max(res.error_norm)  # e(0) = 0, ė(0) ≠ 0


@pytest.mark.slow
def test_perturbed_task_space_obeys_2_24(ur5_3):
    fp = pr.FramePosition(ur5_3, "ee_link")
    q0 = q_start(ur5_3)
    ref = circle_for(ur5_3, fp, q0)
    lo, hi = 0.8, 1.3
    unc = pr.Uncertainty.from_scaling(ur5_3, (lo, hi))
    theta = pr.tune_theta(ur5_3, 5000.0, ref, unc, SIGMA, OMEGA, error=fp, q0=q0).theta
    for seed in range(5):
        plant = pr.perturb_inertia(ur5_3, scale=(lo, hi), seed=seed)
        law = pr.RobustTracking(ur5_3, SIGMA, OMEGA, theta, unc, error=fp)
        res = pr.simulate(plant, law, ref, q0=q0, duration=3.0, dt=2e-4, monitor_every=5)
        s = res.summary()
        assert res.assumptions_held and res.resolved and res.bound_held and res.component_bound_held, s
        assert res.verdict == "held"
        ct = pr.simulate(plant, pr.ComputedTorque(ur5_3, SIGMA, OMEGA, error=fp), ref, q0=q0, duration=3.0, dt=2e-4)
        assert res.ultimate_error < ct.ultimate_error


def test_driving_into_a_singularity_raises_instead_of_huge_torques(robots):
    arm = robots["planar_2link"]
    fp = pr.FramePosition(arm, "tool", axes=(0, 2))
    law = pr.RobustTracking(arm, SIGMA, OMEGA, 0.5, pr.Uncertainty(0.1, 1.0), error=fp, cond_limit=200.0)
    q = np.array([0.3, 1e-3])  # elbow almost straight: J nearly rank 1
    with pytest.raises(pr.exceptions.SingularErrorJacobianError, match=r"D1E0 is near-singular at q = \[.*\]: condition number .* exceeds the limit 200") as info:
        law.torque(q, np.zeros(2), fp.position(q), np.zeros(2), np.zeros(2))
    assert info.value.condition_number > 200 and np.array_equal(info.value.q, q)


def test_simulation_stops_cleanly_at_a_singularity(robots):
    arm = robots["planar_2link"]
    fp = pr.FramePosition(arm, "tool", axes=(0, 2))
    q0 = np.array([0.3, 0.9])
    p0 = fp.position(q0)
    # a straight line outwards past the arm's reach (2 m): the elbow must straighten
    goal = p0 / np.linalg.norm(p0) * 2.3
    ref = pr.Quintic(p0, goal, duration=2.0)
    law = pr.ComputedTorque(arm, SIGMA, OMEGA, error=fp, cond_limit=100.0)
    res = pr.simulate(arm, law, ref, q0=q0, duration=3.0, dt=1e-3)
    assert res.stopped is not None and "SingularErrorJacobianError" in res.stopped
    assert isinstance(res.stop_error, pr.exceptions.SingularErrorJacobianError)
    assert res.stop_error.condition_number > 100
    assert 0 < len(res.t) < 3000  # the data up to the stop is kept
    assert np.all(np.isfinite(res.u)) and np.max(np.abs(res.u)) < 1e4


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        (dict(frame="ee_lnk"), pr.exceptions.FrameNotFoundError, r"frame 'ee_lnk' is not in the model; close names: \['ee_link'"),
        (dict(frame="ee_link", axes=(0, 2)), pr.exceptions.InvalidParameterError, r"has 2 components but 'ur5' has 3 joints"),
        (dict(frame="ee_link", axes=(0, 0, 1)), pr.exceptions.InvalidParameterError, r"axes must be distinct world axes"),
    ],
)
def test_bad_frame_position_arguments(ur5_3, kwargs, error, message):
    with pytest.raises(error, match=message):
        pr.FramePosition(ur5_3, **kwargs)


def test_full_ur5_refuses_a_3d_position_error(ur5):
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"has 3 components but 'ur5' has 6 joints.*Condition C.3"):
        pr.FramePosition(ur5, "ee_link")


@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")
@pytest.mark.parametrize("phi", ["identity", "cholesky"])
def test_task_space_bad_inputs_have_messages(ur5_3, phi):
    fp = pr.FramePosition(ur5_3, "ee_link")
    law = pr.RobustTracking(ur5_3, uncertainty=pr.Uncertainty(0.1, 1.0), phi=phi, error=fp)
    q = q_start(ur5_3)
    z = np.zeros(3)
    bad = q.copy()
    bad[1] = np.nan
    with pytest.raises(pr.exceptions.NonFiniteError, match=r"q must be finite, but entries \[1\] are \[nan\]"):
        law.torque(bad, z, fp.position(q), z, z)
    with pytest.raises(pr.exceptions.ShapeError, match=r"q has shape \(2,\), expected \(3,\)"):
        law.torque(q[:2], z, fp.position(q), z, z)
    with pytest.raises(pr.exceptions.NonFiniteError, match=r"yd_ddot must be finite"):
        law.torque(q, z, fp.position(q), z, np.array([0.0, np.inf, 0.0]))


@pytest.mark.parametrize(
    "name, kw, frame",
    [
        ("ur5", dict(locked_joints=UR5_WRIST), "ee_link"),
        ("ur5", {}, "tool0"),
        ("panda", dict(locked_joints=["panda_finger_joint1", "panda_finger_joint2"]), "panda_hand_tcp"),
        ("baxter", {}, "right_gripper"),  # branched tree, prismatic finger joints
        ("planar_2link", {}, "tool"),
    ],
)
def test_compiled_frame_kinematics_match_pinocchio(rng, name, kw, frame):
    """p, J and J̇q̇ from the compiled pass against Pinocchio's frame functions, to rounding (1e-12)."""
    from pinrobust.error_functions import _kinematics as kk

    robot = pr.load_robot(name, **kw)
    model, data = robot.model, robot.create_data()
    fid = model.getFrameId(frame)
    kin, fr = kk.pack(model, fid)
    n = robot.nv
    scratch, p, J, a = np.zeros((n + 3, 24)), np.zeros(3), np.zeros((3, n)), np.zeros(3)
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for _ in range(40):
        q, v = pin.randomConfiguration(model), rng.normal(0, 2, n)
        kk.frame_kinematics(q, v, kin, fr, scratch, p, J, a)
        pin.forwardKinematics(model, data, q, v, np.zeros(n))
        pin.computeJointJacobians(model, data)
        pin.updateFramePlacement(model, data, fid)
        np.testing.assert_allclose(p, data.oMf[fid].translation, atol=1e-12)
        np.testing.assert_allclose(J, pin.getFrameJacobian(model, data, fid, lwa)[:3], atol=1e-12)
        acc = pin.getFrameClassicalAcceleration(model, data, fid, lwa).linear
        np.testing.assert_allclose(a, acc, atol=1e-12 * max(1.0, np.max(np.abs(acc))))


def test_fused_and_pinocchio_frame_paths_give_the_same_torque(ur5_3, rng):
    fast, slow = pr.FramePosition(ur5_3, "ee_link"), pr.FramePosition(ur5_3, "ee_link", compiled=False)
    assert fast.compiled and not slow.compiled
    for phi in ("identity", "cholesky"):
        a = pr.RobustTracking(ur5_3, -4.0, 4.0, 0.1, pr.Uncertainty(0.2, 1.0), phi=phi, error=fast)
        b = pr.RobustTracking(ur5_3, -4.0, 4.0, 0.1, pr.Uncertainty(0.2, 1.0), phi=phi, error=slow)
        for _ in range(20):
            q = q_start(ur5_3) + rng.normal(0, 0.3, 3)
            v, yd = rng.normal(size=3), fast.position(q) + rng.normal(0, 1e-3, 3)
            ua = np.array(a.torque(q, v, yd, np.zeros(3), np.ones(3)))
            np.testing.assert_allclose(ua, b.torque(q, v, yd, np.zeros(3), np.ones(3)), rtol=1e-11, atol=1e-10)
