"""The controllers the robust law is compared with: convergence on the exact model, bad parameters."""

from __future__ import annotations

import numpy as np
import pytest

import pinrobust as pr
from pinrobust.studies import comparison_markdown, comparison_plot, controller_comparison, run_comparison

SIGMA, OMEGA = -4.0, 4.0


def moving_reference(robot):
    return pr.Sinusoid(center=np.array(robot.q0), amplitude=0.3, frequency=0.3)


@pytest.mark.parametrize(
    "make",
    [
        lambda r: pr.ComputedTorque(r, SIGMA, OMEGA),
        lambda r: pr.SlidingMode(r, SIGMA, OMEGA, gain=20.0, boundary=0.05),
        lambda r: pr.HighGain(r, SIGMA, OMEGA, gain=50.0),
    ],
    ids=["computed torque", "sliding mode", "high gain"],
)
def test_model_based_baselines_converge_exponentially_on_a_moving_reference(robots, make):
    robot = robots["ur5"]
    res = pr.simulate(robot, make(robot), moving_reference(robot), q0=np.array(robot.q0) + 0.05,
                      duration=5.0, dt=5e-4)
    e = res.error_norm
    assert e[-1] < 1e-6, e[-1]
    # exponential: the error keeps shrinking by orders of magnitude, second by second
    at = lambda s: np.max(e[(res.t >= s) & (res.t < s + 1.0)])  # noqa: E731
    assert at(3.0) < 1e-1 * at(1.0) and at(4.0) < at(3.0)


def test_pd_gravity_converges_on_a_set_point(robots):
    robot = robots["ur5"]
    pd = pr.PDGravity(robot, SIGMA, OMEGA)
    res = pr.simulate(robot, pd, pr.Setpoint(np.array(robot.q0)), q0=np.array(robot.q0) + 0.05, duration=8.0, dt=1e-3)
    assert res.error_norm[-1] < 1e-6
    # but it does not track a moving reference exactly (shown in the study, not a defect)
    res = pr.simulate(robot, pd, moving_reference(robot), q0=np.array(robot.q0), duration=4.0, dt=1e-3)
    assert res.ultimate_error > 1e-3


def test_pd_gravity_gains_follow_the_pole_rule(robots):
    import pinocchio as pin

    robot = robots["ur5"]
    pd = pr.PDGravity(robot, -3.0, 2.0)
    Mii = np.diag(pin.crba(robot.model, robot.create_data(), np.array(robot.q0)))
    np.testing.assert_allclose(pd.kp, Mii * 13.0)
    np.testing.assert_allclose(pd.kd, Mii * 6.0)


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda r: pr.SlidingMode(r, gain=0.0), r"gain must be > 0 \(switching amplitude"),
        (lambda r: pr.SlidingMode(r, boundary=-1.0), r"boundary must be > 0 \(boundary-layer width"),
        (lambda r: pr.SlidingMode(r, sigma=1.0), r"sigma must be < 0"),
        (lambda r: pr.HighGain(r, gain=[1, 1, 1, 1, 1, -1]), r"gain must be > 0 \(linear gain"),
        (lambda r: pr.HighGain(r, gain=[1, 1]), r"gain has shape \(2,\)"),
        (lambda r: pr.PDGravity(r, kp=-1.0), r"kp and kd must be > 0"),
        (lambda r: pr.PDGravity(r, omega=0.0), r"omega must be > 0"),
    ],
)
def test_bad_baseline_parameters(robots, make, message):
    with pytest.raises(pr.PinrobustError, match=message):  # InvalidParameterError or ShapeError
        make(robots["ur5"])


def test_sliding_mode_term_matches_its_formula(robots, rng):
    import pinocchio as pin

    robot = robots["ur5"]
    sm = pr.SlidingMode(robot, SIGMA, OMEGA, gain=3.0, boundary=0.01)
    q = np.array(robot.q0) + rng.normal(0, 0.1, 6)
    v = rng.normal(0, 0.5, 6)
    yd, yd_dot, yd_ddot = q + rng.normal(0, 0.01, 6), v + rng.normal(0, 0.02, 6), rng.normal(0, 1, 6)
    u = sm.torque(q, v, yd, yd_dot, yd_ddot)
    e, ed = yd - q, yd_dot - v
    s = ed - SIGMA * e
    U = yd_ddot - (-(SIGMA**2 + OMEGA**2) * e + 2 * SIGMA * ed)
    data = robot.create_data()
    M, N = pin.crba(robot.model, data, q), pin.nonLinearEffects(robot.model, data, q, v)
    np.testing.assert_allclose(u, N + M @ (U + 3.0 * np.clip(s / 0.01, -1, 1)), rtol=1e-12, atol=1e-10)


@pytest.mark.slow
def test_comparison_smoke_run(tmp_path):
    rows = controller_comparison(robots=("ur5",), levels=("exact", "±30 %"), rates=(None, 1000.0), duration=1.5,
                                 transient=0.75)
    assert len(rows) == 2 * (5 + 6)  # the sampled law runs at the ZOH rate only
    cell = {(r.level, r.rate, r.controller): r for r in rows}
    assert ("exact", "continuous", "sampled Ha–Gilbert") not in cell
    # the sampled law at 1 kHz: it tracks better than the continuous law held for the period (spec §9),
    # it has no (2.24) verdict, and the effort limits are respected (the simulator clips)
    for level in ("exact", "±30 %"):
        sampled, zoh = cell[(level, "1 kHz", "sampled Ha–Gilbert")], cell[(level, "1 kHz", "Ha–Gilbert")]
        assert sampled.rms_error < zoh.rms_error
        assert sampled.bound_held is None and sampled.stopped is None
    # under ±30 % error the robust laws beat computed torque, and Ha–Gilbert's bound held
    for c in ("sliding mode", "high gain", "Ha–Gilbert"):
        assert cell[("±30 %", "continuous", c)].rms_error < cell[("±30 %", "continuous", "computed torque")].rms_error
    assert cell[("±30 %", "continuous", "Ha–Gilbert")].bound_held is True
    assert cell[("exact", "continuous", "Ha–Gilbert")].bound_held is True
    md = comparison_markdown(rows)
    assert md.count("\n") == len(rows) + 2 and "Ha–Gilbert" in md
    png = tmp_path / "comparison.png"
    comparison_plot(rows, png)
    assert png.stat().st_size > 10_000


def test_run_comparison_writes_markdown_strict_json_and_plot(tmp_path):
    import json

    pytest.importorskip("matplotlib")
    messages = []
    rows = run_comparison(tmp_path / "out", quick=True, duration=0.3, log=messages.append)
    assert len(rows) == 2 * (5 + 6)
    md = (tmp_path / "out" / "comparison.md").read_text()
    assert md.startswith("Controller comparison (quick grid): 0.3 s") and "`pinrobust compare --quick`" in md
    data = json.loads((tmp_path / "out" / "comparison.json").read_text(),
                      parse_constant=lambda c: pytest.fail(f"{c} literal in strict JSON"))
    assert [d["controller"] for d in data] == [r.controller for r in rows]
    assert (tmp_path / "out" / "comparison.png").stat().st_size > 10_000
    assert messages[-1] == f"wrote {tmp_path / 'out' / 'comparison.md'}"
