"""pinrobust.identification.excitation: the Fourier excitation and its optimised design.

The trajectory's derivatives are checked against finite differences of the trajectory itself, and
a design's limits against Pinocchio's RNEA and the model's limits on a grid finer than the one the
design reports on (plus random times), not against the design's own bounds.
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr
from pinrobust.exceptions import InvalidParameterError, NonFiniteError, ShapeError
from pinrobust.identification.excitation import (
    DEFAULT_POSITION_RANGE,
    DEFAULT_VELOCITY_LIMIT,
    ExcitationDesign,
    FourierExcitation,
    design_excitation,
)
from pinrobust.identification.parameters import BaseParameters

EPS = np.finfo(float).eps


def random_excitation(seed: int = 3, n: int = 3, L: int = 4, f: float = 0.2) -> FourierExcitation:
    rng = np.random.default_rng(seed)
    return FourierExcitation(rng.normal(0, 0.5, (n, L)), rng.normal(0, 0.5, (n, L)), f, rng.uniform(-1, 1, n))


# ---------------------------------------------------------------------------------------------
# FourierExcitation
# ---------------------------------------------------------------------------------------------
def test_derivatives_match_central_differences():
    tr = random_excitation()
    R = np.hypot(tr.a, tr.b)
    w = tr.omega * np.arange(1, tr.harmonics + 1)
    h = 1e-4
    # central difference of g: error ≤ h²/6 · max|g'''| (truncation) + 2 eps max|g| / (2h) (rounding), with
    # |q'''| ≤ Σ (ωl)² R_l and |q''''| ≤ Σ (ωl)³ R_l per joint; max|q| ≤ |center| + 2 Σ R_l/(ωl).
    q_max = np.abs(tr.center) + 2 * R @ (1 / w)
    tol_v = h**2 / 6 * (R @ w**2) + 4 * EPS * q_max / h
    tol_a = h**2 / 6 * (R @ w**3) + 4 * EPS * R.sum(axis=1) / h
    assert np.all(tol_v < 1e-6 * R.sum(axis=1))  # the check is sharp enough to catch a wrong derivative
    for t in (0.0, 0.37, 2.9, 13.25):
        qp, vp, _ = tr(t + h)
        qm, vm, _ = tr(t - h)
        _, v, a = tr(t)
        assert np.all(np.abs((qp - qm) / (2 * h) - v) <= tol_v), t
        assert np.all(np.abs((vp - vm) / (2 * h) - a) <= tol_a), t


def test_starts_at_center_with_the_documented_velocity_and_acceleration():
    tr = random_excitation()
    q, v, a = tr(0.0)
    np.testing.assert_array_equal(q, tr.center)
    np.testing.assert_allclose(v, tr.a.sum(axis=1), rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(a, tr.omega * tr.b @ np.arange(1, tr.harmonics + 1), rtol=1e-14, atol=1e-15)


def test_periodic_with_period_one_over_base_frequency():
    tr = random_excitation(f=0.25)
    assert tr.period == pytest.approx(4.0)
    t = np.linspace(0, tr.period, 37)
    q0, v0, a0 = tr.sample_many(t)
    for k in (1, 3):
        q, v, a = tr.sample_many(t + k * tr.period)
        np.testing.assert_allclose(q, q0, atol=1e-12)
        np.testing.assert_allclose(v, v0, atol=1e-12)
        np.testing.assert_allclose(a, a0, atol=1e-12)
    # not periodic with half the period (the test would pass for any constant otherwise)
    assert np.abs(tr.sample_many(t + tr.period / 2)[0] - q0).max() > 1e-2


def test_sample_many_matches_call_and_sample_into():
    tr = random_excitation()
    t = np.array([0.0, 0.1, 1.7, 8.3])
    Q, V, A = tr.sample_many(t)
    assert Q.shape == V.shape == A.shape == (4, 3)
    out = np.empty((3, 3))
    for k, tk in enumerate(t):
        q, v, a = tr(float(tk))
        tr.sample_into(float(tk), out)
        np.testing.assert_allclose(np.vstack([q, v, a]), np.vstack([Q[k], V[k], A[k]]), rtol=0, atol=1e-13)
        np.testing.assert_array_equal(out, np.vstack([q, v, a]))
    assert isinstance(tr, pr.Reference)


def test_peak_bounds_hold_everywhere_and_are_reached_by_one_harmonic():
    tr = random_excitation()
    below, above, vb, ab = tr.peak_bounds()
    q, v, a = tr.sample_many(np.linspace(0, tr.period, 4001))
    assert np.all(q - tr.center <= above + 1e-12) and np.all(tr.center - q <= below + 1e-12)
    assert np.all(np.abs(v) <= vb + 1e-12) and np.all(np.abs(a) <= ab + 1e-12)
    one = FourierExcitation([[0.3]], [[0.4]], 0.5, [0.0])  # q = (0.3 sin x + 0.4 (1 − cos x)) / ω
    below, above, vb, ab = one.peak_bounds()
    q, v, a = one.sample_many(np.linspace(0, one.period, 20001))
    assert vb[0] == pytest.approx(0.5) and np.abs(v).max() == pytest.approx(0.5, rel=1e-6)
    assert ab[0] == pytest.approx(0.5 * one.omega) and np.abs(a).max() == pytest.approx(0.5 * one.omega, rel=1e-6)
    assert q.max() == pytest.approx(above[0], rel=1e-6) and -q.min() == pytest.approx(below[0], abs=1e-6)


def test_repr_names_the_series():
    text = repr(random_excitation())
    assert text.startswith("FourierExcitation(3 joints, 4 harmonics of 0.2 Hz (period 5 s)") and "center=" in text


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        (dict(a=[0.1, 0.2]), ShapeError, r"a has shape \(2,\), expected \(n, L\) with n ≥ 1 joints and L ≥ 1"),
        (dict(b=np.zeros((2, 3))), ShapeError, r"b has shape \(2, 3\), expected \(2, 2\) \(the shape of a"),
        (dict(a=[[0.1, np.nan], [0, 0]]), NonFiniteError, r"a must be finite, but entries \[1\] are \[nan\]"),
        (dict(base_frequency=0.0), InvalidParameterError,
         r"base_frequency must be > 0 \(the fundamental frequency, \[Hz\]\), got 0.0"),
        (dict(center=[0.0]), ShapeError, r"center has shape \(1,\), expected \(2,\)"),
        (dict(a="fast"), InvalidParameterError, r"a must be numbers, got str 'fast'"),
    ],
)
def test_bad_trajectory_parameters(kwargs, error, message):
    args = dict(a=[[0.1, 0.2], [0.0, 0.3]], b=[[0.0, 0.1], [0.2, 0.0]], base_frequency=0.1, center=[0.0, 0.5])
    args.update(kwargs)
    with pytest.raises(error, match=message):
        FourierExcitation(**args)


def test_bad_sample_times():
    tr = random_excitation()
    with pytest.raises(ShapeError, match=r"t has shape \(2, 2\), expected \(N,\) sample times \[s\]"):
        tr.sample_many(np.zeros((2, 2)))
    with pytest.raises(NonFiniteError, match=r"t must be finite, but entries \[1\] are \[inf\]"):
        tr.sample_many([0.0, np.inf])
    with pytest.raises(InvalidParameterError, match=r"t must be a finite number \(the sample time, \[s\]\), got nan"):
        tr(float("nan"))


# ---------------------------------------------------------------------------------------------
# design_excitation
# ---------------------------------------------------------------------------------------------
def independent_check(robot: pr.Robot, design: ExcitationDesign, margin: float, vel_fraction: float, acc: float,
                      eff_fraction: float, samples: int = 5003):
    """Max usage of every limit on a fine grid plus random times, from the model and pin.rnea directly."""
    tr = design.trajectory
    model, data = robot.model, robot.model.createData()
    t = np.concatenate([np.linspace(0, tr.period, samples), np.random.default_rng(7).uniform(0, 6 * tr.period, 500)])
    q, v, a = tr.sample_many(t)
    tau = np.array([pin.rnea(model, data, q[k], v[k], a[k]) for k in range(t.size)])
    return dict(
        upper=np.max(q - (model.upperPositionLimit - margin)),       # ≤ 0 when inside
        lower=np.max((model.lowerPositionLimit + margin) - q),       # ≤ 0 when inside
        velocity=np.max(np.abs(v) / (vel_fraction * model.velocityLimit)),
        acceleration=np.max(np.abs(a) / acc),
        effort=np.max(np.abs(tau) / (eff_fraction * model.effortLimit)),
        effort_per_joint=np.abs(tau).max(axis=0) / (eff_fraction * model.effortLimit),
    )


@pytest.fixture(scope="module")
def ur5_design(ur5):
    return design_excitation(ur5, restarts=2, maxiter=25, check_samples=600)


@pytest.fixture(scope="module")
def planar_design(robots):
    # tight effort (24 / 12 N·m, gravity at the centre 19.6 / 4.9 N·m) and a loose acceleration limit,
    # so the effort constraint is the one that binds
    return design_excitation(robots["planar_2link"], effort_fraction=0.12, acceleration_limit=20.0,
                             restarts=2, maxiter=30, check_samples=600)


def test_ur5_design_respects_every_limit(ur5, ur5_design):
    usage = independent_check(ur5, ur5_design, 0.1, 0.8, 5.0, 0.8)
    assert usage["upper"] <= 0 and usage["lower"] <= 0, usage
    assert usage["velocity"] <= 1 and usage["acceleration"] <= 1 and usage["effort"] <= 1, usage
    # the motion uses its room: some limit is close (a design that barely moved would pass the above)
    assert max(usage["velocity"], usage["acceleration"]) > 0.7, usage
    assert ur5_design.limits.satisfied


def test_ur5_design_improves_a_finite_condition_number(ur5, ur5_design):
    d = ur5_design
    assert math.isfinite(d.condition_number) and math.isfinite(d.initial_condition_number)
    assert 1 <= d.condition_number < d.initial_condition_number
    assert d.rank == 48 and d.iterations >= 1
    # the reported value, recomputed independently: SVD of the column-normalised stacked base regressor
    base = BaseParameters.for_robot(ur5)
    tr = d.trajectory
    Y = base.stack(*tr.sample_many(np.arange(d.check_samples) * (tr.period / d.check_samples)))
    assert np.linalg.cond(Y / np.linalg.norm(Y, axis=0)) == pytest.approx(d.condition_number, rel=1e-6)


def test_ur5_design_starts_and_ends_at_rest_at_the_center(ur5_design):
    tr = ur5_design.trajectory
    assert ur5_design.duration == pytest.approx(60.0) and ur5_design.periods == 6 and tr.period == pytest.approx(10.0)
    for t in (0.0, ur5_design.duration):
        q, v, a = tr(t)
        np.testing.assert_allclose(q, np.zeros(6), atol=1e-12)  # the centre: middle of the UR5's ranges
        np.testing.assert_allclose(v, 0.0, atol=1e-12)
        np.testing.assert_allclose(a, 0.0, atol=1e-12)


def test_ur5_summary_reports_numbers_and_active_limits(ur5_design):
    text = ur5_design.summary()
    assert f"condition number {ur5_design.condition_number:.4g}" in text
    assert f"best random start {ur5_design.initial_condition_number:.4g}" in text
    assert "6 period(s) = 60 s" in text and "wrist_3_joint" in text
    active = ur5_design.limits.active()
    assert active and all(item.split()[0] in ("position", "velocity", "acceleration", "effort") for item in active)
    assert ("active (within 98% of a limit): " + ", ".join(active)) in text


def test_planar_design_keeps_a_binding_effort_limit(robots, planar_design):
    d = planar_design
    usage = independent_check(robots["planar_2link"], d, 0.1, 0.8, 20.0, 0.12, samples=20011)
    assert usage["upper"] <= 0 and usage["lower"] <= 0, usage
    assert usage["velocity"] <= 1 and usage["acceleration"] <= 1 and usage["effort"] <= 1, usage
    assert usage["effort_per_joint"].max() > 0.95, usage  # the effort limit is what binds
    # ... and the design reports it, at the same 5 % (maxiter = 30 stops SLSQP short of the limit: 97 % with
    # numpy 2.4 / scipy 1.17, 98 %+ before; the default 2 % of active() is for converged designs)
    assert any(item.startswith("effort joint") for item in d.limits.active(0.95))
    assert 1 <= d.condition_number < d.initial_condition_number and d.rank == 10


def test_same_seed_same_design_other_seed_other_design(robots):
    r = robots["planar_2link"]
    kw = dict(restarts=1, maxiter=5, check_samples=200)
    d1, d2, d3 = (design_excitation(r, seed=s, **kw) for s in (4, 4, 5))
    np.testing.assert_array_equal(d1.trajectory.a, d2.trajectory.a)
    assert d1.condition_number == d2.condition_number
    assert not np.allclose(d1.trajectory.a, d3.trajectory.a)


def test_joints_without_limits_use_the_documented_defaults(robots):
    r = robots["planar_2link"].copy(name="limitless")
    m = r.model
    m.lowerPositionLimit, m.upperPositionLimit = np.full(2, -np.inf), np.full(2, np.inf)
    m.velocityLimit, m.effortLimit = np.zeros(2), np.full(2, np.inf)
    d = design_excitation(r, center=[0.2, -0.1], velocity_fraction=0.5, restarts=1, maxiter=10, check_samples=200)
    L = d.limits
    np.testing.assert_allclose(L.velocity_limit, 0.5 * DEFAULT_VELOCITY_LIMIT)
    np.testing.assert_allclose(L.position_upper - np.array([0.2, -0.1]), DEFAULT_POSITION_RANGE)
    assert np.all(np.isinf(L.effort_limit)) and L.satisfied
    q, v, _ = d.trajectory.sample_many(np.linspace(0, d.trajectory.period, 3001))
    assert np.abs(v).max() <= 0.5 * DEFAULT_VELOCITY_LIMIT
    assert np.abs(q - [0.2, -0.1]).max() <= DEFAULT_POSITION_RANGE


def test_duration_is_rounded_down_to_whole_periods(robots, caplog):
    with caplog.at_level(logging.WARNING, logger="pinrobust.identification.excitation"):
        d = design_excitation(robots["planar_2link"], duration=25.0, base_frequency=0.2, restarts=1, maxiter=3,
                              check_samples=200)
    assert d.duration == pytest.approx(25.0) and d.periods == 5  # 25 s is 5 periods of 5 s: unchanged
    assert not caplog.records
    with caplog.at_level(logging.WARNING, logger="pinrobust.identification.excitation"):
        d = design_excitation(robots["planar_2link"], duration=27.0, base_frequency=0.2, restarts=1, maxiter=3,
                              check_samples=200)
    assert d.duration == pytest.approx(25.0) and d.periods == 5
    assert "duration 27 s is not a whole number of 5 s periods: the design uses 5 periods = 25 s" in caplog.text


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(duration=5.0), r"duration = 5 s is shorter than one period of the excitation "
                             r"\(1/base_frequency = 10 s\); expected duration ≥ 10 s, or a base_frequency ≥ 0.2 Hz"),
        (dict(harmonics=0), r"harmonics must be ≥ 1 \(the number of Fourier harmonics per joint\), got 0"),
        (dict(harmonics=1), r"harmonics must be ≥ 2 with start_at_rest=True, got 1"),
        (dict(base_frequency=0.0), r"base_frequency must be > 0 \(the fundamental frequency, \[Hz\]\), got 0.0"),
        (dict(base_frequency=-0.1), r"base_frequency must be > 0 .*got -0.1"),
        (dict(velocity_fraction=0.0), r"velocity_fraction must be > 0 \(the fraction of each joint's velocity limit"),
        (dict(effort_fraction=1.5), r"effort_fraction must be ≤ 1 \(the fraction of each joint's effort limit"),
        (dict(acceleration_limit=[1.0, 0.0]), r"acceleration_limit must be > 0 \[rad/s²\] per joint, got \[1.0, 0.0\]"),
        (dict(position_margin=-0.1), r"position_margin must be ≥ 0"),
        (dict(position_margin=3.2), r"position_margin = 3.2 leaves no range for joint1 \(limits \[-3.1416, 3.1416\]\); "
                                    r"expected a margin below half the range, 3.1416, or the joint locked if it "
                                    r"is not part of the arm \(load_robot\(\.\.\., locked_joints=\['joint1'\]\); "
                                    r"CLI: --lock joint1\)"),
        (dict(center=[3.1, 0.0]), r"center\[0\] = 3.1 for joint1 is not strictly inside its allowed range "
                                  r"\[-3.0416, 3.0416\]"),
        (dict(effort_fraction=0.05), r"effort_fraction = 0.05 allows 10 N·m at joint1, but holding the robot "
                                     r"still at center already takes 19.62 N·m \(gravity\); expected an "
                                     r"effort_fraction ≥ 0.0981"),
        (dict(samples_per_period=10),
         r"samples_per_period must be ≥ 20 \(samples of one period used by the optimiser\), got 10"),
        (dict(check_samples=50), r"check_samples must be ≥ 100 \(samples per period of the final check\), got 50"),
        (dict(restarts=0), r"restarts must be ≥ 1"),
        (dict(seed=-1), r"seed must be ≥ 0"),
    ],
)
def test_bad_design_requests(robots, kwargs, message):
    args = dict(samples_per_period=100, check_samples=200)
    args.update(kwargs)
    with pytest.raises(InvalidParameterError, match=message):
        design_excitation(robots["planar_2link"], **args)


def test_design_needs_a_robot():
    with pytest.raises(InvalidParameterError,
                       match=r"robot must be a pinrobust Robot \(pinrobust.load_robot\(\.\.\.\)\), got str"):
        design_excitation("ur5")


def test_optimiser_gradients_match_central_differences(robots):
    """The objective's and constraints' gradients (private: what SLSQP is given), both regressor paths."""
    from pinrobust.identification.excitation import _null_basis, _Problem

    r = robots["planar_2link"]
    L, n = 4, 2
    w = 2 * np.pi * 0.1 * np.arange(1, L + 1)
    prob = _Problem(r, BaseParameters.for_robot(r), np.array([0.3, -0.2]), np.arange(40) * 0.25, w,
                    _null_basis(L, True), np.full(n, 2.0), np.full(n, 2.5), np.full(n, 2.0), np.full(n, 2.0),
                    np.full(n, 5.0), np.array([50.0, 20.0]))
    assert prob.fast
    x = np.random.default_rng(2).normal(0, 0.2, n * prob.m)
    h = 1e-6

    def numeric(fun):
        cols = []
        for i in range(x.size):
            e = np.zeros_like(x)
            e[i] = h
            prob.set_grid(prob.times)  # drop the caches
            up = np.atleast_1d(fun(x + e))
            prob.set_grid(prob.times)
            cols.append((up - np.atleast_1d(fun(x - e))) / (2 * h))
        return np.stack(cols, axis=-1)

    fd = numeric(prob.objective)[0]
    for fast in (True, False):
        prob.fast = fast
        prob.set_grid(prob.times)
        g = prob.gradient(x)
        assert np.abs(g - fd).max() <= 1e-5 * np.abs(fd).max(), (fast, g, fd)
    for fun in (prob.bound_constraints, prob.effort_constraints):
        prob.set_grid(prob.times)
        J = fun(x)[1]
        Jn = numeric(lambda y, fun=fun: fun(y)[0])
        assert np.abs(J - Jn).max() <= 1e-6 * np.abs(Jn).max(), fun.__name__
