"""pinrobust.uncertainty.bounds: declared uncertainty, its validation, (3.8), and proven bounds for scaling sets."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr
from pinrobust.uncertainty import AssumptionMonitor


@pytest.mark.parametrize(
    "r0, psi, message",
    [
        (0.5, 1.0, r"r0 = 0.5 is outside \[0, 0.5\): Theorem 2.1 needs"),
        (0.7, 1.0, r"r0 = 0.7 is outside \[0, 0.5\)"),
        (-0.1, 1.0, r"r0 must be ≥ 0 \(a bound on a norm\), got -0.1"),
        (float("nan"), 1.0, r"r0 must be a finite number"),
        (0.2, -1.0, r"psi_n_bar must be a finite bound ≥ 0 or a callable"),
        (0.2, "big", r"psi_n_bar must be a finite bound ≥ 0 or a callable"),
    ],
)
def test_bad_declarations(r0, psi, message):
    with pytest.raises(pr.exceptions.InvalidParameterError, match=message):
        pr.Uncertainty(r0, psi)


def test_conversion_3_8():
    u = pr.Uncertainty(0.25, 3.0)
    assert u.gamma == pytest.approx(0.5 / 0.75)
    assert u.psi_m_factor == pytest.approx(0.25 / 0.75)
    assert u.psi_n_bar_at(np.zeros(2), np.zeros(2)) == 3.0


def test_callable_psi_returning_garbage_is_caught():
    u = pr.Uncertainty(0.1, lambda q, v, t: -1.0)
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"psi_n_bar\(q, v, t\) returned -1.0"):
        u.psi_n_bar_at(np.zeros(2), np.zeros(2))


def test_bounds_derived_for_one_phi_are_refused_by_another(ur5):
    # r0 and ψ̄_N are norms in Φ's coordinates: proven for Φ = Cholesky, they say nothing about Φ = I
    proven = pr.Uncertainty.from_scaling(ur5, (0.8, 1.2))
    assert proven.phi == pr.phi.Cholesky() and proven.phi.name == "cholesky"
    pr.RobustTracking(ur5, uncertainty=proven, phi="cholesky")  # accepted
    for phi, extra in (("identity", {}), ("actuator", {"q_weights": 10.0})):
        with pytest.raises(pr.exceptions.InvalidParameterError, match=rf"derived for Φ = cholesky .* controller uses phi='{phi}'"):
            pr.RobustTracking(ur5, uncertainty=proven, phi=phi, **extra)
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"derived for Φ = cholesky .* uses phi='identity'"):
        AssumptionMonitor(ur5, ur5, "identity", proven)
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"derived for Φ = cholesky .* uses phi='identity'"):
        pr.tune_theta(ur5, 1000.0, pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3), proven, phi="identity")
    # a declaration without a Φ is the user's statement for the controller's Φ
    for phi, extra in (("identity", {}), ("cholesky", {}), ("actuator", {"q_weights": 10.0})):
        pr.RobustTracking(ur5, uncertainty=pr.Uncertainty(0.2, 1.0), phi=phi, **extra)


def test_bounds_derived_for_one_robot_are_refused_by_another(robots):
    unc = pr.Uncertainty.from_scaling(robots["ur5"], (0.9, 1.1))
    assert unc.robot_name == "ur5" and unc.joints == tuple(robots["ur5"].joint_names)
    with pytest.raises(pr.exceptions.InvalidParameterError,
                       match=r"derived for robot 'ur5' \(6 joints: shoulder_pan_joint, .*robot is 'panda' \(7 joints"):
        pr.RobustTracking(robots["panda"], uncertainty=unc)


def test_actuator_bounds_are_tied_to_their_weights(ur5):
    unc = pr.Uncertainty(0.2, 1.0, phi="actuator", q_weights=[10.0] * 6)
    pr.RobustTracking(ur5, uncertainty=unc, phi="actuator", q_weights=10.0)
    mismatch = r"derived for Φ = M̂⁻¹Q with Q = diag\[10.0, .*q_weights are \[20.0"
    with pytest.raises(pr.exceptions.InvalidParameterError, match=mismatch):
        pr.RobustTracking(ur5, uncertainty=unc, phi="actuator", q_weights=20.0)
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"phi must be a pinrobust.phi.Phi or one of .*, got 'whitened'"):
        pr.Uncertainty(0.2, 1.0, phi="whitened")


def test_from_scaling_r0_and_refusals(ur5):
    u = pr.Uncertainty.from_scaling(ur5, (0.8, 1.4))
    assert u.r0 == pytest.approx(0.4) and u.proven and u.state_dependent
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"r0 = 0.6 is outside"):
        pr.Uncertainty.from_scaling(ur5, (0.4, 1.2))
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"proves r0 for phi='cholesky' only"):
        pr.Uncertainty.from_scaling(ur5, (0.9, 1.1), phi="identity")
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"scale range \(1.1, 1.3\) must contain 1: the nominal model has to lie inside the set"):
        pr.Uncertainty.from_scaling(ur5, (1.1, 1.3))


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_scaling_mass_bounds_are_the_one_sided_spectrum_of_the_error(robots, rng, name):
    """from_scaling keeps (a, b) = (1 − lo, hi − 1) behind r0 = max(a, b): on plants of the set the spectrum of
    L⁻¹ΔML⁻ᵀ lies in [−a, b] (every body's mass matrix is PSD and scaled within [lo, hi]), and the two vertex
    plants (all factors lo, all hi) reach each end to within the unscaled armature (5 %, as the r0 test)."""
    robot = robots[name]
    lo, hi = 0.8, 1.4
    unc = pr.Uncertainty.from_scaling(robot, (lo, hi))
    assert unc.mass_bounds == pytest.approx((0.2, 0.4)) and unc.mass_interval == unc.mass_bounds
    data = robot.create_data()
    plants = [pr.perturb_inertia(robot, scale=(lo, hi), seed=seed) for seed in range(10)]
    ends = {lo: pr.perturb_inertia(robot, scale=lo), hi: pr.perturb_inertia(robot, scale=hi)}
    lowest, highest = np.inf, -np.inf
    lo_q = np.maximum(robot.model.lowerPositionLimit, -np.pi)
    hi_q = np.minimum(robot.model.upperPositionLimit, np.pi)
    for _ in range(5):
        q = rng.uniform(lo_q, hi_q)
        Mh = pin.crba(robot.model, data, q)
        Mh = np.triu(Mh) + np.triu(Mh, 1).T
        Li = np.linalg.inv(np.linalg.cholesky(Mh))
        for plant in plants + list(ends.values()):
            M = pin.crba(plant.model, plant.model.createData(), q)
            M = np.triu(M) + np.triu(M, 1).T
            ev = np.linalg.eigvalsh(Li @ (M - Mh) @ Li.T)
            assert -0.2 - 1e-12 <= ev[0] and ev[-1] <= 0.4 + 1e-12, (plant.name, ev)
            lowest, highest = min(lowest, ev[0]), max(highest, ev[-1])
    assert lowest == pytest.approx(-0.2, rel=0.05) and highest == pytest.approx(0.4, rel=0.05)


def test_mass_bounds_default_to_r0_and_are_checked(ur5):
    assert pr.Uncertainty(0.3, 1.0).mass_interval == (0.3, 0.3)
    assert pr.Uncertainty(0.3, 1.0, mass_bounds=(0.1, 0.3)).mass_interval == (0.1, 0.3)
    with pytest.raises(pr.exceptions.InvalidParameterError,
                       match=r"mass_bounds \(a, b\) = \(0.1, 0.4\) must be finite with 0 ≤ a, b ≤ r0 = 0.3"):
        pr.Uncertainty(0.3, 1.0, mass_bounds=(0.1, 0.4))
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"0 ≤ a, b ≤ r0"):
        pr.Uncertainty(0.3, 1.0, mass_bounds=(-0.1, 0.2))
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"mass_bounds must be a pair \(a, b\) of numbers"):
        pr.Uncertainty(0.3, 1.0, mass_bounds="0.1, 0.2")
    # a payload range widens the side it reaches beyond the links' range
    loaded = pr.add_payload(ur5, "tool0", 1.0)
    unc = pr.Uncertainty.from_scaling(loaded, (0.9, 1.2), payload_scale=(0.7, 1.1))
    assert unc.mass_bounds == pytest.approx((0.3, 0.2)) and unc.r0 == pytest.approx(0.3)


@pytest.mark.parametrize("name", ["ur5", "panda", "talos_arm"])
def test_proven_scaling_bounds_hold_on_sampled_plants(robots, rng, name):
    """r0 and ψ̄_N from from_scaling bound the actual error for 40 plants × 5 states."""
    robot = robots[name]
    lo, hi = 0.7, 1.3
    unc = pr.Uncertainty.from_scaling(robot, (lo, hi))
    worst_r = worst_psi_ratio = 0.0
    for seed in range(40):
        plant = pr.perturb_inertia(robot, scale=(lo, hi), seed=seed)
        mon = AssumptionMonitor(robot, plant, "cholesky", unc)
        for _ in range(5):
            q = pin.randomConfiguration(robot.model)
            v = rng.normal(0, 1.5, robot.nv)
            s = mon.sample(q, v)
            assert s.held, s
            worst_r = max(worst_r, s.r)
            worst_psi_ratio = max(worst_psi_ratio, s.psi / s.psi_declared)
    # the bounds are not vacuous: the worst sampled plant comes close to them
    assert worst_r > 0.5 * 0.3
    assert worst_psi_ratio > 0.3


def test_scaling_bound_is_tight_at_a_vertex(ur5, rng):
    # A plant at a vertex of the box attains r0 = max generalised eigenvalue exactly
    # when all factors are equal (ΔM = 0.3 M̂ for s = 1.3 everywhere).
    plant = pr.perturb_inertia(ur5, scale=1.3)
    unc = pr.Uncertainty.from_scaling(ur5, (0.7, 1.3))
    mon = AssumptionMonitor(ur5, plant, "cholesky", unc)
    q = pin.randomConfiguration(ur5.model)
    s = mon.sample(q, rng.normal(size=6))
    # armature is not scaled, so r is a little below 0.3
    assert s.r == pytest.approx(0.3, rel=0.05) and s.r <= 0.3 + 1e-12


def test_payload_range_bounds_hold_on_sampled_plants(ur5, rng):
    """±20 % links and a 0.8–1.2 kg payload (nominal 1 kg, the midpoint, as spec §5 advises)."""
    loaded = pr.add_payload(ur5, "tool0", mass=1.0)
    unc = pr.Uncertainty.from_scaling(loaded, (0.8, 1.2), payload_scale=(0.8, 1.2))
    assert unc.r0 == pytest.approx(0.2)
    for seed in range(30):
        plant = pr.perturb_inertia(loaded, scale=(0.8, 1.2), payload_scale=(0.8, 1.2), seed=seed)
        mon = AssumptionMonitor(loaded, plant, "cholesky", unc)
        for _ in range(4):
            s = mon.sample(pin.randomConfiguration(ur5.model), rng.normal(0, 1.5, 6))
            assert s.held, s


def test_too_large_payload_range_names_the_payload():
    ur5 = pr.load_robot("ur5")
    loaded = pr.add_payload(ur5, "tool0", mass=1.0)
    # spec §5: a model with a 1 kg payload and a true one anywhere in 0–2 kg is ±100 %
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"r0 = 1 is outside \[0, 0.5\): the payload range makes"):
        pr.Uncertainty.from_scaling(loaded, (0.8, 1.2), payload_scale=(1e-9, 2.0))
