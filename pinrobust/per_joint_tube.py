"""Theorem 3's per-joint constants (A6) proven over the certificate's tube: gap G9 of the draft, §14.

Theorem 3 (:mod:`pinrobust.per_joint_certificate`) needs, over Theorem 2's tube 𝒯 and the declared plant set,

* ``T⁰_i ≥ |e_iᵀ M̂(q)⁻¹ (ΔM(q) ÿd(t) + ΔN(q, q̇))|`` [rad/s²],
* ``T^u_i ≥ |e_iᵀ (M(q) ÿd(t) + N(q, q̇))|`` [N·m] (the true plant's torque along the reference),
* ``ℓ_ΔW ≥ ‖L⁻¹(∂ΔM/∂q · w)L⁻ᵀ‖/|w|``, ``ℓ_ΔNq``, ``ℓ_ΔNv`` (whitened rates of the model error), ``ℓ_ΔNt``.

:func:`per_joint_constants` proves them for a scaling set (:meth:`~pinrobust.Uncertainty.from_scaling`: part ``k`` of
the model contributes ``τ_k(q, q̇, a) = M_k(q) a + G_k(q) + C_k(q)[q̇, q̇]`` and the plant is ``Σ_k s_k τ_k`` (+ the
armature's ``a``), ``δ_k = s_k − 1`` in a box) and a :class:`~pinrobust.Sinusoid` reference, with no disturbance
(``ℓ_ΔNt = 0``). The derivation is §14 of docs/sampled-data-certificate-draft.md; in short, per cell of a lattice
cover of the tube (:mod:`pinrobust.sampled_tube`'s cover, centre ``q_g``, half-widths ``η``, ``Δ = q − q_g``):

* **the set of (ÿd, q̇) a cell meets.** The reference is sampled (spacing Δt); a state of 𝒯 in the cell has
  ``|yd_j(t) − q_g,j| ≤ η_j + Ē_j`` on the joints the model depends on, so ``t`` is within Δt/2 of a sample that
  passes the same test widened by ``|ẏd_j|_max Δt/2``. Over those samples: a box ``[ā⁻, ā⁺]`` for ``ÿd`` (widened by
  ``|yd⃛_i|_max Δt/2``) and ``|q̇| ≤ V_c = max|ẏd(t_s)| + |ÿd|_max Δt/2 + Ē_d``.
* **first order, exactly.** For fixed ``(δ, a, q̇)``, ``F_i(q) = e_iᵀ P(q) Σ_k c_k τ_k(q, q̇, a)`` (``P = M̂⁻¹``,
  ``c = δ`` for T⁰; ``P = I``, ``c = s`` for T^u) has, at ``q_g``, the exact value and gradient
  ``∂_l(Pτ) = P(∂_lτ − ∂_lM̂ Pτ)`` from the parts' exact Fourier coefficients (trigonometric polynomials of degree
  ≤ 2 in each angle). The first-order model ``F_i(q_g) + Σ_l Δ_l ∂_lF_i(q_g) = α + βᵀa + q̇ᵀSq̇`` is linear in δ and
  affine in Δ for the rest fixed, so its largest ``|·|`` over the boxes of δ and Δ is at their vertices (a maximum
  of convex functions is convex); at each vertex pair its sup over the ``a``-box and the ``q̇``-ball is closed form:
  ``α + βᵀā + |β|ᵀā_half + V_c² max(λ_max(S), 0)`` above, ``α + βᵀā − |β|ᵀā_half + V_c² min(λ_min(S), 0)`` below,
  with ``λ(S)`` at a cell vertex bounded by ``λ(S(0)) ± Σ_l η_l ‖S_l‖`` (Weyl: one eigenproblem per set vertex).
* **the second-order remainder, whitened.** ``|F_i(q) − first order| ≤ ½ Σ_lm η_l η_m sup_cell |∂_l∂_mF_i|`` and
  ``|e_iᵀP v| ≤ √(P_ii)|L⁻¹v|`` (``|e_iᵀv| ≤ √M̂_ii |L⁻¹v|`` for T^u), with ``∂_l∂_m(Pτ) = P[∂_lmτ − ∂_lM̂P∂_mτ −
  ∂_mM̂P∂_lτ − ∂_lmM̂Pτ + ∂_lM̂P∂_mM̂Pτ + ∂_mM̂P∂_lM̂Pτ]``, each factor bounded on the cell: the parts' torus-wide
  Fourier sums in the anchor frame (moved to ``L(q)`` by ``√κ/√(1 − ρ)``) and ``‖L⁻¹∂_lM̂L⁻ᵀ‖``,
  ``‖L⁻¹∂_lmM̂L⁻ᵀ‖`` from the cell's exact derivatives and third-order bound (:class:`~pinrobust.sampled_tube.MassCell`).
  Or (R3), whichever is smaller: the second-order term exact at ``q_g`` per row (maximised over the set, ``a`` and
  ``q̇``) plus a whitened **third**-order remainder, from the Leibniz recursion on ``M̂y = x``:
  ``|Lᵀ∂_Sy| ≤ |L⁻¹∂_Sx| + Σ_{∅≠T⊆S} ‖L⁻¹∂_TM̂L⁻ᵀ‖ |Lᵀ∂_{S∖T}y|``. Only the remainders are whitened, (R) second and
  (R3)'s part third order in η: the cells' half-width is what trades time for tightness.
* ``ℓ_ΔW``: ``‖[L⁻¹∂_jΔML⁻ᵀ]_j‖ ≤ κ/(1 − ρ) Σ_k |δ_k|_max Σ_m w_m |m| ‖W_a M_k,m W_aᵀ‖`` (torus-wide: it enters
  Theorem 3 only through O(h²) terms); ``ℓ_ΔNq = (1 − r0)ℓ_ψq``, ``ℓ_ΔNv = (1 − r0)ℓ_ψv`` from the certificate's own
  proven constants (they bound ``‖L⁻¹∂_qΔN‖`` and ``‖L⁻¹∂_q̇ΔN L⁻ᵀ‖`` for every δ of the set).

Rounding: every centre value is computed in floating point from exact formulas (relative error ~1e-13), far below
the bounds' slack; the proof is otherwise exact arithmetic on the stated inequalities.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ._validation import positive_number
from .exceptions import InvalidParameterError
from .identification.region import ConfigurationTube, _fourier
from .per_joint_certificate import PerJointConstants
from .references import Sinusoid
from .robot import Robot
from .sampled_certificate import SampledCertificate
from .sampled_tube import _box_vertices, _cells
from .uncertainty import Uncertainty
from .uncertainty.psi_bounds import ScalingPsiBound

__all__ = ["A6Cell", "PerJointTubeProof", "a6_cells", "per_joint_constants", "plant_outside_set"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class PerJointTubeProof:
    """What :func:`per_joint_constants` proved and how (units: rad/s², N·m, rad).

    Attributes:
        constants: A6, ``source="proven"``.
        cells: Cells of the cover. half_width: their half-width η [rad].
        T0_first, T0_remainder: per joint, the first-order part (exact over the cell's and the set's vertices) and the
            remainder (the smaller of (R) and (R3)) of the cell that sets ``T0_i`` (they add up to it).
        Tu_first, Tu_remainder: the same for ``Tu_i``.
        seconds: Time it took [s].
    """

    constants: PerJointConstants
    cells: int
    half_width: float
    T0_first: np.ndarray
    T0_remainder: np.ndarray
    Tu_first: np.ndarray
    Tu_remainder: np.ndarray
    seconds: float

    def describe(self) -> str:
        c = self.constants
        fmt = lambda x: np.array2string(np.asarray(x), precision=3)  # noqa: E731
        return (f"A6 proven over the tube ({self.cells} cells of half-width {self.half_width:g} rad, "
                f"{self.seconds:.0f} s): T⁰ ≤ {fmt(c.T0)} rad/s² (of which the remainder beyond first order "
                f"{fmt(self.T0_remainder)}), T^u ≤ {fmt(c.Tu)} N·m, ℓ_ΔW = {c.ell_dW:.3g}, ℓ_ΔNq = {c.ell_dNq:.3g}, "
                f"ℓ_ΔNv = {c.ell_dNv:.3g}")


@dataclass(frozen=True)
class A6Cell:
    """One cell's part of the proof (§14), each piece an inequality the tests evaluate. Units: rad, rad/s², N·m.

    ``T0 = T0_first + T0_remainder`` bounds ``|e_iᵀM̂(q)⁻¹(ΔM ÿd + ΔN)|`` and ``Tu = Tu_first + Tu_remainder`` bounds
    ``|e_iᵀ(M ÿd + N)|`` for every state of the tube in the cell and every plant of the set.
    """

    centre: np.ndarray  #: ``q_g`` (all joints)
    widths: np.ndarray  #: ``η`` of the dependent joints [rad]
    dep: list  #: the dependent joints' indices
    a_lo: np.ndarray  #: ÿd's box over the cell's reachable times [rad/s²]
    a_hi: np.ndarray
    V_c: float  #: ``|q̇| ≤ V_c`` in the cell [rad/s]
    T0_first: np.ndarray  #: (F1) for T⁰: the first-order model's max over δ's and the cell's vertices, a and q̇
    T0_remainder: np.ndarray  #: for T⁰: the smaller of (R) and (R3) (the exact second-order term + a third-order one)
    Tu_first: np.ndarray
    Tu_remainder: np.ndarray
    ell_dW: float  #: (W) on this cell
    model0: tuple = ()  #: T⁰'s coefficients at the centre: ``(Pτ parts, their ∂_l, their ∂_l∂_m)`` (for the tests)
    modelu: tuple = ()  #: the same for T^u
    #: (R3) for T⁰: ``max_c ½ Σ_lm η_lη_m h_i,lm(c)``, ``h_i,lm(c) ≥ |∂_l∂_mF_i(q_g)|`` over the a-box and q̇-ball
    T0_second: np.ndarray = None
    Tu_second: np.ndarray = None
    T0_third: np.ndarray = None  #: (R3) for T⁰: the whitened third-order remainder
    Tu_third: np.ndarray = None
    T0_whitened: np.ndarray = None  #: (R) for T⁰: the whitened second-order remainder
    Tu_whitened: np.ndarray = None

    @property
    def T0(self) -> np.ndarray:
        return self.T0_first + self.T0_remainder

    @property
    def Tu(self) -> np.ndarray:
        return self.Tu_first + self.Tu_remainder


class _PartFunctions:
    """The parts' ``G_k(q)``, ``M_k(q)`` and ``C_k(q)`` (``τ_k(q, q̇, a) = M_k a + G_k + C_k[q̇, q̇]``) from Pinocchio's
    joint-torque regressor and the parts' parameters, flattened as ``[G (n, K) | M (n, n, K) | C (n, n, n, K)]``."""

    def __init__(self, robot: Robot, bound: ScalingPsiBound):
        self.model, self.data = robot.model, robot.model.createData()
        self.n, self.K = robot.nv, len(bound.parts)
        self.cols, self.params = bound._cols, bound._params
        n, K = self.n, self.K
        self.width = n * K + n * n * K + n ** 3 * K
        self.sizes = (n * K, n * n * K)

    def _tau(self, q, v, a) -> np.ndarray:
        Y = pin.computeJointTorqueRegressor(self.model, self.data, q, v, a)
        return np.einsum("nkp,kp->nk", Y.reshape(self.n, -1, 10)[:, self.cols, :], self.params)

    def __call__(self, q: np.ndarray) -> np.ndarray:
        n, K = self.n, self.K
        zero, unit = np.zeros(n), np.eye(n)
        G = self._tau(q, zero, zero)
        M = np.stack([self._tau(q, zero, unit[j]) - G for j in range(n)], axis=1)  # (n, n, K): column j is M_k e_j
        C = np.empty((n, n, n, K))
        P = [self._tau(q, unit[i], zero) - G for i in range(n)]
        for i in range(n):
            C[:, i, i] = P[i]
            for j in range(i + 1, n):
                C[:, i, j] = C[:, j, i] = 0.5 * (self._tau(q, unit[i] + unit[j], zero) - G - P[i] - P[j])
        return np.concatenate([G.ravel(), M.ravel(), C.ravel()])

    def split(self, flat: np.ndarray):
        """``flat`` (…, width) → ``G (…, n, K)``, ``M (…, n, n, K)``, ``C (…, n, n, n, K)``."""
        n, K = self.n, self.K
        a, b = self.sizes
        lead = flat.shape[:-1]
        return (flat[..., :a].reshape(lead + (n, K)), flat[..., a:a + b].reshape(lead + (n, n, K)),
                flat[..., a + b:].reshape(lead + (n, n, n, K)))


def _reference_samples(reference: Sinusoid, span: float, samples: int):
    """``(yd, ẏd, ÿd)`` at ``samples`` instants of ``[0, span]`` and the per-joint drifts between them: every ``t`` is
    within ``Δt/2`` of a sample, so ``|yd_i(t) − yd_i(t_s)| ≤ V_i Δt/2`` etc. with ``V_i = |a_i|w``, ``A_i = |a_i|w²``,
    ``J_i = |a_i|w³`` (a sinusoid's derivative bounds, per joint)."""
    ts = np.linspace(0.0, span, samples)
    Y, V, A = (np.array(x) for x in zip(*(reference(float(t)) for t in ts)))
    amp = np.abs(np.asarray(reference.amplitude, dtype=float))
    w = np.asarray(reference._w, dtype=float)
    amp, w = np.broadcast_to(amp, Y.shape[1:]), np.broadcast_to(w, Y.shape[1:])
    half = 0.5 * (ts[1] - ts[0])
    return Y, V, A, half * amp * w, half * amp * w ** 2, half * amp * w ** 3


def per_joint_constants(robot: Robot, uncertainty: Uncertainty, reference: Sinusoid, certificate: SampledCertificate,
                        half_width: float = 0.05, max_cells: int = 50000, samples: int = 4000) -> PerJointTubeProof:
    """Prove A6 (Theorem 3's per-joint constants) over ``certificate``'s tube for a scaling set (module docstring;
    §14 of docs/sampled-data-certificate-draft.md).

    Args:
        robot: The nominal model the certificate is for.
        uncertainty: The scaling set (:meth:`~pinrobust.Uncertainty.from_scaling`) the certificate was proven for.
        reference: The :class:`~pinrobust.Sinusoid` its tube follows.
        certificate: Theorem 2's certificate with **proven** tube constants (:meth:`~pinrobust.SampledRobustTracking.
            certify`); its tube (box or ball), span and velocity radius are the ones A6 is proven over.
        half_width: The cells' half-width η [rad] (default 0.05, the certificate's): the whitened remainders shrink
            like η² or η³ and the cells grow like 1/η along the reference (any cover of the tube is valid; it need not
            be the certificate's).
        max_cells: The most cells the cover may have.
        samples: Reference samples over the span (the drift between them is added to each cell's ÿd box).

    Raises:
        InvalidParameterError: a certificate whose tube constants are not proven, or a reference other than the one
            it was proven along.
        NotImplementedError: another kind of uncertainty or reference; a part whose terms depend on a joint the cover
            does not follow (a root joint whose axis is not along gravity).
        IdentificationError: the cover's refusals (:func:`pinrobust.sampled_tube.mass_bounds_over`).
    """
    start = time.perf_counter()
    c, n = certificate.constants, robot.nv
    T0, Tu, T0_first, T0_rem, Tu_first, Tu_rem = (np.zeros(n) for _ in range(6))
    ell_dW, cells = 0.0, 0
    for cell in a6_cells(robot, uncertainty, reference, certificate, half_width, max_cells, samples):
        cells += 1
        top0, topu = cell.T0 > T0, cell.Tu > Tu  # the split reported is that of the cell setting each joint's bound
        T0_first[top0], T0_rem[top0] = cell.T0_first[top0], cell.T0_remainder[top0]
        Tu_first[topu], Tu_rem[topu] = cell.Tu_first[topu], cell.Tu_remainder[topu]
        np.maximum(T0, cell.T0, out=T0)
        np.maximum(Tu, cell.Tu, out=Tu)
        ell_dW = max(ell_dW, cell.ell_dW)
    if not cells:
        raise InvalidParameterError("no cell of the cover meets the reference's samples: the tube and the reference "
                                    "do not match")
    r0 = uncertainty.r0
    consts = PerJointConstants(T0=T0, Tu=Tu, ell_dW=ell_dW, ell_dNq=(1 - r0) * c.ell_psi_q,
                               ell_dNv=(1 - r0) * c.ell_psi_v, ell_dNt=0.0, source="proven")
    out = PerJointTubeProof(consts, cells, half_width, T0_first, T0_rem, Tu_first, Tu_rem, time.perf_counter() - start)
    logger.info("%s", out.describe())
    return out


def a6_cells(robot: Robot, uncertainty: Uncertainty, reference: Sinusoid, certificate: SampledCertificate,
             half_width: float = 0.05, max_cells: int = 50000, samples: int = 4000):
    """Yield each cell's :class:`A6Cell` (the arguments and refusals are :func:`per_joint_constants`'s)."""
    c = certificate.constants
    if not c.source.startswith("proven"):
        raise InvalidParameterError(f"A6 is proven over a certificate's proven tube; these tube constants are "
                                    f"{c.source!r}: certify the law (SampledRobustTracking.certify) first")
    if certificate.reference is None:
        raise InvalidParameterError("A6 is proven over the tube of a certificate from SampledRobustTracking.certify "
                                    "(it records the reference its tube follows); this one has none")
    if certificate.reference is not reference:
        raise InvalidParameterError("the certificate was proven along another reference: pass that one (its tube "
                                    "follows it)")
    if not isinstance(reference, Sinusoid):
        raise NotImplementedError(f"proven per-joint constants need a Sinusoid reference (closed-form derivative "
                                  f"bounds); got {type(reference).__name__}")
    bound = uncertainty.psi_n_bar
    if not isinstance(bound, ScalingPsiBound):
        raise NotImplementedError(f"proven per-joint constants need a scaling set (Uncertainty.from_scaling); got "
                                  f"{type(bound).__name__}")
    if abs(certificate.r0 - uncertainty.r0) > 1e-12:
        raise InvalidParameterError(f"the certificate was proven for another uncertainty set (r0 = {certificate.r0:.6g}, "
                                    f"this one's {uncertainty.r0:.6g}): pass the set the law was certified for")
    if robot.nq != robot.nv:
        raise NotImplementedError("proven per-joint constants index the reference by joint; a robot with continuous "
                                  "joints (nq ≠ nv) is not covered yet")
    half_width = positive_number("half_width", half_width, "the cells' half-width [rad]")
    n = robot.nv
    span = c.span
    if not math.isfinite(span):  # periodic: one period of the shared frequency covers every t
        span = 1.0 / float(np.broadcast_to(np.asarray(reference.frequency, dtype=float), (n,))[0])
    e_box = c.E_box
    tube = ConfigurationTube(reference, span, width=c.E_bar if e_box is None else float(np.max(e_box)))
    radii = np.full(n, c.E_bar) if e_box is None else np.asarray(e_box, dtype=float)  # the ball lies in this box
    Y, Vd, Ad, y_drift, v_drift, a_drift = _reference_samples(reference, span, samples)
    speed = np.linalg.norm(Vd, axis=1)
    box = bound._box  # (2, K): δ's range
    deltas = _box_vertices(box)
    scales = _box_vertices(box + 1.0)
    dmax, smax = np.max(np.abs(box), axis=0), np.max(np.abs(box + 1.0), axis=0)
    armature = np.asarray(robot.model.armature, dtype=float)
    parts = _PartFunctions(robot, bound)
    K = parts.K
    F = None
    for cell, dep, anchor, L_a, vertices in _cells(robot, tube, half_width, max_cells, ball=e_box is None, box=e_box):
        d = len(dep)
        if not d:
            raise NotImplementedError("M̂ depends on no joint of this robot (every joint a root joint): the A6 proof "
                                      "expands in the joints it depends on; not covered yet")
        if F is None:
            F, m, weight, torus = _expansion(parts, robot, dep, anchor, np.linalg.inv(L_a), dmax)
        eta, rho, kappa = cell.widths, cell.rho, cell.kappa
        # the reference samples this cell can meet, and the (ÿd, |q̇|) they allow
        near = np.all(np.abs(Y[:, dep] - cell.centre[dep]) <= eta + radii[dep] + y_drift[dep], axis=1)
        if not near.any():
            continue  # no state of the tube lies in this cell
        a_lo, a_hi = Ad[near].min(0) - a_drift, Ad[near].max(0) + a_drift
        a_mid, a_half = 0.5 * (a_lo + a_hi), 0.5 * (a_hi - a_lo)
        a_norm = float(np.linalg.norm(np.maximum(np.abs(a_lo), np.abs(a_hi))))
        V_c = float(speed[near].max() + np.linalg.norm(v_drift) + c.Ed_bar)
        # exact values and first derivatives of the parts at the centre, from the Fourier coefficients
        z = weight * np.exp(1j * (m @ cell.centre[dep]))
        G, Mk, C = parts.split(np.real(z @ F))
        dG, dMk, dC = parts.split(np.real((z[:, None] * 1j * m).T @ F))  # (d, …)
        P = cell.W.T @ cell.W  # M̂(q_g)⁻¹
        dMh = np.einsum("ab,jbc,dc->jad", cell.L, cell.A, cell.L)  # ∂_lM̂(q_g) = L A_l Lᵀ
        Dv = vertices * eta  # (2^d, d): the cell's vertices as offsets Δ
        # T⁰: F_i = e_iᵀ P Σ_k δ_k τ_k; value and gradient of P τ_k at the centre
        PG, PM, PC = P @ G.reshape(n, -1), P @ Mk.reshape(n, -1), P @ C.reshape(n, -1)
        PdM = P @ dMh  # (d, n, n): P ∂_lM̂
        dPG = P @ dG - PdM @ PG  # ∂_l(P τ) = P ∂_lτ − P ∂_lM̂ P τ
        dPM = P @ dMk.reshape(d, n, -1) - PdM @ PM
        dPC = P @ dC.reshape(d, n, -1) - PdM @ PC
        first0 = _first_order_sup(PG, PM, PC, dPG, dPM, dPC, deltas, Dv, np.zeros(n), a_mid, a_half, V_c, n, K)
        # T^u: F_i = e_iᵀ (Σ_k s_k τ_k + armature·a)
        firstu = _first_order_sup(G, Mk.reshape(n, -1), C.reshape(n, -1), dG, dMk.reshape(d, n, -1),
                                  dC.reshape(d, n, -1), scales, Dv, armature, a_mid, a_half, V_c, n, K)
        # the exact second derivatives at the centre: ∂_l∂_m(Pτ) = P∂_lmτ − P∂_lM̂ ∂_m(Pτ) − P∂_mM̂ ∂_l(Pτ) − P∂_lmM̂ Pτ
        d2 = -np.real((z[:, None, None] * m[:, :, None] * m[:, None, :]).reshape(len(z), -1).T @ F)
        d2G, d2M, d2C = parts.split(d2.reshape(d, d, -1))  # (d, d, …)
        Pd2M = P @ np.einsum("ab,jlbc,dc->jlad", cell.L, cell.B, cell.L)  # P ∂_l∂_mM̂(q_g)
        hess0 = tuple(P @ t2.reshape(d, d, n, -1) - np.einsum("lab,mbx->lmax", PdM, t1) - np.einsum(
            "mab,lbx->lmax", PdM, t1) - Pd2M @ t0 for t0, t1, t2 in ((PG, dPG, d2G), (PM, dPM, d2M), (PC, dPC, d2C)))
        hessu = (d2G, d2M.reshape(d, d, n, -1), d2C.reshape(d, d, n, -1))
        second0 = _second_order_sup(*hess0, deltas, eta, a_mid, a_half, V_c, n, K)
        secondu = _second_order_sup(*hessu, scales, eta, a_mid, a_half, V_c, n, K)
        # the remainders (whitened; §14 (R) and (R3)): derivatives of x over the cell, of M̂ in its frame
        sk = math.sqrt(kappa / (1.0 - rho))  # |L(q)⁻¹y| ≤ √κ |W_a y| / √(1 − ρ)
        X = [sk * (np.einsum("k,k...->...", coef, torus["G"][o]) + a_norm * np.einsum("k,k...->...", coef,
                                                                                       torus["M"][o])
                   + V_c ** 2 * np.einsum("k,k...->...", coef, torus["C"][o])) for coef in (dmax, smax) for o in range(4)]
        X0, X1, X2, X3, _, _, Xu2, Xu3 = X
        An = np.linalg.norm(cell.A, 2, axis=(1, 2))
        Bn = np.linalg.norm(cell.B, 2, axis=(2, 3))
        b1 = (An + Bn @ eta + cell.E) / (1.0 - rho)  # ≥ ‖L⁻¹∂_lM̂L⁻ᵀ‖ on the cell
        b2 = (Bn + kappa * np.einsum("lmj,j->lm", torus["K_M"], eta)) / (1.0 - rho)  # ≥ ‖L⁻¹∂_l∂_mM̂L⁻ᵀ‖
        b3 = kappa * torus["K_M"] / (1.0 - rho)  # ≥ ‖L⁻¹∂_l∂_m∂_jM̂L⁻ᵀ‖
        # Y_S ≥ |Lᵀ∂_S(Px)| by Leibniz on M̂(Px) = x: |Lᵀ∂_S y| ≤ |L⁻¹∂_S x| + Σ_{∅≠T⊆S} ‖L⁻¹∂_TM̂L⁻ᵀ‖ |Lᵀ∂_{S∖T}y|
        Y1 = X1 + b1 * X0
        Y2 = X2 + np.outer(b1, Y1) + np.outer(Y1, b1) + b2 * X0
        Y3 = (X3 + np.einsum("l,mj->lmj", b1, Y2) + np.einsum("m,lj->lmj", b1, Y2) + np.einsum("j,lm->lmj", b1, Y2)
              + np.einsum("lm,j->lmj", b2, Y1) + np.einsum("lj,m->lmj", b2, Y1) + np.einsum("mj,l->lmj", b2, Y1)
              + b3 * X0)
        root0 = np.sqrt(cell.minv)  # |e_iᵀ P v| ≤ √(P_ii)|L⁻¹v| = √(P_ii)|Lᵀ(Pv)|
        diag_g = np.einsum("ij,ij->i", cell.L, cell.L)
        rootu = np.sqrt((1.0 + rho) * diag_g)  # |e_iᵀ v| ≤ √(M̂_ii)|L⁻¹v|
        e2, e3 = float(eta @ Y2 @ eta), float(np.einsum("lmj,l,m,j->", Y3, eta, eta, eta))
        # (R): the whitened second-order remainder; (R3): the exact second-order term plus a third-order one
        white0, third0 = 0.5 * root0 * e2, root0 * e3 / 6.0
        whiteu = 0.5 * rootu * float(eta @ Xu2 @ eta)
        thirdu = rootu * float(np.einsum("lmj,l,m,j->", Xu3, eta, eta, eta)) / 6.0
        rem0, remu = np.minimum(white0, second0 + third0), np.minimum(whiteu, secondu + thirdu)
        yield A6Cell(cell.centre, eta, list(dep), a_lo, a_hi, V_c, first0, rem0, firstu, remu,
                     kappa / (1.0 - rho) * torus["dW"], (PG, PM, PC, dPG, dPM, dPC, *hess0),
                     (G, Mk, C, dG, dMk, dC, *hessu), second0, secondu, third0, thirdu, white0, whiteu)


def _expansion(parts: _PartFunctions, robot: Robot, dep: list[int], anchor: np.ndarray, W_a: np.ndarray,
               dmax: np.ndarray):
    """The parts' exact Fourier coefficients (unwhitened) and their torus-wide derivative sums in the anchor frame."""
    n, K = parts.n, parts.K
    _independent_of_other_joints(parts, robot, dep, anchor)
    m, weight, F = _fourier(parts, dep, anchor, parts.width, "the parts' inverse dynamics")
    G, M, C = parts.split(F)  # (nm, n, K), (nm, n, n, K), (nm, n, n, n, K)
    gn = np.linalg.norm(np.einsum("ab,mbk->mak", W_a, G), axis=1)  # (nm, K): |W_a G_k,m|
    WM = np.einsum("ab,mbck->mkac", W_a, M)
    mn = np.linalg.norm(WM, 2, axis=(2, 3))  # ‖W_a M_k,m‖
    cn = np.linalg.norm(np.einsum("ab,mbxyk->mkaxy", W_a, C).reshape(len(m), K, n, n * n), 2, axis=(2, 3))
    a = np.abs(m).astype(float)
    wt = weight[:, None]

    def orders(x):  # Σ_m w |x| (order 0), Σ_m w |x| |m_l| (1), Σ_m w |x| |m_l m_j| (2), Σ_m w |x| |m_l m_j m_i| (3)
        return (np.einsum("mk->k", wt * x), np.einsum("mk,ml->kl", wt * x, a),
                np.einsum("mk,ml,mj->klj", wt * x, a, a), np.einsum("mk,ml,mj,mi->klji", wt * x, a, a, a))

    WMW = np.einsum("mkac,dc->mkad", WM, W_a)  # W_a M_k,m W_aᵀ
    mhat = np.linalg.norm(WMW.sum(axis=1), 2, axis=(1, 2))  # M̂'s coefficients (the armature is constant)
    torus = {"G": orders(gn), "M": orders(mn), "C": orders(cn),
             "K_M": np.einsum("m,ml,mj,mi->lji", weight * mhat, a, a, a),
             "dW": float(dmax @ np.einsum("m,mk->k", weight * np.linalg.norm(a, axis=1),
                                          np.linalg.norm(WMW, 2, axis=(2, 3))))}
    return F, m.astype(float), weight, torus


def _independent_of_other_joints(parts: _PartFunctions, robot: Robot, dep: list[int], anchor: np.ndarray) -> None:
    """Refuse a model whose parts' terms change with a joint the cover does not follow (the expansion is in ``dep``)."""
    others = [j for j in range(robot.nv) if j not in dep]
    if not others:
        return
    rng = np.random.default_rng(11)
    q = anchor.copy()
    q[dep] += rng.uniform(-1, 1, len(dep))
    base = parts(q)
    q[others] += rng.uniform(-1, 1, len(others))
    if not np.allclose(parts(q), base, rtol=1e-9, atol=1e-9 * max(1.0, float(np.abs(base).max()))):
        raise NotImplementedError(f"joints {others} (root joints) change the parts' torques: proven per-joint constants "
                                  f"do not cover them yet")


def _first_order_sup(Pg, PM, PC, dPg, dPM, dPC, coefs, Dv, const_M, a_mid, a_half, V_c, n, K) -> np.ndarray:
    """Per row i, ``max |α + βᵀa + q̇ᵀSq̇|`` over the coefficient vertices ``coefs`` (δ or s), the cell's vertex offsets
    ``Dv`` and ``a ∈ a_mid ± a_half``, ``|q̇| ≤ V_c`` (closed form in a and q̇): the first-order model of §14 (F1)."""
    # value + Σ_l Δ_l ∂_l at each cell vertex, per part: (2^d, n, K) etc.
    Gv = Pg[None] + np.einsum("ul,lak->uak", Dv, dPg.reshape(len(Dv[0]), n, K))
    Mv = PM.reshape(n, n, K)[None] + np.einsum("ul,lax->uax", Dv, dPM).reshape(len(Dv), n, n, K)
    alpha = np.einsum("vk,uak->vua", coefs, Gv, optimize=True)  # (V, U, n)
    beta = np.einsum("vk,uabk->vuab", coefs, Mv, optimize=True) + np.diag(const_M)[None, None]  # (V, U, n, n): row a is β_a
    # the Coriolis part: λ(S0(c) + Σ_l Δ_l S_l(c)) lies within Σ_l η_l ‖S_l(c)‖ of λ(S0(c)) (Weyl), which is cheaper
    # than an eigenvalue problem per cell vertex and loses only the first-order change of a small term
    def sym(x):
        return 0.5 * (x + np.swapaxes(x, -1, -2))

    S0 = sym(np.einsum("vk,axyk->vaxy", coefs, PC.reshape(n, n, n, K), optimize=True))
    Sl = sym(np.einsum("vk,laxyk->vlaxy", coefs, dPC.reshape(len(Dv[0]), n, n, n, K), optimize=True))
    lam0 = np.linalg.eigvalsh(S0)  # (V, n, n)
    drift = np.abs(np.linalg.eigvalsh(Sl)).max(axis=-1).transpose(0, 2, 1) @ np.abs(Dv[0])  # (V, n): Σ_l η_l ‖S_l‖
    lam_hi = (lam0[..., -1] + drift)[:, None, :]
    lam_lo = (lam0[..., 0] - drift)[:, None, :]
    centre = alpha + beta @ a_mid
    spread = np.abs(beta) @ a_half
    upper = centre + spread + V_c ** 2 * np.maximum(lam_hi, 0.0)
    lower = centre - spread + V_c ** 2 * np.minimum(lam_lo, 0.0)
    return np.maximum(upper, -lower).max(axis=(0, 1))


def _second_order_sup(HG, HM, HC, coefs, eta, a_mid, a_half, V_c, n, K) -> np.ndarray:
    """Per row i, ``½ Σ_lm η_lη_m max |∂_l∂_mF_i(q_g)|`` over the coefficient vertices, ``a ∈ a_mid ± a_half`` and
    ``|q̇| ≤ V_c``: ``|α + βᵀa + q̇ᵀSq̇| ≤ |α + βᵀa_mid| + |β|ᵀa_half + V_c²‖S‖_∞`` (``‖S‖₂ ≤ ‖S‖_∞``), per (l, m)."""
    d = len(eta)
    alpha = np.einsum("vk,lmak->vlma", coefs, HG.reshape(d, d, n, K))
    beta = np.einsum("vk,lmabk->vlmab", coefs, HM.reshape(d, d, n, n, K), optimize=True)
    S = np.einsum("vk,lmaxyk->vlmaxy", coefs, HC.reshape(d, d, n, n, n, K), optimize=True)
    S = 0.5 * (S + np.swapaxes(S, -1, -2))
    h = (np.abs(alpha + beta @ a_mid) + np.abs(beta) @ a_half + V_c ** 2 * np.abs(S).sum(axis=-1).max(axis=-1))
    return 0.5 * np.einsum("vlma,l,m->va", h, eta, eta).max(axis=0)


def plant_outside_set(nominal: Robot, plant: Robot, uncertainty: Uncertainty) -> str:
    """Why ``plant`` is not a plant of the scaling set A6 is proven over (``""`` when it is): its kinematics, gravity
    and armature must be the nominal model's, and each joint's inertial parameters ``Σ_k s_k π_k`` over that joint's
    parts with every ``s_k`` in its range (a least-squares fit, residual ≤ 1e-9 of the parameters). A friction or
    external torque is the caller's to exclude (Theorem 3's A6 assumes none)."""
    bound = uncertainty.psi_n_bar
    if not isinstance(bound, ScalingPsiBound):
        return "the declared set is not a scaling set"
    mn, mp = nominal.model, plant.model
    if mp.njoints != mn.njoints or mp.nv != mn.nv:
        return f"the plant has {mp.nv} joints, the model {mn.nv}"
    if not np.allclose(np.asarray(mp.armature), np.asarray(mn.armature), rtol=1e-12, atol=0.0):
        return "the plant's armature differs from the model's (not scaled by the set)"
    if not np.allclose(np.asarray(mp.gravity.linear), np.asarray(mn.gravity.linear), rtol=1e-12, atol=1e-12):
        return "the plant's gravity differs from the model's"
    joints = np.array([j for j, _ in bound.parts])
    lo, hi = bound._box + 1.0
    for j in range(1, mn.njoints):
        if not (mp.jointPlacements[j].isApprox(mn.jointPlacements[j], 1e-12) and mp.parents[j] == mn.parents[j]):
            return f"joint {j}'s placement differs from the model's (the set scales inertias only)"
        ks = np.flatnonzero(joints == j)
        target = np.asarray(mp.inertias[j].toDynamicParameters())
        if not ks.size:
            if not np.allclose(target, mn.inertias[j].toDynamicParameters(), rtol=1e-12, atol=1e-12):
                return f"body {mn.names[j]!r} differs from the model's and the set does not scale it"
            continue
        A = bound._params[ks].T  # (10, parts of joint j)
        s, *_ = np.linalg.lstsq(A, target, rcond=None)
        if np.linalg.norm(A @ s - target) > 1e-9 * max(np.linalg.norm(target), 1e-300):
            return f"body {mn.names[j]!r}'s inertial parameters are not a scaling of the model's (the set's form)"
        tol = 1e-9
        if np.any(s < lo[ks] - tol) or np.any(s > hi[ks] + tol):
            return (f"body {mn.names[j]!r} is scaled by {np.round(s, 4).tolist()}, outside the set's "
                    f"[{lo[ks].min():g}, {hi[ks].max():g}]")
    return ""
