"""The discrete-time error certificate of the sampled-data law, as formulas (docs/sampled-data-certificate-draft.md).

The draft certificate bounds the tracking error of :class:`~pinrobust.SampledRobustTracking` (joint space,
Φ = Cholesky, one ``σ < 0`` and one ``ω > 0`` for all joints, thin layer or layer θ) under zero-order hold at period
``h``. Its inputs are **tube constants**: bounds over the tube ``𝒯 = {|yd(t) − q| ≤ Ē, |ẏd(t) − q̇| ≤ Ē_d}``
on the nominal model and on ψ (assumption A5, :class:`TubeConstants`). From them :func:`certify_sampled`
computes the derived constants of §2, the conditions C1–C6, the invariant box ``(X∞, Ξ∞)`` of Theorem 2 and the
per-joint ultimate bounds ``b_i∞ = √m_i X∞ / |σ|`` [rad]; :meth:`SampledCertificate.comparison` iterates the
comparison map ``T`` of Lemma 7 (the transient, I17–I18).

**Not a theorem yet** (gap G5 of the draft): nothing here proves that the constants it is given are sups over
𝒯. :attr:`TubeConstants.source` says where they came from; a certificate computed from constants measured
along a run (``source="run maxima"``) checks the proof's algebra, not a guarantee, and the simulator does not
report ``held`` from it.

The whitened constants (``ℓ_W``, ``ℓ_Nq``, ``ℓ_Nv``, ``ℓ_ψv``, all measured in the metric of ``M̂``) replace the
draft's first Euclidean ones (``ℓ'² ℓ_M`` etc.): ``‖L⁻¹XL⁻ᵀ‖ ≤ ℓ'²‖X‖`` shows they are never larger, and on
the UR5 they are one to two orders smaller, which is what lets C4 and C6 hold with a-priori constants.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from ._validation import float_array, nonnegative_number, positive_number
from .exceptions import InvalidParameterError

__all__ = ["TubeConstants", "SampledCertificate", "certify_sampled", "noise_bound", "format_noise_bound", "NOISE_UNITS"]

logger = logging.getLogger(__name__)


#: What each scalar tube constant bounds (for error messages); those in _POSITIVE must be > 0, the rest ≥ 0.
_MEANINGS = {
    "E_bar": "the tube's radius in q, Ē [rad]",
    "Ed_bar": "the tube's radius in q̇, Ē_d [rad/s]",
    "V_d": "a bound on |ẏd| [rad/s]",
    "A": "a bound on |ÿd| [rad/s²]",
    "J": "a bound on the reference's jerk [rad/s³]",
    "ell": "an upper bound on ‖L‖ = √λ_max(M̂) over the tube",
    "ell_W": "the whitened rate of M̂, sup ‖L⁻¹(∂M̂/∂q·w)L⁻ᵀ‖/|w| [1/rad]",
    "ell_Nq": "sup ‖L⁻¹ ∂N̂/∂q‖ over the tube",
    "ell_Nv": "sup ‖L⁻¹ ∂N̂/∂q̇ L⁻ᵀ‖ over the tube [1/s]",
    "psi_N_hat": "sup of ψ_N = ψ̄_N/(1 − r0) over the tube",
    "psi_N_check": "inf of ψ_N = ψ̄_N/(1 − r0) over the tube, which the saturated steps' margin needs",
    "ell_psi_q": "a Lipschitz constant of ψ_N in q",
    "ell_psi_v": "a Lipschitz constant of ψ_N in q̇, whitened",
    "ell_psi_t": "a Lipschitz constant of ψ_N in t",
}
_POSITIVE = {"E_bar", "Ed_bar", "ell", "psi_N_check"}


#: The two kinds of measurement noise and their units (the argument names of certify_sampled and simulate).
NOISE_UNITS = {"velocity_noise": "rad/s", "position_noise": "rad"}


def format_noise_bound(name: str, bound) -> str:
    """A noise bound as text with its unit: ``"0.001 rad/s"``, or ``"[…] rad/s per joint"`` for per-joint bounds."""
    unit = NOISE_UNITS[name]
    if np.ndim(bound) == 0:
        return f"{bound:g} {unit}"
    return f"{np.array2string(np.asarray(bound), precision=3)} {unit} per joint"


def noise_bound(name: str, value, nv: int):
    """A measurement noise bound, checked: a number ``ε ≥ 0`` (Euclidean: ``|n| ≤ ε``) or ``nv`` per-joint bounds
    ``ε_i ≥ 0`` (``|n_i| ≤ ε_i``) [rad/s for ``velocity_noise``, rad for ``position_noise``]; returns a float or a
    read-only array."""
    unit = NOISE_UNITS[name]
    if np.ndim(value) == 0:
        value = float(value) if isinstance(value, np.ndarray) else value  # a 0-d array is a number
        return nonnegative_number(name, value, f"a bound on the measurement error [{unit}] (0: exact), or one per joint")
    eps = float_array(name, value)
    if eps.shape != (nv,) or not np.all(np.isfinite(eps)) or np.any(eps < 0):
        raise InvalidParameterError(f"{name} must be a number ≥ 0 [{unit}] (a bound on the Euclidean norm) or {nv} "
                                    f"per-joint bounds ≥ 0, got {eps.size} values {eps.tolist()}")
    eps = eps.copy()
    eps.flags.writeable = False
    return eps


def _radius(eps) -> float:
    """The Euclidean radius of a noise bound: ``ε`` itself, or ``|ε|₂`` for per-joint bounds (the box lies in that ball)."""
    return float(np.linalg.norm(eps)) if np.ndim(eps) else float(eps)


@dataclass(frozen=True)
class TubeConstants:
    """Bounds over the tube 𝒯 (A3, A5 of the draft certificate). Units: rad, s, N·m, kg·m².

    Attributes:
        E_bar: Ē [rad]: the tube's radius in ``q`` (``|yd(t) − q| ≤ Ē``).
        Ed_bar: Ē_d [rad/s]: its radius in ``q̇``.
        V_d: ``≥ |ẏd(t)|`` [rad/s];  A: ``≥ |ÿd(t)|`` [rad/s²];  J: ``≥ |yd⃛(t)|`` [rad/s³] (all t).
        ell: ``ℓ ≥ ‖L(q)‖`` as the law evaluates it (its ``‖Φ⁻¹‖``, ``≥ √λ_max(M̂)``) [√(kg·m²)]: a bound on
            ``√λ_max(M̂)`` covers a law with ``phi_norm="exact"`` only.
        m: ``m_i ≥ (M̂(q)⁻¹)_ii`` per joint [1/(kg·m²)].
        ell_W: ``ℓ_W ≥ ‖L⁻¹ (∂M̂/∂q · w) L⁻ᵀ‖ / |w|`` [s/rad · 1/s = 1/rad]: the whitened rate of ``M̂``.
        ell_Nq: ``ℓ_Nq ≥ ‖L⁻¹ ∂N̂/∂q‖`` [√(kg·m²)/s²]: whitened, from a q-step to a force.
        ell_Nv: ``ℓ_Nv ≥ ‖L⁻¹ ∂N̂/∂q̇ L⁻ᵀ‖`` [1/s].
        psi_N_hat: ``ψ̂_N ≥ ψ_N = ψ̄_N / (1 − r0)`` (sup over 𝒯).
        psi_N_check: ``ψ̌_N ≤ ψ_N`` (inf over 𝒯, > 0).
        ell_psi_q, ell_psi_v, ell_psi_t: Lipschitz constants of ψ_N (each vertex function) in ``q``, in ``q̇``
            whitened (``|L⁻¹ ∇_q̇ ψ_N|``) and in ``t``.
        source: Where the numbers come from: ``"proven"`` (sups over 𝒯) or e.g. ``"run maxima"``.
        span: The time span ``[0, span]`` [s] the constants hold over (``inf``: every t ≥ 0, e.g. one full period
            of a periodic reference); a run longer than that is not covered.
        M_diag: ``≥ M̂_ii`` over 𝒯 per joint [kg·m²], or ``None`` (then no torque bound). Also the whitened size
            ``Σ_i √M_diag,i ε_i`` of per-joint noise bounds (I27; ``None``: ``ℓ|ε|₂`` for them).
        N_abs: ``≥ |N̂_i|`` over 𝒯 per joint [N·m], or ``None``.
        E_box: For the box tube ``|yd_i(t) − q_i| ≤ Ē_i``, the radii ``Ē_i`` [rad] per joint (then ``E_bar`` is
            ``≥ |Ē|₂``, what the certificate needs wherever it bounds ``|e|``, and the tube condition is per joint);
            ``None``: the ball tube ``|yd(t) − q| ≤ Ē``.
    """

    E_bar: float
    Ed_bar: float
    V_d: float
    A: float
    J: float
    ell: float
    m: np.ndarray
    ell_W: float
    ell_Nq: float
    ell_Nv: float
    psi_N_hat: float
    psi_N_check: float
    ell_psi_q: float = 0.0
    ell_psi_v: float = 0.0
    ell_psi_t: float = 0.0
    source: str = "proven"
    span: float = math.inf
    M_diag: Optional[np.ndarray] = None
    N_abs: Optional[np.ndarray] = None
    E_box: Optional[np.ndarray] = None

    def __post_init__(self) -> None:
        for name, meaning in _MEANINGS.items():
            check = positive_number if name in _POSITIVE else nonnegative_number
            object.__setattr__(self, name, check(name, getattr(self, name), meaning))
        m = float_array("m", self.m)
        if m.ndim != 1 or m.size == 0 or not np.all(np.isfinite(m)) or np.any(m <= 0):
            raise InvalidParameterError(
                f"m must be a vector of positive bounds on (M̂⁻¹)_ii [1/(kg·m²)], one per joint, got {m.tolist()}")
        object.__setattr__(self, "m", m)
        # M_diag enters the error bound too (I27: a zero would charge per-joint noise nothing), so both are checked
        for name, positive, what in (("M_diag", True, "bounds > 0 on M̂_ii [kg·m²]"),
                                     ("N_abs", False, "bounds ≥ 0 on |N̂_i| [N·m]")):
            value = getattr(self, name)
            if value is None:
                continue
            arr = float_array(name, value)
            low = arr <= 0 if positive else arr < 0
            if arr.shape != m.shape or not np.all(np.isfinite(arr)) or np.any(low):
                raise InvalidParameterError(f"{name} must be {m.size} per-joint {what}, got {arr.tolist()}")
            object.__setattr__(self, name, arr)
        if self.E_box is not None:
            box = float_array("E_box", self.E_box)
            if box.shape != m.shape or not np.all(np.isfinite(box)) or np.any(box <= 0):
                raise InvalidParameterError(f"E_box must be {m.size} per-joint tube radii > 0 [rad], got {box.tolist()}")
            if self.E_bar < float(np.linalg.norm(box)):  # Ē enters only Û, so a larger one is conservative
                raise InvalidParameterError(f"E_bar must be ≥ |E_box|₂ = {np.linalg.norm(box):.9g} for a box tube, got "
                                            f"{self.E_bar!r}")
            object.__setattr__(self, "E_box", box)

    @property
    def V_bar(self) -> float:
        """``V̄ = V_d + Ē_d ≥ |q̇|`` on 𝒯 [rad/s]."""
        return self.V_d + self.Ed_bar


@dataclass(frozen=True)
class SampledCertificate:
    """§2's constants, the conditions C1–C6 and Theorem 2's box for one design ``(σ, ω, h)`` and tube constants.

    ``conditions`` maps each label to ``(lhs, rhs)``: the condition is ``lhs < rhs`` (C1, C2, C4, C5, A4),
    ``lhs ≤ rhs`` (C3, C6). :attr:`holds` is True when all hold; :attr:`failed` names those that do not.
    """

    constants: TubeConstants
    r0: float
    sigma: float
    omega: float
    period: float
    values: dict = field(default_factory=dict)  #: every derived constant of §2, by its name in the draft
    conditions: dict = field(default_factory=dict)
    mass_bounds: Optional[tuple] = None  #: the plant's ``(a, b)``, ``−a M̂ ⪯ ΔM ⪯ b M̂`` (A2); ``None``: ``(r0, r0)``
    #: The reference its tube constants were proven along (:meth:`SampledRobustTracking.certify` sets it), or
    #: ``None`` (constants given by hand); :func:`pinrobust.simulate` gives a run of another reference no verdict.
    reference: object = None

    @property
    def failed(self) -> list[str]:
        return [k for k, (lhs, rhs) in self.conditions.items()
                if not (lhs <= rhs if k.startswith(("C3", "C6")) else lhs < rhs)]

    @property
    def holds(self) -> bool:
        return not self.failed

    @property
    def X_inf(self) -> float:
        """``X∞`` (I20): the ultimate bound on ``|x_k| = |L_kᵀ s_k|``."""
        return self.values.get("X_inf", math.inf)

    @property
    def Xi_inf(self) -> float:
        """``Ξ∞`` (I20): the ultimate bound on ``|L_kᵀ e_k|``."""
        return self.values.get("Xi_inf", math.inf)

    @property
    def ultimate(self) -> np.ndarray:
        """``b_i∞ = √m_i X∞ / |σ|`` [rad] per joint (I21)."""
        return np.sqrt(self.constants.m) * self.X_inf / abs(self.sigma)

    def admits(self, e0, X0: float, Xi0: float) -> bool:
        """Theorem 2 applies from this initial state: ``(|x_0|, |L_0ᵀe_0|) = (X0, Xi0)`` lies in the box ``B∞`` and
        the tube condition (TC∞) holds strictly, ``(Σ ē_i²)^½ < Ē − ε_q`` (box tube: ``ē_i < Ē_i − ε_q``, or
        ``Ē_i − ε_q,i`` for per-joint bounds, on every joint; :attr:`E_room`) and
        ``(Σ(√m_i X∞ + |σ|ē_i)²)^½ < Ē_d − ε_v`` (:attr:`Ed_room`) with ``ē_i = max(|e_i(0)|, b_i∞)`` [rad]."""
        if not self.holds or X0 > self.X_inf or Xi0 > self.Xi_inf:
            return False
        e_bar = np.maximum(np.abs(float_array("e0", e0)), self.ultimate)
        c = self.constants
        inside = bool(np.all(e_bar < self.E_room)) if c.E_box is not None else bool(np.linalg.norm(e_bar) < self.E_room)
        return inside and bool(np.linalg.norm(np.sqrt(c.m) * self.X_inf + abs(self.sigma) * e_bar) < self.Ed_room)

    @property
    def velocity_noise(self) -> float:
        """``ε_v`` [rad/s]: the Euclidean radius of the velocity measurement error ``|n_k|`` this certificate allows
        (0: exact; ``|ε|₂`` for per-joint bounds, :attr:`noise_bounds`)."""
        return _radius(self.values.get("velocity_noise", 0.0))

    @property
    def position_noise(self) -> float:
        """``ε_q`` [rad]: the Euclidean radius of the position measurement error ``|δ_k|`` it allows (0: exact)."""
        return _radius(self.values.get("position_noise", 0.0))

    @property
    def noise_bounds(self) -> dict:
        """The noise bounds as given: ``{"velocity_noise": ε_v, "position_noise": ε_q}``, each a number (Euclidean)
        or per-joint bounds."""
        return {k: self.values.get(k, 0.0) for k in NOISE_UNITS}

    def noise_excess(self, velocity=None, position=None) -> str:
        """``""`` when recorded noise ``(T, nv)`` [rad/s], [rad] (``None``: none) is within the bounds this
        certificate allows at every sample (Euclidean, or per joint); else one sentence saying which and by how much."""
        for name, rec in (("velocity_noise", velocity), ("position_noise", position)):
            if rec is None or not len(rec):
                continue
            bound, unit = self.noise_bounds[name], NOISE_UNITS[name]
            kind = "n_k" if name == "velocity_noise" else "δ_k"
            if np.ndim(bound) == 0:
                worst = float(np.linalg.norm(rec, axis=1).max())
                if worst > bound * (1 + 1e-12):
                    return (f"allows {name.replace('_', ' ')} |{kind}| ≤ {bound:g} {unit}; this run's reaches "
                            f"{worst:g} {unit}")
            else:
                worst = np.abs(rec).max(axis=0)
                over = np.flatnonzero(worst > bound * (1 + 1e-12))
                if over.size:
                    i = int(over[0])
                    return (f"allows {name.replace('_', ' ')} |{kind},{i + 1}| ≤ {bound[i]:g} {unit} on joint {i + 1}; "
                            f"this run's reaches {worst[i]:g} {unit}")
        return ""

    @property
    def E_room(self):
        """``Ē − ε_q`` [rad] (per joint, ``Ē_i − ε_q`` or ``Ē_i − ε_q,i``, for the box tube): the radius the true
        position error must stay within so that the measured one, ``e_k − δ_k``, stays in the tube (the tube
        condition's position half)."""
        c = self.constants
        eps = self.noise_bounds["position_noise"]
        if c.E_box is not None:
            return c.E_box - eps  # a number or per-joint bounds
        return c.E_bar - _radius(eps)

    @property
    def Ed_room(self) -> float:
        """``Ē_d − ε_v`` [rad/s]: the radius the true velocity error must stay within so that the measured one,
        ``ė_k − n_k``, stays in the tube (the tube condition's velocity half is checked against it)."""
        return self.constants.Ed_bar - self.velocity_noise

    def bound(self, t, e0) -> np.ndarray:
        """(I21): ``|e_i(t)| ≤ e^{σt}|e_i(0)| + (1 − e^{σt}) b_i∞`` [rad], shape ``(len(t), m)``, for a state it
        :meth:`admits`."""
        decay = np.exp(self.sigma * np.atleast_1d(np.asarray(t, dtype=float)))[:, None]
        return decay * np.abs(float_array("e0", e0))[None, :] + (1.0 - decay) * self.ultimate[None, :]

    def torque_bound(self) -> Optional[np.ndarray]:
        """``|u_k,i|`` [N·m] per joint at every step of a run started in the box (so ``|x_k| ≤ X∞``,
        ``|L_kᵀe_k| ≤ Ξ∞``): ``u_k = N̂_k + L_k(L_kᵀU_k + L_kᵀa_k)`` with (I9e) and ``|L_kᵀa_k| ≤ min(|x_k|/(h + θ), c_k)``
        give ``sup|N̂_i| + √(sup M̂_ii)(ℓA + |ω² − σ²|Ξ∞ + 2|σ|X∞ + min(X∞/(h + θ), ĉ))``. With velocity noise the law
        sees ``x_k^m = x_k − L_kᵀn_k``, ``|x_k^m| ≤ X∞ + ε_x``, in place of ``x_k`` (and N̂ at the measured velocity, which
        the tube condition keeps in 𝒯): ``X∞ → X∞ + ε_x`` in both places. With position noise too (§11) the law's
        frame is ``L̃_k = L(q_k + δ_k)``: ``|x_k^m| ≤ g_q(X∞ + ε_x)`` and ``|L̃_kᵀẽ_k| ≤ g_qΞ∞ + ℓε_q``. ``None``
        without a box or without the constants' torque data (``M_diag``, ``N_abs``)."""
        c = self.constants
        if c.M_diag is None or c.N_abs is None or not math.isfinite(self.X_inf):
            return None
        v = self.values
        g_q = v.get("g_q", 1.0)
        x_meas = g_q * (self.X_inf + v.get("eps_x", 0.0))
        xi_meas = g_q * self.Xi_inf + v.get("w_q", 0.0)  # |L̃_kᵀẽ_k| ≤ g_qΞ∞ + |L̃_kᵀδ_k|
        whitened = (c.ell * c.A + abs(self.omega ** 2 - self.sigma ** 2) * xi_meas + 2 * abs(self.sigma) * x_meas
                    + min(x_meas / (self.period + self.layer), v["c_hat"]))
        return np.asarray(c.N_abs) + np.sqrt(np.asarray(c.M_diag)) * whitened

    @property
    def layer(self) -> float:
        """The law's boundary layer θ [s] this certificate is for (0: the thin layer)."""
        return self.values.get("layer", 0.0)

    def torque_excess(self, limits, tau: Optional[np.ndarray] = None) -> str:
        """``""`` when :meth:`torque_bound` (or the given bound ``tau`` [N·m], e.g. Theorem 3's) is within ``limits``
        [N·m] on every joint; else one sentence naming the joint with the largest bound-to-limit ratio (and every other
        joint over its limit), or saying that the constants carry no torque data. ``limits`` may hold ``inf`` (no
        limit on that joint)."""
        tau = self.torque_bound() if tau is None else tau
        if tau is None:
            return "no torque bound (the tube constants carry no torque data: M_diag, N_abs)"
        lim = float_array("limits", limits)
        if lim.shape != tau.shape or np.any(~(lim > 0)):
            raise InvalidParameterError(f"limits must be {tau.size} per-joint torque limits > 0 [N·m], got {lim.tolist()}")
        ratio = tau / lim
        over = np.flatnonzero(ratio > 1)
        if over.size == 0:
            return ""
        j = int(np.argmax(ratio))
        others = [str(i + 1) for i in over if i != j]
        return (f"torque bound {tau[j]:.4g} N·m exceeds the effort limit {lim[j]:.4g} N·m on joint {j + 1} "
                f"({ratio[j]:.3f}×)" + (f"; also over on joint(s) {', '.join(others)}" if others else ""))

    def noise_torque_gain(self, layer: Optional[float] = None) -> Optional[np.ndarray]:
        """Per joint, ``G_i`` [N·m per rad/s]: ``|u_k,i(q, q̇ + δ) − u_k,i(q, q̇)| ≤ G_i |δ|`` for a velocity measurement
        error ``δ`` at a sample in the tube whose measured velocity stays in it (``|q̇|, |q̇ + δ| ≤ V̄``: the segment
        between them is in that ball, where ℓ_Nv and ℓ_ψv hold). ``None`` without ``M_diag``.

        From ``u = N̂ + L(Lᵀ(U + a))`` at fixed q (so ``L = L_k``): ``|L⁻¹δN̂| ≤ ℓ_Nv|Lᵀδ|`` (mean value on the segment);
        ``δU = 2σδ``; ``Lᵀa`` is the projection of ``x/(h + θ)`` on the ball of radius ``c = ψ/γ``, 1-Lipschitz in
        ``x/(h + θ)`` and in ``c``, with ``δx = −Lᵀδ`` and ``|δψ| ≤ κ0ℓ·2|σ||δ| + ℓ_ψv|Lᵀδ|``; ``|Lᵀδ| ≤ ℓ|δ|`` and
        ``|row_i(L)| ≤ √(sup M̂_ii)``. Hence ``G_i = √(sup M̂_ii) ℓ (1/(h + θ) + 2|σ| + ℓ_Nv + (2|σ|κ0 + ℓ_ψv)/γ)``.
        The ``1/(h + θ)`` is the layer's: the thin layer (θ = 0) passes velocity noise to the torque divided by the
        period; a layer θ ≫ h divides it by θ instead, at the price of a bound ∝ h + θ. This bounds the torque's
        response only; the error certificate covers velocity noise when it is given it (``certify_sampled(...,
        velocity_noise=ε_v)``, §10 of the derivation), and its :meth:`torque_bound` then includes it.

        ``layer``: the formula with another θ [s] (``math.inf``: the part that no layer removes) and these tube
        constants — a what-if for :meth:`noise_layer`, not a certificate for that θ (its tube would differ)."""
        parts = self._noise_parts()
        if parts is None:
            return None
        scale, floor = parts
        if layer is None:
            layer = self.layer
        elif not (isinstance(layer, float) and layer == math.inf):  # (an array would not compare to one number)
            layer = nonnegative_number("layer", layer, "the boundary layer θ [s] of the what-if, or math.inf")
        return scale / (self.period + layer) + floor

    def _noise_parts(self) -> Optional[tuple[np.ndarray, np.ndarray]]:
        """``(s_i, f_i)`` with ``G_i = s_i/(h + θ) + f_i``: ``s_i = √(sup M̂_ii) ℓ`` and the part no layer removes,
        ``f_i = s_i (2|σ| + ℓ_Nv + (2|σ|κ0 + ℓ_ψv)/γ)``; ``None`` without ``M_diag``."""
        c = self.constants
        if c.M_diag is None:
            return None
        v, s2 = self.values, 2 * abs(self.sigma)
        scale = np.sqrt(np.asarray(c.M_diag)) * c.ell
        return scale, scale * (s2 + c.ell_Nv + (s2 * v["kappa0"] + c.ell_psi_v) / v["gamma"])

    def noise_layer(self, velocity_noise: float, budget) -> float:
        """The smallest θ ≥ 0 [s] with ``G_i(θ) n_v ≤ T_i`` on every joint, ``G`` from :meth:`noise_torque_gain`
        with *these* tube constants (``inf`` when no θ does: the terms other than ``1/(h + θ)`` exceed the budget
        alone). A law with that θ has its own, wider tube: re-prove it (``pinrobust.tune_sampled`` does).

        Args:
            velocity_noise: ``n_v ≥ 0`` [rad/s]. budget: ``T_i > 0`` [N·m], one number or one per joint.
        """
        n_v = nonnegative_number("velocity_noise", velocity_noise, "a bound on the velocity measurement error [rad/s]")
        parts = self._noise_parts()
        if parts is None:
            raise InvalidParameterError("noise_layer needs the tube constants' torque data (M_diag)")
        scale, floor = parts
        T = np.broadcast_to(float_array("budget", budget), floor.shape)
        if np.any(~(T > 0)):
            raise InvalidParameterError(f"budget must be torques > 0 [N·m], got {np.asarray(budget).tolist()}")
        if n_v == 0:
            return 0.0
        room = float(np.min((T - floor * n_v) / (scale * n_v)))  # ≥ 1/(h + θ)
        return math.inf if room <= 0 else max(0.0, 1.0 / room - self.period)

    def H(self, X: float, Xi: float) -> float:
        """Lemma 7's bound on ``|x̃(t_{k+1})|`` from ``(|x_k|, |L_kᵀe_k|)``: the unsaturated branch (Lemma 5 with the
        forcing (I9), whose model-error part grows with the state) and the saturated one (its margin m̄′ψ̌_N)."""
        v = self.values
        hb, w2 = self.period * v["beta"], self.omega ** 2
        return max(v["lam_prime"] * X + hb * ((w2 + v["a_xi"]) * Xi + v["psi0_plus"]),
                   v["ez"] * X + hb * (w2 * Xi + v["dpsi"] - v["m_prime"] * self.constants.psi_N_check))

    def Y(self, X: float, Xi: float) -> float:
        """(I14♯): the bound on ``sup |x̃|`` over the period."""
        return max(X, self.H(X, Xi) / (1.0 - self.values["q2"]))

    def T(self, X: float, Xi: float) -> tuple[float, float]:
        """The comparison map of Lemma 7: bounds on ``(|x_{k+1}|, |L_{k+1}ᵀe_{k+1}|)``."""
        v = self.values
        Y = self.Y(X, Xi)
        return (v["g"] * (self.H(X, Xi) + v["q2"] * Y),
                v["g"] * (v["ez"] * Xi + self.period * v["beta"] * Y))

    def comparison(self, X0: float, Xi0: float, e0, steps: int) -> dict:
        """Iterate ``T`` from ``(|x_0|, |L_0ᵀe_0|)`` and the per-joint bound ``b_i`` (I17–I18) for ``steps`` periods.

        Returns arrays ``X`` (steps + 1), ``Xi``, ``Y`` (steps, one per period) and ``b`` (steps + 1, m): ``b_i(t_k)``;
        between samples ``|e_i(t)| ≤ max(b_i(t_k), b_i(t_{k+1}))``. Valid while the state stays in 𝒯 (Theorem 1), with
        the tube condition against :attr:`E_room` and :attr:`Ed_room` when the certificate allows measurement noise.
        """
        v = self.values
        sq = np.sqrt(self.constants.m)
        X, Xi = float(X0), float(Xi0)
        b = np.abs(float_array("e0", e0)).astype(float)
        Xs, Xis, Ys, bs = [X], [Xi], [], [b.copy()]
        for _ in range(int(steps)):
            Y = self.Y(X, Xi)
            b = v["ez"] * b + self.period * v["beta"] * sq * Y
            X, Xi = self.T(X, Xi)
            Xs.append(X)
            Xis.append(Xi)
            Ys.append(Y)
            bs.append(b.copy())
        return dict(X=np.array(Xs), Xi=np.array(Xis), Y=np.array(Ys), b=np.array(bs))

    def eps_max(self) -> float:
        """The largest ``ε`` for which C6(ε) holds (``inf`` when C6 implies it for every ε ≥ 0; Theorem 2).

        ``B∞(ε) = (1 + ε)(X∞, Ξ∞)`` is the box of ``ψ̂₀⁺ → (1 + ε)ψ̂₀⁺``; C6 at it has the slack
        ``S6 + ε [hβ(ψ̂₀⁺ + a_Ξ Ξ∞) − (e^{−z} − λ′) X∞]``."""
        v = self.values
        if "C6 saturated steps do not push out of the box" not in self.conditions:  # no box: C4 or C5 fails
            return math.nan
        lhs, rhs = self.conditions["C6 saturated steps do not push out of the box"]
        S6 = rhs - lhs
        if S6 < 0:
            return -math.inf
        rate = self.period * v["beta"] * (v["psi0_plus"] + v["a_xi"] * self.Xi_inf) - (v["ez"] - v["lam_prime"]) * self.X_inf
        return math.inf if rate >= 0 else S6 / -rate

    def describe(self) -> str:
        b = self.ultimate
        lo, hi = (self.r0, self.r0) if self.mass_bounds is None else self.mass_bounds
        masses = f"r0 = {self.r0:g}" if lo == hi == self.r0 else f"r0 = {self.r0:g}, −{lo:g} M̂ ⪯ ΔM ⪯ {hi:g} M̂"
        layer = f", θ = {self.layer:g} s" if self.layer else ""
        for name, bound in self.noise_bounds.items():
            if np.any(bound):
                layer += f", {name.replace('_', ' ')} ≤ {format_noise_bound(name, bound)}"
        head = (f"sampled-data certificate (h = {self.period:g} s{layer}, σ = {self.sigma:g}, ω = {self.omega:g}, "
                f"{masses}; tube constants: {self.constants.source}): ")
        if not self.holds:
            return head + "does not apply: " + ", ".join(self.failed)
        return head + f"X∞ = {self.X_inf:.3g}, ultimate |e_i| ≤ {np.array2string(b, precision=3)} rad"


def certify_sampled(constants: TubeConstants, r0: float, sigma: float, omega: float, period: float,
                    mass_bounds: Optional[tuple] = None, layer: float = 0.0,
                    velocity_noise=0.0, position_noise=0.0) -> SampledCertificate:
    """The draft certificate's §2 constants and conditions for the design ``(σ, ω, h)`` (see the module docstring).

    Args:
        constants: Bounds over the tube (:class:`TubeConstants`).
        r0: The declared ``r0`` (``0 < r0 < ½``): the law's, which sets its radius ``γ⁻¹ψ``.
        sigma: ``σ < 0`` [1/s], the same for every joint.
        omega: ``ω > 0`` [rad/s], the same for every joint.
        period: ``h > 0`` [s].
        mass_bounds: The plant's one-sided bounds ``(a, b)``, ``−a M̂ ⪯ ΔM ⪯ b M̂`` with ``0 ≤ a, b ≤ r0``
            (A2; :attr:`pinrobust.Uncertainty.mass_interval`); ``None``: ``(r0, r0)``. The law is the same; only the
            proof's frame bounds ``μ̲ = (1 − a)(1 − ρ̄)``, ``μ̄ = (1 + b)(1 + ρ̄)`` and the factor
            ``ζ = (1 − r0)/(1 − a)`` on ψ_N in (I7) use them.
        layer: The law's boundary layer θ ≥ 0 [s] (``SampledRobustTracking(theta=)``; 0: the thin layer). Its
            robust term is ``proj(Lᵀs_k/(h + θ))``: the unsaturated step contracts by
            ``λ_u = max_p |e^{−z} − βλp|`` with the deadbeat fraction ``λ = h/(h + θ)`` (Lemma 5 with θ).
        velocity_noise: ``ε_v ≥ 0`` [rad/s], a bound on the velocity measurement error ``|n_k|`` (Euclidean) at
            every sample; positions exact (§10 of the draft: the law is fed ``q̇_k + n_k``). With ``ε_x = ℓε_v``
            (``≥ |L_kᵀn_k|``) the forcing gains ``ψ_n = p⁺ε_x(1/(h + θ) + 2|σ| + ℓ_Nv)`` (I22), the saturated steps'
            margin loses ``ψ_n + p⁻(δc + ε_x/(h + θ))`` with ``δc = (2|σ|κ0ℓε_v + ℓ_ψv ε_x)/γ`` (I23–I25), Q̄_w's
            numerator gains ``p⁺ℓ_Nv ε_x``, and the tube condition is checked against ``Ē_d − ε_v`` (the measured
            velocity must stay in 𝒯 too). 0: exact measurements, the certificate of §2–§5 unchanged.
        position_noise: ``ε_q ≥ 0`` [rad], a bound on the position measurement error ``|δ_k|`` (Euclidean) at every
            sample (§11 of the draft: the law is fed ``(q_k + δ_k, q̇_k + n_k)``). The law's frame is then
            ``L(q_k + δ_k)``: with ``ρ_q = e^{ℓ_W ε_q} − 1`` and ``g_q = √(1 + ρ_q)`` (I26) and ``ε_x = ℓ(ε_v + |σ|ε_q)``
            (``≥ |L_kᵀ(s_k − s̃_k)|``, the deadbeat's share), ``ψ_n = p⁺[ε_x/(h + θ) + ℓ(2|σ|ε_v + (σ² + ω²)ε_q) +
            ρ_q(ℓÛ + g_qĉ) + ℓ_Nv ℓε_v + g_qℓ_Nq ε_q]`` (I22ᵖ), ``δc = [κ0ℓ(2|σ|ε_v + (σ² + ω²)ε_q) + ℓ_ψv ℓε_v +
            ℓ_ψq ε_q]/γ + ρ_qĉ/(1 + ρ_q)`` (I23ᵖ; the velocity terms are §10's, with ``ℓε_v``, not ε_x), Q̄_w's first
            term is multiplied by g_q and its numerator gains ``p⁺(ℓ_Nv ℓε_v + g_qℓ_Nq ε_q)``, and the tube condition's
            position half is checked against ``Ē − ε_q`` (per joint for the box). 0: exact positions (§10).

            **Per-joint bounds** (§12): either noise may be ``nv`` bounds ``|n_i| ≤ ε_i`` instead of one Euclidean bound.
            Then the whitened size ``w = min(ℓ|ε|₂, Σ_i √(sup M̂_ii) ε_i) ≥ |L(q)ᵀn|`` replaces ``ℓε`` wherever the
            formulas above have it (``ε_x = w_v + |σ|w_q``, ψ_n's ``2|σ|``, ``σ² + ω²`` and ``ℓ_Nv`` terms, δc's ``ℓ_ψv``
            term, the torque bound's ``ℓε_q``), ``|ε|₂`` wherever they use the Euclidean size (ρ_q, ``ℓ_Nq``, ``ℓ_ψq``,
            δc's ``Ũ − U``, the velocity room ``Ē_d − |ε_v|₂``), and the box tube's position room is ``Ē_i − ε_q,i``. A
            noisy light wrist then costs its own small ``√M̂_66`` instead of ``ℓ``.

    Raises:
        InvalidParameterError: ``r0`` outside ``(0, ½)``, ``σ ≥ 0``, ``ω ≤ 0``, ``h ≤ 0`` or ``mass_bounds`` outside
            ``[0, r0]``, ``layer < 0``, ``velocity_noise < 0`` or ``≥ Ē_d`` (no measured velocity could stay in the
            tube), ``position_noise < 0`` or ``≥`` the tube's position radius (its smallest, for a box), a noise bound
            that is neither a number nor ``nv`` bounds ≥ 0.
    """
    r0 = positive_number("r0", r0, "the declared relative inertia error", upper=None)
    if r0 >= 0.5:
        raise InvalidParameterError(f"r0 must be < 0.5 (the robust term's contraction needs it), got {r0}")
    from .uncertainty.bounds import check_mass_bounds

    a_m, b_m = (r0, r0) if mass_bounds is None else check_mass_bounds(mass_bounds, r0)
    sigma = float(sigma)
    if not (sigma < 0 and math.isfinite(sigma)):
        raise InvalidParameterError(f"sigma must be a finite number < 0 [1/s], got {sigma}")
    omega = positive_number("omega", omega, "the error poles' imaginary part [rad/s]")
    h = positive_number("period", period, "the control period h [s]")
    theta = nonnegative_number("layer", layer, "the law's boundary layer θ [s] (0: the thin layer)")
    lam = h / (h + theta)  # the deadbeat fraction: L_kᵀa_k = min(λ|x_k|/h, c_k) x̂_k
    c = constants
    n = c.m.size
    eps_v, eps_q = noise_bound("velocity_noise", velocity_noise, n), noise_bound("position_noise", position_noise, n)
    r_v, r_q = _radius(eps_v), _radius(eps_q)  # Euclidean radii: |n_k| ≤ r_v, |δ_k| ≤ r_q
    if r_v >= c.Ed_bar:
        raise InvalidParameterError(
            f"velocity_noise must be < the tube's velocity radius Ē_d = {c.Ed_bar:.6g} rad/s (the measured velocity "
            f"q̇ + n must stay in the tube), got {np.asarray(eps_v).tolist()!r}")
    room = (c.E_box - eps_q) if c.E_box is not None else c.E_bar - r_q
    if np.any(room <= 0):
        E_min = float(np.min(c.E_box)) if c.E_box is not None else c.E_bar
        raise InvalidParameterError(
            f"position_noise must be < the tube's position radius {'min Ē_i' if c.E_box is not None else 'Ē'} = "
            f"{E_min:.6g} rad (the measured position q + δ must stay in the tube), got {np.asarray(eps_q).tolist()!r}")

    def whitened(eps) -> float:  # ≥ |L(q)ᵀw| for every w within the bound, at every q of the tube
        if np.ndim(eps) == 0:
            return c.ell * eps
        # Σ_i |w_i| |L(q)ᵀe_i| with |L(q)ᵀe_i| = √M̂_ii(q) ≤ min(√(sup M̂_ii), ℓ)
        by_joint = (math.inf if c.M_diag is None else
                    float(np.minimum(np.sqrt(np.asarray(c.M_diag)), c.ell) @ eps))
        return min(c.ell * float(np.linalg.norm(eps)), by_joint)

    w_v, w_q = whitened(eps_v), whitened(eps_q)  # ≥ |L_kᵀn_k|, |L_kᵀδ_k| (and |L̃_kᵀδ_k|)
    eps_x = w_v + abs(sigma) * w_q  # ≥ |L_kᵀ(n_k − σδ_k)| = |L_kᵀ(s_k − s̃_k)|
    # (I26): R̃ = L_k⁻¹M̂(q_k + δ_k)L_k⁻ᵀ, ‖R̃ − I‖ ≤ ρ_q, ‖R̃‖, ‖R̃⁻¹‖ ≤ 1 + ρ_q (Grönwall along the segment)
    rho_q = math.expm1(c.ell_W * r_q)
    g_q = math.sqrt(1 + rho_q)
    gam = (1 - 2 * r0) / (1 - r0)
    k0 = r0 / (1 - r0)
    z = abs(sigma) * h
    ez = math.exp(-z)
    beta = (1 - ez) / z
    q2 = (h * beta * omega) ** 2
    Vbar = c.V_bar
    Uhat = c.A + (sigma ** 2 + omega ** 2) * c.E_bar + 2 * abs(sigma) * c.Ed_bar
    # (I2′): ‖Ṙ‖ ≤ λ_max(R) ℓ_W |q̇| and Grönwall: 1 + ρ_k(τ) ≤ e^{ℓ_W V̄ τ}
    rho = math.expm1(c.ell_W * Vbar * h)
    # (I7): ‖(I + L⁻¹ΔML⁻ᵀ)⁻¹‖ ≤ 1/(1 − a), against the law's ψ_N = ψ̄_N/(1 − r0): |r_N| ≤ ζ ψ_N/√(1 − ρ)
    zeta = (1 - r0) / (1 - a_m)
    out = dict(gamma=gam, kappa0=k0, z=z, ez=ez, beta=beta, q2=q2, V_bar=Vbar, U_hat=Uhat, rho_bar=rho, zeta=zeta,
               layer=theta, lam=lam, velocity_noise=eps_v, position_noise=eps_q, w_v=w_v, w_q=w_q, eps_x=eps_x,
               rho_q=rho_q, g_q=g_q)
    conds = {"A4 h ω β < 1": (h * omega * beta, 1.0), "C1 ρ̄ < 1": (rho, 1.0)}
    mb = (a_m, b_m)
    if rho >= 1:
        return SampledCertificate(c, r0, sigma, omega, h, out, conds, mb)
    # (I1): (1 − a)(1 − ρ_k) ≤ μ_k⁻,  μ_k⁺ ≤ (1 + b)(1 + ρ_k);  (I6): ‖I − B⁻¹‖ ≤ κ̂ = max(p⁺ − 1, 1 − p⁻)
    mu_lo, mu_hi = (1 - a_m) * (1 - rho), (1 + b_m) * (1 + rho)
    pm, pp = 1 / mu_hi, 1 / mu_lo
    kap = max(pp - 1, 1 - pm)
    lam_u = max(abs(ez - beta * lam * pm), abs(ez - beta * lam * pp))  # Lemma 5: eigenvalues e^{−z} − βλp
    g = math.sqrt(1 + rho)
    chat = (k0 * c.ell * Uhat + c.psi_N_hat) / gam
    sr = math.sqrt(1 - rho)
    # (I9b): ess sup |L_kᵀ q̈| ≤ Q̄_w, from L_kᵀq̈ = B⁻¹L_kᵀw_k − r_N − r_V
    c2 = 1 - pp * (1 + rho) * c.ell_Nv * h
    conds["C2 1 − p⁺(1+ρ̄) ℓ_Nv h > 0"] = (-c2, 0.0)
    out.update(mu_lo=mu_lo, mu_hi=mu_hi, p_minus=pm, p_plus=pp, kappa_hat=kap, lam_u=lam_u, g=g, c_hat=chat)
    if c2 <= 0:
        return SampledCertificate(c, r0, sigma, omega, h, out, conds, mb)
    # (with noise, I9bᵖ: B⁻¹R̃L_kᵀ(Ũ_k + ã_k) ≤ p⁺g_q(ℓÛ + ĉ), Ũ_k, c̃_k of the measured state being within Û, ĉ;
    # + p⁺|L_k⁻¹(N̂(q̃_k, ṽ_k) − N̂_k)| ≤ p⁺(ℓ_Nv ℓε_v + g_q ℓ_Nq ε_q))
    Qw = (pp * g_q * (c.ell * Uhat + chat) + zeta * c.psi_N_hat / sr + pp * h * g * c.ell_Nq * Vbar
          + pp * (c.ell_Nv * w_v + g_q * c.ell_Nq * r_q)) / c2
    # (I5): |L_kᵀ U̇| ≤ Û′_w a.e.;  (I8): |r_V(t)| ≤ p⁺ τ (g ℓ_Nq V̄ + (1+ρ̄) ℓ_Nv Q̄_w)
    Udw = c.ell * (c.J + (sigma ** 2 + omega ** 2) * c.Ed_bar + 2 * abs(sigma) * c.A) + 2 * abs(sigma) * Qw
    nu = h * (Udw + pp * (g * c.ell_Nq * Vbar + (1 + rho) * c.ell_Nv * Qw))
    # (I9): r̄_k ≤ ψ̂₀⁺ + 2|σ|κ̂ |x_k| + |ω² − σ²| κ̂ |L_kᵀe_k|, from L_kᵀU_k = L_kᵀÿd + (ω² − σ²)L_kᵀe_k − 2σ x_k
    # (I22ᵖ): the measurement's forcing r_n = B⁻¹[α̃_kL_kᵀ(n − σδ) + L_kᵀ((σ² + ω²)δ − 2σn) − (R̃ − I)L_kᵀ(Ũ_k + ã_k)
    # + L_k⁻¹(N̂_k − N̂(q̃_k, ṽ_k))], |r_n| ≤ ψ_n (exact positions: p⁺ℓε_v(1/(h + θ) + 2|σ| + ℓ_Nv), I22)
    w2 = sigma ** 2 + omega ** 2
    psi_n = pp * (eps_x / (h + theta) + 2 * abs(sigma) * w_v + w2 * w_q
                  + rho_q * (c.ell * Uhat + g_q * chat) + c.ell_Nv * w_v + g_q * c.ell_Nq * r_q)
    # (I23ᵖ): c̃_k/g_q ≥ c_k − δc, the measured radius (in the measured frame) against the true one
    dc = ((k0 * c.ell * (2 * abs(sigma) * r_v + w2 * r_q) + c.ell_psi_v * w_v + c.ell_psi_q * r_q) / gam
          + rho_q / (1 + rho_q) * chat)
    psi0 = kap * c.ell * c.A + zeta * c.psi_N_hat / sr + nu + psi_n
    lam_p = lam_u + h * beta * 2 * abs(sigma) * kap
    a_xi = abs(omega ** 2 - sigma ** 2) * kap
    # saturated steps: ψ⁺_k − p⁻c_k ≤ Δψ̂ − m̄′ψ_N,k when κ̂ ≤ p⁻κ0/γ (the U-parts pair off)
    m_p = pm / gam - zeta / sr
    # (I24)–(I25): a saturated step with noise loses ψ_n + p⁻(δc + ε_x/(h + θ)) of its margin
    dpsi = (zeta * h * (c.ell_psi_q * Vbar + g * c.ell_psi_v * Qw + c.ell_psi_t) / sr + nu
            + psi_n + pm * (dc + eps_x / (h + theta)))
    den = (1 - g * lam_p - g * q2 - g * g * (h * beta) ** 2 * (omega ** 2 + a_xi) / (1 - g * ez)
           if g * ez < 1 else -math.inf)
    out.update(Q_w=Qw, U_dot_w=Udw, nu=nu, psi_n=psi_n, delta_c=dc, psi0_plus=psi0, lam_prime=lam_p, a_xi=a_xi,
               m_prime=m_p, dpsi=dpsi, den=den)
    conds["C3 m̄′ = p⁻/γ − ζ(1 − ρ̄)^{−½} ≥ 0"] = (-m_p, 0.0)
    conds["C3b κ̂ ≤ p⁻κ0/γ"] = (kap, pm * k0 / gam)
    conds["C4 g e^{−z} < 1"] = (g * ez, 1.0)
    conds["C5 den > 0"] = (-den, 0.0)
    if den > 0:
        X_inf = g * h * beta * psi0 / den
        Xi_inf = g * h * beta * X_inf / (1 - g * ez)
        out.update(X_inf=X_inf, Xi_inf=Xi_inf)
        conds["C6 saturated steps do not push out of the box"] = (
            (ez - lam_p) * X_inf, h * beta * (psi0 + a_xi * Xi_inf + m_p * c.psi_N_check - dpsi))
    cert = SampledCertificate(c, r0, sigma, omega, h, out, conds, mb)
    logger.debug("%s", cert.describe() if den > 0 else "sampled-data certificate: C5 fails")
    return cert
