"""From an excitation to a measured uncertainty set and the law's guarantee (``pinrobust excite`` / ``identify``).

:func:`run_excitation` designs the excitation trajectory for a robot and writes it (``excitation.npz``);
with ``simulate=True`` it also logs a perturbed plant following it (``log.csv``) and writes that
plant (``true_plant.urdf``, ``true_plant.json``) so an identification can be checked against the truth.

:func:`run_identification` reads a joint log (CSV, NPZ or ROS 2 bag), identifies the robot
(:func:`pinrobust.identification.identify`), derives the law's bounds from the confidence set and the
guarantee they give at a control rate, next to the a-priori set ``Uncertainty.from_scaling(robot,
(0.8, 1.4))`` with the same recipe (:func:`guarantee_for`). It writes ``identified.urdf``,
``identification.json`` and ``summary.txt``.

The guarantee's recipe: the reference is the demo's sinusoid ``Sinusoid(center=q0, amplitude=0.3,
frequency=0.3)``; ``r0`` and ``ψ̄_N`` over :meth:`Identification.configurations_along
<pinrobust.identification.Identification.configurations_along>` it (3 s); θ by
:func:`pinrobust.tune_theta` at the control rate, with ``psi_margin`` doubled from 2 (up to 16) until a
short run of the law on its own model from ``q0 + 0.05`` is resolved (``verdict != "unresolved"``:
the identified ``ψ̄_N`` is tiny, so the initial transient sets the gain); the guaranteed ultimate
bound is then ``δ_H`` (2.23) of that θ, :attr:`ThetaTuning.delta_h <pinrobust.tuning.ThetaTuning>`
(the joint-space error has ``δ_E = 0``, so it is the ``ultimate_bound`` a run would report).
"""

from __future__ import annotations

import json
import logging
import math
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional, Sequence, Union

import numpy as np

from .._validation import positive_number, real_number, seed_value
from ..controllers import RobustTracking
from ..exceptions import IdentificationError, InvalidParameterError, StiffnessWarning, UncertaintyTooLargeError
from ..identification import (
    ExcitationDesign,
    FourierExcitation,
    Identification,
    SensorNoise,
    design_excitation,
    identify,
    read_log,
    simulate_log,
)
from ..identification.confidence_set import check_confidence
from ..references import Reference, Sinusoid
from ..robot import Robot, load_robot
from ..simulation import simulate
from ..tuning import tune_theta
from ..uncertainty import TruePlant, Uncertainty, UncertaintySet
from .output import write_atomic

__all__ = [
    "APRIORI_SCALE",
    "CHECK_DURATION",
    "PSI_MARGINS",
    "ExcitationRun",
    "GuaranteeCheck",
    "IdentificationRun",
    "TruePlantCheck",
    "demo_reference",
    "guarantee_for",
    "read_excitation",
    "read_true_plant",
    "run_excitation",
    "run_identification",
    "simulated_plant_set",
]

logger = logging.getLogger(__name__)

#: The a-priori set the identified one is compared with: every body's inertia factor in [0.8, 1.4]
#: (the demo's declared set, :meth:`Uncertainty.from_scaling <pinrobust.Uncertainty.from_scaling>`).
APRIORI_SCALE = (0.8, 1.4)
#: ``psi_margin`` values tried, in order, until the check run is resolved.
PSI_MARGINS = (2.0, 4.0, 8.0, 16.0)
#: Length of the check run of the law on its own model [s]: the initial transient sets the gain.
CHECK_DURATION = 1.0
#: Assumption-monitor period of the check run [steps] (``pinrobust simulate``'s default); the stiffness check,
#: which decides ``resolved``, runs at every step (``gain_every=1``: the transient's peak is not stepped over).
CHECK_MONITOR_EVERY = 5
#: Initial offset of the check run from the reference [rad] (the demo's).
CHECK_OFFSET = 0.05
#: Span of the reference the bounds and θ are sampled over [s].
REFERENCE_DURATION = 3.0
#: Poles σ ± jω of the law [1/s], [rad/s] (the demo's).
SIGMA, OMEGA = -4.0, 4.0

#: Names of the files the two commands write.
EXCITATION_FILE, LOG_FILE, TRUE_URDF, TRUE_JSON = "excitation.npz", "log.csv", "true_plant.urdf", "true_plant.json"
IDENTIFIED_URDF, IDENTIFICATION_JSON, SUMMARY = "identified.urdf", "identification.json", "summary.txt"

Note = Optional[Callable[[str], None]]


def _note(note: Note, message: str) -> None:
    """A progress line: to ``note`` (the CLI: stderr) or, without one, to the log at INFO."""
    if note is None:
        logger.info("%s", message)
    else:
        note(message)


def _strict(value):
    """``value`` for strict JSON: arrays to lists, numpy scalars to Python, non-finite floats to None."""
    if isinstance(value, dict):
        return {str(k): _strict(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_strict(v) for v in value]
    if isinstance(value, np.ndarray):
        return _strict(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def _dump(data: dict) -> str:
    return json.dumps(_strict(data), indent=2, allow_nan=False)


def _load_robot(robot: Union[str, Robot]) -> Robot:
    return robot if isinstance(robot, Robot) else load_robot(robot)


# ---------------------------------------------------------------------------------------------------------------------
# the simulated plant (excite --simulate) and how it is read back
# ---------------------------------------------------------------------------------------------------------------------
def simulated_plant_set(robot: Robot) -> UncertaintySet:
    """The set ``excite --simulate`` draws its plant from: masses and inertias ×[0.8, 1.2], centres of mass
    moved up to 1 cm, viscous friction in [0.5, 2] N·m·s/rad and Coulomb friction in [0.5, 3] N·m per joint."""
    return UncertaintySet(robot, mass=(0.8, 1.2), inertia=(0.8, 1.2), com_offset=0.01, viscous=(0.5, 2.0),
                          coulomb=(0.5, 3.0))


def read_true_plant(folder: Union[str, Path]) -> Optional[TruePlant]:
    """The true plant ``excite --simulate`` wrote into ``folder`` (``true_plant.urdf`` and ``true_plant.json``),
    or None when ``folder`` has no ``true_plant.json`` (a real log).

    Raises:
        IdentificationError: ``true_plant.json`` is there but unreadable, or ``true_plant.urdf`` is missing, or
            their joints disagree.
    """
    folder = Path(folder)
    meta_path, urdf_path = folder / TRUE_JSON, folder / TRUE_URDF
    if not meta_path.is_file():
        return None
    try:
        meta = json.loads(meta_path.read_text())
        joints = [str(j) for j in meta["joints"]]
        viscous = np.asarray(meta["viscous"], dtype=float)
        coulomb = np.asarray(meta["coulomb"], dtype=float)
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise IdentificationError(
            f"{meta_path} is not the true plant `pinrobust excite --simulate` writes ({type(err).__name__}: {err}); "
            f"expected JSON with joints, viscous [N·m·s/rad] and coulomb [N·m] per joint (or remove it for a real log)"
        ) from None
    if not urdf_path.is_file():
        raise IdentificationError(f"{meta_path} is there but {urdf_path} is not; expected both from "
                                  f"`pinrobust excite --simulate` (or neither, for a real log)")
    robot = load_robot(urdf_path)
    if list(robot.joint_names) != joints or viscous.shape != (robot.nv,) or coulomb.shape != (robot.nv,):
        raise IdentificationError(
            f"{meta_path} gives friction for joints {joints} ({viscous.size} viscous, {coulomb.size} Coulomb values) "
            f"but {urdf_path} has joints {list(robot.joint_names)}; expected one value per joint of the URDF")
    return TruePlant(robot, viscous=viscous, coulomb=coulomb, seed=meta.get("seed"))


def read_excitation(path: Union[str, Path]) -> FourierExcitation:
    """The trajectory ``pinrobust excite`` wrote to ``path`` (``excitation.npz``), to run on the robot.

    Raises:
        IdentificationError: the file is missing or lacks the arrays ``a``, ``b``, ``base_frequency``, ``center``.
    """
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as npz:
            return FourierExcitation(npz["a"], npz["b"], float(npz["base_frequency"]), npz["center"])
    except (OSError, ValueError, KeyError) as err:
        raise IdentificationError(f"{path} is not an excitation from `pinrobust excite` ({type(err).__name__}: "
                                  f"{err}); expected an NPZ with a, b [rad/s], base_frequency [Hz], center [rad]") from None


# ---------------------------------------------------------------------------------------------------------------------
# excite
# ---------------------------------------------------------------------------------------------------------------------
@dataclass
class ExcitationRun:
    """What :func:`run_excitation` designed and wrote.

    Attributes:
        robot: The nominal robot.
        design: The :class:`~pinrobust.identification.ExcitationDesign`.
        files: The files written, by role (``excitation``, and with a simulation ``log``, ``true_plant_urdf``,
            ``true_plant_json``).
        plant: The simulated true plant (None without ``simulate``).
        plant_seed: Its seed.
        rate: Sample rate of the simulated log [Hz].
        samples: Samples in the simulated log (None without ``simulate``).
        elapsed: Wall time [s].
        effort_noise_fraction: Std of the simulated effort noise, as a fraction of each joint's effort limit.
    """

    robot: Robot
    design: ExcitationDesign
    files: dict[str, Path]
    plant: Optional[TruePlant] = None
    plant_seed: Optional[int] = None
    rate: float = 1000.0
    samples: Optional[int] = None
    elapsed: float = 0.0
    effort_noise_fraction: float = SensorNoise.effort_noise_fraction

    def to_json(self) -> dict:
        """The design's numbers and the files written (strict JSON)."""
        d, tr = self.design, self.design.trajectory
        out = {
            "robot": self.robot.name,
            "joints": list(self.robot.joint_names),
            "duration": d.duration,
            "periods": d.periods,
            "harmonics": tr.harmonics,
            "base_frequency": tr.base_frequency,
            "condition_number": d.condition_number,
            "initial_condition_number": d.initial_condition_number,
            "base_parameters": d.rank,
            "limits_satisfied": d.limits.satisfied,
            "active_limits": d.limits.active(),
            "design_seconds": d.elapsed,
            "files": {k: str(v) for k, v in self.files.items()},
            "elapsed": self.elapsed,
        }
        if self.plant is not None:
            out["simulated"] = {
                "plant_seed": self.plant_seed,
                "rate": self.rate,
                "samples": self.samples,
                "sensor_noise": f"SensorNoise(effort_noise_fraction={self.effort_noise_fraction:g})",
                "masses": _masses(self.plant.robot),
                "viscous": self.plant.viscous,
                "coulomb": self.plant.coulomb,
            }
        return _strict(out)

    def text(self) -> str:
        """The design's summary and, with a simulation, the plant it logged."""
        lines = [self.design.summary()]
        if self.plant is not None:
            lines.append(f"simulated log: {self.plant.name} (seed {self.plant_seed}: masses and inertias ×[0.8, 1.2], "
                         f"centres of mass ±1 cm, viscous [0.5, 2] N·m·s/rad, Coulomb [0.5, 3] N·m), "
                         f"{self.design.duration:g} s at {self.rate:g} Hz, effort noise {100 * self.effort_noise_fraction:g} % of "
                         f"each joint's limit, other sensor noise at its defaults")
        for role, path in self.files.items():
            lines.append(f"wrote {path}  ({_ROLES[role]})")
        return "\n".join(lines)


_ROLES = {
    "excitation": "the trajectory: a, b [rad/s], base_frequency [Hz], center [rad], joint_names, duration [s]",
    "log": "simulated joint log: t, q, v, tau per joint",
    "true_plant_urdf": "the simulated plant's inertias, for checking an identification",
    "true_plant_json": "the simulated plant's friction and seed",
}


def _masses(robot: Robot) -> dict[str, float]:
    model = robot.model
    return {model.names[j]: float(model.inertias[j].mass) for j in range(1, model.njoints)}


def run_excitation(
    robot: Union[str, Robot],
    out: Union[str, Path],
    duration: float = 60.0,
    harmonics: int = 5,
    base_frequency: float = 0.1,
    seed: int = 0,
    simulate_plant: bool = False,
    plant_seed: int = 0,
    rate: float = 1000.0,
    note: Note = None,
    effort_noise_fraction: float = SensorNoise.effort_noise_fraction,
) -> ExcitationRun:
    """Design an excitation for ``robot`` and write it to ``out`` (an existing, writable folder).

    Args:
        robot: A robot name or URDF path, or a Robot.
        out: The results folder (see :func:`~pinrobust.studies.output.prepare_out`).
        duration: Requested log length [s]; rounded down to whole periods of ``1/base_frequency``.
        harmonics: Harmonics of the Fourier series (≥ 2: the motion starts at rest).
        base_frequency: Its fundamental frequency [Hz].
        seed: Seed of the optimiser's random starts.
        simulate_plant: Also log a plant drawn from :func:`simulated_plant_set` following the motion
            (``log.csv``) and write that plant (``true_plant.urdf``, ``true_plant.json``).
        plant_seed: Seed of that plant (the sensor noise uses it too).
        rate: Sample rate of the simulated log [Hz].
        note: Where progress lines go (default: the log).
        effort_noise_fraction: Std of the simulated log's effort noise as a fraction of each joint's effort
            limit (default 0.002: torque estimated from motor currents; 0.0005 for joint torque sensors).

    Raises:
        InvalidParameterError: a parameter outside its range (from
            :func:`~pinrobust.identification.design_excitation`, naming it).
    """
    start = time.perf_counter()
    nominal = _load_robot(robot)
    out = Path(out)
    plant_seed = seed_value("plant_seed", plant_seed)
    rate = positive_number("rate", rate, "the sample rate of the simulated log, [Hz]")
    effort_noise_fraction = real_number("effort_noise_fraction", effort_noise_fraction,
                                        "the effort noise as a fraction of each joint's effort limit")
    if not effort_noise_fraction >= 0:
        raise InvalidParameterError(f"effort_noise_fraction must be ≥ 0 (a fraction of each joint's effort limit, e.g. "
                                    f"0.002), got {effort_noise_fraction}")
    _note(note, f"designing an excitation for {nominal.name} ({harmonics} harmonics of {base_frequency:g} Hz, "
                f"{duration:g} s requested)...")
    design = design_excitation(nominal, duration=duration, harmonics=harmonics, base_frequency=base_frequency,
                               seed=seed)
    tr = design.trajectory
    files: dict[str, Path] = {}
    path = out / EXCITATION_FILE
    with open(path, "wb") as fh:  # np.savez would append .npz to another name
        np.savez(fh, a=tr.a, b=tr.b, base_frequency=np.float64(tr.base_frequency), center=tr.center,
                 joint_names=np.array(nominal.joint_names, dtype=str), duration=np.float64(design.duration),
                 robot=np.array(nominal.name, dtype=str), condition_number=np.float64(design.condition_number))
    files["excitation"] = path
    plant, samples = None, None
    if simulate_plant:
        plant = simulated_plant_set(nominal).sample(plant_seed)
        _note(note, f"simulating {design.duration:g} s of log at {rate:g} Hz on {plant.name}...")
        log = simulate_log(plant, tr, design.duration, rate, SensorNoise(effort_noise_fraction=effort_noise_fraction),
                           plant_seed)
        files["log"] = log.save(out / LOG_FILE)
        samples = log.n_samples
        files["true_plant_urdf"] = plant.write_urdf(out / TRUE_URDF)
        meta = {
            "robot": nominal.name,
            "seed": plant_seed,
            "joints": list(nominal.joint_names),
            "viscous": plant.viscous,
            "coulomb": plant.coulomb,
            "masses": _masses(plant.robot),
            "set": "UncertaintySet(robot, mass=(0.8, 1.2), inertia=(0.8, 1.2), com_offset=0.01, viscous=(0.5, 2.0), "
                   "coulomb=(0.5, 3.0))",
            "units": {"viscous": "N·m·s/rad", "coulomb": "N·m", "masses": "kg"},
            "note": "the simulated plant: its inertias are true_plant.urdf; a check for simulated logs only",
        }
        write_atomic(out / TRUE_JSON, _dump(meta) + "\n")
        files["true_plant_json"] = out / TRUE_JSON
    return ExcitationRun(nominal, design, files, plant, plant_seed if simulate_plant else None, rate, samples,
                         time.perf_counter() - start, effort_noise_fraction)


# ---------------------------------------------------------------------------------------------------------------------
# the guarantee of a set
# ---------------------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class GuaranteeCheck:
    """The guarantee one uncertainty set gives at a control rate (:func:`guarantee_for`).

    Attributes:
        label: What set it is.
        uncertainty: The set's bounds.
        rate: Control rate [Hz].
        theta: θ per joint (from :func:`pinrobust.tune_theta`).
        psi_margin: The ``psi_margin`` that θ was tuned with.
        ultimate_bound: Guaranteed ultimate error ``δ_H`` (2.23) [rad] (joint-space error norm).
        gain_step: The tuning's predicted ``gain × h``.
        verdict: Verdict of the check run on the controller's own model at that θ.
        max_gain_step: Largest ``gain × h`` of that run.
        tried: ``(psi_margin, verdict)`` of each check run, in order.
        check_duration: Length of each check run [s].
    """

    label: str
    uncertainty: Uncertainty
    rate: float
    theta: np.ndarray
    psi_margin: float
    ultimate_bound: float
    gain_step: float
    verdict: str
    max_gain_step: float
    tried: tuple = ()
    check_duration: float = CHECK_DURATION

    @property
    def resolved(self) -> bool:
        """The check run resolved the law (its verdict is not ``unresolved``)."""
        return self.verdict != "unresolved"

    def to_json(self) -> dict:
        u = self.uncertainty
        return _strict({
            "label": self.label,
            "rate": self.rate,
            "r0": u.r0,
            "gamma": u.gamma,
            "r0_proven": u.proven,
            "confidence": u.confidence,
            "description": u.description,
            "theta": self.theta,
            "psi_margin": self.psi_margin,
            "ultimate_bound": self.ultimate_bound,
            "gain_step": self.gain_step,
            "check_verdict": self.verdict,
            "check_resolved": self.resolved,
            "check_max_gain_step": self.max_gain_step,
            "check_duration": self.check_duration,
            "check_runs": [{"psi_margin": m, "verdict": v} for m, v in self.tried],
        })


def demo_reference(robot: Robot) -> Sinusoid:
    """The demo's reference: a sinusoid of 0.3 rad at 0.3 Hz about ``robot.q0``."""
    return Sinusoid(center=robot.coordinates_from_q(robot.q0), amplitude=0.3, frequency=0.3)


def guarantee_for(
    robot: Robot,
    uncertainty: Uncertainty,
    reference: Reference,
    rate: float = 1000.0,
    psi_margins: Sequence[float] = PSI_MARGINS,
    label: str = "",
    check_duration: float = CHECK_DURATION,
) -> GuaranteeCheck:
    """θ for ``rate`` and the ultimate bound it guarantees, with ``psi_margin`` raised until a check run resolves.

    For each ``psi_margin`` in turn: θ by :func:`pinrobust.tune_theta`, then ``check_duration`` seconds of the
    law on ``robot`` itself (no true plant needed) from ``q0 + CHECK_OFFSET`` at ``dt = 1/rate``, its ``gain × h``
    checked at every step; the first resolved run (verdict not ``unresolved``) is kept, else the last one tried
    (``resolved`` False).

    Args:
        robot: The controller's model.
        uncertainty: Its bounds.
        reference: The reference.
        rate: Control rate [Hz].
        psi_margins: The ``psi_margin`` values to try, in order (each ≥ 1).
        label: Name of the set, for reports.
        check_duration: Length of each check run [s].
    """
    rate = positive_number("rate", rate, "the control rate, [Hz]")
    if not psi_margins:
        raise InvalidParameterError("psi_margins is empty; expected at least one psi_margin ≥ 1 to try")
    q0 = robot.q_from_coordinates(robot.coordinates_from_q(robot.q0) + CHECK_OFFSET)
    tried = []
    for margin in psi_margins:
        tune = tune_theta(robot, rate, reference, uncertainty, SIGMA, OMEGA, duration=REFERENCE_DURATION,
                          psi_margin=margin)
        law = RobustTracking(robot, sigma=SIGMA, omega=OMEGA, theta=tune.theta, uncertainty=uncertainty)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", StiffnessWarning)  # an unresolved run is what this loop looks for
            res = simulate(robot, law, reference, q0=q0, duration=check_duration, dt=1.0 / rate,
                           monitor_every=CHECK_MONITOR_EVERY, gain_every=1)  # gain × h at every step
        tried.append((float(margin), res.verdict))
        logger.debug("%s: psi_margin %g → θ max %.3g, check run %s (max gain × h %.3g)", label, margin,
                     float(np.max(tune.theta)), res.verdict, res.max_gain_step)
        if res.verdict != "unresolved":
            break
    return GuaranteeCheck(label, uncertainty, rate, tune.theta, float(margin), float(tune.delta_h),
                          float(tune.gain_step), res.verdict, float(res.max_gain_step), tuple(tried),
                          float(check_duration))


# ---------------------------------------------------------------------------------------------------------------------
# identify
# ---------------------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TruePlantCheck:
    """Whether the simulated true plant lies in the identified set (simulated logs only).

    Attributes:
        source: The ``true_plant.json`` it was read from.
        inside: Its base parameters (friction included) lie in the confidence ellipsoid.
        mahalanobis2: Their ``(β − β̂)ᵀ Σ⁻¹ (β − β̂)``.
        radius2: The ellipsoid's χ² radius (``inside`` iff ``mahalanobis2 ≤ radius2``).
        seed: The plant's seed.
    """

    source: Path
    inside: bool
    mahalanobis2: float
    radius2: float
    seed: Optional[int] = None

    def to_json(self) -> dict:
        return _strict({"source": str(self.source), "inside": self.inside, "mahalanobis2": self.mahalanobis2,
                        "chi2_radius": self.radius2, "seed": self.seed,
                        "note": "available only for simulated logs (true_plant.json from `pinrobust excite --simulate`)"})


@dataclass
class IdentificationRun:
    """What :func:`run_identification` found and wrote.

    Attributes:
        log_path: The log read.
        identification: The :class:`~pinrobust.identification.Identification`.
        identified: The guarantee of the identified set.
        apriori: The guarantee of the a-priori set ``Uncertainty.from_scaling(robot, APRIORI_SCALE)``.
        proven: The guarantee with ``r0`` proven at every configuration (``Identification.bounds()`` without
            configurations), or None when that proof gives ``r0 ≥ 0.5`` (:attr:`proven_refusal` says why).
        tube: The guarantee with ``r0`` proven over a tube around the reference (Proposition 4,
            ``Identification.bounds(region=...)``), or None when not asked for or refused (:attr:`tube_refusal`).
        tube_width: The tube's half-width [rad] (0: not asked for).
        true_plant: The true-plant check (simulated logs only; else None).
        files: The files written, by role.
        disturbance: The ``d`` given to the bounds [N·m] (after ``"residual"`` was resolved).
        elapsed: Wall time [s].
    """

    log_path: Path
    identification: Identification
    identified: GuaranteeCheck
    apriori: GuaranteeCheck
    true_plant: Optional[TruePlantCheck] = None
    files: dict[str, Path] = field(default_factory=dict)
    proven: Optional[GuaranteeCheck] = None
    proven_refusal: str = ""
    disturbance: float = 0.0
    elapsed: float = 0.0
    tube: Optional[GuaranteeCheck] = None
    tube_refusal: str = ""
    tube_width: float = 0.0

    @property
    def ratio(self) -> float:
        """A-priori guaranteed ultimate bound over the identified one."""
        return self.apriori.ultimate_bound / self.identified.ultimate_bound

    def to_json(self) -> dict:
        """``Identification.to_json()`` plus the set's bounds, both guarantees, their ratio and the true-plant check."""
        out = dict(self.identification.to_json())
        out.update({
            "log": str(self.log_path),
            "disturbance": self.disturbance,
            "guarantee": {
                "rate": self.identified.rate,
                "sigma": SIGMA,
                "omega": OMEGA,
                "reference": "Sinusoid(center=q0, amplitude=0.3 rad, frequency=0.3 Hz)",
                "identified": self.identified.to_json(),
                "apriori": self.apriori.to_json(),
                "ratio": self.ratio,
                "proven_every_configuration": None if self.proven is None else self.proven.to_json(),
                "proven_refusal": self.proven_refusal or None,
                "proven_over_tube": None if self.tube is None else dict(self.tube.to_json(), width=self.tube_width),
                "tube_refusal": self.tube_refusal or None,
                "units": "rad (joint-space error norm)",
            },
            "true_plant_check": None if self.true_plant is None else self.true_plant.to_json(),
            "files": {k: str(v) for k, v in self.files.items()},
            "elapsed": self.elapsed,
        })
        return _strict(out)

    def text(self) -> str:
        """The summary ``pinrobust identify`` prints (and writes to summary.txt)."""
        ident, g, a = self.identification, self.identified, self.apriori
        u = g.uncertainty
        lines = [ident.summary()]
        lines.append(f"uncertainty set: {ident.parameter_set.dimension} base parameters at confidence "
                     f"{ident.confidence:g}, d = {self.disturbance:.3g} N·m; r0 = {u.r0:.3g} "
                     f"{'PROVEN at every configuration' if u.proven else 'ESTIMATED over the region along the reference'}"
                     f" (γ = {u.gamma:.3g})")
        lines.append(f"  {u.description}")
        lines.append(f"guarantee at {g.rate:g} Hz (σ = {SIGMA:g}, ω = {OMEGA:g}; reference: sinusoid 0.3 rad at 0.3 Hz "
                     f"about q0), guaranteed ultimate |e| (δ_H):")
        for check in (g,) + tuple(c for c in (self.proven, self.tube) if c is not None) + (a,):
            note = "" if check.resolved else "  (NOT resolved even at the largest psi_margin: no test of the theorem)"
            lines.append(f"  {check.label:<34} {check.ultimate_bound:10.4g} rad   r0 = {check.uncertainty.r0:.3g}, "
                         f"θ max {float(np.max(check.theta)):.3g}, psi_margin {check.psi_margin:g}, check run "
                         f"{check.verdict} (max gain × h {check.max_gain_step:.3g}){note}")
        if self.proven is None:
            lines.append(f"  (no guarantee with r0 proven at every configuration: {self.proven_refusal})")
        if self.tube is not None:
            inside = self.tube.ultimate_bound < self.tube_width
            lines.append(f"  (r0 proven over the tube: for runs started on the reference at its velocity, whose "
                         f"guarantee δ_H {'<' if inside else '≥'} the tube's {self.tube_width:g} rad"
                         f"{'' if inside else ' — NOT admitted: widen the tube'})")
        elif self.tube_refusal:
            lines.append(f"  (no guarantee with r0 proven over the tube: {self.tube_refusal})")
        ratios = [f"with r0 proven {how}: {a.ultimate_bound / c.ultimate_bound:.3g}"
                  for how, c in (("at every configuration", self.proven), ("over the tube", self.tube)) if c is not None]
        lines.append(f"  ratio a-priori / identified: {self.ratio:.3g}" + (f" ({'; '.join(ratios)})" if ratios else ""))
        t = self.true_plant
        if t is not None:
            lines.append(f"true-plant check (simulated logs only, from {t.source}): the true plant's base parameters "
                         f"are {'INSIDE' if t.inside else 'OUTSIDE'} the {ident.confidence:g} set "
                         f"(Mahalanobis² {t.mahalanobis2:.3g} {'≤' if t.inside else '>'} χ² radius {t.radius2:.3g})")
        lines.extend(f"wrote {path}" for path in self.files.values())
        return "\n".join(lines)


def _disturbance(value) -> Union[float, str]:
    if isinstance(value, str) and value == "residual":
        return value
    try:
        d = float(value)
    except (TypeError, ValueError):
        d = math.nan
    if not (math.isfinite(d) and d >= 0):
        raise InvalidParameterError(f"disturbance must be a bound ≥ 0 [N·m] or 'residual', got {value!r}")
    return d


def run_identification(
    log_path: Union[str, Path],
    robot: Union[str, Robot],
    out: Union[str, Path, Callable[[], Path]],
    confidence: float = 0.95,
    cutoff: float = 10.0,
    min_speed: float = 0.05,
    topic: Optional[str] = None,
    drop_nan: bool = False,
    disturbance: Union[float, str] = 0.0,
    rate: float = 1000.0,
    note: Note = None,
    tube_width: float = 0.1,
) -> IdentificationRun:
    """Identify ``robot`` from the log at ``log_path``, derive the guarantee, compare, write the results to ``out``.

    Everything that can be checked before the identification is (the confidence, the robot, the rate, the
    disturbance, the log and its joints, a true plant beside the log), so a mistake costs no waiting.

    Args:
        log_path: A CSV, NPZ or ROS 2 bag (:func:`~pinrobust.identification.read_log`).
        robot: The nominal robot: a name or URDF path, or a Robot.
        out: The results folder, or a callable that creates it and returns its path (called once the
            inputs are checked, e.g. ``lambda: prepare_out(...)``).
        confidence: Probability that the set holds the true parameters, in (0, 1).
        cutoff: Low-pass cut-off of q, q̇ [Hz].
        min_speed: Joint equations with ``|q̇_i|`` below this [rad/s] are dropped.
        topic: The bag's JointState topic (bags only).
        drop_nan: Drop samples with NaN entries instead of refusing the log.
        disturbance: ``d`` [N·m] for the bounds, or ``"residual"``.
        rate: Control rate of the guarantee [Hz].
        note: Where progress lines go (default: the log).
        tube_width: Half-width [rad] of the tube around the reference to prove ``r0`` over (Proposition 4 of
            docs/identification.md; about 20 s on the UR5); 0 skips it.

    Raises:
        IdentificationError: a confidence outside (0, 1); a malformed true-plant file beside the log;
            what :func:`~pinrobust.identification.identify` refuses.
        LogError: the log cannot be read or lacks one of the robot's joints (named).
        UnknownRobotError: ``robot`` is not a robot name or URDF path.
        InvalidParameterError: a rate or disturbance out of range.
    """
    start = time.perf_counter()
    confidence = check_confidence(confidence)
    rate = positive_number("rate", rate, "the control rate, [Hz]")
    tube_width = real_number("tube_width", tube_width, "the tube's half-width [rad], 0 to skip")
    if tube_width < 0:
        raise InvalidParameterError(f"tube_width must be ≥ 0 [rad] (0 skips the proof over the tube), got {tube_width}")
    disturbance = _disturbance(disturbance)
    nominal = _load_robot(robot)
    log_path = Path(log_path)
    true_plant = read_true_plant(log_path.parent)  # a bag folder's plant sits beside the folder too
    _note(note, f"reading {log_path}...")
    log = read_log(log_path, joints=nominal.joint_names, topic=topic, drop_nan=drop_nan)
    out = Path(out() if callable(out) else out)
    _note(note, f"identifying {nominal.name} from {log.n_samples} samples ({log.duration:g} s)...")
    ident = identify(nominal, log, confidence=confidence, cutoff=cutoff, min_speed=min_speed)
    d = ident.residual_bound if disturbance == "residual" else float(disturbance)

    _note(note, "bounds along the reference and the guarantee at the control rate...")
    ref = demo_reference(nominal)
    unc = ident.bounds(disturbance=d, configurations=ident.configurations_along(ref, REFERENCE_DURATION))
    identified = guarantee_for(ident.robot, unc, ref, rate, PSI_MARGINS, label=f"identified ({confidence:g} set)")
    proven, refusal = None, ""
    try:
        unc_proven = ident.bounds(disturbance=d)
        proven = guarantee_for(ident.robot, unc_proven, ref, rate, PSI_MARGINS,
                               label="identified, r0 proven everywhere")
    except UncertaintyTooLargeError as err:
        refusal = str(err)
    tube, tube_refusal = None, ""
    if tube_width:
        _note(note, f"r0 proven over the {tube_width:g} rad tube around the reference...")
        try:
            unc_tube = ident.bounds(disturbance=d, region=ident.tube_along(ref, REFERENCE_DURATION, tube_width))
            tube = guarantee_for(ident.robot, unc_tube, ref, rate, PSI_MARGINS,
                                 label="identified, r0 proven over tube")
        except (IdentificationError, UncertaintyTooLargeError) as err:
            tube_refusal = str(err)
    prior = Uncertainty.from_scaling(nominal, APRIORI_SCALE)
    apriori = guarantee_for(nominal, prior, ref, rate, (PSI_MARGINS[0],),
                            label=f"a-priori ×[{APRIORI_SCALE[0]:g}, {APRIORI_SCALE[1]:g}] (inertia only)")

    check = None
    if true_plant is not None:
        ps = ident.parameter_set
        try:
            m2 = ps.mahalanobis2(ps.base.values(true_plant))
        except (ValueError, IndexError) as err:  # another robot's plant
            raise IdentificationError(f"the true plant beside the log ({log_path.parent / TRUE_JSON}) does not fit "
                                      f"{nominal.name} ({err}); expected the plant of `pinrobust excite --simulate "
                                      f"--robot {nominal.name}`") from None
        check = TruePlantCheck(log_path.parent / TRUE_JSON, bool(ident.covers(true_plant)), m2, ps.radius ** 2,
                               true_plant.seed)

    files = {"urdf": out / IDENTIFIED_URDF, "json": out / IDENTIFICATION_JSON, "summary": out / SUMMARY}
    ident.write_urdf(files["urdf"])
    reloaded = load_robot(files["urdf"])  # what a user will do: it must load and carry the identified masses
    got, want = _masses(reloaded), _masses(ident.robot)
    if list(got) != list(want) or not np.allclose(list(got.values()), list(want.values()), rtol=1e-9, atol=0):
        raise IdentificationError(f"{files['urdf']} reloads with masses {got}, not the identified {want}; "
                                  f"expected write_urdf to round-trip the inertial parameters")
    run = IdentificationRun(log_path, ident, identified, apriori, check, files, disturbance=d, proven=proven,
                            proven_refusal=refusal, tube=tube, tube_refusal=tube_refusal, tube_width=float(tube_width))
    run.elapsed = time.perf_counter() - start
    write_atomic(files["json"], _dump(run.to_json()) + "\n")
    write_atomic(files["summary"], run.text() + "\n")
    return run
