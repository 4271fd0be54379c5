"""Common machinery of the tracking controllers: gains, workspace, input checks, K1.

Every controller maps a measured state ``(q, q̇)`` and a reference sample
``(yd, ẏd, ÿd)`` to joint torques ``u`` [N·m] (or [N] for prismatic joints).
Everything the step needs is allocated once, at construction; a step is
``[pin.crba] + one fused kernel call + pin.rnea`` (see :mod:`pinrobust._kernel`).
"""

from __future__ import annotations

import abc
from typing import Optional

import numpy as np
import pinocchio as pin

from ..error_functions import ErrorFunction, JointSpaceError
from ..exceptions import InvalidParameterError, MassMatrixError, NonFiniteError, PinrobustError, ShapeError, SingularErrorJacobianError
from .._validation import broadcast_parameter, positive_parameter, real_number
from ..robot import Robot
from .. import _kernel as K
from .step_terms import StepTerms

__all__ = ["Controller", "TrackingController", "StepTerms", "pole_parameters"]

_ARG_NAMES = ("q", "v", "yd", "yd_dot", "yd_ddot")

#: Largest pole magnitude accepted, ``|σ_i|, ω_i ≤ POLE_LIMIT`` [1/s]: far past any actuator's
#: bandwidth, and small enough that the law's constants (σ² + ω², 1/(θ²ω²)) stay finite.
POLE_LIMIT = 1e6
#: Smallest ``ω_i`` accepted [rad/s] (``1/(θ²ω²)`` must stay finite).
OMEGA_MIN = 1e-6


def pole_parameters(sigma, omega, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Validated ``σ_i < 0`` and ``ω_i > 0`` [1/s], broadcast to ``m`` components.

    Raises:
        InvalidParameterError: ``σ_i ≥ 0`` or ``ω_i ≤ 0``, or outside the ranges
            ``−POLE_LIMIT ≤ σ_i`` and ``OMEGA_MIN ≤ ω_i ≤ POLE_LIMIT``.
        ShapeError: neither a scalar nor ``m`` values.
    """
    sigma = broadcast_parameter("sigma", sigma, m)
    if np.any(sigma >= 0):
        raise InvalidParameterError(
            f"sigma must be < 0 (real part of the error poles σ ± jω, [1/s]), got {sigma.tolist()}"
        )
    if np.any(sigma < -POLE_LIMIT):
        raise InvalidParameterError(
            f"sigma must be ≥ {-POLE_LIMIT:g} [1/s] (poles that fast are beyond any actuator), got {sigma.tolist()}"
        )
    omega = positive_parameter("omega", omega, m, "imaginary part of the error poles σ ± jω, [rad/s]")
    if np.any(omega > POLE_LIMIT) or np.any(omega < OMEGA_MIN):
        raise InvalidParameterError(
            f"omega must be in [{OMEGA_MIN:g}, {POLE_LIMIT:g}] [rad/s], got {omega.tolist()}"
        )
    return sigma, omega


#: The step's paths (:meth:`TrackingController._select_path`). Small ints, compared as literals in
#: :meth:`TrackingController.torque`: strings, or these names, measured 40–60 ns slower per step.
PLAIN, WITH_M, FRAME, PY_ERROR, CHECKED = range(5)

#: Default largest condition number of D1E0 a step accepts. Near a singularity
#: the torque grows like κ₂(D1E0); 1e3 stops well before it is unbounded.
DEFAULT_COND_LIMIT = 1e3

# bound once: a module attribute lookup per call is measurable at this scale
_rnea = pin.rnea
_crba = pin.crba
_step_plain = K.step_plain
_step_with_m = K.step_with_m
_step_frame = K.step_frame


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
    """Shared step of computed torque (K1) and the robust law (K1 + K2).

    Subclasses set the kernel path of their Φ (:attr:`pinrobust.phi.Phi.law`, in the step scalars)
    and the uncertainty scalars; this class owns the workspace and the one code path.

    Args:
        robot: Nominal model the controller uses (``M̂``, ``N̂``).
        sigma: Real parts ``σ_i < 0`` of the closed-loop error poles [1/s], scalar
            or per error component.
        omega: Imaginary parts ``ω_i > 0`` [rad/s], scalar or per component.
        error: Tracking-error function (default: joint space, ``e = yd − q``).
        cond_limit: Largest condition number ``κ₂(D1E0)`` accepted; past it a step
            raises :class:`~pinrobust.exceptions.SingularErrorJacobianError` instead of
            returning a torque from a near-singular solve (Condition C.3). Only
            error functions whose ``D1E0`` is not ``−I`` are checked.

    Raises:
        InvalidParameterError: ``σ_i ≥ 0``, ``ω_i ≤ 0``, non-finite gains, ``cond_limit ≤ 1``.
        ShapeError: gains of the wrong length.
    """

    #: The robust law's Φ (:mod:`pinrobust.phi`); None for controllers without K2.
    phi = None

    def __init__(
        self,
        robot: Robot,
        sigma=-4.0,
        omega=4.0,
        error: Optional[ErrorFunction] = None,
        cond_limit: float = DEFAULT_COND_LIMIT,
    ):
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
        self.sigma, self.omega = pole_parameters(sigma, omega, self.m)
        self.theta = np.ones(self.m)  # overwritten by the robust law
        self._model = robot.model
        self._data = robot.create_data()
        self._aux_data = robot.create_data()
        self._nq = robot.nq
        n = self.nv
        self._buf, self._sc, self._work = K.workspace(n, robot.mass_matrix_blocks())
        w = self._work
        w[K.R_SIGMA] = self.sigma
        w[K.R_HE] = -(self.sigma**2 + self.omega**2)  # (3.19)
        w[K.R_HED] = 2.0 * self.sigma
        self._acc = w[K.R_ACC]
        self._u = np.zeros(n)
        self._t = 0.0
        if isinstance(self.error, JointSpaceError) and robot.euclidean:
            self._sc[K.S_ERR] = K.ERR_JOINT
        elif self.error.minus_identity:
            self._sc[K.S_ERR] = K.ERR_GIVEN_MINUS_I
        else:
            self._sc[K.S_ERR] = K.ERR_GIVEN
        if not (isinstance(cond_limit, (int, float, np.floating)) and cond_limit > 1):
            raise InvalidParameterError(
                f"cond_limit must be a number > 1 (largest accepted condition number of D1E0), got {cond_limit!r}"
            )
        self.cond_limit = float(cond_limit)
        self._sc[K.S_COND_LIMIT] = self.cond_limit
        self._D = w[K.ROWS + 2 * n : K.ROWS + 3 * n]
        self._sc[K.S_LAW] = K.LAW_CT  # K1 alone; a robust law sets its Φ's path (RobustLaw)
        self._psi_callable = None
        #: ``M̂(q)`` the ψ̄_N sweep writes when it runs first on this model (then the step skips CRBA)
        self._psi_mass_matrix = None
        #: hook for baselines: called with the acceleration passed to RNEA, may add to it in place
        self._extra_acceleration = None
        self._last = StepTerms(self)
        self._select_path()

    def _select_path(self) -> None:
        """Pick the step's path (:attr:`_path`), by what the kernel can do alone:

        * :data:`PLAIN`: the kernel alone (joint space; computed torque or Φ = I);
        * :data:`WITH_M`: CRBA, then the kernel (joint space, a Φ that needs M̂);
        * :data:`FRAME`: compiled frame-position error fused with the kernel;
        * :data:`PY_ERROR`: an error function evaluated in Python, then the kernel;
        * :data:`CHECKED`: inputs checked in Python first (continuous joints).

        ``_psi_first``: a state-dependent ψ̄_N is evaluated before the kernel.
        """
        w = self._work
        self._eval_into = self.error.evaluate_into
        self._err_out = (w[K.R_E], w[K.R_ED], self._D, w[K.R_G])
        self._law_needs_m = self.phi is not None and self.phi.needs_mass_matrix
        self._M1 = np.zeros((1, 1))
        self._fused = getattr(self.error, "fused_buffer", None)
        if not self.robot.euclidean:
            self._path = CHECKED
        elif self._sc[K.S_ERR] != K.ERR_JOINT:
            self._path = FRAME if self._fused is not None else PY_ERROR
        else:
            self._path = WITH_M if self._law_needs_m else PLAIN
        self._psi_first = self._psi_callable is not None and self._path != CHECKED

    # -- input checks -------------------------------------------------------------
    def _check_shapes(self, q, v, yd, yd_dot, yd_ddot) -> None:
        sizes = (self._nq, self.nv, self.m, self.m, self.m)
        for name, value, size in zip(_ARG_NAMES, (q, v, yd, yd_dot, yd_ddot), sizes):
            if not isinstance(value, np.ndarray) or value.shape != (size,) or value.dtype != np.float64:
                arr = np.asarray(value)
                if arr.shape != (size,):
                    raise ShapeError(name, (size,), arr.shape)
                raise InvalidParameterError(
                    f"{name} must be a float64 numpy array of shape ({size},), got "
                    f"{type(value).__name__} of dtype {arr.dtype}"
                )
            if not value.flags.c_contiguous:
                raise InvalidParameterError(f"{name} must be a contiguous array (got a strided view); pass a copy")

    def _check_inputs(self, q, v, yd, yd_dot, yd_ddot) -> None:
        self._check_shapes(q, v, yd, yd_dot, yd_ddot)
        for name, value in zip(_ARG_NAMES, (q, v, yd, yd_dot, yd_ddot)):
            if not np.all(np.isfinite(value)):
                raise NonFiniteError(name, value)
            big = float(np.max(np.abs(value)))
            if big > K.INPUT_LIMIT:
                raise InvalidParameterError(
                    f"{name} has an entry of magnitude {big:.3g}, beyond {K.INPUT_LIMIT:g}: no physical state is "
                    f"that large, and the dynamics would overflow; expected a state in SI units"
                )
        if not self.robot.euclidean:
            self.robot.check_configuration("q", q)

    def _fail(self, code: int, args) -> None:
        """Raise the package error that explains a kernel return code."""
        self._check_inputs(*args)  # shape, dtype and finiteness, with their messages
        if code == K.NEAR_SINGULAR:
            raise SingularErrorJacobianError(np.asarray(args[0]), float(self._sc[K.S_COND]), self.cond_limit)
        if code == K.NOT_PD:
            q = np.asarray(args[0])
            M = pin.crba(self._model, self._aux_data, q)
            raise MassMatrixError(q, float(np.linalg.eigvalsh(M)[0]) if np.all(np.isfinite(M)) else float("nan"),
                                  f"{type(self).__name__}'s step")
        raise NonFiniteError("acceleration (from finite inputs: check the model, the gains and psi_n_bar)", self._acc)

    # -- the one step ---------------------------------------------------------------
    def torque(self, q, v, yd, yd_dot, yd_ddot, t: float = 0.0) -> np.ndarray:
        """Torque ``u`` [N·m] at state ``(q, v)`` and reference sample ``(yd, ẏd, ÿd)`` at ``t`` [s].

        Inputs must be contiguous float64 numpy arrays (``q`` of size ``nq``, the
        others of size ``nv``). The step is ``[pin.crba] + kernel + pin.rnea``; the
        inputs are checked inside the kernel and any failure is re-diagnosed into
        the package error that names the argument.

        Returns:
            A new array of shape ``(nv,)`` (Pinocchio's RNEA output).

        Raises:
            ShapeError: an input of the wrong shape.
            InvalidParameterError: an input that is not a contiguous float64 array.
            NonFiniteError: a NaN or infinite input.
        """
        if t.__class__ is not float:
            t = real_number("t", t, "the time of the step, [s]")
        path = self._path
        try:
            if self._psi_first:  # state-dependent ψ̄_N (it sees the inputs first; failures are re-diagnosed)
                self._sc[K.S_PSI_N] = self._psi_callable(q, v, t)
            if path == 0:  # PLAIN (literals: a global lookup per test measured ~40 ns a step)
                code = _step_plain(q, v, yd, yd_dot, yd_ddot, self._buf)
            elif path == 1:  # WITH_M
                M = self._psi_mass_matrix  # M̂(q) of the ψ̄_N sweep just above, if it computes one
                if M is None:
                    M = _crba(self._model, self._data, q)
                code = _step_with_m(q, v, yd, yd_dot, yd_ddot, M, self._buf)
            elif path == 2:  # FRAME: compiled frame-position error fused with the law
                M = _crba(self._model, self._data, q) if self._law_needs_m else self._M1
                code = _step_frame(q, v, yd, yd_dot, yd_ddot, M, self._buf, self._fused)
            elif path == 3:  # PY_ERROR: error function evaluated in Python, checked by the kernel
                self._eval_into(q, v, yd, yd_dot, yd_ddot, *self._err_out)
                if self._law_needs_m:
                    code = _step_with_m(q, v, yd, yd_dot, yd_ddot, _crba(self._model, self._data, q), self._buf)
                else:
                    code = _step_plain(q, v, yd, yd_dot, yd_ddot, self._buf)
            else:
                return self._torque_checked(q, v, yd, yd_dot, yd_ddot, t)
        except (TypeError, ValueError, RuntimeError, PinrobustError):
            self._check_inputs(q, v, yd, yd_dot, yd_ddot)
            args = (q, v, yd, yd_dot, yd_ddot)
            if any(not a.flags.writeable for a in args):  # the compiled step types read-only arrays apart
                return self.torque(*(a if a.flags.writeable else np.array(a) for a in args), t)
            raise
        if code:
            self._fail(code, (q, v, yd, yd_dot, yd_ddot))
        if self._extra_acceleration is not None:  # baselines with their own robust term
            self._extra_baseline_acceleration()
        self._u = u = _rnea(self._model, self._data, q, v, self._acc)
        self._t = t
        return u

    def _torque_checked(self, q, v, yd, yd_dot, yd_ddot, t: float) -> np.ndarray:
        """The step with a Python-side error function, state-dependent ψ̄_N or continuous joints.

        (With a constant ψ̄_N on a Euclidean robot, :meth:`torque` runs the error
        function itself and lets the kernel check the inputs: NaNs the error
        function propagates are caught there, shape errors it raises are
        re-diagnosed.)
        """
        self._check_inputs(q, v, yd, yd_dot, yd_ddot)
        sc = self._sc
        if self._psi_callable is not None:
            sc[K.S_PSI_N] = self._psi_callable(q, v, t)
        x = q
        if sc[K.S_ERR] != K.ERR_JOINT:
            self._load_error(q, v, yd, yd_dot, yd_ddot)
            x = self.robot.coordinates_from_q(q)
            self._last.q[:] = q
        args = [np.array(a) if not a.flags.writeable else a for a in (x, v, yd, yd_dot, yd_ddot)]
        if self._law_needs_m:
            code = _step_with_m(*args, _crba(self._model, self._data, q), self._buf)
        else:
            code = _step_plain(*args, self._buf)
        # the same tail as torque()'s, which keeps it inline: a call costs ~5 % of a step there
        if code:
            self._fail(code, (q, v, yd, yd_dot, yd_ddot))
        if self._extra_acceleration is not None:  # baselines with their own robust term
            self._extra_baseline_acceleration()
        self._u = u = _rnea(self._model, self._data, q, v, self._acc)
        self._t = t
        return u

    def _extra_baseline_acceleration(self) -> None:
        """Add a baseline's robust term to the RNEA acceleration, refusing a non-finite result."""
        self._extra_acceleration(self._acc)
        if not np.all(np.isfinite(self._acc)):
            raise NonFiniteError("acceleration (from finite inputs: check the gains)", self._acc)

    def _load_error(self, q, v, yd, yd_dot, yd_ddot) -> None:
        """Evaluate a non-kernel error function into the workspace (``ERR_GIVEN_*``)."""
        w = self._work
        self.error.evaluate_into(q, v, yd, yd_dot, yd_ddot, w[K.R_E], w[K.R_ED], self._D, w[K.R_G])

    def _sliding_variable(self, out: np.ndarray) -> np.ndarray:
        """``s = ė − σ e`` of the last step, written into ``out``."""
        last = self._last
        np.multiply(self.sigma, last.e, out=out)
        np.subtract(last.e_dot, out, out=out)
        return out

    def _add_error_acceleration(self, acc: np.ndarray, a_e: np.ndarray) -> None:
        """Add to the RNEA acceleration what makes ``ë`` change by ``−a_e``: ``−D1E0⁻¹ a_e``."""
        if self.error.minus_identity:
            acc += a_e
        else:
            acc -= np.linalg.solve(self._D, a_e)

    def _k1_of_last(self) -> np.ndarray:
        """``K1 = N̂ + M̂ U`` at the last step's state (for :attr:`StepTerms.k1`)."""
        last = self._last
        return self._rnea_diag(last.q, last.v, last.U)

    def _rnea_diag(self, q, v, a) -> np.ndarray:
        return pin.rnea(self._model, self._aux_data, q, v, a)

    def _w_vector(self) -> np.ndarray:
        return np.zeros(self.m)

    @property
    def last(self) -> StepTerms:
        return self._last

    @property
    def condition_number(self) -> float:
        """``κ₂(D1E0)`` of the last step (1 for joint space)."""
        return 1.0 if self._sc[K.S_ERR] != K.ERR_GIVEN else float(self._sc[K.S_COND])
