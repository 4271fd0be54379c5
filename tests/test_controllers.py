"""The specialised law against the general form of spec §4, and input validation."""

from __future__ import annotations

import itertools

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr
from conftest import assert_close, random_state
from oracle import general_form, sampled_thin_layer

#: Both implementations are double-precision evaluations of the same formula with
#: different factorisations (sparse UDUᵀ vs dense inverses); their difference is of
#: order cond(M̂)·ε ≈ 1e4 · 1e-16. 1e-9 relative (of the torque's norm) leaves a
#: margin of 1e3 while still catching any wrong term (a wrong sign, factor or
#: transpose changes the torque at order 1).
RTOL = 1e-9


def exact_norm(phi):
    """The law's Φ for a comparison with the oracle, which takes ‖Φ⁻¹‖ exact (the default is an upper bound)."""
    return pr.phi.Cholesky("exact") if phi == "cholesky" else phi


@pytest.mark.parametrize("phi", ["identity", "cholesky"])
@pytest.mark.parametrize("name", ["ur5", "panda", "talos_arm", "planar_2link"])
def test_fast_law_matches_general_form(robots, rng, name, phi):
    robot = robots[name]
    m = robot.nv
    sigma = -rng.uniform(2, 6, m)
    omega = rng.uniform(2, 6, m)
    theta = rng.uniform(0.02, 0.5, m)
    r0, psi_n = 0.3, 2.5
    law = pr.RobustTracking(robot, sigma, omega, theta, pr.Uncertainty(r0, psi_n), phi=exact_norm(phi))
    saturated = inside = 0
    for k in range(100):
        q, v, yd, yd_dot, yd_ddot = random_state(robot, rng, 10 ** rng.uniform(-6, -1))
        u = np.array(law.torque(q, v, yd, yd_dot, yd_ddot))
        e, e_dot = yd - q, yd_dot - v
        u_ref, k1, k2, W, psi = general_form(
            robot.model, q, v, e, e_dot, -np.eye(m), yd_ddot, sigma, omega, theta, r0, psi_n, phi
        )
        scale = np.linalg.norm(u_ref)
        assert_close(u, u_ref, rtol=0, atol=RTOL * scale, what=f"u ({name}, {phi}, state {k})")
        assert_close(law.last.k1, k1, rtol=0, atol=RTOL * np.linalg.norm(k1), what="K1")
        assert_close(law.last.k2, k2, rtol=0, atol=RTOL * scale, what="K2")
        assert_close(law.last.w, W, rtol=0, atol=RTOL * max(np.linalg.norm(W), 1.0), what="W")
        assert_close(law.last.psi, psi, rtol=RTOL, what="psi")
        assert law.last.w_norm == pytest.approx(np.linalg.norm(W), rel=RTOL)
        saturated += np.linalg.norm(W) > 1
        inside += np.linalg.norm(W) <= 1
    # the states must exercise both branches of η (2.18)
    assert saturated > 5 and inside > 5, (saturated, inside)


def test_state_dependent_psi_is_used(ur5, rng):
    calls = []

    def psi_n(q, v, t):
        calls.append(t)
        return 1.0 + float(np.sum(v**2))

    law = pr.RobustTracking(ur5, -3.0, 5.0, 0.1, pr.Uncertainty(0.2, psi_n), phi="identity")
    q, v, yd, yd_dot, yd_ddot = random_state(ur5, rng, 1e-2)
    u = np.array(law.torque(q, v, yd, yd_dot, yd_ddot, t=0.7))
    u_ref, *_ = general_form(
        ur5.model, q, v, yd - q, yd_dot - v, -np.eye(6), yd_ddot, [-3.0] * 6, [5.0] * 6, [0.1] * 6, 0.2,
        1.0 + np.sum(v**2), "identity",
    )
    assert calls == [0.7]
    assert_close(u, u_ref, rtol=0, atol=RTOL * np.linalg.norm(u_ref), what="u")


def test_computed_torque_is_rnea_at_nominal_acceleration(ur5, rng):
    ct = pr.ComputedTorque(ur5, sigma=[-2, -3, -4, -5, -6, -7], omega=3.0)
    q, v, yd, yd_dot, yd_ddot = random_state(ur5, rng, 1e-1)
    u = np.array(ct.torque(q, v, yd, yd_dot, yd_ddot))
    sigma, omega = np.array([-2, -3, -4, -5, -6, -7.0]), 3.0
    HT = -(sigma**2 + omega**2) * (yd - q) + 2 * sigma * (yd_dot - v)
    data = ur5.create_data()
    M = pin.crba(ur5.model, data, q)
    N = pin.nonLinearEffects(ur5.model, data, q, v)
    assert_close(u, N + M @ (yd_ddot - HT), rtol=1e-12, atol=1e-10, what="computed torque")
    assert np.array_equal(ct.last.k2, np.zeros(6))


def test_robust_law_with_exact_uncertainty_is_computed_torque(ur5, rng):
    law = pr.RobustTracking(ur5, -4.0, 4.0, 0.05, pr.Uncertainty.exact())
    ct = pr.ComputedTorque(ur5, -4.0, 4.0)
    q, v, yd, yd_dot, yd_ddot = random_state(ur5, rng, 1e-2)
    assert_close(law.torque(q, v, yd, yd_dot, yd_ddot), ct.torque(q, v, yd, yd_dot, yd_ddot), rtol=1e-13, atol=1e-12)


def test_crba_returns_full_symmetric_matrix(robots):
    # spec §1: older Pinocchio filled only the upper triangle; the Cholesky path relies on both.
    for robot in robots.values():
        q = pin.randomConfiguration(robot.model)
        M = pin.crba(robot.model, robot.create_data(), q)
        assert np.array_equal(M, M.T)


def test_torque_output_is_owned_by_the_caller(ur5, rng):
    law = pr.RobustTracking(ur5, uncertainty=pr.Uncertainty(0.1, 1.0))
    u1 = law.torque(*random_state(ur5, rng, 1e-2))
    kept = u1.copy()
    u2 = law.torque(*random_state(ur5, rng, 1e-2))
    assert not np.shares_memory(u1, u2)
    np.testing.assert_array_equal(u1, kept)  # a later step does not overwrite it
    assert law.last.u is u2


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(sigma=0.0), "sigma must be < 0"),
        (dict(sigma=[-1, -1, -1, -1, -1, 1]), "sigma must be < 0"),
        (dict(omega=-1.0), "omega must be > 0"),
        (dict(theta=0.0), "theta must be > 0"),
        (dict(theta=[0.1, 0.1]), r"theta has shape \(2,\), expected \(\) or \(6,\)"),
        (dict(sigma=np.nan), "sigma must be finite"),
        (dict(phi="qr"), r"phi must be a pinrobust.phi.Phi or one of \('identity', 'cholesky', 'actuator'\), got 'qr'"),
        (dict(phi_norm="frobenius"), "phi_norm must be one of"),
        (dict(uncertainty=None), "uncertainty is required"),
        (dict(uncertainty=0.3), "uncertainty must be a pinrobust.Uncertainty"),
    ],
)
def test_bad_parameters_are_refused_with_a_message(ur5, kwargs, message):
    args = dict(sigma=-4.0, omega=4.0, theta=0.05, uncertainty=pr.Uncertainty(0.2, 1.0))
    args.update(kwargs)
    with pytest.raises(pr.PinrobustError, match=message):
        pr.RobustTracking(ur5, **args)


def test_unknown_keyword_is_rejected(ur5):
    with pytest.raises(TypeError, match="thetta"):
        pr.RobustTracking(ur5, thetta=0.1, uncertainty=pr.Uncertainty(0.1, 1.0))


def test_controller_needs_a_robot():
    with pytest.raises(pr.exceptions.InvalidParameterError, match="robot must be a pinrobust Robot"):
        pr.ComputedTorque("ur5")


@pytest.mark.parametrize("which", [0, 1, 2, 3, 4])
def test_wrong_shapes_raise_shape_error(ur5, rng, which):
    law = pr.RobustTracking(ur5, uncertainty=pr.Uncertainty(0.1, 1.0))
    state = list(random_state(ur5, rng, 1e-2))
    names = ["q", "v", "yd", "yd_dot", "yd_ddot"]
    state[which] = state[which][:5]
    with pytest.raises(pr.exceptions.ShapeError, match=rf"{names[which]} has shape \(5,\), expected \(6,\)"):
        law.torque(*state)


def test_scalar_reference_is_not_broadcast(ur5, rng):
    law = pr.ComputedTorque(ur5)
    q, v, yd, yd_dot, yd_ddot = random_state(ur5, rng, 1e-2)
    with pytest.raises(pr.exceptions.ShapeError, match=r"yd has shape \(\), expected \(6,\)"):
        law.torque(q, v, np.float64(0.3), yd_dot, yd_ddot)


def test_list_input_is_refused_with_dtype_message(ur5, rng):
    law = pr.ComputedTorque(ur5)
    q, v, yd, yd_dot, yd_ddot = random_state(ur5, rng, 1e-2)
    with pytest.raises(pr.exceptions.InvalidParameterError, match="v must be a float64 numpy array of shape"):
        law.torque(q, list(v), yd, yd_dot, yd_ddot)


@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")  # inf − inf inside the step, before it raises
@pytest.mark.parametrize("which", [0, 1, 2, 3, 4])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
@pytest.mark.parametrize("phi", ["identity", "cholesky"])
def test_non_finite_inputs_raise(ur5, rng, which, bad, phi):
    law = pr.RobustTracking(ur5, uncertainty=pr.Uncertainty(0.1, 1.0), phi=phi)
    state = [x.copy() for x in random_state(ur5, rng, 1e-2)]
    names = ["q", "v", "yd", "yd_dot", "yd_ddot"]
    state[which][2] = bad
    with pytest.raises(pr.exceptions.NonFiniteError, match=rf"{names[which]} must be finite, but entries \[2\] are \[{bad}\]"):
        law.torque(*state)


def test_boundary_layer_gain_matches_spec_formulas(ur5, rng):
    theta = np.array([0.1, 0.1, 0.2, 0.3, 0.3, 0.5])
    omega = 4.0
    for phi in ("identity", "cholesky"):
        law = pr.RobustTracking(ur5, -4.0, omega, theta, pr.Uncertainty(0.2, 3.0), phi=phi)
        q, v, yd, yd_dot, yd_ddot = random_state(ur5, rng, 1e-3)
        law.torque(q, v, yd, yd_dot, yd_ddot)
        c = (law.last.psi / law.gamma) ** 2
        if phi == "identity":  # λ_max(G) = (ψ/γ)² max 1/(θ²ω²)
            expected = c * np.max(1 / (theta**2 * omega**2))
            assert law.boundary_layer_gain() == pytest.approx(expected, rel=1e-12)
        else:  # λ_max(G) ≤ (ψ/γ)² λ_max(M̂⁻¹) max 1/(θ²ω²), and = eig of G itself
            Mi = np.linalg.inv(pin.crba(ur5.model, ur5.create_data(), q))
            G = c * Mi @ np.diag(1 / (theta**2 * omega**2))
            lam = np.max(np.linalg.eigvals(G).real)
            assert law.boundary_layer_gain() == pytest.approx(lam, rel=1e-9)
            assert lam <= c * np.linalg.eigvalsh(Mi)[-1] * np.max(1 / (theta**2 * omega**2))


@pytest.mark.parametrize("phi", ["identity", "cholesky"])
def test_continuous_joint_robot_matches_general_form(rng, phi):
    """kinova has continuous joints (nq = 9, nv = 6): e = yd ⊖ q on the manifold, same law."""
    kinova = pr.load_robot("kinova")
    law = pr.RobustTracking(kinova, -3.0, 4.0, 0.2, pr.Uncertainty(0.25, 1.5), phi=exact_norm(phi))
    for _ in range(20):
        q = pin.randomConfiguration(kinova.model)
        v = rng.normal(size=6)
        x = kinova.coordinates_from_q(q)
        e = rng.normal(0, 0.05, 6)
        yd, yd_dot, yd_ddot = x + e, v + rng.normal(0, 0.05, 6), rng.normal(size=6)
        u = np.array(law.torque(q, v, yd, yd_dot, yd_ddot))
        e_manifold = pin.difference(kinova.model, q, kinova.q_from_coordinates(yd))
        u_ref, *_ = general_form(
            kinova.model, q, v, e_manifold, yd_dot - v, -np.eye(6), yd_ddot, [-3.0] * 6, [4.0] * 6, [0.2] * 6,
            0.25, 1.5, phi,
        )
        assert_close(u, u_ref, rtol=0, atol=RTOL * np.linalg.norm(u_ref), what="u (kinova)")
        np.testing.assert_array_equal(law.last.q, q)


def test_float32_input_is_refused_not_recompiled(ur5, rng):
    law = pr.RobustTracking(ur5, uncertainty=pr.Uncertainty(0.1, 1.0))
    q, v, yd, yd_dot, yd_ddot = random_state(ur5, rng, 1e-2)
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"q must be a float64 numpy array of shape \(6,\), got ndarray of dtype float32"):
        law.torque(q.astype(np.float32), v, yd, yd_dot, yd_ddot)
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"yd must be a contiguous array"):
        law.torque(q, v, np.repeat(yd, 2)[::2], yd_dot, yd_ddot)


def test_read_only_inputs_are_accepted(ur5):
    law = pr.RobustTracking(ur5, uncertainty=pr.Uncertainty(0.1, 1.0), phi="identity")
    q0 = ur5.q0  # read-only
    assert not q0.flags.writeable
    u_ro = np.array(law.torque(q0, np.zeros(6), q0, np.zeros(6), np.zeros(6)))
    u_rw = law.torque(np.array(q0), np.zeros(6), np.array(q0), np.zeros(6), np.zeros(6))
    np.testing.assert_array_equal(u_ro, u_rw)


@pytest.mark.parametrize("phi", ["identity", "cholesky"])
def test_branched_robot_block_diagonal_mass_matrix(rng, phi):
    """Baxter (19 joints, three subtrees of the base): M̂ is factored per block; same torque."""
    baxter = pr.load_robot("baxter")
    assert baxter.mass_matrix_blocks() == [1, 10, 19]
    m = baxter.nv
    law = pr.RobustTracking(baxter, -4.0, 4.0, 0.1, pr.Uncertainty(0.3, 2.0), phi=exact_norm(phi))
    for _ in range(30):
        q, v, yd, yd_dot, yd_ddot = random_state(baxter, rng, 10 ** rng.uniform(-5, -1))
        u = np.array(law.torque(q, v, yd, yd_dot, yd_ddot))
        u_ref, *_ = general_form(
            baxter.model, q, v, yd - q, yd_dot - v, -np.eye(m), yd_ddot, [-4.0] * m, [4.0] * m, [0.1] * m,
            0.3, 2.0, phi,
        )
        assert_close(u, u_ref, rtol=0, atol=RTOL * np.linalg.norm(u_ref), what="u (baxter)")


@pytest.mark.parametrize("phi", ["identity", "cholesky"])
def test_no_heap_growth_over_many_steps(ur5, rng, phi):
    """tracemalloc: the traced heap after 50 000 more steps is what it was (no per-step growth)."""
    import gc
    import tracemalloc

    law = pr.RobustTracking(ur5, uncertainty=pr.Uncertainty(0.2, 1.0), phi=phi)
    states = [random_state(ur5, rng, 1e-2) for _ in range(16)]
    for i in range(2000):
        law.torque(*states[i % 16])
    gc.collect()
    tracemalloc.start()
    for i in range(5000):
        law.torque(*states[i % 16])
    first, _ = tracemalloc.get_traced_memory()
    for i in range(50_000):
        law.torque(*states[i % 16])
    second, _ = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    # 8 bytes per step would be 400 kB; allow 4 kB of tracemalloc's own bookkeeping
    assert second - first < 4096, (first, second)


def test_actuator_shaped_phi_matches_general_form(robots, rng):
    robot = robots["ur5"]
    Q = np.array([40.0, 40.0, 30.0, 8.0, 8.0, 8.0])
    law = pr.RobustTracking(robot, -4.0, 4.0, 0.1, pr.Uncertainty(0.2, 2.0), phi="actuator", q_weights=Q)
    for _ in range(60):
        q, v, yd, yd_dot, yd_ddot = random_state(robot, rng, 10 ** rng.uniform(-6, -1))
        u = np.array(law.torque(q, v, yd, yd_dot, yd_ddot))
        u_ref, k1, k2, W, psi = general_form(robot.model, q, v, yd - q, yd_dot - v, -np.eye(6), yd_ddot,
                                             [-4.0] * 6, [4.0] * 6, [0.1] * 6, 0.2, 2.0, "actuator", Q)
        assert_close(u, u_ref, rtol=0, atol=RTOL * np.linalg.norm(u_ref), what="u (actuator Φ)")
        assert law.last.psi == pytest.approx(psi, rel=1e-9)
        assert_close(law.last.w, W, rtol=0, atol=RTOL * max(1, np.linalg.norm(W)), what="W")
        # Remark 3.4: |K2_i| ≤ γ⁻¹ψ Q_i
        assert np.all(np.abs(law.last.k2) <= law.last.psi / law.gamma * Q * (1 + 1e-9))


def test_actuator_phi_needs_weights():
    ur5 = pr.load_robot("ur5")
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"phi='actuator' .* needs q_weights"):
        pr.RobustTracking(ur5, uncertainty=pr.Uncertainty(0.1, 1.0), phi="actuator")
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"q_weights must be > 0"):
        pr.RobustTracking(ur5, uncertainty=pr.Uncertainty(0.1, 1.0), phi="actuator", q_weights=[1, 1, 1, 1, 1, 0])
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"q_weights is only used with phi='actuator'"):
        pr.RobustTracking(ur5, uncertainty=pr.Uncertainty(0.1, 1.0), q_weights=1.0)


@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")
def test_state_dependent_psi_with_bad_inputs_names_the_input(ur5, rng):
    law = pr.RobustTracking(ur5, uncertainty=pr.Uncertainty.from_scaling(ur5, (0.8, 1.2)))
    q, v, yd, yd_dot, yd_ddot = random_state(ur5, rng, 1e-2)
    bad = q.copy()
    bad[3] = np.nan
    with pytest.raises(pr.exceptions.NonFiniteError, match=r"q must be finite, but entries \[3\] are \[nan\]"):
        law.torque(bad, v, yd, yd_dot, yd_ddot)
    with pytest.raises(pr.exceptions.ShapeError, match=r"v has shape \(4,\), expected \(6,\)"):
        law.torque(q, v[:4], yd, yd_dot, yd_ddot)
    u = law.torque(q, v, yd, yd_dot, yd_ddot, t=0.2)
    assert np.all(np.isfinite(u)) and law.last.psi > 0


def _z():
    return np.zeros(6)


@pytest.mark.parametrize("cls", [pr.ComputedTorque, pr.SlidingMode, pr.HighGain])
@pytest.mark.parametrize(
    "arg, value, message",
    [
        (1, 1e160, r"v has an entry of magnitude 1e\+160, beyond 1e\+50.*expected a state in SI units"),
        (0, 1e308, r"q has an entry of magnitude 1e\+308, beyond 1e\+50"),
        (4, -1e60, r"yd_ddot has an entry of magnitude 1e\+60"),
        (2, np.nan, r"yd must be finite, but entries \[0, 1, 2, 3, 4, 5\] are \[nan"),
    ],
)
def test_huge_or_non_finite_inputs_are_refused_by_every_controller(ur5, cls, arg, value, message):
    args = [np.array(ur5.q0), _z(), np.array(ur5.q0), _z(), _z()]
    args[arg] = np.full(6, value)
    with pytest.raises(pr.PinrobustError, match=message):
        cls(ur5).torque(*args)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(sigma=-1e200), r"sigma must be ≥ -1e\+06 \[1/s\] \(poles that fast are beyond any actuator\)"),
        (dict(omega=1e200), r"omega must be in \[1e-06, 1e\+06\] \[rad/s\]"),
        (dict(omega=1e-300), r"omega must be in \[1e-06, 1e\+06\] \[rad/s\]"),
        (dict(sigma="fast"), r"sigma must be numbers, got str 'fast'"),
        (dict(theta=1e-300), r"theta must be in \[1e-09, 1e\+09\] \(units of e; the boundary-layer gain"),
        (dict(phi="actuator", q_weights=1e-200), r"q_weights must be in \[1e-9, 1e12\] \[N·m\] \(the law divides by Q²\)"),
    ],
)
def test_out_of_range_design_parameters(ur5, kwargs, message):
    unc = pr.Uncertainty(0.1, 1.0)
    kw = dict(sigma=-4.0, omega=4.0, theta=0.5, phi="identity") | kwargs
    with pytest.raises(pr.exceptions.InvalidParameterError, match=message):
        pr.RobustTracking(ur5, kw.pop("sigma"), kw.pop("omega"), kw.pop("theta"), unc, **kw)


def test_time_and_psi_callable_outputs_are_checked(ur5):
    ct = pr.ComputedTorque(ur5)
    q = np.array(ur5.q0)
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"t must be a number \(the time of the step, \[s\]\), got str 'x'"):
        ct.torque(q, _z(), q.copy(), _z(), _z(), t="x")
    for bad, shown in ((lambda q, v, t: np.ones(3), "ndarray"), (lambda q, v, t: None, "NoneType"),
                       (lambda q, v, t: "1.0", "str")):
        law = pr.RobustTracking(ur5, -4, 4, 0.5, pr.Uncertainty(0.1, bad), phi="identity")
        with pytest.raises(pr.exceptions.InvalidParameterError, match=rf"psi_n_bar\(q, v, t\) returned {shown} .*expected one float"):
            law.torque(q, _z(), q.copy(), _z(), _z())


def _robot(name):
    """A robot by name; ``chain<n>``: a generated serial chain (one n-joint block: the vectorised kernel path)."""
    return pr.robot.serial_chain(int(name[5:])) if name.startswith("chain") else pr.load_robot(name)


@pytest.mark.parametrize("n", [12, 16, 33])
def test_long_chain_matches_general_form(rng, n):
    """A block of ≥ VEC_BLOCK joints takes the vectorised factor and solve: the same torque as the oracle."""
    robot = _robot(f"chain{n}")
    law = pr.RobustTracking(robot, -4.0, 4.0, 0.1, pr.Uncertainty(0.3, 2.0), phi=pr.phi.Cholesky("exact"))
    sampled = pr.SampledRobustTracking(robot, 1e-3, -4.0, 4.0, pr.Uncertainty(0.3, 2.0), phi=pr.phi.Cholesky("exact"))
    for _ in range(10):
        q, v, yd, yd_dot, yd_ddot = random_state(robot, rng, 10 ** rng.uniform(-5, -1))
        u = np.array(law.torque(q, v, yd, yd_dot, yd_ddot))
        u_ref, *_ = general_form(robot.model, q, v, yd - q, yd_dot - v, -np.eye(n), yd_ddot, [-4.0] * n, [4.0] * n,
                                 [0.1] * n, 0.3, 2.0, "cholesky")
        # rounding: M̂ of a long chain is worse conditioned (κ ~ 1e6 at 33 joints): 1e-8 relative
        assert_close(u, u_ref, rtol=0, atol=1e-8 * np.linalg.norm(u_ref), what=f"u (chain{n})")
        u_s = np.array(sampled.torque(q, v, yd, yd_dot, yd_ddot))
        u_sref, *_ = sampled_thin_layer(robot.model, q, v, yd - q, yd_dot - v, -np.eye(n), yd_ddot, [-4.0] * n,
                                        [4.0] * n, 0.3, 2.0, "cholesky", 1e-3)
        assert_close(u_s, u_sref, rtol=0, atol=1e-8 * np.linalg.norm(u_sref), what=f"sampled u (chain{n})")


def _cw_bound(M, iters=3):
    """Collatz–Wielandt bound on λ_max(M̂) per diagonal block, in plain numpy (w from power iterations on |M̂|)."""
    A = np.abs(M)
    w = np.ones(len(M))
    best = np.inf
    for _ in range(iters + 1):
        y = A @ w
        best = min(best, np.max(y / w))
        w = y / np.max(y)
    return best


@pytest.mark.parametrize("name", ["ur5", "panda", "planar_2link", "baxter", "chain16"])
def test_default_norm_is_the_certified_bound(robots, rng, name):
    """Φ = Cholesky's default ‖Φ⁻¹‖: √ of the Collatz–Wielandt bound, ≥ exact; the torque is the fast form's at that ψ."""
    robot = robots[name] if name in robots else _robot(name)
    r0, psi_n = 0.3, 2.5
    law = pr.RobustTracking(robot, -4.0, 4.0, 0.1, pr.Uncertainty(r0, psi_n))
    exact = pr.RobustTracking(robot, -4.0, 4.0, 0.1, pr.Uncertainty(r0, psi_n), phi=pr.phi.Cholesky("exact"))
    assert law.phi_norm == "bound" and law.phi == exact.phi
    data = robot.create_data()
    ends = [0] + robot.mass_matrix_blocks()
    gamma = (1 - 2 * r0) / (1 - r0)
    for k in range(30):
        q, v, yd, yd_dot, yd_ddot = random_state(robot, rng, 10 ** rng.uniform(-5, -1))
        u = np.array(law.torque(q, v, yd, yd_dot, yd_ddot))
        exact.torque(q, v, yd, yd_dot, yd_ddot)
        M = pin.crba(robot.model, data, q).copy()
        M = np.triu(M) + np.triu(M, 1).T
        lam = max(_cw_bound(M[a:b, a:b]) for a, b in itertools.pairwise(ends))
        U = yd_ddot - (-32.0 * (yd - q) - 8.0 * (yd_dot - v))  # U = ÿd − HT, σ = −4, ω = 4
        psi = r0 / (1 - r0) * np.sqrt(lam) * np.linalg.norm(U) + psi_n / (1 - r0)
        # rounding: the same sums in another order, κ(M̂) ≲ 1e5: 1e-9 relative
        assert law.last.psi == pytest.approx(psi, rel=1e-9)
        assert law.last.psi >= exact.last.psi * (1 - 1e-12)  # an upper bound only makes ψ larger
        x = -((yd_dot - v) + 4.0 * (yd - q)) / (0.1**2 * 16.0)  # x = D1E0ᵀL
        c = psi / gamma
        w_norm = c * np.sqrt(x @ np.linalg.solve(M, x))
        u_ref = pin.rnea(robot.model, data, q, v, U) - c * c * x / max(1.0, w_norm)  # K1 + K2, K2 = −(γ⁻¹ψ)²x/max(1,|W|)
        assert_close(u, u_ref, rtol=0, atol=RTOL * np.linalg.norm(u_ref), what=f"u ({name}, state {k})")


@pytest.mark.parametrize("law_class", ["continuous", "sampled"])
@pytest.mark.parametrize("norm", ["bound", "exact", "gershgorin"])
def test_massless_link_singular_mass_matrix_raises_with_q(ur5, law_class, norm):
    """A massless last link makes M̂ singular: every norm's step refuses it with MassMatrixError, naming q."""
    broken = ur5.copy()
    broken.model.inertias[broken.model.njoints - 1] = pin.Inertia.Zero()
    unc = pr.Uncertainty(0.2, 1.0)
    phi = pr.phi.Cholesky(norm)
    law = (pr.RobustTracking(broken, -4, 4, 0.5, unc, phi=phi) if law_class == "continuous"
           else pr.SampledRobustTracking(broken, 1e-3, -4, 4, unc, phi=phi))
    q, z = np.array(ur5.q0), np.zeros(6)
    with pytest.raises(pr.exceptions.MassMatrixError, match=r"not positive definite at q = \[") as info:
        law.torque(q, z, q + 0.01, z, z)
    np.testing.assert_array_equal(info.value.q, q)


@pytest.mark.parametrize("name", ["ur5", "panda", "baxter"])
def test_proven_bound_fast_path_matches_the_checked_path(name):
    """With the library's proven ψ̄_N on the law's own model, the step calls the compiled sweep directly and
    takes M̂(q) from it instead of running CRBA again. Against the same bound called through a plain Python
    callable (the validated path, CRBA for M̂): the same ψ and torque to 1e-12 relative (the sweep's M̂ and
    CRBA's agree to ~1e-15). And the fast path is really taken (otherwise this would compare a path with itself)."""
    kwargs = {"locked_joints": ["panda_finger_joint1", "panda_finger_joint2"]} if name == "panda" else {}
    robot = pr.load_robot(name, **kwargs)
    unc = pr.Uncertainty.from_scaling(robot, (0.8, 1.4))
    slow_unc = pr.Uncertainty(unc.r0, lambda q, v, t: unc.psi_n_bar(q, v, t), proven=True)
    fast = pr.RobustTracking(robot, -4.0, 4.0, 0.05, unc)
    slow = pr.RobustTracking(robot, -4.0, 4.0, 0.05, slow_unc)
    assert fast._psi_mass_matrix is not None and slow._psi_mass_matrix is None
    rng = np.random.default_rng(7)
    for _ in range(20):
        q = robot.q0 + rng.normal(0, 0.4, robot.nv)
        v, yd = rng.normal(0, 1, robot.nv), robot.q0 + rng.normal(0, 0.4, robot.nv)
        yd_dot, yd_ddot = rng.normal(0, 1, robot.nv), rng.normal(0, 2, robot.nv)
        u_fast = fast.torque(q, v, yd, yd_dot, yd_ddot).copy()
        u_slow = slow.torque(q, v, yd, yd_dot, yd_ddot)
        assert fast.last.psi == pytest.approx(slow.last.psi, rel=1e-12)
        np.testing.assert_allclose(u_fast, u_slow, rtol=1e-12, atol=1e-12 * np.abs(u_slow).max())
