"""Proven state-dependent bounds ψ̄_N(q, q̇) on ``|Φ⁻¹M̂⁻¹ΔN|`` for Φ = Cholesky (spec §6).

* :class:`ScalingPsiBound`: the maximum of ``|L⁻¹ΔN|`` over a box of inertia factors, exact
  or a proven upper bound (below), in one compiled sweep.
* :class:`SetPsiBound`: that, plus joint friction and a bounded external torque
  (triangle inequality).

Both are picklable callables ``psi(q, v, t) -> float`` (campaigns send them to workers).

The argument
------------
Part ``k`` (a body, a body's point mass or rotational inertia, a payload) has inertial
parameters ``s_k π̂_k`` with ``s_k ∈ [lo_k, hi_k]``. RNEA is linear in the parameters, so at
zero acceleration ``ΔN = Σ_k δ_k N_k`` with ``δ_k = s_k − 1`` and ``N_k(q, q̇) = J_kᵀ f_k``: body
``k``'s Jacobian (world frame) times the spatial force ``f_k = I_k a_k + v_k ×* I_k v_k`` that
part ``k`` alone needs, at the body's velocity ``v_k`` and bias acceleration ``a_k`` (gravity
included). With ``M̂ = L Lᵀ`` and ``w_k = L⁻¹N_k``,

.. math::

    \\bar\\psi_N = \\max_{\\delta \\in \\text{box}} |W\\delta|, \\qquad W = [w_1 \\dots w_K],

the maximum of a convex function over a box, reached at a vertex.

* **Subtrees are orthogonal.** Joints in different subtrees of the fixed base do not couple:
  ``M̂`` and ``L`` are block diagonal and ``N_k`` lives on the joints supporting body ``k``, so
  the ``w_k`` of different subtrees are orthogonal and ``|Wδ|² = Σ_b |W_b δ_b|²`` with
  independent boxes: ``ψ̄_N² = Σ_b max|W_b δ_b|²``, exactly.
* **Within a subtree**, up to ``exact_parts`` parts are enumerated over all vertices (exact, by
  a Gray code on the Gram matrix ``W_bᵀW_b``: one flip and ``g`` flops per vertex; half the
  vertices when the box is symmetric about 0, since ``|W(−δ)| = |Wδ|``). A larger subtree is cut
  into consecutive chunks of at most ``exact_parts`` parts and ``max|W_b δ_b| ≤ Σ_c max|W_c δ_c|``
  (triangle inequality), or ``|W_b m_b| + Σ_k r_k |w_k|`` (``m``, ``r`` the centre and half-width
  of each ``δ_k`` range) where that is smaller: a proven upper bound, looser than the maximum
  (on a 32-joint chain, a median 1.64× and at most 1.8× the best vertex a local search finds,
  against 2.2× and 2.5× for the second form alone).
* **Any factor will do.** ``|F⁻¹x|² = xᵀM̂⁻¹x = |L⁻¹x|²`` for every ``F`` with ``FFᵀ = M̂``; the code uses
  ``F = Lᵀ`` with ``M̂ = LᵀL`` factored from the leaves (Featherstone's LTL), which keeps
  ``F⁻¹N_k`` on the joints from body ``k`` to the base, where ``N_k`` lives.

Rounding: ``M̂`` and ``N_k`` agree with Pinocchio's CRBA and regressor to ~1e-15 relative, the
maximum with a direct vertex enumeration to ~1e-15 (tests: 1e-12).

``M̂`` and every ``N_k`` come from one forward sweep over the joints (world-frame spatial
vectors: CRBA on composite inertias, and the per-part forces above), in the same compiled call
as the factorisation and the enumeration: about 1.5× ``crba + nonLinearEffects`` at 6 to 32
joints, against 3.6× to 6.7× for the regressor it replaces. Joints the sweep does not model (other than
revolute, prismatic and continuous 1-DoF joints) fall back to Pinocchio's CRBA and joint-torque
regressor (``N_k = Y_k(q, q̇, 0) π̂_k``), with the same maximisation.
"""

from __future__ import annotations

import math
from typing import Callable, Optional

import numba as nb
import numpy as np
import pinocchio as pin

from .._linalg import lambda_max
from ..exceptions import InvalidParameterError, MassMatrixError, ShapeError
from ..robot import Robot
from ..robot.payload import inertia_components

__all__ = ["ScalingPsiBound", "SetPsiBound"]

#: Joint kinds the compiled sweep models (code, axis in the joint frame).
_REVOLUTE, _PRISMATIC, _CONTINUOUS = 0, 1, 2
#: where the sweep stores entry (r, c) of a symmetric 3×3 matrix: Pinocchio's (xx, xy, yy, xz, yz, zz), after m and h
_SYM = np.array([[4, 5, 7], [5, 6, 8], [7, 8, 9]], dtype=np.int64)
_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def _joint_kind(joint) -> Optional[tuple[int, tuple]]:
    """``(kind, axis)`` of a joint the sweep models, else None."""
    name = joint.shortname()
    for prefix, kind in (("JointModelRUB", _CONTINUOUS), ("JointModelR", _REVOLUTE), ("JointModelP", _PRISMATIC)):
        if name[len(prefix):] in _AXES and name.startswith(prefix):
            return kind, _AXES[name[len(prefix):]]
    unaligned = {"JointModelRevoluteUnaligned": _REVOLUTE, "JointModelPrismaticUnaligned": _PRISMATIC,
                 "JointModelRevoluteUnboundedUnaligned": _CONTINUOUS}
    if name in unaligned:
        return unaligned[name], tuple(float(a) for a in joint.extract().axis)
    return None


class ScalingPsiBound:
    """``ψ̄_N(q, q̇) = max_{s ∈ box} |L⁻¹ Σ_k (s_k − 1) N_k(q, q̇)|`` (Φ = Cholesky), or a proven bound on it.

    ``N_k`` is the bias torque (Coriolis, centrifugal and gravity) that part
    ``k`` alone contributes: a body, or a payload; with ``inertia_scale`` each
    body is split into its point mass at the centre of mass (factor range
    ``scale``) and its rotational inertia about the centre of mass (factor range
    ``inertia_scale``), both linear in the inertial parameters. The module
    docstring gives the argument.

    Args:
        robot: The nominal robot.
        scale: Factor range of the bodies (of their point masses with ``inertia_scale``).
        payload_scale: Factor range of the payloads.
        inertia_scale: Factor range of the bodies' rotational inertias, or None (scaled with ``scale``).
        exact_parts: Parts of one subtree of the base that are maximised over all their
            vertices together (exact). Default 10: ``2^10`` vertices cost a few µs, and the cost
            doubles with each part. A subtree with more parts gets the chunked upper bound
            (:attr:`exact` is then False). 1 gives the cheapest, loosest bound.
    """

    def __init__(self, robot: Robot, scale: tuple[float, float], payload_scale: tuple[float, float] = (1.0, 1.0),
                 inertia_scale: Optional[tuple[float, float]] = None, exact_parts: int = 10):
        if isinstance(exact_parts, bool) or not isinstance(exact_parts, (int, np.integer)) or not 1 <= exact_parts <= 20:
            raise InvalidParameterError(
                f"exact_parts must be an integer in [1, 20] (parts enumerated together, 2^exact_parts vertices), "
                f"got {exact_parts!r}"
            )
        model = robot.model
        self._model = model
        self._data = robot.create_data()
        n, n_bodies = robot.nv, model.njoints - 1
        parts, ranges = [], []
        for i, (j, pi, _) in enumerate(inertia_components(robot)):
            if i < n_bodies and inertia_scale is not None and tuple(inertia_scale) != tuple(scale):
                rot = np.zeros(10)
                rot[4:] = pin.Inertia(0.0, np.zeros(3), pin.Inertia.FromDynamicParameters(pi).inertia).toDynamicParameters()[4:]
                parts += [(j, pi - rot), (j, rot)]  # point mass at the centre of mass, rotation about it
                ranges += [scale, inertia_scale]
            else:
                parts.append((j, pi))
                ranges.append(scale if i < n_bodies else payload_scale)
        # subtrees of the base: contiguous ranges of joints (Pinocchio orders joints depth first)
        root = [0] * model.njoints
        for j in range(1, model.njoints):
            root[j] = j if model.parents[j] == 0 else root[model.parents[j]]
        roots = sorted(set(root[1:]))
        ends = [max(model.idx_vs[j] + model.nvs[j] for j in range(1, model.njoints) if root[j] == r) for r in roots]
        starts = [model.idx_vs[r] for r in roots]
        order = sorted(range(len(parts)), key=lambda k: (roots.index(root[parts[k][0]]), parts[k][0], k))
        parts, ranges = [parts[k] for k in order], [ranges[k] for k in order]
        K = len(parts)
        self.parts = tuple((int(j), model.names[j]) for j, _ in parts)  #: ``(joint id, joint name)`` per part, in N's column order
        self._cols = np.ascontiguousarray([j - 1 for j, _ in parts], dtype=np.int64)  # regressor block of each part
        self._params = np.ascontiguousarray(np.array([pi for _, pi in parts]))  # (K, 10)
        lows = np.array([r[0] for r in ranges], dtype=float) - 1.0
        highs = np.array([r[1] for r in ranges], dtype=float) - 1.0
        self._box = np.ascontiguousarray(np.stack([lows, highs]))  # (2, K): the range of δ_k = s_k − 1
        # chunks: consecutive parts of one subtree, at most exact_parts each (balanced)
        chunks = []
        self.exact = True  #: True when ψ̄_N is the exact maximum (every subtree within ``exact_parts``)
        for b in range(len(roots)):
            ks = [k for k in range(K) if roots.index(root[parts[k][0]]) == b]
            if not ks:
                continue
            pieces = -(-len(ks) // exact_parts)
            self.exact &= pieces == 1
            size = -(-len(ks) // pieces)
            for c in range(0, len(ks), size):
                chunk = ks[c : c + size]
                chunks.append((b, chunk[0], chunk[-1] + 1))
        self._chunks = np.ascontiguousarray(chunks, dtype=np.int64)  # (C, 3): subtree, first part, end
        self._blocks = np.ascontiguousarray(np.stack([starts, ends], axis=1), dtype=np.int64)  # (B, 2) joint ranges
        self.exact_parts = int(exact_parts)
        # the compiled sweep's description of the joints, when it models all of them
        kinds = [_joint_kind(model.joints[j]) for j in range(1, model.njoints)]
        if n != n_bodies or any(model.idx_vs[j] != j - 1 for j in range(1, model.njoints)):
            raise InvalidParameterError(f"ScalingPsiBound needs 1-DoF joints (robot {robot.name!r}: nv = {n}, "
                                        f"{n_bodies} joints)")
        self._compiled = all(k is not None for k in kinds)
        self._jint = np.zeros((n_bodies, 3), dtype=np.int64)  # parent (−1: the base), kind, idx_q
        self._jint[:, 0] = np.asarray(model.parents[1:]) - 1
        self._jflt = np.zeros((n_bodies, 26))  # placement R (9), p (3), axis (3), armature, body parameters (10)
        if self._compiled:
            for j in range(1, model.njoints):
                kind, axis = kinds[j - 1]
                place = model.jointPlacements[j]
                self._jint[j - 1] = (model.parents[j] - 1, kind, model.idx_qs[j])
                self._jflt[j - 1, :9] = place.rotation.reshape(-1)
                self._jflt[j - 1, 9:12] = place.translation
                self._jflt[j - 1, 12:15] = np.asarray(axis) / np.linalg.norm(axis)
                self._jflt[j - 1, 15] = model.armature[j - 1]
                self._jflt[j - 1, 16:26] = model.inertias[j].toDynamicParameters()
        gravity = np.array(model.gravity.linear, dtype=float)
        C, B = len(self._chunks), len(self._blocks)
        part_ranges = [(int(self._chunks[self._chunks[:, 0] == b][0, 1]), int(self._chunks[self._chunks[:, 0] == b][-1, 2]))
                       for b in range(B)]
        blocks4 = np.concatenate([self._blocks, np.array(part_ranges, dtype=np.int64).reshape(B, 2)], axis=1)
        # everything the compiled call reads, in three arrays (a numba call costs ~70 ns per argument)
        self._ints = np.ascontiguousarray(np.concatenate(
            [[n, K, C, B, model.nq], self._jint.ravel(), self._cols, self._chunks.ravel(), blocks4.ravel()]),
            dtype=np.int64)
        self._floats = np.ascontiguousarray(np.concatenate(
            [self._jflt.ravel(), gravity, self._params.ravel(), self._box.ravel()]), dtype=float)
        self._work = np.zeros(n * n + n * K + 40 * n + 48 + n * n + n * K + K * (K + 2) + n)
        self._mass_matrix = self._work[: n * n].reshape(n, n)  # (views the compiled call writes)
        self._N = self._work[n * n : n * n + n * K].reshape(n, K)
        self._zero = np.zeros(n)

    def __getstate__(self):
        return {k: v for k, v in self.__dict__.items() if k not in ("_mass_matrix", "_N")}

    def __setstate__(self, state):
        self.__dict__.update(state)
        n, K = self._model.nv, len(self.parts)
        self._mass_matrix = self._work[: n * n].reshape(n, n)  # views again (a pickle copies them apart)
        self._N = self._work[n * n : n * n + n * K].reshape(n, K)

    @property
    def mass_matrix(self) -> np.ndarray:
        """``M̂(q)`` [kg·m²] of the last :meth:`__call__` (the sweep computes it; read only, overwritten)."""
        return self._mass_matrix

    def per_part_bias(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Matrix whose column ``k`` is ``N_k(q, q̇)`` [N·m], shape ``(nv, K)``, from Pinocchio's regressor.

        (The reference the compiled sweep is tested against; columns in :attr:`parts` order.)
        """
        Y = pin.computeJointTorqueRegressor(self._model, self._data, q, v, self._zero)
        Yb = Y.reshape(Y.shape[0], -1, 10)[:, self._cols, :]  # (nv, K, 10)
        return np.einsum("nkp,kp->nk", Yb, self._params)

    def compiled_bias(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(M̂(q), [N_k(q, q̇)])`` from the compiled sweep (copies; for tests and inspection)."""
        if not self._compiled:
            raise InvalidParameterError("this robot has joints the compiled sweep does not model (see per_part_bias)")
        self._run(q, v, 1)
        return self._mass_matrix.copy(), self._N.copy()

    def __call__(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> float:
        if not self._compiled:
            return self.at_mass_matrix(q, v, pin.crba(self._model, self._data, q))
        try:
            out = _psi_sweep(q, v, self._ints, self._floats, self._work, 2)
        except TypeError:  # not contiguous writable float64 arrays: copy them
            out = self._run(q, v, 2)
        if out < 0.0:
            self._fail(out, q, v, self._mass_matrix)
        return out

    def step_callable(self, model: pin.Model, scale: float, checked: Callable[[np.ndarray, np.ndarray, float], float]):
        """``(q, v, t) → scale · ψ̄_N(q, q̇)`` for a controller's per-step call, or ``None``.

        The compiled sweep called directly (no Python frames in between), for a controller whose
        nominal model is this bound's ``model`` (then :attr:`mass_matrix` after the call is that
        controller's ``M̂(q)`` too, so it need not run CRBA again). Any value that is not a finite
        bound ≥ 0 (a failed factorisation, a wrong input) goes through ``checked``, the validated
        path, which raises the package error. ``None`` when the sweep does not model the robot's
        joints or ``model`` is another model.
        """
        if not self._compiled or model is not self._model:
            return None
        sweep, ints, floats, work = _psi_sweep, self._ints, self._floats, self._work

        def psi(q, v, t):
            out = sweep(q, v, ints, floats, work, 2)
            if 0.0 <= out < math.inf:
                return out * scale
            return checked(q, v, t) * scale

        return psi

    def at_mass_matrix(self, q: np.ndarray, v: np.ndarray, M: np.ndarray) -> float:
        """The bound at ``(q, q̇)`` given ``M̂(q)`` (for callers that already computed it)."""
        self._mass_matrix[:] = M
        if self._compiled:
            out = self._run(q, v, 3)
        else:
            self._N[:] = self.per_part_bias(q, v)
            out = self._run(q, v, 0)
        if out < 0.0:
            self._fail(out, q, v, M)
        return out

    def _run(self, q, v, mode: int) -> float:
        return _psi_sweep(np.array(q, dtype=float).ravel(), np.array(v, dtype=float).ravel(), self._ints,
                          self._floats, self._work, mode)

    def _fail(self, code: float, q, v, M) -> None:
        if code == -2.0:
            for name, x, size in (("q", q, self._model.nq), ("v", v, self._model.nv)):
                if np.size(x) != size:
                    raise ShapeError(name, (size,), np.shape(x))
        raise MassMatrixError(np.asarray(q), float(np.linalg.eigvalsh(M)[0]), "the ψ̄_N bound")  # M̂ = LLᵀ failed


# -- the compiled sweep ---------------------------------------------------------------------------
# Spatial vectors are Pinocchio's (linear; angular), expressed at the world origin in world axes.


@nb.njit(cache=True, inline="always")
def _cross3(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@nb.njit(cache=True, inline="always")
def _to_world(x, pi, out):
    """A part's parameters ``pi`` (Pinocchio's: m, h = m c, I about the joint frame's origin) at the world
    origin, given the joint's placement ``x[:9]`` (R, row major), ``x[9:12]`` (p):
    ``h_w = m p + R h``, ``I_w = R I Rᵀ − m[p]×² − [p]×[h']× − [h']×[p]×`` with ``h' = R h``."""
    m = pi[0]
    hp0 = x[0] * pi[1] + x[1] * pi[2] + x[2] * pi[3]
    hp1 = x[3] * pi[1] + x[4] * pi[2] + x[5] * pi[3]
    hp2 = x[6] * pi[1] + x[7] * pi[2] + x[8] * pi[3]
    p0, p1, p2 = x[9], x[10], x[11]
    out[0] = m
    out[1], out[2], out[3] = m * p0 + hp0, m * p1 + hp1, m * p2 + hp2
    pp = p0 * p0 + p1 * p1 + p2 * p2
    ph = p0 * hp0 + p1 * hp1 + p2 * hp2
    pv = (p0, p1, p2)
    hv = (hp0, hp1, hp2)
    for r in range(3):  # row r of T = R I, then (T Rᵀ)[r, c] for c ≥ r
        t0 = x[3 * r] * pi[4] + x[3 * r + 1] * pi[5] + x[3 * r + 2] * pi[7]
        t1 = x[3 * r] * pi[5] + x[3 * r + 1] * pi[6] + x[3 * r + 2] * pi[8]
        t2 = x[3 * r] * pi[7] + x[3 * r + 1] * pi[8] + x[3 * r + 2] * pi[9]
        for c in range(r, 3):
            s = t0 * x[3 * c] + t1 * x[3 * c + 1] + t2 * x[3 * c + 2]
            s += -m * pv[r] * pv[c] - hv[r] * pv[c] - pv[r] * hv[c]
            if r == c:
                s += m * pp + 2.0 * ph
            out[_SYM[r, c]] = s


@nb.njit(cache=True, inline="always")
def _inertia_times(I, x, out):
    """``out = I x``: the momentum of parameters ``I`` (m, h, then Pinocchio's symmetric 3×3 order, all at
    the world origin) moving with spatial velocity ``x``: ``(m v − h × ω, I ω + h × v)``."""
    m, h0, h1, h2 = I[0], I[1], I[2], I[3]
    c0, c1, c2 = _cross3(h0, h1, h2, x[3], x[4], x[5])
    d0, d1, d2 = _cross3(h0, h1, h2, x[0], x[1], x[2])
    out[0] = m * x[0] - c0
    out[1] = m * x[1] - c1
    out[2] = m * x[2] - c2
    out[3] = I[4] * x[3] + I[5] * x[4] + I[7] * x[5] + d0
    out[4] = I[5] * x[3] + I[6] * x[4] + I[8] * x[5] + d1
    out[5] = I[7] * x[3] + I[8] * x[4] + I[9] * x[5] + d2


@nb.njit(cache=True, error_model="numpy")
def _sweep(q, v, jint, jflt, gravity, cols, params, M, N, scratch, with_m):
    """World-frame forward sweep: ``M̂(q)`` (if ``with_m``) and ``N[:, k] = N_k(q, q̇)`` (see the module)."""
    n = jint.shape[0]
    K = params.shape[0]
    X = scratch[: 40 * n].reshape((n, 40))  # per joint: oR (9), op (3), s (6), ov (6), oa (6), composite (10)
    tmp = scratch[40 * n : 40 * n + 48]
    Ih = tmp[:3]
    II = tmp[3:12].reshape((3, 3))
    mom, f, Iw = tmp[12:18], tmp[18:24], tmp[24:34]
    for k in range(n):
        par, kind, iq = jint[k, 0], jint[k, 1], jint[k, 2]
        P = jflt[k]
        a0, a1, a2 = P[12], P[13], P[14]
        x = X[k]
        # joint motion (R_j, p_j), then the joint's placement in its parent: liM = placement · joint
        if kind == 1:  # prismatic
            c, s = 1.0, 0.0
        elif kind == 2:  # continuous: q = (cos θ, sin θ), used as given (Pinocchio does the same)
            c, s = q[iq], q[iq + 1]
        else:
            c, s = math.cos(q[iq]), math.sin(q[iq])
        C = 1.0 - c
        Rj00, Rj01, Rj02 = c + C * a0 * a0, C * a0 * a1 - s * a2, C * a0 * a2 + s * a1
        Rj10, Rj11, Rj12 = C * a1 * a0 + s * a2, c + C * a1 * a1, C * a1 * a2 - s * a0
        Rj20, Rj21, Rj22 = C * a2 * a0 - s * a1, C * a2 * a1 + s * a0, c + C * a2 * a2
        pj0, pj1, pj2 = (a0 * q[iq], a1 * q[iq], a2 * q[iq]) if kind == 1 else (0.0, 0.0, 0.0)
        for r in range(3):  # liR = R_pl R_j, lip = p_pl + R_pl p_j, then oM = oM_par liM
            pr0, pr1, pr2 = P[3 * r], P[3 * r + 1], P[3 * r + 2]
            II[r, 0] = pr0 * Rj00 + pr1 * Rj10 + pr2 * Rj20
            II[r, 1] = pr0 * Rj01 + pr1 * Rj11 + pr2 * Rj21
            II[r, 2] = pr0 * Rj02 + pr1 * Rj12 + pr2 * Rj22
            Ih[r] = P[9 + r] + pr0 * pj0 + pr1 * pj1 + pr2 * pj2
        if par < 0:
            for r in range(3):
                for cc in range(3):
                    x[3 * r + cc] = II[r, cc]
                x[9 + r] = Ih[r]
        else:
            y = X[par]
            for r in range(3):
                for cc in range(3):
                    x[3 * r + cc] = y[3 * r] * II[0, cc] + y[3 * r + 1] * II[1, cc] + y[3 * r + 2] * II[2, cc]
                x[9 + r] = y[9 + r] + y[3 * r] * Ih[0] + y[3 * r + 1] * Ih[1] + y[3 * r + 2] * Ih[2]
        w0 = x[0] * a0 + x[1] * a1 + x[2] * a2  # oR a
        w1 = x[3] * a0 + x[4] * a1 + x[5] * a2
        w2 = x[6] * a0 + x[7] * a1 + x[8] * a2
        if kind == 1:  # s = (oR a, 0)
            x[12], x[13], x[14], x[15], x[16], x[17] = w0, w1, w2, 0.0, 0.0, 0.0
        else:  # s = (op × ω, ω), ω = oR a
            l0, l1, l2 = _cross3(x[9], x[10], x[11], w0, w1, w2)
            x[12], x[13], x[14], x[15], x[16], x[17] = l0, l1, l2, w0, w1, w2
        qd = v[k]
        for r in range(6):  # ov = ov_par + s q̇
            x[18 + r] = (0.0 if par < 0 else X[par, 18 + r]) + x[12 + r] * qd
        # oa = oa_par + (ov × s) q̇ (q̈ = 0), the base accelerating at −g (gravity)
        m0, m1, m2 = _cross3(x[21], x[22], x[23], x[12], x[13], x[14])
        n0, n1, n2 = _cross3(x[18], x[19], x[20], x[15], x[16], x[17])
        o0, o1, o2 = _cross3(x[21], x[22], x[23], x[15], x[16], x[17])
        cross = (m0 + n0, m1 + n1, m2 + n2, o0, o1, o2)
        for r in range(6):
            base = (-gravity[r] if r < 3 else 0.0) if par < 0 else X[par, 24 + r]
            x[24 + r] = base + cross[r] * qd
        for r in range(10):
            x[30 + r] = 0.0
    for p in range(K):  # the part at the world origin: N_p = Σ_{i supporting its joint} s_iᵀ (I a + v ×* I v)
        k = cols[p]
        x = X[k]
        _to_world(x, params[p], Iw)
        if with_m:
            for r in range(10):
                x[30 + r] += Iw[r]  # the joint's body = the sum of its parts
        _inertia_times(Iw, x[24:30], f)
        _inertia_times(Iw, x[18:24], mom)
        c0, c1, c2 = _cross3(x[21], x[22], x[23], mom[0], mom[1], mom[2])  # v ×* μ = (ω × μ_f, ω × μ_n + v × μ_f)
        d0, d1, d2 = _cross3(x[21], x[22], x[23], mom[3], mom[4], mom[5])
        e0, e1, e2 = _cross3(x[18], x[19], x[20], mom[0], mom[1], mom[2])
        F0, F1, F2 = f[0] + c0, f[1] + c1, f[2] + c2
        G0, G1, G2 = f[3] + d0 + e0, f[4] + d1 + e1, f[5] + d2 + e2
        for i in range(n):
            N[i, p] = 0.0
        i = k
        while i >= 0:
            y = X[i]
            N[i, p] = y[12] * F0 + y[13] * F1 + y[14] * F2 + y[15] * G0 + y[16] * G1 + y[17] * G2
            i = jint[i, 0]
    if with_m:  # CRBA: composite inertias, M[i, j] = s_iᵀ I_c(j) s_j for i supporting j
        for i in range(n):
            for j in range(n):
                M[i, j] = 0.0
        for k in range(n - 1, -1, -1):
            par = jint[k, 0]
            if par >= 0:
                for r in range(10):
                    X[par, 30 + r] += X[k, 30 + r]
        for j in range(n):
            _inertia_times(X[j, 30:40], X[j, 12:18], f)
            i = j
            while i >= 0:
                s_ = 0.0
                for r in range(6):
                    s_ += X[i, 12 + r] * f[r]
                M[i, j] = s_
                M[j, i] = s_
                i = jint[i, 0]
            M[j, j] += jflt[j, 15]  # rotor armature


@nb.njit(cache=True, error_model="numpy")
def _box_bound(M, N, cols, box, chunks, blocks, scratch):
    """``max_δ |F⁻¹Nδ|`` over the box (per subtree, exact within a chunk; see the module). −1: M̂ not PD.

    ``F = Lᵀ`` with ``M̂ = LᵀL`` (L lower triangular, from the leaves): ``|F⁻¹x|² = xᵀM̂⁻¹x`` whatever
    the factor, and ``N_p``, which lives on the joints from ``cols[p]`` (the part's joint) to the
    base, keeps ``L⁻ᵀN_p`` there.

    ``blocks[b] = (first joint, end, first part, end)`` per subtree; ``chunks[c] = (subtree,
    first part, end)``, in order.
    """
    n, K = N.shape
    WT = scratch[n * n : n * n + n * K].reshape((K, n))  # row p: w_p = L⁻ᵀ N_p on its subtree's joints (from 0)
    rest = scratch[n * n + n * K :]
    G = rest[: K * K].reshape((K, K))
    y, delta, mid = rest[K * K : K * K + K], rest[K * K + K : K * K + 2 * K], rest[K * K + 2 * K : K * K + 2 * K + n]
    total = 0.0
    c = 0
    for b in range(blocks.shape[0]):
        b0, b1, k0, k1 = blocks[b, 0], blocks[b, 1], blocks[b, 2], blocks[b, 3]
        nb_ = b1 - b0
        L = scratch[: nb_ * nb_].reshape((nb_, nb_))  # (loops from 0: numba vectorises them)
        for i in range(nb_):  # M̂_b = L_bᵀL_b (Featherstone's LTL: a Cholesky from the leaves; dense)
            for j in range(i + 1):
                L[i, j] = M[b0 + i, b0 + j]
        for k in range(nb_ - 1, -1, -1):
            if not (L[k, k] > 0.0):
                return -1.0  # M̂ not positive definite
            d = math.sqrt(L[k, k])
            L[k, k] = d
            inv = 1.0 / d
            for j in range(k):
                L[k, j] *= inv
            for i in range(k):
                lki = L[k, i]
                for j in range(i + 1):
                    L[i, j] -= lki * L[k, j]
        for i in range(nb_):
            mid[i] = 1.0 / L[i, i]
        for p in range(k0, k1):  # w_p = L⁻ᵀ N_p, from the part's joint up (N_p vanishes below it)
            w = WT[p]
            top = cols[p] - b0
            for i in range(nb_):
                w[i] = N[b0 + i, p] if i <= top else 0.0
            for i in range(top, -1, -1):
                wi = w[i] * mid[i]
                w[i] = wi
                for j in range(i):
                    w[j] -= L[i, j] * wi
        sub_sum = 0.0
        nsub = 0
        while c < chunks.shape[0] and chunks[c, 0] == b:
            p0, p1 = chunks[c, 1], chunks[c, 2]
            g = p1 - p0
            for a in range(g):  # the chunk's Gram matrix G = W_cᵀ W_c
                wa = WT[p0 + a]
                for bb in range(a + 1):
                    wb = WT[p0 + bb]
                    s = 0.0
                    for i in range(nb_):
                        s += wa[i] * wb[i]
                    G[a, bb] = s
                    G[bb, a] = s
            # Gray code over the 2^g vertices: flip one δ_j per vertex, f = δᵀGδ, y = Gδ
            for a in range(g):
                delta[a] = box[0, p0 + a]
            f = 0.0
            for a in range(g):
                s = 0.0
                for bb in range(g):
                    s += G[a, bb] * delta[bb]
                y[a] = s
                f += delta[a] * s
            best, best_code = f, 0
            # a box symmetric about 0 has f(−δ) = f(δ): the vertices with δ_(g−1) at its lower end suffice
            half = True
            for a in range(g):
                half &= box[0, p0 + a] == -box[1, p0 + a]
            for t in range(1, 1 << (g - 1 if half else g)):
                j = 0
                while not (t >> j) & 1:
                    j += 1
                code = t ^ (t >> 1)  # the vertex: bit a set ⇔ δ_a at its upper end
                new = box[1, p0 + j] if (code >> j) & 1 else box[0, p0 + j]
                d = new - delta[j]
                delta[j] = new
                f += 2.0 * d * y[j] + d * d * G[j, j]
                for a in range(g):
                    y[a] += d * G[j, a]
                if f > best:
                    best, best_code = f, code
            s2 = 0.0  # the best vertex's value, recomputed directly (no drift from the updates)
            for a in range(g):
                delta[a] = box[1, p0 + a] if (best_code >> a) & 1 else box[0, p0 + a]
            for a in range(g):
                for bb in range(g):
                    s2 += delta[a] * G[a, bb] * delta[bb]
            sub_sum += math.sqrt(max(s2, best, 0.0))
            nsub += 1
            c += 1
        if nsub > 1:  # the alternative bound |W m| + Σ r_k |w_k| over the whole subtree, where smaller
            for i in range(nb_):
                mid[i] = 0.0
            alt = 0.0
            for p in range(k0, k1):
                w = WT[p]
                m_p = 0.5 * (box[0, p] + box[1, p])
                s = 0.0
                for i in range(nb_):
                    mid[i] += m_p * w[i]
                    s += w[i] * w[i]
                alt += 0.5 * (box[1, p] - box[0, p]) * math.sqrt(s)
            s = 0.0
            for i in range(nb_):
                s += mid[i] * mid[i]
            alt += math.sqrt(s)
            if alt < sub_sum:
                sub_sum = alt
        total += sub_sum * sub_sum
    return math.sqrt(total)


@nb.njit("float64(float64[::1], float64[::1], int64[::1], float64[::1], float64[::1], int64)", cache=True,
         error_model="numpy")
def _psi_sweep(q, v, ints, floats, work, mode):
    """The packed arrays unpacked, then :func:`_sweep` and :func:`_box_bound`, in one compiled call.

    ``mode``: 0 the bound from the ``M``, ``N`` already in ``work``; 1 the sweep alone (``M`` and
    ``N``); 2 the sweep, then the bound; 3 the sweep for ``N`` only (``M`` given), then the bound.
    """
    n, K, C, B = ints[0], ints[1], ints[2], ints[3]
    if q.size != ints[4] or v.size != n:
        return -2.0  # the caller raises ShapeError
    o = 5
    jint = ints[o : o + 3 * n].reshape((n, 3))
    o += 3 * n
    cols = ints[o : o + K]
    o += K
    chunks = ints[o : o + 3 * C].reshape((C, 3))
    o += 3 * C
    blocks = ints[o : o + 4 * B].reshape((B, 4))
    jflt = floats[: 26 * n].reshape((n, 26))
    gravity = floats[26 * n : 26 * n + 3]
    o = 26 * n + 3
    params = floats[o : o + 10 * K].reshape((K, 10))
    box = floats[o + 10 * K : o + 12 * K].reshape((2, K))
    M = work[: n * n].reshape((n, n))
    N = work[n * n : n * n + n * K].reshape((n, K))
    o = n * n + n * K
    if mode != 0:
        _sweep(q, v, jint, jflt, gravity, cols, params, M, N, work[o : o + 40 * n + 48], mode != 3)
    if mode == 1:
        return 0.0
    return _box_bound(M, N, cols, box, chunks, blocks, work[o + 40 * n + 48 :])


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
        inertial = self.inertial(q, v)  # raises MassMatrixError when M̂ is not PD
        M = self.inertial.mass_matrix  # the M̂(q) that call computed (one for both terms)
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
