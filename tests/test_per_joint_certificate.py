"""Theorem 3 (§13 of docs/sampled-data-certificate-draft.md), step by step along runs, and its formulas.

Each labelled identity (E5, E6, the unsaturated law of C7) and inequality (I28–I36, C7, C10, C11) is evaluated at
every control period — and at every integrator sub-step where it is a statement about ``t ∈ [t_k, t_k + h]`` — of
short ZOH runs of :class:`pinrobust.SampledRobustTracking` (UR5, the light-wrist UR10, the Panda, TALOS's arm and the
planar arm; 1 kHz, RK4 at dt = 1e-4 s, σ = −4, ω = 4) that start
at rest on the reference (inside Theorem 2's box), see :mod:`per_joint_checks`. Theorem 2's constants (A5) are the
run's maxima (:func:`certificate_checks.evaluate`) and A6's too (:func:`per_joint_checks.run_constants`, the run's
own plant): this checks the proof's steps, not the constants (gap G9). Slacks as in certificate_checks
(``lhs ≤ rhs(1 + 1e-6) + 1e-12``); E5 carries Simpson's error estimate, E6 rounding (1e-9 of |u|).
The cases are the extremes of the declared set — every vertex plant tried is one — and a torque error of the
largest constant size A2 admits on the light wrist, where Theorem 3 differs most from Theorem 2.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import pinrobust as pr
from certificate_checks import evaluate
from per_joint_checks import evaluate_per_joint, run_constants
from pinrobust.exceptions import InvalidParameterError
from pinrobust.per_joint_certificate import PerJointConstants, refine_per_joint
from pinrobust.sampled_certificate import TubeConstants, certify_sampled
from pinrobust.studies.per_joint import BodyParts, _linear_box_max

H, DT, SIGMA, OMEGA = 1e-3, 1e-4, -4.0, 4.0
SCALE = (0.8, 1.4)
LABELS = ["C7", "C10", "C11", "E5 ", "E6 ", "I28", "I29", "I30", "I31", "I32", "I33", "I34 |s_k", "I34 sup", "I35",
          "I36 Z", "Theorem 3 transient"]


@pytest.fixture(scope="module")
def setting(ur5):
    unc = pr.Uncertainty.from_scaling(ur5, SCALE)
    ref = pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3, phase=math.pi / 2)  # at rest at t = 0
    return ur5, unc, ref


def _wrist(torque):
    def d(t, q, v):
        out = np.zeros(q.shape[0])
        out[5] = torque(t)
        return out
    return d


CASES = {
    "vertex1.4": lambda r: (pr.perturb_inertia(r, scale=1.4), None, 0.0),
    "vertex0.8": lambda r: (pr.perturb_inertia(r, scale=0.8), None, 0.0),
    "vertex-mixed": lambda r: (pr.perturb_inertia(r, scale=[1.4, 0.8, 0.8, 0.8, 0.8, 1.4]), None, 0.0),
    "vertex-shoulder": lambda r: (pr.perturb_inertia(r, scale=[1.4, 1.4, 0.8, 0.8, 0.8, 0.8]), None, 0.0),
    # a constant wrist torque error of 1 N·m on the exact plant: |L⁻¹D| = √(M̂⁻¹)_66 ≈ 8.2 ≤ ψ̄_N along the run (A2)
    "wrist-constant": lambda r: (r, _wrist(lambda t: 1.0), 0.0),
    # a slowly varying one (its rate enters ℓ_ΔNt) with the boundary layer θ = 1 ms
    "wrist-sine-layer": lambda r: (r, _wrist(lambda t: 0.8 * math.sin(2 * math.pi * 2.0 * t)), 1e-3),
}

_reports: dict = {}


def _checked(robot, unc, ref, plant, name, dist=None, layer=0.0):
    """A 0.3 s ZOH run at 1 kHz from rest on the reference, Theorem 2's steps (run maxima) asserted to hold first, then
    §13's evaluated with A6 from the run; every label must be evaluated and hold."""
    law = pr.SampledRobustTracking(robot, H, SIGMA, OMEGA, unc, theta=layer)
    res = pr.simulate(plant, law, ref, v0=ref(0.0)[1], dt=DT, mode="zoh", control_rate=1 / H, duration=0.3,
                      disturbance=dist, gain_every=0)
    assert res.stopped is None and res.assumptions_held, f"{name}: the declared bounds must hold"
    rep2 = evaluate(robot, plant, unc, ref, res, SIGMA, OMEGA, H, disturbance=dist, layer=layer)
    assert not rep2.failures(), f"{name}: Theorem 2's steps must hold first: {rep2.failures()}"
    consts = run_constants(robot, plant, ref, res, disturbance=dist)
    rep = evaluate_per_joint(robot, plant, ref, res, rep2.certificate, consts, disturbance=dist)
    print(f"\n[{name}] {rep.periods} periods\n{rep.table()}")
    for label in LABELS:
        assert any(k.startswith(label) for k in rep.items), f"{name}: {label} was not evaluated"
    assert not rep.failures(), f"{name}: {rep.failures()}"
    return rep


def _report(setting, name):
    if name not in _reports:
        robot, unc, ref = setting
        plant, dist, layer = CASES[name](robot)
        _reports[name] = _checked(robot, unc, ref, plant, name, dist, layer)
    return _reports[name]


@pytest.mark.parametrize("name", list(CASES))
def test_every_labelled_step_of_theorem_3_holds_along_the_run(setting, name):
    rep = _report(setting, name)  # every label evaluated and held (_checked)
    # with the run's own constants the per-joint steps are near-equalities (0.95–0.99 measured): not vacuous
    worst = {k: w.ratio for k, w in rep.items.items() if w.kind == "ineq"}
    assert max(v for k, v in worst.items() if k.startswith("I34")) > 0.9
    assert worst["I35 |u_k,i| <= T^u_i + ... + alpha sqrt(M_ii) Z_k"] > 0.9


def test_theorem_3_is_sharper_than_theorem_2_on_the_light_wrist(setting):
    rep = _report(setting, "wrist-constant")
    pb, cert = rep.per_joint, rep.certificate
    assert pb.ultimate[5] < 0.5 * cert.ultimate[5], (pb.ultimate, cert.ultimate)
    # and the run's wrist error uses a sizable share of Theorem 3's bound (the constant error is its worst case)
    res_e = max(w.ratio for k, w in rep.items.items() if k.startswith("Theorem 3 transient"))
    assert res_e > 0.5


def test_a_too_small_constant_is_detected(setting):
    """Halving T⁰ (the per-joint model error) must break the per-joint steps: the checks can fail."""
    robot, unc, ref = setting
    plant, dist, layer = CASES["vertex-shoulder"](robot)
    law = pr.SampledRobustTracking(robot, H, SIGMA, OMEGA, unc)
    res = pr.simulate(plant, law, ref, v0=ref(0.0)[1], dt=DT, mode="zoh", control_rate=1 / H, duration=0.3,
                      gain_every=0)
    rep2 = evaluate(robot, plant, unc, ref, res, SIGMA, OMEGA, H)
    good = run_constants(robot, plant, ref, res)
    bad = PerJointConstants(T0=0.5 * good.T0, Tu=good.Tu, ell_dW=good.ell_dW, ell_dNq=good.ell_dNq,
                            ell_dNv=good.ell_dNv, source="run maxima")
    failed = evaluate_per_joint(robot, plant, ref, res, rep2.certificate, bad).failures()
    assert any(f.startswith(("I34", "Theorem 3 transient")) for f in failed), failed


def _cert(**kw):
    base = dict(E_bar=0.1, Ed_bar=0.8, V_d=0.6, A=2.6, J=5.0, ell=2.2, m=np.array([0.3, 1.0, 6.5, 7.8, 4.4, 66.6]),
                ell_W=1.1, ell_Nq=105.0, ell_Nv=5.7, psi_N_hat=29.0, psi_N_check=14.6, ell_psi_q=50.0,
                ell_psi_v=5.0, ell_psi_t=10.0, M_diag=np.array([4.5, 4.2, 0.9, 0.26, 0.27, 0.018]),
                N_abs=np.array([17.0, 75.0, 23.0, 4.5, 4.4, 1.2]))
    base.update(kw)
    return certify_sampled(TubeConstants(**base), 0.4, SIGMA, OMEGA, H, mass_bounds=(0.2, 0.4))


def _pj(**kw):
    base = dict(T0=np.array([0.35, 11.0, 24.0, 15.0, 0.4, 2.6]), ell_dW=0.41, ell_dNq=8.4, ell_dNv=0.52,
                Tu=np.array([7.6, 86.0, 23.0, 1.0, 0.33, 0.11]))
    base.update(kw)
    return PerJointConstants(**base)


def test_theorem_3_formulas_reduce_to_the_leading_order_bound():
    cert = _cert()
    assert cert.holds, cert.failed
    pb = refine_per_joint(cert, _pj())
    assert pb.holds, pb.describe()
    # leading order: ẽ_i∞ ≈ [hT_i + √m_i(1 + βλp⁺)Z∞ + O(h²)]/|σ|, and Z∞ = g d₀/(1 − g(λ_u + d₁))
    v = pb.values
    Z = pb.Z_inf
    assert Z == pytest.approx(v["g"] * v["d0"] / (1 - v["g"] * (v["lam_u"] + v["d1"])))
    assert pb.next_Z(Z) == pytest.approx(Z, rel=1e-12)  # the fixed point of Lemma 8's comparison
    lead = (H * v["T"] + np.sqrt(cert.constants.m) * (1 + v["beta"] * v["p_plus"]) * Z) / abs(SIGMA)
    assert np.all(pb.ultimate >= lead * (1 - 1e-12))
    assert np.all(pb.ultimate <= lead + np.sqrt(cert.constants.m) * 2e-3)  # the O(h) in-period terms are small
    # never above Theorem 2's bound, and far below it on the light wrist
    assert np.all(pb.ultimate <= cert.ultimate) and pb.ultimate[5] < 0.2 * cert.ultimate[5]
    # the comparison from rest on the reference converges to the fixed point
    comp = pb.comparison(pb.start_Z(0.0), np.zeros(6), 6000)  # b converges like e^{−|σ|t}: 6 s
    assert comp["Z"][-1] == pytest.approx(Z, rel=1e-9)
    assert comp["b"][-1] == pytest.approx(pb.S_hat(Z) / abs(SIGMA), rel=1e-3)


def test_d_z_is_affine_in_z_so_two_points_give_d0_and_d1():
    pb = refine_per_joint(_cert(), _pj())
    for Z in (0.0, 1e-3, 0.37):
        assert pb.rates(Z)["D_Z"] == pytest.approx(pb.values["d0"] + pb.values["d1"] * Z, rel=1e-12, abs=1e-15)


def test_model_error_rates_and_per_joint_error_enter_monotonically():
    pb = refine_per_joint(_cert(), _pj())
    bigger = refine_per_joint(_cert(), _pj(ell_dNq=20.0, T0=np.array([0.35, 11.0, 24.0, 15.0, 0.4, 5.2])))
    assert bigger.Z_inf > pb.Z_inf
    assert bigger.ultimate[5] > pb.ultimate[5]
    # T⁰ on one joint enters that joint's bound (h + θ)ΔT/|σ| exactly (the rest is whitened)
    assert bigger.ultimate[5] - pb.ultimate[5] >= H * 2.6 / 4.0 * (1 - 1e-9)


def test_c7_fails_when_the_box_reaches_the_saturated_radius():
    """A larger ψ̂_N widens Theorem 2's box (X∞/h 45 against ψ̌_N/γ = 43.8) while Theorem 2 still holds: then some
    step in the box may saturate and Theorem 3 does not apply."""
    pb = refine_per_joint(_cert(psi_N_hat=35.0), _pj())
    assert pb.certificate.holds and pb.failed == ["C7"]
    assert not pb.holds and np.all(pb.ultimate == pb.certificate.ultimate)  # Theorem 2's bound only
    assert pb.torque_bound() is None and pb.Z_inf == math.inf
    assert "C7: 45.34" in pb.describe() and "FAILS" in pb.describe()


def test_without_theorem_2_there_is_no_theorem_3_and_it_says_which_condition_failed():
    pb = refine_per_joint(_cert(psi_N_check=1.0), _pj())
    assert pb.failed == ["Theorem 2's C6 saturated steps do not push out of the box"]
    assert not pb.holds and pb.torque_bound() is None


@pytest.mark.parametrize("kw, message", [
    (dict(T0=np.array([1.0, -1.0])), "T0 must be per-joint bounds"),
    (dict(T0=np.array([1.0, np.nan])), "finite and ≥ 0"),
    (dict(Tu=np.array([1.0, 2.0])), "6 of them, one per joint"),
    (dict(ell_dNq=-1.0), "ell_dNq"),
])
def test_per_joint_constants_refuse_bad_input(kw, message):
    base = dict(T0=np.ones(6), ell_dW=0.1, ell_dNq=1.0, ell_dNv=0.1)
    base.update(kw)
    with pytest.raises(InvalidParameterError, match=message):
        PerJointConstants(**base)


def test_refine_refuses_what_it_does_not_cover():
    cert = _cert()
    with pytest.raises(InvalidParameterError, match="for 6 joints, the certificate for 5"):
        refine_per_joint(certify_sampled(TubeConstants(
            E_bar=0.1, Ed_bar=0.8, V_d=0.6, A=2.6, J=5.0, ell=2.2, m=np.ones(5), ell_W=1.1, ell_Nq=105.0,
            ell_Nv=5.7, psi_N_hat=29.0, psi_N_check=14.6), 0.4, SIGMA, OMEGA, H), _pj())
    with pytest.raises(InvalidParameterError, match="eps must be a finite number ≥ 0"):
        refine_per_joint(cert, _pj(), eps=-0.1)
    with pytest.raises(InvalidParameterError, match="constants must be PerJointConstants"):
        refine_per_joint(cert, {"T0": 1})
    noisy = certify_sampled(cert.constants, 0.4, SIGMA, OMEGA, H, mass_bounds=(0.2, 0.4), velocity_noise=1e-4)
    with pytest.raises(NotImplementedError, match="exact measurements only"):
        refine_per_joint(noisy, _pj())


def test_linear_box_max_is_the_exact_maximum_over_the_vertices():
    rng = np.random.default_rng(4)
    for _ in range(20):
        C = rng.normal(size=(5, 3))
        lo, hi = sorted(rng.uniform(-1, 2, 2))
        verts = np.array(np.meshgrid(*[[lo, hi]] * 5)).reshape(5, -1).T
        brute = np.abs(verts @ C).max(0)
        assert _linear_box_max(C, lo, hi) == pytest.approx(brute, rel=1e-12)


def test_body_parts_add_up_to_the_model_and_scale_like_a_perturbed_plant(ur5):
    parts = BodyParts(ur5)
    rng = np.random.default_rng(2)
    q, v, a = rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6), rng.uniform(-2, 2, 6)
    Mb, Tb = parts.at(q, v, a)
    import pinocchio as pin
    d = ur5.model.createData()
    assert Mb.sum(0) == pytest.approx(ur5.mass_matrix(q) if hasattr(ur5, "mass_matrix") else
                                      np.triu(pin.crba(ur5.model, d, q)) + np.triu(pin.crba(ur5.model, d, q), 1).T,
                                      abs=1e-12)
    assert Tb.sum(0) == pytest.approx(pin.rnea(ur5.model, d, q, v, a), abs=1e-10)
    s = rng.uniform(*SCALE, 6)
    plant = pr.perturb_inertia(ur5, scale=list(s))
    assert s @ Tb == pytest.approx(pin.rnea(plant.model, plant.model.createData(), q, v, a), abs=1e-10)


def test_grid_constants_are_the_exact_maxima_over_the_scaling_set_at_each_state(setting):
    """At the grid's states (errors=0: the reference's), T⁰ and T^u equal the maxima over the 64 vertex plants built
    independently with perturb_inertia, and no interior plant exceeds them or the rates (convex in the factors)."""
    import itertools

    import pinocchio as pin

    from pinrobust.studies.per_joint import grid_constants

    robot, unc, ref = setting
    pj = grid_constants(robot, SCALE, ref, _cert(source="by hand"), times=3, errors=0)
    n = robot.nv
    mn, dn = robot.model, robot.model.createData()
    rng = np.random.default_rng(5)
    plants = [list(f) for f in itertools.product(SCALE, repeat=6)] + [list(rng.uniform(*SCALE, 6)) for _ in range(8)]
    T0, Tu, dNq = np.zeros(n), np.zeros(n), 0.0
    for t in np.linspace(0.0, 1 / 0.3, 3, endpoint=False):
        yd, yv, ya = ref(t)
        Mh = pin.crba(mn, dn, yd)
        Mh = np.triu(Mh) + np.triu(Mh, 1).T
        Li = np.linalg.inv(np.linalg.cholesky(Mh))
        tau_h = pin.rnea(mn, dn, yd, yv, ya).copy()
        gq_h = pin.computeRNEADerivatives(mn, dn, yd, yv, np.zeros(n))[0].copy()
        for f in plants:
            m = pr.perturb_inertia(robot, scale=f).model
            d = m.createData()
            tau = pin.rnea(m, d, yd, yv, ya)
            T0 = np.maximum(T0, np.abs(np.linalg.solve(Mh, tau - tau_h)))
            Tu = np.maximum(Tu, np.abs(tau))
            dNq = max(dNq, np.linalg.norm(Li @ (pin.computeRNEADerivatives(m, d, yd, yv, np.zeros(n))[0] - gq_h), 2))
    assert pj.T0 == pytest.approx(T0, rel=1e-9, abs=1e-12)
    assert pj.Tu == pytest.approx(Tu, rel=1e-9, abs=1e-12)
    assert pj.ell_dNq == pytest.approx(dNq, rel=1e-9) and pj.source == "grid estimate"
    # with proven tube constants the two bias rates come from their proof (ℓ_ψq, ℓ_ψv ⊇ them), and the source says so
    proven = grid_constants(robot, SCALE, ref, _cert(), times=1, errors=0)
    assert proven.ell_dNq == pytest.approx(0.6 * 50.0) and proven.ell_dNv == pytest.approx(0.6 * 5.0)
    assert proven.source == "grid estimate (T⁰, T^u, ℓ_ΔW; ℓ_ΔNq, ℓ_ΔNv proven)"


def test_grid_constants_refuse_a_reference_whose_joints_have_different_frequencies(setting):
    from pinrobust.studies.per_joint import grid_constants

    robot, unc, ref = setting
    mixed = pr.Sinusoid(np.array(robot.q0), 0.3, [0.3, 0.3, 0.3, 0.3, 0.3, 0.5])
    with pytest.raises(NotImplementedError, match=r"share one frequency; got frequencies \[0.3, 0.3"):
        grid_constants(robot, SCALE, mixed, _cert(), times=1, errors=0)


@pytest.mark.parametrize("robot_name, factor", [("panda", 1.4), ("talos_arm", 0.8), ("planar_2link", 1.4)])
def test_every_labelled_step_of_theorem_3_holds_on_other_robots(robots, robot_name, factor):
    """The Panda (fingers locked), TALOS's arm and the planar arm at 1 kHz, a vertex plant from rest on the reference
    (A5 and A6 from the run, as on the UR5): every label of §13 holds."""
    robot = robots[robot_name]
    ref = pr.Sinusoid(np.array(robot.q0), 0.3, 0.3, phase=math.pi / 2)
    rep = _checked(robot, pr.Uncertainty.from_scaling(robot, SCALE), ref, pr.perturb_inertia(robot, scale=factor),
                   robot_name)
    assert np.all(rep.per_joint.ultimate <= rep.certificate.ultimate)


def test_every_labelled_step_of_theorem_3_holds_on_the_light_wrist_ur10():
    """The UR10 (wrist (M̂⁻¹)_66 ≈ 2000) at 1 kHz, a mixed vertex plant from rest: every label holds, and Theorem 3
    (on the run's own constants) bounds the wrist more than 10× tighter than Theorem 2."""
    robot = pr.load_robot("ur10")
    ref = pr.Sinusoid(np.array(robot.q0), 0.3, 0.3, phase=math.pi / 2)
    rep = _checked(robot, pr.Uncertainty.from_scaling(robot, SCALE), ref,
                   pr.perturb_inertia(robot, scale=[1.4, 0.8, 0.8, 0.8, 0.8, 1.4]), "ur10")
    assert rep.per_joint.ultimate[5] < 0.1 * rep.certificate.ultimate[5]


def test_comparison_and_describe_say_what_is_wrong_or_not_tighter():
    pb = refine_per_joint(_cert(), _pj())
    with pytest.raises(InvalidParameterError, match="e0 must be 6 finite per-joint bounds"):
        pb.comparison(0.0, [0.0] * 5, 10)
    with pytest.raises(InvalidParameterError, match="Z0 must be a finite number ≥ 0"):
        pb.comparison(-1.0, [0.0] * 6, 10)
    huge = refine_per_joint(_cert(), _pj(T0=np.array([0.35, 11.0, 24.0, 15.0, 0.4, 1e4])))
    assert huge.holds and huge.ultimate[5] == huge.certificate.ultimate[5]
    assert "on joint(s) 6 Theorem 3's own bound is not below Theorem 2's" in huge.describe()
    assert "not below" not in pb.describe()
