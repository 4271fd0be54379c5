"""pinrobust.tuning: tune_theta's θ puts the boundary-layer gain × period at the target c at the worst
sampled state, scales as √h, and states_along reports the law's own ψ."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pinrobust as pr
from pinrobust import tuning
from pinrobust.controllers.robust_tracking import SAFE_GAIN_STEP

SIGMA, OMEGA = -4.0, 4.0
DURATION, SAMPLES = 2.0, 40


def _setup(ur5, phi):
    """A reference and a declaration for Φ: the proven scaling bounds for Cholesky, a constant one for Φ = I."""
    ref = pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3)
    unc = pr.Uncertainty.from_scaling(ur5, (0.8, 1.2)) if phi == "cholesky" else pr.Uncertainty(0.2, 5.0)
    return ref, unc


def _tune(ur5, rate, phi, **kw):
    ref, unc = _setup(ur5, phi)
    return pr.tune_theta(ur5, rate, ref, unc, SIGMA, OMEGA, phi=phi, duration=DURATION, samples=SAMPLES, **kw)


@pytest.mark.parametrize("shaped", [True, False])
@pytest.mark.parametrize("phi", ["cholesky", "identity"])
def test_theta_puts_gain_times_period_at_the_target_at_the_worst_state(ur5, phi, shaped):
    """Recomputed with the law itself: RobustTracking(θ).boundary_layer_gain(q, ψ·psi_margin) × h over
    the sampled states peaks at exactly c (tune_theta's closed form λ(sθ) = λ(θ)/s² is exact; only
    rounding of one eigvalsh and a square root differ, ~1e-15 relative, so 1e-12 is ample; a wrong
    scaling law or a missed ψ margin moves it at order 1)."""
    ref, unc = _setup(ur5, phi)
    rate, margin, c = 1000.0, 2.0, SAFE_GAIN_STEP
    tuned = _tune(ur5, rate, phi, shaped=shaped, psi_margin=margin, c=c)
    assert tuned.period == 1.0 / rate and tuned.gain_step == pytest.approx(c, rel=1e-12)
    law = pr.RobustTracking(ur5, SIGMA, OMEGA, tuned.theta, unc, phi=phi)
    states = tuning.states_along(ur5, ref, unc, SIGMA, OMEGA, phi, DURATION, SAMPLES)
    steps = np.array([law.boundary_layer_gain(st.q, margin * st.psi) * tuned.period for st in states])
    assert np.max(steps) == pytest.approx(c, rel=1e-12)
    assert np.min(steps) < 0.99 * c  # the states differ: the maximum is a real choice of the worst one
    assert tuned.gain == pytest.approx(np.max(steps) / tuned.period, rel=1e-12)


@pytest.mark.parametrize("phi", ["cholesky", "identity"])
def test_theta_scales_as_the_square_root_of_the_period(ur5, phi):
    """λ_max(G) ∝ 1/θ² and the target is λ_max h = c, so halving the rate (h → 2h) multiplies θ, and
    δ_H ∝ max θ, by √2 (exact but for the rounding of one square root: 1e-12 relative)."""
    fast, slow = _tune(ur5, 1000.0, phi), _tune(ur5, 500.0, phi)
    np.testing.assert_allclose(slow.theta, math.sqrt(2.0) * fast.theta, rtol=1e-12)
    assert slow.delta_h == pytest.approx(math.sqrt(2.0) * fast.delta_h, rel=1e-12)
    assert slow.gain_step == pytest.approx(fast.gain_step, rel=1e-12)


def test_unshaped_theta_is_uniform(ur5):
    """shaped=False: one θ for every component (exactly: s × ones); shaped: θ_i ∝ √max(D ΦΦᵀ Dᵀ)_ii / ω_i
    differs between the UR5's heavy and light joints."""
    uniform, shaped = _tune(ur5, 1000.0, "cholesky", shaped=False), _tune(ur5, 1000.0, "cholesky", shaped=True)
    assert np.all(uniform.theta == uniform.theta[0]) and uniform.theta[0] > 0
    assert np.max(shaped.theta) / np.min(shaped.theta) > 2.0
    assert uniform.delta_h == pytest.approx(float(uniform.theta[0]) * math.sqrt(
        (1 - 2 * 0.2) / (1 - 0.2) / (4 * 4.0)), rel=1e-12)  # δ_H = max θ (γ/(4β_H))^½, γ = 0.6/0.8, β_H = 4


@pytest.mark.parametrize("phi", ["cholesky", "identity"])
def test_states_along_reports_the_laws_psi(ur5, phi):
    """Each LoopState's ψ is what RobustTracking computes at that state (q = yd, q̇ = ẏd, any θ: θ does not
    enter ψ): the same compiled computation on the same inputs, so equal to the bit. It is also (3.24)
    with e = ė = 0, U = ÿd: r0‖Φ⁻¹‖|ÿd|/(1 − r0) + ψ̄_N/(1 − r0), ‖Φ⁻¹‖ from Φ's numpy evaluation (for
    Cholesky the default certified bound, itself ≥ √λ_max(M̂)), 1 for Φ = I (1e-12 relative)."""
    ref, unc = _setup(ur5, phi)
    states = tuning.states_along(ur5, ref, unc, SIGMA, OMEGA, phi, DURATION, SAMPLES)
    assert len(states) == SAMPLES
    np.testing.assert_array_equal([st.t for st in states], np.linspace(0.0, DURATION, SAMPLES))
    law = pr.RobustTracking(ur5, SIGMA, OMEGA, 0.05, unc, phi=phi)
    r0 = unc.r0
    for st in states[::3]:
        yd, yd_dot, yd_ddot = ref(st.t)
        np.testing.assert_array_equal(st.q, ur5.q_from_coordinates(yd))
        np.testing.assert_array_equal(st.v, yd_dot)
        np.testing.assert_array_equal(st.D, -np.eye(6))
        law.torque(st.q, st.v, yd, yd_dot, yd_ddot, st.t)
        assert law.last.psi == st.psi
        inv_norm = pr.phi.as_phi(phi).inv_norm(st.M)  # Cholesky's default: the certified bound ≥ √λ_max(M̂)
        if phi == "cholesky":
            assert inv_norm >= math.sqrt(np.linalg.eigvalsh(st.M)[-1]) * (1 - 1e-12)
        psi = r0 * inv_norm / (1 - r0) * np.linalg.norm(yd_ddot) + unc.psi_n_bar_at(st.q, st.v, st.t) / (1 - r0)
        assert st.psi == pytest.approx(psi, rel=1e-12)


def test_tuning_arguments(ur5):
    unc = pr.Uncertainty.from_scaling(ur5, (0.9, 1.1))
    ref = pr.Sinusoid(ur5.q0)
    for kwargs, message in [
        (dict(omega=-4), r"omega must be > 0 \(imaginary part of the error poles"),
        (dict(psi_margin=float("nan")), r"psi_margin must be a finite number \(the safety factor on ψ, ≥ 1\), got nan"),
        (dict(samples=0), r"samples must be ≥ 1 \(the number of sample times\)"),
        (dict(duration=-1.0), r"duration must be > 0 \(the time span of the reference sampled"),
    ]:
        with pytest.raises(pr.exceptions.InvalidParameterError, match=message):
            pr.tune_theta(ur5, 1000.0, ref, unc, **kwargs)
