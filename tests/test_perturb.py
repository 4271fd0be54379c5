"""pinrobust.uncertainty.perturb: perturb_inertia makes perturbed copies that never touch the nominal model."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr


def inertial_params(robot):
    return np.concatenate([robot.model.inertias[j].toDynamicParameters() for j in range(1, robot.model.njoints)])


def test_nominal_model_is_never_modified(ur5):
    before = inertial_params(ur5)
    q = pin.randomConfiguration(ur5.model)
    M_before = pin.crba(ur5.model, ur5.create_data(), q).copy()
    plant = pr.perturb_inertia(ur5, scale=(0.5, 2.0), seed=3)
    np.testing.assert_array_equal(inertial_params(ur5), before)
    np.testing.assert_array_equal(pin.crba(ur5.model, ur5.create_data(), q), M_before)
    assert plant.model is not ur5.model
    assert not np.allclose(inertial_params(plant), before)


def test_scaling_is_seeded_and_within_range(ur5):
    a = pr.perturb_inertia(ur5, scale=(0.8, 1.4), seed=7)
    b = pr.perturb_inertia(ur5, scale=(0.8, 1.4), seed=7)
    c = pr.perturb_inertia(ur5, scale=(0.8, 1.4), seed=8)
    np.testing.assert_array_equal(a.inertia_scales, b.inertia_scales)
    assert not np.array_equal(a.inertia_scales, c.inertia_scales)
    assert np.all((a.inertia_scales >= 0.8) & (a.inertia_scales <= 1.4))


def test_whole_spatial_inertia_is_scaled(ur5):
    plant = pr.perturb_inertia(ur5, scale=(0.8, 1.4), seed=1)
    for k, s in enumerate(plant.inertia_scales, start=1):
        nom, true = ur5.model.inertias[k], plant.model.inertias[k]
        assert true.mass == pytest.approx(s * nom.mass, rel=1e-14)
        np.testing.assert_allclose(true.lever, nom.lever, rtol=0, atol=0)
        np.testing.assert_allclose(true.inertia, s * nom.inertia, rtol=1e-14)


def test_per_body_factors_and_mapping(ur5):
    factors = [1.0, 1.1, 1.2, 1.3, 1.4, 1.5]
    plant = pr.perturb_inertia(ur5, scale=factors)
    np.testing.assert_array_equal(plant.inertia_scales, factors)
    one = pr.perturb_inertia(ur5, scale={"elbow_joint": 2.0})
    np.testing.assert_array_equal(one.inertia_scales, [1, 1, 2, 1, 1, 1])


@pytest.mark.parametrize(
    "scale, error, message",
    [
        ((1.2, 0.8), pr.exceptions.InvalidParameterError, r"scale = \(1.2, 0.8\): expected \(lo, hi\) with 0 < lo ≤ hi"),
        ((0.0, 1.2), pr.exceptions.InvalidParameterError, r"scale = \(0.0, 1.2\): expected \(lo, hi\) with 0 < lo ≤ hi"),
        ([1.0, 1.0], pr.exceptions.ShapeError, r"scale has shape \(2,\)"),
        (-1.0, pr.exceptions.InvalidParameterError, r"must be finite and > 0"),
        ({"no_such_body": 1.1}, pr.exceptions.BodyNotFoundError, r"body 'no_such_body' is not in the model"),
    ],
)
def test_bad_scales(ur5, scale, error, message):
    with pytest.raises(error, match=message):
        pr.perturb_inertia(ur5, scale=scale)


def test_perturbing_a_payload_keeps_the_links(ur5):
    loaded = pr.add_payload(ur5, "tool0", mass=1.0)
    plant = pr.perturb_inertia(loaded, scale=1.0, payload_scale=1.5)
    j = loaded.payloads[0].joint_id
    assert plant.model.inertias[j].mass == pytest.approx(loaded.model.inertias[j].mass + 0.5, rel=1e-12)
    for k in range(1, j):
        np.testing.assert_allclose(plant.model.inertias[k].toDynamicParameters(),
                                   loaded.model.inertias[k].toDynamicParameters(), rtol=1e-14)
