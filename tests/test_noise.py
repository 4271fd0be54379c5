"""The velocity measurement noise models of pinrobust.simulation.noise: their size, sign pattern and direction, and
their refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pinrobust as pr
from pinrobust.exceptions import InvalidParameterError

Z = np.zeros(6)


T = 1e-3 * np.arange(4000)  # sample times of a 1 kHz loop


def test_random_noise_fills_the_ball_and_never_leaves_it():
    noise = pr.RandomNoise(2e-3, 6, seed=3)
    n = np.array([noise(t, Z, Z) for t in T])
    norms = np.linalg.norm(n, axis=1)
    assert norms.max() <= 2e-3 * (1 + 1e-12) and norms.max() > 0.99 * 2e-3
    assert abs(np.quantile(norms, 0.5) - 2e-3 * 0.5 ** (1 / 6)) < 1e-4  # uniform in the 6-ball: |n|⁶ is uniform
    # a pure function of (seed, t): the same noise at the same sample, however often or in what order it is asked
    again = pr.RandomNoise(2e-3, 6, seed=3)
    assert np.array_equal(n[:50], [again(t, Z, Z) for t in T[:50]])
    assert np.array_equal(again(T[7], Z, Z), again(T[7], Z, Z)) and np.array_equal(again(T[9], Z, Z), n[9])
    assert not np.array_equal(pr.RandomNoise(2e-3, 6, seed=4)(T[9], Z, Z), n[9])  # another seed, other noise
    assert len({tuple(x) for x in n}) == len(n)  # independent samples: no two alike


def test_random_noise_with_per_joint_bounds_fills_the_box():
    bound = np.array([1e-4, 1e-4, 5e-4, 1e-3, 1e-3, 2e-3])
    noise = pr.RandomNoise(bound, seed=5)  # nv from the bounds' length
    assert noise.nv == 6
    n = np.array([noise(t, Z, Z) for t in T])
    assert np.all(np.abs(n) <= bound) and np.all(np.abs(n).max(axis=0) > 0.99 * bound)  # every joint reaches its bound
    assert np.allclose(np.abs(n).mean(axis=0) / bound, 0.5, atol=0.03)  # uniform on [−ε_i, ε_i]


def test_square_wave_is_a_bias_or_flips_every_half_period():
    d = np.array([0, 3.0, 4.0, 0, 0, 0])
    bias = pr.SquareWaveNoise(1e-2, d)
    assert np.allclose(bias(7.3, Z, Z), 1e-2 * d / 5)
    h = 1e-3
    bang = pr.SquareWaveNoise(1e-2, d, flip_every=h)
    signs = [np.sign(bang(k * h, Z, Z)[1]) for k in range(6)]  # k h is a multiple of h only up to rounding
    assert signs == [1, -1, 1, -1, 1, -1]


def test_hiding_noise_points_along_s_so_the_law_sees_less_error():
    ref = pr.Sinusoid(np.zeros(2), 0.3, 0.5)
    noise = pr.HidingNoise(1e-2, ref, -4.0)
    q, v = np.array([0.01, -0.02]), np.array([0.3, 0.1])
    yd, yd_dot, _ = ref(0.2)
    s = (yd_dot - v) + 4.0 * (yd - q)
    n = noise(0.2, q, v)
    assert np.linalg.norm(n) == pytest.approx(1e-2) and np.allclose(n / 1e-2, s / np.linalg.norm(s))
    # the measured s̃ = s − n is shorter by exactly the bound
    assert np.linalg.norm(s - n) == pytest.approx(np.linalg.norm(s) - 1e-2)
    on = ref(0.0)
    assert np.all(noise(0.0, on[0], on[1]) == 0)  # s = 0: no direction to hide


@pytest.mark.parametrize("make, message", [
    (lambda: pr.RandomNoise(-1e-3, 6), "bound must be"),
    (lambda: pr.SquareWaveNoise(1e-3, np.zeros(6)), "direction must be a finite nonzero vector"),
    (lambda: pr.SquareWaveNoise(1e-3, np.ones(6), flip_every=0.0), "flip_every must be"),
    (lambda: pr.HidingNoise(math.nan, None, -4.0), "bound must be"),
    (lambda: pr.HidingNoise(1e-3, pr.Sinusoid(np.zeros(2), 0.3, 0.5), 4.0),
     r"sigma must be the law's σ, a finite number < 0 \[1/s\] \(the adversary reads s = ė − σe\), got 4.0"),
    (lambda: pr.HidingNoise(1e-3, 0.3, -4.0), "reference must be the run's reference"),
    (lambda: pr.HeavyNoise(1e-3, pr.Sinusoid(np.zeros(2), 0.3, 0.5), -4.0, "ur5"),
     "robot must be the nominal pinrobust.Robot .* got str"),
    (lambda: pr.RandomNoise(1e-3, 0), "nv must be the robot's velocity dimension"),
    (lambda: pr.RandomNoise(1e-3, 6, seed=-1), "seed must be an integer ≥ 0, got -1"),
    (lambda: pr.RandomNoise([1e-3, 1e-3], 6), r"bound must be a number ≥ 0 \(Euclidean\) or 6 per-joint bounds ≥ 0, "
                                              r"got 2 values \[0.001, 0.001\]"),
    (lambda: pr.RandomNoise(1e-3), r"nv must be the robot's velocity dimension, an integer > 0 \(needed with one "
                                   r"Euclidean bound\), got None"),
])
def test_noise_models_refuse_bad_input(make, message):
    with pytest.raises(InvalidParameterError, match=message):
        make()


def test_heavy_noise_lies_along_the_heavy_direction_against_x(ur5):
    """|Lᵀn| = √λ_max(M̂) ε_v (the most a noise of size ε_v can be in M̂'s metric), and Lᵀn points with x = Lᵀs."""
    import pinocchio as pin

    ref = pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3)
    noise = pr.HeavyNoise(1e-2, ref, -4.0, ur5)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q, v = np.array(ur5.q0) + 0.3 * rng.standard_normal(6), rng.standard_normal(6)
        n = noise(0.1, q, v)
        M = pin.crba(ur5.model, ur5.create_data(), q)
        M = np.triu(M) + np.triu(M, 1).T
        L = np.linalg.cholesky(M)
        assert np.linalg.norm(n) == pytest.approx(1e-2)
        assert np.linalg.norm(L.T @ n) == pytest.approx(np.sqrt(np.linalg.eigvalsh(M)[-1]) * 1e-2, rel=1e-9)
        yd, yd_dot, _ = ref(0.1)
        s = (yd_dot - v) + 4.0 * (yd - q)
        assert (L.T @ n) @ (L.T @ s) >= 0
