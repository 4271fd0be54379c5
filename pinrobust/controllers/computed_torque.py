"""Computed torque / resolved-acceleration control: ``u = K1`` alone (3.26)."""

from __future__ import annotations

from .base import TrackingController

__all__ = ["ComputedTorque"]


class ComputedTorque(TrackingController):
    """``u = K1 = N̂(q, q̇) + M̂(q) D1E0⁻¹(HT − g)`` (3.26): the baseline without K2.

    With an exact model it gives ``ë = HT``, i.e. error dynamics with poles
    ``σ_i ± jω_i``; it has no term that absorbs model error. It shares the K1
    code path with :class:`~pinrobust.RobustTracking`.

    Args:
        robot: Nominal model.
        sigma: ``σ_i < 0`` [1/s], scalar or per component.
        omega: ``ω_i > 0`` [rad/s], scalar or per component.
        error: Tracking-error function (default joint space).
    """

    def __repr__(self) -> str:
        return (
            f"ComputedTorque({self.robot.name!r}, sigma={self.sigma.tolist()}, "
            f"omega={self.omega.tolist()})"
        )
