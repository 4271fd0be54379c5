"""pinrobust._validation through the public API: bad arguments of uncertainty sets, plants, payloads,
references, the guarantee and frame errors get an InvalidParameterError saying what was wrong and what
was expected (type *and* message checked).

Validation tests of one module live with that module's tests (test_controllers.py, test_checks.py,
test_tuning.py, test_campaign.py, test_references.py, ...); these are the cross-cutting ones.
"""

from __future__ import annotations

import numpy as np
import pytest

import pinrobust as pr

Z6 = np.zeros(6)


def test_uncertainty_and_plant_arguments(ur5):
    cases = [
        (lambda: pr.UncertaintySet(ur5, mass=0.9), r"mass = 0.9: expected a range \(lo, hi\) of two numbers"),
        (lambda: pr.UncertaintySet(ur5, mass=(0.9, 1, 1.1)), r"mass = \(0.9, 1, 1.1\): expected a range \(lo, hi\)"),
        (lambda: pr.UncertaintySet(ur5, com_offset="big"), r"com_offset must be a number \(largest centre-of-mass"),
        (lambda: pr.UncertaintySet(ur5, com_offset=0.01).bounds(samples=0), r"samples must be ≥ 1"),
        (lambda: pr.UncertaintySet(ur5, com_offset=0.01).bounds(margin=0.5),
         r"margin must be ≥ 1 \(a factor < 1 would label an under-estimate as a bound\)"),
        (lambda: pr.UncertaintySet(ur5).sample(-1), r"seed must be ≥ 0 \(a random seed: an integer ≥ 0\), got -1"),
        (lambda: pr.UncertaintySet(ur5).sample(None), r"seed must be an integer .*got NoneType None"),
        (lambda: pr.perturb_inertia(ur5, (0.9, 1.1), seed=1.5), r"seed must be an integer .*got float 1.5"),
        (lambda: pr.perturb_inertia(ur5, "abc"), r"scale must be numbers, got str 'abc'"),
        (lambda: pr.perturb_inertia(ur5, ("a", 1.1)), r"scale must be numbers \(a scalar or an array of floats\)"),
        (lambda: pr.add_payload(ur5, "tool0", float("nan")), r"payload mass must be a finite number \(\[kg\]\)"),
    ]
    for make, message in cases:
        with pytest.raises(pr.exceptions.InvalidParameterError, match=message):
            make()


def test_reference_guarantee_and_frame_arguments(ur5, robots):
    cases = [
        (lambda: pr.Sinusoid(ur5.q0)("x"), r"t must be a number \(the sample time, \[s\]\), got str 'x'"),
        (lambda: pr.Quintic(Z6, Z6 + 1, duration="2"), r"duration must be a number \(the motion time, \[s\]\)"),
        (lambda: pr.Guarantee(np.array([-4.0]), np.array([4.0]), np.array([0.1]), 0.5, -1.0),
         r"v0 must be finite and ≥ 0 \(v\(t0\) = \|P_H⁻¹ T\(t0\)\| ≥ 0, a norm\), got -1.0"),
        (lambda: pr.Guarantee(np.array([4.0]), np.array([4.0]), np.array([0.1]), 0.5, 1.0), r"sigma must be < 0"),
        (lambda: pr.FramePosition(ur5, "tool0", axes=("x", "z")),
         r"axes must be distinct world axes among 0 \(x\), 1 \(y\), 2 \(z\), given as integers, got \('x', 'z'\)"),
        (lambda: pr.FramePosition(robots["planar_2link"], "tool", axes=(0.5, 2)), r"given as integers, got \(0.5, 2\)"),
    ]
    for make, message in cases:
        with pytest.raises(pr.exceptions.InvalidParameterError, match=message):
            make()
