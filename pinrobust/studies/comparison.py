"""Controller comparison (the report's conclusion): PD + gravity, computed torque, sliding mode,
high gain and Ha–Gilbert on the same robot, model error, control rate and torque budget, and at
zero-order-hold rates the sampled-data Ha–Gilbert law (spec §9) beside them.

:func:`controller_comparison` runs the grid, :func:`fair_gains` is the tuning rule that gives the
robust baselines the Ha–Gilbert law's budget, :func:`comparison_markdown` and
:func:`comparison_plot` report it, and :func:`run_comparison` (``pinrobust compare``) writes
comparison.md / .json / .png.
"""

from __future__ import annotations

import json
import time
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable, Optional, Sequence

import numpy as np

from ..controllers import ComputedTorque, HighGain, PDGravity, RobustTracking, SampledRobustTracking, SlidingMode
from ..exceptions import StiffnessWarning
from ..references import Sinusoid
from ..robot import Robot, add_payload, load_robot
from ..simulation import simulate
from ..tuning import states_along, tune_theta
from ..uncertainty import Uncertainty, perturb_inertia
from .output import (
    Progress,
    ProgressArg,
    format_duration,
    fresh_out,
    prepare_out,
    progress_callback,
    strict_row,
    write_atomic,
)

__all__ = [
    "ComparisonRow",
    "controller_comparison",
    "comparison_markdown",
    "comparison_plot",
    "fair_gains",
    "run_comparison",
    "ERROR_LEVELS",
    "CONTROLLERS",
    "ZOH_ONLY",
    "controllers_at",
    "TOOL_FRAMES",
]

#: Tool frames where the comparison puts its payload.
TOOL_FRAMES = {"ur5": "tool0", "panda": "panda_hand_tcp"}

#: Model-error levels: name → (link scale range of the true plant, payload factor
#: range or None). "exact" is the exact plant, but the designer declares ±10 %.
ERROR_LEVELS = {
    "exact": ((1.0, 1.0), None),
    "±10 %": ((0.9, 1.1), None),
    "±30 %": ((0.7, 1.3), None),
    "payload 1 kg ±30 %": ((1.0, 1.0), (0.7, 1.3)),
}

CONTROLLERS = ("PD + gravity", "computed torque", "sliding mode", "high gain", "Ha–Gilbert", "sampled Ha–Gilbert")

#: Controllers that exist only for a zero-order-hold rate (they are designed for the period).
ZOH_ONLY = ("sampled Ha–Gilbert",)


def controllers_at(rate: Optional[float]) -> tuple[str, ...]:
    """The controllers of :data:`CONTROLLERS` that run at ``rate`` [Hz] (``None``: continuous mode)."""
    return tuple(c for c in CONTROLLERS if rate is not None or c not in ZOH_ONLY)


@dataclass
class ComparisonRow:
    """One (robot, error level, rate, controller) cell of the comparison."""

    robot: str
    level: str
    rate: str
    controller: str
    rms_error: float
    max_error: float
    peak_torque: float
    rms_torque: float
    chattering: float
    bound_held: Optional[bool]
    stopped: Optional[str]

    def as_dict(self) -> dict:
        return asdict(self)


def fair_gains(robot: Robot, reference, unc: Uncertainty, theta: np.ndarray, sigma: float, omega: float,
               duration: float, psi_margin: float = 2.0) -> dict:
    """The tuning rule that gives every robust baseline the Ha–Gilbert law's budget.

    Along the reference (as :func:`tune_theta`), with ``ψ̄ = psi_margin · max ψ`` and
    ``m_i = max (M̂⁻¹)_ii``:

    * the Ha–Gilbert law (Φ = Cholesky) has inner-layer gain
      ``G_i = (ψ̄/γ)² m_i / (θ_i² ω²)`` on ``s_i`` and adds at most
      ``γ⁻¹ψ̄ √m_i`` to each joint's acceleration;
    * sliding mode gets that amplitude, ``k_i = γ⁻¹ψ̄ √m_i``, and the boundary layer
      with the same inner gain, ``φ_i = k_i / G_i``;
    * high gain gets the same linear gain ``κ_i = G_i`` everywhere (no saturation).

    All use the poles ``σ ± jω``; the simulation clips every controller's torque to the
    same effort limits.
    """
    psi_max, minv = 0.0, np.zeros(robot.nv)
    for st in states_along(robot, reference, unc, sigma, omega, "cholesky", duration, 100):
        minv = np.maximum(minv, np.diag(np.linalg.inv(st.M)))
        psi_max = max(psi_max, st.psi)
    psi_bar = psi_margin * psi_max
    G = (psi_bar / unc.gamma) ** 2 * minv / (theta**2 * omega**2)
    k = psi_bar / unc.gamma * np.sqrt(minv)
    return {"sliding_gain": k, "sliding_boundary": k / G, "high_gain": G}


def controller_comparison(
    robots: Sequence[str] = ("ur5", "panda"),
    levels: Sequence[str] = tuple(ERROR_LEVELS),
    rates: Sequence[Optional[float]] = (None, 1000.0, 2000.0, 5000.0, 10000.0),
    duration: float = 3.0,
    transient: float = 1.0,
    dt: float = 1e-4,
    sigma: float = -4.0,
    omega: float = 4.0,
    seed: int = 0,
    log: Callable[[str], None] = lambda s: None,
    progress: Optional[Callable[[int, int], None]] = None,
) -> list[ComparisonRow]:
    """Every controller on the same plant, model error, control rate and torque budget.

    Args:
        robots: Robot names (``panda`` gets its fingers locked).
        levels: Keys of :data:`ERROR_LEVELS`.
        rates: Control rates [Hz] for zero-order hold; ``None`` is continuous mode.
        duration: Simulated time [s].
        transient: Time excluded from the error and torque statistics [s].
        dt: Integration step [s] (every ZOH period must be a multiple of it).
        sigma, omega: The nominal poles every controller gets.
        seed: Seed of the true plants.
        log: Called with one line per cell.
        progress: Called as ``progress(done, total)`` after each cell (simulation).

    Returns:
        One row per cell (``bound_held`` only for the Ha–Gilbert law in continuous mode). The sampled
        law runs at the ZOH rates only (:func:`controllers_at`), thin-layer limit, with the continuous
        law's declared bounds and poles; its certificate is not proven here (that is
        :mod:`pinrobust.studies.sampled_certificate`, minutes per rate), so its ``bound_held`` is ``None``.
    """
    rows = []
    total = len(robots) * len(levels) * sum(len(controllers_at(rate)) for rate in rates)
    for name in robots:
        kw = {"locked_joints": ["panda_finger_joint1", "panda_finger_joint2"]} if name == "panda" else {}
        arm = load_robot(name, **kw)
        for level in levels:
            link_range, payload_range = ERROR_LEVELS[level]
            nominal = add_payload(arm, TOOL_FRAMES[name], 1.0) if payload_range else arm
            plant = perturb_inertia(nominal, scale=link_range, payload_scale=payload_range, seed=seed)
            declared = link_range if level != "exact" else (0.9, 1.1)
            unc = Uncertainty.from_scaling(nominal, declared, payload_scale=payload_range)
            ref = Sinusoid(center=np.array(nominal.q0), amplitude=0.3, frequency=0.3)
            q0 = nominal.q_from_coordinates(nominal.coordinates_from_q(nominal.q0) + 0.05)
            for rate in rates:
                label = "continuous" if rate is None else f"{rate / 1e3:g} kHz"
                theta = tune_theta(nominal, 1.0 / dt if rate is None else rate, ref, unc, sigma, omega,
                                   duration=duration).theta
                gains = fair_gains(nominal, ref, unc, theta, sigma, omega, duration)
                ctrls = {
                    "PD + gravity": PDGravity(nominal, sigma, omega),
                    "computed torque": ComputedTorque(nominal, sigma, omega),
                    "sliding mode": SlidingMode(nominal, sigma, omega, gains["sliding_gain"], gains["sliding_boundary"]),
                    "high gain": HighGain(nominal, sigma, omega, gains["high_gain"]),
                    "Ha–Gilbert": RobustTracking(nominal, sigma, omega, theta, unc, phi="cholesky"),
                }
                if rate is not None:
                    ctrls["sampled Ha–Gilbert"] = SampledRobustTracking(nominal, 1.0 / rate, sigma, omega, unc,
                                                                       phi="cholesky")
                for cname, ctrl in ctrls.items():
                    mode = dict(mode="continuous") if rate is None else dict(mode="zoh", control_rate=rate)
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore", StiffnessWarning)
                        res = simulate(plant, ctrl, ref, q0=q0, duration=duration, dt=dt, record_terms=False,
                                       monitor_every=0, gain_every=0, torque_limit="effort", **mode)
                    tail = res.t >= transient
                    en = res.error_norm[tail]
                    u = res.u[tail]
                    du = np.linalg.norm(np.diff(u, axis=0), axis=1) if len(u) > 1 else np.zeros(1)
                    robust = isinstance(ctrl, RobustTracking)  # the continuous law: the one (2.24) bounds
                    row = ComparisonRow(
                        robot=name, level=level, rate=label, controller=cname,
                        rms_error=float(np.sqrt(np.mean(en**2))) if en.size else float("nan"),
                        max_error=float(np.max(en)) if en.size else float("nan"),
                        peak_torque=float(np.max(np.abs(res.u))) if len(res.u) else float("nan"),
                        rms_torque=float(np.sqrt(np.mean(np.sum(u**2, axis=1)))) if len(u) else float("nan"),
                        chattering=float(np.mean(du)),
                        bound_held=(res.bound_held if robust and rate is None else None),
                        stopped=res.stopped,
                    )
                    log(f"{name:6} {level:18} {label:10} {cname:16} rms {row.rms_error:9.3g} max {row.max_error:9.3g} "
                        f"peak {row.peak_torque:7.1f} chat {row.chattering:8.3g}")
                    rows.append(row)
                    if progress is not None:
                        progress(len(rows), total)
    return rows


def comparison_markdown(rows: Sequence[ComparisonRow]) -> str:
    """The comparison as a markdown table (one line per cell)."""
    lines = [
        "| robot | model error | rate | controller | RMS |e| [rad] | max |e| [rad] | peak |u| [N·m] | RMS |u| [N·m] "
        "| mean |Δu| per step [N·m] | (2.24) held |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        held = "—" if r.bound_held is None else ("yes" if r.bound_held else "NO")
        lines.append(
            f"| {r.robot} | {r.level} | {r.rate} | {r.controller} | {r.rms_error:.2e} | {r.max_error:.2e} | "
            f"{r.peak_torque:.1f} | {r.rms_torque:.1f} | {r.chattering:.3g} | {held} |"
        )
    return "\n".join(lines) + "\n"


def comparison_plot(rows: Sequence[ComparisonRow], path) -> None:
    """RMS tracking error per controller against the control rate, one panel per (robot, error level)."""
    import matplotlib.pyplot as plt  # no backend forced: matplotlib picks Agg itself without a display

    robots = list(dict.fromkeys(r.robot for r in rows))
    levels = [lv for lv in ERROR_LEVELS if any(r.level == lv for r in rows)]
    rates = list(dict.fromkeys(r.rate for r in rows))
    fig, axes = plt.subplots(len(robots), len(levels), figsize=(3.6 * len(levels), 3.2 * len(robots)),
                             squeeze=False, sharey=True)
    for i, robot in enumerate(robots):
        for j, level in enumerate(levels):
            ax = axes[i][j]
            for c in CONTROLLERS:
                ys = [next((r.rms_error for r in rows if (r.robot, r.level, r.rate, r.controller) == (robot, level, x, c)),
                           np.nan) for x in rates]
                ax.semilogy(range(len(rates)), ys, marker="o", label=c)
            ax.set_xticks(range(len(rates)), rates, rotation=30, fontsize=8)
            ax.set_title(f"{robot}, {level}", fontsize=10)
            ax.grid(True, which="both", alpha=0.3)
        axes[i][0].set_ylabel("RMS |e| after 1 s [rad]")
    axes[0][-1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_comparison(out_dir: Optional[str | Path] = None, quick: bool = False, duration: float = 3.0,
                   log: Callable[[str], None] = lambda m: print(m, flush=True),
                   progress: ProgressArg = None) -> list[ComparisonRow]:
    """Run the controller comparison and write comparison.md / .json / .png into ``out_dir``.

    Args:
        out_dir: Results folder (created; checked writable before the runs). Default: a fresh
            ``./pinrobust-compare-<timestamp>`` (:func:`~pinrobust.studies.output.fresh_out`);
            the checkout's ``bench/results`` only when given explicitly.
        quick: Reduced grid: UR5, exact and ±30 %, continuous and 1 kHz.
        duration: Simulated time per run [s].
        log: Progress messages (one line per cell, then the total and where the files went).
        progress: ``True`` for a bar (n/N, ETA) on a terminal, or a callable ``progress(done, total)``
            (:data:`~pinrobust.studies.output.ProgressArg`).
    """
    kw = dict(robots=("ur5",), levels=("exact", "±30 %"), rates=(None, 1000.0)) if quick else {}
    out = prepare_out(fresh_out("compare") if out_dir is None else out_dir)
    bar = progress_callback(progress, "compare", "run")
    write = bar.write if isinstance(bar, Progress) else log  # lines above the bar, not through it
    t0 = time.perf_counter()
    try:
        rows = controller_comparison(duration=duration, log=write, progress=bar, **kw)
    finally:
        if isinstance(bar, Progress):
            bar.close()
    header = (
        f"Controller comparison{' (quick grid)' if quick else ''}: {duration} s, sinusoid 0.3 rad at 0.3 Hz, "
        f"start 0.05 rad off, poles −4 ± 4j for all, torques clipped to the URDF effort limits, "
        f"statistics after t = 1 s. Command: `pinrobust compare{' --quick' if quick else ''}`.\n\n"
    )
    write_atomic(out / "comparison.md", header + comparison_markdown(rows))
    write_atomic(out / "comparison.json", json.dumps([strict_row(r.as_dict()) for r in rows], indent=2, allow_nan=False))
    try:
        comparison_plot(rows, out / "comparison.png")
    except ImportError:
        log('matplotlib is not installed: no plot (in this checkout: pip install -e ".[plot]")')
    log(f"{len(rows)} runs in {format_duration(time.perf_counter() - t0)}")
    log(f"wrote {out / 'comparison.md'}")
    return rows
