"""pinrobust.uncertainty.monitor: AssumptionMonitor's actual r and ψ against cases whose values are known.

With Φ = Cholesky (Φ = L⁻ᵀ, M̂ = L Lᵀ) the monitor's quantities are
``r = ‖L⁻¹ ΔM L⁻ᵀ‖`` and ``ψ = |L⁻¹ ΔN|`` (ΔN including the plant's friction and disturbance).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr
from pinrobust.uncertainty import AssumptionMonitor, TruePlant

#: A declaration large enough to hold in every case here (only r and ψ are under test).
LOOSE = pr.Uncertainty(0.45, 1e6)


def _states(robot, rng, n):
    return [(pin.randomConfiguration(robot.model), rng.normal(0, 2.0, robot.nv)) for _ in range(n)]


@pytest.mark.parametrize("name", ["ur5", "panda", "talos_arm", "planar_2link"])
@pytest.mark.parametrize("phi, extra", [("identity", {}), ("cholesky", {}), ("actuator", {"q_weights": 10.0})])
def test_nominal_robot_as_plant_gives_zero(robots, rng, name, phi, extra):
    """The nominal model as its own plant: ΔM and ΔN are differences of the same deterministic
    computation on the same model, so r and ψ are exactly 0 (no tolerance needed), for any Φ."""
    robot = robots[name]
    for plant in (robot, TruePlant.exact(robot)):
        mon = AssumptionMonitor(robot, plant, phi, pr.Uncertainty(0.1, 1.0), **extra)
        for q, v in _states(robot, rng, 5):
            s = mon.sample(q, v, t=0.3)
            assert s.r == 0.0 and s.psi == 0.0, (name, phi, s)
            assert s.held and s.r0 == 0.1 and s.psi_declared == 1.0


@pytest.mark.parametrize("scale", [0.7, 1.05, 1.3])
def test_uniformly_scaled_plant_gives_r_equal_to_the_factor_error(ur5, rng, scale):
    """Every body scaled by s: M = s M̂ and N = s N̂ (CRBA and RNEA are linear in the inertial
    parameters, and the UR5 model has no rotor armature, which perturb_inertia would not scale), so
    ΔM = (s − 1) M̂ gives r = ‖L⁻¹(s − 1)L Lᵀ L⁻ᵀ‖ = |s − 1| and ψ = |s − 1| |L⁻¹ N̂|.

    Tolerance: the plant's M and N differ from s M̂, s N̂ by rounding, ~ε of their entries; whitening
    by L⁻¹ amplifies that by up to κ(M̂) ≲ 300 for the UR5, so the relative error of r (and ψ) is at
    most ~κ ε / |s − 1| ≈ 300 · 2.2e-16 / 0.05 ≈ 1.3e-12 (observed ~1e-14). 1e-11 covers it; a wrong
    formula (another Φ, a missing whitening, ΔM of the wrong sign) is off at order 1.
    """
    assert np.all(ur5.model.armature == 0.0)  # else ΔM = (s − 1)(M̂ − armature), and r < |s − 1|
    plant = pr.perturb_inertia(ur5, scale=scale)
    np.testing.assert_array_equal(plant.inertia_scales, np.full(6, scale))
    mon = AssumptionMonitor(ur5, plant, "cholesky", LOOSE)
    data = ur5.create_data()
    for q, v in _states(ur5, rng, 20):
        s = mon.sample(q, v)
        assert s.r == pytest.approx(abs(scale - 1.0), rel=1e-11)
        M = pin.crba(ur5.model, data, q).copy()
        N = pin.nonLinearEffects(ur5.model, data, q, v).copy()
        L = np.linalg.cholesky(M)
        psi = np.linalg.norm(np.linalg.solve(L, (scale - 1.0) * N))  # direct, from the nominal model only
        assert s.psi == pytest.approx(psi, rel=1e-11)
        assert s.held


def test_a_true_plants_friction_enters_psi(ur5, rng):
    """UncertaintySet(viscous=(0.5, 0.5)).sample(0): exact inertias and D = 0.5 q̇ (no Coulomb, no
    external torque), so r ≈ 0 and ψ = |L⁻¹ 0.5 q̇|; the same inertias without the TruePlant wrapper
    give ψ ≈ 0, and an extra disturbance −0.5 q̇ passed to the monitor cancels the plant's own.

    Tolerance: the sampled inertias are the nominal ones re-composed (factors 1.0) through
    toDynamicParameters/FromDynamicParameters, equal up to rounding: ΔM and N − N̂ are ~ε of M̂ and N̂,
    whitened by L⁻¹ (κ(M̂) ≲ 300). So r ≤ 1e-12 and ψ agrees with the direct value to 1e-12 relative
    (observed ≤ 1e-15), while the friction term is O(1).
    """
    plant = pr.UncertaintySet(ur5, viscous=(0.5, 0.5)).sample(0)
    assert plant.disturbed
    np.testing.assert_array_equal(plant.viscous, np.full(6, 0.5))
    np.testing.assert_array_equal(plant.coulomb, np.zeros(6))
    np.testing.assert_array_equal(plant.disturbance_amplitude, np.zeros(6))
    with_friction = AssumptionMonitor(ur5, plant, "cholesky", LOOSE)
    inertias_only = AssumptionMonitor(ur5, plant.robot, "cholesky", LOOSE)
    cancelled = AssumptionMonitor(ur5, plant, "cholesky", LOOSE, disturbance=lambda t, q, v: -0.5 * v)
    data = ur5.create_data()
    for q, v in _states(ur5, rng, 10):
        L = np.linalg.cholesky(pin.crba(ur5.model, data, q))
        expected = np.linalg.norm(np.linalg.solve(L, 0.5 * v))
        a, b, c = with_friction.sample(q, v, 1.0), inertias_only.sample(q, v, 1.0), cancelled.sample(q, v, 1.0)
        assert a.r <= 1e-12 and b.r <= 1e-12 and c.r <= 1e-12
        assert a.psi == pytest.approx(expected, rel=1e-12)
        assert b.psi <= 1e-12 * expected and c.psi <= 1e-12 * expected


def test_held_flips_when_the_declaration_is_too_small(ur5, rng):
    """At one state of a plant with r = 0.3 and some ψ > 0: declarations 10 % above either value
    hold, 10 % below it do not (the monitor's slack is 1e-9 relative, far inside 10 %)."""
    plant = pr.perturb_inertia(ur5, scale=1.3)
    q, v = _states(ur5, rng, 1)[0]
    actual = AssumptionMonitor(ur5, plant, "cholesky", LOOSE).sample(q, v)
    r, psi = actual.r, actual.psi
    assert r == pytest.approx(0.3, rel=1e-11) and psi > 0

    def held(r0, psi_n):
        return AssumptionMonitor(ur5, plant, "cholesky", pr.Uncertainty(r0, psi_n)).sample(q, v).held

    assert held(1.1 * r, 1.1 * psi)
    assert not held(0.9 * r, 1.1 * psi)  # (3.6) fails
    assert not held(1.1 * r, 0.9 * psi)  # (3.7) fails
    assert not held(0.9 * r, 0.9 * psi)
    # a state-dependent declaration is evaluated at the sample's (q, v, t)
    seen = []

    def psi_n(q_, v_, t_):
        seen.append(t_)
        return 0.9 * psi

    s = AssumptionMonitor(ur5, plant, "cholesky", pr.Uncertainty(1.1 * r, psi_n)).sample(q, v, 2.5)
    assert not s.held and s.psi_declared == pytest.approx(0.9 * psi) and seen == [2.5]
