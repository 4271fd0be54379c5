"""The Ha–Gilbert robust tracking law, (3.25)–(3.29) of the report.

Read beside ``spec/ha-gilbert.md`` §4. For an error ``e = E0(q, yd)`` with
``ë = D1E0 q̈ + g``::

    (HT)_i = −(σ_i² + ω_i²) e_i + 2 σ_i ė_i                       (3.19)
    U      = D1E0⁻¹ (HT − g)
    K1     = N̂(q, q̇) + M̂(q) U                                    (3.26)
    L_i    = (ė_i − σ_i e_i) / (θ_i² ω_i²)
    ψ      = ψ_M(q) |U| + ψ_N(q, q̇, t)                            (3.24)
    W      = γ⁻¹ ψ Φᵀ D1E0ᵀ L                                      (3.28)
    η(W)   = W if |W| ≤ 1 else W / |W|                             (2.18)
    K2     = −γ⁻¹ ψ M̂(q) Φ(q) η(W)                                 (3.27)
    u      = K1 + K2                                               (3.25)

with ``ψ_M = r0 ‖Φ⁻¹‖/(1 − r0)``, ``ψ_N = ψ̄_N/(1 − r0)``,
``γ = (1 − 2 r0)/(1 − r0)`` (3.8).

The implementation is specialised per ``Φ`` so that a step costs about one
Pinocchio call (tests compare it with the general form of Section 2):

* ``Φ = I``: ``K1 + K2 = N̂ + M̂ (U − γ⁻¹ψ η(W))`` is a single RNEA call at a
  modified acceleration, and ``W = γ⁻¹ψ D1E0ᵀ L`` needs no dynamics at all.
* ``Φ = L⁻ᵀ`` with ``M̂ = L Lᵀ`` (Cholesky, spec §6): ``Φ Φᵀ = M̂⁻¹``, so with
  ``x = D1E0ᵀ L``, ``|W| = γ⁻¹ψ √(xᵀ M̂⁻¹ x)`` and
  ``K2 = −γ⁻¹ψ M̂ Φ η(W) = −(γ⁻¹ψ)² x / max(1, |W|)``: the law needs ``M̂⁻¹ x``
  and ``‖Φ⁻¹‖ = √λ_max(M̂)`` (by default a certified upper bound, which only makes ψ
  larger), not Φ itself (the law is invariant under ``Φ → Φ R``, R orthogonal). The kernel factors M̂ per diagonal block (one per subtree of the
  base) and folds K2 into the RNEA acceleration: ``u = rnea(q, q̇, U − (γ⁻¹ψ)² M̂⁻¹x / max(1, |W|))``.
* ``Φ = M̂⁻¹ Q`` (Remark 3.4, ``phi="actuator"``): ``K2 = −γ⁻¹ψ Q η(W)``.

Each Φ is an object of :mod:`pinrobust.phi` (it knows its norms and its kernel path).

This class validates the parameters and holds the law's constants; the
arithmetic of one step, line by line with the same equation numbers, is
``_law`` in :mod:`pinrobust._kernel` (one compiled call), and the
explicit general form it is tested against is ``tests/oracle.py``.
"""

from __future__ import annotations

import logging
import warnings
from typing import Optional

import numpy as np
import pinocchio as pin

from ..error_functions import ErrorFunction
from .._validation import positive_parameter
from ..exceptions import InvalidParameterError, StiffnessWarning
from ..phi import Phi, as_phi
from ..robot import Robot
from ..uncertainty import Uncertainty
from .. import _kernel as K
from .base import DEFAULT_COND_LIMIT, TrackingController

__all__ = ["RobustTracking", "RobustLaw", "SAFE_GAIN_STEP", "boundary_layer_gain"]

logger = logging.getLogger(__name__)

#: Documented safe limit of ``λ_max(G) · h`` (boundary-layer gain × step or
#: control period, spec §8). Inside the layer the held control acts on
#: ``s = ė − σe`` like ``s⁺ ≈ (1 − G h) s``: it is monotone for ``G h < 1`` and
#: unstable for ``G h > 2``; 0.5 leaves margin for the variation of ``ψ`` and
#: ``M̂`` between samples.
SAFE_GAIN_STEP = 0.5

#: Kernel code of each way of evaluating ``‖Φ⁻¹‖`` (:attr:`pinrobust.phi.Phi.norm`).
_NORM_CODES = {"bound": K.NORM_BOUND, "exact": K.NORM_EXACT, "gershgorin": K.NORM_GERSHGORIN}

#: Admissible ``θ_i`` (units of e): the gain ∝ 1/θ² must stay finite in float64.
THETA_RANGE = (1e-9, 1e9)


def boundary_layer_gain(psi: float, gamma: float, D: np.ndarray, gram: np.ndarray, l_scale: np.ndarray) -> float:
    """``λ_max(G)`` [1/s] of the law inside the boundary layer (spec §8): the one gain formula.

    ``G = (ψ/γ)² D1E0 Φ Φᵀ D1E0ᵀ diag(1/(θ_i² ω_i²))``; ``s = ė − σe`` decays at this
    rate inside ``|W| ≤ 1``. ``G`` is similar to the symmetric ``d S d`` with
    ``S = D1E0 ΦΦᵀ D1E0ᵀ`` and ``d = √l_scale``, whose largest eigenvalue is taken.

    Args:
        psi: ``ψ`` (3.24).
        gamma: ``γ`` (3.8).
        D: ``D1E0`` (m × n).
        gram: ``Φ Φᵀ`` (n × n).
        l_scale: ``1/(θ_i² ω_i²)`` per component.
    """
    S = D @ gram @ D.T
    d = np.sqrt(l_scale)
    sym = d[:, None] * S * d[None, :]
    return float((psi / gamma) ** 2 * np.linalg.eigvalsh(0.5 * (sym + sym.T))[-1])


class RobustLaw(TrackingController):
    """What the Ha–Gilbert laws share: Φ and the declared bounds turned into the law's constants (3.8).

    :class:`RobustTracking` (the report's continuous law) and
    :class:`~pinrobust.controllers.sampled_tracking.SampledRobustTracking` (the sampled-data
    law of spec §9) derive from it. Arguments as :class:`RobustTracking`.
    """

    def __init__(self, robot: Robot, sigma, omega, phi, error, phi_norm, cond_limit: float, q_weights):
        super().__init__(robot, sigma, omega, error, cond_limit)
        self.phi: Phi = as_phi(phi, q_weights, norm=phi_norm).sized(self.nv)
        self._sc[K.S_LAW] = self.phi.law  # the kernel path of this Φ
        if self.phi.name == "actuator":
            self._work[K.R_QACT] = self.phi.q_weights

    def _use_uncertainty(self, uncertainty: Optional[Uncertainty]) -> None:
        """Check the declared bounds and load ``ψ_M``, ``ψ_N``, ``γ`` (3.8) into the step's scalars."""
        if uncertainty is None:
            raise InvalidParameterError(
                "uncertainty is required: pass pinrobust.Uncertainty(r0=..., psi_n_bar=...) "
                "(or Uncertainty.exact() for no model error)"
            )
        if not isinstance(uncertainty, Uncertainty):
            raise InvalidParameterError(
                f"uncertainty must be a pinrobust.Uncertainty, got {type(uncertainty).__name__}"
            )
        uncertainty.check_applies(self.robot, self.phi)
        self.uncertainty = uncertainty
        self.gamma = uncertainty.gamma
        self._inv_gamma = 1.0 / self.gamma
        inv_1mr0 = 1.0 / (1.0 - uncertainty.r0)
        sc = self._sc
        sc[K.S_PSI_M] = uncertainty.psi_m_factor  # ψ_M = r0‖Φ⁻¹‖/(1 − r0)   (3.8)
        sc[K.S_INV_GAMMA] = self._inv_gamma  # γ = (1 − 2r0)/(1 − r0)    (3.8)
        sc[K.S_PHI_NORM] = _NORM_CODES[self.phi.norm]  # how the step evaluates ‖Φ⁻¹‖ (Cholesky)
        self._psi_callable = self._psi_mass_matrix = None
        if uncertainty.state_dependent:
            # ψ_N = ψ̄_N(q, q̇, t)/(1 − r0), evaluated every step          (3.8)
            checked = uncertainty.psi_n_bar_at
            fast = getattr(uncertainty.psi_n_bar, "step_callable", None)
            fast = fast(self.robot.model, inv_1mr0, checked) if fast is not None else None
            if fast is not None:  # the library's proven bound on this model: its sweep also gives M̂(q)
                self._psi_callable, self._psi_mass_matrix = fast, uncertainty.psi_n_bar.mass_matrix
            else:
                self._psi_callable = lambda q, v, t: checked(q, v, t) * inv_1mr0
        else:
            sc[K.S_PSI_N] = uncertainty.psi_n_bar_at(None, None, 0.0) * inv_1mr0
        self._select_path()

    @property
    def q_weights(self) -> Optional[np.ndarray]:
        """Diagonal of ``Q`` [N·m] with Φ = M̂⁻¹Q (Remark 3.4), else None."""
        return self.phi.q_weights

    @property
    def phi_norm(self) -> str:
        """How ``‖Φ⁻¹‖`` is evaluated with Φ = Cholesky (``"bound"``, ``"exact"`` or ``"gershgorin"``)."""
        return self.phi.norm


class RobustTracking(RobustLaw):
    """Ha–Gilbert robust tracking law ``u = K1 + K2`` (3.25).

    Args:
        robot: Nominal model (``M̂``, ``N̂``).
        sigma: ``σ_i < 0`` [1/s], scalar or per component: real part of the poles.
        omega: ``ω_i > 0`` [rad/s]: imaginary part of the poles.
        theta: ``θ_i > 0``: scaling of the modal basis ``P_H`` (Remark 2.11), in the
            units of ``e`` (e.g. [rad]). Sets the guaranteed ultimate error
            ``δ_H = max θ_i (γ/(4β_H))^½`` and the boundary-layer gain ∝ 1/θ².
        uncertainty: Declared bounds ``r0``, ``ψ̄_N`` (spec §5); bounds derived for
            another Φ or robot (``uncertainty.phi``, ``.joints``) are refused.
        phi: A :class:`~pinrobust.phi.Phi`, or its name: ``"identity"`` (Φ = I),
            ``"cholesky"`` (Φ = L⁻ᵀ, M̂ = L Lᵀ, spec §6) or ``"actuator"`` (Φ = M̂⁻¹Q,
            Remark 3.4: ``|K2_i| ≤ γ⁻¹ψ Q_i``).
        error: Tracking-error function (default joint space).
        phi_norm: With ``phi="cholesky"``, how ``‖Φ(q)⁻¹‖`` in ``ψ_M`` is evaluated:
            ``"bound"`` (the default: a certified O(n²) upper bound, within a few % of
            ``√λ_max(M̂)``; a larger ψ keeps the guarantee), ``"exact"`` (``√λ_max(M̂)``,
            O(n³)) or ``"gershgorin"`` (``√(max_i Σ_j |M̂_ij|)``, looser); see
            :class:`~pinrobust.phi.Cholesky`.
        cond_limit: Largest ``κ₂(D1E0)`` a step accepts (general error functions).
        q_weights: Diagonal of ``Q`` [N·m] with ``phi="actuator"`` (see :class:`~pinrobust.phi.Actuator`). Choose
            ``Q_i = τ_i / (γ⁻¹ ψ_max)`` with ``τ_i`` the torque joint ``i`` can spare
            beyond ``K1`` (its effort limit minus the largest computed torque along
            the motion) and ``ψ_max`` the largest ψ expected: then ``|K2_i| ≤ τ_i``.

    Raises:
        InvalidParameterError: out-of-range gains, unknown ``phi``, wrong type of
            uncertainty, or bounds derived for another Φ or robot.
        ShapeError: per-component gains of the wrong length.
    """

    def __init__(
        self,
        robot: Robot,
        sigma=-4.0,
        omega=4.0,
        theta=0.05,
        uncertainty: Optional[Uncertainty] = None,
        phi="cholesky",
        error: Optional[ErrorFunction] = None,
        phi_norm: Optional[str] = None,
        cond_limit: float = DEFAULT_COND_LIMIT,
        q_weights=None,
    ):
        super().__init__(robot, sigma, omega, phi, error, phi_norm, cond_limit, q_weights)
        self.theta = positive_parameter("theta", theta, self.m, "scaling of the modal basis P_H, Remark 2.11")
        if np.any(self.theta < THETA_RANGE[0]) or np.any(self.theta > THETA_RANGE[1]):
            raise InvalidParameterError(
                f"theta must be in [{THETA_RANGE[0]:g}, {THETA_RANGE[1]:g}] (units of e; the boundary-layer gain "
                f"grows as 1/θ², and below 1e-9 it overflows), got {self.theta.tolist()}"
            )
        # L_i = (ė_i − σ_i e_i) / (θ_i² ω_i²)
        self._l_scale = 1.0 / (self.theta**2 * self.omega**2)
        self._work[K.R_LSCALE] = self._l_scale
        self._use_uncertainty(uncertainty)

    # -- diagnostics ----------------------------------------------------------------
    def _w_vector(self) -> np.ndarray:
        last = self._last
        x = self._work[K.R_X]  # D1E0ᵀ L of the last step
        return self._inv_gamma * last.psi * (self.phi.matrix(self._mass_matrix(last.q)).T @ x)

    def _mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """``M̂(q)`` for the diagnostics (a second Data), or a placeholder of the right size when Φ needs none."""
        return pin.crba(self._model, self._aux_data, q) if self.phi.needs_mass_matrix else np.eye(self.nv)

    def boundary_layer_gain(self, q: Optional[np.ndarray] = None, psi: Optional[float] = None) -> float:
        """``λ_max(G)`` [1/s] of the linear law inside the boundary layer (spec §8).

        :func:`boundary_layer_gain` at ``q`` and ``ψ`` (default: the last step's). A
        loop of step or period ``h`` resolves it when ``gain · h ≤`` :data:`SAFE_GAIN_STEP`.
        """
        last = self._last
        q = last.q if q is None else q
        psi = last.psi if psi is None else psi
        D = -np.eye(self.nv) if self.error.minus_identity else self._D
        return boundary_layer_gain(psi, self.gamma, D, self.phi.gram(self._mass_matrix(q)), self._l_scale)

    def check_period(self, h: float, q: Optional[np.ndarray] = None, psi: Optional[float] = None) -> float:
        """Return ``gain · h`` and warn with :class:`StiffnessWarning` when it exceeds the safe limit.

        Args:
            h: Control period or integration step [s].
        """
        ratio = self.boundary_layer_gain(q, psi) * h
        if ratio > SAFE_GAIN_STEP:
            warnings.warn(
                f"boundary-layer gain × period = {ratio:.3g} > {SAFE_GAIN_STEP} (h = {h:.3g} s): "
                f"the loop cannot resolve |W| ≤ 1 and will chatter; the Theorem 2.1 bound does "
                f"not describe it (docs/guarantee.md, stiffness). Raise theta (pinrobust.tune_theta) or shorten h",
                StiffnessWarning,
                stacklevel=2,
            )
        return ratio

    def __repr__(self) -> str:
        return (
            f"RobustTracking({self.robot.name!r}, phi={self.phi.name!r}, r0={self.uncertainty.r0}, "
            f"sigma={self.sigma.tolist()}, omega={self.omega.tolist()}, theta={self.theta.tolist()})"
        )
