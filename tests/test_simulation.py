"""The simulator checks Theorem 2.1: exact model (2.25), perturbed plants (2.24)."""

from __future__ import annotations


import numpy as np
import pytest

import pinrobust as pr

SIGMA, OMEGA = -4.0, 4.0
DT = 2e-4  # 5 kHz RK4; θ is tuned for it, so gain × dt ≤ 0.5 and the run resolves the law


def reference_for(robot, amplitude=0.3, frequency=0.3):
    return pr.Sinusoid(center=np.array(robot.q0), amplitude=amplitude, frequency=frequency)


def start(robot, offset=0.05):
    return robot.q_from_coordinates(robot.coordinates_from_q(robot.q0) + offset)


def test_exact_model_computed_torque_obeys_2_25(robots):
    robot = robots["ur5"]
    ref = reference_for(robot)
    ct = pr.ComputedTorque(robot, SIGMA, OMEGA)
    res = pr.simulate(robot, ct, ref, q0=start(robot, 0.1), duration=3.0, dt=1e-3)
    assert res.exact_bound_held, np.max(res.error_norm / res.exact_bound)
    # exponential convergence at rate β_H = 4/s: after 3 s the error is ~1e-5 of its start
    assert res.error_norm[-1] < 1e-4 * res.error_norm[0]


@pytest.mark.parametrize("name", ["ur5", "panda", "planar_2link"])
def test_exact_model_robust_law_obeys_2_25(robots, name):
    robot = robots[name]
    ref = reference_for(robot)
    unc = pr.Uncertainty.from_scaling(robot, (0.8, 1.25))
    theta = pr.tune_theta(robot, 1 / DT, ref, unc, SIGMA, OMEGA).theta
    law = pr.RobustTracking(robot, SIGMA, OMEGA, theta, unc)
    res = pr.simulate(robot, law, ref, q0=start(robot), duration=3.0, dt=DT, monitor_every=0)
    assert res.resolved
    assert res.exact_bound_held, np.max(res.error_norm / res.exact_bound)
    # the bound is not vacuous: the error comes within a factor 20 of it during the transient
    assert np.max(res.error_norm / res.exact_bound) > 0.05


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ur5", "panda", "talos_arm"])
def test_perturbed_plants_stay_within_2_24(robots, name):
    """Five random plants per arm, ±20/+40 % inertia, proven bounds, continuous mode, 3 s."""
    robot = robots[name]
    lo, hi = 0.8, 1.4
    ref = reference_for(robot)
    unc = pr.Uncertainty.from_scaling(robot, (lo, hi))
    theta = pr.tune_theta(robot, 1 / DT, ref, unc, SIGMA, OMEGA).theta
    for seed in range(5):
        plant = pr.perturb_inertia(robot, scale=(lo, hi), seed=seed)
        law = pr.RobustTracking(robot, SIGMA, OMEGA, theta, unc, phi="cholesky")
        res = pr.simulate(plant, law, ref, q0=start(robot), duration=3.0, dt=DT, monitor_every=5)
        s = res.summary()
        assert res.assumptions_held, s  # the monitor confirms the declaration
        assert res.resolved, s
        assert res.bound_held, s  # |e(t)| ≤ (2.24) at every step
        assert res.component_bound_held, s  # |e_i(t)| ≤ θ_i |v(t)| (Remark 3.2)
        assert res.verdict == "held"
        # the robust law beats computed torque on the same plant
        ct = pr.simulate(plant, pr.ComputedTorque(robot, SIGMA, OMEGA), ref, q0=start(robot), duration=3.0, dt=DT)
        assert res.ultimate_error < ct.ultimate_error, (res.ultimate_error, ct.ultimate_error)


def test_monitor_catches_a_plant_outside_the_declaration(ur5):
    ref = reference_for(ur5)
    unc = pr.Uncertainty.from_scaling(ur5, (0.9, 1.1))  # declares r0 = 0.1
    plant = pr.perturb_inertia(ur5, scale=1.3)  # but every body is 30 % heavier
    tune = pr.tune_theta(ur5, 1 / DT, ref, unc, SIGMA, OMEGA)
    law = pr.RobustTracking(ur5, SIGMA, OMEGA, tune.theta, unc)
    res = pr.simulate(plant, law, ref, q0=start(ur5), duration=0.2, dt=DT, monitor_every=10)
    assert not res.assumptions_held
    assert np.nanmax(res.r_actual) == pytest.approx(0.3, rel=1e-6)
    assert res.verdict == "n/a"


def test_unresolved_step_is_reported_not_trusted(ur5):
    ref = reference_for(ur5)
    unc = pr.Uncertainty.from_scaling(ur5, (0.8, 1.4))
    law = pr.RobustTracking(ur5, SIGMA, OMEGA, 0.05, unc)  # θ = 0.05: gain ~1e6 /s
    plant = pr.perturb_inertia(ur5, scale=(0.8, 1.4), seed=0)
    with pytest.warns(pr.exceptions.StiffnessWarning, match=r"did not resolve the law: max gain × h = .* > 0.5"):
        res = pr.simulate(plant, law, ref, q0=start(ur5), duration=0.1, dt=DT, monitor_every=0)
    assert not res.resolved and res.verdict == "unresolved"
    assert res.max_gain_step > 10


def test_zoh_mode_holds_torque_for_the_control_period(ur5):
    ref = reference_for(ur5)
    ct = pr.ComputedTorque(ur5, SIGMA, OMEGA)
    res = pr.simulate(ur5, ct, ref, q0=start(ur5), duration=0.05, dt=1e-4, mode="zoh", control_rate=1000.0)
    u = res.u
    # constant over each block of 10 steps, changing between blocks
    assert np.all(u[1:10] == u[0]) and np.all(u[11:20] == u[10])
    assert not np.array_equal(u[0], u[10])
    assert res.control_period == pytest.approx(1e-3)
    assert res.verdict == "n/a"


def test_zoh_converges_and_is_worse_at_low_rate(ur5):
    ref = reference_for(ur5)
    unc = pr.Uncertainty.from_scaling(ur5, (0.8, 1.25))
    plant = pr.perturb_inertia(ur5, scale=(0.8, 1.25), seed=2)
    errs = {}
    for rate in (250.0, 5000.0):
        theta = pr.tune_theta(ur5, rate, ref, unc, SIGMA, OMEGA).theta
        law = pr.RobustTracking(ur5, SIGMA, OMEGA, theta, unc)
        res = pr.simulate(plant, law, ref, q0=start(ur5), duration=2.0, dt=2e-4, mode="zoh",
                          control_rate=rate, monitor_every=0)
        assert res.resolved
        errs[rate] = res.ultimate_error
    assert errs[5000.0] < errs[250.0]


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(mode="zoh", control_rate=3000.0, dt=2e-4), r"must be an integer multiple of dt"),
        (dict(mode="zoh"), r"mode='zoh' needs control_rate > 0"),
        (dict(mode="zoh", control_rate=-5.0), r"control_rate must be > 0 \(the zero-order-hold rate, \[Hz\]\), got -5"),
        (dict(control_rate=1000.0), r"control_rate is only used with mode='zoh'"),
        (dict(mode="euler"), r"mode must be 'continuous' or 'zoh'"),
        (dict(integrator="rk45"), r"integrator must be 'rk4' or 'semi-implicit-euler'"),
        (dict(dt=0.0), r"dt must be > 0 \(the integration step, \[s\]\), got 0.0"),
        (dict(dt=np.float32(-1e-3)), r"dt must be > 0 \(the integration step, \[s\]\), got -0.001"),
        (dict(dt="1e-3"), r"dt must be a number \(the integration step, \[s\]\), got str '1e-3'"),
        (dict(duration=1e6), r"steps would record .* GiB \(limit 2 GiB\); expected a shorter duration"),
        (dict(duration=1e12), r"duration / dt = 5e\+15 steps would record .* GiB \(limit 2 GiB\); expected a shorter"),
        (dict(monitor_every=-1), r"monitor_every must be ≥ 0 \(assumption-monitor period in steps, 0 = off\)"),
        (dict(gain_every=1.5), r"gain_every must be an integer \(stiffness-check period"),
        (dict(torque_limit=[1.0, 2.0]), r"torque_limit has shape \(2,\), expected \(\) or \(6,\)"),
        (dict(duration=-1.0), r"duration must be > 0"),
        (dict(q0=np.zeros(5)), r"q0 has shape \(5,\), expected \(6,\)"),
        (dict(v0=np.full(6, np.nan)), r"v0 must be finite"),
    ],
)
def test_bad_simulation_arguments(ur5, kwargs, message):
    ct = pr.ComputedTorque(ur5)
    with pytest.raises(pr.PinrobustError, match=message):
        pr.simulate(ur5, ct, reference_for(ur5), **{"duration": 0.01, **kwargs})


def test_semi_implicit_euler_agrees_with_rk4_to_first_order(ur5):
    ref = reference_for(ur5)
    ct = pr.ComputedTorque(ur5, SIGMA, OMEGA)
    a = pr.simulate(ur5, ct, ref, q0=start(ur5), duration=0.5, dt=1e-4)
    b = pr.simulate(ur5, ct, ref, q0=start(ur5), duration=0.5, dt=1e-4, integrator="semi-implicit-euler")
    diff = np.max(np.abs(a.q - b.q))
    assert 0 < diff < 1e-3  # O(dt) difference


def test_continuous_joints_are_simulated_on_the_manifold():
    kinova = pr.load_robot("kinova")
    x0 = kinova.coordinates_from_q(kinova.q0)
    ref = pr.Sinusoid(center=x0 + np.array([3.1, 0, 0, 3.1, 0, 0]), amplitude=0.4, frequency=0.5)
    ct = pr.ComputedTorque(kinova, SIGMA, OMEGA)
    q0 = kinova.q_from_coordinates(x0 + np.array([3.1, 0, 0, 3.1, 0, 0]) + 0.05)
    res = pr.simulate(kinova, ct, ref, q0=q0, duration=2.0, dt=5e-4)
    assert res.exact_bound_held
    # the (cos, sin) pairs of the continuous joints stay on the unit circle
    assert res.q.shape[1] == 9
    pairs = [j for j in kinova.model.joints[1:] if j.nq == 2]
    assert len(pairs) == 3
    for j in pairs:
        np.testing.assert_allclose(np.linalg.norm(res.q[:, j.idx_q : j.idx_q + 2], axis=1), 1.0, atol=1e-12)
    assert res.error_norm[-1] < 1e-2 * res.error_norm[0]


def test_package_layout_and_re_exports():
    """``pinrobust.simulation`` is a package; its names are re-exported where they always were."""
    import pinrobust.simulation as sim
    from pinrobust.simulation import BOUND_RTOL, VERDICTS, SimulationResult, simulate, theorem_verdict
    from pinrobust.simulation import result, run, verdict

    assert simulate is run.simulate is pr.simulate
    assert SimulationResult is result.SimulationResult is pr.SimulationResult
    assert BOUND_RTOL is result.BOUND_RTOL and BOUND_RTOL == 1e-6
    assert theorem_verdict is verdict.theorem_verdict and VERDICTS is verdict.VERDICTS
    assert set(sim.__all__) == {"simulate", "SimulationResult", "BOUND_RTOL", "theorem_verdict", "VERDICTS",
                                "MeasurementNoise", "RandomNoise", "SquareWaveNoise", "HidingNoise",
                                "HeavyNoise"}
    assert sim.RandomNoise is sim.noise.RandomNoise is pr.RandomNoise


def test_recorded_terms_are_the_controllers_last_step(ur5):
    """Row k holds the torque at (q[k], q̇[k], reference(t[k])) and that step's K1, |W| and ψ (controller.last)."""
    ref = reference_for(ur5)
    unc = pr.Uncertainty.from_scaling(ur5, (0.8, 1.25))
    law = pr.RobustTracking(ur5, SIGMA, OMEGA, 0.5, unc)
    plant = pr.UncertaintySet(ur5, mass=(0.9, 1.1), viscous=(0, 0.5), coulomb=(0, 0.2), disturbance=0.5).sample(1)
    res = pr.simulate(plant, law, ref, q0=start(ur5), duration=0.05, dt=DT, monitor_every=0, warn=False)
    rows = np.zeros((3, 6))
    for k in (0, 7, res.steps - 1):
        ref.sample_into(res.t[k], rows)
        u = law.torque(res.q[k], res.v[k], rows[0], rows[1], rows[2], res.t[k])
        np.testing.assert_array_equal(res.u[k], u)
        np.testing.assert_array_equal(res.k1[k], law.last.k1)
        np.testing.assert_array_equal(res.k2[k], u - law.last.k1)
        assert res.w_norm[k] == law.last.w_norm and res.psi[k] == law.last.psi
        np.testing.assert_array_equal(res.e[k], rows[0] - res.q[k])


def test_torque_limit_clips_and_terms_can_be_skipped(ur5):
    ref = reference_for(ur5, amplitude=0.8, frequency=1.0)
    ct = pr.ComputedTorque(ur5, SIGMA, OMEGA)
    res = pr.simulate(ur5, ct, ref, q0=start(ur5, 0.5), duration=0.05, dt=DT, torque_limit=5.0, record_terms=False)
    assert np.max(np.abs(res.u)) == 5.0  # saturated, and never beyond the limit
    assert np.all(np.isnan(res.k1)) and np.all(np.isnan(res.k2))


@pytest.mark.parametrize(
    "kwargs, rtol",
    [(dict(integrator="semi-implicit-euler"), 1e-2),  # O(dt), dt = 0.1 ms
     (dict(mode="zoh", control_rate=1000.0), 5e-2)],  # O(h), a 1 ms hold
)
def test_manifold_integrators_stay_on_the_manifold(kwargs, rtol):
    """Continuous joints with semi-implicit Euler and with zero-order hold (RK4): the (cos, sin) pairs stay unit
    vectors and the run agrees with continuous RK4 to the order of the step / hold."""
    kinova = pr.load_robot("kinova")
    x0 = kinova.coordinates_from_q(kinova.q0) + np.array([3.1, 0, 0, 3.1, 0, 0])
    ref = pr.Sinusoid(center=x0, amplitude=0.4, frequency=0.5)
    ct = pr.ComputedTorque(kinova, SIGMA, OMEGA)
    q0 = kinova.q_from_coordinates(x0 + 0.05)
    base = pr.simulate(kinova, ct, ref, q0=q0, duration=0.3, dt=1e-4)
    res = pr.simulate(kinova, ct, ref, q0=q0, duration=0.3, dt=1e-4, **kwargs)
    assert res.stopped is None and res.steps == base.steps
    for j in (j for j in kinova.model.joints[1:] if j.nq == 2):
        np.testing.assert_allclose(np.linalg.norm(res.q[:, j.idx_q : j.idx_q + 2], axis=1), 1.0, atol=1e-12)
    diff = np.max(np.abs(res.e - base.e))
    assert 0 < diff < rtol * np.max(np.abs(base.e)), diff
