"""Sliding-mode control with a boundary layer on each component (Slotine & Sastry, 1983).

J.-J. E. Slotine and S. S. Sastry, "Tracking control of non-linear systems using
sliding surfaces, with application to robot manipulators", Int. J. Control
38(2), 1983. The report's conclusion compares the Ha–Gilbert law with it: here
the saturation acts on each component of the sliding variable, where
Ha–Gilbert saturates the norm of ``W``.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from ..error_functions import ErrorFunction
from .._validation import positive_parameter
from ..robot import Robot
from .base import DEFAULT_COND_LIMIT, TrackingController

__all__ = ["SlidingMode"]


class SlidingMode(TrackingController):
    """``u = K1 + M̂ D1E0⁻¹ (−k ⊙ sat(s / φ))`` with ``s = ė − σ e`` per component.

    ``K1`` is the computed-torque term with poles ``σ ± jω`` (3.26); the
    switching term adds to ``ë`` the acceleration ``−k_i sat(s_i/φ_i)``, which
    drives each ``s_i`` into its boundary layer ``|s_i| ≤ φ_i`` (joint space:
    ``u = K1 + M̂ (k ⊙ sat(s/φ))``).

    Args:
        robot: Nominal model.
        sigma: Real part of the poles [1/s] (σ < 0).
        omega: Imaginary part of the poles [rad/s] (ω > 0).
        gain: ``k_i > 0``, the switching amplitude [units of ë, e.g. rad/s²].
        boundary: ``φ_i > 0``, the boundary-layer width [units of ė, e.g. rad/s].
        error: Error function (default joint space).
        cond_limit: Largest accepted ``κ₂(D1E0)``.

    Raises:
        InvalidParameterError: non-positive gain or boundary, bad poles.
    """

    def __init__(
        self,
        robot: Robot,
        sigma=-4.0,
        omega=4.0,
        gain=10.0,
        boundary=0.05,
        error: Optional[ErrorFunction] = None,
        cond_limit: float = DEFAULT_COND_LIMIT,
    ):
        super().__init__(robot, sigma, omega, error, cond_limit)
        self.gain = positive_parameter("gain", gain, self.m, "switching amplitude k, [rad/s²]")
        self.boundary = positive_parameter("boundary", boundary, self.m, "boundary-layer width φ of s = ė − σe, [rad/s]")
        self._s = np.zeros(self.m)
        self._extra_acceleration = self._switching

    def _switching(self, acc: np.ndarray) -> None:
        s = self._sliding_variable(self._s)  # s = ė − σ e
        s /= self.boundary
        np.clip(s, -1.0, 1.0, out=s)
        s *= self.gain  # k ⊙ sat(s/φ)
        self._add_error_acceleration(acc, s)

    def __repr__(self) -> str:
        return f"SlidingMode({self.robot.name!r}, gain={self.gain.tolist()}, boundary={self.boundary.tolist()})"
