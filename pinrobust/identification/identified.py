"""From a joint log to an identified model, its confidence set and the law's bounds: :func:`identify`.

::

    import pinrobust as pr
    from pinrobust.identification import identify, read_log

    nominal = pr.load_robot("ur5")
    ident = identify(nominal, read_log("excitation.csv"), confidence=0.95)
    print(ident.summary())
    unc = ident.bounds(configurations=ident.configurations_along(ref, duration=3.0))
    law = pr.RobustTracking(ident.robot, sigma=-4, omega=4, theta=0.05, uncertainty=unc)

The controller's model is ``ident.robot`` (the physically consistent fit). The law's ``N̂`` has no
friction, so the identified friction is applied as a feed-forward beside it,
``u = law.step(...) + ident.friction(t, q, q̇)``, and the bounds are for the error that remains
(``compensate_friction=True``, the default). In :func:`pinrobust.simulate` the feed-forward is
``disturbance=ident.feedforward_disturbance``: ``M q̈ + N + F = u + F̂`` is the same loop as
``M q̈ + N + (F − F̂) = u``, so the plant, the monitor and the verdict see exactly that loop.
With ``compensate_friction=False`` all of the friction is model error, bounded in ``ψ̄_N``.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Union

import numpy as np

from .._validation import count, real_number, seed_value
from ..exceptions import InvalidParameterError
from ..robot import Robot, write_urdf
from ..uncertainty import JointFriction, TruePlant, Uncertainty
from .confidence_set import ParameterSet, check_confidence
from .consistency import ConsistentFit, consistent_parameters
from .estimation import Estimate, estimate
from .parameters import BaseParameters
from .region import ConfigurationTube

__all__ = ["Identification", "identify"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Identification:
    """What :func:`identify` found.

    Attributes:
        nominal: The model the identification started from (its kinematics; its inertias filled the
            directions the data cannot see).
        robot: The identified model (physically consistent: every body's pseudo-inertia ≻ 0), for the
            controller.
        viscous: Identified viscous friction per joint [N·m·s/rad].
        coulomb: Identified Coulomb friction per joint [N·m].
        estimate: The least-squares :class:`~pinrobust.identification.estimation.Estimate`.
        fit: The physically consistent :class:`~pinrobust.identification.consistency.ConsistentFit`.
        parameter_set: The confidence ellipsoid (:class:`~pinrobust.identification.confidence_set.ParameterSet`).
        seconds: Wall time of the identification [s].
    """

    nominal: Robot
    robot: Robot
    viscous: np.ndarray
    coulomb: np.ndarray
    estimate: Estimate
    fit: ConsistentFit
    parameter_set: ParameterSet
    seconds: float
    compensate_friction: bool = True

    @property
    def friction(self) -> JointFriction:
        """The identified friction ``F̂(q̇)`` as a callable ``(t, q, q̇) → torque`` [N·m]: the feed-forward to add
        to the law's torque when :attr:`compensate_friction` (the bounds assume it then)."""
        return JointFriction(self.viscous.copy(), self.coulomb.copy())

    @property
    def feedforward_disturbance(self) -> Optional[JointFriction]:
        """``−F̂(q̇)``: the friction feed-forward seen from the plant, for ``simulate(..., disturbance=...)``
        (None without compensation)."""
        if not self.compensate_friction:
            return None
        return JointFriction(-self.viscous, -self.coulomb)

    @property
    def confidence(self) -> float:
        return self.parameter_set.confidence

    @property
    def residual_bound(self) -> float:
        """The ``confidence``-quantile of ``|τ − Y_b β̂|`` over the samples [N·m]: what the model does not
        explain, sensor noise included (a conservative ``d`` for :meth:`bounds`)."""
        q = self.estimate.residual_norm_quantiles
        key = min(q, key=lambda k: abs(float(k) - self.confidence))
        return float(q[key]) if float(key) >= self.confidence else float(q["1.0"])

    def covers(self, plant: Union[TruePlant, Robot]) -> bool:
        """The plant's base parameters (friction included) lie in the confidence set."""
        return self.parameter_set.contains(plant)

    def bounds(self, phi="cholesky", disturbance: Union[float, str] = 0.0, configurations=None,
               margin: float = 1.2, region=None) -> Uncertainty:
        """The law's ``r0`` and ``ψ̄_N(q, q̇)`` for the controller model :attr:`robot`, at :attr:`confidence`.

        Args:
            phi: Φ = Cholesky (the proofs need it).
            disturbance: ``d`` [N·m], a bound on torques no parameter explains (unmodelled dynamics, an
                external load), or ``"residual"`` for :attr:`residual_bound` (conservative: it counts the
                effort sensor's noise as a torque). Default 0: the model class (rigid body + viscous and
                Coulomb friction) is taken as exact, residuals as sensor noise.
            configurations: Where the controller will operate (``(K, nq)``, e.g.
                :meth:`configurations_along`): ``r0`` over them (estimated between samples), else
                ``r0`` proven at every configuration (sound, looser).
            margin: Factor ≥ 1 on a sampled ``r0``.
            region: A :class:`~pinrobust.identification.ConfigurationTube` (e.g. :meth:`tube_along`):
                ``r0`` proven over it (valid while the guarantee keeps the error inside it).

        See :meth:`ParameterSet.bounds <pinrobust.identification.confidence_set.ParameterSet.bounds>`.
        """
        if isinstance(disturbance, str):
            if disturbance != "residual":
                raise InvalidParameterError(
                    f"disturbance must be a bound ≥ 0 [N·m] or 'residual', got {disturbance!r}")
            disturbance = self.residual_bound
        return self.parameter_set.bounds(self.robot, phi, disturbance, configurations, margin, region)

    def tube_along(self, reference, duration: float, width: float = 0.1) -> "ConfigurationTube":
        """The configurations within ``width`` [rad] of ``reference`` on ``[0, duration]``, joint by joint: the
        region :meth:`bounds` proves ``r0`` over with ``region=``."""
        return ConfigurationTube(reference, duration, width)

    def configurations_along(self, reference, duration: float, spread: float = 0.1, samples: int = 200,
                             seed: int = 0) -> np.ndarray:
        """Configurations on and around a joint-space reference: ``yd(t)`` at ``samples`` times in
        ``[0, duration]`` plus uniform offsets up to ``spread`` [rad] per joint (the tube the tracking error
        may leave). For :meth:`bounds`'s ``configurations``."""
        duration = real_number("duration", duration, "the time span of the reference, [s]")
        spread = real_number("spread", spread, "largest offset from the reference, [rad]")
        samples = count("samples", samples, "configurations to sample", minimum=1)
        if duration < 0 or spread < 0:
            raise InvalidParameterError(f"duration and spread must be ≥ 0, got {duration} s and {spread} rad")
        rng = np.random.default_rng(seed_value("seed", seed))
        out = []
        for t in np.linspace(0.0, duration, samples):
            yd = np.asarray(reference(float(t))[0], dtype=float)
            out.append(self.robot.q_from_coordinates(yd + rng.uniform(-spread, spread, yd.shape)))
        return np.array(out)

    def write_urdf(self, path) -> Path:
        """The identified model as a URDF (inertias; friction as each joint's ``<dynamics>``), for
        :func:`pinrobust.load_robot`."""
        return write_urdf(self.robot, path, damping=self.viscous, friction=self.coulomb)

    def to_json(self) -> dict:
        """A JSON-serialisable summary (no arrays of samples)."""
        est = self.estimate
        ranges = self.parameter_set.friction_ranges()
        return {
            "robot": self.nominal.name,
            "joints": list(self.robot.joint_names),
            "confidence": self.confidence,
            "base_parameters": est.base.rank,
            "base_parameter_names": list(est.base.names),
            "base_parameter_estimates": est.beta.tolist(),
            "base_parameter_standard_errors": est.standard_errors.tolist(),
            "unidentifiable": list(est.base.unidentifiable),
            "equations": est.rows,
            "samples": est.samples,
            "condition_number": est.condition_number,
            "correlation_factor": est.correlation_factor,
            "residual_std": est.residual_std.tolist(),
            "residual_bound": self.residual_bound,
            "consistency_misfit": self.fit.misfit,
            "chi2_radius": self.parameter_set.radius ** 2,
            "masses": [float(self.robot.model.inertias[j].mass) for j in range(1, self.robot.model.njoints)],
            "viscous": self.viscous.tolist(),
            "coulomb": self.coulomb.tolist(),
            "friction_ranges": {j: {k: list(v) for k, v in d.items()} for j, d in ranges.items()},
            "seconds": self.seconds,
        }

    def summary(self) -> str:
        """A few lines: data, fit, the set and friction."""
        est, ps = self.estimate, self.parameter_set
        names = self.robot.joint_names
        lines = [
            f"identified {self.nominal.name}: {est.base.rank} base parameters from {est.rows} equations "
            f"({est.samples} samples), condition number {est.condition_number:.3g}, in {self.seconds:.1f} s",
            f"residual std per joint [N·m]: {np.array2string(est.residual_std, precision=3)}; "
            f"|r| ≤ {self.residual_bound:.3g} N·m in {self.confidence:.0%} of samples",
            f"confidence set: ellipsoid of {ps.dimension} base parameters at {self.confidence:g} "
            f"(χ² radius {ps.radius ** 2:.3g}; covariance × {est.correlation_factor:.3g} for correlated residuals); "
            f"physically consistent fit misfit {self.fit.misfit:.3g} (χ² units)",
            "masses [kg]: " + ", ".join(
                f"{self.robot.model.names[j]} {self.robot.model.inertias[j].mass:.4g}"
                + (" (no torque depends on it)" if f"{self.robot.model.names[j]}.m" in est.base.unidentifiable else "")
                for j in range(1, self.robot.model.njoints)),
        ]
        ranges = ps.friction_ranges()
        fr = []
        for j, name in enumerate(names):
            r = ranges.get(name, {})
            v, c = r.get("viscous"), r.get("coulomb")
            fr.append(f"{name} F_v {self.viscous[j]:.3g}" + (f" [{v[0]:.3g}, {v[1]:.3g}]" if v else "")
                      + f", F_c {self.coulomb[j]:.3g}" + (f" [{c[0]:.3g}, {c[1]:.3g}]" if c else ""))
        lines.append("friction: " + "; ".join(fr))
        return "\n".join(lines)

    def __repr__(self) -> str:
        return (f"Identification({self.nominal.name!r}, {self.estimate.base.rank} base parameters, "
                f"confidence {self.confidence:g})")


def identify(
    robot: Robot,
    log,
    confidence: float = 0.95,
    cutoff: float = 10.0,
    min_speed: float = 0.05,
    prior_weight: float = 1e-4,
    max_condition: float = 1e6,
    base: Optional[BaseParameters] = None,
    compensate_friction: bool = True,
) -> Identification:
    """Identify ``robot``'s base inertial parameters and joint friction from ``log``, with a confidence set.

    Least squares on Pinocchio's joint-torque regressor (:mod:`~pinrobust.identification.estimation`),
    a physically consistent model by log-Cholesky least squares (:mod:`~pinrobust.identification.consistency`),
    and the ``confidence`` ellipsoid of base parameters (:mod:`~pinrobust.identification.confidence_set`).

    Args:
        robot: The nominal model (kinematics, joint names; its inertias fill the unidentifiable directions).
        log: A :class:`~pinrobust.identification.logs.JointLog` (any joint order; every joint of ``robot``).
        confidence: Probability that the set contains the true parameters, in (0, 1).
        cutoff: Low-pass cut-off of ``q``, ``q̇`` [Hz].
        min_speed: Joint equations with ``|q̇_i|`` below this [rad/s] are dropped.
        prior_weight: Pull towards the nominal model in unidentifiable directions (small).
        max_condition: Largest accepted condition number of the scaled regressor.
        base: Precomputed :class:`~pinrobust.identification.parameters.BaseParameters`.
        compensate_friction: The controller applies the identified friction as a feed-forward
            (module docstring); the bounds then cover only the friction error.

    Raises:
        IdentificationError: a confidence outside (0, 1), a unit/sign mismatch, too little data, a nominal
            body that is not strictly physically consistent.
        NotIdentifiableError: the log does not excite some parameter combinations (named).
        LogError: the log lacks one of the robot's joints.
    """
    confidence = check_confidence(confidence)
    start = time.perf_counter()
    base = base or BaseParameters.for_robot(robot)
    est = estimate(robot, log, cutoff=cutoff, min_speed=min_speed, max_condition=max_condition, base=base)
    layout = base.layout
    fit = consistent_parameters(base, est.beta, est.covariance, layout.of(robot), prior_weight)
    controller_pi = fit.pi.copy()
    if not compensate_friction:
        controller_pi[layout.rigid_size:] = 0.0
    identified = layout.robot_with(controller_pi, f"{robot.name}-identified")
    pset = ParameterSet(base, est.beta, est.covariance, confidence, controller_pi)
    seconds = time.perf_counter() - start
    logger.info("identified %s in %.2f s", robot.name, seconds)
    return Identification(robot, identified, fit.pi[layout.viscous].copy(), fit.pi[layout.coulomb].copy(), est,
                          fit, pset, seconds, bool(compensate_friction))
