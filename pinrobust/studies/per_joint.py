"""What Theorem 3 (the per-joint refinement, §13–§14 of the draft certificate) buys on light-wrist arms.

For a robot, a scaling set ``[lo, hi]`` of body inertias and a rate, prove the whitened certificate
(:meth:`~pinrobust.SampledRobustTracking.certify`, Theorem 2), prove the per-joint constants A6 over its tube
(:meth:`~pinrobust.SampledRobustTracking.certify_per_joint`, :mod:`pinrobust.per_joint_tube`) and refine, and run the
sampled law on vertex plants from rest on the reference, each checked against Theorem 3's proven transient. For
comparison A6 is also **estimated** on a grid (:func:`grid_constants`: the reference's period × random errors inside
the tube × every vertex plant of the set, exact over the set at each state): the gap between the two is the proof's
price, and the grid's maximising plant per joint is one of the runs.
"""

from __future__ import annotations

import itertools
import json
import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np
import pinocchio as pin

from ..controllers import SampledRobustTracking
from ..exceptions import InvalidParameterError, PinrobustError
from ..per_joint_certificate import PerJointBound, PerJointConstants, refine_per_joint
from ..references import Sinusoid
from ..robot import Robot, load_robot
from ..simulation import simulate
from ..simulation.stepping import urdf_effort_limits
from ..uncertainty import Uncertainty, perturb_inertia
from .output import strict_row, write_atomic

__all__ = ["BodyParts", "grid_constants", "grid_estimate", "PerJointStudy", "per_joint_study", "per_joint_markdown", "run_per_joint_study"]

logger = logging.getLogger(__name__)


class BodyParts:
    """Each body's share of ``M̂(q)`` and of the inverse dynamics, so that a plant with body factors ``s`` has
    ``M(s) = Σ_b s_b M_b`` and ``ID(s) = Σ_b s_b ID_b`` (both linear in a body's inertial parameters).

    Needs a robot without armature (a motor's rotor inertia is not a body's and would be scaled with it here).
    """

    def __init__(self, robot: Robot):
        model = robot.model
        if np.any(np.asarray(model.armature) != 0):
            raise NotImplementedError(f"BodyParts: robot {robot.name!r} has armature; its scaling is not modelled")
        self.robot, self.nv = robot, model.nv
        self._parts = []
        for b in range(1, model.nbodies):
            m = model.copy()
            for c in range(1, m.nbodies):
                if c != b:
                    m.inertias[c] = pin.Inertia.Zero()
            self._parts.append((m, m.createData()))

    @property
    def count(self) -> int:
        return len(self._parts)

    def at(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(M_b(q), ID_b(q, q̇, a))`` stacked over bodies: shapes ``(B, nv, nv)``, ``(B, nv)``."""
        Ms, Ts = [], []
        for m, d in self._parts:
            M = pin.crba(m, d, q)
            Ms.append(np.triu(M) + np.triu(M, 1).T)
            Ts.append(pin.rnea(m, d, q, v, a).copy())
        return np.array(Ms), np.array(Ts)

    def derivatives(self, q: np.ndarray, v: np.ndarray, step: float = 1e-6):
        """Per body: ``∂N_b/∂q``, ``∂N_b/∂q̇`` (Pinocchio's RNEA derivatives at q̈ = 0) and ``∂M_b/∂q_j`` (central
        differences of CRBA, error ~1e-10 of |M|), shapes ``(B, nv, nv)``, ``(B, nv, nv)``, ``(B, nv, nv, nv)``."""
        zero = np.zeros(self.nv)
        dq, dv, dM = [], [], []
        for m, d in self._parts:
            a, b, _ = pin.computeRNEADerivatives(m, d, q, v, zero)
            dq.append(a.copy())
            dv.append(b.copy())
            cols = []
            for j in range(self.nv):
                w = np.zeros(self.nv)
                w[j] = step
                up, down = pin.crba(m, d, pin.integrate(m, q, w)), pin.crba(m, d, pin.integrate(m, q, -w))
                cols.append((np.triu(up) + np.triu(up, 1).T - np.triu(down) - np.triu(down, 1).T) / (2 * step))
            dM.append(np.stack(cols, axis=-1))
        return np.array(dq), np.array(dv), np.array(dM)


def _vertices(count: int, scale: tuple[float, float]) -> np.ndarray:
    if count > 12:
        raise NotImplementedError(f"grid_constants enumerates the 2^B vertices of the scaling box; B = {count} bodies")
    return np.array(list(itertools.product(scale, repeat=count)))


def _linear_box_max(coeffs: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """``max_{x ∈ [lo, hi]^B} |Σ_b x_b c_b|`` per component, exact (a linear function peaks at a vertex, per
    component independently): ``coeffs`` has shape ``(B, n)``."""
    top = np.maximum(lo * coeffs, hi * coeffs).sum(0)
    bottom = np.minimum(lo * coeffs, hi * coeffs).sum(0)
    return np.maximum(top, -bottom)


def grid_constants(robot: Robot, scale: tuple[float, float], reference: Sinusoid, certificate, times: int = 48,
                   errors: int = 6, seed: int = 0) -> PerJointConstants:
    """See :func:`grid_estimate` (this is its first part)."""
    return grid_estimate(robot, scale, reference, certificate, times, errors, seed)[0]


def grid_estimate(robot: Robot, scale: tuple[float, float], reference: Sinusoid, certificate, times: int = 48,
                  errors: int = 6, seed: int = 0) -> tuple[PerJointConstants, np.ndarray]:
    """**Estimate** A6 of §13 for the scaling set ``scale`` (each body's spatial inertia × a factor in it).

    The plants are the set's, with no disturbance (``D = 0``, ``ℓ_ΔNt = 0``). At each state the maximum over the set is
    exact: ``T⁰`` is linear and ``T^u`` affine in ``δ = s − 1`` (per-joint box maxima); ``ℓ_ΔNq``, ``ℓ_ΔNv`` are norms of
    linear functions of δ and ``ℓ_ΔW`` is bounded by one (the concatenation ``‖[L⁻¹∂_jΔML⁻ᵀ]_j‖``), all convex, so
    their maxima are at the ``2^B`` vertices, all enumerated. The maximum over the tube is a grid's (``source="grid estimate"``, gap G9):
    ``times`` instants of the reference's period, at each the reference's state and ``errors`` random states of the
    certificate's tube (box ``E_box`` or ball ``Ē`` in q, ``|ė| = Ē_d``). Returns the constants and, per joint i, the
    body factors of the vertex plant that attains ``T⁰_i`` on the grid (``(nv, B)``: the set's worst plant for that
    joint, for campaigns). Where the certificate's tube constants are
    proven, ``ℓ_ΔNq`` and ``ℓ_ΔNv`` are taken from them instead, proven: ``pinrobust.sampled_tube`` bounds
    ``‖L⁻¹∂_qΔN‖ + ½ψ̄_Nℓ_W`` by ``(1 − r0)ℓ_ψq`` and ``‖L⁻¹∂_q̇ΔN L⁻ᵀ‖`` by ``(1 − r0)ℓ_ψv`` for every factor vector of
    the set (about 6× the grid's maxima on the UR5); the source then says so.
    """
    rng = np.random.default_rng(seed)
    parts = BodyParts(robot)
    n, c = robot.nv, certificate.constants
    lo, hi = scale
    deltas = _vertices(parts.count, (lo - 1.0, hi - 1.0))
    freq = np.broadcast_to(np.asarray(reference.frequency, dtype=float), (n,))
    if not np.all(freq == freq[0]) or freq[0] <= 0:
        raise NotImplementedError(f"grid_constants samples one period of a Sinusoid whose joints share one frequency; "
                                  f"got frequencies {freq.tolist()} Hz")
    period = 1.0 / float(freq[0])
    E_box = c.E_box if c.E_box is not None else np.full(n, c.E_bar / math.sqrt(n))
    T0, Tu = np.zeros(n), np.zeros(n)
    worst = np.ones((n, parts.count))
    dW = dNq = dNv = 0.0
    for t in np.linspace(0.0, period, times, endpoint=False):
        yd, yv, ya = reference(t)
        for j in range(errors + 1):
            e, ed = np.zeros(n), np.zeros(n)
            if j:
                e = rng.uniform(-1, 1, n) * E_box
                if c.E_box is None:
                    e *= c.E_bar / max(np.linalg.norm(e), 1e-300)
                ed = rng.normal(size=n)
                ed *= c.Ed_bar / np.linalg.norm(ed)
            q, v = robot.q_from_coordinates(yd - e), yv - ed
            Mb, Tb = parts.at(q, v, ya)
            Mh = Mb.sum(0)
            coeffs = np.linalg.solve(Mh, Tb.T).T  # (B, n): the bodies' M̂⁻¹ID_b
            here = _linear_box_max(coeffs, lo - 1.0, hi - 1.0)
            for i in np.flatnonzero(here > T0):  # the maximising vertex: each δ_b at the end that adds to the sign
                up = np.maximum((lo - 1.0) * coeffs[:, i], (hi - 1.0) * coeffs[:, i]).sum()
                sign = 1.0 if up >= here[i] else -1.0
                worst[i] = np.where(sign * coeffs[:, i] >= 0, hi, lo)
            T0 = np.maximum(T0, here)
            Tu = np.maximum(Tu, _linear_box_max(Tb, lo, hi))
            Li = np.linalg.inv(np.linalg.cholesky(Mh))
            dq, dv, dM = parts.derivatives(q, v)  # (B, n, n), (B, n, n), (B, n, n, n) [body, row, col, q_j]
            Wq = np.einsum("ab,kbc->kac", Li, dq)
            Wv = np.einsum("ab,kbc,dc->kad", Li, dv, Li)
            WM = np.einsum("ab,kbcj,dc->kajd", Li, dM, Li).reshape(parts.count, n, n * n)
            for d in deltas:
                dNq = max(dNq, np.linalg.norm(np.tensordot(d, Wq, 1), 2))
                dNv = max(dNv, np.linalg.norm(np.tensordot(d, Wv, 1), 2))
                dW = max(dW, np.linalg.norm(np.tensordot(d, WM, 1), 2))
    source = "grid estimate"
    if c.source.startswith("proven"):  # ℓ_ΔNq, ℓ_ΔNv are proven already: parts of ψ_N's Lipschitz constants
        # (pinrobust.sampled_tube: (1 − r0)ℓ_ψq ≥ ‖L⁻¹∂_qΔN‖ + ½ψ̄_Nℓ_W, (1 − r0)ℓ_ψv ≥ ‖L⁻¹∂_q̇ΔN L⁻ᵀ‖ for every δ)
        r0 = certificate.r0
        dNq, dNv = (1 - r0) * c.ell_psi_q, (1 - r0) * c.ell_psi_v
        source = "grid estimate (T⁰, T^u, ℓ_ΔW; ℓ_ΔNq, ℓ_ΔNv proven)"
    return PerJointConstants(T0=T0, Tu=Tu, ell_dW=dW, ell_dNq=dNq, ell_dNv=dNv, ell_dNt=0.0, source=source), worst


@dataclass
class PerJointStudy:
    """One robot at one rate: Theorem 2's certificate, Theorem 3 on proven A6 (and on the grid estimate), and runs from rest on the reference
    of vertex and interior plants of the set, each checked against Theorem 3's transient ``b̃_i(t)``. Units: rad, N·m.
    """

    robot: str
    rate: float
    bound: Optional[PerJointBound]  #: Theorem 3 on A6 proven over the tube (pinrobust.per_joint_tube)
    reason: str = ""  #: why there is no Theorem 3 (no Theorem 2 certificate, or a condition fails)
    transient: Optional[np.ndarray] = None  #: per joint, Theorem 3's largest b̃_i(t) over the run's span
    achieved: Optional[np.ndarray] = None  #: per joint, the largest |e_i(t)| over the runs
    worst_ratio: Optional[np.ndarray] = None  #: per joint, the runs' largest |e_i(t)| / b̃_i(t) (> 1: a violation)
    torque_bound: Optional[np.ndarray] = None  #: per joint, max over the steps of min(Theorem 2's, (I35))
    peak_torque: Optional[np.ndarray] = None
    limits: Optional[np.ndarray] = None
    runs: int = 0
    violated: int = 0
    estimate: Optional[PerJointBound] = None  #: Theorem 3 on the grid estimate of A6 (what the proof costs)
    seconds: float = 0.0  #: the A6 proof's time [s]

    def row(self) -> dict:
        c = self.bound.certificate if self.bound is not None else None
        arr = lambda x: None if x is None else [float(v) for v in x]  # noqa: E731
        return {"robot": self.robot, "rate": self.rate, "reason": self.reason, "runs": self.runs,
                "violated": self.violated,
                "theorem2": arr(c.ultimate) if c is not None else None,
                "theorem3": arr(self.bound.ultimate) if self.bound is not None and not self.reason else None,
                "theorem3_proven": bool(self.bound.proven) if self.bound is not None else False,
                "theorem3_grid_estimate": arr(self.estimate.ultimate) if self.estimate is not None else None,
                "a6_proof_seconds": self.seconds,
                "conditions": {k: [float(a), float(b)] for k, (a, b) in self.bound.conditions.items()}
                if self.bound is not None else None,
                "Z_inf": float(self.bound.Z_inf) if self.bound is not None and not self.reason else None,
                "X_inf": float(c.X_inf) if c is not None else None,
                "transient": arr(self.transient), "achieved": arr(self.achieved), "worst_ratio": arr(self.worst_ratio),
                "torque_theorem2": arr(c.torque_bound()) if c is not None else None,
                "torque_theorem3": arr(self.torque_bound), "peak_torque": arr(self.peak_torque),
                "limits": arr(self.limits)}

    def table(self) -> str:
        if self.reason:
            return f"{self.robot} at {self.rate / 1e3:g} kHz: {self.reason}"
        b, c = self.bound, self.bound.certificate
        head = (f"{self.robot} at {self.rate / 1e3:g} kHz (σ = {c.sigma:g}, ω = {c.omega:g}): {self.runs} runs from rest, "
                f"{self.violated} outside Theorem 3's b̃(t); " + ", ".join(
                    f"{k} {lhs:.3g} vs {rhs:.3g}" for k, (lhs, rhs) in b.conditions.items())
                + f"; Z∞ = {b.Z_inf:.3g} against X∞ = {c.X_inf:.3g}; A6 "
                + ("proven" if b.proven else "NOT proven") + f" in {self.seconds:.0f} s")
        rows = [head, "",
                "| joint | Theorem 2 b_i∞ | Theorem 3 ẽ_i∞ (proven A6) | on the grid estimate | worst \\|e_i\\| / b̃_i(t) "
                "| torque bound: Theorem 2 | Theorem 3 | peak | limit |",
                "|---|---|---|---|---|---|---|---|---|"]
        t2 = c.torque_bound()
        nan = float("nan")
        for i in range(len(self.achieved)):
            est = self.estimate.ultimate[i] if self.estimate is not None else nan
            rows.append(f"| {i + 1} | {c.ultimate[i]:.3g} | {b.ultimate[i]:.3g} | {est:.3g} | {self.worst_ratio[i]:.2f} | "
                        f"{t2[i] if t2 is not None else nan:.0f} | "
                        f"{self.torque_bound[i] if self.torque_bound is not None else nan:.0f} | "
                        f"{self.peak_torque[i]:.0f} | {self.limits[i] if self.limits is not None else nan:.0f} |")
        return "\n".join(rows)


def per_joint_study(robot_name: str = "ur5", rate: float = 1000.0, scale=(0.8, 1.4), sigma: float = -4.0,
                    omega: float = 4.0, duration: float = 2.0, dt: float = 1e-4, vertices: int = 6, interior: int = 4,
                    seed: int = 0) -> PerJointStudy:
    """Certify (Theorem 2), prove A6 (and estimate it, :func:`grid_constants`), apply Theorem 3 from rest on the demo's reference
    (0.3 rad, 0.3 Hz about q0, phase π/2), and run ``vertices`` vertex plants (all-low, all-high, random vertices),
    ``interior`` random plants of the set and, per joint, the vertex plant that attains ``T⁰_i`` on the grid (the
    set's worst for that joint; duplicates once), each checked at every integrator step against ``b̃_i(t)``."""
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not math.isfinite(rate) or rate <= 0:
        raise InvalidParameterError(f"rate must be a positive number [Hz], got {rate!r}")
    robot = load_robot(robot_name)
    unc = Uncertainty.from_scaling(robot, scale, phi="cholesky")
    ref = Sinusoid(center=robot.coordinates_from_q(robot.q0), amplitude=0.3, frequency=0.3, phase=math.pi / 2)
    law = SampledRobustTracking(robot, 1.0 / rate, sigma, omega, unc, phi_norm="exact")
    cert = law.certify(ref)
    if cert is None or not cert.holds:
        why = law.why_not_certified or f"{', '.join(cert.failed)} fail"
        return PerJointStudy(robot_name, rate, None, reason=f"no Theorem 2 certificate ({why})")
    consts, targeted = grid_estimate(robot, scale, ref, cert, seed=seed)
    estimate = refine_per_joint(cert, consts)
    start = time.perf_counter()
    try:
        bound = law.certify_per_joint()  # A6 proven over the tube (pinrobust.per_joint_tube)
    except (NotImplementedError, PinrobustError) as exc:
        return PerJointStudy(robot_name, rate, None, reason=f"no proven A6 ({exc})", estimate=estimate)
    seconds = time.perf_counter() - start
    if not bound.holds:
        return PerJointStudy(robot_name, rate, bound, reason=f"Theorem 3 does not apply ({', '.join(bound.failed)} fail)",
                             estimate=estimate, seconds=seconds)
    steps = int(math.ceil(duration * rate))
    comp = bound.comparison(bound.start_Z(0.0), np.zeros(robot.nv), steps)  # from rest on the reference: s_0 = e_0 = 0
    t2 = cert.torque_bound()
    torque = None
    if t2 is not None and bound.torque_bound() is not None:
        torque = np.max([np.minimum(t2, bound.torque_bound(Z)) for Z in comp["Z"]], axis=0)
    rng = np.random.default_rng(seed)
    B = robot.model.nbodies - 1
    factors = [np.full(B, scale[0]), np.full(B, scale[1])] + [rng.choice(scale, B) for _ in range(max(vertices - 2, 0))]
    factors = factors[:vertices] + [rng.uniform(*scale, B) for _ in range(interior)]
    # per joint, the vertex plant that attains T⁰_i on the grid (the set's worst plant for that joint), once each
    factors += [f for f in np.unique(targeted, axis=0) if not any(np.array_equal(f, g) for g in factors)]
    yd0, yv0, _ = ref(0.0)
    n = robot.nv
    achieved, peak, worst = np.zeros(n), np.zeros(n), np.zeros(n)
    violated = 0
    for f in factors:
        res = simulate(perturb_inertia(robot, scale=list(f)), law, ref, q0=robot.q_from_coordinates(yd0), v0=yv0,
                       duration=duration, dt=dt, mode="zoh", control_rate=rate)
        k = np.minimum(np.floor(res.t * rate + 1e-9).astype(int), steps - 1)  # each instant's period
        envelope = np.maximum(comp["b"][k], comp["b"][k + 1])  # b̃_i(t) on period k
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(envelope > 0, np.abs(res.e) / envelope, np.where(res.e == 0, 0.0, np.inf))
        worst = np.maximum(worst, ratio.max(0))
        violated += int(np.any(ratio > 1 + 1e-9))
        achieved = np.maximum(achieved, np.abs(res.e).max(0))
        peak = np.maximum(peak, np.abs(res.u).max(0))
    return PerJointStudy(robot_name, rate, bound, "", comp["b"].max(0), achieved, worst, torque, peak,
                         urdf_effort_limits(robot), len(factors), violated, estimate, seconds)


def per_joint_markdown(rows: list[PerJointStudy], duration: float) -> str:
    """The study's tables, one per robot and rate."""
    parts = ["Theorem 3 (per-joint bounds, §13 of the draft certificate) against Theorem 2: "
             "`python bench/per_joint_bound.py` (pinrobust.studies.per_joint). Demo reference (0.3 rad, 0.3 Hz about q0, from rest), body inertias × [0.8, 1.4], σ = −4, ω = 4, the "
             "thin layer. Theorem 2: proven (A5 over the tube). Theorem 3: on A6 **proven** over the same tube "
             "(pinrobust.per_joint_tube, §14 of the draft: cells of half-width 0.05 rad), and, for comparison, on "
             "A6 estimated on a grid (exact over the scaling set at each state, maxima over a grid of the tube) — "
             "the proof's price. Plants: the all-low and all-high vertices, random vertices, random interior plants and, per "
             "joint, the vertex plant that attains that joint's T⁰ (the set's worst for it). Each run "
             f"({duration:g} s, RK4 at 1e-4 s) starts at rest on the reference and is checked at "
             "every integrator step against Theorem 3's proven transient b̃_i(t) (a ratio > 1 is a violation). Bounds in rad, "
             "torques in N·m, joints numbered from 1. Torque bounds: Theorem 2's (every step of a run in its box) and "
             "the per-step minimum of it and (I35). Conditions: C7 compares X∞/(h + θ) with ψ̌_N/γ (no step in the box "
             "saturates), C10 and C11 must be < 1 (the remainder's comparison contracts; its acceleration bound is "
             "finite); Z∞ bounds the whitened remainder |L_kᵀz_k|, X∞ is Theorem 2's bound on |L_kᵀs_k|.", ""]
    for r in rows:
        parts += [r.table(), ""]
    return "\n".join(parts)


def run_per_joint_study(out: str, robots=("ur5", "ur10"), rates=(1000.0, 2000.0, 5000.0, 10000.0),
                        duration: float = 2.0, vertices: int = 6, interior: int = 4) -> str:
    """:func:`per_joint_study` for every robot and rate; writes ``per_joint_bound.md`` / ``.json`` into ``out``."""
    rows = []
    for name in robots:
        for rate in rates:
            rows.append(per_joint_study(name, float(rate), duration=duration, vertices=vertices, interior=interior))
            logger.info("%s at %g Hz done", name, rate)
    text = per_joint_markdown(rows, duration)
    write_atomic(Path(out) / "per_joint_bound.md", text + "\n")
    write_atomic(Path(out) / "per_joint_bound.json",
                 json.dumps([strict_row(r.row()) for r in rows], indent=1, default=lambda x: None) + "\n")
    return text
