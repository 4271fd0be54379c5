"""The joint-space law as the module docstring of ``robust_tracking.py`` writes it, in plain numpy.

This is the *reference implementation* of the specialised law: the same formulas
as the fast path, evaluated the obvious way (``pin.crba`` + ``pin.nonLinearEffects``
called from Python, dense numpy for everything else, Φ built explicitly). It is
what the compiled step must reproduce to rounding (1e-12 relative); the general
form in ``oracle.py`` checks that these formulas are the report's law.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def reference_step(model, q, v, yd, yd_dot, yd_ddot, sigma, omega, theta, r0, psi_n_bar, phi, Q=None):
    """Return ``u`` of (3.25) for the joint-space error ``e = yd − q`` (``D1E0 = −I``, ``g = ÿd``)."""
    data = model.createData()
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    N = pin.nonLinearEffects(model, data, q, v)
    e, e_dot = yd - q, yd_dot - v
    HT = -(sigma**2 + omega**2) * e + 2 * sigma * e_dot  # (3.19)
    U = -(HT - yd_ddot)  # D1E0⁻¹ (HT − g) with D1E0 = −I
    K1 = N + M @ U  # (3.26)
    L = (e_dot - sigma * e) / (theta**2 * omega**2)
    if phi == "identity":
        Phi = np.eye(len(q))
    elif phi == "cholesky":
        Phi = np.linalg.inv(np.linalg.cholesky(M)).T  # Φ = L⁻ᵀ
    else:
        Phi = np.linalg.solve(M, np.diag(Q))  # Φ = M̂⁻¹Q
    gamma = (1 - 2 * r0) / (1 - r0)  # (3.8)
    psi = r0 * np.linalg.norm(np.linalg.inv(Phi), 2) / (1 - r0) * np.linalg.norm(U) + psi_n_bar / (1 - r0)  # (3.24)
    W = psi / gamma * Phi.T @ (-L)  # (3.28): Φᵀ D1E0ᵀ L
    nW = np.linalg.norm(W)
    eta = W if nW <= 1 else W / nW  # (2.18)
    K2 = -psi / gamma * M @ Phi @ eta  # (3.27)
    return K1 + K2
