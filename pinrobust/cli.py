"""Command-line tool ``pinrobust`` (also ``python -m pinrobust``).

With no arguments it runs the demo: a perturbed UR5 following a sinusoid under
the robust law and under computed torque, with the achieved error printed
against the guaranteed bound.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
import warnings
from typing import Optional, Sequence

import numpy as np

from .controllers import ComputedTorque, RobustTracking
from .exceptions import PinrobustError
from .plant import perturb_inertia
from .references import Sinusoid
from .robot import available_robots, load_robot
from .simulation import SimulationResult, simulate
from .tuning import tune_theta
from .uncertainty import Uncertainty

__all__ = ["main", "run_demo"]

logger = logging.getLogger(__name__)


def _fmt(x: float, spec: str = ".3g") -> str:
    return "—" if x is None or not np.isfinite(x) else format(x, spec)


def _row(label: str, res: SimulationResult) -> str:
    robust = res.guarantee is not None
    return (
        f"{label:<34} {_fmt(res.ultimate_error):>12} {_fmt(res.ultimate_bound):>12} "
        f"{_fmt(res.max_ratio):>10} {('yes' if res.assumptions_held else 'NO') if robust else '—':>11} "
        f"{res.verdict:>13}"
    )


def run_demo(
    robot_name: str = "ur5",
    scale: tuple[float, float] = (0.8, 1.4),
    seed: int = 0,
    duration: float = 3.0,
    dt: float = 2e-4,
    zoh_rate: Optional[float] = 1000.0,
    out=sys.stdout,
) -> dict[str, SimulationResult]:
    """Simulate a perturbed robot under the robust law and computed torque; print a table.

    Args:
        robot_name: Robot to load.
        scale: Range of the per-body inertia factors, both of the true plant and of
            the declared (proven) uncertainty set.
        seed: Seed of the true plant.
        duration: Simulated time [s].
        dt: RK4 step [s] of the continuous-mode run.
        zoh_rate: Control rate [Hz] of an extra zero-order-hold run (None: skip).
        out: Stream the table is written to.

    Returns:
        The results by label.
    """
    robot = load_robot(robot_name)
    plant = perturb_inertia(robot, scale=scale, seed=seed)
    unc = Uncertainty.from_scaling(robot, scale, phi="cholesky")
    ref = Sinusoid(center=np.array(robot.q0), amplitude=0.3, frequency=0.3)
    x0 = robot.coordinates_from_q(robot.q0) + 0.05
    q0 = robot.q_from_coordinates(x0)
    sigma, omega = -4.0, 4.0
    print(
        f"pinrobust demo — {robot.name} ({robot.nv} joints); true plant: body inertias × "
        f"{np.array2string(plant.inertia_scales, precision=2)}\n"
        f"declared set: factors in [{scale[0]}, {scale[1]}] → proven r0 = {unc.r0:.2f}, ψ̄_N(q, q̇) "
        f"from the regressor, Φ = Cholesky; poles σ ± jω = {sigma} ± {omega}j\n"
        f"reference: sinusoid 0.3 rad at 0.3 Hz about q0, start 0.05 rad off, {duration} s",
        file=out,
    )
    runs: dict[str, SimulationResult] = {}
    t_start = time.perf_counter()
    tune = tune_theta(robot, 1.0 / dt, ref, unc, sigma, omega, duration=duration)
    law = RobustTracking(robot, sigma, omega, tune.theta, unc, phi="cholesky")
    runs[f"robust, continuous (RK4 {dt * 1e3:g} ms)"] = simulate(
        plant, law, ref, q0=q0, duration=duration, dt=dt, monitor_every=5
    )
    if zoh_rate:
        tz = tune_theta(robot, zoh_rate, ref, unc, sigma, omega, duration=duration)
        law_z = RobustTracking(robot, sigma, omega, tz.theta, unc, phi="cholesky")
        runs[f"robust, ZOH {zoh_rate / 1e3:g} kHz"] = simulate(
            plant, law_z, ref, q0=q0, duration=duration, dt=dt, mode="zoh", control_rate=zoh_rate, monitor_every=5
        )
    ct = ComputedTorque(robot, sigma, omega)
    runs["computed torque, continuous"] = simulate(plant, ct, ref, q0=q0, duration=duration, dt=dt)
    elapsed = time.perf_counter() - t_start
    print(
        f"\n{'controller':<34} {'ultimate|e|':>12} {'guaranteed':>12} {'max|e|/bd':>10} "
        f"{'assumptions':>11} {'Theorem 2.1':>13}",
        file=out,
    )
    print("-" * 96, file=out)
    for label, res in runs.items():
        print(_row(label, res), file=out)
    robust = next(iter(runs.values()))
    ctres = runs["computed torque, continuous"]
    print(
        f"\nultimate |e| = max over the last third of the run [rad]; guaranteed = δ_H of (2.24).\n"
        f"θ tuned for the rate (spec §8): {np.array2string(tune.theta, precision=3)}; per joint, "
        f"achieved max |e_i| in the tail {np.array2string(np.max(np.abs(robust.e[robust._tail]), axis=0), precision=1)}"
        f"\nvs guaranteed θ_i√(γ/4β_H) {np.array2string(tune.component_ultimate, precision=2)}."
        f"\nrobust law: {ctres.ultimate_error / robust.ultimate_error:.0f}× smaller ultimate error than computed "
        f"torque on the same plant.\n"
        f"Theorem 2.1: 'held' = |e(t)| ≤ (2.24) at every step of a resolved continuous run whose declared "
        f"bounds the monitor confirmed;\n'sampled' = zero-order hold, outside the continuous theorem "
        f"(spec §8), shown for what hardware would do.",
        file=out,
    )
    print(f"({elapsed:.1f} s of simulation)", file=out)
    return runs


def _cmd_demo(args: argparse.Namespace) -> int:
    run_demo(args.robot, (args.lo, args.hi), args.seed, args.duration, args.dt)
    return 0


def _cmd_robots(args: argparse.Namespace) -> int:
    for name, source in sorted(available_robots().items()):
        print(f"{name:<28} {source}")
    return 0


def run_comparison(out_dir: str = "bench/results", quick: bool = False, duration: float = 3.0,
                   log=lambda m: print(m, flush=True)) -> list:
    """Run the controller comparison and write comparison.md / .json / .png into ``out_dir``."""
    import json
    from pathlib import Path

    from .studies import comparison_markdown, comparison_plot, controller_comparison

    kw = dict(robots=("ur5",), levels=("exact", "±30 %"), rates=(None, 1000.0)) if quick else {}
    rows = controller_comparison(duration=duration, log=log, **kw)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    header = (
        f"Controller comparison{' (quick grid)' if quick else ''}: {duration} s, sinusoid 0.3 rad at 0.3 Hz, "
        f"start 0.05 rad off, poles −4 ± 4j for all, torques clipped to the URDF effort limits, "
        f"statistics after t = 1 s. Command: `pinrobust compare{' --quick' if quick else ''}`.\n\n"
    )
    (out / "comparison.md").write_text(header + comparison_markdown(rows))
    (out / "comparison.json").write_text(json.dumps([r.as_dict() for r in rows], indent=2))
    try:
        comparison_plot(rows, out / "comparison.png")
    except ImportError:
        log("matplotlib is not installed: no plot (pip install pinrobust[plot])")
    log(f"wrote {out / 'comparison.md'}")
    return rows


def _cmd_compare(args: argparse.Namespace) -> int:
    run_comparison(args.out, quick=args.quick, duration=args.duration)
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from .benchmarks import run_benchmarks

    run_benchmarks(args.out, quick=args.quick, log=lambda m: print(m, flush=True))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pinrobust",
        description="Ha–Gilbert robust tracking on Pinocchio dynamics. With no command: the demo.",
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    sub = parser.add_subparsers(dest="command")
    demo = sub.add_parser("demo", help="perturbed robot: achieved error vs guaranteed bound, robust vs computed torque")
    demo.add_argument("--robot", default="ur5", help="robot name or URDF path (default ur5)")
    demo.add_argument("--lo", type=float, default=0.8, help="lowest inertia factor of the true plant (default 0.8)")
    demo.add_argument("--hi", type=float, default=1.4, help="highest inertia factor (default 1.4)")
    demo.add_argument("--seed", type=int, default=0, help="seed of the true plant (default 0)")
    demo.add_argument("--duration", type=float, default=3.0, help="simulated time [s] (default 3)")
    demo.add_argument("--dt", type=float, default=2e-4, help="RK4 step [s] (default 2e-4)")
    demo.set_defaults(func=_cmd_demo)
    robots = sub.add_parser("robots", help="list loadable robot names")
    robots.set_defaults(func=_cmd_robots)
    bench = sub.add_parser("bench", help="control-step and simulation benchmarks (ratios to bare Pinocchio calls)")
    bench.add_argument("--quick", action="store_true", help="smoke run: fewer rounds, noisier numbers")
    bench.add_argument("--out", default="bench/results", help="results folder (default bench/results)")
    bench.set_defaults(func=_cmd_bench)
    compare = sub.add_parser("compare", help="PD, computed torque, sliding mode, high gain and Ha–Gilbert side by side")
    compare.add_argument("--quick", action="store_true", help="reduced grid (UR5, exact and ±30 %%, continuous and 1 kHz)")
    compare.add_argument("--duration", type=float, default=3.0, help="simulated time per run [s] (default 3)")
    compare.add_argument("--out", default="bench/results", help="results folder (default bench/results)")
    compare.set_defaults(func=_cmd_compare)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of the ``pinrobust`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    if args.command is None:
        args = parser.parse_args(["demo"])
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("default")
            return int(args.func(args))
    except PinrobustError as err:
        print(f"pinrobust: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
