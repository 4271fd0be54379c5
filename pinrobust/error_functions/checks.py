"""Finite-difference check of an error function's ``ė``, ``D1E0`` and ``g``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..robot import Robot
from .base import ErrorFunction

__all__ = ["FDReport", "check_error_function"]


@dataclass(frozen=True)
class FDReport:
    """Worst mismatch of each derivative against central finite differences.

    Each value is ``max |analytic − FD| / max(1, |FD|)`` over the samples (a
    relative error for large values, absolute for small ones).
    """

    e_dot: float
    jacobian: float
    g: float
    samples: int

    @property
    def worst(self) -> float:
        return max(self.e_dot, self.jacobian, self.g)

    def ok(self, tol: float = 1e-6) -> bool:
        """All mismatches below ``tol``."""
        return self.worst <= tol

    def __str__(self) -> str:
        return (f"FD check over {self.samples} samples: ė {self.e_dot:.2e}, D1E0 {self.jacobian:.2e}, "
                f"g {self.g:.2e} (worst {self.worst:.2e})")


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b))))


def check_error_function(
    error: ErrorFunction,
    robot: Robot,
    reference_center: np.ndarray,
    samples: int = 20,
    seed: int = 0,
    q_center: np.ndarray | None = None,
    q_amplitude: float = 0.3,
    y_amplitude: float = 0.05,
    h1: float = 1e-6,
    h2: float = 1e-4,
) -> FDReport:
    """Compare ``ė``, ``D1E0`` and ``g`` with central finite differences of ``E0``.

    Along random smooth motions ``q(t) = q_c ⊕ A sin(ω t + φ)`` and
    ``yd(t) = y_c + B sin(ω' t + φ')``:

    * ``ė(t)`` against ``(E0(t + h1) − E0(t − h1)) / 2h1``;
    * ``D1E0`` column ``j`` against ``(E0(q ⊕ h1 e_j) − E0(q ⊖ h1 e_j)) / 2h1`` at fixed ``yd``;
    * ``g`` against ``ë_FD − D1E0 q̈`` with ``ë_FD = (E0(t + h2) − 2E0(t) + E0(t − h2)) / h2²``.

    Truncation is O(h²) and rounding O(ε/h) (first) or O(ε/h²) (second
    derivative): with the defaults both stay near 1e-8 for well-scaled errors, so
    a correct implementation reports ≲ 1e-7 and a wrong term reports O(1).

    Args:
        error: The error function under test.
        robot: Its robot.
        reference_center: ``y_c``, a reference value the motions stay near (size m).
        samples: Number of random (motion, time) samples.
        seed: Seed of the motions.
        q_center: ``q_c`` (default the robot's ``q0``).
        q_amplitude: ``A`` magnitude [rad].
        y_amplitude: ``B`` magnitude (units of yd).
        h1: Step of the first-derivative differences [s] or [rad].
        h2: Step of the second-derivative differences [s] or [rad].
    """
    rng = np.random.default_rng(seed)
    model = robot.model
    nv, m = robot.nv, error.size
    qc = np.asarray(robot.q0 if q_center is None else q_center, dtype=float)
    yc = np.asarray(reference_center, dtype=float)

    def E(q, yd):
        return error.error(q, yd)

    worst = {"e_dot": 0.0, "jacobian": 0.0, "g": 0.0}
    for _ in range(samples):
        A = rng.uniform(-q_amplitude, q_amplitude, nv)
        w, ph = rng.uniform(0.5, 2.0, nv), rng.uniform(0, 2 * np.pi, nv)
        B = rng.uniform(-y_amplitude, y_amplitude, m)
        wy, phy = rng.uniform(0.5, 2.0, m), rng.uniform(0, 2 * np.pi, m)
        t = rng.uniform(0, 5)

        def qs(tt):
            return pin.integrate(model, qc, A * np.sin(w * tt + ph))

        def ys(tt):
            return yc + B * np.sin(wy * tt + phy)

        q, v, a = qs(t), A * w * np.cos(w * t + ph), -A * w**2 * np.sin(w * t + ph)
        yd, yd_dot, yd_ddot = ys(t), B * wy * np.cos(wy * t + phy), -B * wy**2 * np.sin(wy * t + phy)
        error.evaluate(q, v, yd, yd_dot, yd_ddot)
        e_dot, jac, g = error.e_dot.copy(), error.jacobian.copy(), error.g.copy()
        fd_edot = (E(qs(t + h1), ys(t + h1)) - E(qs(t - h1), ys(t - h1))) / (2 * h1)
        fd_jac = np.zeros((m, nv))
        for j in range(nv):
            dq = np.zeros(nv)
            dq[j] = h1
            fd_jac[:, j] = (E(pin.integrate(model, q, dq), yd) - E(pin.integrate(model, q, -dq), yd)) / (2 * h1)
        fd_eddot = (E(qs(t + h2), ys(t + h2)) - 2 * E(q, yd) + E(qs(t - h2), ys(t - h2))) / h2**2
        worst["e_dot"] = max(worst["e_dot"], _rel(e_dot, fd_edot))
        worst["jacobian"] = max(worst["jacobian"], _rel(jac, fd_jac))
        worst["g"] = max(worst["g"], _rel(g, fd_eddot - jac @ a))
    return FDReport(worst["e_dot"], worst["jacobian"], worst["g"], samples)
