"""Physically consistent inertial parameters: pseudo-inertia matrices and the log-Cholesky parametrisation.

A body's ten parameters are physically realisable by some mass density iff its 4×4
**pseudo-inertia** ``J = [[Σ, h], [hᵀ, m]]`` (``Σ = ½ tr(I) 1 − I`` about the joint frame's origin,
``h = m c``) is positive definite (Wensing, Kim & Slotine, RA-L 2017). Writing ``J = U Uᵀ`` with
``U = e^α [[e^{d1}, s12, s13, t1], [0, e^{d2}, s23, t2], [0, 0, e^{d3}, t3], [0, 0, 0, 1]]``
gives the **log-Cholesky** parameters ``θ = (α, d1, d2, d3, s12, s23, s13, t1, t2, t3)`` (Rucker &
Wensing 2022, Pinocchio's :class:`pinocchio.LogCholeskyParameters`): every real ``θ`` is a
consistent body, so an unconstrained solver over ``θ`` never leaves the consistent set.

:func:`consistent_parameters` finds the consistent model closest to the least-squares base
parameters in their own metric (``(β(π) − β̂)ᵀ Σ_β⁻¹ (β(π) − β̂)``), with a small pull towards the
nominal model in the directions data cannot see (the unidentifiable ones), measured in the same
relative pseudo-inertia metric the bound on ``r0`` uses (:func:`relative_map`).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import scipy.linalg as sla
import scipy.optimize as opt

from ..exceptions import IdentificationError
from .parameters import BaseParameters

__all__ = ["pseudo_inertia", "log_cholesky", "relative_map", "least_norm_lift", "consistent_parameters",
           "ConsistentFit"]

logger = logging.getLogger(__name__)

#: Reversal permutation: an upper Cholesky factor from numpy's lower one.
_REV = np.eye(4)[::-1]


def pseudo_inertia(pi: np.ndarray) -> np.ndarray:
    """The 4×4 pseudo-inertia ``J`` of a body's ten dynamic parameters (linear in them)."""
    return pin.PseudoInertia.FromDynamicParameters(np.asarray(pi, dtype=float)).toMatrix()


def log_cholesky(pi: np.ndarray) -> np.ndarray:
    """Log-Cholesky parameters ``θ`` (Pinocchio's order) of a body with ``J ≻ 0``.

    Raises:
        IdentificationError: the body is not strictly physically consistent (``J`` not positive definite).
    """
    J = pseudo_inertia(pi)
    w = np.linalg.eigvalsh(J)
    try:
        if not w[0] > 1e-12 * max(abs(w[-1]), 1e-300):  # numerically singular: Cholesky may pass on rounding
            raise np.linalg.LinAlgError("singular pseudo-inertia")
        U = _REV @ np.linalg.cholesky(_REV @ J @ _REV) @ _REV
    except np.linalg.LinAlgError as err:
        raise IdentificationError(
            f"a body's inertial parameters {np.round(pi, 6).tolist()} are not physically consistent (its "
            f"pseudo-inertia has eigenvalues {np.round(np.linalg.eigvalsh(J), 9).tolist()}, expected all > 0): "
            f"a point mass, a massless link or a rotational inertia violating the triangle inequality") from err
    alpha = np.log(U[3, 3])
    V = U / U[3, 3]
    return np.array([alpha, np.log(V[0, 0]), np.log(V[1, 1]), np.log(V[2, 2]),
                     V[0, 1], V[1, 2], V[0, 2], V[0, 3], V[1, 3], V[2, 3]])


def relative_map(pi_hat: np.ndarray) -> np.ndarray:
    """The 16 × 10 matrix ``A`` with ``A δπ = vec(Ĵ^{-1/2} J(δπ) Ĵ^{-1/2})`` (``Ĵ`` the pseudo-inertia of
    ``pi_hat``, symmetric square root): a change of a body's parameters relative to the body itself.

    ``‖A δπ‖ ≥ ‖Ĵ^{-1/2} J(δπ) Ĵ^{-1/2}‖₂``, and ``−ε Ĵ ⪯ J(δπ) ⪯ ε Ĵ`` with ``ε`` that spectral norm.
    """
    J = pseudo_inertia(pi_hat)
    w, V = np.linalg.eigh(J)
    if w[0] <= 0:
        raise IdentificationError(f"relative_map needs a strictly consistent body (pseudo-inertia eigenvalues {w})")
    R = (V / np.sqrt(w)) @ V.T
    cols = []
    for i in range(10):
        e = np.zeros(10)
        e[i] = 1.0
        cols.append((R @ pseudo_inertia(e) @ R).reshape(-1))
    return np.array(cols).T


def least_norm_lift(K: np.ndarray, A: list) -> np.ndarray:
    """The lift ``P`` (``K P = I``) that turns a base-parameter change ``δβ`` into the body changes
    ``δπ = P δβ`` of least ``Σ_k |A_k δπ_k|²`` (``A`` one matrix per body, ten columns each).

    Null-space form, well scaled whatever the bodies' sizes: ``δπ = K⁺δβ + N z``, ``N`` a basis of ``ker K``,
    ``z = −(A N)⁺ A K⁺ δβ``.

    Raises:
        IdentificationError: ``K P = I`` fails (``K`` not of full row rank).
    """
    A_all = sla.block_diag(*A)
    K_pinv = np.linalg.pinv(K)
    null = sla.null_space(K)
    lift = K_pinv - null @ np.linalg.lstsq(A_all @ null, A_all @ K_pinv, rcond=None)[0]
    if np.abs(K @ lift - np.eye(K.shape[0])).max() > 1e-8:
        raise IdentificationError("could not lift base-parameter errors to bodies (K P ≠ I)")
    return lift


def _consistent_start(base: BaseParameters, beta: np.ndarray, prior: np.ndarray, A: list) -> np.ndarray:
    """A consistent start near the estimate: the prior moved onto ``K π = β̂`` by the least change in the prior's
    relative metric, then each body's pseudo-inertia clipped to eigenvalues ≥ 1e-3 of the prior body's largest.

    Starting at the prior itself can leave the solver far from the data (a payload several times a light
    link's mass) in directions it then crawls along."""
    layout = base.layout
    rs = layout.rigid_size
    rows, K = base.rigid_block()
    out = prior.copy()
    out[:rs] += least_norm_lift(K, A) @ (beta[rows] - K @ prior[:rs])
    for k in range(layout.bodies):
        J = pseudo_inertia(out[layout.body(k)])
        w, V = np.linalg.eigh(J)
        floor = 1e-3 * np.linalg.eigvalsh(pseudo_inertia(prior[layout.body(k)]))[-1]
        J = (V * np.maximum(w, floor)) @ V.T
        out[layout.body(k)] = pin.PseudoInertia.FromMatrix(J).toDynamicParameters()
    return out


@dataclass(frozen=True)
class ConsistentFit:
    """A physically consistent full parameter vector and how well it matches the least-squares estimate.

    Attributes:
        pi: Full parameters (bodies' ten each, then viscous, then Coulomb; friction ≥ 0).
        misfit: ``(Kπ − β̂)ᵀ Σ_β⁻¹ (Kπ − β̂)``: 0 when a consistent model reproduces the estimate exactly.
        evaluations: Residual evaluations the solver used.
    """

    pi: np.ndarray
    misfit: float
    evaluations: int


def consistent_parameters(base: BaseParameters, beta: np.ndarray, covariance: np.ndarray, prior: np.ndarray,
                          prior_weight: float = 1e-4) -> ConsistentFit:
    """The physically consistent ``π`` whose base parameters best match ``β̂`` (log-Cholesky least squares).

    Minimises ``|W (Kπ(θ) − β̂)|² + λ Σ_k |A_k (π_k(θ) − π_k,prior)|²`` over log-Cholesky ``θ`` per body and
    friction ≥ 0, with ``W`` the whitening of ``Σ_β`` and ``A_k`` the prior body's :func:`relative_map`
    (``λ = prior_weight``: small, so the data decide every identifiable direction and the prior only
    the invisible ones). Solved by :func:`scipy.optimize.least_squares` (trust-region reflective, with
    bounds on the friction).

    Raises:
        IdentificationError: the prior has a body that is not strictly consistent (no log-Cholesky start).
    """
    layout = base.layout
    nb, nv = layout.bodies, layout.nv
    K = base.K
    Lc = np.linalg.cholesky(covariance)
    A = [relative_map(prior[layout.body(k)]) for k in range(nb)]
    for k in range(nb):
        log_cholesky(prior[layout.body(k)])  # refuses a prior body that is not strictly consistent
    start = _consistent_start(base, beta, prior, A)
    theta0 = np.concatenate([log_cholesky(start[layout.body(k)]) for k in range(nb)])
    # friction start: the estimate's own friction entries (each a base parameter by itself), else the prior's
    fr_start = np.maximum(prior[layout.rigid_size:], 0.0)
    for r, i in enumerate(base.independent):
        if i >= layout.rigid_size and np.count_nonzero(K[r]) == 1:
            fr_start[i - layout.rigid_size] = max(beta[r], 0.0)
    x0 = np.concatenate([theta0, fr_start])
    sqrt_lam = np.sqrt(prior_weight)

    def full(x):
        pi = np.empty(layout.size)
        for k in range(nb):
            pi[layout.body(k)] = pin.LogCholeskyParameters(x[10 * k:10 * k + 10]).toDynamicParameters()
        pi[layout.rigid_size:] = x[10 * nb:]
        return pi

    def residual(x):
        with np.errstate(over="ignore", invalid="ignore"):
            pi = full(x)
        if not np.all(np.isfinite(pi)):  # exp overflow far from the solution: a large, finite residual
            return np.full(len(beta) + 10 * nb, 1e12)
        misfit = sla.solve_triangular(Lc, K @ pi - beta, lower=True)
        pri = [A[k] @ (pi[layout.body(k)] - prior[layout.body(k)]) for k in range(nb)]
        return np.concatenate([misfit, sqrt_lam * np.concatenate(pri)])

    WK = sla.solve_triangular(Lc, K, lower=True)
    prior_block = sla.block_diag(*A)

    def jacobian(x):  # d residual / d x: Pinocchio's log-Cholesky Jacobian per body, friction identity
        D = np.zeros((layout.size, x.size))
        for k in range(nb):
            D[layout.body(k), 10 * k:10 * k + 10] = pin.LogCholeskyParameters(x[10 * k:10 * k + 10]).calculateJacobian()
        D[layout.rigid_size:, 10 * nb:] = np.eye(2 * nv)
        return np.vstack([WK @ D, sqrt_lam * (prior_block @ D[:layout.rigid_size])])

    lower = np.concatenate([np.full(10 * nb, -np.inf), np.zeros(2 * nv)])
    upper = np.full(x0.size, np.inf)
    sol = opt.least_squares(residual, x0, jac=jacobian, bounds=(lower, upper), method="trf", x_scale="jac", tr_solver="lsmr",
                            xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=400)
    pi = full(sol.x)
    m = sla.solve_triangular(Lc, K @ pi - beta, lower=True)
    misfit = float(m @ m)
    logger.info("consistent parameters: misfit %.3g (χ² units), %d evaluations, %s", misfit, sol.nfev, sol.message)
    return ConsistentFit(pi, misfit, int(sol.nfev))
