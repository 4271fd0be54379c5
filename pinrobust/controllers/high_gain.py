"""High-gain robust feedback: K2 replaced by a linear high gain, no saturation (Samson, 1983).

C. Samson, "Robust non linear control of robotic manipulators", Proc. 22nd IEEE
CDC, 1983. The robust term is linear in the sliding variable everywhere: the
Ha–Gilbert law's inner (boundary-layer) law, without the saturation that bounds
it far from the reference.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from ..error_functions import ErrorFunction
from .._validation import positive_parameter
from ..robot import Robot
from .base import DEFAULT_COND_LIMIT, TrackingController

__all__ = ["HighGain"]


class HighGain(TrackingController):
    """``u = K1 + M̂ D1E0⁻¹ (−κ ⊙ s)`` with ``s = ė − σ e`` (joint space: ``u = K1 + M̂ (κ ⊙ s)``).

    Args:
        robot: Nominal model.
        sigma: Real part of the poles [1/s].
        omega: Imaginary part of the poles [rad/s].
        gain: ``κ_i > 0`` [1/s]: the rate at which ``s`` is pulled to 0.
        error: Error function (default joint space).
        cond_limit: Largest accepted ``κ₂(D1E0)``.

    Raises:
        InvalidParameterError: non-positive gain, bad poles.
    """

    def __init__(
        self,
        robot: Robot,
        sigma=-4.0,
        omega=4.0,
        gain=100.0,
        error: Optional[ErrorFunction] = None,
        cond_limit: float = DEFAULT_COND_LIMIT,
    ):
        super().__init__(robot, sigma, omega, error, cond_limit)
        self.gain = positive_parameter("gain", gain, self.m, "linear gain κ on s = ė − σe, [1/s]")
        self._s = np.zeros(self.m)
        self._extra_acceleration = self._linear

    def _linear(self, acc: np.ndarray) -> None:
        s = self._sliding_variable(self._s)
        s *= self.gain  # κ ⊙ s
        self._add_error_acceleration(acc, s)

    def __repr__(self) -> str:
        return f"HighGain({self.robot.name!r}, gain={self.gain.tolist()})"
