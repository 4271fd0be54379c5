"""MuJoCo as the plant engine (pinrobust.simulation.mujoco_plant, simulate(..., plant_engine="mujoco")).

Two robots: the UR5 (example-robot-data, 6 joints, a URDF with fixed links MuJoCo fuses) and the
planar arm shipped in urdf/; the continuous-joint double pendulum for Pinocchio's (cos, sin)
coordinates. What is checked:

(a) MuJoCo's M(q), bias and forward dynamics of the perturbed plant equal Pinocchio's at random
    states (inertias, armature and viscous friction mapped);
(b) without model error the two plant engines give the same closed-loop trajectory, and the
    difference is negligible against the RK4 step's own error;
(c) with model error both keep the bound (2.24), verdict "held", and the monitor reads the same;
(d) the errors: unknown engine, mujoco missing, Coulomb friction, no URDF, a model that is not
    its URDF.
"""

from __future__ import annotations

import dataclasses
import sys

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr
from pinrobust.exceptions import InvalidParameterError, RobotLoadError
from pinrobust.simulation import mujoco_plant as mp

from conftest import assert_close

ROBOTS = ["ur5", "planar_2link"]


def _states(robot: pr.Robot, rng: np.random.Generator, n: int):
    """``n`` random states ``(q, v, tau)`` [rad, rad/s, N·m] within the joint limits (at most ±π)."""
    model = robot.model
    lo = np.maximum(model.lowerPositionLimit, -np.pi)
    hi = np.minimum(model.upperPositionLimit, np.pi)
    for _ in range(n):
        if robot.euclidean:
            q = rng.uniform(lo, hi)
        else:
            q = robot.q_from_coordinates(rng.uniform(-np.pi, np.pi, robot.nv))
        yield q, rng.normal(0.0, 1.0, robot.nv), rng.normal(0.0, 5.0, robot.nv)


def _plant_with_everything(robot: pr.Robot) -> pr.TruePlant:
    """A perturbed plant with rotor inertia (armature), viscous friction and an external torque."""
    plant = pr.perturb_inertia(robot, scale=(0.8, 1.4), seed=3)
    plant.robot.model.armature = np.linspace(0.01, 0.05, robot.nv)  # [kg·m²]
    return dataclasses.replace(plant, viscous=np.linspace(0.5, 1.5, robot.nv), disturbance_amplitude=np.full(
        robot.nv, 0.2), disturbance_frequency=1.5)


# -- (a) the dynamics ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ROBOTS + ["double_pendulum_continuous"])
def test_mujoco_dynamics_equal_pinocchio_at_random_states(robots, name, rng):
    robot = robots[name] if name in robots else pr.load_robot(name)
    plant = _plant_with_everything(robot)
    mj = mp.MujocoPlant(plant)
    model, data = plant.robot.model, plant.robot.create_data()
    # Both engines evaluate one rigid-body model in double precision by different recursions: the check at
    # load found ~1e-15 relative (measured: UR5 7.5e-16, planar arm 6.8e-16, double pendulum 5.9e-16).
    assert mj.agreement["M"] <= 1e-13 and mj.agreement["bias"] <= 1e-13, mj.agreement
    for q, v, tau in _states(robot, rng, 10):
        m_pin = pin.crba(model, data, q)
        m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
        scale = np.max(np.abs(m_pin))
        # 1e-12 of the largest entry: 1e3 × the rounding seen, for other BLAS / CPUs
        assert_close(mj.mass_matrix(q), m_pin, rtol=0.0, atol=1e-12 * scale, what=f"{name} M(q) (armature in)")
        b_pin = pin.rnea(model, data, q, v, np.zeros(robot.nv))
        assert_close(mj.bias(q, v), b_pin, rtol=0.0, atol=1e-12 * np.max(np.abs(b_pin)), what=f"{name} bias")
        # forward: M q̈ + N + F_v q̇ = tau (damping is MuJoCo's joint damping, D_ext is not in forward).
        # q̈ = M⁻¹(...) amplifies the 1e-15 by κ(M) (≤ ~1e3 on these arms): 1e-10 of the largest entry.
        a_pin = pin.aba(model, data, q, v, tau - plant.viscous * v)
        assert_close(mj.forward(q, v, tau), a_pin, rtol=0.0, atol=1e-10 * np.max(np.abs(a_pin)),
                     what=f"{name} forward dynamics")


def test_mujoco_model_has_no_constraint_and_the_plant_damping(ur5):
    # The URDF's joint limits would be constraints in MuJoCo, Pinocchio's plant has none: MuJoCo's are off,
    # and its damping/frictionloss are the plant's, not the URDF's <dynamics>.
    import mujoco

    plant = _plant_with_everything(ur5)
    m = mp.MujocoPlant(plant).model
    assert m.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    assert_close(m.dof_damping, plant.viscous, rtol=0.0, what="damping")
    assert_close(m.dof_armature, plant.robot.model.armature, rtol=0.0, what="armature")
    assert not np.any(m.dof_frictionloss)
    assert_close(m.opt.gravity, ur5.model.gravity.linear, rtol=0.0, what="gravity")


# -- (b) the closed loop without model error ---------------------------------------------------------------------------
def _reference(robot: pr.Robot):
    return pr.Sinusoid(center=robot.coordinates_from_q(robot.q0) + 0.2, amplitude=0.3, frequency=0.5)


def _start(robot: pr.Robot, offset: float) -> np.ndarray:
    """``q0`` [rad] ``offset`` from the robot's posture in every joint angle (continuous joints included)."""
    return robot.q_from_coordinates(robot.coordinates_from_q(robot.q0) + offset)


_THETAS: dict = {}


def _law(robot: pr.Robot, rate: float = 2500.0) -> pr.RobustTracking:
    """The robust law with the smallest θ a ``rate`` [Hz] step resolves (gain × h ≤ 0.5): an unresolved law
    chatters, and a chattering loop amplifies any rounding difference into a different trajectory."""
    unc = pr.Uncertainty.from_scaling(robot, (0.8, 1.4))
    key = (robot.name, rate)
    if key not in _THETAS:
        _THETAS[key] = pr.tune_theta(robot, rate, _reference(robot), unc).theta
    return pr.RobustTracking(robot, sigma=-4.0, omega=4.0, theta=_THETAS[key], uncertainty=unc, phi="cholesky")


@pytest.mark.parametrize("name", ROBOTS + ["double_pendulum_continuous"])
def test_engines_give_the_same_trajectory_without_model_error(robots, name):
    robot = robots[name] if name in robots else pr.load_robot(name)  # the last: RK4 on the manifold
    law, ref = _law(robot), _reference(robot)
    kw = dict(q0=_start(robot, 0.25), duration=0.6, dt=4e-4)
    pin_run = pr.simulate(robot, law, ref, **kw)
    mj_run = pr.simulate(robot, law, ref, plant_engine="mujoco", **kw)
    half = pr.simulate(robot, law, ref, **{**kw, "dt": 2e-4})
    # the result says which engine ran (summary, JSON and the one-line repr)
    assert (pin_run.plant_engine, mj_run.plant_engine) == ("pinocchio", "mujoco")
    assert mj_run.summary()["plant_engine"] == "mujoco" and "(mujoco)" in repr(mj_run)
    assert "(mujoco)" not in repr(pin_run)
    engines = np.max(np.abs(mj_run.q - pin_run.q))
    # The RK4 step's own error at dt, estimated by halving it (Richardson: the error at dt is ~16/15 of this).
    rk4 = np.max(np.abs(half.q[::2] - pin_run.q))
    # The same RK4 steps both engines, so they differ only by the dynamics' rounding (~1e-15 relative, (a))
    # carried by a resolved, stable loop over 1500 steps: measured 1.7e-16 rad (UR5), 1.1e-16 rad (planar arm),
    # 2.2e-16 (double pendulum). 1e-12 rad leaves 1e4 for other CPUs / BLAS. The RK4 step's own error is 3.4e-8 rad
    # (UR5) and 1.8e-7 rad (planar arm): the engines must agree 1e4 × inside it, so what is compared is the
    # dynamics, not the integrator.
    assert engines <= 1e-12, (engines, rk4)
    assert engines <= 1e-4 * rk4, (engines, rk4)
    # torques: measured 6.7e-16 / 9.1e-16 of the largest; 1e-12 as for q
    assert_close(mj_run.u, pin_run.u, rtol=0.0, atol=1e-12 * np.max(np.abs(pin_run.u)), what="torques")
    assert mj_run.verdict == pin_run.verdict == "held"


def test_engines_agree_with_friction_disturbance_and_zero_order_hold(robots):
    # Viscous friction as MuJoCo damping, D_ext(t) and the caller's disturbance as applied torque, the torque held
    # at 1 kHz: the same run on both engines (tolerance as above), and the monitor (which evaluates the Pinocchio
    # plant with all of D) reads the same along it.
    robot = robots["planar_2link"]
    plant = _plant_with_everything(robot)
    law, ref = _law(robot, 1000.0), _reference(robot)

    def push(t, q, v):
        return np.array([0.3 * np.cos(3.0 * t), -0.1])  # [N·m]

    kw = dict(q0=robot.q0 + 0.1, duration=0.5, dt=2e-4, mode="zoh", control_rate=1000.0, disturbance=push,
              monitor_every=5)
    pin_run = pr.simulate(plant, law, ref, **kw)
    mj_run = pr.simulate(plant, law, ref, plant_engine="mujoco", **kw)
    # measured 5.6e-17 rad and 7.8e-16 rad/s; 1e-12 / 1e-11 as in the test above (v: q's difference × the rates)
    assert np.max(np.abs(mj_run.q - pin_run.q)) <= 1e-12
    assert np.max(np.abs(mj_run.v - pin_run.v)) <= 1e-11
    assert mj_run.verdict == pin_run.verdict == "sampled"
    assert mj_run.assumptions_held == pin_run.assumptions_held


def test_mujoco_engine_with_semi_implicit_euler(robots):
    robot = robots["planar_2link"]
    law, ref = _law(robot, 5000.0), _reference(robot)  # θ for 2e-4 s: resolved with margin at 1e-4 s
    kw = dict(q0=robot.q0 + 0.1, duration=0.3, dt=1e-4, integrator="semi-implicit-euler")
    pin_run = pr.simulate(robot, law, ref, **kw)
    mj_run = pr.simulate(robot, law, ref, plant_engine="mujoco", **kw)
    assert np.max(np.abs(mj_run.q - pin_run.q)) <= 1e-12  # measured 1.1e-16 rad
    assert mj_run.verdict == pin_run.verdict


# -- (c) model error: the guarantee ----------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ROBOTS)
def test_bound_holds_on_the_mujoco_plant_with_model_error(robots, name):
    robot = robots[name]
    plant = pr.perturb_inertia(robot, scale=(0.8, 1.4), seed=0)
    unc = pr.Uncertainty.from_scaling(robot, (0.8, 1.4))
    ref = _reference(robot)
    theta = pr.tune_theta(robot, 2500.0, ref, unc).theta  # resolved by a 4e-4 s step (gain × dt ≤ 0.5)
    law = pr.RobustTracking(robot, sigma=-4.0, omega=4.0, theta=theta, uncertainty=unc, phi="cholesky")
    kw = dict(q0=robot.q0 + 0.25, duration=1.0, dt=4e-4, monitor_every=5)
    pin_run = pr.simulate(plant, law, ref, **kw)
    mj_run = pr.simulate(plant, law, ref, plant_engine="mujoco", **kw)
    assert mj_run.bound_held and mj_run.verdict == "held", mj_run.verdict
    assert pin_run.bound_held and pin_run.verdict == "held", pin_run.verdict
    assert mj_run.assumptions_held and pin_run.assumptions_held
    # the monitor evaluates the same Pinocchio plant at states that differ by ≤ 1e-12 rad (NaN: not monitored)
    for k in ("r_actual", "psi_actual", "psi_declared"):
        a, b = getattr(mj_run, k), getattr(pin_run, k)
        assert np.array_equal(np.isnan(a), np.isnan(b)) and np.any(~np.isnan(a)), k
        assert_close(a[~np.isnan(a)], b[~np.isnan(b)], rtol=1e-7, atol=1e-12, what=k)
    # measured: trajectories within 2.2e-16 rad (UR5) / 5.6e-17 rad (planar arm); 1e-12 as in (b)
    assert np.max(np.abs(mj_run.q - pin_run.q)) <= 1e-12


# -- (d) the errors ----------------------------------------------------------------------------------------------------
def test_unknown_engine_is_refused(robots):
    robot = robots["planar_2link"]
    with pytest.raises(InvalidParameterError, match=r"plant_engine must be one of 'pinocchio', 'mujoco'.*got 'bullet'"):
        pr.simulate(robot, _law(robot), _reference(robot), duration=0.01, plant_engine="bullet")


def test_missing_mujoco_says_how_to_install_it(robots, monkeypatch):
    robot = robots["planar_2link"]
    monkeypatch.setitem(sys.modules, "mujoco", None)  # `import mujoco` raises ImportError
    with pytest.raises(InvalidParameterError, match=r"plant_engine='mujoco' needs the mujoco package, which is not "
                                                    r"installed; in this checkout: pip install -e \"\.\[mujoco\]\""):
        pr.simulate(robot, _law(robot), _reference(robot), duration=0.01, plant_engine="mujoco")


def test_coulomb_friction_is_refused_not_dropped(robots):
    robot = robots["planar_2link"]
    plant = pr.TruePlant(robot, coulomb=[0.5, 0.0])
    with pytest.raises(InvalidParameterError, match=r"cannot represent the plant's Coulomb friction .*"
                                                    r"coulomb = \[0\.5, 0\.0\] N·m.*"
                                                    r"Expected coulomb = 0 with plant_engine='mujoco'"):
        pr.simulate(plant, _law(robot), _reference(robot), duration=0.01, plant_engine="mujoco")


def test_robot_without_urdf_is_refused(robots):
    robot = dataclasses.replace(robots["planar_2link"], urdf_path=None)
    with pytest.raises(RobotLoadError, match=r"was not built from a URDF file; plant_engine='mujoco' loads"):
        mp.MujocoPlant(robot)


def test_model_that_is_not_its_urdf_is_refused(robots):
    # A plant whose kinematics were changed after loading: MuJoCo reads the URDF, so M(q) differs and the
    # check at load refuses it instead of simulating another robot.
    plant = robots["ur5"].copy(name="ur5-moved-elbow")
    plant.model.jointPlacements[3].translation += np.array([0.0, 0.0, 0.05])  # [m]
    with pytest.raises(RobotLoadError, match=r"MuJoCo's mass matrix \(mj_fullM\) of 'ur5-moved-elbow' differs "
                                             r"from Pinocchio's CRBA by .* \(relative to its largest entry; "
                                             r"expected ≤ 1e-09\)"):
        mp.MujocoPlant(plant)


def test_mujoco_own_rk4_is_the_zero_order_hold_stepper(robots):
    # The design choice, checked: MuJoCo's own RK4 (mj_step, mjINT_RK4) holds qfrc_applied over its step, so it
    # is exactly pinrobust's zero-order hold at one torque per step on the MuJoCo engine (measured 1.1e-16 rad);
    # pinrobust's continuous mode, which re-evaluates the controller at the RK4 stages, is what mj_step cannot do.
    import mujoco

    robot = robots["planar_2link"]
    law, ref, dt = _law(robot, 5000.0), _reference(robot), 2e-4
    run = pr.simulate(robot, law, ref, q0=robot.q0 + 0.1, duration=0.3, dt=dt, mode="zoh", control_rate=1 / dt,
                      plant_engine="mujoco")
    plant = mp.MujocoPlant(robot)
    m, d = plant.model, plant.data
    m.opt.integrator, m.opt.timestep = mujoco.mjtIntegrator.mjINT_RK4, dt
    d.qpos[:], d.qvel[:] = robot.q0 + 0.1, 0.0
    q = np.empty_like(run.q)
    for k in range(len(q)):
        q[k] = d.qpos
        d.qfrc_applied[:] = law.torque(d.qpos.copy(), d.qvel.copy(), *ref(k * dt), k * dt)
        mujoco.mj_step(m, d)
    assert np.max(np.abs(q - run.q)) <= 1e-12  # as in (b): the same arithmetic, rounding only


# -- the command line ----------------------------------------------------------------------------------------------
def _cli_run(capsys, *extra: str) -> dict:
    import json

    from pinrobust import cli

    args = ["simulate", "--robot", "planar_2link", "--scale", "0.8", "1.3", "--duration", "0.2", "--json", *extra]
    assert cli.main(args) == 0, capsys.readouterr().err
    return json.loads(capsys.readouterr().out)


def test_cli_plant_engine_mujoco_gives_the_pinocchio_run(capsys):
    pin_summary = _cli_run(capsys)
    mj_summary = _cli_run(capsys, "--plant-engine", "mujoco")
    for key in ("max_error", "ultimate_error", "ultimate_bound", "max_r_actual"):
        assert mj_summary[key] == pytest.approx(pin_summary[key], rel=1e-9, abs=1e-15), key  # (b): ~1e-16 rad
    for key in ("verdict", "bound_held", "assumptions_held"):
        assert mj_summary[key] == pin_summary[key], key


def test_cli_plant_engine_mujoco_without_mujoco_is_one_line(capsys, monkeypatch):
    from pinrobust import cli

    monkeypatch.setitem(sys.modules, "mujoco", None)  # importlib.util.find_spec("mujoco") is then None
    assert cli.main(["simulate", "--robot", "planar_2link", "--duration", "0.05", "--plant-engine", "mujoco"]) == 2
    err = capsys.readouterr().err
    assert 'this option needs mujoco, which is not installed; in this checkout: pip install -e ".[mujoco]"' in err
