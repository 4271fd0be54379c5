"""The fused kernel's own numerics: λ_max(M̂) against LAPACK."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from pinrobust import _kernel as K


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
