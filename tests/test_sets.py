"""pinrobust.uncertainty.sets: UncertaintySet sampling, its proven and estimated bounds, their labels and Φ."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr
from pinrobust.uncertainty import AssumptionMonitor

SIGMA, OMEGA = -4.0, 4.0


def params(robot):
    return np.concatenate([robot.model.inertias[j].toDynamicParameters() for j in range(1, robot.model.njoints)])


def test_sampling_is_seeded_and_respects_the_ranges(ur5):
    uset = pr.UncertaintySet(ur5, mass=(0.8, 1.2), inertia=(0.5, 1.5), com_offset=0.01, viscous=(0.1, 0.5),
                             coulomb=(0.0, 0.3), disturbance=2.0)
    a, b = uset.sample(5), uset.sample(5)
    np.testing.assert_array_equal(params(a.robot), params(b.robot))
    assert not np.array_equal(params(a.robot), params(uset.sample(6).robot))
    for k in range(1, ur5.model.njoints):
        nom, true = ur5.model.inertias[k], a.robot.model.inertias[k]
        assert 0.8 <= true.mass / nom.mass <= 1.2
        assert np.max(np.abs(true.lever - nom.lever)) <= 0.01 + 1e-15
    assert np.all((a.viscous >= 0.1) & (a.viscous <= 0.5)) and np.all(a.coulomb <= 0.3)
    # friction + bounded external disturbance: |D − friction| ≤ d
    v = np.array([0.3, -0.2, 0.0, 1.0, -1.0, 0.5])
    for t in np.linspace(0, 5, 11):
        ext = a.disturbance(t, ur5.q0, v) - a.viscous * v - a.coulomb * np.tanh(v / 1e-3)
        assert np.linalg.norm(ext) <= 2.0 + 1e-12


def test_proven_bounds_hold_on_every_sampled_plant_and_state(ur5, rng):
    """110 plants × 3 states, links ±20 %, friction and a disturbance: (3.6)–(3.7) at every sample."""
    uset = pr.UncertaintySet(ur5, mass=(0.8, 1.2), inertia=(0.8, 1.2), viscous=(0.0, 0.5), coulomb=(0.0, 0.4),
                             disturbance=1.0)
    unc = uset.bounds()
    assert unc.proven and unc.r0 == pytest.approx(0.2)
    ratios = []
    for seed in range(110):
        plant = uset.sample(seed)
        mon = AssumptionMonitor(ur5, plant.robot, "cholesky", unc, plant.disturbance)
        for _ in range(3):
            s = mon.sample(pin.randomConfiguration(ur5.model), rng.uniform(-2, 2, 6), float(rng.uniform(0, 5)))
            assert s.held, (seed, s)
            ratios.append(s.psi / s.psi_declared)
    assert max(ratios) > 0.2  # and the bound is not vacuous


@pytest.mark.slow
def test_two_kg_payload_range_and_link_error_stay_within_2_24(ur5):
    """Model with 1 kg at the tool, true payload 0–2 kg, links ±20 % (spec §5: r0 ≈ 0.39)."""
    robot = pr.add_payload(ur5, "tool0", 1.0)
    ref = pr.Sinusoid(np.array(robot.q0), 0.3, 0.3)
    rng = np.random.default_rng(0)
    along = [robot.q_from_coordinates(ref(t)[0]) + rng.uniform(-0.15, 0.15, 6) for t in np.linspace(0, 2, 200)]
    uset = pr.UncertaintySet(robot, mass=(0.8, 1.2), inertia=(0.8, 1.2), payload=(0.0, 2.0))
    unc = uset.bounds(configurations=along, margin=1.1)
    assert not unc.proven and 0.3 < unc.r0 < 0.5, unc
    theta = pr.tune_theta(robot, 5000.0, ref, unc, SIGMA, OMEGA, duration=2.0).theta
    q0 = np.array(robot.q0) + 0.05
    for seed in range(20):
        plant = uset.sample(seed)
        law = pr.RobustTracking(robot, SIGMA, OMEGA, theta, unc)
        res = pr.simulate(plant, law, ref, q0=q0, duration=2.0, dt=2e-4, monitor_every=10, record_terms=False)
        assert res.assumptions_held, res.summary()  # the monitor confirms the estimated r0 along the run
        assert res.bound_held and res.verdict == "held", res.summary()


def test_too_large_set_names_the_culprit(ur5):
    robot = pr.add_payload(ur5, "tool0", 1.0)
    # a model with 1 kg for a true payload anywhere in 0–3 kg: the payload part is too large
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"r0 = .* is outside \[0, 0.5\): the payload range makes"):
        pr.UncertaintySet(robot, mass=(0.9, 1.1), inertia=(0.9, 1.1), payload=(0.0, 3.0)).bounds()
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"r0 = 0.6 is outside \[0, 0.5\): the link mass/inertia range makes"):
        pr.UncertaintySet(ur5, mass=(0.4, 1.6), inertia=(0.4, 1.6)).bounds()


def test_estimated_bounds_are_labelled(ur5):
    uset = pr.UncertaintySet(ur5, mass=(0.9, 1.1), inertia=(0.8, 1.2), com_offset=0.005)
    unc = uset.bounds(samples=40)
    assert not unc.proven and "ESTIMATED" in unc.description and 0 < unc.r0 < 0.5
    text = uset.report(pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3), theta=0.5)
    assert text.startswith("ESTIMATED bounds: r0 =") and "guaranteed ultimate |e| ≤ δ_H" in text
    big = pr.UncertaintySet(ur5, mass=(0.3, 1.7), inertia=(0.3, 1.7))
    assert big.report(pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3)).startswith("no guarantee: r0 = 0.7")


def test_bounds_say_which_phi_they_are_for(ur5):
    uset = pr.UncertaintySet(ur5, mass=(0.9, 1.1), inertia=(0.9, 1.1))
    assert uset.bounds().phi.name == "cholesky" and uset.bounds(phi="identity", samples=10).phi.name == "identity"
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"phi='actuator' .* needs q_weights: the diagonal of Q"):
        uset.bounds(phi="actuator")
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"phi must be a pinrobust.phi.Phi or one of \('identity', 'cholesky', 'actuator'\)"):
        uset.bounds(phi="chol")
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"derived for Φ = cholesky"):
        pr.RobustTracking(ur5, uncertainty=uset.bounds(), phi="identity")


def test_actuator_shaped_phi_keeps_k2_within_its_limit_over_a_run(ur5):
    Q = np.array([20.0, 20.0, 10.0, 3.0, 3.0, 3.0])
    uset = pr.UncertaintySet(ur5, mass=(0.9, 1.1), inertia=(0.9, 1.1))
    unc = uset.bounds(phi="actuator", q_weights=Q, samples=60)
    ref = pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3)
    law = pr.RobustTracking(ur5, SIGMA, OMEGA, 1.0, unc, phi="actuator", q_weights=Q)
    res = pr.simulate(uset.sample(1), law, ref, q0=np.array(ur5.q0) + 0.05, duration=1.5, dt=2e-4,
                      monitor_every=10, warn=False)
    limit = res.psi[:, None] / law.gamma * Q[None, :]
    assert np.all(np.abs(res.k2) <= limit * (1 + 1e-9) + 1e-12)
    assert np.max(np.abs(res.k2) / limit) > 0.1  # the limit is approached, not vacuous


def test_separate_mass_and_inertia_ranges_are_proven_and_hold(ur5, rng):
    """Point mass and rotational inertia are separate PSD parts: r0 = max |factor − 1| still holds."""
    uset = pr.UncertaintySet(ur5, mass=(0.8, 1.2), inertia=(0.6, 1.3))
    unc = uset.bounds()
    assert unc.proven and unc.r0 == pytest.approx(0.4)
    worst_r = 0.0
    for seed in range(100):
        plant = uset.sample(seed)
        mon = AssumptionMonitor(ur5, plant.robot, "cholesky", unc, plant.disturbance)
        for _ in range(3):
            s = mon.sample(pin.randomConfiguration(ur5.model), rng.uniform(-2, 2, 6))
            assert s.held, (seed, s)
            worst_r = max(worst_r, s.r)
    assert worst_r > 0.3  # tight: some sampled plant comes near r0


def test_payload_offset_range_is_sampled_and_estimated(ur5):
    robot = pr.add_payload(ur5, "tool0", 1.0)
    uset = pr.UncertaintySet(robot, payload=(0.8, 1.2), payload_offset=0.03)
    a = uset.sample(2).robot
    j = robot.payloads[0].joint_id
    assert not np.allclose(a.model.inertias[j].lever, robot.model.inertias[j].lever)
    unc = uset.bounds(samples=40)
    assert not unc.proven and "ESTIMATED" in unc.description
