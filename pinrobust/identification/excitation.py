"""Exciting trajectories for identification: periodic Fourier motions that make the base regressor well conditioned.

The base parameters ``β`` (:class:`~pinrobust.identification.parameters.BaseParameters`) are estimated
from ``τ = Y_b(q, q̇, q̈) β`` stacked over a log. How well the data pins ``β`` down depends on the
motion: the estimate's covariance is ``σ² (Y_bᵀ Y_b)⁻¹``, so a stacked regressor with a small
condition number spreads the measurement noise evenly over all base parameters instead of
amplifying it along a few badly excited directions.

:class:`FourierExcitation` is the classic choice (Swevers, Ganseman, Tükel, De Schutter and Van
Brussel, *Optimal robot excitation and identification*, IEEE T-RA 13(5), 1997): a finite Fourier
series per joint, periodic, with exact derivatives. Periodicity lets a log be averaged over periods
and makes the motion start and end at the same state. :func:`design_excitation` picks its
coefficients by minimising the condition number of the column-scaled stacked base regressor over
one period, subject to position, velocity, acceleration and (nominal-model) effort limits.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
import pinocchio as pin
import scipy.linalg as sla
import scipy.optimize as sopt

from .._validation import (
    broadcast_parameter,
    check_vector,
    count,
    float_array,
    positive_number,
    real_number,
    seed_value,
)
from ..exceptions import InvalidParameterError, NonFiniteError, ShapeError
from ..references import Reference
from ..robot import Robot
from ..uncertainty.true_plant import COULOMB_SMOOTHING
from .parameters import BaseParameters

__all__ = [
    "FourierExcitation",
    "ExcitationDesign",
    "ExcitationLimits",
    "design_excitation",
    "DEFAULT_ACCELERATION_LIMIT",
    "DEFAULT_VELOCITY_LIMIT",
    "DEFAULT_POSITION_RANGE",
    "DEFAULT_PRISMATIC_RANGE",
]

logger = logging.getLogger(__name__)

#: Acceleration limit [rad/s²] (or [m/s²] for a prismatic joint) used when ``acceleration_limit`` is
#: not given: URDFs carry no acceleration limits, and 5 rad/s² is below what arms publish (e.g. the
#: Franka Panda's 7.5–20 rad/s² per joint) while still exciting the inertial parameters.
DEFAULT_ACCELERATION_LIMIT = 5.0
#: Velocity limit [rad/s] (or [m/s]) assumed for a joint whose model has none (0 or infinite).
DEFAULT_VELOCITY_LIMIT = 1.0
#: Half-range [rad] (or [m] for a prismatic joint: ``DEFAULT_PRISMATIC_RANGE``) about the centre
#: allowed for a joint whose model has no position limits (continuous joints, or limits missing).
DEFAULT_POSITION_RANGE = math.pi
DEFAULT_PRISMATIC_RANGE = 0.5

_PRISMATIC = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}
#: A constraint counts as active when the motion reaches this fraction of what is allowed.
_ACTIVE = 0.98
#: The effort check on the fine grid keeps this much below the allowed effort, so that an even finer
#: (independent) check cannot find the sampled maximum exceeded between grid points.
_EFFORT_SLACK = 1e-3


def _time(t) -> float:
    if t.__class__ is float and math.isfinite(t):
        return t
    return real_number("t", t, "the sample time, [s]")


# ---------------------------------------------------------------------------------------------
# the trajectory
# ---------------------------------------------------------------------------------------------
class FourierExcitation(Reference):
    """A finite Fourier series per joint (Swevers et al. 1997), periodic with period ``1/base_frequency``.

    .. math::

        q_i(t) = c_i + \\sum_{l=1}^{L} \\frac{a_{il}}{\\omega_f l}\\sin(\\omega_f l t)
                 + \\frac{b_{il}}{\\omega_f l}\\bigl(1 - \\cos(\\omega_f l t)\\bigr),
        \\qquad \\omega_f = 2\\pi f,

    i.e. Swevers' ``q0 + Σ a/(ω l) sin − b/(ω l) cos`` with the constant ``q0 = c + Σ_l b_il/(ω l)``
    chosen so that **q(0) = center** exactly. Then

    ``q̇_i = Σ_l a_il cos(ω l t) + b_il sin(ω l t)`` and ``q̈_i = Σ_l ω l (−a_il sin(ω l t) + b_il cos(ω l t))``,

    so ``a`` and ``b`` are velocity amplitudes [rad/s] (or [m/s]); ``q̇(0) = Σ_l a_il`` and
    ``q̈(0) = ω Σ_l l b_il`` (both zero for a design made with ``start_at_rest=True``).

    Args:
        a: Sine coefficients of the position, shape ``(n, L)`` [rad/s].
        b: Cosine coefficients, shape ``(n, L)`` [rad/s].
        base_frequency: ``f`` [Hz], > 0: the motion repeats every ``1/f`` seconds.
        center: ``q(0)``, shape ``(n,)`` [rad] or [m] (joint coordinates).

    Attributes:
        size: ``n``, the number of joints.
        harmonics: ``L``.
        period: ``1/base_frequency`` [s].
        omega: ``ω_f = 2π f`` [rad/s].
    """

    def __init__(self, a, b, base_frequency: float, center):
        a = float_array("a", a)
        b = float_array("b", b)
        if a.ndim != 2 or a.shape[0] == 0 or a.shape[1] == 0:
            raise ShapeError("a", "(n, L) with n ≥ 1 joints and L ≥ 1 harmonics", a.shape)
        if b.shape != a.shape:
            raise ShapeError("b", f"{a.shape} (the shape of a: one coefficient per joint and harmonic)", b.shape)
        for name, arr in (("a", a), ("b", b)):
            if not np.all(np.isfinite(arr)):
                raise NonFiniteError(name, arr)
        self.size, self.harmonics = int(a.shape[0]), int(a.shape[1])
        self.base_frequency = positive_number("base_frequency", base_frequency, "the fundamental frequency, [Hz]")
        self.center = check_vector("center", center, self.size).copy()
        self.period = 1.0 / self.base_frequency
        self.omega = 2.0 * math.pi * self.base_frequency
        self._w = self.omega * np.arange(1, self.harmonics + 1)  # (L,) [rad/s]
        self.a, self.b = a.copy(), b.copy()
        if not np.all(np.isfinite(self.peak_bounds()[3])):
            raise InvalidParameterError(
                f"FourierExcitation: these coefficients make q̈ overflow (bound {np.max(self.peak_bounds()[3]):.3g}); "
                f"expected coefficients [rad/s] and a base frequency [Hz] of a physical motion")
        for arr in (self.a, self.b, self.center):
            arr.setflags(write=False)

    def peak_bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Bounds valid at every time: ``(below, above, velocity, acceleration)``, each ``(n,)``.

        ``center − below ≤ q(t) ≤ center + above``, ``|q̇(t)| ≤ velocity``, ``|q̈(t)| ≤ acceleration``,
        from ``|a sin x − b cos x| ≤ √(a² + b²)`` per harmonic (the triangle inequality over harmonics
        makes them conservative: a motion reaches them only if all harmonics peak together).
        """
        R = np.hypot(self.a, self.b)
        spread = R @ (1.0 / self._w)
        shift = self.b @ (1.0 / self._w)
        return spread - shift, spread + shift, R.sum(axis=1), R @ self._w

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        out = np.empty((3, self.size))
        self.sample_into(t, out)
        return out[0].copy(), out[1].copy(), out[2].copy()

    def sample_into(self, t: float, out: np.ndarray) -> None:
        x = self._w * _time(t)
        s, c = np.sin(x), np.cos(x)
        out[0] = self.center + self.a @ (s / self._w) + self.b @ ((1.0 - c) / self._w)
        out[1] = self.a @ c + self.b @ s
        out[2] = self.b @ (self._w * c) - self.a @ (self._w * s)

    def sample_many(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q, q̇, q̈)`` at the times ``t`` (shape ``(N,)``, [s]), each of shape ``(N, n)`` (vectorised).

        Raises:
            ShapeError: ``t`` is not one-dimensional.
            NonFiniteError: NaN or infinite times.
        """
        t = float_array("t", t)
        if t.ndim != 1:
            raise ShapeError("t", "(N,) sample times [s]", t.shape)
        if not np.all(np.isfinite(t)):
            raise NonFiniteError("t", t)
        x = np.multiply.outer(t, self._w)  # (N, L)
        s, c = np.sin(x), np.cos(x)
        q = self.center + (s / self._w) @ self.a.T + ((1.0 - c) / self._w) @ self.b.T
        v = c @ self.a.T + s @ self.b.T
        acc = (c * self._w) @ self.b.T - (s * self._w) @ self.a.T
        return q, v, acc

    def __repr__(self) -> str:
        return (
            f"FourierExcitation({self.size} joints, {self.harmonics} harmonics of "
            f"{self.base_frequency:g} Hz (period {self.period:g} s), center={np.round(self.center, 4).tolist()})"
        )


# ---------------------------------------------------------------------------------------------
# the design's report
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class ExcitationLimits:
    """What a designed motion reaches, per joint, next to what it was allowed.

    Two numbers per limit: what the motion reaches on the check grid (``position_min``,
    ``velocity``...) and the guaranteed bound over all time (``*_bound``, from
    :meth:`FourierExcitation.peak_bounds`: the design constrains these, so they, not the sampled
    values, are the ones that reach a limit). Efforts are sampled only: the nominal model's
    ``RNEA(q, q̇, q̈)`` on the check grid, without friction. Positions are joint coordinates [rad] or
    [m]; velocities [rad/s], accelerations [rad/s²], efforts [N·m] (or the prismatic units);
    ``effort_limit`` is ``inf`` for a joint whose model has none.
    """

    joint_names: tuple
    position_min: np.ndarray
    position_max: np.ndarray
    position_bound_min: np.ndarray
    position_bound_max: np.ndarray
    position_lower: np.ndarray
    position_upper: np.ndarray
    velocity: np.ndarray
    velocity_bound: np.ndarray
    velocity_limit: np.ndarray
    acceleration: np.ndarray
    acceleration_bound: np.ndarray
    acceleration_limit: np.ndarray
    effort: np.ndarray
    effort_limit: np.ndarray

    @property
    def satisfied(self) -> bool:
        """Every limit holds: the sampled values and the all-time bounds (to rounding, 1e-9 relative)."""
        tol = 1e-9
        room = self.position_upper - self.position_lower
        return bool(
            np.all(self.position_bound_min >= self.position_lower - tol * room)
            and np.all(self.position_bound_max <= self.position_upper + tol * room)
            and np.all(self.position_min >= self.position_bound_min - tol * room)
            and np.all(self.position_max <= self.position_bound_max + tol * room)
            and np.all(self.velocity <= self.velocity_bound * (1 + tol))
            and np.all(self.velocity_bound <= self.velocity_limit * (1 + tol))
            and np.all(self.acceleration <= self.acceleration_bound * (1 + tol))
            and np.all(self.acceleration_bound <= self.acceleration_limit * (1 + tol))
            and np.all(self.effort <= self.effort_limit))

    def active(self, fraction: float = _ACTIVE) -> list[str]:
        """The limits the design reaches to within ``fraction``, e.g. ``"velocity wrist_2_joint (100%)"``.

        Position, velocity and acceleration are judged by their all-time bounds (what the optimiser
        constrains; a position bound counts when it comes within ``1 − fraction`` of the allowed range
        of a limit), efforts by their sampled maximum.
        """
        out = []
        room = self.position_upper - self.position_lower
        for j, name in enumerate(self.joint_names):
            if self.position_bound_max[j] >= self.position_upper[j] - (1 - fraction) * room[j]:
                out.append(f"position {name} (upper)")
            if self.position_bound_min[j] <= self.position_lower[j] + (1 - fraction) * room[j]:
                out.append(f"position {name} (lower)")
            for kind, got, lim in (("velocity", self.velocity_bound, self.velocity_limit),
                                   ("acceleration", self.acceleration_bound, self.acceleration_limit),
                                   ("effort", self.effort, self.effort_limit)):
                if np.isfinite(lim[j]) and got[j] >= fraction * lim[j]:
                    out.append(f"{kind} {name} ({got[j] / lim[j]:.0%})")
        return out

    @staticmethod
    def _triple(reached: np.ndarray, bound: np.ndarray, limit: np.ndarray, j: int) -> str:
        return f"{reached[j]:.3g} ({bound[j]:.3g}) / {limit[j]:.3g}"

    def table(self) -> str:
        """One line per joint: reached (all-time bound) / allowed, for each limit."""
        w = max(8, max(len(n) for n in self.joint_names))
        lines = [f"{'joint':<{w}}  {'q reached':>17} {'q bound':>17} {'q allowed':>17}  {'|q̇| (bound) / limit':>20}  "
                 f"{'|q̈| (bound) / limit':>20}  {'|τ| / limit':>13}"]
        for j, name in enumerate(self.joint_names):
            eff = (f"{self.effort[j]:.3g}/{self.effort_limit[j]:.3g}" if np.isfinite(self.effort_limit[j])
                   else f"{self.effort[j]:.3g}/none")
            lines.append(
                f"{name:<{w}}  [{self.position_min[j]:7.3f},{self.position_max[j]:7.3f}]"
                f" [{self.position_bound_min[j]:7.3f},{self.position_bound_max[j]:7.3f}]"
                f" [{self.position_lower[j]:7.3f},{self.position_upper[j]:7.3f}]  "
                f"{self._triple(self.velocity, self.velocity_bound, self.velocity_limit, j):>20}  "
                f"{self._triple(self.acceleration, self.acceleration_bound, self.acceleration_limit, j):>20}  "
                f"{eff:>13}")
        return "\n".join(lines)


@dataclass(frozen=True, eq=False)
class ExcitationDesign:
    """An optimised excitation and its report (:func:`design_excitation`).

    Attributes:
        trajectory: The motion, a :class:`FourierExcitation` (a joint-space Reference).
        duration: Recommended log length [s], a whole number of periods (so the motion ends where and
            as it started).
        periods: ``duration / trajectory.period``.
        condition_number: ``cond`` of the column-scaled stacked base regressor over one period, on the
            check grid (``check_samples`` per period), of the final motion.
        initial_condition_number: The same for the best random start, before optimisation.
        limits: :class:`ExcitationLimits` of the final motion on the check grid.
        iterations: Optimiser iterations of the run that gave the final motion.
        robot_name: The robot designed for.
        rank: Number of base parameters (columns of the regressor).
        check_samples: Samples per period of the check grid.
        message: The optimiser's final message for that run.
        elapsed: Wall-clock time of the design [s].
    """

    trajectory: FourierExcitation
    duration: float
    periods: int
    condition_number: float
    initial_condition_number: float
    limits: ExcitationLimits
    iterations: int
    robot_name: str = ""
    rank: int = 0
    check_samples: int = 0
    message: str = ""
    elapsed: float = field(default=0.0, compare=False)

    def summary(self) -> str:
        """A few lines: the motion, the condition numbers, the limits reached and which are active."""
        tr = self.trajectory
        active = self.limits.active()
        return "\n".join([
            f"Excitation for {self.robot_name}: {tr.harmonics} harmonics of {tr.base_frequency:g} Hz "
            f"(period {tr.period:g} s), log {self.periods} period(s) = {self.duration:g} s",
            f"condition number {self.condition_number:.4g} (column-scaled base regressor, {self.rank} "
            f"parameters, {self.check_samples} samples/period); best random start {self.initial_condition_number:.4g}; "
            f"{self.iterations} iterations, {self.elapsed:.1f} s",
            "limits (reached on the check grid, all-time bound, allowed; effort: nominal RNEA without friction):",
            self.limits.table(),
            "active (within 98% of a limit): " + (", ".join(active) if active else "none"),
        ])


# ---------------------------------------------------------------------------------------------
# limits of a robot
# ---------------------------------------------------------------------------------------------
def _joint_table(robot: Robot):
    """Per velocity coordinate: (lower, upper) position limits or nan, prismatic flag, joint name."""
    model = robot.model
    lower = np.full(model.nv, np.nan)
    upper = np.full(model.nv, np.nan)
    prismatic = np.zeros(model.nv, dtype=bool)
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if joint.nv == 0:
            continue
        if joint.nq == 1 and joint.nv == 1:
            lo, hi = model.lowerPositionLimit[joint.idx_q], model.upperPositionLimit[joint.idx_q]
            if np.isfinite(lo) and np.isfinite(hi) and abs(lo) < 1e10 and abs(hi) < 1e10 and lo < hi:
                lower[joint.idx_v], upper[joint.idx_v] = lo, hi
        prismatic[joint.idx_v:joint.idx_v + joint.nv] = joint.shortname() in _PRISMATIC
    return lower, upper, prismatic


def _model_limit(values: np.ndarray) -> np.ndarray:
    """A model's per-joint limit with 0, negative, huge or non-finite entries as NaN (= none)."""
    values = np.asarray(values, dtype=float).copy()
    values[~(np.isfinite(values) & (values > 0) & (values < 1e10))] = np.nan
    return values


def _fraction(name: str, value, meaning: str) -> float:
    return positive_number(name, value, meaning, upper=1.0)


# ---------------------------------------------------------------------------------------------
# the optimisation problem
# ---------------------------------------------------------------------------------------------
class _Problem:
    """Variables, objective and constraints of the design (all derivatives analytic or per-sample exact).

    The variables are ``x`` (n × m): joint ``i``'s coefficients are ``θ_i = [a_i, b_i] = s_i T x_i``
    with ``T`` (2L × m) a basis of the admissible coefficient space (all of it, or the null space of
    ``q̇(0) = q̈(0) = 0``) and ``s_i`` the joint's velocity limit (so ``x`` is O(1)).
    """

    def __init__(self, robot, base, center, times, w, T, scale, lo_room, hi_room, vmax, amax, tau_max):
        self.robot, self.base = robot, base
        self.model = robot.model
        self.data = self.model.createData()
        self.center, self.w, self.T, self.scale = center, w, T, scale
        self.n, self.L = center.size, w.size
        self.m = T.shape[1]
        self.lo_room, self.hi_room, self.vmax, self.amax = lo_room, hi_room, vmax, amax
        self.tau_max = tau_max  # nan = no limit
        self.effort_joints = np.flatnonzero(np.isfinite(tau_max))
        self.set_grid(times)
        self._setup_regressor()

    # -- grid ------------------------------------------------------------------------------
    def set_grid(self, times: np.ndarray) -> None:
        w = self.w
        x = np.multiply.outer(times, w)
        s, c = np.sin(x), np.cos(x)
        self.times = times
        self._cache_key = self._forward_key = self._effort_key = None
        self.Bq = np.hstack([s / w, (1.0 - c) / w])   # (N, 2L): q − center = Bq θ
        self.Bv = np.hstack([c, s])
        self.Ba = np.hstack([-s * w, c * w])

    def theta(self, x: np.ndarray) -> np.ndarray:
        """Coefficients (n, 2L) from the variables (flat n·m)."""
        return (x.reshape(self.n, self.m) @ self.T.T) * self.scale[:, None]

    def states(self, x):
        th = self.theta(x)
        return self.center + self.Bq @ th.T, self.Bv @ th.T, self.Ba @ th.T

    def q_config(self, coords: np.ndarray) -> np.ndarray:
        return coords if self.robot.euclidean else self.robot.q_from_coordinates(coords)

    def chain(self, d_theta: np.ndarray) -> np.ndarray:
        """Gradient wrt θ ((..., n, 2L)) → gradient wrt x ((..., n·m))."""
        dx = (d_theta * self.scale[:, None]) @ self.T
        return dx.reshape(*d_theta.shape[:-2], self.n * self.m)

    # -- regressor -------------------------------------------------------------------------
    def _setup_regressor(self) -> None:
        """Split ``Y_b`` into Pinocchio's rigid-body columns and the friction columns (``diag(q̇)``,
        ``diag(tanh(q̇/v_s))``), so derivatives can use the rigid part alone and the friction part's
        closed form; checked against :meth:`BaseParameters.regressor` (the generic, slower path is
        used if they ever disagree)."""
        base, layout = self.base, self.base.layout
        ind = np.asarray(base.independent)
        rigid = ind < layout.rigid_size
        self.rig_pos, self.rig_full = np.flatnonzero(rigid), ind[rigid]
        self.visc = [(j, int(np.flatnonzero(ind == layout.rigid_size + j)[0]))
                     for j in range(self.n) if layout.rigid_size + j in ind]
        self.coul = [(j, int(np.flatnonzero(ind == layout.rigid_size + self.n + j)[0]))
                     for j in range(self.n) if layout.rigid_size + self.n + j in ind]
        rng = np.random.default_rng(1)
        q = self.center + rng.uniform(-0.5, 0.5, (3, self.n))
        v, a = rng.uniform(-2, 2, (3, self.n)), rng.uniform(-5, 5, (3, self.n))
        generic = np.vstack([base.regressor(self.q_config(q[k]), v[k], a[k]) for k in range(3)])
        self.fast = True
        err = np.abs(self.stack(q, v, a) - generic).max()
        self.fast = bool(err <= 1e-9 * max(1.0, np.abs(generic).max()))
        if not self.fast:
            logger.debug("fast regressor differs from BaseParameters.regressor by %.3g: using the generic path", err)

    def _rigid(self, q, v, a) -> np.ndarray:
        """Pinocchio's joint-torque regressor at each state (rows of coordinates), rigid base columns only."""
        M = q.shape[0]
        out = np.empty((M, self.n, self.base.layout.rigid_size))
        model, data, reg = self.model, self.data, pin.computeJointTorqueRegressor
        if self.robot.euclidean:
            for k in range(M):
                out[k] = reg(model, data, q[k], v[k], a[k])
        else:
            for k in range(M):
                out[k] = reg(model, data, self.q_config(q[k]), v[k], a[k])
        return out[:, :, self.rig_full]

    def stack(self, q, v, a) -> np.ndarray:
        """``Y_b`` at the samples, stacked sample-major: ``(N·n, rank)``."""
        n, N = self.n, q.shape[0]
        if not self.fast:
            Y = np.empty((N * n, self.base.rank))
            for k in range(N):
                Y[k * n:(k + 1) * n] = self.base.regressor(self.q_config(q[k]), v[k], a[k])
            return Y
        Y = np.zeros((N, n, self.base.rank))
        Y[:, :, self.rig_pos] = self._rigid(q, v, a)
        for j, col in self.visc:
            Y[:, j, col] = v[:, j]
        for j, col in self.coul:
            Y[:, j, col] = np.tanh(v[:, j] / COULOMB_SMOOTHING)
        return Y.reshape(N * n, self.base.rank)

    @staticmethod
    def log_cond(Y: np.ndarray):
        """``log cond(Y D)``, ``D`` scaling each column to unit norm, from the Gram matrix; and its pieces."""
        c = np.linalg.norm(Y, axis=0)
        c = np.where(c > 0, c, 1.0)
        Z = Y / c
        # LAPACK's dsyevr: numpy's divide-and-conquer eigh threads its small products, which costs
        # 30× more than the work itself when the CPUs are shared
        lam, V = sla.eigh(Z.T @ Z, driver="evr", check_finite=False)
        lmax = lam[-1]
        lmin = max(lam[0], lmax * 1e-15)
        return 0.5 * (math.log(lmax) - math.log(lmin)), (Z, c, lam, V, lmax, lmin)

    def objective(self, x) -> float:
        """``log cond`` of the column-scaled stacked base regressor on the grid."""
        return self._forward(x)[0]

    def _forward(self, x):
        key = x.tobytes()
        if self._forward_key != key:
            q, v, a = self.states(x)
            Y = self.stack(q, v, a)
            self._forward_key, self._forward_value = key, (*self.log_cond(Y), Y, q, v, a)
        return self._forward_value

    def gradient(self, x) -> np.ndarray:
        """``∂ log cond / ∂x``: exact through the eigenpairs, per-sample differences of the regressor."""
        key = x.tobytes()
        if self._cache_key == key:
            return self._cache
        _, (Z, c, _, V, lmax, lmin), Y, q, v, a = self._forward(x)
        N, n, r = q.shape[0], self.n, self.base.rank
        v1, vr = V[:, -1], V[:, 0]
        H = np.outer(Z @ v1, v1) / lmax - np.outer(Z @ vr, vr) / lmin   # ∂f/∂Z
        G = ((H - Z * np.sum(H * Z, axis=0)) / c).reshape(N, n, r)       # ∂f/∂Y (through the column norms too)
        if self.fast:
            gq, gv, ga = self._state_gradient_fast(G, q, v, a)
        else:
            gq, gv, ga = self._state_gradient_generic(G, Y.reshape(N, n, r), q, v, a)
        d_theta = gq.T @ self.Bq + gv.T @ self.Bv + ga.T @ self.Ba   # (n, 2L)
        self._cache_key, self._cache = key, self.chain(d_theta)
        return self._cache

    def _state_gradient_fast(self, G, q, v, a):
        """``∂f/∂q(t_k)``, ``∂f/∂q̇(t_k)``, ``∂f/∂q̈(t_k)`` (each ``(N, n)``) from ``G = ∂f/∂Y``.

        Rigid part: central differences in ``q`` (step 1e-5 rad: truncation ~1e-10, rounding ~1e-11,
        relative), central differences in ``q̇`` with a unit step (exact: the regressor is quadratic in
        ``q̇``), forward difference in ``q̈`` with a unit step (exact: linear). Friction part: closed form.
        """
        N, n = q.shape
        h = 1e-5
        E = np.eye(n)
        # states per sample: q±h e_j, v±e_j, a+e_j, base  → (N, 5n+1, n)
        Q = np.concatenate([q[:, None] + h * E, q[:, None] - h * E] + [np.repeat(q[:, None], 3 * n + 1, 1)], 1)
        Vs = np.concatenate([np.repeat(v[:, None], 2 * n, 1), v[:, None] + E, v[:, None] - E,
                             np.repeat(v[:, None], n + 1, 1)], 1)
        As = np.concatenate([np.repeat(a[:, None], 4 * n, 1), a[:, None] + E, a[:, None]], 1)
        S = 5 * n + 1
        R = self._rigid(Q.reshape(N * S, n), Vs.reshape(N * S, n), As.reshape(N * S, n)).reshape(N, S, n, -1)
        Gr = G[:, :, self.rig_pos]
        P = np.einsum("ksir,kir->ks", R, Gr)  # Σ G_k ⊙ Y at each perturbed state
        gq = (P[:, :n] - P[:, n:2 * n]) / (2 * h)
        gv = (P[:, 2 * n:3 * n] - P[:, 3 * n:4 * n]) / 2.0
        ga = P[:, 4 * n:5 * n] - P[:, 5 * n:5 * n + 1]
        for j, col in self.visc:
            gv[:, j] += G[:, j, col]
        for j, col in self.coul:
            th = np.tanh(v[:, j] / COULOMB_SMOOTHING)
            gv[:, j] += G[:, j, col] * (1.0 - th * th) / COULOMB_SMOOTHING
        return gq, gv, ga

    def _state_gradient_generic(self, G, Y, q, v, a):
        """As :meth:`_state_gradient_fast`, by central differences of :meth:`BaseParameters.regressor`."""
        N, n = q.shape
        h = 1e-6
        gq, gv, ga = np.empty((N, n)), np.empty((N, n)), np.empty((N, n))
        reg = self.base.regressor
        for k in range(N):
            Gk, qk, vk, ak = G[k], q[k], v[k], a[k]
            for j in range(n):
                d = np.zeros(n)
                d[j] = h
                qc = self.q_config(qk)
                up, down = reg(self.q_config(qk + d), vk, ak), reg(self.q_config(qk - d), vk, ak)
                gq[k, j] = np.sum(Gk * (up - down)) / (2 * h)
                gv[k, j] = np.sum(Gk * (reg(qc, vk + d, ak) - reg(qc, vk - d, ak))) / (2 * h)
                d[j] = 1.0
                ga[k, j] = np.sum(Gk * (reg(qc, vk, ak + d) - Y[k]))
        return gq, gv, ga

    # -- constraints (≥ 0 when satisfied) ----------------------------------------------------
    def bound_constraints(self, x, eps: float = 1e-9):
        """Analytic (every-time) bounds: above, below, velocity, acceleration, each as 1 − used/allowed."""
        th = self.theta(x)
        L, w = self.L, self.w
        A, B = th[:, :L], th[:, L:]
        tiny = eps * self.scale[:, None]
        R = np.sqrt(A * A + B * B + tiny * tiny)
        spread, shift = R @ (1 / w), B @ (1 / w)
        g = np.concatenate([
            1 - (spread + shift) / self.hi_room,
            1 - (spread - shift) / self.lo_room,
            1 - R.sum(axis=1) / self.vmax,
            1 - (R @ w) / self.amax,
        ])
        # Jacobians wrt θ of spread, shift, ΣR, Σ w R, per joint: (n, 2L)
        dR_dA, dR_dB = A / R, B / R
        d_spread = np.hstack([dR_dA / w, dR_dB / w])
        d_shift = np.hstack([np.zeros_like(A), np.broadcast_to(1 / w, A.shape)])
        d_sum = np.hstack([dR_dA, dR_dB])
        d_wsum = np.hstack([dR_dA * w, dR_dB * w])
        n = self.n
        J = np.zeros((4 * n, n, 2 * L))
        idx = np.arange(n)
        J[idx, idx] = -(d_spread + d_shift) / self.hi_room[:, None]
        J[n + idx, idx] = -(d_spread - d_shift) / self.lo_room[:, None]
        J[2 * n + idx, idx] = -d_sum / self.vmax[:, None]
        J[3 * n + idx, idx] = -d_wsum / self.amax[:, None]
        return g, self.chain(J)

    def efforts(self, x) -> np.ndarray:
        q, v, a = self.states(x)
        tau = np.empty_like(q)
        for k in range(q.shape[0]):
            tau[k] = pin.rnea(self.model, self.data, self.q_config(q[k]), v[k], a[k])
        return tau

    def effort_constraints(self, x, rho: float = 100.0):
        """``1 − KS(±τ_i(t_k)/τmax_i)`` per joint with an effort limit (KS: a smooth, conservative max)."""
        e = self.effort_joints
        if e.size == 0:
            return np.zeros(0), np.zeros((0, self.n * self.m))
        key = x.tobytes()
        if self._effort_key == key:
            return self._effort_value
        q, v, a = self.states(x)
        N, n = q.shape
        tau = np.empty((N, n))
        DQ, DV, DA = (np.empty((N, n, n)) for _ in range(3))
        model, data = self.model, self.data
        for k in range(N):
            # for a continuous joint the derivative wrt its tangent coordinate is that wrt its angle
            dq, dv, da = pin.computeRNEADerivatives(model, data, self.q_config(q[k]), v[k], a[k])
            DQ[k] = dq
            DV[k] = dv
            DA[k] = da
            tau[k] = data.tau
        DA = np.triu(DA) + np.swapaxes(np.triu(DA, 1), 1, 2)  # Pinocchio may fill only M's upper triangle
        g = tau[:, e] / self.tau_max[e]                 # (N, ne)
        vals = np.concatenate([g, -g], axis=0)          # (2N, ne)
        mx = vals.max(axis=0)
        ex = np.exp(rho * (vals - mx))
        tot = ex.sum(axis=0)
        ks = mx + np.log(tot) / rho
        p = ex / tot
        W = (p[:N] - p[N:]) / self.tau_max[e]           # ∂KS/∂τ_e(t_k), (N, ne)
        d_theta = (np.einsum("ke,kej,kl->ejl", W, DQ[:, e, :], self.Bq)
                   + np.einsum("ke,kej,kl->ejl", W, DV[:, e, :], self.Bv)
                   + np.einsum("ke,kej,kl->ejl", W, DA[:, e, :], self.Ba))
        self._effort_key, self._effort_value = key, (1 - ks, -self.chain(d_theta))
        return self._effort_value

    def exact_bounds(self, x) -> np.ndarray:
        """Used/allowed ratios of the analytic bounds with no smoothing, per joint (n,)."""
        th = self.theta(x)
        A, B = th[:, :self.L], th[:, self.L:]
        R = np.hypot(A, B)
        spread, shift = R @ (1 / self.w), B @ (1 / self.w)
        return np.max(np.stack([(spread + shift) / self.hi_room, (spread - shift) / self.lo_room,
                                R.sum(axis=1) / self.vmax, (R @ self.w) / self.amax]), axis=0)

    def effort_ratio(self, x) -> float:
        e = self.effort_joints
        if e.size == 0:
            return 0.0
        return float(np.max(np.abs(self.efforts(x)[:, e]) / self.tau_max[e]))

    def make_feasible(self, x: np.ndarray, target: float = 1.0) -> Optional[np.ndarray]:
        """Shrink ``x`` (each joint to its analytic bounds, then all together to the sampled efforts).

        Returns None if even the motionless trajectory breaks the effort limit (it never does: checked).
        """
        ratio = self.exact_bounds(x)
        x = (x.reshape(self.n, self.m) / np.maximum(ratio / target, 1.0)[:, None]).ravel()
        if self.effort_ratio(x) <= target:
            return x
        lo, hi = 0.0, 1.0
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            if self.effort_ratio(mid * x) <= target:
                lo = mid
            else:
                hi = mid
        return lo * x if lo > 0 else None


def _condition_number(Y: np.ndarray) -> float:
    """``cond(Y D)`` with ``D`` scaling the columns to unit norm: from the Gram matrix's extreme eigenvalues
    (relative error ~ 1e-16 · cond², negligible below 1e6), by SVD above."""
    f = _Problem.log_cond(Y)[0]
    if f < math.log(1e6):
        return math.exp(f)
    c = np.linalg.norm(Y, axis=0)
    s = np.linalg.svd(Y / np.where(c > 0, c, 1.0), compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else math.inf


def _null_basis(L: int, at_rest: bool) -> np.ndarray:
    """Basis (2L × m) of the coefficients ``[a, b]``: all of them, or those with ``Σ a_l = 0 = Σ l b_l``."""
    if not at_rest:
        return np.eye(2 * L)
    Na = sla.null_space(np.ones((1, L)))
    Nb = sla.null_space(np.arange(1, L + 1, dtype=float)[None, :])
    return sla.block_diag(Na, Nb)


def design_excitation(
    robot: Robot,
    duration: float = 60.0,
    harmonics: int = 5,
    base_frequency: float = 0.1,
    center=None,
    position_margin=0.1,
    velocity_fraction: float = 0.8,
    acceleration_limit=None,
    effort_fraction: float = 0.8,
    samples_per_period: int = 100,
    check_samples: int = 2000,
    start_at_rest: bool = True,
    restarts: int = 3,
    seed: int = 0,
    maxiter: int = 60,
) -> ExcitationDesign:
    """Optimise a :class:`FourierExcitation` for identifying ``robot``'s base parameters.

    **Criterion.** The condition number of the base regressor ``Y_b`` stacked over one period
    (``samples_per_period`` equally spaced samples), after scaling each column to unit Euclidean norm.
    The raw ``cond(Y_b)`` depends on the units of the parameters (a mass in kg next to an inertia in
    kg·m² and a Coulomb level in N·m): rescaling a parameter rescales its column. Unit-norm columns
    make the criterion independent of those units, and are within a factor ``√rank`` of the best
    diagonal scaling (van der Sluis, 1969). One period suffices: a log of ``k`` periods repeats the same
    rows, which leaves the condition number unchanged.

    **Limits**, per joint, on the whole motion (continuous time, not just the samples):

    * position: ``lower + position_margin ≤ q(t) ≤ upper − position_margin`` (model limits; a joint
      without them may move ``DEFAULT_POSITION_RANGE`` = π rad, or 0.5 m if prismatic, about the centre);
    * velocity: ``|q̇(t)| ≤ velocity_fraction · velocityLimit`` (``DEFAULT_VELOCITY_LIMIT`` = 1 rad/s
      where the model has none);
    * acceleration: ``|q̈(t)| ≤ acceleration_limit`` (default ``DEFAULT_ACCELERATION_LIMIT`` = 5 rad/s²);
    * effort: ``|RNEA(q, q̇, q̈)| ≤ effort_fraction · effortLimit`` with the **nominal** model, on the
      samples during the optimisation and on the check grid afterwards (joints whose model has no
      effort limit are not constrained). Friction is not part of that torque: the remaining
      ``1 − effort_fraction`` is the room left for it and for the model's error.

    The first three are enforced through per-harmonic amplitude bounds (``Σ_l √(a²+b²)`` and
    its ``1/(ωl)``- and ``ωl``-weighted forms), which hold at every instant and are conservative (a
    motion reaches them only where all harmonics peak together); efforts through a smooth maximum
    (Kreisselmeier–Steinhauser) of the sampled torques. SLSQP (scipy) minimises ``log cond`` with
    analytic constraint gradients and a per-sample exact objective gradient, from ``restarts``
    seeded random feasible starts; the best feasible result is kept and then reported on a finer
    grid of ``check_samples`` samples per period. There is no collision checking: choose ``center``
    and ``position_margin`` so the joint box is collision free.

    Args:
        robot: The robot (its nominal model gives the regressor and the efforts).
        duration: Requested log length [s], ≥ one period ``1/base_frequency``. It is rounded **down** to a
            whole number of periods (logged as a warning when that changes it): the motion then ends
            where and as it started (at rest at ``center`` with ``start_at_rest``), and every part of
            the period is equally represented in the log.
        harmonics: ``L`` ≥ 1 (≥ 2 with ``start_at_rest``).
        base_frequency: ``f`` [Hz] > 0; the period is ``1/f``.
        center: ``q(0)`` in joint coordinates [rad] or [m] (default: the middle of each joint's position
            range; a joint without limits: ``robot.q0``'s coordinate).
        position_margin: Distance kept from each position limit [rad] or [m], ≥ 0 (scalar or per joint).
        velocity_fraction: Fraction of the model's velocity limit allowed, in (0, 1].
        acceleration_limit: Per joint or scalar [rad/s²], > 0 (default 5 rad/s²).
        effort_fraction: Fraction of the model's effort limit allowed to the nominal RNEA torque, in (0, 1].
        samples_per_period: Samples of one period used by the optimiser (≥ 4·harmonics and enough rows
            for the regressor's rank). 100 keeps a UR5 design to seconds.
        check_samples: Samples per period of the final check and report (≥ samples_per_period).
        start_at_rest: Constrain ``q̇(0) = q̈(0) = 0`` (so the robot can start from, and ends at, rest).
        restarts: Number of random starts optimised (≥ 1).
        seed: Seed of the random starts.
        maxiter: SLSQP iteration limit per start.

    Returns:
        An :class:`ExcitationDesign`.

    Raises:
        InvalidParameterError: a parameter outside its range, a ``center`` outside the position limits
            (less their margins), or limits leaving no admissible motion (e.g. the gravity torque at
            ``center`` already above the allowed effort); the message names the parameter and the joint.
    """
    started = time.perf_counter()
    if not isinstance(robot, Robot):
        raise InvalidParameterError(
            f"robot must be a pinrobust Robot (pinrobust.load_robot(...)), got {type(robot).__name__}")
    n = robot.nv
    names = tuple(robot.joint_names)
    harmonics = count("harmonics", harmonics, "the number of Fourier harmonics per joint", minimum=1)
    if start_at_rest and harmonics < 2:
        raise InvalidParameterError(
            f"harmonics must be ≥ 2 with start_at_rest=True, got {harmonics}: q̇(0) = 0 and q̈(0) = 0 leave no "
            f"free coefficient with a single harmonic; expected harmonics ≥ 2 or start_at_rest=False")
    base_frequency = positive_number("base_frequency", base_frequency, "the fundamental frequency, [Hz]")
    period = 1.0 / base_frequency
    duration = positive_number("duration", duration, "the log length, [s]")
    if duration < period * (1 - 1e-9):
        raise InvalidParameterError(
            f"duration = {duration:g} s is shorter than one period of the excitation (1/base_frequency = "
            f"{period:g} s); expected duration ≥ {period:g} s, or a base_frequency ≥ {1 / duration:g} Hz")
    periods = max(1, math.floor(duration / period + 1e-9))
    if abs(periods * period - duration) > 1e-9 * duration:
        logger.warning("duration %g s is not a whole number of %g s periods: the design uses %d periods = %g s",
                       duration, period, periods, periods * period)
    samples_per_period = count("samples_per_period", samples_per_period,
                               "samples of one period used by the optimiser", minimum=4 * harmonics)
    check_samples = count("check_samples", check_samples, "samples per period of the final check",
                          minimum=samples_per_period)
    restarts = count("restarts", restarts, "random starts to optimise", minimum=1)
    maxiter = count("maxiter", maxiter, "SLSQP iterations per start", minimum=1)
    seed = seed_value("seed", seed)
    velocity_fraction = _fraction("velocity_fraction", velocity_fraction,
                                  "the fraction of each joint's velocity limit the motion may use")
    effort_fraction = _fraction("effort_fraction", effort_fraction,
                                "the fraction of each joint's effort limit the nominal torque may use")
    margin = broadcast_parameter("position_margin", position_margin, n)
    if np.any(margin < 0):
        raise InvalidParameterError(
            f"position_margin must be ≥ 0 (distance from each position limit, [rad] or [m]), got {margin.tolist()}")
    if acceleration_limit is None:
        amax = np.full(n, DEFAULT_ACCELERATION_LIMIT)
    else:
        amax = broadcast_parameter("acceleration_limit", acceleration_limit, n)
        if np.any(amax <= 0):
            raise InvalidParameterError(
                f"acceleration_limit must be > 0 [rad/s²] per joint, got {amax.tolist()}")
    amax = np.array(amax, dtype=float)

    base = BaseParameters.for_robot(robot)
    if samples_per_period * n < base.rank:
        raise InvalidParameterError(
            f"samples_per_period = {samples_per_period} gives {samples_per_period * n} regressor rows for "
            f"{base.rank} base parameters; expected samples_per_period ≥ {math.ceil(base.rank / n)}")

    # -- limits ----------------------------------------------------------------------------
    model = robot.model
    lower, upper, prismatic = _joint_table(robot)
    unlimited = np.isnan(lower)
    q0 = robot.coordinates_from_q(robot.q0)
    if center is None:
        c = np.where(unlimited, q0, 0.5 * (np.nan_to_num(lower) + np.nan_to_num(upper)))
    else:
        c = check_vector("center", center, n).copy()
    half = np.where(prismatic, DEFAULT_PRISMATIC_RANGE, DEFAULT_POSITION_RANGE)
    lo_allowed = np.where(unlimited, c - half, lower + margin)
    hi_allowed = np.where(unlimited, c + half, upper - margin)
    if unlimited.any():
        logger.info("joints without position limits %s: allowed ±%s about the centre",
                    [names[j] for j in np.flatnonzero(unlimited)], half[unlimited].tolist())
    for j in range(n):
        if not lo_allowed[j] < hi_allowed[j]:
            raise InvalidParameterError(
                f"position_margin = {margin[j]:g} leaves no range for {names[j]} "
                f"(limits [{lower[j]:g}, {upper[j]:g}]); "
                f"expected a margin below half the range, {0.5 * (upper[j] - lower[j]):g}, or the joint locked if "
                f"it is not part of the arm (load_robot(..., locked_joints=[{names[j]!r}]); CLI: --lock {names[j]})")
        if not lo_allowed[j] < c[j] < hi_allowed[j]:
            raise InvalidParameterError(
                f"center[{j}] = {c[j]:g} for {names[j]} is not strictly inside its allowed range "
                f"[{lo_allowed[j]:g}, {hi_allowed[j]:g}] (position limits less position_margin); "
                f"expected a centre the joint can move away from in both directions")
    vlim_model = _model_limit(model.velocityLimit)
    if np.isnan(vlim_model).any():
        logger.info("joints without velocity limits %s: assuming %g", [names[j] for j in np.flatnonzero(
            np.isnan(vlim_model))], DEFAULT_VELOCITY_LIMIT)
    vmax = velocity_fraction * np.where(np.isnan(vlim_model), DEFAULT_VELOCITY_LIMIT, vlim_model)
    tau_model = _model_limit(model.effortLimit)
    tau_max = effort_fraction * tau_model
    if np.isnan(tau_model).any():
        logger.info("joints without effort limits %s: efforts not constrained",
                    [names[j] for j in np.flatnonzero(np.isnan(tau_model))])
    data = model.createData()
    q_center = c if robot.euclidean else robot.q_from_coordinates(c)
    g_center = pin.computeGeneralizedGravity(model, data, q_center)
    over = np.flatnonzero(np.abs(g_center) >= (1 - 2 * _EFFORT_SLACK) * np.nan_to_num(tau_max, nan=np.inf))
    if over.size:
        j = over[0]
        raise InvalidParameterError(
            f"effort_fraction = {effort_fraction:g} allows {tau_max[j]:.4g} N·m at {names[j]}, but holding the "
            f"robot still at center already takes {abs(g_center[j]):.4g} N·m (gravity); expected an "
            f"effort_fraction ≥ {abs(g_center[j]) / tau_model[j]:.3g} or a center with less gravity load")

    # -- problem ---------------------------------------------------------------------------
    L = harmonics
    w = 2 * math.pi * base_frequency * np.arange(1, L + 1)
    T = _null_basis(L, start_at_rest)
    grid = np.arange(samples_per_period) * (period / samples_per_period)
    fine = np.arange(check_samples) * (period / check_samples)
    prob = _Problem(robot, base, c, grid, w, T, vmax, c - lo_allowed, hi_allowed - c, vmax, amax, tau_max)
    rng = np.random.default_rng(seed)

    def cond_on(x, times) -> float:
        """Condition number of the column-scaled stacked base regressor at ``times``."""
        saved = prob.times
        prob.set_grid(times)
        try:
            return _condition_number(prob.stack(*prob.states(x)))
        finally:
            prob.set_grid(saved)

    def fine_ok(x) -> Optional[np.ndarray]:
        """x shrunk until the check grid's efforts are within the slack (the analytic bounds already hold)."""
        saved = prob.times
        prob.set_grid(fine)
        try:
            return prob.make_feasible(x, target=1.0 - _EFFORT_SLACK)
        finally:
            prob.set_grid(saved)

    constraints = [
        {"type": "ineq", "fun": lambda x: prob.bound_constraints(x)[0], "jac": lambda x: prob.bound_constraints(x)[1]},
    ]
    if prob.effort_joints.size:
        constraints.append({"type": "ineq", "fun": lambda x: prob.effort_constraints(x)[0],
                            "jac": lambda x: prob.effort_constraints(x)[1]})

    best = None
    initial = math.inf
    for r in range(restarts):
        z = rng.standard_normal((n, prob.m))
        fill = rng.uniform(0.5, 0.9, n)
        ratio = prob.exact_bounds(z.ravel())
        x0 = (z * (fill / ratio)[:, None]).ravel()
        x0 = fine_ok(x0)
        if x0 is None:
            continue
        cond0 = cond_on(x0, fine)
        initial = min(initial, cond0)
        res = sopt.minimize(prob.objective, x0, jac=prob.gradient, method="SLSQP", constraints=constraints,
                            options={"maxiter": maxiter, "ftol": 1e-6})
        x1 = fine_ok(res.x) if np.all(np.isfinite(res.x)) else None
        cond1 = cond_on(x1, fine) if x1 is not None else math.inf
        logger.debug("start %d: cond %.4g → %.4g in %d iterations (%s)", r, cond0, cond1, res.nit, res.message)
        message = str(res.message)
        if not cond1 < cond0:  # the optimiser lost ground (or feasibility): keep the start
            x1, cond1, message = x0, cond0, f"kept the start (the optimiser did not improve on it: {message})"
        if best is None or cond1 < best[1]:
            best = (x1, cond1, int(res.nit), message)
    if best is None:
        raise InvalidParameterError(
            f"design_excitation: no admissible motion found from {restarts} starts: the nominal torque stays above "
            f"effort_fraction · effortLimit however small the motion; expected a larger effort_fraction or a center "
            f"with less gravity load")
    x, cond, nit, message = best
    th = prob.theta(x)
    traj = FourierExcitation(th[:, :L], th[:, L:], base_frequency, c)
    q, v, a = traj.sample_many(fine)
    tau = np.array([pin.rnea(model, data, prob.q_config(q[k]), v[k], a[k]) for k in range(fine.size)])
    below, above, v_bound, a_bound = traj.peak_bounds()
    limits = ExcitationLimits(
        joint_names=names,
        position_min=q.min(axis=0), position_max=q.max(axis=0),
        position_bound_min=c - below, position_bound_max=c + above,
        position_lower=lo_allowed, position_upper=hi_allowed,
        velocity=np.abs(v).max(axis=0), velocity_bound=v_bound, velocity_limit=vmax,
        acceleration=np.abs(a).max(axis=0), acceleration_bound=a_bound, acceleration_limit=amax,
        effort=np.abs(tau).max(axis=0), effort_limit=np.where(np.isnan(tau_max), np.inf, tau_max),
    )
    elapsed = time.perf_counter() - started
    design = ExcitationDesign(traj, periods * period, periods, cond, initial, limits, nit, robot.name, base.rank,
                              check_samples, message, elapsed)
    logger.info("excitation for %s: cond %.4g (best start %.4g), %.1f s", robot.name, cond, initial, elapsed)
    return design
