"""Common machinery of the tracking controllers: gains, buffers, input checks.

Every controller maps a measured state ``(q, q̇)`` and a reference sample
``(yd, ẏd, ÿd)`` to joint torques ``u`` [N·m] (or [N] for prismatic joints).
All arrays the step needs are allocated once, at construction.
"""

from __future__ import annotations

import abc
from typing import Optional

import numpy as np
import pinocchio as pin

from ..error_functions import ErrorFunction, JointSpaceError
from ..exceptions import InvalidParameterError, NonFiniteError, ShapeError, broadcast_parameter
from ..robot import Robot

__all__ = ["Controller", "TrackingController", "StepTerms"]


class StepTerms:
    """The terms of the last control step (read them before the next call).

    Attributes:
        t: Time of the step [s].
        q, v: State the step was computed at (copies).
        e, e_dot: Tracking error and its rate.
        U: Nominal closed-loop acceleration of (3.26), ``D1E0⁻¹(HT − g)``.
        u: Torque returned [N·m].
        psi: ``ψ = ψ_M |U| + ψ_N`` (3.24); 0 for controllers without K2.
        w_norm: ``|W|`` (3.28); 0 for controllers without K2.
        saturated: ``|W| > 1`` (outside the boundary layer).
    """

    def __init__(self, owner: "TrackingController"):
        self._owner = owner
        nv, m = owner.nv, owner.m
        self.t = 0.0
        self.q = np.zeros(owner.robot.nq)
        self.v = np.zeros(nv)
        self.e = np.zeros(m)
        self.e_dot = np.zeros(m)
        self.U = np.zeros(nv)
        self.u = np.zeros(nv)
        self.psi = 0.0
        self.w_norm = 0.0
        self.saturated = False
        self._k1 = np.zeros(nv)
        self._k1_valid = False

    @property
    def k1(self) -> np.ndarray:
        """``K1 = N̂ + M̂ U`` (3.26) [N·m] (computed on first access if the step did not need it)."""
        if not self._k1_valid:
            self._k1[:] = self._owner._rnea_diag(self.q, self.v, self.U)
            self._k1_valid = True
        return self._k1

    @property
    def k2(self) -> np.ndarray:
        """``K2 = u − K1`` (3.27) [N·m]."""
        return self.u - self.k1

    @property
    def w(self) -> np.ndarray:
        """The vector ``W`` of (3.28) (Φ as documented by the controller)."""
        return self._owner._w_vector()


class Controller(abc.ABC):
    """Interface of every controller: ``torque(q, v, yd, ẏd, ÿd, t) -> u``."""

    robot: Robot

    @abc.abstractmethod
    def torque(self, q, v, yd, yd_dot, yd_ddot, t: float = 0.0) -> np.ndarray:
        """Joint torque [N·m] for state ``(q, v)`` and reference sample at time ``t`` [s]."""

    @property
    @abc.abstractmethod
    def last(self) -> StepTerms:
        """Terms of the last step."""


class TrackingController(Controller):
    """Computed torque / resolved acceleration ``K1`` with error poles ``σ ± jω``.

    Args:
        robot: Nominal model the controller uses (``M̂``, ``N̂``).
        sigma: Real parts ``σ_i < 0`` of the closed-loop error poles [1/s], scalar
            or per error component.
        omega: Imaginary parts ``ω_i > 0`` [rad/s], scalar or per component.
        error: Tracking-error function (default: joint space, ``e = yd − q``).

    Raises:
        InvalidParameterError: ``σ_i ≥ 0``, ``ω_i ≤ 0`` or non-finite gains.
        ShapeError: gains of the wrong length.
    """

    def __init__(self, robot: Robot, sigma=-4.0, omega=4.0, error: Optional[ErrorFunction] = None):
        if not isinstance(robot, Robot):
            raise InvalidParameterError(
                f"robot must be a pinrobust Robot (from pinrobust.load_robot), got {type(robot).__name__}"
            )
        self.robot = robot
        self.error = error if error is not None else JointSpaceError(robot)
        self.nv = robot.nv
        self.m = self.error.size
        if self.m != self.nv:
            raise ShapeError("error function output", (self.nv,), (self.m,))
        self.sigma = broadcast_parameter("sigma", sigma, self.m)
        self.omega = broadcast_parameter("omega", omega, self.m)
        if np.any(self.sigma >= 0):
            raise InvalidParameterError(
                f"sigma must be < 0 (real part of the error poles σ ± jω, [1/s]), got {self.sigma.tolist()}"
            )
        if np.any(self.omega <= 0):
            raise InvalidParameterError(
                f"omega must be > 0 (imaginary part of the error poles σ ± jω, [rad/s]), got {self.omega.tolist()}"
            )
        # (3.19): (HT)_i = −(σ_i² + ω_i²) e_i + 2 σ_i ė_i
        self._h_e = -(self.sigma**2 + self.omega**2)
        self._h_ed = 2.0 * self.sigma
        self._model = robot.model
        self._data = robot.create_data()
        self._data_diag = robot.create_data()
        self._nq = robot.nq
        self._U = np.zeros(self.nv)
        self._tmp = np.zeros(self.m)
        self._u = np.zeros(self.nv)
        self._u_view = self._u.view()
        self._u_view.setflags(write=False)
        self._last = StepTerms(self)

    # -- input checks -------------------------------------------------------------
    def _check_shapes(self, q, v, yd, yd_dot, yd_ddot) -> None:
        nq, nv, m = self._nq, self.nv, self.m
        for name, value, size in (
            ("q", q, nq),
            ("v", v, nv),
            ("yd", yd, m),
            ("yd_dot", yd_dot, m),
            ("yd_ddot", yd_ddot, m),
        ):
            if not isinstance(value, np.ndarray) or value.shape != (size,) or value.dtype != np.float64:
                arr = np.asarray(value)
                if arr.shape != (size,):
                    raise ShapeError(name, (size,), arr.shape)
                raise InvalidParameterError(
                    f"{name} must be a float64 numpy array of shape ({size},), got "
                    f"{type(value).__name__} of dtype {arr.dtype}"
                )

    def _raise_non_finite(self, q, v, yd, yd_dot, yd_ddot, cause: Optional[Exception] = None) -> None:
        """Raise the error that explains a non-finite torque or a failed factorisation."""
        for name, value in (("q", q), ("v", v), ("yd", yd), ("yd_dot", yd_dot), ("yd_ddot", yd_ddot)):
            if not np.all(np.isfinite(value)):
                raise NonFiniteError(name, value) from cause
        if cause is not None:
            raise InvalidParameterError(
                f"the nominal mass matrix M̂(q) could not be factorised at q = {np.asarray(q).tolist()} "
                f"({cause}); expected a positive-definite M̂ (check the model's inertias)"
            ) from cause
        raise NonFiniteError("torque u (from finite inputs: check the model and psi_n)", self._u)

    def _store_state(self, q, v, t) -> None:
        last = self._last
        last.t = t
        last.q[:] = q
        last.v[:] = v
        last._k1_valid = False

    # -- the K1 part shared by every model-based controller -------------------------
    def _nominal_acceleration(self, q, v, yd, yd_dot, yd_ddot) -> np.ndarray:
        """Evaluate the error function and return ``U = D1E0⁻¹ (HT − g)`` (3.26)."""
        err = self.error
        err.evaluate(q, v, yd, yd_dot, yd_ddot)
        e, e_dot, U, tmp = err.e, err.e_dot, self._U, self._tmp
        # HT (3.19)
        np.multiply(self._h_e, e, out=tmp)
        tmp += self._h_ed * e_dot
        if err.minus_identity:  # D1E0 = −I: U = g − HT
            np.subtract(err.g, tmp, out=U)
        else:
            tmp -= err.g
            U[:] = np.linalg.solve(err.jacobian, tmp)
        return U

    def _rnea_diag(self, q, v, a) -> np.ndarray:
        return pin.rnea(self._model, self._data_diag, q, v, a)

    def _w_vector(self) -> np.ndarray:
        return np.zeros(self.m)

    @property
    def last(self) -> StepTerms:
        return self._last

    def torque(self, q, v, yd, yd_dot, yd_ddot, t: float = 0.0) -> np.ndarray:
        """Computed torque ``u = K1 = N̂(q, q̇) + M̂(q) U`` (3.26), one RNEA call.

        Returns:
            The torque [N·m], a read-only view of an internal buffer that the
            next call overwrites (copy it to keep it).

        Raises:
            ShapeError: an input of the wrong shape.
            NonFiniteError: a NaN or infinite input (or torque).
        """
        self._check_shapes(q, v, yd, yd_dot, yd_ddot)
        U = self._nominal_acceleration(q, v, yd, yd_dot, yd_ddot)
        self._u[:] = pin.rnea(self._model, self._data, q, v, U)
        return self._finish(q, v, yd, yd_dot, yd_ddot, t, k1_is_u=True)

    def _finish(self, q, v, yd, yd_dot, yd_ddot, t, k1_is_u: bool) -> np.ndarray:
        if not np.isfinite(self._u).all():
            self._raise_non_finite(q, v, yd, yd_dot, yd_ddot)
        self._store_state(q, v, t)
        last = self._last
        last.e[:] = self.error.e
        last.e_dot[:] = self.error.e_dot
        last.U[:] = self._U
        last.u[:] = self._u
        if k1_is_u:
            last._k1[:] = self._u
            last._k1_valid = True
        return self._u_view
