"""The bias-torque constants of the sampled-data certificate proven over a tube (pinrobust.sampled_tube.tube_constants):
the torus-wide Fourier constants against finite differences anywhere, and every proven constant against an
independent evaluation (the law's own ψ̄_N, Pinocchio's RNEA derivatives) at random points of the tube and of the
velocity ball |q̇| ≤ V̄, corners and the ball's surface included.

Tolerances: the oracle's central differences (step 1e-5 rad, 1e-4 for second differences) carry ~1e-6 relative
error on these smooth trigonometric polynomials, so derivative bounds are checked to 1e-4 relative; values (ψ̄_N
itself) to 1e-9."""

from __future__ import annotations

import dataclasses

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


#: A box tube (per-joint radii, 2-norm 0.088 rad): narrow on the heavy joints, wide on the light wrist's last joint.
E_BOX = np.array([0.005, 0.01, 0.02, 0.02, 0.02, 0.08])


@pytest.fixture(scope="module")
def box_setting(ur5, setting):
    unc, ref, _ = setting
    return unc, ref, tube_constants(ur5, unc, ref, DURATION, E_BOX, ED_BAR, half_width=0.05)


def _M(robot, q):
    M = pin.crba(robot.model, robot.model.createData(), q)
    return np.triu(M) + np.triu(M, 1).T


def _points(robot, ref, rng, count, Vbar, box=None):
    """Random (q, q̇) of the tube: q in the ball |q − yd(t)| ≤ Ē (a third on its sphere), or with ``box`` in the box
    |q_i − yd_i(t)| ≤ Ē_i (a third at its corners); |q̇| ≤ V̄ (a third on the sphere |q̇| = V̄)."""
    out = []
    for k in range(count):
        yd = np.asarray(ref(float(rng.uniform(0, DURATION)))[0])
        if box is None:
            off = rng.normal(size=yd.size)
            off *= E_BAR * (1.0 if k % 3 == 0 else rng.uniform(0, 1) ** (1 / yd.size)) / np.linalg.norm(off)
        else:
            off = box * (rng.choice((-1.0, 1.0), yd.size) if k % 3 == 0 else rng.uniform(-1, 1, yd.size))
        v = rng.normal(size=yd.size)
        v *= Vbar / np.linalg.norm(v) * (1.0 if k % 3 == 1 else rng.uniform(0, 1))
        out.append((yd + off, v))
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


@pytest.mark.parametrize("shape", ["ball", "box"])
def test_every_proven_constant_holds_at_random_tube_points(ur5, setting, box_setting, shape):
    """Both tube shapes: the ball |q − yd| ≤ 0.02 rad and the box E_BOX (whose corners reach 0.088 rad: a wider set,
    covered by its own cells)."""
    unc, ref, tc = setting if shape == "ball" else box_setting
    assert (tc.E_box is None) == (shape == "ball")
    r0 = unc.r0
    m, d = ur5.model, ur5.model.createData()
    rng = np.random.default_rng(9)
    seen = dict(psi_hi=0.0, psi_lo=np.inf, Nq=0.0, Nv=0.0, pq=0.0, pv=0.0)
    for q, v in _points(ur5, ref, rng, 120, tc.V_bar, None if shape == "ball" else E_BOX):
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


def test_a_box_tube_is_per_joint_in_the_certificate(ur5, setting, box_setting):
    """TubeConstants.E_box: E_bar is its 2-norm (where the certificate bounds |e|); TC∞ is per joint, so a start
    whose error reaches a joint's radius is not admitted even where the 2-norm has room; and the box's constants over
    the wide last joint are no larger than the ball's of the same 2-norm would allow (M̂ and ψ̄_N do not depend on
    that joint)."""
    unc, ref, tc = box_setting
    assert tc.E_bar == pytest.approx(np.linalg.norm(E_BOX), rel=1e-12) and np.all(tc.E_box == E_BOX)
    cert = certify_sampled(tc, unc.r0, -4.0, 4.0, 1e-4, mass_bounds=unc.mass_interval)
    assert cert.holds and np.all(cert.ultimate < E_BOX)
    assert cert.admits(np.zeros(ur5.nv), 0.0, 0.0)
    e0 = np.zeros(ur5.nv)
    e0[0] = 1.01 * E_BOX[0]  # over joint 1's radius, while |e0| is far below |E_BOX|
    assert np.linalg.norm(np.maximum(e0, cert.ultimate)) < tc.E_bar and not cert.admits(e0, 0.0, 0.0)
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"E_bar must be ≥ \|E_box\|₂"):
        dataclasses.replace(tc, E_bar=0.08)
    assert dataclasses.replace(tc, E_bar=0.1).E_bar == 0.1  # a larger Ē only enlarges Û: conservative, accepted
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"E_bar must be a radius > 0 \[rad\] or 6 per-joint"):
        tube_constants(ur5, unc, ref, DURATION, E_BOX[:3], ED_BAR)
