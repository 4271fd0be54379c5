"""Theorem 2.1: the explicit bound on the tracking error (spec §7).

With ``v(t) = |P_H⁻¹ T(t)|`` (2.22),

.. math::

    v^2 = \\sum_i \\theta_i^{-2}\\left[e_i^2 + \\left(\\frac{\\dot e_i - \\sigma_i e_i}{\\omega_i}\\right)^2\\right],

``β_H = −max σ_i``, ``‖C P_H‖ = max θ_i`` and (2.23)

.. math::

    \\delta_H = \\|CP_H\\| \\sqrt{\\gamma / (4\\beta_H)}, \\qquad
    \\delta_0 = \\sqrt{4\\beta_H/\\gamma}\\; v(t_0),

the error obeys, for all ``t ≥ t0`` (2.24),
``|e(t)| ≤ δ_E + δ_H`` if ``δ_0 ≤ 1`` and
``|e(t)| ≤ δ_E + δ_H (1 + (δ_0² − 1) e^{−2β_H (t − t0)})^½`` otherwise.
With no model error, ``|e(t)| ≤ ‖C P_H‖ v(t0) e^{−β_H (t − t0)}`` (2.25).

All functions accept per-component parameters (arrays of size m) or scalars
and broadcast over a time array ``t`` [s]. Errors are in the units of ``e``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .exceptions import InvalidParameterError
from ._validation import float_array

__all__ = [
    "beta_h",
    "norm_cph",
    "modal_norm",
    "delta_h",
    "delta_0",
    "modal_bound",
    "error_bound",
    "exact_model_bound",
    "component_bounds",
    "time_to_ball",
    "Guarantee",
]


def _arr(x) -> np.ndarray:
    return np.atleast_1d(np.asarray(x, dtype=float))


def beta_h(sigma) -> float:
    """``β_H = −max_i σ_i`` [1/s]: the slowest decay rate of the nominal error."""
    s = _arr(sigma)
    if np.any(s >= 0):
        raise InvalidParameterError(f"sigma must be < 0, got {s.tolist()}")
    return float(-np.max(s))


def norm_cph(theta) -> float:
    """``‖C P_H‖ = max_i θ_i``."""
    th = _arr(theta)
    if np.any(th <= 0):
        raise InvalidParameterError(f"theta must be > 0, got {th.tolist()}")
    return float(np.max(th))


def modal_norm(e, e_dot, sigma, omega, theta) -> np.ndarray | float:
    """``v = |P_H⁻¹ T|`` (2.22) for ``e``, ``ė`` of shape ``(m,)`` or ``(T, m)``."""
    e = np.asarray(e, dtype=float)
    e_dot = np.asarray(e_dot, dtype=float)
    sigma, omega, theta = _arr(sigma), _arr(omega), _arr(theta)
    z = (e / theta) ** 2 + ((e_dot - sigma * e) / (omega * theta)) ** 2
    out = np.sqrt(np.sum(z, axis=-1))
    return float(out) if out.ndim == 0 else out


def _check_gamma(gamma: float) -> float:
    if not (isinstance(gamma, (int, float, np.floating)) and 0.0 < gamma <= 1.0):
        raise InvalidParameterError(f"gamma must be in (0, 1] (γ = (1 − 2 r0)/(1 − r0)), got {gamma}")
    return float(gamma)


def delta_h(sigma, theta, gamma: float) -> float:
    """``δ_H = ‖C P_H‖ (γ/(4β_H))^½`` (2.23): the guaranteed ultimate error."""
    return norm_cph(theta) * math.sqrt(_check_gamma(gamma) / (4.0 * beta_h(sigma)))


def delta_0(v0: float, sigma, gamma: float) -> float:
    """``δ_0 = (4β_H/γ)^½ v(t0)`` (2.23)."""
    return math.sqrt(4.0 * beta_h(sigma) / _check_gamma(gamma)) * float(v0)


def modal_bound(t, v0: float, sigma, gamma: float, t0: float = 0.0) -> np.ndarray:
    """Bound on ``|v(t)|`` from ``V̇ ≤ −2β_H V + γ/2`` (proof of Theorem 2.1).

    ``|v(t)|² ≤ max(V∞, V∞ + (v0² − V∞) e^{−2β_H (t − t0)})`` with ``V∞ = γ/(4β_H)``.
    """
    b = beta_h(sigma)
    v_inf = _check_gamma(gamma) / (4.0 * b)
    t = np.asarray(t, dtype=float)
    decay = np.exp(-2.0 * b * np.maximum(t - t0, 0.0))
    return np.sqrt(v_inf + max(float(v0) ** 2 - v_inf, 0.0) * decay)


def error_bound(t, v0: float, sigma, theta, gamma: float, t0: float = 0.0, delta_e: float = 0.0) -> np.ndarray:
    """The bound (2.24) on ``|e(t)|`` [units of e], for ``t ≥ t0``."""
    dh = delta_h(sigma, theta, gamma)
    d0 = delta_0(v0, sigma, gamma)
    t = np.asarray(t, dtype=float)
    if d0 <= 1.0:
        return np.full(t.shape, delta_e + dh)
    b = beta_h(sigma)
    return delta_e + dh * np.sqrt(1.0 + (d0**2 - 1.0) * np.exp(-2.0 * b * np.maximum(t - t0, 0.0)))


def exact_model_bound(t, v0: float, sigma, theta, t0: float = 0.0) -> np.ndarray:
    """The bound (2.25) on ``|e(t)|`` with no model error: ``‖C P_H‖ v(t0) e^{−β_H (t − t0)}``."""
    t = np.asarray(t, dtype=float)
    return norm_cph(theta) * float(v0) * np.exp(-beta_h(sigma) * np.maximum(t - t0, 0.0))


def component_bounds(t, v0: float, sigma, theta, gamma: float, t0: float = 0.0, exact: bool = False) -> np.ndarray:
    """Per-component bounds (Remark 3.2): ``|e_i(t)| ≤ θ_i |v(t)|``, shape ``(len(t), m)``.

    Args:
        exact: Use the exact-model decay ``v(t) ≤ v0 e^{−β_H(t − t0)}`` instead of (2.24)'s.
    """
    th = _arr(theta)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    if exact:
        vb = float(v0) * np.exp(-beta_h(sigma) * np.maximum(t - t0, 0.0))
    else:
        vb = modal_bound(t, v0, sigma, gamma, t0)
    return vb[:, None] * th[None, :]


def time_to_ball(b: float, v0: float, sigma, theta, gamma: float, delta_e: float = 0.0) -> float:
    """Time [s] after ``t0`` from which ``|e| ≤ b`` is guaranteed (2.36).

    ``τ = (2β_H)⁻¹ ln[(δ_0² − 1) δ_H² / ((b − δ_E)² − δ_H²)]`` when positive, else 0.

    Raises:
        InvalidParameterError: ``b ≤ δ_E + δ_H`` (the ball is never guaranteed).
    """
    dh = delta_h(sigma, theta, gamma)
    if b <= delta_e + dh:
        raise InvalidParameterError(
            f"radius b = {b:.4g} must exceed δ_E + δ_H = {delta_e + dh:.4g}: no smaller ball is guaranteed"
        )
    d0 = delta_0(v0, sigma, gamma)
    if d0 <= 1.0:
        return 0.0
    arg = (d0**2 - 1.0) * dh**2 / ((b - delta_e) ** 2 - dh**2)
    return max(0.0, math.log(arg) / (2.0 * beta_h(sigma)))


@dataclass(frozen=True)
class Guarantee:
    """Theorem 2.1 for one set of design parameters and one initial error.

    Attributes:
        sigma, omega, theta: Per-component design parameters.
        gamma: ``γ`` of (3.8) (1 for an exact model).
        v0: ``v(t0)`` (2.22).
        t0: Initial time [s].
        delta_e: ``δ_E`` (0 when E0 is known exactly).
    """

    sigma: np.ndarray
    omega: np.ndarray
    theta: np.ndarray
    gamma: float
    v0: float
    t0: float = 0.0
    delta_e: float = 0.0

    def __post_init__(self) -> None:
        sizes = set()
        for name in ("sigma", "omega", "theta"):
            arr = np.atleast_1d(float_array(name, getattr(self, name)))
            if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
                raise InvalidParameterError(f"{name} must be a finite scalar or vector (one per component), got {arr.tolist()}")
            sizes.add(arr.size)
            object.__setattr__(self, name, arr)
        if len(sizes - {1}) > 1:
            raise InvalidParameterError(f"sigma, omega and theta must have one size (or be scalars), got sizes {sorted(sizes)}")
        beta_h(self.sigma)
        norm_cph(self.theta)
        if np.any(self.omega <= 0):
            raise InvalidParameterError(f"omega must be > 0 [rad/s], got {self.omega.tolist()}")
        _check_gamma(self.gamma)
        for name, lower in (("v0", "v(t0) = |P_H⁻¹ T(t0)| ≥ 0, a norm"), ("delta_e", "δ_E ≥ 0, a bound")):
            value = getattr(self, name)
            if not (isinstance(value, (int, float, np.floating)) and math.isfinite(value) and value >= 0):
                raise InvalidParameterError(f"{name} must be finite and ≥ 0 ({lower}), got {value!r}")
        if not (isinstance(self.t0, (int, float, np.floating)) and math.isfinite(self.t0)):
            raise InvalidParameterError(f"t0 must be a finite time [s], got {self.t0!r}")

    @classmethod
    def for_controller(cls, law, e0, e_dot0, t0: float = 0.0) -> "Guarantee":
        """The guarantee of a :class:`~pinrobust.RobustTracking` law from ``e(t0)``, ``ė(t0)``."""
        v0 = modal_norm(e0, e_dot0, law.sigma, law.omega, law.theta)
        return cls(np.asarray(law.sigma), np.asarray(law.omega), np.asarray(law.theta), law.gamma, float(v0), t0)

    @property
    def beta_h(self) -> float:
        """``β_H`` [1/s]."""
        return beta_h(self.sigma)

    @property
    def norm_cph(self) -> float:
        """``‖C P_H‖``."""
        return norm_cph(self.theta)

    @property
    def delta_h(self) -> float:
        """Guaranteed ultimate error ``δ_H`` (2.23)."""
        return delta_h(self.sigma, self.theta, self.gamma)

    @property
    def delta_0(self) -> float:
        """``δ_0`` (2.23)."""
        return delta_0(self.v0, self.sigma, self.gamma)

    @property
    def ultimate(self) -> float:
        """``δ_E + δ_H``: the radius ``|e|`` ends up within."""
        return self.delta_e + self.delta_h

    def bound(self, t) -> np.ndarray:
        """(2.24) at times ``t`` [s]."""
        return error_bound(t, self.v0, self.sigma, self.theta, self.gamma, self.t0, self.delta_e)

    def exact_bound(self, t) -> np.ndarray:
        """(2.25) at times ``t`` [s] (valid with no model error)."""
        return exact_model_bound(t, self.v0, self.sigma, self.theta, self.t0)

    def component_bounds(self, t, exact: bool = False) -> np.ndarray:
        """Remark 3.2 bounds, shape ``(len(t), m)``."""
        return component_bounds(t, self.v0, self.sigma, self.theta, self.gamma, self.t0, exact)

    def time_to_ball(self, b: float) -> float:
        """(2.36): time after ``t0`` from which ``|e| ≤ b``."""
        return time_to_ball(b, self.v0, self.sigma, self.theta, self.gamma, self.delta_e)
