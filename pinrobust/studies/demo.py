"""The demo (``pinrobust demo``): a perturbed robot following a sinusoid under the robust law
(continuous and zero-order hold), under the sampled-data law with its proven certificate at the same
rate, and under computed torque, on the same plant.

:meth:`Demo.build` draws the true plant and declares the proven uncertainty set; :meth:`Demo.run`
tunes θ, proves the sampled law's certificate and simulates; :meth:`Demo.header` and
:meth:`DemoRuns.table` are the text ``pinrobust demo`` prints. The reference starts at rest, as a
real motion does: the robust runs start at rest 0.05 rad off it, the certified run at rest on it
(its certificate admits starts inside its box).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Optional

import numpy as np

from ..controllers import ComputedTorque, RobustTracking, SampledRobustTracking
from ..exceptions import PinrobustError
from ..references import Sinusoid
from ..robot import Robot, load_robot
from ..simulation import SimulationResult, simulate
from ..simulation.stepping import urdf_effort_limits
from ..tuning import ThetaTuning, tune_theta
from ..uncertainty import TruePlant, Uncertainty, perturb_inertia

__all__ = ["Demo", "DemoRuns", "COMPUTED_TORQUE"]

#: Label of the computed-torque run in :attr:`DemoRuns.runs`.
COMPUTED_TORQUE = "computed torque, continuous"


def _fmt(x: float, spec: str = ".3g") -> str:
    return "—" if x is None or not np.isfinite(x) else format(x, spec)


def _row(label: str, res: SimulationResult) -> str:
    robust = res.guarantee is not None or res.certificate is not None
    return (
        f"{label:<34} {_fmt(res.ultimate_error):>12} {_fmt(res.ultimate_bound):>12} "
        f"{_fmt(res.max_ratio):>10} {('yes' if res.assumptions_held else 'NO') if robust else '—':>11} "
        f"{res.verdict:>13}"
    )


@dataclass
class DemoRuns:
    """What :meth:`Demo.run` simulated: results by label (the robust continuous run first)."""

    runs: dict[str, SimulationResult]
    tune: ThetaTuning
    elapsed: float
    certificate: object = None  #: the sampled law's :class:`~pinrobust.sampled_certificate.SampledCertificate`
    certificate_note: str = ""  #: what it certifies, its torque bound against the effort limits (or why none)

    @property
    def robust(self) -> SimulationResult:
        """The robust law in continuous mode."""
        return next(iter(self.runs.values()))

    @property
    def computed_torque(self) -> SimulationResult:
        return self.runs[COMPUTED_TORQUE]

    @property
    def tail_component_error(self) -> np.ndarray:
        """Per joint, the robust run's max |e_i| over the last third of the run [rad]."""
        return np.max(np.abs(self.robust.e[self.robust._tail]), axis=0)

    @property
    def improvement(self) -> float:
        """Computed torque's ultimate error over the robust law's."""
        return self.computed_torque.ultimate_error / self.robust.ultimate_error

    def table(self) -> str:
        """Achieved vs guaranteed error per run, θ, and how the verdict reads (what the demo prints)."""
        lines = [
            f"\n{'controller':<34} {'ultimate|e|':>12} {'guaranteed':>12} {'max|e|/bd':>10} "
            f"{'assumptions':>11} {'verdict':>13}",
            "-" * 96,
            *(_row(label, res) for label, res in self.runs.items()),
            f"\nultimate |e| = max over the last third of the run [rad]; guaranteed = δ_H of (2.24), or for the sampled "
            f"law |b∞| of its certificate (|ẽ∞|, Theorem 3's per-joint bounds, when they are proven).\n"
            f"θ tuned for the rate (docs/guarantee.md, stiffness): {np.array2string(self.tune.theta, precision=3)}; per joint, "
            f"achieved max |e_i| in the tail {np.array2string(self.tail_component_error, precision=1)}"
            f"\nvs guaranteed θ_i√(γ/4β_H) {np.array2string(self.tune.component_ultimate, precision=2)}."
            f"\nrobust law: {self.improvement:.0f}× smaller ultimate error than computed "
            f"torque on the same plant.\n"
            f"verdict: 'held' = |e(t)| ≤ (2.24) at every step of a continuous run that reached its end, "
            f"resolved the law and whose declared\nbounds the monitor confirmed (all evaluated, not assumed), or, for "
            f"the sampled law, |e_i(t)| ≤ b_i(t) of its proven certificate (and ≤ Theorem 3's b̃_i(t)) at every step;\n"
            f"'sampled' = zero-order hold of the continuous law, outside Theorem 2.1 (docs/sampled-data.md), shown for what "
            f"hardware would do.",
            *([self.certificate_note] if self.certificate_note else []),
            f"({self.elapsed:.1f} s of simulation and proof)",
        ]
        return "\n".join(lines)


@dataclass
class Demo:
    """The demo's setup: nominal robot, true plant, declared set, reference, start and poles."""

    robot: Robot
    plant: TruePlant
    scale: tuple[float, float]
    uncertainty: Uncertainty
    reference: Sinusoid
    q0: np.ndarray
    sigma: float = -4.0
    omega: float = 4.0

    @classmethod
    def build(cls, robot_name: str = "ur5", scale: tuple[float, float] = (0.8, 1.4), seed: int = 0) -> "Demo":
        """Load ``robot_name``, draw its per-body inertia factors in ``scale`` (seed ``seed``), declare ``scale``.

        Args:
            robot_name: Robot to load.
            scale: Range of the per-body inertia factors, both of the true plant and of
                the declared (proven) uncertainty set.
            seed: Seed of the true plant.
        """
        robot = load_robot(robot_name)
        plant = perturb_inertia(robot, scale=scale, seed=seed)
        unc = Uncertainty.from_scaling(robot, scale, phi="cholesky")
        # in joint coordinates (nv: a continuous joint's (cos, sin) pair is one angle); phase π/2: the reference
        # starts at rest (at q0 + 0.3), as a real motion does
        ref = Sinusoid(center=robot.coordinates_from_q(robot.q0), amplitude=0.3, frequency=0.3, phase=math.pi / 2)
        return cls(robot, plant, tuple(scale), unc, ref, robot.q_from_coordinates(ref(0.0)[0] + 0.05))

    def header(self, duration: float) -> str:
        """The plant, the declared set, the poles and the reference (printed before the runs)."""
        return (
            f"pinrobust demo — {self.robot.name} ({self.robot.nv} joints); true plant: body inertias × "
            f"{np.array2string(self.plant.inertia_scales, precision=2)}\n"
            f"declared set: factors in [{self.scale[0]}, {self.scale[1]}] → proven r0 = {self.uncertainty.r0:.2f}, "
            f"proven ψ̄_N(q, q̇), Φ = Cholesky; poles σ ± jω = {self.sigma} ± {self.omega}j\n"
            f"reference: sinusoid 0.3 rad at 0.3 Hz about q0, starting at rest; robust runs start at rest 0.05 rad off "
            f"it, {duration} s"
        )

    def run(self, duration: float = 3.0, dt: float = 2e-4, zoh_rate: Optional[float] = 1000.0,
            certify: bool = True) -> DemoRuns:
        """Robust law (θ from :func:`tune_theta`) in continuous mode and, unless ``zoh_rate`` is ``None``,
        under zero-order hold at ``zoh_rate`` [Hz] and (``certify``) the sampled-data law at that rate with its
        certificate proven first (:meth:`~pinrobust.SampledRobustTracking.certify`: about 10 s at 1 kHz);
        then computed torque. ``dt`` is the RK4 step [s]."""
        robot, plant, unc, ref, q0 = self.robot, self.plant, self.uncertainty, self.reference, self.q0
        sigma, omega = self.sigma, self.omega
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
        cert, note = None, ""
        if zoh_rate and certify:
            cert, note, res = self._certified_run(zoh_rate, duration, dt)
            runs[f"sampled law, ZOH {zoh_rate / 1e3:g} kHz"] = res
        ct = ComputedTorque(robot, sigma, omega)
        runs[COMPUTED_TORQUE] = simulate(plant, ct, ref, q0=q0, duration=duration, dt=dt)
        return DemoRuns(runs, tune, time.perf_counter() - t_start, cert, note)

    def _certified_run(self, rate: float, duration: float, dt: float):
        """The sampled law at ``rate`` [Hz]: its certificate (the tube closed by iteration from a narrow one), a run
        from rest on the reference, and one line on what was certified (bound, torque against the effort limits)."""
        robot, ref = self.robot, self.reference
        law = SampledRobustTracking(robot, 1.0 / rate, self.sigma, self.omega, self.uncertainty, phi_norm="exact")
        refused = ""
        try:
            cert = law.certify(ref)  # one period of the reference, the tube closed by iteration
        except (NotImplementedError, PinrobustError) as exc:  # a robot or set the tube proof does not cover yet
            cert, refused = None, str(exc)
        per_joint, why_pj = None, ""
        if cert is not None and cert.holds:
            try:  # Theorem 3 on top (A6 proven over the same tube, ~15 s on the UR5): per-joint bounds
                per_joint = law.certify_per_joint()
                why_pj = "" if per_joint.proven else ", ".join(per_joint.failed)
            except (NotImplementedError, PinrobustError) as exc:  # a set or robot the A6 proof does not cover yet
                why_pj = str(exc)
        yd0, yd_dot0, _ = ref(0.0)
        res = simulate(self.plant, law, ref, q0=robot.q_from_coordinates(yd0), v0=yd_dot0, duration=duration, dt=dt,
                       mode="zoh", control_rate=rate, monitor_every=5)
        if res.certificate is None:
            reason = refused or law.why_not_certified or "the run is not covered (simulate logged why)"
            return None, f"sampled law at {rate / 1e3:g} kHz: no certificate ({reason}).", res
        lim = urdf_effort_limits(robot)
        pj = res.per_joint
        tb = cert.torque_bound() if pj is None else pj.run_torque_bound(pj.start_Z(0.0))
        excess = "" if lim is None else cert.torque_excess(lim, tau=tb)
        fits = ("not checked: the URDF gives no effort limits" if lim is None else
                f"ABOVE the URDF effort limits ({excess}): a loop that saturates there is outside the certificate"
                if excess else "within the URDF effort limits")
        bounds = (f"b_i∞ = {np.array2string(cert.ultimate, precision=3)} rad" if pj is None else
                  f"per joint (Theorem 3, proven) ẽ_i∞ = "
                  f"{np.array2string(pj.ultimate, formatter={'float_kind': lambda x: f'{x:.2g}'})} rad, against "
                  f"the whitened Theorem 2's max b_i∞ = {np.max(cert.ultimate):.3g}")
        note = (f"sampled law at {rate / 1e3:g} kHz: proven certificate (docs/sampled-data.md) {bounds}"
                + (f" (no Theorem 3: {why_pj})" if why_pj else "") + f"; its torque bound "
                f"{np.array2string(tb, precision=0)} N·m is {fits}. It assumes exact measurements unless told noise "
                f"bounds (certify(reference, velocity_noise=ε_v, position_noise=ε_q), pinrobust simulate --velocity-noise "
                f"V --position-noise P). A velocity "
                f"error of 0.01 rad/s moves the torque by up to {0.01 * np.max(cert.noise_torque_gain()):.0f} N·m "
                f"(the thin layer passes noise divided by h; a boundary layer θ, theta=θ or --layer, divides it by "
                f"h + θ for a bound about (h + θ)/h wider).")
        return cert, note, res

