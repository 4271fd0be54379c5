"""The terms of a controller's last step (:class:`StepTerms`), read through ``controller.last``."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .. import _kernel as K

if TYPE_CHECKING:
    from .base import TrackingController

__all__ = ["StepTerms"]


class StepTerms:
    """The terms of the last control step (views: read or copy them before the next call).

    Attributes:
        t: Time of the step [s].
        q, v: State the step was computed at.
        e, e_dot: Tracking error and its rate.
        U: Nominal closed-loop acceleration of (3.26), ``D1E0⁻¹(HT − g)``.
        u: Torque returned [N·m].
    """

    def __init__(self, owner: "TrackingController"):
        self._owner = owner
        work = owner._work
        self.q = work[K.R_Q] if owner.robot.euclidean else np.zeros(owner.robot.nq)
        self.v = work[K.R_V]
        self.e = work[K.R_E]
        self.e_dot = work[K.R_ED]
        self.U = work[K.R_U]
        self._k1 = np.zeros(owner.nv)
        self._k1_of = None  # the torque array the cached K1 belongs to

    @property
    def t(self) -> float:
        """Time of the step [s]."""
        return self._owner._t

    @property
    def u(self) -> np.ndarray:
        """Torque returned by the step [N·m]."""
        return self._owner._u

    @property
    def psi(self) -> float:
        """``ψ = ψ_M |U| + ψ_N`` (3.24); 0 for controllers without K2."""
        return float(self._owner._sc[K.S_PSI])

    @property
    def w_norm(self) -> float:
        """``|W|`` (3.28); 0 for controllers without K2."""
        return float(self._owner._sc[K.S_WNORM])

    @property
    def saturated(self) -> bool:
        """``|W| > 1``: outside the boundary layer, K2 at its full magnitude."""
        return self.w_norm > 1.0

    @property
    def k1(self) -> np.ndarray:
        """``K1 = N̂ + M̂ U`` (3.26) [N·m] (one RNEA, computed on first access)."""
        if self._k1_of is not self._owner._u:
            self._k1[:] = self._owner._k1_of_last()
            self._k1_of = self._owner._u
        return self._k1

    @property
    def k2(self) -> np.ndarray:
        """``K2 = u − K1`` (3.27) [N·m]."""
        return self.u - self.k1

    @property
    def w(self) -> np.ndarray:
        """The vector ``W`` of (3.28) (a new array; Φ as documented by the controller)."""
        return self._owner._w_vector()
