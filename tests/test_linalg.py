"""The compiled linear algebra (pinrobust._linalg) against LAPACK: λ_max, block Cholesky, LU."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from pinrobust import _linalg as K


def lam(A, warm=0.0):
    n = A.shape[0]
    s = [np.zeros(n) for _ in range(4)]
    return K.lambda_max(np.ascontiguousarray(A), np.zeros((n, n)), *s, n, warm)


@pytest.mark.parametrize("name", ["ur5", "panda", "talos_arm", "planar_2link"])
def test_lambda_max_of_mass_matrices(robots, name):
    # rounding: Householder + Newton on a well-scaled n ≤ 7 matrix: a few ε relative
    robot = robots[name]
    data = robot.create_data()
    prev = 0.0
    for _ in range(300):
        M = pin.crba(robot.model, data, pin.randomConfiguration(robot.model))
        exact = np.linalg.eigvalsh(M)[-1]
        got = lam(M)
        assert abs(got - exact) <= 1e-13 * exact
        assert abs(lam(M, warm=prev) - exact) <= 1e-13 * exact  # warm start from another state
        prev = got


def test_lambda_max_hard_spectra(rng):
    for n in (1, 2, 3, 7, 19, 30):
        for spectrum in ("random", "cluster", "wide"):
            Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
            if spectrum == "random":
                ev = rng.uniform(0.1, 5, n)
            elif spectrum == "cluster":  # largest eigenvalue (nearly) repeated
                ev = np.concatenate([[3.0, 3.0 - 1e-12], rng.uniform(0.1, 1, n)])[:n]
            else:
                ev = 10.0 ** rng.uniform(-5, 3, n)
            A = (Q * ev) @ Q.T
            A = 0.5 * (A + A.T)
            exact = np.linalg.eigvalsh(A)[-1]
            assert abs(lam(A) - exact) <= 1e-12 * exact, (n, spectrum)


def test_closed_form_extremes_of_small_symmetric_matrices(rng):
    for n in (1, 2, 3):
        for _ in range(300):
            Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
            ev = 10.0 ** rng.uniform(-4, 2, n)
            A = np.ascontiguousarray(0.5 * ((Q * ev) @ Q.T + ((Q * ev) @ Q.T).T))
            lo, hi = K.sym_extremes_small(A, n)
            exact = np.linalg.eigvalsh(A)
            assert abs(hi - exact[-1]) <= 1e-12 * exact[-1]
            assert abs(lo - exact[0]) <= 1e-9 * exact[-1]  # absolute in the scale of A: κ up to 1e6 here


def _spd_blocks(rng, sizes):
    """A random block-diagonal SPD matrix with blocks of the given sizes, and the block ends."""
    n = sum(sizes)
    A = np.zeros((n, n))
    b0 = 0
    for k in sizes:
        B = rng.normal(size=(k, k))
        A[b0 : b0 + k, b0 : b0 + k] = B @ B.T + 0.1 * np.eye(k)
        b0 += k
    return A, np.cumsum(sizes).astype(float)


def test_block_cholesky_and_solve_match_lapack(rng):
    # rounding: well-conditioned SPD blocks (eigenvalues ≥ 0.1), so factors and solves agree with
    # LAPACK to ~1e-13 relative; 1e-10 leaves room for the worst of 200 draws
    for sizes in ([1], [3], [6], [1, 9, 9], [2, 5], [4, 13], [33]):  # (4 rows of a column per pass, and the rest)
        for _ in range(40):
            A, ends = _spd_blocks(rng, sizes)
            n = A.shape[0]
            L = np.zeros((n, n))
            assert K.cholesky_blocks(A, L, ends, len(sizes))
            np.testing.assert_allclose(np.tril(L), np.linalg.cholesky(A), rtol=1e-10, atol=1e-12)
            x, out, tmp = rng.normal(size=n), np.zeros(n), np.zeros(n)
            K.cholesky_solve_blocks(L, x, out, tmp, ends, len(sizes))
            np.testing.assert_allclose(out, np.linalg.solve(A, x), rtol=1e-10, atol=1e-12)


def test_vectorised_factor_and_solve_match_lapack(rng):
    """``cholesky_block_vec`` / ``solve_block_vec`` (blocks of ``VEC_BLOCK`` joints and more), in place in a block."""
    # rounding: as above (reassociated sums change the last bits only)
    for sizes in ([12], [3, 13], [16, 2], [64]):
        for _ in range(10):
            A, ends = _spd_blocks(rng, sizes)
            n = A.shape[0]
            L, out, tmp = np.zeros((n, n)), np.zeros(n), np.zeros(n)
            x = rng.normal(size=n)
            b0 = 0
            for b1 in ends.astype(int):
                assert K.cholesky_block_vec(A, L, b0, b1)
                xp = K.solve_block_vec(L, x, out, tmp, b0, b1)
                blk = A[b0:b1, b0:b1]
                np.testing.assert_allclose(np.tril(L[b0:b1, b0:b1]), np.linalg.cholesky(blk), rtol=1e-10, atol=1e-12)
                np.testing.assert_allclose(out[b0:b1], np.linalg.solve(blk, x[b0:b1]), rtol=1e-10, atol=1e-12)
                assert xp == pytest.approx(x[b0:b1] @ np.linalg.solve(blk, x[b0:b1]), rel=1e-10)
                b0 = b1
    A, _ = _spd_blocks(rng, [14])
    A[9, 9] = -1.0
    assert not K.cholesky_block_vec(A, np.zeros((14, 14)), 0, 14)
    A[9, 9] = np.nan
    assert not K.cholesky_block_vec(A, np.zeros((14, 14)), 0, 14)  # NaN fails s > 0 under the fastmath flags too


def test_block_cholesky_refuses_an_indefinite_matrix(rng):
    A, ends = _spd_blocks(rng, [3, 3])
    A[4, 4] = -1.0  # second block indefinite
    assert not K.cholesky_blocks(A, np.zeros((6, 6)), ends, 2)
    A[4, 4] = 0.0
    A[4, :], A[:, 4] = 0.0, 0.0  # singular (a zero pivot)
    assert not K.cholesky_blocks(A, np.zeros((6, 6)), ends, 2)


def test_lambda_max_blocks_exact_and_gershgorin(rng):
    for sizes in ([2], [6], [1, 9, 9], [3, 4]):
        A, ends = _spd_blocks(rng, sizes)
        n = A.shape[0]
        scratch = (np.zeros((n, n)), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n))
        warm = np.zeros(n)
        exact = np.linalg.eigvalsh(A)[-1]
        got = K.lambda_max_blocks(A, ends, len(sizes), False, warm, *scratch)
        assert abs(got - exact) <= 1e-12 * exact
        bound = K.lambda_max_blocks(A, ends, len(sizes), True, warm, *scratch)
        assert bound >= exact * (1 - 1e-15) and bound == pytest.approx(np.max(np.sum(np.abs(A), axis=1)))


def test_collatz_wielandt_bound_is_certified_and_tight(rng):
    """``lambda_max_bound``: never below λ_max (rounding included), never above Gershgorin, per block."""
    for n in (1, 2, 3, 7, 19, 64):
        for spectrum in ("random", "cluster", "wide", "one"):
            Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
            if spectrum == "random":
                ev = rng.uniform(0.1, 5, n)
            elif spectrum == "cluster":
                ev = np.concatenate([[3.0, 3.0 - 1e-12], rng.uniform(0.1, 1, n)])[:n]
            elif spectrum == "wide":
                ev = 10.0 ** rng.uniform(-5, 3, n)
            else:  # λ_max = all eigenvalues: the bound must not round below it
                ev = np.full(n, 2.0)
            A = np.ascontiguousarray(0.5 * ((Q * ev) @ Q.T + ((Q * ev) @ Q.T).T))
            exact = np.linalg.eigvalsh(A)[-1] * (1 + 4 * n * 2.2e-16)  # LAPACK's own rounding, on the safe side
            got = K.lambda_max_bound(A, 0, n, np.zeros(n), np.zeros(n))
            assert got >= np.linalg.eigvalsh(A)[-1] and got >= exact * (1 - 8 * n * 2.2e-16), (n, spectrum)
            assert got <= np.max(np.sum(np.abs(A), axis=1)) * (1 + 4 * (n + 2) * 2.2e-16), (n, spectrum)
    A, _ = _spd_blocks(rng, [2, 5, 4])  # a block alone, read in place
    for b0, b1 in ((0, 2), (2, 7), (7, 11)):
        blk = np.ascontiguousarray(A[b0:b1, b0:b1])
        assert K.lambda_max_bound(A, b0, b1, np.zeros(11), np.zeros(11)) == pytest.approx(
            K.lambda_max_bound(blk, 0, b1 - b0, np.zeros(4 * 0 + b1 - b0), np.zeros(b1 - b0)), rel=1e-14)


def test_lu_solves_general_systems(rng):
    for n in (1, 2, 3, 6):
        for _ in range(50):
            A = rng.normal(size=(n, n)) + 3 * np.eye(n)
            b = rng.normal(size=n)
            LU, perm, out, tmp = np.zeros((n, n)), np.zeros(n), np.zeros(n), np.zeros(n)
            K.lu_factor(A, LU, perm, n)
            K.lu_solve(LU, perm, b, out, tmp, n)
            # rounding: κ(A) ≲ 1e2 for these draws; partial pivoting is backward stable
            np.testing.assert_allclose(A @ out, b, rtol=1e-10, atol=1e-12)
