"""A confidence set of base parameters and the law's bounds proven over it (docs/identification.md §3–4).

The set is the ellipsoid

.. math::

    E_c = \\{\\beta : (\\beta - \\hat\\beta)^T \\Sigma_\\beta^{-1} (\\beta - \\hat\\beta) \\le \\chi^2_p(c)\\}

which contains the true base parameters with probability about ``c`` (least squares with Gaussian
effort noise, asymptotically; ``p`` base parameters). Torques depend on the parameters only through ``β``, so
the model error the law must absorb is fixed by ``β* − β_ctrl`` (``β_ctrl`` the controller's
model: the consistent rigid-body fit and the friction it compensates by feed-forward). For every
``β* ∈ E_c``:

* **ψ̄_N(q, q̇)** ``= |L⁻¹ Y_b(q, q̇, 0) c| + χ ‖L⁻¹ Y_b(q, q̇, 0) S‖₂ + ‖L⁻¹‖ d`` with
  ``c = β̂ − β_ctrl``, ``S = Σ_β^{1/2}``, ``χ = sqrt(χ²_p(c))``, ``L`` the Cholesky factor of ``M̂(q)``
  and ``d`` a bound on unmodelled torques: the triangle inequality around the centre, the exact maximum
  of the ellipsoid's part, and ``‖L⁻¹‖ d``.
* **r0**, two ways. *At every configuration* (:meth:`ParameterSet.r0_global`): a lift ``P`` (``K P = I``)
  turns a base-parameter error into per-body errors with the same torques; if each group of bodies (one
  body, or a body with its child across a revolute joint) has ``|zᵀQ_Δz| ≤ ε zᵀQ̂z`` for its share of the
  kinetic energy, on the twists it can have and at every joint angle, then ``−ε M̂ ⪯ ΔM ⪯ ε M̂`` at every
  configuration, i.e. ``‖L⁻¹ ΔM L⁻ᵀ‖ ≤ ε`` (docs/identification.md, Proposition 3). *At one configuration*
  (:meth:`ParameterSet.r0_at`): the centre's spectral norm plus the exact maximum over the ellipsoid of the
  Frobenius norm of the rest; over a region, its largest value on samples (estimated, labelled so).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Union

import numpy as np
import pinocchio as pin
import scipy.linalg as sla
import scipy.stats as stats

from ..exceptions import IdentificationError, InvalidParameterError, UncertaintyTooLargeError
from ..phi import as_phi
from ..robot import Robot
from ..robot.checks import full_mass_matrix
from ..uncertainty import TruePlant, Uncertainty
from ..uncertainty.bounds import check_r0
from .consistency import least_norm_lift
from .parameters import BaseParameters, random_configuration

if TYPE_CHECKING:
    from .region import RegionProof

__all__ = ["ParameterSet", "EllipsoidPsiBound", "check_confidence"]

logger = logging.getLogger(__name__)


def check_confidence(confidence) -> float:
    """A confidence level in (0, 1), or :class:`~pinrobust.exceptions.IdentificationError`."""
    if isinstance(confidence, bool) or not isinstance(confidence, (int, float, np.floating)) \
            or not math.isfinite(confidence) or not 0.0 < confidence < 1.0:
        raise IdentificationError(
            f"confidence must be a probability strictly between 0 and 1 (e.g. 0.95), got {confidence!r}")
    return float(confidence)


@dataclass(frozen=True)
class ParameterSet:
    """The ``c``-confidence ellipsoid of base parameters around the controller's model.

    Attributes:
        base: The base parameters (``β = K π``).
        center: ``β̂``, the least-squares estimate.
        covariance: ``Σ_β``.
        confidence: ``c``: the probability that the set contains the true ``β``.
        controller_pi: Full parameters of the controller's model: its rigid body, and the friction it
            compensates by feed-forward (zero for none).
    """

    base: BaseParameters
    center: np.ndarray
    covariance: np.ndarray
    confidence: float
    controller_pi: np.ndarray
    _sqrt: np.ndarray = field(init=False, repr=False, compare=False)
    _proofs: dict = field(init=False, repr=False, compare=False, default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "confidence", check_confidence(self.confidence))
        w, V = np.linalg.eigh(0.5 * (self.covariance + self.covariance.T))
        object.__setattr__(self, "_sqrt", (V * np.sqrt(np.maximum(w, 0.0))) @ V.T)

    @property
    def dimension(self) -> int:
        return self.base.rank

    @property
    def radius(self) -> float:
        """``χ = sqrt(χ²_p(c))``: the ellipsoid's radius in standard deviations."""
        return float(math.sqrt(stats.chi2.ppf(self.confidence, self.dimension)))

    @property
    def offset(self) -> np.ndarray:
        """``c = β̂ − K π_ctrl``: the estimate seen from the controller's model."""
        return self.center - self.base.K @ self.controller_pi

    def mahalanobis2(self, beta: np.ndarray) -> float:
        """``(β − β̂)ᵀ Σ_β⁻¹ (β − β̂)``."""
        d = np.asarray(beta, dtype=float) - self.center
        return float(d @ np.linalg.solve(self.covariance, d))

    def contains(self, plant: Union[TruePlant, Robot]) -> bool:
        """The plant's base parameters (its friction included) lie in the set."""
        return self.mahalanobis2(self.base.values(plant)) <= self.radius**2

    def intervals(self) -> tuple[np.ndarray, np.ndarray]:
        """The ellipsoid's bounding box: ``β̂_i ∓ χ sqrt(Σ_ii)`` per base parameter (exact projections)."""
        half = self.radius * np.sqrt(np.diag(self.covariance))
        return self.center - half, self.center + half

    def friction_ranges(self) -> dict:
        """Per joint ``{"viscous": (lo, hi), "coulomb": (lo, hi)}`` from the bounding box (clipped at 0)."""
        layout = self.base.layout
        lo, hi = self.intervals()
        out = {}
        for r, i in enumerate(self.base.independent):
            if i < layout.rigid_size or np.count_nonzero(self.base.K[r]) != 1:
                continue
            kind, joint = layout.names[i].split(".", 1)
            out.setdefault(joint, {})[kind] = (max(lo[r], 0.0), max(hi[r], 0.0))
        return out

    # -- the law's bounds -------------------------------------------------------------------
    def _rigid(self):
        """Rows of the rigid-body base parameters and their ``K`` block (refused when friction is mixed in)."""
        try:
            return self.base.rigid_block()
        except ArithmeticError as err:
            raise IdentificationError(f"{err}; cannot bound r0") from None

    def r0_global(self, samples: int = 60, seed: int = 0, grid: int = 2000) -> tuple[float, np.ndarray]:
        """``r0`` proven at every configuration (Proposition 3 of docs/identification.md, with pairs).

        Body ``k`` moves only with twists in ``V_k`` = the span of its Jacobian's range over all
        configurations (found from ``samples`` random ones: the span of an analytic family, reached by
        generic samples), ``P_k`` a basis. A lift turns the base-parameter error into body errors ``ΔI_k``.
        A **group** is one body, or a body with its only child across a revolute joint of angle ``φ``; with
        coordinates ``z`` of (the body's twist in ``V_k``, the child's joint speed), the group's share of
        ``xᵀΔMx`` and ``xᵀM̂x`` are ``zᵀQ_Δ(φ)z`` and ``zᵀQ̂(φ)z``, and ``ε_G`` bounds ``|zᵀQ_Δz| / zᵀQ̂z``
        over the ellipsoid and all ``φ`` (:meth:`_group_bound`). The bodies are split into groups (dynamic
        programming over the chain) to make ``max_G ε_G`` least: a thin body (a forearm's rotation about its
        own long axis) is then measured against the wrist it always carries. Returns ``(r0, ε per body)``,
        each body's ``ε`` that of its group. Computed once per set and arguments (a few seconds), then reused.
        """
        key = (samples, seed, grid)
        if key not in self._proofs:
            self._proofs[key] = self._r0_global(samples, seed, grid)
        r0, eps = self._proofs[key]
        return r0, eps.copy()

    def _r0_global(self, samples: int, seed: int, grid: int) -> tuple[float, np.ndarray]:
        layout = self.base.layout
        model, data = layout.robot.model, layout.robot.create_data()
        nb = layout.bodies
        rows, Kr = self._rigid()
        rng = np.random.default_rng(seed)
        jac = [[] for _ in range(nb)]
        for _ in range(samples):
            pin.computeJointJacobians(model, data, random_configuration(layout.robot, rng))
            for k in range(nb):
                jac[k].append(pin.getJointJacobian(model, data, k + 1, pin.LOCAL).copy())
        bases, A = [], []
        for k in range(nb):
            U, sv, _ = np.linalg.svd(np.hstack(jac[k]))
            P = U[:, : int(np.sum(sv > 1e-9 * sv[0]))]
            bases.append(P)
            R = P.T @ spatial_matrix(self.controller_pi[layout.body(k)]) @ P
            w, V = np.linalg.eigh(R)
            if w[0] <= 0:
                raise IdentificationError(
                    f"body {model.names[k + 1]} of the controller's model has no inertia along a direction it "
                    f"moves in (eigenvalues {np.round(w, 9).tolist()}); r0 cannot be bounded relative to it")
            Rm = (V / np.sqrt(w)) @ V.T
            A.append(np.array([(Rm @ P.T @ spatial_matrix(e) @ P @ Rm).ravel() for e in np.eye(10)]).T)
        lift = least_norm_lift(Kr, A)  # the least Σ_k |A_k δπ_k|² with K δπ = δβ
        c = self.offset[rows]
        S = self._sqrt[rows]
        chi = self.radius
        single = np.array([np.linalg.norm(A[k] @ lift[layout.body(k)] @ c)
                           + chi * np.linalg.norm(A[k] @ lift[layout.body(k)] @ S, 2) for k in range(nb)])
        children = [[j - 1 for j in range(1, model.njoints) if model.parents[j] == k + 1] for k in range(nb)]
        pair = np.full(nb, math.inf)  # pair[k]: body k with its only child
        for k in range(nb):
            if len(children[k]) == 1 and children[k][0] == k + 1 and _revolute(model.joints[k + 2]):
                pair[k] = self._group_bound(model, data, k, bases[k], lift, c, S, chi, grid)
        # split the chain (bodies in joint order) into singletons and (k, k+1) pairs minimising the largest ε
        best, choice = [0.0] * (nb + 1), [1] * (nb + 1)
        for i in range(1, nb + 1):
            best[i] = max(best[i - 1], single[i - 1])
            if i >= 2 and math.isfinite(pair[i - 2]) and max(best[i - 2], pair[i - 2]) < best[i]:
                best[i], choice[i] = max(best[i - 2], pair[i - 2]), 2
        eps = np.empty(nb)
        i = nb
        while i > 0:
            if choice[i] == 2:
                eps[i - 2:i] = pair[i - 2]
                i -= 2
            else:
                eps[i - 1] = single[i - 1]
                i -= 1
        return float(eps.max()), eps

    def _group_bound(self, model, data, k: int, P: np.ndarray, lift: np.ndarray, c: np.ndarray, S: np.ndarray,
                     chi: float, grid: int) -> float:
        """``ε`` of the group (body ``k``, its child across a revolute joint of angle ``φ``), for every ``φ``.

        The child's twist is ``X(φ) P w + s x`` (``X`` the child's ``liMi`` inverse action, ``s`` its joint's
        axis), so ``Q̂(φ)`` and ``Q_Δ(φ; δβ)`` are trigonometric polynomials of degree 2 in ``φ``: their five
        coefficients are exact from five samples, which bounds their ``φ``-derivatives (``L_Q``, and ``L_Δ``
        over the ellipsoid). On a grid of ``grid`` cells of half-width ``η`` over one turn,
        ``ε ≤ max_g [ε_g + η (ε_g L_Q + L_Δ) / (λ_min(Q̂(φ_g)) − η L_Q)]`` with ``ε_g`` the Frobenius bound at the
        cell's centre (as in :meth:`r0_at`): between grid points the bound is proven, not sampled.
        """
        layout = self.base.layout
        child = k + 2  # joint id of the child body
        I_hat = [spatial_matrix(self.controller_pi[layout.body(b)]) for b in (k, k + 1)]
        unit = [spatial_matrix(e) for e in np.eye(10)]
        lifts = (lift[layout.body(k)], lift[layout.body(k + 1)])
        d = P.shape[1] + 1
        q = pin.neutral(model)
        axis_index = model.joints[child].idx_v

        def forms(phi: float):
            q[model.joints[child].idx_q] = phi
            pin.forwardKinematics(model, data, q)
            pin.computeJointJacobians(model, data, q)
            X = data.liMi[child].inverse().action
            s = pin.getJointJacobian(model, data, child, pin.LOCAL)[:, axis_index]
            Ta = np.hstack([P, np.zeros((6, 1))])
            Tb = np.hstack([X @ P, s[:, None]])
            Qhat = Ta.T @ I_hat[0] @ Ta + Tb.T @ I_hat[1] @ Tb
            # δβ ↦ vec(Q_Δ): the two bodies' spatial-inertia errors through the lift
            G = (np.array([(Ta.T @ U @ Ta).ravel() for U in unit]).T @ lifts[0]
                 + np.array([(Tb.T @ U @ Tb).ravel() for U in unit]).T @ lifts[1])
            return 0.5 * (Qhat + Qhat.T), G

        # exact degree-2 trigonometric coefficients from five samples (checked on a sixth)
        nodes = 2 * np.pi * np.arange(5) / 5
        samples = [forms(phi) for phi in nodes]
        basis = np.array([[1, np.cos(t), np.sin(t), np.cos(2 * t), np.sin(2 * t)] for t in nodes])
        inv = np.linalg.inv(basis)
        coef_Q = np.einsum("ij,jab->iab", inv, np.array([f[0] for f in samples]))
        coef_G = np.einsum("ij,jab->iab", inv, np.array([f[1] for f in samples]))
        t6 = 0.7
        Q6, G6 = forms(t6)
        b6 = np.array([1, np.cos(t6), np.sin(t6), np.cos(2 * t6), np.sin(2 * t6)])
        if not (np.allclose(np.einsum("i,iab->ab", b6, coef_Q), Q6, rtol=1e-8, atol=1e-12 * np.abs(Q6).max())
                and np.allclose(np.einsum("i,iab->ab", b6, coef_G), G6, rtol=1e-8, atol=1e-12 * max(np.abs(G6).max(), 1e-300))):
            return math.inf  # not a degree-2 trigonometric polynomial in φ: no pair bound
        weights = (0.0, 1.0, 1.0, 2.0, 2.0)  # |d/dφ| of 1, cos φ, sin φ, cos 2φ, sin 2φ
        L_Q = sum(w * np.linalg.norm(coef_Q[i], 2) for i, w in enumerate(weights))
        L_D = sum(w * (np.linalg.norm((coef_G[i] @ c).reshape(d, d), 2) + chi * np.linalg.norm(coef_G[i] @ S, 2))
                  for i, w in enumerate(weights))
        eta = np.pi / grid
        worst = 0.0
        for phi in -np.pi + eta + 2 * eta * np.arange(grid):
            b = np.array([1, np.cos(phi), np.sin(phi), np.cos(2 * phi), np.sin(2 * phi)])
            Qhat = np.einsum("i,iab->ab", b, coef_Q)
            G = np.einsum("i,iab->ab", b, coef_G)
            w, V = np.linalg.eigh(0.5 * (Qhat + Qhat.T))
            mu = w[0] - eta * L_Q
            if mu <= 0:
                return math.inf
            Rm = (V / np.sqrt(w)) @ V.T
            Gs = np.einsum("ab,bcp,cd->adp", Rm, G.reshape(d, d, -1), Rm).reshape(d * d, -1)
            eps_g = _centre_plus_ellipsoid(Gs, c, S, chi)
            worst = max(worst, eps_g + eta * (eps_g * L_Q + L_D) / mu)
        return worst

    def r0_at(self, robot: Robot, q: np.ndarray) -> float:
        """A proven bound on ``‖L⁻¹ΔM(q)L⁻ᵀ‖`` over the set at one configuration ``q``.

        ``ΔM(q)`` is linear in ``δβ`` (column ``i``: ``Y_b(q, 0, e_i) − Y_b(q, 0, 0)``); the bound is the
        spectral norm at the centre plus ``χ`` times the largest singular value of ``δβ ↦ vec(L⁻¹ΔML⁻ᵀ)``
        (a Frobenius norm, ≥ the spectral one), times ``S``: exact for the Frobenius norm over the ellipsoid.
        """
        n = robot.nv
        _, L = _mass_matrix(robot, robot.create_data(), np.asarray(q, dtype=float))
        zero = np.zeros(n)
        Y0 = self.base.regressor(q, zero, zero)
        Li = sla.solve_triangular(L, np.eye(n), lower=True)
        cols = np.stack([Li @ (self.base.regressor(q, zero, e) - Y0) for e in np.eye(n)], axis=1)  # (n, n, p)
        B = np.einsum("aip,bi->abp", cols, Li).reshape(n * n, -1)
        return _centre_plus_ellipsoid(B, self.offset, self._sqrt, self.radius)

    def r0_over(self, robot: Robot, tube) -> "RegionProof":
        """``r0`` proven at every configuration of a :class:`~.region.ConfigurationTube` (Proposition 4 of
        docs/identification.md; :func:`~.region.prove_r0_over`). Computed once per set and tube, then reused."""
        from .region import prove_r0_over

        key = ("tube", tube)  # frozen: hashed by its fields (the reference by identity), and kept alive here
        if key not in self._proofs:
            self._proofs[key] = prove_r0_over(self, robot, tube)
        return self._proofs[key]

    def bounds(self, robot: Robot, phi="cholesky", disturbance: float = 0.0, configurations=None,
               margin: float = 1.2, region=None) -> Uncertainty:
        """``r0`` and ``ψ̄_N(q, q̇)`` for every plant in the set (Φ = Cholesky), labelled with ``c``.

        ``ψ̄_N`` is proven at every state (:class:`EllipsoidPsiBound`). ``r0``, three ways: the proof for
        every configuration (:meth:`r0_global`) when neither ``region`` nor ``configurations`` is given;
        with ``region`` (a :class:`~.region.ConfigurationTube` around the reference), the proof over that
        tube (:meth:`r0_over`) — proven, and valid for a run whose guarantee stays inside the tube
        (:meth:`ConfigurationTube.admits <.region.ConfigurationTube.admits>`); with ``configurations``
        (samples of the states the controller will visit), the per-state proven bound's largest value over
        them times ``margin`` — labelled estimated (between samples it is not proven). The global proof is
        used instead whenever it is smaller.

        Args:
            robot: The controller's model (its inertias must be ``controller_pi``).
            phi: Must be Cholesky (the only Φ with a proof, as for declared sets).
            disturbance: A bound ``d`` [N·m] on torques the model does not have (unmodelled dynamics, an
                external load): added as ``‖L⁻¹‖ d``.
            configurations: Array ``(K, nq)`` of configurations, or None.
            margin: Factor ≥ 1 on the sampled ``r0``.
            region: A :class:`~.region.ConfigurationTube`, or None.

        Raises:
            InvalidParameterError: another Φ, a negative ``disturbance``, ``margin < 1``, both ``region`` and
                ``configurations``.
            IdentificationError: ``region`` on a robot the tube proof does not apply to (a joint ``M``
                depends on is not revolute).
            UncertaintyTooLargeError: ``r0 ≥ 0.5`` (the data do not pin the model down enough), naming
                the worst body (global) or saying to pass ``configurations``.
        """
        phi = as_phi(phi).sized(robot.nv)
        if phi.name != "cholesky":
            raise InvalidParameterError(
                f"bounds from an identified set are proven for phi='cholesky' only, got phi={phi.name!r}")
        layout = self.base.layout
        rs = layout.rigid_size
        if (tuple(robot.joint_names) != tuple(layout.robot.joint_names)
                or not np.allclose(layout.of(robot)[:rs], self.controller_pi[:rs], rtol=1e-9, atol=1e-12)
                or not np.array_equal(robot.model.armature, layout.robot.model.armature)):
            raise InvalidParameterError(
                f"robot {robot.name!r} is not the controller model these bounds are about: M̂ and N̂ in them are the "
                f"identified model's (its inertias are controller_pi); pass Identification.robot (or use "
                f"Identification.bounds())")
        if isinstance(disturbance, bool) or not (isinstance(disturbance, (int, float, np.floating))
                                                 and math.isfinite(disturbance) and disturbance >= 0):
            raise InvalidParameterError(f"disturbance must be a bound ≥ 0 [N·m], got {disturbance!r}")
        if not (isinstance(margin, (int, float)) and margin >= 1):
            raise InvalidParameterError(f"margin must be ≥ 1 (a factor on a sampled supremum), got {margin!r}")
        if region is not None and configurations is not None:
            raise InvalidParameterError(
                "pass region= (r0 proven over a tube) or configurations= (r0 estimated on samples), not both")
        names = self.base.layout.robot.model.names
        r_glob, eps = self.r0_global()
        worst = names[int(np.argmax(eps)) + 1]
        proven = True
        if region is not None:
            from .region import ConfigurationTube

            if not isinstance(region, ConfigurationTube):
                raise InvalidParameterError(
                    f"region must be a pinrobust.identification.ConfigurationTube, got {type(region).__name__}")
            proof = self.r0_over(robot, region)
            if r_glob <= proof.r0:
                r0, how = r_glob, f"r0 = {r_glob:.3g} proven at every configuration (worst body {worst})"
            else:
                r0, how = proof.r0, (proof.describe() + f"; valid while the error stays inside the tube (proven "
                                                        f"for every configuration: {r_glob:.3g})")
            check_r0(r0, {f"identified model error over the tube {region.describe()}": r0})
        elif configurations is None:
            r0 = r_glob
            if r0 >= 0.5:
                raise UncertaintyTooLargeError(
                    r0, {f"identified error of body {worst} (proof for every configuration)": r0},
                    hint="pass configurations= (the region the controller visits) for the per-configuration "
                         "bound, or identify from a longer or better-excited log")
            how = f"r0 = {r0:.3g} proven at every configuration (worst body {worst})"
        else:
            configurations = np.atleast_2d(np.asarray(configurations, dtype=float))
            sampled = max(self.r0_at(robot, q) for q in configurations)
            if r_glob <= margin * sampled:
                r0, how = r_glob, f"r0 = {r_glob:.3g} proven at every configuration (worst body {worst})"
            else:
                r0, proven = margin * sampled, False
                how = (f"r0 = {r0:.3g} ESTIMATED over the region: the per-configuration proven bound's largest "
                       f"value over {len(configurations)} configurations × margin {margin:g} (proven for every "
                       f"configuration: {r_glob:.3g})")
            check_r0(r0, {"identified model error over the configurations": r0})  # raises with the value
        psi = EllipsoidPsiBound(robot, self, float(disturbance))
        text = (f"at confidence {self.confidence:g} (every plant whose {self.dimension} base parameters lie in "
                f"the {self.confidence:g} ellipsoid): {how}; ψ̄_N(q, q̇) proven at every state"
                + (f", plus d = {disturbance:g} N·m unmodelled" if disturbance else ""))
        return Uncertainty(r0, psi, proven=proven, description=text, phi=phi, robot_name=robot.name,
                           joints=tuple(robot.joint_names), confidence=self.confidence)


def _mass_matrix(robot: Robot, data, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``M̂(q)`` and its lower Cholesky factor ``L``."""
    M = full_mass_matrix(robot.model, data, q)
    return M, np.linalg.cholesky(M)


def _centre_plus_ellipsoid(G: np.ndarray, c: np.ndarray, S: np.ndarray, chi: float) -> float:
    """``‖mat(G c)‖₂ + χ ‖G S‖₂`` for ``G`` the (d² × p) map ``δβ ↦ vec`` of a symmetric d × d form: a bound on that
    form's spectral norm over the ellipsoid ``c + χ S u``, ``|u| ≤ 1`` (the centre's spectral norm, plus the exact
    maximum of the rest's Frobenius norm, which is at least its spectral norm)."""
    d = math.isqrt(G.shape[0])
    C = (G @ c).reshape(d, d)
    return float(np.abs(np.linalg.eigvalsh(0.5 * (C + C.T))).max()) + chi * float(np.linalg.norm(G @ S, 2))


def _revolute(joint) -> bool:
    """A one-degree-of-freedom revolute joint (its placement is a rotation by the joint angle)."""
    name = joint.shortname()  # RX/RY/RZ, RevoluteUnaligned; not a continuous joint (nq = 2: cos, sin; RUBZ...)
    return joint.nv == 1 and joint.nq == 1 and (name.startswith("JointModelR") or name.startswith("JointModelRevolute"))


def spatial_matrix(pi: np.ndarray) -> np.ndarray:
    """The 6×6 spatial inertia (Pinocchio's order: linear, then angular) of ten dynamic parameters, linear
    in them (``pinocchio.Inertia.FromDynamicParameters`` divides by the mass, so it fails at ``m = 0``)."""
    m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = np.asarray(pi, dtype=float)
    H = np.array([[0.0, -hz, hy], [hz, 0.0, -hx], [-hy, hx, 0.0]])
    out = np.zeros((6, 6))
    out[:3, :3] = m * np.eye(3)
    out[:3, 3:] = -H
    out[3:, :3] = H
    out[3:, 3:] = [[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]
    return out


class EllipsoidPsiBound:
    """``ψ̄_N(q, q̇) = |L⁻¹Y_b c| + χ‖L⁻¹Y_b S‖₂ + ‖L⁻¹‖ d``: a bound on ``|L⁻¹ΔN|`` over the ellipsoid (the
    ellipsoid's part exact, the centre by the triangle inequality), plus the unmodelled part (module
    docstring). Picklable."""

    def __init__(self, robot: Robot, parameter_set: ParameterSet, disturbance: float = 0.0):
        self.robot = robot
        self.set = parameter_set
        self.disturbance = float(disturbance)
        self._chi = parameter_set.radius
        self._c = parameter_set.offset
        self._S = parameter_set._sqrt
        self._zero = np.zeros(robot.nv)
        self._data = robot.create_data()

    def __getstate__(self):
        state = self.__dict__.copy()
        state.pop("_data")
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._data = self.robot.create_data()

    def parts(self, q: np.ndarray, v: np.ndarray) -> tuple[float, float, float]:
        """The three terms: centre, ellipsoid, unmodelled (their sum is the bound)."""
        M, L = _mass_matrix(self.robot, self._data, q)
        Yb = self.set.base.regressor(q, v, self._zero)
        B = sla.solve_triangular(L, Yb, lower=True)
        centre = float(np.linalg.norm(B @ self._c))
        BS = B @ self._S
        ell = self._chi * math.sqrt(max(float(np.linalg.eigvalsh(BS @ BS.T)[-1]), 0.0))
        unmodelled = 0.0
        if self.disturbance:
            unmodelled = self.disturbance / math.sqrt(float(np.linalg.eigvalsh(M)[0]))
        return centre, ell, unmodelled

    def __call__(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> float:
        return float(sum(self.parts(q, v)))

    def __repr__(self) -> str:
        return f"EllipsoidPsiBound({self.robot.name!r}, confidence={self.set.confidence:g}, d={self.disturbance:g} N·m)"
