"""A6 proven over the tube (§14 of docs/sampled-data-certificate-draft.md, :mod:`pinrobust.per_joint_tube`).

Each inequality of the proof is evaluated, per cell and at random points of the sets it is a statement about:

* (S) the reference's samples a cell meets give a box holding ``ÿd(t)`` and a radius holding ``|q̇|`` for every ``t``
  whose ``yd(t)`` can reach the cell (a 50 000-point grid of the span);
* (D) the first-order coefficients at the cell's centre equal an independent computation (per-body Pinocchio models,
  :class:`pinrobust.studies.per_joint.BodyParts`; rounding 1e-9) and their gradients match central differences
  (step 1e-6 rad: truncation ~1e-12 × the third derivative, plus rounding; tolerance 1e-5 relative);
* (F1) the first-order model's value at random (δ, Δ, a, q̇) of the cell's sets is at most the cell's ``first``;
* (R) the exact value minus the first-order model is at most the cell's whitened second-order remainder, and (R3)
  the exact second-order term is at most the cell's ``second`` and what is left at most its ``third``, at random
  points and at the cell's vertices (where Δ is largest); the Hessians at the centre match four-point differences;
* (A6) the proven constants bound the exact values (set maxima at each state, by BodyParts) at random states of the
  tube, at a hill-climbed worst state per joint, at the grid estimate's states, and along ZOH runs of vertex plants.

With them Theorem 3 is proven (``PerJointBound.proven``) and each of §13's steps is evaluated along those runs.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr
from certificate_checks import evaluate
from per_joint_checks import evaluate_per_joint
from pinrobust.exceptions import InvalidParameterError
from pinrobust.per_joint_certificate import refine_per_joint
from pinrobust.per_joint_tube import a6_cells, per_joint_constants
from pinrobust.studies.per_joint import BodyParts, _linear_box_max, grid_constants

pytestmark = pytest.mark.slow

H, SIGMA, OMEGA, SCALE, ETA = 1e-3, -4.0, 4.0, (0.8, 1.4), 0.05
REL = 1e-9  # rounding of the proof's floating-point evaluation against the independent one


@pytest.fixture(scope="module")
def proof(ur5):
    """The UR5 demo at 1 kHz: Theorem 2's certificate (proven tube), every A6 cell, and their aggregate."""
    unc = pr.Uncertainty.from_scaling(ur5, SCALE)
    ref = pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3, phase=math.pi / 2)
    law = pr.SampledRobustTracking(ur5, H, SIGMA, OMEGA, unc, phi_norm="exact")
    cert = law.certify(ref)
    assert cert is not None and cert.holds and cert.constants.source.startswith("proven")
    cells = list(a6_cells(ur5, unc, ref, cert, half_width=ETA))
    T0 = np.max([c.T0 for c in cells], axis=0)
    Tu = np.max([c.Tu for c in cells], axis=0)
    dW = max(c.ell_dW for c in cells)
    return dict(robot=ur5, unc=unc, ref=ref, law=law, cert=cert, cells=cells, T0=T0, Tu=Tu, dW=dW,
                parts=BodyParts(ur5))


@pytest.fixture(scope="module")
def theorem3(proof):
    """Theorem 3 proven on the law (``certify_per_joint``), as a user gets it."""
    bound = proof["law"].certify_per_joint(half_width=ETA)
    assert proof["law"].per_joint is bound
    return bound


def _exact(parts, robot, q, v, a, deltas=None):
    """At one state: the set's exact maxima of |e_iᵀM̂⁻¹(ΔM a + ΔN)| and |e_iᵀ(M a + N)|, and (over ``deltas``) of
    ‖[L⁻¹∂_jΔM L⁻ᵀ]_j‖ when given."""
    Mb, Tb = parts.at(q, v, a)
    Mh = Mb.sum(0)
    T0 = _linear_box_max(np.linalg.solve(Mh, Tb.T).T, SCALE[0] - 1, SCALE[1] - 1)
    Tu = _linear_box_max(Tb, *SCALE)
    dW = 0.0
    if deltas is not None:
        Li = np.linalg.inv(np.linalg.cholesky(Mh))
        _, _, dM = parts.derivatives(q, v)
        WM = np.einsum("ab,kbcj,dc->kajd", Li, dM, Li).reshape(parts.count, robot.nv, -1)
        dW = max(np.linalg.norm(np.tensordot(d, WM, 1), 2) for d in deltas)
    return T0, Tu, dW


def _tube_state(proof, rng, t=None):
    """A random state of the certificate's tube (box in q, ball in q̇), half of them on the boundary."""
    c, ref, robot = proof["cert"].constants, proof["ref"], proof["robot"]
    n = robot.nv
    t = rng.uniform(0, 1 / 0.3) if t is None else t
    yd, yv, ya = ref(t)
    e = rng.uniform(-1, 1, n) * c.E_box
    if rng.random() < 0.5:
        e = np.sign(e) * c.E_box
    ed = rng.normal(size=n)
    ed *= c.Ed_bar * (1.0 if rng.random() < 0.5 else rng.random()) / np.linalg.norm(ed)
    return t, yd - e, yv - ed, ya


def test_the_cells_reference_sets_hold_every_reachable_instant(proof):
    """(S): for every t of a fine grid whose yd(t) can reach a cell, ÿd(t) is in its box and |ẏd(t)| + Ē_d ≤ V_c."""
    c, ref = proof["cert"].constants, proof["ref"]
    ts = np.linspace(0, 1 / 0.3, 50_000)
    Y, V, A = (np.array(x) for x in zip(*(ref(float(t)) for t in ts)))
    checked = 0
    for cell in proof["cells"]:
        dep = cell.dep
        reach = np.all(np.abs(Y[:, dep] - cell.centre[dep]) <= cell.widths + c.E_box[dep], axis=1)
        if not reach.any():
            continue
        checked += 1
        assert np.all(A[reach] >= cell.a_lo) and np.all(A[reach] <= cell.a_hi)
        assert np.linalg.norm(V[reach], axis=1).max() + c.Ed_bar <= cell.V_c
    assert checked >= 0.9 * len(proof["cells"])


def _hessian_value(model, coef, D, a, v, n, K):
    """The exact second-order term ``½ Σ_lm Δ_lΔ_m Σ_k c_k ∂_l∂_m(Pτ_k)`` at ``(a, q̇)`` (§14 (R3)), per row."""
    HG, HM, HC = model[6:]
    d = len(D)
    H = (HG.reshape(d, d, n, K) + np.einsum("lmabk,b->lmak", HM.reshape(d, d, n, n, K), a)
         + np.einsum("lmaxyk,x,y->lmak", HC.reshape(d, d, n, n, n, K), v, v))
    return 0.5 * np.einsum("l,m,lmak,k->a", D, D, H, coef)


def _model_value(model, coef, D, a, v, n, K):
    """The first-order model ``Σ_k c_k [Pτ_k + Σ_l Δ_l ∂_l(Pτ_k)]`` at ``(a, q̇)`` (§14 (F1)), per row."""
    G, M, C, dG, dM, dC = model[:6]
    d = len(D)
    Gv = G.reshape(n, K) + np.einsum("l,lak->ak", D, dG.reshape(d, n, K))
    Mv = M.reshape(n, n, K) + np.einsum("l,lax->ax", D, dM.reshape(d, n, -1)).reshape(n, n, K)
    Cv = C.reshape(n, n, n, K) + np.einsum("l,lax->ax", D, dC.reshape(d, n, -1)).reshape(n, n, n, K)
    return np.einsum("k,ak->a", coef, Gv + np.einsum("abk,b->ak", Mv, a) + np.einsum("axyk,x,y->ak", Cv, v, v))


def _unit(n, j):
    out = np.zeros(n)
    out[j] = 1.0
    return out


def _checked_cells(proof):
    """The cells that set each joint's T⁰ and T^u, and a few others."""
    cells = proof["cells"]
    pick = {int(np.argmax([c.T0[i] for c in cells])) for i in range(6)}
    pick |= {int(np.argmax([c.Tu[i] for c in cells])) for i in range(6)}
    pick |= set(range(0, len(cells), max(len(cells) // 6, 1)))
    return [cells[i] for i in sorted(pick)]


def test_first_order_coefficients_are_the_exact_values_and_gradients_at_the_centre(proof):
    """(D): the Fourier evaluation against per-body Pinocchio models and central differences."""
    robot, parts = proof["robot"], proof["parts"]
    n = robot.nv
    for cell in _checked_cells(proof)[:4]:
        q = cell.centre
        zero = np.zeros(n)
        Mb, Gb = parts.at(q, zero, zero)
        Mh = Mb.sum(0)
        PG = cell.model0[0]
        np.testing.assert_allclose(PG, np.linalg.solve(Mh, Gb.T), rtol=0, atol=REL * np.abs(PG).max() + 1e-12)
        np.testing.assert_allclose(cell.modelu[0], Gb.T, rtol=0, atol=REL * np.abs(Gb).max() + 1e-12)
        PM = cell.model0[1].reshape(n, n, -1)
        np.testing.assert_allclose(PM, np.einsum("ab,kbc->ack", np.linalg.inv(Mh), Mb), rtol=0,
                                   atol=REL * np.abs(PM).max())
        step = 1e-6
        for li, j in enumerate(cell.dep):
            w = np.zeros(n)
            w[j] = step
            fd_P = []
            for sgn in (1, -1):
                Mb_s, Gb_s = parts.at(q + sgn * w, zero, zero)
                fd_P.append(np.linalg.solve(Mb_s.sum(0), Gb_s.T))
            fd = (fd_P[0] - fd_P[1]) / (2 * step)
            got = cell.model0[3][li]
            assert np.abs(got - fd).max() <= 1e-5 * max(np.abs(fd).max(), 1e-3), (j, np.abs(got - fd).max())
        # every Hessian (G, M and C parts; T⁰'s and T^u's) at a random (ÿd, q̇) of the cell, against the four-point
        # central difference of the per-body values (step 1e-3 rad: truncation ~1e-7 of the fourth derivative's scale,
        # rounding ~1e-16 |f| / 1e-6; tolerance 1e-4 of |H| + 1e-8 |f|)
        rng = np.random.default_rng(0)
        a = rng.uniform(cell.a_lo, cell.a_hi)
        v = rng.normal(size=n)
        v *= cell.V_c / np.linalg.norm(v)

        def both(qq):  # per body: M̂⁻¹ID_b and ID_b at (qq, v, a), (n, K) each
            Mb_s, Tb_s = parts.at(qq, v, a)
            return np.linalg.solve(Mb_s.sum(0), Tb_s.T), Tb_s.T

        step = 1e-3
        d, K = len(cell.dep), parts.count
        for model, which in ((cell.model0, 0), (cell.modelu, 1)):
            HG, HM, HC = model[6:]
            H = (HG.reshape(d, d, n, K) + np.einsum("lmabk,b->lmak", HM.reshape(d, d, n, n, K), a)
                 + np.einsum("lmaxyk,x,y->lmak", HC.reshape(d, d, n, n, n, K), v, v))
            scale = np.abs(both(q)[which]).max()
            for li, jl in enumerate(cell.dep):
                for mi, jm in enumerate(cell.dep):
                    el, em = _unit(n, jl) * step, _unit(n, jm) * step
                    fd = (both(q + el + em)[which] - both(q + el - em)[which] - both(q - el + em)[which]
                          + both(q - el - em)[which]) / (4 * step ** 2)
                    err = np.abs(H[li, mi] - fd).max()
                    assert err <= 1e-4 * np.abs(fd).max() + 1e-8 * scale, (which, li, mi, err)


def test_first_order_part_and_remainder_bound_the_exact_value_in_each_cell(proof):
    """(F1), (R) and (R3) at random points and at the cells' vertices, for T⁰ (P = M̂⁻¹, δ) and T^u (P = I, s)."""
    robot, parts = proof["robot"], proof["parts"]
    n, K = robot.nv, parts.count
    rng = np.random.default_rng(5)
    lo, hi = SCALE
    worst_f, worst_r, worst_3 = 0.0, 0.0, 0.0
    for cell in _checked_cells(proof):
        d = len(cell.dep)
        corners = list(itertools.product((-1.0, 1.0), repeat=d))
        for trial in range(24):
            sign = np.array(corners[trial % len(corners)]) if trial < 8 else rng.uniform(-1, 1, d)
            D = sign * cell.widths
            s = rng.choice(SCALE, K) if trial % 2 else rng.uniform(lo, hi, K)
            a = rng.uniform(cell.a_lo, cell.a_hi)
            v = rng.normal(size=n)
            v *= cell.V_c * (1.0 if trial % 3 else rng.random()) / np.linalg.norm(v)
            q = cell.centre.copy()
            q[cell.dep] += D
            Mb, Tb = parts.at(q, v, a)
            exact0 = np.linalg.solve(Mb.sum(0), Tb.T) @ (s - 1.0)
            exactu = Tb.T @ s
            for exact, model, coef, first, rem, white, second, third in (
                    (exact0, cell.model0, s - 1.0, cell.T0_first, cell.T0_remainder, cell.T0_whitened, cell.T0_second,
                     cell.T0_third),
                    (exactu, cell.modelu, s, cell.Tu_first, cell.Tu_remainder, cell.Tu_whitened, cell.Tu_second,
                     cell.Tu_third)):
                lin = _model_value(model, coef, D, a, v, n, K)
                quad = _hessian_value(model, coef, D, a, v, n, K)
                assert np.all(np.abs(lin) <= first * (1 + REL) + 1e-12), ("F1", cell.centre, np.abs(lin) / first)
                assert np.all(rem <= white) and np.all(rem <= second + third)  # the smaller of (R) and (R3)
                assert np.all(np.abs(exact - lin) <= white * (1 + REL) + 1e-9), ("R", np.abs(exact - lin) / white)
                assert np.all(np.abs(quad) <= second * (1 + REL) + 1e-12), ("R3 second", np.abs(quad) / second)
                assert np.all(np.abs(exact - lin - quad) <= third * (1 + REL) + 1e-9), (
                    "R3 third", np.abs(exact - lin - quad) / third)
                worst_3 = max(worst_3, float(np.max(np.abs(exact - lin - quad) / third)))
                worst_f = max(worst_f, float(np.max(np.abs(lin) / first)))
                worst_r = max(worst_r, float(np.max(np.abs(exact - lin) / rem)))
    print(f"\nworst |first-order| / first {worst_f:.3f}, worst |exact − first order| / remainder {worst_r:.3g}, "
          f"worst |exact − second order| / third-order remainder {worst_3:.3g}")
    assert worst_f > 0.5, "the first-order part's maximum is reached, roughly, at vertices: not vacuous"


def test_proven_constants_bound_the_exact_values_over_the_tube(proof):
    """(A6) at random tube states (half on the boundary), and at the grid estimate's own states: every joint."""
    robot, parts = proof["robot"], proof["parts"]
    rng = np.random.default_rng(17)
    deltas = np.array(list(itertools.product((SCALE[0] - 1, SCALE[1] - 1), repeat=parts.count)))
    seen0, seenu, seenw = np.zeros(6), np.zeros(6), 0.0
    for k in range(60):
        _, q, v, a = _tube_state(proof, rng)
        T0, Tu, dW = _exact(parts, robot, q, v, a, deltas if k < 6 else None)
        seen0, seenu, seenw = np.maximum(seen0, T0), np.maximum(seenu, Tu), max(seenw, dW)
    assert np.all(seen0 <= proof["T0"]) and np.all(seenu <= proof["Tu"]) and seenw <= proof["dW"]
    grid = grid_constants(robot, SCALE, proof["ref"], proof["cert"], times=24, errors=3)
    assert np.all(grid.T0 <= proof["T0"]) and np.all(grid.Tu <= proof["Tu"]) and grid.ell_dW <= proof["dW"]
    print(f"\nproven / grid estimate: T⁰ {np.round(proof['T0'] / grid.T0, 2)}, T^u {np.round(proof['Tu'] / grid.Tu, 2)}")


def test_proven_constants_bound_a_hill_climbed_worst_state_per_joint(proof):
    """(A6) against an adversary: per joint, a random search inside the tube that raises that joint's T⁰."""
    robot, parts, c = proof["robot"], proof["parts"], proof["cert"].constants
    rng = np.random.default_rng(23)
    n = robot.nv
    for i in range(n):
        best, state = -1.0, None
        for _ in range(30):
            t, q, v, a = _tube_state(proof, rng)
            val = _exact(parts, robot, q, v, a)[0][i]
            if val > best:
                best, state = val, (t, proof["ref"](t)[0] - q, proof["ref"](t)[1] - v)
        t, e, ed = state
        for step in range(60):
            scale = 0.3 * 0.95 ** step
            t2 = t + rng.normal(0, 0.05 * scale)
            e2 = np.clip(e + rng.normal(0, scale, n) * c.E_box, -c.E_box, c.E_box)
            ed2 = ed + rng.normal(0, scale * c.Ed_bar, n)
            ed2 *= min(1.0, c.Ed_bar / np.linalg.norm(ed2))
            yd, yv, ya = proof["ref"](t2)
            val = _exact(parts, robot, yd - e2, yv - ed2, ya)[0][i]
            if val > best:
                best, t, e, ed = val, t2, e2, ed2
        assert best <= proof["T0"][i], (i, best, proof["T0"][i])
        print(f"joint {i + 1}: hill-climbed T⁰ {best:.4g} against proven {proof['T0'][i]:.4g}")


def test_theorem_3_is_proven_and_every_step_holds_along_zoh_runs_of_vertex_plants(proof, theorem3):
    """Theorem 3 on the proven A6: `proven`, the 1 kHz numbers, and §13's steps with A6 itself along runs."""
    robot, unc, ref, law, cert = (proof[k] for k in ("robot", "unc", "ref", "law", "cert"))
    pj = theorem3
    np.testing.assert_array_equal(pj.constants.T0, proof["T0"])  # the law's proof is the cells' maximum
    assert pj.constants.Tu is not None and np.array_equal(pj.constants.Tu, proof["Tu"])
    assert pj.holds and pj.proven and pj.certificate is cert
    assert pj.ultimate.max() <= 0.02 and pj.ultimate.max() < 0.2 * cert.ultimate.max()
    comp = pj.comparison(pj.start_Z(0.0), np.zeros(6), 2000)
    torque = np.max([np.minimum(cert.torque_bound(), pj.torque_bound(Z)) for Z in comp["Z"]], axis=0)
    np.testing.assert_allclose(pj.run_torque_bound(pj.start_Z(0.0)), torque, rtol=1e-12)  # max(Z̄_0, Z∞) is the top
    limits = np.asarray(robot.model.effortLimit)
    assert np.all(torque <= limits) and not np.all(cert.torque_bound() <= limits), (torque, limits)
    parts = proof["parts"]
    for scale in ([1.4] * 6, [0.8, 1.4, 1.4, 0.8, 0.8, 1.4]):
        plant = pr.perturb_inertia(robot, scale=scale)
        res = pr.simulate(plant, law, ref, v0=ref(0.0)[1], dt=1e-4, mode="zoh", control_rate=1 / H, duration=0.3,
                          gain_every=0)
        assert res.stopped is None
        rep2 = evaluate(robot, plant, unc, ref, res, SIGMA, OMEGA, H)
        assert not rep2.failures()
        rep = evaluate_per_joint(robot, plant, ref, res, cert, pj.constants)
        assert not rep.failures(), rep.failures()
        assert rep.periods >= 299
        for j in range(0, len(res.t), 25):  # A6 at the run's own states and reference
            T0, Tu, _ = _exact(parts, robot, res.q[j], res.v[j], ref(res.t[j])[2])
            assert np.all(T0 <= proof["T0"]) and np.all(Tu <= proof["Tu"])


def test_bad_input_says_what_was_wrong(proof):
    robot, unc, ref, cert = (proof[k] for k in ("robot", "unc", "ref", "cert"))
    measured = dataclasses.replace(cert, constants=dataclasses.replace(cert.constants, source="run maxima"))
    with pytest.raises(InvalidParameterError, match="these tube constants are 'run maxima': certify the law"):
        per_joint_constants(robot, unc, ref, measured)
    other = pr.Sinusoid(np.array(robot.q0), 0.3, 0.3, phase=math.pi / 2)
    with pytest.raises(InvalidParameterError, match="proven along another reference"):
        per_joint_constants(robot, unc, other, cert)
    with pytest.raises(InvalidParameterError, match="half_width must be"):
        per_joint_constants(robot, unc, ref, cert, half_width=0.0)
    constant = pr.Uncertainty(r0=0.3, psi_n_bar=5.0)
    with pytest.raises(NotImplementedError, match="need a scaling set"):
        per_joint_constants(robot, constant, ref, cert)
    narrower = pr.Uncertainty.from_scaling(robot, (0.9, 1.2))
    with pytest.raises(InvalidParameterError, match=r"proven for another uncertainty set \(r0 = 0\.4, this one's 0\.2"):
        per_joint_constants(robot, narrower, ref, cert)
    with pytest.raises(InvalidParameterError, match="has none"):
        per_joint_constants(robot, unc, ref, dataclasses.replace(cert, reference=None))


def _zoh(proof, plant, **kw):
    ref = proof["ref"]
    return pr.simulate(plant, proof["law"], ref, v0=ref(0.0)[1], dt=1e-4, mode="zoh", control_rate=1 / H,
                       duration=1.0, gain_every=0, **kw)


def test_simulate_checks_a_run_against_theorem_3_and_its_torque_bound(proof, theorem3):
    """With Theorem 3 proven, a ZOH run's per-joint bound is min(b_i(t), b̃_i(t)) and its torque bound decides whether
    the URDF's effort limits let a certificate apply (Theorem 2's alone exceeds the shoulder's: no verdict)."""
    law, cert = proof["law"], proof["cert"]
    plant = pr.perturb_inertia(proof["robot"], scale=[0.8, 1.4, 1.4, 0.8, 0.8, 1.4])
    res = _zoh(proof, plant, torque_limit="effort")
    assert res.verdict == "held" and res.per_joint is theorem3 and res.certificate is cert
    assert res.max_joint_bound == pytest.approx(theorem3.ultimate.max()) and res.max_joint_bound < 0.02
    b2 = cert.bound(res.t, res.e[0])
    assert np.all(res.component_bound <= b2) and np.any(res.component_bound < 0.5 * b2)
    assert 0.1 < res.max_component_ratio <= 1.0  # the per-joint bound is met and not vacuous on this plant
    kept = law.per_joint
    try:
        law.per_joint = None  # Theorem 2 alone: its torque bound exceeds the shoulder's limit
        res2 = _zoh(proof, plant, torque_limit="effort")
        assert res2.verdict == "n/a" and "exceeds the effort limit 150 N·m on joint 2" in res2.why_no_certificate
        # a per-joint bound that is too small (as if A6 were wrong) is caught: the verdict says violated
        small = dataclasses.replace(theorem3.constants, T0=theorem3.constants.T0 * 1e-3)
        law.per_joint = refine_per_joint(cert, small)
        assert law.per_joint.proven
        assert _zoh(proof, plant).verdict == "violated"
    finally:
        law.per_joint = kept


def test_theorem_3_checks_only_runs_of_plants_of_its_set(proof, theorem3, caplog):
    """A6 is proven over the scaling set with no friction or external torque: a plant outside it (a factor 1.5, or
    the set's plant with viscous friction, both within Theorem 2's monitored bounds or not) is checked against Theorem
    2's bounds only, and the log says why."""
    from pinrobust.per_joint_tube import plant_outside_set

    robot, unc = proof["robot"], proof["unc"]
    inside = pr.perturb_inertia(robot, scale=[0.8, 1.4, 1.0, 1.2, 0.9, 1.4])
    assert plant_outside_set(robot, inside, unc) == ""
    assert "outside the set's [0.8, 1.4]" in plant_outside_set(robot, pr.perturb_inertia(robot, scale=1.5), unc)
    shifted = robot.copy()
    shifted.model.inertias[3] = pr.perturb_inertia(robot, scale=1.1).model.inertias[3]
    shifted.model.inertias[3].lever = shifted.model.inertias[3].lever + np.array([0.01, 0.0, 0.0])
    assert "not a scaling of the model's" in plant_outside_set(robot, shifted, unc)
    with caplog.at_level("WARNING", logger="pinrobust.simulation"):
        res = _zoh(proof, pr.TruePlant(inside.robot, viscous=np.full(6, 0.05)))
    assert res.per_joint is None and res.certificate is proven_cert(proof)
    assert "friction or an external torque" in caplog.text
    res = _zoh(proof, inside)
    assert res.per_joint is theorem3
    with pytest.raises(InvalidParameterError, match=r"TruePlant's robot must be a pinrobust Robot, got TruePlant "
                                                    r"\(a TruePlant already: pass its \.robot"):
        pr.TruePlant(inside, viscous=np.full(6, 0.05))


def proven_cert(proof):
    return proof["cert"]


def test_certify_per_joint_refuses_what_theorem_3_does_not_cover(proof):
    robot, unc, ref = proof["robot"], proof["unc"], proof["ref"]
    law = pr.SampledRobustTracking(robot, H, SIGMA, OMEGA, unc, phi_norm="exact")
    with pytest.raises(InvalidParameterError, match=r"refines a certificate that holds: call certify\(reference\) first"):
        law.certify_per_joint()
    law.certificate, law._noise = proof["cert"], (1e-3, 0.0)  # as certify(ref, velocity_noise=1e-3) would leave it
    with pytest.raises(InvalidParameterError, match="assumes exact measurements"):
        law.certify_per_joint()
    # a new certificate drops the Theorem 3 that refined the old one
    c = proof["cert"].constants
    law.per_joint = object()
    assert law.certify(ref, E_bar=c.E_box, Ed_bar=c.Ed_bar) is not None and law.per_joint is None


def test_armature_is_in_the_nominal_inertia_and_the_true_torque_but_not_scaled(proof):
    """A model with rotor inertia (armature, not a body's, so not scaled): on the first cells of its cover, the exact
    set maxima — from the vertex plants' own RNEA, an independent path — stay within each cell's T⁰ and T^u, and
    within first-order part + remainder of the cell's model (which carries the armature only in T^u's β)."""
    robot = pr.load_robot("ur5")  # a fresh model: the session's ur5 is shared
    robot.model.armature = np.array([0.4, 0.4, 0.2, 0.04, 0.04, 0.04])
    unc = pr.Uncertainty.from_scaling(robot, SCALE)
    ref = pr.Sinusoid(np.array(robot.q0), 0.3, 0.3, phase=math.pi / 2)
    law = pr.SampledRobustTracking(robot, H, SIGMA, OMEGA, unc, phi_norm="exact")
    c = proof["cert"].constants
    cert = law.certify(ref, E_bar=c.E_box, Ed_bar=c.Ed_bar)  # a given tube: one proof, enough for A6's cover
    assert cert.constants.source.startswith("proven")
    vertices = list(itertools.product(SCALE, repeat=6))
    plants = [pr.perturb_inertia(robot, scale=list(s)) for s in vertices]
    assert np.allclose(plants[0].model.armature, robot.model.armature)  # the plants keep the (unscaled) armature
    datas = [p.model.createData() for p in plants]
    mn, dn = robot.model, robot.model.createData()
    rng = np.random.default_rng(3)
    checked = 0
    for cell in itertools.islice(a6_cells(robot, unc, ref, cert, half_width=ETA), 0, 40, 8):
        for _ in range(4):
            q = cell.centre.copy()
            q[cell.dep] += rng.uniform(-1, 1, len(cell.dep)) * cell.widths
            a = rng.uniform(cell.a_lo, cell.a_hi)
            v = rng.normal(size=6)
            v *= cell.V_c / np.linalg.norm(v)
            nominal = pin.rnea(mn, dn, q, v, a).copy()
            Mh = pin.crba(mn, dn, q)
            Mh = np.triu(Mh) + np.triu(Mh, 1).T
            true = np.array([pin.rnea(p.model, d, q, v, a) for p, d in zip(plants, datas)])
            T0 = np.abs(np.linalg.solve(Mh, (true - nominal).T)).max(axis=1)
            Tu = np.abs(true).max(axis=0)
            assert np.all(T0 <= cell.T0) and np.all(Tu <= cell.Tu), (T0 / cell.T0, Tu / cell.Tu)
            D = q[cell.dep] - cell.centre[cell.dep]
            k = int(rng.integers(len(vertices)))
            s = np.array(vertices[k])
            lin_u = _model_value(cell.modelu, s, D, a, v, 6, 6) + robot.model.armature * a
            assert np.all(np.abs(true[k] - lin_u) <= cell.Tu_remainder * (1 + REL) + 1e-9)
            lin_0 = _model_value(cell.model0, s - 1.0, D, a, v, 6, 6)
            assert np.all(np.abs(np.linalg.solve(Mh, true[k] - nominal) - lin_0) <= cell.T0_remainder * (1 + REL) + 1e-9)
            checked += 1
    assert checked == 20


def test_the_tuner_checks_torque_on_theorem_3_when_asked(proof):
    """`tune_sampled(per_joint=True)` at 1 kHz: σ = −4, whose Theorem 2 torque bound exceeds the shoulder's limit
    (not admissible on it), is admissible on Theorem 3's; the candidate says its numbers are Theorem 3's, and the
    chosen law carries the proven bound. Noise arguments are refused with it."""
    robot, unc, ref, cert = proof["robot"], proof["unc"], proof["ref"], proof["cert"]
    limits = np.asarray(robot.model.effortLimit)
    assert cert.torque_excess(limits)  # Theorem 2 alone: 166 > 150 N·m on joint 2
    lines = []
    tune = pr.tune_sampled(robot, 1 / H, ref, unc, sigmas=(-4.0,), per_joint=True, log=lines.append)
    (cand,) = tune.candidates
    assert cand.admissible and cand.per_joint and tune.sigma == -4.0
    assert np.all(cand.torque_bound <= limits) and cand.torque_ratio < 1
    assert tune.law.per_joint is not None and tune.law.per_joint.proven
    np.testing.assert_allclose(cand.ultimate, tune.law.per_joint.ultimate)
    assert cand.ultimate.max() < 0.02 and "max ẽ_i∞" in lines[0] and "admissible" in lines[0]
    with pytest.raises(InvalidParameterError, match="per_joint \\(Theorem 3\\) assumes exact measurements"):
        pr.tune_sampled(robot, 1 / H, ref, unc, sigmas=(-4.0,), per_joint=True, position_noise=1e-5)


def test_c7_is_checked_before_a6_is_proven(ur5):
    """Theorem 3's C7 (no step in the box saturates) needs only Theorem 2's certificate: on × [0.8, 1.3] at 2 kHz it
    fails (the smaller set's robust radius floor ψ̌_N/γ is below X∞/h), and certify_per_joint says so at once without
    proving A6; the law keeps no per-joint bound."""
    unc = pr.Uncertainty.from_scaling(ur5, (0.8, 1.3))
    ref = pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3, phase=math.pi / 2)
    law = pr.SampledRobustTracking(ur5, 5e-4, SIGMA, OMEGA, unc, phi_norm="exact")
    assert law.certify(ref).holds
    bound = law.certify_per_joint()
    assert bound.failed == ["C7"] and not bound.proven and law.per_joint is None
    assert bound.constants.source.startswith("not proven (Theorem 3's C7 fails")
    lhs, rhs = bound.conditions["C7"]
    assert lhs > rhs
