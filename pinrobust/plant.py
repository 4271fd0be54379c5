"""The "true" robot: a copy of the nominal model with perturbed inertial parameters.

The controller is given the nominal :class:`~pinrobust.robot.Robot`; the
simulator integrates a perturbed copy built here. The nominal model is never
modified.
"""

from __future__ import annotations

import logging
from typing import Mapping, Optional, Sequence, Union

import numpy as np
import pinocchio as pin

from .exceptions import InvalidParameterError, JointNotFoundError, ShapeError
from .robot import Robot

__all__ = ["perturb_inertia", "inertia_scales"]

logger = logging.getLogger(__name__)

Scale = Union[tuple[float, float], Sequence[float], np.ndarray, Mapping[str, float]]


def _factors(robot: Robot, scale: Scale, rng: np.random.Generator) -> np.ndarray:
    names = robot.body_names
    nb = len(names)
    if isinstance(scale, Mapping):
        factors = np.ones(nb)
        for body, value in scale.items():
            if body not in names:
                raise JointNotFoundError(body, names)
            factors[names.index(body)] = float(value)
        return factors
    if isinstance(scale, tuple) and len(scale) == 2:
        lo, hi = float(scale[0]), float(scale[1])
        if not (0.0 < lo <= hi) or not np.isfinite(hi):
            raise InvalidParameterError(
                f"scale range {scale!r} must satisfy 0 < lo ≤ hi (factors multiply masses and inertias)"
            )
        return rng.uniform(lo, hi, size=nb)
    arr = np.asarray(scale, dtype=float)
    if arr.ndim == 0:
        return np.full(nb, float(arr))
    if arr.shape != (nb,):
        raise ShapeError(
            "scale",
            f"a (lo, hi) tuple, a scalar, a mapping body -> factor, or ({nb},) factors for bodies {names}",
            arr.shape,
        )
    return arr.copy()


def perturb_inertia(
    robot: Robot,
    scale: Scale = (0.8, 1.2),
    seed: Optional[int] = None,
    name: Optional[str] = None,
) -> Robot:
    """A true plant whose bodies' spatial inertias are scaled.

    Body ``k``'s mass and its rotational inertia about its centre of mass are
    multiplied by the same factor ``s_k`` (the centre of mass does not move), so
    its whole spatial inertia becomes ``s_k I_k``. This is the set that
    :meth:`pinrobust.Uncertainty.from_scaling` bounds exactly.

    Args:
        robot: The nominal robot (left unchanged).
        scale: ``(lo, hi)`` tuple: factors drawn uniformly per body (a 2-tuple is
            always read as a range); a scalar: one factor for every body; a sequence of
            one factor per body (in :attr:`Robot.body_names` order); or a mapping
            ``{body_name: factor}`` (others keep factor 1).
        seed: Seed of the random generator used for a range (reproducible plants).
        name: Name of the returned robot (default ``"<name>-perturbed"``).

    Returns:
        A new robot with an independent, perturbed model.

    Raises:
        InvalidParameterError: non-positive or non-finite factors.
        ShapeError: a factor vector of the wrong length.
        JointNotFoundError: an unknown body name in a mapping.
    """
    rng = np.random.default_rng(seed)
    factors = _factors(robot, scale, rng)
    if not np.all(np.isfinite(factors)) or np.any(factors <= 0):
        raise InvalidParameterError(
            f"inertia scale factors must be finite and > 0, got {factors.tolist()}"
        )
    plant = robot.copy(name=name or f"{robot.name}-perturbed")
    model = plant.model
    for k, s in enumerate(factors, start=1):
        inertia = model.inertias[k]
        model.inertias[k] = pin.Inertia(s * inertia.mass, inertia.lever.copy(), s * inertia.inertia)
    plant.inertia_scales = factors
    logger.debug("perturbed %s with factors %s", robot.name, factors)
    return plant


def inertia_scales(nominal: Robot, plant: Robot) -> np.ndarray:
    """Per-body ratio of the plant's mass to the nominal mass (diagnostic)."""
    return np.array(
        [plant.model.inertias[k].mass / nominal.model.inertias[k].mass for k in range(1, nominal.model.njoints)]
    )
