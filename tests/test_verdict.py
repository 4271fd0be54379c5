"""The verdict rule: ``held`` only for a run that reached its end, evaluated (not assumed) the
stiffness check and the assumption monitor, passed both, and stayed within (2.24).

The three false verdicts of the reliability review are reproduced here as regression tests.
"""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

import pinrobust as pr
from pinrobust.simulation import VERDICTS, theorem_verdict

FLAGS = ("guaranteed", "sampled", "stopped", "gain_evaluated", "resolved", "monitored", "assumptions_held",
         "bound_held")


@pytest.mark.parametrize("values", list(itertools.product((False, True), repeat=len(FLAGS))))
def test_truth_table(values):
    f = dict(zip(FLAGS, values))
    verdict = theorem_verdict(**f)
    assert verdict in VERDICTS
    checks_pass = (f["guaranteed"] and not f["sampled"] and f["gain_evaluated"] and f["resolved"]
                   and f["monitored"] and f["assumptions_held"])
    # held ⟺ every check evaluated and passed, the run complete and the bound kept
    assert (verdict == "held") == (checks_pass and not f["stopped"] and f["bound_held"])
    # violated ⟺ a real counterexample: all checks passed and the bound broken (a later stop does not hide it)
    assert (verdict == "violated") == (checks_pass and not f["bound_held"])
    if not f["guaranteed"]:
        assert verdict == "n/a"
    elif f["sampled"]:
        assert verdict == "sampled"
    elif f["stopped"] and verdict != "violated":
        assert verdict == "stopped"
    elif not f["gain_evaluated"]:
        assert verdict == "unchecked"
    elif not f["resolved"]:
        assert verdict == "unresolved"
    elif not f["monitored"]:
        assert verdict == "unchecked"


def _ur5_case(ur5):
    ref = pr.Sinusoid(center=np.array(ur5.q0), amplitude=0.3, frequency=0.3)
    unc = pr.Uncertainty.from_scaling(ur5, (0.9, 1.1))
    plant = pr.perturb_inertia(ur5, (0.9, 1.1), seed=0)
    return ref, unc, plant


def test_gain_every_zero_is_unchecked_not_held(ur5):
    """Finding 1: with gain_every=0 a chattering run (gain × h ≈ 8e3) was reported held."""
    ref, unc, plant = _ur5_case(ur5)
    law = pr.RobustTracking(ur5, -4, 4, 0.005, unc)
    off = pr.simulate(plant, law, ref, duration=0.3, dt=1e-3, gain_every=0, monitor_every=10)
    assert not off.gain_evaluated and off.resolved is False
    assert off.verdict == "unchecked"
    with pytest.warns(pr.exceptions.StiffnessWarning, match="did not resolve the law"):
        on = pr.simulate(plant, law, ref, duration=0.3, dt=1e-3, gain_every=1, monitor_every=10)
    assert on.max_gain_step > 1e3 and on.verdict == "unresolved"


def test_monitor_off_is_unchecked(ur5):
    ref, unc, plant = _ur5_case(ur5)
    tune = pr.tune_theta(ur5, 1 / 2e-4, ref, unc)
    law = pr.RobustTracking(ur5, -4, 4, tune.theta, unc)
    res = pr.simulate(plant, law, ref, duration=0.1, dt=2e-4, monitor_every=0)
    assert res.resolved and not res.monitored and res.verdict == "unchecked"


def test_a_disturbance_adds_to_a_true_plants_friction(ur5):
    """Finding 2: ``disturbance=`` replaced the TruePlant's friction, so undeclared friction got 'held'."""
    uset = pr.UncertaintySet(ur5, mass=(0.9, 1.1), inertia=(0.9, 1.1), viscous=(0.5, 1), coulomb=(0.5, 1))
    plant = uset.sample(3)
    unc = pr.UncertaintySet(ur5, mass=(0.9, 1.1), inertia=(0.9, 1.1)).bounds()  # friction NOT declared
    ref = pr.Sinusoid(center=np.array(ur5.q0), amplitude=0.3, frequency=0.3)
    law = pr.RobustTracking(ur5, -4, 4, pr.tune_theta(ur5, 5e3, ref, unc).theta, unc)
    kw = dict(duration=0.1, dt=2e-4, monitor_every=5)
    alone = pr.simulate(plant, law, ref, **kw)
    zero = pr.simulate(plant, law, ref, disturbance=lambda t, q, v: np.zeros(6), **kw)
    assert alone.verdict == zero.verdict == "n/a"
    assert not zero.assumptions_held
    np.testing.assert_array_equal(alone.q, zero.q)  # adding zero changes nothing
    # and a real extra disturbance adds to the friction
    push = pr.simulate(plant, law, ref, disturbance=lambda t, q, v: np.full(6, 5.0), warn=False, **kw)
    assert np.nanmax(push.psi_actual) > np.nanmax(alone.psi_actual)


def test_disturbance_output_is_checked(ur5):
    ct = pr.ComputedTorque(ur5)
    ref = pr.Sinusoid(center=np.array(ur5.q0), amplitude=0.3, frequency=0.3)
    with pytest.raises(pr.exceptions.ShapeError, match=r"disturbance\(t, q, v\) output \[N·m\] has shape \(3,\), expected \(6,\)"):
        pr.simulate(ur5, ct, ref, duration=0.01, disturbance=lambda t, q, v: np.zeros(3))
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"disturbance must be a callable D\(t, q, v\)"):
        pr.simulate(ur5, ct, ref, duration=0.01, disturbance=np.zeros(6))


class _TurnsNaN(pr.Reference):
    """A reference that becomes NaN after ``t_bad`` [s]."""

    def __init__(self, inner: pr.Reference, t_bad: float):
        self.inner, self.t_bad, self.size = inner, t_bad, inner.size

    def __call__(self, t):
        yd, yd_dot, yd_ddot = self.inner(t)
        if t > self.t_bad:
            yd = yd * np.nan
        return yd, yd_dot, yd_ddot


def test_a_stopped_run_is_never_held(ur5):
    """Finding 3: a run stopped by a NaN reference still said 'held'."""
    ref, unc, plant = _ur5_case(ur5)
    tune = pr.tune_theta(ur5, 1 / 2e-4, ref, unc)
    law = pr.RobustTracking(ur5, -4, 4, tune.theta, unc)
    res = pr.simulate(plant, law, _TurnsNaN(ref, 0.05), duration=0.2, dt=2e-4, monitor_every=5)
    assert res.stopped and "NonFiniteError" in res.stopped
    assert isinstance(res.stop_error, pr.exceptions.NonFiniteError)
    assert 0 < res.steps < 1000 and res.bound_held  # what it computed is kept: within the bound so far...
    assert res.verdict == "stopped"  # ...but the run did not reach its end


def test_a_run_stopped_at_step_zero_reports_cleanly(robots):
    """A stop before the first record: summary, ratios and JSON work, and nothing says 'held'."""
    arm = robots["planar_2link"]
    err = pr.FramePosition(arm, "tool", axes=(0, 2))
    straight = np.zeros(2)  # elbow straight: the tool Jacobian is singular (Condition C.3 fails)
    unc = pr.Uncertainty(0.1, 0.5)
    law = pr.RobustTracking(arm, -4, 4, 0.5, unc, phi="identity", error=err)
    res = pr.simulate(arm, law, pr.Setpoint(err.position(straight)), q0=straight, duration=0.05, dt=1e-3)
    assert isinstance(res.stop_error, pr.exceptions.SingularErrorJacobianError)
    assert res.steps == 0 and res.verdict == "stopped"
    assert not res.bound_held and np.isnan(res.max_ratio) and np.isnan(res.ultimate_error)
    summary = res.summary()
    text = json.dumps(summary, allow_nan=False)  # strict JSON: no NaN literal
    assert json.loads(text)["max_error"] is None and summary["verdict"] == "stopped"
    assert "0 steps" in repr(res) and "stopped" in repr(res)


def test_a_ct_run_summary_is_strict_json(ur5):
    ref = pr.Sinusoid(center=np.array(ur5.q0), amplitude=0.3, frequency=0.3)
    res = pr.simulate(ur5, pr.ComputedTorque(ur5), ref, duration=0.02, dt=1e-3)
    summary = json.loads(json.dumps(res.summary(), allow_nan=False))
    assert summary["ultimate_bound"] is None and summary["resolved"] is None and summary["verdict"] == "n/a"
