"""One run of ``pinrobust simulate``: nominal robot, true plant, declared bounds, sinusoid and law.

:func:`build_single_run` assembles them from plain values (the command line passes its options);
the caller runs ``simulate(built["plant"], built["law"], built["reference"], **built["simulate_kwargs"])``.
"""

from __future__ import annotations

import logging
import math

from typing import Optional, Sequence, Union

from ..controllers import ComputedTorque, RobustTracking, SampledRobustTracking
from .._validation import nonnegative_number
from ..exceptions import InvalidParameterError, PinrobustError
from ..error_functions import FramePosition
from ..references import Circle, Sinusoid
from ..robot import add_payload, load_robot
from ..simulation.arguments import _check_mode
from ..simulation.noise import RandomNoise
from ..tuning import tune_theta
from ..uncertainty import declared_bounds, perturb_inertia

__all__ = ["build_single_run", "default_step", "DEFAULT_DT"]

logger = logging.getLogger(__name__)


#: Default integration step [s]: RK4 at 0.2 ms resolves the law's boundary layer at the default θ.
DEFAULT_DT = 2e-4


def default_step(mode: str, rate: Optional[float]) -> float:
    """:data:`DEFAULT_DT`, or with ``mode="zoh"`` the largest step ≤ it that divides ``1/rate`` [s]
    (e.g. 2 kHz: 5e-4 / 3 = 1.67e-4 s), so that every control period is a whole number of steps."""
    if mode != "zoh" or not rate:
        return DEFAULT_DT
    period = 1.0 / rate
    return period / math.ceil(period / DEFAULT_DT - 1e-9)


def build_single_run(
    robot: str = "ur5",
    *,
    lock: Sequence[str] = (),
    payload: Optional[float] = None,
    payload_frame: str = "tool0",
    scale: Sequence[float] = (0.8, 1.2),
    declared: Optional[Sequence[float]] = None,
    exact: bool = False,
    seed: int = 0,
    amplitude: float = 0.3,
    frequency: float = 0.3,
    phase: float = 0.0,
    offset: float = 0.05,
    track: Optional[str] = None,
    radius: float = 0.05,
    controller: str = "robust",
    sigma: float = -4.0,
    omega: float = 4.0,
    theta: Union[str, float, Sequence[float]] = "auto",
    phi: str = "cholesky",
    mode: str = "continuous",
    rate: Optional[float] = None,
    dt: Optional[float] = None,
    duration: float = 3.0,
    monitor_every: int = 5,
    certify: bool = False,
    layer: float = 0.0,
    velocity_noise: float = 0.0,
    position_noise: float = 0.0,
    per_joint=False,
) -> dict:
    """The objects of one run, by name: ``robot``, ``plant``, ``uncertainty``, ``reference``, ``law``,
    ``theta`` (``None`` for computed torque) and ``simulate_kwargs``.

    Args:
        robot: Robot name or URDF path; ``lock`` joints are locked at the reference posture.
        payload: Nominal payload mass [kg] at ``payload_frame`` (``None``: no payload).
        scale: Range (lo, hi) of the true plant's per-body (and payload) inertia factors.
        declared: Declared uncertainty range (default ``scale``): proven bounds for Φ = Cholesky,
            estimated from sampled plants otherwise (:func:`~pinrobust.uncertainty.declared_bounds`).
        exact: Simulate the nominal model itself (no model error).
        seed: Seed of the true plant.
        amplitude, frequency, phase, offset: Sinusoid about ``q0`` [rad], [Hz], [rad] (``phase = π/2``: it starts
            at rest); initial offset [rad] (the run starts at rest there).
        track: Track the position of this frame instead of the joints (a frame-position error, which
            needs a 3-joint arm: lock the others) along a horizontal circle of ``radius`` [m] at
            ``frequency`` [Hz] through the frame's position at the reference posture.
        controller: ``"robust"``, ``"computed-torque"`` or ``"sampled"`` (the sampled-data law for the period of
            ``rate``; needs ``mode="zoh"``; with Φ = Cholesky its norm is the exact one, which its certificate needs).
        sigma, omega: Poles σ ± jω.
        theta: θ, or ``"auto"`` for :func:`tune_theta` at the control rate.
        phi: Φ of the robust law.
        mode: ``"continuous"`` or ``"zoh"`` (at ``rate`` [Hz]).
        dt, duration, monitor_every: Integration step [s] (default :data:`DEFAULT_DT`, or in zoh mode the
            largest step ≤ it that divides the control period), simulated time [s], monitor period [steps].
        certify: With ``controller="sampled"``, prove its certificate first
            (:meth:`~pinrobust.SampledRobustTracking.certify`, 5–10 s at 1–2 kHz on a 6-joint arm), so that the run
            gets ``held``/``violated`` when the certificate admits its start (at rest on a reference that starts at
            rest: ``phase=π/2``, ``offset=0``), ``n/a`` with the reason logged otherwise. ``"auto"`` (the CLI's
            default): the same, but a robot or set the proof does not cover yet gets a logged warning and no verdict
            instead of an error.
        layer: With ``controller="sampled"``, its boundary layer θ ≥ 0 [s] (0: the thin layer; ``theta`` is the
            continuous law's, a different quantity).
        velocity_noise: ``ε_v ≥ 0`` [rad/s] (``mode="zoh"`` only): the law is fed ``q̇_k + n_k`` with ``n_k`` uniform in
            the ball ``|n| ≤ ε_v`` (:class:`~pinrobust.RandomNoise`, seeded by ``seed``), and the sampled law's
            certificate is proven for that bound (``certify(velocity_noise=ε_v)``).
        position_noise: ``ε_q ≥ 0`` [rad] (``mode="zoh"`` only): the law is fed ``q_k + δ_k`` with ``δ_k`` uniform in
            ``|δ| ≤ ε_q`` (seeded by ``seed + 1``), and the certificate is proven for it (``certify(position_noise=)``).
        per_joint: With a proven certificate, also prove Theorem 3 on top
            (:meth:`~pinrobust.SampledRobustTracking.certify_per_joint`, ~15 s on a 6-joint arm at 1 kHz): per-joint
            bounds and torque bound. ``"auto"`` (the CLI's default with the certificate and no noise): a set or robot
            its proof does not cover gets a logged warning instead of an error.

    Raises:
        InvalidParameterError: ``controller="sampled"`` without ``mode="zoh"``, ``certify`` or a ``layer`` for another
            controller, a design the certificate does not cover, or ``velocity_noise`` or ``position_noise`` with
            ``mode="continuous"``.
    """
    if controller == "sampled" and (mode != "zoh" or rate is None):
        raise InvalidParameterError("controller 'sampled' is designed for a control period: give mode='zoh' and a rate "
                                    "(--mode zoh --rate R)")
    if per_joint and not certify:
        raise InvalidParameterError("per_joint (Theorem 3) refines the sampled law's certificate: it needs certify")
    if certify and controller != "sampled":
        raise InvalidParameterError(f"certify proves the sampled-data law's certificate: it needs controller 'sampled', "
                                    f"got {controller!r}")
    if layer and controller != "sampled":
        raise InvalidParameterError(f"layer is the sampled-data law's boundary layer θ [s]: it needs controller "
                                    f"'sampled', got {controller!r} (the continuous law's is theta)")
    for name, value in (("velocity_noise", velocity_noise), ("position_noise", position_noise)):
        value = nonnegative_number(name, value, "a bound on the measurement error (one number: the CLI's)")
        if value and mode != "zoh":
            raise InvalidParameterError(f"{name} is a measurement error at the control samples: it needs mode='zoh' "
                                        f"and a rate (--mode zoh --rate R)")
    nominal = load_robot(robot, locked_joints=lock or ())
    if payload:
        nominal = add_payload(nominal, payload_frame, payload)
    lo, hi = scale
    plant = nominal if exact else perturb_inertia(nominal, scale=(lo, hi), seed=seed,
                                                  payload_scale=(lo, hi) if payload else None)
    declared = tuple(declared) if declared else (lo, hi)
    unc = declared_bounds(nominal, declared, phi, payload=bool(payload))
    error = FramePosition(nominal, track) if track else None
    if error is not None:
        start = error.position(nominal.q0)
        ref = Circle(center=start - [radius, 0.0, 0.0], radius=radius, frequency=frequency)
    else:
        ref = Sinusoid(center=nominal.coordinates_from_q(nominal.q0), amplitude=amplitude, frequency=frequency,
                       phase=phase)
    start = ref(0.0)[0] if error is None else nominal.coordinates_from_q(nominal.q0)
    q0 = nominal.q_from_coordinates(start + offset)
    dt = default_step(mode, rate) if dt is None else dt
    control_rate = rate if mode == "zoh" else 1.0 / dt
    # the step, the duration and the rate are checked before any proof (a bad --dt must not wait for a certificate)
    _check_mode(mode, dt, rate if mode == "zoh" else None, "rk4", duration)
    if controller == "computed-torque":
        law = ComputedTorque(nominal, sigma, omega, error=error)
        theta = None
    elif controller == "sampled":
        law = SampledRobustTracking(nominal, 1.0 / rate, sigma, omega, unc, phi=phi, error=error,
                                    phi_norm="exact" if phi == "cholesky" else None, theta=layer)
        theta = None
        if certify:
            try:
                law.certify(ref, velocity_noise=velocity_noise, position_noise=position_noise)
            except (NotImplementedError, PinrobustError) as exc:
                if certify != "auto":  # asked for: a refusal is the answer
                    raise
                # the default proof: a robot or set it does not cover yet runs without a verdict, and says why
                logger.warning("the sampled law's certificate does not cover this run (%s): the run gets no verdict", exc)
            else:
                if law.why_not_certified and law.certificate is None:  # simulate gives n/a without a word: say why
                    logger.warning("the sampled law is not certified for this run's reference: %s",
                                   law.why_not_certified)
                elif per_joint and law.certificate is not None and law.certificate.holds:
                    _certify_per_joint(law, per_joint)
    else:
        if isinstance(theta, str) and theta == "auto":
            theta = tune_theta(nominal, control_rate, ref, unc, sigma, omega, phi=phi, duration=duration,
                               error=error, q0=q0).theta
        law = RobustTracking(nominal, sigma, omega, theta, unc, phi=phi, error=error)
    kw = dict(q0=q0, duration=duration, dt=dt, mode=mode, monitor_every=monitor_every)
    if mode == "zoh":
        kw["control_rate"] = rate
    if velocity_noise:
        kw["velocity_noise"] = RandomNoise(velocity_noise, nominal.nv, seed=seed)
    if position_noise:
        kw["position_noise"] = RandomNoise(position_noise, nominal.nv, seed=seed + 1)
    return dict(robot=nominal, plant=plant, uncertainty=unc, reference=ref, law=law, theta=theta, simulate_kwargs=kw)


def _certify_per_joint(law: SampledRobustTracking, per_joint) -> None:
    """Theorem 3 on top of the law's certificate; with ``"auto"`` a refusal or a failed condition is logged."""
    try:
        bound = law.certify_per_joint()
    except (NotImplementedError, PinrobustError) as exc:
        if per_joint != "auto":
            raise
        logger.warning("no per-joint bounds (Theorem 3): %s", exc)
        return
    if not bound.proven:
        logger.warning("no per-joint bounds (Theorem 3): %s fail", ", ".join(bound.failed))
