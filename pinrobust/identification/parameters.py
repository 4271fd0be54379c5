"""The parameters joint torques are linear in, and the combinations of them that data can identify.

A rigid-body robot's inverse dynamics plus the package's friction model is linear in

* each body's ten inertial parameters, in Pinocchio's order
  ``[m, m·cx, m·cy, m·cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]`` (mass [kg], first moment [kg·m],
  rotational inertia about the joint frame's origin [kg·m²]), and
* each joint's viscous coefficient ``F_v`` [N·m·s/rad] and Coulomb level ``F_c`` [N·m]
  (:func:`pinrobust.uncertainty.true_plant.friction_torque`):

.. math::

    \\tau = Y(q, \\dot q, \\ddot q)\\,\\pi, \\qquad
    Y = [\\,Y_{\\text{rnea}}(q, \\dot q, \\ddot q) \\;\\; \\operatorname{diag}(\\dot q) \\;\\;
    \\operatorname{diag}(\\tanh(\\dot q / v_s))\\,],

with ``Y_rnea`` Pinocchio's joint-torque regressor. Not every column is independent: some
parameters never move a joint (a base link's mass), others only in fixed combinations. The
**base parameters** ``β = K π`` are the identifiable combinations: ``Y = Y_b K`` at every state,
so torques — and hence ``M(q)``, ``N(q, q̇)`` and the model error ``ΔM``, ``ΔN`` the law's bounds
are about — depend on ``π`` only through ``β`` (:class:`BaseParameters`).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Union

import numpy as np
import pinocchio as pin
import scipy.linalg as sla

from ..robot import Robot
from ..uncertainty.true_plant import COULOMB_SMOOTHING, TruePlant

__all__ = ["ParameterLayout", "BaseParameters", "BODY_PARAMETERS", "random_configuration"]

logger = logging.getLogger(__name__)

#: Names of a body's ten dynamic parameters, in Pinocchio's order.
BODY_PARAMETERS = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


class ParameterLayout:
    """The full parameter vector ``π`` of a robot: 10 per body, then viscous, then Coulomb per joint.

    Args:
        robot: The robot (its kinematics; its inertias are not used except by :meth:`of`).
    """

    def __init__(self, robot: Robot):
        self.robot = robot
        model = robot.model
        self.bodies = model.njoints - 1
        self.nv = model.nv
        self.rigid_size = 10 * self.bodies
        self.size = self.rigid_size + 2 * self.nv
        joints = list(model.names)[1:]
        self.names = tuple(
            [f"{joints[k]}.{p}" for k in range(self.bodies) for p in BODY_PARAMETERS]
            + [f"viscous.{j}" for j in robot.joint_names]
            + [f"coulomb.{j}" for j in robot.joint_names]
        )
        self._data = model.createData()

    # -- slices --------------------------------------------------------------------------
    def body(self, k: int) -> slice:
        """Slice of body ``k``'s (0-based, joint order) ten parameters in ``π``."""
        return slice(10 * k, 10 * k + 10)

    @property
    def viscous(self) -> slice:
        return slice(self.rigid_size, self.rigid_size + self.nv)

    @property
    def coulomb(self) -> slice:
        return slice(self.rigid_size + self.nv, self.size)

    # -- values --------------------------------------------------------------------------
    def of(self, plant: Union[Robot, TruePlant]) -> np.ndarray:
        """``π`` of a robot (no friction) or a true plant (its friction too; its external torque is not a
        parameter)."""
        robot = plant.robot if isinstance(plant, TruePlant) else plant
        model = robot.model
        pi = np.zeros(self.size)
        for k in range(self.bodies):
            pi[self.body(k)] = model.inertias[k + 1].toDynamicParameters()
        if isinstance(plant, TruePlant):
            pi[self.viscous] = plant.viscous
            pi[self.coulomb] = plant.coulomb
        return pi

    def robot_with(self, pi: np.ndarray, name: str) -> Robot:
        """A copy of the layout's robot with body inertias from ``π`` (friction is not part of a Robot).

        Payload records are dropped: the identified inertias already contain whatever the links carry.
        """
        robot = self.robot.copy(name=name)
        robot.payloads = ()
        for k in range(self.bodies):
            robot.model.inertias[k + 1] = pin.Inertia.FromDynamicParameters(np.asarray(pi[self.body(k)], dtype=float))
        return robot

    # -- regressor -----------------------------------------------------------------------
    def regressor(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """``Y(q, q̇, q̈)`` (nv × size): ``τ = Y π`` [N·m] for the rigid body plus friction."""
        Y = np.empty((self.nv, self.size))
        Y[:, : self.rigid_size] = pin.computeJointTorqueRegressor(self.robot.model, self._data, q, v, a)
        Y[:, self.rigid_size:] = 0.0
        idx = np.arange(self.nv)
        Y[idx, self.rigid_size + idx] = v
        Y[idx, self.rigid_size + self.nv + idx] = np.tanh(np.asarray(v) / COULOMB_SMOOTHING)
        return Y


def random_configuration(robot: Robot, rng: np.random.Generator) -> np.ndarray:
    """A configuration (size ``nq``) drawn uniformly in joint coordinates: within each joint's position limits
    (at most ±π), a continuous joint's angle in [−π, π] (its (cos, sin) pair stays on the unit circle: a
    regressor at an off-circle "configuration" would find spurious parameter combinations)."""
    model = robot.model
    x = np.empty(model.nv)
    for joint in model.joints[1:]:
        iq, iv = joint.idx_q, joint.idx_v
        if joint.nq == joint.nv:
            lo = model.lowerPositionLimit[iq:iq + joint.nq]
            hi = model.upperPositionLimit[iq:iq + joint.nq]
            lo = np.maximum(np.where(np.isfinite(lo), lo, -np.pi), -np.pi)
            hi = np.minimum(np.where(np.isfinite(hi), hi, np.pi), np.pi)
            x[iv:iv + joint.nv] = rng.uniform(lo, hi)
        else:
            x[iv:iv + joint.nv] = rng.uniform(-np.pi, np.pi, joint.nv)
    return robot.q_from_coordinates(x)


@dataclass(frozen=True)
class BaseParameters:
    """The identifiable combinations ``β = K π`` of a layout's parameters.

    Found once per robot by QR with column pivoting of the regressor stacked over random
    states: the first ``rank`` pivoted columns are independent ("independent parameters"), every
    other column is a fixed combination of them, ``Y_dep = Y_ind R``, so
    ``Y π = Y_ind (π_ind + R π_dep)`` and ``K = [I  R]`` (columns permuted back).

    Attributes:
        layout: The :class:`ParameterLayout`.
        independent: Indices into ``π`` of the independent columns (``Y_b = Y[:, independent]``).
        K: The ``rank × size`` map ``β = K π``.
        unidentifiable: Names of the parameters that no joint torque depends on (zero columns).
    """

    layout: ParameterLayout
    independent: np.ndarray
    K: np.ndarray
    unidentifiable: tuple

    @classmethod
    def for_robot(cls, robot: Robot, samples: int = 300, seed: int = 0, tolerance: float = 1e-9) -> "BaseParameters":
        """Base parameters of ``robot`` from the regressor at ``samples`` random states.

        The states are drawn within the position limits (±π where unlimited; :func:`random_configuration`), speeds up to
        3 rad/s and accelerations up to 10 rad/s² (any generic states give the same structure;
        the reduction is checked exactly: ``max |Y_b K − Y| ≤ 1e-9 max |Y|`` on fresh states).
        """
        layout = ParameterLayout(robot)
        model = robot.model
        rng = np.random.default_rng(seed)

        def draw():
            return (random_configuration(robot, rng), rng.uniform(-3, 3, model.nv), rng.uniform(-10, 10, model.nv))

        Y = np.vstack([layout.regressor(*draw()) for _ in range(samples)])
        peak = np.abs(Y).max(axis=0)
        # a column is zero when it is rounding noise next to the largest (a parameter that moves no joint can
        # still leave 1e-16 terms); scaling such a column to unit size would make it look independent
        zero = peak <= 1e-10 * peak.max()
        scale = np.where(zero, 1.0, peak)
        Ys = np.where(zero, 0.0, Y / scale)  # column scaling: the rank decision should not depend on units
        _, R, piv = sla.qr(Ys, mode="economic", pivoting=True)
        diag = np.abs(np.diag(R))
        rank = int(np.sum(diag > tolerance * diag[0]))
        ind, dep = np.sort(piv[:rank]), piv[rank:]
        # Y_dep = Y_ind C: least squares on the stacked (unscaled) regressor, exact for a true dependency.
        C = np.linalg.lstsq(Y[:, ind], Y[:, dep], rcond=None)[0]
        K = np.zeros((rank, layout.size))
        K[:, ind] = np.eye(rank)
        K[:, dep] = C
        K[np.abs(K) < 1e-12] = 0.0
        check = np.vstack([layout.regressor(*draw()) for _ in range(20)])
        err = np.abs(check[:, ind] @ K - check).max()
        if err > 1e-9 * max(np.abs(check).max(), 1.0):
            raise ArithmeticError(f"base-parameter reduction failed its check: max |Y_b K − Y| = {err:.3g}")
        unident = tuple(layout.names[i] for i in np.flatnonzero(zero))
        logger.info("%s: %d parameters, %d identifiable combinations", robot.name, layout.size, rank)
        return cls(layout, ind, K, unident)

    @property
    def rank(self) -> int:
        """Number of base parameters."""
        return int(self.K.shape[0])

    @property
    def names(self) -> tuple:
        """A name per base parameter: its independent parameter, ``+`` the others folded into it."""
        out = []
        for r, i in enumerate(self.independent):
            others = [self.layout.names[j] for j in np.flatnonzero(self.K[r]) if j != i]
            out.append(self.layout.names[i] + (f" (+{len(others)} folded)" if others else ""))
        return tuple(out)

    def rigid_block(self) -> tuple[list, np.ndarray]:
        """The rows of the rigid-body base parameters and their ``K`` block (``β_rigid = K_r π_rigid``).

        Raises:
            ArithmeticError: a base parameter mixes rigid-body and friction parameters (the friction
                columns are independent of the rigid body's for every robot the reduction has met).
        """
        rs = self.layout.rigid_size
        rows = [r for r, i in enumerate(self.independent) if i < rs]
        others = [r for r in range(self.rank) if r not in rows]
        if any(np.any(self.K[r, rs:]) for r in rows) or any(np.any(self.K[r, :rs]) for r in others):
            raise ArithmeticError("rigid-body and friction base parameters are mixed")
        return rows, self.K[np.ix_(rows, range(rs))]

    def regressor(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """``Y_b(q, q̇, q̈)`` (nv × rank): ``τ = Y_b β``."""
        return self.layout.regressor(q, v, a)[:, self.independent]

    def stack(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """``Y_b`` of samples ``q, v, a`` (each ``(N, nv)``) stacked sample-major: ``(N·nv, rank)``."""
        N = q.shape[0]
        out = np.empty((N * self.layout.nv, self.rank))
        nv = self.layout.nv
        for i in range(N):
            out[i * nv:(i + 1) * nv] = self.regressor(q[i], v[i], a[i])
        return out

    def values(self, plant: Union[Robot, TruePlant]) -> np.ndarray:
        """``β = K π`` of a robot or true plant."""
        return self.K @ self.layout.of(plant)
