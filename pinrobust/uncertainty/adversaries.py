"""Adversarial disturbances of the full declared size, for testing a guarantee where it is tightest.

A guarantee built on ``|Φ⁻¹M̂⁻¹ΔN| ≤ ψ̄_N`` (spec §5) must hold for *every* ``ΔN`` of that
size, not only for the model errors a random plant happens to have. These are
disturbances ``D(t, q, q̇)`` (``M q̈ + N + D = u``, pass them as ``simulate(...,
disturbance=...)``) whose whitened size is exactly the bound, ``|L⁻¹D| = size(q, q̇, t)``
with ``M̂ = L Lᵀ`` (Φ = Cholesky), pointed in the direction that hurts most by a first-order
argument. Since ``D`` enters the error dynamics as ``ë = … + M⁻¹D`` and ``M̂⁻¹D = L⁻ᵀ w`` with
``w = L⁻¹D``, the rate of a quantity ``cᵀė`` grows fastest for ``w ∝ L⁻¹c``:

* :class:`AlongError` — ``w ∝ L⁻¹e``: grows ``|e|`` (spec §9).
* :class:`BangBang` — ``w ∝ L⁻¹ sign(s)``, ``s = ė − σe``: pushes every sliding variable outward.
* :class:`JointTargeted` — ``w ∝ sign(s_i) L⁻¹e_i`` (``e_i`` the i-th unit vector): spends the
  whole budget on one joint's ``s_i`` (spec §9.2; the light wrist is where it hurts).
* :class:`AgainstK2` — ``w ∝ L⁻¹K2`` of the controller's last step: cancels the robust term.

Joint-space tracking (``e = yd − q``) on a Euclidean robot. Each call factors ``M̂(q)``
(numpy): these are test instruments, not control-loop code.
"""

from __future__ import annotations

from typing import Callable, Union

import numpy as np
import pinocchio as pin

from .._validation import broadcast_parameter, count, nonnegative_number
from ..exceptions import InvalidParameterError
from ..references import Reference
from ..robot import Robot

__all__ = ["Adversary", "AlongError", "BangBang", "JointTargeted", "AgainstK2"]

Size = Union[float, Callable[[np.ndarray, np.ndarray, float], float]]


class Adversary:
    """``D(t, q, q̇) = size · L w / |w|`` with ``w`` from :meth:`direction` (``D = 0`` where ``w = 0``).

    Args:
        nominal: The controller's model (``M̂ = L Lᵀ`` whitens the size).
        reference: The reference the loop tracks (the adversary sees the error).
        size: The whitened size ``|L⁻¹D|``: a constant ≥ 0, or a callable ``size(q, v, t)``
            (e.g. ``uncertainty.psi_n_bar_at`` for the full declared ψ̄_N).
        sigma: ``σ`` of the law [1/s] (for ``s = ė − σe``), scalar or per joint.
    """

    def __init__(self, nominal: Robot, reference: Reference, size: Size, sigma=-4.0):
        if not isinstance(nominal, Robot) or not nominal.euclidean:
            raise InvalidParameterError("adversaries need a pinrobust Robot with Euclidean joints (joint-space e)")
        if not isinstance(reference, Reference) or reference.size != nominal.nv:
            raise InvalidParameterError(f"the reference must be a pinrobust Reference of size {nominal.nv}")
        if not callable(size):
            size = nonnegative_number("size", size, "the whitened size |L⁻¹D| of the disturbance, or a callable "
                                      "size(q, v, t)")
        self.nominal, self.reference, self.size = nominal, reference, size
        self.sigma = broadcast_parameter("sigma", sigma, nominal.nv)
        self._data = nominal.create_data()

    def direction(self, L: np.ndarray, e: np.ndarray, s: np.ndarray) -> np.ndarray:
        """The whitened direction ``w`` (any length; normalised by the caller)."""
        raise NotImplementedError

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        yd, yd_dot, _ = self.reference(t)
        e, e_dot = yd - q, yd_dot - v
        s = e_dot - self.sigma * e
        L = np.linalg.cholesky(pin.crba(self.nominal.model, self._data, q))
        w = self.direction(L, e, s)
        norm = float(np.linalg.norm(w))
        size = float(self.size(q, v, t)) if callable(self.size) else float(self.size)
        if norm == 0.0 or size == 0.0:
            return np.zeros(self.nominal.nv)
        return size * (L @ (w / norm))  # |L⁻¹D| = size


class AlongError(Adversary):
    """``w ∝ L⁻¹e``: the direction that grows ``|e|`` fastest."""

    def direction(self, L, e, s):
        return np.linalg.solve(L, e)


class BangBang(Adversary):
    """``w ∝ L⁻¹ sign(s)``: every sliding variable pushed outward at once."""

    def direction(self, L, e, s):
        return np.linalg.solve(L, np.sign(s))


class JointTargeted(Adversary):
    """``w ∝ sign(s_i) L⁻¹e_i``: the whole budget on joint ``i``'s sliding variable (spec §9.2).

    Args:
        joint: Index ``i`` of the targeted joint (velocity order).
    """

    def __init__(self, nominal: Robot, reference: Reference, size: Size, joint: int, sigma=-4.0):
        super().__init__(nominal, reference, size, sigma)
        self.joint = count("joint", joint, "index of the targeted joint", minimum=0)
        if self.joint >= nominal.nv:
            raise InvalidParameterError(f"joint must be < {nominal.nv} (the robot's joints), got {joint}")

    def direction(self, L, e, s):
        unit = np.zeros(len(e))
        unit[self.joint] = 1.0 if s[self.joint] >= 0 else -1.0
        return np.linalg.solve(L, unit)


class AgainstK2(Adversary):
    """``w ∝ L⁻¹K2`` of the controller's last step: the disturbance that cancels the robust term.

    Args:
        controller: The law under test (its ``last.k2`` is read at each call).
    """

    def __init__(self, nominal: Robot, reference: Reference, size: Size, controller, sigma=-4.0):
        super().__init__(nominal, reference, size, sigma)
        self.controller = controller

    def direction(self, L, e, s):
        return np.linalg.solve(L, np.asarray(self.controller.last.k2, dtype=float))
