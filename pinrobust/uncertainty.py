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

import itertools
import math
from dataclasses import dataclass
from typing import Callable, Union

import numpy as np
import pinocchio as pin

from .exceptions import InvalidParameterError
from .robot import Robot

__all__ = ["Uncertainty", "PsiBound", "ScalingPsiBound"]

#: ψ̄_N as a function of (q [nq], q̇ [nv], t [s]) → bound (float, ≥ 0).
PsiBound = Callable[[np.ndarray, np.ndarray, float], float]


@dataclass(frozen=True)
class Uncertainty:
    """Declared bounds on the model error (Remark 3.1, conditions (3.6)–(3.7)).

    Args:
        r0: Bound on ``‖Φ⁻¹ M̂⁻¹ ΔM Φ‖`` (dimensionless), ``0 ≤ r0 < 0.5``.
        psi_n: Bound ``ψ̄_N`` on ``|Φ⁻¹ M̂⁻¹ ΔN|``: a constant ≥ 0 or a callable
            ``psi_n(q, v, t) -> float``.
        proven: True when the bounds are proven for the plant set they describe
            (e.g. :meth:`from_scaling`), False when estimated or guessed.
        description: Free text saying where the bounds come from.

    Raises:
        InvalidParameterError: ``r0`` outside ``[0, 0.5)`` or ``psi_n`` negative,
            non-finite or of the wrong type.
    """

    r0: float
    psi_n: Union[float, PsiBound] = 0.0
    proven: bool = False
    description: str = ""

    def __post_init__(self) -> None:
        r0 = self.r0
        if not isinstance(r0, (int, float, np.floating)) or not math.isfinite(r0):
            raise InvalidParameterError(f"r0 must be a finite number in [0, 0.5), got {r0!r}")
        if not 0.0 <= r0 < 0.5:
            raise InvalidParameterError(
                f"r0 = {r0} is outside [0, 0.5): Theorem 2.1 needs "
                f"‖Φ⁻¹M̂⁻¹ΔM Φ‖ ≤ r0 < 0.5 (γ = (1 − 2 r0)/(1 − r0) must be positive); "
                f"a model error this large is not covered — improve the model or choose Φ "
                f"(e.g. phi='cholesky') to shrink r0"
            )
        object.__setattr__(self, "r0", float(r0))
        if not callable(self.psi_n):
            psi = self.psi_n
            if not isinstance(psi, (int, float, np.floating)) or not math.isfinite(psi) or psi < 0:
                raise InvalidParameterError(
                    f"psi_n must be a finite bound ≥ 0 or a callable psi_n(q, v, t), got {psi!r}"
                )
            object.__setattr__(self, "psi_n", float(psi))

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
        return callable(self.psi_n)

    def psi_n_bar(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> float:
        """Declared ``ψ̄_N(q, q̇, t)`` (before the ``1/(1 − r0)`` of (3.8))."""
        if callable(self.psi_n):
            value = float(self.psi_n(q, v, t))
            if not math.isfinite(value) or value < 0:
                raise InvalidParameterError(
                    f"psi_n(q, v, t) returned {value!r}; a bound must be finite and ≥ 0"
                )
            return value
        return self.psi_n  # type: ignore[return-value]

    @classmethod
    def exact(cls) -> "Uncertainty":
        """No model error: ``r0 = 0``, ``ψ̄_N = 0`` (the law reduces to K1)."""
        return cls(0.0, 0.0, proven=True, description="exact model")

    @classmethod
    def from_scaling(
        cls, robot: Robot, scale: tuple[float, float], phi: str = "cholesky"
    ) -> "Uncertainty":
        """Proven bounds for plants whose body inertias are scaled within ``scale``.

        The set is every plant whose body ``k`` has spatial inertia ``s_k I_k``
        (mass and rotational inertia about the centre of mass scaled together,
        centre of mass unchanged) with ``s_k ∈ [lo, hi]``, which is what
        :func:`pinrobust.perturb_inertia` draws. With ``Φ`` = Cholesky
        (spec §6) ``r0 = max(1 − lo, hi − 1)`` exactly, and ``ψ̄_N(q, q̇)`` is the
        exact maximum of ``|L⁻¹ ΔN|`` over the box of factors (a convex function
        of the factors, maximised at a vertex), computed from Pinocchio's
        per-body bias torques.

        Raises:
            InvalidParameterError: ``lo > 1 > hi`` violated, ``r0 ≥ 0.5``, or a ``phi``
                other than Cholesky (for which no proven r0 is available here).
        """
        lo, hi = (float(x) for x in scale)
        if not (0.0 < lo <= 1.0 <= hi):
            raise InvalidParameterError(
                f"scale = {scale!r}: expected (lo, hi) with 0 < lo ≤ 1 ≤ hi, so that the "
                f"nominal model lies inside the set"
            )
        if phi != "cholesky":
            raise InvalidParameterError(
                f"from_scaling proves r0 for phi='cholesky' only (got phi={phi!r}); with "
                f"Φ = I, ‖M̂⁻¹ΔM‖ depends on the conditioning of M̂ and is not bounded by the "
                f"scale range"
            )
        r0 = max(1.0 - lo, hi - 1.0)
        return cls(
            r0,
            ScalingPsiBound(robot, lo, hi),
            proven=True,
            description=f"body inertias scaled in [{lo}, {hi}], Φ = Cholesky",
        )


class ScalingPsiBound:
    """``ψ̄_N(q, q̇) = max_{s ∈ [lo, hi]^K} |L⁻¹ Σ_k (s_k − 1) N_k(q, q̇)|`` (Φ = Cholesky).

    ``N_k`` is the bias torque (Coriolis, centrifugal and gravity) that body
    ``k`` alone contributes; RNEA is linear in the inertial parameters, so
    ``ΔN = Σ_k (s_k − 1) N_k`` exactly. The maximum of a convex function over a
    box is reached at a vertex: for up to 12 bodies every vertex is tried (exact
    maximum), beyond that the triangle inequality gives ``ρ Σ_k |L⁻¹ N_k|``
    with ``ρ = max(1 − lo, hi − 1)`` (a valid, looser bound).
    """

    def __init__(self, robot: Robot, lo: float, hi: float):
        self._model = robot.model
        self._data = robot.create_data()
        nb = robot.model.njoints - 1
        self._bodies = nb
        self._rho = max(1.0 - lo, hi - 1.0)
        if nb <= 12:
            self._vertices = np.array(list(itertools.product((lo - 1.0, hi - 1.0), repeat=nb)))
        else:
            self._vertices = None
        self._params = np.concatenate(
            [self._model.inertias[j].toDynamicParameters() for j in range(1, nb + 1)]
        )
        self._zero = np.zeros(robot.nv)

    def per_body_bias(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Matrix whose column ``k`` is ``N_k(q, q̇)`` [N·m], shape ``(nv, K)``."""
        Y = pin.computeJointTorqueRegressor(self._model, self._data, q, v, self._zero)
        nb = self._bodies
        return (Y.reshape(Y.shape[0], nb, 10) * self._params.reshape(1, nb, 10)).sum(axis=2)

    def __call__(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> float:
        Nk = self.per_body_bias(q, v)
        M = pin.crba(self._model, self._data, q)
        L = np.linalg.cholesky(M)
        Wk = np.linalg.solve(L, Nk)  # columns L⁻¹ N_k
        if self._vertices is not None:
            return float(np.sqrt(np.max(np.sum((self._vertices @ Wk.T) ** 2, axis=1))))
        return float(self._rho * np.sum(np.linalg.norm(Wk, axis=0)))
