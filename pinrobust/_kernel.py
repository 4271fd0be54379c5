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

The workspace layout (``R_*`` rows, ``S_*`` scalars, codes) is :mod:`pinrobust._layout`
(re-exported here); a general ``D1E0``, the actuator Φ and the sampled-data law's robust
term are in :mod:`pinrobust._kernel_terms`.
"""

from __future__ import annotations

import math

import numba as nb

from ._kernel_terms import _actuator_terms, _all_finite, _bad_entry, _general_jacobian, _sampled_tail
from ._layout import *  # noqa: F403,F401 (the layout, used here and re-exported: callers write K.R_E, K.S_PSI...)
from ._linalg import (
    VEC_BLOCK,
    cholesky_block,
    cholesky_block_vec,
    gershgorin_block,
    lambda_max,
    lambda_max_bound,
    lambda_max_bound_small,
    solve_block,
    solve_block_vec,
    sym_extremes_small,
)
from .error_functions._kinematics import frame_error_flat

__all__ = ["workspace", "step_plain", "step_with_m", "step_frame"]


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
    # -- p = ΦΦᵀx, xᵀp and ‖Φ⁻¹‖ for the law's Φ (spec §6, Remark 3.4)
    if law == LAW_IDENTITY:  # Φ = I: p = x, ‖Φ⁻¹‖ = 1
        p, phi_inv_norm, xp = x, 1.0, 0.0
        for i in range(n):
            xp += x[i] * x[i]
    elif law == LAW_CHOLESKY:  # Φ = L⁻ᵀ, M̂ = L Lᵀ: p = M̂⁻¹x, ‖Φ⁻¹‖ = ‖Lᵀ‖ = √max_b λ_max(M̂_b)
        # (the block loop is written out here: behind helpers it measured 40–100 ns slower;
        # _linalg.lambda_max_block is the same exact/Gershgorin choice of λ, for the actuator Φ)
        p, L, y = work[R_P], work[ROWS : ROWS + n], work[R_TMP]
        sampled = sc[S_PERIOD] > 0.0  # the sampled-data law needs ‖Φ⁻¹‖ and a positive-definite M̂, not p
        norm = sc[S_PHI_NORM]
        lam, xp, b0 = 0.0, 0.0, 0
        for b in range(int(sc[S_NBLOCKS])):  # M̂ is block diagonal: one block per subtree of the base
            b1 = int(work[R_BLOCK, b])
            nb_ = b1 - b0
            vec = nb_ >= VEC_BLOCK  # large blocks: the vectorised calls; small ones: inlined loops
            # M̂_b = L_b L_bᵀ, also the check that M̂ is positive definite (that Φ exists)
            if not (cholesky_block_vec(M, L, b0, b1) if vec else cholesky_block(M, L, b0, b1)):
                return NOT_PD
            if not sampled:  # p_b = M̂_b⁻¹x_b, xᵀp += |L_b⁻¹x_b|²
                xp += solve_block_vec(L, x, p, y, b0, b1) if vec else solve_block(L, x, p, y, b0, b1)
            if norm == NORM_BOUND:  # certified upper bound, O(n²) (the default)
                w_, y_ = work[R_DIAG], work[R_OFF]
                lb = lambda_max_bound(M, b0, b1, w_, y_) if vec else lambda_max_bound_small(M, b0, b1, w_, y_)
            elif norm == NORM_GERSHGORIN:
                lb = gershgorin_block(M, b0, b1)
            elif nb_ <= 3:  # exact, closed form
                lb = sym_extremes_small(M[b0:b1, b0:b1], nb_)[1]
            else:  # exact, O(n³) tridiagonalisation
                lb = lambda_max(M[b0:b1, b0:b1], work[ROWS + n : ROWS + n + nb_, :nb_], work[R_DIAG, :nb_],
                                work[R_OFF, :nb_], work[R_TMP2, :nb_], work[R_TMP3, :nb_], nb_, work[R_LAMS, b])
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
    if sc[S_PERIOD] > 0.0:  # the sampled-data law (spec §9.1): the same ‖Φ⁻¹‖ and ψ, its own robust term
        return _sampled_tail(law, M, work, sc, n, math.sqrt(normU2), phi_inv_norm)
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
#: The same for a C-ordered M̂ (what Pinocchio 3–4 return), compiled apart: with the unit stride known
#: the loops over M̂ vectorise (the O(n²) bound on λ_max measured ~4× faster at 64 joints).
SIG_WITH_M_C = f"i8({_VEC}, {_VEC}, {_VEC}, {_VEC}, {_VEC}, f8[:, ::1], {_VEC})"


@nb.njit(SIG_PLAIN, cache=True)
def step_plain(q, v, yd, yd_dot, yd_ddot, buf):
    """Computed torque or Φ = I: everything up to the RNEA call. Returns a code (0 = OK)."""
    n = int(buf[S_N])
    sc = buf[:NSCALARS]
    work = buf[NSCALARS:].reshape((ROWS + MATRIX_BLOCKS * n, n))
    return _law(q, v, yd, yd_dot, yd_ddot, work[:1], work, sc)


@nb.njit([SIG_WITH_M_C, SIG_WITH_M], cache=True)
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
