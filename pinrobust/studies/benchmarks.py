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
benchmark); :mod:`pinrobust.studies.benchmark_report` writes the tables.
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
from ..references import Sinusoid
from ..robot import Robot, load_robot
from ..simulation import simulate
from ..uncertainty import Uncertainty

__all__ = ["measure_all", "bench_step", "bench_frame_step", "bench_latency", "bench_memory", "bench_simulation", "ROBOTS"]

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
        "pinrobust RobustTracking Φ = Cholesky, ψ̄_N(q, q̇) from the regressor": RobustTracking(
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
