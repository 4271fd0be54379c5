"""Exceptions and warnings raised by pinrobust.

Every error the package raises derives from :class:`PinrobustError`. Most also
derive from a builtin (``ValueError``, ``KeyError``...), so callers can catch
either. Messages say what was wrong *and* what was expected.
"""

from __future__ import annotations

import difflib
import math
from typing import Iterable, Mapping, Optional, Sequence

import numpy as np


class PinrobustError(Exception):
    """Base class of every exception raised by pinrobust."""


class _KeyErrorMessage(KeyError):
    """A ``KeyError`` whose ``str()`` is its message (``KeyError`` itself shows the ``repr()`` of its argument)."""

    def __str__(self) -> str:
        return str(self.args[0])


class InvalidParameterError(PinrobustError, ValueError):
    """A design or configuration parameter is out of its admissible range."""


class ShapeError(PinrobustError, ValueError):
    """An array argument does not have the expected shape."""

    def __init__(self, name: str, expected: Sequence[int] | str, found: Sequence[int]):
        self.name = name
        self.expected = expected
        self.found = tuple(found)
        super().__init__(
            f"{name} has shape {self.found}, expected {tuple(expected) if not isinstance(expected, str) else expected}"
        )


class NonFiniteError(PinrobustError, ValueError):
    """A state or reference contains NaN or infinite entries."""

    def __init__(self, name: str, value: np.ndarray):
        self.name = name
        self.value = np.array(value, copy=True)
        bad = np.flatnonzero(~np.isfinite(np.asarray(value, dtype=float)))
        super().__init__(
            f"{name} must be finite, but entries {bad.tolist()} are "
            f"{np.asarray(value).ravel()[bad].tolist()}"
        )


class RobotLoadError(PinrobustError, ValueError):
    """A robot description could not be loaded."""


class UnknownRobotError(RobotLoadError, _KeyErrorMessage):
    """The requested robot name is neither a shipped URDF nor an example-robot-data robot."""

    def __init__(self, name: str, known: Iterable[str]):
        self.name = name
        self.known = sorted(known)
        close = difflib.get_close_matches(name, self.known, n=5, cutoff=0.5)
        hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
        super().__init__(
            f"unknown robot {name!r}: it is not a URDF file path, a robot shipped in "
            f"pinrobust's urdf/ folder or an example-robot-data name.{hint} "
            f"Run `pinrobust robots` to list loadable robots."
        )


class URDFError(RobotLoadError):
    """A URDF file is missing or malformed."""


class FloatingBaseError(RobotLoadError):
    """The model has a floating base; the law needs a fully actuated robot."""


class UnsupportedJointError(RobotLoadError):
    """The model has a joint type the joint-space law does not handle."""


class JointNotFoundError(RobotLoadError, _KeyErrorMessage):
    """A joint name (e.g. in ``locked_joints``) is not in the model."""

    def __init__(self, joint: str, names: Iterable[str], kind: str = "joint", plural: str = "joints"):
        self.joint = joint
        self.names = tuple(names)
        close = difflib.get_close_matches(joint, self.names, n=5, cutoff=0.4)
        hint = f"; close names: {close}" if close else ""
        super().__init__(f"{kind} {joint!r} is not in the model ({plural}: {list(self.names)}){hint}")


class FrameNotFoundError(PinrobustError, _KeyErrorMessage):
    """A frame name is not in the model."""

    def __init__(self, frame: str, names: Iterable[str]):
        self.frame = frame
        names = list(dict.fromkeys(names))
        close = difflib.get_close_matches(frame, names, n=5, cutoff=0.4)
        hint = f"; close names: {close}" if close else f"; frames: {names}"
        super().__init__(f"frame {frame!r} is not in the model{hint}")


class SingularErrorJacobianError(PinrobustError, ArithmeticError):
    """``D1E0(q, yd)`` is singular or too ill-conditioned (Condition C.3 fails)."""

    def __init__(self, q: np.ndarray, condition_number: float, limit: float):
        self.q = np.array(q, copy=True)
        self.condition_number = float(condition_number)
        self.limit = float(limit)
        super().__init__(
            f"D1E0 is near-singular at q = {np.array2string(self.q, precision=4)}: "
            f"condition number {self.condition_number:.3g} exceeds the limit {self.limit:.3g} "
            f"(Condition C.3 requires D1E0 nonsingular; keep the reference away from "
            f"singular configurations or raise the limit)"
        )


class InertiaError(RobotLoadError):
    """A body's inertial parameters are not physical (mass, rotational inertia), or M̂ is singular.

    Attributes:
        robot: The robot's name.
        bodies: The offending bodies (named after the joint that carries them, as in Pinocchio).
    """

    def __init__(self, robot: str, bodies: Sequence[str], message: str):
        self.robot = robot
        self.bodies = tuple(bodies)
        super().__init__(message)


class MassMatrixError(PinrobustError, ArithmeticError):
    """The nominal mass matrix ``M̂(q)`` is not positive definite at a state.

    The law, the ψ̄_N bounds and the monitor all factor ``M̂ = L Lᵀ``; a model whose
    ``M̂`` is singular (e.g. massless joints) has no such factor.

    Attributes:
        q: The configuration.
        lambda_min: Smallest eigenvalue of ``M̂(q)`` found (``nan`` if not computed).
    """

    def __init__(self, q: np.ndarray, lambda_min: float = math.nan, where: str = ""):
        self.q = np.array(q, dtype=float, copy=True)
        self.lambda_min = float(lambda_min)
        lam = "" if math.isnan(self.lambda_min) else f" (smallest eigenvalue {self.lambda_min:.3g})"
        at = f" in {where}" if where else ""
        super().__init__(
            f"the nominal mass matrix M̂(q) is not positive definite at q = "
            f"{np.array2string(self.q, precision=4)}{lam}{at}; expected a model whose every joint moves "
            f"some mass: check the model's inertias, or lock massless joints (load_robot(..., locked_joints=[...]))"
        )


class BodyNotFoundError(JointNotFoundError):
    """A body name is not in the model (bodies are named after the joint that carries them)."""

    def __init__(self, body: str, names: Iterable[str]):
        super().__init__(body, names, kind="body", plural="bodies")
        self.body = body


class UncertaintyTooLargeError(InvalidParameterError):
    """The declared or derived ``r0`` is not below 0.5: Theorem 2.1 does not apply.

    Attributes:
        r0: The value found.
        parts: What contributes to it (e.g. ``{"link mass/inertia range": 0.6}``), or empty
            for a value the user declared.
    """

    def __init__(self, r0: float, parts: Optional[Mapping[str, float]] = None, hint: Optional[str] = None):
        self.r0 = float(r0)
        self.parts = dict(parts or {})
        need = "Theorem 2.1 needs r0 < 0.5 (γ = (1 − 2 r0)/(1 − r0) must be positive)"
        if self.parts:
            worst = max(self.parts, key=self.parts.get)
            detail = ", ".join(f"{k} ±{v:.0%}" for k, v in self.parts.items())
            text = (f"r0 = {self.r0:.3g} is outside [0, 0.5): the {worst} makes ‖Φ⁻¹M̂⁻¹ΔMΦ‖ reach {self.r0:.3g} "
                    f"({detail}); {need} — {hint or 'narrow that part or put the nominal model at its middle'}")
        else:
            text = (f"r0 = {self.r0:.3g} is outside [0, 0.5): {need}; a model error this large is not covered — "
                    f"improve the model or choose Φ (e.g. phi='cholesky') to shrink r0")
        super().__init__(text)


class BoundsMismatchError(InvalidParameterError):
    """Declared bounds derived for one Φ or robot are given to a controller with another.

    Attributes:
        derived_for: What the bounds were derived for (a robot name or a Φ).
        used_with: What the controller has.
    """

    def __init__(self, derived_for, used_with, message: str):
        self.derived_for = derived_for
        self.used_with = used_with
        super().__init__(message)


class CertificationError(PinrobustError, ValueError):
    """No design the tuner tried is certified (for the sampled-data law: no pole choice whose certificate closes and
    whose torque bound fits the effort limits). ``candidates`` holds what was tried and why each failed."""

    def __init__(self, message: str, candidates=()):
        self.candidates = tuple(candidates)
        super().__init__(message)


class IdentificationError(PinrobustError, ValueError):
    """Logged data cannot give the requested estimate or set (too little excitation, a unit or sign
    mismatch with the model, a confidence outside (0, 1))."""


class NotIdentifiableError(IdentificationError):
    """The data do not excite some parameter combinations: the regressor is (numerically) rank deficient.

    Attributes:
        parameters: Names of the base parameters the data cannot separate.
    """

    def __init__(self, parameters, message: str):
        self.parameters = tuple(parameters)
        super().__init__(message)


class PinrobustWarning(UserWarning):
    """Base class of pinrobust's warnings."""


class StiffnessWarning(PinrobustWarning):
    """The boundary-layer gain times the step or control period is unsafe (spec §8).

    The loop then cannot resolve the boundary layer ``|W| <= 1``: the law chatters
    and the Theorem 2.1 bound no longer describes what is computed.
    """


class LogError(IdentificationError):
    """A joint log (:class:`pinrobust.identification.logs.JointLog`) is malformed or cannot be read.

    Raised for wrong shapes, non-finite samples, time that does not increase strictly, an empty log,
    a bag without a ``sensor_msgs/msg/JointState`` topic, or a file that is not a joint log.
    """


class LogJointError(LogError, _KeyErrorMessage):
    """Joints asked of a log (a robot's joints) are not in it.

    Attributes:
        missing: The joints asked for that the log does not have.
        present: The joints the log has, in its order.
    """

    def __init__(self, missing: Sequence[str], present: Sequence[str], where: str = "the log",
                 asked: Sequence[str] = ()):
        self.missing = tuple(missing)
        self.present = tuple(present)
        # suggest for a missing joint the log's closest joint that was not asked for (each used once)
        spare = [p for p in self.present if p not in set(asked) | set(self.missing)]
        pairs = sorted(((difflib.SequenceMatcher(None, m, p).ratio(), m, p) for m in self.missing for p in spare),
                       reverse=True)
        hints: dict[str, str] = {}
        for score, m, p in pairs:
            if score >= 0.6 and m not in hints and p not in hints.values():
                hints[m] = p
        hint = (" (close names: " + ", ".join(f"{m!r} → {hints[m]!r}?" for m in self.missing if m in hints) + ")"
                if hints else "")
        super().__init__(
            f"{where} has no joint{'s' if len(self.missing) > 1 else ''} {list(self.missing)}{hint}; "
            f"it has {list(self.present)}. Expected every joint asked for (the robot's): log them, or lock "
            f"the missing ones in the model (load_robot(..., locked_joints=[...]))"
        )


class LogFormatError(LogError):
    """A log file's type is not one :func:`pinrobust.identification.logs.read_log` reads or
    :meth:`~pinrobust.identification.logs.JointLog.save` writes."""


class LogNotFoundError(LogError, FileNotFoundError):
    """A log file or bag folder does not exist."""
