"""Choosing θ for a control rate (spec §8), and the poles of the sampled-data law for a rate (:func:`tune_sampled`).

Inside the boundary layer the law is linear with gain
``G = (ψ/γ)² D1E0 Φ Φᵀ D1E0ᵀ diag(1/(θ_i² ω_i²))``; a loop of period ``h``
resolves it only if ``λ_max(G) h ≲ c`` (:data:`~pinrobust.controllers.SAFE_GAIN_STEP`).
Because ``G ∝ 1/θ²`` for θ scaled as a whole, the smallest θ a rate supports
follows in closed form once its shape is fixed. The shape
``θ_i ∝ √max(M̂⁻¹)_ii / ω_i`` (worst case along the motion) keeps heavy joints
tight and lets only light ones loosen; a uniform shape is dictated by the
lightest link.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np
import pinocchio as pin

from .controllers.robust_tracking import SAFE_GAIN_STEP, RobustTracking, boundary_layer_gain
from .phi import as_phi
from .error_functions import ErrorFunction, JointSpaceError
from .controllers.base import pole_parameters
from .exceptions import InvalidParameterError, MassMatrixError
from ._validation import broadcast_parameter, count, nonnegative_number, positive_number, real_number
from .guarantee import beta_h
from .references import Reference
from .robot import Robot
from .uncertainty import Uncertainty

__all__ = ["tune_theta", "ThetaTuning", "states_along", "LoopState", "tune_sampled", "SampledTuning", "PoleCandidate"]

#: The poles :func:`tune_sampled` tries by default: ``σ`` [1/s], each with ``ω = |σ|``.
SAMPLED_SIGMAS = (-2.0, -3.0, -4.0, -6.0, -8.0, -12.0)
#: The law's design radii :func:`tune_sampled` tries, above the declared r0, where the saturated steps' margin fails
#: (C3, C3b, C6): :meth:`pinrobust.Uncertainty.widened`.
DESIGN_RADII = (0.3, 0.4, 0.45)
#: The conditions a wider design radius relaxes (the saturated steps' margin m̄′ and C3b's room).
_MARGIN_CONDITIONS = ("C3 ", "C3b", "C6 ")


@dataclass(frozen=True)
class ThetaTuning:
    """Result of :func:`tune_theta`.

    Attributes:
        theta: Per-component θ to pass to :class:`~pinrobust.RobustTracking`.
        period: Control period or integration step ``h`` it was tuned for [s].
        gain: Predicted worst ``λ_max(G)`` along the reference [1/s].
        gain_step: ``gain × h`` (= the target ``c``).
        delta_h: Guaranteed ultimate error ``δ_H`` (2.23) with this θ.
        component_ultimate: Per-component ultimate bounds ``θ_i (γ/(4β_H))^½`` (Remark 3.2).
    """

    theta: np.ndarray
    period: float
    gain: float
    gain_step: float
    delta_h: float
    component_ultimate: np.ndarray


def tune_theta(
    robot: Robot,
    control_rate: float,
    reference: Reference,
    uncertainty: Uncertainty,
    sigma=-4.0,
    omega=4.0,
    phi="cholesky",
    duration: float = 3.0,
    samples: int = 200,
    c: float = SAFE_GAIN_STEP,
    shaped: bool = True,
    psi_margin: float = 2.0,
    error: Optional[ErrorFunction] = None,
    q0: Optional[np.ndarray] = None,
) -> ThetaTuning:
    """Smallest θ (with a fixed shape) that keeps ``λ_max(G) · h ≤ c`` along a reference.

    The gain is evaluated at states the loop visits when it tracks well: for a
    joint-space error the reference itself (``q = yd``, ``q̇ = ẏd``, ``U = ÿd``);
    for another error function (e.g. :class:`~pinrobust.FramePosition`) the
    states of a computed-torque run on the nominal model from ``q0``. ``ψ`` is
    multiplied by ``psi_margin`` to cover the extra ``|U|`` of a small error and
    the variation between samples.

    Args:
        robot: Nominal model.
        control_rate: Control rate [Hz] (or ``1/dt`` for a continuous-mode simulation).
        reference: The reference the loop will follow.
        uncertainty: Declared bounds (they set ψ and γ; refused when derived for another Φ or robot).
        sigma: Real part of the poles [1/s], as given to the law.
        omega: Imaginary part of the poles [rad/s], as given to the law.
        phi: ``"identity"`` or ``"cholesky"``.
        duration: Time span of the reference sampled [s].
        samples: Number of sample times.
        c: Target ``gain × h``.
        shaped: Shape θ by ``√(D1E0 Φ Φᵀ D1E0ᵀ)_ii`` (True) or keep it uniform.
        psi_margin: Safety factor on ψ (≥ 1).
        error: Error function (default joint space).
        q0: Initial configuration of the sampling run (non-joint errors; default ``robot.q0``).

    Returns:
        The tuning, with the θ and the guaranteed bound it gives.
    """
    control_rate = positive_number("control_rate", control_rate, "the control rate, [Hz]")
    c = positive_number("c", c, "the target gain × period", upper=2.0)
    psi_margin = real_number("psi_margin", psi_margin, "the safety factor on ψ, ≥ 1")
    if psi_margin < 1:
        raise InvalidParameterError(f"psi_margin must be ≥ 1 (the safety factor on ψ), got {psi_margin!r}")
    duration = positive_number("duration", duration, "the time span of the reference sampled, [s]")
    samples = count("samples", samples, "the number of sample times", minimum=1)
    if not isinstance(robot, Robot):
        raise InvalidParameterError(f"robot must be a pinrobust Robot (from load_robot), got {type(robot).__name__}")
    if not isinstance(uncertainty, Uncertainty):
        raise InvalidParameterError(f"uncertainty must be a pinrobust.Uncertainty, got {type(uncertainty).__name__}")
    if not isinstance(reference, Reference):
        raise InvalidParameterError(f"reference must be a pinrobust Reference, got {type(reference).__name__}")
    phi = as_phi(phi)
    if phi.name not in ("identity", "cholesky"):
        raise InvalidParameterError(f"phi must be 'identity' or 'cholesky', got {phi!r}")
    uncertainty.check_applies(robot, phi)
    m = robot.nv
    if reference.size != m:
        raise InvalidParameterError(f"the reference has size {reference.size}, the robot {m} joints")
    sigma, omega = pole_parameters(sigma, omega, m)
    h = 1.0 / control_rate
    gamma = uncertainty.gamma
    states = states_along(robot, reference, uncertainty, sigma, omega, phi, duration, samples, error, q0)
    S_list = [(st.D, phi.gram(st.M)) for st in states]
    psis = [st.psi * psi_margin for st in states]
    diag_max = np.max([np.diag(D @ G @ D.T) for D, G in S_list], axis=0)
    shape = np.sqrt(diag_max) / omega if shaped else np.ones(m)
    shape = shape / np.max(shape)
    l_scale = 1.0 / (shape * omega) ** 2  # 1/(θ_i² ω_i²) for θ = shape
    lam = max(boundary_layer_gain(psi, gamma, D, G, l_scale) for (D, G), psi in zip(S_list, psis))
    # λ_max(G(s·shape)) = lam / s²  →  s = √(lam h / c)
    s = math.sqrt(lam * h / c) if lam > 0 else 1e-3
    theta = s * shape
    ult = math.sqrt(gamma / (4.0 * beta_h(sigma)))
    return ThetaTuning(
        theta=theta,
        period=h,
        gain=lam / s**2,
        gain_step=lam / s**2 * h,
        delta_h=float(np.max(theta)) * ult,
        component_ultimate=theta * ult,
    )


@dataclass(frozen=True)
class LoopState:
    """A state the loop visits when it tracks well, with what the gain depends on there.

    Attributes:
        t: Time [s]. q, v: State. M: ``M̂(q)``. D: ``D1E0``. psi: ``ψ`` (3.24) as the law computes it.
    """

    t: float
    q: np.ndarray
    v: np.ndarray
    M: np.ndarray
    D: np.ndarray
    psi: float


def states_along(robot: Robot, reference: Reference, uncertainty: Uncertainty, sigma, omega, phi, duration: float,
                 samples: int, error: Optional[ErrorFunction] = None, q0=None) -> list[LoopState]:
    """``samples`` states along ``reference`` over ``duration`` [s], with ``M̂``, ``D1E0`` and the law's ``ψ``.

    ψ (3.24) comes from a probe of the law itself at each state (θ does not enter ψ), so it
    is the value the compiled step computes, not a second implementation of it.

    Raises:
        MassMatrixError: ``M̂`` is not positive definite at a sampled state.
    """
    model, data = robot.model, robot.create_data()
    probe = RobustTracking(robot, sigma, omega, 1.0, uncertainty, phi=phi, error=error)
    out = []
    for t, q, v, D, ref in _sample_states(robot, reference, sigma, omega, duration, samples, error, q0):
        M = pin.crba(model, data, q).copy()
        lam_min = float(np.linalg.eigvalsh(M)[0])
        if not lam_min > 0:
            raise MassMatrixError(q, lam_min, "tune_theta")
        probe.torque(q, v, *ref, float(t))
        out.append(LoopState(float(t), q, v, M, D, probe.last.psi))
    return out


def _sample_states(robot, reference, sigma, omega, duration, samples, error, q0):
    """``(t, q, q̇, D1E0, (yd, ẏd, ÿd))`` at the sample times."""
    times = np.linspace(0.0, duration, samples)
    m = robot.nv
    if error is None or isinstance(error, JointSpaceError):
        out = []
        for t in times:
            yd, yd_dot, yd_ddot = reference(t)
            out.append((t, robot.q_from_coordinates(yd), yd_dot, -np.eye(m), (yd, yd_dot, yd_ddot)))
        return out
    from .controllers import ComputedTorque
    from .simulation import simulate

    ct = ComputedTorque(robot, sigma, omega, error=error)
    dt = 1e-3
    res = simulate(robot, ct, reference, q0=np.array(robot.q0 if q0 is None else q0), duration=duration,
                   dt=dt, record_terms=False, warn=False)
    if res.stopped:
        raise InvalidParameterError(f"tune_theta's sampling run on the nominal model stopped: {res.stopped}")
    idx = np.linspace(0, len(res.t) - 1, samples).astype(int)
    out = []
    for k in idx:
        t, q, v = res.t[k], res.q[k], res.v[k]
        yd, yd_dot, yd_ddot = reference(t)
        error.evaluate(q, v, yd, yd_dot, yd_ddot)
        out.append((t, q, v, error.jacobian.copy(), (yd, yd_dot, yd_ddot)))
    return out


@dataclass(frozen=True, eq=False)
class PoleCandidate:
    """One design :func:`tune_sampled` tried. Units: 1/s, rad/s, rad.

    Attributes:
        sigma, omega: The poles ``σ ± jω``.
        ultimate: The certified per-joint ultimate bounds ``b_i∞`` [rad], or ``None`` (no certificate).
        torque_ratio: ``max_i`` of the certificate's torque bound over the effort limit, or ``None``.
        reason: Why it is not admissible (``""`` when it is): the conditions that fail, the tube proof's refusal,
            or the joint whose torque bound exceeds its limit.
        torque_bound: The certificate's bound on ``|u_i|`` [N·m], or ``None`` (no certificate).
        theta: The law's boundary layer θ [s] (0: the thin layer; > 0 only to meet a noise budget).
        r0: The law's widened design radius where the saturated steps' margin needed one
            (:meth:`~pinrobust.Uncertainty.widened`), or ``None`` (the declared r0).
        noise_torque: Per joint, the torque's certified answer ``G_i n_v`` [N·m] to the stated velocity noise
            ``n_v``, or ``None`` (no noise stated, or no certificate).
        per_joint: Whether ``ultimate`` and ``torque_bound`` are Theorem 3's (``tune_sampled(per_joint=True)``).
    """

    sigma: float
    omega: float
    ultimate: Optional[np.ndarray]
    torque_ratio: Optional[float]
    reason: str
    torque_bound: Optional[np.ndarray] = None
    theta: float = 0.0
    noise_torque: Optional[np.ndarray] = None
    r0: Optional[float] = None
    per_joint: bool = False  #: ``ultimate`` and ``torque_bound`` are Theorem 3's (proven), not Theorem 2's

    @property
    def admissible(self) -> bool:
        return not self.reason

    def row(self) -> str:
        b = "—" if self.ultimate is None else f"{float(np.max(self.ultimate)):.3g}"
        t = "—" if self.torque_ratio is None else f"{self.torque_ratio:.2f}"
        noise = "" if self.noise_torque is None else (
            f", θ = {self.theta * 1e3:.3g} ms, noise torque ≤ {float(np.max(self.noise_torque)):.3g} N·m")
        if self.r0 is not None:
            noise += f", design r0 = {self.r0:.3g}"
        name = "ẽ_i∞" if self.per_joint else "b_i∞"  # Theorem 3's per-joint bound, or Theorem 2's
        return (f"  σ = {self.sigma:6.3g}, ω = {self.omega:6.3g}: max {name} {b:>8} rad, torque bound/limit {t:>5}{noise}  "
                + ("admissible" if self.admissible else self.reason))


@dataclass(frozen=True)
class SampledTuning:
    """Result of :func:`tune_sampled`: the chosen poles, the law with its certificate, and every design tried."""

    sigma: float
    omega: float
    period: float
    law: object  #: the :class:`~pinrobust.SampledRobustTracking` with these poles, :attr:`certificate` set
    candidates: tuple
    theta: float = 0.0  #: the law's boundary layer θ [s] (0: the thin layer)
    r0: Optional[float] = None  #: the law's widened design radius (its ``uncertainty.r0``), ``None``: the declared

    @property
    def certificate(self):
        return self.law.certificate

    def table(self) -> str:
        return "\n".join(c.row() for c in self.candidates)


def tune_sampled(
    robot: Robot,
    control_rate: float,
    reference: Reference,
    uncertainty: Uncertainty,
    sigmas=SAMPLED_SIGMAS,
    torque_limit="effort",
    half_width: float = 0.05,
    refine: int = 3,
    log=None,
    velocity_noise: Optional[float] = None,
    noise_torque=None,
    widen: bool = True,
    position_noise: float = 0.0,
    per_joint: bool = False,
) -> SampledTuning:
    """The poles ``σ ± j|σ|`` (and boundary layer θ) that minimise the sampled-data law's certified bound at
    ``control_rate``, subject to its torque bound fitting the effort limits and, if given, a noise budget (issue 10,
    item 5).

    For each ``σ`` in ``sigmas`` the law's certificate is proven with its tube closed by iteration
    (:meth:`~pinrobust.SampledRobustTracking.certify`, about 5–10 s each on a 6-joint arm at 1–2 kHz); a design is
    admissible when the certificate admits a start on the reference and
    :meth:`~pinrobust.sampled_certificate.SampledCertificate.torque_bound` stays within the limits. The bound falls
    roughly like ``1/|σ|`` (spec §9) while the O(h) inter-sample terms grow with ``σ²``, so the largest admissible
    ``|σ|`` is usually, not always, the best: all are proven and the smallest ``max_i b_i∞`` is chosen. Where the
    torque limit is what stops faster poles, ``refine`` bisection steps on ``σ`` find the edge.

    **Design radius.** A σ that fails only on the saturated steps' margin (C3, C3b or C6; it vanishes as the declared
    r0 → 0, gap G2 of the derivation) is retried with the law designed for a wider r0 (``widen``): the bounds stay
    true, the certified box is still set by the plant's one-sided bounds, and the margin grows.

    **Noise budget.** With ``velocity_noise`` ``n_v`` and ``noise_torque`` ``T_i``, a design must also answer a
    velocity measurement error ``|δ| ≤ n_v`` with at most ``T_i`` of torque on every joint:
    ``G_i n_v ≤ T_i`` with ``G_i`` of
    :meth:`~pinrobust.sampled_certificate.SampledCertificate.noise_torque_gain`,
    ``G_i = √(sup M̂_ii) ℓ (1/(h + θ) + r)``. The bound grows with θ (about as ``h + θ``), so for each σ the
    smallest θ that meets the budget is chosen: θ = 0 when the thin layer does, else ``1/(h + θ) = min_i T_i/(n_v
    √M_ii ℓ) − r`` from the certificate's constants, re-proven (the tube, hence ``M_ii``, ``ℓ``, ``r``, grows with
    θ) until the budget holds. A σ whose ``r`` alone exceeds the budget is refused
    with that reason. Each certificate is proven for that noise (``certify(velocity_noise=n_v)``): its error bound
    includes what ``n_v`` does to the error, not only to the torque (§10 of the derivation). Where the noise breaks the
    saturated steps' margin (C6: it loses ``≈ 2ℓn_v/(h + θ)``), θ is doubled from ``h`` until it holds (five proofs
    per σ in all). (The torque bound's noise share ``√M̂_ii ℓn_v/(h + θ)`` falls with θ too, but the tube, hence
    ``sup M̂_ii`` and ``sup|N̂_i|``, grows with it: on the UR5 at 10 kHz, 1e-3 rad/s, θ from 0.23 to 0.9 ms left the
    shoulder's bound at 1.12× its limit, so θ is not raised for torque.)

    Args:
        robot: Nominal model. control_rate: The loop's rate [Hz], ``h = 1/control_rate``.
        reference: A :class:`~pinrobust.Sinusoid` (what the certificate covers).
        uncertainty: A scaling set (:meth:`~pinrobust.Uncertainty.from_scaling`).
        sigmas: The ``σ < 0`` [1/s] to try (each with ``ω = |σ|``).
        torque_limit: ``"effort"`` (the URDF's), per-joint limits [N·m], or ``None`` (no limit: the certified bound
            alone decides).
        half_width: The tube proof's cells [rad].
        refine: Bisection steps on σ between the fastest admissible poles and the next ones, when those fail only
            for torque (each step one more certificate).
        log: Called with one line per design tried (e.g. ``print``), or ``None``.
        velocity_noise: ``n_v ≥ 0`` [rad/s], a bound on the velocity measurement error ``|δ|``; with
            ``noise_torque``, or neither.
        noise_torque: The budget ``T_i > 0`` [N·m] on the torque's answer to it (one number or one per joint).
        widen: Where a σ fails only on the saturated steps' margin (C3, C3b, C6), retry it with a wider design radius
            (:data:`DESIGN_RADII` above the declared r0, :meth:`~pinrobust.Uncertainty.widened`): the law's robust
            radius grows, the certified box barely does (it is set by the plant's one-sided bounds). ``False``: the
            declared r0 only.
        position_noise: ``ε_q ≥ 0`` [rad], a bound on the position measurement error (a number, or one per joint):
            each certificate is proven for it (``certify(position_noise=ε_q)``, §11–§12 of the derivation), so the
            bound compared includes it. (``velocity_noise`` is one number: the noise budget's torque gain is for a
            Euclidean bound.)
        per_joint: Also prove Theorem 3 for every certified design
            (:meth:`~pinrobust.SampledRobustTracking.certify_per_joint`, 15–50 s each on a 6-joint arm) and, where it
            is proven, compare its per-joint bounds and check its torque bound (from rest on the reference) instead of
            Theorem 2's: a design whose Theorem 2 torque bound exceeds a limit can be admissible on Theorem 3's. Exact
            measurements only (no noise arguments).

    Returns:
        A :class:`SampledTuning` (its ``law`` carries the certificate, so :func:`pinrobust.simulate` checks runs
        against it).

    Raises:
        InvalidParameterError: a rate that is not positive, a ``σ`` that is not negative, effort limits missing
            from the URDF (not all > 0), a negative ``velocity_noise`` or ``position_noise``, a budget that is not
            > 0, or only one of the two.
        CertificationError: no design is admissible; the message says for each ``σ`` which condition or which
            joint's torque limit failed (``.candidates`` has them).
    """
    from .controllers import SampledRobustTracking
    from .exceptions import CertificationError
    from .simulation.stepping import torque_limits

    rate = positive_number("control_rate", control_rate, "the loop's rate [Hz]")
    sig = [real_number("sigma", x, "a pole's real part σ < 0 [1/s]") for x in np.atleast_1d(sigmas).tolist()]
    if not sig or any(x >= 0 for x in sig):
        raise InvalidParameterError(f"sigmas must be real parts σ < 0 [1/s], got {sig}")
    sig = sorted(set(sig), reverse=True)  # slow to fast, each proven once
    limits = torque_limits(robot, torque_limit)
    if limits is None:  # no torque limit: every certified design is admissible
        limits = np.full(robot.nv, math.inf)
    refine = count("refine", refine, "bisection steps on σ where the torque limit binds", minimum=0)
    if (velocity_noise is None) != (noise_torque is None):
        raise InvalidParameterError(
            f"give both velocity_noise [rad/s] and noise_torque [N·m] (a noise budget) or neither, got "
            f"velocity_noise={velocity_noise!r}, noise_torque={noise_torque!r}")
    budget, n_v = None, 0.0
    if velocity_noise is not None:
        n_v = nonnegative_number("velocity_noise", velocity_noise, "a bound on the velocity measurement error [rad/s]")
        budget = broadcast_parameter("noise_torque", noise_torque, robot.nv)
        if np.any(~(budget > 0)) or not np.all(np.isfinite(budget)):
            raise InvalidParameterError(
                f"noise_torque must be finite budgets > 0 [N·m] on the torque's answer to velocity noise, got "
                f"{budget.tolist()}")
    from .sampled_certificate import noise_bound

    eps_q = noise_bound("position_noise", position_noise, robot.nv)  # a number (Euclidean) or per joint
    if per_joint and (budget is not None or np.any(eps_q)):
        raise InvalidParameterError("per_joint (Theorem 3) assumes exact measurements: give no velocity_noise, "
                                    "noise_torque or position_noise with it")
    h = 1.0 / rate
    radii = [uncertainty.r0] + ([r for r in DESIGN_RADII if r > uncertainty.r0 + 1e-9] if widen else [])
    candidates, laws = [], {}

    def prove(sigma: float, theta: float, design: Uncertainty):
        law = SampledRobustTracking(robot, h, sigma, -sigma, design, phi_norm="exact", theta=theta)
        return law, law.certify(reference, half_width=half_width, velocity_noise=n_v, position_noise=eps_q)

    def layer_for_budget(sigma: float, design: Uncertainty):
        """The law with the smallest θ [s] whose certificate meets the noise budget, its certificate, and why not
        ("" when it does)."""
        theta = 0.0
        for _ in range(5):
            law, cert = prove(sigma, theta, design)
            if law.why_not_certified:
                if n_v > 0 and "C6" in law.why_not_certified:  # the noise's share of the saturated steps' margin
                    theta = max(2.0 * theta, h)  # falls like 1/(h + θ) (§10 of the derivation): try a wider layer
                    continue
                return law, cert, law.why_not_certified
            noise = cert.noise_torque_gain() * n_v
            if np.all(noise <= budget):
                return law, cert, ""
            need = cert.noise_layer(n_v, budget)  # with this tube's constants; the next tube is wider
            if not math.isfinite(need):
                floor = cert.noise_torque_gain(layer=math.inf) * n_v
                j = int(np.argmax(floor / budget))
                return law, cert, (
                    f"the noise budget cannot be met: with {n_v:g} rad/s of velocity noise even θ → ∞ leaves "
                    f"{floor[j]:.4g} N·m on joint {j + 1} (budget {budget[j]:.4g} N·m)")
            theta = max(1.05 * theta, (h + need) * 1.03 - h)  # 3 % past the edge: the tube grows with θ
        if law.why_not_certified:
            return law, cert, f"{law.why_not_certified} (with the noise, up to θ = {law.layer * 1e3:.3g} ms)"
        return law, cert, (f"the noise budget was not met in five proofs (last θ = {law.layer * 1e3:.3g} ms, "
                           f"torque answer {float(np.max(noise)):.4g} N·m)")

    def attempt(sigma: float) -> PoleCandidate:
        noise = None
        for radius in radii:  # the declared r0 first; wider ones only where the saturated steps' margin fails
            design = uncertainty if radius == uncertainty.r0 else uncertainty.widened(radius)
            if budget is None:
                law, cert = prove(sigma, 0.0, design)
                why = law.why_not_certified
            else:
                law, cert, why = layer_for_budget(sigma, design)
            if not any(label in why for label in _MARGIN_CONDITIONS):
                break
        ultimate = ratio = tau = None
        proven3 = False
        if not why:
            ultimate = cert.ultimate
            tau = cert.torque_bound()
            if per_joint:
                try:
                    pj = law.certify_per_joint(half_width=half_width)
                except NotImplementedError as exc:  # a set or robot the A6 proof does not cover: Theorem 2 decides
                    pj = None
                    if log is not None:
                        log(f"  (σ = {sigma:g}: no per-joint bounds: {exc})")
                if pj is not None and pj.proven:  # a start at rest on the reference: Z̄_0 = (h + θ)T_w
                    ultimate, tau, proven3 = pj.ultimate, pj.run_torque_bound(pj.start_Z(0.0)), True
            ratio = float(np.max(tau / limits))
            why = cert.torque_excess(limits, tau=tau)
            noise = None if budget is None else cert.noise_torque_gain() * n_v
        cand = PoleCandidate(sigma, -sigma, ultimate, ratio, why, tau, law.layer, noise,
                             None if law.uncertainty is uncertainty else law.uncertainty.r0, proven3)
        candidates.append(cand)
        laws[sigma] = law
        if log is not None:
            log(cand.row())
        return cand

    for sigma in sig:
        attempt(sigma)
    # where the fastest admissible poles are followed by ones refused only for torque, bisect between them
    ordered = sorted(candidates, key=lambda c: -c.sigma)
    for lo, hi in reversed(list(zip(ordered, ordered[1:]))):  # from the fast end: the fastest such pair
        if lo.admissible and not hi.admissible and hi.torque_ratio is not None:
            for _ in range(refine):
                mid = attempt(0.5 * (lo.sigma + hi.sigma))
                lo, hi = (mid, hi) if mid.admissible else (lo, mid)
            break
    admissible = [c for c in candidates if c.admissible]
    best = min(admissible, key=lambda c: float(np.max(c.ultimate))) if admissible else None
    if best is None:
        raise CertificationError(
            f"no poles certify the sampled-data law at {rate:g} Hz within the effort limits"
            + ("" if budget is None else f" and the noise budget ({n_v:g} rad/s → ≤ {np.array2string(budget, precision=4)} N·m)")
            + ": "
            + "; ".join(f"σ = {c.sigma:g}: {c.reason}" for c in candidates), candidates)
    return SampledTuning(best.sigma, best.omega, h, laws[best.sigma], tuple(sorted(candidates, key=lambda c: -c.sigma)),
                         best.theta, best.r0)
