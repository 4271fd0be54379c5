"""Assumption monitor: are the declared uncertainty bounds true for this plant?

Theorem 2.1 holds only if (3.6)–(3.7) do. Given the true plant, the monitor
computes at a state the actual

* ``r = ‖Φ⁻¹ M̂⁻¹ ΔM Φ‖`` (spectral norm), ``ΔM = M − M̂``, and
* ``ψ = |Φ⁻¹ M̂⁻¹ ΔN|``, ``ΔN = N + D − N̂``,

and compares them with the declared ``r0`` and ``ψ̄_N(q, q̇, t)``. It also records the extreme eigenvalues
``λ_lo ≤ λ_hi`` of ``L⁻¹ΔML⁻ᵀ`` (``M̂ = LLᵀ``; Φ-independent: the spectrum of ``M̂⁻¹ΔM``), which the one-sided
bounds ``−a M̂ ⪯ ΔM ⪯ b M̂`` of the sampled-data certificate need: ``λ_lo ≥ −a``, ``λ_hi ≤ b``. ``r ≤ r0`` alone
does not imply them when ``a < r0`` (the demo's ``a = 0.2``, ``r0 = 0.4``), nor for a law designed with a wider r0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np
import pinocchio as pin

from ..exceptions import MassMatrixError
from ..phi import as_phi
from ..robot import Robot
from .bounds import Uncertainty
from .true_plant import TruePlant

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
    lam_lo: float = float("nan")  #: smallest eigenvalue of L⁻¹ΔML⁻ᵀ
    lam_hi: float = float("nan")  #: largest

    @property
    def held(self) -> bool:
        """Both (3.6) and (3.7) hold (with :data:`RTOL` relative slack)."""
        return self.r <= self.r0 * (1 + RTOL) + RTOL and self.psi <= self.psi_declared * (1 + RTOL) + RTOL



class AssumptionMonitor:
    """Evaluates (3.6)–(3.7) for a nominal model, a true plant and a choice of Φ.

    Args:
        nominal: The controller's model.
        plant: The true plant (same kinematics): a :class:`~pinrobust.uncertainty.TruePlant`
            (its friction and disturbance count in ``ΔN``) or a bare :class:`~pinrobust.Robot`.
        phi: The controller's Φ (a :class:`~pinrobust.phi.Phi` or its name).
        uncertainty: The declared bounds (refused when derived for another Φ or robot).
        disturbance: An extra ``D(t, q, v)`` [N·m] acting on the plant
            (``M q̈ + N + D = u``), added to the plant's own.
        q_weights: Diagonal of ``Q`` [N·m] with ``phi="actuator"``.
    """

    def __init__(
        self,
        nominal: Robot,
        plant,
        phi,
        uncertainty: Uncertainty,
        disturbance: Optional[Callable[[float, np.ndarray, np.ndarray], np.ndarray]] = None,
        q_weights: Optional[np.ndarray] = None,
    ):
        self.phi = as_phi(phi, q_weights).sized(nominal.nv)
        uncertainty.check_applies(nominal, self.phi)
        plant, self._parts = TruePlant.parts(plant, disturbance)
        self._nom, self._nom_data = nominal.model, nominal.create_data()
        self._true, self._true_data = plant.model, plant.create_data()
        self.uncertainty = uncertainty

    def sample(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> AssumptionSample:
        """Actual and declared bounds at state ``(q, v)`` and time ``t`` [s].

        Raises:
            MassMatrixError: ``M̂(q)`` is not positive definite (no Φ exists there).
        """
        Mh = pin.crba(self._nom, self._nom_data, q).copy()
        Nh = pin.nonLinearEffects(self._nom, self._nom_data, q, v).copy()
        dM = pin.crba(self._true, self._true_data, q) - Mh
        dN = pin.nonLinearEffects(self._true, self._true_data, q, v) - Nh
        for d in self._parts:
            dN = dN + np.asarray(d(t, q, v), dtype=float)
        try:
            r, psi, lam = self.phi.whiten_with_spectrum(Mh, dM, dN)  # λ: Φ-independent; one factorisation for Cholesky
        except np.linalg.LinAlgError as err:
            raise MassMatrixError(q, float(np.linalg.eigvalsh(Mh)[0]), "the assumption monitor") from err
        return AssumptionSample(r, self.uncertainty.r0, psi, self.uncertainty.psi_n_bar_at(q, v, t), float(lam[0]),
                                float(lam[-1]))
