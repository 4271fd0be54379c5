"""Benchmarks of the control step and the closed-loop simulation (run by ``bench/`` and ``pinrobust bench``).

Machines here are shared and noisy, so every number is reported as a *ratio*
to a reference measured side by side in the same process: the bare Pinocchio
pair a naive computed-torque step needs, ``pin.crba`` + ``pin.nonLinearEffects``,
for the same robot and states. Methods are timed in interleaved rounds (each
round times every method on the same states), and each per-step cost is the
median over rounds of a block's mean; latency percentiles come from per-call
``perf_counter_ns`` stamps with the garbage collector disabled (stated in the
output).

Speed is never asserted in tests; this module only measures (:func:`measure_all` runs every
benchmark, :func:`bench_scale` the step at scale: generated chains of 3 to 64 joints and branched
trees); :mod:`pinrobust.studies.benchmark_report` writes the tables.
"""

from __future__ import annotations

import gc
import platform
import time
import tracemalloc
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

import numpy as np
import pinocchio as pin

from ..controllers import ComputedTorque, RobustTracking, SampledRobustTracking
from ..phi import Cholesky, as_phi
from ..references import Sinusoid
from ..robot import Robot, branched_tree, load_robot, serial_chain
from ..simulation import simulate
from ..uncertainty import Uncertainty

__all__ = ["measure_all", "bench_step", "bench_frame_step", "bench_latency", "bench_memory", "bench_simulation",
           "ROBOTS", "bench_scale", "bench_scale_robot", "scale_robots", "scale_columns", "SCALE_CHAINS", "SCALE_BRANCHED"]

#: The robots benchmarked: a 6-joint arm, a 7-joint arm, and a 19-joint fixed-base model.
ROBOTS = {
    "ur5": dict(),
    "panda": dict(locked_joints=["panda_finger_joint1", "panda_finger_joint2"]),
    "baxter": dict(),
}


@dataclass
class _States:
    q: list
    v: list
    yd: list
    yd_dot: list
    yd_ddot: list

    @classmethod
    def random(cls, robot: Robot, n: int, seed: int = 0) -> "_States":
        rng = np.random.default_rng(seed)
        out = cls([], [], [], [], [])
        for _ in range(n):
            q = pin.randomConfiguration(robot.model, -np.pi * np.ones(robot.nq), np.pi * np.ones(robot.nq))
            out.q.append(np.ascontiguousarray(q))
            out.v.append(rng.normal(0, 0.5, robot.nv))
            out.yd.append(robot.coordinates_from_q(q) + rng.normal(0, 1e-2, robot.nv))
            out.yd_dot.append(rng.normal(0, 0.5, robot.nv))
            out.yd_ddot.append(rng.normal(0, 1.0, robot.nv))
        return out


def _machine() -> dict:
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import os

    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "pinocchio": pin.__version__,
        "numpy": np.__version__,
        "platform": platform.platform(),
    }


def _naive_computed_torque(robot: Robot, sigma: float, omega: float) -> Callable:
    model, data = robot.model, robot.create_data()
    a, b = -(sigma**2 + omega**2), 2 * sigma

    def step(q, v, yd, yd_dot, yd_ddot):
        M = pin.crba(model, data, q)
        N = pin.nonLinearEffects(model, data, q, v)
        e = yd - q
        ed = yd_dot - v
        U = yd_ddot - (a * e + b * ed)
        return N + M @ U

    return step


def _mujoco_computed_torque(robot: Robot, sigma: float, omega: float):
    """Computed torque on the same URDF in MuJoCo (``mj_inverse``), or ``None`` if unavailable.

    The model is MuJoCo's import of the URDF, its own inertias included
    (:func:`pinrobust.simulation.mujoco_plant.load_mujoco_model`).
    """
    from ..exceptions import PinrobustError
    from ..simulation.mujoco_plant import import_mujoco, load_mujoco_model

    try:
        mujoco = import_mujoco("the MuJoCo peer of the benchmark", "bench")
        m = load_mujoco_model(robot)
    except PinrobustError as err:
        return None, str(err)
    d = mujoco.MjData(m)
    a, b = -(sigma**2 + omega**2), 2 * sigma
    # same robot? compare the mass matrices at one state
    q = np.ascontiguousarray(robot.q0) + 0.1
    d.qpos[:] = q
    mujoco.mj_forward(m, d)
    Mm = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, Mm) if mujoco.__version__ >= "4" else mujoco.mj_fullM(m, Mm, d.qM)
    Mp = pin.crba(robot.model, robot.create_data(), q)
    mismatch = float(np.max(np.abs(Mm - Mp)) / np.max(np.abs(Mp)))

    def step(q, v, yd, yd_dot, yd_ddot):
        d.qpos[:] = q
        d.qvel[:] = v
        d.qacc[:] = yd_ddot - (a * (yd - q) + b * (yd_dot - v))
        mujoco.mj_inverse(m, d)
        return d.qfrc_inverse.copy()

    return step, f"MuJoCo {mujoco.__version__}, mj_inverse; max |M_mj − M_pin|/max|M| = {mismatch:.1e}"


def _time_block(f: Callable, states: _States, block: int) -> float:
    n = len(states.q)
    Q, V, Y, Yd, Ydd = states.q, states.v, states.yd, states.yd_dot, states.yd_ddot
    t0 = time.perf_counter_ns()
    for i in range(block):
        j = i % n
        f(Q[j], V[j], Y[j], Yd[j], Ydd[j])
    return (time.perf_counter_ns() - t0) / block / 1e3


def bench_step(robot: Robot, rounds: int = 15, block: int = 2000, sigma=-4.0, omega=4.0) -> dict:
    """µs per step (median over interleaved rounds) and ratio to the bare Pinocchio pair."""
    states = _States.random(robot, 64)
    model, data = robot.model, robot.create_data()

    def reference(q, v, yd, yd_dot, yd_ddot):
        pin.crba(model, data, q)
        pin.nonLinearEffects(model, data, q, v)

    unc = Uncertainty(0.3, 2.0)
    methods: dict[str, Callable] = {
        "pinocchio crba + nonLinearEffects (reference)": reference,
        "naive numpy computed torque": _naive_computed_torque(robot, sigma, omega),
        "pinrobust ComputedTorque": ComputedTorque(robot, sigma, omega).torque,
        "pinrobust RobustTracking Φ = I": RobustTracking(robot, sigma, omega, 0.1, unc, phi="identity").torque,
        "pinrobust RobustTracking Φ = Cholesky": RobustTracking(robot, sigma, omega, 0.1, unc, phi="cholesky").torque,
        "pinrobust RobustTracking Φ = Cholesky, proven ψ̄_N(q, q̇)": RobustTracking(
            robot, sigma, omega, 0.1, Uncertainty.from_scaling(robot, (0.8, 1.2)), phi="cholesky").torque,
        "pinrobust SampledRobustTracking Φ = Cholesky, 1 kHz thin layer (spec §9.1)": SampledRobustTracking(
            robot, 1e-3, sigma, omega, unc, phi="cholesky").torque,
    }
    notes = {}
    mj, note = _mujoco_computed_torque(robot, sigma, omega)
    notes["mujoco"] = note
    if mj is not None:
        methods["MuJoCo computed torque (mj_inverse, peer)"] = mj
    for f in methods.values():  # warm up (compilation, caches)
        _time_block(f, states, 200)
    samples = {k: [] for k in methods}
    for _ in range(rounds):
        for name, f in methods.items():
            samples[name].append(_time_block(f, states, block))
    ref = np.array(samples["pinocchio crba + nonLinearEffects (reference)"])
    rows = []
    for name, vals in samples.items():
        vals = np.array(vals)
        rows.append(
            {
                "method": name,
                "us_median": float(np.median(vals)),
                "us_p90_of_blocks": float(np.percentile(vals, 90)),
                "ratio": float(np.median(vals / ref)),
            }
        )
    return {"robot": robot.name, "nv": robot.nv, "rows": rows, "notes": notes}


def bench_frame_step(rounds: int = 15, block: int = 2000) -> dict:
    """Frame-position robust step on the 3-joint UR5 (wrist locked) vs 2.5 × reference + Jacobian call."""
    from ..error_functions import FramePosition

    robot = load_robot("ur5", locked_joints=["wrist_1_joint", "wrist_2_joint", "wrist_3_joint"])
    fp = FramePosition(robot, "ee_link")
    model, data = robot.model, robot.create_data()
    fid = fp.frame_id
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    states = _States.random(robot, 64, seed=4)
    states.yd = [fp.position(q) + 1e-3 for q in states.q]

    def reference(q, v, yd, yd_dot, yd_ddot):
        pin.crba(model, data, q)
        pin.nonLinearEffects(model, data, q, v)

    def jacobian(q, v, yd, yd_dot, yd_ddot):
        pin.computeFrameJacobian(model, data, q, fid, lwa)

    unc = Uncertainty(0.3, 2.0)
    methods = {
        "reference": reference,
        "jacobian": jacobian,
        "FramePosition.evaluate": lambda q, v, yd, yd_dot, yd_ddot: fp.evaluate(q, v, yd, yd_dot, yd_ddot),
        "robust Φ = I": RobustTracking(robot, -4.0, 4.0, 0.1, unc, phi="identity", error=fp).torque,
        "robust Φ = Cholesky": RobustTracking(robot, -4.0, 4.0, 0.1, unc, phi="cholesky", error=fp).torque,
    }
    for f in methods.values():
        _time_block(f, states, 200)
    samples = {k: [] for k in methods}
    for _ in range(rounds):
        for name, f in methods.items():
            samples[name].append(_time_block(f, states, block))
    med = {k: float(np.median(v)) for k, v in samples.items()}
    budget = 2.5 * med["reference"] + med["jacobian"]
    return {
        "robot": "ur5 (wrist locked, 3 joints), frame ee_link",
        "us": med,
        "budget_us": budget,
        "ratio_to_budget": {k: med[k] / budget for k in ("robust Φ = I", "robust Φ = Cholesky")},
    }


def bench_latency(robot: Robot, n: int = 200_000, phi: str = "identity") -> dict:
    """Per-call latency percentiles of the robust step, GC disabled, one repeated state set."""
    states = _States.random(robot, 64, seed=1)
    law = RobustTracking(robot, -4.0, 4.0, 0.1, Uncertainty(0.3, 2.0), phi=phi)
    model, data = robot.model, robot.create_data()
    f = law.torque
    lat = np.empty(n, dtype=np.int64)
    ref = np.empty(n, dtype=np.int64)
    Q, V, Y, Yd, Ydd = states.q, states.v, states.yd, states.yd_dot, states.yd_ddot
    clock = time.perf_counter_ns
    gc_was = gc.isenabled()
    gc.disable()
    try:
        for i in range(2000):
            j = i & 63
            f(Q[j], V[j], Y[j], Yd[j], Ydd[j])
        for i in range(n):
            j = i & 63
            t0 = clock()
            f(Q[j], V[j], Y[j], Yd[j], Ydd[j])
            t1 = clock()
            pin.crba(model, data, Q[j])
            pin.nonLinearEffects(model, data, Q[j], V[j])
            t2 = clock()
            lat[i] = t1 - t0
            ref[i] = t2 - t1
    finally:
        if gc_was:
            gc.enable()
    p = lambda a, x: float(np.percentile(a, x) / 1e3)  # noqa: E731
    return {
        "robot": robot.name,
        "phi": phi,
        "calls": n,
        "gc": "disabled during the measurement",
        "step_us": {"p50": p(lat, 50), "p99": p(lat, 99), "p99.9": p(lat, 99.9), "max": float(lat.max() / 1e3)},
        "reference_us": {"p50": p(ref, 50), "p99": p(ref, 99), "p99.9": p(ref, 99.9), "max": float(ref.max() / 1e3)},
        "p99_over_p50": p(lat, 99) / p(lat, 50),
    }


def bench_memory(robot: Robot, steps: int = 1_000_000, phi: str = "cholesky") -> dict:
    """Traced heap before and after ``steps`` control steps (tracemalloc)."""
    states = _States.random(robot, 64, seed=2)
    law = RobustTracking(robot, -4.0, 4.0, 0.1, Uncertainty(0.3, 2.0), phi=phi)
    Q, V, Y, Yd, Ydd = states.q, states.v, states.yd, states.yd_dot, states.yd_ddot
    f = law.torque
    for i in range(1000):
        f(Q[i & 63], V[i & 63], Y[i & 63], Yd[i & 63], Ydd[i & 63])
    gc.collect()
    tracemalloc.start()
    before = tracemalloc.take_snapshot()
    cur0, _ = tracemalloc.get_traced_memory()
    for i in range(steps):
        j = i & 63
        f(Q[j], V[j], Y[j], Yd[j], Ydd[j])
    cur1, peak = tracemalloc.get_traced_memory()
    after = tracemalloc.take_snapshot()
    tracemalloc.stop()
    growth = sum(s.size_diff for s in after.compare_to(before, "filename"))
    return {
        "robot": robot.name,
        "phi": phi,
        "steps": steps,
        "traced_current_before_B": cur0,
        "traced_current_after_B": cur1,
        "traced_peak_B": peak,
        "snapshot_growth_B": int(growth),
    }


def bench_simulation(robot: Robot, duration: float = 0.5, dt: float = 1e-4) -> list[dict]:
    """Cost per RK4 step vs 1.5 × (4 ABA + the controller calls it makes), and real-time factor."""
    states = _States.random(robot, 64, seed=3)
    model, data = robot.model, robot.create_data()
    ref = Sinusoid(center=np.array(robot.coordinates_from_q(robot.q0)), amplitude=0.2, frequency=0.5)
    unc = Uncertainty(0.3, 2.0)
    laws = {
        "Φ = I": RobustTracking(robot, -4.0, 4.0, 1.0, unc, phi="identity"),
        "Φ = Cholesky": RobustTracking(robot, -4.0, 4.0, 1.0, unc, phi="cholesky"),
    }

    def aba(q, v, yd, yd_dot, yd_ddot):
        pin.aba(model, data, q, v, yd_ddot)

    out = []
    for label, law in laws.items():
        for mode, rate in (("continuous", None), ("zoh", 1000.0), ("zoh", 10000.0)):
            kw = dict(mode=mode, control_rate=rate) if mode == "zoh" else {}
            simulate(robot, law, ref, duration=0.02, dt=dt, monitor_every=0, gain_every=0,
                     record_terms=False, warn=False, **kw)
            t0 = time.perf_counter()
            simulate(robot, law, ref, duration=duration, dt=dt, monitor_every=0, gain_every=0,
                     record_terms=False, warn=False, **kw)
            per_step = (time.perf_counter() - t0) / round(duration / dt) * 1e6
            t_aba = _time_block(aba, states, 5000)
            t_ctrl = _time_block(law.torque, states, 5000)
            calls = 4.0 if mode == "continuous" else rate * dt  # controller calls per step
            budget = 4 * t_aba + calls * t_ctrl
            out.append(
                {
                    "robot": robot.name,
                    "law": label,
                    "mode": mode if mode == "continuous" else f"zoh {rate / 1e3:g} kHz",
                    "dt": dt,
                    "us_per_step": per_step,
                    "us_4aba_plus_controller": budget,
                    "ratio": per_step / budget,
                    "real_time_factor": dt * 1e6 / per_step,
                }
            )
    return out


def measure_all(
    robots: Optional[dict] = None,
    quick: bool = False,
    memory_steps: int = 1_000_000,
    log: Callable[[str], None] = print,
) -> dict:
    """Run every benchmark; returns the results (machine, steps, frame_step, latency, memory, simulation).

    Args:
        robots: ``{name: load_robot kwargs}`` (default :data:`ROBOTS`).
        quick: Fewer rounds and calls (a smoke run, numbers noisier).
        memory_steps: Steps of the tracemalloc run.
        log: Progress messages.
    """
    robots = robots or ROBOTS
    rounds, block, n_lat = (3, 300, 5000) if quick else (15, 2000, 200_000)
    results: dict = {"machine": _machine(), "quick": quick, "steps": [], "latency": [], "memory": [], "simulation": []}
    loaded = {}
    for name, kw in robots.items():
        loaded[name] = load_robot(name, **kw)
        log(f"step cost: {name}")
        results["steps"].append(bench_step(loaded[name], rounds=rounds, block=block))
    log("step cost: frame position (ur5, wrist locked)")
    results["frame_step"] = bench_frame_step(rounds=rounds, block=block)
    first = loaded[next(iter(loaded))]
    for phi in ("identity", "cholesky"):
        log(f"latency: {first.name}, {phi}")
        results["latency"].append(bench_latency(first, n=n_lat, phi=phi))
    log(f"memory: {first.name}, {memory_steps} steps under tracemalloc")
    results["memory"].append(bench_memory(first, steps=memory_steps if not quick else 20_000))
    for name in list(loaded)[:2]:
        log(f"simulation: {name}")
        results["simulation"] += bench_simulation(loaded[name], duration=0.1 if quick else 0.5)
    return results


# -- the step at scale -------------------------------------------------------------------------

#: Joints of the generated serial chains of :func:`bench_scale` (:func:`pinrobust.robot.serial_chain`).
SCALE_CHAINS = (3, 12, 32, 64)

#: The branched trees of :func:`bench_scale`: example-robot-data's Baxter (two 7-joint arms, a head
#: and grippers, 19 joints), the Allegro hand (four fingers of 4 joints on a fixed palm) and a
#: generated dual-arm robot (:func:`pinrobust.robot.branched_tree`, a torso yaw and two 7-joint arms).
SCALE_BRANCHED = ("baxter", "allegro_right_hand", "tree2x7")

def scale_columns() -> dict[str, str]:
    """The columns of the scale table, in order: key → what is timed (besides the reference).

    ``cholesky`` evaluates ‖Φ⁻¹‖ the default way of :class:`~pinrobust.phi.Cholesky`; a
    ``cholesky_<norm>`` column follows for each other way (:data:`pinrobust.phi.Cholesky.NORMS`).
    """
    default = as_phi("cholesky").norm
    cols = {
        "identity": "RobustTracking, Φ = I, constant ψ̄_N",
        "cholesky": f"RobustTracking, Φ = Cholesky, ‖Φ⁻¹‖ by {default!r} (the default), constant ψ̄_N",
    }
    for norm in Cholesky.NORMS:
        if norm != default:
            cols[f"cholesky_{norm}"] = f"RobustTracking, Φ = Cholesky, ‖Φ⁻¹‖ by {norm!r}, constant ψ̄_N"
    cols["proven_psi"] = ("RobustTracking, Φ = Cholesky, proven ψ̄_N(q, q̇) (one compiled sweep, box maximum): "
                          "Uncertainty.from_scaling(robot, (0.8, 1.4)), the default set-up")
    cols["sampled"] = "SampledRobustTracking, Φ = Cholesky, 1 kHz, constant ψ̄_N"
    cols["mujoco"] = "MuJoCo computed torque: mj_inverse on the same URDF (a peer, not a pinrobust law)"
    return cols


_REFERENCE = "reference"


def scale_robots(chains=SCALE_CHAINS, branched=SCALE_BRANCHED, directory=None) -> list[Robot]:
    """The robots of :func:`bench_scale`: ``serial_chain(n)`` for each ``n`` of ``chains``, then ``branched``.

    Args:
        chains: Joint counts of generated serial chains.
        branched: Robot names for :func:`~pinrobust.load_robot`, or ``"tree<a>x<j>"`` for
            ``branched_tree(a, j)`` (a generated robot of ``a`` arms of ``j`` joints on a torso yaw).
        directory: Where generated URDFs go (default ``<tempdir>/pinrobust-generated``).
    """
    import re

    robots = [serial_chain(n, directory=directory) for n in chains]
    for name in branched:
        tree = re.fullmatch(r"tree(\d+)x(\d+)", name)
        robots.append(branched_tree(int(tree[1]), int(tree[2]), directory=directory) if tree else load_robot(name))
    return robots


def _scale_methods(robot: Robot, sigma: float, omega: float) -> tuple[dict, dict]:
    """``{key: step}`` of :func:`scale_columns` (reference first, the peer only if MuJoCo loads it) and notes."""
    model, data = robot.model, robot.create_data()

    def reference(q, v, yd, yd_dot, yd_ddot):
        pin.crba(model, data, q)
        pin.nonLinearEffects(model, data, q, v)

    unc = Uncertainty(0.3, 2.0)
    default_norm = as_phi("cholesky").norm
    methods = {
        _REFERENCE: reference,
        "identity": RobustTracking(robot, sigma, omega, 0.1, unc, phi="identity").torque,
        "cholesky": RobustTracking(robot, sigma, omega, 0.1, unc, phi="cholesky").torque,
    }
    for norm in Cholesky.NORMS:
        if norm != default_norm:
            methods[f"cholesky_{norm}"] = RobustTracking(robot, sigma, omega, 0.1, unc, phi="cholesky",
                                                         phi_norm=norm).torque
    proven = Uncertainty.from_scaling(robot, (0.8, 1.4))
    methods["proven_psi"] = RobustTracking(robot, sigma, omega, 0.1, proven, phi="cholesky").torque
    methods["sampled"] = SampledRobustTracking(robot, 1e-3, sigma, omega, unc, phi="cholesky").torque
    notes = {"cholesky_norm": default_norm}
    mj, note = _mujoco_computed_torque(robot, sigma, omega)
    if robot.urdf_path is not None:  # one line, with the file's name rather than its install path
        note = note.replace(str(robot.urdf_path), Path(robot.urdf_path).name)
    notes["mujoco"] = " ".join(note.split())
    if mj is not None:
        methods["mujoco"] = mj
    return methods, notes


def _time_calls(f: Callable, states: _States, start: int, out: np.ndarray) -> None:
    """Time ``len(out)`` calls of ``f``, one stamp pair each, into ``out`` [ns]."""
    n = len(states.q)
    Q, V, Y, Yd, Ydd = states.q, states.v, states.yd, states.yd_dot, states.yd_ddot
    clock = time.perf_counter_ns
    for k in range(len(out)):
        j = (start + k) % n
        t0 = clock()
        f(Q[j], V[j], Y[j], Yd[j], Ydd[j])
        out[k] = clock() - t0


def bench_scale_robot(robot: Robot, rounds: int = 31, calls: int = 1000, sigma=-4.0, omega=4.0) -> dict:
    """The step cost of every :func:`scale_columns` method on ``robot``, side by side with the reference.

    Each of ``rounds`` interleaved rounds times ``calls`` calls of every method (the reference
    ``pin.crba`` + ``pin.nonLinearEffects`` among them) on the same seeded states, one
    ``perf_counter_ns`` pair per call, with the garbage collector disabled. A method's ``ratio`` is the
    median over rounds of its mean call time over the reference's in that round; ``p50``/``p99`` are
    per-call percentiles over all its calls [µs] (they include the ~0.05 µs of one clock pair, as the
    reference's do).

    Returns:
        ``{"robot", "nv", "branched", "us_reference_p50", "columns": {key: {ratio, ratio_p50, p50_us,
        p99_us, p99_over_p50}}, "notes"}``; a column MuJoCo cannot load is absent and its reason is in
        ``notes["mujoco"]``.
    """
    states = _States.random(robot, 64, seed=5)
    methods, notes = _scale_methods(robot, sigma, omega)
    warm = np.empty(200, dtype=np.int64)
    for f in methods.values():  # compilation, caches
        _time_calls(f, states, 0, warm)
    stamps = {k: np.empty((rounds, calls), dtype=np.int64) for k in methods}
    gc_was = gc.isenabled()
    gc.disable()
    try:
        for r in range(rounds):
            for key, f in methods.items():
                _time_calls(f, states, r * calls, stamps[key][r])
    finally:
        if gc_was:
            gc.enable()
    ref = stamps[_REFERENCE]
    ref_mean, ref_p50 = ref.mean(axis=1), float(np.percentile(ref, 50))
    columns = {}
    for key, t in stamps.items():
        p50, p99 = float(np.percentile(t, 50)), float(np.percentile(t, 99))
        columns[key] = {
            "ratio": float(np.median(t.mean(axis=1) / ref_mean)),
            "ratio_p50": p50 / ref_p50,
            "p50_us": p50 / 1e3,
            "p99_us": p99 / 1e3,
            "p99_over_p50": p99 / p50,
        }
    parents = list(robot.model.parents)[1:]
    return {
        "robot": robot.name,
        "nv": robot.nv,
        "branched": len(set(parents)) < len(parents),  # a body with two children (the base included)
        "us_reference_p50": ref_p50 / 1e3,
        "rounds": rounds,
        "calls_per_round": calls,
        "columns": columns,
        "notes": notes,
    }


def bench_scale(
    robots: Optional[list] = None,
    rounds: int = 31,
    calls: int = 1000,
    log: Callable[[str], None] = print,
) -> dict:
    """The scale benchmark: :func:`bench_scale_robot` on each robot (default :func:`scale_robots`).

    Args:
        robots: Robots to time (default: the chains of :data:`SCALE_CHAINS` and the trees of
            :data:`SCALE_BRANCHED`).
        rounds: Interleaved rounds per robot.
        calls: Calls of each method per round.
        log: Progress messages.

    Returns:
        ``{"machine", "rounds", "calls_per_round", "columns": scale_columns(), "cholesky_norm"`` (the
        default ‖Φ⁻¹‖ evaluation, the ``cholesky`` column's), ``"robots": [...]}``.
    """
    robots = scale_robots() if robots is None else robots
    out = {"machine": _machine(), "rounds": rounds, "calls_per_round": calls, "columns": scale_columns(),
           "cholesky_norm": as_phi("cholesky").norm, "robots": []}
    for robot in robots:
        log(f"step at scale: {robot.name} ({robot.nv} joints)")
        out["robots"].append(bench_scale_robot(robot, rounds=rounds, calls=calls))
    return out
