"""Exceptions and warnings raised by pinrobust.

Every error the package raises derives from :class:`PinrobustError`. Most also
derive from a builtin (``ValueError``, ``KeyError``...), so callers can catch
either. Messages say what was wrong *and* what was expected.
"""

from __future__ import annotations

import difflib
import math
import numbers
from typing import Iterable, Optional, Sequence

import numpy as np


class PinrobustError(Exception):
    """Base class of every exception raised by pinrobust."""


class InvalidParameterError(PinrobustError, ValueError):
    """A design or configuration parameter is out of its admissible range."""


class ShapeError(PinrobustError, ValueError):
    """An array argument does not have the expected shape."""

    def __init__(self, name: str, expected: Sequence[int] | str, found: Sequence[int]):
        self.name = name
        self.expected = expected
        self.found = tuple(found)
        super().__init__(
            f"{name} has shape {self.found}, expected {tuple(expected) if not isinstance(expected, str) else expected}"
        )


class NonFiniteError(PinrobustError, ValueError):
    """A state or reference contains NaN or infinite entries."""

    def __init__(self, name: str, value: np.ndarray):
        self.name = name
        self.value = np.array(value, copy=True)
        bad = np.flatnonzero(~np.isfinite(np.asarray(value, dtype=float)))
        super().__init__(
            f"{name} must be finite, but entries {bad.tolist()} are "
            f"{np.asarray(value).ravel()[bad].tolist()}"
        )


class RobotLoadError(PinrobustError, ValueError):
    """A robot description could not be loaded."""


class UnknownRobotError(RobotLoadError, KeyError):
    """The requested robot name is neither a shipped URDF nor an example-robot-data robot."""

    def __init__(self, name: str, known: Iterable[str]):
        self.name = name
        self.known = sorted(known)
        close = difflib.get_close_matches(name, self.known, n=5, cutoff=0.5)
        hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
        super().__init__(
            f"unknown robot {name!r}: it is not a URDF file path, a robot shipped in "
            f"pinrobust's urdf/ folder or an example-robot-data name.{hint} "
            f"Run `pinrobust robots` to list loadable robots."
        )

    def __str__(self) -> str:  # KeyError would otherwise repr() the message
        return str(self.args[0])


class URDFError(RobotLoadError):
    """A URDF file is missing or malformed."""


class FloatingBaseError(RobotLoadError):
    """The model has a floating base; the law needs a fully actuated robot."""


class UnsupportedJointError(RobotLoadError):
    """The model has a joint type the joint-space law does not handle."""


class JointNotFoundError(RobotLoadError, KeyError):
    """A joint name (e.g. in ``locked_joints``) is not in the model."""

    def __init__(self, joint: str, names: Iterable[str]):
        self.joint = joint
        names = list(names)
        close = difflib.get_close_matches(joint, names, n=5, cutoff=0.4)
        hint = f"; close names: {close}" if close else ""
        super().__init__(f"joint {joint!r} is not in the model (joints: {names}){hint}")

    def __str__(self) -> str:
        return str(self.args[0])


class FrameNotFoundError(PinrobustError, KeyError):
    """A frame name is not in the model."""

    def __init__(self, frame: str, names: Iterable[str]):
        self.frame = frame
        names = list(dict.fromkeys(names))
        close = difflib.get_close_matches(frame, names, n=5, cutoff=0.4)
        hint = f"; close names: {close}" if close else f"; frames: {names}"
        super().__init__(f"frame {frame!r} is not in the model{hint}")

    def __str__(self) -> str:
        return str(self.args[0])


class SingularErrorJacobianError(PinrobustError, ArithmeticError):
    """``D1E0(q, yd)`` is singular or too ill-conditioned (Condition C.3 fails)."""

    def __init__(self, q: np.ndarray, condition_number: float, limit: float):
        self.q = np.array(q, copy=True)
        self.condition_number = float(condition_number)
        self.limit = float(limit)
        super().__init__(
            f"D1E0 is near-singular at q = {np.array2string(self.q, precision=4)}: "
            f"condition number {self.condition_number:.3g} exceeds the limit {self.limit:.3g} "
            f"(Condition C.3 requires D1E0 nonsingular; keep the reference away from "
            f"singular configurations or raise the limit)"
        )


class InertiaError(RobotLoadError):
    """A body's inertial parameters are not physical (mass, rotational inertia), or M̂ is singular.

    Attributes:
        robot: The robot's name.
        bodies: The offending bodies (named after the joint that carries them, as in Pinocchio).
    """

    def __init__(self, robot: str, bodies: Sequence[str], message: str):
        self.robot = robot
        self.bodies = tuple(bodies)
        super().__init__(message)


class MassMatrixError(PinrobustError, ArithmeticError):
    """The nominal mass matrix ``M̂(q)`` is not positive definite at a state.

    The law, the ψ̄_N bounds and the monitor all factor ``M̂ = L Lᵀ``; a model whose
    ``M̂`` is singular (e.g. massless joints) has no such factor.

    Attributes:
        q: The configuration.
        lambda_min: Smallest eigenvalue of ``M̂(q)`` found (``nan`` if not computed).
    """

    def __init__(self, q: np.ndarray, lambda_min: float = math.nan, where: str = ""):
        self.q = np.array(q, dtype=float, copy=True)
        self.lambda_min = float(lambda_min)
        lam = "" if math.isnan(self.lambda_min) else f" (smallest eigenvalue {self.lambda_min:.3g})"
        at = f" in {where}" if where else ""
        super().__init__(
            f"the nominal mass matrix M̂(q) is not positive definite at q = "
            f"{np.array2string(self.q, precision=4)}{lam}{at}; expected a model whose every joint moves "
            f"some mass: check the model's inertias, or lock massless joints (load_robot(..., locked_joints=[...]))"
        )


class PinrobustWarning(UserWarning):
    """Base class of pinrobust's warnings."""


class StiffnessWarning(PinrobustWarning):
    """The boundary-layer gain times the step or control period is unsafe (spec §8).

    The loop then cannot resolve the boundary layer ``|W| <= 1``: the law chatters
    and the Theorem 2.1 bound no longer describes what is computed.
    """


def _float_array(name: str, value) -> np.ndarray:
    """``np.asarray(value, dtype=float)``, with a package error for what cannot be read as numbers."""
    if isinstance(value, (str, bytes)) or value is None:
        raise InvalidParameterError(f"{name} must be numbers, got {type(value).__name__} {value!r}")
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise InvalidParameterError(f"{name} must be numbers (a scalar or an array of floats), got {value!r}") from err


def check_vector(name: str, value, size: int) -> np.ndarray:
    """Return ``value`` as a float vector of length ``size``, or raise.

    Raises:
        InvalidParameterError: not numbers (a string, None, ragged nesting).
        ShapeError: wrong shape.
        NonFiniteError: NaN or infinite entries.
    """
    arr = _float_array(name, value)
    if arr.shape != (size,):
        raise ShapeError(name, (size,), arr.shape)
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(name, arr)
    return arr


def real_number(name: str, value, meaning: str) -> float:
    """``value`` as a finite float (numbers and numpy scalars, not bools or strings), or raise.

    Raises:
        InvalidParameterError: not a real number, or NaN / infinite; the message says ``meaning``.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Real, np.floating, np.integer)):
        raise InvalidParameterError(f"{name} must be a number ({meaning}), got {type(value).__name__} {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise InvalidParameterError(f"{name} must be a finite number ({meaning}), got {out!r}")
    return out


def positive_number(name: str, value, meaning: str, upper: Optional[float] = None) -> float:
    """:func:`real_number`, then ``0 < value`` (and ``≤ upper`` when given).

    Raises:
        InvalidParameterError: the value is not a number, not finite, ≤ 0 or above ``upper``.
    """
    out = real_number(name, value, meaning)
    if not out > 0:
        raise InvalidParameterError(f"{name} must be > 0 ({meaning}), got {out!r}")
    if upper is not None and out > upper:
        raise InvalidParameterError(f"{name} must be ≤ {upper:g} ({meaning}), got {out!r}")
    return out


def count(name: str, value, meaning: str, minimum: int = 1) -> int:
    """``value`` as an int ≥ ``minimum`` (ints and numpy integers only), or raise.

    Raises:
        InvalidParameterError: not an integer, or below ``minimum``.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Integral, np.integer)):
        raise InvalidParameterError(f"{name} must be an integer ({meaning}), got {type(value).__name__} {value!r}")
    if value < minimum:
        raise InvalidParameterError(f"{name} must be ≥ {minimum} ({meaning}), got {value}")
    return int(value)


def seed_value(name: str, value) -> int:
    """A random seed: an integer in ``[0, 2**63)`` (numpy's generators refuse negative seeds).

    Raises:
        InvalidParameterError: not an integer, or negative / too large.
    """
    seed = count(name, value, "a random seed: an integer ≥ 0", minimum=0)
    if seed >= 2**63:
        raise InvalidParameterError(f"{name} must be < 2**63, got {seed}")
    return seed


def broadcast_parameter(name: str, value, size: int) -> np.ndarray:
    """Broadcast a scalar or length-``size`` parameter to a read-only vector.

    Raises:
        ShapeError: neither a scalar nor a vector of length ``size``.
        InvalidParameterError: NaN or infinite entries.
    """
    arr = _float_array(name, value)
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    elif arr.shape != (size,):
        raise ShapeError(name, f"() or ({size},)", arr.shape)
    else:
        arr = arr.copy()
    if not np.all(np.isfinite(arr)):
        raise InvalidParameterError(f"{name} must be finite, got {arr.tolist()}")
    arr.setflags(write=False)
    return arr


def positive_parameter(name: str, value, size: int, meaning: str) -> np.ndarray:
    """:func:`broadcast_parameter`, then every entry must be > 0.

    Raises:
        InvalidParameterError: an entry ≤ 0, with ``meaning`` (what the parameter is, and its units).
    """
    arr = broadcast_parameter(name, value, size)
    if np.any(arr <= 0):
        raise InvalidParameterError(f"{name} must be > 0 ({meaning}), got {arr.tolist()}")
    return arr
