"""Small dense linear algebra for the compiled step and the ψ̄_N bounds (numba, no allocation).

Everything works in caller-provided scratch arrays, so a control step allocates
nothing. ``M̂`` is block diagonal with one block per subtree of the fixed base
(joints in different subtrees do not couple); ``ends`` holds each block's end index.

* :func:`cholesky_block`, :func:`solve_block` — ``M̂_b = L_b L_bᵀ`` and ``M̂_b⁻¹x`` for one block
  (inlined; :func:`cholesky_block_vec`, :func:`solve_block_vec`: vectorised calls for blocks of
  :data:`VEC_BLOCK` joints or more); :func:`cholesky_blocks`, :func:`cholesky_solve_blocks` — the
  same over every block.
* :func:`lambda_max` — largest eigenvalue of a symmetric matrix to rounding
  (Householder tridiagonalisation + Newton on the characteristic polynomial).
* :func:`sym_extremes_small` — ``(λ_min, λ_max)`` of a 1×1–3×3 symmetric matrix in closed form.
* :func:`lambda_max_bound` — a certified upper bound on ``λ_max`` of a block in O(n²)
  (Collatz–Wielandt: power iterations on ``|A|``).
* :func:`lambda_max_block`, :func:`lambda_max_blocks` — ``λ_max`` of a block, and over the blocks,
  exact or by Gershgorin.
* :func:`lu_factor`, :func:`lu_solve` — LU with partial pivoting (general ``D1E0``).
"""

from __future__ import annotations

import math

import numba as nb

__all__ = ["cholesky_block", "cholesky_block_vec", "solve_block", "solve_block_vec", "VEC_BLOCK", "cholesky_blocks",
           "cholesky_solve_blocks", "lambda_max", "sym_extremes_small", "gershgorin_block", "lambda_max_bound",
           "lambda_max_bound_small", "CW_ITERS", "lambda_max_block", "lambda_max_blocks", "lu_factor", "lu_solve"]

_EPS = 2.220446049250313e-16


def _cholesky_block(M, L, b0, b1) -> bool:  # compiled as cholesky_block_vec
    """Lower Cholesky factor of the diagonal block ``M[b0:b1, b0:b1]`` (read only) into ``L``.

    Returns False (leaving ``L`` partly written) unless the block is positive definite.
    Column by column (left-looking); four rows of a column share one pass over ``L[j, b0:j]``.
    The inner loops run over row slices from 0: indices numba can prove non-negative compile
    without its wraparound test. Compiled as :func:`cholesky_block_vec`, a call whose loops may be
    reassociated (``fastmath`` reassoc/contract: no NaN or infinity assumptions, so a NaN entry
    still fails the test ``s > 0``) and so vectorise: ~1.5× faster at 64 joints. Small blocks take :func:`cholesky_block` (inlined, indexed); the kernel switches at
    :data:`VEC_BLOCK` joints.
    """
    for j in range(b0, b1):
        Lj = L[j, b0:j]
        nk = j - b0
        s = M[j, j]
        for k in range(nk):
            s -= Lj[k] * Lj[k]
        if not (s > 0.0):
            return False
        d = math.sqrt(s)
        L[j, j] = d
        i = j + 1
        while i + 4 <= b1:
            L0, L1, L2, L3 = L[i, b0:j], L[i + 1, b0:j], L[i + 2, b0:j], L[i + 3, b0:j]
            s0, s1, s2, s3 = M[i, j], M[i + 1, j], M[i + 2, j], M[i + 3, j]
            for k in range(nk):
                c = Lj[k]
                s0 -= L0[k] * c
                s1 -= L1[k] * c
                s2 -= L2[k] * c
                s3 -= L3[k] * c
            L[i, j] = s0 / d
            L[i + 1, j] = s1 / d
            L[i + 2, j] = s2 / d
            L[i + 3, j] = s3 / d
            i += 4
        while i < b1:
            Li = L[i, b0:j]
            s = M[i, j]
            for k in range(nk):
                s -= Li[k] * Lj[k]
            L[i, j] = s / d
            i += 1
    return True


def _solve_block(L, x, out, tmp, b0, b1) -> float:  # compiled as solve_block_vec
    """``out[b0:b1] = M_b⁻¹ x[b0:b1]`` with the block's factor: ``L y = x`` (into ``tmp``), then ``Lᵀ out = y``.

    Returns ``x_bᵀ M_b⁻¹ x_b = |y|²``. Both triangles are read by rows of ``L`` (contiguous slices).
    Compiled as :func:`solve_block_vec` (small blocks: :func:`solve_block`).
    """
    yy = 0.0
    t = tmp[b0:b1]
    for i in range(b1 - b0):
        Li = L[b0 + i, b0 : b0 + i]
        s = x[b0 + i]
        for k in range(i):
            s -= Li[k] * t[k]
        s /= L[b0 + i, b0 + i]
        t[i] = s
        yy += s * s
    for i in range(b1 - b0 - 1, -1, -1):  # Lᵀ out = y, by columns of Lᵀ (rows of L): t becomes the residual
        Li = L[b0 + i, b0 : b0 + i]
        o = t[i] / L[b0 + i, b0 + i]
        out[b0 + i] = o
        for k in range(i):
            t[k] -= Li[k] * o
    return yy


#: Blocks of at least this many joints take the vectorised compilations (``*_vec``): below it
#: the calls' fixed cost outweighs them (factor + solve + bound measured 541 vs 601 ns at 10
#: joints, 760 vs 679 ns at 12, 1246 vs 950 ns at 16).
VEC_BLOCK = 12
_VEC_FLAGS = {"reassoc", "contract"}
# (no cache of their own: compiled into the kernels that call them, and cached there)
cholesky_block_vec = nb.njit(fastmath=_VEC_FLAGS)(_cholesky_block)
solve_block_vec = nb.njit(fastmath=_VEC_FLAGS)(_solve_block)


@nb.njit(cache=True, inline="always")
def cholesky_block(M, L, b0, b1) -> bool:
    """:func:`cholesky_block_vec`'s factor for small blocks: inlined, indexed loops in program order.

    (Under :data:`VEC_BLOCK` joints the row slices of the vectorised form cost more than they
    save: measured ~100 ns a step on a 3-joint arm.) Returns False unless positive definite.
    """
    for j in range(b0, b1):
        s = M[j, j]
        for k in range(b0, j):
            s -= L[j, k] * L[j, k]
        if not (s > 0.0):
            return False
        L[j, j] = math.sqrt(s)
        for i in range(j + 1, b1):
            s = M[i, j]
            for k in range(b0, j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    return True


@nb.njit(cache=True, inline="always")
def solve_block(L, x, out, tmp, b0, b1) -> float:
    """:func:`solve_block_vec` for small blocks (inlined, indexed): ``out = M_b⁻¹x_b``, returns ``x_bᵀM_b⁻¹x_b``."""
    yy = 0.0
    for i in range(b0, b1):
        s = x[i]
        for k in range(b0, i):
            s -= L[i, k] * tmp[k]
        s /= L[i, i]
        tmp[i] = s
        yy += s * s
    for i in range(b1 - 1, b0 - 1, -1):
        s = tmp[i]
        for k in range(i + 1, b1):
            s -= L[k, i] * out[k]
        out[i] = s / L[i, i]
    return yy


@nb.njit(cache=True)
def cholesky_blocks(M, L, ends, nblocks) -> bool:
    """:func:`cholesky_block` for every diagonal block (ends in ``ends``); False unless positive definite."""
    b0 = 0
    for b in range(nblocks):
        b1 = int(ends[b])
        if not cholesky_block(M, L, b0, b1):
            return False
        b0 = b1
    return True


@nb.njit(cache=True)
def cholesky_solve_blocks(L, x, out, tmp, ends, nblocks) -> None:
    """``out = M⁻¹ x`` with the factors of :func:`cholesky_blocks` (:func:`solve_block` per block)."""
    b0 = 0
    for b in range(nblocks):
        b1 = int(ends[b])
        solve_block(L, x, out, tmp, b0, b1)
        b0 = b1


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


@nb.njit(cache=True, inline="always")
def gershgorin_block(A, b0, b1) -> float:
    """``max_i Σ_j |A_ij|`` over the diagonal block ``A[b0:b1, b0:b1]``: an upper bound on its ``λ_max``."""
    lb = 0.0
    for i in range(b0, b1):
        s = 0.0
        for j in range(b0, b1):
            s += abs(A[i, j])
        lb = max(lb, s)
    return lb


#: Power iterations of :func:`lambda_max_bound` on ``|A|`` (fixed: the bound depends on ``A`` only). Chosen by
#: measurement (docs/speed.md): on the catalogue's arms and 3–64-joint chains a fourth iteration
#: lowers the median bound by ≤ 0.5 % (≤ 0.25 % on ‖Φ⁻¹‖), the first three by 20–40 %.
CW_ITERS = 3


def _lambda_max_bound(A, b0, b1, w, y) -> float:
    """A certified upper bound on ``λ_max`` of the symmetric block ``A[b0:b1, b0:b1]`` (Collatz–Wielandt).

    For any positive ``w``, ``λ_max(A) ≤ ρ(|A|) ≤ max_i (|A|w)_i / w_i``. ``w`` starts at ``1``
    (the bound is then Gershgorin's) and takes :data:`CW_ITERS` power iterations on ``|A|``,
    each a valid bound; the smallest is returned, scaled by ``1 + 2(n + 2)ε`` so that rounding
    cannot bring it below the exact value. O(n²) per iteration, the same work for every ``A``
    (no warm start: it depends on ``A`` alone). ``w``, ``y`` (≥ ``b1`` entries) are scratch.
    Loops over slices from 0 (see :func:`cholesky_block`); :func:`lambda_max_bound` is the
    vectorised call (reassociated sums: the margin covers any order); :func:`lambda_max_bound_small`
    is the same bound, inlined and indexed, for blocks under :data:`VEC_BLOCK` joints.
    """
    nb_ = b1 - b0
    wb, yb = w[b0:b1], y[b0:b1]
    for i in range(nb_):
        wb[i] = 1.0
    best = math.inf
    for it in range(CW_ITERS + 1):
        r, top = 0.0, 0.0
        for i in range(nb_):
            Ai = A[b0 + i, b0:b1]
            s = 0.0
            for j in range(nb_):
                s += abs(Ai[j]) * wb[j]
            yb[i] = s
            r = max(r, s / wb[i])
            top = max(top, s)
        best = min(best, r)
        if it == CW_ITERS or not (top > 0.0):
            break
        for i in range(nb_):
            wb[i] = yb[i] / top  # |A|w, rescaled (w stays positive: A's diagonal is)
    return best * (1.0 + 2.0 * (nb_ + 2) * _EPS)


lambda_max_bound = nb.njit(cache=True, fastmath=_VEC_FLAGS)(_lambda_max_bound)


@nb.njit(cache=True, inline="always")
def lambda_max_bound_small(A, b0, b1, w, y) -> float:
    """:func:`lambda_max_bound` for blocks under :data:`VEC_BLOCK` joints: inlined, indexed, program order."""
    for i in range(b0, b1):
        w[i] = 1.0
    best = math.inf
    for it in range(CW_ITERS + 1):
        r, top = 0.0, 0.0
        for i in range(b0, b1):
            s = 0.0
            for j in range(b0, b1):
                s += abs(A[i, j]) * w[j]
            y[i] = s
            r = max(r, s / w[i])
            top = max(top, s)
        best = min(best, r)
        if it == CW_ITERS or not (top > 0.0):
            break
        for i in range(b0, b1):
            w[i] = y[i] / top
    return best * (1.0 + 2.0 * (b1 - b0 + 2) * _EPS)


@nb.njit(cache=True, inline="always")
def lambda_max_block(A, b0, b1, gershgorin, warm, T, d, off, v, p) -> float:
    """``λ_max`` of the symmetric diagonal block ``A[b0:b1, b0:b1]`` (read only).

    Exact (closed form up to 3×3, else :func:`lambda_max` warm-started at ``warm``), or
    with ``gershgorin`` the upper bound ``max_i Σ_j |A_ij|``. ``T`` (n × n), ``d``,
    ``off``, ``v``, ``p`` (n) are scratch.
    """
    nb_ = b1 - b0
    if gershgorin:
        lb = gershgorin_block(A, b0, b1)
    elif nb_ <= 3:
        lb = sym_extremes_small(A[b0:b1, b0:b1], nb_)[1]
    else:
        lb = lambda_max(A[b0:b1, b0:b1], T[:nb_, :nb_], d[:nb_], off[:nb_], v[:nb_], p[:nb_], nb_, warm)
    return lb  # one return: inlined, early returns measured ~50 ns slower


@nb.njit(cache=True)
def lambda_max_blocks(A, ends, nblocks, gershgorin, warm, T, d, off, v, p) -> float:
    """``max_b λ_max(A_b)`` over the diagonal blocks (:func:`lambda_max_block`); ``warm[b]`` is updated."""
    lam = 0.0
    b0 = 0
    for b in range(nblocks):
        b1 = int(ends[b])
        warm[b] = lambda_max_block(A, b0, b1, gershgorin, warm[b], T, d, off, v, p)
        lam = max(lam, warm[b])
        b0 = b1
    return lam


@nb.njit(cache=True, inline="always")
def lu_factor(A, LU, perm, n) -> None:
    """``P A = L U`` with partial pivoting, in place in ``LU`` (``A`` read only); ``perm`` as floats."""
    for i in range(n):
        perm[i] = i
        for j in range(n):
            LU[i, j] = A[i, j]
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


@nb.njit(cache=True, inline="always")
def lu_solve(LU, perm, b, out, tmp, n) -> None:
    """``out = A⁻¹ b`` from :func:`lu_factor`'s factors (``tmp`` scratch)."""
    for i in range(n):
        s = b[int(perm[i])]
        for k in range(i):
            s -= LU[i, k] * tmp[k]
        tmp[i] = s
    for i in range(n - 1, -1, -1):
        s = tmp[i]
        for k in range(i + 1, n):
            s -= LU[i, k] * out[k]
        out[i] = s / LU[i, i]
