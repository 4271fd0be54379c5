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
    for sizes in ([1], [3], [6], [1, 9, 9], [2, 5]):
        for _ in range(40):
            A, ends = _spd_blocks(rng, sizes)
            n = A.shape[0]
            L = np.zeros((n, n))
            assert K.cholesky_blocks(A, L, ends, len(sizes))
            np.testing.assert_allclose(np.tril(L), np.linalg.cholesky(A), rtol=1e-10, atol=1e-12)
            x, out, tmp = rng.normal(size=n), np.zeros(n), np.zeros(n)
            K.cholesky_solve_blocks(L, x, out, tmp, ends, len(sizes))
            np.testing.assert_allclose(out, np.linalg.solve(A, x), rtol=1e-10, atol=1e-12)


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
