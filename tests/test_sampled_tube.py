"""``M̂``'s constants proven over a tube for the sampled-data certificate (pinrobust.sampled_tube): each
inequality of a cell at random points inside it, the results at random tube points against an independent oracle
(CRBA and its central differences), and the refusals.

Tolerances: the bounds are sums of a few hundred double-precision terms (relative rounding ≲ 1e-13); the oracle's
central differences of CRBA (step 1e-6 rad) carry ~1e-9 relative error, so inequalities are checked to 1e-7."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr
from pinrobust.exceptions import IdentificationError
from pinrobust.identification import ConfigurationTube
from pinrobust.identification.region import _dependent_joints, _inverse_factor, nominal_triples
from pinrobust.sampled_tube import _cell, mass_bounds_over
from tube_points import tube_configurations

RTOL = 1e-7


@pytest.fixture(scope="module")
def tube(ur5):
    return ConfigurationTube(pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3), 1 / 0.3, width=0.02)


@pytest.fixture(scope="module")
def bounds(ur5, tube):
    return mass_bounds_over(ur5, tube, half_width=0.05)


def _M(robot, q):
    M = pin.crba(robot.model, robot.model.createData(), q)
    return np.triu(M) + np.triu(M, 1).T


def _dM(robot, q, w, eps=1e-6):
    return (_M(robot, q + eps * w) - _M(robot, q - eps * w)) / (2 * eps)


def test_bounds_hold_everywhere_in_the_tube_and_are_tight(ur5, tube, bounds):
    rng = np.random.default_rng(3)
    lam, minv, rate = 0.0, np.zeros(ur5.nv), 0.0
    for q in tube_configurations(ur5, tube, rng, 150):
        M = _M(ur5, q)
        Li = np.linalg.inv(np.linalg.cholesky(M))
        lam = max(lam, np.linalg.eigvalsh(M)[-1])
        minv = np.maximum(minv, np.diag(np.linalg.inv(M)))
        # the whitened rate along random directions, and along w_j = xᵀA_jx for x the top left singular vector of
        # [A_1 … A_n] (a good candidate for the sup over w of ‖Σ w_j A_j‖)
        A = np.array([Li @ _dM(ur5, q, e) @ Li.T for e in np.eye(ur5.nv)])
        x = np.linalg.svd(np.hstack(A))[0][:, 0]
        for w in list(rng.normal(size=(4, ur5.nv))) + [np.einsum("a,jab,b->j", x, A, x)]:
            w = w / np.linalg.norm(w)
            rate = max(rate, np.linalg.norm(Li @ _dM(ur5, q, w) @ Li.T, 2))
    assert lam <= bounds.ell ** 2 * (1 + RTOL)
    assert np.all(minv <= bounds.m * (1 + RTOL))
    assert rate <= bounds.ell_W * (1 + RTOL)
    # tight: the proof gives up at most ~10 % on λ_max and (M̂⁻¹)_ii (the cells' ρ ≤ 0.06 and the tube's corners
    # are not all sampled), and less than 2× on the rate
    assert lam >= 0.9 * bounds.ell ** 2 and np.all(minv >= 0.9 * bounds.m)
    assert rate >= 0.5 * bounds.ell_W


def test_every_inequality_of_a_cell_holds_at_random_points(ur5):
    """For cells about random configurations: ‖W M̂(q) Wᵀ − I‖ ≤ ρ, λ_max(M̂(q)) ≤ lam_max, (M̂(q)⁻¹)_ii ≤ minv,
    the Taylor remainder of each W ∂_jM̂(q) Wᵀ ≤ E_j, the concatenation's norm ≤ its vertex maximum, and
    ‖L(q)⁻¹ ∂M̂[w] L(q)⁻ᵀ‖ ≤ ℓ_W for unit w."""
    rng = np.random.default_rng(11)
    dep = _dependent_joints(ur5)
    d = len(dep)
    nominal = lambda q: _M(ur5, q)  # noqa: E731
    anchor = np.array(ur5.q0, dtype=float)
    K_M = nominal_triples(nominal, dep, anchor, _inverse_factor(nominal(anchor)))
    L_a = np.linalg.cholesky(nominal(anchor))
    vertices = np.array(np.meshgrid(*([[-1.0, 1.0]] * d), indexing="ij")).reshape(d, -1).T
    worst = dict(rho=0.0, E=0.0, top=0.0, rate=0.0)
    for _ in range(4):
        centre = anchor + rng.uniform(-1.0, 1.0, ur5.nv)
        widths = rng.uniform(0.01, 0.06, d)
        cell = _cell(nominal, dep, centre, widths, vertices, L_a, K_M)
        W = cell.W
        for _ in range(25):
            delta = widths * rng.uniform(-1, 1, d)
            if rng.random() < 0.3:
                delta = widths * rng.choice((-1.0, 1.0), d)
            q = centre.copy()
            q[dep] += delta
            M = nominal(q)
            worst["rho"] = max(worst["rho"], np.linalg.norm(W @ M @ W.T - np.eye(ur5.nv), 2) / cell.rho)
            assert np.linalg.eigvalsh(M)[-1] <= cell.lam_max * (1 + RTOL)
            assert np.all(np.diag(np.linalg.inv(M)) <= cell.minv * (1 + RTOL))
            C = []
            for a, j in enumerate(dep):
                exact = W @ _dM(ur5, q, np.eye(ur5.nv)[j]) @ W.T
                lin = cell.A[a] + np.tensordot(delta, cell.B[a], 1)
                worst["E"] = max(worst["E"], np.linalg.norm(exact - lin, 2) / cell.E[a])
                C.append(lin)
            worst["top"] = max(worst["top"], np.linalg.norm(np.hstack(C), 2) / cell.top)
            Li = np.linalg.inv(np.linalg.cholesky(M))
            for w in rng.normal(size=(3, ur5.nv)):
                w /= np.linalg.norm(w)
                worst["rate"] = max(worst["rate"], np.linalg.norm(Li @ _dM(ur5, q, w) @ Li.T, 2) / cell.ell_W)
    for key, ratio in worst.items():
        assert ratio <= 1 + RTOL, f"{key}: {ratio}"
    # and the parts are used: the frame drift and the vertex maximum are met to within a factor of 3
    assert worst["rho"] > 1 / 3 and worst["top"] > 1 / 3


def test_the_run_of_the_demo_stays_inside_the_proven_constants(ur5, bounds):
    """The demo plant from the reference: every CRBA along the run is within the tube's proven bounds."""
    plant = pr.perturb_inertia(ur5, (0.8, 1.4), seed=0)
    ref = pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3)
    law = pr.SampledRobustTracking(ur5, 1e-3, -4.0, 4.0, pr.Uncertainty.from_scaling(ur5, (0.8, 1.4)))
    res = pr.simulate(plant, law, ref, v0=ref(0.0)[1], dt=1e-4, mode="zoh", control_rate=1000.0, duration=0.5,
                      gain_every=0)
    assert np.abs(res.e).max() < bounds.tube.width
    for q, v in zip(res.q[::10], res.v[::10]):
        M = _M(ur5, q)
        Li = np.linalg.inv(np.linalg.cholesky(M))
        assert np.linalg.eigvalsh(M)[-1] <= bounds.ell ** 2
        assert np.all(np.diag(np.linalg.inv(M)) <= bounds.m)
        assert np.linalg.norm(Li @ _dM(ur5, q, v) @ Li.T, 2) <= bounds.ell_W * np.linalg.norm(v) * (1 + RTOL)


def test_refusals_say_what_to_change(ur5, tube):
    with pytest.raises(IdentificationError, match=r"too wide for M̂'s variation .* pass a smaller half_width"):
        mass_bounds_over(ur5, tube, half_width=0.6)
    with pytest.raises(IdentificationError, match=r"would need at least \d+ cells .* pass a narrower tube"):
        mass_bounds_over(ur5, ConfigurationTube(tube.reference, tube.duration, width=0.5), half_width=0.02,
                         max_cells=100)
    with pytest.raises(pr.exceptions.InvalidParameterError, match="half_width must be > 0"):
        mass_bounds_over(ur5, tube, half_width=0.0)
