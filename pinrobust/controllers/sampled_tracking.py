"""The sampled-data Ha–Gilbert law (spec §9.1): a robust term for a loop that holds ``u`` for a period.

The report's law (3.25)–(3.29) is a continuous-time law: held for a period ``h``
its boundary layer is stable only if ``λ_max(G) h ≲ 1``, so θ must grow with ``h``
and the guarantee with it (spec §8). The sampled-data law keeps ``K1`` and replaces
``K2`` by the *implicit* robust term: η is evaluated at the end of the period
instead of its start, which is stable at any rate. With a boundary layer of time constant θ
[s] (θ = 0: the thin layer, the deadbeat correction of ``s = ė − σ ⊙ e`` under the nominal
model) it is clipped to the Ha–Gilbert ball:

.. code-block:: text

    v    = −D1E0⁻¹ s                              (the q̈ change that cancels s in one period)
    K2_k = M̂ v / τ · min(1, γ⁻¹ψ τ / |Φ⁻¹v|),  τ = h + θ,  so that |Φ⁻¹M̂⁻¹K2_k| ≤ γ⁻¹ψ   (3.27)
    u_k  = K1 + K2_k = N̂ + M̂ (U + min(…) v / τ)                                       (3.25)

with ``ψ = ψ_M|U| + ψ_N`` (3.24) and ``γ`` from (3.8), exactly as in the continuous law.
Joint space (``D1E0 = −I``, Φ = Cholesky) this is ``L⁻¹K2_k = proj_{|·| ≤ γ⁻¹ψ}(Lᵀ s_k / (h + θ))``: the
implicit (end-of-period) Euler step of the layer ``x = Lᵀs``, ``L⁻¹K2 = γ⁻¹ψ η(x/(γ⁻¹ψ θ))``, whose nominal
dynamics ``ẋ = −L⁻¹K2`` have the one time constant θ in every direction of ``M̂``'s metric (spec §9.1's
``Ĝ = I/θ`` there; its ``Λ = diag(1/(θ²ω²))`` would make ``Ĝ ∝ M̂⁻¹``, stiff on a light link). A finite θ
trades a larger certified bound (``X∞ ∝ h + θ``) for a torque that answers velocity noise ``δ`` with
``M̂δ/(h + θ)`` instead of ``M̂δ/h`` (docs/sampled-data.md, noise).
The arithmetic is ``_sampled_tail`` in :mod:`pinrobust._kernel`; the step is one CRBA
(for Φ ≠ I), the kernel and one RNEA, like the continuous law's.

A **draft** discrete-time certificate covers it (docs/sampled-data-certificate-draft.md): :meth:`certify`
proves its constants over a tube and :func:`pinrobust.simulate` checks ZOH runs against it (without
one, the verdict is ``n/a``); the certificate covers every θ ≥ 0 (the layer's deadbeat fraction
``λ = h/(h + θ)`` enters its contraction, the draft's "Changes of 2026-12-25 (2)").
"""

from __future__ import annotations

import dataclasses
from typing import Optional

import numpy as np

from .. import _kernel as K
from .._validation import count, nonnegative_number, positive_number
from ..error_functions import ErrorFunction
from ..robot import Robot
from ..uncertainty import Uncertainty
from .base import DEFAULT_COND_LIMIT
from .robust_tracking import RobustLaw

__all__ = ["SampledRobustTracking"]


class SampledRobustTracking(RobustLaw):
    """The sampled-data Ha–Gilbert law for a loop of period ``h`` (spec §9.1), thin layer or boundary layer θ.

    Args:
        robot: Nominal model (``M̂``, ``N̂``).
        period: Control period ``h`` [s]: the torque is computed every ``h`` and held.
        sigma: ``σ_i < 0`` [1/s]: real parts of the error poles (``s = ė − σ ⊙ e``).
        omega: ``ω_i > 0`` [rad/s]: imaginary parts (they shape ``U``, as in the continuous law).
        uncertainty: Declared bounds ``r0``, ``ψ̄_N`` (spec §5); the radius of the robust
            term is ``γ⁻¹ψ`` as in (3.27).
        phi: A :class:`~pinrobust.phi.Phi` or its name (``"cholesky"`` default, ``"identity"``,
            ``"actuator"``): the ball ``|Φ⁻¹M̂⁻¹K2| ≤ γ⁻¹ψ`` is measured in Φ's coordinates.
        theta: The boundary layer's time constant θ ≥ 0 [s]: the robust term divides ``Lᵀs`` by ``h + θ``;
            ``None`` or 0: the thin layer (deadbeat). A larger θ lowers the torque's answer to velocity noise
            (:meth:`~pinrobust.sampled_certificate.SampledCertificate.noise_torque_gain`) and raises the bound.
        error: Tracking-error function (default joint space).
        phi_norm: As :class:`~pinrobust.RobustTracking`.
        cond_limit: As :class:`~pinrobust.RobustTracking`.
        q_weights: As :class:`~pinrobust.RobustTracking`.

    Raises:
        InvalidParameterError: a period that is not a positive number, a ``theta`` that is not a finite
            number ≥ 0, or any argument the continuous law refuses.
    """

    def __init__(
        self,
        robot: Robot,
        period: float,
        sigma=-4.0,
        omega=4.0,
        uncertainty: Optional[Uncertainty] = None,
        phi="cholesky",
        theta=None,
        error: Optional[ErrorFunction] = None,
        phi_norm: Optional[str] = None,
        cond_limit: float = DEFAULT_COND_LIMIT,
        q_weights=None,
    ):
        self.period = positive_number("period", period, "the control period h, [s]", upper=1.0)
        layer = 0.0 if theta is None else nonnegative_number(
            "theta", theta, "the sampled law's boundary-layer time constant θ [s] (0 or None: the thin layer)")
        super().__init__(robot, sigma, omega, phi, error, phi_norm, cond_limit, q_weights)
        self._sc[K.S_PERIOD] = self.period
        #: θ [s], the boundary layer's time constant (0: the thin layer); ``theta`` stays the base class's modal
        #: scaling (ones), which this law does not use
        self.layer = layer
        self._sc[K.S_LAYER] = layer
        self._use_uncertainty(uncertainty)
        self.certificate = None  #: the :class:`~pinrobust.sampled_certificate.SampledCertificate` of :meth:`certify`
        #: Theorem 3 proven on top of :attr:`certificate` (:meth:`certify_per_joint`), or None
        self.per_joint = None
        self._noise = (0.0, 0.0)  # the (ε_v [rad/s], ε_q [rad]) the last certify() was asked for
        self.tube_history: list = []  #: :meth:`certify`'s tube iteration, ``(Ē, Ē_d, holds, |b∞|, failed)`` per step

    def certify(self, reference, duration: Optional[float] = None, E_bar: Optional[float] = None,
                Ed_bar: Optional[float] = None, half_width: float = 0.05, max_cells: int = 20000,
                iterations: int = 8, margin: float = 1.1, tube: Optional[str] = None, velocity_noise=0.0,
                position_noise=0.0):
        """Prove the draft discrete-time certificate for this law, its period and ``reference`` (docs/sampled-data.md).

        Proves every tube constant over ``𝒯 = {|yd_i(t) − q_i| ≤ Ē_i, |ẏd(t) − q̇| ≤ Ē_d}`` (the box tube, default) or
        ``{|yd(t) − q| ≤ Ē, |ẏd(t) − q̇| ≤ Ē_d}`` (``tube="ball"``), ``t ∈ [0, duration]``
        (:func:`pinrobust.sampled_tube.tube_constants`), computes the certificate
        (:func:`pinrobust.sampled_certificate.certify_sampled`) and keeps it as :attr:`certificate`, which
        :func:`pinrobust.simulate` then checks ZOH runs at this period against (verdict ``held``/``violated``
        when the run's initial state is admitted, see :meth:`~pinrobust.sampled_certificate.SampledCertificate.admits`).

        Without ``E_bar`` and ``Ed_bar`` the tube is **closed by iteration**: start from a narrow one (0.01 rad,
        0.1 rad/s; per joint for the box), and set the next to ``margin`` × what the tube condition (TC∞) needs for a start on
        the reference, until the certificate admits that start (or fails, or ``iterations`` run out). Each step is
        kept in :attr:`tube_history` as ``(Ē, Ē_d, holds, |b∞|, failed conditions)``. About 5 s at 2 kHz and 10 s at
        1 kHz on the UR5 (more cells as the tube widens).

        Args:
            reference: A :class:`~pinrobust.Sinusoid` (its derivative bounds are known in closed form).
            duration: The time span [s] the tube covers; default one period of the reference (which covers every
                t when its joints share one frequency).
            E_bar: Ē [rad]. Ed_bar: Ē_d [rad/s]: a given tube (both or neither); it must contain the bound it
                certifies (TC∞) for a run to be admitted.
            half_width: The proof's cells [rad]. max_cells: The most cells it may use.
            iterations: The tube iteration's limit.
            margin: Its safety factor (> 1) on what the tube condition needs.
            tube: ``"box"`` (``|yd_i(t) − q_i| ≤ Ē_i``, each joint's radius from its own bound ``b_i∞``; the default,
                ``None``, unless the robot has continuous joints) or ``"ball"`` (``|yd(t) − q| ≤ Ē``, one radius). The box with radii ∝ b_i lies inside the ball of the
                same 2-norm, so its constants are never larger; for an arm whose light wrist's bound is far wider
                than the others' it widens the proof's cover along that joint only (UR5 at 1 kHz: 273 cells
                against 1357, max b_i∞ 0.079 rad against 0.086). With a given tube, an ``E_bar`` vector is a box.
            velocity_noise: ``ε_v ≥ 0`` [rad/s]: the certificate allows a velocity measurement error ``|n_k| ≤ ε_v``
                at every sample (positions exact; §10 of the derivation). The tube's velocity radius then holds
                ``ε_v`` more than the bound needs, so that the measured velocity stays in it; a run whose recorded
                noise exceeds ``ε_v`` at some sample gets no verdict (:func:`pinrobust.simulate`, ``velocity_noise``).
            position_noise: ``ε_q ≥ 0`` [rad]: the certificate allows a position measurement error ``|δ_k| ≤ ε_q`` too
                (§11 of the derivation: the law's frame is ``L(q_k + δ_k)``); the tube's position radii hold ``ε_q``
                more than the bound needs. A run whose recorded ``|δ_k|`` exceeds it gets no verdict
                (:func:`pinrobust.simulate`, ``position_noise``).
                Either may be ``nv`` per-joint bounds (``|n_i| ≤ ε_i``; §12), e.g. a noisier wrist: the certificate then
                charges each joint's noise by its own ``√M̂_ii`` instead of ``√λ_max(M̂)``.

        Returns:
            The certificate (check :attr:`~pinrobust.sampled_certificate.SampledCertificate.holds` and
            :meth:`~pinrobust.sampled_certificate.SampledCertificate.admits`), or ``None`` when the tube proof refused a
            tube of the iteration (:attr:`why_not_certified` says why).

        Raises:
            InvalidParameterError: a design the certificate does not cover: not joint space, Φ other than Cholesky
                with the exact norm (``phi_norm="exact"``), σ, ω that differ between joints, or position noise on a
                robot with continuous joints; only one of
                ``E_bar``, ``Ed_bar``; a reference with no period and no ``duration``.
            NotImplementedError: an uncertainty or reference the tube proof does not handle yet.
            IdentificationError: the tube proof's own refusals (e.g. a lower bound on ψ_N that is not positive, or more
                than ``max_cells`` cells), for a given tube; during the iteration they end it (kept in the history).
        """
        from ..error_functions import JointSpaceError
        from ..exceptions import IdentificationError, InvalidParameterError

        if tube is None:
            tube = "box" if self.robot.nq == self.robot.nv else "ball"  # the box indexes its radii by joint
        if tube not in ("ball", "box"):
            raise InvalidParameterError(f"tube must be 'ball' (|yd − q| ≤ Ē) or 'box' (|yd_i − q_i| ≤ Ē_i per joint), "
                                        f"got {tube!r}")
        from ..sampled_certificate import noise_bound

        eps_v = noise_bound("velocity_noise", velocity_noise, self.nv)  # a number (Euclidean) or per joint
        eps_q = noise_bound("position_noise", position_noise, self.nv)
        problems = []
        if not isinstance(self.error, JointSpaceError):
            problems.append(f"a joint-space error (got {type(self.error).__name__})")
        if self.phi.name != "cholesky" or self.phi.norm != "exact":
            problems.append(f"Φ = Cholesky with phi_norm='exact' (got {self.phi!r})")
        if np.ptp(self.sigma) > 0 or np.ptp(self.omega) > 0:
            problems.append(f"one σ and one ω for all joints (got sigma={self.sigma.tolist()}, omega={self.omega.tolist()})")
        if np.any(eps_q) and self.robot.nq != self.robot.nv:
            problems.append("position noise on a Euclidean configuration (this robot has continuous joints, "
                            f"nq = {self.robot.nq} ≠ nv = {self.robot.nv})")
        if problems:
            raise InvalidParameterError("the sampled-data certificate covers only " + "; ".join(problems))
        self.certificate, self.tube_history = None, []  # a failed proof must not leave an older certificate in place
        self.per_joint = None  # Theorem 3 rests on the certificate it refined
        if (E_bar is None) != (Ed_bar is None):
            raise InvalidParameterError(
                f"give both E_bar and Ed_bar (a tube) or neither (the tube closed by iteration), got E_bar={E_bar!r}, "
                f"Ed_bar={Ed_bar!r}")
        if duration is None:
            freq = np.atleast_1d(np.asarray(getattr(reference, "frequency", 0.0), dtype=float))
            if not np.all(freq > 0):
                raise InvalidParameterError(
                    f"duration is needed: the reference {type(reference).__name__} has no period to default to "
                    f"(a frequency > 0 on every joint)")
            duration = 1.0 / float(np.min(freq))
        iterations = count("iterations", iterations, "the tube iteration's limit", minimum=1)
        self._noise = (eps_v, eps_q)  # why_not_certified names the noise when it is what breaks the margin
        r_v, r_q = float(np.linalg.norm(eps_v)), float(np.linalg.norm(eps_q))  # the Euclidean radii
        if E_bar is not None:
            return self._certify_tube(reference, duration, E_bar, Ed_bar, half_width, max_cells)
        if not (isinstance(margin, (int, float, np.floating)) and margin > 1 and np.isfinite(margin)):
            raise InvalidParameterError(f"margin must be a finite number > 1 (the tube iteration's safety factor), "
                                        f"got {margin!r}")
        # the tube keeps the noise's room: ε_q in position (per joint for the box), |ε_v|₂ in velocity
        E_bar, Ed_bar, history = (0.01 + r_q if tube == "ball" else np.full(self.nv, 0.01) + eps_q), 0.1 + r_v, []
        self.tube_history = history
        zero = np.zeros(self.nv)
        for _ in range(iterations):
            try:
                cert = self._certify_tube(reference, duration, E_bar, Ed_bar, half_width, max_cells)
            except IdentificationError as exc:  # a lower bound on ψ_N that is not positive, too many cells...
                history.append((float(np.linalg.norm(E_bar)), Ed_bar, False, float("nan"), str(exc)))
                self.certificate = None
                return None
            b = cert.ultimate
            history.append((float(np.linalg.norm(E_bar)), Ed_bar, cert.holds, float(np.linalg.norm(b)),
                            ", ".join(cert.failed)))
            if not cert.holds or cert.admits(zero, 0.0, 0.0):
                break
            # the next tube: margin × what TC∞ needs for a start on the reference (per joint for the box)
            E_bar = margin * float(np.linalg.norm(b)) + r_q if tube == "ball" else np.maximum(margin * b, 1e-4) + eps_q
            Ed_bar = margin * float(np.linalg.norm(np.sqrt(cert.constants.m) * cert.X_inf + abs(cert.sigma) * b)) + r_v
        return self.certificate

    def _certify_tube(self, reference, duration, E_bar, Ed_bar, half_width, max_cells):
        from ..sampled_certificate import certify_sampled
        from ..sampled_tube import tube_constants

        constants = tube_constants(self.robot, self.uncertainty, reference, duration, E_bar, Ed_bar,
                                   half_width=half_width, max_cells=max_cells)
        cert = certify_sampled(constants, self.uncertainty.r0, float(self.sigma[0]), float(self.omega[0]),
                               self.period, mass_bounds=self.uncertainty.mass_interval, layer=self.layer,
                               velocity_noise=self._noise[0], position_noise=self._noise[1])
        self.certificate = dataclasses.replace(cert, reference=reference)  # runs of another reference get no verdict
        return self.certificate

    def certify_per_joint(self, half_width: float = 0.05, max_cells: int = 50000):
        """Prove Theorem 3 (per-joint bounds, §13–§14 of docs/sampled-data-certificate-draft.md) on top of
        :attr:`certificate`: A6 over its tube (:func:`pinrobust.per_joint_tube.per_joint_constants`) and the refined
        bound (:func:`pinrobust.per_joint_certificate.refine_per_joint`).

        When it is proven (:attr:`~pinrobust.per_joint_certificate.PerJointBound.proven`) it is kept as
        :attr:`per_joint`, and :func:`pinrobust.simulate` then checks ZOH runs the certificate covers against
        ``min(b_i(t), b̃_i(t))`` per joint and accepts torque limits that Theorem 3's torque bound respects. About
        25 s on the UR5 at 1 kHz (``half_width`` 0.05 rad; a smaller one is tighter and slower).

        Args:
            half_width: The A6 proof's cells [rad]. max_cells: The most cells it may use.

        Returns:
            The :class:`~pinrobust.per_joint_certificate.PerJointBound` (check ``proven``; ``failed`` names the
            conditions that fail when it is not). C7 (no step in the box saturates) needs only the certificate: when
            it fails, A6 is not proven at all (the bound's constants say so) and ``failed`` names C7.

        Raises:
            InvalidParameterError: no certificate (call :meth:`certify` first) or one that does not hold; one that
                allows measurement noise, which Theorem 3 does not cover yet.
            NotImplementedError: an uncertainty or reference the A6 proof does not handle yet.
        """
        from ..exceptions import InvalidParameterError
        from ..per_joint_certificate import PerJointConstants, refine_per_joint, unsaturated_condition
        from ..per_joint_tube import per_joint_constants

        self.per_joint = None
        cert = self.certificate
        if cert is None or not cert.holds:
            raise InvalidParameterError("Theorem 3 refines a certificate that holds: call certify(reference) first"
                                        + (f" (this one fails {', '.join(cert.failed)})" if cert is not None else ""))
        if np.any(self._noise[0]) or np.any(self._noise[1]):
            raise InvalidParameterError("Theorem 3 assumes exact measurements; this certificate allows measurement "
                                        "noise (certify without velocity_noise/position_noise)")
        lhs, rhs = unsaturated_condition(cert)
        if not lhs <= rhs:  # C7 needs only Theorem 2's certificate: do not prove A6 for a theorem that cannot apply
            n = self.nv
            unproven = PerJointConstants(T0=np.zeros(n), ell_dW=0.0, ell_dNq=0.0, ell_dNv=0.0,
                                         source="not proven (Theorem 3's C7 fails on Theorem 2's certificate)")
            return refine_per_joint(cert, unproven)
        proof = per_joint_constants(self.robot, self.uncertainty, cert.reference, cert, half_width=half_width,
                                    max_cells=max_cells)
        bound = refine_per_joint(cert, proof.constants)
        if bound.proven:
            self.per_joint = bound
        return bound

    @property
    def why_not_certified(self) -> str:
        """Why :attr:`certificate` does not admit a start on the reference ("" when it does): the conditions that
        fail, the tube proof's refusal, or a tube condition that did not close; with measurement noise whose share of
        the saturated steps' margin breaks C6, what to try."""
        from ..sampled_certificate import format_noise_bound

        why = self._why_not_certified()
        eps_v, eps_q = self._noise
        if (np.any(eps_v) or np.any(eps_q)) and "C6" in why:
            noise = ", ".join(f"{name.replace('_', ' ')} {format_noise_bound(name, eps)}"
                              for name, eps in (("velocity_noise", eps_v), ("position_noise", eps_q)) if np.any(eps))
            why += (f" (with {noise}: the saturated steps' margin loses about 2ε_x/(h + θ), ε_x ≤ ℓ(|ε_v| + |σ||ε_q|), to "
                    f"it; a higher rate, a smaller declared set, per-joint bounds where the noise is uneven"
                    + (", or pinrobust tune --velocity-noise V --noise-torque T (a boundary layer)" if np.any(eps_v)
                       else "") + " may carry it)")
        elif np.any(eps_q) and self.certificate is None and self.tube_history and self.tube_history[-1][4]:
            why += (f" (the tube's position radius holds the position noise too, ε_q = "
                    f"{float(np.max(eps_q)):g} rad: a large ε_q widens every tube the proof must cover)")
        return why

    def _why_not_certified(self) -> str:
        zero = np.zeros(self.nv)
        if self.certificate is not None and self.certificate.admits(zero, 0.0, 0.0):
            return ""
        last = self.tube_history[-1] if self.tube_history else None
        if last is not None and last[4]:  # the conditions that failed, or the tube proof's refusal
            return last[4]
        if self.certificate is None:
            return "no certificate (certify() was not called)"
        if not self.certificate.holds:  # a given tube whose conditions fail
            return ", ".join(self.certificate.failed)
        return (f"the tube condition does not close in {len(self.tube_history)} iterations (last tube "
                f"|Ē| = {last[0]:.3g} rad, Ē_d = {last[1]:.3g} rad/s)" if last else "the tube condition (TC∞) does not hold")

    @property
    def control_rate(self) -> float:
        """``1 / period`` [Hz]."""
        return 1.0 / self.period

    def __repr__(self) -> str:
        return (
            f"SampledRobustTracking({self.robot.name!r}, period={self.period:g}, phi={self.phi.name!r}, "
            f"r0={self.uncertainty.r0}, sigma={self.sigma.tolist()}, omega={self.omega.tolist()}"
            + (f", theta={self.layer:g})" if self.layer else ")")
        )
