"""The sampled law's proven certificate at several control rates, and a campaign that tries to break it.

For each rate the tube is closed by iteration (:meth:`~pinrobust.SampledRobustTracking.certify` without a tube):
prove the tube constants over ``(Ē, Ē_d)``, compute the box, and set ``(Ē, Ē_d)`` to a margin times what the tube
condition (TC∞) needs for a start on the reference, until the certificate admits that start or fails. Where it
closes, ZOH runs from the reference on random plants of the declared set, vertex plants and adversaries of the full
declared size are checked against it: every verdict must be ``held``; the worst ``max_t |e_i| / b_i∞`` per joint
says how much of the bound they use. The certificate's torque bound (:meth:`~pinrobust.sampled_certificate.
SampledCertificate.torque_bound`) is compared with the URDF effort limits, and the runs' peak torques are recorded:
the runs are not clipped, so where the bound exceeds a limit the real (saturating) loop is outside the certificate.

With ``velocity_noise`` the certificate is proven for a velocity measurement error ``ε_v = velocity_noise × (1 kHz /
rate)`` (what the thin layer's saturated margin can carry scales with h) and every run's law is fed ``q̇_k + n_k``
with ``|n_k| ≤ ε_v``: random noise on the random plants, the hiding adversary on the vertex plants and under the
BangBang disturbance, a bang-bang on joint i's velocity under JointTargeted(i), and the heavy-direction adversary
under AlongError (:mod:`pinrobust.simulation.noise`). With ``position_noise`` ``ε_q`` [rad] (the same at every rate:
an encoder's resolution does not depend on the loop) the certificate allows it too and every law is fed
``q_k + δ_k`` as well, of the same kinds: random on the random plants (another seed), hiding on the vertex plants
and under BangBang, a bang-bang on joint i's position under JointTargeted(i), heavy-direction under AlongError.
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ..controllers import SampledRobustTracking
from ..simulation import simulate
from ..simulation.noise import HeavyNoise, HidingNoise, RandomNoise, SquareWaveNoise
from ..simulation.stepping import urdf_effort_limits
from ..uncertainty import perturb_inertia
from ..uncertainty.adversaries import AlongError, BangBang, JointTargeted
from .demo import Demo
from .output import prepare_out, strict_row, write_atomic

__all__ = ["CertifiedRate", "certified_campaign", "certified_markdown", "run_certified_campaign"]

logger = logging.getLogger(__name__)


@dataclass
class CertifiedRate:
    """One rate's certificate and campaign. Units: rad, rad/s, s."""

    rate: float
    closed: bool
    history: list
    E_bar: float = float("nan")
    Ed_bar: float = float("nan")
    ultimate: list = field(default_factory=list)  #: b_i∞ per joint
    runs: int = 0
    held: int = 0
    violated: int = 0
    other: int = 0
    other_verdicts: list = field(default_factory=list)  #: (run, verdict) of the runs neither held nor violated
    torque_bound: list = field(default_factory=list)  #: the certificate's bound on |u_i| [N·m]
    effort_limit: list = field(default_factory=list)  #: the URDF's [N·m]
    peak_torque: list = field(default_factory=list)  #: max |u_i| over every run [N·m]
    worst_ratio: list = field(default_factory=list)  #: per joint, max over runs of max_t |e_i| / b_i∞
    worst_case: list = field(default_factory=list)  #: which run gave it
    seconds: float = 0.0
    velocity_noise: float = 0.0  #: ε_v [rad/s] the certificate allows and the runs are fed (0: exact)
    position_noise: float = 0.0  #: ε_q [rad] likewise

    def as_dict(self) -> dict:
        return asdict(self)


def certified_campaign(robot_name: str = "ur5", scale=(0.8, 1.4), rates=(1000.0, 2000.0, 5000.0, 10000.0),
                       plants: int = 50,
                       duration: float = 1.0, sigma: float = -4.0, omega: float = 4.0, dt: float = 1e-4,
                       half_width: float = 0.05, velocity_noise: float = 0.0,
                       position_noise: float = 0.0) -> list[CertifiedRate]:
    """One :class:`CertifiedRate` per rate [Hz] (see the module docstring; ``velocity_noise`` [rad/s] at 1 kHz,
    ``position_noise`` [rad] at every rate)."""
    demo = Demo.build(robot_name, scale, 0)
    robot, unc, ref = demo.robot, demo.uncertainty, demo.reference
    yd0, yd_dot0, _ = ref(0.0)
    period = 1.0 / float(np.max(ref.frequency))
    out = []
    for rate in rates:
        start = time.perf_counter()
        h = 1.0 / rate
        eps = velocity_noise * 1000.0 / rate
        law = SampledRobustTracking(robot, h, sigma, omega, unc, phi_norm="exact")
        # the tube closed by iteration from a narrow one
        eq = position_noise
        cert = law.certify(ref, period, half_width=half_width, velocity_noise=eps, position_noise=eq)
        history = law.tube_history
        closed = cert is not None and cert.admits(np.zeros(robot.nv), 0.0, 0.0)
        row = CertifiedRate(rate, closed, history, velocity_noise=eps, position_noise=eq)
        if closed:
            row.E_bar, row.Ed_bar = cert.constants.E_bar, cert.constants.Ed_bar
            row.ultimate = cert.ultimate.tolist()
            def noise(bound, make):  # a noise model of this kind, or none without noise of this kind
                return make(bound) if bound > 0 else None

            def kinds(make):  # (velocity noise, position noise) of one kind, each of its own bound
                return noise(eps, make), noise(eq, make)

            cases = [(f"plant seed {k}", perturb_inertia(robot, scale, seed=k), None,
                      (noise(eps, lambda e: RandomNoise(e, robot.nv, seed=k)),
                       noise(eq, lambda e: RandomNoise(e, robot.nv, seed=k + 1000)))) for k in range(plants)]
            # a vertex plant uses the whole declared set by itself (an adversary on top would leave it: n/a)
            cases += [(f"vertex ×{s}", perturb_inertia(robot, scale=s), None,
                       kinds(lambda e: HidingNoise(e, ref, sigma))) for s in scale]
            cases += [(f"JointTargeted({i})", robot, JointTargeted(robot, ref, unc.psi_n_bar_at, joint=i, sigma=sigma),
                       kinds(lambda e: SquareWaveNoise(e, np.eye(robot.nv)[i], flip_every=h)))
                      for i in range(robot.nv)]
            cases += [("AlongError", robot, AlongError(robot, ref, unc.psi_n_bar_at, sigma=sigma),
                       kinds(lambda e: HeavyNoise(e, ref, sigma, robot))),
                      ("BangBang", robot, BangBang(robot, ref, unc.psi_n_bar_at, sigma=sigma),
                       kinds(lambda e: HidingNoise(e, ref, sigma)))]
            worst = np.zeros(robot.nv)
            which = [""] * robot.nv
            peak = np.zeros(robot.nv)
            b = cert.ultimate
            for name, plant, dist, (vel, pos) in cases:
                res = simulate(plant, law, ref, q0=robot.q_from_coordinates(yd0), v0=yd_dot0, duration=duration, dt=dt,
                               mode="zoh", control_rate=rate, disturbance=dist, velocity_noise=vel, position_noise=pos)
                row.runs += 1
                verdict = res.verdict
                row.held += verdict == "held"
                row.violated += verdict == "violated"
                if verdict not in ("held", "violated"):
                    row.other += 1
                    row.other_verdicts.append((name, verdict))
                peak = np.maximum(peak, np.abs(res.u).max(axis=0))
                ratio = np.abs(res.e).max(axis=0) / b
                for i in np.flatnonzero(ratio > worst):
                    worst[i], which[i] = ratio[i], name
            row.worst_ratio, row.worst_case = worst.tolist(), which
            row.torque_bound = cert.torque_bound().tolist()
            effort = urdf_effort_limits(robot)  # a URDF without limits: inf (no check)
            row.effort_limit = [float("inf")] * robot.nv if effort is None else effort.tolist()
            row.peak_torque = peak.tolist()
        row.seconds = time.perf_counter() - start
        logger.info("rate %g Hz: closed %s, %d runs, %d held", rate, closed, row.runs, row.held)
        out.append(row)
    return out


def certified_markdown(rows: list[CertifiedRate], robot_name: str, plants: int, duration: float) -> str:
    """The rows as the results page (``sampled_certificate.md``, ``sampled_certificate_noise.md`` with noise)."""
    noise = [r for r in rows if r.velocity_noise or r.position_noise]
    positions = any(r.position_noise for r in rows)
    lines = [] if not noise else [
        "**With measurement noise**: each certificate is proven for `|n_k| ≤ ε_v`"
        + (" and `|δ_k| ≤ ε_q`" if positions else " (positions exact)") + " and every run's",
        "law is fed " + ("`(q_k + δ_k, q̇_k + n_k)`" if positions else "`q̇_k + n_k`")
        + " of that size: random noise on the random plants, the hiding adversary (along `s`) on",
        "the vertex plants and under BangBang, a bang-bang on joint i's " + ("velocity and position" if positions
                                                                            else "velocity")
        + " under JointTargeted(i), and the",
        "heavy-direction adversary (along M̂'s top eigenvector) under AlongError. Per rate: "
        + "; ".join(f"{r.rate / 1000:g} kHz {r.velocity_noise:g} rad/s"
                    + (f" and {r.position_noise:g} rad" if positions else "") for r in rows) + ".",
        "",
    ]
    lines += [
        f"The sampled law's proven certificate ({robot_name}, body inertias × [0.8, 1.4], poles −4 ± 4j):",
        "`python bench/sampled_certificate.py` (pinrobust.studies.sampled_certificate). Every tube constant is proven",
        "(pinrobust.sampled_tube); the tube, a per-joint box, is closed by iteration; the reference starts at rest and each run starts "
        "at rest on it, and lasts "
        f"{duration:g} s ({plants} random plants of the set, the two vertex plants ×0.8 and ×1.4, a",
        "JointTargeted adversary of the full declared size on each joint, AlongError and BangBang). The plant's mass",
        "bounds are one-sided, −0.2 M̂ ⪯ ΔM ⪯ 0.4 M̂ (the law itself uses r0 = 0.4). Runs are not clipped; the torque",
        "bound is the certificate's sup |u_i| over every run it admits, against the URDF effort limits.",
        "",
        "| rate | closes | tube Ē [rad], Ē_d [rad/s] | certified b_i∞ [rad] | runs | held | violated | other | "
        "worst max\\|e_i\\|/b_i∞ (joint: run) | torque bound / effort limit (joint) | peak \\|u_i\\| / limit | time |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if r.closed:
            j = int(np.argmax(r.worst_ratio))
            use = np.array(r.torque_bound) / np.array(r.effort_limit)
            peak = np.array(r.peak_torque) / np.array(r.effort_limit)
            fits = "within" if use.max() <= 1 else "**exceeds**"
            lines.append(
                f"| {r.rate / 1000:g} kHz | yes | {r.E_bar:.3g}, {r.Ed_bar:.3g} | "
                f"{', '.join(f'{x:.3g}' for x in r.ultimate)} | {r.runs} | {r.held} | {r.violated} | {r.other} | "
                f"{max(r.worst_ratio):.3g} (joint {j + 1}: {r.worst_case[j]}) | {fits}: {use.max():.2f} "
                f"(joint {int(np.argmax(use)) + 1}) | {peak.max():.2f} | {r.seconds:.0f} s |")
        else:
            last = r.history[-1] if r.history else ("", "", "", "", "")
            lines.append(f"| {r.rate / 1000:g} kHz | no: {last[4] or 'the tube condition does not close'} "
                         f"(last tube {last[0]:.3g}, {last[1]:.3g}) | | | | | | | | | | {r.seconds:.0f} s |")
    closed = [r for r in rows if r.closed]
    if closed:
        lines += ["", "Worst max\\|e_i\\|/b_i∞ per joint (how much of each joint's bound the worst run uses; run):", ""]
        lines += [f"- {r.rate / 1000:g} kHz: " + ", ".join(f"{x:.3g} ({w})" for x, w in zip(r.worst_ratio, r.worst_case))
                  for r in closed]
    others = [f"{r.rate / 1000:g} kHz {name}: {v}" for r in rows for name, v in r.other_verdicts]
    if others:
        lines += ["", "Runs neither held nor violated: " + "; ".join(others) + "."]
    lines += ["", "Tube iterations (|Ē|₂ of the box, Ē_d, holds, |b∞|):", ""]
    for r in rows:
        steps = "; ".join(f"({e:.3g}, {ed:.3g}, {'yes' if ok else 'no'}, {b:.3g})" for e, ed, ok, b, _ in r.history)
        lines.append(f"- {r.rate / 1000:g} kHz: {steps}")
    return "\n".join(lines) + "\n"


def run_certified_campaign(out: str, robot_name: str = "ur5", plants: int = 50, duration: float = 1.0,
                           rates=(1000.0, 2000.0, 5000.0, 10000.0), half_width: float = 0.05,
                           velocity_noise: float = 0.0, position_noise: float = 0.0) -> str:
    """Run :func:`certified_campaign` and write ``sampled_certificate.md`` / ``.json`` into ``out``
    (``sampled_certificate_noise.*`` with ``velocity_noise`` [rad/s at 1 kHz] or ``position_noise`` [rad] > 0)."""
    folder = prepare_out(out)
    rows = certified_campaign(robot_name, plants=plants, duration=duration, rates=rates, half_width=half_width,
                              velocity_noise=velocity_noise, position_noise=position_noise)
    text = certified_markdown(rows, robot_name, plants, duration)
    stem = "sampled_certificate_noise" if velocity_noise or position_noise else "sampled_certificate"
    write_atomic(Path(folder) / f"{stem}.md", text)
    for r in rows:  # strict JSON: no NaN in the history either
        r.history = [[None if isinstance(x, float) and not np.isfinite(x) else x for x in step] for step in r.history]
    write_atomic(Path(folder) / f"{stem}.json",
                 json.dumps([strict_row(r.as_dict()) for r in rows], indent=1))
    return text
