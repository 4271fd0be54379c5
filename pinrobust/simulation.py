"""Fixed-step simulation of a true plant under a controller, with the guarantee checked.

The plant ``M(q) q̈ + N(q, q̇) + D(t) = u`` is integrated with Pinocchio's ABA.
Two modes:

* ``"continuous"``: the controller is evaluated at every integrator stage, as
  the continuous-time theory assumes; this is the mode that checks Theorem 2.1.
* ``"zoh"``: zero-order hold, the torque is computed every control period
  ``1/control_rate`` (an integer multiple of ``dt``) and held, as on hardware.

Spec §8: the law is stiff. A step that does not resolve its boundary-layer gain
produces errors that break the bound for numerical reasons, so the simulator
tracks ``gain × h`` along the run and reports a run that did not resolve the
law as *inconclusive* rather than as a held or violated bound.
"""

from __future__ import annotations

import logging
import math
import warnings
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np
import pinocchio as pin

from . import _integrate as _I
from .controllers import SAFE_GAIN_STEP, RobustTracking, TrackingController
from . import _kernel as _K
from .error_functions import JointSpaceError
from .exceptions import InvalidParameterError, PinrobustError, StiffnessWarning
from ._validation import broadcast_parameter, check_vector, count, positive_number
from .guarantee import Guarantee, modal_norm
from .uncertainty.monitor import RTOL as MONITOR_RTOL
from .uncertainty import AssumptionMonitor, TruePlant
from .references import Reference
from .robot import Robot

__all__ = ["simulate", "SimulationResult", "BOUND_RTOL", "theorem_verdict", "VERDICTS"]

logger = logging.getLogger(__name__)

#: Relative slack when comparing ``|e(t)|`` with a bound: RK4 at the steps the
#: simulator accepts has a local error far below 1e-6 of the bounds checked.
BOUND_RTOL = 1e-6

Disturbance = Callable[[float, np.ndarray, np.ndarray], np.ndarray]

#: Largest record a run may allocate [bytes]: a longer run is refused up front
#: instead of failing with a MemoryError (or swapping) part-way.
MAX_RECORD_BYTES = 2 * 1024**3

#: Every word :func:`theorem_verdict` can return, with what it means.
VERDICTS = {
    "held": "a continuous-mode run that reached its end, resolved the law (gain × h evaluated and safe), "
            "had its declared bounds confirmed by the monitor, and stayed within (2.24) at every step",
    "violated": "a resolved continuous-mode run whose declared bounds the monitor confirmed, and whose "
                "|e(t)| exceeded (2.24) (reported even when the run stopped later: the violation is real)",
    "stopped": "the run stopped before its end (divergence, a singular D1E0, a non-finite reference...): "
               "no claim that the bound held",
    "unchecked": "the stiffness check (gain_every=0) or the assumption monitor (monitor_every=0) was off, "
                 "so nothing says the run tested the theorem",
    "unresolved": "the step did not resolve the boundary layer (gain × h > SAFE_GAIN_STEP): the error is a "
                  "numerical artefact, not a test of the theorem (spec §8)",
    "n/a": "no guarantee: the controller has none, or the monitor found the declared bounds false for this plant",
    "sampled": "zero-order hold: the continuous theorem does not cover the sampled loop (spec §8)",
}


def theorem_verdict(
    *,
    guaranteed: bool,
    sampled: bool,
    stopped: bool,
    gain_evaluated: bool,
    resolved: bool,
    monitored: bool,
    assumptions_held: bool,
    bound_held: bool,
) -> str:
    """The one rule that turns a run's checks into its Theorem 2.1 verdict (see :data:`VERDICTS`).

    ``held`` needs every check evaluated, not assumed: the run reached its end, the
    stiffness check ran and passed, the monitor ran and confirmed the declared bounds,
    and ``|e(t)| ≤ (2.24)`` at every recorded step. A violation on a resolved,
    confirmed run is reported as ``violated`` even if the run stopped afterwards.
    """
    if not guaranteed:
        return "n/a"
    if sampled:
        return "sampled"
    if gain_evaluated and resolved and monitored and assumptions_held and not bound_held:
        return "violated"
    if stopped:
        return "stopped"
    if not gain_evaluated:
        return "unchecked"
    if not resolved:
        return "unresolved"
    if not monitored:
        return "unchecked"
    if not assumptions_held:
        return "n/a"
    return "held" if bound_held else "violated"


def _json_value(x):
    """A summary value as strict JSON allows it: non-finite floats become ``None``."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


class _CheckedDisturbance:
    """``D(t, q, v)`` with its output checked: shape ``(nv,)``, finite (a package error otherwise)."""

    def __init__(self, parts: tuple, nv: int):
        self.parts, self.nv = parts, nv

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        total = None
        for f in self.parts:
            d = check_vector("disturbance(t, q, v) output [N·m]", f(t, q, v), self.nv)
            total = d if total is None else total + d
        return total


@dataclass
class SimulationResult:
    """Time series and summaries of one simulated run.

    Arrays have one row per recorded integrator step (``t[k]`` is the start of
    the step; ``u[k]`` the torque applied over its first stage).

    Attributes:
        t: Times [s], shape ``(T,)``.
        q, v: Plant configuration and velocity, ``(T, nq)``, ``(T, nv)``.
        e, e_dot: Tracking error and its rate, ``(T, m)``.
        u, k1, k2: Torque and its two terms [N·m], ``(T, nv)``.
        w_norm: ``|W|`` (3.28), ``(T,)``; saturation above 1.
        psi: ``ψ`` (3.24), ``(T,)``.
        bound: (2.24) at ``t`` (``nan`` for controllers without a guarantee).
        exact_bound: (2.25) at ``t`` (valid with no model error).
        component_bound: Remark 3.2 per-component bounds, ``(T, m)``.
        gain_step: ``λ_max(G) × h`` where evaluated (``nan`` elsewhere), ``(T,)``.
        r_actual, psi_actual, psi_declared: Assumption monitor along the run.
        stopped: Why the run stopped early (``None`` if it ran to the end); the
            arrays hold the steps before the stop.
        stop_error: The package exception that stopped it (e.g.
            :class:`~pinrobust.SingularErrorJacobianError`, with ``q`` and the
            condition number), or ``None``.
        mode, dt, control_period, integrator: How it was run.
        guarantee: The :class:`~pinrobust.guarantee.Guarantee` of the run, or ``None``.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    e: np.ndarray
    e_dot: np.ndarray
    u: np.ndarray
    k1: np.ndarray
    k2: np.ndarray
    w_norm: np.ndarray
    psi: np.ndarray
    bound: np.ndarray
    exact_bound: np.ndarray
    component_bound: np.ndarray
    gain_step: np.ndarray
    r_actual: np.ndarray
    psi_actual: np.ndarray
    psi_declared: np.ndarray
    r0: float
    mode: str
    dt: float
    control_period: float
    integrator: str
    guarantee: Optional[Guarantee]
    controller: str = ""
    plant: str = ""
    tail_fraction: float = 1.0 / 3.0
    stopped: Optional[str] = None
    stop_error: Optional[Exception] = None
    error_function: Optional[object] = None

    @property
    def joint_space(self) -> bool:
        """The tracked error was the joint-space one (``e = yd − q``)."""
        return self.error_function is None or isinstance(self.error_function, JointSpaceError)

    # -- summaries -------------------------------------------------------------
    @property
    def error_norm(self) -> np.ndarray:
        """``|e(t)|`` (Euclidean norm), shape ``(T,)``."""
        return np.linalg.norm(self.e, axis=1)

    @property
    def steps(self) -> int:
        """Number of recorded steps (fewer than asked when the run :attr:`stopped`)."""
        return len(self.t)

    @property
    def _tail(self) -> slice:
        start = int(len(self.t) * (1.0 - self.tail_fraction))
        return slice(min(start, max(len(self.t) - 1, 0)), None)

    @property
    def max_error(self) -> float:
        """``max_t |e(t)|`` (``nan`` when nothing was recorded)."""
        return float(np.max(self.error_norm)) if self.steps else math.nan

    @property
    def ultimate_error(self) -> float:
        """``max |e|`` over the last :attr:`tail_fraction` of the run (``nan`` when nothing was recorded)."""
        return float(np.max(self.error_norm[self._tail])) if self.steps else math.nan

    @property
    def ultimate_bound(self) -> float:
        """The guaranteed ultimate error ``δ_E + δ_H`` (``nan`` without a guarantee)."""
        return self.guarantee.ultimate if self.guarantee is not None else math.nan

    @property
    def max_ratio(self) -> float:
        """``max_t |e(t)| / bound(t)`` (≤ 1 when the bound held; ``nan`` without a bound)."""
        if not self.steps or not np.all(np.isfinite(self.bound)):
            return math.nan
        return float(np.max(self.error_norm / self.bound))

    @property
    def bound_held(self) -> bool:
        """``|e(t)| ≤ (2.24)`` at every recorded step (within :data:`BOUND_RTOL`); False when nothing was recorded."""
        if not self.steps or not np.all(np.isfinite(self.bound)):
            return False
        return bool(np.all(self.error_norm <= self.bound * (1.0 + BOUND_RTOL)))

    @property
    def max_component_ratio(self) -> float:
        """``max_{t,i} |e_i(t)| / (θ_i |v(t)|-bound)`` (Remark 3.2; ≤ 1 when held)."""
        if not self.steps or not np.all(np.isfinite(self.component_bound)):
            return math.nan
        return float(np.max(np.abs(self.e) / self.component_bound))

    @property
    def component_bound_held(self) -> bool:
        """``|e_i(t)| ≤ θ_i |v(t)|``-bound (Remark 3.2) for every component and recorded step."""
        ratio = self.max_component_ratio
        return math.isfinite(ratio) and ratio <= 1.0 + BOUND_RTOL

    @property
    def exact_bound_held(self) -> bool:
        """``|e(t)| ≤ (2.25)`` at every recorded step (meaningful with an exact model)."""
        return self.steps > 0 and bool(np.all(self.error_norm <= self.exact_bound * (1.0 + BOUND_RTOL) + 1e-12))

    @property
    def monitored(self) -> bool:
        """The assumption monitor evaluated at least one step."""
        return bool(np.any(~np.isnan(self.r_actual)))

    @property
    def assumptions_held(self) -> bool:
        """The declared ``r0`` and ``ψ̄_N`` bounded the actual model error at every monitored step.

        False when the monitor never ran (``monitor_every=0``) or a monitored value is not finite.
        """
        mask = ~np.isnan(self.r_actual)
        if not np.any(mask):
            return False
        slack = MONITOR_RTOL  # the monitor's own comparison (AssumptionSample.held)
        ok_r = self.r_actual[mask] <= self.r0 * (1 + slack) + slack
        ok_p = self.psi_actual[mask] <= self.psi_declared[mask] * (1 + slack) + slack
        return bool(np.all(ok_r) and np.all(ok_p))

    @property
    def max_gain_step(self) -> float:
        """Largest ``λ_max(G) × h`` seen (``nan`` when not evaluated; ``inf`` when it overflowed)."""
        g = self.gain_step[~np.isnan(self.gain_step)]
        return float(np.max(g)) if g.size else math.nan

    @property
    def gain_evaluated(self) -> bool:
        """The stiffness check ``gain × h`` ran at least once (``gain_every > 0``, a robust law)."""
        return bool(np.any(~np.isnan(self.gain_step)))

    @property
    def resolved(self) -> Optional[bool]:
        """The loop resolved the boundary layer: ``gain × h`` was *evaluated* and ``≤`` :data:`SAFE_GAIN_STEP`.

        False when it was never evaluated (nothing shows it was resolved); ``None`` for
        controllers without a boundary layer (no guarantee to resolve).
        """
        if self.guarantee is None:
            return None
        g = self.max_gain_step
        return self.gain_evaluated and g <= SAFE_GAIN_STEP

    @property
    def verdict(self) -> str:
        """Theorem 2.1 check in one word, by :func:`theorem_verdict` (meanings in :data:`VERDICTS`)."""
        return theorem_verdict(
            guaranteed=self.guarantee is not None,
            sampled=self.mode != "continuous",
            stopped=self.stopped is not None,
            gain_evaluated=self.gain_evaluated,
            resolved=bool(self.resolved),
            monitored=self.monitored,
            assumptions_held=self.assumptions_held,
            bound_held=self.bound_held,
        )

    def __repr__(self) -> str:
        return (f"SimulationResult({self.controller}, plant={self.plant!r}, {self.mode}, {self.steps} steps, "
                f"ultimate |e| = {self.ultimate_error:.3g}, bound = {self.ultimate_bound:.3g}, "
                f"verdict={self.verdict!r}{', stopped' if self.stopped else ''})")

    def summary(self) -> dict:
        """Machine-readable summary (floats, bools, strings and ``None``: strict JSON, no NaN)."""
        return {k: _json_value(v) for k, v in self._summary().items()}

    def _summary(self) -> dict:
        return {
            "controller": self.controller,
            "plant": self.plant,
            "mode": self.mode,
            "dt": self.dt,
            "control_period": self.control_period,
            "integrator": self.integrator,
            "duration": float(self.t[-1] + self.dt) if len(self.t) else 0.0,
            "steps": self.steps,
            "max_error": self.max_error,
            "ultimate_error": self.ultimate_error,
            "ultimate_bound": self.ultimate_bound,
            "max_ratio": self.max_ratio,
            "bound_held": self.bound_held,
            "max_component_ratio": self.max_component_ratio,
            "component_bound_held": self.component_bound_held,
            "assumptions_held": self.assumptions_held,
            "max_r_actual": float(np.nanmax(self.r_actual)) if np.any(np.isfinite(self.r_actual)) else math.nan,
            "r0": self.r0,
            "max_gain_step": self.max_gain_step,
            "gain_evaluated": self.gain_evaluated,
            "resolved": self.resolved,
            "monitored": self.monitored,
            "verdict": self.verdict,
            "stopped": self.stopped,
        }


def _check_mode(mode: str, dt: float, control_rate: Optional[float], integrator: str, duration: float) -> int:
    dt = positive_number("dt", dt, "the integration step, [s]")
    duration = positive_number("duration", duration, "the simulated time, [s]")
    if integrator not in ("rk4", "semi-implicit-euler"):
        raise InvalidParameterError(f"integrator must be 'rk4' or 'semi-implicit-euler', got {integrator!r}")
    if mode == "continuous":
        if control_rate is not None:
            raise InvalidParameterError("control_rate is only used with mode='zoh'")
        return 1
    if mode != "zoh":
        raise InvalidParameterError(f"mode must be 'continuous' or 'zoh', got {mode!r}")
    if control_rate is None:
        raise InvalidParameterError("mode='zoh' needs control_rate > 0 [Hz], got None")
    control_rate = positive_number("control_rate", control_rate, "the zero-order-hold rate, [Hz]")
    ratio = 1.0 / (control_rate * dt)
    if not ratio <= 1e9:
        raise InvalidParameterError(
            f"the control period 1/control_rate = {1.0 / control_rate:.6g} s is more than 1e9 steps dt = {dt:.6g} s; "
            f"expected a period that is a small integer multiple of dt"
        )
    n = int(round(ratio))
    if n < 1 or abs(ratio - n) > 1e-6 * n:
        raise InvalidParameterError(
            f"the control period 1/control_rate = {1.0 / control_rate:.6g} s must be an integer "
            f"multiple of dt = {dt:.6g} s (ratio {ratio:.6g})"
        )
    return n


def _check_reference(reference: Reference, m: int) -> np.ndarray:
    """``yd(0)``, after checking that the reference returns three finite ``(m,)`` vectors at ``t = 0``."""
    try:
        out = reference(0.0)
    except PinrobustError:
        raise
    except Exception as err:  # a user reference: report it as the reference's fault, with its error
        raise InvalidParameterError(f"reference(0.0) raised {type(err).__name__}: {err}") from err
    if not isinstance(out, tuple) or len(out) != 3:
        raise InvalidParameterError(
            f"reference(t) must return a tuple (yd, ẏd, ÿd) of three ({m},) arrays, got {type(out).__name__}"
        )
    names = ("reference(0.0) yd", "reference(0.0) ẏd", "reference(0.0) ÿd")
    return [check_vector(n, x, m) for n, x in zip(names, out)][0]


def simulate(
    plant: Robot,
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
    torque_limit=None,
    progress: Optional[Callable[[int, int], None]] = None,
) -> SimulationResult:
    """Simulate ``plant`` under ``controller`` tracking ``reference``.

    Args:
        plant: The true robot (e.g. from :func:`pinrobust.perturb_inertia`), or a
            :class:`~pinrobust.TruePlant` (its friction and disturbance are used).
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

    Returns:
        The :class:`SimulationResult`.

    Raises:
        InvalidParameterError: inconsistent mode, rate or step.
        ShapeError, NonFiniteError: bad initial state.
    """
    n_hold = _check_mode(mode, dt, control_rate, integrator, duration)
    dt, duration = float(dt), float(duration)
    if not isinstance(controller, TrackingController):
        raise InvalidParameterError(
            f"controller must be a pinrobust controller (RobustTracking, ComputedTorque, ...), "
            f"got {type(controller).__name__}"
        )
    if not isinstance(reference, Reference):
        raise InvalidParameterError(
            f"reference must be a pinrobust Reference (Sinusoid, Quintic, ...; subclass pinrobust.Reference "
            f"for your own), got {type(reference).__name__}"
        )
    disturbances = () if disturbance is None else (disturbance,)
    if disturbance is not None and not callable(disturbance):
        raise InvalidParameterError(f"disturbance must be a callable D(t, q, v) -> torque [N·m], got {disturbance!r}")
    if isinstance(plant, Robot):  # the model itself as the plant
        plant = TruePlant.exact(plant)
    if isinstance(plant, TruePlant):  # inertias + its own friction/disturbance, to which `disturbance` adds
        if plant.disturbed:
            disturbances = (plant.disturbance,) + disturbances
        plant = plant.robot
    else:
        raise InvalidParameterError(
            f"plant must be a pinrobust Robot (e.g. perturb_inertia(...)) or a TruePlant "
            f"(UncertaintySet.sample(...)), got {type(plant).__name__}"
        )
    monitor_every = count("monitor_every", monitor_every, "assumption-monitor period in steps, 0 = off", minimum=0)
    gain_every = count("gain_every", gain_every, "stiffness-check period in control steps, 0 = off", minimum=0)
    robot = controller.robot
    if plant.nq != robot.nq or plant.nv != robot.nv:
        raise InvalidParameterError(
            f"plant ({plant.nq} config, {plant.nv} dof) and controller model "
            f"({robot.nq} config, {robot.nv} dof) differ"
        )
    if reference.size != controller.m:
        raise InvalidParameterError(
            f"reference has size {reference.size}, the controller's error has size {controller.m}"
        )
    model, data = plant.model, plant.create_data()
    nq, nv, m = plant.nq, plant.nv, controller.m
    yd0 = _check_reference(reference, m)
    if q0 is None:
        if controller.error.minus_identity:
            q0 = robot.q_from_coordinates(yd0)
        else:
            q0 = np.array(robot.q0)
    q = robot.check_configuration("q0", q0).copy()
    v = check_vector("v0", np.zeros(nv) if v0 is None else v0, nv).copy()
    n_steps = duration / dt  # a float: checked against the record size before it becomes an int
    record_bytes = n_steps * (nq + 4 * nv + 2 * m + 6) * 8
    if not record_bytes <= MAX_RECORD_BYTES:
        raise InvalidParameterError(
            f"duration / dt = {n_steps:.3g} steps would record {record_bytes / 1024**3:.3g} GiB (limit "
            f"{MAX_RECORD_BYTES / 1024**3:.3g} GiB); expected a shorter duration or a larger dt"
        )
    steps = int(round(n_steps))
    if steps < 1:
        raise InvalidParameterError(f"duration {duration} s is shorter than one step dt = {dt} s")
    disturbance = _CheckedDisturbance(disturbances, nv) if disturbances else None
    if disturbance is not None:
        disturbance(0.0, q, v)  # a wrong shape or type is reported here, before the run
    robust = isinstance(controller, RobustTracking)
    h = dt if mode == "continuous" else n_hold * dt
    T = steps
    # record matrix: one row per step, columns [q | v | u | e | ė]
    width = nq + 2 * nv + 2 * m
    R = np.zeros((T, width))
    k1_rec = np.full((T, nv), np.nan)
    w_rec = np.zeros(T)
    psi_rec = np.zeros(T)
    gain_rec = np.full(T, np.nan)
    mon_rec = np.full((T, 3), np.nan)
    mon = None
    if monitor_every and robust:
        mon = AssumptionMonitor(robot, plant, controller.phi, controller.uncertainty, disturbance)
    euclid = plant.euclidean
    joint = isinstance(controller.error, JointSpaceError) and euclid
    error = controller.error
    last = controller.last
    sc = controller._sc
    aba = pin.aba
    torque = controller.torque
    if torque_limit is not None:
        if isinstance(torque_limit, str) and torque_limit != "effort":
            raise InvalidParameterError(f"torque_limit must be None, 'effort' or per-joint bounds, got {torque_limit!r}")
        lim = broadcast_parameter("torque_limit", plant.model.effortLimit if isinstance(torque_limit, str)
                                  else torque_limit, nv)
        if np.any(~(lim > 0)):
            raise InvalidParameterError(
                f"torque limits must be > 0 [N·m]"
                f"{' (the URDF effort limits; set them in the URDF or pass per-joint bounds)' if isinstance(torque_limit, str) else ''}"
                f", got {lim.tolist()}"
            )
        raw_torque = controller.torque

        def torque(qq, vv, a, b, c, tt):
            return np.clip(raw_torque(qq, vv, a, b, c, tt), -lim, lim)
    # reference samples at t, t + dt/2 and t + dt: rows [yd, ẏd, ÿd]
    ref0 = np.zeros((3, m))
    refh = np.zeros((3, m))
    ref1 = np.zeros((3, m))
    reference.sample_into(0.0, ref0)
    flat0 = ref0.reshape(-1)
    q2, q3, q4 = np.zeros(nq), np.zeros(nq), np.zeros(nq)
    v2, v3, v4 = np.zeros(nv), np.zeros(nv), np.zeros(nv)
    tangent = np.zeros(nv)
    zero_e = np.zeros(m)
    u_held = np.zeros(nv)
    k1_held = np.full(nv, np.nan)
    w_held = psi_held = 0.0
    cont = mode == "continuous"
    rk4 = integrator == "rk4"
    no_dist = disturbance is None

    def manifold_stage(qq, vv, vs, a, c, qo, vo) -> None:
        """RK4 stage state on the configuration manifold: ``qo = qq ⊕ c·vs``, ``vo = vv + c·a``."""
        qo[:] = pin.integrate(model, qq, c * vs)
        np.multiply(a, c, out=vo)
        vo += vv

    def tau_of(tt: float, qq: np.ndarray, vv: np.ndarray, uu: np.ndarray) -> np.ndarray:
        return uu - disturbance(tt, qq, vv)  # M q̈ + N + D = u (D checked by _CheckedDisturbance)
    stopped = None
    stop_error = None
    k_done = 0
    progress_every = max(1, steps // 200)
    try:
        for k in range(steps):
            t = k * dt
            # -- torque at the start of the step (controller at the state at t)
            if cont or k % n_hold == 0:
                u_held = torque(q, v, ref0[0], ref0[1], ref0[2], t)
                if record_terms:
                    k1_held = last.k1.copy()
                w_held, psi_held = sc[_K.S_WNORM], sc[_K.S_PSI]
                if gain_every and robust and (k // n_hold) % gain_every == 0:
                    gain_rec[k] = controller.boundary_layer_gain() * h
            # -- record the state at t
            if joint:
                _I.record(R, k, q, v, u_held, flat0, zero_e, zero_e, True)
            else:
                error.evaluate(q, v, ref0[0], ref0[1], ref0[2])
                _I.record(R, k, q, v, u_held, flat0, error.e, error.e_dot, False)
            k1_rec[k] = k1_held
            w_rec[k] = w_held
            psi_rec[k] = psi_held
            if mon is not None and k % monitor_every == 0:
                smp = mon.sample(q, v, t)
                mon_rec[k] = (smp.r, smp.psi, smp.psi_declared)
            # -- integrate one step
            if rk4:
                th = t + 0.5 * dt
                if cont:
                    reference.sample_into(th, refh)
                reference.sample_into(t + dt, ref1)
                a1 = aba(model, data, q, v, u_held if no_dist else tau_of(t, q, v, u_held))
                if euclid:
                    _I.stage(q, v, v, a1, 0.5 * dt, q2, v2)
                else:
                    manifold_stage(q, v, v, a1, 0.5 * dt, q2, v2)
                u2 = torque(q2, v2, refh[0], refh[1], refh[2], th) if cont else u_held
                a2 = aba(model, data, q2, v2, u2 if no_dist else tau_of(th, q2, v2, u2))
                if euclid:
                    _I.stage(q, v, v2, a2, 0.5 * dt, q3, v3)
                else:
                    manifold_stage(q, v, v2, a2, 0.5 * dt, q3, v3)
                u3 = torque(q3, v3, refh[0], refh[1], refh[2], th) if cont else u_held
                a3 = aba(model, data, q3, v3, u3 if no_dist else tau_of(th, q3, v3, u3))
                if euclid:
                    _I.stage(q, v, v3, a3, dt, q4, v4)
                else:
                    manifold_stage(q, v, v3, a3, dt, q4, v4)
                u4 = torque(q4, v4, ref1[0], ref1[1], ref1[2], t + dt) if cont else u_held
                a4 = aba(model, data, q4, v4, u4 if no_dist else tau_of(t + dt, q4, v4, u4))
                if euclid:
                    ok = _I.rk4_update(q, v, v2, v3, v4, a1, a2, a3, a4, dt)
                else:
                    _I.rk4_velocity(v, v2, v3, v4, tangent)
                    q = pin.integrate(model, q, dt * tangent)
                    ok = _I.rk4_update(tangent, v, v2, v3, v4, a1, a2, a3, a4, dt)
                ref0, ref1 = ref1, ref0
            else:
                a1 = aba(model, data, q, v, u_held if no_dist else tau_of(t, q, v, u_held))
                if euclid:
                    ok = _I.euler_update(q, v, a1, dt)
                else:
                    v += dt * a1
                    q = pin.integrate(model, q, dt * v)
                    ok = bool(np.all(np.isfinite(q)) and np.all(np.isfinite(v)))
                reference.sample_into(t + dt, ref0)
            flat0 = ref0.reshape(-1)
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
    n_rec = k_done
    R = R[:n_rec]
    rec = {
        "t": np.arange(n_rec) * dt,
        "q": R[:, :nq],
        "v": R[:, nq : nq + nv],
        "u": R[:, nq + nv : nq + 2 * nv],
        "e": R[:, nq + 2 * nv : nq + 2 * nv + m],
        "e_dot": R[:, nq + 2 * nv + m :],
        "k1": k1_rec[:n_rec],
        "k2": R[:, nq + nv : nq + 2 * nv] - k1_rec[:n_rec],
        "w_norm": w_rec[:n_rec],
        "psi": psi_rec[:n_rec],
        "gain_step": gain_rec[:n_rec],
        "r_actual": mon_rec[:n_rec, 0],
        "psi_actual": mon_rec[:n_rec, 1],
        "psi_declared": mon_rec[:n_rec, 2],
    }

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
    r0 = controller.uncertainty.r0 if robust else math.nan
    result = SimulationResult(
        **rec,
        bound=bound,
        exact_bound=exact,
        component_bound=comp,
        r0=r0,
        mode=mode,
        dt=dt,
        control_period=h,
        integrator=integrator,
        guarantee=guarantee,
        controller=repr(controller),
        plant=plant.name,
        stopped=stopped,
        stop_error=stop_error,
        error_function=controller.error,
    )
    if warn and robust and result.gain_evaluated and not result.resolved:
        warnings.warn(
            f"the run did not resolve the law: max gain × h = {result.max_gain_step:.3g} > "
            f"{SAFE_GAIN_STEP} (h = {h:.3g} s). Its error says nothing about Theorem 2.1 "
            f"(spec §8); shorten dt / raise the control rate, or raise theta (pinrobust.tune_theta)",
            StiffnessWarning,
            stacklevel=2,
        )
    return result
