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
from typing import Callable, Optional, Union

import numba as nb
import numpy as np
import pinocchio as pin

from .exceptions import InvalidParameterError, MassMatrixError, positive_parameter
from .robot import Robot

__all__ = ["Uncertainty", "PsiBound", "ScalingPsiBound", "PHIS", "actuator_weights"]

#: The choices of Φ (spec §6, Remark 3.4).
PHIS = ("identity", "cholesky", "actuator")


def actuator_weights(q_weights, size: int) -> np.ndarray:
    """Validate the diagonal of ``Q`` [N·m] of ``Φ = M̂⁻¹Q`` (Remark 3.4): given, finite, > 0."""
    if q_weights is None:
        raise InvalidParameterError(
            "phi='actuator' (Φ = M̂⁻¹Q, Remark 3.4) needs q_weights: the diagonal of Q [N·m], one per joint"
        )
    weights = positive_parameter("q_weights", q_weights, size, "diagonal of Q, [N·m]")
    if np.any(weights < 1e-9) or np.any(weights > 1e12):
        raise InvalidParameterError(
            f"q_weights must be in [1e-9, 1e12] [N·m] (the law divides by Q²), got {weights.tolist()}"
        )
    return weights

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
        phi: The ``Φ`` the bounds were derived for (``"identity"``, ``"cholesky"``,
            ``"actuator"``), or None for a declaration the user makes for whatever
            Φ the controller uses. Both bounds are norms *in Φ's coordinates*, so a
            controller with another Φ refuses them (:class:`~pinrobust.RobustTracking`).
        q_weights: For ``phi="actuator"``, the diagonal of ``Q`` the bounds were
            derived for (they depend on it), else None.
        robot_name, joints: The nominal robot the bounds were derived for (its name and
            joint names), or None; a controller on another robot refuses them.

    Raises:
        InvalidParameterError: ``r0`` outside ``[0, 0.5)`` or ``psi_n`` negative,
            non-finite or of the wrong type; an unknown ``phi``.
    """

    r0: float
    psi_n: Union[float, PsiBound] = 0.0
    proven: bool = False
    description: str = ""
    phi: Optional[str] = None
    q_weights: Optional[tuple] = None
    robot_name: Optional[str] = None
    joints: Optional[tuple] = None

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
        if self.phi not in PHIS + (None,):
            raise InvalidParameterError(f"phi must be one of {PHIS} or None (any Φ), got {self.phi!r}")
        if self.q_weights is not None:
            object.__setattr__(self, "q_weights", tuple(float(x) for x in np.ravel(self.q_weights)))

    @classmethod
    def derived(cls, robot: Robot, r0: float, psi_n, phi: str, proven: bool, description: str,
                q_weights=None) -> "Uncertainty":
        """Bounds computed by the library for ``robot`` and ``phi`` (they remember both)."""
        return cls(r0, psi_n, proven=proven, description=description, phi=phi, q_weights=q_weights,
                   robot_name=robot.name, joints=tuple(robot.joint_names))

    def check_applies(self, robot: Robot, phi: str, q_weights: Optional[np.ndarray] = None) -> None:
        """Raise unless these bounds apply to a controller on ``robot`` with this ``Φ`` (and ``Q``)."""
        if self.joints is not None and tuple(robot.joint_names) != self.joints:
            raise InvalidParameterError(
                f"these bounds were derived for robot {self.robot_name!r} ({len(self.joints)} joints: "
                f"{', '.join(self.joints)}) but the controller's robot is {robot.name!r} ({robot.nv} joints: "
                f"{', '.join(robot.joint_names)}); derive them for the controller's nominal robot"
            )
        if self.phi is not None and self.phi != phi:
            raise InvalidParameterError(
                f"these bounds were derived for Φ = {self.phi} (r0 and ψ̄_N are norms in Φ's coordinates) "
                f"but the controller uses phi={phi!r}; use phi={self.phi!r} or derive bounds for "
                f"phi={phi!r} (e.g. UncertaintySet.bounds(phi={phi!r}))"
            )
        if self.phi == "actuator" and self.q_weights is not None and q_weights is not None:
            if len(q_weights) != len(self.q_weights) or not np.allclose(q_weights, self.q_weights, rtol=1e-12):
                raise InvalidParameterError(
                    f"these bounds were derived for Φ = M̂⁻¹Q with Q = diag{list(self.q_weights)} but the "
                    f"controller's q_weights are {np.asarray(q_weights, dtype=float).tolist()}; derive them for its Q"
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
        return callable(self.psi_n)

    def psi_n_bar(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> float:
        """Declared ``ψ̄_N(q, q̇, t)`` (before the ``1/(1 − r0)`` of (3.8))."""
        if callable(self.psi_n):
            raw = self.psi_n(q, v, t)
            if raw.__class__ is float:  # the library's own bounds: skip the type checks (per-step path)
                if not (raw >= 0.0 and math.isfinite(raw)):
                    raise InvalidParameterError(f"psi_n(q, v, t) returned {raw!r}; a bound must be finite and ≥ 0")
                return raw
            if isinstance(raw, np.ndarray) and raw.shape == ():
                raw = raw[()]
            if isinstance(raw, (bool, np.bool_)) or not isinstance(raw, (int, float, np.floating, np.integer)):
                raise InvalidParameterError(
                    f"psi_n(q, v, t) returned {type(raw).__name__} {raw!r}; expected one float, a bound ≥ 0"
                )
            value = float(raw)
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
        cls,
        robot: Robot,
        scale: tuple[float, float],
        phi: str = "cholesky",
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
        ``a = 1 − lo``, ``b = hi − 1`` over all ranges. ``ψ̄_N(q, q̇)`` is the exact
        maximum of ``|L⁻¹ ΔN|`` over the box of factors (a convex function of
        them, maximised at a vertex), computed from Pinocchio's joint-torque
        regressor.

        Raises:
            InvalidParameterError: a range without 1 inside, ``r0 ≥ 0.5``, or a
                ``phi`` other than Cholesky (no proven r0 is available there).
        """
        ranges = [("scale", scale)]
        if payload_scale is not None:
            ranges.append(("payload_scale", payload_scale))
        for label, rng_ in ranges:
            lo_, hi_ = (float(x) for x in rng_)
            if not (0.0 < lo_ <= 1.0 <= hi_):
                raise InvalidParameterError(
                    f"{label} = {rng_!r}: expected (lo, hi) with 0 < lo ≤ 1 ≤ hi, so that the "
                    f"nominal model lies inside the set"
                )
        if phi != "cholesky":
            raise InvalidParameterError(
                f"from_scaling proves r0 for phi='cholesky' only (got phi={phi!r}); with "
                f"Φ = I, ‖M̂⁻¹ΔM‖ depends on the conditioning of M̂ and is not bounded by the "
                f"scale range"
            )
        lo, hi = (float(x) for x in scale)
        plo, phi_ = (float(x) for x in (payload_scale or (1.0, 1.0)))
        r_body, r_pay = max(1.0 - lo, hi - 1.0), max(1.0 - plo, phi_ - 1.0)
        r0 = max(r_body, r_pay)
        if r0 >= 0.5:
            part = "the link inertia range" if r_body >= r_pay else "the payload range"
            raise InvalidParameterError(
                f"r0 = {r0:.3g} is outside [0, 0.5): {part} makes ‖L⁻¹ΔM L⁻ᵀ‖ reach {r0:.3g} "
                f"(links ±{r_body:.0%}, payload ±{r_pay:.0%}); Theorem 2.1 needs r0 < 0.5 — put the "
                f"nominal model nearer the middle of the set or narrow it"
            )
        text = f"body inertias scaled in [{lo}, {hi}]"
        if robot.payloads:
            text += f", payloads in [{plo}, {phi_}]"
        return cls.derived(robot, r0, ScalingPsiBound(robot, (lo, hi), (plo, phi_)), "cholesky", proven=True,
                           description=text + ", Φ = Cholesky")


class ScalingPsiBound:
    """``ψ̄_N(q, q̇) = max_{s ∈ box} |L⁻¹ Σ_k (s_k − 1) N_k(q, q̇)|`` (Φ = Cholesky).

    ``N_k`` is the bias torque (Coriolis, centrifugal and gravity) that part
    ``k`` alone contributes: a body, or a payload; with ``inertia_scale`` each
    body is split into its point mass at the centre of mass (factor range
    ``scale``) and its rotational inertia about the centre of mass (factor range
    ``inertia_scale``), both linear in the inertial parameters. RNEA is linear in
    those parameters, so ``ΔN = Σ_k (s_k − 1) N_k`` exactly. The maximum of a
    convex function over a box is reached at a vertex: for up to 10 parts every
    vertex is tried (exact maximum); beyond that ``|Σ_k m_k w_k| + Σ_k r_k |w_k|``
    (``w_k = L⁻¹N_k``, ``m_k``, ``r_k`` the centre and half-width of ``s_k − 1``),
    a valid, looser bound.
    """

    def __init__(self, robot: Robot, scale: tuple[float, float], payload_scale: tuple[float, float] = (1.0, 1.0),
                 inertia_scale: Optional[tuple[float, float]] = None):
        from .plant import inertia_components

        self._model = robot.model
        self._data = robot.create_data()
        nb = robot.model.njoints - 1
        parts, ranges = [], []
        for i, (j, pi, _) in enumerate(inertia_components(robot)):
            if i < nb and inertia_scale is not None and tuple(inertia_scale) != tuple(scale):
                rot = np.zeros(10)
                rot[4:] = pin.Inertia(0.0, np.zeros(3), pin.Inertia.FromDynamicParameters(pi).inertia).toDynamicParameters()[4:]
                parts += [(j, pi - rot), (j, rot)]  # point mass at the centre of mass, rotation about it
                ranges += [scale, inertia_scale]
            else:
                parts.append((j, pi))
                ranges.append(scale if i < nb else payload_scale)
        lows = np.array([r[0] for r in ranges], dtype=float) - 1.0
        highs = np.array([r[1] for r in ranges], dtype=float) - 1.0
        K = len(parts)
        self._cols = np.ascontiguousarray([j - 1 for j, _ in parts], dtype=np.int64)  # regressor block of each part
        self._params = np.ascontiguousarray(np.array([pi for _, pi in parts]))  # (K, 10)
        self._mid = np.ascontiguousarray(0.5 * (lows + highs))
        self._half = np.ascontiguousarray(0.5 * (highs - lows))
        self._vertices = None
        if K <= 10:
            self._vertices = np.ascontiguousarray(np.array(list(itertools.product(*zip(lows, highs)))))
        self._empty = np.zeros((1, K))
        self._scratch = np.zeros((2 * robot.nv, max(robot.nv, K)))
        self._zero = np.zeros(robot.nv)

    def per_part_bias(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Matrix whose column ``k`` is ``N_k(q, q̇)`` [N·m], shape ``(nv, K)``."""
        Y = pin.computeJointTorqueRegressor(self._model, self._data, q, v, self._zero)
        Yb = Y.reshape(Y.shape[0], -1, 10)[:, self._cols, :]  # (nv, K, 10)
        return np.einsum("nkp,kp->nk", Yb, self._params)

    def __call__(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> float:
        return self.at_mass_matrix(q, v, pin.crba(self._model, self._data, q))

    def at_mass_matrix(self, q: np.ndarray, v: np.ndarray, M: np.ndarray) -> float:
        """The bound at ``(q, q̇)`` given ``M̂(q)`` (for callers that already computed it)."""
        Y = pin.computeJointTorqueRegressor(self._model, self._data, q, v, self._zero)
        if self._vertices is None:
            out = _box_max(Y, M, self._params, self._cols, self._empty, self._mid, self._half, self._scratch, False)
        else:
            out = _box_max(Y, M, self._params, self._cols, self._vertices, self._mid, self._half, self._scratch, True)
        if out < 0.0:  # M̂ = L Lᵀ failed
            raise MassMatrixError(q, float(np.linalg.eigvalsh(M)[0]), "the ψ̄_N bound")
        return out


@nb.njit(cache=True, error_model="numpy")
def _box_max(Y, M, params, cols, vertices, mid, half, scratch, exact):
    """``max_s |L⁻¹ Σ_k s_k N_k|`` over the vertices (exact) or ``|Σ m_k w_k| + Σ r_k |w_k|`` (bound).

    ``N_k = Y[:, 10 c_k : 10 c_k + 10] π_k`` (RNEA is linear in the parameters);
    ``M̂ = L Lᵀ``. One compiled pass: a per-step cost of a few µs.
    """
    n = M.shape[0]
    K = params.shape[0]
    L = scratch[:n, :n]
    W = scratch[n : 2 * n, :K]  # columns L⁻¹ N_k
    for j in range(n):  # Cholesky
        s = M[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        L[j, j] = math.sqrt(s)  # NaN or 0 when M̂ is not positive definite (numpy error model: no raise)
        for i in range(j + 1, n):
            s = M[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    for j in range(n):  # checked after the factorisation: a branch inside it costs ~0.5 µs (UR5)
        if not (L[j, j] > 0.0):
            return -1.0  # M̂ not positive definite: the caller raises MassMatrixError
    for c in range(K):
        base = 10 * cols[c]
        for i in range(n):  # N_k(i), then forward substitution
            s = 0.0
            for p in range(10):
                s += Y[i, base + p] * params[c, p]
            for k in range(i):
                s -= L[i, k] * W[k, c]
            W[i, c] = s / L[i, i]
    if not exact:
        centre = 0.0
        for i in range(n):
            s = 0.0
            for c in range(K):
                s += W[i, c] * mid[c]
            centre += s * s
        total = math.sqrt(centre)
        for c in range(K):
            s = 0.0
            for i in range(n):
                s += W[i, c] * W[i, c]
            total += half[c] * math.sqrt(s)
        return total
    best = 0.0
    for r in range(vertices.shape[0]):
        s2 = 0.0
        for i in range(n):
            s = 0.0
            for c in range(K):
                s += W[i, c] * vertices[r, c]
            s2 += s * s
        if s2 > best:
            best = s2
    return math.sqrt(best)
