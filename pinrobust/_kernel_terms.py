"""Compiled parts of the step off its main line (:mod:`pinrobust._kernel`): a general ``D1E0``, the
actuator-shaped Φ, and the sampled-data law's robust term (spec §9.1)."""

from __future__ import annotations

import math

import numba as nb

from ._layout import (
    BAD_RESULT,
    ERR_GIVEN,
    INPUT_LIMIT,
    LAW_ACTUATOR,
    LAW_CHOLESKY,
    LAW_IDENTITY,
    NEAR_SINGULAR,
    NOT_PD,
    OK,
    ROWS,
    R_ACC,
    R_BLOCK,
    R_DIAG,
    R_E,
    R_ED,
    R_G,
    R_HE,
    R_HED,
    R_LSCALE,
    R_OFF,
    R_P,
    R_QACT,
    R_SIGMA,
    R_TMP,
    R_TMP2,
    R_TMP3,
    R_U,
    R_X,
    S_COND,
    S_COND_LIMIT,
    S_ERR,
    S_INV_GAMMA,
    S_NBLOCKS,
    S_PERIOD,
    S_LAYER,
    S_PSI,
    S_PSI_M,
    S_PSI_N,
    S_WARM_DTD,
    S_WARM_NDTD,
    S_WNORM,
)
from ._linalg import cholesky_blocks, cholesky_solve_blocks, lambda_max, lambda_max_block, lu_factor, lu_solve
from ._linalg import sym_extremes_small


@nb.njit(cache=True, fastmath=False)
def _all_finite(x) -> bool:
    for i in range(x.size):
        if not math.isfinite(x[i]):
            return False
    return True


@nb.njit(cache=True, fastmath=False)
def _bad_entry(x) -> int:
    """0 when every entry is finite and within :data:`INPUT_LIMIT`; 1 for a NaN/inf; 2 for a huge entry."""
    for i in range(x.size):
        if not abs(x[i]) <= INPUT_LIMIT:
            return 1 if not math.isfinite(x[i]) else 2
    return 0


@nb.njit(cache=True)
def _general_jacobian(work, sc, n) -> int:
    """General D1E0 (given in its matrix rows): check κ₂ (Condition C.3), then ``U = D1E0⁻¹(HT − g)``
    and ``x = D1E0ᵀ L`` (3.19), (3.26), (3.28)."""
    D = work[ROWS + 2 * n : ROWS + 3 * n]
    A = work[ROWS : ROWS + n]  # scratch (the Cholesky rows are filled later)
    T = work[ROWS + n : ROWS + 2 * n]
    LU = work[ROWS + 3 * n : ROWS + 4 * n]
    e, ed, g, U, x = work[R_E], work[R_ED], work[R_G], work[R_U], work[R_X]
    sigma, h_e, h_ed, lscale = work[R_SIGMA], work[R_HE], work[R_HED], work[R_LSCALE]
    # κ₂(D) = √(λ_max(DᵀD) / λ_min(DᵀD)), λ_min(A) = −λ_max(−A)
    for i in range(n):
        for j in range(n):
            s = 0.0
            for k in range(n):
                s += D[k, i] * D[k, j]
            A[i, j] = s
    if n <= 3:  # closed form (task-space points: m = 2 or 3)
        lmin, lmax = sym_extremes_small(A, n)
    else:
        lmax = lambda_max(A, T, work[R_DIAG], work[R_OFF], work[R_TMP2], work[R_TMP3], n, sc[S_WARM_DTD])
        for i in range(n):
            for j in range(n):
                A[i, j] = -A[i, j]
        nlmin = lambda_max(A, T, work[R_DIAG], work[R_OFF], work[R_TMP2], work[R_TMP3], n, sc[S_WARM_NDTD])
        sc[S_WARM_DTD], sc[S_WARM_NDTD] = lmax, nlmin
        lmin = -nlmin
    if not (lmin > 0.0) or not math.isfinite(lmax):
        sc[S_COND] = math.inf
        return NEAR_SINGULAR
    cond = math.sqrt(lmax / lmin)
    sc[S_COND] = cond
    if cond > sc[S_COND_LIMIT]:
        return NEAR_SINGULAR
    rhs = work[R_TMP3]
    for i in range(n):
        rhs[i] = h_e[i] * e[i] + h_ed[i] * ed[i] - g[i]  # HT − g   (3.19)
    lu_factor(D, LU, work[R_TMP], n)
    lu_solve(LU, work[R_TMP], rhs, U, work[R_TMP2], n)  # U = D1E0⁻¹(HT − g)
    for j in range(n):  # x = D1E0ᵀ L
        s = 0.0
        for i in range(n):
            s += D[i, j] * (ed[i] - sigma[i] * e[i]) * lscale[i]
        x[j] = s
    return OK


@nb.njit(cache=True)
def _actuator_norm(M, work, sc, n) -> float:
    """``‖Φ⁻¹‖ = ‖Q⁻¹M̂‖ = √λ_max(M̂Q⁻²M̂)`` for Φ = M̂⁻¹Q, block by block (a cold start each step)."""
    Q, A = work[R_QACT], work[ROWS + 3 * n : ROWS + 4 * n]
    ends, nblocks = work[R_BLOCK], int(sc[S_NBLOCKS])
    b0 = 0
    for b in range(nblocks):  # A = M̂ Q⁻² M̂
        b1 = int(ends[b])
        for i in range(b0, b1):
            for j in range(b0, b1):
                s = 0.0
                for k in range(b0, b1):
                    s += M[i, k] * M[k, j] / (Q[k] * Q[k])
                A[i, j] = s
        b0 = b1
    lam, b0 = 0.0, 0
    for b in range(nblocks):  # cold start (warm = 0) each step
        b1 = int(ends[b])
        lam = max(lam, lambda_max_block(A, b0, b1, False, 0.0, work[ROWS + n : ROWS + 2 * n], work[R_DIAG],
                                        work[R_OFF], work[R_TMP2], work[R_TMP3]))
        b0 = b1
    return math.sqrt(lam)


@nb.njit(cache=True)
def _actuator_terms(M, work, sc, n):
    """Φ = M̂⁻¹Q (Remark 3.4): ``p = M̂⁻¹Q²M̂⁻¹x`` into row ``R_P``; ``(code, ‖Φ⁻¹‖, xᵀp)``, ``xᵀp = |Q M̂⁻¹x|²``."""
    x, p, Q = work[R_X], work[R_P], work[R_QACT]
    L = work[ROWS : ROWS + n]
    ends, nblocks = work[R_BLOCK], int(sc[S_NBLOCKS])
    if not cholesky_blocks(M, L, ends, nblocks):
        return NOT_PD, 0.0, 0.0
    z = work[R_TMP3]
    cholesky_solve_blocks(L, x, z, work[R_TMP], ends, nblocks)  # z = M̂⁻¹x
    xp = 0.0
    y = work[R_TMP]
    for i in range(n):
        xp += (Q[i] * z[i]) ** 2
        y[i] = Q[i] * Q[i] * z[i]
    cholesky_solve_blocks(L, y, p, work[R_TMP2], ends, nblocks)  # p = M̂⁻¹Q²M̂⁻¹x
    return OK, _actuator_norm(M, work, sc, n), xp


@nb.njit(cache=True)
def _sampled_tail(law, M, work, sc, n, normU, phi_inv_norm) -> int:
    """The sampled-data law (spec §9.1), after ``U`` and ``‖Φ⁻¹‖``: ``acc = U + M̂⁻¹K2_k``.

    With ``s = ė − σ ⊙ e`` and ``v = −D1E0⁻¹ s`` (the acceleration change that cancels ``s``
    in one period ``h`` under the nominal model), the correction ``K2 = M̂ v / (h + θ)`` (θ = ``S_LAYER``;
    θ = 0: the thin layer's deadbeat) is clipped to the Ha–Gilbert ball ``|Φ⁻¹M̂⁻¹K2| ≤ γ⁻¹ψ``:

        acc = U + min(1, γ⁻¹ψ τ / |Φ⁻¹v|) v / τ,   τ = h + θ,
        |Φ⁻¹v| = |v| (Φ = I), √(vᵀM̂v) (Cholesky), |Q⁻¹M̂v| (M̂⁻¹Q)

    ``S_WNORM`` gets ``|Φ⁻¹v| / (τ γ⁻¹ψ)`` (above 1: clipped), the analogue of ``|W|``.
    """
    e, ed, sigma, U, acc = work[R_E], work[R_ED], work[R_SIGMA], work[R_U], work[R_ACC]
    s, v = work[R_X], work[R_P]
    for i in range(n):
        s[i] = ed[i] - sigma[i] * e[i]  # s = ė − σ ⊙ e
    if sc[S_ERR] == ERR_GIVEN:  # v = −D1E0⁻¹ s, with the LU of _general_jacobian
        LU, perm, rhs = work[ROWS + 3 * n : ROWS + 4 * n], work[R_TMP], work[R_TMP3]
        if law == LAW_ACTUATOR:  # its branch used the LU rows and the permutation row as scratch: refactor
            lu_factor(work[ROWS + 2 * n : ROWS + 3 * n], LU, perm, n)
        for i in range(n):
            rhs[i] = -s[i]
        lu_solve(LU, perm, rhs, v, work[R_TMP2], n)
    else:  # D1E0 = −I
        for i in range(n):
            v[i] = s[i]
    norm_v = 0.0  # |Φ⁻¹v|²
    if law == LAW_IDENTITY:
        for i in range(n):
            norm_v += v[i] * v[i]
    else:  # Cholesky: |Lᵀv|² = vᵀM̂v; M̂⁻¹Q: |Q⁻¹M̂v|²
        Q = work[R_QACT]
        for i in range(n):
            t = 0.0
            for j in range(n):
                t += M[i, j] * v[j]
            norm_v += v[i] * t if law == LAW_CHOLESKY else (t / Q[i]) ** 2
    psi = sc[S_PSI_M] * phi_inv_norm * normU + sc[S_PSI_N]  # ψ = ψ_M|U| + ψ_N   (3.24), (3.8)
    c = sc[S_INV_GAMMA] * psi  # radius γ⁻¹ψ of the Ha–Gilbert ball   (3.27)
    tau = sc[S_PERIOD] + sc[S_LAYER]  # h + θ: the implicit Euler step of a layer of time constant θ
    ratio = math.sqrt(max(norm_v, 0.0)) / tau  # |Φ⁻¹M̂⁻¹K2| of the unclipped correction
    scale = 1.0 if ratio <= c else c / ratio
    for i in range(n):
        acc[i] = U[i] + scale * v[i] / tau  # u = rnea(q, q̇, U + M̂⁻¹K2_k)
    sc[S_PSI] = psi
    sc[S_WNORM] = ratio / c if c > 0.0 else (math.inf if ratio > 0.0 else 0.0)
    return OK if _all_finite(acc) else BAD_RESULT
