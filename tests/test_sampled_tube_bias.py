"""The bias-torque constants of the sampled-data certificate proven over a tube (pinrobust.sampled_tube.tube_constants):
the torus-wide Fourier constants against finite differences anywhere, and every proven constant against an
independent evaluation (the law's own ψ̄_N, Pinocchio's RNEA derivatives) at random points of the tube and of the
velocity ball |q̇| ≤ V̄, corners and the ball's surface included.

Tolerances: the oracle's central differences (step 1e-5 rad, 1e-4 for second differences) carry ~1e-6 relative
error on these smooth trigonometric polynomials, so derivative bounds are checked to 1e-4 relative; values (ψ̄_N
itself) to 1e-9."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr
from pinrobust.identification.region import _dependent_joints
from pinrobust.sampled_certificate import certify_sampled
from pinrobust.sampled_tube import _BiasExpansion, tube_constants

DURATION = 1 / 0.3  # one period of the reference
E_BAR, ED_BAR = 0.02, 0.1


@pytest.fixture(scope="module")
def setting(ur5):
    unc = pr.Uncertainty.from_scaling(ur5, (0.8, 1.4))
    ref = pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3)
    return unc, ref, tube_constants(ur5, unc, ref, DURATION, E_BAR, ED_BAR, half_width=0.05)


def _M(robot, q):
    M = pin.crba(robot.model, robot.model.createData(), q)
    return np.triu(M) + np.triu(M, 1).T


def _points(robot, ref, rng, count, Vbar):
    """Random (q, q̇) of the tube: q in the ball |q − yd(t)| ≤ Ē (a third on its sphere), |q̇| ≤ V̄ (a third on the
    sphere |q̇| = V̄)."""
    out = []
    for k in range(count):
        yd = np.asarray(ref(float(rng.uniform(0, DURATION)))[0])
        off = rng.normal(size=yd.size)
        off *= (1.0 if k % 3 == 0 else rng.uniform(0, 1) ** (1 / yd.size)) / np.linalg.norm(off)
        v = rng.normal(size=yd.size)
        v *= Vbar / np.linalg.norm(v) * (1.0 if k % 3 == 1 else rng.uniform(0, 1))
        out.append((yd + E_BAR * off, v))
    return out


def test_the_fourier_constants_bound_the_derivatives_anywhere(ur5, setting):
    unc = setting[0]
    dep = _dependent_joints(ur5)
    anchor = np.array(ur5.q0, dtype=float)
    W_a = np.linalg.inv(np.linalg.cholesky(_M(ur5, anchor)))
    ex = _BiasExpansion(ur5, unc.psi_n_bar, dep, anchor, W_a)
    rng = np.random.default_rng(2)
    worst = dict(G2=0.0, C1=0.0)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, ur5.nv)
        for a, l in enumerate(dep):
            for b, j in enumerate(dep):
                e_l, e_j = np.eye(ur5.nv)[l] * 1e-4, np.eye(ur5.nv)[j] * 1e-4
                G = lambda qq: W_a @ ex.parts(qq)[0]  # noqa: E731
                d2 = (G(q + e_l + e_j) - G(q + e_l - e_j) - G(q - e_l + e_j) + G(q - e_l - e_j)) / 4e-8
                worst["G2"] = max(worst["G2"], _ratio(np.linalg.norm(d2, axis=0), ex.K_G[:, a, b]))
            e_l = np.eye(ur5.nv)[l] * 1e-5
            dC = (np.einsum("ab,bijk->aijk", W_a, ex.parts(q + e_l)[1] - ex.parts(q - e_l)[1])) / 2e-5
            n = ur5.nv
            norms = np.array([np.linalg.norm(dC[..., k].reshape(n, -1), 2) for k in range(ex.K)])
            worst["C1"] = max(worst["C1"], _ratio(norms, ex.K_C1[:, a]))
    for key, ratio in worst.items():
        assert ratio <= 1 + 1e-4, f"{key}: {ratio}"
    # not vacuous: the bounds are sharp (measured 2026-12-25: G2 0.99993, C1 0.988 of their bound)
    assert min(worst.values()) > 0.5, worst


def _ratio(value: np.ndarray, bound: np.ndarray, atol: float = 1e-6) -> float:
    """``max (value − atol)⁺ / bound``: ≤ 1 + tol where the bound holds. ``atol`` is the finite differences' rounding
    (steps of 1e-4–1e-5 rad on torques of size ~10: ~1e-7), so a part whose bound is 0 or ~1e-15 (it does not depend on
    that angle) must show a difference within it; a 0/0 is not skipped, as ``max`` would skip a NaN."""
    excess = np.maximum(value - atol, 0.0)
    if np.any((bound <= 0) & (excess > 0)):
        raise AssertionError(f"a zero bound met by {value[bound <= 0].max():.3g}")
    pos = bound > 0
    return float((excess[pos] / bound[pos]).max()) if np.any(pos) else 0.0


def test_every_proven_constant_holds_at_random_tube_points(ur5, setting):
    unc, ref, tc = setting
    r0 = unc.r0
    m, d = ur5.model, ur5.model.createData()
    rng = np.random.default_rng(9)
    seen = dict(psi_hi=0.0, psi_lo=np.inf, Nq=0.0, Nv=0.0, pq=0.0, pv=0.0)
    for q, v in _points(ur5, ref, rng, 120, tc.V_bar):
        psi = unc.psi_n_bar_at(q, v) / (1 - r0)
        seen["psi_hi"], seen["psi_lo"] = max(seen["psi_hi"], psi), min(seen["psi_lo"], psi)
        Li = np.linalg.inv(np.linalg.cholesky(_M(ur5, q)))
        dq, dv, _ = pin.computeRNEADerivatives(m, d, q, v, np.zeros(ur5.nv))
        seen["Nq"] = max(seen["Nq"], np.linalg.norm(Li @ dq, 2))
        assert np.all(np.abs(pin.nonLinearEffects(m, d, q, v)) <= tc.N_abs * (1 + 1e-9))
        assert np.all(np.diag(_M(ur5, q)) <= tc.M_diag * (1 + 1e-9))
        seen["Nv"] = max(seen["Nv"], np.linalg.norm(Li @ dv @ Li.T, 2))
        # ψ_N's gradient by central differences (ψ̄_N is a maximum of smooth functions: a kink can only lower a
        # one-sided slope below the active function's)
        gq = np.array([(unc.psi_n_bar_at(q + 1e-5 * e, v) - unc.psi_n_bar_at(q - 1e-5 * e, v)) / 2e-5
                       for e in np.eye(ur5.nv)]) / (1 - r0)
        gv = np.array([(unc.psi_n_bar_at(q, v + 1e-5 * e) - unc.psi_n_bar_at(q, v - 1e-5 * e)) / 2e-5
                       for e in np.eye(ur5.nv)]) / (1 - r0)
        seen["pq"] = max(seen["pq"], np.linalg.norm(gq))
        seen["pv"] = max(seen["pv"], np.linalg.norm(Li @ gv))
    assert seen["psi_hi"] <= tc.psi_N_hat * (1 + 1e-9)
    assert seen["psi_lo"] >= tc.psi_N_check * (1 - 1e-9)
    assert seen["Nq"] <= tc.ell_Nq * (1 + 1e-4) and seen["Nv"] <= tc.ell_Nv * (1 + 1e-4)
    assert seen["pq"] <= tc.ell_psi_q * (1 + 1e-4) and seen["pv"] <= tc.ell_psi_v * (1 + 1e-4)
    # how much the proof gives up (measured 2026-12-24: ψ̂_N 1.2×, ψ̌_N 0.77×; the O(h) constants 4–10×, which the
    # certificate multiplies by h): the values must stay close, the derivative constants within an order of magnitude
    assert seen["psi_hi"] >= 0.7 * tc.psi_N_hat and seen["psi_lo"] <= 1.5 * tc.psi_N_check
    for key, bound in (("Nq", tc.ell_Nq), ("Nv", tc.ell_Nv), ("pq", tc.ell_psi_q), ("pv", tc.ell_psi_v)):
        assert seen[key] >= 0.05 * bound, f"{key}: {seen[key]:.3g} against {bound:.3g}"


def test_the_proven_certificate_holds_on_the_demo_design(ur5, setting):
    """With every constant proven over this (narrow) tube, C1–C6 hold at 1 kHz with −4 ± 4j poles; the box it gives
    is wider than the tube, so this tube alone does not close the tube condition (the study does, over a wider one)."""
    unc, ref, tc = setting
    cert = certify_sampled(tc, unc.r0, -4.0, 4.0, 1e-3)
    assert cert.holds, cert.failed
    assert tc.source.startswith("proven")
    assert not cert.admits(np.zeros(ur5.nv), 0.0, 0.0)  # |b∞| > Ē = 0.02


def test_refusals_name_what_is_missing(ur5, setting):
    unc, ref, _ = setting
    with pytest.raises(NotImplementedError, match="only Sinusoid provides them"):
        tube_constants(ur5, unc, pr.Setpoint(np.array(ur5.q0)), 1.0, E_BAR, ED_BAR)
    with pytest.raises(NotImplementedError, match="need ψ̄_N from Uncertainty.from_scaling"):
        tube_constants(ur5, pr.Uncertainty(0.3, 5.0), ref, 1.0, E_BAR, ED_BAR)
