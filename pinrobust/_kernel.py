"""Fused numeric kernel of the control step (numba): everything but the Pinocchio calls.

The law's arithmetic on m-vectors is a few hundred flops; as separate numpy
calls it would cost ~0.3 µs each, several times Pinocchio's RNEA. One compiled
call does it all, writing into a preallocated workspace, so a step is
``[crba] + kernel + rnea`` with no allocation of ours.

Workspace layout (``work``, shape ``(ROWS + 2n, n)``, n = nv = m): see the
``R_*`` row indices. Scalars (``sc``): see the ``S_*`` indices.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .error_functions._kinematics import frame_error_flat

# -- workspace rows -------------------------------------------------------------
R_SIGMA = 0  # σ_i
R_HE = 1  # −(σ_i² + ω_i²)
R_HED = 2  # 2 σ_i
R_LSCALE = 3  # 1/(θ_i² ω_i²)
R_E = 4  # e (out, or in for ERR_GIVEN)
R_ED = 5  # ė (out, or in)
R_U = 6  # U (out)
R_ACC = 7  # acceleration passed to RNEA (out)
R_X = 8  # x = D1E0ᵀ L (out)
R_MINVX = 9  # M̂⁻¹ x (out, Cholesky)
R_Q = 10  # copy of q (out)
R_V = 11  # copy of v (out)
R_G = 12  # g (in for ERR_GIVEN)
R_TMP = 13  # scratch
R_TMP2 = 14  # scratch
R_TMP3 = 15  # scratch
R_DIAG = 16  # tridiagonal diagonal (scratch)
R_OFF = 17  # tridiagonal off-diagonal (scratch)
R_BLOCK = 18  # end index of each diagonal block of M̂ (in; see S_NBLOCKS)
R_LAMS = 19  # λ_max of each block (out, and warm start)
R_QACT = 20  # diagonal Q of the actuator-shaped Φ = M̂⁻¹Q (in, LAW_ACTUATOR)
ROWS = 21  # then n rows each: Cholesky factor, tridiagonalisation scratch, D1E0 (in), LU scratch
NBLOCK_ROWS = 4

# -- scalars --------------------------------------------------------------------
S_PSI_M = 0  # r0/(1 − r0) (in)
S_PSI_N = 1  # ψ_N = ψ̄_N/(1 − r0) (in, per call)
S_INV_GAMMA = 2  # 1/γ (in)
S_LAW = 3  # LAW_* (in)
S_PHI_NORM = 4  # 0 exact √λ_max, 1 Gershgorin (in)
S_ERR = 5  # ERR_* (in)
S_PSI = 6  # ψ (out)
S_WNORM = 7  # |W| (out)
S_LAMMAX = 8  # λ_max(M̂) (out, and warm start)
S_N = 9  # n (in)
S_NBLOCKS = 10  # number of diagonal blocks of M̂ (in): the root subtrees of the kinematic tree
S_COND = 11  # κ₂(D1E0) (out, general error functions)
S_COND_LIMIT = 12  # largest κ₂(D1E0) accepted (in)
S_WARM_DTD = 13  # λ_max(D1E0ᵀD1E0) of the last step (warm start)
S_WARM_NDTD = 14  # λ_max(−D1E0ᵀD1E0) of the last step (warm start)
NSCALARS = 15

LAW_CT = 0.0
LAW_IDENTITY = 1.0
LAW_CHOLESKY = 2.0
LAW_ACTUATOR = 3.0  # Φ = M̂⁻¹ Q (Remark 3.4)

ERR_JOINT = 0.0  # e = yd − q computed here (Euclidean joint space)
ERR_GIVEN_MINUS_I = 1.0  # e, ė, g given in the workspace, D1E0 = −I
ERR_GIVEN = 2.0  # e, ė, g and D1E0 given in the workspace

# -- return codes -----------------------------------------------------------------
OK = 0
BAD_SIZE = 1  # + index of the argument (0..4) * 1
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

_EPS = 2.220446049250313e-16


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
def lambda_max(A, T, d, off, v, p, n, warm):
    """Largest eigenvalue of the symmetric n×n ``A`` (read only), to rounding.

    Householder tridiagonalisation (into scratch ``T``), then Newton's method on
    the characteristic polynomial started above the largest root (Gershgorin, or
    the warm start ``warm`` when a Sturm count proves it lies above): for a
    polynomial with real roots the iterates decrease monotonically to the
    largest root, quadratically near it.
    """
    for i in range(n):
        for j in range(n):
            T[i, j] = A[i, j]
    for k in range(n - 2):
        alpha = 0.0
        for i in range(k + 1, n):
            alpha += T[i, k] * T[i, k]
        alpha = math.sqrt(alpha)
        if alpha == 0.0:
            continue
        if T[k + 1, k] > 0:
            alpha = -alpha
        vnorm2 = 0.0
        for i in range(k + 1, n):
            v[i] = T[i, k]
        v[k + 1] -= alpha
        for i in range(k + 1, n):
            vnorm2 += v[i] * v[i]
        if vnorm2 == 0.0:
            continue
        beta = 2.0 / vnorm2
        # p = β T22 v, w = p − (β/2)(pᵀv) v, T22 −= v wᵀ + w vᵀ
        pv = 0.0
        for i in range(k + 1, n):
            s = 0.0
            for j in range(k + 1, n):
                s += T[i, j] * v[j]
            p[i] = beta * s
            pv += p[i] * v[i]
        c = 0.5 * beta * pv
        for i in range(k + 1, n):
            p[i] -= c * v[i]
        for i in range(k + 1, n):
            for j in range(k + 1, n):
                T[i, j] -= v[i] * p[j] + p[i] * v[j]
        T[k + 1, k] = alpha
        T[k, k + 1] = alpha
    for i in range(n):
        d[i] = T[i, i]
        off[i] = T[i + 1, i] if i + 1 < n else 0.0
    # upper start: Gershgorin of the tridiagonal
    upper = -1e300
    for i in range(n):
        r = abs(off[i]) + (abs(off[i - 1]) if i > 0 else 0.0)
        if d[i] + r > upper:
            upper = d[i] + r
    x = upper
    if warm != 0.0:
        # Sturm count: number of eigenvalues below xw; all n below → xw is an upper bound
        xw = warm + 1e-6 * abs(warm)
        count = 0
        qv = d[0] - xw
        if qv < 0:
            count += 1
        for i in range(1, n):
            if qv == 0.0:
                qv = _EPS * (abs(xw) + 1.0)
            qv = d[i] - xw - off[i - 1] * off[i - 1] / qv
            if qv < 0:
                count += 1
        if count == n and xw < x:
            x = xw
    for _ in range(200):
        # p_k(x) and p_k'(x) by the three-term recurrence, scaled to avoid overflow
        p0, p1 = 1.0, d[0] - x
        dp0, dp1 = 0.0, -1.0
        for i in range(1, n):
            e2 = off[i - 1] * off[i - 1]
            p2 = (d[i] - x) * p1 - e2 * p0
            dp2 = (d[i] - x) * dp1 - p1 - e2 * dp0
            p0, p1, dp0, dp1 = p1, p2, dp1, dp2
            s = abs(p1) + abs(dp1)
            if s > 1e100:
                p0 /= s
                p1 /= s
                dp0 /= s
                dp1 /= s
        if dp1 == 0.0:
            break
        step = p1 / dp1
        if not (step > 0.0):  # at (or below, by rounding) the root
            break
        x -= step
        if step <= 4.0 * _EPS * abs(x):
            break
    return x


@nb.njit(cache=True)
def sym_extremes_small(A, n):
    """``(λ_min, λ_max)`` of a symmetric 1×1, 2×2 or 3×3 ``A`` in closed form (Smith, 1961)."""
    if n == 1:
        return A[0, 0], A[0, 0]
    if n == 2:
        m = 0.5 * (A[0, 0] + A[1, 1])
        d = math.sqrt(0.25 * (A[0, 0] - A[1, 1]) ** 2 + A[0, 1] * A[1, 0])
        return m - d, m + d
    p1 = A[0, 1] ** 2 + A[0, 2] ** 2 + A[1, 2] ** 2
    qv = (A[0, 0] + A[1, 1] + A[2, 2]) / 3.0
    p2 = (A[0, 0] - qv) ** 2 + (A[1, 1] - qv) ** 2 + (A[2, 2] - qv) ** 2 + 2.0 * p1
    if p2 <= 0.0:
        return qv, qv
    p = math.sqrt(p2 / 6.0)
    b00, b11, b22 = (A[0, 0] - qv) / p, (A[1, 1] - qv) / p, (A[2, 2] - qv) / p
    b01, b02, b12 = A[0, 1] / p, A[0, 2] / p, A[1, 2] / p
    r = 0.5 * (b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02) + b02 * (b01 * b12 - b11 * b02))
    r = min(1.0, max(-1.0, r))
    phi = math.acos(r) / 3.0
    lmax = qv + 2.0 * p * math.cos(phi)
    lmin = qv + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0)
    return lmin, lmax


@nb.njit(cache=True)
def _general_jacobian(work, sc, n):
    """General D1E0 (in rows R_D): check κ₂, then U = D1E0⁻¹(HT − g) and x = D1E0ᵀ L."""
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
    # LU with partial pivoting of D; permutation kept in R_TMP (as floats)
    perm = work[R_TMP]
    for i in range(n):
        perm[i] = i
        for j in range(n):
            LU[i, j] = D[i, j]
    for k in range(n):
        p = k
        big = abs(LU[k, k])
        for i in range(k + 1, n):
            if abs(LU[i, k]) > big:
                big = abs(LU[i, k])
                p = i
        if p != k:
            for j in range(n):
                LU[k, j], LU[p, j] = LU[p, j], LU[k, j]
            perm[k], perm[p] = perm[p], perm[k]
        for i in range(k + 1, n):
            LU[i, k] /= LU[k, k]
            for j in range(k + 1, n):
                LU[i, j] -= LU[i, k] * LU[k, j]
    # U = D⁻¹ (HT − g)
    y = work[R_TMP2]
    for i in range(n):
        r = int(perm[i])
        s = h_e[r] * e[r] + h_ed[r] * ed[r] - g[r]  # (HT − g)_r   (3.19)
        for k in range(i):
            s -= LU[i, k] * y[k]
        y[i] = s
    for i in range(n - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, n):
            s -= LU[i, k] * U[k]
        U[i] = s / LU[i, i]
    # x = D1E0ᵀ L
    for j in range(n):
        s = 0.0
        for i in range(n):
            s += D[i, j] * (ed[i] - sigma[i] * e[i]) * lscale[i]
        x[j] = s
    return OK


@nb.njit(cache=True)
def _actuator(work, sc, M, n, normU, inv_gamma):
    """Φ = M̂⁻¹Q (Remark 3.4), with M̂ = L Lᵀ already factored and M̂⁻¹x in R_MINVX.

    ``‖Φ⁻¹‖ = ‖Q⁻¹M̂‖ = √λ_max(M̂ Q⁻² M̂)``; ``W = γ⁻¹ψ Φᵀ x = γ⁻¹ψ Q M̂⁻¹x``;
    ``K2 = −γ⁻¹ψ M̂ Φ η(W) = −γ⁻¹ψ Q η(W)``, so ``|K2_i| ≤ γ⁻¹ψ |Q_i|``; the
    acceleration passed to RNEA is ``U + M̂⁻¹K2``.
    """
    Q = work[R_QACT]
    minvx = work[R_MINVX]
    U = work[R_U]
    acc = work[R_ACC]
    L = work[ROWS : ROWS + n]
    A = work[ROWS + 3 * n : ROWS + 4 * n]  # LU rows as scratch
    nblocks = int(sc[S_NBLOCKS])
    lam = 0.0
    b0 = 0
    for b in range(nblocks):
        b1 = int(work[R_BLOCK, b])
        for i in range(b0, b1):
            for j in range(b0, b1):
                s = 0.0
                for k in range(b0, b1):
                    s += M[i, k] * M[k, j] / (Q[k] * Q[k])
                A[i - b0, j - b0] = s
        nb_ = b1 - b0
        lb = lambda_max(A[:nb_, :nb_], work[ROWS + n : ROWS + n + nb_, :nb_], work[R_DIAG, :nb_],
                        work[R_OFF, :nb_], work[R_TMP2, :nb_], work[R_TMP3, :nb_], nb_, 0.0)
        lam = max(lam, lb)
        b0 = b1
    psi = sc[S_PSI_M] * math.sqrt(lam) * normU + sc[S_PSI_N]  # (3.24), ‖Φ⁻¹‖ = ‖Q⁻¹M̂‖
    c = inv_gamma * psi
    w2 = 0.0
    for i in range(n):
        wi = c * Q[i] * minvx[i]  # W = γ⁻¹ψ Q M̂⁻¹ x   (3.28)
        w2 += wi * wi
    w_norm = math.sqrt(w2)
    scale = 1.0 / max(1.0, w_norm)
    k2 = work[R_TMP2]
    for i in range(n):
        k2[i] = -c * Q[i] * (c * Q[i] * minvx[i]) * scale  # K2 = −γ⁻¹ψ Q η(W)   (3.27)
    # acc = U + M̂⁻¹ K2 (block solves with the Cholesky factor)
    y = work[R_TMP]
    z = work[R_TMP3]
    b0 = 0
    for b in range(nblocks):
        b1 = int(work[R_BLOCK, b])
        for i in range(b0, b1):
            s = k2[i]
            for k in range(b0, i):
                s -= L[i, k] * y[k]
            y[i] = s / L[i, i]
        for i in range(b1 - 1, b0 - 1, -1):
            s = y[i]
            for k in range(i + 1, b1):
                s -= L[k, i] * z[k]
            z[i] = s / L[i, i]
        b0 = b1
    for i in range(n):
        acc[i] = U[i] + z[i]
    return psi, w_norm


@nb.njit(cache=True, inline="always")
def _law(q, v, yd, yd_dot, yd_ddot, M, work, sc):
    """One control step up to the RNEA call. Returns a code (:data:`OK` = 0)."""
    n = work.shape[1]
    # -- sizes and finiteness of the inputs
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
    # unrolled on purpose (hot path): a loop over the argument tuple measured ~0.2 µs slower
    b0, b1, b2, b3, b4 = _bad_entry(q), _bad_entry(v), _bad_entry(yd), _bad_entry(yd_dot), _bad_entry(yd_ddot)
    if b0 or b1 or b2 or b3 or b4:
        idx = 0 if b0 else 1 if b1 else 2 if b2 else 3 if b3 else 4
        bad = (b0, b1, b2, b3, b4)[idx]
        return (NON_FINITE if bad == 1 else TOO_LARGE) + idx
    sigma = work[R_SIGMA]
    h_e = work[R_HE]
    h_ed = work[R_HED]
    lscale = work[R_LSCALE]
    e = work[R_E]
    ed = work[R_ED]
    U = work[R_U]
    acc = work[R_ACC]
    x = work[R_X]
    minvx = work[R_MINVX]
    g = work[R_G]
    joint = sc[S_ERR] == ERR_JOINT
    law = sc[S_LAW]
    normU2 = 0.0
    for i in range(n):
        work[R_Q, i] = q[i]
        work[R_V, i] = v[i]
        if joint:
            e[i] = yd[i] - q[i]  # e = yd − q
            ed[i] = yd_dot[i] - v[i]  # ė = ẏd − q̇
            g[i] = yd_ddot[i]  # g = ÿd
        HT = h_e[i] * e[i] + h_ed[i] * ed[i]  # (3.19)
        U[i] = g[i] - HT  # U = D1E0⁻¹(HT − g), D1E0 = −I
        normU2 += U[i] * U[i]
        x[i] = -(ed[i] - sigma[i] * e[i]) * lscale[i]  # x = D1E0ᵀ L, L_i = (ė_i − σ_i e_i)/(θ_i² ω_i²)
    if sc[S_ERR] == ERR_GIVEN:
        code = _general_jacobian(work, sc, n)
        if code != OK:
            return code
        normU2 = 0.0
        for i in range(n):
            normU2 += U[i] * U[i]
    if law == LAW_CT:  # K1 alone (3.26)
        for i in range(n):
            acc[i] = U[i]
        sc[S_PSI] = 0.0
        sc[S_WNORM] = 0.0
        if not _all_finite(acc):
            return BAD_RESULT
        return OK
    normU = math.sqrt(normU2)
    inv_gamma = sc[S_INV_GAMMA]
    if law == LAW_IDENTITY:
        psi = sc[S_PSI_M] * normU + sc[S_PSI_N]  # (3.24), ‖Φ⁻¹‖ = 1
        c = inv_gamma * psi
        xx = 0.0
        for i in range(n):
            xx += x[i] * x[i]
        w_norm = c * math.sqrt(xx)  # |W| = γ⁻¹ψ|x|   (3.28)
        k = c * c / max(1.0, w_norm)  # γ⁻¹ψ η(W) = k x
        for i in range(n):
            acc[i] = U[i] - k * x[i]  # K1 + K2 = N̂ + M̂(U − γ⁻¹ψ η(W))   (3.25)–(3.27)
    else:
        # M̂ is block diagonal, one block per subtree of the fixed base (joints in
        # different subtrees do not couple); each block is factored on its own.
        # Cholesky M̂ = L Lᵀ (dense within blocks, lower), then M̂⁻¹ x
        L = work[ROWS : ROWS + n]
        y = work[R_TMP]
        nblocks = int(sc[S_NBLOCKS])
        lam = 0.0
        xMx = 0.0
        b0 = 0
        for b in range(nblocks):
            b1 = int(work[R_BLOCK, b])
            for j in range(b0, b1):
                s = M[j, j]
                for k2 in range(b0, j):
                    s -= L[j, k2] * L[j, k2]
                if not (s > 0.0):
                    return NOT_PD
                L[j, j] = math.sqrt(s)
                for i in range(j + 1, b1):
                    s = M[i, j]
                    for k2 in range(b0, j):
                        s -= L[i, k2] * L[j, k2]
                    L[i, j] = s / L[j, j]
            for i in range(b0, b1):  # L y = x
                s = x[i]
                for k2 in range(b0, i):
                    s -= L[i, k2] * y[k2]
                y[i] = s / L[i, i]
            for i in range(b1 - 1, b0 - 1, -1):  # Lᵀ z = y
                s = y[i]
                for k2 in range(i + 1, b1):
                    s -= L[k2, i] * minvx[k2]
                minvx[i] = s / L[i, i]
            for i in range(b0, b1):
                xMx += x[i] * minvx[i]
            # ‖Φ⁻¹‖ = ‖Lᵀ‖ = √λ_max(M̂) = √max_b λ_max(M̂_b)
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
        if law == LAW_ACTUATOR:
            psi, w_norm = _actuator(work, sc, M, n, normU, inv_gamma)
            sc[S_PSI] = psi
            sc[S_WNORM] = w_norm
            if not _all_finite(acc):
                return BAD_RESULT
            return OK
        psi = sc[S_PSI_M] * math.sqrt(lam) * normU + sc[S_PSI_N]  # (3.24)
        c = inv_gamma * psi
        w_norm = c * math.sqrt(max(xMx, 0.0))  # |W| = γ⁻¹ψ √(xᵀM̂⁻¹x)   (3.28)
        k = c * c / max(1.0, w_norm)  # K2 = −k x = M̂ (−k M̂⁻¹x)   (3.27)
        for i in range(n):
            acc[i] = U[i] - k * minvx[i]  # u = rnea(q, q̇, U − k M̂⁻¹x) = K1 + K2   (3.25)
    sc[S_PSI] = psi
    sc[S_WNORM] = w_norm
    if not _all_finite(acc):
        return BAD_RESULT
    return OK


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
    rows = ROWS + NBLOCK_ROWS * n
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
    work = buf[NSCALARS:].reshape((ROWS + NBLOCK_ROWS * n, n))
    return _law(q, v, yd, yd_dot, yd_ddot, work[:1], work, sc)


@nb.njit(SIG_WITH_M, cache=True)
def step_with_m(q, v, yd, yd_dot, yd_ddot, M, buf):
    """Φ = Cholesky (needs M̂ from CRBA): everything up to the RNEA call."""
    n = int(buf[S_N])
    if M.shape[0] != n or M.shape[1] != n:
        return BAD_SIZE + 0
    sc = buf[:NSCALARS]
    work = buf[NSCALARS:].reshape((ROWS + NBLOCK_ROWS * n, n))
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
    work = buf[NSCALARS:].reshape((ROWS + NBLOCK_ROWS * n, n))
    frame_error_flat(q, v, yd, yd_dot, yd_ddot, fbuf, work[R_E], work[R_ED], work[ROWS + 2 * n : ROWS + 3 * n],
                     work[R_G])
    if sc[S_LAW] == LAW_CT or sc[S_LAW] == LAW_IDENTITY:
        return _law(q, v, yd, yd_dot, yd_ddot, work[:1], work, sc)
    return _law(q, v, yd, yd_dot, yd_ddot, M, work, sc)
