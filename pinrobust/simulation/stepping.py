"""One integrator step of the plant, and the torque it is given.

:func:`_limited_torque` (actuator saturation) wraps the controller's torque;
:func:`_rk4_stepper` and :func:`_euler_stepper` build ``step(q, v, t, u, nxt)``,
one classical RK4 or semi-implicit Euler step on a Euclidean or a manifold
configuration, which also samples the reference at ``t + dt`` into a
:class:`_ReferenceSample`.
"""

from __future__ import annotations

from typing import Optional, Callable, Sequence, Union

import numpy as np
import pinocchio as pin

from .._validation import broadcast_parameter
from ..controllers import TrackingController
from ..exceptions import InvalidParameterError
from ..references import Reference
from ..robot import Robot
from . import _integrate as _I
from .arguments import _Run

__all__: list[str] = []

#: ``torque(q, v, yd, ẏd, ÿd, t) -> u`` [N·m], a controller's torque (saturated or not).
Torque = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, float], np.ndarray]
#: One integrator step ``step(q, v, t, u, nxt) -> (q, ok)`` (see :func:`_rk4_stepper`).
Step = Callable[[np.ndarray, np.ndarray, float, np.ndarray, "_ReferenceSample"], "tuple[np.ndarray, bool]"]
#: ``None``, ``"effort"`` or a bound [N·m] (one for every joint, or per joint).
TorqueLimit = Union[None, str, float, Sequence[float], np.ndarray]
#: Forward dynamics ``aba(model, data, q, v, tau) -> q̈`` [rad/s²], a fresh array: ``pin.aba``, or another engine's
#: with the same signature (:meth:`pinrobust.simulation.mujoco_plant.MujocoPlant.aba`).
Forward = Callable[[pin.Model, pin.Data, np.ndarray, np.ndarray, np.ndarray], np.ndarray]


class _ReferenceSample:
    """One sample ``(yd, ẏd, ÿd)`` of the reference, in a ``(3, m)`` buffer (:attr:`rows`) with its views made once.

    The loop passes the three rows to the controller several times a step, and
    the flattened buffer to the compiled record: a numpy view costs ~0.1 µs to
    make, so they are made here, not per call.
    """

    __slots__ = ("rows", "flat", "yd", "yd_dot", "yd_ddot")

    def __init__(self, m: int):
        self.rows = np.zeros((3, m))  # rows [yd, ẏd, ÿd], filled by Reference.sample_into
        self.flat = self.rows.reshape(-1)
        self.yd, self.yd_dot, self.yd_ddot = self.rows


def torque_limits(plant: Robot, torque_limit: TorqueLimit) -> Optional[np.ndarray]:
    """The per-joint bounds [N·m] of ``torque_limit`` (``None``: none; ``"effort"``: the URDF's).

    Raises:
        InvalidParameterError: another string, or bounds that are not all > 0.
    """
    if torque_limit is None:
        return None
    urdf = isinstance(torque_limit, str)
    if urdf and torque_limit != "effort":
        raise InvalidParameterError(f"torque_limit must be None, 'effort' or per-joint bounds, got {torque_limit!r}")
    lim = broadcast_parameter("torque_limit", plant.model.effortLimit if urdf else torque_limit, plant.nv)
    if np.any(~(lim > 0)):
        where = " (the URDF effort limits; set them in the URDF or pass per-joint bounds)" if urdf else ""
        raise InvalidParameterError(f"torque limits must be > 0 [N·m]{where}, got {lim.tolist()}")
    return lim


def urdf_effort_limits(plant: Robot) -> Optional[np.ndarray]:
    """The URDF's effort limits [N·m] per joint, or ``None`` when the URDF gives none (any entry ≤ 0 or not finite):
    for checks that report "not checked" rather than refuse, unlike :func:`torque_limits` with ``"effort"``."""
    lim = np.asarray(plant.model.effortLimit, dtype=float)
    return lim.copy() if lim.size and np.all(np.isfinite(lim)) and np.all(lim > 0) else None


def _limited_torque(controller: TrackingController, plant: Robot, torque_limit: TorqueLimit) -> Torque:
    """``controller.torque``, clipped to ``±torque_limit`` [N·m] when one is given (``"effort"``: the URDF's)."""
    lim = torque_limits(plant, torque_limit)
    if lim is None:
        return controller.torque
    raw_torque = controller.torque

    def torque(qq: np.ndarray, vv: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray, tt: float) -> np.ndarray:
        return np.clip(raw_torque(qq, vv, a, b, c, tt), -lim, lim)

    return torque


def _rk4_stepper(run: _Run, torque: Torque, reference: Reference, m: int, aba: Forward = pin.aba) -> Step:
    """One classical RK4 step of the plant, as ``step(q, v, t, u, nxt) -> (q, ok)``.

    ``aba`` is the plant's forward dynamics (Pinocchio's ABA unless another engine's is given).

    ``u`` [N·m] is the torque at ``(q, v, t)``; in continuous mode the controller
    is evaluated again at the three later stages, with zoh ``u`` is held. It
    writes the reference at ``t + dt`` into ``nxt`` (a :class:`_ReferenceSample`),
    updates ``v`` in place and returns the new ``q`` (the same array on a
    Euclidean configuration; on a manifold, continuous joints, the stages and the
    update go through ``pin.integrate``) and False if the state is not finite.
    """
    plant, dt, cont, disturbance = run.plant, run.dt, run.continuous, run.disturbance
    model, data = plant.model, plant.create_data()
    nq, nv = plant.nq, plant.nv
    euclid = plant.euclidean
    half = 0.5 * dt
    mid = _ReferenceSample(m)  # the reference at t + dt/2
    q2, q3, q4 = np.zeros(nq), np.zeros(nq), np.zeros(nq)
    v2, v3, v4 = np.zeros(nv), np.zeros(nv), np.zeros(nv)
    tangent = np.zeros(nv)

    def manifold_stage(qq: np.ndarray, vv: np.ndarray, vs: np.ndarray, a: np.ndarray, c: float, qo: np.ndarray,
                       vo: np.ndarray) -> None:
        """RK4 stage state on the configuration manifold: ``qo = qq ⊕ c·vs``, ``vo = vv + c·a``."""
        qo[:] = pin.integrate(model, qq, c * vs)
        np.multiply(a, c, out=vo)
        vo += vv

    stage = _I.stage if euclid else manifold_stage  # qo = qq + c·vs, vo = vv + c·a

    # M q̈ + N + D = u: ABA gets u − D (D checked by _CheckedDisturbance)
    def step(q: np.ndarray, v: np.ndarray, t: float, u: np.ndarray, nxt: _ReferenceSample) -> tuple[np.ndarray, bool]:
        th = t + half
        if cont:
            reference.sample_into(th, mid.rows)
        reference.sample_into(t + dt, nxt.rows)
        a1 = aba(model, data, q, v, u if disturbance is None else u - disturbance(t, q, v))
        stage(q, v, v, a1, half, q2, v2)
        u2 = torque(q2, v2, mid.yd, mid.yd_dot, mid.yd_ddot, th) if cont else u
        a2 = aba(model, data, q2, v2, u2 if disturbance is None else u2 - disturbance(th, q2, v2))
        stage(q, v, v2, a2, half, q3, v3)
        u3 = torque(q3, v3, mid.yd, mid.yd_dot, mid.yd_ddot, th) if cont else u
        a3 = aba(model, data, q3, v3, u3 if disturbance is None else u3 - disturbance(th, q3, v3))
        stage(q, v, v3, a3, dt, q4, v4)
        u4 = torque(q4, v4, nxt.yd, nxt.yd_dot, nxt.yd_ddot, t + dt) if cont else u
        a4 = aba(model, data, q4, v4, u4 if disturbance is None else u4 - disturbance(t + dt, q4, v4))
        if euclid:
            return q, _I.rk4_update(q, v, v2, v3, v4, a1, a2, a3, a4, dt)
        _I.rk4_velocity(v, v2, v3, v4, tangent)
        q = pin.integrate(model, q, dt * tangent)
        return q, _I.rk4_update(tangent, v, v2, v3, v4, a1, a2, a3, a4, dt)

    return step


def _euler_stepper(run: _Run, torque: Torque, reference: Reference, m: int, aba: Forward = pin.aba) -> Step:
    """One semi-implicit Euler step (``v += dt·a``, then ``q ⊕= dt·v``), with the interface of :func:`_rk4_stepper`.

    ``torque`` and ``m`` are unused (the torque is held over the step): they keep the two factories interchangeable.
    """
    plant, dt, disturbance = run.plant, run.dt, run.disturbance
    model, data = plant.model, plant.create_data()
    euclid = plant.euclidean

    def step(q: np.ndarray, v: np.ndarray, t: float, u: np.ndarray, nxt: _ReferenceSample) -> tuple[np.ndarray, bool]:
        a1 = aba(model, data, q, v, u if disturbance is None else u - disturbance(t, q, v))
        if euclid:
            ok = _I.euler_update(q, v, a1, dt)
        else:
            v += dt * a1
            q = pin.integrate(model, q, dt * v)
            ok = bool(np.all(np.isfinite(q)) and np.all(np.isfinite(v)))
        reference.sample_into(t + dt, nxt.rows)
        return q, ok

    return step
