"""Sampled-data study (spec §8): zero-order hold at several control rates, achieved error vs (2.24)."""

from __future__ import annotations

import json
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable, Optional, Sequence

import numpy as np

from ..controllers import RobustTracking
from ..exceptions import StiffnessWarning
from ..references import Sinusoid
from ..robot import Robot, load_robot
from ..simulation import simulate
from ..tuning import tune_theta
from ..uncertainty import Uncertainty, perturb_inertia
from .output import write_atomic

__all__ = ["SampledRow", "sampled_data_study", "sampled_data_markdown", "run_sampled_data"]


@dataclass
class SampledRow:
    """One (rate, θ choice) cell of the sampled-data study."""

    rate_hz: float
    theta_rule: str
    theta_min: float
    theta_max: float
    gain_step: float
    ultimate_error: float
    ultimate_bound: float
    max_ratio: float
    within_bound: bool
    max_component_ratio: float

    def as_dict(self) -> dict:
        return asdict(self)


def sampled_data_study(
    robot: Robot,
    scale: tuple[float, float] = (0.7, 1.3),
    rates: Sequence[float] = (1000.0, 2000.0, 5000.0, 10000.0),
    duration: float = 3.0,
    seed: int = 0,
    default_theta: float = 0.05,
    sigma: float = -4.0,
    omega: float = 4.0,
    dt: Optional[float] = None,
    rules: Sequence[str] = ("default", "tuned"),
    log: Callable[[str], None] = lambda s: None,
) -> list[SampledRow]:
    """ZOH at each rate: achieved ultimate error vs (2.24), with a fixed θ and with :func:`tune_theta`.

    The plant's body inertias are drawn in ``scale``; the declared uncertainty
    is the proven one for that set (Φ = Cholesky). The integration step is
    ``dt`` (default: the smallest control period / 10, so the plant is
    integrated accurately and only the control is sampled). ``rules`` selects
    the θ choices: ``"default"`` (uniform ``default_theta``) and ``"tuned"``.
    """
    plant = perturb_inertia(robot, scale=scale, seed=seed)
    unc = Uncertainty.from_scaling(robot, scale)
    ref = Sinusoid(center=np.array(robot.q0), amplitude=0.3, frequency=0.3)
    x0 = robot.coordinates_from_q(robot.q0) + 0.05
    q0 = robot.q_from_coordinates(x0)
    dt = dt or 0.1 / max(rates)
    rows = []
    for rate in rates:
        tune = tune_theta(robot, rate, ref, unc, sigma, omega, duration=duration)
        choices = []
        if "default" in rules:
            choices.append(("default θ = %g" % default_theta, np.full(robot.nv, default_theta)))
        if "tuned" in rules:
            choices.append(("tune_theta", tune.theta))
        for rule, theta in choices:
            law = RobustTracking(robot, sigma, omega, theta, unc, phi="cholesky")
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", StiffnessWarning)  # recorded in gain_step instead
                res = simulate(plant, law, ref, q0=q0, duration=duration, dt=dt, mode="zoh",
                               control_rate=rate, monitor_every=0, gain_every=10, record_terms=False)
            row = SampledRow(
                rate_hz=rate,
                theta_rule=rule,
                theta_min=float(np.min(theta)),
                theta_max=float(np.max(theta)),
                gain_step=res.max_gain_step,
                ultimate_error=res.ultimate_error,
                ultimate_bound=res.ultimate_bound,
                max_ratio=res.max_ratio,
                within_bound=res.bound_held,
                max_component_ratio=res.max_component_ratio,
            )
            log(f"{rate:7.0f} Hz  {rule:<16} gain×h {row.gain_step:9.3g}  |e|_ult {row.ultimate_error:9.3g}  "
                f"bound {row.ultimate_bound:8.3g}  within: {row.within_bound}")
            rows.append(row)
    return rows


def sampled_data_markdown(rows: Sequence[SampledRow], duration: float) -> str:
    """The study of :func:`run_sampled_data` as a markdown table, with the setup in a header line."""
    lines = [
        f"UR5, body inertias ×[0.7, 1.3] (seed 0), proven r0 = 0.3, Φ = Cholesky, σ ± jω = −4 ± 4j, "
        f"ZOH, {duration} s, plant integrated with RK4 at dt = 10 µs. Ultimate = max |e| over the last third.",
        "",
        "| rate | θ | θ range | max gain × h | achieved ultimate |e| [rad] | guaranteed δ_H [rad] | max |e|/(2.24) | within (2.24) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r.rate_hz / 1e3:g} kHz | {r.theta_rule} | {r.theta_min:.3g} … {r.theta_max:.3g} | {r.gain_step:.3g} | "
            f"{r.ultimate_error:.3g} | {r.ultimate_bound:.3g} | {r.max_ratio:.3g} | {'yes' if r.within_bound else 'NO'} |"
        )
    return "\n".join(lines) + "\n"


def run_sampled_data(out_dir: Path | str, duration: float = 3.0,
                     log: Callable[[str], None] = print) -> str:
    """The study on the UR5 (±30 % link inertia, 1/2/5/10 kHz): writes sampled_data.md / .json into ``out_dir``.

    Returns:
        The markdown table.
    """
    rows = sampled_data_study(load_robot("ur5"), scale=(0.7, 1.3), duration=duration, log=log)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    text = sampled_data_markdown(rows, duration)
    write_atomic(out / "sampled_data.md", text)
    write_atomic(out / "sampled_data.json", json.dumps([r.as_dict() for r in rows], indent=2))
    return text
