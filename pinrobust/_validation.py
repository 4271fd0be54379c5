"""Argument validators shared by the package (private: users see only the errors they raise).

Each validator takes the argument's name and what it means (with its units), and
raises a :mod:`pinrobust.exceptions` error whose message says what was found and
what was expected. Inputs are validated once, where they enter (constructors and
public functions), never inside a control step.
"""

from __future__ import annotations

import math
import numbers
from typing import Optional

import numpy as np

from .exceptions import InvalidParameterError, NonFiniteError, ShapeError

__all__ = ["float_array", "check_vector", "real_number", "positive_number", "count", "seed_value",
           "broadcast_parameter", "positive_parameter", "scale_range", "nonnegative_number"]


def float_array(name: str, value) -> np.ndarray:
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
    arr = float_array(name, value)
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


def nonnegative_number(name: str, value, meaning: str) -> float:
    """:func:`real_number`, then ``value ≥ 0``.

    Raises:
        InvalidParameterError: the value is not a number, not finite, or negative.
    """
    out = real_number(name, value, meaning)
    if not out >= 0:
        raise InvalidParameterError(f"{name} must be ≥ 0 ({meaning}), got {out!r}")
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
    arr = float_array(name, value)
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


def scale_range(name: str, value, allow_zero: bool = False, contains_one: bool = True) -> tuple[float, float]:
    """A range ``(lo, hi)`` of factors: two finite numbers, ``0 < lo ≤ hi`` (``0 ≤ lo`` with ``allow_zero``).

    Args:
        contains_one: Also require ``lo ≤ 1 ≤ hi``: the nominal model has to lie inside the set.

    Raises:
        InvalidParameterError: not two numbers, out of order, or (``contains_one``) without 1 inside.
    """
    arr = float_array(name, value)
    if arr.shape != (2,):
        raise InvalidParameterError(f"{name} = {value!r}: expected a range (lo, hi) of two numbers")
    lo, hi = (float(x) for x in arr)
    ok = (0.0 <= lo if allow_zero else 0.0 < lo) and lo <= hi and math.isfinite(hi)
    if not ok:
        raise InvalidParameterError(
            f"{name} = {value!r}: expected (lo, hi) with {'0 ≤' if allow_zero else '0 <'} lo ≤ hi")
    if contains_one and not lo <= 1.0 <= hi:
        raise InvalidParameterError(
            f"{name} range {(lo, hi)} must contain 1: the nominal model has to lie inside the set")
    return lo, hi
