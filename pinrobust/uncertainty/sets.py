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

:meth:`UncertaintySet.sample` draws true plants (seeded; the package's only
sampler); :meth:`UncertaintySet.bounds` gives the declared ``r0`` and
``ψ̄_N(q, q̇)`` (spec §5), **proven** when the body part is a pure scaling (no
offset; spec §6) and **estimated** (sampled, with a margin, and labelled so) otherwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np
import pinocchio as pin

from .._validation import count, real_number, scale_range, seed_value
from ..exceptions import InvalidParameterError
from ..guarantee import delta_h
from ..phi import Phi, as_phi
from ..robot import Robot
from .bounds import Uncertainty, check_r0
from .monitor import AssumptionMonitor
from .psi_bounds import ScalingPsiBound, SetPsiBound
from .true_plant import TruePlant, scaled_model

__all__ = ["UncertaintySet", "declared_bounds"]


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
        self.mass = scale_range("mass", self.mass)
        self.inertia = scale_range("inertia", self.inertia)
        self.payload = scale_range("payload", self.payload, allow_zero=True)
        self.viscous = scale_range("viscous", self.viscous, allow_zero=True, contains_one=False)
        self.coulomb = scale_range("coulomb", self.coulomb, allow_zero=True, contains_one=False)
        self.com_offset = real_number("com_offset", self.com_offset, "largest centre-of-mass offset, [m]")
        self.payload_offset = real_number("payload_offset", self.payload_offset, "largest payload offset, [m]")
        self.disturbance = real_number("disturbance", self.disturbance, "bound on |D_ext(t)|, [N·m]")
        if not (math.isfinite(self.com_offset) and self.com_offset >= 0):
            raise InvalidParameterError(f"com_offset must be ≥ 0 [m], got {self.com_offset!r}")
        if not (math.isfinite(self.payload_offset) and self.payload_offset >= 0):
            raise InvalidParameterError(f"payload_offset must be ≥ 0 [m], got {self.payload_offset!r}")
        if not (math.isfinite(self.disturbance) and self.disturbance >= 0):
            raise InvalidParameterError(f"disturbance must be ≥ 0 [N·m], got {self.disturbance!r}")

    @property
    def scaling_only(self) -> bool:
        """Every part is scaled, nothing moves (no centre-of-mass or payload offset): r0 is provable."""
        return self.com_offset == 0.0 and self.payload_offset == 0.0

    # -- sampling ---------------------------------------------------------------------
    def sample(self, seed: int, name: Optional[str] = None) -> TruePlant:
        """A true plant drawn from the set (reproducible from ``seed``, an integer ≥ 0; ``name`` default
        ``<robot>-sample<seed>``)."""
        seed = seed_value("seed", seed)
        rng = np.random.default_rng(seed)
        robot = self.robot
        model = robot.model
        nb = model.njoints - 1
        ms = rng.uniform(*self.mass, size=nb)
        Is = ms.copy() if self.mass == self.inertia else rng.uniform(*self.inertia, size=nb)
        ps = rng.uniform(*self.payload, size=len(robot.payloads))
        offsets = rng.uniform(-self.com_offset, self.com_offset, size=(nb, 3))
        poffsets = rng.uniform(-self.payload_offset, self.payload_offset, size=(len(robot.payloads), 3))
        plant = scaled_model(robot, ms, Is, ps, offsets, poffsets, name=name or f"{robot.name}-sample{seed}")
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
            inertia_scales=ms,
            payload_scales=ps,
        )

    # -- bounds -------------------------------------------------------------------------
    def bounds(self, phi="cholesky", samples: int = 200, seed: int = 0, margin: float = 1.2,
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
        phi = as_phi(phi, q_weights).sized(robot.nv)
        samples = count("samples", samples, "sampled plants or configurations for an estimate", minimum=1)
        seed = seed_value("seed", seed)
        margin = real_number("margin", margin, "safety factor on an estimated bound, ≥ 1")
        if margin < 1:
            raise InvalidParameterError(
                f"margin must be ≥ 1 (a factor < 1 would label an under-estimate as a bound), got {margin}")
        max_speed = real_number("max_speed", max_speed, "largest sampled joint speed, [rad/s]")
        if max_speed < 0:
            raise InvalidParameterError(f"max_speed must be ≥ 0 [rad/s], got {max_speed}")
        a = max(1 - self.mass[0], 1 - self.inertia[0])
        b = max(self.mass[1] - 1, self.inertia[1] - 1)
        al, be = 1 - self.payload[0], self.payload[1] - 1
        if not robot.payloads:
            al = be = 0.0
        if self.scaling_only and phi.name == "cholesky":
            if self.viscous[1] or self.coulomb[1] or self.disturbance:
                psi_n = SetPsiBound(robot, self.mass, self.payload, self.viscous[1], self.coulomb[1],
                                    self.disturbance, inertia=self.inertia)
            else:  # inertias only: the box maximum alone (no extra CRBA per step)
                psi_n = ScalingPsiBound(robot, self.mass, self.payload, inertia_scale=self.inertia)
            r_links, r_global = max(a, b), max(a, b, al, be)
            check_r0(r_links, {"link mass/inertia range": r_links, "payload range": 0.0})
            if r_global < 0.5:
                return Uncertainty.derived(robot, r_global, psi_n, phi, proven=True,
                                           description=f"proven bounds of {self!r}",
                                           mass_bounds=(max(a, al), max(b, be)))
            rho = self._payload_share(samples, seed, configurations)
            per_state = max(b + max(be - b, 0.0) * rho, a + max(al - a, 0.0) * rho)
            r0 = max(r_links, min(r_global, margin * per_state))
            check_r0(r0, {"payload range": r0, "link mass/inertia range": r_links})
            return Uncertainty.derived(
                robot, r0, psi_n, phi, proven=False,
                description=(f"r0 ESTIMATED: sup over sampled configurations of the per-state bound "
                             f"(payload share of M̂ up to {rho:.3g}), margin {margin}; ψ̄_N proven per state; "
                             f"{self!r}"),
            )
        return self._estimated(phi, samples, seed, margin, max_speed)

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

    def _estimated(self, phi: Phi, samples: int, seed: int, margin: float, max_speed: float) -> Uncertainty:
        rng = np.random.default_rng(seed)
        robot = self.robot
        worst_r = 0.0
        worst_psi = 0.0
        probe = Uncertainty(0.0, 0.0)
        for k in range(samples):
            plant = self.sample(int(rng.integers(2**31)))
            mon = AssumptionMonitor(robot, plant, phi, probe)
            q = pin.randomConfiguration(robot.model)
            v = rng.uniform(-max_speed, max_speed, robot.nv)
            s = mon.sample(q, v, float(rng.uniform(0, 10)))
            worst_r, worst_psi = max(worst_r, s.r), max(worst_psi, s.psi)
        r0 = check_r0(worst_r * margin, {"sampled model error (estimated)": worst_r * margin})
        return Uncertainty.derived(
            robot, r0, worst_psi * margin, phi, proven=False,
            description=(f"ESTIMATED from {samples} sampled plants × states (|q̇| ≤ {max_speed} rad/s), "
                         f"margin {margin}: max r = {worst_r:.3g}, max ψ = {worst_psi:.3g}"),
        )

    def report(self, reference, sigma=-4.0, omega=4.0, theta=0.1, phi="cholesky",
               duration: float = 3.0, samples: int = 100) -> str:
        """Bounds, γ and the guaranteed ultimate error along a joint-space reference — or why none."""
        try:
            unc = self.bounds(phi)
        except InvalidParameterError as err:
            return f"no guarantee: {err}"
        m = self.robot.nv
        th = np.broadcast_to(np.asarray(theta, dtype=float), (m,))
        psis = []
        for t in np.linspace(0, duration, samples):
            yd, yd_dot, _ = reference(t)
            psis.append(unc.psi_n_bar_at(self.robot.q_from_coordinates(yd), yd_dot, t))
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


def declared_bounds(robot: Robot, declared: tuple[float, float], phi="cholesky", payload: bool = False) -> Uncertainty:
    """Bounds for plants whose body (and, with ``payload``, payload) inertias are scaled within ``declared``.

    Φ = Cholesky: proven (:meth:`Uncertainty.from_scaling`); any other Φ: estimated from
    sampled plants (:meth:`UncertaintySet.bounds`), since no proof exists there (spec §6).
    What the command line declares for ``--scale LO HI``.
    """
    phi = as_phi(phi)
    if phi.name == "cholesky":
        return Uncertainty.from_scaling(robot, declared, phi, payload_scale=declared if payload else None)
    uset = UncertaintySet(robot, mass=declared, inertia=declared, payload=declared if payload else (1.0, 1.0))
    return uset.bounds(phi=phi)
