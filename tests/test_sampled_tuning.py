"""The sampled-data law's tube iteration (SampledRobustTracking.certify without a tube) and its pole tuner
(pinrobust.tune_sampled, ``pinrobust tune --law sampled``). At 10 kHz each certificate takes a few seconds."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pinrobust as pr
from pinrobust import cli
from pinrobust.exceptions import CertificationError, InvalidParameterError

RATE = 10000.0


@pytest.fixture(scope="module")
def demo_set(ur5):
    unc = pr.Uncertainty.from_scaling(ur5, (0.8, 1.4))
    ref = pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3, phase=math.pi / 2)  # starts at rest
    return unc, ref


@pytest.fixture(scope="module")
def tuned(ur5, demo_set):
    unc, ref = demo_set
    lines = []
    return pr.tune_sampled(ur5, RATE, ref, unc, sigmas=(-4.0, -8.0), log=lines.append), lines


def test_certify_closes_the_tube_by_iteration(ur5, demo_set):
    """No tube given: from a narrow one, each step sets the next from the certificate's own box, until a start on the
    reference is admitted; the history records every step and the last tube contains what it certifies."""
    unc, ref = demo_set
    law = pr.SampledRobustTracking(ur5, 1 / RATE, -4.0, 4.0, unc, phi_norm="exact")
    cert = law.certify(ref)  # duration: one period of the reference
    assert cert is law.certificate and cert.admits(np.zeros(ur5.nv), 0.0, 0.0) and law.why_not_certified == ""
    assert len(law.tube_history) >= 1 and law.tube_history[-1][2]
    E, Ed = law.tube_history[-1][:2]
    assert (cert.constants.E_bar, cert.constants.Ed_bar) == (E, Ed)
    assert np.linalg.norm(cert.ultimate) < E and cert.constants.span == math.inf
    box = cert.constants.E_box  # the default tube is the per-joint box, each radius from that joint's bound
    assert box is not None and np.all(cert.ultimate < box) and E == pytest.approx(np.linalg.norm(box), rel=1e-12)
    with pytest.raises(InvalidParameterError, match=r"give both E_bar and Ed_bar \(a tube\) or neither"):
        law.certify(ref, E_bar=0.05)
    with pytest.raises(InvalidParameterError, match=r"margin must be a finite number > 1"):
        law.certify(ref, margin=1.0)
    with pytest.raises(InvalidParameterError, match=r"duration is needed: the reference Setpoint has no period"):
        law.certify(pr.Setpoint(np.array(ur5.q0)))


def test_a_tube_that_does_not_close_says_why(ur5, demo_set):
    """At 2 kHz the box (|b∞| ≈ 0.036 rad) is wider than the narrow start tube (0.01 rad per joint, the box
    tube's, or 0.01 rad in the 2-norm, the ball's): one iteration does not close it, and a given tube that small does
    not hold what it certifies."""
    unc, ref = demo_set
    law = pr.SampledRobustTracking(ur5, 1 / 2000.0, -4.0, 4.0, unc, phi_norm="exact")
    for tube, first in (("box", "0.0245"), ("ball", "0.01")):  # |(0.01, …, 0.01)|₂ = 0.0245
        cert = law.certify(ref, iterations=1, tube=tube)
        assert cert.holds and not cert.admits(np.zeros(ur5.nv), 0.0, 0.0)
        assert law.why_not_certified == (f"the tube condition does not close in 1 iterations (last tube |Ē| = {first} "
                                         f"rad, Ē_d = 0.1 rad/s)")
    with pytest.raises(InvalidParameterError, match=r"tube must be 'ball' \(\|yd − q\| ≤ Ē\) or 'box'"):
        law.certify(ref, tube="cube")
    law.certify(ref, E_bar=0.01, Ed_bar=0.1)
    assert law.tube_history == [] and law.why_not_certified == "the tube condition (TC∞) does not hold"


def test_tuner_picks_the_smallest_certified_bound_within_the_effort_limits(ur5, demo_set, tuned):
    tune, lines = tuned
    unc, ref = demo_set
    assert [c.sigma for c in tune.candidates] == [-4.0, -8.0] and all(c.admissible for c in tune.candidates)
    assert tune.sigma == -8.0 and tune.omega == 8.0 and tune.period == 1 / RATE
    b4, b8 = (float(np.max(c.ultimate)) for c in tune.candidates)
    assert b8 < 0.6 * b4  # faster poles, smaller bound (≈ 1/|σ|)
    assert np.all(tune.certificate.torque_bound() <= ur5.model.effortLimit)
    assert len(lines) == 2 and "admissible" in lines[1]
    # its law carries the certificate: a run from rest on the reference is checked against it
    plant = pr.perturb_inertia(ur5, (0.8, 1.4), seed=3)
    yd0 = ref(0.0)[0]
    res = pr.simulate(plant, tune.law, ref, q0=yd0, dt=1e-4, mode="zoh", control_rate=RATE, duration=0.2)
    assert res.certificate is tune.certificate and res.verdict == "held"


def test_a_binding_torque_limit_moves_the_choice_and_is_refined(ur5, demo_set, tuned):
    """Limits between the two designs' torque bounds: the faster poles are refused for torque (the joint named), the
    slower chosen, and bisection on σ finds admissible poles in between."""
    tune, _ = tuned
    unc, ref = demo_set
    t4, t8 = (c.torque_bound for c in tune.candidates)  # σ = −4, −8, against the URDF's limits
    assert np.all(tune.candidates[1].torque_bound == tune.certificate.torque_bound())
    j = int(np.argmax(t8 - t4))
    assert t8[j] > t4[j]
    limits = np.maximum(t4, t8) * 1.01
    limits[j] = 0.5 * (t4[j] + t8[j])
    out = pr.tune_sampled(ur5, RATE, ref, unc, sigmas=(-4.0, -8.0), torque_limit=limits, refine=2)
    refused = next(c for c in out.candidates if c.sigma == -8.0)
    assert not refused.admissible and f"on joint {j + 1}" in refused.reason and "exceeds the effort limit" in refused.reason
    assert len(out.candidates) == 4 and -8.0 < out.sigma < -4.0  # the bisection's admissible poles beat σ = −4
    assert np.all(out.certificate.torque_bound() <= limits)


def test_tuner_refusals_say_what_failed(ur5, demo_set):
    unc, ref = demo_set
    with pytest.raises(CertificationError, match=r"no poles certify the sampled-data law at 10000 Hz within the effort "
                                                 r"limits: σ = -4: torque bound .* N·m exceeds the effort limit 1 N·m "
                                                 r"on joint 2 \(\d+\.\d+×\)") as err:  # the shoulder
        pr.tune_sampled(ur5, RATE, ref, unc, sigmas=(-4.0,), torque_limit=1.0)
    assert len(err.value.candidates) == 1 and err.value.candidates[0].torque_ratio > 1
    with pytest.raises(InvalidParameterError, match=r"control_rate must be > 0"):
        pr.tune_sampled(ur5, 0.0, ref, unc)
    with pytest.raises(InvalidParameterError, match=r"sigmas must be real parts σ < 0 \[1/s\], got \[-4.0, 2.0\]"):
        pr.tune_sampled(ur5, RATE, ref, unc, sigmas=(-4.0, 2.0))
    bare = ur5.copy()
    bare.model.effortLimit[:] = 0.0
    with pytest.raises(InvalidParameterError, match=r"torque limits must be > 0 \[N·m\] \(the URDF effort limits; set "
                                                    r"them in the URDF or pass per-joint bounds\)"):
        pr.tune_sampled(bare, RATE, ref, unc)


def test_cli_tune_law_sampled(capsys):
    """`pinrobust tune` tunes the sampled law by default (--law sampled is the default); --sigma/--omega are the
    continuous law's and are refused with it."""
    assert cli.main(["tune", "--rate", "10000", "--scale", "0.8", "1.4", "--sigmas", "-4"]) == 0
    out = capsys.readouterr().out
    assert "sampled-data law at 10000 Hz" in out and "one-sided 0.2, 0.4" in out
    assert "chosen poles σ ± jω = -4 ± 4j" in out and "certified ultimate |e_i|" in out and "torque bound" in out
    assert cli.main(["tune", "--law", "sampled", "--rate", "10000", "--phi", "identity"]) == 2
    assert "the certificate is for Φ = Cholesky" in capsys.readouterr().err
    assert cli.main(["tune", "--rate", "10000", "--sigma", "-8"]) == 2
    assert capsys.readouterr().err.strip() == ("pinrobust: error: --sigma and --omega are the continuous law's (--law "
                                               "continuous); the sampled law's tuner chooses the poles itself from "
                                               "--sigmas")


def test_cli_simulate_the_sampled_law_with_its_certificate(capsys, caplog):
    """`pinrobust simulate --controller sampled --certify`: from rest on a reference that starts at rest (the sampled
    law's defaults, given here explicitly) the run is admitted and held; from 0.05 rad off a moving one it is not
    admitted (n/a, the reason logged)."""
    import json

    base = ["simulate", "--controller", "sampled", "--mode", "zoh", "--rate", "10000", "--scale", "0.8", "1.4",
            "--certify", "--no-per-joint", "--duration", "0.2", "--json"]  # Theorem 3: tests/test_cli.py
    assert cli.main(base + ["--phase", "1.5708", "--offset", "0"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["verdict"] == "held" and summary["bound_held"] is True
    assert summary["controller"].startswith("SampledRobustTracking('ur5', period=0.0001")
    assert 0 < summary["ultimate_bound"] < 0.01
    with caplog.at_level("WARNING", logger="pinrobust.simulation"):
        assert cli.main(base + ["--phase", "0", "--offset", "0.05"]) == 0
    assert json.loads(capsys.readouterr().out)["verdict"] == "n/a"
    assert "does not admit this run's initial state" in caplog.text


def test_the_tuner_proves_each_certificate_for_the_position_noise(ur5, demo_set, tuned):
    """`tune_sampled(position_noise=ε_q)`: the chosen certificate allows ε_q, and its bound is wider than without
    (10 kHz, σ = −8: the choice without noise, above); `pinrobust tune --position-noise` needs --law sampled."""
    unc, ref = demo_set
    tune = pr.tune_sampled(ur5, RATE, ref, unc, sigmas=(-8.0,), position_noise=1e-5)
    assert tune.sigma == -8.0 and tune.certificate.position_noise == 1e-5
    assert np.all(tune.certificate.ultimate > tuned[0].certificate.ultimate)
    with pytest.raises(InvalidParameterError, match="position_noise"):
        pr.tune_sampled(ur5, RATE, ref, unc, sigmas=(-8.0,), position_noise=-1e-4)
    assert cli.main(["tune", "--law", "continuous", "--position-noise", "1e-5"]) == 2


def test_cli_simulate_with_position_and_velocity_noise(capsys):
    """`pinrobust simulate --velocity-noise V --position-noise P`: the certificate is proven for both (it says so),
    the law is fed q + δ and q̇ + n, the run is held and the summary reports the noise; position noise needs zoh."""
    import json

    base = ["simulate", "--controller", "sampled", "--mode", "zoh", "--rate", "10000", "--scale", "0.8", "1.4",
            "--certify", "--duration", "0.2", "--phase", "1.5708", "--offset", "0", "--velocity-noise", "0.0005",
            "--position-noise", "1e-5"]
    assert cli.main(base + ["--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["verdict"] == "held"
    assert 0.99e-5 < summary["max_position_noise"] <= 1e-5 and 0 < summary["max_velocity_noise"] <= 5e-4
    assert cli.main(base) == 0
    out = capsys.readouterr().out
    assert "max_position_noise" in out and "velocity noise ≤ 0.0005 rad/s, position noise ≤ 1e-05 rad" in out
    torque = next(line for line in out.splitlines() if line.strip().startswith("torque bound"))
    assert "N·m" in torque and ("within the URDF effort limits" in torque or "exceeds the effort limit" in torque)
    assert torque.count("torque bound") == 1
    assert cli.main(["simulate", "--position-noise", "1e-5", "--duration", "0.01"]) == 2
    assert capsys.readouterr().err.strip() == ("pinrobust: error: position_noise is a measurement error at the control "
                                               "samples: it needs mode='zoh' and a rate (--mode zoh --rate R)")


@pytest.mark.parametrize("args, message", [
    (["--controller", "sampled"], "controller 'sampled' is designed for a control period: give mode='zoh' and a rate "
                                  "(--mode zoh --rate R)"),
    (["--certify"], "certify proves the sampled-data law's certificate: it needs controller 'sampled', got 'robust'"),
    (["--controller", "sampled", "--mode", "zoh", "--rate", "1000", "--certify", "--track", "ee_link", "--lock",
      "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"],
     "the sampled-data certificate covers only a joint-space error (got FramePosition)"),
])
def test_cli_simulate_sampled_refusals(capsys, args, message):
    assert cli.main(["simulate", "--duration", "0.05", *args]) == 2
    assert capsys.readouterr().err.strip() == f"pinrobust: error: {message}"


def test_a_given_tube_whose_conditions_fail_says_which(ur5, demo_set):
    """A set of ±2 %: r0 = 0.02 leaves the saturated steps' U-parts no room against the frame drift (C3b needs
    ρ̄ ≲ 2r0³ = 1.6e-5; ρ̄ ≈ 1.6e-4 at 10 kHz), so the certificate does not apply, and says which condition fails."""
    _, ref = demo_set
    small = pr.Uncertainty.from_scaling(ur5, (0.98, 1.02))
    law = pr.SampledRobustTracking(ur5, 1 / RATE, -4.0, 4.0, small, phi_norm="exact")
    cert = law.certify(ref, E_bar=0.01, Ed_bar=0.1)
    assert not cert.holds and law.tube_history == []
    assert law.why_not_certified == ", ".join(cert.failed) and "C3b κ̂ ≤ p⁻κ0/γ" in law.why_not_certified


def test_a_failed_proof_leaves_no_certificate_and_another_reference_gets_no_verdict(ur5, demo_set, caplog):
    """Found in review: a proof that raised left the previous certificate in place, and a run of another reference
    was then held against a tube proven along the first one."""
    unc, ref = demo_set
    law = pr.SampledRobustTracking(ur5, 1 / RATE, -4.0, 4.0, unc, phi_norm="exact")
    cert = law.certify(ref)
    assert cert.reference is ref
    other = pr.Sinusoid(np.array(ur5.q0), 0.2, 0.3, phase=math.pi / 2)  # another motion, also from rest
    with caplog.at_level("WARNING", logger="pinrobust.simulation"):
        res = pr.simulate(ur5, law, other, q0=other(0.0)[0], dt=1e-4, mode="zoh", control_rate=RATE, duration=0.05)
    assert res.certificate is None and res.verdict == "n/a"
    assert "was proven for another reference" in caplog.text
    with pytest.raises(NotImplementedError, match="only Sinusoid provides them so far"):
        law.certify(pr.Setpoint(np.array(ur5.q0)), duration=1.0, E_bar=0.01, Ed_bar=0.1)
    assert law.certificate is None and law.tube_history == []
    assert law.why_not_certified == "no certificate (certify() was not called)"


def test_tuner_without_torque_limits_and_with_repeated_poles(ur5, demo_set, tuned):
    unc, ref = demo_set
    out = pr.tune_sampled(ur5, RATE, ref, unc, sigmas=(-8.0, -8.0), torque_limit=None)
    assert [c.sigma for c in out.candidates] == [-8.0] and out.sigma == -8.0  # proven once
    assert out.candidates[0].torque_ratio == 0.0  # against no limit
    np.testing.assert_allclose(out.certificate.ultimate, tuned[0].certificate.ultimate, rtol=1e-12)


@pytest.mark.parametrize("argv, message", [
    (["tune", "--law", "continuous", "--rate", "1000", "--sigmas", "-4"],
     "--sigmas is the sampled law's pole search: give it with --law sampled"),
    (["simulate", "--track", "ee_link", "--phase", "1", "--duration", "0.01"],
     "--phase is the joint sinusoid's; --track follows a circle, which starts at its frame's position"),
    (["tune", "--law", "sampled", "--robot", "planar_2link", "--rate", "1000", "--sigmas", "-4"],
     "not implemented yet: joint 0 (a root joint) changes the gravity torques: proven tube constants do not cover it "
     "yet (pinrobust tune --law continuous tunes θ of the continuous law instead)"),
])
def test_cli_refuses_with_one_line(capsys, argv, message):
    assert cli.main(argv) == 2
    assert capsys.readouterr().err.strip().splitlines()[-1] == f"pinrobust: error: {message}"


def test_a_noise_budget_picks_the_smallest_layer_that_meets_it(ur5, demo_set, tuned):
    """Velocity noise 1e-3 rad/s at 10 kHz, every certificate proven for it (§10 of the derivation). The thin layer
    cannot carry that noise (its saturated steps' margin, C6, loses ≈ 2ℓ·1e-3/h), so even a 100 N·m budget gets a layer,
    θ = h (doubled from h until C6 holds), whose torque answer (~23 N·m) is within it and whose bound is the noise
    certificate's (wider than the exact-measurement one). A 15 N·m budget needs a wider layer: the tuner's θ meets it,
    and its certified bound is the larger one, about as (h + θ)/h."""
    unc, ref = demo_set
    thin = tuned[0].candidates[0]  # σ = −4, no budget, exact measurements
    # no effort limit here: with the noise this set's torque bound exceeds the UR5 shoulder's 150 N·m at 10 kHz
    # (166 N·m at θ = 0.8 ms: the tube, hence sup M̂_ii and sup|N̂_i|, grows with θ), a refusal of its own
    roomy = pr.tune_sampled(ur5, RATE, ref, unc, sigmas=(-4.0,), velocity_noise=1e-3, noise_torque=100.0,
                            torque_limit=None)
    c = roomy.candidates[0]
    assert c.admissible and roomy.theta == c.theta == pytest.approx(1 / RATE) and np.all(c.noise_torque <= 100.0)
    assert roomy.certificate.velocity_noise == 1e-3 and np.all(c.ultimate > thin.ultimate)
    assert np.max(c.noise_torque) > 20.0  # θ = h's answer: the 15 N·m budget below binds
    lines = []
    tight = pr.tune_sampled(ur5, RATE, ref, unc, sigmas=(-4.0,), velocity_noise=1e-3, noise_torque=15.0,
                            torque_limit=None, log=lines.append)
    c = tight.candidates[0]
    assert c.admissible and tight.theta == c.theta > 0 and tight.law.layer == c.theta
    assert c.r0 is None and tight.r0 is None and "design r0" not in c.row()  # the declared radius sufficed
    assert tight.certificate.layer == c.theta and np.all(c.noise_torque <= 15.0)
    assert np.max(c.noise_torque) > 0.8 * 15.0  # the smallest such θ: near the edge, not far past it
    grow = np.max(c.ultimate) / np.max(thin.ultimate)
    assert 1.5 < grow < 2.0 * (1 / RATE + c.theta) * RATE, grow
    assert "θ = " in lines[0] and "noise torque ≤" in lines[0] and "admissible" in lines[0]


def test_noise_budget_refusals_say_what_failed(ur5, demo_set):
    unc, ref = demo_set
    with pytest.raises(CertificationError, match=r"within the effort limits and the noise budget \(0.001 rad/s → ≤ "
                                                 r".*: σ = -4: the noise budget cannot be met: with 0.001 rad/s of "
                                                 r"velocity noise even θ → ∞ leaves .* N·m on joint \d \(budget 0.05 "
                                                 r"N·m\)"):
        pr.tune_sampled(ur5, RATE, ref, unc, sigmas=(-4.0,), velocity_noise=1e-3, noise_torque=0.05)
    for kw, message in (
            (dict(velocity_noise=1e-3), r"give both velocity_noise \[rad/s\] and noise_torque \[N·m\] \(a noise budget\) "
                                        r"or neither, got velocity_noise=0.001, noise_torque=None"),
            (dict(velocity_noise=-1e-3, noise_torque=10.0), r"velocity_noise must be ≥ 0"),
            (dict(velocity_noise=1e-3, noise_torque=0.0), r"noise_torque must be finite budgets > 0 \[N·m\]")):
        with pytest.raises(InvalidParameterError, match=message):
            pr.tune_sampled(ur5, RATE, ref, unc, sigmas=(-4.0,), **kw)


def test_cli_tune_with_a_noise_budget_and_simulate_with_a_layer(capsys):
    import json

    # with its certificate proven for the noise, the demo set's torque bound exceeds the UR5 shoulder's 150 N·m at
    # 10 kHz (the noise's own share, ≈ √M̂_22 ℓ·1e-3/(h + θ), is most of the 15 N·m budget): the tuner refuses, and
    # says so with the θ it found for the budget (measured 2026-12-25: θ = 0.22 ms, 1.09× at amplitude 0.2)
    assert cli.main(["tune", "--law", "sampled", "--rate", "10000", "--scale", "0.8", "1.4", "--sigmas", "-4",
                     "--velocity-noise", "0.001", "--noise-torque", "15"]) == 2
    captured = capsys.readouterr()
    row = captured.out.strip().splitlines()[-1]
    assert "θ = " in row and "noise torque ≤ " in row and "exceeds the effort limit 150 N·m on joint 2" in row
    assert "within the effort limits and the noise budget (0.001 rad/s" in captured.err
    layer = row.split("θ = ")[1].split(" ms")[0]
    # the same law, run with that much noise (random in the ball): held against its noise certificate (the run is
    # not saturated, so the torque bound's excess does not void it)
    assert cli.main(["simulate", "--controller", "sampled", "--mode", "zoh", "--rate", "10000", "--scale", "0.8", "1.4",
                     "--certify", "--duration", "0.1", "--json", "--phase", "1.5708", "--offset", "0",
                     "--layer", str(float(layer) * 1e-3), "--velocity-noise", "0.001"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["verdict"] == "held" and f"theta={float(layer) * 1e-3:g}" in summary["controller"]
    for argv, message in (
            (["tune", "--law", "continuous", "--rate", "1000", "--velocity-noise", "0.01", "--noise-torque", "5"],
             "--velocity-noise and --noise-torque are the sampled law's noise budget: give them with --law sampled"),
            (["tune", "--law", "sampled", "--rate", "1000", "--velocity-noise", "0.01"],
             "give both --velocity-noise [rad/s] and --noise-torque [N·m] (a noise budget), or neither"),
            (["simulate", "--layer", "0.001", "--duration", "0.01"],
             "layer is the sampled-data law's boundary layer θ [s]: it needs controller 'sampled', got 'robust' (the "
             "continuous law's is theta)")):
        assert cli.main(argv) == 2
        assert capsys.readouterr().err.strip() == f"pinrobust: error: {message}"


def test_a_wider_design_radius_closes_the_margin_a_small_set_lacks(ur5, robots):
    """UR5 at 1 kHz, set × [0.8, 1.2] (r0 = a = b = 0.2): the saturated steps' margin m̄′ = p⁻/γ − ζ is only ~0.1 and
    C6 fails; the law designed for r0 = 0.3 (Uncertainty.widened: the same ψ̄_N and (a, b)) certifies, its box barely
    wider than the margin-free part suggests, its torque bound within the UR5's limits (measured 2026-12-25: max b_i∞
    0.036 rad, shoulder 117 of 150 N·m), and a run of a plant of the set is held against it."""
    unc = pr.Uncertainty.from_scaling(ur5, (0.8, 1.2))
    ref = pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3, phase=math.pi / 2)
    with pytest.raises(CertificationError, match=r"σ = -4: C6 saturated steps do not push out of the box"):
        pr.tune_sampled(ur5, 1000.0, ref, unc, sigmas=(-4.0,), widen=False)
    out = pr.tune_sampled(ur5, 1000.0, ref, unc, sigmas=(-4.0,))
    c = out.candidates[0]
    assert c.admissible and out.r0 == c.r0 == 0.3 and out.law.uncertainty.r0 == 0.3
    assert out.law.uncertainty.mass_interval == unc.mass_interval and out.law.uncertainty.proven
    assert np.max(c.ultimate) < 0.05 and np.all(c.torque_bound <= ur5.model.effortLimit)
    assert "design r0 = 0.3" in c.row()
    plant = pr.perturb_inertia(ur5, (0.8, 1.2), seed=4)
    res = pr.simulate(plant, out.law, ref, q0=ref(0.0)[0], dt=1e-4, mode="zoh", control_rate=1000.0, duration=0.5)
    assert res.certificate is out.certificate and res.verdict == "held" and res.assumptions_held


def test_widened_refuses_a_radius_that_no_longer_bounds_the_error(ur5):
    unc = pr.Uncertainty.from_scaling(ur5, (0.8, 1.2))
    wide = unc.widened(0.3)
    assert wide.r0 == 0.3 and wide.mass_interval == unc.mass_interval and wide.psi_n_bar is unc.psi_n_bar
    assert "design radius widened from r0 = 0.2 to 0.3" in wide.description
    with pytest.raises(InvalidParameterError, match=r"a widened design radius must be ≥ the declared r0 = 0.2 \(a "
                                                    r"smaller one no longer bounds the model error\), got 0.1"):
        unc.widened(0.1)
    with pytest.raises(pr.exceptions.UncertaintyTooLargeError, match=r"r0 = 0.5 is outside \[0, 0.5\)"):
        unc.widened(0.5)


def test_cli_zoh_default_on_a_robot_the_proof_does_not_cover_runs_without_a_verdict(capsys, caplog):
    """`pinrobust simulate --mode zoh` proves the sampled law's certificate by default; on a robot the tube proof does
    not cover yet (the planar arm: its root joint changes gravity) the run goes on with no verdict and a warning
    saying why, while an explicit --certify is refused with that reason."""
    import json

    base = ["simulate", "--robot", "planar_2link", "--mode", "zoh", "--rate", "1000", "--duration", "0.05", "--json"]
    with caplog.at_level("WARNING", logger="pinrobust.studies"):
        assert cli.main(base) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["controller"].startswith("SampledRobustTracking(") and summary["verdict"] == "n/a"
    assert "the sampled law's certificate does not cover this run (joint 0 (a root joint) changes the gravity" in \
        caplog.text
    assert cli.main(base + ["--certify"]) == 2
    assert "not implemented yet: joint 0 (a root joint) changes the gravity torques" in capsys.readouterr().err
