"""Reference trajectories: ``t ↦ (yd, ẏd, ÿd)``.

A reference is sampled at a time ``t`` [s] and returns the desired output
``yd`` and its first two derivatives, each of shape ``(size,)``. In joint space
``yd`` is in joint coordinates [rad] or [m] (so ẏd in [rad/s], ÿd in [rad/s²]).
"""

from __future__ import annotations

import abc
import math
from typing import Optional

import numba as nb
import numpy as np

from .exceptions import InvalidParameterError, ShapeError
from ._validation import float_array, broadcast_parameter, check_vector, real_number

__all__ = ["Reference", "Sinusoid", "Setpoint", "Circle", "Quintic"]


def _time(t) -> float:
    """A sample time [s]: a finite real number."""
    if t.__class__ is float and math.isfinite(t):
        return t
    return real_number("t", t, "the sample time, [s]")


def _check_derivatives(kind: str, bound) -> None:
    """Refuse parameters whose ``yd``, ``ẏd`` or ``ÿd`` would overflow to inf or NaN (``bound()``: their bound)."""
    with np.errstate(all="ignore"):
        largest = np.asarray(bound(), dtype=float)
    if not np.all(np.isfinite(largest)):
        raise InvalidParameterError(
            f"{kind}: these parameters make the reference or its derivatives overflow (|ÿd| bound "
            f"{np.max(largest):.3g}); expected amplitudes, frequencies and durations of a physical motion"
        )


class Reference(abc.ABC):
    """Base class: a twice-differentiable reference ``yd(t)``.

    Attributes:
        size: Dimension of ``yd``.
    """

    size: int

    @abc.abstractmethod
    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(yd, ẏd, ÿd)`` at time ``t`` [s], three new arrays of shape ``(size,)``."""

    def acceleration_bound(self) -> Optional[np.ndarray]:
        """A bound on ``|ÿd_i(t)|`` for all ``t``, per component (shape ``(size,)``), or None when the reference
        does not know one (the default). Used where a proof covers the reference between its samples
        (:class:`pinrobust.identification.ConfigurationTube`)."""
        return None

    def sample_into(self, t: float, out: np.ndarray) -> None:
        """Write ``(yd, ẏd, ÿd)`` at time ``t`` [s] into the rows of ``out`` (shape ``(3, size)``).

        The allocation-free form used by the simulator and control loops;
        subclasses override it with a compiled version where it matters.
        """
        parts = self(t)
        shape = (self.size,)
        if len(parts) != 3 or any(np.shape(x) != shape for x in parts):  # no silent broadcasting
            for label, x in zip(("yd", "ẏd", "ÿd"), parts):
                check_vector(f"reference({t:.6g}) {label}", x, self.size)
            raise InvalidParameterError(f"reference({t:.6g}) must return (yd, ẏd, ÿd), got {len(parts)} values")
        out[0], out[1], out[2] = parts


@nb.njit("void(f8, f8[::1], f8[::1], f8[::1], f8[::1], f8[:, ::1])", cache=True)
def _sinusoid_into(t, center, amplitude, w, phase, out):
    for i in range(center.size):
        arg = w[i] * t + phase[i]
        s, c = math.sin(arg), math.cos(arg)
        out[0, i] = center[i] + amplitude[i] * s
        out[1, i] = amplitude[i] * w[i] * c
        out[2, i] = -amplitude[i] * w[i] * w[i] * s


class Sinusoid(Reference):
    """``yd(t) = center + amplitude · sin(2π · frequency · t + phase)``, per component.

    Args:
        center: Mean value, shape ``(m,)`` [rad] or [m].
        amplitude: Scalar or ``(m,)`` [rad] or [m].
        frequency: Scalar or ``(m,)`` [Hz], ≥ 0.
        phase: Scalar or ``(m,)`` [rad].
    """

    def __init__(self, center, amplitude=0.5, frequency=0.3, phase=0.0):
        center = float_array("center", center)
        if center.ndim != 1 or center.size == 0:
            raise ShapeError("center", "(m,) with m ≥ 1", center.shape)
        self.size = center.size
        self.center = check_vector("center", center, self.size).copy()
        self.amplitude = broadcast_parameter("amplitude", amplitude, self.size)
        self.frequency = broadcast_parameter("frequency", frequency, self.size)
        self.phase = broadcast_parameter("phase", phase, self.size)
        if np.any(self.frequency < 0):
            raise InvalidParameterError(f"frequency must be ≥ 0 [Hz], got {self.frequency.tolist()}")
        self._w = 2.0 * math.pi * self.frequency
        _check_derivatives("Sinusoid", lambda: self.amplitude * self._w**2 + self.center)
        # writeable contiguous copies for the compiled sampler (numba types read-only arrays apart)
        self._kc, self._ka = np.array(self.center), np.array(self.amplitude)
        self._kw, self._kp = np.array(self._w), np.array(self.phase)
        self.center.setflags(write=False)

    def sample_into(self, t: float, out: np.ndarray) -> None:
        _sinusoid_into(_time(t), self._kc, self._ka, self._kw, self._kp, out)

    def acceleration_bound(self) -> np.ndarray:
        """``|amplitude| (2π frequency)²``."""
        return np.abs(self.amplitude) * self._w**2

    def __call__(self, t: float):
        t = _time(t)
        arg = self._w * t + self.phase
        s, c = np.sin(arg), np.cos(arg)
        return (
            self.center + self.amplitude * s,
            self.amplitude * self._w * c,
            -self.amplitude * self._w**2 * s,
        )

    def __repr__(self) -> str:
        return (
            f"Sinusoid(center={self.center.tolist()}, amplitude={self.amplitude.tolist()}, "
            f"frequency={self.frequency.tolist()})"
        )


class Setpoint(Reference):
    """A constant reference: ``yd = value``, ``ẏd = ÿd = 0``."""

    def __init__(self, value):
        value = float_array("value", value)
        if value.ndim != 1 or value.size == 0:
            raise ShapeError("value", "(m,) with m ≥ 1", value.shape)
        self.size = value.size
        self.value = check_vector("value", value, self.size)
        self._zero = np.zeros(self.size)

    def __call__(self, t: float):
        _time(t)
        return self.value.copy(), self._zero.copy(), self._zero.copy()

    def acceleration_bound(self) -> np.ndarray:
        return self._zero.copy()

    def __repr__(self) -> str:
        return f"Setpoint({self.value.tolist()})"


class Circle(Reference):
    """``yd(t) = center + radius (cos φ(t) · u + sin φ(t) · w)``, ``φ(t) = 2π f t + phase``.

    A circle in the plane spanned by ``u`` and ``w`` (made orthonormal), e.g. a
    Cartesian circle for a frame-position error [m], or a 2-D circle for a
    planar point.

    Args:
        center: Centre, shape ``(m,)`` with m ≥ 2 [m].
        radius: Radius [m], > 0.
        frequency: Revolutions per second [Hz].
        u: First of two vectors spanning the plane (default the first axis).
        w: Second of them (default the second axis).
        phase: Angle at t = 0 [rad].
    """

    def __init__(self, center, radius: float, frequency: float = 0.2, u=None, w=None, phase: float = 0.0):
        center = float_array("center", center)
        if center.ndim != 1 or center.size < 2:
            raise ShapeError("center", "(m,) with m ≥ 2", center.shape)
        self.size = center.size
        self.center = check_vector("center", center, self.size).copy()
        radius = real_number("radius", radius, "[m]")
        frequency = real_number("frequency", frequency, "[Hz]")
        phase = real_number("phase", phase, "[rad]")
        if not (math.isfinite(radius) and radius > 0):
            raise InvalidParameterError(f"radius must be > 0 [m], got {radius!r}")
        if not (math.isfinite(frequency) and frequency >= 0):
            raise InvalidParameterError(f"frequency must be ≥ 0 [Hz], got {frequency!r}")
        eye = np.eye(self.size)
        u = eye[0] if u is None else check_vector("u", u, self.size)
        w = eye[1] if w is None else check_vector("w", w, self.size)
        nu = np.linalg.norm(u)
        w = w - (w @ u) / nu**2 * u
        if nu == 0 or np.linalg.norm(w) < 1e-12 * nu:
            raise InvalidParameterError("u and w must span a plane (non-zero, not parallel)")
        self.u, self.w = u / nu, w / np.linalg.norm(w)
        self.radius, self.frequency, self.phase = float(radius), float(frequency), float(phase)
        self._om = 2.0 * math.pi * self.frequency
        _check_derivatives("Circle", lambda: np.abs(self.center) + self.radius * self._om**2)

    def acceleration_bound(self) -> np.ndarray:
        """``radius ω² √(u_i² + w_i²)`` (the largest ``|cos φ u_i + sin φ w_i|``)."""
        return self.radius * self._om**2 * np.hypot(self.u, self.w)

    def __call__(self, t: float):
        a = self._om * _time(t) + self.phase
        c, s = math.cos(a), math.sin(a)
        r, om = self.radius, self._om
        return (
            self.center + r * (c * self.u + s * self.w),
            r * om * (-s * self.u + c * self.w),
            -r * om**2 * (c * self.u + s * self.w),
        )

    def __repr__(self) -> str:
        return f"Circle(center={self.center.tolist()}, radius={self.radius}, frequency={self.frequency})"


class Quintic(Reference):
    """Point-to-point motion with zero velocity and acceleration at both ends.

    ``yd(t) = start + (goal − start) s(τ)``, ``τ = (t − t0)/T`` clipped to [0, 1],
    ``s(τ) = 10τ³ − 15τ⁴ + 6τ⁵``: before ``t0`` it rests at ``start``, after
    ``t0 + T`` at ``goal``.

    Args:
        start: Start point, shape ``(m,)``.
        goal: End point, shape ``(m,)``.
        duration: Motion time ``T`` [s], > 0.
        t0: Start time [s].
    """

    def __init__(self, start, goal, duration: float, t0: float = 0.0):
        start = float_array("start", start)
        if start.ndim != 1 or start.size == 0:
            raise ShapeError("start", "(m,) with m ≥ 1", start.shape)
        self.size = start.size
        self.start = check_vector("start", start, self.size).copy()
        self.goal = check_vector("goal", goal, self.size).copy()
        duration = real_number("duration", duration, "the motion time, [s]")
        if not duration > 0:
            raise InvalidParameterError(f"duration must be > 0 [s], got {duration!r}")
        self.duration, self.t0 = duration, real_number("t0", t0, "the start time, [s]")
        _check_derivatives("Quintic", lambda: np.abs(self.goal - self.start) * 60.0 / duration**2 + np.abs(self.start))

    def acceleration_bound(self) -> np.ndarray:
        """``|goal − start| · 10/√3 / T²`` (the largest ``|s''|`` of the quintic, at ``τ = (3 − √3)/6``)."""
        return np.abs(self.goal - self.start) * (10.0 / math.sqrt(3.0)) / self.duration**2

    def __call__(self, t: float):
        t = _time(t)
        T = self.duration
        tau = min(max((t - self.t0) / T, 0.0), 1.0)
        s = tau**3 * (10 - 15 * tau + 6 * tau**2)
        ds = 30 * tau**2 * (1 - tau) ** 2 / T
        dds = 60 * tau * (1 - tau) * (1 - 2 * tau) / T**2
        d = self.goal - self.start
        return self.start + d * s, d * ds, d * dds

    def __repr__(self) -> str:
        return f"Quintic({self.start.tolist()} → {self.goal.tolist()}, {self.duration} s)"
