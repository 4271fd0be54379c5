"""Theorem 2.1 quantities against hand-computed values and their defining identities."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pinrobust as pr
from pinrobust import guarantee as g

SIGMA = np.array([-4.0, -2.0, -3.0])
OMEGA = np.array([4.0, 1.0, 2.0])
THETA = np.array([0.1, 0.05, 0.2])
GAMMA = 0.5


def test_scalars():
    assert g.beta_h(SIGMA) == 2.0  # −max σ_i
    assert g.norm_cph(THETA) == 0.2  # max θ_i
    assert g.delta_h(SIGMA, THETA, GAMMA) == pytest.approx(0.2 * math.sqrt(0.5 / 8.0))
    assert g.delta_0(3.0, SIGMA, GAMMA) == pytest.approx(math.sqrt(8.0 / 0.5) * 3.0)


def test_modal_norm_is_norm_of_PH_inverse_T():
    e = np.array([0.01, -0.02, 0.03])
    ed = np.array([0.1, 0.0, -0.2])
    # P_H = diag θ_i [[1, 0], [σ_i, ω_i]]
    P = np.zeros((6, 6))
    for i in range(3):
        P[2 * i : 2 * i + 2, 2 * i : 2 * i + 2] = THETA[i] * np.array([[1, 0], [SIGMA[i], OMEGA[i]]])
    T = np.empty(6)
    T[0::2], T[1::2] = e, ed
    expected = np.linalg.norm(np.linalg.solve(P, T))
    assert g.modal_norm(e, ed, SIGMA, OMEGA, THETA) == pytest.approx(expected, rel=1e-14)
    # vectorised over time
    many = g.modal_norm(np.stack([e, 2 * e]), np.stack([ed, 2 * ed]), SIGMA, OMEGA, THETA)
    np.testing.assert_allclose(many, [expected, 2 * expected], rtol=1e-14)


def test_bound_2_24_both_cases():
    t = np.linspace(0, 5, 11)
    dh = g.delta_h(SIGMA, THETA, GAMMA)
    # δ_0 ≤ 1: constant δ_H
    v_small = 0.5 / g.delta_0(1.0, SIGMA, GAMMA)
    np.testing.assert_allclose(g.error_bound(t, v_small, SIGMA, THETA, GAMMA), dh)
    # δ_0 > 1: decays from ‖CP_H‖ v0 towards δ_H
    v0 = 10.0
    b = g.error_bound(t, v0, SIGMA, THETA, GAMMA)
    d0 = g.delta_0(v0, SIGMA, GAMMA)
    np.testing.assert_allclose(b, dh * np.sqrt(1 + (d0**2 - 1) * np.exp(-2 * 2.0 * t)), rtol=1e-14)
    assert b[0] == pytest.approx(0.2 * v0, rel=1e-12)  # at t0 it equals ‖CP_H‖ v(t0)
    assert np.all(np.diff(b) < 0) and b[-1] > dh
    # δ_E shifts it
    np.testing.assert_allclose(g.error_bound(t, v0, SIGMA, THETA, GAMMA, delta_e=0.01), b + 0.01)


def test_bound_is_norm_cph_times_modal_bound():
    t = np.linspace(0, 3, 7)
    np.testing.assert_allclose(
        g.error_bound(t, 4.0, SIGMA, THETA, GAMMA),
        g.norm_cph(THETA) * g.modal_bound(t, 4.0, SIGMA, GAMMA),
        rtol=1e-13,
    )


def test_exact_model_bound_2_25():
    t = np.array([0.0, 1.0, 2.0])
    np.testing.assert_allclose(g.exact_model_bound(t, 3.0, SIGMA, THETA), 0.2 * 3.0 * np.exp(-2.0 * t))


def test_component_bounds_remark_3_2():
    t = np.array([0.0, 10.0])
    cb = g.component_bounds(t, 3.0, SIGMA, THETA, GAMMA)
    assert cb.shape == (2, 3)
    np.testing.assert_allclose(cb[0], THETA * 3.0)
    np.testing.assert_allclose(cb[1], THETA * math.sqrt(GAMMA / 8.0), rtol=1e-6)
    assert np.max(cb[1]) == pytest.approx(g.delta_h(SIGMA, THETA, GAMMA), rel=1e-6)


def test_time_to_ball_2_36_lands_on_the_bound():
    v0 = 10.0
    dh = g.delta_h(SIGMA, THETA, GAMMA)
    b = 3 * dh
    tau = g.time_to_ball(b, v0, SIGMA, THETA, GAMMA)
    assert tau > 0
    assert g.error_bound(tau, v0, SIGMA, THETA, GAMMA) == pytest.approx(b, rel=1e-12)
    assert g.time_to_ball(1e3, v0, SIGMA, THETA, GAMMA) == 0.0  # already inside
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"radius b = .* must exceed δ_E \+ δ_H"):
        g.time_to_ball(0.5 * dh, v0, SIGMA, THETA, GAMMA)


def test_invalid_inputs():
    with pytest.raises(pr.exceptions.InvalidParameterError, match="sigma must be < 0"):
        g.beta_h([0.0, -1.0])
    with pytest.raises(pr.exceptions.InvalidParameterError, match="theta must be > 0"):
        g.norm_cph([0.1, 0.0])
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"gamma must be in \(0, 1\]"):
        g.delta_h(SIGMA, THETA, 0.0)


def test_guarantee_object_for_a_law(ur5):
    law = pr.RobustTracking(ur5, -4.0, 4.0, 0.1, pr.Uncertainty(0.2, 1.0))
    e0 = np.full(6, 0.01)
    gu = pr.Guarantee.for_controller(law, e0, np.zeros(6))
    assert gu.gamma == pytest.approx(0.6 / 0.8)
    assert gu.v0 == pytest.approx(g.modal_norm(e0, np.zeros(6), law.sigma, law.omega, law.theta))
    assert gu.ultimate == pytest.approx(0.1 * math.sqrt(gu.gamma / 16.0))
    np.testing.assert_allclose(gu.bound([0.0, 1.0]), g.error_bound([0.0, 1.0], gu.v0, law.sigma, law.theta, gu.gamma))
