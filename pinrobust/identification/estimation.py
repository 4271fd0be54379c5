"""Least-squares identification of base parameters and friction from a joint log, with their covariance.

The steps of :func:`identify` (docs/identification.md derives and justifies each):

1. **Signals.** ``q`` and ``q̇`` are low-passed by a zero-phase Butterworth filter (cut-off
   ``cutoff`` Hz, well above the excitation's bandwidth) and ``q̈`` is the central difference of the
   filtered ``q̇`` (or the logged ``q̈``, filtered alike). The **effort is not filtered**: its
   sensor noise stays white, which is what makes the covariance below honest. Samples within
   ``0.2 s`` of either end (the filter's transient) are dropped.
2. **Rows.** One equation per joint and sample, ``τ_i = Y_b,i(q, q̇, q̈) β``; a joint's equation
   is dropped where ``|q̇_i| < min_speed``: Coulomb friction switches sign there, and a filtered
   speed cannot say on which side the robot was.
3. **Units and sign.** Each joint's effort is regressed on the nominal model's inverse dynamics
   along the log; a slope that is negative (sign convention) or off by more than a factor
   ``unit_tolerance`` (units) is refused, before any fit.
4. **Weighted least squares.** Ordinary least squares, then each joint's rows are weighted by
   the inverse of its residual standard deviation and solved again.
5. **Identifiability.** The weighted regressor's columns, scaled to unit norm, must have a condition
   number below ``max_condition``; otherwise the weakest directions name the base parameters the
   data cannot separate (:class:`~pinrobust.exceptions.NotIdentifiableError`).
6. **Covariance.** ``Σ_β = s² (Y_wᵀ Y_w)⁻¹``, inflated by the residuals' measured autocorrelation
   (a Bartlett-window long-run variance factor, ≥ 1: the filtered ``q̈`` leaves slowly varying
   errors in the regressor).

The result is an :class:`Estimate`; :func:`pinrobust.identification.identify` turns it into a
physically consistent model and a confidence set.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Optional

import numpy as np
import pinocchio as pin
import scipy.signal as signal

from .._validation import positive_number, real_number
from ..exceptions import IdentificationError, NotIdentifiableError
from ..robot import Robot
from ..uncertainty.true_plant import COULOMB_SMOOTHING
from .parameters import BaseParameters

__all__ = ["Estimate", "estimate", "prepare_signals", "check_effort_convention"]

logger = logging.getLogger(__name__)

#: Seconds dropped at each end of a log: the zero-phase filter's transient.
EDGE = 0.2


@dataclass(frozen=True)
class Signals:
    """The samples a fit uses: filtered ``q``, ``q̇``, ``q̈`` and the raw effort, trimmed at the ends."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    tau: np.ndarray


def prepare_signals(log, cutoff: float, order: int = 4) -> Signals:
    """Filter ``q``, ``q̇`` (and a logged ``q̈``) with a zero-phase Butterworth low-pass, differentiate, trim.

    Args:
        log: A :class:`~pinrobust.identification.logs.JointLog` (already in the robot's joint order).
        cutoff: Filter cut-off [Hz]; must be below 0.4 × the sample rate.
        order: Butterworth order (the zero-phase pass doubles it).

    Raises:
        IdentificationError: a cut-off above 0.4 × the log's rate, or a log shorter than its
            trimmed ends plus one second.
    """
    cutoff = positive_number("cutoff", cutoff, "the low-pass cut-off of q and q̇, [Hz]")
    t = np.asarray(log.t, dtype=float)
    rate = (len(t) - 1) / (t[-1] - t[0]) if len(t) > 1 else 0.0
    if not cutoff < 0.4 * rate:
        raise IdentificationError(
            f"cutoff {cutoff:g} Hz is too high for a log sampled at {rate:.4g} Hz; expected below "
            f"0.4 × the rate ({0.4 * rate:.4g} Hz)")
    if t[-1] - t[0] < 2 * EDGE + 1.0:
        raise IdentificationError(
            f"the log lasts {t[-1] - t[0]:.3g} s; identification needs at least {2 * EDGE + 1.0:g} s (and tens "
            f"of seconds of excitation to be useful)")
    b, a = signal.butter(order, cutoff / (0.5 * rate))
    qf = signal.filtfilt(b, a, log.q, axis=0)
    vf = signal.filtfilt(b, a, log.v, axis=0)
    if log.a is not None:
        af = signal.filtfilt(b, a, log.a, axis=0)
    else:
        af = np.gradient(vf, t, axis=0)
    keep = (t >= t[0] + EDGE) & (t <= t[-1] - EDGE)
    return Signals(t[keep], qf[keep], vf[keep], af[keep], np.asarray(log.tau, dtype=float)[keep])


def check_effort_convention(robot: Robot, sig: Signals, unit_tolerance: float = 3.0) -> np.ndarray:
    """Per-joint slope of the logged effort on the nominal model's inverse dynamics along the log.

    Each joint's effort is fitted as ``slope × τ_model + F_v q̇ + F_c tanh(q̇/v_s)`` (friction apart, since the
    nominal model has none). A slope near 1 means the effort is in N·m with Pinocchio's sign convention (``τ = M q̈ + N``);
    the nominal model may be wrong by tens of percent, not by a sign or a factor of
    ``unit_tolerance``. Joints whose predicted torque is too small to judge (rms below 1 % of
    the largest joint's) are skipped.

    Raises:
        IdentificationError: a negative slope (effort sign flipped) or one outside
            ``[1/unit_tolerance, unit_tolerance]`` (wrong units, e.g. mN·m or motor current), naming the joints.
    """
    model, data = robot.model, robot.create_data()
    step = max(1, len(sig.t) // 2000)
    pred = np.array([pin.rnea(model, data, sig.q[i], sig.v[i], sig.a[i]) for i in range(0, len(sig.t), step)])
    meas = sig.tau[::step]
    rms = np.sqrt(np.mean(pred**2, axis=0))
    slopes = np.full(robot.nv, np.nan)
    judged = rms > 0.01 * rms.max()
    v = sig.v[::step]
    for j in np.flatnonzero(judged):
        # effort ≈ slope × model torque + viscous + Coulomb: friction (which the nominal model lacks, and which
        # can exceed a light wrist's rigid-body torque) goes into its own columns, not into the slope
        X = np.column_stack([pred[:, j], v[:, j], np.tanh(v[:, j] / COULOMB_SMOOTHING)])
        slopes[j] = float(np.linalg.lstsq(X, meas[:, j], rcond=None)[0][0])
    names = robot.joint_names
    flipped = [names[j] for j in np.flatnonzero(judged) if slopes[j] < 0]
    if flipped:
        raise IdentificationError(
            f"the logged effort of {', '.join(flipped)} runs against the model's inverse dynamics (slopes "
            f"{', '.join(f'{slopes[j]:.3g}' for j in np.flatnonzero(judged) if slopes[j] < 0)}): expected "
            f"τ = M(q) q̈ + N(q, q̇) + friction (Pinocchio's convention, the torque the actuator applies); "
            f"negate those columns if the log records the opposite sign")
    off = [j for j in np.flatnonzero(judged) if not (1 / unit_tolerance <= slopes[j] <= unit_tolerance)]
    if off:
        raise IdentificationError(
            f"the logged effort of {', '.join(names[j] for j in off)} is {', '.join(f'{slopes[j]:.3g}' for j in off)} "
            f"× the model's inverse dynamics: expected N·m (N for prismatic joints) within a factor "
            f"{unit_tolerance:g} of the model; is the effort in other units (mN·m, A of motor current) or scaled "
            f"by a gear ratio?")
    return slopes


@dataclass(frozen=True)
class Estimate:
    """Weighted least-squares base parameters and their covariance.

    Attributes:
        base: The :class:`~pinrobust.identification.parameters.BaseParameters` estimated.
        beta: Estimated base parameters ``β̂`` (rank,).
        covariance: ``Σ_β`` (rank × rank), including the autocorrelation factor.
        residual_std: Per-joint standard deviation of the effort residual [N·m].
        residual_norm_quantiles: ``|r(t)|`` (Euclidean over joints) [N·m] at probabilities
            0.5, 0.9, 0.95, 0.99, 1.0 over the samples used.
        rows: Equations used.
        samples: Samples used.
        condition_number: Of the weighted, column-scaled regressor.
        correlation_factor: The largest joint's autocorrelation inflation of its rows' variance (≥ 1; each
            joint's own factor enters the covariance, a sandwich).
        slopes: The per-joint unit/sign check (NaN where not judged).
    """

    base: BaseParameters
    beta: np.ndarray
    covariance: np.ndarray
    residual_std: np.ndarray
    residual_norm_quantiles: dict
    rows: int
    samples: int
    condition_number: float
    correlation_factor: float
    slopes: np.ndarray

    @property
    def standard_errors(self) -> np.ndarray:
        """``sqrt(diag Σ_β)``, in each base parameter's units."""
        return np.sqrt(np.diag(self.covariance))


def _long_run_factors(res: np.ndarray, mask: np.ndarray, lags: int) -> tuple[np.ndarray, np.ndarray]:
    """Per joint, the Bartlett-window long-run variance of its residual series over its variance (≥ 1), and
    that variance.

    ``res`` (N, n) weighted residuals (0 where masked), ``mask`` (N, n) rows used.
    """
    factors = np.ones(res.shape[1])
    variances = np.zeros(res.shape[1])
    for j in range(res.shape[1]):
        r, m = res[:, j], mask[:, j]
        var = np.sum(r[m] ** 2) / max(m.sum(), 1)
        variances[j] = var
        if var == 0:
            continue
        total = 1.0
        for k in range(1, lags + 1):
            both = m[k:] & m[:-k]
            if both.sum() < 10:
                break
            rho = float(np.sum(r[k:][both] * r[:-k][both]) / both.sum() / var)
            total += 2.0 * (1.0 - k / (lags + 1.0)) * rho
        factors[j] = max(total, 1.0)
    return factors, variances


def estimate(
    robot: Robot,
    log,
    cutoff: float = 10.0,
    min_speed: float = 0.05,
    max_condition: float = 1e6,
    unit_tolerance: float = 3.0,
    base: Optional[BaseParameters] = None,
    check_convention: bool = True,
) -> Estimate:
    """Weighted least squares of the base parameters (rigid body and friction) from ``log``.

    Args:
        robot: The nominal model (its kinematics; its inertias only for the unit/sign check).
        log: A :class:`~pinrobust.identification.logs.JointLog` with the robot's joints.
        cutoff: Low-pass cut-off of ``q`` and ``q̇`` [Hz] (default 10 Hz: 20× a 0.5 Hz excitation).
        min_speed: A joint's equation is dropped where ``|q̇_i|`` is below this [rad/s].
        max_condition: Largest condition number of the column-scaled weighted regressor accepted.
        unit_tolerance: Largest factor between logged and predicted effort (step 3).
        base: Precomputed base parameters of ``robot`` (default: computed).
        check_convention: Run the unit/sign check (step 3).

    Raises:
        IdentificationError: a bad cut-off, too short a log, an effort unit/sign mismatch, too few rows.
        NotIdentifiableError: the data do not separate some base parameters (named).
    """
    min_speed = real_number("min_speed", min_speed, "speed below which a joint's equation is dropped, [rad/s]")
    if min_speed < 0:
        raise IdentificationError(f"min_speed must be ≥ 0 [rad/s], got {min_speed}")
    max_condition = positive_number("max_condition", max_condition, "largest accepted condition number")
    base = base or BaseParameters.for_robot(robot)
    log = log.select(robot.joint_names)
    sig = prepare_signals(log, cutoff)
    slopes = check_effort_convention(robot, sig, unit_tolerance) if check_convention else np.full(robot.nv, np.nan)
    N, n, p = len(sig.t), robot.nv, base.rank
    mask = np.abs(sig.v) >= min_speed
    Y = base.stack(sig.q, sig.v, sig.a)  # (N n, p), sample-major
    y = sig.tau.reshape(-1)
    used = mask.reshape(-1)
    rows = int(used.sum())
    if rows < 2 * p:
        raise IdentificationError(
            f"only {rows} equations have |q̇_i| ≥ min_speed = {min_speed:g} rad/s; expected at least {2 * p} "
            f"(twice the {p} base parameters): the log barely moves (excite every joint, or lower min_speed)")
    Yu, yu = Y[used], y[used]
    joint = np.tile(np.arange(n), N)[used]
    scale0 = np.linalg.norm(Yu, axis=0)
    scale0[scale0 == 0] = 1.0
    beta0 = np.linalg.lstsq((Yu / scale0).T @ (Yu / scale0), (Yu / scale0).T @ yu, rcond=None)[0] / scale0
    r0 = yu - Yu @ beta0
    sd = np.array([np.std(r0[joint == j]) if np.any(joint == j) else 0.0 for j in range(n)])
    if np.any(sd[np.bincount(joint, minlength=n) > 0] == 0):
        raise IdentificationError("a joint's effort is fitted exactly (zero residual): is the effort column a "
                                  "model prediction rather than a measurement?")
    sd = np.where(sd > 0, sd, 1.0)
    w = 1.0 / sd[joint]
    Yw, yw = Yu * w[:, None], yu * w
    colnorm = np.linalg.norm(Yw, axis=0)
    silent = np.flatnonzero(colnorm <= 1e-10 * colnorm.max())  # zero up to rounding: unit scaling would hide it
    if silent.size:
        names = [base.names[i] for i in silent]
        raise NotIdentifiableError(names, f"the log never excites {', '.join(names)}: their regressor columns are "
                                          f"zero over the rows used; excite the joints they belong to")
    Ys = Yw / colnorm
    # normal equations of the column-scaled system: Ysᵀ Ys = V diag(s²) Vᵀ gives Ys's singular values s and
    # right singular vectors V in one small eigen-decomposition (cond(Ys) ≤ max_condition = 1e6 keeps the
    # squared conditioning within double precision); the tall matrix is only multiplied, never factored
    lam, V = np.linalg.eigh(Ys.T @ Ys)
    lam, V = lam[::-1], V[:, ::-1]
    s = np.sqrt(np.maximum(lam, 0.0))
    Vt = V.T
    cond = float(s[0] / s[-1]) if s[-1] > 0 else math.inf
    if not cond <= max_condition:
        weak = np.flatnonzero(s < s[0] / max_condition)
        involved = sorted({int(i) for k in weak for i in np.flatnonzero(np.abs(Vt[k]) > 0.2)})
        names = [base.names[i] for i in involved]
        raise NotIdentifiableError(
            names,
            f"the log does not separate {len(weak)} combination(s) of base parameters (condition number "
            f"{cond:.3g} > max_condition {max_condition:.3g}); involved: {', '.join(names)}. Excite the joints "
            f"they belong to over their range (pinrobust.identification.design_excitation), or log longer")
    beta_s = V @ ((Vt @ (Ys.T @ yw)) / s**2)
    beta = beta_s / colnorm
    res = yw - Yw @ beta
    dof = rows - p
    B_inv = (Vt.T / s**2) @ Vt  # (Ysᵀ Ys)⁻¹
    full_res = np.zeros(N * n)
    full_res[used] = res
    lags = int(math.ceil(2.0 * (N - 1) / (sig.t[-1] - sig.t[0]) / cutoff))
    factors, variances = _long_run_factors(full_res.reshape(N, n), mask, lags)
    # sandwich: each joint's rows carry their own residual variance and long-run factor,
    # (rows/dof) B⁻¹ (Σ_j f_j v_j Ys,jᵀ Ys,j) B⁻¹ (= s² B⁻¹ when every f_j = v_j = 1)
    meat = np.zeros((p, p))
    for j in range(n):
        rows_j = Ys[joint == j]
        meat += factors[j] * variances[j] * (rows_j.T @ rows_j)
    cov = (rows / dof) * (B_inv @ meat @ B_inv) / np.outer(colnorm, colnorm)
    cov = 0.5 * (cov + cov.T)
    factor = float(factors.max())
    raw = np.where(mask, (y - Y @ beta).reshape(N, n), 0.0)
    norms = np.linalg.norm(raw, axis=1)
    quant = {str(pq): float(np.quantile(norms, pq)) for pq in (0.5, 0.9, 0.95, 0.99, 1.0)}
    resid_sd = np.array([np.std(raw[mask[:, j], j]) if mask[:, j].any() else 0.0 for j in range(n)])
    logger.info("identified %d base parameters from %d equations (cond %.3g, correlation factor %.3g)",
                p, rows, cond, factor)
    return Estimate(base, beta, cov, resid_sd, quant, rows, int(N), cond, float(factor), slopes)
