"""Campaigns: many true plants from an uncertainty set, simulated, tallied, worst cases kept.

Each plant ``i`` gets its own seed, drawn from ``numpy.random.SeedSequence(seed)``,
so a campaign's results do not depend on how many workers ran it or in what
order. Runs go to local processes by default (all cores) or to a Dask
distributed cluster given its scheduler address (``pip install -e ".[campaign]"``).
"""

from __future__ import annotations

import logging
import os
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from typing import Optional, Sequence

import numpy as np

from ..controllers import RobustTracking
from ..exceptions import InvalidParameterError, StiffnessWarning
from .._validation import count, positive_number, seed_value
from ..references import Sinusoid
from ..simulation import simulate
from ..uncertainty import Uncertainty, UncertaintySet
from .output import Progress, ProgressArg, format_duration, progress_callback

__all__ = ["CampaignSpec", "CampaignResult", "run_campaign", "run_one", "plant_seeds"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class CampaignSpec:
    """What every run of a campaign does (picklable, sent to the workers).

    Attributes:
        uset: The uncertainty set plants are drawn from (its robot is the nominal model).
        uncertainty: The declared bounds the law uses (e.g. ``uset.bounds()``).
        sigma, omega, theta: The law's parameters; ``phi`` its Φ.
        amplitude, frequency: The joint-space sinusoid about the robot's ``q0`` [rad], [Hz].
        offset: Initial offset from the reference [rad].
        duration, dt: Simulated time and RK4 step [s] (continuous mode).
        monitor_every: Assumption-monitor period [steps].
    """

    uset: UncertaintySet
    uncertainty: Uncertainty
    theta: Sequence[float] | float
    sigma: float = -4.0
    omega: float = 4.0
    phi: str = "cholesky"
    amplitude: float = 0.3
    frequency: float = 0.3
    offset: float = 0.05
    duration: float = 2.0
    dt: float = 2e-4
    monitor_every: int = 10


def plant_seeds(seed: int, n: int) -> list[int]:
    """The ``n`` per-plant seeds of a campaign (independent streams of ``SeedSequence(seed)``)."""
    return [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(seed).spawn(n)]


def run_one(spec: CampaignSpec, plant_seed: int) -> dict:
    """Simulate one plant of the campaign; returns its summary (with its seed for replay)."""
    robot = spec.uset.robot
    plant = spec.uset.sample(plant_seed)
    ref = Sinusoid(center=robot.coordinates_from_q(robot.q0), amplitude=spec.amplitude, frequency=spec.frequency)
    law = RobustTracking(robot, spec.sigma, spec.omega, spec.theta, spec.uncertainty, phi=spec.phi)
    q0 = robot.q_from_coordinates(robot.coordinates_from_q(robot.q0) + spec.offset)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StiffnessWarning)  # reported in the summary ("resolved")
        res = simulate(plant, law, ref, q0=q0, duration=spec.duration, dt=spec.dt,
                       monitor_every=spec.monitor_every, record_terms=False)
    out = res.summary()
    out["seed"] = plant_seed
    out.pop("controller", None)
    return out


def _run_seeds(spec: CampaignSpec, seeds: list[int]) -> list[dict]:
    return [run_one(spec, s) for s in seeds]


def _light(spec: CampaignSpec) -> CampaignSpec:
    """The spec without the robot's display geometry (meshes): what workers need, much smaller to send."""
    robot = spec.uset.robot.copy()
    robot.visual_model = robot.collision_model = None
    return replace(spec, uset=replace(spec.uset, robot=robot))


@dataclass
class CampaignResult:
    """Per-plant summaries, in plant order, and what they add up to."""

    runs: list[dict]
    keep_worst: int = 5
    workers: str = ""
    elapsed: float = 0.0  #: wall-clock time of the campaign [s]

    @property
    def n(self) -> int:
        return len(self.runs)

    @property
    def assumptions_held(self) -> int:
        """Plants whose actual error stayed within the declared bounds at every monitored step."""
        return sum(r["assumptions_held"] for r in self.runs)

    @property
    def bound_held(self) -> int:
        """Plants whose |e(t)| stayed within (2.24) at every step."""
        return sum(r["bound_held"] for r in self.runs)

    @property
    def resolved(self) -> int:
        return sum(r["resolved"] for r in self.runs)

    @property
    def worst(self) -> list[dict]:
        """The ``keep_worst`` runs with the largest ``max |e|/bound`` (replay with ``uset.sample(seed)``)."""
        return sorted(self.runs, key=lambda r: -r["max_ratio"])[: self.keep_worst]

    def summary(self) -> str:
        worst = self.worst[0] if self.runs else None
        took = f", {format_duration(self.elapsed)}" if self.elapsed else ""
        return (
            f"{self.n} plants ({self.workers}{took}): declared bounds held for {self.assumptions_held}, "
            f"(2.24) held for {self.bound_held}, loop resolved for {self.resolved}; worst max|e|/bound "
            f"{worst['max_ratio']:.3g} (seed {worst['seed']})" if worst else "no runs"
        )


def run_campaign(
    spec: CampaignSpec,
    n: int = 100,
    seed: int = 0,
    workers: Optional[int] = None,
    scheduler: Optional[str] = None,
    keep_worst: int = 5,
    batch: int = 10,
    scheduler_timeout: float = 10.0,
    progress: ProgressArg = True,
) -> CampaignResult:
    """Sample ``n`` plants, simulate each, tally.

    Args:
        spec: What each run does.
        n: Number of plants.
        seed: Campaign seed (per-plant seeds from :func:`plant_seeds`).
        workers: Local processes (default: all cores; 1 runs in this process).
        scheduler: Address of a Dask distributed scheduler (``"tcp://host:8786"``):
            runs go to its workers instead.
        keep_worst: How many worst runs :attr:`CampaignResult.worst` keeps.
        batch: Plants per task (amortises the per-task overhead).
        scheduler_timeout: How long to wait for the Dask scheduler to answer [s].
        progress: ``True`` (default): a bar (plants done / n, ETA) on stderr when it is a terminal
            and the campaign lasts over a second, nothing otherwise; ``False``: none; or a callable
            ``progress(done, n)`` called as batches finish.

    Returns:
        The runs in plant order (the same whatever the workers).
    """
    n = count("n", n, "the number of plants", minimum=1)
    seed = seed_value("seed", seed)
    batch = count("batch", batch, "plants per task", minimum=1)
    keep_worst = count("keep_worst", keep_worst, "worst runs kept", minimum=0)
    if workers is not None:
        workers = count("workers", workers, "local processes; None = all cores", minimum=1)
    if not isinstance(spec, CampaignSpec):
        raise InvalidParameterError(f"spec must be a CampaignSpec, got {type(spec).__name__}")
    bar = progress_callback(progress, "campaign", "plant")
    seeds = plant_seeds(seed, n)
    chunks = [seeds[i : i + batch] for i in range(0, n, batch)]
    spec = _light(spec)
    t0 = time.perf_counter()
    try:
        parts, how = _run_chunks(spec, chunks, n, workers, scheduler, scheduler_timeout, bar)
    finally:
        if isinstance(bar, Progress):
            bar.close()
    runs = [r for part in parts for r in part]
    result = CampaignResult(runs=runs, keep_worst=keep_worst, workers=how, elapsed=time.perf_counter() - t0)
    logger.info("campaign: %s", result.summary())
    return result


def _run_chunks(spec: CampaignSpec, chunks: list[list[int]], n: int, workers: Optional[int],
                scheduler: Optional[str], scheduler_timeout: float, progress) -> tuple[list[list[dict]], str]:
    """Every chunk's runs, in chunk order, reporting ``progress(plants done, n)`` as chunks finish."""
    done = 0

    def tick(part: list[dict]) -> list[dict]:
        nonlocal done
        done += len(part)
        if progress is not None:
            progress(done, n)
        return part

    if scheduler is not None:
        try:
            from dask.distributed import Client, as_completed
        except ImportError as err:
            raise InvalidParameterError('a Dask scheduler needs dask.distributed; in this checkout: pip install -e ".[campaign]"') from err
        timeout = positive_number("scheduler_timeout", scheduler_timeout, "[s]")
        try:
            client = Client(scheduler, timeout=timeout)
        except (OSError, TimeoutError, ValueError) as err:
            raise InvalidParameterError(
                f"could not reach the Dask scheduler at {scheduler!r} within {timeout:g} s ({type(err).__name__}: "
                f"{err}); expected the address of a running scheduler, e.g. 'tcp://127.0.0.1:8786'"
            ) from err
        with client:
            shared = client.scatter(spec, broadcast=True)  # sent once to each worker
            futures = client.map(_run_seeds, [shared] * len(chunks), chunks, pure=False)
            for future in as_completed(futures):
                tick(future.result())
            parts = client.gather(futures)  # in chunk order
        return parts, f"Dask scheduler {scheduler}"
    workers = workers or os.cpu_count() or 1
    if workers == 1:
        parts = [tick(_run_seeds(spec, c)) for c in chunks]
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            parts = [tick(part) for part in pool.map(_run_seeds, [spec] * len(chunks), chunks)]
    return parts, f"{workers} local process{'es' if workers > 1 else ''}"
