"""Adversarial disturbances (pinrobust.uncertainty.adversaries): exactly the declared size, and the worst
direction for what each one targets (checked against random disturbances of the same size)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr
from pinrobust.uncertainty.adversaries import AgainstK2, AlongError, BangBang, JointTargeted

SIGMA = -4.0


def _setup(ur5, rng):
    ref = pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3)
    t = float(rng.uniform(0, 3))
    yd, yd_dot, _ = ref(t)
    q = yd + rng.normal(0, 1e-2, ur5.nv)
    v = yd_dot + rng.normal(0, 1e-1, ur5.nv)
    L = np.linalg.cholesky(pin.crba(ur5.model, ur5.create_data(), q))
    e, s = yd - q, (yd_dot - v) - SIGMA * (yd - q)
    return ref, t, q, v, L, e, s


def _random_same_size(rng, L, size, n=200):
    w = rng.normal(size=(n, L.shape[0]))
    w *= size / np.linalg.norm(w, axis=1, keepdims=True)
    return w @ L.T  # D = L w, |L⁻¹D| = size


@pytest.mark.parametrize("make, objective", [
    (lambda ur5, ref, size: AlongError(ur5, ref, size, SIGMA), lambda Minv_D, e, s: e @ Minv_D),
    (lambda ur5, ref, size: BangBang(ur5, ref, size, SIGMA), lambda Minv_D, e, s: np.sign(s) @ Minv_D),
    (lambda ur5, ref, size: JointTargeted(ur5, ref, size, 5, SIGMA), lambda Minv_D, e, s: np.sign(s[5]) * Minv_D[5]),
], ids=["along_error", "bang_bang", "joint_targeted"])
def test_full_size_and_worst_direction(ur5, rng, make, objective):
    """|L⁻¹D| = size to rounding, and no random D of that size does better on the targeted rate."""
    for _ in range(10):
        ref, t, q, v, L, e, s = _setup(ur5, rng)
        size = float(rng.uniform(0.5, 5.0))
        D = make(ur5, ref, size)(t, q, v)
        assert np.linalg.norm(np.linalg.solve(L, D)) == pytest.approx(size, rel=1e-12)
        Minv = np.linalg.inv(L @ L.T)
        best = objective(Minv @ D, e, s)
        others = [objective(Minv @ d, e, s) for d in _random_same_size(rng, L, size)]
        assert best >= max(others) * (1 - 1e-12) and best > 0  # Cauchy–Schwarz in the whitened metric


def test_against_k2_cancels_the_robust_term(ur5, rng):
    law = pr.SampledRobustTracking(ur5, 1e-3, SIGMA, 4.0, pr.Uncertainty(0.2, 2.0))
    ref, t, q, v, L, e, s = _setup(ur5, rng)
    law.torque(q, v, *ref(t), t)
    D = AgainstK2(ur5, ref, 1.5, law, SIGMA)(t, q, v)
    w, k = np.linalg.solve(L, D), np.linalg.solve(L, law.last.k2)
    assert np.linalg.norm(w) == pytest.approx(1.5, rel=1e-12)
    assert w @ k == pytest.approx(np.linalg.norm(w) * np.linalg.norm(k), rel=1e-12)  # parallel: D opposes K2


def test_a_joint_targeted_adversary_hurts_its_joint(ur5):
    """On the exact plant at 1 kHz, spending ψ̄ = 2 on the wrist multiplies its error, as designed."""
    ref = pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3)
    yd0, v0, _ = ref(0.0)
    unc = pr.Uncertainty(0.0, 2.0)
    runs = {}
    for name, dist in (("none", None), ("wrist", JointTargeted(ur5, ref, 2.0, 5, SIGMA))):
        law = pr.SampledRobustTracking(ur5, 1e-3, SIGMA, 4.0, unc)
        res = pr.simulate(ur5, law, ref, q0=yd0, v0=v0, duration=1.0, dt=1e-4, mode="zoh", control_rate=1e3,
                          disturbance=dist)
        runs[name] = np.abs(res.e[len(res.t) // 2 :, 5]).max()
        if dist is not None:
            assert res.assumptions_held  # |L⁻¹ΔN| = |L⁻¹D| = 2 = ψ̄_N: exactly the declaration
    assert runs["wrist"] > 10 * runs["none"]


@pytest.mark.parametrize("kwargs, message", [
    (dict(size=-1.0), r"size must be ≥ 0 \(the whitened size \|L⁻¹D\| of the disturbance, or a callable size\(q, v, t\)\), got -1.0"),
    (dict(size="big"), r"size must be a number \(the whitened size .*got str 'big'"),
    (dict(size=float("inf")), r"size must be a finite number"),
    (dict(joint=6), r"joint must be < 6 \(the robot's joints\), got 6"),
    (dict(joint=-1), r"joint must be ≥ 0"),
])
def test_bad_adversaries_are_refused(ur5, kwargs, message):
    ref = pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3)
    args = dict(size=1.0, joint=0) | kwargs
    with pytest.raises(pr.exceptions.InvalidParameterError, match=message):
        JointTargeted(ur5, ref, args["size"], args["joint"])
