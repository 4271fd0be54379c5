"""Proven state-dependent bounds ψ̄_N(q, q̇) on ``|Φ⁻¹M̂⁻¹ΔN|`` for Φ = Cholesky (spec §6).

* :class:`ScalingPsiBound`: the exact maximum of ``|L⁻¹ΔN|`` over a box of inertia
  factors (from Pinocchio's joint-torque regressor; RNEA is linear in the
  inertial parameters).
* :class:`SetPsiBound`: that, plus joint friction and a bounded external torque
  (triangle inequality).

Both are picklable callables ``psi(q, v, t) -> float`` (campaigns send them to workers).
"""

from __future__ import annotations

import itertools
import math
from typing import Optional

import numba as nb
import numpy as np
import pinocchio as pin

from .._linalg import cholesky_block, lambda_max
from ..exceptions import MassMatrixError
from ..robot import Robot
from ..robot.payload import inertia_components

__all__ = ["ScalingPsiBound", "SetPsiBound"]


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
    if not cholesky_block(M, L, 0, n):  # M̂ = L Lᵀ (one dense block)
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


class SetPsiBound:
    """``ψ̄_N(q, q̇) = ψ_inertial(q, q̇) + ‖L⁻¹‖ (|F_v,max ⊙ |q̇| + F_c,max| + d)`` (Φ = Cholesky).

    A picklable callable (campaigns send it to worker processes).
    """

    def __init__(self, robot: Robot, mass, payload, viscous_max: float, coulomb_max: float, disturbance: float,
                 inertia=None):
        self.inertial = ScalingPsiBound(robot, mass, payload, inertia_scale=inertia)
        self.model = robot.model
        self.fv, self.fc, self.d = float(viscous_max), float(coulomb_max), float(disturbance)
        n = robot.nv
        self._scratch = np.zeros((2 * n + 4, n))

    def __getstate__(self):
        return {k: v for k, v in self.__dict__.items() if k != "_data"}

    def __call__(self, q, v, t: float = 0.0) -> float:
        if not hasattr(self, "_data"):
            self._data = self.model.createData()
        M = pin.crba(self.model, self._data, q)  # one CRBA for both terms
        inertial = self.inertial.at_mass_matrix(q, v, M)  # raises MassMatrixError when M̂ is not PD
        return inertial + _friction_term(M, v, self.fv, self.fc, self.d, self._scratch)


@nb.njit(cache=True)
def _friction_term(M, v, fv, fc, d, scratch):
    """``‖L⁻¹‖ (|F_v ⊙ |q̇| + F_c| + d)`` with ``‖L⁻¹‖ = 1/√λ_min(M̂)`` (``M̂ = L Lᵀ``), compiled.

    ``λ_min(M̂) = −λ_max(−M̂)`` by the kernel's tridiagonal Newton iteration (to rounding).
    """
    n = M.shape[0]
    A = scratch[:n]
    for i in range(n):
        for j in range(n):
            A[i, j] = -M[i, j]
    lam_min = -lambda_max(A, scratch[n : 2 * n], scratch[2 * n], scratch[2 * n + 1], scratch[2 * n + 2],
                          scratch[2 * n + 3], n, 0.0)
    s = 0.0
    for i in range(n):
        f = fv * abs(v[i]) + fc
        s += f * f
    if not (lam_min > 0.0):
        return math.inf  # (not reached: the inertial term has refused a non-PD M̂ first)
    return (math.sqrt(s) + d) / math.sqrt(lam_min)
