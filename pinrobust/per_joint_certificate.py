"""Theorem 3: per-joint bounds from the deadbeat's quasi-steady state (§13 of docs/sampled-data-certificate-draft.md).

Theorem 2 of the draft reaches each joint through one whitened number, ``|e_i| ≤ √m_i X∞/|σ|``: the ball
``|L⁻¹ΔN| ≤ ψ̄_N`` lets the whole whitened model error sit on the lightest joint, so a light wrist sets the bound
(``(M̂⁻¹)_66`` is 67 on the UR5, 2080 on the UR10). Once Theorem 2's box is entered and every step is unsaturated
(C7), the robust torque learns the plant's torque error ``τ*_k`` within one period: ``s_k = (h + θ)M̂_k⁻¹τ*_k + z_k``,
a per-joint term through the *nominal* inverse inertia plus a whitened remainder ``Z_k = |L_kᵀz_k|`` that contracts
like Lemma 5 and is driven only by O(h) terms (Lemma 8). Per joint (Lemma 9)
``|s_i| ≤ Ŝ_i(Z) = (h + θ)T_i + √m_i[(1 + βλp⁺)Z + hβω²ξ̄ + (h²/2)(U′_s + p⁺ν_δ)]`` and the error follows by the
per-joint filter (I16); the torque is the true plant's inverse dynamics plus ``αM̂_kz_k`` (E6, I35).

Its extra inputs are **per-joint constants** (A6, :class:`PerJointConstants`): ``T⁰_i`` (the nominal inverse
inertia's image of the plant's torque error along the reference), ``T^u_i`` (the true plant's torque), and whitened
rates of the model error. :func:`pinrobust.per_joint_tube.per_joint_constants` proves them over the certificate's tube
for a scaling set and a Sinusoid (§14, ``source="proven"``; :meth:`pinrobust.SampledRobustTracking.certify_per_joint`
does it and :func:`pinrobust.simulate` then checks runs against the proven bound);
:func:`pinrobust.studies.per_joint.grid_constants` estimates them on a grid (``source="grid estimate"``), which says
what the proof costs, not a guarantee. Exact measurements only.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from ._validation import float_array, nonnegative_number
from .exceptions import InvalidParameterError
from .sampled_certificate import SampledCertificate

__all__ = ["PerJointConstants", "PerJointBound", "refine_per_joint", "unsaturated_condition"]

logger = logging.getLogger(__name__)

_RATES = {
    "ell_dW": "the whitened rate of ΔM, sup ‖L⁻¹(∂ΔM/∂q·w)L⁻ᵀ‖/|w| [1/rad]",
    "ell_dNq": "sup ‖L⁻¹ ∂ΔN/∂q‖ over the tube and the plant set",
    "ell_dNv": "sup ‖L⁻¹ ∂ΔN/∂q̇ L⁻ᵀ‖ over the tube and the plant set [1/s]",
    "ell_dNt": "sup |L⁻¹ ∂ΔN/∂t| (a disturbance's rate; 0 without one)",
}


def _per_joint(name: str, value, n: Optional[int], what: str) -> np.ndarray:
    arr = float_array(name, value)
    if arr.ndim != 1 or arr.size == 0 or (n is not None and arr.size != n) or not np.all(np.isfinite(arr)) \
            or np.any(arr < 0):
        size = "one per joint" if n is None else f"{n} of them, one per joint"
        raise InvalidParameterError(f"{name} must be {what}, finite and ≥ 0, {size}; got {np.round(arr, 6).tolist()}")
    return arr


@dataclass(frozen=True)
class PerJointConstants:
    """A6 of §13: bounds over the tube 𝒯 and over the declared plant set. Units: rad, s, N·m.

    Attributes:
        T0: ``T⁰_i ≥ |(M̂(q)⁻¹(ΔM(q) ÿd(t) + ΔN(t, q, q̇)))_i|`` [rad/s²] on 𝒯, ``ΔM = M − M̂``, ``ΔN = N + D − N̂``.
        Tu: ``T^u_i ≥ |(M(q) ÿd(t) + N(q, q̇) + D(t))_i|`` [N·m] (the true plant's torque along the reference), or
            ``None`` (no torque bound).
        ell_dW, ell_dNq, ell_dNv, ell_dNt: the model error's whitened rates, as A5's ``ℓ_W``, ``ℓ_Nq``, ``ℓ_Nv`` are
            the nominal model's, and ``|L⁻¹∂ΔN/∂t|`` (0 without a time-varying disturbance).
        source: ``"proven"`` (sups over 𝒯 and the set) or e.g. ``"grid estimate"``, ``"run maxima"``.
    """

    T0: np.ndarray
    ell_dW: float
    ell_dNq: float
    ell_dNv: float
    ell_dNt: float = 0.0
    Tu: Optional[np.ndarray] = None
    source: str = "grid estimate"

    def __post_init__(self) -> None:
        T0 = _per_joint("T0", self.T0, None, "per-joint bounds on |(M̂⁻¹(ΔM ÿd + ΔN))_i| [rad/s²]")
        object.__setattr__(self, "T0", T0)
        if self.Tu is not None:
            object.__setattr__(self, "Tu", _per_joint("Tu", self.Tu, T0.size,
                                                      "per-joint bounds on the true plant's torque [N·m]"))
        for name, meaning in _RATES.items():
            object.__setattr__(self, name, nonnegative_number(name, getattr(self, name), meaning))

    @property
    def nv(self) -> int:
        return int(self.T0.size)


@dataclass(frozen=True)
class PerJointBound:
    """Theorem 3 for one certificate (Theorem 2's, which must hold) and one set of per-joint constants.

    ``conditions`` maps C7 (every step unsaturated, ``lhs ≤ rhs``), C10 (``g(λ_u + d₁) < 1``) and C11
    (``p⁺hc_v < 1``) to ``(lhs, rhs)``; ``values`` holds §13's derived constants by their names in the draft.
    """

    certificate: SampledCertificate
    constants: PerJointConstants
    conditions: dict = field(default_factory=dict)
    values: dict = field(default_factory=dict)

    @property
    def failed(self) -> list[str]:
        """Theorem 2's failed conditions (as ``"Theorem 2's C6"``), then §13's own."""
        return ([f"Theorem 2's {k}" for k in self.certificate.failed]
                + [k for k, (lhs, rhs) in self.conditions.items() if not (lhs <= rhs if k == "C7" else lhs < rhs)])

    @property
    def holds(self) -> bool:
        return not self.failed

    @property
    def proven(self) -> bool:
        """True only when both the certificate's tube constants and the per-joint ones are proven."""
        return (self.holds and self.certificate.constants.source.startswith("proven")
                and self.constants.source == "proven")

    def rates(self, Z: float) -> dict:
        """§13's period quantities at ``Z_k = Z``: ``Q_s`` (I30), ``nu_delta`` (I29), ``U_s`` (I31), ``nu_tau``
        (I32) and ``D_Z`` (I33)."""
        v, c, cc = self.values, self.certificate, self.certificate.constants
        h, sig, om, alpha = c.period, abs(c.sigma), c.omega, v["alpha"]
        pp, g, rho = v["p_plus"], v["g"], v["rho_bar"]
        Q_s = (v["U_w"] + pp * h * v["nu0"] + pp * alpha * Z) / (1 - pp * h * v["c_v"])
        nu_d = v["nu0"] + v["c_v"] * Q_s
        U_s = (cc.ell * cc.J + (sig ** 2 + om ** 2) * (v["X"] + sig * v["xi_bar"])
               + 2 * sig * (h * cc.ell * cc.J + v["w2"] * v["Xi"] + 2 * sig * v["X"] + pp * (h * nu_d + alpha * Z)))
        U_plus = g * (v["U_w"] + h * U_s)
        T_plus = v["r_bar"] * U_plus + (1 - c.r0) * cc.psi_N_hat
        k = self.constants
        nu_t = (cc.ell_W * cc.V_bar * T_plus + k.ell_dW * cc.V_bar * U_plus + v["r_bar"] * g * U_s
                + k.ell_dNq * cc.V_bar + g * k.ell_dNv * Q_s + k.ell_dNt) / math.sqrt(1 - rho)
        D_Z = (h * v["beta"] * om ** 2 * v["xi_bar"] + v["kappa2"] * (U_s + pp * nu_d)
               + (h + c.layer) * ((1 - v["ez"]) * v["T_w"] + h * nu_t))
        return {"Q_s": Q_s, "nu_delta": nu_d, "U_s": U_s, "nu_tau": nu_t, "D_Z": D_Z}

    def next_Z(self, Z: float) -> float:
        """Lemma 8's comparison: ``Z_{k+1} ≤ g(λ_u Z_k + D_Z(Z_k))`` (I33)."""
        return self.values["g"] * (self.values["lam_u"] * Z + self.rates(Z)["D_Z"])

    def S_hat(self, Z: float) -> np.ndarray:
        """(I34) ``Ŝ_i(Z)`` [rad/s]: the bound on ``|s_i|`` over a period whose sample has ``Z_k ≤ Z``."""
        v, c = self.values, self.certificate
        r = self.rates(Z)
        h = c.period
        whitened = ((1 + v["beta"] * v["lam"] * v["p_plus"]) * Z + h * v["beta"] * c.omega ** 2 * v["xi_bar"]
                    + 0.5 * h ** 2 * (r["U_s"] + v["p_plus"] * r["nu_delta"]))
        return (h + c.layer) * v["T"] + np.sqrt(c.constants.m) * whitened

    @property
    def Z_inf(self) -> float:
        """(I36) ``Z∞ = g d₀ / (1 − g(λ_u + d₁))``: the whitened remainder's ultimate bound."""
        if not self.holds:
            return math.inf
        v = self.values
        return v["g"] * v["d0"] / (1 - v["g"] * (v["lam_u"] + v["d1"]))

    @property
    def ultimate(self) -> np.ndarray:
        """Per joint, ``min(ẽ_i∞, b_i∞)`` [rad]: Theorem 3's ultimate bound ``ẽ_i∞ = Ŝ_i(Z∞)/|σ|`` (I36), never above
        Theorem 2's (both hold)."""
        if not self.holds:
            return self.certificate.ultimate
        return np.minimum(self.S_hat(self.Z_inf) / abs(self.certificate.sigma), self.certificate.ultimate)

    def start_Z(self, X0: float) -> float:
        """``Z̄_N = |L_Nᵀs_N| + (h + θ)T_w`` for ``X0 ≥ |L_Nᵀs_N|`` (0 at rest on the reference)."""
        return float(X0) + (self.certificate.period + self.certificate.layer) * self.values["T_w"]

    def comparison(self, Z0: float, e0, steps: int) -> dict:
        """Theorem 3's transient from a sample in the box with ``Z_N ≤ Z0`` and ``|e_i(t_N)| ≤ e0_i``: arrays ``Z``
        (``steps + 1``), ``b`` (per joint at the samples, ``steps + 1`` rows; I16 with Ŝ_i) and ``S_hat``."""
        v = self.values
        e0 = np.abs(float_array("e0", e0))
        if e0.shape != (self.constants.nv,) or not np.all(np.isfinite(e0)):
            raise InvalidParameterError(f"e0 must be {self.constants.nv} finite per-joint bounds on |e_i(t_N)| [rad], "
                                        f"got {e0.tolist()}")
        if not (math.isfinite(Z0) and Z0 >= 0):
            raise InvalidParameterError(f"Z0 must be a finite number ≥ 0 (a bound on |L_Nᵀz_N|), got {Z0!r}")
        Z, b, S = [float(Z0)], [e0], []
        for _ in range(int(steps)):
            S.append(self.S_hat(Z[-1]))
            b.append(v["ez"] * b[-1] + self.certificate.period * v["beta"] * S[-1])
            Z.append(self.next_Z(Z[-1]))
        return {"Z": np.array(Z), "b": np.array(b), "S_hat": np.array(S)}

    def envelope(self, t, Z0: float, e0) -> np.ndarray:
        """Theorem 3's transient ``b̃_i(t)`` [rad] at times ``t`` [s] (from sample 0, in Theorem 2's box, with
        ``Z_0 ≤ Z0`` and ``|e_i(0)| ≤ e0_i``): on period k the larger of ``b̃_i(t_k)`` and ``b̃_i(t_{k+1})`` (I16),
        shape ``(len(t), n)``."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        h = self.certificate.period
        steps = int(math.ceil(float(t[-1]) / h - 1e-9)) + 1
        b = self.comparison(Z0, e0, steps)["b"]
        k = np.minimum(np.floor(t / h + 1e-9).astype(int), steps - 1)
        return np.maximum(b[k], b[k + 1])

    def torque_bound(self, Z: Optional[float] = None) -> Optional[np.ndarray]:
        """(I35) per joint [N·m] at a step with ``Z_k ≤ Z`` (default ``Z∞``, the steady state):
        ``T^u_i + (1 + b)√M_diag,i (|ω² − σ²|Ξ′ + 2|σ|X′) + α√M_diag,i Z``. ``None`` without ``T^u`` or ``M_diag``."""
        c, k, v = self.certificate, self.constants, self.values
        if k.Tu is None or c.constants.M_diag is None or not self.holds:
            return None
        Z = self.Z_inf if Z is None else float(Z)
        root = np.sqrt(c.constants.M_diag)
        return k.Tu + (1 + v["b"]) * root * (v["w2"] * v["Xi"] + 2 * abs(c.sigma) * v["X"]) + v["alpha"] * root * Z

    def run_torque_bound(self, Z0: float) -> Optional[np.ndarray]:
        """Per joint [N·m], a bound on ``|u_k,i|`` at every step of a run whose comparison starts at ``Z̄_N = Z0``:
        ``min(Theorem 2's, (I35) at max(Z0, Z∞))`` (``Z̄_k`` moves monotonically from ``Z0`` to ``Z∞``: its map is
        affine with a slope in [0, 1), C10). ``None`` without torque data."""
        t2, t3 = self.certificate.torque_bound(), self.torque_bound(max(float(Z0), self.Z_inf))
        if t3 is None:
            return t2
        return t3 if t2 is None else np.minimum(t2, t3)

    def describe(self) -> str:
        c = self.certificate
        lines = [f"Theorem 3 (§13) on the {c.constants.source} certificate with {self.constants.source} per-joint "
                 f"constants:"]
        for k, (lhs, rhs) in self.conditions.items():
            lines.append(f"  {k}: {lhs:.6g} {'≤' if k == 'C7' else '<'} {rhs:.6g}  "
                         f"{'FAILS' if k in self.failed else 'ok'}")
        if self.certificate.failed:
            lines.append(f"  no Theorem 2 box: {', '.join(self.certificate.failed)} fail(s)")
        if self.holds:
            lines.append(f"  Z∞ = {self.Z_inf:.4g} (X∞ = {c.X_inf:.4g}); per-joint ultimate "
                         f"{np.array2string(self.ultimate, precision=4)} rad against Theorem 2's "
                         f"{np.array2string(c.ultimate, precision=4)} rad")
            own = self.S_hat(self.Z_inf) / abs(c.sigma)
            looser = [str(i + 1) for i in np.flatnonzero(own >= c.ultimate)]
            if looser:
                lines.append(f"  on joint(s) {', '.join(looser)} Theorem 3's own bound is not below Theorem 2's, which "
                             f"is reported there")
        return "\n".join(lines)


def unsaturated_condition(certificate: SampledCertificate, eps: float = 0.0) -> tuple[float, float]:
    """Theorem 3's C7 as ``(lhs, rhs)``, held when ``lhs ≤ rhs``: ``X′/(h + θ) ≤ ψ̌_N/γ`` (no step in the box
    ``B∞(ε)`` saturates). It needs only Theorem 2's certificate, so it can be checked before A6 is proven."""
    c = certificate
    return (1 + eps) * c.X_inf / (c.period + c.layer), c.constants.psi_N_check / c.values["gamma"]


def refine_per_joint(certificate: SampledCertificate, constants: PerJointConstants, eps: float = 0.0) -> PerJointBound:
    """Theorem 3 (§13) for ``certificate`` (Theorem 2's; it must hold) and A6 ``constants``.

    ``eps`` is the ε of the box ``B∞(ε)`` the comparison has entered (0: ``B∞``, e.g. a start at rest on the
    reference): ``(X′, Ξ′) = (1 + ε)(X∞, Ξ∞)``. Under C7 at that box no C6(ε) is needed (no step in it saturates);
    entering it and its tube condition TC∞(ε) are Theorem 2's, for the caller to check
    (:meth:`~pinrobust.sampled_certificate.SampledCertificate.comparison`, ``admits``). Raises :class:`NotImplementedError` for a certificate with measurement
    noise (§13 is for exact measurements).
    """
    c = certificate
    if not isinstance(c, SampledCertificate):
        raise InvalidParameterError(f"certificate must be a SampledCertificate (certify_sampled, "
                                    f"SampledRobustTracking.certify), got {type(c).__name__}")
    if c.velocity_noise or c.position_noise:
        raise NotImplementedError(f"Theorem 3 (§13) covers exact measurements only; this certificate allows velocity "
                                  f"noise {c.velocity_noise:g} rad/s and position noise {c.position_noise:g} rad")
    if not isinstance(constants, PerJointConstants):
        raise InvalidParameterError(f"constants must be PerJointConstants, got {type(constants).__name__}")
    cc = c.constants
    n = constants.nv
    if n != cc.m.size:
        raise InvalidParameterError(f"the per-joint constants are for {n} joints, the certificate for {cc.m.size}")
    if isinstance(eps, bool) or not isinstance(eps, (int, float)) or not math.isfinite(eps) or eps < 0:
        raise InvalidParameterError(f"eps must be a finite number ≥ 0 (the box B∞(ε) entered), got {eps!r}")
    if not c.holds:  # no box: Theorem 3 has nothing to stand on (failed names Theorem 2's conditions)
        return PerJointBound(c, constants, {}, {})
    cv = c.values
    h, th = c.period, c.layer
    sig, om = abs(c.sigma), c.omega
    alpha = 1.0 / (h + th)
    a_m, b_m = c.mass_bounds if c.mass_bounds is not None else (c.r0, c.r0)
    X, Xi = (1 + eps) * c.X_inf, (1 + eps) * c.Xi_inf
    beta, ez, g, rho, pp = cv["beta"], cv["ez"], cv["g"], cv["rho_bar"], cv["p_plus"]
    w2 = abs(om ** 2 - c.sigma ** 2)
    r_bar = max(a_m, b_m)
    U_w = cc.ell * cc.A + w2 * Xi + 2 * sig * X  # ≥ |L_kᵀU_k| (I9e)
    k = constants
    values = {
        "alpha": alpha, "lam": h * alpha, "beta": beta, "ez": ez, "g": g, "rho_bar": rho, "p_plus": pp,
        "lam_u": cv["lam_u"], "w2": w2, "r_bar": r_bar, "b": b_m, "X": X, "Xi": Xi, "xi_bar": Xi + h * beta * X,
        "U_w": U_w, "T_w": r_bar * U_w + (1 - c.r0) * cc.psi_N_hat,
        "nu0": (1 + rho) * (cc.ell_W + k.ell_dW) * cc.V_bar * U_w + g * (cc.ell_Nq + k.ell_dNq) * cc.V_bar
               + g * k.ell_dNt,
        "c_v": (1 + rho) * (cc.ell_Nv + k.ell_dNv),
        "kappa2": h * (1 - beta) / sig,
        "T": k.T0 + np.sqrt(cc.m) * r_bar * (w2 * Xi + 2 * sig * X),
    }
    conditions = {"C7": unsaturated_condition(c, eps), "C11": (pp * h * values["c_v"], 1.0)}
    out = PerJointBound(c, constants, conditions, values)
    if conditions["C11"][0] < 1:
        d0 = out.rates(0.0)["D_Z"]
        values["d0"], values["d1"] = d0, out.rates(1.0)["D_Z"] - d0  # D_Z is affine in Z
        conditions["C10"] = (g * (values["lam_u"] + values["d1"]), 1.0)
    else:
        conditions["C10"] = (math.inf, 1.0)
    if out.failed:
        logger.info("Theorem 3: %s fail(s)", ", ".join(out.failed))
    return out
