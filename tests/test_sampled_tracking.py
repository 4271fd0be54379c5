"""The sampled-data law (pinrobust.controllers.sampled_tracking): thin-layer torque against the oracle,
the Ha–Gilbert ball, the loop it is designed for, and the numbers of spec §9.1's prototype."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr
from conftest import random_state
from oracle import sampled_thin_layer

H = 1e-3


def exact_norm(phi):
    """The law's Φ for a comparison with the oracle, which takes ‖Φ⁻¹‖ exact (the default is an upper bound)."""
    return pr.phi.Cholesky("exact") if phi == "cholesky" else phi


@pytest.mark.parametrize("phi", ["identity", "cholesky", "actuator"])
@pytest.mark.parametrize("scale_e, clipped_expected, theta", [(1e-6, False, 0.0), (1e-3, None, 0.0), (1e-1, True, 0.0),
                                                              (1e-5, False, 9e-3), (1e-2, None, 9e-3)])
def test_joint_space_torque_matches_the_explicit_form(ur5, rng, phi, scale_e, clipped_expected, theta):
    """Inside the ball, near its edge (either side), clipped: the same torque as the explicit form; thin layer and a
    boundary layer θ = 9 ms (the correction divided by h + θ = 10 ms; near the edge at a 10× larger error)."""
    # rounding: both sides are a few dense solves with M̂ (κ ≲ 1e4 on the UR5): 1e-9 relative is
    # ~1e4 × the rounding of either side, far below any difference of formula
    m = ur5.nv
    Q = np.linspace(5.0, 30.0, m) if phi == "actuator" else None
    law = pr.SampledRobustTracking(ur5, H, -4.0, 4.0, pr.Uncertainty(0.2, 2.0), phi=exact_norm(phi), q_weights=Q,
                                   theta=theta or None)
    assert law.layer == theta
    clipped = []
    for _ in range(20):
        q, v, yd, yd_dot, yd_ddot = random_state(ur5, rng, scale_e)
        u = np.array(law.torque(q, v, yd, yd_dot, yd_ddot))
        u_ref, K1, K2, psi = sampled_thin_layer(ur5.model, q, v, yd - q, yd_dot - v, -np.eye(m), yd_ddot,
                                                [-4.0] * m, [4.0] * m, 0.2, 2.0, phi, H, Q, theta)
        np.testing.assert_allclose(u, u_ref, rtol=1e-9, atol=1e-9 * np.abs(u_ref).max())
        np.testing.assert_allclose(law.last.k1, K1, rtol=1e-9, atol=1e-9 * np.abs(K1).max())
        assert law.last.psi == pytest.approx(psi, rel=1e-9)
        clipped.append(law.last.saturated)
    if clipped_expected is not None:  # the extreme cases are what they say
        assert clipped == [clipped_expected] * len(clipped)


@pytest.mark.parametrize("phi", ["identity", "cholesky", "actuator"])
def test_frame_position_torque_matches_the_explicit_form(rng, phi):
    """General D1E0 (a task-space point): v = −D1E0⁻¹s, the same ball, every Φ (the Φ branch uses the
    LU rows as scratch before the sampled term solves with D1E0: a regression test for that)."""
    ur5_3 = pr.load_robot("ur5", locked_joints=["wrist_1_joint", "wrist_2_joint", "wrist_3_joint"])
    err = pr.FramePosition(ur5_3, "tool0")
    Q = np.array([20.0, 15.0, 8.0]) if phi == "actuator" else None
    law = pr.SampledRobustTracking(ur5_3, H, -4.0, 4.0, pr.Uncertainty(0.2, 1.0), phi=exact_norm(phi), error=err,
                                   q_weights=Q)
    data = ur5_3.create_data()
    compared = 0
    for _ in range(20):
        q = pin.randomConfiguration(ur5_3.model)
        v = rng.normal(size=3)
        pin.forwardKinematics(ur5_3.model, data, q)
        pin.updateFramePlacements(ur5_3.model, data)
        yd = data.oMf[ur5_3.model.getFrameId("tool0")].translation + rng.normal(0, 1e-3, 3)
        yd_dot, yd_ddot = rng.normal(0, 0.1, 3), rng.normal(0, 0.5, 3)
        try:
            u = np.array(law.torque(q, v, yd, yd_dot, yd_ddot))
        except pr.exceptions.SingularErrorJacobianError:
            continue
        err.evaluate(q, v, yd, yd_dot, yd_ddot)
        u_ref, *_ = sampled_thin_layer(ur5_3.model, q, v, err.e, err.e_dot, err.jacobian, err.g, [-4.0] * 3,
                                       [4.0] * 3, 0.2, 1.0, phi, H, Q)
        # rounding: D1E0 may be ill-conditioned (κ ≤ 1e3, the step's limit): 1e-8 relative
        np.testing.assert_allclose(u, u_ref, rtol=1e-8, atol=1e-8 * np.abs(u_ref).max())
        compared += 1
    assert compared >= 15  # most random configurations are regular


@pytest.mark.parametrize("phi", ["identity", "cholesky", "actuator"])
def test_robust_term_never_leaves_the_ha_gilbert_ball(ur5, rng, phi):
    """|Φ⁻¹M̂⁻¹K2| ≤ γ⁻¹ψ at every state, the bound (3.27) puts on the continuous law's K2."""
    Q = np.full(ur5.nv, 12.0) if phi == "actuator" else None
    unc = pr.Uncertainty(0.3, 1.5)
    law = pr.SampledRobustTracking(ur5, H, -10.0, 10.0, unc, phi=phi, q_weights=Q)
    data = ur5.create_data()
    for _ in range(200):
        q, v, yd, yd_dot, yd_ddot = random_state(ur5, rng, 10 ** rng.uniform(-6, 0))
        law.torque(q, v, yd, yd_dot, yd_ddot)
        M = pin.crba(ur5.model, data, q).copy()
        M = np.triu(M) + np.triu(M, 1).T
        Phi = law.phi.matrix(M)
        size = np.linalg.norm(np.linalg.solve(Phi, np.linalg.solve(M, law.last.k2)))
        assert size <= law.last.psi / law.gamma * (1 + 1e-9)  # rounding of the solves only


def test_the_loop_it_is_designed_for(ur5):
    law = pr.SampledRobustTracking(ur5, H, uncertainty=pr.Uncertainty(0.2, 1.0))
    ref = pr.Sinusoid(ur5.q0, 0.1, 0.5)
    with pytest.raises(pr.exceptions.InvalidParameterError,
                       match=r"designed for a zero-order-hold loop of period 0.001 s; expected mode='zoh', "
                             r"control_rate=1000, got mode='continuous'"):
        pr.simulate(ur5, law, ref, duration=0.01, dt=1e-4)
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"got mode='zoh', control period 0.0005 s"):
        pr.simulate(ur5, law, ref, duration=0.01, dt=1e-4, mode="zoh", control_rate=2000.0)


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        (dict(period=0.0), pr.exceptions.InvalidParameterError, r"period must be > 0 \(the control period h, \[s\]\)"),
        (dict(period=-1e-3), pr.exceptions.InvalidParameterError, r"period must be > 0"),
        (dict(period=float("nan")), pr.exceptions.InvalidParameterError, r"period must be a finite number"),
        (dict(period="1ms"), pr.exceptions.InvalidParameterError, r"period must be a number"),
        (dict(period=2.0), pr.exceptions.InvalidParameterError, r"period must be ≤ 1"),
        (dict(theta=-1e-3), pr.exceptions.InvalidParameterError,
         r"theta must be ≥ 0 \(the sampled law's boundary-layer time constant θ \[s\] \(0 or None: the thin layer\)\), "
         r"got -0.001"),
        (dict(theta=float("inf")), pr.exceptions.InvalidParameterError, r"theta must be a finite number"),
        (dict(theta=[1e-3, 2e-3]), pr.exceptions.InvalidParameterError, r"theta must be a number"),
        (dict(uncertainty=None), pr.exceptions.InvalidParameterError, r"uncertainty is required"),
    ],
)
def test_bad_arguments_are_refused_with_a_message(ur5, kwargs, error, message):
    args = dict(period=H, uncertainty=pr.Uncertainty(0.2, 1.0)) | kwargs
    with pytest.raises(error, match=message):
        pr.SampledRobustTracking(ur5, **args)


def test_prototype_numbers_of_spec_9_1_and_no_certificate_yet(ur5):
    """UR5 demo plant (× [0.8, 1.4], seed 0), proven bounds, 1 kHz ZOH, plant RK4 at 0.1 ms, start on
    the reference: spec §9.1 measured 8.1e-4 rad (−4 ± 4j) and 1.6e-4 rad (−20 ± 20j), no chatter."""
    plant = pr.perturb_inertia(ur5, scale=(0.8, 1.4), seed=0)
    unc = pr.Uncertainty.from_scaling(ur5, (0.8, 1.4))
    ref = pr.Sinusoid(center=np.array(ur5.q0), amplitude=0.3, frequency=0.3)
    yd0, yd_dot0, _ = ref(0.0)
    for pole, expected in ((4.0, 8.1e-4), (20.0, 1.6e-4)):
        law = pr.SampledRobustTracking(ur5, H, -pole, pole, unc)
        res = pr.simulate(plant, law, ref, q0=yd0, v0=yd_dot0, duration=3.0, dt=1e-4, mode="zoh",
                          control_rate=1 / H)
        assert res.ultimate_error == pytest.approx(expected, rel=0.05)  # the table's two digits
        assert np.abs(res.u).max() < 60.0  # peak |u| 59 N·m in the table
        assert res.assumptions_held  # the monitor runs for it: the declared bounds are true
        # no discrete-time theorem yet: no bound, and no claim
        assert res.guarantee is None and np.all(np.isnan(res.bound)) and res.verdict == "n/a"
