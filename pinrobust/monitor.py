"""Assumption monitor: are the declared uncertainty bounds true for this plant?

Theorem 2.1 holds only if (3.6)–(3.7) do. Given the true plant, the monitor
computes at a state the actual

* ``r = ‖Φ⁻¹ M̂⁻¹ ΔM Φ‖`` (spectral norm), ``ΔM = M − M̂``, and
* ``ψ = |Φ⁻¹ M̂⁻¹ ΔN|``, ``ΔN = N + D − N̂``,

and compares them with the declared ``r0`` and ``ψ̄_N(q, q̇, t)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np
import pinocchio as pin

from .exceptions import MassMatrixError
from .robot import Robot
from .uncertainty import Uncertainty

__all__ = ["AssumptionMonitor", "AssumptionSample"]

#: Relative slack allowed when comparing actual and declared bounds, to absorb
#: floating-point rounding in the two computations (about 1e7 machine epsilons:
#: the two sides come from different factorisations of ill-conditioned M̂).
RTOL = 1e-9


@dataclass(frozen=True)
class AssumptionSample:
    """Actual vs declared uncertainty at one state."""

    r: float
    r0: float
    psi: float
    psi_declared: float

    @property
    def held(self) -> bool:
        """Both (3.6) and (3.7) hold (with :data:`RTOL` relative slack)."""
        return self.r <= self.r0 * (1 + RTOL) + RTOL and self.psi <= self.psi_declared * (1 + RTOL) + RTOL


class AssumptionMonitor:
    """Evaluates (3.6)–(3.7) for a nominal model, a true plant and a choice of Φ.

    Args:
        nominal: The controller's model.
        plant: The true robot (same kinematics).
        phi: ``"identity"``, ``"cholesky"`` or ``"actuator"``, as in the controller.
        uncertainty: The declared bounds (refused when derived for another Φ or robot).
        q_weights: Diagonal of ``Q`` [N·m] for ``phi="actuator"``.
        disturbance: Optional ``D(t, q, v)`` [N·m] acting on the plant
            (``M q̈ + N + D = u``).
    """

    def __init__(
        self,
        nominal: Robot,
        plant: Robot,
        phi: str,
        uncertainty: Uncertainty,
        disturbance: Optional[Callable[[float, np.ndarray, np.ndarray], np.ndarray]] = None,
        q_weights: Optional[np.ndarray] = None,
    ):
        uncertainty.check_applies(nominal, phi, q_weights)
        self._nom, self._nom_data = nominal.model, nominal.create_data()
        self._true, self._true_data = plant.model, plant.create_data()
        self.phi = phi
        self.uncertainty = uncertainty
        self.disturbance = disturbance
        self.q_weights = None if q_weights is None else np.asarray(q_weights, dtype=float)

    def sample(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> AssumptionSample:
        """Actual and declared bounds at state ``(q, v)`` and time ``t`` [s].

        Raises:
            MassMatrixError: ``M̂(q)`` is not positive definite (no Φ exists there).
        """
        try:
            return self._sample(q, v, t)
        except np.linalg.LinAlgError as err:
            Mh = pin.crba(self._nom, self._nom_data, q)
            raise MassMatrixError(q, float(np.linalg.eigvalsh(Mh)[0]), "the assumption monitor") from err

    def _sample(self, q: np.ndarray, v: np.ndarray, t: float) -> AssumptionSample:
        Mh = pin.crba(self._nom, self._nom_data, q).copy()
        Nh = pin.nonLinearEffects(self._nom, self._nom_data, q, v).copy()
        M = pin.crba(self._true, self._true_data, q)
        N = pin.nonLinearEffects(self._true, self._true_data, q, v)
        dM = M - Mh
        dN = N - Nh
        if self.disturbance is not None:
            dN = dN + np.asarray(self.disturbance(t, q, v), dtype=float)
        if self.phi == "actuator":  # Φ = M̂⁻¹Q: Φ⁻¹M̂⁻¹ΔMΦ = Q⁻¹ΔM M̂⁻¹Q, Φ⁻¹M̂⁻¹ΔN = Q⁻¹ΔN
            Qd = self.q_weights
            r = float(np.linalg.norm((dM @ np.linalg.solve(Mh, np.diag(Qd))) / Qd[:, None], 2))
            psi = float(np.linalg.norm(dN / Qd))
        elif self.phi == "cholesky":
            L = np.linalg.cholesky(Mh)
            X = np.linalg.solve(L, dM)
            S = np.linalg.solve(L, X.T)  # L⁻¹ ΔM L⁻ᵀ (ΔM symmetric)
            r = float(np.max(np.abs(np.linalg.eigvalsh(0.5 * (S + S.T)))))
            psi = float(np.linalg.norm(np.linalg.solve(L, dN)))
        else:
            r = float(np.linalg.norm(np.linalg.solve(Mh, dM), 2))
            psi = float(np.linalg.norm(np.linalg.solve(Mh, dN)))
        return AssumptionSample(r, self.uncertainty.r0, psi, self.uncertainty.psi_n_bar(q, v, t))
