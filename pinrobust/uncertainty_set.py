"""Model uncertainty stated in physical terms, sampled into true plants and turned into bounds.

An :class:`UncertaintySet` says how wrong the nominal model may be:

* per-body relative ranges for the mass and for the rotational inertia about the
  centre of mass (dimensionless factors),
* a centre-of-mass offset range [m] (each coordinate),
* a payload range (the nominal robot carries it, :func:`pinrobust.add_payload`;
  its mass factor range),
* viscous [N·m·s/rad] and Coulomb [N·m] friction ranges per joint (the nominal
  model has none),
* a bound ``|D_ext(t)| ≤ d`` [N·m] on an external disturbance torque.

:meth:`UncertaintySet.sample` draws true plants (seeded); :meth:`UncertaintySet.bounds`
gives the declared ``r0`` and ``ψ̄_N(q, q̇)`` (spec §5), **proven** when the body
part is a pure scaling (mass and inertia ranges equal, no offset; spec §6) and
**estimated** (sampled, with a margin, and labelled so) otherwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numba as nb
import numpy as np
import pinocchio as pin

from .controllers._kernel import lambda_max
from .exceptions import InvalidParameterError, _float_array, count, real_number, seed_value
from .plant import inertia_components
from .robot import Robot
from .uncertainty import PHIS, ScalingPsiBound, Uncertainty, actuator_weights

__all__ = ["UncertaintySet", "TruePlant", "JointFriction", "urdf_friction", "COULOMB_SMOOTHING"]

#: Coulomb friction is ``f_c tanh(q̇ / COULOMB_SMOOTHING)`` [rad/s]: bounded by ``f_c``
#: like ``f_c sign(q̇)``, and smooth enough for a fixed-step RK4.
COULOMB_SMOOTHING = 1e-3


@dataclass(frozen=True, eq=False)
class JointFriction:
    """Joint friction as a disturbance ``D(t, q, q̇) = F_v q̇ + F_c tanh(q̇ / COULOMB_SMOOTHING)`` [N·m].

    Args:
        viscous: Per-joint viscous coefficients ``F_v`` [N·m·s/rad].
        coulomb: Per-joint Coulomb levels ``F_c`` [N·m].

    ``|D_i| ≤ F_v,i |q̇_i| + F_c,i``. Picklable, so campaigns can send it to workers.
    """

    viscous: np.ndarray
    coulomb: np.ndarray

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return friction_torque(self.viscous, self.coulomb, v)


def friction_torque(viscous: np.ndarray, coulomb: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``F_v q̇ + F_c tanh(q̇ / COULOMB_SMOOTHING)`` [N·m]: the one friction model of the package."""
    return viscous * v + coulomb * np.tanh(v / COULOMB_SMOOTHING)


def urdf_friction(robot: Robot) -> JointFriction:
    """The joint ``damping`` and ``friction`` a URDF declares, as a disturbance for :func:`pinrobust.simulate`.

    Pinocchio's rigid-body algorithms (CRBA, RNEA, ABA) ignore these URDF fields, so
    the models and the simulator do too unless this is passed as ``disturbance=``.
    A controller then needs them in its declared ``ψ̄_N`` (e.g.
    ``UncertaintySet(viscous=(0, max damping), coulomb=(0, max friction))``), or the
    assumption monitor reports them as undeclared.
    """
    model = robot.model
    return JointFriction(np.array(model.damping, dtype=float), np.array(model.friction, dtype=float))


def _range(name: str, value, allow_zero: bool = False) -> tuple[float, float]:
    arr = _float_array(name, value)
    if arr.shape != (2,):
        raise InvalidParameterError(f"{name} = {value!r}: expected a range (lo, hi) of two numbers")
    lo, hi = (float(x) for x in arr)
    ok = (0.0 <= lo if allow_zero else 0.0 < lo) and lo <= hi and math.isfinite(hi)
    if not ok:
        raise InvalidParameterError(f"{name} = {value!r}: expected (lo, hi) with {'0 ≤' if allow_zero else '0 <'} lo ≤ hi")
    return lo, hi


class SetPsiBound:
    """``ψ̄_N(q, q̇) = ψ_inertial(q, q̇) + ‖L⁻¹‖ (|F_v,max ⊙ |q̇| + F_c,max| + d)`` (Φ = Cholesky).

    A picklable callable (campaigns send it to worker processes).
    """

    def __init__(self, robot: Robot, mass, payload, viscous_max: float, coulomb_max: float, disturbance: float,
                 inertia=None):
        self.inertial = ScalingPsiBound(robot, mass, payload, inertia_scale=inertia)
        self.model = robot.model
        self.fv, self.fc, self.d = float(viscous_max), float(coulomb_max), float(disturbance)
        n = robot.nv
        self._scratch = np.zeros((2 * n + 4, n))

    def __getstate__(self):
        return {k: v for k, v in self.__dict__.items() if k != "_data"}

    def __call__(self, q, v, t: float = 0.0) -> float:
        if not (self.fv or self.fc or self.d):
            return self.inertial(q, v, t)
        if not hasattr(self, "_data"):
            self._data = self.model.createData()
        M = pin.crba(self.model, self._data, q)  # one CRBA for both terms
        inertial = self.inertial.at_mass_matrix(q, v, M)  # raises MassMatrixError when M̂ is not PD
        return inertial + _friction_term(M, v, self.fv, self.fc, self.d, self._scratch)


@nb.njit(cache=True)
def _friction_term(M, v, fv, fc, d, scratch):
    """``‖L⁻¹‖ (|F_v ⊙ |q̇| + F_c| + d)`` with ``‖L⁻¹‖ = 1/√λ_min(M̂)`` (``M̂ = L Lᵀ``), compiled.

    ``λ_min(M̂) = −λ_max(−M̂)`` by the kernel's tridiagonal Newton iteration (to rounding).
    """
    n = M.shape[0]
    A = scratch[:n]
    for i in range(n):
        for j in range(n):
            A[i, j] = -M[i, j]
    lam_min = -lambda_max(A, scratch[n : 2 * n], scratch[2 * n], scratch[2 * n + 1], scratch[2 * n + 2],
                          scratch[2 * n + 3], n, 0.0)
    s = 0.0
    for i in range(n):
        f = fv * abs(v[i]) + fc
        s += f * f
    if not (lam_min > 0.0):
        return math.inf  # (not reached: the inertial term has refused a non-PD M̂ first)
    return (math.sqrt(s) + d) / math.sqrt(lam_min)


@dataclass
class TruePlant:
    """A sampled true robot: inertias (a :class:`Robot`), friction and a disturbance.

    ``disturbance(t, q, v)`` is the ``D(t)`` of spec §1 (``M q̈ + N + D = u``):
    friction plus the external torque. Pass it to :func:`pinrobust.simulate` (or
    pass the plant itself: ``simulate(plant, ...)`` uses both).
    """

    robot: Robot
    viscous: np.ndarray
    coulomb: np.ndarray
    disturbance_amplitude: np.ndarray
    disturbance_frequency: float
    seed: int

    def disturbance(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``D = F_v q̇ + F_c tanh(q̇/v_s) + D_ext(t)`` [N·m], ``|D_ext(t)| ≤ d``."""
        ext = self.disturbance_amplitude * math.sin(2 * math.pi * self.disturbance_frequency * t)
        return friction_torque(self.viscous, self.coulomb, v) + ext

    @property
    def name(self) -> str:
        return self.robot.name


@dataclass
class UncertaintySet:
    """The set of true robots a nominal model stands for (see the module docstring).

    Args:
        robot: The nominal robot (with its nominal payloads, if any).
        mass: Range of each body's mass factor.
        inertia: Range of each body's rotational-inertia factor (about its centre of mass).
        com_offset: Largest offset of each centre-of-mass coordinate [m].
        payload: Range of the payloads' factors (mass and inertia together).
        payload_offset: Largest offset of each payload centre-of-mass coordinate [m]
            (in the frame of the joint that carries it).
        viscous: Range of each joint's viscous friction [N·m·s/rad].
        coulomb: Range of each joint's Coulomb friction [N·m].
        disturbance: Bound ``d`` on ``|D_ext(t)|`` [N·m].
    """

    robot: Robot
    mass: tuple[float, float] = (1.0, 1.0)
    inertia: tuple[float, float] = (1.0, 1.0)
    com_offset: float = 0.0
    payload: tuple[float, float] = (1.0, 1.0)
    payload_offset: float = 0.0
    viscous: tuple[float, float] = (0.0, 0.0)
    coulomb: tuple[float, float] = (0.0, 0.0)
    disturbance: float = 0.0

    def __post_init__(self) -> None:
        self.mass = _range("mass", self.mass)
        self.inertia = _range("inertia", self.inertia)
        self.payload = _range("payload", self.payload, allow_zero=True)
        self.viscous = _range("viscous", self.viscous, allow_zero=True)
        self.coulomb = _range("coulomb", self.coulomb, allow_zero=True)
        self.com_offset = real_number("com_offset", self.com_offset, "largest centre-of-mass offset, [m]")
        self.payload_offset = real_number("payload_offset", self.payload_offset, "largest payload offset, [m]")
        self.disturbance = real_number("disturbance", self.disturbance, "bound on |D_ext(t)|, [N·m]")
        if not (math.isfinite(self.com_offset) and self.com_offset >= 0):
            raise InvalidParameterError(f"com_offset must be ≥ 0 [m], got {self.com_offset!r}")
        if not (math.isfinite(self.payload_offset) and self.payload_offset >= 0):
            raise InvalidParameterError(f"payload_offset must be ≥ 0 [m], got {self.payload_offset!r}")
        if not (math.isfinite(self.disturbance) and self.disturbance >= 0):
            raise InvalidParameterError(f"disturbance must be ≥ 0 [N·m], got {self.disturbance!r}")
        for label, (lo, hi) in (("mass", self.mass), ("inertia", self.inertia), ("payload", self.payload)):
            if not lo <= 1.0 <= hi:
                raise InvalidParameterError(
                    f"{label} range {(lo, hi)} must contain 1: the nominal model has to lie inside the set"
                )

    @property
    def scaling_only(self) -> bool:
        """Every part is scaled, nothing moves (no centre-of-mass or payload offset): r0 is provable."""
        return self.com_offset == 0.0 and self.payload_offset == 0.0

    # -- sampling ---------------------------------------------------------------------
    def sample(self, seed: int) -> TruePlant:
        """A true plant drawn from the set (reproducible from ``seed``, an integer ≥ 0)."""
        seed = seed_value("seed", seed)
        rng = np.random.default_rng(seed)
        robot = self.robot
        model = robot.model
        nb = model.njoints - 1
        parts = inertia_components(robot)
        plant = robot.copy(name=f"{robot.name}-sample{seed}")
        total = {j: np.zeros(10) for j in range(1, model.njoints)}
        ms = rng.uniform(*self.mass, size=nb)
        Is = ms.copy() if self.mass == self.inertia else rng.uniform(*self.inertia, size=nb)
        ps = rng.uniform(*self.payload, size=len(robot.payloads))
        offsets = rng.uniform(-self.com_offset, self.com_offset, size=(nb, 3))
        poffsets = rng.uniform(-self.payload_offset, self.payload_offset, size=(len(robot.payloads), 3))
        for i, (j, pi, _) in enumerate(parts):
            inertia = pin.Inertia.FromDynamicParameters(pi)
            if i < nb:
                new = pin.Inertia(ms[i] * inertia.mass, inertia.lever + offsets[i], Is[i] * inertia.inertia)
            else:
                new = pin.Inertia(ps[i - nb] * inertia.mass, inertia.lever + poffsets[i - nb], ps[i - nb] * inertia.inertia)
            total[j] += new.toDynamicParameters()
        for j, pi in total.items():
            plant.model.inertias[j] = pin.Inertia.FromDynamicParameters(pi)
        plant.inertia_scales = ms
        plant.payload_scales = ps
        nv = robot.nv
        direction = rng.normal(size=nv)
        direction /= max(np.linalg.norm(direction), 1e-300)
        return TruePlant(
            robot=plant,
            viscous=rng.uniform(*self.viscous, size=nv),
            coulomb=rng.uniform(*self.coulomb, size=nv),
            disturbance_amplitude=self.disturbance * rng.uniform(0.0, 1.0) * direction,
            disturbance_frequency=float(rng.uniform(0.2, 2.0)),
            seed=int(seed),
        )

    # -- bounds -------------------------------------------------------------------------
    def bounds(self, phi: str = "cholesky", samples: int = 200, seed: int = 0, margin: float = 1.2,
               max_speed: float = 2.0, configurations: Optional[np.ndarray] = None,
               q_weights: Optional[np.ndarray] = None) -> Uncertainty:
        """Declared ``r0`` and ``ψ̄_N(q, q̇)`` for this set (spec §5).

        Scaling-only set (no offsets) with Φ = Cholesky: every part's mass matrix
        (each body's point mass at its centre of mass, its rotational inertia about
        it, each payload) is positive semi-definite and the parts sum to ``M̂``, so
        with link factors (mass and inertia) in ``[1 − a, 1 + b]`` and payload factors in ``[1 − α, 1 + β]``, at each state
        ``‖L⁻¹ΔML⁻ᵀ‖ ≤ max(b + (β − b)⁺ ρ(q), a + (α − a)⁺ ρ(q))`` with
        ``ρ(q) = λ_max(L⁻¹ P L⁻ᵀ) ∈ [0, 1]`` the payload's share of the inertia.
        With ``ρ ≤ 1`` this gives the **proven** ``r0 = max(a, b, α, β)``; when that is
        ≥ 0.5 (a wide payload range) the supremum over ``configurations`` (default:
        ``samples`` random ones) of the per-state bound, times ``margin``, is used
        and labelled **estimated**. ``ψ̄_N = ψ_inertial(q, q̇) + ‖L⁻¹‖ (|F_v,max ⊙ |q̇|
        + F_c,max| + d)`` is proven at every state (the inertial part the exact box
        maximum, the rest the triangle inequality).

        Any other set (centre-of-mass or payload offsets, another Φ): both bounds
        are **estimated** from ``samples`` sampled plants ×
        random states (``|q̇_i| ≤ max_speed``), times ``margin``.

        Raises:
            InvalidParameterError: the set is too large (r0 ≥ 0.5), with the part responsible;
                an unknown ``phi``; ``phi="actuator"`` without ``q_weights`` (Q's diagonal [N·m]).
        """
        robot = self.robot
        if phi not in PHIS:
            raise InvalidParameterError(f"phi must be one of {PHIS}, got {phi!r}")
        samples = count("samples", samples, "sampled plants or configurations for an estimate", minimum=1)
        seed = seed_value("seed", seed)
        margin = real_number("margin", margin, "safety factor on an estimated bound, ≥ 1")
        if margin < 1:
            raise InvalidParameterError(
                f"margin must be ≥ 1 (a factor < 1 would label an under-estimate as a bound), got {margin}")
        max_speed = real_number("max_speed", max_speed, "largest sampled joint speed, [rad/s]")
        if max_speed < 0:
            raise InvalidParameterError(f"max_speed must be ≥ 0 [rad/s], got {max_speed}")
        if phi == "actuator":
            q_weights = actuator_weights(q_weights, robot.nv)
        a = max(1 - self.mass[0], 1 - self.inertia[0])
        b = max(self.mass[1] - 1, self.inertia[1] - 1)
        al, be = 1 - self.payload[0], self.payload[1] - 1
        if not robot.payloads:
            al = be = 0.0
        if self.scaling_only and phi == "cholesky":
            psi_n = SetPsiBound(robot, self.mass, self.payload, self.viscous[1], self.coulomb[1], self.disturbance,
                                inertia=self.inertia)
            r_links, r_global = max(a, b), max(a, b, al, be)
            self._check_r0(r_links, {"link mass/inertia range": r_links, "payload range": 0.0})
            if r_global < 0.5:
                return Uncertainty.derived(robot, r_global, psi_n, "cholesky", proven=True,
                                           description=f"proven bounds of {self!r}")
            rho = self._payload_share(samples, seed, configurations)
            per_state = max(b + max(be - b, 0.0) * rho, a + max(al - a, 0.0) * rho)
            r0 = max(r_links, min(r_global, margin * per_state))
            self._check_r0(r0, {"payload range": r0, "link mass/inertia range": r_links})
            return Uncertainty.derived(
                robot, r0, psi_n, "cholesky", proven=False,
                description=(f"r0 ESTIMATED: sup over sampled configurations of the per-state bound "
                             f"(payload share of M̂ up to {rho:.3g}), margin {margin}; ψ̄_N proven per state; "
                             f"{self!r}"),
            )
        return self._estimated(phi, samples, seed, margin, max_speed, q_weights)

    def _payload_share(self, samples: int, seed: int, configurations) -> float:
        """``sup_q λ_max(L⁻¹ P(q) L⁻ᵀ)``, P the payloads' mass matrix, over the configurations."""
        robot = self.robot
        model = robot.model
        bare = robot.copy()
        for p in robot.payloads:  # the model without its payloads...
            pi = bare.model.inertias[p.joint_id].toDynamicParameters() - p.inertia.toDynamicParameters()
            bare.model.inertias[p.joint_id] = pin.Inertia.FromDynamicParameters(pi)
        d_full, d_bare = robot.create_data(), bare.create_data()
        if configurations is None:
            rng = np.random.default_rng(seed)
            lo = np.maximum(model.lowerPositionLimit, -np.pi)
            hi = np.minimum(model.upperPositionLimit, np.pi)
            configurations = [rng.uniform(lo, hi) for _ in range(samples)]
        rho = 0.0
        for q in configurations:
            M = pin.crba(model, d_full, np.asarray(q, dtype=float))
            P = M - pin.crba(bare.model, d_bare, np.asarray(q, dtype=float))  # ...gives P = M̂ − M̂_bare
            Lc = np.linalg.cholesky(M)
            S = np.linalg.solve(Lc, np.linalg.solve(Lc, P).T)
            rho = max(rho, float(np.linalg.eigvalsh(0.5 * (S + S.T))[-1]))
        return rho

    def _check_r0(self, r0: float, parts: dict) -> None:
        if r0 >= 0.5:
            worst = max(parts, key=parts.get)
            detail = ", ".join(f"{k} ±{v:.0%}" for k, v in parts.items())
            raise InvalidParameterError(
                f"r0 = {r0:.3g} is outside [0, 0.5): the {worst} makes ‖Φ⁻¹M̂⁻¹ΔMΦ‖ reach {r0:.3g} ({detail}); "
                f"Theorem 2.1 needs r0 < 0.5 — narrow that part or put the nominal model at its middle"
            )

    def _estimated(self, phi: str, samples: int, seed: int, margin: float, max_speed: float,
                   q_weights=None) -> Uncertainty:
        from .monitor import AssumptionMonitor

        rng = np.random.default_rng(seed)
        robot = self.robot
        worst_r = 0.0
        worst_psi = 0.0
        probe = Uncertainty(0.0, 0.0)
        for k in range(samples):
            plant = self.sample(int(rng.integers(2**31)))
            mon = AssumptionMonitor(robot, plant.robot, phi, probe, plant.disturbance, q_weights=q_weights)
            q = pin.randomConfiguration(robot.model)
            v = rng.uniform(-max_speed, max_speed, robot.nv)
            s = mon.sample(q, v, float(rng.uniform(0, 10)))
            worst_r, worst_psi = max(worst_r, s.r), max(worst_psi, s.psi)
        r0 = worst_r * margin
        self._check_r0(r0, {"sampled model error (estimated)": r0})
        return Uncertainty.derived(
            robot, r0, worst_psi * margin, phi, proven=False,
            description=(f"ESTIMATED from {samples} sampled plants × states (|q̇| ≤ {max_speed} rad/s), "
                         f"margin {margin}: max r = {worst_r:.3g}, max ψ = {worst_psi:.3g}"),
            q_weights=q_weights,
        )

    def report(self, reference, sigma=-4.0, omega=4.0, theta=0.1, phi: str = "cholesky",
               duration: float = 3.0, samples: int = 100) -> str:
        """Bounds, γ and the guaranteed ultimate error along a joint-space reference — or why none."""
        from .guarantee import delta_h

        try:
            unc = self.bounds(phi)
        except InvalidParameterError as err:
            return f"no guarantee: {err}"
        m = self.robot.nv
        th = np.broadcast_to(np.asarray(theta, dtype=float), (m,))
        psis = []
        for t in np.linspace(0, duration, samples):
            yd, yd_dot, _ = reference(t)
            psis.append(unc.psi_n_bar(self.robot.q_from_coordinates(yd), yd_dot, t))
        dh = delta_h(np.full(m, sigma), th, unc.gamma)
        return (
            f"{'proven' if unc.proven else 'ESTIMATED'} bounds: r0 = {unc.r0:.3g}, γ = {unc.gamma:.3g}, "
            f"ψ̄_N along the reference in [{min(psis):.3g}, {max(psis):.3g}]; with σ = {sigma}, ω = {omega}, "
            f"θ = {np.array2string(th, precision=3)}: guaranteed ultimate |e| ≤ δ_H = {dh:.3g} "
            f"(per joint {np.array2string(th * dh / th.max(), precision=3)})"
        )

    def __repr__(self) -> str:
        return (f"UncertaintySet({self.robot.name!r}, mass={self.mass}, inertia={self.inertia}, "
                f"com_offset={self.com_offset}, payload={self.payload}, payload_offset={self.payload_offset}, "
                f"viscous={self.viscous}, "
                f"coulomb={self.coulomb}, disturbance={self.disturbance})")
