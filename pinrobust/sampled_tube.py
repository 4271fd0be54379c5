"""Proven bounds on the nominal mass matrix over a tube: the ``M̂`` constants of the sampled-data certificate.

The draft certificate (:mod:`pinrobust.sampled_certificate`) needs, over the tube of configurations the state stays
in, ``ℓ ≥ √λ_max(M̂(q))``, ``m_i ≥ (M̂(q)⁻¹)_ii`` and the whitened rate ``ℓ_W ≥ ‖L(q)⁻¹(∂M̂/∂q · w)L(q)⁻ᵀ‖/|w|``
(assumption A5; gap G5 of docs/sampled-data-certificate-draft.md). :func:`mass_bounds_over` proves them, with the
machinery of Proposition 4 (:mod:`pinrobust.identification.region`):

* the tube (a :class:`~pinrobust.identification.ConfigurationTube`, ``|q_i − yd_i(t)| ≤ w``; the certificate's
  ``|q − yd(t)| ≤ Ē`` lies inside the one with ``w = Ē``) is covered by lattice cells of half-width ``η``;
* in a cell with centre ``q_g`` and ``W = L(q_g)⁻¹``, ``‖W M̂(q) Wᵀ − I‖ ≤ ρ`` (:func:`~pinrobust.identification.
  region.frame_drift`: exact derivatives at ``q_g`` and a third-order remainder from ``M̂``'s exact Fourier
  coefficients), so ``(1 − ρ) M̂_g ⪯ M̂(q) ⪯ (1 + ρ) M̂_g`` there, which gives
  ``λ_max(M̂(q)) ≤ (1 + ρ) λ_max(M̂_g)``, ``(M̂(q)⁻¹)_ii ≤ (M̂_g⁻¹)_ii / (1 − ρ)`` and, for any ``X``,
  ``‖L(q)⁻¹ X L(q)⁻ᵀ‖ ≤ ‖W X Wᵀ‖ / (1 − ρ)`` (with ``S = W L(q)``, ``S Sᵀ = W M̂(q) Wᵀ ⪰ (1 − ρ)I``);
* ``W ∂_jM̂(q) Wᵀ = A_j + Σ_l δ_l B_jl + E_j`` (``A_j``, ``B_jl`` exact at ``q_g``; ``‖E_j‖ ≤ ½ κ Σ_lm η_l η_m K_M[j, l, m]``),
  and ``sup_{|w| = 1} ‖Σ_j w_j C_j‖ ≤ ‖[C_1 … C_d]‖`` (the ``n × nd`` concatenation), which is convex in the offset
  ``δ``: its largest value over the box is at a vertex. Hence
  ``ℓ_W ≤ (max_vertices ‖[A_j + Σ_l δ_l B_jl]_j‖ + |(‖E_j‖)_j|) / (1 − ρ)`` on the cell.

``ℓ`` bounds ``√λ_max(M̂)``: a law whose ``‖Φ⁻¹‖`` is that value exactly (``phi_norm="exact"``) is covered; the
default certified bound (``Cholesky()``) can exceed it by up to ~1 %, which the caller must add.

:func:`tube_constants` adds the bias terms, for a scaling set (:meth:`~pinrobust.Uncertainty.from_scaling`: body
``k`` contributes ``N_k(q, q̇) = G_k(q) + C_k(q)[q̇, q̇]`` and ``ΔN = Σ_k δ_k N_k``, ``δ`` in a box) and velocities
``|q̇| ≤ V̄``. ``G_k`` and ``C_k`` are trigonometric polynomials of degree ≤ 2 in each angle, so their exact Fourier
coefficients (from ``5^d`` regressor evaluations, whitened by the anchor's ``W_a``) bound every derivative at every
``q``; moved to a cell's frame by ``‖W_g L_a‖ = √κ`` and to ``L(q)`` by ``1/√(1 − ρ)``:

* ``ψ̂_N``: per cell, ``ψ̄_N ≤ (max over the vertices of δ's box and of the cell of |Σ_k δ_k W_g(G_k(q_g) +
  Σ_l Δ_l ∂_lG_k(q_g))| + Σ_k |δ_k|(½ √κ Σ_lm η_l η_m K^G_k[l, m] + V̄² (‖W_g C_k(q_g)‖ + √κ Σ_l η_l K^C1_k[l])))
  / √(1 − ρ)`` (gravity to first order exact at the centre with the second-order remainder from the coefficients;
  the velocity part at the centre plus its first-order remainder). ψ̄_N is a maximum over δ's vertices, and for
  each the bound is a norm of an affine function of the offset Δ: its vertices give the maximum;
* ``ψ̌_N``: for every vertex δ, ``ψ̄_N ≥ |L⁻¹Σ_k δ_k N_k|``: its centre value minus the first-order change (a vertex
  maximum), the second-order remainder and the velocity part (``‖W_g Σ_k δ_k C_k(q_g)‖`` plus the remainder), over
  ``√(1 + ρ)``, the best δ;
* ``ℓ_Nq``, ``ℓ_Nv``, ``ℓ_ψq``, ``ℓ_ψv`` (they enter the certificate multiplied by ``h``): torus-wide sums of the
  coefficients, ``|∇_q ψ̄_N| ≤ ‖L⁻¹∂_qΔN‖ + ½ ψ̄_N ℓ_W`` (the derivative of ``|L⁻¹x| = (xᵀM̂⁻¹x)^½``) and
  ``|L⁻¹∇_q̇ψ̄_N| ≤ ‖L⁻¹ ∂_q̇ΔN L⁻ᵀ‖``; ``ψ̄_N`` is a maximum of such vertex functions, so Lipschitz with the largest.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from typing import Optional

import numpy as np

from ._validation import float_array, nonnegative_number, positive_number
from .exceptions import IdentificationError, InvalidParameterError
from .identification.region import (ConfigurationTube, _dependent_joints, _fourier, _inverse_factor, _lattice_cover,
                                    _lattice_ranges, angle_derivatives, angle_hessian, frame_drift, nominal_triples)
from .references import Sinusoid
from .sampled_certificate import TubeConstants
from .uncertainty import Uncertainty
from .uncertainty.psi_bounds import ScalingPsiBound
from .robot import Robot
from .robot.checks import full_mass_matrix

__all__ = ["MassTubeBounds", "MassCell", "mass_bounds_over", "tube_constants"]

logger = logging.getLogger(__name__)

#: Largest ``‖W M̂(q) Wᵀ − I‖`` bound a cell may have (the bounds divide by ``1 − ρ``): a margin below 1.
RHO_LIMIT = 0.5


@dataclass(frozen=True)
class MassTubeBounds:
    """``M̂``'s constants proven over a tube (:func:`mass_bounds_over`).

    Attributes:
        ell: ``ℓ ≥ √λ_max(M̂(q))`` [√(kg·m²)].
        m: ``m_i ≥ (M̂(q)⁻¹)_ii`` per joint [1/(kg·m²)].
        ell_W: ``ℓ_W ≥ ‖L⁻¹(∂M̂/∂q · w)L⁻ᵀ‖ / |w|`` [1/rad].
        rho: The largest cell's ``‖W M̂ Wᵀ − I‖`` bound.
        cells: Cells of the cover.
        half_width: Their half-width ``η`` [rad].
        tube: The region.
        seconds: Time it took [s].
    """

    ell: float
    m: np.ndarray
    ell_W: float
    rho: float
    cells: int
    half_width: float
    tube: ConfigurationTube
    seconds: float

    def describe(self) -> str:
        return (f"M̂ proven over the tube {self.tube.describe()} ({self.cells} cells of half-width {self.half_width:g} "
                f"rad): ℓ = {self.ell:.4g}, √m_i ≤ {np.array2string(np.sqrt(self.m), precision=3)}, ℓ_W = {self.ell_W:.4g}"
                f" /rad")


@dataclass(frozen=True)
class MassCell:
    """One cell's bounds and the parts of its ``ℓ_W`` inequality (see the module docstring)."""

    centre: np.ndarray
    widths: np.ndarray  #: half-widths ``η_j`` [rad] of the dependent joints
    L: np.ndarray  #: ``L(q_g)``, the Cholesky factor of ``M̂(q_g)``
    W: np.ndarray  #: ``L(q_g)⁻¹``
    kappa: float  #: ``‖W L_a‖²``: the anchor frame's constants in this cell's frame
    rho: float  #: ``‖W M̂(q) Wᵀ − I‖ ≤ rho`` on the cell
    lam_max: float  #: ``≥ λ_max(M̂(q))``
    minv: np.ndarray  #: ``≥ (M̂(q)⁻¹)_ii``
    A: np.ndarray  #: ``W ∂_jM̂(q_g) Wᵀ``, ``(d, n, n)``
    B: np.ndarray  #: ``W ∂_j∂_lM̂(q_g) Wᵀ``, ``(d, d, n, n)``
    E: np.ndarray  #: ``‖W ∂_jM̂(q) Wᵀ − A_j − Σ_l δ_l B_jl‖ ≤ E_j``, ``(d,)``
    top: float  #: ``max over the vertices of ‖[A_j + Σ_l δ_l B_jl]_j‖``
    ell_W: float  #: ``(top + |E|) / (1 − rho)``


def _cell(nominal, dep: list[int], centre: np.ndarray, widths: np.ndarray, vertices: np.ndarray, L_a: np.ndarray,
          K_M: np.ndarray) -> MassCell:
    """The bounds over the box ``|q_j − centre_j| ≤ widths_j`` (see the module docstring for each inequality)."""
    n, d = len(centre), len(dep)
    M = nominal(centre)
    L, W = np.linalg.cholesky(M), _inverse_factor(M)
    kappa = float(np.linalg.norm(W @ L_a, 2) ** 2)
    dM = angle_derivatives(nominal, centre, dep)
    H = angle_hessian(nominal, centre, dep)
    rho = frame_drift(W, M, dM, H, widths, vertices, kappa, K_M).rho
    A = np.array([W @ m @ W.T for m in dM])  # (d, n, n)
    B = np.einsum("ab,jlbc,dc->jlad", W, H, W)  # (d, d, n, n)
    C = A[None] + np.einsum("vl,jlab->vjab", vertices * widths, B)  # (2^d, d, n, n) at the vertices
    cat = np.transpose(C, (0, 2, 1, 3)).reshape(len(vertices), n, d * n)  # [C_1 … C_d] per vertex
    top = float(np.sqrt(max(np.linalg.eigvalsh(cat @ np.transpose(cat, (0, 2, 1)))[:, -1].max(), 0.0)))
    E = 0.5 * kappa * np.einsum("jlm,l,m->j", K_M, widths, widths)
    if rho >= RHO_LIMIT:
        inf = math.inf
        return MassCell(centre, widths, L, W, kappa, rho, inf, np.full(n, inf), A, B, E, top, inf)
    return MassCell(centre, widths, L, W, kappa, rho, float(np.linalg.eigvalsh(M)[-1]) * (1.0 + rho),
                    np.diag(np.linalg.inv(M)) / (1.0 - rho), A, B, E, top,
                    (top + float(np.linalg.norm(E))) / (1.0 - rho))


def _cover(robot: Robot, tube: ConfigurationTube, half_width: float, max_cells: int, ball: bool = False,
           box: Optional[np.ndarray] = None):
    """The lattice cells covering ``tube`` in the joints ``M̂`` depends on: ``(dep, anchor, centres, widths)``.

    ``ball``: cover only ``|q − yd(t)|₂ ≤ w`` (the certificate's tube) instead of the box ``|q_i − yd_i(t)| ≤ w``:
    of the box's cells, those within ``w`` plus the samples' spacing (a 2-norm bound, ``√n`` times the per-joint
    one) of a sample, in the 2-norm distance from the sample to the cell's box. ``box``: per-joint half-widths
    ``w_i`` [rad] instead of ``tube.width`` (the box tube ``|q_i − yd_i(t)| ≤ w_i``; not with ``ball``)."""
    yd, slack = tube.points()
    Q = np.array([robot.q_from_coordinates(y) for y in yd])
    dep = _dependent_joints(robot)
    anchor = Q[len(Q) // 2].copy()
    if not dep:
        return dep, anchor, np.zeros((1, 0)), np.zeros((1, 0))
    d = len(dep)
    lattice = (Q[:, dep], (tube.width if box is None else box[dep]) + slack, anchor[dep], half_width)
    ranges, group = _lattice_ranges(*lattice)
    one_box = int(np.max(np.prod(ranges[:, d:] - ranges[:, :d] + 1, axis=1)))
    needed = f"at least {one_box}"
    if one_box <= max_cells:
        centres, widths = _lattice_cover(*lattice, ranges, group)
        needed = str(len(centres))
    if ball and one_box <= max_cells:
        radius = tube.width + slack * math.sqrt(robot.nv)
        keep = np.zeros(len(centres), dtype=bool)
        P = Q[:, dep]
        for i in range(0, len(centres), 1000):
            lo, hi = centres[i:i + 1000] - widths[i:i + 1000], centres[i:i + 1000] + widths[i:i + 1000]
            gap = np.maximum(0.0, np.maximum(lo[:, None, :] - P[None], P[None] - hi[:, None, :]))
            keep[i:i + 1000] = np.linalg.norm(gap, axis=2).min(axis=1) <= radius
        centres, widths = centres[keep], widths[keep]
        needed = str(len(centres))
    if one_box > max_cells or len(centres) > max_cells:
        raise IdentificationError(
            f"the bounds over the tube {tube.describe()} would need {needed} cells of half-width {half_width:.2g} rad "
            f"(more than max_cells = {max_cells}): pass a narrower tube or a wider half_width")
    return dep, anchor, centres, widths


def _cells(robot: Robot, tube: ConfigurationTube, half_width: float, max_cells: int, ball: bool = False,
           box: Optional[np.ndarray] = None):
    """Yield every :class:`MassCell` of the cover (and the shared data), refusing a cell that is too wide."""
    model, data = robot.model, robot.model.createData()

    def nominal(q: np.ndarray) -> np.ndarray:
        return full_mass_matrix(model, data, q)

    dep, anchor, centres, widths = _cover(robot, tube, half_width, max_cells, ball, box)
    d = len(dep)
    L_a = np.linalg.cholesky(nominal(anchor))
    if not d:  # M̂ does not depend on q: one exact "cell"
        M = nominal(anchor)
        n = robot.nv
        yield (MassCell(anchor, np.zeros(0), L_a, np.linalg.inv(L_a), 1.0, 0.0, float(np.linalg.eigvalsh(M)[-1]),
                        np.diag(np.linalg.inv(M)).copy(), np.zeros((0, n, n)), np.zeros((0, 0, n, n)), np.zeros(0),
                        0.0, 0.0), dep, anchor, L_a, np.zeros((1, 0)))
        return
    K_M = nominal_triples(nominal, dep, anchor, np.linalg.inv(L_a))
    vertices = _box_vertices(np.tile([[-1.0], [1.0]], (1, d)))
    for c_dep, w in zip(centres, widths):
        centre = anchor.copy()
        centre[dep] = c_dep
        cell = _cell(nominal, dep, centre, w, vertices, L_a, K_M)
        if not math.isfinite(cell.lam_max):
            raise IdentificationError(
                f"the cell of half-width {half_width:g} rad around q = {np.round(centre, 3).tolist()} is too wide for "
                f"M̂'s variation (‖L⁻¹M̂L⁻ᵀ − I‖ bound {cell.rho:.3g} ≥ {RHO_LIMIT}); pass a smaller half_width")
        yield cell, dep, anchor, L_a, vertices


def mass_bounds_over(robot: Robot, tube: ConfigurationTube, half_width: float = 0.05,
                     max_cells: int = 20000) -> MassTubeBounds:
    """``ℓ``, ``m_i`` and ``ℓ_W`` proven at every configuration of ``tube`` (see the module docstring).

    Args:
        robot: The nominal model (``M̂``).
        tube: The configurations: ``|q_i − yd_i(t)| ≤ tube.width`` for some ``t`` in its time span.
        half_width: ``η`` [rad] of the covering cells.
        max_cells: The most cells the cover may have.

    Raises:
        IdentificationError: a joint ``M̂`` depends on is not revolute, the cover needs more than ``max_cells``
            cells, or a cell is too wide for ``M̂``'s variation (``ρ ≥ 0.5``: pass a smaller ``half_width``).
    """
    start = time.perf_counter()
    half_width = positive_number("half_width", half_width, "the cells' half-width [rad]")
    lam, minv, ell_W, rho_max, count = 0.0, np.zeros(robot.nv), 0.0, 0.0, 0
    for cell, *_ in _cells(robot, tube, half_width, max_cells):
        lam, ell_W, rho_max = max(lam, cell.lam_max), max(ell_W, cell.ell_W), max(rho_max, cell.rho)
        np.maximum(minv, cell.minv, out=minv)
        count += 1
    out = MassTubeBounds(float(math.sqrt(lam)), minv, float(ell_W), float(rho_max), count, half_width, tube,
                         time.perf_counter() - start)
    logger.info("%s in %.1f s", out.describe(), out.seconds)
    return out



class _BiasExpansion:
    """Exact Fourier data of the parts' bias torques ``N_k(q, q̇) = G_k(q) + C_k(q)[q̇, q̇]`` (whitened by ``W_a``) and
    the torus-wide constants the module docstring lists."""

    def __init__(self, robot: Robot, bound: ScalingPsiBound, dep: list[int], anchor: np.ndarray, W_a: np.ndarray):
        n, K = robot.nv, len(bound.parts)
        self.bound, self.n, self.K, self.dep = bound, n, K, dep
        unit = np.eye(n)
        pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
        zero = np.zeros(n)

        def parts(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            """``G_k(q)`` ``(n, K)`` and ``C_k(q)`` ``(n, n, n, K)`` (symmetric in the middle axes) by polarisation."""
            G = bound.per_part_bias(q, zero)
            C = np.empty((n, n, n, K))
            P = [bound.per_part_bias(q, unit[i]) - G for i in range(n)]
            for i in range(n):
                C[:, i, i] = P[i]
            for i, j in pairs:
                C[:, i, j] = C[:, j, i] = 0.5 * (bound.per_part_bias(q, unit[i] + unit[j]) - G - P[i] - P[j])
            return G, C

        self.parts = parts

        def sample(q: np.ndarray) -> np.ndarray:
            G, C = parts(q)
            return np.concatenate([(W_a @ G).ravel(), np.einsum("ab,bijk->aijk", W_a, C).ravel()])

        m, weight, F = _fourier(sample, dep, anchor, n * K + n ** 3 * K, "the bias torque N(q, q̇)")
        FG = F[:, : n * K].reshape(len(m), n, K)  # W_a G_{k,m}
        FC = F[:, n * K:].reshape(len(m), n, n, n, K)  # W_a C_{k,m}
        a = np.abs(m).astype(float)
        gn = np.linalg.norm(FG, axis=1)  # (m, K): |W_a G_{k,m}|
        # ‖C‖ as an n × n² map (|C[v, v]| ≤ ‖C‖ |v|²)
        cn = np.linalg.norm(FC.reshape(len(m), n, n * n, K).transpose(0, 3, 1, 2), 2, axis=(2, 3))  # (m, K)
        # X_j = W_a C[:, j, :] W_aᵀ (∂_q̇ of C[q̇, q̇] is 2 Σ_j q̇_j C[:, j, :]): C is symmetric in its velocity slots,
        # so W_a on the first one gives CW[m, a, c, j, k] = X_j[a, c]; the concatenation's norm ignores column order
        CW = np.einsum("mabik,cb->macik", FC, W_a)
        cc = np.linalg.norm(CW.transpose(0, 4, 1, 2, 3).reshape(len(m), K, n, n * n), 2, axis=(2, 3))  # (m, K)
        ccs = np.linalg.norm(CW.sum(axis=4).reshape(len(m), n, n * n), 2, axis=(1, 2))  # (m,): of N̂ = Σ_k N_k
        cns = np.linalg.norm(FC.sum(axis=4).reshape(len(m), n, n * n), 2, axis=(1, 2))
        gns = np.linalg.norm(FG.sum(axis=2), axis=1)
        w = weight
        # second derivatives of G (per part and of the sum), first derivatives of C, over every q
        self.K_G = np.einsum("m,mk,ml,mj->klj", w, gn, a, a)  # ≥ sup |W_a ∂_l∂_j G_k|, (K, d, d)
        self.K_G_sum = np.einsum("m,m,ml,mj->lj", w, gns, a, a)
        self.K_C1 = np.einsum("m,mk,ml->kl", w, cn, a)  # ≥ sup ‖W_a ∂_l C_k‖, (K, d)
        self.K_C1_sum = np.einsum("m,m,ml->l", w, cns, a)
        self.K_CC1 = np.einsum("m,mk,ml->kl", w, cc, a)  # ≥ sup ‖∂_l [W_a C_k[:, j, :] W_aᵀ]_j‖
        self.K_CC1_sum = np.einsum("m,m,ml->l", w, ccs, a)

    def centre(self, q: np.ndarray, W: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """At ``q``, whitened by ``W``: ``G_k`` ``(n, K)``, ``∂_lG_k`` ``(d, n, K)`` (exact: five angles per joint)
        and ``C_k`` ``(n, n, n, K)``."""
        zero = np.zeros(self.n)
        G, C = self.parts(q)
        dG = [W @ g for g in angle_derivatives(lambda qq: self.bound.per_part_bias(qq, zero), q, self.dep)]
        return W @ G, np.array(dG).reshape(len(self.dep), self.n, self.K), np.einsum("ab,bijk->aijk", W, C)


def _concat_norm(WC: np.ndarray, W: np.ndarray) -> float:
    """``‖[W C[:, j, :] Wᵀ]_j‖`` for ``WC = W C`` (output whitened), ``(n, n, n)``."""
    n = WC.shape[0]
    return float(np.linalg.norm(np.einsum("aij,cj->aci", WC, W).reshape(n, n * n), 2))


def _box_vertices(box: np.ndarray) -> np.ndarray:
    """The ``2^K`` vertices of the box ``(2, K)`` (rows: lower, upper bounds), ``(2^K, K)``."""
    K = box.shape[1]
    return np.array(np.meshgrid(*[box[:, k] for k in range(K)], indexing="ij")).reshape(K, -1).T


def _reference_bounds(reference) -> tuple[float, float, float]:
    """``(V_d, A, J)``: sups of ``|ẏd|``, ``|ÿd|``, ``|yd⃛|`` over all t (a :class:`~pinrobust.Sinusoid`: per joint
    ``|a_i| w_i^k``, so the norms of those vectors bound them)."""
    if not isinstance(reference, Sinusoid):
        raise NotImplementedError(
            f"proven tube constants need the reference's derivative bounds; only Sinusoid provides them so far "
            f"(got {type(reference).__name__})")
    a, w = np.abs(np.asarray(reference.amplitude, dtype=float)), np.asarray(reference._w, dtype=float)
    a, w = np.broadcast_arrays(a, w)
    return tuple(float(np.linalg.norm(a * w ** k)) for k in (1, 2, 3))


def tube_constants(robot: Robot, uncertainty: Uncertainty, reference, duration: float, E_bar, Ed_bar: float,
                   half_width: float = 0.05, max_cells: int = 20000) -> TubeConstants:
    """Every tube constant of the sampled-data certificate, proven over ``𝒯 = {|yd(t) − q| ≤ Ē, |ẏd(t) − q̇| ≤ Ē_d}``
    for ``t ∈ [0, duration]`` (see the module docstring; ``source="proven"``), or over the **box tube**
    ``{|yd_i(t) − q_i| ≤ Ē_i, |ẏd(t) − q̇| ≤ Ē_d}`` when ``E_bar`` is a per-joint vector.

    A scalar Ē: the configurations are covered by the cells of the box tube ``|q_i − yd_i(t)| ≤ Ē`` that come within
    ``Ē`` (plus the samples' spacing) of a sample in the 2-norm, which cover the ball tube ``|q − yd(t)| ≤ Ē``. A
    vector: by the cells of the box itself, so a wide joint widens the cover along that joint only (and not at all
    when M̂ and ψ̄_N do not depend on it, e.g. a base joint whose axis is along gravity) — the tube for a light wrist
    whose bound is much wider than the others'. The velocities by ``|q̇| ≤ V̄ = V_d + Ē_d`` either way. A periodic reference is covered for all t by one period. ``ell``
    bounds ``√λ_max(M̂)``: it covers a law whose ``‖Φ⁻¹‖`` is exact (``phi_norm="exact"``), which
    :meth:`~pinrobust.SampledRobustTracking.certify` requires.

    Args:
        robot: The nominal model.
        uncertainty: A scaling set (:meth:`~pinrobust.Uncertainty.from_scaling`) whose ψ̄_N is exact.
        reference: A :class:`~pinrobust.Sinusoid` (its derivative bounds are known in closed form).
        duration: The time span [s].
        E_bar: Ē [rad] (the ball tube), or one ``Ē_i`` [rad] per joint (the box tube; ``TubeConstants.E_box``).
        Ed_bar: Ē_d [rad/s].
        half_width: The cells' half-width [rad].
        max_cells: The most cells the cover may have.

    Raises:
        NotImplementedError: another kind of uncertainty or reference, a ψ̄_N that is an upper bound rather than
            the exact maximum, or a root joint whose angle changes gravity's torques (not covered yet).
        IdentificationError: as :func:`mass_bounds_over`.
    """
    start = time.perf_counter()
    e_box = None
    if np.ndim(E_bar):
        e_box = float_array("E_bar", E_bar)
        if e_box.shape != (robot.nv,) or not np.all(np.isfinite(e_box)) or np.any(e_box <= 0):
            raise InvalidParameterError(f"E_bar must be a radius > 0 [rad] or {robot.nv} per-joint radii > 0 (the box "
                                        f"tube), got {e_box.tolist()}")
        if robot.nq != robot.nv:
            raise NotImplementedError("the box tube indexes its radii by joint; a robot with continuous joints (nq ≠ nv) "
                                      "needs the ball tube (one E_bar, tube='ball') for now")
        E_bar = float(np.linalg.norm(e_box))  # |e| ≤ |Ē|₂ on the box: where the certificate needs a 2-norm
    E_bar = positive_number("E_bar", E_bar, "the tube's radius in q [rad]")
    Ed_bar = nonnegative_number("Ed_bar", Ed_bar, "the tube's radius in q̇ [rad/s]")
    half_width = positive_number("half_width", half_width, "the cells' half-width [rad]")
    bound = uncertainty.psi_n_bar
    if not isinstance(bound, ScalingPsiBound) or not bound.exact:
        raise NotImplementedError(
            "proven tube constants need ψ̄_N from Uncertainty.from_scaling, computed exactly (every subtree within "
            f"exact_parts); got {type(bound).__name__}")
    if uncertainty.phi.name != "cholesky":
        raise InvalidParameterError(f"the sampled-data certificate is for Φ = Cholesky, got {uncertainty.phi.name!r}")
    V_d, A, J = _reference_bounds(reference)
    # one full period of a Sinusoid whose joints share a frequency covers every t ≥ 0
    freq = np.broadcast_to(np.asarray(reference.frequency, dtype=float), (robot.nv,))
    periodic = bool(np.all(freq == freq[0]) and freq[0] > 0 and duration >= 1.0 / freq[0])
    span = math.inf if periodic else float(duration)
    Vbar = V_d + Ed_bar
    tube = ConfigurationTube(reference, duration, width=E_bar if e_box is None else float(e_box.max()))
    r0 = uncertainty.r0
    box = bound._box
    deltas = _box_vertices(box)  # (2^K, K)
    dmax = np.max(np.abs(box), axis=0)  # max |δ_k|
    lam, minv, ell_W, cells = 0.0, np.zeros(robot.nv), 0.0, 0
    psi_hi, psi_lo, ell_Nq, ell_Nv, lpq, lpv = 0.0, math.inf, 0.0, 0.0, 0.0, 0.0
    M_diag, N_abs = np.zeros(robot.nv), np.zeros(robot.nv)
    expansion = None
    for cell, dep, anchor, L_a, vertices in _cells(robot, tube, half_width, max_cells, ball=e_box is None, box=e_box):
        if expansion is None:
            _gravity_free_roots(robot, bound, dep, anchor)
            expansion = _BiasExpansion(robot, bound, dep, anchor, np.linalg.inv(L_a))
            row_a = np.sqrt(np.einsum("ij,ij->i", L_a, L_a))  # |row_i(L_a)|: |x_i| ≤ |row_i(L_a)||W_a x|
        ex = expansion
        lam, ell_W = max(lam, cell.lam_max), max(ell_W, cell.ell_W)
        np.maximum(minv, cell.minv, out=minv)
        cells += 1
        eta, sk, kap, rho = cell.widths, math.sqrt(cell.kappa), cell.kappa, cell.rho
        G0, dG, C0 = ex.centre(cell.centre, cell.W)
        # ψ̄_N over the cell × {|q̇| ≤ V̄}: G to first order exactly (+ the second-order remainder), C at the centre
        # (+ its first-order remainder), both whitened by W_g
        Cn = np.array([np.linalg.norm(C0[..., k].reshape(robot.nv, -1), 2) for k in range(ex.K)])
        second_k = 0.5 * sk * np.einsum("klj,l,j->k", ex.K_G, eta, eta)  # G_k's second-order remainder
        rem = second_k + Vbar ** 2 * (Cn + sk * ex.K_C1 @ eta)  # (K,)
        first = G0[None] + np.einsum("vl,lak->vak", vertices * eta, dG)  # (2^d, n, K)
        vals = np.linalg.norm(np.einsum("vak,dk->dva", first, deltas), axis=2)  # (2^K, 2^d)
        upper = float((vals + (np.abs(deltas) @ rem)[:, None]).max()) / math.sqrt(1.0 - rho)
        psi_hi = max(psi_hi, upper)
        # lower bound: ψ̄_N ≥ |L⁻¹ Σ_k δ_k N_k| for every vertex δ; its value at the centre minus its first-order
        # change (largest at a vertex of the cell), the second-order remainder and the velocity part (the parts'
        # C summed with their δ before the norm), best over δ
        lin = np.linalg.norm(np.einsum("vl,lak,dk->dva", vertices * eta, dG, deltas), axis=2).max(axis=1)
        Cd = np.einsum("aijk,dk->daij", C0, deltas).reshape(len(deltas), robot.nv, -1)
        vel = Vbar ** 2 * (np.linalg.norm(Cd, 2, axis=(1, 2)) + sk * (np.abs(deltas) @ (ex.K_C1 @ eta)))
        second = np.abs(deltas) @ second_k
        lower = float((np.linalg.norm(deltas @ G0.T, axis=1) - lin - second - vel).max()) / math.sqrt(1.0 + rho)
        psi_lo = min(psi_lo, lower)
        # the O(h) constants: centre values plus remainders, in L(q)'s frame (1/√(1 − ρ) per whitened side)
        dGs = dG.sum(axis=2)  # (d, n): ∂_l of Σ_k G_k
        Gq = np.linalg.norm(dGs.T, 2) + np.linalg.norm(sk * ex.K_G_sum @ eta)  # ‖W_g ∂_q Ĝ‖ over the cell
        Cq = sk * float(ex.K_C1_sum.sum())  # ‖W_g ∂_q Ĉ‖ (torus-wide: enters times V̄² h)
        ell_Nq = max(ell_Nq, (Gq + Vbar ** 2 * Cq) / math.sqrt(1.0 - rho))
        Cs = C0.sum(axis=3)
        ell_Nv = max(ell_Nv, 2.0 * Vbar * (_concat_norm(Cs, cell.W) + kap * float(ex.K_CC1_sum @ eta)) / (1.0 - rho))
        gq_k = np.array([np.linalg.norm(dG[..., k].T, 2) for k in range(ex.K)]) + np.linalg.norm(
            sk * np.einsum("klj,j->kl", ex.K_G, eta), axis=1) + Vbar ** 2 * sk * ex.K_C1.sum(axis=1)
        lpq = max(lpq, float(dmax @ gq_k) / math.sqrt(1.0 - rho) + 0.5 * upper * cell.ell_W)
        cc_k = np.array([_concat_norm(C0[..., k], cell.W) for k in range(ex.K)]) + kap * ex.K_CC1 @ eta
        lpv = max(lpv, 2.0 * Vbar * float(dmax @ cc_k) / (1.0 - rho))
        # per-joint torque data: M̂_ii ≤ (1 + ρ)(M̂_g)_ii; |N̂_i| by gravity to first order (unwhitened by L_g, a
        # vertex maximum), its second-order remainder (|x_i| ≤ |row_i(L_a)||W_a x|) and the velocity part
        L_g = cell.L
        Mg_diag = np.einsum("ij,ij->i", L_g, L_g)
        np.maximum(M_diag, (1.0 + rho) * Mg_diag, out=M_diag)
        Gv = L_g @ (G0.sum(axis=1)[:, None] + np.einsum("vl,la->av", vertices * eta, dG.sum(axis=2)))  # (n, 2^d)
        n_abs = (np.abs(Gv).max(axis=1) + 0.5 * row_a * float(eta @ ex.K_G_sum @ eta)
                 + np.sqrt(Mg_diag) * Vbar ** 2 * (np.linalg.norm(Cs.reshape(robot.nv, -1), 2)
                                                  + sk * float(ex.K_C1_sum @ eta)))
        np.maximum(N_abs, n_abs, out=N_abs)
    psiN_hat, psiN_check = psi_hi / (1 - r0), max(psi_lo, 0.0) / (1 - r0)
    ell_psi_q, ell_psi_v = lpq / (1 - r0), lpv / (1 - r0)
    if psiN_check <= 0:
        raise IdentificationError(
            f"ψ_N's lower bound over the tube is not positive ({psi_lo:.3g}): the saturated steps' margin needs ψ̌_N > 0; "
            f"pass a smaller half_width")
    out = TubeConstants(E_bar=E_bar, Ed_bar=Ed_bar, V_d=V_d, A=A, J=J, ell=math.sqrt(lam), m=minv, ell_W=ell_W,
                        ell_Nq=ell_Nq, ell_Nv=ell_Nv, psi_N_hat=psiN_hat, psi_N_check=psiN_check, ell_psi_q=ell_psi_q,
                        ell_psi_v=ell_psi_v, ell_psi_t=0.0, span=span, M_diag=M_diag, N_abs=N_abs, E_box=e_box,
                        source=f"proven ({cells} cells, {time.perf_counter() - start:.0f} s)")
    logger.info("tube constants proven over %s: %s", tube.describe(), out)
    return out


def _gravity_free_roots(robot: Robot, bound: ScalingPsiBound, dep: list[int], anchor: np.ndarray) -> None:
    """Refuse a root joint whose angle changes the bias torques (its axis not along gravity): the cells cover only
    the joints ``M̂`` depends on."""
    rng = np.random.default_rng(7)
    zero = np.zeros(robot.nv)
    for j in range(robot.nv):
        if j in dep:
            continue
        q = anchor.copy()
        q[dep] = anchor[dep] + rng.uniform(-1, 1, len(dep))
        base = bound.per_part_bias(q, zero)
        q[j] += 1.0
        if not np.allclose(bound.per_part_bias(q, zero), base, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(base).max())):
            raise NotImplementedError(
                f"joint {j} (a root joint) changes the gravity torques: proven tube constants do not cover it yet")
