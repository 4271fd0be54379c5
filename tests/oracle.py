"""Independent implementation of the law in its general form (spec §4, Section 2 of the report).

Everything is built as explicit matrices: ``α``, ``β``, ``S = D1E0 Φ``, the
modal basis ``P_H``, ``A, B, C``, the state ``Z = (e_1, ė_1, …)``; nothing is
shared with the library's specialised implementation except Pinocchio's
``crba``/``nonLinearEffects`` for ``M̂``, ``N̂``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def block_diag(blocks):
    rows = sum(b.shape[0] for b in blocks)
    cols = sum(b.shape[1] for b in blocks)
    out = np.zeros((rows, cols))
    r = c = 0
    for b in blocks:
        out[r : r + b.shape[0], c : c + b.shape[1]] = b
        r += b.shape[0]
        c += b.shape[1]
    return out


def general_form(model, q, v, e, e_dot, D1E0, g, sigma, omega, theta, r0, psi_n_bar, phi, Q=None):
    """Return ``(u, K1, K2, W, psi)`` from (2.14), (2.17), (2.19) with explicit matrices."""
    data = model.createData()
    M = pin.crba(model, data, q).copy()
    M = np.triu(M) + np.triu(M, 1).T  # use only the upper triangle: independent of how crba fills it
    N = pin.nonLinearEffects(model, data, q, v).copy()
    m = len(e)
    Minv = np.linalg.inv(M)
    beta = D1E0 @ Minv
    alpha = g - D1E0 @ Minv @ N
    if phi == "identity":
        Phi = np.eye(m)
    elif phi == "actuator":
        Phi = Minv @ np.diag(Q)  # Φ = M̂⁻¹Q (Remark 3.4)
    else:
        Phi = np.linalg.inv(np.linalg.cholesky(M)).T  # Φ = L⁻ᵀ
    S = D1E0 @ Phi
    Z = np.empty(2 * m)
    Z[0::2], Z[1::2] = e, e_dot
    H = block_diag([np.array([[-(s**2 + w**2), 2 * s]]) for s, w in zip(sigma, omega)])
    B = block_diag([np.array([[0.0], [1.0]]) for _ in range(m)])
    A = block_diag([np.array([[0.0, 1.0], [0.0, 0.0]]) for _ in range(m)])
    P = block_diag([th * np.array([[1.0, 0.0], [s, w]]) for s, w, th in zip(sigma, omega, theta)])
    # sanity: P⁻¹ (A + B H) P is the modal form diag [[σ, ω], [−ω, σ]]
    AH = A + B @ H
    modal = np.linalg.solve(P, AH @ P)
    expect = block_diag([np.array([[s, w], [-w, s]]) for s, w in zip(sigma, omega)])
    assert np.allclose(modal, expect, atol=1e-9 * np.abs(expect).max())
    K1 = np.linalg.solve(beta, H @ Z - alpha)  # (2.14)
    U = np.linalg.solve(D1E0, H @ Z - g)
    gamma = (1 - 2 * r0) / (1 - r0)
    psi_M = r0 * np.linalg.norm(np.linalg.inv(Phi), 2) / (1 - r0)
    psi = psi_M * np.linalg.norm(U) + psi_n_bar / (1 - r0)
    Pinv = np.linalg.inv(P)
    W = psi / gamma * S.T @ B.T @ Pinv.T @ Pinv @ Z  # (2.17)
    nW = np.linalg.norm(W)
    eta = W if nW <= 1 else W / nW  # (2.18)
    K2 = -psi / gamma * np.linalg.solve(beta, S @ eta)  # (2.19)
    return K1 + K2, K1, K2, W, psi


def sampled_thin_layer(model, q, v, e, e_dot, D1E0, g, sigma, omega, r0, psi_n_bar, phi, h, Q=None, theta=0.0):
    """Return ``(u, K1, K2, psi)`` of the sampled-data law (spec §9.1), explicitly: thin layer (``theta = 0``) or
    the boundary layer ``theta`` [s].

    ``K2 = M̂ Φ ξ`` with ``ξ`` the Euclidean projection of ``Φ⁻¹(−D1E0⁻¹ s)/(h + θ)`` on the ball of
    radius ``γ⁻¹ψ``, ``s = ė − σ ⊙ e``; ``K1`` and ``ψ`` as (2.14), (3.24), built from matrices.
    """
    data = model.createData()
    M = pin.crba(model, data, q).copy()
    M = np.triu(M) + np.triu(M, 1).T
    N = pin.nonLinearEffects(model, data, q, v).copy()
    sigma, omega = np.asarray(sigma, float), np.asarray(omega, float)
    if phi == "identity":
        Phi = np.eye(len(e))
    elif phi == "actuator":
        Phi = np.linalg.inv(M) @ np.diag(Q)
    else:
        Phi = np.linalg.inv(np.linalg.cholesky(M)).T
    HT = -(sigma**2 + omega**2) * e + 2 * sigma * e_dot  # (3.19)
    U = np.linalg.solve(D1E0, HT - g)
    K1 = N + M @ U  # (3.26)
    gamma = (1 - 2 * r0) / (1 - r0)
    psi = r0 * np.linalg.norm(np.linalg.inv(Phi), 2) / (1 - r0) * np.linalg.norm(U) + psi_n_bar / (1 - r0)
    s = e_dot - sigma * e
    target = np.linalg.solve(Phi, -np.linalg.solve(D1E0, s)) / (h + theta)  # Φ⁻¹M̂⁻¹ of the unclipped K2
    radius = psi / gamma
    xi = target if np.linalg.norm(target) <= radius else radius * target / np.linalg.norm(target)
    K2 = M @ Phi @ xi
    return K1 + K2, K1, K2, psi
