"""The compiled control step (numba): everything but the Pinocchio calls, in spec §4 order.

A step is ``[pin.crba] + one kernel call + pin.rnea``: the law's arithmetic on
m-vectors is a few hundred flops, and as separate numpy calls it would cost
~0.3 µs each, several times Pinocchio's RNEA. The kernel writes into a
preallocated workspace, so a step allocates nothing of ours.

:func:`_law` is the law, line by line with the report's equation numbers; for
every Φ the robust term comes down to one vector ``p = Φ Φᵀ x``:

    acc = U − γ⁻²ψ² p / max(1, |W|),   |W| = γ⁻¹ψ √(xᵀp),   x = D1E0ᵀ L

because ``M̂⁻¹K2 = −γ⁻¹ψ Φ η(W)`` with ``W = γ⁻¹ψ Φᵀx``; RNEA at ``acc`` gives
``u = N̂ + M̂ acc = K1 + K2`` (3.25). Linear algebra lives in :mod:`pinrobust._linalg`.

Layout. ``work`` has ``ROWS + MATRIX_BLOCKS·n`` rows of n = nv = m entries: the
``R_*`` vector rows, then four n×n matrices (the Cholesky factor; scratch for the
tridiagonalisation; ``D1E0`` given by general error functions; scratch for its LU
or for ``M̂Q⁻²M̂``). ``sc`` holds the ``S_*`` scalars. Both are views of one flat buffer.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ._linalg import (
    cholesky_block,
    cholesky_blocks,
    cholesky_solve_blocks,
    lambda_max,
    lambda_max_blocks,
    lu_factor,
    lu_solve,
    solve_block,
    sym_extremes_small,
)
from .error_functions._kinematics import frame_error_flat

__all__ = ["workspace", "step_plain", "step_with_m", "step_frame"]

# -- workspace rows -------------------------------------------------------------
R_SIGMA = 0  # σ_i (in)
R_HE = 1  # −(σ_i² + ω_i²) (in)
R_HED = 2  # 2 σ_i (in)
R_LSCALE = 3  # 1/(θ_i² ω_i²) (in)
R_E = 4  # e (out, or in for ERR_GIVEN*)
R_ED = 5  # ė (out, or in)
R_U = 6  # U = D1E0⁻¹(HT − g) (out)
R_ACC = 7  # acceleration passed to RNEA (out)
R_X = 8  # x = D1E0ᵀ L (out)
R_P = 9  # p = Φ Φᵀ x (out)
R_Q = 10  # copy of q (out)
R_V = 11  # copy of v (out)
R_G = 12  # g (in for ERR_GIVEN*)
R_TMP = 13  # scratch
R_TMP2 = 14  # scratch
R_TMP3 = 15  # scratch
R_DIAG = 16  # tridiagonal diagonal (scratch)
R_OFF = 17  # tridiagonal off-diagonal (scratch)
R_BLOCK = 18  # end index of each diagonal block of M̂ (in; see S_NBLOCKS)
R_LAMS = 19  # λ_max of each block (out, and warm start of the next step)
R_QACT = 20  # diagonal Q of Φ = M̂⁻¹Q (in, LAW_ACTUATOR)
R_ZERO = 21  # zeros (cold start of λ_max where no warm start is kept)
ROWS = 22
MATRIX_BLOCKS = 4  # n×n matrices after the rows: L, tridiagonalisation scratch, D1E0 (in), LU / M̂Q⁻²M̂ scratch

# -- scalars --------------------------------------------------------------------
S_PSI_M = 0  # r0/(1 − r0) (in)
S_PSI_N = 1  # ψ_N = ψ̄_N/(1 − r0) (in, per call)
S_INV_GAMMA = 2  # 1/γ (in)
S_LAW = 3  # LAW_* (in)
S_PHI_NORM = 4  # ‖Φ⁻¹‖ for Φ = Cholesky: 0 exact √λ_max, 1 Gershgorin (in)
S_ERR = 5  # ERR_* (in)
S_PSI = 6  # ψ (out)
S_WNORM = 7  # |W| (out)
S_LAMMAX = 8  # λ_max(M̂) (out)
S_N = 9  # n (in)
S_NBLOCKS = 10  # number of diagonal blocks of M̂ (in): the root subtrees of the kinematic tree
S_COND = 11  # κ₂(D1E0) (out, general error functions)
S_COND_LIMIT = 12  # largest κ₂(D1E0) accepted (in)
S_WARM_DTD = 13  # λ_max(D1E0ᵀD1E0) of the last step (warm start)
S_WARM_NDTD = 14  # λ_max(−D1E0ᵀD1E0) of the last step (warm start)
S_PERIOD = 15  # control period h [s] of the sampled-data law (in; 0: the continuous law)
NSCALARS = 16

# -- the law's paths (one per Φ, named by the pinrobust.phi classes) ----------------
LAW_CT = 0.0  # computed torque: K1 alone
LAW_IDENTITY = 1.0  # Φ = I
LAW_CHOLESKY = 2.0  # Φ = L⁻ᵀ, M̂ = L Lᵀ
LAW_ACTUATOR = 3.0  # Φ = M̂⁻¹ Q (Remark 3.4)

ERR_JOINT = 0.0  # e = yd − q computed here (Euclidean joint space)
ERR_GIVEN_MINUS_I = 1.0  # e, ė, g given in the workspace, D1E0 = −I
ERR_GIVEN = 2.0  # e, ė, g and D1E0 given in the workspace

# -- return codes -----------------------------------------------------------------
OK = 0
BAD_SIZE = 1  # + index of the argument (0..4)
NON_FINITE = 10  # + index of the argument
NOT_PD = 20  # M̂ not positive definite
BAD_RESULT = 21  # a non-finite acceleration from finite inputs
NEAR_SINGULAR = 22  # κ₂(D1E0) above the limit (Condition C.3), see S_COND
TOO_LARGE = 30  # + index of the argument: a finite entry beyond INPUT_LIMIT

#: Largest magnitude of a state or reference entry a step accepts ([rad], [rad/s], [rad/s²]
#: or [m]...). Far beyond any physical state, and small enough that RNEA on such inputs
#: (products of up to three of them with the model's parameters) cannot overflow a float64,
#: so a finite input always gives a finite torque.
INPUT_LIMIT = 1e50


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
    lam = lambda_max_blocks(A, ends, nblocks, False, work[R_ZERO], work[ROWS + n : ROWS + 2 * n], work[R_DIAG],
                            work[R_OFF], work[R_TMP2], work[R_TMP3])
    for b in range(nblocks):
        work[R_ZERO, b] = 0.0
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
def _sampled_tail(law, M, work, sc, n, normU) -> int:
    """The sampled-data law in its thin-layer limit (spec §9.1), after ``U``: ``acc = U + M̂⁻¹K2_k``.

    With ``s = ė − σ ⊙ e`` and ``v = −D1E0⁻¹ s`` (the acceleration change that cancels ``s``
    in one period ``h`` under the nominal model), the deadbeat correction ``K2 = M̂ v / h`` is
    clipped to the Ha–Gilbert ball ``|Φ⁻¹M̂⁻¹K2| ≤ γ⁻¹ψ``:

        acc = U + min(1, γ⁻¹ψ h / |Φ⁻¹v|) v / h,   |Φ⁻¹v| = |v| (Φ = I), √(vᵀM̂v) (Cholesky), |Q⁻¹M̂v| (M̂⁻¹Q)

    ``S_WNORM`` gets ``|Φ⁻¹v| / (h γ⁻¹ψ)`` (above 1: clipped), the analogue of ``|W|``.
    """
    e, ed, sigma, U, acc = work[R_E], work[R_ED], work[R_SIGMA], work[R_U], work[R_ACC]
    s, v = work[R_X], work[R_P]
    for i in range(n):
        s[i] = ed[i] - sigma[i] * e[i]  # s = ė − σ ⊙ e
    if sc[S_ERR] == ERR_GIVEN:  # v = −D1E0⁻¹ s with the LU of _general_jacobian (perm in R_TMP)
        rhs = work[R_TMP3]
        for i in range(n):
            rhs[i] = -s[i]
        lu_solve(work[ROWS + 3 * n : ROWS + 4 * n], work[R_TMP], rhs, v, work[R_TMP2], n)
    else:  # D1E0 = −I
        for i in range(n):
            v[i] = s[i]
    norm_v = 0.0
    if law == LAW_IDENTITY:
        for i in range(n):
            norm_v += v[i] * v[i]
        phi_inv_norm = 1.0
    elif law == LAW_CHOLESKY:  # |Lᵀv|² = vᵀM̂v; ‖Φ⁻¹‖ = √max_b λ_max(M̂_b)
        for i in range(n):
            t = 0.0
            for j in range(n):
                t += M[i, j] * v[j]
            norm_v += v[i] * t
        lam = lambda_max_blocks(M, work[R_BLOCK], int(sc[S_NBLOCKS]), sc[S_PHI_NORM] != 0.0, work[R_LAMS],
                                work[ROWS + n : ROWS + 2 * n], work[R_DIAG], work[R_OFF], work[R_TMP2], work[R_TMP3])
        sc[S_LAMMAX] = lam
        phi_inv_norm = math.sqrt(lam)
    else:  # Φ = M̂⁻¹Q: Φ⁻¹v = Q⁻¹M̂v
        Q = work[R_QACT]
        for i in range(n):
            t = 0.0
            for j in range(n):
                t += M[i, j] * v[j]
            norm_v += (t / Q[i]) ** 2
        phi_inv_norm = _actuator_norm(M, work, sc, n)
    psi = sc[S_PSI_M] * phi_inv_norm * normU + sc[S_PSI_N]  # ψ = ψ_M|U| + ψ_N   (3.24), (3.8)
    c = sc[S_INV_GAMMA] * psi  # radius γ⁻¹ψ of the Ha–Gilbert ball   (3.27)
    h = sc[S_PERIOD]
    ratio = math.sqrt(max(norm_v, 0.0)) / h  # |Φ⁻¹M̂⁻¹K2| of the unclipped deadbeat correction
    scale = 1.0 if ratio <= c else c / ratio
    for i in range(n):
        acc[i] = U[i] + scale * v[i] / h  # u = rnea(q, q̇, U + M̂⁻¹K2_k)
    sc[S_PSI] = psi
    sc[S_WNORM] = ratio / c if c > 0.0 else (math.inf if ratio > 0.0 else 0.0)
    return OK if _all_finite(acc) else BAD_RESULT


@nb.njit(cache=True, inline="always")
def _law(q, v, yd, yd_dot, yd_ddot, M, work, sc):
    """One control step up to the RNEA call (spec §4). Returns a code (:data:`OK` = 0)."""
    n = work.shape[1]
    # -- inputs: sizes, then NaN/inf or beyond INPUT_LIMIT (written out: as a call it measured ~60 ns slower)
    if q.size != n:
        return BAD_SIZE + 0
    if v.size != n:
        return BAD_SIZE + 1
    if yd.size != n:
        return BAD_SIZE + 2
    if yd_dot.size != n:
        return BAD_SIZE + 3
    if yd_ddot.size != n:
        return BAD_SIZE + 4
    b0, b1, b2, b3, b4 = _bad_entry(q), _bad_entry(v), _bad_entry(yd), _bad_entry(yd_dot), _bad_entry(yd_ddot)
    if b0 or b1 or b2 or b3 or b4:
        idx = 0 if b0 else 1 if b1 else 2 if b2 else 3 if b3 else 4
        bad = (b0, b1, b2, b3, b4)[idx]
        return (NON_FINITE if bad == 1 else TOO_LARGE) + idx
    sigma, h_e, h_ed, lscale = work[R_SIGMA], work[R_HE], work[R_HED], work[R_LSCALE]
    e, ed, g, U, x, acc = work[R_E], work[R_ED], work[R_G], work[R_U], work[R_X], work[R_ACC]
    joint = sc[S_ERR] == ERR_JOINT
    normU2 = 0.0
    for i in range(n):
        work[R_Q, i] = q[i]
        work[R_V, i] = v[i]
        if joint:
            e[i] = yd[i] - q[i]  # e = yd − q
            ed[i] = yd_dot[i] - v[i]  # ė = ẏd − q̇
            g[i] = yd_ddot[i]  # g = ÿd   (ë = D1E0 q̈ + g, D1E0 = −I)
        HT = h_e[i] * e[i] + h_ed[i] * ed[i]  # (HT)_i = −(σ_i² + ω_i²) e_i + 2σ_i ė_i   (3.19)
        U[i] = g[i] - HT  # U = D1E0⁻¹(HT − g) with D1E0 = −I
        normU2 += U[i] * U[i]
        x[i] = -(ed[i] - sigma[i] * e[i]) * lscale[i]  # x = D1E0ᵀ L, L_i = (ė_i − σ_i e_i)/(θ_i² ω_i²)
    if sc[S_ERR] == ERR_GIVEN:  # a general D1E0: the same U and x by LU
        code = _general_jacobian(work, sc, n)
        if code != OK:
            return code
        normU2 = 0.0
        for i in range(n):
            normU2 += U[i] * U[i]
    law = sc[S_LAW]
    if law == LAW_CT:  # K1 = N̂ + M̂U alone   (3.26)
        for i in range(n):
            acc[i] = U[i]
        sc[S_PSI] = 0.0
        sc[S_WNORM] = 0.0
        return OK if _all_finite(acc) else BAD_RESULT
    if sc[S_PERIOD] > 0.0:  # the sampled-data law (spec §9.1): its own robust term
        return _sampled_tail(law, M, work, sc, n, math.sqrt(normU2))
    # -- p = ΦΦᵀx, xᵀp and ‖Φ⁻¹‖ for the law's Φ (spec §6, Remark 3.4)
    if law == LAW_IDENTITY:  # Φ = I: p = x, ‖Φ⁻¹‖ = 1
        p, phi_inv_norm, xp = x, 1.0, 0.0
        for i in range(n):
            xp += x[i] * x[i]
    elif law == LAW_CHOLESKY:  # Φ = L⁻ᵀ, M̂ = L Lᵀ: p = M̂⁻¹x, ‖Φ⁻¹‖ = ‖Lᵀ‖ = √max_b λ_max(M̂_b)
        # (the block loop, λ included, is written out here: behind helpers it measured 40–100 ns slower;
        # _linalg.lambda_max_block is the same choice of λ for the other callers)
        p, L, y = work[R_P], work[ROWS : ROWS + n], work[R_TMP]
        lam, xp, b0 = 0.0, 0.0, 0
        for b in range(int(sc[S_NBLOCKS])):  # M̂ is block diagonal: one block per subtree of the base
            b1 = int(work[R_BLOCK, b])
            if not cholesky_block(M, L, b0, b1):
                return NOT_PD
            solve_block(L, x, p, y, b0, b1)
            for i in range(b0, b1):
                xp += x[i] * p[i]
            nb_ = b1 - b0
            if sc[S_PHI_NORM] == 0.0 and nb_ <= 3:
                lb = sym_extremes_small(M[b0:b1, b0:b1], nb_)[1]
            elif sc[S_PHI_NORM] == 0.0:
                lb = lambda_max(M[b0:b1, b0:b1], work[ROWS + n : ROWS + n + nb_, :nb_], work[R_DIAG, :nb_],
                                work[R_OFF, :nb_], work[R_TMP2, :nb_], work[R_TMP3, :nb_], nb_, work[R_LAMS, b])
            else:
                lb = 0.0
                for i in range(b0, b1):
                    s = 0.0
                    for j in range(b0, b1):
                        s += abs(M[i, j])
                    lb = max(lb, s)
            work[R_LAMS, b] = lb
            lam = max(lam, lb)
            b0 = b1
        sc[S_LAMMAX] = lam
        phi_inv_norm = math.sqrt(lam)
    else:  # Φ = M̂⁻¹Q
        code, phi_inv_norm, xp = _actuator_terms(M, work, sc, n)
        if code != OK:
            return code
        p = work[R_P]
    psi = sc[S_PSI_M] * phi_inv_norm * math.sqrt(normU2) + sc[S_PSI_N]  # ψ = ψ_M|U| + ψ_N   (3.24), (3.8)
    c = sc[S_INV_GAMMA] * psi  # γ⁻¹ψ
    w_norm = c * math.sqrt(max(xp, 0.0))  # |W| = γ⁻¹ψ |Φᵀx|   (3.28)
    k = c * c / max(1.0, w_norm)  # M̂⁻¹K2 = −γ⁻¹ψ Φ η(W) = −k p   (3.27), (2.18)
    for i in range(n):
        acc[i] = U[i] - k * p[i]  # u = rnea(q, q̇, U − k p) = K1 + K2   (3.25)
    sc[S_PSI] = psi
    sc[S_WNORM] = w_norm
    return OK if _all_finite(acc) else BAD_RESULT


# The dispatcher's cost grows with the number of array arguments (~50 ns each), so
# the workspace and the scalars travel as one flat buffer ``[sc | work]`` and the
# law without M̂ has its own entry point.
#: C-contiguous float64 vectors (and any-layout M̂: Pinocchio returns it C- or
#: F-ordered). Any other argument type is refused by the dispatcher with a
#: TypeError (no silent recompilation inside a control loop).
_VEC = "f8[::1]"
SIG_PLAIN = f"i8({_VEC}, {_VEC}, {_VEC}, {_VEC}, {_VEC}, {_VEC})"
SIG_WITH_M = f"i8({_VEC}, {_VEC}, {_VEC}, {_VEC}, {_VEC}, f8[:, :], {_VEC})"


def workspace(n: int, block_ends=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A flat buffer and its two views: scalars ``sc`` and workspace ``work`` (rows × n).

    Args:
        n: Number of degrees of freedom.
        block_ends: End index of each diagonal block of M̂ (default: one block).
    """
    rows = ROWS + MATRIX_BLOCKS * n
    buf = np.zeros(NSCALARS + rows * n)
    buf[S_N] = n
    sc, work = buf[:NSCALARS], buf[NSCALARS:].reshape(rows, n)
    sc[S_COND_LIMIT] = np.inf
    ends = [n] if block_ends is None else list(block_ends)
    sc[S_NBLOCKS] = len(ends)
    work[R_BLOCK, : len(ends)] = ends
    return buf, sc, work


@nb.njit(SIG_PLAIN, cache=True)
def step_plain(q, v, yd, yd_dot, yd_ddot, buf):
    """Computed torque or Φ = I: everything up to the RNEA call. Returns a code (0 = OK)."""
    n = int(buf[S_N])
    sc = buf[:NSCALARS]
    work = buf[NSCALARS:].reshape((ROWS + MATRIX_BLOCKS * n, n))
    return _law(q, v, yd, yd_dot, yd_ddot, work[:1], work, sc)


@nb.njit(SIG_WITH_M, cache=True)
def step_with_m(q, v, yd, yd_dot, yd_ddot, M, buf):
    """Φ = Cholesky (needs M̂ from CRBA): everything up to the RNEA call."""
    n = int(buf[S_N])
    if M.shape[0] != n or M.shape[1] != n:
        return BAD_SIZE + 0
    sc = buf[:NSCALARS]
    work = buf[NSCALARS:].reshape((ROWS + MATRIX_BLOCKS * n, n))
    return _law(q, v, yd, yd_dot, yd_ddot, M, work, sc)


SIG_FRAME = f"i8({_VEC}, {_VEC}, {_VEC}, {_VEC}, {_VEC}, f8[:, :], {_VEC}, {_VEC})"


@nb.njit(SIG_FRAME, cache=True)
def step_frame(q, v, yd, yd_dot, yd_ddot, M, buf, fbuf):
    """Frame-position error (compiled kinematics) and the law in one call: ``ERR_GIVEN`` semantics."""
    n = int(buf[S_N])
    if q.size != n or v.size != n or yd.size != n or yd_dot.size != n or yd_ddot.size != n:
        return BAD_SIZE + 0
    if _bad_entry(q) or _bad_entry(v):
        return NON_FINITE + 0  # re-diagnosed by the caller (NaN/inf or too large, and which argument)
    sc = buf[:NSCALARS]
    work = buf[NSCALARS:].reshape((ROWS + MATRIX_BLOCKS * n, n))
    frame_error_flat(q, v, yd, yd_dot, yd_ddot, fbuf, work[R_E], work[R_ED], work[ROWS + 2 * n : ROWS + 3 * n],
                     work[R_G])
    if sc[S_LAW] == LAW_CT or sc[S_LAW] == LAW_IDENTITY:
        return _law(q, v, yd, yd_dot, yd_ddot, work[:1], work, sc)
    return _law(q, v, yd, yd_dot, yd_ddot, M, work, sc)
