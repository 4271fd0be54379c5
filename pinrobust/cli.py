"""Command-line tool ``pinrobust`` (also ``python -m pinrobust``).

With no arguments it runs the demo: a perturbed UR5 following a sinusoid under
the robust law and under computed torque, with the achieved error printed
against the guaranteed bound.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import tempfile
import time
import warnings
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from .controllers import SAFE_GAIN_STEP, ComputedTorque, RobustTracking
from .exceptions import InvalidParameterError, PinrobustError, PinrobustWarning
from .references import Sinusoid
from .robot import add_payload, available_robots, load_robot
from .simulation import SimulationResult, simulate
from .tuning import tune_theta
from .uncertainty import Uncertainty, declared_bounds, perturb_inertia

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
        f"Theorem 2.1: 'held' = |e(t)| ≤ (2.24) at every step of a continuous run that reached its end, "
        f"resolved the law and whose declared\nbounds the monitor confirmed (all evaluated, not assumed); "
        f"'sampled' = zero-order hold, outside the continuous theorem (spec §8),\nshown for what hardware would do.",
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

    from .studies import comparison_markdown, comparison_plot, controller_comparison

    kw = dict(robots=("ur5",), levels=("exact", "±30 %"), rates=(None, 1000.0)) if quick else {}
    out = prepare_out(str(out_dir))
    rows = controller_comparison(duration=duration, log=log, **kw)
    header = (
        f"Controller comparison{' (quick grid)' if quick else ''}: {duration} s, sinusoid 0.3 rad at 0.3 Hz, "
        f"start 0.05 rad off, poles −4 ± 4j for all, torques clipped to the URDF effort limits, "
        f"statistics after t = 1 s. Command: `pinrobust compare{' --quick' if quick else ''}`.\n\n"
    )
    write_atomic(out / "comparison.md", header + comparison_markdown(rows))
    write_atomic(out / "comparison.json", json.dumps([_strict(r.as_dict()) for r in rows], indent=2, allow_nan=False))
    try:
        comparison_plot(rows, out / "comparison.png")
    except ImportError:
        log("matplotlib is not installed: no plot (pip install pinrobust[plot])")
    log(f"wrote {out / 'comparison.md'}")
    return rows


def _strict(row: dict) -> dict:
    """A row for strict JSON: non-finite floats become ``None``."""
    return {k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in row.items()}


def _cmd_compare(args: argparse.Namespace) -> int:
    run_comparison(args.out, quick=args.quick, duration=args.duration)
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from .benchmarks import run_benchmarks

    prepare_out(args.out)
    run_benchmarks(args.out, quick=args.quick, log=lambda m: print(m, flush=True))
    return 0


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``pinrobust: error: ...``) and exit code 2."""

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(2, f"pinrobust: error: {message} (see --help)\n")


class _Progress:
    """A tqdm bar shown only on a terminal and only for runs longer than a second."""

    def __init__(self, label: str):
        self.label, self.bar, self.t0 = label, None, time.perf_counter()

    def __call__(self, done: int, total: int) -> None:
        if self.bar is None:
            if not sys.stderr.isatty() or time.perf_counter() - self.t0 < 1.0:
                return
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=self.label, unit="step", leave=False, file=sys.stderr)
            self.bar.update(done)
            return
        self.bar.update(done - self.bar.n)
        if done >= total:
            self.bar.close()


def _number(kind: str, ok, expected: str):
    """An argparse type: a float for which ``ok(value)`` holds, else a one-line error saying ``expected``."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{kind} must be a number, got {text!r}") from None
        if not ok(value):
            raise argparse.ArgumentTypeError(f"{kind} must be {expected}, got {text}")
        return value

    return parse


def _positive(kind: str):
    return _number(kind, lambda x: bool(np.isfinite(x) and x > 0), "> 0")


def _finite(kind: str):
    return _number(kind, lambda x: bool(np.isfinite(x)), "finite")


def _count(kind: str, minimum: int):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{kind} must be an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{kind} must be ≥ {minimum}, got {value}")
        return value

    return parse


def _theta(text: str):
    if text == "auto":
        return "auto"
    try:
        values = [float(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"theta must be 'auto' or numbers > 0 (comma-separated), got {text!r}") from None
    if any(not (np.isfinite(v) and v > 0) for v in values):
        raise argparse.ArgumentTypeError(f"theta must be > 0 (or 'auto'), got {text}")
    return values[0] if len(values) == 1 else values


def prepare_out(path: str) -> Path:
    """Create the output folder and check it is writable, before any work is done.

    Raises:
        InvalidParameterError: the path is a file, or the folder cannot be created or written.
    """
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise InvalidParameterError(f"--out {path!r} is a file; expected a folder (it is created if missing)")
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".pinrobust-write-check-"):
            pass
    except OSError as err:
        raise InvalidParameterError(f"--out {path!r} cannot be written ({err.strerror or err}); expected a writable folder") from err
    return out


def write_atomic(path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder: a reader never sees half a file."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    umask = os.umask(0)
    os.umask(umask)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; the file gets the mode a plain write would give
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def build_simulation(args: argparse.Namespace) -> dict:
    """The objects ``pinrobust simulate`` runs, from its arguments (shared with tests)."""
    robot = load_robot(args.robot, locked_joints=args.lock or ())
    if args.payload:
        robot = add_payload(robot, args.payload_frame, args.payload)
    lo, hi = args.scale
    plant = robot if args.exact else perturb_inertia(robot, scale=(lo, hi), seed=args.seed,
                                                     payload_scale=(lo, hi) if args.payload else None)
    declared = tuple(args.declared) if args.declared else (lo, hi)
    unc = declared_bounds(robot, declared, args.phi, payload=bool(args.payload))
    ref = Sinusoid(center=robot.coordinates_from_q(robot.q0), amplitude=args.amplitude, frequency=args.frequency)
    q0 = robot.q_from_coordinates(robot.coordinates_from_q(robot.q0) + args.offset)
    rate = args.rate if args.mode == "zoh" else 1.0 / args.dt
    if args.controller == "computed-torque":
        law = ComputedTorque(robot, args.sigma, args.omega)
        theta = None
    else:
        theta = args.theta
        if theta == "auto":
            theta = tune_theta(robot, rate, ref, unc, args.sigma, args.omega, phi=args.phi, duration=args.duration).theta
        law = RobustTracking(robot, args.sigma, args.omega, theta, unc, phi=args.phi)
    kw = dict(q0=q0, duration=args.duration, dt=args.dt, mode=args.mode, monitor_every=args.monitor_every)
    if args.mode == "zoh":
        kw["control_rate"] = args.rate
    return dict(robot=robot, plant=plant, uncertainty=unc, reference=ref, law=law, theta=theta, simulate_kwargs=kw)


def _check_extras(plot: bool = False, viz: bool = False) -> None:
    """Refuse, before any work, an option whose optional dependency is not installed."""
    import importlib.util

    for wanted, module, extra in ((plot, "matplotlib", "plot"), (viz, "meshcat", "viz")):
        if wanted and importlib.util.find_spec(module) is None:
            raise InvalidParameterError(
                f"this option needs {module}, which is not installed; in this checkout: pip install -e \".[{extra}]\""
            )


def _cmd_simulate(args: argparse.Namespace) -> int:
    import json

    if args.mode == "zoh" and args.rate is None:
        raise InvalidParameterError("--mode zoh needs --rate [Hz]")
    if (args.plot or args.html) and not args.out:
        raise InvalidParameterError("--plot and --html write files: give --out DIR")
    _check_extras(plot=args.plot, viz=args.html or args.meshcat)
    out = prepare_out(args.out) if args.out else None  # checked before the run, so no result is lost
    built = build_simulation(args)
    res = simulate(built["plant"], built["law"], built["reference"], progress=_Progress("simulate"),
                   **built["simulate_kwargs"])
    summary = res.summary()
    text = json.dumps(summary, indent=2, allow_nan=False)
    if out:
        write_atomic(out / "summary.json", text + "\n")
    if args.json:
        print(text)
    else:
        print(f"{built['robot'].name}: {summary['controller']}")
        print(f"plant: {res.plant}, {summary['mode']}, dt = {res.dt:g} s, control period {res.control_period:g} s")
        for key in ("max_error", "ultimate_error", "ultimate_bound", "max_ratio", "bound_held", "assumptions_held",
                    "max_gain_step", "verdict", "stopped"):
            print(f"  {key:<18} {summary[key]}")
    if args.plot:
        from .plots import plot_summary

        plot_summary(res, out / "summary.png")
        print(f"wrote {out / 'summary.png'}")
    if args.html:
        from .viz import export_html

        export_html(res, built["plant"], out / "playback.html", reference=built["reference"])
        print(f"wrote {out / 'playback.html'}")
    if args.meshcat:
        from .viz import play, viewer

        vis = viewer()
        print(f"meshcat viewer: {vis.url()}")
        interactive = sys.stdin.isatty()
        if interactive:
            input("open it in a browser, then press Enter to play ")
        play(res, built["plant"].robot if hasattr(built["plant"], "robot") else built["plant"],
             reference=built["reference"], speed=args.speed, vis=vis)
        if interactive:
            input("press Enter to close the viewer ")
    return 0


def _cmd_tune(args: argparse.Namespace) -> int:
    robot = load_robot(args.robot, locked_joints=args.lock or ())
    unc = declared_bounds(robot, tuple(args.scale), args.phi)
    ref = Sinusoid(center=robot.coordinates_from_q(robot.q0), amplitude=args.amplitude, frequency=args.frequency)
    tune = tune_theta(robot, args.rate, ref, unc, args.sigma, args.omega, phi=args.phi, duration=args.duration)
    print(f"{robot.name}: control rate {args.rate:g} Hz (h = {1e3 / args.rate:g} ms), declared r0 = {unc.r0:.3g}, "
          f"phi = {args.phi}")
    print(f"  theta per joint            {np.array2string(tune.theta, precision=4)}")
    print(f"  predicted gain × h         {tune.gain_step:.3g} (safe limit {SAFE_GAIN_STEP})")
    print(f"  guaranteed δ_H (2.23)      {tune.delta_h:.4g}")
    print(f"  per-joint ultimate bounds  {np.array2string(tune.component_ultimate, precision=4)}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="pinrobust",
        description="Ha–Gilbert robust tracking on Pinocchio dynamics. With no command: the demo.",
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    demo = sub.add_parser("demo", help="perturbed UR5: achieved error vs guaranteed bound, robust vs computed torque")
    demo.add_argument("--robot", default="ur5", help="robot name or URDF path (default ur5)")
    demo.add_argument("--lo", type=_positive("lo"), default=0.8, help="lowest inertia factor of the true plant (default 0.8)")
    demo.add_argument("--hi", type=_positive("hi"), default=1.4, help="highest inertia factor (default 1.4)")
    demo.add_argument("--seed", type=_count("seed", 0), default=0, help="seed of the true plant (default 0)")
    demo.add_argument("--duration", type=_positive("duration"), default=3.0, help="simulated time [s] (default 3)")
    demo.add_argument("--dt", type=_positive("dt"), default=2e-4, help="RK4 step [s] (default 2e-4)")
    demo.set_defaults(func=_cmd_demo)
    robots = sub.add_parser("robots", help="list loadable robot names")
    robots.set_defaults(func=_cmd_robots)
    sim = sub.add_parser("simulate", help="simulate a perturbed robot under the robust law (or computed torque)")
    sim.add_argument("--robot", default="ur5", help="robot name or URDF path (default ur5)")
    sim.add_argument("--lock", nargs="*", metavar="JOINT", help="joints to lock at the reference posture")
    sim.add_argument("--scale", nargs=2, type=_positive("scale"), default=(0.8, 1.2), metavar=("LO", "HI"),
                     help="range of the true plant's per-body inertia factors (default 0.8 1.2)")
    sim.add_argument("--declared", nargs=2, type=_positive("declared"), metavar=("LO", "HI"),
                     help="declared uncertainty range (default: --scale)")
    sim.add_argument("--exact", action="store_true", help="simulate the nominal model itself (no model error)")
    sim.add_argument("--payload", type=_positive("payload"), help="nominal payload mass [kg] at --payload-frame")
    sim.add_argument("--payload-frame", default="tool0", help="frame of the payload (default tool0)")
    sim.add_argument("--seed", type=_count("seed", 0), default=0, help="seed of the true plant (default 0)")
    sim.add_argument("--amplitude", type=_finite("amplitude"), default=0.3, help="sinusoid amplitude [rad] (default 0.3)")
    sim.add_argument("--frequency", type=_finite("frequency"), default=0.3, help="sinusoid frequency [Hz] (default 0.3)")
    sim.add_argument("--offset", type=_finite("offset"), default=0.05, help="initial offset from the reference [rad]")
    sim.add_argument("--controller", choices=("robust", "computed-torque"), default="robust")
    sim.add_argument("--sigma", type=_finite("sigma"), default=-4.0, help="σ < 0, real part of the poles [1/s] (default −4)")
    sim.add_argument("--omega", type=_positive("omega"), default=4.0, help="ω > 0, imaginary part of the poles [rad/s] (default 4)")
    sim.add_argument("--theta", type=_theta, default="auto",
                     help="θ > 0 (scalar, comma-separated per joint, or 'auto' = tune_theta for the rate)")
    sim.add_argument("--phi", choices=("identity", "cholesky"), default="cholesky",
                     help="Φ (default cholesky: proven bounds; identity: bounds estimated from sampled plants)")
    sim.add_argument("--mode", choices=("continuous", "zoh"), default="continuous",
                     help="controller at every RK4 stage, or zero-order hold at --rate")
    sim.add_argument("--rate", type=_positive("rate"), help="control rate [Hz] for --mode zoh")
    sim.add_argument("--dt", type=_positive("dt"), default=2e-4, help="integration step [s] (default 2e-4)")
    sim.add_argument("--duration", type=_positive("duration"), default=3.0, help="simulated time [s] (default 3)")
    sim.add_argument("--monitor-every", type=_count("monitor-every", 0), default=5,
                     help="assumption monitor period [steps] (0: off, and the verdict is 'unchecked')")
    sim.add_argument("--out", help="output folder (summary.json, summary.png, playback.html)")
    sim.add_argument("--plot", action="store_true", help="write summary.png (needs matplotlib)")
    sim.add_argument("--html", action="store_true", help="write playback.html, a static meshcat animation")
    sim.add_argument("--meshcat", action="store_true", help="play the run in a meshcat viewer (browser)")
    sim.add_argument("--speed", type=_positive("speed"), default=1.0, help="meshcat playback speed (1 = real time)")
    sim.add_argument("--json", action="store_true", help="print the summary as JSON")
    sim.set_defaults(func=_cmd_simulate)
    tune = sub.add_parser("tune", help="suggest θ for a control rate (spec §8) and the bound it guarantees")
    tune.add_argument("--robot", default="ur5", help="robot name or URDF path (default ur5)")
    tune.add_argument("--lock", nargs="*", metavar="JOINT", help="joints to lock")
    tune.add_argument("--rate", type=_positive("rate"), required=True, help="control rate [Hz]")
    tune.add_argument("--scale", nargs=2, type=_positive("scale"), default=(0.8, 1.2), metavar=("LO", "HI"),
                      help="declared per-body inertia factor range (default 0.8 1.2)")
    tune.add_argument("--sigma", type=_finite("sigma"), default=-4.0, help="σ < 0 [1/s]")
    tune.add_argument("--omega", type=_positive("omega"), default=4.0, help="ω > 0 [rad/s]")
    tune.add_argument("--phi", choices=("identity", "cholesky"), default="cholesky")
    tune.add_argument("--amplitude", type=_finite("amplitude"), default=0.3, help="reference sinusoid amplitude [rad]")
    tune.add_argument("--frequency", type=_finite("frequency"), default=0.3, help="reference sinusoid frequency [Hz]")
    tune.add_argument("--duration", type=_positive("duration"), default=3.0, help="time span sampled [s]")
    tune.set_defaults(func=_cmd_tune)
    bench = sub.add_parser("bench", help="control-step and simulation benchmarks (ratios to bare Pinocchio calls)")
    bench.add_argument("--quick", action="store_true", help="smoke run: fewer rounds, noisier numbers")
    bench.add_argument("--out", default="bench/results", help="results folder (default bench/results)")
    bench.set_defaults(func=_cmd_bench)
    compare = sub.add_parser("compare", help="PD, computed torque, sliding mode, high gain and Ha–Gilbert side by side")
    compare.add_argument("--quick", action="store_true", help="reduced grid (UR5, exact and ±30 %%, continuous and 1 kHz)")
    compare.add_argument("--duration", type=_positive("duration"), default=3.0, help="simulated time per run [s] (default 3)")
    compare.add_argument("--out", default="bench/results", help="results folder (default bench/results)")
    compare.set_defaults(func=_cmd_compare)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of the ``pinrobust`` console script; returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help (0) or a one-line argument error (2)
        return int(exc.code or 0)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    if args.command is None:
        args = parser.parse_args(["demo"])
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("default", PinrobustWarning)  # show ours once; third parties' stay as they are
            return int(args.func(args))
    except PinrobustError as err:
        print(f"pinrobust: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:  # the environment (a file, a socket), not the input: still one line, no traceback
        print(f"pinrobust: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
