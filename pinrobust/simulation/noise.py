"""Measurement noise for zero-order-hold runs: what the law is fed is ``(q(t_k) + δ_k, q̇(t_k) + n_k)``.

:func:`pinrobust.simulate` (``velocity_noise=``, ``position_noise=``) calls each noise model once per control
sample, as ``n_k = velocity_noise(t_k, q_k, q̇_k)`` [rad/s] and ``δ_k = position_noise(t_k, q_k, q̇_k)`` [rad] with
the *true* state, feeds the controller the measured state and records both
(:attr:`SimulationResult.velocity_noise <pinrobust.simulation.SimulationResult.velocity_noise>`,
:attr:`~pinrobust.simulation.SimulationResult.position_noise`). The sampled law's certificate covers the run when it
was proven for bounds ``ε_v``, ``ε_q`` with ``|n_k| ≤ ε_v``, ``|δ_k| ≤ ε_q`` at every recorded sample (per joint,
``|n_k,i| ≤ ε_v,i``, for per-joint bounds)
(``SampledRobustTracking.certify(..., velocity_noise=ε_v, position_noise=ε_q)``; §10–§11 of
docs/sampled-data-certificate-draft.md).

The models are the same for both kinds; ``bound`` is in the unit of the kind they are passed as (rad/s for
velocity noise, rad for position noise). :class:`RandomNoise` (uniform in the ball ``|n| ≤ bound``, or in the box
``|n_i| ≤ bound_i``),
:class:`SquareWaveNoise` (``±bound`` along one direction, the sign flipped every ``flip_every`` seconds: a constant
bias with ``math.inf``, bang-bang with the control period), :class:`HidingNoise` (``bound`` along ``s = ė − σe``:
the law's ``s̃ = s − n + σδ`` is ``|s| − bound`` long as velocity noise, ``|s| − |σ|·bound`` as position noise: the
adversary that hides the error from the robust term) and :class:`HeavyNoise` (``±bound`` along
``M̂(q)``'s top eigenvector, against ``x = Lᵀs``: the largest ``|Lᵀn| = ℓ·bound`` the certificate allows). Any
callable ``(t, q, v) -> vector`` of shape ``(nv,)`` is accepted; a wrong shape or a non-finite value is a package
error at the sample it occurs.
"""

from __future__ import annotations

import math
from typing import Callable, Optional

import numpy as np

from .._validation import float_array, nonnegative_number, positive_number
from ..exceptions import InvalidParameterError

__all__ = ["MeasurementNoise", "RandomNoise", "SquareWaveNoise", "HidingNoise",
           "HeavyNoise"]

#: ``noise(t, q, v) -> n`` [rad/s for velocity noise, rad for position noise], called once per control sample with
#: the true state.
MeasurementNoise = Callable[[float, np.ndarray, np.ndarray], np.ndarray]


_BOUND = "a bound on the measurement error [rad/s for velocity noise, rad for position noise]"


def largest_noise(noise) -> float:
    """``max_k |n_k|`` of a recorded noise ``(T, nv)`` (0 for ``None`` or an empty record)."""
    return 0.0 if noise is None or not len(noise) else float(np.linalg.norm(noise, axis=1).max())


def _reference(reference):
    """The run's reference, checked callable (the adversaries read the error against it)."""
    if not callable(reference):
        raise InvalidParameterError(f"reference must be the run's reference, t ↦ (yd, ẏd, ÿd), got "
                                    f"{type(reference).__name__}")
    return reference


def _s(reference, sigma: float, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``s = ė − σe`` of the true state ``(q, v)`` against ``reference`` at ``t`` (joint space)."""
    yd, yd_dot, _ = reference(t)
    return (np.asarray(yd_dot) - v) - sigma * (np.asarray(yd) - q)


def _sigma(sigma) -> float:
    """``σ < 0`` [1/s], the law's: the adversaries read ``s = ė − σe`` with it."""
    value = float(sigma) if isinstance(sigma, (int, float, np.floating)) else math.nan
    if not (value < 0 and math.isfinite(value)):
        raise InvalidParameterError(f"sigma must be the law's σ, a finite number < 0 [1/s] (the adversary reads "
                                    f"s = ė − σe), got {sigma!r}")
    return value


class RandomNoise:
    """``n_k`` uniform in the ball ``|n| ≤ bound`` (a number), or in the box ``|n_i| ≤ bound_i`` (per-joint bounds),
    independent per sample: a pure function of ``(seed, t)`` (the draw is seeded by the seed and the sample time in
    ns), so the same seed gives the same noise at the same sample however often it is called — :func:`simulate`'s
    check before the run does not shift the sequence, and two runs at the same rate see the same noise.

    Args:
        bound: ``ε ≥ 0`` [rad/s as velocity noise, rad as position noise]: the Euclidean bound over the joints, or
            ``nv`` per-joint bounds (what ``certify(velocity_noise=...)`` takes in either form).
        nv: The robot's velocity dimension (``robot.nv``); optional with per-joint bounds (their length).
        seed: An integer ≥ 0 (the same seed, the same noise).
    """

    def __init__(self, bound, nv: Optional[int] = None, seed: int = 0):
        per_joint = np.ndim(bound) != 0
        if nv is None and per_joint:
            nv = len(bound)  # per-joint bounds say the dimension themselves
        if not (isinstance(nv, (int, np.integer)) and nv > 0):
            raise InvalidParameterError(f"nv must be the robot's velocity dimension, an integer > 0 (needed with one "
                                        f"Euclidean bound), got {nv!r}")
        if not per_joint:
            self.bound = nonnegative_number("bound", bound, _BOUND)
        else:
            eps = float_array("bound", bound)
            if eps.shape != (nv,) or not np.all(np.isfinite(eps)) or np.any(eps < 0):
                raise InvalidParameterError(f"bound must be a number ≥ 0 (Euclidean) or {nv} per-joint bounds ≥ 0, got "
                                            f"{eps.size} values {eps.tolist()}")
            self.bound = eps
        if not (isinstance(seed, (int, np.integer)) and seed >= 0):
            raise InvalidParameterError(f"seed must be an integer ≥ 0, got {seed!r}")
        self.nv, self.seed = int(nv), int(seed)

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        rng = np.random.default_rng([self.seed, int(round(abs(t) * 1e9)), int(t < 0)])  # the sample's own draw
        if np.ndim(self.bound):  # the box
            return self.bound * rng.uniform(-1.0, 1.0, self.nv)
        d = rng.standard_normal(self.nv)
        return self.bound * rng.uniform() ** (1.0 / self.nv) * d / np.linalg.norm(d)


class SquareWaveNoise:
    """``n(t) = ±bound · d/|d|``, the sign ``(−1)^⌊t/flip_every⌋``: a constant bias for ``math.inf``,
    bang-bang at every sample for ``flip_every = h`` (the sign is read at ``t + 1e-9 flip_every``, so a sample time
    that is a multiple of ``flip_every`` up to rounding starts its half-wave).

    Args:
        bound: ``ε ≥ 0`` [rad/s or rad]: ``|n| = bound`` at every sample.
        direction: A nonzero vector of the robot's velocity dimension (e.g. ``np.eye(robot.nv)[5]``: one joint).
        flip_every: The half-period of the sign [s] (``math.inf``: a constant bias).
    """

    def __init__(self, bound: float, direction, flip_every: float = math.inf):
        self.bound = nonnegative_number("bound", bound, _BOUND)
        d = float_array("direction", direction)
        if d.ndim != 1 or not np.all(np.isfinite(d)) or not np.linalg.norm(d) > 0:
            raise InvalidParameterError(f"direction must be a finite nonzero vector, got {d.tolist()}")
        self.direction = d / np.linalg.norm(d)
        self.flip_every = (math.inf if flip_every == math.inf else
                           positive_number("flip_every", flip_every, "the half-period of the sign [s] (inf: a bias)"))

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        sign = 1.0 if self.flip_every == math.inf else (-1.0) ** (math.floor(t / self.flip_every + 1e-9) % 2)
        return sign * self.bound * self.direction


class HidingNoise:
    """``n = bound · s/|s|`` with ``s = ė − σe`` of the true state against ``reference`` (joint space): as velocity
    noise the measured ``s̃ = s − n`` is ``|s| − bound`` long, as position noise ``s̃ = s + σδ`` is ``|s| − |σ| bound``
    long (and ``ẽ = e − δ``), so the robust term sees less error than there is (0 where ``s = 0``).

    Args:
        bound: ``ε ≥ 0`` [rad/s or rad]. reference: The run's reference (``t ↦ (yd, ẏd, ÿd)``).
        sigma: The law's ``σ < 0`` [1/s] (one number: the sampled law's certificate has one σ).
    """

    def __init__(self, bound: float, reference, sigma: float):
        self.bound = nonnegative_number("bound", bound, _BOUND)
        self.reference, self.sigma = _reference(reference), _sigma(sigma)

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        s = _s(self.reference, self.sigma, t, q, v)
        ns = float(np.linalg.norm(s))
        return np.zeros_like(s) if ns == 0 else self.bound * s / ns


class HeavyNoise:
    """``n = ±bound · v₁`` with ``v₁`` the top eigenvector of the nominal ``M̂(q)`` (``robot``'s), the sign that aligns
    ``Lᵀn`` with ``x = Lᵀs`` (``(Lᵀv₁)·(Lᵀs) = λ₁ v₁·s``), ``s = ė − σe`` of the true state against ``reference``: the
    measured ``x − Lᵀn`` shrinks by up to ``√λ₁ bound`` (as position noise, ``x + σLᵀδ`` by ``|σ|√λ₁ bound``), the most
    a noise of that size can hide in the metric of M̂.

    Args:
        bound: ``ε ≥ 0`` [rad/s or rad]. reference: The run's reference. sigma: The law's ``σ < 0`` [1/s].
        robot: The nominal :class:`~pinrobust.Robot` (the controller's model, whose ``M̂`` the law uses).
    """

    def __init__(self, bound: float, reference, sigma: float, robot):
        from ..robot import Robot

        self.bound = nonnegative_number("bound", bound, _BOUND)
        reference = _reference(reference)
        if not isinstance(robot, Robot):
            raise InvalidParameterError(f"robot must be the nominal pinrobust.Robot (the controller's model, whose M̂ "
                                        f"the law uses), got {type(robot).__name__}")
        self.robot, self.reference, self.sigma = robot, reference, _sigma(sigma)
        self._data = robot.create_data()

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        from ..robot.checks import full_mass_matrix

        v1 = np.linalg.eigh(full_mass_matrix(self.robot.model, self._data, q))[1][:, -1]
        s = _s(self.reference, self.sigma, t, q, v)
        return (self.bound if float(v1 @ s) >= 0 else -self.bound) * v1
