"""pinrobust.uncertainty.psi_bounds: the compiled ψ̄_N bounds (ScalingPsiBound, SetPsiBound) against numpy."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr


def test_regressor_identity(robots, rng):
    # RNEA is linear in the inertial parameters: rnea(q, v, a) = Y(q, v, a) π
    for robot in robots.values():
        model, data = robot.model, robot.create_data()
        pi = np.concatenate([model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)])
        for _ in range(20):
            q = pin.randomConfiguration(model)
            v, a = rng.normal(size=robot.nv), rng.normal(size=robot.nv)
            Y = pin.computeJointTorqueRegressor(model, data, q, v, a)
            tau = pin.rnea(model, data, q, v, a)
            # armature (rotor inertia) is not an inertial parameter of the bodies
            np.testing.assert_allclose(Y @ pi + model.armature * a, tau, rtol=1e-10, atol=1e-10)


def test_compiled_box_maximum_equals_its_numpy_definition(robots, rng):
    """ψ̄_N = max over the vertices of |L⁻¹ Σ_k (s_k − 1) N_k|, computed both ways (ε-level agreement)."""
    for name in ("ur5", "panda"):
        robot = robots[name]
        bound = pr.Uncertainty.from_scaling(robot, (0.7, 1.2)).psi_n_bar
        data = robot.create_data()
        for _ in range(20):
            q, v = pin.randomConfiguration(robot.model), rng.normal(size=robot.nv)
            W = np.linalg.solve(np.linalg.cholesky(pin.crba(robot.model, data, q)), bound.per_part_bias(q, v))
            expected = np.sqrt(np.max(np.sum((bound._vertices @ W.T) ** 2, axis=1)))
            assert bound(q, v) == pytest.approx(expected, rel=1e-12)


def test_compiled_friction_term_equals_its_numpy_definition(robots, rng):
    """The friction/disturbance part of ψ̄_N, ‖L⁻¹‖(|F_v|q̇| + F_c| + d) with ‖L⁻¹‖ = 1/√λ_min(M̂),
    against eigvalsh (both double precision: 1e-12 relative is ~1e3 ulps of margin)."""
    for name in ("ur5", "panda", "planar_2link"):
        robot = robots[name]
        uset = pr.UncertaintySet(robot, mass=(0.9, 1.1), viscous=(0.0, 0.5), coulomb=(0.0, 1.0), disturbance=2.0)
        bound = uset.bounds().psi_n_bar
        data = robot.create_data()
        for _ in range(50):
            q, v = pin.randomConfiguration(robot.model), rng.normal(0, 2, robot.nv)
            lam_min = np.linalg.eigvalsh(pin.crba(robot.model, data, q))[0]
            expected = (np.linalg.norm(0.5 * np.abs(v) + 1.0) + 2.0) / np.sqrt(lam_min)
            assert bound(q, v) - bound.inertial(q, v) == pytest.approx(expected, rel=1e-12)
