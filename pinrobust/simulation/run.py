"""Fixed-step simulation of a true plant under a controller, with the guarantee checked: :func:`simulate`.

The plant ``M(q) q̈ + N(q, q̇) + D = u`` is integrated with Pinocchio's ABA
(or MuJoCo's forward dynamics, ``plant_engine="mujoco"``: :mod:`.mujoco_plant`).
Two modes:

* ``"continuous"``: the controller is evaluated at every integrator stage, as
  the continuous-time theory assumes; this is the mode that checks Theorem 2.1.
* ``"zoh"``: zero-order hold, the torque is computed every control period
  ``1/control_rate`` (an integer multiple of ``dt``) and held, as on hardware.

Spec §8: the law is stiff. A step that does not resolve its boundary-layer gain
produces errors that break the bound for numerical reasons, so the simulator
tracks ``gain × h`` along the run and reports a run that did not resolve the
law as *inconclusive* rather than as a held or violated bound.

Here: :func:`simulate`, :func:`_run_steps` (the loop), :func:`_bounds` (the
guarantee along the recorded times) and :func:`_warn_unresolved`. The argument
checks are in :mod:`.arguments`, the torque limit and the integrator steps in
:mod:`.stepping`, the record arrays in :mod:`.recorder`.
"""

from __future__ import annotations

import logging
import math
import warnings
from typing import Callable, Optional

import numpy as np
import pinocchio as pin

from ..controllers import SAFE_GAIN_STEP, RobustLaw, RobustTracking, TrackingController
from ..error_functions import JointSpaceError
from ..exceptions import PinrobustError, StiffnessWarning
from ..guarantee import Guarantee, modal_norm
from ..robot.checks import full_mass_matrix
from ..references import Reference
from ..robot import Robot
from ..uncertainty import AssumptionMonitor, TruePlant
from .arguments import Disturbance, _check_arguments, _Run
from .mujoco_plant import MujocoPlant, check_plant_engine
from .noise import MeasurementNoise
from .recorder import _Recorder
from .result import SimulationResult, exact_bound_applies
from .stepping import Step, Torque, TorqueLimit, _euler_stepper, _limited_torque, _ReferenceSample, _rk4_stepper, torque_limits

__all__ = ["simulate"]

#: The logger of the module this one was split from (handlers configured by that name keep working).
logger = logging.getLogger("pinrobust.simulation")


def _run_steps(
    run: _Run,
    controller: TrackingController,
    torque: Torque,
    reference: Reference,
    step: Step,
    recorder: _Recorder,
    monitor: Optional[AssumptionMonitor],
    record_terms: bool,
    check_gain: bool,
    progress: Optional[Callable[[int, int], None]],
) -> tuple[int, Optional[str], Optional[PinrobustError]]:
    """The loop: torque, record, monitor and one integrator step per step ``dt``.

    With measurement noise (``run.velocity_noise``, ``run.position_noise``; ZOH only), the controller is fed
    ``(q_k + δ_k, q̇_k + n_k)`` at each sample (``q_k ⊕ δ_k`` by ``pin.integrate`` on a non-Euclidean configuration)
    and ``n_k``, ``δ_k`` are recorded.

    Returns the steps done, why the run stopped early (``None`` if it ran to the
    end) and the package error that stopped it (``None`` if none did).
    """
    q, v, dt, steps, n_hold, h = run.q, run.v, run.dt, run.steps, run.n_hold, run.h
    cont, gain_every, monitor_every = run.continuous, run.gain_every, run.monitor_every
    vel_noise, pos_noise, noisy = run.velocity_noise, run.position_noise, run.noisy
    model, euclidean = run.plant.model, run.plant.euclidean
    last = controller.last  # the terms of the last control step (StepTerms)
    record, gain_rec, mon_rec = recorder.record, recorder.gain, recorder.mon
    n_held, d_held = np.zeros(run.plant.nv), np.zeros(run.plant.nv)
    # reference samples at t and t + dt (the two swap after each step)
    ref0, ref1 = _ReferenceSample(controller.m), _ReferenceSample(controller.m)
    reference.sample_into(0.0, ref0.rows)
    u_held = np.zeros(run.plant.nv)
    k1_held = np.full(run.plant.nv, np.nan)
    w_held = psi_held = 0.0
    stopped, stop_error = None, None
    k_done = 0
    progress_every = max(1, steps // 200)
    try:
        for k in range(steps):
            t = k * dt
            # -- torque at the start of the step (controller at the state at t)
            if cont or k % n_hold == 0:
                if not noisy:
                    u_held = torque(q, v, ref0.yd, ref0.yd_dot, ref0.yd_ddot, t)
                else:
                    if vel_noise is not None:
                        n_held = vel_noise(t, q, v)
                    q_meas = q
                    if pos_noise is not None:
                        d_held = pos_noise(t, q, v)
                        q_meas = q + d_held if euclidean else pin.integrate(model, q, d_held)
                    u_held = torque(q_meas, v + n_held, ref0.yd, ref0.yd_dot, ref0.yd_ddot, t)
                if record_terms:
                    k1_held = last.k1.copy()
                w_held, psi_held = last.w_norm, last.psi
                if check_gain and (k // n_hold) % gain_every == 0:
                    gain_rec[k] = controller.boundary_layer_gain() * h
            # -- record the state at t
            record(k, q, v, u_held, ref0, k1_held, w_held, psi_held)
            if noisy:
                recorder.record_noise(k, n_held, d_held)
            if monitor is not None and k % monitor_every == 0:
                smp = monitor.sample(q, v, t)
                mon_rec[k] = (smp.r, smp.psi, smp.psi_declared, smp.lam_lo, smp.lam_hi)
            # -- integrate one step
            q, ok = step(q, v, t, u_held, ref1)
            ref0, ref1 = ref1, ref0
            k_done = k + 1
            if progress is not None and (k_done % progress_every == 0 or k_done == steps):
                progress(k_done, steps)
            if not ok:
                stopped = f"state diverged (non-finite) at t = {t + dt:.6g} s"
                break
    except PinrobustError as err:
        stop_error = err
        stopped = f"{type(err).__name__} at t = {k_done * dt:.6g} s: {err}"
        logger.warning("simulation stopped: %s", stopped)
    return k_done, stopped, stop_error


def _bounds(controller: TrackingController, rec: dict[str, np.ndarray], robust: bool, h=None, limits=None,
            reference=None, run: Optional[_Run] = None) -> dict:
    """The guarantee along the recorded times ``rec["t"]`` [s], from the modal norm of the first recorded error.

    Returns the :class:`SimulationResult` fields ``guarantee`` (``None`` without
    one), ``bound`` (2.24), ``component_bound`` (Remark 3.2), ``exact_bound``
    (2.25) and ``r0`` (``nan`` for controllers without a guarantee); for the sampled law ``certificate`` and
    ``why_no_certificate`` (:func:`_certificate`).
    """
    m = controller.m
    guarantee = None
    theta = controller.theta  # ones for controllers without a modal scaling
    tt = rec["t"]
    if len(tt):
        v_start = modal_norm(rec["e"][0], rec["e_dot"][0], controller.sigma, controller.omega, theta)
    else:
        v_start = 0.0
    if robust:
        guarantee = Guarantee(controller.sigma, controller.omega, controller.theta, controller.gamma, float(v_start))
        bound = guarantee.bound(tt)
        comp = guarantee.component_bounds(tt) if len(tt) else np.zeros((0, m))
    else:
        bound = np.full(len(tt), np.nan)
        comp = np.full((len(tt), m), np.nan)
    exact = Guarantee(controller.sigma, controller.omega, theta, 1.0, float(v_start)).exact_bound(tt)
    r0 = controller.uncertainty.r0 if isinstance(controller, RobustLaw) else math.nan
    certificate, why = _certificate(controller, rec, h, limits, reference, run)
    per_joint, torque = None, None
    if certificate is not None:
        comp = certificate.bound(tt, rec["e"][0])
        torque = certificate.torque_bound()
        per_joint = _per_joint(controller, certificate, run)
        if per_joint is not None:  # Theorem 3 from the start (sample 0 is in Theorem 2's box: admitted)
            comp = np.minimum(comp, per_joint.envelope(tt, _start_Z(per_joint, controller, rec), rec["e"][0]))
            torque = per_joint.run_torque_bound(_start_Z(per_joint, controller, rec))
        bound = np.linalg.norm(comp, axis=1)
    return {"guarantee": guarantee, "bound": bound, "component_bound": comp, "exact_bound": exact, "r0": r0,
            "certificate": certificate, "why_no_certificate": why, "per_joint": per_joint, "torque_bound": torque}


def _per_joint(controller, cert, run: Optional[_Run] = None, log: bool = True):
    """The law's proven Theorem 3 when it refines ``cert`` (:meth:`SampledRobustTracking.certify_per_joint`) and covers
    the run: a plant of the scaling set its A6 is proven over, with no friction or external torque (else ``None``,
    and the run is checked against Theorem 2's bounds alone; the reason is logged)."""
    pj = getattr(controller, "per_joint", None)
    if pj is None or pj.certificate is not cert or not pj.proven:
        return None
    why = _per_joint_uncovered(controller, run)
    if why:
        if log:
            logger.warning("Theorem 3's per-joint bounds do not cover this run (%s): Theorem 2's bounds only", why)
        return None
    return pj


def _per_joint_uncovered(controller, run: Optional[_Run]) -> str:
    """Why Theorem 3's A6 does not cover ``run``'s plant ("" when it does)."""
    from ..per_joint_tube import plant_outside_set

    if run is None:
        return "the run's plant is not known"
    if run.disturbance is not None:
        return "the plant has friction or an external torque, which A6 assumes away"
    return plant_outside_set(controller.robot, run.plant, controller.uncertainty)


def _start_norms(controller, rec) -> tuple[float, float]:
    """``(|L_0ᵀs_0|, |L_0ᵀe_0|)`` of the run's first recorded state (``L_0``: Cholesky factor of ``M̂(q_0)``)."""
    L = np.linalg.cholesky(full_mass_matrix(controller.robot.model, controller.robot.model.createData(), rec["q"][0]))
    e0, s0 = rec["e"][0], rec["e_dot"][0] - controller.sigma * rec["e"][0]
    return float(np.linalg.norm(L.T @ s0)), float(np.linalg.norm(L.T @ e0))


def _start_Z(pj, controller, rec) -> float:
    """Theorem 3's ``Z̄_0 = |L_0ᵀs_0| + (h + θ)T_w`` of the run's first recorded state."""
    return pj.start_Z(_start_norms(controller, rec)[0])


def _certificate(controller: TrackingController, rec: dict[str, np.ndarray], h: float, limits=None, reference=None,
                 run: Optional[_Run] = None):
    """The sampled law's certificate when it covers this run, and why not (``(cert, "")`` or ``(None, why)``; a law
    without a certificate: ``(None, "")``). It covers a ZOH run at its period (``h``, ``None`` for a continuous run)
    and layer, of the reference it was proven for and within its span, whose measurement noise is within its bounds,
    whose start ``(|L_0ᵀs_0|, |L_0ᵀe_0|, e_0)`` it admits and, with torque ``limits`` [N·m] (a saturating plant),
    whose torque bound stays within them. The reason is logged once and kept in the result (``why_no_certificate``)."""
    cert = getattr(controller, "certificate", None)
    if cert is None or not len(rec["t"]):
        return None, ""
    why = _uncovered(cert, controller, rec, h, limits, reference, run)
    if why:
        logger.warning("the sampled law's certificate %s: no bound", why)
        return None, why
    return cert, ""


def _uncovered(cert, controller, rec: dict[str, np.ndarray], h: float, limits, reference, run=None) -> str:
    """Why ``cert`` does not cover this run ("" when it does), as the end of a sentence that starts "the sampled law's
    certificate"."""
    if cert.reference is not None and reference is not cert.reference:
        return ("was proven for another reference (its tube follows that one); certify the law for this reference")
    if h is None or abs(h - cert.period) > 1e-12 * cert.period:
        return f"is for a {cert.period:g} s ZOH loop; this run's control period is {h}"
    layer = getattr(controller, "layer", 0.0)
    if abs(cert.layer - layer) > 1e-12 * (cert.period + cert.layer):
        return f"is for a boundary layer θ = {cert.layer:g} s; the law's is {layer:g} s"
    if not cert.holds:
        return f"does not apply ({getattr(controller, 'why_not_certified', '') or ', '.join(cert.failed)})"
    excess = cert.noise_excess(rec.get("velocity_noise"), rec.get("position_noise"))
    if excess:
        return f"{excess} (certify with velocity_noise=, position_noise=)"
    if rec["t"][-1] > cert.constants.span:
        return f"covers t ∈ [0, {cert.constants.span:g}] s; this run lasts {rec['t'][-1]:g} s"
    if not cert.admits(rec["e"][0], *_start_norms(controller, rec)):
        none = getattr(controller, "why_not_certified", "")
        return ("does not admit this run's initial state (outside its box, or the tube condition TC∞ fails: |e(0)| or "
                "the bound too large for the tube)" + (f"; it admits no start at all: {none}" if none else ""))
    excess = "" if limits is None else cert.torque_excess(limits)
    pj = _per_joint(controller, cert, run, log=False) if excess else None
    if excess and pj is not None:  # Theorem 3's torque bound is lower; it decides when it is proven
        excess = cert.torque_excess(limits, tau=pj.run_torque_bound(_start_Z(pj, controller, rec)))
    if excess:
        return f"{excess}: the loop may saturate, which no certificate covers"
    return ""


def _warn_unresolved(result: SimulationResult, h: float) -> None:
    """The :class:`StiffnessWarning` of a run that did not resolve the law (control period ``h`` [s])."""
    warnings.warn(
        f"the run did not resolve the law: max gain × h = {result.max_gain_step:.3g} > "
        f"{SAFE_GAIN_STEP} (h = {h:.3g} s). Its error says nothing about Theorem 2.1 "
        f"(docs/guarantee.md, stiffness); shorten dt / raise the control rate, or raise theta (pinrobust.tune_theta)",
        StiffnessWarning,
        stacklevel=3,  # the caller of simulate
    )


# -- the entry point -------------------------------------------------------------------------------------------------
def simulate(
    plant: Robot | TruePlant,
    controller: TrackingController,
    reference: Reference,
    q0: Optional[np.ndarray] = None,
    v0: Optional[np.ndarray] = None,
    duration: float = 3.0,
    dt: float = 2e-4,
    mode: str = "continuous",
    control_rate: Optional[float] = None,
    integrator: str = "rk4",
    disturbance: Optional[Disturbance] = None,
    monitor_every: int = 1,
    gain_every: int = 50,
    record_terms: bool = True,
    warn: bool = True,
    torque_limit: TorqueLimit = None,
    progress: Optional[Callable[[int, int], None]] = None,
    plant_engine: str = "pinocchio",
    velocity_noise: Optional[MeasurementNoise] = None,
    position_noise: Optional[MeasurementNoise] = None,
) -> SimulationResult:
    """Simulate ``plant`` under ``controller`` tracking ``reference``.

    Args:
        plant: The true plant: a :class:`~pinrobust.TruePlant` (from
            :func:`pinrobust.perturb_inertia` or :meth:`pinrobust.UncertaintySet.sample`;
            its inertias, friction and disturbance are used), or a :class:`~pinrobust.Robot`
            (the model itself as the plant, no friction).
        controller: A controller built on the nominal model.
        reference: ``t ↦ (yd, ẏd, ÿd)``.
        q0: Initial configuration (default: the reference at ``t = 0``).
        v0: Initial velocity [rad/s] (default zero).
        duration: Simulated time [s].
        dt: Integration step [s].
        mode: ``"continuous"`` (controller at every stage) or ``"zoh"``.
        control_rate: Control rate [Hz] for ``"zoh"``; ``1/control_rate`` must be a
            multiple of ``dt``.
        integrator: ``"rk4"`` or ``"semi-implicit-euler"``.
        disturbance: ``D(t, q, v)`` [N·m] added to the plant's bias torque.
        monitor_every: Run the assumption monitor every this many steps (0: never).
        gain_every: Evaluate ``gain × h`` every this many steps (0: never).
        record_terms: Record ``K1``/``K2`` separately (one extra RNEA per step for Φ = I).
        warn: Emit a :class:`StiffnessWarning` when the run does not resolve the law.
        torque_limit: Actuator saturation applied to every torque the plant gets:
            ``None`` (none), ``"effort"`` (the model's URDF effort limits) or a
            bound per joint [N·m]. The theorem does not cover a saturated loop;
            this is for comparing controllers under one torque budget.
        progress: Called as ``progress(steps_done, steps_total)`` about 200 times
            over the run (e.g. to drive a progress bar).
        plant_engine: Whose forward dynamics integrate the plant: ``"pinocchio"`` (ABA) or
            ``"mujoco"`` (``mj_forward`` on the plant's URDF with its inertias, viscous friction as
            joint damping and armature, checked against Pinocchio's at load; pinrobust's own RK4 /
            Euler steps it, so modes and verdicts mean the same). See
            :mod:`pinrobust.simulation.mujoco_plant`; needs ``pip install -e ".[mujoco]"``.
        velocity_noise: ``n(t, q, v) -> n_k`` [rad/s], the velocity measurement error at each control sample
            (``mode="zoh"`` only): the controller is fed ``(q_k, q̇_k + n_k)``, positions exact, and ``n_k`` is
            recorded (``result.velocity_noise``). Models in :mod:`pinrobust.simulation.noise`. The sampled law's
            certificate covers the run only if it allows ``|n_k|`` at every sample (``certify(velocity_noise=)``).
        position_noise: ``δ(t, q, v) -> δ_k`` [rad], the position measurement error at each control sample
            (``mode="zoh"`` only): the controller is fed ``q_k + δ_k`` (with ``velocity_noise`` too, both), and
            ``δ_k`` is recorded (``result.position_noise``); the same models serve, their bound in rad. Covered by a
            certificate that allows ``|δ_k|`` at every sample (``certify(position_noise=)``).

    Returns:
        The :class:`SimulationResult`.

    Raises:
        InvalidParameterError: a ``dt``, ``duration`` or ``control_rate`` that is not a
            finite number > 0; an unknown ``integrator``, ``mode`` or ``plant_engine``
            (``"mujoco"``: mujoco not installed, or a plant with Coulomb friction); ``control_rate``
            missing with ``"zoh"``, given with ``"continuous"``, or whose period is not an
            integer multiple of ``dt``;
            a ``plant``, ``controller``, ``reference`` or ``disturbance`` of the wrong
            kind; ``monitor_every`` or ``gain_every`` not an integer ≥ 0; a plant whose
            configuration or dof differ from the controller model's; a reference whose
            size is not the controller error's, or whose ``reference(0.0)`` raises (a
            package error is re-raised as it is) or is not a tuple of three vectors; a
            ``q0``, ``v0``, ``reference(0.0)`` vector or ``disturbance(0, q0, v0)`` output
            that is not numbers; a ``q0`` whose continuous joints' ``(cos, sin)`` pairs
            are not of unit norm; a run shorter than one step, or whose record would
            exceed :data:`~pinrobust.simulation.arguments.MAX_RECORD_BYTES`; a
            ``torque_limit`` that is not ``None``, ``"effort"`` or finite bounds > 0; a ``velocity_noise`` or
            ``position_noise`` that is not callable, or given with ``mode="continuous"``.
        RobotLoadError: ``plant_engine="mujoco"`` and MuJoCo cannot load the plant's URDF, or its
            ``M(q)`` and bias differ from Pinocchio's (:class:`~pinrobust.simulation.mujoco_plant.MujocoPlant`).
        ShapeError: a ``q0``, ``v0``, ``reference(0.0)`` vector, ``disturbance(0, q0, v0)``
            output or ``torque_limit`` of the wrong shape.
        NonFiniteError: one of those vectors (but ``torque_limit``) with NaN or infinite entries.

    Note:
        A package error raised during the run (e.g. a singular error Jacobian, a
        non-finite disturbance) does not propagate: the run stops there, with the
        reason in ``result.stopped`` and the error in ``result.stop_error``. An
        exception from the caller's ``disturbance``, ``reference`` or ``progress``
        that is not a package error propagates.
    """
    engine = check_plant_engine(plant_engine)
    run = _check_arguments(plant, controller, reference, q0, v0, duration, dt, mode, control_rate, integrator,
                           disturbance, monitor_every, gain_every, velocity_noise, position_noise)
    step_run, aba = run, pin.aba  # what the plant's integrator steps, and with whose forward dynamics
    if engine == "mujoco":
        mujoco_plant = MujocoPlant(plant)
        step_run, aba = mujoco_plant.stepping_run(plant, run, disturbance), mujoco_plant.aba
    robust = isinstance(controller, RobustTracking)  # the continuous law: Theorem 2.1 and its stiffness check
    monitor = None
    if run.monitor_every and isinstance(controller, RobustLaw):  # any law told declared bounds
        monitor = AssumptionMonitor(controller.robot, run.plant, controller.phi, controller.uncertainty,
                                    run.disturbance)
    torque = _limited_torque(controller, run.plant, torque_limit)
    limits = torque_limits(run.plant, torque_limit)
    joint = isinstance(controller.error, JointSpaceError) and run.plant.euclidean
    recorder = _Recorder(run.steps, run.plant.nq, run.plant.nv, controller.m, controller.error, joint,
                         noise=(run.velocity_noise is not None, run.position_noise is not None))
    step = (_rk4_stepper if integrator == "rk4" else _euler_stepper)(step_run, torque, reference, controller.m, aba)
    k_done, stopped, stop_error = _run_steps(run, controller, torque, reference, step, recorder, monitor,
                                             record_terms, bool(run.gain_every and robust), progress)
    rec = recorder.arrays(k_done, run.dt)
    result = SimulationResult(
        **rec, **_bounds(controller, rec, robust, None if run.continuous else run.h, limits, reference, run), mode=mode, dt=run.dt, control_period=run.h, integrator=integrator,
        controller=repr(controller), plant=run.plant.name, stopped=stopped, stop_error=stop_error, plant_engine=engine,
        error_function=controller.error,
        exact_bound_applies=exact_bound_applies(controller, run.plant, run.disturbance is not None,
                                                run.continuous),
    )
    if warn and robust and result.gain_evaluated and not result.resolved:
        _warn_unresolved(result, run.h)
    return result
