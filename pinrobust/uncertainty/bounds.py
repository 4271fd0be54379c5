"""Declared model uncertainty and its conversion to the law's bounds (spec §5).

The user declares, for every state of interest (Remark 3.1),

.. math::

    \\|\\Phi^{-1}\\hat M^{-1}\\Delta M\\,\\Phi\\| \\le r_0 < 0.5, \\qquad
    |\\Phi^{-1}\\hat M^{-1}\\Delta N| \\le \\bar\\psi_N(q, \\dot q, t),

and (3.8) turns them into the constants the law uses:

.. math::

    \\psi_M(q) = \\frac{r_0\\,\\|\\Phi(q)^{-1}\\|}{1 - r_0}, \\qquad
    \\psi_N = \\frac{\\bar\\psi_N}{1 - r_0}, \\qquad
    \\gamma = \\frac{1 - 2 r_0}{1 - r_0}.

``r0`` is dimensionless; ``ψ̄_N`` has the units of ``Φ⁻¹ M̂⁻¹ × torque``, i.e.
[rad/s²] for Φ = I and [√(kg)·m/s²]-like whitened units for Φ = Cholesky.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import InitVar, dataclass
from typing import Callable, Mapping, Optional, Union

import numpy as np

from ..exceptions import BoundsMismatchError, InvalidParameterError, UncertaintyTooLargeError
from .._validation import scale_range
from ..phi import Phi, as_phi
from ..robot import Robot
from .psi_bounds import ScalingPsiBound

__all__ = ["Uncertainty", "PsiBound", "check_r0", "check_mass_bounds"]

#: ψ̄_N as a function of (q [nq], q̇ [nv], t [s]) → bound (float, ≥ 0).
PsiBound = Callable[[np.ndarray, np.ndarray, float], float]


def check_r0(r0, parts: Optional[Mapping[str, float]] = None) -> float:
    """The one check of ``0 ≤ r0 < 0.5`` (Theorem 2.1): ``r0`` as a float, or raise.

    Args:
        r0: The bound on ``‖Φ⁻¹M̂⁻¹ΔMΦ‖``.
        parts: For a derived ``r0``, what contributes to it (named in the error).

    Raises:
        InvalidParameterError: ``r0`` is not a finite number ≥ 0.
        UncertaintyTooLargeError: ``r0 ≥ 0.5``, with the part responsible.
    """
    if isinstance(r0, (bool, np.bool_)) or not isinstance(r0, (int, float, np.floating)) or not math.isfinite(r0):
        raise InvalidParameterError(f"r0 must be a finite number in [0, 0.5), got {r0!r}")
    if r0 < 0:
        raise InvalidParameterError(f"r0 must be ≥ 0 (a bound on a norm), got {r0!r}")
    if r0 >= 0.5:
        raise UncertaintyTooLargeError(float(r0), parts)
    return float(r0)


def check_mass_bounds(bounds, r0: float) -> tuple[float, float]:
    """``(a, b)`` as floats with ``0 ≤ a, b ≤ r0``, or raise (what :attr:`Uncertainty.mass_bounds` means)."""
    try:
        a, b = (float(x) for x in bounds)
    except (TypeError, ValueError):
        raise InvalidParameterError(
            f"mass_bounds must be a pair (a, b) of numbers with −a M̂ ⪯ ΔM ⪯ b M̂, got {bounds!r}") from None
    if not (math.isfinite(a) and math.isfinite(b) and 0.0 <= a <= r0 and 0.0 <= b <= r0):
        raise InvalidParameterError(
            f"mass_bounds (a, b) = ({a!r}, {b!r}) must be finite with 0 ≤ a, b ≤ r0 = {r0} (one-sided bounds behind "
            f"r0 = ‖L⁻¹ΔML⁻ᵀ‖, so neither exceeds it)")
    return a, b


@dataclass(frozen=True)
class Uncertainty:
    """Declared bounds on the model error (Remark 3.1, conditions (3.6)–(3.7)).

    Args:
        r0: Bound on ``‖Φ⁻¹ M̂⁻¹ ΔM Φ‖`` (dimensionless), ``0 ≤ r0 < 0.5``.
        psi_n_bar: The bound ``ψ̄_N`` on ``|Φ⁻¹ M̂⁻¹ ΔN|`` (before the ``1/(1 − r0)`` of (3.8),
            which makes it the law's ``ψ_N``): a constant ≥ 0 or a callable ``psi_n_bar(q, v, t) -> float``.
        proven: True when the bounds are proven for the plant set they describe
            (e.g. :meth:`from_scaling`), False when estimated or guessed.
        description: Free text saying where the bounds come from.
        phi: The :class:`~pinrobust.phi.Phi` the bounds were derived for (a name is
            accepted), or None for a declaration the user makes for whatever Φ the
            controller uses. Both bounds are norms *in Φ's coordinates*, so a
            controller with another Φ refuses them.
        robot_name: Name of the nominal robot the bounds were derived for, or None; a
            controller on another robot refuses them.
        joints: Joint names of that robot, or None.
        q_weights: With ``phi="actuator"``, the diagonal of ``Q`` [N·m] (it becomes
            part of ``phi``).
        confidence: For bounds proven over a set *estimated* from data
            (:func:`pinrobust.identification.identify`), the probability that the true plant lies in
            that set: the bounds hold with this confidence. None for a declared set.
        mass_bounds: ``(a, b)`` with ``−a M̂ ⪯ ΔM ⪯ b M̂`` (Φ = Cholesky), each in ``[0, r0]``: the
            one-sided bounds behind ``r0 = ‖L⁻¹ΔML⁻ᵀ‖``, when they are known (``None``: ``(r0, r0)``).
            The continuous law uses only ``r0``; the sampled-data certificate uses both
            (:attr:`mass_interval`), which for an asymmetric range such as ``[0.8, 1.4]`` (``a = 0.2``,
            ``b = 0.4``) more than halves its bound. :meth:`from_scaling` sets them.

    Raises:
        InvalidParameterError: ``r0`` outside ``[0, 0.5)`` (:class:`UncertaintyTooLargeError`
            for ``r0 ≥ 0.5``), ``psi_n_bar`` negative, non-finite or of the wrong type; an unknown ``phi``.
    """

    r0: float
    psi_n_bar: Union[float, PsiBound] = 0.0
    proven: bool = False
    description: str = ""
    phi: Optional[Phi] = None
    robot_name: Optional[str] = None
    joints: Optional[tuple] = None
    q_weights: InitVar[Optional[np.ndarray]] = None
    confidence: Optional[float] = None
    mass_bounds: Optional[tuple] = None

    def __post_init__(self, q_weights) -> None:
        object.__setattr__(self, "r0", check_r0(self.r0))
        if self.mass_bounds is not None:
            object.__setattr__(self, "mass_bounds", check_mass_bounds(self.mass_bounds, self.r0))
        if self.confidence is not None and not (isinstance(self.confidence, (float, int)) and
                                                0.0 < float(self.confidence) < 1.0):
            raise InvalidParameterError(
                f"confidence must be a probability in (0, 1) or None, got {self.confidence!r}")
        if not callable(self.psi_n_bar):
            psi = self.psi_n_bar
            if not isinstance(psi, (int, float, np.floating)) or not math.isfinite(psi) or psi < 0:
                raise InvalidParameterError(
                    f"psi_n_bar must be a finite bound ≥ 0 or a callable psi_n_bar(q, v, t), got {psi!r}"
                )
            object.__setattr__(self, "psi_n_bar", float(psi))
        if self.phi is not None or q_weights is not None:
            if self.phi is None:
                raise InvalidParameterError("q_weights is only used with phi='actuator'")
            object.__setattr__(self, "phi", as_phi(self.phi, q_weights))

    @classmethod
    def derived(cls, robot: Robot, r0: float, psi_n_bar, phi: Phi, proven: bool, description: str,
                mass_bounds: Optional[tuple] = None) -> "Uncertainty":
        """Bounds computed by the library for ``robot`` and ``phi`` (they remember both)."""
        return cls(r0, psi_n_bar, proven=proven, description=description, phi=phi, robot_name=robot.name,
                   joints=tuple(robot.joint_names), mass_bounds=mass_bounds)

    def widened(self, r0: float) -> "Uncertainty":
        """The same declared set with a larger **design radius** ``r0`` for the law: ``ψ̄_N`` and the plant's one-sided
        bounds ``(a, b)`` (:attr:`mass_interval`) are kept, so the bounds stay true (``‖L⁻¹ΔML⁻ᵀ‖ ≤ max(a, b) ≤ r0``)
        and stay proven if they were.

        A law designed with a larger r0 has a larger robust radius ``γ⁻¹ψ``. For the sampled-data certificate that
        is a margin, not a cost: its box is set by the plant's ``(a, b)`` and ``ψ̄_N/(1 − a)``, which do not change,
        while the saturated steps' margin ``m̄′ = p⁻/γ − ζ/√(1 − ρ̄)`` and C3b's room ``p⁻κ0/γ − κ̂`` grow with r0
        (on the UR5 at 1 kHz, set × [0.8, 1.2]: C6 fails at r0 = 0.2 for every σ, closes at 0.3). For the continuous
        law's Theorem 2.1 a larger r0 only loosens the bound.

        Raises:
            InvalidParameterError: ``r0`` below the declared one (it would no longer bound the error) or ≥ 0.5.
        """
        r0 = check_r0(r0)
        if r0 < self.r0:
            raise InvalidParameterError(
                f"a widened design radius must be ≥ the declared r0 = {self.r0:.6g} (a smaller one no longer bounds "
                f"the model error), got {r0:.6g}")
        note = (f"{self.description}; " if self.description else "") + (
            f"the law's design radius widened from r0 = {self.r0:.4g} to {r0:.4g} (ψ̄_N and the plant's "
            f"−{self.mass_interval[0]:.4g} M̂ ⪯ ΔM ⪯ {self.mass_interval[1]:.4g} M̂ unchanged)")
        return dataclasses.replace(self, r0=r0, mass_bounds=self.mass_interval, description=note,
                                   q_weights=None)

    @property
    def mass_interval(self) -> tuple[float, float]:
        """``(a, b)`` with ``−a M̂ ⪯ ΔM ⪯ b M̂``: :attr:`mass_bounds`, or ``(r0, r0)`` when they are not known."""
        return (self.r0, self.r0) if self.mass_bounds is None else self.mass_bounds

    def check_applies(self, robot: Robot, phi: Union[Phi, str]) -> None:
        """Raise :class:`~pinrobust.exceptions.BoundsMismatchError` unless these bounds apply to a
        controller on ``robot`` with this ``Φ`` (and ``Q``)."""
        phi = as_phi(phi)
        if self.joints is not None and tuple(robot.joint_names) != self.joints:
            raise BoundsMismatchError(
                self.robot_name, robot.name,
                f"these bounds were derived for robot {self.robot_name!r} ({len(self.joints)} joints: "
                f"{', '.join(self.joints)}) but the controller's robot is {robot.name!r} ({robot.nv} joints: "
                f"{', '.join(robot.joint_names)}); derive them for the controller's nominal robot",
            )
        if self.phi is None or self.phi.sized(robot.nv) == phi:  # (a scalar Q applies to every joint)
            return
        if self.phi.name == "actuator" and phi.name == "actuator":
            raise BoundsMismatchError(
                self.phi, phi,
                f"these bounds were derived for Φ = M̂⁻¹Q with Q = diag{self.phi.q_weights.tolist()} but the "
                f"controller's q_weights are {phi.q_weights.tolist()}; derive them for its Q",
            )
        raise BoundsMismatchError(
            self.phi, phi,
            f"these bounds were derived for Φ = {self.phi.name} (r0 and ψ̄_N are norms in Φ's coordinates) "
            f"but the controller uses phi={phi.name!r}; use phi={self.phi.name!r} or derive bounds for "
            f"phi={phi.name!r} (e.g. UncertaintySet.bounds(phi={phi.name!r}))",
        )

    @property
    def gamma(self) -> float:
        """``γ = (1 − 2 r0)/(1 − r0)`` (3.8), in (0, 1]."""
        return (1.0 - 2.0 * self.r0) / (1.0 - self.r0)

    @property
    def psi_m_factor(self) -> float:
        """``r0 / (1 − r0)``: ``ψ_M(q) = psi_m_factor · ‖Φ(q)⁻¹‖`` (3.8)."""
        return self.r0 / (1.0 - self.r0)

    @property
    def state_dependent(self) -> bool:
        """True when ``ψ̄_N`` is a callable of the state."""
        return callable(self.psi_n_bar)

    def psi_n_bar_at(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> float:
        """Declared ``ψ̄_N(q, q̇, t)`` (before the ``1/(1 − r0)`` of (3.8))."""
        if callable(self.psi_n_bar):
            raw = self.psi_n_bar(q, v, t)
            if raw.__class__ is float:  # the library's own bounds: skip the type checks (per-step path)
                if not (raw >= 0.0 and math.isfinite(raw)):
                    raise InvalidParameterError(f"psi_n_bar(q, v, t) returned {raw!r}; a bound must be finite and ≥ 0")
                return raw
            if isinstance(raw, np.ndarray) and raw.shape == ():
                raw = raw[()]
            if isinstance(raw, (bool, np.bool_)) or not isinstance(raw, (int, float, np.floating, np.integer)):
                raise InvalidParameterError(
                    f"psi_n_bar(q, v, t) returned {type(raw).__name__} {raw!r}; expected one float, a bound ≥ 0"
                )
            value = float(raw)
            if not math.isfinite(value) or value < 0:
                raise InvalidParameterError(
                    f"psi_n_bar(q, v, t) returned {value!r}; a bound must be finite and ≥ 0"
                )
            return value
        return self.psi_n_bar  # type: ignore[return-value]

    @classmethod
    def exact(cls) -> "Uncertainty":
        """No model error: ``r0 = 0``, ``ψ̄_N = 0`` (the law reduces to K1)."""
        return cls(0.0, 0.0, proven=True, description="exact model")

    @classmethod
    def from_scaling(
        cls,
        robot: Robot,
        scale: tuple[float, float],
        phi="cholesky",
        payload_scale: Optional[tuple[float, float]] = None,
    ) -> "Uncertainty":
        """Proven bounds for plants whose body (and payload) inertias are scaled within ranges.

        The set is every plant whose body ``k`` has spatial inertia ``s_k I_k``
        (mass and rotational inertia about the centre of mass scaled together,
        centre of mass unchanged) with ``s_k ∈ [lo, hi]``, and whose payloads
        (:func:`pinrobust.add_payload`) are scaled likewise within
        ``payload_scale`` — what :func:`pinrobust.perturb_inertia` draws. With
        ``Φ`` = Cholesky (spec §6): every part's mass matrix is positive
        semi-definite and they sum to ``M̂`` (up to the unscaled rotor
        armature), so ``−a M̂ ⪯ ΔM ⪯ b M̂`` and ``r0 = max(a, b)`` exactly, with
        ``a = 1 − lo``, ``b = hi − 1`` over all ranges (kept as :attr:`mass_bounds`). ``ψ̄_N(q, q̇)`` is the exact
        maximum of ``|L⁻¹ ΔN|`` over the box of factors (a convex function of
        them, maximised at a vertex), computed from every body's bias torque in one compiled
        sweep (:mod:`pinrobust.uncertainty.psi_bounds`: exact per subtree of the base up to
        ``exact_parts`` bodies, a valid upper bound beyond).

        Raises:
            InvalidParameterError: a range without 1 inside, or a ``phi`` other than
                Cholesky (no proven r0 is available there).
            UncertaintyTooLargeError: ``r0 ≥ 0.5``, naming the range responsible.
        """
        phi = as_phi(phi)
        if phi.name != "cholesky":
            raise InvalidParameterError(
                f"from_scaling proves r0 for phi='cholesky' only (got phi={phi.name!r}); with "
                f"Φ = I, ‖M̂⁻¹ΔM‖ depends on the conditioning of M̂ and is not bounded by the "
                f"scale range"
            )
        lo, hi = scale_range("scale", scale)
        pay_lo, pay_hi = (1.0, 1.0) if payload_scale is None else scale_range("payload_scale", payload_scale)
        r_body, r_pay = max(1.0 - lo, hi - 1.0), max(1.0 - pay_lo, pay_hi - 1.0)
        r0 = check_r0(max(r_body, r_pay), {"link inertia range": r_body, "payload range": r_pay})
        text = f"body inertias scaled in [{lo}, {hi}]"
        if robot.payloads:
            text += f", payloads in [{pay_lo}, {pay_hi}]"
        return cls.derived(robot, r0, ScalingPsiBound(robot, (lo, hi), (pay_lo, pay_hi)), phi, proven=True,
                           description=text + ", Φ = Cholesky",
                           mass_bounds=(max(1.0 - lo, 1.0 - pay_lo), max(hi - 1.0, pay_hi - 1.0)))
