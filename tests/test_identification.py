"""Identification: the regressor, least squares, physical consistency, the confidence set and the bounds
proven over it, checked inequality by inequality (docs/identification.md).

Oracles are independent of the code under test: torques from ``pinocchio.rnea`` on a model carrying the
parameters (not the regressor), mass matrices from ``pinocchio.crba`` of such a model, spectral norms
from ``numpy.linalg.eigvalsh``.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
import scipy.stats as st

import pinrobust as pr
from pinrobust.exceptions import IdentificationError, LogJointError, NotIdentifiableError
from pinrobust.identification import (
    BaseParameters,
    FourierExcitation,
    JointLog,
    SensorNoise,
    design_excitation,
    identify,
    simulate_log,
)
from pinrobust.identification.confidence_set import EllipsoidPsiBound, spatial_matrix
from pinrobust.identification.consistency import log_cholesky, pseudo_inertia
from pinrobust.identification.estimation import estimate
from pinrobust.uncertainty.true_plant import friction_torque


def excitation(robot, seed=0, amplitude=0.6, harmonics=5, f=0.1):
    rng = np.random.default_rng(seed)
    n = robot.nv
    scale = amplitude / np.arange(1, harmonics + 1)
    return FourierExcitation(rng.normal(0, 1, (n, harmonics)) * scale, rng.normal(0, 1, (n, harmonics)) * scale,
                             f, robot.q0 if robot.euclidean else np.zeros(n))


@pytest.fixture(scope="module")
def ur5():
    return pr.load_robot("ur5")


@pytest.fixture(scope="module")
def ur5_base(ur5):
    return BaseParameters.for_robot(ur5)


@pytest.fixture(scope="module")
def ur5_plant(ur5):
    uset = pr.UncertaintySet(ur5, mass=(0.8, 1.2), inertia=(0.8, 1.2), com_offset=0.01, viscous=(0.5, 2.0),
                             coulomb=(0.5, 3.0))
    return uset.sample(3)


@pytest.fixture(scope="module")
def ur5_ident(ur5, ur5_base, ur5_plant):
    design = design_excitation(ur5, duration=40.0, maxiter=20, restarts=1)  # a short design (cond ≈ 6.7)
    log = simulate_log(ur5_plant, design.trajectory, duration=design.duration, seed=1)
    return identify(ur5, log, base=ur5_base)


# -- the regressor ---------------------------------------------------------------------------------
def test_regressor_times_parameters_is_inverse_dynamics_plus_friction(ur5, ur5_base, ur5_plant):
    """``Y(q, q̇, q̈) π = RNEA_plant + F_v q̇ + F_c tanh(q̇/v_s)`` (oracle: Pinocchio's RNEA on the plant's
    own model, not the regressor); and ``Y_b K = Y``. Tolerance 1e-9 relative: both are double-precision
    sums of the same physics."""
    layout = ur5_base.layout
    pi = layout.of(ur5_plant)
    rng = np.random.default_rng(0)
    data = ur5_plant.robot.create_data()
    for _ in range(10):
        q, v, a = rng.uniform(-3, 3, 6), rng.uniform(-2, 2, 6), rng.uniform(-5, 5, 6)
        want = pin.rnea(ur5_plant.model, data, q, v, a) + friction_torque(ur5_plant.viscous, ur5_plant.coulomb, v)
        Y = layout.regressor(q, v, a)
        assert np.allclose(Y @ pi, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())
        assert np.allclose(ur5_base.regressor(q, v, a) @ (ur5_base.K @ pi), want, rtol=1e-9,
                           atol=1e-9 * np.abs(want).max())


def test_base_parameters_of_the_ur5(ur5_base):
    # 6 revolute joints, first axis vertical: 36 rigid-body base parameters (Khalil & Dombre's count for a
    # UR-type arm) plus 12 friction coefficients. The first link's mass never moves a joint.
    assert ur5_base.rank == 48
    assert "shoulder_pan_joint.m" in ur5_base.unidentifiable
    assert len(ur5_base.names) == 48


# -- least squares -----------------------------------------------------------------------------------
def test_noise_free_log_recovers_the_base_parameters(ur5, ur5_base, ur5_plant):
    """Exact q, q̇ and logged q̈, exact effort: β̂ = Kπ_true to 1e-6 of each parameter's scale (the only error
    is the filter's attenuation of a 0.5 Hz signal by a 10 Hz Butterworth, ~1e-10)."""
    log = simulate_log(ur5_plant, excitation(ur5), duration=20.0, noise=SensorNoise.none(), log_acceleration=True)
    est = estimate(ur5, log, base=ur5_base)
    truth = ur5_base.values(ur5_plant)
    assert np.allclose(est.beta, truth, rtol=1e-6, atol=1e-6 * np.abs(truth).max())


def test_noisy_log_truth_inside_the_ellipsoid(ur5_ident, ur5_plant, ur5_base):
    """With the default sensor noise, (β̂ − β)ᵀΣ⁻¹(β̂ − β) is a χ²₄₈ draw: below its 0.999 quantile (a test
    that fails once in a thousand runs if the covariance is right, always if it is 3× too small)."""
    d2 = ur5_ident.parameter_set.mahalanobis2(ur5_base.values(ur5_plant))
    assert d2 < st.chi2.ppf(0.999, ur5_base.rank)
    assert ur5_ident.covers(ur5_plant)


def test_friction_is_identified(ur5_ident, ur5_plant):
    ranges = ur5_ident.parameter_set.friction_ranges()
    for j, name in enumerate(ur5_ident.robot.joint_names):
        lo, hi = ranges[name]["coulomb"]
        assert lo - 1e-9 <= ur5_plant.coulomb[j] <= hi + 1e-9
        assert abs(ur5_ident.coulomb[j] - ur5_plant.coulomb[j]) < 0.05 * ur5_plant.coulomb[j]


# -- bad input --------------------------------------------------------------------------------------
def test_flipped_effort_sign_is_refused(ur5, ur5_base, ur5_plant):
    log = simulate_log(ur5_plant, excitation(ur5), duration=5.0, seed=2)
    tau = log.tau.copy()
    tau[:, 1] *= -1
    bad = JointLog(t=log.t, q=log.q, v=log.v, tau=tau, joint_names=log.joint_names)
    with pytest.raises(IdentificationError, match=r"shoulder_lift_joint runs against the model's inverse dynamics"):
        estimate(ur5, bad, base=ur5_base)


def test_effort_in_wrong_units_is_refused(ur5, ur5_base, ur5_plant):
    log = simulate_log(ur5_plant, excitation(ur5), duration=5.0, seed=2)
    bad = JointLog(t=log.t, q=log.q, v=log.v, tau=log.tau * 1000.0, joint_names=log.joint_names)  # mN·m
    with pytest.raises(IdentificationError, match=r"× the model's inverse dynamics: expected N·m"):
        estimate(ur5, bad, base=ur5_base)


def test_a_joint_that_never_moves_is_named(ur5, ur5_base, ur5_plant):
    traj = excitation(ur5)
    a, b = np.array(traj.a), np.array(traj.b)
    a[5] = b[5] = 0.0  # the wrist's last joint stays put
    log = simulate_log(ur5_plant, FourierExcitation(a, b, traj.base_frequency, traj.center), duration=10.0)
    with pytest.raises(NotIdentifiableError, match=r"wrist_3_joint") as info:
        estimate(ur5, log, base=ur5_base)
    assert any("wrist_3_joint" in p for p in info.value.parameters)


def test_missing_joint_in_the_log(ur5, ur5_base, ur5_plant):
    log = simulate_log(ur5_plant, excitation(ur5), duration=3.0)
    names = list(log.joint_names)
    names[2] = "elbow"
    renamed = JointLog(t=log.t, q=log.q, v=log.v, tau=log.tau, joint_names=tuple(names))
    with pytest.raises(LogJointError, match=r"elbow_joint"):
        identify(ur5, renamed, base=ur5_base)


@pytest.mark.parametrize("confidence", [0.0, 1.0, 1.5, -0.1, float("nan"), "0.9", True])
def test_confidence_outside_zero_one(ur5, ur5_base, ur5_plant, confidence):
    log = simulate_log(ur5_plant, excitation(ur5), duration=3.0)
    with pytest.raises(IdentificationError, match=r"confidence must be a probability strictly between 0 and 1"):
        identify(ur5, log, confidence=confidence, base=ur5_base)


def test_short_log_and_high_cutoff(ur5, ur5_base, ur5_plant):
    log = simulate_log(ur5_plant, excitation(ur5), duration=1.0)
    with pytest.raises(IdentificationError, match=r"the log lasts 1 s; identification needs at least 1.4 s"):
        estimate(ur5, log, base=ur5_base)
    log = simulate_log(ur5_plant, excitation(ur5), duration=3.0, rate=20.0)
    with pytest.raises(IdentificationError, match=r"cutoff 10 Hz is too high for a log sampled at 20 Hz; expected below 0.4 × the rate \(8 Hz\)"):
        estimate(ur5, log, base=ur5_base)


# -- physical consistency --------------------------------------------------------------------------
def test_identified_model_is_physically_consistent(ur5_ident):
    model = ur5_ident.robot.model
    for j in range(1, model.njoints):
        J = pseudo_inertia(model.inertias[j].toDynamicParameters())
        assert np.linalg.eigvalsh(J)[0] > 0, model.names[j]
    assert np.all(ur5_ident.viscous >= 0) and np.all(ur5_ident.coulomb >= 0)
    # the consistent model reproduces the estimate far inside the set (χ² misfit ≪ radius²)
    assert ur5_ident.fit.misfit < 0.2 * ur5_ident.parameter_set.radius ** 2


def test_log_cholesky_round_trip_and_refusal():
    rng = np.random.default_rng(4)
    for _ in range(5):
        pi = pin.LogCholeskyParameters(rng.normal(0, 0.5, 10)).toDynamicParameters()  # consistent by construction
        theta = log_cholesky(pi)
        assert np.allclose(pin.LogCholeskyParameters(theta).toDynamicParameters(), pi, rtol=1e-10, atol=1e-12)
    point = pin.Inertia(1.0, rng.normal(size=3), np.zeros((3, 3))).toDynamicParameters()
    with pytest.raises(IdentificationError, match=r"not physically consistent .* expected all > 0"):
        log_cholesky(point)


def test_spatial_matrix_is_pinocchios_and_linear():
    pi = pin.Inertia.Random().toDynamicParameters()
    assert np.allclose(spatial_matrix(pi), pin.Inertia.FromDynamicParameters(pi).matrix(), atol=1e-12)
    e = np.eye(10)[0]  # zero mass: Pinocchio's constructor divides by it, the linear map does not
    assert np.allclose(spatial_matrix(2 * pi + 3 * e), 2 * spatial_matrix(pi) + 3 * spatial_matrix(e))


# -- the bounds, inequality by inequality ---------------------------------------------------------
def boundary_betas(pset, count, seed):
    """Base-parameter vectors on the ellipsoid's boundary: β̂ + χ S u, |u| = 1."""
    rng = np.random.default_rng(seed)
    u = rng.normal(size=(count, pset.dimension))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return pset.center + pset.radius * u @ pset._sqrt.T


def lifted_model(base, controller_pi, beta):
    """A Pinocchio model whose base parameters are ``beta`` (least-norm change of the controller's full
    parameters): an independent route to M and N for the oracle."""
    delta = np.linalg.lstsq(base.K, beta - base.K @ controller_pi, rcond=None)[0]
    pi = controller_pi + delta
    layout = base.layout
    model = layout.robot.model.copy()
    for k in range(layout.bodies):
        model.inertias[k + 1] = pin.Inertia.FromDynamicParameters(pi[layout.body(k)])
    return model, pi


def test_psi_bound_covers_every_boundary_plant_and_is_attained(ur5_ident):
    """(1) |L⁻¹ΔN(q, q̇)| ≤ ψ̄_N(q, q̇) for base parameters on the ellipsoid's boundary, ΔN from RNEA of a
    lifted model plus its friction (oracle); (2) the ellipsoid term is attained: the top singular direction
    reaches centre-free value χ‖L⁻¹Y_bS‖ to 1e-9 (so the bound is the exact maximum, not just a bound)."""
    pset, robot = ur5_ident.parameter_set, ur5_ident.robot
    psi = EllipsoidPsiBound(robot, pset)
    base = pset.base
    layout = base.layout
    rng = np.random.default_rng(5)
    data = robot.create_data()
    for beta in boundary_betas(pset, 6, 6):
        model, pi = lifted_model(base, pset.controller_pi, beta)
        mdata = model.createData()
        for _ in range(4):
            q, v = rng.uniform(-3, 3, 6), rng.uniform(-2, 2, 6)
            dN = (pin.nonLinearEffects(model, mdata, q, v) + friction_torque(pi[layout.viscous], pi[layout.coulomb], v)
                  - pin.nonLinearEffects(robot.model, data, q, v)
                  - friction_torque(pset.controller_pi[layout.viscous], pset.controller_pi[layout.coulomb], v))
            M = pin.crba(robot.model, data, q)
            L = np.linalg.cholesky(np.triu(M) + np.triu(M, 1).T)
            actual = np.linalg.norm(np.linalg.solve(L, dN))
            assert actual <= psi(q, v, 0.0) * (1 + 1e-9)
    q, v = rng.uniform(-3, 3, 6), rng.uniform(-2, 2, 6)
    M = pin.crba(robot.model, data, q)
    L = np.linalg.cholesky(np.triu(M) + np.triu(M, 1).T)
    B = np.linalg.solve(L, base.regressor(q, v, np.zeros(6))) @ pset._sqrt
    u = np.linalg.svd(B)[2][0]
    assert np.isclose(pset.radius * np.linalg.norm(B @ u), psi.parts(q, v)[1], rtol=1e-9)


def test_r0_at_a_configuration_covers_boundary_plants(ur5_ident):
    """‖L⁻¹ΔM(q)L⁻ᵀ‖ ≤ r0_at(q), ΔM from CRBA of lifted models on the ellipsoid's boundary (oracle)."""
    pset, robot = ur5_ident.parameter_set, ur5_ident.robot
    rng = np.random.default_rng(7)
    data = robot.create_data()
    for _ in range(5):
        q = rng.uniform(-3, 3, 6)
        bound = pset.r0_at(robot, q)
        M = pin.crba(robot.model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        Li = np.linalg.inv(np.linalg.cholesky(M))
        worst = 0.0
        for beta in boundary_betas(pset, 8, int(rng.integers(1000))):
            model, _ = lifted_model(pset.base, pset.controller_pi, beta)
            dM = pin.crba(model, model.createData(), q)
            dM = np.triu(dM) + np.triu(dM, 1).T - M
            worst = max(worst, np.abs(np.linalg.eigvalsh(Li @ dM @ Li.T)).max())
        assert worst <= bound
        assert worst > 0.05 * bound  # random boundary points come within a small factor: the bound is not vacuous


def mass_matrix_map(pset, robot, q):
    """Oracle of δβ ↦ vec(L⁻¹ ΔM(q; δβ) L⁻ᵀ) (n² × p), column by column from Pinocchio's CRBA of lifted models
    (not from the regressor the code uses), and the whitening L⁻¹."""
    data = robot.create_data()
    M = pin.crba(robot.model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    Li = np.linalg.inv(np.linalg.cholesky(M))
    base_ctrl = pset.base.K @ pset.controller_pi
    cols = []
    for i in range(pset.dimension):
        model, _ = lifted_model(pset.base, pset.controller_pi, base_ctrl + np.eye(pset.dimension)[i])
        dM = pin.crba(model, model.createData(), q)
        cols.append((Li @ (np.triu(dM) + np.triu(dM, 1).T - M) @ Li.T).ravel())
    return np.array(cols).T, Li, M


def test_r0_bounds_hold_at_adversarial_boundary_plants(ur5_ident):
    """At random configurations, the base parameters on the ellipsoid's boundary that make ‖L⁻¹ΔML⁻ᵀ‖ largest
    to first order (± the top singular direction of the oracle map times S, and the centre's own direction):
    the actual norm stays below r0_at(q) (Proposition 2) and below r0_global (Proposition 3, for every q), and
    comes within a factor 3 of r0_at (the bound is not vacuous)."""
    pset, robot = ur5_ident.parameter_set, ur5_ident.robot
    r0_all = pset.r0_global()[0]
    rng = np.random.default_rng(8)
    n = robot.nv
    base_ctrl = pset.base.K @ pset.controller_pi
    for _ in range(4):
        q = rng.uniform(-3, 3, 6)
        G, Li, M = mass_matrix_map(pset, robot, q)
        top = np.linalg.svd(G @ pset._sqrt)[2][0]
        worst = 0.0
        for sign in (1.0, -1.0):
            beta = pset.center + sign * pset.radius * (pset._sqrt @ top)
            actual = np.abs(np.linalg.eigvalsh((G @ (beta - base_ctrl)).reshape(n, n))).max()
            model, _ = lifted_model(pset.base, pset.controller_pi, beta)  # the same plant through CRBA itself
            dM = pin.crba(model, model.createData(), q)
            direct = np.abs(np.linalg.eigvalsh(Li @ (np.triu(dM) + np.triu(dM, 1).T - M) @ Li.T)).max()
            assert math.isclose(actual, direct, rel_tol=1e-6)
            worst = max(worst, actual)
        bound = pset.r0_at(robot, q)
        assert worst <= bound and worst <= r0_all
        assert worst > bound / 3


def test_r0_for_every_configuration_is_usable_with_a_designed_excitation(ur5_ident):
    """40 s of a designed excitation: the proof for every configuration gives r0 ≈ 0.14 (pairs of bodies; the
    per-body proof alone gives ≈ 0.7 there), so the bounds are proven without any sampled region."""
    r0, eps = ur5_ident.parameter_set.r0_global()
    assert r0 < 0.3
    unc = ur5_ident.bounds()
    assert unc.proven and unc.r0 == r0 and "proven at every configuration" in unc.description


def test_global_r0_too_large_says_what_to_do(ur5, ur5_base, ur5_plant):
    # 4 s of a random motion: far too little data for a proof at every configuration
    log = simulate_log(ur5_plant, excitation(ur5), duration=4.0, seed=3)
    ident = identify(ur5, log, base=ur5_base)
    assert ident.parameter_set.r0_global()[0] >= 0.5
    with pytest.raises(pr.exceptions.UncertaintyTooLargeError,
                       match=r"identified error of body \w+ \(proof for every configuration\).*pass configurations="):
        ident.bounds()


def test_bounds_labels_and_region(ur5_ident, ur5):
    ref = pr.Sinusoid(center=ur5.q0, amplitude=0.3, frequency=0.3)
    cfg = ur5_ident.configurations_along(ref, 3.0, samples=30)
    unc = ur5_ident.bounds(configurations=cfg)
    assert unc.confidence == 0.95
    assert unc.r0 < 0.5
    if unc.proven:
        assert "proven at every configuration" in unc.description
    else:
        assert "ESTIMATED over the region" in unc.description
        assert math.isclose(unc.r0, 1.2 * max(ur5_ident.parameter_set.r0_at(ur5_ident.robot, q) for q in cfg))
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"disturbance must be a bound ≥ 0 \[N·m\] or 'residual'"):
        ur5_ident.bounds(disturbance="noise")
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"proven for phi='cholesky' only"):
        ur5_ident.bounds(phi="identity")
    d = ur5_ident.bounds(disturbance="residual", configurations=cfg)
    q, v = ur5.q0, np.full(6, 0.3)
    M = pin.crba(ur5_ident.robot.model, ur5_ident.robot.create_data(), q)
    lam = np.linalg.eigvalsh(np.triu(M) + np.triu(M, 1).T)[0]
    assert math.isclose(d.psi_n_bar(q, v, 0.0) - unc.psi_n_bar(q, v, 0.0), ur5_ident.residual_bound / math.sqrt(lam),
                        rel_tol=1e-9)


def test_guarantee_holds_on_the_true_plant_and_an_adversarial_boundary_plant(ur5_ident, ur5_plant, ur5):
    """The identified law on (a) the true plant, (b) a plant whose base parameters sit on the ellipsoid's
    boundary in the direction that maximises ψ at the start, with an AlongError disturbance of the full
    declared size d: the monitor confirms r ≤ r0 and ψ ≤ ψ̄_N at every step and |e| stays within (2.24)."""
    from pinrobust.uncertainty.adversaries import AlongError

    ref = pr.Sinusoid(center=ur5.q0, amplitude=0.3, frequency=0.3)
    d = 0.5
    unc = ur5_ident.bounds(disturbance=d, configurations=ur5_ident.configurations_along(ref, 1.5, samples=60))
    theta = pr.tune_theta(ur5_ident.robot, 2000.0, ref, unc, psi_margin=4.0).theta
    law = pr.RobustTracking(ur5_ident.robot, sigma=-4.0, omega=4.0, theta=theta, uncertainty=unc)
    res = pr.simulate(ur5_plant, law, ref, q0=ur5.q0 + 0.02, duration=1.5, dt=5e-4,
                      disturbance=ur5_ident.feedforward_disturbance)
    assert res.verdict == "held", res.summary()
    # (b) the boundary plant
    pset = ur5_ident.parameter_set
    q, v = ref(0.0)[0], ref(0.0)[1]
    robot = ur5_ident.robot
    M = pin.crba(robot.model, robot.create_data(), q)
    L = np.linalg.cholesky(np.triu(M) + np.triu(M, 1).T)
    B = np.linalg.solve(L, pset.base.regressor(q, v, np.zeros(6))) @ pset._sqrt
    u = np.linalg.svd(B)[2][0]
    beta = pset.center + pset.radius * (1 - 1e-9) * pset._sqrt @ u
    model, pi = lifted_model(pset.base, pset.controller_pi, beta)
    layout = pset.base.layout
    adv_robot = robot.copy(name="ur5-boundary")
    for k in range(layout.bodies):
        adv_robot.model.inertias[k + 1] = model.inertias[k + 1]
    plant = pr.TruePlant(adv_robot, viscous=pi[layout.viscous], coulomb=pi[layout.coulomb])
    assert pset.mahalanobis2(pset.base.values(plant)) <= pset.radius ** 2
    friction_ff = ur5_ident.feedforward_disturbance
    data = robot.create_data()

    def full_d(q_, v_, t_):  # the whitened size of the whole declared d: ‖L⁻¹‖ d (slightly inside)
        M_ = pin.crba(robot.model, data, q_)
        return 0.999 * d / math.sqrt(np.linalg.eigvalsh(np.triu(M_) + np.triu(M_, 1).T)[0])

    along = AlongError(robot, ref, size=full_d)

    def both(t, q_, v_):
        return friction_ff(t, q_, v_) + along(t, q_, v_)

    res = pr.simulate(plant, law, ref, q0=ur5.q0 + 0.02, duration=1.5, dt=5e-4, disturbance=both)
    assert res.assumptions_held, res.summary()
    assert res.verdict == "held", res.summary()


def test_r0_proven_over_the_tube_is_small_and_its_guarantee_holds_on_the_true_plant(ur5_ident, ur5_plant, ur5):
    """Proposition 4: r0 proven over a 0.1 rad tube around the reference is well below the proof for every
    configuration (this short log: 0.080 against 0.14; 60 s of designed excitation give ≤ 0.05, bench/); a run
    started on the reference at its velocity has a guarantee the tube admits, and on the true plant the monitor
    confirms r ≤ r0 at every step, the error stays inside the tube and within (2.24): held."""
    ref = pr.Sinusoid(center=ur5.q0, amplitude=0.3, frequency=0.3)
    tube = ur5_ident.tube_along(ref, 1.5, width=0.1)
    unc = ur5_ident.bounds(region=tube)
    assert unc.proven and "proven over the tube" in unc.description
    assert unc.r0 < 0.6 * ur5_ident.parameter_set.r0_global()[0]
    theta = pr.tune_theta(ur5_ident.robot, 5000.0, ref, unc, psi_margin=4.0).theta
    law = pr.RobustTracking(ur5_ident.robot, sigma=-4.0, omega=4.0, theta=theta, uncertainty=unc)
    yd, vd, _ = ref(0.0)
    guarantee = pr.Guarantee.for_controller(law, np.zeros(6), np.zeros(6))
    assert tube.admits(guarantee), guarantee.ultimate
    res = pr.simulate(ur5_plant, law, ref, q0=ur5.q_from_coordinates(yd), v0=vd, duration=1.5, dt=2e-4,
                      disturbance=ur5_ident.feedforward_disturbance)
    assert res.verdict == "held", res.summary()
    assert res.max_error < tube.width


def test_identified_urdf_round_trip(ur5_ident, tmp_path):
    """write_urdf → load_robot gives the identified inertias (to the URDF's printed precision, 1e-9 relative)
    and urdf_friction gives the identified friction."""
    path = ur5_ident.write_urdf(tmp_path / "ur5-identified.urdf")
    back = pr.load_robot(path)
    for j in range(1, back.model.njoints):
        want = ur5_ident.robot.model.inertias[j].toDynamicParameters()
        got = back.model.inertias[j].toDynamicParameters()
        assert np.allclose(got, want, rtol=1e-9, atol=1e-12), back.model.names[j]
    friction = pr.urdf_friction(back)
    assert np.allclose(friction.viscous, ur5_ident.viscous, rtol=1e-9)
    assert np.allclose(friction.coulomb, ur5_ident.coulomb, rtol=1e-9)


def test_bounds_refuse_a_robot_that_is_not_the_controller_model(ur5_ident, ur5):
    with pytest.raises(pr.exceptions.InvalidParameterError,
                       match=r"robot 'ur5' is not the controller model these bounds are about.*pass Identification.robot"):
        ur5_ident.parameter_set.bounds(ur5)


def test_base_parameters_of_a_robot_with_continuous_joints():
    """Kinova's three continuous joints (cos, sin) must be sampled on the unit circle: the rank equals that of
    the regressor stacked at pinocchio.randomConfiguration states (an independent sampler), 48 for 6 joints."""
    robot = pr.load_robot("kinova")
    assert not robot.euclidean
    base = BaseParameters.for_robot(robot)
    layout = base.layout
    rng = np.random.default_rng(3)
    model = robot.model.copy()
    model.lowerPositionLimit = np.maximum(model.lowerPositionLimit, -np.pi)
    model.upperPositionLimit = np.minimum(model.upperPositionLimit, np.pi)
    Y = np.vstack([layout.regressor(pin.randomConfiguration(model), rng.uniform(-3, 3, 6), rng.uniform(-9, 9, 6))
                   for _ in range(200)])
    scale = np.abs(Y).max(axis=0)
    keep = scale > 1e-10 * scale.max()
    assert base.rank == np.linalg.matrix_rank(Y[:, keep] / scale[keep], tol=1e-8) == 48
