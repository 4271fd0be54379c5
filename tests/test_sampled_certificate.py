"""The draft discrete-time certificate (docs/sampled-data-certificate-draft.md), step by step along runs.

Every labelled identity (E1–E3, plus §0's law) and inequality (I1–I21, plus the conditions C1–C6) is
evaluated at every control period — and, where it is a statement about ``t ∈ [t_k, t_k + h]``, at every
integrator sub-step — of short zero-order-hold runs of :class:`pinrobust.SampledRobustTracking`
(UR5, and the planar arm, the Panda and TALOS's arm; 1 kHz, RK4 at dt = 1e-4 s, σ = −4, ω = 4), see
:mod:`certificate_checks`.

This checks the proof's steps along each run, not the certificate: tube constants (sups/infs over 𝒯,
A5) are replaced by their maxima/minima along the run, and sups over a period by maxima over the
recorded sub-steps (the draft's gap G5). Slacks: identities carry their own tolerance (stated in
certificate_checks next to each); inequalities hold to ``lhs ≤ rhs (1 + 1e-6) + 1e-12``
(certificate_checks.SLACK: the near-equalities I4, I13, I16, I12♯/I14♯/I17c at τ = 0 come within ~1e-7;
RK4's error at this dt is ~1e-12).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import pinrobust as pr
from certificate_checks import evaluate
from pinrobust.sampled_certificate import TubeConstants, certify_sampled
from pinrobust.uncertainty.adversaries import AlongError, JointTargeted

H, DT, SIGMA, OMEGA = 1e-3, 1e-4, -4.0, 4.0
SCALE = (0.8, 1.4)

#: Every label a case must produce (I11's saturated branch and I21 only where they apply).
ALWAYS = [
    "§0 u_k", "E1 ", "E2 r(", "E2 xt'", "E3 ", "E3' ", "I1a", "I1b", "I2a", "I2b", "I2c", "I3a", "I3b", "I4a",
    "I4b", "I5 ", "I6a", "I6b", "I7 ", "I8a", "I8b", "I9a", "I9b |L_k^T qdd|", "I9b |L_k^T U'|", "I9c", "I9e",
    "I10", "I11#", "I11 unsat", "I12#", "I12 ", "I13a", "I13b", "I14#", "I14 ", "I15a", "I15b", "I16",
    "I17a", "I17b", "I17c", "I18 |x_k|", "I18 |L_k", "I18 |e_i", "I19 |e(t)|", "I19 |e'", "I20", "A4", "C1", "C2",
    "C3 ", "C3b", "C4", "C5", "C6 ", "C6(1%)",
]


@pytest.fixture(scope="module")
def setting(ur5):
    unc = pr.Uncertainty.from_scaling(ur5, SCALE)
    ref = pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3)
    return ur5, unc, ref


def _run(setting, plant, start, duration, disturbance=None, law_unc=None, layer=0.0, noise=None, position_noise=None):
    robot, unc, ref = setting
    law = pr.SampledRobustTracking(robot, H, SIGMA, OMEGA, law_unc or unc, theta=layer)
    # "ref": q(0) = yd(0), q̇(0) = ẏd(0) (x_0 = 0); "rest": q̇(0) = 0 (ė(0) ≠ 0: saturated first steps, as §8)
    v0 = ref(0.0)[1] if start == "ref" else None
    res = pr.simulate(plant, law, ref, v0=v0, dt=DT, mode="zoh", control_rate=1 / H, duration=duration,
                      disturbance=disturbance, gain_every=0, velocity_noise=noise, position_noise=position_noise)
    assert res.stopped is None
    return res


CASES = {
    # the UR5 demo plant (random body factors in the declared box), from the reference and from rest
    "demo-ref": lambda s: (pr.perturb_inertia(s[0], SCALE, seed=0), "ref", 0.5, None),
    "demo-rest": lambda s: (pr.perturb_inertia(s[0], SCALE, seed=0), "rest", 0.3, None),
    # vertex plants: every body ×1.4 (M = 1.4 M̂: I1's μ⁺ bound is attained up to ρ) and ×0.8
    "vertex1.4-ref": lambda s: (pr.perturb_inertia(s[0], scale=1.4), "ref", 0.3, None),
    "vertex0.8-rest": lambda s: (pr.perturb_inertia(s[0], scale=0.8), "rest", 0.3, None),
    # adversaries of the full declared size |L⁻¹D| = ψ̄_N on the exact plant (total error within A2)
    "joint5-ref": lambda s: (s[0], "ref", 0.5, JointTargeted(s[0], s[2], s[1].psi_n_bar_at, joint=5, sigma=SIGMA)),
    "alongerror-rest": lambda s: (s[0], "rest", 0.3, AlongError(s[0], s[2], s[1].psi_n_bar_at, sigma=SIGMA)),
}
#: The boundary layer θ = 1 ms (the robust term divides by h + θ = 2 ms, λ = ½): a vertex plant from rest (saturated
#: first steps) and the joint-targeted adversary on the light wrist (joint index 5) from the reference.
LAYER = 1e-3
CASES |= {
    "layer-vertex0.8-rest": lambda s: (*CASES["vertex0.8-rest"](s)[:3], None, LAYER),
    "layer-joint5-ref": lambda s: (s[0], "ref", 0.5, JointTargeted(s[0], s[2], s[1].psi_n_bar_at, joint=5, sigma=SIGMA),
                                   LAYER),
}

_reports: dict = {}


def _report(setting, name):
    if name not in _reports:
        plant, start, duration, dist, *layer = CASES[name](setting)
        layer = layer[0] if layer else 0.0
        res = _run(setting, plant, start, duration, dist, layer=layer)
        assert res.assumptions_held, f"{name}: the declared bounds must hold for the certificate to apply"
        robot, unc, ref = setting
        rep = evaluate(robot, plant, unc, ref, res, SIGMA, OMEGA, H, disturbance=dist, layer=layer)
        assert rep.certificate.layer == layer and rep.certificate.values["lam"] == H / (H + layer)
        _reports[name] = (rep, start)
    return _reports[name]


@pytest.mark.parametrize("name", list(CASES))
def test_every_labelled_step_holds_along_the_run(setting, name):
    rep, start = _report(setting, name)
    print(f"\n[{name}] {rep.periods} periods, {rep.saturated} saturated\n{rep.table()}")
    labels = list(rep.items)
    for prefix in ALWAYS:
        assert any(lab.startswith(prefix) for lab in labels), f"{name}: {prefix!r} was not evaluated"
    if start == "rest":  # the saturated branch of I11 and its pairing (I9d) were exercised
        assert rep.saturated > 0 and any(lab.startswith("I11 sat") for lab in labels)
        assert any(lab.startswith("I9d") for lab in labels)
    else:  # x_0 = 0 ∈ B∞: the ultimate bound (I21) applies from t = 0
        assert any(lab.startswith("I21") for lab in labels)
    failed = rep.failures()
    assert not failed, f"{name}: violated:\n" + "\n".join(
        f"  {k}: ratio {v.ratio:.6g} (lhs {v.lhs:.6g}, rhs {v.rhs:.6g}, period {v.period})" for k, v in failed.items())


#: Other robots (0.3 s each): the planar arm (M̂ moves along one direction: I2a's Grönwall step is an equality)
#: from rest, so the saturated branch runs, and the Panda (7 joints, light wrist) from the reference (from rest its
#: velocity tube fails C4: the frame drift ℓ_W V̄ exceeds 2|σ|, a condition the certificate reports, not a step
#: of the proof that fails), and TALOS's 7-joint arm from rest. Plants at a vertex of the set and joint-targeted
#: adversaries of the full declared size.
OTHER = {
    "planar_2link-vertex0.8-rest": ("planar_2link", 0.8, None, "rest"),
    "planar_2link-joint1-rest": ("planar_2link", None, 1, "rest"),
    "panda-vertex1.4-ref": ("panda", 1.4, None, "ref"),
    "panda-joint6-ref": ("panda", None, 6, "ref"),
    "talos_arm-joint6-rest": ("talos_arm", None, 6, "rest"),
}


@pytest.mark.parametrize("name", list(OTHER))
def test_every_labelled_step_holds_on_other_robots(robots, name):
    robot_name, vertex, joint, start = OTHER[name]
    robot = robots[robot_name]
    unc = pr.Uncertainty.from_scaling(robot, SCALE)
    ref = pr.Sinusoid(np.array(robot.q0), 0.3, 0.3)
    setting = (robot, unc, ref)
    plant = robot if vertex is None else pr.perturb_inertia(robot, scale=vertex)
    dist = None if joint is None else JointTargeted(robot, ref, unc.psi_n_bar_at, joint=joint, sigma=SIGMA)
    res = _run(setting, plant, start, 0.3, dist)
    assert res.assumptions_held
    rep = evaluate(robot, plant, unc, ref, res, SIGMA, OMEGA, H, disturbance=dist)
    labels = list(rep.items)
    for prefix in ALWAYS:
        assert any(lab.startswith(prefix) for lab in labels), f"{name}: {prefix!r} was not evaluated"
    if start == "rest":
        assert rep.saturated > 0 and any(lab.startswith("I9d") for lab in labels)
    failed = rep.failures()
    assert not failed, f"{name}: violated:\n" + "\n".join(
        f"  {k}: ratio {v.ratio:.6g} (lhs {v.lhs:.6g}, rhs {v.rhs:.6g}, period {v.period})" for k, v in failed.items())
    if robot_name == "planar_2link":  # I2a's first form is sharp there (an equality up to the quadrature)
        assert rep.items["I2a rho(t) <= exp(int |L^-1 M^' L^-T|) - 1"].ratio > 0.999


#: Velocity measurement noise of the full size ε_v (§10 of the draft): a constant bias and a bang-bang (sign flipped
#: every sample) on the light wrist's velocity, the adversary that hides the error from the robust term (n along s),
#: and random noise in the ball with the wrist adversary of the full declared ψ̄_N; thin layer and θ = 1 ms, from the
#: reference and from rest (saturated first steps: I11's noisy saturated branch, I24, I25); and the heavy-direction
#: adversary (along M̂'s top eigenvector, against x_k), for which ε_x = ℓε_v is sharp.
EPS_V = 3e-3
WRIST = np.eye(6)[5]


NOISE = {
    "bias-wrist-ref": (lambda s: pr.perturb_inertia(s[0], SCALE, seed=0), "ref", None,
                       lambda s: pr.SquareWaveNoise(EPS_V, WRIST), 0.0),
    "bangbang-wrist-rest": (lambda s: pr.perturb_inertia(s[0], scale=0.8), "rest", None,
                            lambda s: pr.SquareWaveNoise(EPS_V, WRIST, flip_every=H), 0.0),
    "hiding-vertex1.4-rest": (lambda s: pr.perturb_inertia(s[0], scale=1.4), "rest", None,
                              lambda s: pr.HidingNoise(EPS_V, s[2], SIGMA), 0.0),
    "random-joint5-ref": (lambda s: s[0], "ref", lambda s: JointTargeted(s[0], s[2], s[1].psi_n_bar_at, joint=5,
                                                                         sigma=SIGMA),
                          lambda s: pr.RandomNoise(EPS_V, 6, seed=1), 0.0),
    "heavy-vertex0.8-rest": (lambda s: pr.perturb_inertia(s[0], scale=0.8), "rest", None,
                             lambda s: pr.HeavyNoise(EPS_V, s[2], SIGMA, s[0]), 0.0),
    "layer-hiding-rest": (lambda s: pr.perturb_inertia(s[0], scale=0.8), "rest", None,
                          lambda s: pr.HidingNoise(EPS_V, s[2], SIGMA), LAYER),
}


@pytest.mark.parametrize("name", list(NOISE))
def test_every_labelled_step_holds_with_velocity_noise(setting, name):
    """Every labelled step, and the noise's own (I22–I25), along ZOH runs whose law is fed ``q̇_k + n_k`` with
    ``|n_k| = ε_v`` (the full size at every sample but where the hiding adversary meets s = 0)."""
    plant_of, start, dist_of, noise_of, layer = NOISE[name]
    plant, dist, noise = plant_of(setting), dist_of and dist_of(setting), noise_of(setting)
    res = _run(setting, plant, start, 0.3, dist, layer=layer, noise=noise)
    assert res.velocity_noise is not None and np.linalg.norm(res.velocity_noise, axis=1).max() > 0.99 * EPS_V
    robot, unc, ref = setting
    rep = evaluate(robot, plant, unc, ref, res, SIGMA, OMEGA, H, disturbance=dist, layer=layer)
    print(f"\n[{name}] {rep.periods} periods, {rep.saturated} saturated\n{rep.table()}")
    assert rep.certificate.velocity_noise > 0.99 * EPS_V
    _assert_noisy_steps_hold(rep, name, start, ["I22a", "I22 ", "I22b", "I23"])


def _assert_noisy_steps_hold(rep, name: str, start: str, noise_labels: list) -> None:
    """Every label of ``ALWAYS`` and ``noise_labels`` was evaluated (from rest also the noisy saturated branch: I11 sat,
    I24, I25), and none failed."""
    labels = list(rep.items)
    for prefix in ALWAYS + noise_labels:
        assert any(lab.startswith(prefix) for lab in labels), f"{name}: {prefix!r} was not evaluated"
    if start == "rest":
        assert rep.saturated > 0 and all(any(lab.startswith(p) for lab in labels)
                                         for p in ("I11 sat", "I24", "I25"))
    failed = rep.failures()
    assert not failed, f"{name}: violated:\n" + "\n".join(
        f"  {k}: ratio {v.ratio:.6g} (lhs {v.lhs:.6g}, rhs {v.rhs:.6g}, period {v.period})" for k, v in failed.items())


#: Position measurement noise (§11 of the draft: the law is fed q_k + δ_k, its frame L(q_k + δ_k)) of the full size
#: ε_q at every sample, alone and with velocity noise: the hiding adversary (δ along s: the law sees |s| − |σ|ε_q) and
#: the heavy-direction one from rest on vertex plants (saturated first steps), a bang-bang on the elbow (the joint
#: that moves M̂ most: the frame factor R̃ − I, I26), random noise in the ball with the wrist adversary of the full
#: declared ψ̄_N, and a shoulder bias with velocity noise and θ = 1 ms.
EPS_Q = 5e-4
ELBOW, SHOULDER = np.eye(6)[2], np.eye(6)[1]

POSITION = {
    "hiding-vertex1.4-rest": (lambda s: pr.perturb_inertia(s[0], scale=1.4), "rest", None, None,
                              lambda s: pr.HidingNoise(EPS_Q, s[2], SIGMA), 0.0),
    "heavy-vertex0.8-rest": (lambda s: pr.perturb_inertia(s[0], scale=0.8), "rest", None, None,
                             lambda s: pr.HeavyNoise(EPS_Q, s[2], SIGMA, s[0]), 0.0),
    "bangbang-elbow-with-velocity-rest": (lambda s: pr.perturb_inertia(s[0], SCALE, seed=0), "rest", None,
                                          lambda s: pr.HidingNoise(EPS_V / 3, s[2], SIGMA),
                                          lambda s: pr.SquareWaveNoise(EPS_Q, ELBOW, flip_every=H), 0.0),
    "random-joint5-ref": (lambda s: s[0], "ref", lambda s: JointTargeted(s[0], s[2], s[1].psi_n_bar_at, joint=5,
                                                                         sigma=SIGMA),
                          None, lambda s: pr.RandomNoise(EPS_Q, 6, seed=1), 0.0),
    "layer-shoulder-bias-rest": (lambda s: pr.perturb_inertia(s[0], scale=0.8), "rest", None,
                                 lambda s: pr.RandomNoise(EPS_V / 3, 6, seed=2),
                                 lambda s: pr.SquareWaveNoise(EPS_Q, SHOULDER), LAYER),
}


@pytest.mark.parametrize("name", list(POSITION))
def test_every_labelled_step_holds_with_position_noise(setting, name):
    """Every labelled step, the noise's (I22–I25 in §11's form) and the measured frame's (I26), along ZOH runs whose
    law is fed ``q_k + δ_k`` with ``|δ_k| = ε_q`` (with velocity noise too in two cases)."""
    plant_of, start, dist_of, vel_of, pos_of, layer = POSITION[name]
    plant, dist = plant_of(setting), dist_of and dist_of(setting)
    res = _run(setting, plant, start, 0.3, dist, layer=layer, noise=vel_of and vel_of(setting),
               position_noise=pos_of(setting))
    assert res.position_noise is not None and np.linalg.norm(res.position_noise, axis=1).max() > 0.99 * EPS_Q
    robot, unc, ref = setting
    rep = evaluate(robot, plant, unc, ref, res, SIGMA, OMEGA, H, disturbance=dist, layer=layer)
    print(f"\n[{name}] {rep.periods} periods, {rep.saturated} saturated\n{rep.table()}")
    assert rep.certificate.position_noise > 0.99 * EPS_Q
    _assert_noisy_steps_hold(rep, name, start, ["I22a", "I22 ", "I22b", "I23", "I26a", "I26b"])


#: Per-joint noise bounds (§12: |n_i| ≤ ε_i, |δ_i| ≤ ε_q,i; the whitened size Σ_i √(sup M̂_ii) ε_i in place of ℓ|ε|):
#: a bang-bang on the light wrist's velocity and position (for which the per-joint size is sharp and ~16× smaller than
#: ℓε), from rest on a vertex plant; noise uniform in a box, larger on the wrists, with the wrist adversary.
PER_JOINT = {
    "bangbang-wrist-vertex0.8-rest": (lambda s: pr.perturb_inertia(s[0], scale=0.8), "rest", None,
                                      lambda s: pr.SquareWaveNoise(EPS_V, WRIST, flip_every=H),
                                      lambda s: pr.SquareWaveNoise(EPS_Q, WRIST, flip_every=H)),
    "box-joint5-ref": (lambda s: s[0], "ref", lambda s: JointTargeted(s[0], s[2], s[1].psi_n_bar_at, joint=5,
                                                                      sigma=SIGMA),
                       lambda s: pr.RandomNoise(EPS_V * np.array([0.2, 0.2, 0.5, 1, 1, 1]), 6, seed=3),
                       lambda s: pr.RandomNoise(EPS_Q * np.array([0.1, 0.1, 0.2, 1, 1, 1]), 6, seed=4)),
}


@pytest.mark.parametrize("name", list(PER_JOINT))
def test_every_labelled_step_holds_with_per_joint_noise_bounds(setting, name):
    """Every labelled step with the certificate of per-joint noise bounds (§12): I22a's ``|L_kᵀ(n_k − σδ_k)| ≤ ε_x`` with
    ``ε_x = w_v + |σ|w_q`` is what changes; on the wrist-only noise it is nearly sharp."""
    plant_of, start, dist_of, vel_of, pos_of = PER_JOINT[name]
    plant, dist = plant_of(setting), dist_of and dist_of(setting)
    res = _run(setting, plant, start, 0.3, dist, noise=vel_of(setting), position_noise=pos_of(setting))
    robot, unc, ref = setting
    rep = evaluate(robot, plant, unc, ref, res, SIGMA, OMEGA, H, disturbance=dist, per_joint_noise=True)
    print(f"\n[{name}] {rep.periods} periods, {rep.saturated} saturated\n{rep.table()}")
    cert = rep.certificate
    assert np.ndim(cert.noise_bounds["velocity_noise"]) == 1 and np.ndim(cert.noise_bounds["position_noise"]) == 1
    euclid = certify_sampled(cert.constants, unc.r0, SIGMA, OMEGA, H, mass_bounds=unc.mass_interval,
                             velocity_noise=cert.velocity_noise, position_noise=cert.position_noise)
    assert cert.values["eps_x"] < euclid.values["eps_x"]  # the per-joint size is the smaller one here
    _assert_noisy_steps_hold(rep, name, start, ["I22a", "I22 ", "I22b", "I23", "I26a", "I26b"])
    if name.startswith("bangbang-wrist"):
        assert rep.items["I22a |L_k^T (n_k - sigma delta_k)| <= eps_x"].ratio > 0.95


def test_noise_the_checks_are_not_told_is_detected(setting):
    """The checks can fail on noise: a run whose law was fed the hiding adversary's ``q̇ + n`` (or ``q + δ``), checked
    as if the law had seen the true state (its record's noise wiped), breaks §0 (the torque is not the true state's
    formula) and E2 (the forcing without r_n)."""
    robot, unc, ref = setting
    plant = pr.perturb_inertia(robot, scale=0.8)
    res = _run(setting, plant, "rest", 0.05, noise=pr.HidingNoise(EPS_V, ref, SIGMA))
    res.velocity_noise = None
    failed = evaluate(robot, plant, unc, ref, res, SIGMA, OMEGA, H).failures()
    assert "§0 u_k = N̂ + M̂(U_k + a_k)" in failed and "E2 r(true qdd) = r_U + r_M + r_N + r_V (+ r_n)" in failed
    # and position noise (§11): the law fed q_k + δ_k along s, checked as if it had seen q_k
    res = _run(setting, plant, "rest", 0.05, position_noise=pr.HidingNoise(EPS_Q, ref, SIGMA))
    res.position_noise = None
    failed = evaluate(robot, plant, unc, ref, res, SIGMA, OMEGA, H).failures()
    assert "§0 u_k = N̂ + M̂(U_k + a_k)" in failed and "E2 r(true qdd) = r_U + r_M + r_N + r_V (+ r_n)" in failed


def test_every_labelled_step_holds_for_a_law_with_a_wider_design_radius(setting):
    """The law designed for r0 = 0.45 on the declared × [0.8, 1.4] set (Uncertainty.widened: the plant's a = 0.2,
    b = 0.4 and ψ̄_N kept): the proof needs only a, b ≤ r0, so every step holds along the wrist adversary's run of the
    full declared size, and the checks' certificate is the widened law's (larger radius, same one-sided bounds)."""
    robot, unc, ref = setting
    wide = unc.widened(0.45)
    dist = JointTargeted(robot, ref, unc.psi_n_bar_at, joint=5, sigma=SIGMA)
    res = _run(setting, robot, "rest", 0.3, dist, law_unc=wide)
    rep = evaluate(robot, robot, wide, ref, res, SIGMA, OMEGA, H, disturbance=dist)
    assert rep.certificate.r0 == 0.45 and rep.certificate.mass_bounds == unc.mass_interval
    assert rep.saturated > 0 and any(lab.startswith("I11 sat") for lab in rep.items)
    failed = rep.failures()
    assert not failed, "\n".join(f"  {k}: ratio {v.ratio:.6g}" for k, v in failed.items())


def test_vertex_plant_attains_the_inertia_bound(setting):
    """On M = 1.4 M̂ the I1 bound μ⁺ ≤ (1 + b)(1 + ρ_k) (b = 0.4) is an equality up to ρ_k ~ 1e-4: the check is sharp."""
    rep, _ = _report(setting, "vertex1.4-ref")
    assert rep.items["I1b mu_k^+ <= (1+b)(1+rho_k)"].raw > 1 - 1e-3


def test_broken_law_is_detected(setting):
    """The checks can fail: a law whose robust radius is too small (it was told r0 ≈ 0.05, ψ̄_N of the
    box (0.95, 1.05), while the checker uses the declared (0.8, 1.4) law) deadbeats less in the saturated
    steps than Lemma 5 says the declared law does, so I11♯ fails (and the recorded torque no longer
    matches §0's formula, and E2, whose r is defined with the declared law's a_k, fails too); E1, which
    involves only the plant and the recorded torque, still holds."""
    robot, unc, ref = setting
    plant = pr.perturb_inertia(robot, SCALE, seed=0)
    res = _run(setting, plant, "rest", 0.05, law_unc=pr.Uncertainty.from_scaling(robot, (0.95, 1.05)))
    rep = evaluate(robot, plant, unc, ref, res, SIGMA, OMEGA, H)
    failed = rep.failures()
    assert "I11# |xt(t_k+1)| <= Gamma_k + h beta F" in failed
    assert failed["I11# |xt(t_k+1)| <= Gamma_k + h beta F"].raw > 1.01
    assert "§0 u_k = N̂ + M̂(U_k + a_k)" in failed
    assert "E1 s' = sigma s - w^2 e - a_k + eps" not in failed


def test_a_layer_the_checks_are_not_told_is_detected(setting):
    """A law with θ = 1 ms checked as if it were the thin layer: its recorded torque is not §0's deadbeat formula
    (far beyond the identity's tolerance); checked with its θ, every step holds."""
    robot, unc, ref = setting
    plant = pr.perturb_inertia(robot, SCALE, seed=0)
    res = _run(setting, plant, "rest", 0.05, layer=LAYER)
    failed = evaluate(robot, plant, unc, ref, res, SIGMA, OMEGA, H).failures()
    assert "§0 u_k = N̂ + M̂(U_k + a_k)" in failed and failed["§0 u_k = N̂ + M̂(U_k + a_k)"].ratio > 1e3
    assert not evaluate(robot, plant, unc, ref, res, SIGMA, OMEGA, H, layer=LAYER).failures()


def test_tampered_torque_record_is_detected(setting):
    """E1 ties the recorded state to the plant under the recorded torque: a torque record off by 1 % on
    one joint (as if the law had applied something else) breaks it."""
    robot, unc, ref = setting
    plant = pr.perturb_inertia(robot, SCALE, seed=0)
    res = _run(setting, plant, "ref", 0.05)
    res.u = res.u.copy()
    res.u[:, 1] *= 1.01
    rep = evaluate(robot, plant, unc, ref, res, SIGMA, OMEGA, H)
    assert "E1 s' = sigma s - w^2 e - a_k + eps" in rep.failures()


# ---- the formulas of pinrobust.sampled_certificate on their own ----

def _constants(**kw):
    base = dict(E_bar=0.01, Ed_bar=0.05, V_d=1.4, A=2.6, J=4.9, ell=2.15, m=[0.29, 1.0, 6.3, 7.5, 4.2, 63.0],
                ell_W=0.7, ell_Nq=17.0, ell_Nv=0.53, psi_N_hat=21.8, psi_N_check=21.8, ell_psi_t=1.6,
                source="test")
    base.update(kw)
    return TubeConstants(**base)


def test_certificate_formulas_reduce_to_the_leading_order_bound():
    """As h, ρ̄ → 0 the box is X∞ ≈ h ψ̂₀⁺ / (γ(1 − |σ|h/2) − 2|σ|h κ0 − h ω²/|σ|) at σ = −ω (§5's leading order):
    checked at h = 1e-5 s with ℓ_W = 0 (ρ̄ = 0), where the neglected terms (β = 1 − |σ|h/2 + …, q2) are
    O(|σ|h) = 4e-5 relative, so 1e-4 is the tolerance."""
    h, r0 = 1e-5, 0.4
    c = certify_sampled(_constants(ell_W=0.0), r0, -4.0, 4.0, h)
    assert c.holds, c.failed
    gam, k0 = (1 - 2 * r0) / (1 - r0), r0 / (1 - r0)
    lead = h * c.values["psi0_plus"] / (gam * (1 - 4 * h / 2) - 2 * 4 * h * k0 - h * 16 / 4)
    assert c.X_inf == pytest.approx(lead, rel=1e-4)
    assert np.allclose(c.ultimate, np.sqrt(c.constants.m) * c.X_inf / 4.0)
    # the fixed point of T is the box's corner (I20)
    TX, TXi = c.T(c.X_inf, c.Xi_inf)
    assert TX == pytest.approx(c.X_inf, rel=1e-12) and TXi == pytest.approx(c.Xi_inf, rel=1e-12)


def test_the_box_does_not_grow_with_the_tube_through_the_feedback():
    """The model-error part of the forcing is bounded through the state (|L_kᵀU_k| ≤ ℓA + |ω² − σ²||L_kᵀe_k| +
    2|σ||x_k|), not through the tube's Û: a tube 10× wider moves X∞ only through the O(h) terms (ν) and the
    frame drift ρ̄ (V̄ grows with Ē_d)."""
    small = certify_sampled(_constants(), 0.4, -4.0, 4.0, 1e-3)
    wide = certify_sampled(_constants(E_bar=0.2, Ed_bar=1.5), 0.4, -4.0, 4.0, 1e-3)
    assert small.holds and wide.holds
    assert wide.X_inf < 1.2 * small.X_inf
    # a bound through Û would have added κ̂ℓ(Û_wide − Û_small) ≈ 24 to the forcing; the O(h) terms add < 1/5 of it
    dU = wide.values["U_hat"] - small.values["U_hat"]
    grew = wide.values["psi0_plus"] - small.values["psi0_plus"]
    assert 0 < grew < 0.2 * small.values["kappa_hat"] * small.constants.ell * dU


@pytest.mark.parametrize("kw, message", [
    (dict(M_diag=np.zeros(6)), r"M_diag must be 6 per-joint bounds > 0 on M̂_ii \[kg·m²\], got \[0.0, 0.0"),
    (dict(M_diag=np.ones(3)), r"M_diag must be 6 per-joint bounds > 0"),
    (dict(N_abs=-np.ones(6)), r"N_abs must be 6 per-joint bounds ≥ 0 on \|N̂_i\| \[N·m\]"),
])
def test_torque_data_is_checked_since_it_enters_the_noise_charge(kw, message):
    """``M_diag`` bounds ``|L(q)ᵀe_i|`` in the per-joint noise charge (I27): a zero would make the noise free."""
    with pytest.raises(pr.exceptions.InvalidParameterError, match=message):
        _constants(**kw)


def test_certificate_names_the_condition_that_fails():
    """Frame drift faster than the σ-filter (ℓ_W V̄ h ≳ 2|σ|h) breaks C4: the result says so and gives no bound."""
    c = certify_sampled(_constants(ell_W=10.0), 0.4, -4.0, 4.0, 1e-3)
    assert not c.holds
    assert any(f.startswith("C4") for f in c.failed)
    assert "does not apply: C4" in c.describe()
    # no saturated-phase margin without model error in ψ̌ ... and a too-slow rate for the poles: C5
    c5 = certify_sampled(_constants(), 0.4, -4.0, 60.0, 1e-2)
    assert any(f.startswith("C5") for f in c5.failed) and not np.isfinite(c5.X_inf)


def test_c6_eps_limit_is_where_c6_becomes_an_equality():
    """Theorem 2: the C6 slack is linear in the box's scale; eps_max is where it reaches 0 (when it shrinks)."""
    c = certify_sampled(_constants(), 0.4, -4.0, 4.0, 1e-3)
    v, hb = c.values, 1e-3 * c.values["beta"]
    eps = c.eps_max()
    assert 0 < eps < np.inf
    slack = hb * ((1 + eps) * (v["psi0_plus"] + v["a_xi"] * c.Xi_inf) + v["m_prime"] * c.constants.psi_N_check
                  - v["dpsi"]) - (v["ez"] - v["lam_prime"]) * (1 + eps) * c.X_inf
    assert abs(slack) < 1e-9 * hb * v["psi0_plus"] * (1 + eps)


def test_one_sided_mass_bounds_sharpen_the_frame_constants():
    """A2 with −a M̂ ⪯ ΔM ⪯ b M̂: (r0, r0) is the default; (0.2, 0.4) (the set × [0.8, 1.4]) changes only the plant's
    side of the proof: μ̲ = (1 − a)(1 − ρ̄), μ̄ = (1 + b)(1 + ρ̄), κ̂ = max(p⁺ − 1, 1 − p⁻) and ζ = (1 − r0)/(1 − a) on
    ψ_N; the law's γ, κ0 and ĉ stay those of r0. At h = 1 ms, −4 ± 4j the box shrinks by more than half, since
    λ′ ≈ 1 − γ drops from 0.67 to ≈ 0.29."""
    sym = certify_sampled(_constants(), 0.4, -4.0, 4.0, 1e-3)
    same = certify_sampled(_constants(), 0.4, -4.0, 4.0, 1e-3, mass_bounds=(0.4, 0.4))
    assert same.values == sym.values and same.mass_bounds == (0.4, 0.4)
    asym = certify_sampled(_constants(), 0.4, -4.0, 4.0, 1e-3, mass_bounds=(0.2, 0.4))
    assert asym.holds, asym.failed
    v, rho = asym.values, asym.values["rho_bar"]
    assert v["mu_lo"] == pytest.approx(0.8 * (1 - rho)) and v["mu_hi"] == pytest.approx(1.4 * (1 + rho))
    assert v["kappa_hat"] == pytest.approx(max(1 / (0.8 * (1 - rho)) - 1, 1 - 1 / (1.4 * (1 + rho))))
    assert v["zeta"] == pytest.approx(0.6 / 0.8) and sym.values["zeta"] == 1.0
    for key in ("gamma", "kappa0", "c_hat"):
        assert v[key] == sym.values[key]
    assert sym.values["lam_u"] == pytest.approx(0.669, abs=2e-3) and v["lam_u"] == pytest.approx(0.287, abs=5e-3)
    assert asym.X_inf < 0.5 * sym.X_inf
    assert "−0.2 M̂ ⪯ ΔM ⪯ 0.4 M̂" in asym.describe() and "⪯" not in sym.describe()
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"0 ≤ a, b ≤ r0 = 0.4"):
        certify_sampled(_constants(), 0.4, -4.0, 4.0, 1e-3, mass_bounds=(0.2, 0.45))


@pytest.mark.parametrize("kw, args, message", [
    ({}, (0.5, -4.0, 4.0, 1e-3), "r0 must be < 0.5"),
    ({}, (0.4, 0.0, 4.0, 1e-3), "sigma must be a finite number < 0"),
    ({}, (0.4, -4.0, 4.0, 0.0), "period"),
    ({"m": [1.0, 0.0]}, (0.4, -4.0, 4.0, 1e-3), "m must be a vector of positive bounds"),
    ({"ell_W": -1.0}, (0.4, -4.0, 4.0, 1e-3), "ell_W"),
    ({"psi_N_check": 0.0}, (0.4, -4.0, 4.0, 1e-3), "psi_N_check"),
])
def test_certificate_refuses_bad_input(kw, args, message):
    with pytest.raises(pr.exceptions.InvalidParameterError, match=message):
        certify_sampled(_constants(**kw), *args)


def test_a_boundary_layer_enters_the_contraction_the_torque_bound_and_the_noise_gain():
    """θ > 0: λ = h/(h + θ) in Lemma 5's λ_u (by hand), the box grows about as (1 − λ_u(0))/(1 − λ_u(θ)) (the
    forcing ψ̂₀⁺ does not depend on θ), the deadbeat part of the torque bound is min(X∞/(h + θ), ĉ), and the noise
    gain's 1/h becomes 1/(h + θ) exactly."""
    h, kw = 1e-3, dict(M_diag=[4.5, 4.2, 0.9, 0.26, 0.27, 0.02], N_abs=[20, 77, 24, 5.4, 5.4, 1.4])
    thin = certify_sampled(_constants(**kw), 0.4, -4.0, 4.0, h, mass_bounds=(0.2, 0.4))
    for theta in (1e-3, 4e-3):
        c = certify_sampled(_constants(**kw), 0.4, -4.0, 4.0, h, mass_bounds=(0.2, 0.4), layer=theta)
        v, lam = c.values, h / (h + theta)
        assert c.holds and c.layer == theta and v["lam"] == lam
        assert v["lam_u"] == max(abs(v["ez"] - v["beta"] * lam * v["p_minus"]), abs(v["ez"] - v["beta"] * lam * v["p_plus"]))
        assert v["psi0_plus"] == thin.values["psi0_plus"]
        assert c.X_inf / thin.X_inf == pytest.approx((1 - thin.values["lam_u"]) / (1 - v["lam_u"]), rel=0.05)
        cc = c.constants
        whitened = (cc.ell * cc.A + abs(c.omega ** 2 - c.sigma ** 2) * c.Xi_inf + 2 * abs(c.sigma) * c.X_inf
                    + min(c.X_inf / (h + theta), v["c_hat"]))
        assert np.allclose(c.torque_bound(), np.asarray(cc.N_abs) + np.sqrt(cc.M_diag) * whitened, rtol=1e-14)
        rest = 2 * 4.0 + cc.ell_Nv + (2 * 4.0 * v["kappa0"] + cc.ell_psi_v) / v["gamma"]
        assert np.allclose(c.noise_torque_gain(), np.sqrt(cc.M_diag) * cc.ell * (1 / (h + theta) + rest), rtol=1e-14)
        assert np.all(c.noise_torque_gain() < thin.noise_torque_gain() * (h + rest * h * (h + theta)) / (h + theta))
        assert "θ = " in c.describe()
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"layer must be ≥ 0 \(the law's boundary layer θ"):
        certify_sampled(_constants(), 0.4, -4.0, 4.0, h, layer=-1e-3)


def test_torque_excess_names_the_worst_joint_and_the_others_over():
    """``torque_excess`` against limits built from the bound itself: all within (""), one joint over, two over (the
    larger ratio is the one named first), no torque data (says so), limits of the wrong size (refused)."""
    c = certify_sampled(_constants(M_diag=[4.5, 4.2, 0.9, 0.26, 0.27, 0.02], N_abs=[20, 77, 24, 5.4, 5.4, 1.4]),
                        0.4, -4.0, 4.0, 1e-3, mass_bounds=(0.2, 0.4))
    tau = c.torque_bound()
    assert c.holds and tau is not None and c.torque_excess(tau) == "" and c.torque_excess(np.full(6, np.inf)) == ""
    lim = tau.copy()
    lim[1] = tau[1] / 1.25
    assert c.torque_excess(lim) == (f"torque bound {tau[1]:.4g} N·m exceeds the effort limit {lim[1]:.4g} N·m on "
                                    f"joint 2 (1.250×)")
    lim[4] = tau[4] / 1.5
    assert c.torque_excess(lim).startswith("torque bound") and "on joint 5 (1.500×); also over on joint(s) 2" in \
        c.torque_excess(lim)
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"limits must be 6 per-joint torque limits > 0"):
        c.torque_excess(tau[:3])
    bare = certify_sampled(_constants(), 0.4, -4.0, 4.0, 1e-3)
    assert bare.torque_excess(tau) == "no torque bound (the tube constants carry no torque data: M_diag, N_abs)"


def test_urdf_effort_limits_are_none_when_the_urdf_gives_none(ur5):
    from pinrobust.simulation.stepping import urdf_effort_limits
    assert urdf_effort_limits(ur5).tolist() == [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]
    bare = ur5.copy()
    bare.model.effortLimit[2] = 0.0
    assert urdf_effort_limits(bare) is None


def test_noise_layer_is_where_the_noise_gain_meets_the_budget():
    """With these constants, G_i(θ) n_v = T on the binding joint at θ = noise_layer(n_v, T) (a what-if with the same
    tube); a budget the thin layer meets needs no layer; one below the θ-independent part cannot be met."""
    c = certify_sampled(_constants(M_diag=[4.5, 4.2, 0.9, 0.26, 0.27, 0.02]), 0.4, -4.0, 4.0, 1e-3,
                        mass_bounds=(0.2, 0.4))
    G0 = c.noise_torque_gain()
    assert c.noise_layer(0.01, 1.01 * 0.01 * G0.max()) == 0.0 and c.noise_layer(0.0, 1.0) == 0.0
    theta = c.noise_layer(0.01, 0.3 * 0.01 * G0.max())
    assert theta > 0
    assert np.max(c.noise_torque_gain(layer=theta)) * 0.01 == pytest.approx(0.3 * 0.01 * G0.max(), rel=1e-12)
    assert c.noise_layer(0.01, 0.9 * 0.01 * np.max(c.noise_torque_gain(layer=math.inf))) == math.inf
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"budget must be torques > 0"):
        c.noise_layer(0.01, 0.0)
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"velocity_noise must be ≥ 0"):
        c.noise_layer(-0.01, 1.0)
