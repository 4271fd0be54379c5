"""Abstract tracking-error function (spec §2).

The law is written for a general error ``e = E0(q, yd)``, ``e ∈ R^m``, whose
derivatives along a motion are

.. math::

    \\dot e = D_1E_0(q, y_d)\\,\\dot q + D_2E_0(q, y_d)\\,\\dot y_d, \\qquad
    \\ddot e = D_1E_0\\,\\ddot q + g(q, \\dot q, Y_2),

with ``Y2 = (yd, ẏd, ÿd)``. An implementation fills, for a state and a reference
sample, the four quantities the controller, the guarantee and the simulator need:
``e``, ``ė``, ``D1E0`` (m × nv) and ``g`` (m). ``D1E0`` must be nonsingular
(Condition C.3).
"""

from __future__ import annotations

import abc

import numpy as np


class ErrorFunction(abc.ABC):
    """Base class of tracking-error functions.

    Attributes:
        size: Dimension ``m`` of the error (= number of actuated joints, since
            ``D1E0`` must be square and nonsingular).
        e: Last error ``E0(q, yd)``, shape ``(m,)``.
        e_dot: Last error rate, shape ``(m,)``.
        jacobian: Last ``D1E0``, shape ``(m, nv)``.
        g: Last drift term of ``ë``, shape ``(m,)``.
        minus_identity: True when ``D1E0 ≡ −I`` (joint space), which lets the
            controller skip the linear solves.
        units: Unit of ``e`` as plots and summaries print it (``"rad"``, ``"m"``,
            ``"rad, m"`` for a mix); a subclass sets its own, the default says only
            that it is unknown.
    """

    size: int
    minus_identity: bool = False
    units: str = "units of e"

    def __init__(self, size: int, nv: int):
        self.size = int(size)
        self.e = np.zeros(size)
        self.e_dot = np.zeros(size)
        self.jacobian = np.zeros((size, nv))
        self.g = np.zeros(size)

    @abc.abstractmethod
    def evaluate(
        self,
        q: np.ndarray,
        v: np.ndarray,
        yd: np.ndarray,
        yd_dot: np.ndarray,
        yd_ddot: np.ndarray,
    ) -> None:
        """Fill :attr:`e`, :attr:`e_dot`, :attr:`jacobian` and :attr:`g` in place.

        Args:
            q: Configuration, shape ``(nq,)``.
            v: Joint velocity, shape ``(nv,)``.
            yd: Reference, shape ``(m,)``.
            yd_dot: Its first time derivative, shape ``(m,)``.
            yd_ddot: Its second time derivative, shape ``(m,)``.
        """

    def evaluate_into(self, q, v, yd, yd_dot, yd_ddot, e, e_dot, jacobian, g) -> None:
        """Like :meth:`evaluate`, but write into the given arrays (the controller's workspace).

        The default evaluates into this object's buffers and copies; subclasses
        on a hot path override it to write directly.
        """
        self.evaluate(q, v, yd, yd_dot, yd_ddot)
        e[:] = self.e
        e_dot[:] = self.e_dot
        jacobian[:] = self.jacobian
        g[:] = self.g

    def error(self, q: np.ndarray, yd: np.ndarray) -> np.ndarray:
        """``E0(q, yd)`` alone (a new array); used by finite-difference checks."""
        zeros_v = np.zeros(self.jacobian.shape[1])
        zeros_m = np.zeros(self.size)
        self.evaluate(q, zeros_v, yd, zeros_m, zeros_m)
        return self.e.copy()
