"""The true plant: the robot the controller does not know exactly, with its friction and disturbance.

A :class:`TruePlant` is a copy of the nominal model with perturbed inertial
parameters (a :class:`~pinrobust.Robot`), plus joint friction and an external
torque ``D(t)`` (spec §1: ``M q̈ + N + D = u``). It is the one plant type the
simulator and the assumption monitor take; :meth:`UncertaintySet.sample` and
:func:`pinrobust.perturb_inertia` make them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidParameterError
from ..robot import Robot
from ..robot.payload import inertia_components
from ..robot.urdf_writer import write_urdf

__all__ = ["TruePlant", "JointFriction", "urdf_friction", "friction_torque", "COULOMB_SMOOTHING", "scaled_model"]


#: Coulomb friction is ``f_c tanh(q̇ / COULOMB_SMOOTHING)`` [rad/s]: bounded by ``f_c``
#: like ``f_c sign(q̇)``, and smooth enough for a fixed-step RK4.
COULOMB_SMOOTHING = 1e-3


@dataclass(frozen=True, eq=False)
class JointFriction:
    """Joint friction as a disturbance ``D(t, q, q̇) = F_v q̇ + F_c tanh(q̇ / COULOMB_SMOOTHING)`` [N·m].

    Args:
        viscous: Per-joint viscous coefficients ``F_v`` [N·m·s/rad].
        coulomb: Per-joint Coulomb levels ``F_c`` [N·m].

    ``|D_i| ≤ F_v,i |q̇_i| + F_c,i``. Picklable, so campaigns can send it to workers.
    """

    viscous: np.ndarray
    coulomb: np.ndarray

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return friction_torque(self.viscous, self.coulomb, v)


def friction_torque(viscous: np.ndarray, coulomb: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``F_v q̇ + F_c tanh(q̇ / COULOMB_SMOOTHING)`` [N·m]: the one friction model of the package."""
    return viscous * v + coulomb * np.tanh(v / COULOMB_SMOOTHING)


def urdf_friction(robot: Robot) -> JointFriction:
    """The joint ``damping`` and ``friction`` a URDF declares, as a disturbance for :func:`pinrobust.simulate`.

    Pinocchio's rigid-body algorithms (CRBA, RNEA, ABA) ignore these URDF fields, so
    the models and the simulator do too unless this is passed as ``disturbance=``.
    A controller then needs them in its declared ``ψ̄_N`` (e.g.
    ``UncertaintySet(viscous=(0, max damping), coulomb=(0, max friction))``), or the
    assumption monitor reports them as undeclared.
    """
    model = robot.model
    return JointFriction(np.array(model.damping, dtype=float), np.array(model.friction, dtype=float))


def scaled_model(
    robot: Robot,
    mass: np.ndarray,
    inertia: np.ndarray,
    payload: np.ndarray,
    com_offset: Optional[np.ndarray] = None,
    payload_offset: Optional[np.ndarray] = None,
    name: Optional[str] = None,
) -> Robot:
    """A copy of ``robot`` with each part's inertia changed: the one place plants are composed.

    Body ``k`` gets mass ``mass[k] m_k``, centre of mass ``c_k + com_offset[k]`` and
    rotational inertia (about the centre of mass) ``inertia[k] I_k``; payload ``p`` its
    mass and rotational inertia times ``payload[p]`` and centre of mass moved by
    ``payload_offset[p]`` [m] (in its joint's frame). Parts on one joint are summed.
    """
    model = robot.model
    nb = model.njoints - 1
    com_offset = np.zeros((nb, 3)) if com_offset is None else com_offset
    payload_offset = np.zeros((len(robot.payloads), 3)) if payload_offset is None else payload_offset
    plant = robot.copy(name=name)
    total = {j: np.zeros(10) for j in range(1, model.njoints)}
    for i, (j, pi, _) in enumerate(inertia_components(robot)):
        part = pin.Inertia.FromDynamicParameters(pi)
        if i < nb:
            new = pin.Inertia(mass[i] * part.mass, part.lever + com_offset[i], inertia[i] * part.inertia)
        else:
            p = i - nb
            new = pin.Inertia(payload[p] * part.mass, part.lever + payload_offset[p], payload[p] * part.inertia)
        total[j] += new.toDynamicParameters()
    for j, pi in total.items():
        plant.model.inertias[j] = pin.Inertia.FromDynamicParameters(pi)
    return plant


@dataclass
class TruePlant:
    """A true robot: its inertias (a :class:`~pinrobust.Robot`), joint friction and an external torque.

    ``disturbance(t, q, v)`` is the ``D(t)`` of spec §1 (``M q̈ + N + D = u``):
    friction plus the external torque ``D_ext(t) = a sin(2π f t)``. Pass the plant to
    :func:`pinrobust.simulate` and :class:`~pinrobust.uncertainty.AssumptionMonitor`:
    both use its inertias and its disturbance.

    Args:
        robot: The plant's rigid-body model (same kinematics as the nominal one).
        viscous: Per-joint viscous friction ``F_v`` [N·m·s/rad] (default none).
        coulomb: Per-joint Coulomb friction ``F_c`` [N·m] (default none).
        disturbance_amplitude: Amplitude vector ``a`` of ``D_ext`` [N·m] (default none).
        disturbance_frequency: Its frequency ``f`` [Hz].
        seed: The seed it was drawn with, if sampled.
        inertia_scales: The per-body factors applied to the nominal model, if known.
        payload_scales: The factors applied to the payloads, if known.
    """

    robot: Robot
    viscous: Optional[np.ndarray] = None
    coulomb: Optional[np.ndarray] = None
    disturbance_amplitude: Optional[np.ndarray] = None
    disturbance_frequency: float = 0.0
    seed: Optional[int] = None
    inertia_scales: Optional[np.ndarray] = None
    payload_scales: Optional[np.ndarray] = None

    def __post_init__(self) -> None:
        if not isinstance(self.robot, Robot):
            hint = " (a TruePlant already: pass its .robot, or dataclasses.replace it)" if isinstance(
                self.robot, TruePlant) else ""
            raise InvalidParameterError(f"TruePlant's robot must be a pinrobust Robot, got "
                                        f"{type(self.robot).__name__}{hint}")
        nv = self.robot.nv
        for name in ("viscous", "coulomb", "disturbance_amplitude"):
            value = getattr(self, name)
            setattr(self, name, np.zeros(nv) if value is None else np.asarray(value, dtype=float))

    @classmethod
    def exact(cls, robot: Robot) -> "TruePlant":
        """The nominal model itself as the plant (no model error, no friction)."""
        return cls(robot)

    @property
    def disturbed(self) -> bool:
        """The plant has friction or an external torque (``D ≢ 0``)."""
        return bool(np.any(self.viscous) or np.any(self.coulomb) or np.any(self.disturbance_amplitude))

    def disturbance(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``D = F_v q̇ + F_c tanh(q̇/v_s) + D_ext(t)`` [N·m], ``|D_ext(t)| ≤ |a|``."""
        ext = self.disturbance_amplitude * math.sin(2 * math.pi * self.disturbance_frequency * t)
        return friction_torque(self.viscous, self.coulomb, v) + ext

    @property
    def name(self) -> str:
        return self.robot.name

    @property
    def model(self):
        """The plant's Pinocchio model (``robot.model``)."""
        return self.robot.model

    @property
    def nq(self) -> int:
        return self.robot.nq

    @property
    def nv(self) -> int:
        return self.robot.nv

    @staticmethod
    def parts(plant, extra=None) -> tuple[Robot, tuple]:
        """A plant's rigid-body model and the disturbances ``D(t, q, q̇)`` [N·m] acting on it, in order:
        its own (friction, ``D_ext``; none for a bare :class:`~pinrobust.Robot`), then ``extra``.

        Raises:
            InvalidParameterError: ``plant`` is neither a TruePlant nor a Robot.
        """
        extras = () if extra is None else (extra,)
        if isinstance(plant, Robot):  # the model itself as the plant
            return plant, extras
        if isinstance(plant, TruePlant):
            return plant.robot, ((plant.disturbance,) if plant.disturbed else ()) + extras
        raise InvalidParameterError(
            f"plant must be a pinrobust TruePlant (perturb_inertia(...) or UncertaintySet.sample(...)) or a "
            f"Robot (the model itself as the plant, no friction), got {type(plant).__name__}"
        )

    def write_urdf(self, path) -> Path:
        """Write the plant's inertial parameters as a URDF file (:func:`pinrobust.write_urdf`)."""
        return write_urdf(self.robot, path)

    def __repr__(self) -> str:
        extra = " with friction/disturbance" if self.disturbed else ""
        return f"TruePlant({self.robot.name!r}{extra})"
