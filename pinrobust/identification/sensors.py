"""Simulated joint logs: what an industrial arm's encoders and torque estimate would record.

:func:`simulate_log` makes the robot follow a joint-space reference exactly and records
what its sensors would report: encoder positions (quantised, with a little noise),
velocities with noise and the joint efforts the true plant needed, plus noise. The effort
is the plant's inverse dynamics ``τ = RNEA_plant(q, q̇, q̈) + D(t, q, q̇)`` (``D``: its
friction and external torque), so a log made from a known :class:`~pinrobust.uncertainty.TruePlant`
tests an identification against the parameters it must find.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Optional

import numpy as np
import pinocchio as pin

from .._validation import float_array, positive_number, seed_value
from ..exceptions import InvalidParameterError, ShapeError
from ..uncertainty.true_plant import TruePlant, friction_torque
from .logs import JointLog

__all__ = ["SensorNoise", "simulate_log", "ENCODER_BITS"]

logger = logging.getLogger(__name__)

#: Encoder resolution of the default sensor model: 20 bits per turn (``2π / 2**20 ≈ 6.0e-6 rad``).
ENCODER_BITS = 20

_MEMORY_LIMIT = 10**8  # samples × joints: 0.8 GB per array, far above any real log


def _noise_parameter(name: str, value, meaning: str) -> np.ndarray:
    """A scalar or per-joint vector of finite values ≥ 0, read-only (its size is checked against a robot later)."""
    arr = float_array(name, value)
    if arr.ndim > 1 or (arr.ndim == 1 and arr.size == 0):
        raise ShapeError(name, "() or (n,): a scalar or one value per joint", arr.shape)
    if not np.all(np.isfinite(arr)):
        raise InvalidParameterError(f"{name} must be finite ({meaning}), got {arr.tolist()}")
    if np.any(arr < 0):
        raise InvalidParameterError(f"{name} must be ≥ 0 ({meaning}), got {arr.tolist()}")
    arr = arr.copy()
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class SensorNoise:
    """The sensors of an industrial arm with joint-torque estimation, as standard deviations.

    Each value is a scalar (every joint) or one value per joint. The logged signals are

    * ``q = Δ · round((q_true + n_q) / Δ)``: the encoder reads the true position with a small
      electrical/mechanical noise ``n_q ~ N(0, position_noise²)`` and reports whole counts of
      ``Δ = position_resolution`` (``Δ = 0``: no quantisation);
    * ``v = q̇_true + n_v``, ``n_v ~ N(0, velocity_noise²)``;
    * ``tau = τ_true + n_τ``, ``n_τ ~ N(0, σ_τ²)`` with ``σ_τ = effort_noise`` [N·m] when given,
      else ``effort_noise_fraction · effortLimit`` of each joint (the URDF's ``effort`` limit).

    Args:
        position_resolution: Encoder count ``Δ`` [rad] (or [m] for a prismatic joint).
        position_noise: Std of the position noise before quantisation [rad] or [m].
        velocity_noise: Std of the velocity noise [rad/s] or [m/s].
        effort_noise: Std of the effort noise [N·m] or [N]; ``None``: ``effort_noise_fraction``
            of each joint's effort limit.
        effort_noise_fraction: Std of the effort noise as a fraction of the joint's effort limit
            (used when ``effort_noise`` is None).

    Defaults (a UR-, KUKA- or Franka-class arm sampled at 1 kHz):

    * ``position_resolution = 2π / 2**20 ≈ 6.0e-6 rad``: 20-bit absolute encoders on the joint
      output are standard on current collaborative arms (UR e-Series, Franka, KUKA iiwa have
      17–24 bits per turn; motor-side encoders through a 100:1 gear are finer still).
    * ``position_noise = 1e-6 rad``: well below one count; the count quantisation (std
      ``Δ/√12 ≈ 1.7e-6 rad``) dominates, as on a real absolute encoder.
    * ``velocity_noise = 1e-3 rad/s``: velocity is estimated from encoder differences; one
      count per 1 ms sample is ``6e-3 rad/s``, and the usual filtering (a few samples) brings
      it to ~1e-3 rad/s.
    * ``effort_noise_fraction = 0.002`` (0.2 % of the limit, e.g. 0.3 N·m on a UR5's 150 N·m
      shoulder, 0.056 N·m on its 28 N·m wrist): between joint torque sensors (Franka, iiwa:
      ~0.05 N·m, about 0.05–0.1 % of the limit) and motor-current torque estimates (UR: ~0.5–1 %
      of the limit, whose error is also largely a bias that identification absorbs in friction).

    :meth:`none` is the noise-free sensor (exact, unquantised signals).

    Raises:
        InvalidParameterError: a value is negative, NaN or infinite.
        ShapeError: a value is neither a scalar nor a vector.
    """

    position_resolution: np.ndarray = 2.0 * math.pi / 2**ENCODER_BITS
    position_noise: np.ndarray = 1e-6
    velocity_noise: np.ndarray = 1e-3
    effort_noise: Optional[np.ndarray] = None
    effort_noise_fraction: np.ndarray = 0.002

    def __post_init__(self) -> None:
        meanings = {
            "position_resolution": "the encoder count [rad] or [m]; 0 for no quantisation",
            "position_noise": "a standard deviation [rad] or [m]",
            "velocity_noise": "a standard deviation [rad/s] or [m/s]",
            "effort_noise": "a standard deviation [N·m] or [N]",
            "effort_noise_fraction": "a standard deviation as a fraction of each joint's effort limit",
        }
        for name, meaning in meanings.items():
            value = getattr(self, name)
            if value is None and name == "effort_noise":
                continue
            object.__setattr__(self, name, _noise_parameter(name, value, meaning))

    @classmethod
    def none(cls) -> "SensorNoise":
        """No noise and no quantisation: the log holds the exact signals."""
        return cls(position_resolution=0.0, position_noise=0.0, velocity_noise=0.0, effort_noise=0.0,
                   effort_noise_fraction=0.0)

    def per_joint(self, robot) -> dict[str, np.ndarray]:
        """The noise of each joint of ``robot``: arrays of size ``nv`` keyed ``position_resolution``,
        ``position_noise``, ``velocity_noise`` and ``effort_noise`` [N·m] (resolved from the
        effort limits when not given).

        Raises:
            ShapeError: a per-joint value does not have one entry per joint.
            InvalidParameterError: the effort noise is taken from effort limits, but a joint's limit
                is zero or not finite (set ``effort_noise`` in N·m instead).
        """
        nv = robot.nv
        out = {}
        for name in ("position_resolution", "position_noise", "velocity_noise", "effort_noise"):
            value = getattr(self, name)
            if value is None:
                limit = np.asarray(robot.model.effortLimit, dtype=float)
                fraction = self._sized("effort_noise_fraction", self.effort_noise_fraction, nv, robot)
                bad = [robot.joint_names[i] for i in range(nv)
                       if fraction[i] > 0 and not (math.isfinite(limit[i]) and limit[i] > 0)]
                if bad:
                    raise InvalidParameterError(
                        f"effort noise is {self.effort_noise_fraction.tolist()} × the effort limit, but "
                        f"{robot.name!r} joints {bad} have effort limits "
                        f"{[float(limit[robot.joint_names.index(b)]) for b in bad]} N·m; expected finite limits "
                        f"> 0 in the URDF, or SensorNoise(effort_noise=<std in N·m>)")
                value = fraction * limit
            out[name] = self._sized(name, value, nv, robot)
        return out

    @staticmethod
    def _sized(name: str, value: np.ndarray, nv: int, robot) -> np.ndarray:
        if value.ndim == 0:
            return np.full(nv, float(value))
        if value.shape != (nv,):
            raise ShapeError(f"SensorNoise.{name} for {robot.name!r} ({nv} joints {robot.joint_names})",
                             f"() or ({nv},)", value.shape)
        return np.array(value)


def _sample_trajectory(trajectory, t: np.ndarray, nv: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(yd, ẏd, ÿd)`` at every time, each ``(N, nv)``: ``trajectory.sample_many(t)`` when it has one
    (a tuple of three ``(N, nv)`` arrays or one ``(3, N, nv)`` array), else one call per sample."""
    shape = (t.size, nv)
    many = getattr(trajectory, "sample_many", None)
    if callable(many):
        out = many(t)
        parts = tuple(np.asarray(x, dtype=float) for x in out) if isinstance(out, (tuple, list)) else None
        if parts is None:
            arr = np.asarray(out, dtype=float)
            parts = tuple(arr) if arr.shape == (3, *shape) else None
        if parts is None or len(parts) != 3 or any(p.shape != shape for p in parts):
            found = [np.shape(p) for p in out] if isinstance(out, (tuple, list)) else np.shape(out)
            raise ShapeError(f"{type(trajectory).__name__}.sample_many(t) for {t.size} times",
                             f"(yd, ẏd, ÿd) each {shape}, or one array {(3, *shape)}", found)
        return parts
    buf = np.empty((3, t.size, nv))
    if hasattr(trajectory, "sample_into"):
        row = np.empty((3, nv))
        for k in range(t.size):
            trajectory.sample_into(float(t[k]), row)
            buf[:, k] = row
    else:
        for k in range(t.size):
            parts = trajectory(float(t[k]))
            if len(parts) != 3 or any(np.shape(p) != (nv,) for p in parts):
                raise ShapeError(f"trajectory({t[k]:.6g})", f"(yd, ẏd, ÿd) each ({nv},)", [np.shape(p) for p in parts])
            buf[0, k], buf[1, k], buf[2, k] = parts
    return buf[0], buf[1], buf[2]


def _disturbance_torque(plant, disturbances: tuple, t: np.ndarray, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``Σ D(t, q, q̇)`` at every sample [N·m], vectorised for a TruePlant's own friction and ``D_ext``."""
    total = np.zeros_like(v)
    for d in disturbances:
        if isinstance(plant, TruePlant) and getattr(d, "__self__", None) is plant \
                and getattr(d, "__func__", None) is TruePlant.disturbance:
            total += friction_torque(plant.viscous, plant.coulomb, v)
            total += np.sin(2 * math.pi * plant.disturbance_frequency * t)[:, None] * plant.disturbance_amplitude
        else:
            for k in range(t.size):
                total[k] += d(float(t[k]), q[k], v[k])
    return total


def simulate_log(plant, trajectory, duration: float, rate: float = 1000.0, noise: Optional[SensorNoise] = None,
                 seed: int = 0, log_acceleration: bool = False) -> JointLog:
    """The log a robot's sensors record while it follows ``trajectory`` exactly.

    Samples at ``t_k = k / rate`` for ``k = 0 … ⌊duration · rate⌋``. At each, the joint state is the
    reference ``(q, q̇, q̈) = (yd, ẏd, ÿd)(t_k)`` and the effort the plant needs is
    ``τ = RNEA_plant(q, q̇, q̈) + Σ D(t, q, q̇)`` (its friction and external torque, see
    :meth:`TruePlant.parts`). The sensors then add noise as :class:`SensorNoise` describes.

    Args:
        plant: A :class:`~pinrobust.uncertainty.TruePlant`, or a :class:`~pinrobust.Robot` (the model
            itself, no friction).
        trajectory: A joint-space :class:`~pinrobust.references.Reference` of size ``nv`` (joint
            coordinates [rad] or [m]); its ``sample_many(t)`` is used when it has one.
        duration: Length of the log [s], > 0.
        rate: Sample rate [Hz], > 0.
        noise: The sensor model; ``None``: the :class:`SensorNoise` defaults (a realistic arm).
            ``SensorNoise.none()`` gives the exact signals.
        seed: Seed of the noise: the same seed gives the same noise, sample by sample (a shorter
            log is the start of a longer one at the same rate).
        log_acceleration: Also record the exact accelerations ``a = ÿd`` (noise-free), as an
            offline differentiation would estimate them; default ``a = None``.

    Returns:
        The log, with the plant's joint names.

    Raises:
        InvalidParameterError: ``plant`` is neither a TruePlant nor a Robot; ``duration``, ``rate``
            or ``seed`` is invalid; the log would be too large; the trajectory is not finite.
        ShapeError: the trajectory's size is not the robot's ``nv``, or a noise vector has the wrong size.
    """
    robot, disturbances = TruePlant.parts(plant)
    duration = positive_number("duration", duration, "the length of the log, [s]")
    rate = positive_number("rate", rate, "the sample rate, [Hz]")
    seed = seed_value("seed", seed)
    if noise is None:
        noise = SensorNoise()
    elif not isinstance(noise, SensorNoise):
        raise InvalidParameterError(f"noise must be a SensorNoise or None (the defaults), got {type(noise).__name__}")
    nv = robot.nv
    size = getattr(trajectory, "size", nv)
    if not callable(trajectory) and not callable(getattr(trajectory, "sample_many", None)):
        raise InvalidParameterError(f"trajectory must be a joint-space Reference (t ↦ (yd, ẏd, ÿd)), "
                                    f"got {type(trajectory).__name__}")
    if size != nv:
        raise ShapeError(f"trajectory {trajectory!r} (size of yd)", f"({nv},): one coordinate per joint of "
                         f"{robot.name!r} {robot.joint_names}", (size,))
    n_samples = int(math.floor(duration * rate * (1 + 1e-12))) + 1
    if n_samples * nv > _MEMORY_LIMIT:
        raise InvalidParameterError(f"duration × rate = {duration:g} s × {rate:g} Hz gives {n_samples} samples of "
                                    f"{nv} joints, over the {_MEMORY_LIMIT:.0e} entries simulate_log holds in memory")
    sigma = noise.per_joint(robot)
    t = np.arange(n_samples) / rate
    q, v, a = _sample_trajectory(trajectory, t, nv)
    finite = np.all(np.isfinite(q) & np.isfinite(v) & np.isfinite(a), axis=1)
    if not np.all(finite):
        k = int(np.flatnonzero(~finite)[0])
        raise InvalidParameterError(f"trajectory is not finite at t = {t[k]:.6g} s (sample {k}): "
                                    f"yd = {q[k].tolist()}, ẏd = {v[k].tolist()}, ÿd = {a[k].tolist()}")
    model, data = robot.model, robot.create_data()
    tau = np.empty_like(v)
    if robot.euclidean:
        for k in range(n_samples):
            tau[k] = pin.rnea(model, data, q[k], v[k], a[k])
    else:
        for k in range(n_samples):
            tau[k] = pin.rnea(model, data, robot.q_from_coordinates(q[k]), v[k], a[k])
    if disturbances:
        tau += _disturbance_torque(plant, disturbances, t, q, v)

    # drawn sample by sample (q, v, τ of sample 0, then of sample 1...): a shorter log with the same seed
    # is the start of a longer one
    draws = np.random.default_rng(seed).standard_normal((n_samples, 3, nv))
    step = sigma["position_resolution"]
    q_log = q + draws[:, 0] * sigma["position_noise"]
    quantised = step > 0
    if np.any(quantised):
        q_log[:, quantised] = np.round(q_log[:, quantised] / step[quantised]) * step[quantised]
    v_log = v + draws[:, 1] * sigma["velocity_noise"]
    tau_log = tau + draws[:, 2] * sigma["effort_noise"]
    logger.debug("simulated %d samples of %r at %g Hz (effort noise std %s N·m)", n_samples, robot.name, rate,
                 np.array2string(sigma["effort_noise"], precision=3))
    return JointLog(t, q_log, v_log, tau_log, tuple(robot.joint_names), a.copy() if log_acceleration else None)
