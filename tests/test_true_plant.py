"""pinrobust.uncertainty.true_plant: joint friction (urdf_friction) acts on the plant only when asked."""

from __future__ import annotations

import numpy as np

import pinrobust as pr

SIGMA, OMEGA = -4.0, 4.0


def test_urdf_friction_is_simulated_only_when_asked_and_must_be_declared(robots):
    """talos_arm's URDF declares damping 1 N·m·s/rad and friction 1 N·m per joint; the dynamics ignore them."""
    robot = robots["talos_arm"]
    friction = pr.urdf_friction(robot)
    assert np.all(friction.viscous == 1.0) and np.all(friction.coulomb == 1.0)
    v = np.linspace(-1, 1, robot.nv)
    np.testing.assert_allclose(friction(0.0, robot.q0, v), v + np.tanh(v / pr.uncertainty.COULOMB_SMOOTHING))
    ref = pr.Sinusoid(np.array(robot.q0), 0.3, 0.3)
    q0 = np.array(robot.q0) + 0.05
    kw = dict(q0=q0, duration=1.0, dt=2e-4, monitor_every=10, record_terms=False, warn=False)
    inertia_only = pr.Uncertainty.from_scaling(robot, (0.9, 1.1))
    theta = pr.tune_theta(robot, 5000.0, ref, inertia_only, SIGMA, OMEGA, duration=1.0).theta
    law = pr.RobustTracking(robot, SIGMA, OMEGA, theta, inertia_only)
    plain = pr.simulate(robot, law, ref, **kw)
    assert plain.assumptions_held  # exact plant, nothing undeclared
    with_friction = pr.simulate(robot, law, ref, disturbance=friction, **kw)
    assert not with_friction.assumptions_held  # the monitor sees the undeclared friction in ΔN
    assert np.max(np.abs(with_friction.q - plain.q)) > 1e-4  # and it does act on the plant
    declared = pr.UncertaintySet(robot, mass=(0.9, 1.1), inertia=(0.9, 1.1), viscous=(0.0, 1.0),
                                 coulomb=(0.0, 1.0)).bounds()
    law = pr.RobustTracking(robot, SIGMA, OMEGA, pr.tune_theta(robot, 5000.0, ref, declared, SIGMA, OMEGA,
                                                                  duration=1.0).theta, declared)
    res = pr.simulate(robot, law, ref, disturbance=friction, **kw)
    assert res.assumptions_held and res.bound_held and res.verdict == "held", res.summary()
