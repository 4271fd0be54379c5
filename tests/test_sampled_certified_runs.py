"""ZOH runs of the sampled law checked against its proven certificate (SampledRobustTracking.certify): the verdict
becomes ``held``/``violated`` only when the certificate covers the run, on the demo plant, a vertex plant and
adversaries of the full declared size; ``n/a`` when it does not (a start outside its box)."""

from __future__ import annotations

import dataclasses
import logging

import numpy as np
import pytest

import pinrobust as pr
from pinrobust.exceptions import InvalidParameterError
from pinrobust.sampled_certificate import certify_sampled
from pinrobust.sampled_tube import tube_constants
from pinrobust.uncertainty.adversaries import AlongError, JointTargeted

H = 2e-4  # 5 kHz: the rate where the demo's certificate closes its tube condition (docs/sampled-data.md)
SIGMA, OMEGA = -4.0, 4.0


@pytest.fixture(scope="module")
def setting(ur5):
    unc = pr.Uncertainty.from_scaling(ur5, (0.8, 1.4))
    ref = pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3)
    law = pr.SampledRobustTracking(ur5, H, SIGMA, OMEGA, unc, phi_norm="exact")
    cert = law.certify(ref, 1 / 0.3, 0.05, 0.4)
    return law, unc, ref, cert


#: A boundary layer θ = 0.3 ms: the robust term divides by h + θ = 0.5 ms (λ = 0.4), the noise gain's 1/h by 2.5
LAYER = 3e-4


@pytest.fixture(scope="module")
def layered(ur5):
    unc = pr.Uncertainty.from_scaling(ur5, (0.8, 1.4))
    ref = pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3)
    law = pr.SampledRobustTracking(ur5, H, SIGMA, OMEGA, unc, phi_norm="exact", theta=LAYER)
    cert = law.certify(ref, 1 / 0.3, 0.05, 0.4)
    return law, unc, ref, cert


def _run(setting, plant, duration=1.0, disturbance=None, start="ref"):
    law, unc, ref, _ = setting
    v0 = ref(0.0)[1] if start == "ref" else None
    return pr.simulate(plant, law, ref, v0=v0, dt=1e-4, mode="zoh", control_rate=1 / H, duration=duration,
                       disturbance=disturbance)


def test_the_certificate_closes_at_5_khz(setting, ur5):
    _, _, _, cert = setting
    assert cert.holds, cert.failed
    assert cert.constants.source.startswith("proven")
    assert cert.admits(np.zeros(ur5.nv), 0.0, 0.0)
    assert np.all(cert.ultimate < 0.05) and cert.ultimate[-1] == cert.ultimate.max()  # the light wrist sets it


@pytest.mark.parametrize("case", ["demo", "vertex1.4", "joint5", "alongerror"])
def test_runs_are_held_within_the_certificate(setting, ur5, case):
    law, unc, ref, cert = setting
    plant, dist = ur5, None
    if case == "demo":
        plant = pr.perturb_inertia(ur5, (0.8, 1.4), seed=0)
    elif case == "vertex1.4":
        plant = pr.perturb_inertia(ur5, scale=1.4)
    elif case == "joint5":
        dist = JointTargeted(ur5, ref, unc.psi_n_bar_at, joint=5, sigma=SIGMA)
    else:
        dist = AlongError(ur5, ref, unc.psi_n_bar_at, sigma=SIGMA)
    res = _run(setting, plant, disturbance=dist)
    assert res.certificate is cert
    assert res.verdict == "held", (res, res.max_component_ratio)
    assert res.max_component_ratio <= 1.0
    assert res.max_ratio <= 1.0  # finite: the zero bound at t = 0 (a start on the reference) is met by a zero error
    assert res.ultimate_bound == pytest.approx(float(np.linalg.norm(cert.ultimate)))
    assert np.all(np.abs(res.u).max(axis=0) <= cert.torque_bound())  # the certificate's torque bound
    print(f"\n[{case}] worst |e_i|/b_i(t) = {res.max_component_ratio:.3g}, max |e_6| = {np.abs(res.e[:, 5]).max():.3g} "
          f"rad (b_6∞ = {cert.ultimate[5]:.3g})")


@pytest.mark.parametrize("case", ["demo", "joint5"])
def test_boundary_layer_runs_are_held_within_their_larger_certificate(layered, setting, ur5, case):
    """θ = 0.3 ms on the same tube: certified with a bound ~2.8× the thin layer's (the contraction 1 − λ_u falls from
    0.71 to 0.29 with λ = 0.4), held on the demo plant and under the light wrist's adversary of the full declared size,
    which reaches 0.36 of b_6∞ there (measured 2026-12-25; the thin layer's adversary: 0.38 of its own bound)."""
    law, unc, ref, cert = layered
    assert cert.holds and cert.layer == LAYER and cert.admits(np.zeros(ur5.nv), 0.0, 0.0)
    assert np.all(cert.ultimate > 2.5 * setting[3].ultimate)
    plant = pr.perturb_inertia(ur5, (0.8, 1.4), seed=0) if case == "demo" else ur5
    dist = JointTargeted(ur5, ref, unc.psi_n_bar_at, joint=5, sigma=SIGMA) if case == "joint5" else None
    res = _run(layered, plant, disturbance=dist)
    assert res.certificate is cert and res.verdict == "held"
    assert res.max_component_ratio <= 1.0 and np.all(np.abs(res.u).max(axis=0) <= cert.torque_bound())
    wrist = np.abs(res.e[:, 5]).max() / cert.ultimate[5]
    print(f"\n[θ = {LAYER:g} s, {case}] worst |e_i|/b_i(t) = {res.max_component_ratio:.3g}, max |e_6|/b_6∞ = {wrist:.3g}")
    if case == "joint5":
        assert wrist > 0.3


def _run_with_certificate(setting, certificate, caplog, duration):
    """A run of the demo plant with the law's certificate swapped for ``certificate`` (restored after), warnings
    captured."""
    law, cert = setting[0], setting[3]
    law.certificate = certificate
    try:
        with caplog.at_level(logging.WARNING, logger="pinrobust.simulation"):
            return _run(setting, pr.perturb_inertia(setting[0].robot, (0.8, 1.4), seed=0), duration=duration)
    finally:
        law.certificate = cert


def test_a_certificate_for_another_layer_gives_no_verdict(layered, setting, ur5, caplog):
    """The thin layer's certificate on the θ = 0.3 ms law (same period, same reference): no bound, and it says why."""
    res = _run_with_certificate(layered, dataclasses.replace(setting[3], reference=layered[2]), caplog, 0.05)
    assert res.certificate is None and res.verdict == "n/a"
    assert "is for a boundary layer θ = 0 s; the law's is 0.0003 s: no bound" in caplog.text


def test_a_start_outside_the_box_gets_no_verdict(setting, ur5, caplog):
    """(Another rate cannot happen: simulate refuses a ZOH rate other than the sampled law's period.)"""
    plant = pr.perturb_inertia(ur5, (0.8, 1.4), seed=0)
    with caplog.at_level(logging.WARNING, logger="pinrobust.simulation"):
        rest = _run(setting, plant, duration=0.05, start="rest")  # ė(0) = ẏd(0): |x_0| far outside B∞
    assert rest.certificate is None and rest.verdict == "n/a"
    assert "does not admit this run's initial state" in caplog.text
    # the reason is the result's too (a batch script sees it without the log), and its printed table says it
    assert rest.why_no_certificate.startswith("does not admit this run's initial state")
    assert rest.summary()["why_no_certificate"] == rest.why_no_certificate
    assert "no certificate: the sampled law's certificate does not admit" in " ".join(str(rest.summary()).split())
    held = _run(setting, plant, duration=0.05)
    assert held.verdict == "held" and held.why_no_certificate == "" and "no certificate" not in str(held.summary())
    # both numbers the docs quote: |b∞|₂ (ultimate_bound) and the largest per-joint b_i∞ (max_joint_bound)
    cert = setting[3]
    assert held.max_joint_bound == pytest.approx(cert.ultimate.max()) and rest.max_joint_bound != rest.max_joint_bound
    assert f"(|b∞|₂; largest joint {cert.ultimate.max():.3g} rad)" in str(held.summary())


def test_a_run_longer_than_the_certificate_s_span_gets_no_verdict(setting, ur5, caplog):
    """One period of this reference covers every t (span inf); a tube proven over 0.05 s covers only that."""
    law, unc, ref, cert = setting
    assert cert.constants.span == float("inf")
    short = tube_constants(ur5, unc, ref, 0.05, 0.05, 0.4)
    assert short.span == 0.05
    res = _run_with_certificate(setting, certify_sampled(short, unc.r0, SIGMA, OMEGA, H), caplog, 0.1)
    assert res.certificate is None and res.verdict == "n/a"
    assert "covers t ∈ [0, 0.05] s" in caplog.text


def test_a_saturating_plant_is_covered_only_within_the_torque_bound(setting, ur5, caplog):
    """Limits below the certificate's torque bound (0.9× it): the loop may saturate, no verdict; limits above it (the
    URDF's), held. On this set at 5 kHz the bound fits the URDF's effort limits (150/28 N·m; the shoulder's with
    under 1 % to spare, measured 2026-12-25): with the one-sided mass bounds the deadbeat's worst case X∞/h is less than half of what ±r0 gave
    (the shoulder's bound was 288 N·m then)."""
    law, unc, ref, cert = setting
    tau = cert.torque_bound()
    assert np.all(tau <= ur5.model.effortLimit)
    plant = pr.perturb_inertia(ur5, (0.8, 1.4), seed=0)
    v0 = ref(0.0)[1]
    with caplog.at_level(logging.WARNING, logger="pinrobust.simulation"):
        res = pr.simulate(plant, law, ref, v0=v0, dt=1e-4, mode="zoh", control_rate=1 / H, duration=0.1,
                          torque_limit=0.9 * tau)
    assert res.certificate is None and res.verdict == "n/a"
    assert "the loop may saturate" in caplog.text
    res = pr.simulate(plant, law, ref, v0=v0, dt=1e-4, mode="zoh", control_rate=1 / H, duration=0.1,
                      torque_limit="effort")
    assert res.certificate is cert and res.verdict == "held"


def test_a_run_outside_the_bound_is_violated(setting, ur5):
    """The verdict can fail: a certificate whose box is 100× too small (its values tampered) is violated by the
    same run that the true one holds."""
    law, unc, ref, cert = setting
    small = dataclasses.replace(cert, values={**cert.values, "X_inf": cert.X_inf / 100, "Xi_inf": cert.Xi_inf / 100})
    law.certificate = small
    try:
        res = _run(setting, pr.perturb_inertia(ur5, (0.8, 1.4), seed=0), duration=0.5)
    finally:
        law.certificate = cert
    assert res.certificate is small and res.verdict == "violated"


def test_certify_refuses_a_design_it_does_not_cover(setting, ur5):
    _, unc, ref, _ = setting
    with pytest.raises(InvalidParameterError, match=r"phi_norm='exact'"):
        pr.SampledRobustTracking(ur5, H, SIGMA, OMEGA, unc).certify(ref, 1.0, 0.05, 0.4)
    with pytest.raises(InvalidParameterError, match="one σ and one ω for all joints"):
        pr.SampledRobustTracking(ur5, H, [-4.0] * 5 + [-8.0], OMEGA, unc, phi_norm="exact").certify(ref, 1.0, 0.05, 0.4)


@pytest.mark.parametrize("which", ["thin", "layered"])
def test_noise_torque_gain_bounds_the_torque_s_response_to_velocity_noise(setting, layered, ur5, which):
    """At samples of a certified run, a velocity measurement error δ (|δ| = 1e-4 rad/s, random and along each row of
    M̂, the worst direction for the deadbeat M̂δ/(h + θ)) moves u_i by at most G_i|δ|; the bound is sharp on the heavy
    joints (measured 2026-12-25 at 5 and 10 kHz: 0.87–0.93 of it on the shoulder and elbow). The 1/(h + θ) term is
    most of it: ~2.3e4 N·m per rad/s on the shoulder at 5 kHz with the thin layer, 2.4× less with θ = 0.3 ms."""
    import pinocchio as pin

    law, unc, ref, cert = setting if which == "thin" else layered
    G = cert.noise_torque_gain()
    assert G.shape == (ur5.nv,) and np.all(G > 0)
    tau = H + cert.layer
    assert G[1] > 0.9 * np.sqrt(cert.constants.M_diag[1]) * cert.constants.ell / tau  # the layer's 1/(h + θ) dominates
    if which == "layered":
        assert np.all(G < setting[3].noise_torque_gain() / 2.3)
    res = _run((law, unc, ref, cert), pr.perturb_inertia(ur5, (0.8, 1.4), seed=1), duration=0.3)
    rng = np.random.default_rng(0)
    data = ur5.create_data()
    eps, worst = 1e-4, np.zeros(ur5.nv)
    for j in range(0, len(res.t), 60):
        q, v = res.q[j], res.v[j]
        assert np.linalg.norm(v) + eps <= cert.constants.V_bar  # the measured velocity stays in the tube's ball
        yd, yd_dot, yd_ddot = ref(res.t[j])
        u0 = law.torque(q, v, yd, yd_dot, yd_ddot).copy()
        Mh = pin.crba(ur5.model, data, q)
        Mh = np.triu(Mh) + np.triu(Mh, 1).T
        for d in [*Mh, *rng.normal(size=(4, ur5.nv))]:
            for delta in (eps * d / np.linalg.norm(d), -eps * d / np.linalg.norm(d)):
                du = np.abs(law.torque(q, v + delta, yd, yd_dot, yd_ddot) - u0)
                worst = np.maximum(worst, du / (eps * G))
    assert np.all(worst <= 1.0), worst
    assert worst[:3].max() > 0.8, worst  # sharp where the deadbeat's M̂δ/h aligns with ‖L‖'s direction


def test_the_summary_figure_names_the_boundary_layer(layered, ur5):
    """With θ > 0 the |W| panel's ratio is the kernel's |Φ⁻¹v|/((h + θ)γ⁻¹ψ) (found reading the change: it was
    labelled with h and 'thin layer')."""
    pytest.importorskip("matplotlib")
    import matplotlib.pyplot as plt

    from pinrobust import plots

    res = _run(layered, pr.perturb_inertia(ur5, (0.8, 1.4), seed=0), duration=0.1)
    fig = plots.plot_summary(res)
    ax_w = fig.axes[2]
    assert ax_w.get_title() == "robust term against its ball (boundary layer θ)"
    assert [ln.get_label() for ln in ax_w.get_lines()] == ["|Φ⁻¹v|/((h + θ)γ⁻¹ψ)", "1: the correction is clipped above"]
    plt.close(fig)


def test_the_summary_figure_names_the_certificate_and_the_thin_layer(setting, ur5):
    pytest.importorskip("matplotlib")
    import matplotlib.pyplot as plt

    from pinrobust import plots

    res = _run(setting, pr.perturb_inertia(ur5, (0.8, 1.4), seed=0), duration=0.1)
    assert res.verdict == "held"
    fig = plots.plot_summary(res)
    assert fig._suptitle.get_text().endswith("sampled-data certificate verdict: held")
    ax_w = fig.axes[2]
    assert ax_w.get_title() == "robust term against its ball (thin layer)"
    assert [ln.get_label() for ln in ax_w.get_lines()] == ["|Φ⁻¹v|/(hγ⁻¹ψ)", "1: the deadbeat step is clipped above"]
    plt.close(fig)


def test_a_plant_outside_the_one_sided_bounds_is_not_monitored_as_within(setting, ur5):
    """Found in review of the design radius (2026-12-25): the monitor checked only ‖L⁻¹ΔML⁻ᵀ‖ ≤ r0, but the certificate's
    proof uses the one-sided −a M̂ ⪯ ΔM ⪯ b M̂. Every body × 0.7 has r = 0.3 ≤ r0 = 0.4 yet ΔM = −0.3 M̂ < −a M̂ (a = 0.2):
    outside the set the certificate was proven for, so its assumptions did not hold and the run cannot be 'held'; the
    continuous law's Theorem 2.1, which uses r0 alone, still counts it as within."""
    law, unc, ref, cert = setting
    assert cert.mass_bounds == (pytest.approx(0.2), pytest.approx(0.4))
    res = _run(setting, pr.perturb_inertia(ur5, scale=0.7), duration=0.2)
    assert res.certificate is cert
    assert np.nanmax(res.r_actual) == pytest.approx(0.3, rel=1e-6) and np.nanmin(res.mass_spectrum[:, 0]) == \
        pytest.approx(-0.3, rel=1e-6)
    assert not res.assumptions_held and res.verdict != "held"
    ok = _run(setting, pr.perturb_inertia(ur5, scale=0.8), duration=0.2)  # the vertex a = 0.2 itself: within
    assert ok.assumptions_held and ok.verdict == "held"
    robust = pr.simulate(pr.perturb_inertia(ur5, scale=0.7), pr.RobustTracking(ur5, -4.0, 4.0, 10.0, unc), ref,
                         duration=0.05, dt=2e-4)
    assert robust.assumptions_held  # r ≤ r0 is all Theorem 2.1 asks
    print(f"\n[× 0.7] verdict {res.verdict!r}")


# ---- velocity measurement noise (§10 of the draft): the law fed q̇_k + n_k, |n_k| ≤ ε_v ----
#: rad/s: at 5 kHz the thin layer's wrist bound grows from 0.014 to 0.018 rad with it; 1e-3 rad/s breaks C6 (the
#: saturated steps' margin loses p⁻ε_x/h to the noise), which a layer θ restores (test below)
EPS_V = 5e-4


def _noise_certified(ur5, **noise):
    """The 5 kHz law on the demo set, certified on the given tube for ``noise`` (``velocity_noise=``, ...)."""
    unc = pr.Uncertainty.from_scaling(ur5, (0.8, 1.4))
    ref = pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3)
    law = pr.SampledRobustTracking(ur5, H, SIGMA, OMEGA, unc, phi_norm="exact")
    cert = law.certify(ref, 1 / 0.3, 0.05, 0.4, **noise)
    return law, unc, ref, cert


@pytest.fixture(scope="module")
def noisy(ur5):
    return _noise_certified(ur5, velocity_noise=EPS_V)


def _noisy_run(setting, noise, plant=None, duration=1.0, disturbance=None):
    law, unc, ref, _ = setting
    return pr.simulate(plant or law.robot, law, ref, v0=ref(0.0)[1], dt=1e-4, mode="zoh", control_rate=1 / H,
                       duration=duration, disturbance=disturbance, velocity_noise=noise)


def test_a_noise_certificate_is_wider_and_keeps_room_for_the_measured_velocity(noisy, setting, ur5):
    """ε_v enters the forcing (ψ_n), the saturated margin and the tube's velocity half (Ē_d − ε_v)."""
    cert, exact = noisy[3], setting[3]
    assert cert.holds and cert.velocity_noise == EPS_V and cert.admits(np.zeros(ur5.nv), 0.0, 0.0)
    assert np.all(cert.ultimate > exact.ultimate) and np.all(cert.ultimate < 1.5 * exact.ultimate)
    assert cert.values["psi_n"] == pytest.approx(
        cert.values["p_plus"] * cert.constants.ell * EPS_V * (1 / H + 2 * abs(SIGMA) + cert.constants.ell_Nv))
    assert cert.Ed_room == pytest.approx(0.4 - EPS_V)
    assert np.all(cert.torque_bound() > exact.torque_bound())
    assert "velocity noise ≤ 0.0005 rad/s" in cert.describe()


@pytest.mark.parametrize("case", ["random", "bangbang-wrist", "bias-shoulder", "hiding-joint5"])
def test_noisy_runs_are_held_within_the_noise_certificate(noisy, ur5, case):
    """Noise of the full size ε_v at every sample (random in the ball, ±ε_v on the wrist flipped every sample, a
    constant bias on the heavy shoulder's velocity, the adversary that hides s from the robust term together with the
    wrist's disturbance of the full declared ψ̄_N): held, within the per-joint bound and the torque bound."""
    law, unc, ref, cert = noisy
    plant, dist = pr.perturb_inertia(ur5, (0.8, 1.4), seed=0), None
    noise = {"random": lambda: pr.RandomNoise(EPS_V, ur5.nv, seed=0),
             "bangbang-wrist": lambda: pr.SquareWaveNoise(EPS_V, np.eye(6)[5], flip_every=H),
             "bias-shoulder": lambda: pr.SquareWaveNoise(EPS_V, np.eye(6)[1]),
             "hiding-joint5": lambda: pr.HidingNoise(EPS_V, ref, SIGMA)}[case]()
    if case == "hiding-joint5":
        plant, dist = ur5, JointTargeted(ur5, ref, unc.psi_n_bar_at, joint=5, sigma=SIGMA)
    res = _noisy_run(noisy, noise, plant, disturbance=dist)
    assert res.velocity_noise.shape == res.v.shape
    assert np.linalg.norm(res.velocity_noise, axis=1).max() <= EPS_V * (1 + 1e-12)
    assert res.summary()["max_velocity_noise"] == pytest.approx(np.linalg.norm(res.velocity_noise, axis=1).max())
    table = str(res.summary())
    assert "max velocity noise |n_k|" in table  # the printed table says the law was fed noise
    assert "certificate verdict" in table and "Theorem 2.1 verdict" not in table  # the sampled law's words
    assert res.certificate is cert and res.verdict == "held", case
    assert res.max_component_ratio <= 1.0
    assert np.all(np.abs(res.u).max(axis=0) <= cert.torque_bound())
    print(f"\n[{case}] worst |e_i|/b_i(t) = {res.max_component_ratio:.3g}")


def test_noise_beyond_what_the_certificate_allows_gets_no_verdict(noisy, setting, ur5, caplog):
    """The exact-measurement certificate does not cover a noisy run, nor a noise certificate a run with more noise
    than its ε_v: no bound, and the warning says by how much."""
    with caplog.at_level(logging.WARNING, logger="pinrobust.simulation"):
        res = _noisy_run(setting, pr.RandomNoise(1e-4, ur5.nv), duration=0.05)
    assert res.certificate is None and res.verdict == "n/a"
    assert "allows velocity noise |n_k| ≤ 0 rad/s; this run's reaches" in caplog.text
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="pinrobust.simulation"):
        res = _noisy_run(noisy, pr.SquareWaveNoise(1.01 * EPS_V, np.ones(6)), duration=0.05)
    assert res.certificate is None and res.verdict == "n/a"
    assert "allows velocity noise |n_k| ≤ 0.0005 rad/s; this run's reaches 0.000505 rad/s" in caplog.text


def test_velocity_noise_is_refused_where_it_means_nothing(setting, ur5):
    law, unc, ref, _ = setting
    ct = pr.RobustTracking(ur5, SIGMA, OMEGA, 0.05, unc)
    with pytest.raises(InvalidParameterError, match="measurement error at the control samples of a zero-order-hold "
                                                    "loop; expected mode='zoh'"):
        pr.simulate(ur5, ct, ref, duration=0.01, velocity_noise=pr.RandomNoise(1e-3, ur5.nv))
    with pytest.raises(InvalidParameterError, match="velocity_noise must be a callable"):
        _noisy_run(setting, 1e-3, duration=0.01)
    with pytest.raises(pr.exceptions.ShapeError, match=r"velocity_noise\(t, q, v\) output"):
        _noisy_run(setting, lambda t, q, v: np.zeros(3), duration=0.01)
    with pytest.raises(pr.exceptions.NonFiniteError, match=r"velocity_noise\(t, q, v\) output"):
        _noisy_run(setting, lambda t, q, v: np.full(6, np.nan), duration=0.01)
    with pytest.raises(InvalidParameterError, match=r"velocity_noise must be < the tube's velocity radius Ē_d = 0.4"):
        certify_sampled(setting[3].constants, unc.r0, SIGMA, OMEGA, H, velocity_noise=0.4)
    with pytest.raises(InvalidParameterError, match="velocity_noise"):
        law.certify(ref, 1 / 0.3, 0.05, 0.4, velocity_noise=-1e-3)


def test_a_certificate_the_noise_breaks_says_so_and_what_to_try(ur5):
    """5 kHz with 5e-3 rad/s of velocity noise on the demo set: the tube iteration ends on C6, and the reason names the
    noise's share of the saturated steps' margin and the remedies (measured 2026-12-25; 1e-3 rad/s is carried)."""
    unc = pr.Uncertainty.from_scaling(ur5, (0.8, 1.4))
    ref = pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3, phase=np.pi / 2)
    law = pr.SampledRobustTracking(ur5, H, SIGMA, OMEGA, unc, phi_norm="exact")
    law.certify(ref, velocity_noise=5e-3)
    why = law.why_not_certified
    assert why.startswith("C6 saturated steps do not push out of the box")
    assert ("with velocity noise 0.005 rad/s: the saturated steps' margin loses about 2ε_x/(h + θ), "
            "ε_x ≤ ℓ(|ε_v| + |σ||ε_q|)") in why
    law.certify(ref)  # the same law without noise: certified, and the reason is gone
    assert law.why_not_certified == ""


# ---- position measurement noise (§11 of the draft): the law fed (q_k + δ_k, q̇_k + n_k), |δ_k| ≤ ε_q ----
#: rad: an encoder's resolution is ~1e-5 rad; 1e-4 rad (ten times that) with the velocity noise above, at 5 kHz
EPS_Q = 1e-4


@pytest.fixture(scope="module")
def both(ur5):
    return _noise_certified(ur5, velocity_noise=EPS_V, position_noise=EPS_Q)


def test_a_position_noise_certificate_is_wider_and_keeps_room_for_the_measured_position(both, noisy, ur5):
    """ε_q enters ε_x (as |σ|ε_q), ψ_n (I22ᵖ), δc, Q̄_w and the tube's position half (Ē_i − ε_q); with ε_q = 0 the
    certificate is §10's exactly."""
    cert, vel_only = both[3], noisy[3]
    c, v = cert.constants, cert.values
    assert cert.holds and cert.position_noise == EPS_Q and cert.admits(np.zeros(ur5.nv), 0.0, 0.0)
    assert np.all(cert.ultimate > vel_only.ultimate) and np.all(cert.ultimate < 1.5 * vel_only.ultimate)
    assert v["eps_x"] == pytest.approx(c.ell * (EPS_V + abs(SIGMA) * EPS_Q))
    assert v["rho_q"] == pytest.approx(np.expm1(c.ell_W * EPS_Q)) and v["g_q"] == pytest.approx(np.sqrt(1 + v["rho_q"]))
    w2 = SIGMA ** 2 + OMEGA ** 2
    assert v["psi_n"] == pytest.approx(v["p_plus"] * (
        v["eps_x"] / H + c.ell * (2 * abs(SIGMA) * EPS_V + w2 * EPS_Q) + v["rho_q"] * (c.ell * v["U_hat"] + v["g_q"] * v["c_hat"])
        + c.ell_Nv * c.ell * EPS_V + v["g_q"] * c.ell_Nq * EPS_Q))
    assert c.E_box is None and cert.E_room == pytest.approx(0.05 - EPS_Q)  # the given tube is a ball, Ē = 0.05 rad
    assert cert.Ed_room == pytest.approx(c.Ed_bar - EPS_V)
    assert np.all(cert.torque_bound() > vel_only.torque_bound())
    assert "position noise ≤ 0.0001 rad" in cert.describe()
    # ε_q = 0 on the same constants: §10's certificate, every value equal
    same = certify_sampled(c, both[1].r0, SIGMA, OMEGA, H, mass_bounds=both[1].mass_interval, velocity_noise=EPS_V)
    zero = certify_sampled(c, both[1].r0, SIGMA, OMEGA, H, mass_bounds=both[1].mass_interval, velocity_noise=EPS_V,
                           position_noise=0.0)
    assert same.values == zero.values and zero.values["rho_q"] == 0.0 and zero.values["g_q"] == 1.0


@pytest.mark.parametrize("case", ["random", "hiding-joint5", "heavy-vertex1.4", "bangbang-elbow"])
def test_runs_with_position_noise_are_held_within_its_certificate(both, ur5, case):
    """Position noise of the full size ε_q at every sample (with random velocity noise of the full ε_v): random in the
    ball; the adversary that hides s (δ along s) with the wrist's disturbance of the full declared ψ̄_N; along M̂'s
    heavy direction on a vertex plant; bang-bang on the elbow, the joint that moves M̂ most: held, within the per-joint
    bound and the torque bound, and the summary says how much noise the law was fed."""
    law, unc, ref, cert = both
    plant, dist = pr.perturb_inertia(ur5, (0.8, 1.4), seed=0), None
    pos = {"random": lambda: pr.RandomNoise(EPS_Q, ur5.nv, seed=0),
           "hiding-joint5": lambda: pr.HidingNoise(EPS_Q, ref, SIGMA),
           "heavy-vertex1.4": lambda: pr.HeavyNoise(EPS_Q, ref, SIGMA, ur5),
           "bangbang-elbow": lambda: pr.SquareWaveNoise(EPS_Q, np.eye(6)[2], flip_every=H)}[case]()
    if case == "hiding-joint5":
        plant, dist = ur5, JointTargeted(ur5, ref, unc.psi_n_bar_at, joint=5, sigma=SIGMA)
    elif case == "heavy-vertex1.4":
        plant = pr.perturb_inertia(ur5, scale=1.4)
    res = pr.simulate(plant, law, ref, v0=ref(0.0)[1], dt=1e-4, mode="zoh", control_rate=1 / H, duration=1.0,
                      disturbance=dist, velocity_noise=pr.RandomNoise(EPS_V, ur5.nv, seed=1), position_noise=pos)
    assert res.position_noise.shape == res.v.shape
    assert np.linalg.norm(res.position_noise, axis=1).max() == pytest.approx(EPS_Q, rel=0.05 if case == "random" else 1e-9)
    assert res.summary()["max_position_noise"] == pytest.approx(np.linalg.norm(res.position_noise, axis=1).max())
    assert "max position noise |δ_k|" in str(res.summary())
    assert res.certificate is cert and res.verdict == "held", case
    assert res.max_component_ratio <= 1.0
    assert np.all(np.abs(res.u).max(axis=0) <= cert.torque_bound())
    print(f"\n[{case}] worst |e_i|/b_i(t) = {res.max_component_ratio:.3g}")


def test_position_noise_beyond_the_certificate_or_where_it_means_nothing_is_refused(both, noisy, setting, ur5, caplog):
    """A certificate without position noise does not cover a run fed q + δ (no bound, and the warning says so); bad
    position noise is a package error that names it."""
    law, unc, ref, _ = noisy
    with caplog.at_level(logging.WARNING, logger="pinrobust.simulation"):
        res = pr.simulate(ur5, law, ref, v0=ref(0.0)[1], dt=1e-4, mode="zoh", control_rate=1 / H, duration=0.05,
                          position_noise=pr.RandomNoise(1e-5, ur5.nv))
    assert res.certificate is None and res.verdict == "n/a"
    assert "allows position noise |δ_k| ≤ 0 rad; this run's reaches" in caplog.text
    ct = pr.RobustTracking(ur5, SIGMA, OMEGA, 0.05, unc)
    with pytest.raises(InvalidParameterError, match="position_noise is a measurement error at the control samples"):
        pr.simulate(ur5, ct, ref, duration=0.01, position_noise=pr.RandomNoise(1e-5, ur5.nv))
    zoh = dict(dt=1e-4, mode="zoh", control_rate=1 / H, duration=0.01)
    with pytest.raises(InvalidParameterError, match=r"position_noise must be a callable \(t, q, v\) -> vector \[rad\]"):
        pr.simulate(ur5, law, ref, position_noise=1e-5, **zoh)
    with pytest.raises(pr.exceptions.ShapeError, match=r"position_noise\(t, q, v\) output \[rad\]"):
        pr.simulate(ur5, law, ref, position_noise=lambda t, q, v: np.zeros(2), **zoh)
    with pytest.raises(InvalidParameterError, match="position_noise must be < the tube's position radius Ē = 0.05 rad"):
        certify_sampled(both[3].constants, unc.r0, SIGMA, OMEGA, H, position_noise=0.05)
    box = dataclasses.replace(both[3].constants, E_box=np.full(6, 0.01))  # a box: its smallest radius
    with pytest.raises(InvalidParameterError, match="position radius min Ē_i = 0.01 rad"):
        certify_sampled(box, unc.r0, SIGMA, OMEGA, H, position_noise=0.02)
    with pytest.raises(InvalidParameterError, match="position_noise"):
        law.certify(ref, 1 / 0.3, 0.05, 0.4, position_noise=-1e-5)
    kinova = pr.load_robot("kinova")  # continuous joints: q + δ is not a point of a Euclidean tube
    k_law = pr.SampledRobustTracking(kinova, H, SIGMA, OMEGA, pr.Uncertainty.from_scaling(kinova, (0.8, 1.4)),
                                     phi_norm="exact")
    with pytest.raises(InvalidParameterError, match=r"covers only position noise on a Euclidean configuration \(this "
                                                    r"robot has continuous joints, nq = 9 ≠ nv = 6\)"):
        k_law.certify(pr.Sinusoid(np.zeros(6), 0.1, 0.3), position_noise=1e-5)


# ---- per-joint noise bounds (§12): |n_i| ≤ ε_i, charged by each joint's own √M̂_ii ----
#: rad/s: 1e-3 on each wrist joint, 5e-5 on the others; as one Euclidean bound (|ε|₂ = 1.7e-3) it breaks C6 at 5 kHz
WRIST_NOISE = np.array([5e-5, 5e-5, 5e-5, 1e-3, 1e-3, 1e-3])


def test_per_joint_noise_bounds_carry_a_noisy_wrist_the_euclidean_bound_cannot(ur5, caplog):
    """The per-joint certificate holds where the Euclidean one of the same box fails (C6), its whitened size is
    Σ_i √(sup M̂_ii) ε_i, a run with noise in that box (random, and a bang-bang on the wrist) is held, and a run whose
    noise leaves the box on one joint gets no verdict, the warning naming the joint."""
    law, unc, ref, cert = _noise_certified(ur5, velocity_noise=WRIST_NOISE)
    c, v = cert.constants, cert.values
    assert cert.holds and cert.admits(np.zeros(ur5.nv), 0.0, 0.0)
    assert v["w_v"] == pytest.approx(float(np.sqrt(c.M_diag) @ WRIST_NOISE)) and v["w_v"] < c.ell * cert.velocity_noise
    assert cert.velocity_noise == pytest.approx(np.linalg.norm(WRIST_NOISE))
    assert "velocity noise ≤ [" in cert.describe() and "rad/s per joint" in cert.describe()
    euclid = certify_sampled(c, unc.r0, SIGMA, OMEGA, H, mass_bounds=unc.mass_interval,
                             velocity_noise=float(np.linalg.norm(WRIST_NOISE)))
    assert "C6 saturated steps do not push out of the box" in euclid.failed
    for noise in (pr.RandomNoise(WRIST_NOISE, ur5.nv, seed=0), pr.SquareWaveNoise(1e-3, np.eye(6)[5], flip_every=H)):
        res = pr.simulate(pr.perturb_inertia(ur5, (0.8, 1.4), seed=0), law, ref, v0=ref(0.0)[1], dt=1e-4, mode="zoh",
                          control_rate=1 / H, duration=0.5, velocity_noise=noise)
        assert res.verdict == "held" and res.max_component_ratio <= 1.0
        assert np.all(np.abs(res.u).max(axis=0) <= cert.torque_bound())
    with caplog.at_level(logging.WARNING, logger="pinrobust.simulation"):
        res = pr.simulate(ur5, law, ref, v0=ref(0.0)[1], dt=1e-4, mode="zoh", control_rate=1 / H, duration=0.05,
                          velocity_noise=pr.SquareWaveNoise(1e-4, np.eye(6)[0]))  # 2× joint 1's bound
    assert res.verdict == "n/a"
    assert "allows velocity noise |n_k,1| ≤ 5e-05 rad/s on joint 1; this run's reaches 0.0001 rad/s" in caplog.text
    with pytest.raises(InvalidParameterError, match=r"velocity_noise must be a number ≥ 0 \[rad/s\] \(a bound on the "
                                                    r"Euclidean norm\) or 6 per-joint bounds ≥ 0, got 2 values \[0.001, 0.001\]"):
        certify_sampled(c, unc.r0, SIGMA, OMEGA, H, velocity_noise=[1e-3, 1e-3])
    with pytest.raises(InvalidParameterError, match="6 per-joint bounds ≥ 0"):
        law.certify(ref, 1 / 0.3, 0.05, 0.4, position_noise=-np.ones(6))


def test_per_joint_position_bounds_keep_each_joint_s_room_in_the_box_tube(both):
    """A box tube keeps ``Ē_i − ε_q,i`` per joint for per-joint position bounds (the ball, ``Ē − |ε_q|₂``)."""
    c = dataclasses.replace(both[3].constants, E_box=np.full(6, 0.02), E_bar=0.05)
    eps = np.array([1e-3, 1e-3, 1e-3, 1e-4, 1e-4, 1e-4])
    cert = certify_sampled(c, both[1].r0, SIGMA, OMEGA, H, position_noise=eps)
    assert np.allclose(cert.E_room, 0.02 - eps)
    ball = certify_sampled(dataclasses.replace(c, E_box=None), both[1].r0, SIGMA, OMEGA, H, position_noise=eps)
    assert ball.E_room == pytest.approx(0.05 - np.linalg.norm(eps))
