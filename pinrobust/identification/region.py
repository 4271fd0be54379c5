"""``r0`` proven over the configurations a controller visits: a tube around its reference (Proposition 4
of docs/identification.md).

Proposition 2 (:meth:`ParameterSet.r0_at <.confidence_set.ParameterSet.r0_at>`) bounds
``‖L⁻¹ΔM(q)L⁻ᵀ‖`` over the confidence ellipsoid at one configuration. Here that bound is extended,
with a proof, to every configuration of a **tube** ``𝒬 = {q : |q − yd(t)|∞ ≤ w for some t ∈ [0, T]}``:

* ``𝒬`` is covered by the cells (boxes of half-width ``η``) of a lattice in the joints ``M`` depends on
  (a root joint's angle rotates the whole subtree rigidly, so ``M`` does not depend on it): every cell
  that meets the box of half-width ``w`` (plus the reference's motion between samples) about a sample;
* in a cell with centre ``q_g``, whitened by ``W = L(q_g)⁻¹``, the form ``D(q) = W ΔM(q) Wᵀ`` is expanded
  to first order and ``R(q) = W M̂(q) Wᵀ`` to second order, with exact derivatives at ``q_g``; the
  first-order parts are convex in the offset, so their largest norms over the box are at its vertices,
  where Proposition 2 bounds them over the ellipsoid;
* the remainders are bounded for every ``q``: ``M`` is a trigonometric polynomial of degree ≤ 2 in each
  revolute angle, so its Fourier coefficients are exact from a ``5^d`` grid and bound every second
  (``ΔM``) and third (``M̂``) derivative;
* ``‖L⁻¹ΔM(q)L⁻ᵀ‖ = ‖R^{-1/2} D R^{-1/2}‖ ≤ ‖D‖ / (1 − ‖R − I‖)``.

A guarantee computed with this ``r0`` holds for a run whose error bound stays inside the tube
(:meth:`ConfigurationTube.admits`): the first exit would need ``|e_i| = w`` while the theorem, valid
up to that time, bounds ``|e_i|`` below ``w``.
"""

from __future__ import annotations

import heapq
import itertools
import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
import scipy.linalg as sla

from .._validation import count, positive_number, real_number
from ..exceptions import IdentificationError, InvalidParameterError
from ..robot import Robot
from ..robot.checks import full_mass_matrix

__all__ = ["ConfigurationTube", "RegionProof", "TubeProver", "CellBound", "prove_r0_over"]

logger = logging.getLogger(__name__)

#: Trigonometric degree of ``M(q)`` in each revolute angle: body twists are linear in (cos φ, sin φ) of each
#: joint they are carried across, and ``M`` is quadratic in them.
DEGREE = 2
#: Grid points per angle that make the Fourier coefficients of a degree-2 trigonometric polynomial exact.
NODES = 2 * DEGREE + 1
#: Largest ``5^d · n² · (1 + p)`` the exact expansion may hold (doubles): 7 dependent joints would need 5× more
#: than the Panda's 6.
EXPANSION_BUDGET = 6e8
#: Largest third-order part ``η³ K_M / 6`` of the bound on ``‖R − I‖`` (in the anchor's frame) the lattice's
#: half-width ``η`` may give: beyond it every cell's bound is infinite unless its frame shrinks the constants.
RHO_REMAINDER = 0.5
#: The angles of the exact expansion, and the weights that give ``f'(0)`` from ``f`` at them for a degree-2
#: trigonometric polynomial: ``f'(0) = b1 + 2 b2 = (2/5) Σ_k (sin θ_k + 2 sin 2θ_k) f(θ_k)``.
NODE_ANGLES = 2 * np.pi * np.arange(NODES) / NODES
DERIVATIVE_WEIGHTS = (2.0 / NODES) * (np.sin(NODE_ANGLES) + 2.0 * np.sin(2.0 * NODE_ANGLES))
#: ... and ``f''(0) = −a1 − 4 a2 = −(2/5) Σ_k (cos θ_k + 4 cos 2θ_k) f(θ_k)``.
SECOND_DERIVATIVE_WEIGHTS = -(2.0 / NODES) * (np.cos(NODE_ANGLES) + 4.0 * np.cos(2.0 * NODE_ANGLES))


@dataclass(frozen=True)
class ConfigurationTube:
    """The configurations within ``width`` of a reference, joint by joint: ``|q_i − yd_i(t)| ≤ w``.

    Args:
        reference: A joint-space reference (its ``yd`` are joint coordinates).
        duration: The time span ``[0, T]`` [s] it covers.
        width: ``w`` [rad], per joint.
        samples: Reference samples used to cover the tube (default: one per 5 ms, at least 200). Between
            samples the cover is proven from the reference's ``acceleration_bound()``; a reference without
            one is assumed to move at most the spacing times its largest sampled speed (:meth:`points`).
    """

    reference: object
    duration: float
    width: float = 0.1
    samples: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "duration", real_number("duration", self.duration, "the time span [s]"))
        if self.duration < 0:
            raise InvalidParameterError(f"duration must be ≥ 0 [s], got {self.duration}")
        object.__setattr__(self, "width", positive_number("width", self.width, "the tube's half-width per joint [rad]"))
        samples = self.samples or max(200, int(math.ceil(self.duration / 5e-3)) + 1)
        object.__setattr__(self, "samples", count("samples", samples, "reference samples", minimum=2))

    def points(self) -> tuple[np.ndarray, float]:
        """Reference samples ``(K, size)`` and the slack ``η_s`` [rad] every ``yd(t)``, ``t ∈ [0, T]``, is within of one.

        With the reference's :meth:`~pinrobust.references.Reference.acceleration_bound` ``ā`` the slack is
        proven: ``|yd(t) − yd(t_k)| ≤ |ẏd(t_k)| τ + ½ ā τ²`` for ``|t − t_k| ≤ τ = Δt/2``. Without one it is
        ``Δt`` times the largest sampled speed (twice the distance to the nearer sample at that speed): an
        assumption about the reference, which :attr:`assumed_between_samples` reports.

        Raises:
            InvalidParameterError: a sample of the reference is not finite.
        """
        ts = np.linspace(0.0, self.duration, self.samples)
        yd, vd = [], []
        for t in ts:
            y, v, _ = self.reference(float(t))
            y, v = np.asarray(y, dtype=float), np.asarray(v, dtype=float)
            if not (np.all(np.isfinite(y)) and np.all(np.isfinite(v))):
                raise InvalidParameterError(
                    f"the reference is not finite at t = {t:.6g} s (yd = {y.tolist()}, ẏd = {v.tolist()}); a tube "
                    f"needs a finite reference on [0, {self.duration:g}] s")
            yd.append(y)
            vd.append(np.abs(v))
        step = ts[1] - ts[0]
        tau = 0.5 * step
        bound = self.reference.acceleration_bound()
        if bound is None:
            return np.array(yd), float(np.max(vd)) * step
        return np.array(yd), float(np.max(np.array(vd) * tau + 0.5 * np.asarray(bound, dtype=float) * tau**2))

    @property
    def assumed_between_samples(self) -> bool:
        """True when the reference gives no acceleration bound, so the cover between samples is assumed."""
        return self.reference.acceleration_bound() is None

    def admits(self, guarantee) -> bool:
        """A Theorem 2.1 :class:`~pinrobust.Guarantee` keeps every joint strictly inside the tube on ``[t0, T]``.

        Its bounds decrease with time, so their values at ``t0`` are their suprema: ``|e_i(t)| ≤
        min(|e(t)| bound (2.24), θ_i |v(t)| (Remark 3.2))`` at ``t0`` must be ``< w``, and ``t0`` must lie in
        ``[0, T]``. The guarantee must be that of a law built on this tube's ``r0`` (``bounds(region=tube)``)
        and this reference: a Guarantee does not record either, so that is the caller's part.
        """
        if not 0.0 <= guarantee.t0 <= self.duration:
            return False
        t0 = np.array([guarantee.t0])
        per_joint = np.minimum(guarantee.bound(t0)[0], guarantee.component_bounds(t0)[0])
        return bool(np.all(per_joint < self.width))

    def describe(self) -> str:
        text = f"|q − yd(t)|∞ ≤ {self.width:g} rad for t ∈ [0, {self.duration:g}] s"
        if self.assumed_between_samples:
            text += (f" (the reference has no acceleration bound: between its {self.samples} samples it is assumed "
                     f"to move at most the sample spacing times its largest sampled speed)")
        return text


@dataclass(frozen=True)
class RegionProof:
    """``r0`` proven over a :class:`ConfigurationTube`.

    Attributes:
        r0: The proven bound, the largest over the cells.
        tube: The region.
        cells: How many cells cover it.
        half_width: The lattice's half-width ``η`` [rad], halved for each split of the finest cell (cells at the
            tube's edge are clipped to it, so they may be narrower in some joints).
        largest_centre: The largest per-configuration bound (Proposition 2) at a cell's centre: what
            ``r0`` would be with no proof between centres; ``r0 − largest_centre`` is what the proof costs.
        worst: The centre of the cell that sets ``r0``.
        seconds: Time the proof took.
        joints: ``idx_q`` of the joints the cells are boxes in (the others do not change ``M``).
        centres: The cells' centres in those joints, ``(cells, len(joints))``.
        half_widths: Their half-widths [rad] per joint, ``(cells, len(joints))``.
    """

    r0: float
    tube: ConfigurationTube
    cells: int
    half_width: float
    largest_centre: float
    worst: np.ndarray
    seconds: float
    joints: tuple = ()
    centres: np.ndarray = field(default_factory=lambda: np.empty((0, 0)), repr=False, compare=False)
    half_widths: np.ndarray = field(default_factory=lambda: np.empty((0, 0)), repr=False, compare=False)

    def covers(self, q: np.ndarray) -> bool:
        """``q`` lies in one of the proof's cells."""
        if not self.joints:
            return True
        x = np.asarray(q, dtype=float)[list(self.joints)]
        inside = np.all(np.abs(self.centres - x) <= self.half_widths * (1 + 1e-12), axis=1)
        return bool(np.any(inside))

    def describe(self) -> str:
        return (f"r0 = {self.r0:.3g} proven over the tube {self.tube.describe()} ({self.cells} cells of half-width "
                f"≤ {self.half_width:g} rad; largest value at a cell centre {self.largest_centre:.3g})")


class _MassForms:
    """``ΔM(q; δβ)`` as an ``(n, n, p_r)`` tensor (column ``i`` of ``M``, per rigid base parameter) and ``M̂(q)``."""

    def __init__(self, parameter_set, robot: Robot):
        base = parameter_set.base
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.rows, _ = parameter_set._rigid()
        self.columns = [int(base.independent[r]) for r in self.rows]  # rigid regressor columns of the rows
        self.n = robot.nv
        self.zero = np.zeros(self.n)
        self.unit = np.eye(self.n)

    def delta(self, q: np.ndarray) -> np.ndarray:
        Y0 = pin.computeJointTorqueRegressor(self.model, self.data, q, self.zero, self.zero)[:, self.columns]
        out = np.empty((self.n, self.n, len(self.columns)))
        for i in range(self.n):
            out[:, i, :] = pin.computeJointTorqueRegressor(self.model, self.data, q, self.zero, self.unit[i])[
                :, self.columns] - Y0
        return out

    def nominal(self, q: np.ndarray) -> np.ndarray:
        return full_mass_matrix(self.model, self.data, q)


def _whiten(W: np.ndarray, A: np.ndarray) -> np.ndarray:
    """``vec(W A(δβ) Wᵀ)`` as an ``(n², p)`` map, for ``A`` an ``(n, n, p)`` tensor (``δβ ↦ A(δβ)``)."""
    n = W.shape[0]
    return np.einsum("ab,bip,ji->ajp", W, A, W).reshape(n * n, -1)


def _inverse_factor(M: np.ndarray) -> np.ndarray:
    """``W = L⁻¹`` for ``M = L Lᵀ`` (lower Cholesky)."""
    return sla.solve_triangular(np.linalg.cholesky(M), np.eye(M.shape[0]), lower=True)


def _dependent_joints(robot: Robot) -> list[int]:
    """``idx_q`` of the joints ``M`` depends on (parent not the universe); each must be a 1-dof revolute."""
    from .confidence_set import _revolute

    model = robot.model
    out = []
    for j in range(1, model.njoints):
        if model.parents[j] == 0:
            if model.joints[j].nv != 1:  # a rotation's Euler-rate coordinates do change M
                raise IdentificationError(
                    f"the proof over a tube needs one-degree-of-freedom joints; root joint {model.names[j]!r} is "
                    f"{model.joints[j].shortname()}")
            continue
        if not _revolute(model.joints[j]):
            raise IdentificationError(
                f"the proof over a tube needs revolute joints (M is then a trigonometric polynomial of each angle); "
                f"joint {model.names[j]!r} is {model.joints[j].shortname()}: use bounds(configurations=...) "
                f"(estimated) or the proof for every configuration")
        out.append(model.joints[j].idx_q)
    return out


def _fourier(sample, dep: list[int], anchor: np.ndarray, width: int, what: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact Fourier coefficients of a degree-2 trigonometric polynomial in the angles ``dep`` (the other joints at
    ``anchor``): ``sample(q)`` is a vector of ``width`` numbers. Returns the frequencies ``m`` (``(K, d)``, the half
    ``m_d ≥ 0`` of the spectrum), their weights (1 for ``m_d = 0``, else 2: ``m`` and ``−m`` are conjugates, of equal
    norms) and the coefficients ``(K, width)``. Exactness is checked at a random angle.

    Raises:
        IdentificationError: the budget is exceeded, or ``sample`` is not of degree ≤ 2 (the check fails).
    """
    d = len(dep)
    if NODES**d * width > EXPANSION_BUDGET:
        raise IdentificationError(
            f"the proof over a tube expands {what} over {NODES}^{d} configurations ({d} joints M depends on) with "
            f"{width} numbers each: more than this machine's budget of {EXPANSION_BUDGET:.0e}; use "
            f"bounds(configurations=...) (estimated) or the proof for every configuration")
    grid = np.empty((NODES,) * d + (width,))
    q = anchor.copy()
    for idx in itertools.product(range(NODES), repeat=d):
        q[dep] = NODE_ANGLES[list(idx)]
        grid[idx] = sample(q)
    # real FFT over the angles: the last axis keeps m_d ∈ {0, 1, 2}
    F = np.fft.rfftn(grid, axes=range(d)) / NODES**d
    freq = np.array([0, 1, 2, -2, -1])
    m = np.array(list(itertools.product(*([freq] * (d - 1) + [np.array([0, 1, 2])]))))
    weight = np.where(m[:, -1] == 0, 1.0, 2.0)
    F = F.reshape(len(m), width)
    # exactness: rebuild at a random configuration from the coefficients; the m_d = 0 terms count once, the others
    # twice: Re(·) of the doubled half is the full (real) sum
    rng = np.random.default_rng(12345)
    qr = anchor.copy()
    qr[dep] = rng.uniform(-np.pi, np.pi, d)
    direct, full = sample(qr), np.real((weight * np.exp(1j * (m @ qr[dep]))) @ F)
    if not np.allclose(full, direct, rtol=1e-8, atol=1e-10 * max(np.abs(direct).max(), 1e-300)):
        raise IdentificationError(
            f"{what} is not a degree-2 trigonometric polynomial of the joint angles on this robot (Fourier check "
            f"failed by {np.abs(full - direct).max():.3g}); the proof over a tube does not apply")
    return m, weight, F


def nominal_triples(nominal, dep: list[int], anchor: np.ndarray, W: np.ndarray) -> np.ndarray:
    """``K_M[j, k, l] = Σ_m |m_j m_k m_l| ‖W M̂_m Wᵀ‖ ≥ sup_q ‖W ∂_j∂_k∂_l M̂(q) Wᵀ‖`` for the joints ``dep``, ``(d, d, d)``,
    from the exact Fourier coefficients ``M̂_m`` of ``nominal(q)`` (the full ``n × n`` mass matrix)."""
    n = W.shape[0]
    m, weight, Fm = _fourier(lambda q: (W @ nominal(q) @ W.T).ravel(), dep, anchor, n * n, "M̂(q)")
    nm = np.linalg.norm(Fm.reshape(len(m), n, n), 2, axis=(1, 2))
    a = np.abs(m).astype(float)
    return np.einsum("m,mj,mk,ml->jkl", weight * nm, a, a, a)


def angle_derivatives(f, q: np.ndarray, dep: list[int]) -> list[np.ndarray]:
    """Exact ``∂_j f(q)`` for the joints ``dep`` of an array-valued ``f`` of degree ≤ 2 in each angle (``M̂``, ``ΔM``'s
    forms, a body's bias torque): five angles per joint, ``f'(0) = Σ_k w_k f(2πk/5)``."""
    out = []
    for j in dep:
        acc = 0.0
        for w, t in zip(DERIVATIVE_WEIGHTS[1:], NODE_ANGLES[1:]):  # the weight at angle 0 is 0
            qq = q.copy()
            qq[j] += t
            acc = acc + w * f(qq)
        out.append(acc)
    return out


def angle_hessian(nominal, q: np.ndarray, dep: list[int]) -> np.ndarray:
    """Exact ``∂_j∂_l M̂(q)``, ``(d, d, n, n)`` for the joints ``dep``: the rule of :func:`angle_derivatives` and
    ``f''(0) = Σ_k w''_k f(2πk/5)`` along each angle (exact: ``M̂`` has degree 2 in each angle separately)."""
    n = nominal(q).shape[0]
    out = np.empty((len(dep), len(dep), n, n))
    for a, j in enumerate(dep):
        h = 0.0
        for w, t in zip(SECOND_DERIVATIVE_WEIGHTS, NODE_ANGLES):
            qq = q.copy()
            qq[j] += t
            h = h + w * nominal(qq)
        out[a, a] = h
        for b in range(a + 1, len(dep)):
            h = 0.0
            for wj, tj in zip(DERIVATIVE_WEIGHTS[1:], NODE_ANGLES[1:]):
                for wl, tl in zip(DERIVATIVE_WEIGHTS[1:], NODE_ANGLES[1:]):
                    qq = q.copy()
                    qq[j] += tj
                    qq[dep[b]] += tl
                    h = h + (wj * wl) * nominal(qq)
            out[a, b] = out[b, a] = h
    return out


def _expansion_constants(forms: _MassForms, dep: list[int], anchor: np.ndarray, c: np.ndarray, S: np.ndarray,
                         chi: float, W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bounds valid at every ``q``, per pair and triple of dependent joints: ``K_Δ[j, l] ≥ sup ‖W ∂_j∂_l ΔM(q) Wᵀ‖``
    over the ellipsoid, ``(d, d)``, and ``K_M[j, k, l] ≥ sup ‖W ∂_j∂_k∂_l M̂(q) Wᵀ‖``, ``(d, d, d)``.

    On the grid of ``5`` angles per dependent joint the samples determine the Fourier coefficients
    ``X_m`` (``m ∈ {−2..2}^d``) exactly (:func:`_fourier`); ``‖∂_j∂_l X‖ ≤ Σ_m |m_j m_l| ‖W X_m Wᵀ‖`` (likewise for
    three joints, :func:`nominal_triples`), and for ``ΔM`` ``sup_δβ ‖W X_m(δβ) Wᵀ‖ ≤ ‖W X_m(c) Wᵀ‖ + χ ‖G_m S‖₂``.
    """
    n = forms.n

    def sample(q: np.ndarray) -> np.ndarray:
        """The ellipsoid's data ``[B c, vec(B S)]`` of ``B = vec(W ΔM Wᵀ)`` at ``q``."""
        B = _whiten(W, forms.delta(q))
        return np.concatenate([B @ c, (B @ S).ravel()])

    m, weight, F = _fourier(sample, dep, anchor, n * n * (1 + S.shape[1]), "M(q)")
    nd = (np.linalg.norm(F[:, : n * n].reshape(len(m), n, n), 2, axis=(1, 2))
          + chi * np.linalg.norm(F[:, n * n:].reshape(len(m), n * n, S.shape[1]), 2, axis=(1, 2)))
    a = np.abs(m).astype(float)
    return np.einsum("m,mj,ml->jl", weight * nd, a, a), nominal_triples(forms.nominal, dep, anchor, W)


@dataclass(frozen=True)
class FrameDrift:
    """How far ``R(q) = W M̂(q) Wᵀ`` (``W = L(q_g)⁻¹``) moves from ``I`` over a box about ``q_g``: ``‖R(q) − I‖ ≤ rho``.

    ``rho = rho1 + second + third``: the first-order part's largest norm over the box (at a vertex: it is convex in
    the offset; with ``R(q_g) − I``, rounding only), the exact Hessian's quadratic term, and the third-order
    remainder from the torus-wide constants ``K_M`` moved to this frame by ``κ = ‖W L_a‖²``.
    """

    rho1: float
    second: float
    third: float
    first_terms: np.ndarray  #: ``η_j W ∂_jM̂(q_g) Wᵀ``, ``(d, n, n)``
    hessian_norms: np.ndarray  #: ``‖W ∂_j∂_l M̂(q_g) Wᵀ‖``, ``(d, d)``

    @property
    def rho(self) -> float:
        return self.rho1 + self.second + self.third


def frame_drift(W: np.ndarray, M: np.ndarray, dM: list, hessian: np.ndarray, widths: np.ndarray, vertices: np.ndarray,
                kappa: float, K_M: np.ndarray) -> FrameDrift:
    """:class:`FrameDrift` of the box with half-widths ``widths`` about ``q_g`` (``M = M̂(q_g)``, ``dM``, ``hessian``
    its exact derivatives there, ``vertices`` the sign patterns ``{±1}^d``)."""
    n = M.shape[0]
    Rj = np.array([e * (W @ m @ W.T) for e, m in zip(widths, dM)])
    Mg = W @ M @ W.T - np.eye(n)  # ‖R(q_g) − I‖: rounding only (~1e-15), counted
    rho1 = float(np.abs(np.linalg.eigvalsh(np.tensordot(vertices, Rj, 1) + 0.5 * (Mg + Mg.T))).max())
    H = np.linalg.norm(np.einsum("ab,jlbc,dc->jlad", W, hessian, W), 2, axis=(2, 3))
    second = 0.5 * float(widths @ H @ widths)
    third = kappa * float(np.einsum("jkl,j,k,l->", K_M, widths, widths, widths)) / 6.0
    return FrameDrift(rho1, second, third, Rj, H)


@dataclass(frozen=True)
class CellBound:
    """The parts of one cell's bound (half-widths ``η_j`` [rad] about ``centre``), each an inequality of the proof.

    ``bound = (first + ½ κ Σ_jl η_j η_l K_Δ[j, l]) / (1 − rho)`` with
    ``rho = rho1 + ½ Σ_jl η_j η_l ‖W ∂_j∂_l M̂(q_g) Wᵀ‖ + (κ/6) Σ_jkl η_j η_k η_l K_M[j, k, l]``; ``inf`` when ``rho ≥ ½``.
    """

    centre: np.ndarray
    widths: np.ndarray  #: the half-widths ``η_j`` [rad]
    at_centre: float  #: Proposition 2 at the centre
    first: float  #: max over the box's vertices of Proposition 2 for the first-order form ``D0 + Σ δ_j ∂_jD``
    rho1: float  #: max over the vertices of ``‖Σ δ_j ∂_jR‖``
    kappa: float  #: ``‖W L_a‖²``: the anchor frame's constants in this cell's frame
    remainder_delta: float  #: ``½ κ Σ_jl η_j η_l K_Δ[j, l]``
    second_nominal: float  #: ``½ Σ_jl η_j η_l ‖W ∂_j∂_l M̂(q_g) Wᵀ‖``: the exact Hessian at the centre
    third_nominal: float  #: ``(κ/6) Σ_jkl η_j η_k η_l K_M[j, k, l]``
    share: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)  #: each joint's part of the excess (split guide)

    @property
    def eta(self) -> float:
        """The largest half-width ``max_j η_j`` [rad]."""
        return float(np.max(self.widths))

    @property
    def remainder_nominal(self) -> float:
        """Bound on ``‖W [M̂(q) − M̂(q_g) − Σ_j δ_j ∂_jM̂(q_g)] Wᵀ‖`` in the cell."""
        return self.second_nominal + self.third_nominal

    @property
    def rho(self) -> float:
        return self.rho1 + self.remainder_nominal

    @property
    def bound(self) -> float:
        if self.rho >= 0.5:
            return math.inf
        return (self.first + self.remainder_delta) / (1.0 - self.rho)


class TubeProver:
    """The pieces of the proof for one set and robot: the expansion constants (once), then cells.

    Args:
        parameter_set: The confidence set (:class:`~.confidence_set.ParameterSet`).
        robot: The controller's model (its inertias are the set's ``controller_pi``).
        anchor: The configuration whose whitening ``W_a = L(q_a)⁻¹`` the constants are computed in.

    Attributes:
        dependent: ``idx_q`` of the joints ``M`` depends on.
        K_delta_pairs: ``K_Δ[j, l] = Σ_m |m_j m_l| sup_δβ ‖W_a ΔM_m Wₐᵀ‖ ≥ sup_q ‖W_a ∂_j∂_l ΔM Wₐᵀ‖``, ``(d, d)``.
        K_nominal_triples: ``K_M[j, k, l] = Σ_m |m_j m_k m_l| ‖W_a M̂_m Wₐᵀ‖ ≥ sup_q ‖W_a ∂_j∂_k∂_l M̂ Wₐᵀ‖``.
        K_delta, K_nominal: Their sums (the constants for a cube, ``η_j = η``).
    """

    def __init__(self, parameter_set, robot: Robot, anchor: np.ndarray):
        self.forms = _MassForms(parameter_set, robot)
        self.dependent = _dependent_joints(robot)
        rows = self.forms.rows
        self.c = parameter_set.offset[rows]
        self.S = parameter_set._sqrt[rows]
        self.chi = parameter_set.radius
        self.anchor = np.array(anchor, dtype=float)
        self.L_anchor = np.linalg.cholesky(self.forms.nominal(self.anchor))
        n = self.forms.n
        self.W_anchor = sla.solve_triangular(self.L_anchor, np.eye(n), lower=True)
        self.K_delta_pairs, self.K_nominal_triples = _expansion_constants(
            self.forms, self.dependent, self.anchor, self.c, self.S, self.chi, self.W_anchor)
        self.K_delta = float(self.K_delta_pairs.sum())
        self.K_nominal = float(self.K_nominal_triples.sum())
        self.vertices = np.array(list(itertools.product((-1.0, 1.0), repeat=len(self.dependent))))
        # vec(X) of a symmetric X by its upper triangle, off-diagonal entries × √2: the same Frobenius norms with
        # n(n+1)/2 rows instead of n² (the ellipsoid's norms are then 3× cheaper)
        upper = np.triu_indices(n)
        self._upper = upper[0] * n + upper[1]
        self._upper_weight = np.where(upper[0] == upper[1], 1.0, math.sqrt(2.0))[:, None]
        logger.debug("tube proof: expansion constants %.3g (ΔM, second order), %.3g (M̂, third order)",
                     self.K_delta, self.K_nominal)

    def whitening(self, q: np.ndarray) -> np.ndarray:
        """``W = L(q)⁻¹``."""
        return _inverse_factor(self.forms.nominal(q))

    def derivatives(self, q: np.ndarray) -> tuple[list, list]:
        """Exact ``∂_j ΔM`` (``(n, n, p_r)`` each) and ``∂_j M̂`` at ``q`` for the dependent joints: from five angles
        per joint, exact for a degree-2 trigonometric polynomial (``f'(0) = Σ_k w_k f(2πk/5)``)."""
        return (angle_derivatives(self.forms.delta, q, self.dependent),
                angle_derivatives(self.forms.nominal, q, self.dependent))

    def hessian(self, q: np.ndarray) -> np.ndarray:
        """Exact ``∂_j∂_l M̂(q)``, ``(d, d, n, n)`` for the dependent joints (:func:`angle_hessian`)."""
        return angle_hessian(self.forms.nominal, q, self.dependent)

    def cell(self, centre: np.ndarray, eta) -> CellBound:
        """The bound over the box ``|q_j − centre_j| ≤ η_j`` (dependent joints; the others do not matter); ``eta`` is one
        half-width [rad] for every joint or one per dependent joint."""
        n, c, S, chi = self.forms.n, self.c, self.S, self.chi
        widths = np.broadcast_to(np.asarray(eta, dtype=float), (len(self.dependent),))
        if not np.all(widths >= 0):
            raise InvalidParameterError(f"a cell's half-widths must be ≥ 0 [rad], got {widths.tolist()}")
        M = self.forms.nominal(centre)
        W = _inverse_factor(M)
        kappa = float(np.linalg.norm(W @ self.L_anchor, 2) ** 2)  # ‖W X Wᵀ‖ ≤ κ ‖W_a X Wₐᵀ‖
        B0 = _whiten(W, self.forms.delta(centre))
        dA, dM = self.derivatives(centre)
        Bj = np.array([e * _whiten(W, a) for e, a in zip(widths, dA)])
        drift = frame_drift(W, M, dM, self.hessian(centre), widths, self.vertices, kappa, self.K_nominal_triples)
        Rj, H = drift.first_terms, drift.hessian_norms
        B0c, B0S = B0 @ c, (B0[self._upper] @ S) * self._upper_weight
        Bjc, BjS = Bj @ c, (Bj[:, self._upper] @ S) * self._upper_weight
        # both norms are convex in the offset: their maxima over the box are at its vertices (all at once)
        V = self.vertices
        Cv = (B0c[None, :] + V @ Bjc).reshape(len(V), n, n)
        Cv = 0.5 * (Cv + np.transpose(Cv, (0, 2, 1)))
        ellipsoid = _largest_singular_values(B0S[None] + np.tensordot(V, BjS, 1))
        first = float(np.max(np.abs(np.linalg.eigvalsh(Cv)).max(axis=1) + chi * ellipsoid))
        at_centre = _spectral(B0c, n) + chi * float(np.linalg.norm(B0S, 2))
        # Taylor, ΔM: ‖X(q_g + δ) − X(q_g) − ∇X·δ‖ ≤ ½ Σ_jl |δ_j||δ_l| sup‖∂_j∂_l X‖ ≤ ½ Σ_jl η_j η_l K_Δ[j, l];
        # M̂: the second-order term with the exact Hessian at q_g, the third-order remainder
        # (1/6) Σ_jkl η_j η_k η_l K_M[j, k, l]; both K from the coefficients, moved to this frame by κ
        remainder_delta = 0.5 * kappa * float(widths @ self.K_delta_pairs @ widths)
        # which joint to split: each joint's share of the bound's growth from the centre (first-order parts of
        # ‖D‖ and ‖R − I‖, and its terms of the remainders), a heuristic: any split gives a valid cover
        share = (np.array([_spectral(b, n) for b in Bjc]) + chi * np.linalg.norm(BjS, 2, axis=(1, 2))
                 + kappa * widths * (self.K_delta_pairs @ widths)
                 + at_centre * (np.linalg.norm(Rj, 2, axis=(1, 2)) + widths * (H @ widths)
                                + kappa * widths * np.einsum("jkl,k,l->j", self.K_nominal_triples, widths, widths) / 2))
        return CellBound(np.array(centre, dtype=float), widths.copy(), at_centre, first, drift.rho1, kappa,
                         remainder_delta, drift.second, drift.third, share)


def _largest_singular_values(A: np.ndarray) -> np.ndarray:
    """``‖A_k‖₂`` for a stack ``(K, a, b)``: the square root of the largest eigenvalue of the smaller Gram matrix
    (twice as fast as the batched SVD ``np.linalg.norm(A, 2, axis=(1, 2))``, the same to rounding)."""
    G = A @ np.transpose(A, (0, 2, 1)) if A.shape[1] <= A.shape[2] else np.transpose(A, (0, 2, 1)) @ A
    return np.sqrt(np.maximum(np.linalg.eigvalsh(G)[:, -1], 0.0))


def _spectral(vec_form: np.ndarray, n: int) -> float:
    """Spectral norm of the symmetric part of an ``n × n`` form given as a vector (``‖·‖`` of a symmetric form)."""
    C = vec_form.reshape(n, n)
    return float(np.abs(np.linalg.eigvalsh(0.5 * (C + C.T))).max())


def _lattice_ranges(samples: np.ndarray, radius: float, origin: np.ndarray, eta: float) -> tuple[np.ndarray, np.ndarray]:
    """The index ranges ``[lo, hi]`` (per joint, ``(R, 2d)``) of the cells of the lattice ``origin + 2η k`` (``k``
    integer, half-width ``η``) that meet the box of half-width ``radius`` about each of ``samples`` (``(K, d)``),
    without repeats, and which range each sample has."""
    lo = np.ceil((samples - radius - origin - eta) / (2 * eta)).astype(np.int64)
    hi = np.floor((samples + radius - origin + eta) / (2 * eta)).astype(np.int64)
    ranges, group = np.unique(np.concatenate([lo, hi], axis=1), axis=0, return_inverse=True)
    return ranges, group.ravel()


def _lattice_cover(samples: np.ndarray, radius: float, origin: np.ndarray, eta: float,
                   ranges: np.ndarray, group: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Boxes covering the union of the boxes of half-width ``radius`` about ``samples`` (``(K, d)``): each cell of the
    lattice ``origin + 2η k`` (``k`` integer, half-width ``η``) that meets one, clipped to the bounding box of the
    sample boxes it meets. ``ranges`` and ``group`` are :func:`_lattice_ranges` of the same arguments. Returns the
    boxes' centres and half-widths, ``(cells, d)`` each.

    A point of the union lies in some sample box and in a lattice cell, which meets that box: so it lies in the
    cell's clipped box."""
    d = samples.shape[1]
    box: dict = {}  # lattice index -> [lower, upper] of the sample boxes that meet its cell
    for g, row in enumerate(ranges):  # samples with the same cells: one pass for all of them
        members = samples[group == g]
        low, high = members.min(axis=0) - radius, members.max(axis=0) + radius
        for k in itertools.product(*(range(int(row[j]), int(row[d + j]) + 1) for j in range(d))):
            if k in box:
                np.minimum(box[k][0], low, out=box[k][0])
                np.maximum(box[k][1], high, out=box[k][1])
            else:
                box[k] = [low.copy(), high.copy()]
    keys = sorted(box)
    centre = origin + 2 * eta * np.array(keys, dtype=float).reshape(-1, d)
    low = np.maximum(centre - eta, np.array([box[k][0] for k in keys]).reshape(-1, d))
    high = np.minimum(centre + eta, np.array([box[k][1] for k in keys]).reshape(-1, d))
    return 0.5 * (low + high), 0.5 * np.maximum(high - low, 0.0)  # ≥ 0 against rounding where a box only touches


def _widest(prover: "TubeProver") -> float:
    """The half-width at which ``η³ K_M / 6 = RHO_REMAINDER`` (``K_M`` summed over the joints)."""
    return (6.0 * RHO_REMAINDER / prover.K_nominal) ** (1.0 / 3.0) if prover.K_nominal > 0 else math.inf


def prove_r0_over(parameter_set, robot: Robot, tube: ConfigurationTube, half_width: float = 0.05,
                  max_splits: int = 2, split_tolerance: float = 0.25, max_cells: int = 12000) -> RegionProof:
    """``r0`` proven at every configuration of ``tube`` for every plant in ``parameter_set``.

    Args:
        parameter_set: The confidence set (:class:`~.confidence_set.ParameterSet`).
        robot: The controller's model (its inertias are the set's ``controller_pi``).
        tube: The region.
        half_width: ``η`` [rad] of the lattice of covering cells. Best first, the cell that sets ``r0`` is split
            in two across the joint with the largest share of its bound's excess while that bound fails
            (``‖R − I‖ ≥ 0.5``) or exceeds the largest per-configuration bound at any centre by more than
            ``split_tolerance`` (relative), each joint of a cell at most ``max_splits`` times, within
            ``max_cells`` cell evaluations in all: the proof spends its work where the bound is loose (on the
            Panda's wrist), and every leaf is proven.
        max_splits: See ``half_width``.
        split_tolerance: See ``half_width``.
        max_cells: See ``half_width``.

    Raises:
        IdentificationError: a joint ``M`` depends on is not revolute, the expansion is too large, the cells
            the tube needs are more than ``max_cells``, ``half_width`` is too wide for the robot, or a cell stays
            too large after ``max_splits`` splits.
    """
    start = time.perf_counter()
    max_cells = count("max_cells", max_cells, "cell evaluations the proof may spend", minimum=1)
    yd, slack = tube.points()
    Q = np.array([robot.q_from_coordinates(y) for y in yd])
    if not _dependent_joints(robot):  # only root joints: M̂ and ΔM do not depend on q, Proposition 2 is exact
        r0 = parameter_set.r0_at(robot, Q[0])
        return RegionProof(float(r0), tube, 1, 0.0, float(r0), Q[0].copy(), time.perf_counter() - start)
    half_width = positive_number("half_width", half_width, "the cells' half-width [rad]")
    prover = TubeProver(parameter_set, robot, Q[len(Q) // 2])
    dep, d = prover.dependent, len(prover.dependent)
    anchor = prover.anchor
    widest = _widest(prover)
    if half_width > widest:
        raise IdentificationError(
            f"half_width = {half_width:g} rad is too wide for this robot: M̂'s whitened third derivatives "
            f"({prover.K_nominal:.3g}) allow cells of at most {widest:.2g} rad; pass half_width ≤ {widest:.2g}")
    # cover: every tube point is within w + η_s of a reference sample; the lattice cells meeting those boxes (counted
    # first from the largest single box, so that a tube far too wide is refused before its cells are listed)
    lattice = (Q[:, dep], tube.width + slack, anchor[dep], half_width)
    ranges, group = _lattice_ranges(*lattice)
    one_box = int(np.max(np.prod(ranges[:, d:] - ranges[:, :d] + 1, axis=1)))
    centres_dep, widths_dep = (None, None) if one_box > max_cells else _lattice_cover(*lattice, ranges, group)
    if one_box > max_cells or len(centres_dep) > max_cells:
        needed = f"at least {one_box}" if centres_dep is None else str(len(centres_dep))
        raise IdentificationError(
            f"the proof over the tube {tube.describe()} would need {needed} cells of half-width "
            f"{half_width:.2g} rad in the {d} joints M depends on (more than max_cells = {max_cells}); pass a "
            f"narrower tube (the guarantee must stay inside it: ConfigurationTube.admits) or a larger max_cells, "
            f"or use the proof for every configuration")
    # evaluate every cell; then, best first, split the cell that sets r0 in two across the joint with the largest
    # share of its bound's excess, while that bound exceeds the largest centre value by more than split_tolerance
    # (relative), the joint has been halved fewer than max_splits times and the budget of max_cells allows
    heap: list = []
    largest_centre, finest, evaluated = 0.0, half_width, 0

    def push(centre_dep: np.ndarray, widths: np.ndarray, halvings: np.ndarray) -> None:
        nonlocal largest_centre, evaluated
        centre = anchor.copy()
        centre[dep] = centre_dep
        cell = prover.cell(centre, widths)
        evaluated += 1
        largest_centre = max(largest_centre, cell.at_centre)
        heapq.heappush(heap, (-cell.bound, evaluated, cell, halvings))

    for y, widths in zip(centres_dep, widths_dep):
        push(y, widths, np.zeros(d, dtype=int))
    while True:
        neg, _, cell, halvings = heap[0]
        bound = -neg
        if bound <= largest_centre * (1.0 + split_tolerance) and math.isfinite(bound):
            break
        open_joints = np.flatnonzero(halvings < max_splits)
        if open_joints.size == 0 or evaluated + 2 > max_cells:
            if not math.isfinite(bound):
                raise IdentificationError(
                    f"the tube proof's cell around q = {np.round(cell.centre, 3).tolist()} is still too large after "
                    f"{int(halvings.max())} halvings per joint (M̂ changes too fast across it); pass a smaller "
                    f"half_width or a larger max_cells")
            break
        heapq.heappop(heap)
        if evaluated % 1000 < 2:
            logger.debug("tube proof: %d cells evaluated, bound %.4g (largest centre value %.4g)", evaluated, bound,
                         largest_centre)
        j = int(open_joints[np.argmax(cell.share[open_joints])])
        widths = cell.widths.copy()
        widths[j] *= 0.5
        more = halvings.copy()
        more[j] += 1
        finest = min(finest, float(widths[j]))
        for sign in (-1.0, 1.0):  # the two halves tile the parent
            child = cell.centre[dep].copy()
            child[j] += sign * widths[j]
            push(child, widths, more)
    neg, _, worst, _ = heap[0]
    r0 = -neg
    centres = np.array([entry[2].centre[dep] for entry in heap])
    half_widths = np.array([entry[2].widths for entry in heap])
    seconds = time.perf_counter() - start
    logger.info("r0 %.4g proven over %d cells (%d evaluated; largest centre value %.4g) in %.1f s", r0, len(heap),
                evaluated, largest_centre, seconds)
    return RegionProof(float(r0), tube, len(heap), float(finest), float(largest_centre), worst.centre, seconds, tuple(dep),
                       centres, half_widths)
