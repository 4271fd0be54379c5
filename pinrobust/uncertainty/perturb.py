"""``perturb_inertia``: one true plant with scaled body inertias (a thin wrapper of the uncertainty set)."""

from __future__ import annotations

import logging
from typing import Mapping, Optional, Sequence, Union

import numpy as np

from .._validation import float_array, scale_range, seed_value
from ..exceptions import BodyNotFoundError, InvalidParameterError, ShapeError
from ..robot import Robot
from .sets import UncertaintySet
from .true_plant import TruePlant, scaled_model

__all__ = ["perturb_inertia"]

logger = logging.getLogger(__name__)

Scale = Union[tuple[float, float], Sequence[float], np.ndarray, Mapping[str, float]]


def _factors(robot: Robot, scale: Scale) -> np.ndarray:
    """Fixed per-body factors from a scalar, a sequence (body order) or a mapping ``{body: factor}``."""
    names = robot.body_names
    nb = len(names)
    if isinstance(scale, Mapping):
        factors = np.ones(nb)
        for body, value in scale.items():
            if body not in names:
                raise BodyNotFoundError(body, names)
            factors[names.index(body)] = float(float_array(f"scale[{body!r}]", value))
        return factors
    arr = float_array("scale", scale)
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
    payload_scale: Optional[Union[tuple[float, float], Sequence[float], float]] = None,
) -> TruePlant:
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
        payload_scale: Factors for the robot's payloads (:func:`add_payload`), in
            the same forms as ``scale`` (default: payloads unchanged). The body
            factors then apply to each body without its payload.

    Returns:
        A :class:`~pinrobust.uncertainty.TruePlant` (no friction) with an independent, perturbed model
        and its factors (``inertia_scales``, ``payload_scales``). A range is sampled by
        :meth:`UncertaintySet.sample <pinrobust.UncertaintySet.sample>` (the same draw, so it must contain 1).

    Raises:
        InvalidParameterError: non-positive or non-finite factors.
        ShapeError: a factor vector of the wrong length.
        BodyNotFoundError: an unknown body name in a mapping.
    """
    if seed is not None:
        seed = seed_value("seed", seed)
    name = name or f"{robot.name}-perturbed"
    scale_is_range = _is_range(scale)
    if scale_is_range or _is_range(payload_scale):
        if not (scale_is_range and (payload_scale is None or _is_range(payload_scale))):
            raise InvalidParameterError(
                f"scale = {scale!r} and payload_scale = {payload_scale!r}: give both as (lo, hi) ranges (a "
                f"sampled plant) or both as factors (a fixed plant)"
            )
        scale = scale_range("scale", scale)
        payload_scale = (1.0, 1.0) if payload_scale is None else scale_range("payload_scale", payload_scale)
        uset = UncertaintySet(robot, mass=scale, inertia=scale, payload=payload_scale)
        if seed is None:
            seed = int(np.random.default_rng().integers(2**62))
        plant = uset.sample(seed, name=name)
        logger.debug("perturbed %s with factors %s", robot.name, plant.inertia_scales)
        return plant
    factors = _factors(robot, scale)
    np_ = len(robot.payloads)
    pfactors = np.ones(np_) if payload_scale is None else float_array("payload_scale", payload_scale)
    if pfactors.ndim == 0:
        pfactors = np.full(np_, float(pfactors))
    elif pfactors.shape != (np_,):
        raise ShapeError("payload_scale", f"a (lo, hi) tuple, a scalar or ({np_},) factors", pfactors.shape)
    for label, f in (("inertia", factors), ("payload", pfactors)):
        if not np.all(np.isfinite(f)) or np.any(f <= 0):
            raise InvalidParameterError(f"{label} scale factors must be finite and > 0, got {f.tolist()}")
    model = scaled_model(robot, factors, factors, pfactors, name=name)
    logger.debug("perturbed %s with factors %s", robot.name, factors)
    return TruePlant(model, inertia_scales=factors, payload_scales=pfactors)


def _is_range(value) -> bool:
    """A 2-tuple is always read as a ``(lo, hi)`` range."""
    return isinstance(value, tuple) and len(value) == 2
