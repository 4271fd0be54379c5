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
  ``λ_max(M̂(q)) ≤ (1 + ρ) λ_max(M̂_g)``, ``(M̂(q)⁻¹)_ii ≤ (M̂_g⁻¹)_ii / (1 − ρ)`` and, for symmetric ``X``,
  ``‖L(q)⁻¹ X L(q)⁻ᵀ‖ ≤ ‖W X Wᵀ‖ / (1 − ρ)``;
* ``W ∂_jM̂(q) Wᵀ = A_j + Σ_l δ_l B_jl + E_j`` (``A_j``, ``B_jl`` exact at ``q_g``; ``‖E_j‖ ≤ ½ κ Σ_lm η_l η_m K_M[j, l, m]``),
  and ``sup_{|w| = 1} ‖Σ_j w_j C_j‖ ≤ ‖[C_1 … C_d]‖`` (the ``n × nd`` concatenation), which is convex in the offset
  ``δ``: its largest value over the box is at a vertex. Hence
  ``ℓ_W ≤ (max_vertices ‖[A_j + Σ_l δ_l B_jl]_j‖ + |(‖E_j‖)_j|) / (1 − ρ)`` on the cell.

``ℓ`` bounds ``√λ_max(M̂)``: a law whose ``‖Φ⁻¹‖`` is that value exactly (``Cholesky("exact")``) is covered; the
default certified bound (``Cholesky()``) can exceed it by up to ~1 %, which the caller must add.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import numpy as np

from ._validation import positive_number
from .exceptions import IdentificationError
from .identification.region import (ConfigurationTube, _dependent_joints, _inverse_factor,
                                    _lattice_cover, _lattice_ranges, frame_drift, nominal_derivatives,
                                    nominal_hessian, nominal_triples)
from .robot import Robot
from .robot.checks import full_mass_matrix

__all__ = ["MassTubeBounds", "MassCell", "mass_bounds_over"]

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
    W: np.ndarray  #: ``L(q_g)⁻¹``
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
    W = _inverse_factor(M)
    kappa = float(np.linalg.norm(W @ L_a, 2) ** 2)
    dM = nominal_derivatives(nominal, centre, dep)
    H = nominal_hessian(nominal, centre, dep)
    rho = frame_drift(W, M, dM, H, widths, vertices, kappa, K_M).rho
    A = np.array([W @ m @ W.T for m in dM])  # (d, n, n)
    B = np.einsum("ab,jlbc,dc->jlad", W, H, W)  # (d, d, n, n)
    C = A[None] + np.einsum("vl,jlab->vjab", vertices * widths, B)  # (2^d, d, n, n) at the vertices
    cat = np.transpose(C, (0, 2, 1, 3)).reshape(len(vertices), n, d * n)  # [C_1 … C_d] per vertex
    top = float(np.sqrt(max(np.linalg.eigvalsh(cat @ np.transpose(cat, (0, 2, 1)))[:, -1].max(), 0.0)))
    E = 0.5 * kappa * np.einsum("jlm,l,m->j", K_M, widths, widths)
    if rho >= RHO_LIMIT:
        inf = math.inf
        return MassCell(centre, widths, W, rho, inf, np.full(n, inf), A, B, E, top, inf)
    return MassCell(centre, widths, W, rho, float(np.linalg.eigvalsh(M)[-1]) * (1.0 + rho),
                    np.diag(np.linalg.inv(M)) / (1.0 - rho), A, B, E, top,
                    (top + float(np.linalg.norm(E))) / (1.0 - rho))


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
    model, data = robot.model, robot.model.createData()

    def nominal(q: np.ndarray) -> np.ndarray:
        return full_mass_matrix(model, data, q)

    yd, slack = tube.points()
    Q = np.array([robot.q_from_coordinates(y) for y in yd])
    dep = _dependent_joints(robot)
    if not dep:  # M̂ does not depend on q
        M = nominal(Q[0])
        return MassTubeBounds(float(math.sqrt(np.linalg.eigvalsh(M)[-1])), np.diag(np.linalg.inv(M)).copy(), 0.0, 0.0,
                              1, half_width, tube, time.perf_counter() - start)
    d = len(dep)
    anchor = Q[len(Q) // 2].copy()
    L_a = np.linalg.cholesky(nominal(anchor))
    K_M = nominal_triples(nominal, dep, anchor, _inverse_factor(nominal(anchor)))
    lattice = (Q[:, dep], tube.width + slack, anchor[dep], half_width)
    ranges, group = _lattice_ranges(*lattice)
    one_box = int(np.max(np.prod(ranges[:, d:] - ranges[:, :d] + 1, axis=1)))
    if one_box > max_cells:
        raise IdentificationError(
            f"the M̂ bounds over the tube {tube.describe()} would need at least {one_box} cells of half-width "
            f"{half_width:.2g} rad (more than max_cells = {max_cells}): pass a narrower tube or a wider half_width")
    centres, widths = _lattice_cover(*lattice, ranges, group)
    if len(centres) > max_cells:
        raise IdentificationError(
            f"the M̂ bounds over the tube {tube.describe()} would need {len(centres)} cells of half-width "
            f"{half_width:.2g} rad (more than max_cells = {max_cells}): pass a narrower tube or a wider half_width")
    vertices = np.array(np.meshgrid(*([[-1.0, 1.0]] * d), indexing="ij")).reshape(d, -1).T
    lam, minv, ell_W, rho_max = 0.0, np.zeros(robot.nv), 0.0, 0.0
    for c_dep, w in zip(centres, widths):
        centre = anchor.copy()
        centre[dep] = c_dep
        cell = _cell(nominal, dep, centre, w, vertices, L_a, K_M)
        if not math.isfinite(cell.lam_max):
            raise IdentificationError(
                f"the cell of half-width {half_width:g} rad around q = {np.round(centre, 3).tolist()} is too wide for "
                f"M̂'s variation (‖L⁻¹M̂L⁻ᵀ − I‖ bound {cell.rho:.3g} ≥ {RHO_LIMIT}); pass a smaller half_width")
        lam, ell_W, rho_max = max(lam, cell.lam_max), max(ell_W, cell.ell_W), max(rho_max, cell.rho)
        np.maximum(minv, cell.minv, out=minv)
    out = MassTubeBounds(float(math.sqrt(lam)), minv, float(ell_W), float(rho_max), len(centres), half_width, tube,
                         time.perf_counter() - start)
    logger.info("%s in %.1f s", out.describe(), out.seconds)
    return out

