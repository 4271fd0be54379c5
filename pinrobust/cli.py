"""Command-line tool ``pinrobust`` (also ``python -m pinrobust``).

With no arguments it runs the demo: a perturbed UR5 following a sinusoid under
the robust law and under computed torque, with the achieved error printed
against the guaranteed bound.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import sys
import warnings
from typing import Optional, Sequence, TextIO

import numpy as np

from .controllers import SAFE_GAIN_STEP
from .exceptions import InvalidParameterError, PinrobustError, PinrobustWarning
from .references import Sinusoid
from .robot import load_robot, robot_catalog
from .simulation import SimulationResult, simulate
from .studies import Demo, build_single_run, run_benchmarks, run_comparison
from .studies.output import Progress, fresh_out, prepare_out, write_atomic
from .simulation.stepping import urdf_effort_limits
from .tuning import SAMPLED_SIGMAS, tune_sampled, tune_theta
from .uncertainty import declared_bounds

__all__ = ["main", "run_demo"]

logger = logging.getLogger(__name__)


def run_demo(
    robot_name: str = "ur5",
    scale: tuple[float, float] = (0.8, 1.4),
    seed: int = 0,
    duration: float = 3.0,
    dt: float = 2e-4,
    zoh_rate: Optional[float] = 1000.0,
    out: Optional[TextIO] = None,
    certify: bool = True,
) -> dict[str, SimulationResult]:
    """Simulate a perturbed robot under the robust law and computed torque; print a table.

    The runs and their text are :class:`pinrobust.studies.Demo`'s; this prints them.

    Args:
        robot_name: Robot to load.
        scale: Range of the per-body inertia factors, both of the true plant and of
            the declared (proven) uncertainty set.
        seed: Seed of the true plant.
        duration: Simulated time [s].
        dt: RK4 step [s] of the continuous-mode run.
        zoh_rate: Control rate [Hz] of the zero-order-hold runs (None: skip).
        out: Stream the table is written to (default: ``sys.stdout`` at the time of the call).
        certify: Also run the sampled-data law at ``zoh_rate`` with its certificate proven first (about 10 s at
            1 kHz).

    Returns:
        The results by label.
    """
    out = sys.stdout if out is None else out
    demo = Demo.build(robot_name, scale, seed)
    print(demo.header(duration), file=out)
    done = demo.run(duration, dt, zoh_rate, certify=certify)
    print(done.table(), file=out)
    return done.runs


def _cmd_demo(args: argparse.Namespace) -> int:
    run_demo(args.robot, tuple(args.scale), args.seed, args.duration, args.dt, certify=not args.no_certificate)
    return 0


def _cmd_robots(args: argparse.Namespace) -> int:
    entries = robot_catalog()
    for e in entries:
        if e.loads:
            print(f"{e.name:<28} {e.source}")
        elif args.all:
            print(f"{e.name:<28} {e.source:<20} left out, {e.kind}: {e.reason}")
    print(_robots_total(entries, args.all))
    return 0


def _robots_total(entries, listed_all: bool) -> str:
    """``31 robots load as fixed-base arms; 42 left out: 40 floating base, ...`` (the last line of ``robots``)."""
    loads = sum(e.loads for e in entries)
    kinds: dict[str, int] = {}
    for e in entries:
        if not e.loads:
            kinds[e.kind] = kinds.get(e.kind, 0) + 1
    text = f"{loads} robots load as fixed-base arms"
    if kinds:
        parts = ", ".join(f"{k} {kind}" for kind, k in sorted(kinds.items(), key=lambda kv: (-kv[1], kv[0])))
        text += f"; {sum(kinds.values())} left out: {parts}"
        text += (" (listed above with the reason)" if listed_all
                 else " (`pinrobust robots --all` lists them with the reason)")
    return text


def _cmd_compare(args: argparse.Namespace) -> int:
    out = prepare_out(args.out or fresh_out("compare"))  # checked before the runs
    run_comparison(out, quick=args.quick, duration=args.duration, progress=True)
    print(f"results in {out}")
    return 0


def _identification_robot(args: argparse.Namespace):
    """``--robot`` as given (a name or URDF path), or loaded with ``--lock``'s joints locked (e.g. a gripper's)."""
    return load_robot(args.robot, locked_joints=args.lock) if args.lock else args.robot


def _cmd_excite(args: argparse.Namespace) -> int:
    from .studies.identification import run_excitation

    out = prepare_out(args.out or fresh_out("excite"))
    run = run_excitation(_identification_robot(args), out, duration=args.duration, harmonics=args.harmonics,
                         base_frequency=args.base_frequency, seed=args.seed, simulate_plant=args.simulate,
                         plant_seed=args.plant_seed, note=lambda m: print(m, file=sys.stderr, flush=True),
                         effort_noise_fraction=args.effort_noise)
    print(json.dumps(run.to_json(), indent=2, allow_nan=False) if args.json else run.text())
    return 0


def _cmd_identify(args: argparse.Namespace) -> int:
    from .studies.identification import run_identification

    run = run_identification(args.log, _identification_robot(args), lambda: prepare_out(args.out or fresh_out("identify")),
                             confidence=args.confidence, cutoff=args.cutoff, min_speed=args.min_speed,
                             topic=args.topic, drop_nan=args.drop_nan, disturbance=args.disturbance, rate=args.rate,
                             note=lambda m: print(m, file=sys.stderr, flush=True), tube_width=args.tube)
    print(json.dumps(run.to_json(), indent=2, allow_nan=False) if args.json else run.text())
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    out = prepare_out(args.out or fresh_out("bench"))
    run_benchmarks(out, quick=args.quick, log=lambda m: print(m, flush=True))
    print(f"results in {out} (results.md, results.json)")
    return 0


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``pinrobust: error: ...``) and exit code 2."""

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(2, f"pinrobust: error: {message} (see --help)\n")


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
    return _number(kind, lambda x: bool(np.isfinite(x) and x > 0), "a finite number > 0")


def _nonnegative(kind: str):
    return _number(kind, lambda x: bool(np.isfinite(x) and x >= 0), "a finite number ≥ 0")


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


def simulate_defaults(args: argparse.Namespace) -> dict:
    """The choices ``pinrobust simulate`` makes when they are not given: the controller (the sampled-data law for a
    zero-order-hold loop, the report's law otherwise), whether to prove its certificate (yes for the sampled law in
    joint space with Φ = Cholesky, which it covers), and where the reference and the run start (for the sampled law:
    a reference at rest, phase π/2, and the run at rest on it, a start its certificate admits)."""
    controller = args.controller or ("sampled" if args.mode == "zoh" else "robust")
    sampled = controller == "sampled"
    coverable = sampled and not args.track and args.phi == "cholesky"
    certify = ("auto" if coverable else False) if args.certify is None else args.certify
    exact_measurements = not (args.velocity_noise or args.position_noise)
    return dict(
        controller=controller,
        certify=certify,
        per_joint=("auto" if certify and exact_measurements else False) if args.per_joint is None else args.per_joint,
        phase=(math.pi / 2 if sampled and not args.track else 0.0) if args.phase is None else args.phase,
        offset=(0.0 if sampled else 0.05) if args.offset is None else args.offset,
    )


def build_simulation(args: argparse.Namespace) -> dict:
    """The objects ``pinrobust simulate`` runs, from its arguments (shared with tests)."""
    return build_single_run(
        args.robot, lock=args.lock or (), payload=args.payload, payload_frame=args.payload_frame,
        scale=args.scale, declared=args.declared, exact=args.exact, seed=args.seed, amplitude=args.amplitude,
        frequency=args.frequency, track=args.track, radius=args.radius, sigma=args.sigma,
        omega=args.omega, theta=args.theta, phi=args.phi, mode=args.mode, rate=args.rate, dt=args.dt,
        duration=args.duration, monitor_every=args.monitor_every, layer=args.layer, velocity_noise=args.velocity_noise,
        position_noise=args.position_noise, **simulate_defaults(args),
    )


def _check_extras(plot: bool = False, viz: bool = False, mujoco: bool = False) -> None:
    """Refuse, before any work, an option whose optional dependency is not installed."""
    import importlib.util

    for wanted, module, extra in ((plot, "matplotlib", "plot"), (viz, "meshcat", "viz"), (viz, "trimesh", "viz"),
                                  (mujoco, "mujoco", "mujoco")):
        if wanted and importlib.util.find_spec(module) is None:
            raise InvalidParameterError(
                f"this option needs {module}, which is not installed; in this checkout: pip install -e \".[{extra}]\""
            )


def _cmd_simulate(args: argparse.Namespace) -> int:
    if args.mode == "zoh" and args.rate is None:
        raise InvalidParameterError("--mode zoh needs --rate [Hz]")
    if args.phase is not None and args.track:
        raise InvalidParameterError("--phase is the joint sinusoid's; --track follows a circle, which starts at its "
                                    "frame's position")
    if (args.plot or args.html) and not args.out:
        raise InvalidParameterError("--plot and --html write files: give --out DIR")
    if args.meshcat and not sys.stdin.isatty():
        raise InvalidParameterError(
            "--meshcat keeps a live viewer open until you press Enter, which needs an interactive terminal "
            "(stdin is not a TTY); write a playback file instead: --html --out DIR"
        )
    _check_extras(plot=args.plot, viz=args.html or args.meshcat, mujoco=args.plant_engine == "mujoco")
    out = prepare_out(args.out) if args.out else None  # checked before the run, so no result is lost
    built = build_simulation(args)
    res = simulate(built["plant"], built["law"], built["reference"], progress=Progress("simulate"),
                   plant_engine=args.plant_engine, **built["simulate_kwargs"])
    summary = res.summary()
    text = json.dumps(summary, indent=2, allow_nan=False)
    note = (lambda m: print(m, file=sys.stderr)) if args.json else print  # --json: stdout is JSON only
    if out:
        write_atomic(out / "summary.json", text + "\n")
    if args.json:
        print(text)
    else:
        _print_summary(built["robot"], res, summary)
    if args.plot:
        from .plots import plot_summary

        plot_summary(res, out / "summary.png")
        note(f"wrote {out / 'summary.png'}")
    if args.html:
        from .viz import export_html

        export_html(res, built["plant"], out / "playback.html", reference=built["reference"], speed=args.speed)
        note(f"wrote {out / 'playback.html'}")
    if args.meshcat:
        _play_meshcat(res, built, args.speed)
    return 0


def _print_summary(robot, res: SimulationResult, summary: dict) -> None:
    print(f"{robot.name}: {summary['controller']}")
    print(f"plant: {res.plant}, {summary['mode']}, dt = {res.dt:g} s, control period {res.control_period:g} s")
    no_bound = summary["ultimate_bound"] is None  # no guarantee to hold (computed torque, an uncertified law)
    keys = ["max_error", "ultimate_error", "ultimate_bound", "max_ratio", "bound_held", "assumptions_held",
            "max_gain_step", "verdict", "stopped"]
    if summary.get("max_joint_bound") is not None:  # the sampled law's certificate: its largest per-joint b_i∞ too
        keys.insert(3, "max_joint_bound")
    for key in keys:
        value = "— (no bound to hold)" if key == "bound_held" and no_bound else summary[key]
        print(f"  {key:<18} {value}")
    if summary["max_velocity_noise"]:  # the law was fed q̇ + n (--velocity-noise)
        print(f"  {'max_velocity_noise':<18} {summary['max_velocity_noise']:.3g} rad/s")
    if summary["max_position_noise"]:  # the law was fed q + δ (--position-noise)
        print(f"  {'max_position_noise':<18} {summary['max_position_noise']:.3g} rad")
    if res.certificate is not None:  # the sampled law's: what the verdict was checked against
        print(f"  {'certificate':<18} {res.certificate.describe()}")
        tau, limits = res.torque_bound, urdf_effort_limits(robot)
        if res.per_joint is not None:  # Theorem 3 proven on top: per-joint bounds and the lower torque bound
            print(f"  {'per joint':<18} Theorem 3 (A6 proven over the tube): ultimate |e_i| ≤ "
                  f"{np.array2string(res.per_joint.ultimate, formatter={'float_kind': lambda x: f'{x:.3g}'})} rad")
        if tau is not None and limits is not None:  # a loop that would saturate there is outside the certificate
            excess = res.certificate.torque_excess(limits, tau=tau)
            print(f"  {'torque bound':<18} {np.array2string(tau, precision=1)} N·m"
                  + (f"; {excess.removeprefix('torque bound ')} (this run was not clipped; a real drive saturating "
                     f"there is outside the certificate)" if excess else ", within the URDF effort limits"))


def _play_meshcat(res: SimulationResult, built: dict, speed: float) -> None:
    """Play the run in a live meshcat viewer and keep it open until Enter or Ctrl-C (stdin is a TTY)."""
    from .viz import play

    shown = play(res, built["plant"], reference=built["reference"], speed=speed)
    print(f"meshcat viewer: {shown.url}  (the Animations panel pauses, scrubs and sets the speed)")
    try:
        input("press Enter (or Ctrl-C) to close the viewer ")
    except (KeyboardInterrupt, EOFError):
        print()
    # the meshcat server is a child process that meshcat stops when this process exits


def _cmd_tune(args: argparse.Namespace) -> int:
    if args.law == "sampled" and (args.sigma is not None or args.omega is not None):
        raise InvalidParameterError("--sigma and --omega are the continuous law's (--law continuous); the sampled law's "
                                    "tuner chooses the poles itself from --sigmas")
    if args.sigmas and args.law != "sampled":
        raise InvalidParameterError("--sigmas is the sampled law's pole search: give it with --law sampled")
    if (args.velocity_noise is not None or args.noise_torque is not None) and args.law != "sampled":
        raise InvalidParameterError("--velocity-noise and --noise-torque are the sampled law's noise budget: give them "
                                    "with --law sampled")
    if (args.velocity_noise is None) != (args.noise_torque is None):
        raise InvalidParameterError("give both --velocity-noise [rad/s] and --noise-torque [N·m] (a noise budget), or "
                                    "neither")
    if args.position_noise and args.law != "sampled":
        raise InvalidParameterError("--position-noise is a bound the sampled law's certificates are proven for: give it "
                                    "with --law sampled")
    robot = load_robot(args.robot, locked_joints=args.lock or ())
    if args.law == "sampled":
        try:
            return _tune_sampled(robot, args)
        except NotImplementedError as err:  # a robot the certificate's tube proof does not cover yet
            raise NotImplementedError(f"{err} (pinrobust tune --law continuous tunes θ of the continuous law "
                                      f"instead)") from err
    unc = declared_bounds(robot, tuple(args.scale), args.phi)
    ref = Sinusoid(center=robot.coordinates_from_q(robot.q0), amplitude=args.amplitude, frequency=args.frequency)
    sigma = -4.0 if args.sigma is None else args.sigma
    omega = 4.0 if args.omega is None else args.omega
    tune = tune_theta(robot, args.rate, ref, unc, sigma, omega, phi=args.phi, duration=args.duration)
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
    _add_demo(sub)
    robots = sub.add_parser("robots", help="list the robots that load as fixed-base arms (names for --robot)")
    robots.add_argument("--all", action="store_true",
                        help="also list the robots left out (floating base, ...) with the reason")
    robots.set_defaults(func=_cmd_robots)
    _add_simulate(sub)
    _add_tune(sub)
    _add_studies(sub)
    _add_identification(sub)
    return parser


def _add_scale(p: argparse.ArgumentParser, default: tuple[float, float], help: str) -> None:
    """``--scale LO HI``: the one spelling of an inertia-factor range, for every command."""
    p.add_argument("--scale", nargs=2, type=_positive("scale"), default=default, metavar=("LO", "HI"), help=help)


def _add_demo(sub) -> None:
    demo = sub.add_parser("demo", help="perturbed UR5: achieved error vs guaranteed bound, robust vs computed torque")
    demo.add_argument("--robot", default="ur5", help="robot name or URDF path (default ur5)")
    _add_scale(demo, (0.8, 1.4), "range of the per-body inertia factors of the true plant, also declared to the law "
                                 "(default 0.8 1.4)")
    demo.add_argument("--seed", type=_count("seed", 0), default=0, help="seed of the true plant (default 0)")
    demo.add_argument("--duration", type=_positive("duration"), default=3.0, help="simulated time [s] (default 3)")
    demo.add_argument("--dt", type=_positive("dt"), default=2e-4, help="RK4 step [s] (default 2e-4)")
    demo.add_argument("--no-certificate", action="store_true",
                      help="skip the sampled-data law's run, whose certificate takes about 10 s to prove")
    demo.set_defaults(func=_cmd_demo)


def _add_simulate(sub) -> None:
    sim = sub.add_parser("simulate", help="simulate a perturbed robot under the robust law (or computed torque)")
    sim.add_argument("--robot", default="ur5", help="robot name or URDF path (default ur5)")
    sim.add_argument("--lock", nargs="*", metavar="JOINT", help="joints to lock at the reference posture")
    _add_scale(sim, (0.8, 1.2), "range of the true plant's per-body inertia factors (default 0.8 1.2)")
    sim.add_argument("--declared", nargs=2, type=_positive("declared"), metavar=("LO", "HI"),
                     help="declared uncertainty range (default: --scale)")
    sim.add_argument("--exact", action="store_true", help="simulate the nominal model itself (no model error)")
    sim.add_argument("--payload", type=_positive("payload"), help="nominal payload mass [kg] at --payload-frame")
    sim.add_argument("--payload-frame", default="tool0", help="frame of the payload (default tool0)")
    sim.add_argument("--seed", type=_count("seed", 0), default=0, help="seed of the true plant (default 0)")
    sim.add_argument("--amplitude", type=_finite("amplitude"), default=0.3, help="sinusoid amplitude [rad] (default 0.3)")
    sim.add_argument("--frequency", type=_finite("frequency"), default=0.3, help="sinusoid frequency [Hz] (default 0.3)")
    sim.add_argument("--phase", type=_finite("phase"), default=None,
                     help="sinusoid phase [rad] (1.5708 starts the reference at rest; default: that for the sampled "
                          "law, whose certificate admits a start at rest on it, else 0)")
    sim.add_argument("--offset", type=_finite("offset"), default=None,
                     help="initial offset from the reference [rad] (the run starts at rest there; default 0 for the "
                          "sampled law, else 0.05)")
    sim.add_argument("--track", metavar="FRAME",
                     help="track this frame's position along a horizontal circle instead of a joint sinusoid "
                          "(needs 3 moving joints, e.g. --robot ur5 --lock wrist_1_joint wrist_2_joint "
                          "wrist_3_joint --track ee_link); --html/--meshcat then draw the error tube")
    sim.add_argument("--radius", type=_positive("radius"), default=0.05,
                     help="radius of the --track circle [m] (default 0.05; it turns at --frequency)")
    sim.add_argument("--controller", choices=("robust", "computed-torque", "sampled"), default=None,
                     help="robust: the report's law (the default with --mode continuous); computed-torque; sampled: the "
                          "sampled-data law for the period of --rate, whose certificate covers the zero-order-hold loop "
                          "(the default with --mode zoh)")
    sim.add_argument("--certify", action=argparse.BooleanOptionalAction, default=None,
                     help="with --controller sampled: prove its certificate first (5–10 s), so the run gets held or "
                          "violated when it admits the start (at rest on a reference at rest: --phase 1.5708 --offset 0, "
                          "the sampled law's defaults); on by default for it (joint space, Φ = Cholesky); "
                          "--no-certify skips the proof (verdict n/a)")
    sim.add_argument("--per-joint", action=argparse.BooleanOptionalAction, default=None,
                     help="with the sampled law's certificate: also prove Theorem 3's per-joint bounds on top (~15 s; "
                          "docs/sampled-data.md, per-joint bounds), which the run is then checked against and which "
                          "bound the torque; on by default with the certificate and no measurement noise")
    sim.add_argument("--layer", type=_nonnegative("layer"), default=0.0, metavar="SECONDS",
                     help="with --controller sampled: its boundary layer θ ≥ 0 [s] (default 0, the thin layer); the "
                          "torque then answers velocity noise n with M̂n/(h + θ) instead of M̂n/h, for a larger bound")
    sim.add_argument("--velocity-noise", type=_nonnegative("velocity-noise"), default=0.0, metavar="RAD_PER_S",
                     help="--mode zoh: feed the law q̇ + n with n uniform in the ball |n| ≤ this [rad/s] (seeded by "
                          "--seed); the sampled law's certificate is proven for it (default 0: exact measurements)")
    sim.add_argument("--position-noise", type=_nonnegative("position-noise"), default=0.0, metavar="RAD",
                     help="--mode zoh: feed the law q + δ with δ uniform in the ball |δ| ≤ this [rad] (an encoder's "
                          "resolution is ~1e-5 rad); the sampled law's certificate is proven for it (default 0)")
    sim.add_argument("--sigma", type=_finite("sigma"), default=-4.0, help="σ < 0, real part of the poles [1/s] (default −4)")
    sim.add_argument("--omega", type=_positive("omega"), default=4.0, help="ω > 0, imaginary part of the poles [rad/s] (default 4)")
    sim.add_argument("--theta", type=_theta, default="auto",
                     help="θ > 0 (scalar, comma-separated per joint, or 'auto' = tune_theta for the rate)")
    sim.add_argument("--phi", choices=("identity", "cholesky"), default="cholesky",
                     help="Φ (default cholesky: proven bounds; identity: bounds estimated from sampled plants)")
    sim.add_argument("--mode", choices=("continuous", "zoh"), default="continuous",
                     help="controller at every RK4 stage, or zero-order hold at --rate")
    sim.add_argument("--rate", type=_positive("rate"), help="control rate [Hz] for --mode zoh")
    sim.add_argument("--dt", type=_positive("dt"), default=None,
                     help="integration step [s] (default 2e-4; with --mode zoh the largest step ≤ 2e-4 that "
                          "divides the control period)")
    sim.add_argument("--duration", type=_positive("duration"), default=3.0, help="simulated time [s] (default 3)")
    sim.add_argument("--monitor-every", type=_count("monitor-every", 0), default=5,
                     help="assumption monitor period [steps] (0: off, and the verdict is 'unchecked')")
    sim.add_argument("--plant-engine", choices=("pinocchio", "mujoco"), default="pinocchio",
                     help="forward dynamics of the true plant: Pinocchio's ABA (default) or MuJoCo on the same URDF "
                          "(needs mujoco: pip install -e \".[mujoco]\")")
    sim.add_argument("--out", help="output folder (summary.json, summary.png, playback.html)")
    sim.add_argument("--plot", action="store_true", help="write summary.png (needs matplotlib)")
    sim.add_argument("--html", action="store_true", help="write playback.html, a static meshcat animation")
    sim.add_argument("--meshcat", action="store_true", help="play the run in a meshcat viewer (browser)")
    sim.add_argument("--speed", type=_positive("speed"), default=1.0,
                     help="playback speed of --meshcat and --html (1 = real time, 0.25 = four times slower)")
    sim.add_argument("--json", action="store_true", help="print the summary as JSON")
    sim.set_defaults(func=_cmd_simulate)


def _add_tune(sub) -> None:
    tune = sub.add_parser("tune", help="the sampled-data law's poles for a control rate, with the bound they certify within the "
                                            "effort limits (--law continuous: θ of the report's law, docs/guarantee.md)")
    tune.add_argument("--robot", default="ur5", help="robot name or URDF path (default ur5)")
    tune.add_argument("--lock", nargs="*", metavar="JOINT", help="joints to lock")
    tune.add_argument("--rate", type=_positive("rate"), required=True, help="control rate [Hz]")
    _add_scale(tune, (0.8, 1.2), "declared per-body inertia factor range (default 0.8 1.2)")
    tune.add_argument("--sigma", type=_finite("sigma"), default=None, help="--law continuous: σ < 0 [1/s] (default −4)")
    tune.add_argument("--omega", type=_positive("omega"), default=None, help="--law continuous: ω > 0 [rad/s] (default 4)")
    tune.add_argument("--phi", choices=("identity", "cholesky"), default="cholesky")
    tune.add_argument("--amplitude", type=_finite("amplitude"), default=0.3, help="reference sinusoid amplitude [rad]")
    tune.add_argument("--frequency", type=_finite("frequency"), default=0.3, help="reference sinusoid frequency [Hz]")
    tune.add_argument("--duration", type=_positive("duration"), default=3.0, help="time span sampled [s]")
    tune.add_argument("--law", choices=("continuous", "sampled"), default="sampled",
                      help="sampled (default): the poles of the sampled-data law, whose certificate covers the "
                           "zero-order-hold loop, that minimise its certified bound within the effort limits (minutes; "
                           "it chooses σ and ω itself, from --sigmas); continuous: θ of the report's law for the rate "
                           "(with --sigma, --omega; Theorem 2.1 covers it in continuous time only)")
    tune.add_argument("--sigmas", type=_finite("sigmas"), nargs="+", metavar="SIGMA",
                      help="--law sampled: the σ < 0 [1/s] to try, each with ω = |σ| (default -2 -3 -4 -6 -8 -12)")
    tune.add_argument("--velocity-noise", type=_nonnegative("velocity-noise"), metavar="RAD_PER_S",
                      help="--law sampled, with --noise-torque: a bound on the velocity measurement error [rad/s]; the "
                           "tuner then picks per σ the smallest boundary layer θ whose torque answer fits the budget")
    tune.add_argument("--noise-torque", type=_positive("noise-torque"), metavar="NM",
                      help="--law sampled: the budget [N·m] on any joint's torque answer to --velocity-noise")
    tune.add_argument("--position-noise", type=_nonnegative("position-noise"), default=0.0, metavar="RAD",
                      help="--law sampled: a bound on the position measurement error [rad] every certificate is proven "
                           "for (default 0: exact positions)")
    tune.add_argument("--per-joint", action="store_true",
                      help="--law sampled, exact measurements: also prove Theorem 3's per-joint bounds for every "
                           "certified design (15–50 s each) and rank and check the torque on them")
    tune.set_defaults(func=_cmd_tune)


def _tune_sampled(robot, args: argparse.Namespace) -> int:
    """``pinrobust tune --law sampled``: the poles of the sampled-data law for the rate (:func:`tune_sampled`)."""
    if args.phi != "cholesky":
        raise InvalidParameterError(f"--law sampled: the certificate is for Φ = Cholesky, got --phi {args.phi}")
    unc = declared_bounds(robot, tuple(args.scale), "cholesky")
    # phase π/2: the reference starts at rest (the certificate admits a start at rest on it)
    ref = Sinusoid(center=robot.coordinates_from_q(robot.q0), amplitude=args.amplitude, frequency=args.frequency,
                   phase=math.pi / 2)
    print(f"{robot.name}: sampled-data law at {args.rate:g} Hz (h = {1e3 / args.rate:g} ms), declared r0 = {unc.r0:.3g} "
          f"(one-sided {unc.mass_interval[0]:.3g}, {unc.mass_interval[1]:.3g}); certificates proven per design "
          f"(5–10 s each):", flush=True)
    tune = tune_sampled(robot, args.rate, ref, unc, sigmas=args.sigmas or SAMPLED_SIGMAS,
                        log=lambda line: print(line, flush=True), velocity_noise=args.velocity_noise,
                        noise_torque=args.noise_torque, position_noise=args.position_noise, per_joint=args.per_joint)
    cert = tune.certificate
    print(f"chosen poles σ ± jω = {tune.sigma:g} ± {tune.omega:g}j"
          + (f", boundary layer θ = {tune.theta * 1e3:.3g} ms (--layer {tune.theta:.3g})" if tune.theta else "")
          + (f", design radius r0 = {tune.r0:.3g} (declared {unc.r0:.3g}: the saturated steps' margin needed more)"
             if tune.r0 is not None else ""))
    print(f"  certified ultimate |e_i|   {np.array2string(cert.ultimate, precision=4)} rad")
    pj = tune.law.per_joint
    tau = cert.torque_bound() if pj is None else pj.run_torque_bound(pj.start_Z(0.0))
    if pj is not None:
        print(f"  per joint (Theorem 3)      {np.array2string(pj.ultimate, precision=4)} rad")
    print(f"  torque bound               {np.array2string(tau, precision=1)} N·m "
          f"(effort limits {np.array2string(robot.model.effortLimit, precision=1)})"
          + (", Theorem 3's from rest on the reference" if pj is not None else ""))
    if args.velocity_noise is not None:
        print(f"  torque answer to {args.velocity_noise:g} rad/s of velocity noise "
              f"{np.array2string(cert.noise_torque_gain() * args.velocity_noise, precision=1)} N·m "
              f"(budget {args.noise_torque:g} N·m)")
    return 0


def _add_studies(sub) -> None:
    bench = sub.add_parser("bench", help="control-step and simulation benchmarks (ratios to bare Pinocchio calls)")
    bench.add_argument("--quick", action="store_true", help="smoke run: fewer rounds, noisier numbers")
    bench.add_argument("--out", help="results folder (default: a new ./pinrobust-bench-<date>-<time>; "
                                      "the checkout's tables: --out bench/results)")
    bench.set_defaults(func=_cmd_bench)
    compare = sub.add_parser("compare", help="PD, computed torque, sliding mode, high gain, Ha–Gilbert and (ZOH) the sampled-data law side by side")
    compare.add_argument("--quick", action="store_true", help="reduced grid (UR5, exact and ±30 %%, continuous and 1 kHz)")
    compare.add_argument("--duration", type=_positive("duration"), default=3.0, help="simulated time per run [s] (default 3)")
    compare.add_argument("--out", help="results folder (default: a new ./pinrobust-compare-<date>-<time>; "
                                        "the checkout's tables: --out bench/results)")
    compare.set_defaults(func=_cmd_compare)


def _disturbance(text: str):
    if text == "residual":
        return text
    return _number("disturbance", lambda x: bool(np.isfinite(x) and x >= 0), "≥ 0 [N·m] or 'residual'")(text)


def _add_identification(sub) -> None:
    excite = sub.add_parser("excite", help="design an excitation trajectory for identification (and, with "
                                           "--simulate, a simulated log of a perturbed plant)")
    excite.add_argument("--robot", required=True, help="robot name or URDF path")
    excite.add_argument("--lock", nargs="*", metavar="JOINT",
                        help="joints to lock at the robot's reference posture q0, e.g. a gripper's (--robot panda --lock "
                             "panda_finger_joint1 panda_finger_joint2); pass the same to identify")
    excite.add_argument("--out", help="output folder (excitation.npz; with --simulate log.csv, true_plant.urdf, "
                                      "true_plant.json; default: a new ./pinrobust-excite-<date>-<time>)")
    excite.add_argument("--duration", type=_positive("duration"), default=60.0,
                        help="log length [s], rounded down to whole periods (default 60)")
    excite.add_argument("--harmonics", type=_count("harmonics", 2), default=5,
                        help="harmonics of the Fourier series (default 5)")
    excite.add_argument("--base-frequency", type=_positive("base-frequency"), default=0.1,
                        help="fundamental frequency [Hz]; the period is its inverse (default 0.1)")
    excite.add_argument("--seed", type=_count("seed", 0), default=0, help="seed of the optimiser's random starts")
    excite.add_argument("--simulate", action="store_true",
                        help="also log a perturbed plant (masses, inertias ×[0.8, 1.2], CoM ±1 cm, friction) "
                             "following it at 1000 Hz with realistic sensor noise, and write that plant")
    excite.add_argument("--effort-noise", type=_nonnegative("effort-noise"),
                        default=0.002, help="std of the simulated effort noise, a fraction of each joint's effort "
                                            "limit (default 0.002: torque from motor currents; 0.0005 for joint "
                                            "torque sensors, e.g. the Panda)")
    excite.add_argument("--plant-seed", type=_count("plant-seed", 0), default=0,
                        help="seed of the simulated plant and its sensor noise (default 0)")
    excite.add_argument("--json", action="store_true", help="print the design as JSON (progress stays on stderr)")
    excite.set_defaults(func=_cmd_excite)

    ident = sub.add_parser("identify", help="identify a robot from a joint log: a measured uncertainty set and the "
                                            "guarantee it gives, vs the a-priori ×[0.8, 1.4] set")
    ident.add_argument("log", help="joint log: .csv, .npz, or a ROS 2 bag (folder, .mcap or .db3)")
    ident.add_argument("--robot", required=True, help="nominal robot name or URDF path (the log's joints)")
    ident.add_argument("--lock", nargs="*", metavar="JOINT",
                       help="joints to lock at the robot's reference posture q0 (the log need not have them), as "
                            "for excite")
    ident.add_argument("--out", help="output folder (identified.urdf, identification.json, summary.txt; "
                                     "default: a new ./pinrobust-identify-<date>-<time>)")
    ident.add_argument("--confidence", type=_finite("confidence"), default=0.95,
                       help="probability that the set holds the true parameters, in (0, 1) (default 0.95)")
    ident.add_argument("--cutoff", type=_positive("cutoff"), default=10.0,
                       help="low-pass cut-off of q, q̇ [Hz] (default 10)")
    ident.add_argument("--min-speed", type=_nonnegative("min-speed"),
                       default=0.05, help="drop joint equations with |q̇| below this [rad/s] (default 0.05)")
    ident.add_argument("--topic", help="the bag's sensor_msgs/JointState topic (default: its only one)")
    ident.add_argument("--drop-nan", action="store_true", help="drop samples with NaN entries instead of refusing")
    ident.add_argument("--disturbance", type=_disturbance, default=0.0,
                       help="bound d [N·m] on torques no parameter explains, or 'residual' (the residuals' "
                            "confidence quantile; conservative); default 0")
    ident.add_argument("--rate", type=_positive("rate"), default=1000.0,
                       help="control rate [Hz] of the guarantee (default 1000)")
    ident.add_argument("--tube", type=_nonnegative("tube"), default=0.1,
                       help="half-width [rad] of the tube around the reference to prove r0 over (about 30 s on "
                            "the UR5; a light-wristed arm needs a narrower one, e.g. 0.04 on the Panda, about 2 minutes); "
                            "0 skips it (default 0.1)")
    ident.add_argument("--json", action="store_true", help="print only the JSON (progress stays on stderr)")
    ident.set_defaults(func=_cmd_identify)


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
    except NotImplementedError as err:  # a robot or set the library does not cover yet (e.g. the tube proof's)
        print(f"pinrobust: error: not implemented yet: {err}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader left (`pinrobust robots | head`): stop quietly, as `cat` does
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit's flush
        return 1
    except OSError as err:  # the environment (a file, a socket), not the input: still one line, no traceback
        print(f"pinrobust: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
