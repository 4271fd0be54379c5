"""The choice of Φ(q), the change of coordinates the uncertainty is measured in (spec §6, Remark 3.4).

Theorem 2.1 holds for any invertible ``Φ(q)``; the declared bounds

.. math::

    \\|\\Phi^{-1}\\hat M^{-1}\\Delta M\\,\\Phi\\| \\le r_0, \\qquad
    |\\Phi^{-1}\\hat M^{-1}\\Delta N| \\le \\bar\\psi_N

are norms *in Φ's coordinates*, so each Φ knows how to measure them
(:meth:`Phi.whiten`), the norm ``‖Φ⁻¹‖`` that enters ``ψ_M`` (3.8), the product
``ΦΦᵀ`` that sets the boundary-layer gain (spec §8), and which path of the compiled
step implements it (:attr:`Phi.law`):

* :class:`Identity` — ``Φ = I``. Simple, but ``r0`` then depends on the
  conditioning of ``M̂`` and is rarely provable.
* :class:`Cholesky` — ``Φ = L⁻ᵀ`` with ``M̂ = L Lᵀ``. Mass-matrix whitening: a
  scaling of the inertias by ``[1 − a, 1 + b]`` gives ``r0 = max(a, b)`` exactly.
  ``‖Φ⁻¹‖`` is by default a certified O(n²) upper bound (``norm="bound"``), exact on request.
* :class:`Actuator` — ``Φ = M̂⁻¹Q`` (Remark 3.4): ``|K2_i| ≤ γ⁻¹ψ Q_i``, the
  robust torque shaped per joint.

Strings (``"identity"``, ``"cholesky"``, ``"actuator"``) are accepted wherever a
Φ is, through :func:`as_phi`.
"""

from __future__ import annotations

import abc
import math
from typing import ClassVar, Optional, Union

import numpy as np

from . import _kernel as K
from ._linalg import lambda_max_bound
from ._validation import float_array, positive_parameter
from .exceptions import InvalidParameterError, ShapeError

__all__ = ["Phi", "Identity", "Cholesky", "Actuator", "as_phi", "PHI_NAMES"]

#: The names :func:`as_phi` accepts.
PHI_NAMES = ("identity", "cholesky", "actuator")

#: Admissible diagonal entries of ``Q`` [N·m]: the law divides by ``Q²``.
Q_RANGE = (1e-9, 1e12)


class Phi(abc.ABC):
    """One choice of ``Φ(q)``: what it is, its norms, and how the step computes with it.

    Attributes:
        name: Short name (``"identity"``, ``"cholesky"``, ``"actuator"``).
        law: Code of the compiled step's path for this Φ (``_kernel.LAW_*``).
        needs_mass_matrix: The step needs ``M̂(q)`` (one CRBA per step).
    """

    name: ClassVar[str]
    law: ClassVar[float]
    needs_mass_matrix: ClassVar[bool]
    #: How the step evaluates ``‖Φ⁻¹‖``: ``"exact"``, or an upper bound (``"bound"``, ``"gershgorin"``: Cholesky only).
    norm: str = "exact"
    #: Diagonal of ``Q`` [N·m] (Φ = M̂⁻¹Q only).
    q_weights: Optional[np.ndarray] = None

    @abc.abstractmethod
    def matrix(self, M: np.ndarray) -> np.ndarray:
        """``Φ(q)`` as a dense matrix, given ``M̂(q)``."""

    def gram(self, M: np.ndarray) -> np.ndarray:
        """``Φ Φᵀ`` (it sets the boundary-layer gain, spec §8)."""
        P = self.matrix(M)
        return P @ P.T

    @abc.abstractmethod
    def inv_norm(self, M: np.ndarray) -> float:
        """``‖Φ(q)⁻¹‖`` (spectral norm), as the compiled step evaluates it: ``ψ_M = r0‖Φ⁻¹‖/(1 − r0)``."""

    @abc.abstractmethod
    def whiten(self, M: np.ndarray, dM: np.ndarray, dN: np.ndarray) -> tuple[float, float]:
        """``(‖Φ⁻¹M̂⁻¹ΔM Φ‖, |Φ⁻¹M̂⁻¹ΔN|)``: the actual model error in Φ's coordinates (3.6)–(3.7).

        Raises:
            numpy.linalg.LinAlgError: ``M̂`` is not positive definite.
        """

    def whiten_with_spectrum(self, M: np.ndarray, dM: np.ndarray, dN: np.ndarray) -> tuple[float, float, np.ndarray]:
        """:meth:`whiten`'s ``(r, ψ)`` and the ascending eigenvalues of ``L⁻¹ΔML⁻ᵀ`` (:func:`whitened_mass_error`, the
        one-sided mass bounds' test), which Φ = Cholesky gets from the same factorisation.

        Raises:
            numpy.linalg.LinAlgError: ``M̂`` is not positive definite.
        """
        r, psi = self.whiten(M, dM, dN)
        return r, psi, whitened_mass_error(M, dM)[1]

    def sized(self, nv: int) -> "Phi":
        """This Φ for a robot with ``nv`` joints (parameters broadcast, or a ShapeError)."""
        return self

    def _key(self) -> tuple:
        return (self.name,)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Phi) and self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class Identity(Phi):
    """``Φ = I``: bounds on ``‖M̂⁻¹ΔM‖`` and ``|M̂⁻¹ΔN|`` [rad/s²] directly."""

    name = "identity"
    law = K.LAW_IDENTITY
    needs_mass_matrix = False

    def matrix(self, M: np.ndarray) -> np.ndarray:
        return np.eye(M.shape[0])

    def gram(self, M: np.ndarray) -> np.ndarray:
        return np.eye(M.shape[0])

    def inv_norm(self, M: np.ndarray) -> float:
        return 1.0

    def whiten(self, M, dM, dN):
        return float(np.linalg.norm(np.linalg.solve(M, dM), 2)), float(np.linalg.norm(np.linalg.solve(M, dN)))


class Cholesky(Phi):
    """``Φ = L⁻ᵀ`` with ``M̂ = L Lᵀ`` (spec §6): ``ΦΦᵀ = M̂⁻¹``, ``‖Φ⁻¹‖ = √λ_max(M̂)``.

    The law is invariant under ``Φ → Φ R`` (R orthogonal), so any factor of ``M̂⁻¹``
    gives the same torque; the step needs ``M̂⁻¹x`` and ``‖Φ⁻¹‖``, not Φ itself.

    ``‖Φ⁻¹‖`` enters the law only through ``ψ_M = r0‖Φ⁻¹‖/(1 − r0)`` (3.8), and Theorem 2.1
    holds for any ``ψ_M`` at least that large: an upper bound on ``‖Φ⁻¹‖`` makes ψ (and the
    robust term) larger, never the guarantee false. The default is such a bound, because the
    exact value costs an O(n³) eigenvalue problem per step (at 32–64 joints several times
    CRBA itself), while the bound costs a few O(n²) products and is tight on arms:

    Args:
        norm: How the step evaluates ``‖Φ⁻¹‖``:

            * ``"bound"`` (default): ``√`` of the Collatz–Wielandt bound
              ``max_i (|M̂|w)_i / w_i ≥ ρ(|M̂|) ≥ λ_max(M̂)``, ``w`` from
              :data:`~pinrobust._linalg.CW_ITERS` power iterations on ``|M̂|`` started at
              ``1`` (per diagonal block). Certified (rounding included), a function of
              ``M̂(q)`` alone (no warm start, no history). Over 500 random states it measured
              1.002–1.013 × the exact ``‖Φ⁻¹‖`` (median; worst 1.07) on the UR5, Panda,
              talos_arm, kinova and Baxter, and 1.03 / 1.06 / 1.08 × (worst 1.17) on 12-, 32-
              and 64-joint chains (docs/speed.md): it converges to ``√ρ(|M̂|)``, which the sign
              pattern of a long chain's ``M̂`` puts above ``√λ_max``.
            * ``"exact"``: ``√λ_max(M̂)`` to rounding (Householder tridiagonalisation, O(n³));
              the value the report's formulas and ``tests/oracle.py`` use.
            * ``"gershgorin"``: ``√(max_i Σ_j |M̂_ij|)``, the bound's first iterate (looser).

    Every norm measures the bounds in the same coordinates, so all ``Cholesky`` objects are
    equal (``==``, and :meth:`~pinrobust.Uncertainty.check_applies`): ``r0`` and ``ψ̄_N``
    derived for one apply to the others.
    """

    name = "cholesky"
    law = K.LAW_CHOLESKY
    needs_mass_matrix = True
    NORMS: ClassVar[tuple] = ("bound", "exact", "gershgorin")

    def __init__(self, norm: str = "bound"):
        if norm not in self.NORMS:
            raise InvalidParameterError(f"phi_norm must be one of {self.NORMS}, got {norm!r}")
        self.norm = norm

    def matrix(self, M: np.ndarray) -> np.ndarray:
        return np.linalg.inv(np.linalg.cholesky(M)).T

    def gram(self, M: np.ndarray) -> np.ndarray:
        return np.linalg.inv(M)

    def inv_norm(self, M: np.ndarray) -> float:
        if self.norm == "exact":
            return math.sqrt(float(np.linalg.eigvalsh(M)[-1]))
        if self.norm == "bound":  # the compiled step's own bound (one block: the same value to rounding)
            n = M.shape[0]
            return math.sqrt(lambda_max_bound(np.ascontiguousarray(M, dtype=float), 0, n, np.empty(n), np.empty(n)))
        return math.sqrt(float(np.max(np.sum(np.abs(M), axis=1))))

    def whiten(self, M, dM, dN):
        return self.whiten_with_spectrum(M, dM, dN)[:2]

    def whiten_with_spectrum(self, M, dM, dN):
        L, lam = whitened_mass_error(M, dM)  # r = ‖L⁻¹ΔML⁻ᵀ‖ = max |λ|: one factorisation for all three
        return float(max(-lam[0], lam[-1])), float(np.linalg.norm(np.linalg.solve(L, dN))), lam

    # (equal to every Cholesky: the norm changes how ψ is evaluated, not the coordinates of the bounds)

    def __repr__(self) -> str:
        return "Cholesky()" if self.norm == "bound" else f"Cholesky(norm={self.norm!r})"


class Actuator(Phi):
    """``Φ = M̂⁻¹Q`` (Remark 3.4): ``K2 = −γ⁻¹ψ Q η(W)``, so ``|K2_i| ≤ γ⁻¹ψ Q_i``.

    Args:
        q_weights: Diagonal of ``Q`` [N·m], a scalar or one per joint, in
            ``[1e-9, 1e12]``. Choose ``Q_i = τ_i / (γ⁻¹ ψ_max)`` with ``τ_i`` the torque
            joint ``i`` can spare beyond ``K1``: then ``|K2_i| ≤ τ_i``.
    """

    name = "actuator"
    law = K.LAW_ACTUATOR
    needs_mass_matrix = True

    def __init__(self, q_weights):
        if q_weights is None:
            raise InvalidParameterError(
                "phi='actuator' (Φ = M̂⁻¹Q, Remark 3.4) needs q_weights: the diagonal of Q [N·m], one per joint"
            )
        arr = float_array("q_weights", q_weights)
        size = 1 if arr.ndim == 0 else arr.shape[0]
        weights = positive_parameter("q_weights", q_weights, size, "diagonal of Q, [N·m]")
        if np.any(weights < Q_RANGE[0]) or np.any(weights > Q_RANGE[1]):
            raise InvalidParameterError(
                f"q_weights must be in [1e-9, 1e12] [N·m] (the law divides by Q²), "
                f"got {weights.tolist()}"
            )
        self._scalar = arr.ndim == 0
        self.q_weights = weights

    def sized(self, nv: int) -> "Actuator":
        """This Φ with ``Q`` broadcast to ``nv`` joints (a scalar weight applies to every joint)."""
        if self._scalar:
            return self if nv == 1 else Actuator(np.full(nv, float(self.q_weights[0])))
        if self.q_weights.shape != (nv,):
            raise ShapeError("q_weights", f"() or ({nv},)", self.q_weights.shape)
        return self

    # matrix, inv_norm and whiten take a sized Φ (:meth:`sized`): one weight per joint of M̂
    def matrix(self, M: np.ndarray) -> np.ndarray:
        return np.linalg.solve(M, np.diag(self.q_weights))

    def inv_norm(self, M: np.ndarray) -> float:
        return float(np.linalg.norm(M / self.q_weights[:, None], 2))  # ‖Q⁻¹M̂‖

    def whiten(self, M, dM, dN):
        Q = self.q_weights  # Φ⁻¹M̂⁻¹ΔMΦ = Q⁻¹ΔM M̂⁻¹Q, Φ⁻¹M̂⁻¹ΔN = Q⁻¹ΔN
        r = float(np.linalg.norm((dM @ np.linalg.solve(M, np.diag(Q))) / Q[:, None], 2))
        return r, float(np.linalg.norm(dN / Q))

    def _key(self) -> tuple:
        return (self.name, self._scalar, tuple(float(x) for x in self.q_weights))

    def __repr__(self) -> str:
        return f"Actuator(q_weights={self.q_weights.tolist()})"


def whitened_mass_error(M: np.ndarray, dM: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(L, λ)``: the Cholesky factor of ``M = LLᵀ`` and the ascending eigenvalues of ``L⁻¹ΔML⁻ᵀ`` (ΔM symmetric),
    i.e. the spectrum of ``M⁻¹ΔM``, which no choice of Φ changes: ``r`` of Φ = Cholesky is ``max |λ|``, and the
    one-sided bounds ``−a M̂ ⪯ ΔM ⪯ b M̂`` are ``λ_min ≥ −a``, ``λ_max ≤ b``.

    Raises:
        numpy.linalg.LinAlgError: ``M`` is not positive definite.
    """
    L = np.linalg.cholesky(M)
    S = np.linalg.solve(L, np.linalg.solve(L, dM).T)  # L⁻¹ ΔM L⁻ᵀ
    return L, np.linalg.eigvalsh(0.5 * (S + S.T))


def as_phi(phi: Union[str, Phi], q_weights=None, norm: Optional[str] = None) -> Phi:
    """The :class:`Phi` a user means: a Phi object as is, or a name from :data:`PHI_NAMES`.

    Args:
        phi: A :class:`Phi`, or ``"identity"``, ``"cholesky"``, ``"actuator"``.
        q_weights: Diagonal of ``Q`` [N·m] with ``"actuator"`` (refused with any other Φ).
        norm: ``‖Φ⁻¹‖`` evaluation with ``"cholesky"`` (see :class:`Cholesky`).

    Raises:
        InvalidParameterError: an unknown name, ``"actuator"`` without ``q_weights``, or
            ``q_weights`` or ``norm`` with another Φ.
    """
    if norm is not None and not (isinstance(phi, str) and phi == "cholesky"):
        raise InvalidParameterError(
            f"phi_norm is only used with phi='cholesky' (or pass pinrobust.phi.Cholesky(norm=...)), got phi={phi!r}"
        )
    if isinstance(phi, Phi):
        if q_weights is not None:
            raise InvalidParameterError(f"q_weights is only used with phi='actuator' (given with a {phi!r} object)")
        return phi
    if phi not in PHI_NAMES:
        raise InvalidParameterError(f"phi must be a pinrobust.phi.Phi or one of {PHI_NAMES}, got {phi!r}")
    if phi != "actuator" and q_weights is not None:
        raise InvalidParameterError("q_weights is only used with phi='actuator'")
    if phi == "identity":
        return Identity()
    if phi == "cholesky":
        return Cholesky() if norm is None else Cholesky(norm)
    return Actuator(q_weights)
