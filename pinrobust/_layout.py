"""Layout of the compiled step's workspace: row and scalar indices, law and error codes, return codes.

``work`` has ``ROWS + MATRIX_BLOCKS·n`` rows of n = nv = m entries: the ``R_*`` vector
rows, then four n×n matrices (the Cholesky factor; scratch for the tridiagonalisation;
``D1E0`` given by general error functions; scratch for its LU or for ``M̂Q⁻²M̂``). ``sc``
holds the ``S_*`` scalars. Both are views of one flat buffer (:func:`workspace`).
"""

from __future__ import annotations

import numpy as np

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
R_DIAG = 16  # tridiagonal diagonal, or the bound's w (scratch)
R_OFF = 17  # tridiagonal off-diagonal, or the bound's |M̂|w (scratch)
R_BLOCK = 18  # end index of each diagonal block of M̂ (in; see S_NBLOCKS)
R_LAMS = 19  # λ_max of each block, or its bound (out; the exact norm's warm start of the next step)
R_QACT = 20  # diagonal Q of Φ = M̂⁻¹Q (in, LAW_ACTUATOR)
ROWS = 21
MATRIX_BLOCKS = 4  # n×n matrices after the rows: L, tridiagonalisation scratch, D1E0 (in), LU / M̂Q⁻²M̂ scratch

# -- scalars --------------------------------------------------------------------
S_PSI_M = 0  # r0/(1 − r0) (in)
S_PSI_N = 1  # ψ_N = ψ̄_N/(1 − r0) (in, per call)
S_INV_GAMMA = 2  # 1/γ (in)
S_LAW = 3  # LAW_* (in)
S_PHI_NORM = 4  # ‖Φ⁻¹‖ for Φ = Cholesky: a NORM_* code (in)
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
S_LAYER = 16  # its boundary layer θ [s] (in; 0: the thin layer): the robust term divides by h + θ
NSCALARS = 17

# -- the law's paths (one per Φ, named by the pinrobust.phi classes) ----------------
LAW_CT = 0.0  # computed torque: K1 alone
LAW_IDENTITY = 1.0  # Φ = I
LAW_CHOLESKY = 2.0  # Φ = L⁻ᵀ, M̂ = L Lᵀ
LAW_ACTUATOR = 3.0  # Φ = M̂⁻¹ Q (Remark 3.4)

NORM_EXACT = 0.0  # √λ_max(M̂) to rounding (O(n³) above 3×3 blocks)
NORM_GERSHGORIN = 1.0  # √(max_i Σ_j |M̂_ij|), an upper bound
NORM_BOUND = 2.0  # √ of the Collatz–Wielandt bound on λ_max(M̂) (_linalg.lambda_max_bound), O(n²)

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
