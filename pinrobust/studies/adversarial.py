"""The sampled law against joint-targeted adversaries of the full declared size (spec §9.2's measurement).

For each joint ``i``, a :class:`~pinrobust.uncertainty.adversaries.JointTargeted` disturbance
spends the whole declared ``ψ̄_N`` on ``s_i``; the worst ``|e_i|`` over the run's last two
thirds is compared with the *rough* scale ``b_i = h ψ √(M̂⁻¹)_ii / (γ|σ|)`` of spec §9.2 (ψ and
``(M̂⁻¹)_ii`` their maxima along the run). ``b_i`` is not a proven bound: the certificate of the
sampled law is not written yet. The ratio says how much room such a bound would leave.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..controllers import SampledRobustTracking
from ..simulation import simulate
from ..uncertainty.adversaries import JointTargeted
from ..references import Sinusoid
from .demo import Demo
from .output import prepare_out, strict_row, write_atomic

__all__ = ["AdversarialRow", "joint_targeted_study", "adversarial_markdown", "run_joint_targeted"]


@dataclass(frozen=True)
class AdversarialRow:
    """One joint's worst error under its targeted adversary. Units: [rad]."""

    robot: str
    pole: float
    joint: str
    worst_error: float
    rough_scale: float
    ratio: float
    stopped: bool

    def as_dict(self) -> dict:
        return asdict(self)


def joint_targeted_study(robot_name: str = "ur5", scale: tuple[float, float] = (0.8, 1.4), seed: int = 0,
                         poles=(4.0, 20.0), rate: float = 1000.0, duration: float = 3.0,
                         dt: float = 1e-4) -> list[AdversarialRow]:
    """Rows per pole and joint: the demo's plant and proven bounds, the sampled law at ``rate`` [Hz],
    a sinusoid started on the reference, the adversary of size ``ψ̄_N(q, q̇)`` on each joint in turn."""
    demo = Demo.build(robot_name, scale, seed)  # the demo's robot, plant and proven bounds
    robot, plant, unc = demo.robot, demo.plant, demo.uncertainty
    # the demo's sinusoid at phase 0 (the demo's own starts at rest since 2026-12-25; these results are from this one)
    ref = Sinusoid(center=demo.reference.center, amplitude=0.3, frequency=0.3)
    yd0, yd_dot0, _ = ref(0.0)
    yd0 = robot.q_from_coordinates(yd0)
    h = 1.0 / rate
    data = robot.create_data()
    rows = []
    for pole in poles:
        for i, name in enumerate(robot.joint_names):
            law = SampledRobustTracking(robot, h, -pole, pole, unc)
            adversary = JointTargeted(robot, ref, unc.psi_n_bar_at, joint=i, sigma=-pole)
            res = simulate(plant, law, ref, q0=yd0, v0=yd_dot0, duration=duration, dt=dt, mode="zoh",
                           control_rate=rate, disturbance=adversary, monitor_every=0)
            minv = max(float(np.linalg.inv(pin.crba(robot.model, data, q))[i, i]) for q in res.q[::50])
            rough = h * float(np.max(res.psi)) * np.sqrt(minv) / (law.gamma * pole)
            worst = float(np.max(np.abs(res.e[len(res.t) // 3 :, i])))
            rows.append(AdversarialRow(robot_name, pole, name, worst, rough, worst / rough, res.stopped is not None))
    return rows


def adversarial_markdown(rows: list[AdversarialRow], rate: float = 1000.0) -> str:
    """The rows as a markdown table."""
    out = [f"Sampled law (thin layer, {rate / 1e3:g} kHz ZOH) under joint-targeted adversaries of the full "
           "declared ψ̄_N; b_i = h ψ √(M̂⁻¹)_ii / (γ|σ|) is the rough scale of docs/sampled-data.md, **not a proven bound**",
           "", "| robot | poles | joint | worst \\|e_i\\| [rad] | b_i [rad] | ratio |", "|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r.robot} | −{r.pole:g} ± {r.pole:g}j | {r.joint} | {r.worst_error:.3g} | {r.rough_scale:.3g} | "
                   f"{r.ratio:.2f}{' (stopped)' if r.stopped else ''} |")
    return "\n".join(out) + "\n"


def run_joint_targeted(out_dir: Path | str) -> str:
    """The study on the UR5 demo (−4 ± 4j and −20 ± 20j, 1 kHz): writes sampled_adversarial.md / .json
    into ``out_dir`` (checked writable first); returns the markdown table."""
    out = prepare_out(out_dir)
    rows = joint_targeted_study()
    text = adversarial_markdown(rows)
    write_atomic(out / "sampled_adversarial.md", text)
    write_atomic(out / "sampled_adversarial.json",
                 json.dumps([strict_row(r.as_dict()) for r in rows], indent=1, allow_nan=False))
    return text
