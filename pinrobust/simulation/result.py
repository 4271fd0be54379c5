"""The record of one simulated run: :class:`SimulationResult`, its summaries and :data:`BOUND_RTOL`.

Arrays have one row per recorded integrator step; the summaries (``max_error``,
``bound_held``, ``verdict``...) are computed from them on demand, and
:meth:`SimulationResult.summary` gives them as a :class:`RunSummary`: a dict of
strict JSON values (no NaN) that prints as a short table (and as an HTML table in
a notebook). ``repr(res)`` is one line; :func:`exact_bound_applies` says when the
exact-model bound (2.25) covers a run.
"""

from __future__ import annotations

import html
import math
import textwrap
from dataclasses import dataclass
from typing import Optional

import numpy as np

from ..controllers import SAFE_GAIN_STEP, ComputedTorque, RobustTracking
from ..error_functions import JointSpaceError
from ..guarantee import Guarantee
from ..robot import Robot
from ..uncertainty.monitor import RTOL as MONITOR_RTOL
from .noise import largest_noise
from .verdict import VERDICTS, theorem_verdict

__all__ = ["SimulationResult", "RunSummary", "BOUND_RTOL", "exact_bound_applies"]

#: Relative slack when comparing ``|e(t)|`` with a bound: RK4 at the steps the
#: simulator accepts has a local error far below 1e-6 of the bounds checked.
BOUND_RTOL = 1e-6


def _json_value(x: object) -> object:
    """A summary value as strict JSON allows it: non-finite floats become ``None``."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def exact_bound_applies(controller: object, plant: Robot, disturbed: bool, continuous: bool) -> bool:
    """The exact-model bound (2.25) covers the run: the plant *is* the controller's model.

    True for a continuous-mode run of :class:`~pinrobust.ComputedTorque` or
    :class:`~pinrobust.RobustTracking` on a plant with the nominal model's inertias
    (every joint's, compared exactly) and no disturbance (no friction, no ``D(t)``).
    On a perturbed plant computed torque has no theorem at all, and a sampled loop
    is outside both bounds.

    Args:
        controller: The controller of the run.
        plant: The plant's rigid-body model.
        disturbed: A disturbance ``D(t, q, q̇)`` acted on the plant.
        continuous: The controller ran at every integrator stage (no zero-order hold).
    """
    if not continuous or disturbed or not isinstance(controller, (ComputedTorque, RobustTracking)):
        return False
    nominal = controller.robot.model
    if plant.model is nominal:
        return True
    if plant.model.njoints != nominal.njoints:
        return False
    return all(np.array_equal(a.toDynamicParameters(), b.toDynamicParameters())
               for a, b in zip(plant.model.inertias, nominal.inertias))


def _fmt(x: object, units: str = "") -> str:
    """A summary value for the table: floats to 3 significant digits with their unit, ``None``/NaN as "—"."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        return f"{x:.3g}{' ' + units if units else ''}"
    return str(x)


class RunSummary(dict):
    """The summary of a run: a dict of strict JSON values (``json.dumps`` takes it as it is)
    that prints as a short table (``str``/``repr``) and shows as an HTML table in a notebook.

    The table's rows are :attr:`ROWS` (a key, its label and whether it carries the error's unit);
    every key stays available, e.g. ``summary["verdict"]``.
    """

    #: (key, label, in units of e) of the rows the table shows, in order
    ROWS = (
        ("max_error", "max |e|", True),
        ("ultimate_error", "ultimate |e| (end of run)", True),
        ("ultimate_bound", "guaranteed ultimate bound", True),
        ("max_ratio", "max |e| / bound (2.24)", False),
        ("assumptions_held", "declared bounds held (monitor)", False),
        ("max_gain_step", f"max gain × h (≤ {SAFE_GAIN_STEP:g} resolves)", False),
        ("verdict", "Theorem 2.1 verdict", False),
    )

    def _title(self) -> str:
        name = str(self.get("controller", "")).split("(")[0] or "run"
        text = (f"{name} on {self.get('plant', '')!r}: {self.get('mode', '')}, "
                f"{_fmt(self.get('duration'))} s ({self.get('steps', 0)} steps)")
        return text + (f", stopped: {self['stopped']}" if self.get("stopped") else "")

    def _rows(self) -> list[tuple[str, str]]:
        units = str(self.get("units", ""))
        rows = [(label, _fmt(self.get(key), units if with_units else "")) for key, label, with_units in self.ROWS]
        if not self.get("monitored", True):  # "no" would read as "the plant broke them"
            rows = [(label, "— (not monitored)" if key == "assumptions_held" else value)
                    for (label, value), (key, _, _) in zip(rows, self.ROWS)]
        if str(self.get("controller", "")).startswith("SampledRobustTracking"):  # its guarantee is the certificate's
            names = {"max_ratio": "max |e| / bound (I21)", "verdict": "certificate verdict"}
            rows = [(names.get(key, label), value) for (label, value), (key, _, _) in zip(rows, self.ROWS)]
            if self.get("max_joint_bound") is not None:  # |b∞|₂ and the largest b_i∞: the two numbers docs quote
                rows = [(label, f"{value} (|b∞|₂; largest joint {_fmt(self['max_joint_bound'], units)})"
                         if key == "ultimate_bound" else value) for (label, value), (key, _, _) in zip(rows, self.ROWS)]
        if self.get("max_velocity_noise"):  # the law was fed q̇ + n: say how much
            rows.append(("max velocity noise |n_k|", f"{_fmt(self['max_velocity_noise'])} rad/s"))
        if self.get("max_position_noise"):  # the law was fed q + δ
            rows.append(("max position noise |δ_k|", f"{_fmt(self['max_position_noise'])} rad"))
        return rows

    def table(self) -> str:
        """The summary as a small plain-text table (a title line, one row per :attr:`ROWS` entry)."""
        rows = self._rows()
        width = max(len(label) for label, _ in rows)
        lines = [self._title()] + [f"  {label:<{width}}  {value}" for label, value in rows]
        verdict = self.get("verdict")
        if verdict in VERDICTS:
            lines += textwrap.wrap(f"{verdict}: {VERDICTS[verdict]}", 92, initial_indent="  ", subsequent_indent="    ")
        if self.get("why_no_certificate"):  # a certified law's run the certificate does not cover: why
            lines += textwrap.wrap(f"no certificate: the sampled law's certificate {self['why_no_certificate']}", 92,
                                   initial_indent="  ", subsequent_indent="    ")
        return "\n".join(lines)

    __str__ = table
    __repr__ = table

    def _repr_html_(self) -> str:
        """The summary as an HTML table (what a notebook shows)."""
        cells = "".join(f"<tr><th style='text-align:left'>{html.escape(label)}</th><td>{html.escape(value)}</td></tr>"
                        for label, value in self._rows())
        verdict = self.get("verdict")
        meaning = (f"<tr><td colspan='2'><i>{html.escape(str(verdict))}</i>: {html.escape(VERDICTS[verdict])}</td></tr>"
                   if verdict in VERDICTS else "")
        return (f"<table><caption style='text-align:left'>{html.escape(self._title())}</caption>"
                f"{cells}{meaning}</table>")


def _max_ratio(err: np.ndarray, bound: np.ndarray) -> float:
    """``max err / bound``; a zero bound (the sampled-law certificate's at t = 0 from the reference) is met only by a
    zero error (ratio 0), any other error over it is ``inf``."""
    return float(np.max(np.divide(err, bound, out=np.where(err > 0, math.inf, 0.0), where=bound > 0)))


@dataclass
class SimulationResult:
    """Time series and summaries of one simulated run.

    Arrays have one row per recorded integrator step (``t[k]`` is the start of
    the step; ``u[k]`` the torque applied over its first stage).

    Attributes:
        t: Times [s], shape ``(T,)``.
        q, v: Plant configuration and velocity, ``(T, nq)``, ``(T, nv)``.
        e, e_dot: Tracking error and its rate, ``(T, m)``.
        u, k1, k2: Torque and its two terms [N·m], ``(T, nv)``.
        w_norm: ``|W|`` (3.28), ``(T,)``; saturation above 1.
        psi: ``ψ`` (3.24), ``(T,)``.
        bound: (2.24) at ``t`` (``nan`` for controllers without a guarantee).
        exact_bound: (2.25) at ``t`` (valid with no model error).
        component_bound: Remark 3.2 per-component bounds, ``(T, m)``.
        gain_step: ``λ_max(G) × h`` where evaluated (``nan`` elsewhere), ``(T,)``.
        r_actual, psi_actual, psi_declared: Assumption monitor along the run.
        velocity_noise: The velocity measurement noise the law was fed, per step, or ``None``.
        position_noise: The position measurement noise the law was fed, per step, or ``None``.
        why_no_certificate: Why the sampled law's certificate does not cover the run ("" when it does).
        mass_spectrum: The monitor's extreme eigenvalues ``(λ_lo, λ_hi)`` of ``L⁻¹ΔML⁻ᵀ`` per step, ``(T, 2)``: for the
            sampled-data certificate's one-sided bounds ``−a M̂ ⪯ ΔM ⪯ b M̂``.
        stopped: Why the run stopped early (``None`` if it ran to the end); the
            arrays hold the steps before the stop.
        stop_error: The package exception that stopped it (e.g.
            :class:`~pinrobust.exceptions.SingularErrorJacobianError`, with ``q`` and the
            condition number), or ``None``.
        mode, dt, control_period, integrator: How it was run.
        guarantee: The :class:`~pinrobust.guarantee.Guarantee` of the run, or ``None``.
        error_function: The controller's :class:`~pinrobust.ErrorFunction` (its
            ``units`` label the error), or ``None`` when not known.
        exact_bound_applies: Whether (2.25) covers the run (:func:`exact_bound_applies`:
            the plant is the controller's model); ``None`` when not known.
        plant_engine: Whose forward dynamics integrated the plant (``"pinocchio"`` or
            ``"mujoco"``).
        certificate: The sampled law's :class:`~pinrobust.sampled_certificate.SampledCertificate` when it
            covers the run (a ZOH run at its period whose start it admits), or ``None``: then ``bound`` is
            ``|b(t)|`` and ``component_bound`` the per-joint ``b_i(t)`` of (I21).
        per_joint: The law's proven Theorem 3 (:class:`~pinrobust.per_joint_certificate.PerJointBound`,
            :meth:`~pinrobust.SampledRobustTracking.certify_per_joint`) when it refines that certificate, or ``None``:
            then ``component_bound`` is ``min(b_i(t), b̃_i(t))`` and the ultimate bounds are Theorem 3's.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    e: np.ndarray
    e_dot: np.ndarray
    u: np.ndarray
    k1: np.ndarray
    k2: np.ndarray
    w_norm: np.ndarray
    psi: np.ndarray
    bound: np.ndarray
    exact_bound: np.ndarray
    component_bound: np.ndarray
    gain_step: np.ndarray
    r_actual: np.ndarray
    psi_actual: np.ndarray
    psi_declared: np.ndarray
    r0: float
    mode: str
    dt: float
    control_period: float
    integrator: str
    guarantee: Optional[Guarantee]
    controller: str = ""
    plant: str = ""
    tail_fraction: float = 1.0 / 3.0
    stopped: Optional[str] = None
    stop_error: Optional[Exception] = None
    error_function: Optional[object] = None
    exact_bound_applies: Optional[bool] = None
    plant_engine: str = "pinocchio"
    certificate: Optional[object] = None
    per_joint: Optional[object] = None
    #: The certificate's bound on ``|u_k,i|`` [N·m] for this run (Theorem 3's when :attr:`per_joint` is set), or ``None``
    torque_bound: Optional[np.ndarray] = None
    mass_spectrum: Optional[np.ndarray] = None  #: monitor: ``(λ_lo, λ_hi)`` of ``L⁻¹ΔML⁻ᵀ`` per step, ``(T, 2)``
    #: The velocity measurement noise ``n_k`` [rad/s] the controller was fed at the sample each step belongs to,
    #: ``(T, nv)``, or ``None`` for a run without noise (``simulate(velocity_noise=)``).
    velocity_noise: Optional[np.ndarray] = None
    #: The position measurement noise ``δ_k`` [rad] the controller was fed (``q_k + δ_k``), ``(T, nv)``, or ``None``
    #: (``simulate(position_noise=)``).
    position_noise: Optional[np.ndarray] = None
    #: Why the sampled law's certificate does not cover this run ("" when it does, or for a law without one): the
    #: reason a certified law's run is ``n/a``, as :func:`simulate` logged it.
    why_no_certificate: str = ""

    @property
    def joint_space(self) -> bool:
        """The tracked error was the joint-space one (``e = yd − q``)."""
        return self.error_function is None or isinstance(self.error_function, JointSpaceError)

    @property
    def units(self) -> str:
        """Unit of ``e``: ``"rad"``, ``"m"``, ``"rad, m"``... from the error function (``"units of e"`` if unknown)."""
        return str(getattr(self.error_function, "units", None) or "units of e")

    @property
    def duration(self) -> float:
        """Simulated time covered by the record [s] (``t[-1] + dt``; 0 when nothing was recorded)."""
        return float(self.t[-1] + self.dt) if len(self.t) else 0.0

    # -- summaries -------------------------------------------------------------
    @property
    def error_norm(self) -> np.ndarray:
        """``|e(t)|`` (Euclidean norm), shape ``(T,)``."""
        return np.linalg.norm(self.e, axis=1)

    @property
    def steps(self) -> int:
        """Number of recorded steps (fewer than asked when the run :attr:`stopped`)."""
        return len(self.t)

    @property
    def _tail(self) -> slice:
        start = int(len(self.t) * (1.0 - self.tail_fraction))
        return slice(min(start, max(len(self.t) - 1, 0)), None)

    @property
    def max_error(self) -> float:
        """``max_t |e(t)|`` (``nan`` when nothing was recorded)."""
        return float(np.max(self.error_norm)) if self.steps else math.nan

    @property
    def ultimate_error(self) -> float:
        """``max |e|`` over the last :attr:`tail_fraction` of the run (``nan`` when nothing was recorded)."""
        return float(np.max(self.error_norm[self._tail])) if self.steps else math.nan

    @property
    def ultimate_bound(self) -> float:
        """The guaranteed ultimate error ``δ_E + δ_H`` (``|b∞|`` of a sampled-law certificate, Theorem 3's ``|ẽ∞|`` when
        it is proven; ``nan`` without one)."""
        if self.certificate is not None:
            return float(np.linalg.norm(self._joint_ultimate))
        return self.guarantee.ultimate if self.guarantee is not None else math.nan

    @property
    def max_joint_bound(self) -> float:
        """``max_i b_i∞`` [rad] of the sampled law's certificate, the largest per-joint ultimate bound (what the docs
        quote as "max b_i∞"; :attr:`ultimate_bound` is ``|b∞|₂``); ``nan`` without a certificate."""
        return float(np.max(self._joint_ultimate)) if self.certificate is not None else math.nan

    @property
    def _joint_ultimate(self) -> np.ndarray:
        """Per joint, the certificate's ``b_i∞`` or, with a proven Theorem 3, ``min(b_i∞, ẽ_i∞)``."""
        return self.per_joint.ultimate if self.per_joint is not None else self.certificate.ultimate

    @property
    def max_ratio(self) -> float:
        """``max_t |e(t)| / bound(t)`` (≤ 1 when the bound held; ``nan`` without a bound)."""
        if not self.steps or not np.all(np.isfinite(self.bound)):
            return math.nan
        return _max_ratio(self.error_norm, self.bound)

    @property
    def bound_held(self) -> bool:
        """``|e(t)| ≤ (2.24)`` at every recorded step (within :data:`BOUND_RTOL`); False when nothing was recorded."""
        if not self.steps or not np.all(np.isfinite(self.bound)):
            return False
        held = bool(np.all(self.error_norm <= self.bound * (1.0 + BOUND_RTOL)))
        if self.certificate is not None:  # the certificate's statement is per joint (I21)
            held = held and self.component_bound_held
        return held

    @property
    def max_component_ratio(self) -> float:
        """``max_{t,i} |e_i(t)| / (θ_i |v(t)|-bound)`` (Remark 3.2; the certificate's ``b_i(t)`` for the sampled law;
        ≤ 1 when held)."""
        if not self.steps or not np.all(np.isfinite(self.component_bound)):
            return math.nan
        return _max_ratio(np.abs(self.e), self.component_bound)

    @property
    def component_bound_held(self) -> bool:
        """``|e_i(t)| ≤ θ_i |v(t)|``-bound (Remark 3.2) for every component and recorded step."""
        ratio = self.max_component_ratio
        return math.isfinite(ratio) and ratio <= 1.0 + BOUND_RTOL

    @property
    def exact_bound_held(self) -> bool:
        """``|e(t)| ≤ (2.25)`` at every recorded step (meaningful with an exact model)."""
        return self.steps > 0 and bool(np.all(self.error_norm <= self.exact_bound * (1.0 + BOUND_RTOL) + 1e-12))

    @property
    def monitored(self) -> bool:
        """The assumption monitor evaluated at least one step."""
        return bool(np.any(~np.isnan(self.r_actual)))

    @property
    def assumptions_held(self) -> bool:
        """The declared ``r0`` and ``ψ̄_N`` bounded the actual model error at every monitored step — and, for a run
        checked against a sampled-data certificate, its one-sided bounds ``−a M̂ ⪯ ΔM ⪯ b M̂`` too (the proof uses
        ``(a, b)``, which ``r ≤ r0`` does not imply when ``a < r0`` or the law's r0 was widened).

        False when the monitor never ran (``monitor_every=0``) or a monitored value is not finite.
        """
        mask = ~np.isnan(self.r_actual)
        if not np.any(mask):
            return False
        slack = MONITOR_RTOL  # the monitor's own comparison (AssumptionSample.held)
        ok_r = self.r_actual[mask] <= self.r0 * (1 + slack) + slack
        ok_p = self.psi_actual[mask] <= self.psi_declared[mask] * (1 + slack) + slack
        ok = bool(np.all(ok_r) and np.all(ok_p))
        if ok and self.certificate is not None:
            if self.mass_spectrum is None:
                return False  # not monitored: nothing shows the proof's (a, b) held
            a, b = self.certificate.mass_bounds or (self.certificate.r0, self.certificate.r0)
            lo, hi = self.mass_spectrum[mask, 0], self.mass_spectrum[mask, 1]
            ok = bool(np.all(lo >= -(a * (1 + slack) + slack)) and np.all(hi <= b * (1 + slack) + slack))
        return ok

    @property
    def max_gain_step(self) -> float:
        """Largest ``λ_max(G) × h`` seen (``nan`` when not evaluated; ``inf`` when it overflowed)."""
        g = self.gain_step[~np.isnan(self.gain_step)]
        return float(np.max(g)) if g.size else math.nan

    @property
    def gain_evaluated(self) -> bool:
        """The stiffness check ``gain × h`` ran at least once (``gain_every > 0``, a robust law)."""
        return bool(np.any(~np.isnan(self.gain_step)))

    @property
    def resolved(self) -> Optional[bool]:
        """The loop resolved the boundary layer: ``gain × h`` was *evaluated* and ``≤`` :data:`SAFE_GAIN_STEP`.

        False when it was never evaluated (nothing shows it was resolved); ``None`` for
        controllers without a boundary layer (no guarantee to resolve).
        """
        if self.guarantee is None:
            return None
        g = self.max_gain_step
        return self.gain_evaluated and g <= SAFE_GAIN_STEP

    @property
    def verdict(self) -> str:
        """Theorem 2.1 check in one word, by :func:`theorem_verdict` (meanings in :data:`VERDICTS`)."""
        return theorem_verdict(
            certified=self.certificate is not None,
            guaranteed=self.guarantee is not None or self.certificate is not None,
            sampled=self.mode != "continuous",
            stopped=self.stopped is not None,
            gain_evaluated=self.gain_evaluated,
            resolved=bool(self.resolved),
            monitored=self.monitored,
            assumptions_held=self.assumptions_held,
            bound_held=self.bound_held,
        )

    def __repr__(self) -> str:
        """One line: controller, plant, mode, duration, ultimate ``|e|`` and bound with units, verdict."""
        name = self.controller.split("(")[0] or "controller"
        bound = f"{self.ultimate_bound:.3g} {self.units}" if math.isfinite(self.ultimate_bound) else "none"
        engine = "" if self.plant_engine == "pinocchio" else f" ({self.plant_engine})"
        return (f"<SimulationResult {name} on {self.plant!r}{engine}, {self.mode}, {self.duration:g} s "
                f"({self.steps} steps): "
                f"ultimate |e| = {self.ultimate_error:.3g} {self.units}, bound {bound}, verdict {self.verdict!r}"
                f"{', stopped' if self.stopped else ''}>")

    def _repr_html_(self) -> str:
        """The :meth:`summary` table as HTML (a notebook shows ``res`` with it)."""
        return self.summary()._repr_html_()

    def summary(self) -> RunSummary:
        """The run's summary: a dict of strict JSON values (floats, bools, strings, ``None``; no NaN)
        that prints as a short table (:class:`RunSummary`)."""
        return RunSummary({k: _json_value(v) for k, v in self._summary().items()})

    def _summary(self) -> dict:
        return {
            "controller": self.controller,
            "plant": self.plant,
            "mode": self.mode,
            "dt": self.dt,
            "control_period": self.control_period,
            "integrator": self.integrator,
            "plant_engine": self.plant_engine,
            "duration": self.duration,
            "units": self.units,
            "steps": self.steps,
            "max_error": self.max_error,
            "ultimate_error": self.ultimate_error,
            "ultimate_bound": self.ultimate_bound,
            "max_joint_bound": self.max_joint_bound,
            "per_joint_proven": self.per_joint is not None,  # the bounds are Theorem 3's (min with Theorem 2's)
            "max_ratio": self.max_ratio,
            "bound_held": self.bound_held,
            "max_component_ratio": self.max_component_ratio,
            "component_bound_held": self.component_bound_held,
            "assumptions_held": self.assumptions_held,
            "max_r_actual": float(np.nanmax(self.r_actual)) if np.any(np.isfinite(self.r_actual)) else math.nan,
            "r0": self.r0,
            "max_gain_step": self.max_gain_step,
            "gain_evaluated": self.gain_evaluated,
            "resolved": self.resolved,
            "monitored": self.monitored,
            "verdict": self.verdict,
            "stopped": self.stopped,
            "max_velocity_noise": largest_noise(self.velocity_noise),
            "max_position_noise": largest_noise(self.position_noise),
            "why_no_certificate": self.why_no_certificate,
        }
