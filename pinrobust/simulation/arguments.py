"""The checked arguments of one :func:`~pinrobust.simulation.simulate` run, and their checks.

:func:`_check_arguments` runs every check (but ``torque_limit``'s, in
:mod:`.stepping`) in the order its errors are reported and returns a
:class:`_Run`: the plant's robot, the summed and checked disturbance
(:class:`_CheckedDisturbance`), the initial state and the step counts. A run
whose record would exceed :data:`MAX_RECORD_BYTES` is refused here (patch
``pinrobust.simulation.arguments.MAX_RECORD_BYTES``, where it is read, to
change the limit).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from .._validation import check_vector, count, positive_number
from ..controllers import SampledRobustTracking, TrackingController
from ..exceptions import InvalidParameterError, PinrobustError
from ..references import Reference
from ..robot import Robot
from ..sampled_certificate import NOISE_UNITS
from ..uncertainty import TruePlant
from .noise import MeasurementNoise

__all__ = ["MAX_RECORD_BYTES", "Disturbance"]

#: ``D(t, q, v)``: time [s], configuration, velocity [rad/s] ↦ torque [N·m], shape ``(nv,)``.
Disturbance = Callable[[float, np.ndarray, np.ndarray], np.ndarray]

#: Largest record a run may allocate [bytes]: a longer run is refused up front
#: instead of failing with a MemoryError (or swapping) part-way.
MAX_RECORD_BYTES = 2 * 1024**3


class _CheckedNoise:
    """``noise(t, q, v)`` (a measurement error, :mod:`.noise`: ``name`` is ``"velocity_noise"`` [rad/s] or
    ``"position_noise"`` [rad]) with its output checked: shape ``(nv,)``, finite (a package error otherwise)."""

    def __init__(self, noise: MeasurementNoise, nv: int, name: str = "velocity_noise"):
        self.name, self.unit = name, NOISE_UNITS[name]
        if not callable(noise):
            raise InvalidParameterError(
                f"{name} must be a callable (t, q, v) -> vector [{self.unit}] (e.g. pinrobust.RandomNoise), "
                f"got {type(noise).__name__}")
        self.noise, self.nv = noise, nv

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return check_vector(f"{self.name}(t, q, v) output [{self.unit}]", self.noise(t, q, v), self.nv)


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


@dataclass(frozen=True)
class _Run:
    """The checked arguments of one run (what :func:`_check_arguments` returns).

    Attributes:
        plant: The true robot (its inertias); a :class:`TruePlant`'s friction and
            disturbance are in :attr:`disturbance`.
        disturbance: ``D(t, q, v)`` [N·m], the plant's and the caller's summed and checked, or ``None``.
        q, v: Initial configuration [rad] and velocity [rad/s] (copies: the loop integrates them in place).
        steps: Integrator steps to run.
        n_hold: Integrator steps per control period (1 in continuous mode).
        dt: Integration step [s].
        h: Control period [s]: ``dt`` in continuous mode, ``n_hold · dt`` with zero-order hold.
        continuous: ``mode == "continuous"`` (the controller at every stage).
        monitor_every: Assumption-monitor period in steps (0: off).
        gain_every: Stiffness-check period in control steps (0: off).
        velocity_noise: The velocity measurement noise ``n(t, q, v)`` [rad/s] fed to the controller at each sample
            (ZOH only), checked, or ``None``.
        position_noise: The position measurement noise ``δ(t, q, v)`` [rad] (ZOH only), checked, or ``None``.
    """

    plant: Robot
    disturbance: Optional[_CheckedDisturbance]
    q: np.ndarray
    v: np.ndarray
    steps: int
    n_hold: int
    dt: float
    h: float
    continuous: bool
    monitor_every: int
    gain_every: int
    velocity_noise: Optional[_CheckedNoise] = None
    position_noise: Optional[_CheckedNoise] = None

    @property
    def noisy(self) -> bool:
        """The controller is fed a measured state other than the true one."""
        return self.velocity_noise is not None or self.position_noise is not None


def _check_mode(mode: str, dt: float, control_rate: Optional[float], integrator: str, duration: float) -> int:
    """Check the step [s], duration [s], integrator, mode and rate [Hz]; return the steps per control period."""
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


def _check_types(controller: TrackingController, reference: Reference, disturbance: Optional[Disturbance]) -> None:
    """The controller, the reference and the extra disturbance are of the kinds :func:`simulate` runs."""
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
    if disturbance is not None and not callable(disturbance):
        raise InvalidParameterError(f"disturbance must be a callable D(t, q, v) -> torque [N·m], got {disturbance!r}")


def _true_plant(plant: Robot | TruePlant, disturbance: Optional[Disturbance]) -> tuple[Robot, tuple]:
    """The plant's robot (its inertias) and the disturbances [N·m] it gets: its own (friction,
    ``D_ext``), then ``disturbance``."""
    return TruePlant.parts(plant, disturbance)


def _check_sizes(plant: Robot, controller: TrackingController, reference: Reference) -> None:
    """Plant and controller model have the same configuration and dof; the reference has the error's size."""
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


def _initial_state(
    controller: TrackingController, reference: Reference, q0: Optional[np.ndarray], v0: Optional[np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """Checked copies of ``q0`` (default: the reference at ``t = 0``, or the model's ``q0``) and ``v0`` [rad/s]."""
    robot = controller.robot
    yd0 = _check_reference(reference, controller.m)
    if q0 is None:
        if controller.error.minus_identity:
            q0 = robot.q_from_coordinates(yd0)
        else:
            q0 = np.array(robot.q0)
    q = robot.check_configuration("q0", q0).copy()
    v = check_vector("v0", np.zeros(robot.nv) if v0 is None else v0, robot.nv).copy()
    return q, v


def _step_count(duration: float, dt: float, nq: int, nv: int, m: int) -> int:
    """``duration / dt`` [s / s] as an integer ≥ 1, refused when the record would exceed :data:`MAX_RECORD_BYTES`."""
    n_steps = duration / dt  # a float: checked against the record size before it becomes an int
    record_bytes = n_steps * (nq + 4 * nv + 2 * m + 6) * 8  # what _Recorder allocates, with k2
    if not record_bytes <= MAX_RECORD_BYTES:
        raise InvalidParameterError(
            f"duration / dt = {n_steps:.3g} steps would record {record_bytes / 1024**3:.3g} GiB (limit "
            f"{MAX_RECORD_BYTES / 1024**3:.3g} GiB); expected a shorter duration or a larger dt"
        )
    steps = int(round(n_steps))
    if steps < 1:
        raise InvalidParameterError(f"duration {duration} s is shorter than one step dt = {dt} s")
    return steps


def _check_arguments(
    plant: Robot | TruePlant,
    controller: TrackingController,
    reference: Reference,
    q0: Optional[np.ndarray],
    v0: Optional[np.ndarray],
    duration: float,
    dt: float,
    mode: str,
    control_rate: Optional[float],
    integrator: str,
    disturbance: Optional[Disturbance],
    monitor_every: int,
    gain_every: int,
    velocity_noise: Optional[MeasurementNoise] = None,
    position_noise: Optional[MeasurementNoise] = None,
) -> _Run:
    """Every argument check of :func:`simulate` (but ``torque_limit``), in the order its errors are reported."""
    n_hold = _check_mode(mode, dt, control_rate, integrator, duration)
    dt, duration = float(dt), float(duration)
    _check_types(controller, reference, disturbance)
    robot, disturbances = _true_plant(plant, disturbance)
    monitor_every = count("monitor_every", monitor_every, "assumption-monitor period in steps, 0 = off", minimum=0)
    gain_every = count("gain_every", gain_every, "stiffness-check period in control steps, 0 = off", minimum=0)
    _check_sizes(robot, controller, reference)
    q, v = _initial_state(controller, reference, q0, v0)
    steps = _step_count(duration, dt, robot.nq, robot.nv, controller.m)
    checked = _CheckedDisturbance(disturbances, robot.nv) if disturbances else None
    if checked is not None:
        checked(0.0, q, v)  # a wrong shape or type is reported here, before the run
    continuous = mode == "continuous"
    h = dt if continuous else n_hold * dt
    if isinstance(controller, SampledRobustTracking) and (continuous or abs(h - controller.period) > 1e-9 * h):
        raise InvalidParameterError(
            f"{type(controller).__name__} is designed for a zero-order-hold loop of period {controller.period:g} s; "
            f"expected mode='zoh', control_rate={controller.control_rate:g}, got mode={mode!r}"
            f"{'' if continuous else f', control period {h:g} s'}"
        )
    noises = {}
    for name, given in (("velocity_noise", velocity_noise), ("position_noise", position_noise)):
        if given is None:
            continue
        if continuous:
            raise InvalidParameterError(
                f"{name} is a measurement error at the control samples of a zero-order-hold loop; expected "
                f"mode='zoh' with a control_rate, got mode='continuous'")
        noises[name] = _CheckedNoise(given, robot.nv, name)
        noises[name](0.0, q, v)  # a wrong shape or type is reported here, before the run
    return _Run(robot, checked, q, v, steps, n_hold, dt, h, continuous, monitor_every, gain_every, **noises)
