"""MuJoCo as the plant engine: the true robot's forward dynamics from MuJoCo, on the same URDF.

``simulate(..., plant_engine="mujoco")`` integrates the true plant with
MuJoCo's forward dynamics instead of Pinocchio's ABA. The robot is loaded by
MuJoCo's own URDF importer from the plant's URDF file (its kinematics: joint
origins, axes, the tree), and given the true plant's parameters:

* inertias: every MuJoCo body that carries a joint gets the Pinocchio plant's
  body inertia of that joint (mass, centre of mass, rotational inertia), which
  already holds the links fixed to it, payloads and the perturbation; the bodies
  without a joint get none (Pinocchio's inertia already counts them). They are
  set in MuJoCo's ``MjSpec`` before compiling (``fullinertia``), so MuJoCo's
  compiler derives the principal axes ``body_iquat`` and its frame flags itself
  (writing ``body_inertia`` into a compiled model is not enough: bodies compiled
  with ``body_sameframe`` ignore a new ``body_ipos`` / ``body_iquat``);
* viscous friction ``F_v q̇`` → joint ``damping`` (MuJoCo's passive force
  ``−damping · q̇``: the same law, exactly);
* rotor inertia ``model.armature`` → joint ``armature``;
* gravity → ``opt.gravity``;
* the external torque ``D_ext(t)`` of a :class:`~pinrobust.uncertainty.TruePlant`
  and the caller's ``disturbance=`` → ``qfrc_applied`` (they are inputs, not
  properties of the robot), with the controller's torque.

What is not exactly representable is refused, not dropped: Coulomb friction
``F_c tanh(q̇ / COULOMB_SMOOTHING)`` (MuJoCo's ``frictionloss`` is a dry
friction solved as a soft constraint, another law). MuJoCo's constraints
(joint limits, contacts, ``frictionloss``) are disabled: Pinocchio's plant has
none, and the URDF's ``<dynamics damping friction>`` and limits are replaced by
what the plant declares.

After loading, :class:`MujocoPlant` checks the result: MuJoCo's mass matrix
(``mj_fullM``) and bias (``qfrc_bias``) against Pinocchio's CRBA and RNEA of the
true plant at seeded random states, to :data:`AGREEMENT_RTOL`; a URDF MuJoCo
imports differently (another joint order it cannot map, a joint locked at a
non-zero angle that MuJoCo sees fixed at zero, a model edited after loading) is
refused with a :class:`~pinrobust.exceptions.RobotLoadError` naming the worst
entry. Joints are matched by name, so MuJoCo's joint order and its single angle
for a continuous joint (Pinocchio's ``(cos θ, sin θ)``) are mapped, not refused.

Design choice: MuJoCo computes the forward dynamics (``qacc`` from
``mj_forward``) and pinrobust's own RK4 / semi-implicit Euler steps them, with
the controller at every RK4 stage in continuous mode and held under zero-order
hold, exactly as with Pinocchio. So a Pinocchio run and a MuJoCo run differ by
the engines' dynamics only (on the UR5 and the planar arm the trajectories agree
to ~1e-16 rad, far inside the RK4 step's own ~1e-8 rad error), and the
continuous mode keeps the meaning Theorem 2.1's verdict needs. MuJoCo's own
``mj_step`` holds ``qfrc_applied`` over its step (its RK4 does not call the
controller at its stages; with one torque per step it is exactly pinrobust's
zero-order hold, which the tests check) and its Euler integrator treats damping
implicitly: stepping with it would mix integrator and engine, and a
continuous-mode run would no longer be one.

The guarantee, the verdict and the assumption monitor are unchanged: the monitor
evaluates the Pinocchio model of the true plant, which the check above shows is
the robot MuJoCo simulates.

Units: configurations [rad or m], velocities [rad/s or m/s], torques [N·m or N].
MuJoCo is an optional extra: ``pip install -e ".[mujoco]"``.
"""

from __future__ import annotations

import dataclasses
import logging
import re
from pathlib import Path
from types import ModuleType
from typing import Optional

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidParameterError, RobotLoadError
from ..robot import Robot
from ..robot.checks import full_mass_matrix
from ..uncertainty import COULOMB_SMOOTHING, TruePlant
from .arguments import Disturbance, _CheckedDisturbance, _Run

__all__ = [
    "PLANT_ENGINES",
    "AGREEMENT_RTOL",
    "MujocoPlant",
    "check_plant_engine",
    "import_mujoco",
    "load_mujoco_model",
]

logger = logging.getLogger(__name__)

#: The engines :func:`~pinrobust.simulate` can integrate the plant with.
PLANT_ENGINES = ("pinocchio", "mujoco")

#: Relative tolerance of the check of MuJoCo's ``M(q)`` and bias against Pinocchio's (max |difference| over
#: max |Pinocchio's value| at the checked states). Both engines evaluate the same rigid-body model in double
#: precision by different recursions, so they agree to ~1e-15 relative (worst seen over the planar arm and 12
#: example-robot-data arms, UR5, Panda, Kinova, Baxter, xArm7 among them: 1.5e-15); 1e-9 leaves room for
#: ill-conditioned robots, while a kinematic difference shows far above it (the UR5's elbow moved 5 cm: 0.087).
AGREEMENT_RTOL = 1e-9

#: The ``<mujoco>`` extension MuJoCo's URDF importer reads: fuse links fixed to their parent into it, keep the
#: inertias as given (:class:`MujocoPlant` gives Pinocchio's before compiling), no inertia from geometry (there
#: is none). No ``boundmass`` / ``boundinertia``: they would add mass to the massless fused links.
_COMPILER = ('<mujoco><compiler fusestatic="true" discardvisual="true" balanceinertia="false" '
             'inertiafromgeom="false"/></mujoco>')


def check_plant_engine(name: str) -> str:
    """``name`` if it is one of :data:`PLANT_ENGINES`.

    Raises:
        InvalidParameterError: another name.
    """
    if not isinstance(name, str) or name not in PLANT_ENGINES:
        raise InvalidParameterError(
            f"plant_engine must be one of {', '.join(repr(e) for e in PLANT_ENGINES)} (the engine whose forward "
            f"dynamics integrate the true plant), got {name!r}"
        )
    return name


def import_mujoco(needed_by: str = "plant_engine='mujoco'", extra: str = "mujoco") -> ModuleType:
    """The ``mujoco`` module.

    Args:
        needed_by: What needs it, for the message.
        extra: The pinrobust extra that installs it, for the message.

    Raises:
        InvalidParameterError: mujoco is not installed (says how to install it).
    """
    try:
        import mujoco
    except ImportError as err:
        raise InvalidParameterError(
            f"{needed_by} needs the mujoco package, which is not installed; "
            f"in this checkout: pip install -e \".[{extra}]\" (or pip install \"pinrobust[{extra}]\")"
        ) from err
    return mujoco


def _urdf_text(robot: Robot) -> str:
    """The robot's URDF for MuJoCo: no visual or collision geometry (no meshes to find), locked joints made fixed,
    and the :data:`_COMPILER` extension.

    Raises:
        RobotLoadError: the robot was not built from a URDF file, or the file cannot be read.
    """
    if robot.urdf_path is None:
        raise RobotLoadError(
            f"robot {robot.name!r} was not built from a URDF file; plant_engine='mujoco' loads the plant's URDF "
            f"(load the robot with pinrobust.load_robot(name or path))"
        )
    try:
        txt = Path(robot.urdf_path).read_text()
    except OSError as err:
        raise RobotLoadError(f"cannot read the URDF {str(robot.urdf_path)!r} for MuJoCo: {err}") from err
    txt = re.sub(r"<visual\b.*?</visual>", "", txt, flags=re.S)
    txt = re.sub(r"<collision\b.*?</collision>", "", txt, flags=re.S)
    for jname in robot.locked_joints:  # fixed at 0 here; a non-zero lock angle shows in the check of M
        txt = re.sub(rf'(<joint[^>]*name="{re.escape(jname)}"[^>]*type=")[a-z]+(")', r"\1fixed\2", txt)
        txt = re.sub(rf'(<joint[^>]*type=")[a-z]+("[^>]*name="{re.escape(jname)}")', r"\1fixed\2", txt)
    txt = re.sub(r"<mujoco\b.*?</mujoco>", "", txt, flags=re.S)  # ours replaces the file's own
    txt, n = re.subn(r"(<robot\b[^>]*>)", r"\1" + _COMPILER, txt, count=1)
    if n != 1:
        raise RobotLoadError(f"the URDF {str(robot.urdf_path)!r} has no <robot> element; expected a URDF robot")
    return txt


def _spec(robot: Robot):
    """MuJoCo's ``MjSpec`` of ``robot``'s URDF, as MuJoCo's importer reads it (not compiled).

    Raises:
        InvalidParameterError: mujoco is not installed.
        RobotLoadError: no URDF, or MuJoCo's importer refuses it.
    """
    mujoco = import_mujoco()
    txt = _urdf_text(robot)
    try:
        return mujoco.MjSpec.from_string(txt)
    except Exception as err:  # MuJoCo raises ValueError with its parser's message
        raise RobotLoadError(f"MuJoCo could not load the URDF {str(robot.urdf_path)!r}: {err}") from err


def _compile(spec, robot: Robot):
    """``spec`` compiled, with as many degrees of freedom as Pinocchio's model (a :class:`RobotLoadError` if not)."""
    try:
        m = spec.compile()
    except Exception as err:  # MuJoCo's compiler raises ValueError naming the element
        raise RobotLoadError(
            f"MuJoCo could not compile the URDF {str(robot.urdf_path)!r} of {robot.name!r}: {err}"
        ) from err
    if m.nv != robot.nv:
        raise RobotLoadError(
            f"MuJoCo imports {str(robot.urdf_path)!r} with {m.nv} degrees of freedom, Pinocchio's model of "
            f"{robot.name!r} has {robot.nv}; expected the same joints"
        )
    return m


def load_mujoco_model(robot: Robot):
    """MuJoCo's model of ``robot``'s URDF, as MuJoCo imports it (its own inertias, damping and limits).

    Returns:
        A ``mujoco.MjModel`` (:class:`MujocoPlant` builds the plant's own instead).

    Raises:
        InvalidParameterError: mujoco is not installed.
        RobotLoadError: no URDF, MuJoCo's importer refuses it, or its degrees of freedom differ from Pinocchio's.
    """
    return _compile(_spec(robot), robot)


class MujocoPlant:
    """A true plant simulated by MuJoCo: its URDF in MuJoCo with the plant's inertias, damping and armature.

    Args:
        plant: The true plant (a :class:`~pinrobust.uncertainty.TruePlant`, or a
            :class:`~pinrobust.Robot`: the model itself, no friction).
        check_states: Seeded random states at which ``M`` and the bias are compared with Pinocchio's.
        seed: Seed of those states.

    Attributes:
        robot: The plant's Pinocchio model (the one the assumption monitor evaluates).
        model, data: MuJoCo's ``MjModel`` and ``MjData`` (one per plant; not shared).
        agreement: ``{"M": ..., "bias": ...}``, the relative differences found by the check.

    Raises:
        InvalidParameterError: mujoco is not installed; the plant has Coulomb friction (not representable).
        RobotLoadError: the URDF cannot be loaded, its joints cannot be matched to Pinocchio's, or MuJoCo's
            dynamics differ from Pinocchio's by more than :data:`AGREEMENT_RTOL`.
    """

    def __init__(self, plant: Robot | TruePlant, check_states: int = 8, seed: int = 0):
        mujoco = import_mujoco()
        self._mj = mujoco
        robot, _ = TruePlant.parts(plant)
        self.robot = robot
        viscous = plant.viscous if isinstance(plant, TruePlant) else np.zeros(robot.nv)
        if isinstance(plant, TruePlant) and np.any(plant.coulomb != 0):
            raise InvalidParameterError(
                f"plant_engine='mujoco' cannot represent the plant's Coulomb friction "
                f"F_c tanh(q̇/{COULOMB_SMOOTHING:g}) "
                f"(coulomb = {np.asarray(plant.coulomb).tolist()} N·m): MuJoCo's frictionloss is a dry friction "
                f"solved as a soft constraint, another law. Expected coulomb = 0 with plant_engine='mujoco'; "
                f"simulate this plant with plant_engine='pinocchio', or apply the same torque as an input with "
                f"disturbance=pinrobust.uncertainty.JointFriction(zeros, coulomb)"
            )
        self.model = m = _compile(self._spec_with_inertias(_spec(robot)), robot)
        self._map_joints()
        self._set_parameters(viscous)
        self.data = mujoco.MjData(m)
        self._M = np.zeros((m.nv, m.nv))
        self.agreement = self._check(check_states, seed)
        logger.info("MuJoCo %s plant %r: M agrees to %.1e, bias to %.1e (relative)", mujoco.__version__,
                    robot.name, self.agreement["M"], self.agreement["bias"])

    # -- loading ---------------------------------------------------------------------------------------------------
    def _map_joints(self) -> None:
        """Index maps from Pinocchio's ``q``, ``v`` to MuJoCo's ``qpos``, ``qvel`` (joints matched by name)."""
        mujoco, m, model = self._mj, self.model, self.robot.model
        names = [model.names[j] for j in range(1, model.njoints)]
        kinds = {mujoco.mjtJoint.mjJNT_HINGE: "hinge", mujoco.mjtJoint.mjJNT_SLIDE: "slide"}
        q_pin, q_mj, c_pin, c_mj, v_pin, v_mj = [], [], [], [], [], []
        for j, name in zip(range(1, model.njoints), names):
            jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
            joint = model.joints[j]
            if jid < 0 or joint.nv != 1 or int(m.jnt_type[jid]) not in kinds:
                found = "no joint of that name" if jid < 0 else f"a joint of MuJoCo type {int(m.jnt_type[jid])}"
                raise RobotLoadError(
                    f"Pinocchio's joint {name!r} ({joint.shortname()}) of {self.robot.name!r} has no MuJoCo "
                    f"counterpart ({found}); expected a hinge or slide joint of the same name "
                    f"(MuJoCo's joints: {[mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(m.njnt)]})"
                )
            if joint.nq == 2:  # continuous joint: Pinocchio's (cos θ, sin θ), MuJoCo's θ
                c_pin.append(joint.idx_q)
                c_mj.append(int(m.jnt_qposadr[jid]))
            else:
                q_pin.append(joint.idx_q)
                q_mj.append(int(m.jnt_qposadr[jid]))
            v_pin.append(joint.idx_v)
            v_mj.append(int(m.jnt_dofadr[jid]))
        if m.njnt != len(names):
            raise RobotLoadError(f"MuJoCo has {m.njnt} joints for {self.robot.name!r}, Pinocchio {len(names)}")
        as_int = lambda x: np.array(x, dtype=np.intp)  # noqa: E731
        self._q_pin, self._q_mj, self._c_pin, self._c_mj = as_int(q_pin), as_int(q_mj), as_int(c_pin), as_int(c_mj)
        self._v_pin, self._v_mj = as_int(v_pin), as_int(v_mj)
        # same order and no continuous joint: plain copies
        in_order = np.arange(len(v_pin))
        self._identity = (not c_pin and np.array_equal(self._q_pin, self._q_mj)
                          and np.array_equal(self._v_pin, in_order) and np.array_equal(self._v_mj, in_order))

    def _spec_with_inertias(self, spec):
        """``spec`` with the plant's body inertias: each joint's body gets Pinocchio's inertia of that joint.

        Pinocchio's body inertia of joint ``j`` is in joint ``j``'s frame, the frame of the URDF link the
        joint moves, which is MuJoCo's body frame; it includes the links fixed to that link (MuJoCo fuses
        them into the body) and payloads, so every body without a joint gets none. MuJoCo's compiler turns
        ``fullinertia`` into principal moments and axes (``body_inertia``, ``body_iquat``).
        """
        model = self.robot.model
        moving = {}
        for joint in spec.joints:
            if model.existJointName(joint.name):
                moving[joint.parent.name] = model.inertias[model.getJointId(joint.name)]
        for body in spec.bodies[1:]:  # [0] is the world
            inertia = moving.get(body.name)
            body.explicitinertial = True
            body.iquat = [1.0, 0.0, 0.0, 0.0]
            if inertia is None:
                body.mass, body.ipos, body.inertia = 0.0, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
                body.fullinertia = [np.nan, 0.0, 0.0, 0.0, 0.0, 0.0]  # NaN: not given
                continue
            c = np.array(inertia.inertia)  # rotational inertia about the centre of mass [kg·m²]
            body.mass = float(inertia.mass)
            body.ipos = np.array(inertia.lever)
            body.fullinertia = [c[0, 0], c[1, 1], c[2, 2], c[0, 1], c[0, 2], c[1, 2]]
        return spec

    def _set_parameters(self, viscous: np.ndarray) -> None:
        """The plant's damping, armature and gravity into MuJoCo's model; no constraint, no spring."""
        mujoco, m, model = self._mj, self.model, self.robot.model
        m.dof_damping[self._v_mj] = viscous[self._v_pin]
        if hasattr(m, "dof_dampingpoly"):  # MuJoCo ≥ 4: higher-order damping terms, none here
            m.dof_dampingpoly[:] = 0.0
        m.dof_armature[self._v_mj] = np.asarray(model.armature)[self._v_pin]
        m.dof_frictionloss[:] = 0.0
        m.jnt_stiffness[:] = 0.0
        m.opt.gravity[:] = model.gravity.linear
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)  # limits, contacts, frictionloss

    # -- dynamics in Pinocchio's coordinates ---------------------------------------------------------------------
    def _set_state(self, q: np.ndarray, v: np.ndarray) -> None:
        d = self.data
        if self._identity:
            d.qpos[:] = q
            d.qvel[:] = v
            return
        d.qpos[self._q_mj] = q[self._q_pin]
        if self._c_pin.size:
            d.qpos[self._c_mj] = np.arctan2(q[self._c_pin + 1], q[self._c_pin])
        d.qvel[self._v_mj] = v[self._v_pin]

    def _to_pin(self, x: np.ndarray) -> np.ndarray:
        """A fresh dof vector in Pinocchio's order from one in MuJoCo's."""
        if self._identity:
            return x.copy()
        out = np.empty(self.robot.nv)
        out[self._v_pin] = x[self._v_mj]
        return out

    def forward(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """``q̈`` [rad/s²] from ``mj_forward`` under the applied torque ``tau`` [N·m] (MuJoCo adds damping).

        ``M q̈ + N + F_v q̇ = tau``: the plant without its ``D_ext``, which the caller subtracts from ``tau``.
        Returns a fresh array.
        """
        d = self.data
        self._set_state(q, v)
        if self._identity:
            d.qfrc_applied[:] = tau
        else:
            d.qfrc_applied[self._v_mj] = tau[self._v_pin]
        self._mj.mj_forward(self.model, d)
        return self._to_pin(d.qacc)

    def aba(self, model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """:meth:`forward` with the signature of ``pin.aba`` (``model``, ``data`` unused): what the steppers call."""
        return self.forward(q, v, tau)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """MuJoCo's ``M(q)`` (``mj_fullM``, armature included) in Pinocchio's joint order [kg·m²]."""
        mujoco, d = self._mj, self.data
        self._set_state(q, np.zeros(self.robot.nv))
        mujoco.mj_forward(self.model, d)
        mujoco.mj_fullM(self.model, d, self._M)
        if self._identity:
            return self._M.copy()
        out = np.empty_like(self._M)
        out[np.ix_(self._v_pin, self._v_pin)] = self._M[np.ix_(self._v_mj, self._v_mj)]
        return out

    def bias(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """MuJoCo's ``qfrc_bias`` = ``N(q, q̇)`` (Coriolis, centrifugal, gravity) in Pinocchio's order [N·m]."""
        self._set_state(q, v)
        self._mj.mj_forward(self.model, self.data)
        return self._to_pin(self.data.qfrc_bias)

    def _check(self, n: int, seed: int) -> dict[str, float]:
        """Compare ``M`` and the bias with Pinocchio's CRBA and RNEA at ``n`` seeded states; raise if they differ."""
        robot = self.robot
        model, data = robot.model, robot.create_data()
        rng = np.random.default_rng(seed)
        lo = np.maximum(np.where(np.isfinite(model.lowerPositionLimit), model.lowerPositionLimit, -np.pi), -np.pi)
        hi = np.minimum(np.where(np.isfinite(model.upperPositionLimit), model.upperPositionLimit, np.pi), np.pi)
        worst = {"M": (0.0, None), "bias": (0.0, None)}
        scale = {"M": 0.0, "bias": 0.0}
        diffs = []
        for _ in range(n):
            if robot.euclidean:
                q = rng.uniform(lo, hi)
            else:
                q = robot.q_from_coordinates(rng.uniform(-np.pi, np.pi, robot.nv))
            v = rng.normal(0.0, 1.0, robot.nv)
            m_pin = full_mass_matrix(model, data, q)
            b_pin = pin.rnea(model, data, q, v, np.zeros(robot.nv))
            diffs.append(("M", q, v, np.abs(self.mass_matrix(q) - m_pin), m_pin))
            diffs.append(("bias", q, v, np.abs(self.bias(q, v) - b_pin), b_pin))
            scale["M"] = max(scale["M"], float(np.max(np.abs(m_pin))))
            scale["bias"] = max(scale["bias"], float(np.max(np.abs(b_pin))))
        for what, q, v, diff, _ in diffs:
            rel = float(np.max(diff)) / max(scale[what], np.finfo(float).tiny)
            if not rel <= worst[what][0] and not np.isnan(worst[what][0]):  # a NaN stays the worst
                worst[what] = (rel, (q, v, np.unravel_index(int(np.nanargmax(diff)) if np.any(np.isfinite(diff))
                                                            else 0, diff.shape)))
        for what in ("M", "bias"):
            rel, where = worst[what]
            if not rel <= AGREEMENT_RTOL:
                q, v, idx = where
                raise RobotLoadError(
                    f"MuJoCo's {'mass matrix (mj_fullM)' if what == 'M' else 'bias (qfrc_bias)'} of "
                    f"{robot.name!r} differs from Pinocchio's {'CRBA' if what == 'M' else 'RNEA(q, q̇, 0)'} by "
                    f"{rel:.3g} (relative to its largest entry; expected ≤ {AGREEMENT_RTOL:g}) at entry "
                    f"{tuple(int(i) for i in idx)}, q = {np.array2string(q, precision=3)}: MuJoCo imports the URDF "
                    f"{str(robot.urdf_path)!r} as another robot (joints locked at a non-zero angle are fixed at 0 "
                    f"in MuJoCo; a body MuJoCo fuses or reorders differently); simulate it with "
                    f"plant_engine='pinocchio'"
                )
        return {k: v[0] for k, v in worst.items()}

    # -- what simulate uses ------------------------------------------------------------------------------------------
    def stepping_run(self, plant: Robot | TruePlant, run: _Run, disturbance: Optional[Disturbance]) -> _Run:
        """``run`` with the disturbance the steppers subtract from the torque: ``D_ext(t)`` and the caller's.

        The plant's viscous friction is MuJoCo's joint damping, so it is left out here;
        ``run.disturbance`` (all of it) is what the assumption monitor keeps evaluating.
        """
        parts = []
        if isinstance(plant, TruePlant) and np.any(plant.disturbance_amplitude):
            parts.append(dataclasses.replace(plant, viscous=None, coulomb=None).disturbance)  # D_ext(t) alone
        if disturbance is not None:
            parts.append(disturbance)
        checked = _CheckedDisturbance(tuple(parts), self.robot.nv) if parts else None
        return dataclasses.replace(run, disturbance=checked)

    def __repr__(self) -> str:
        return (f"MujocoPlant({self.robot.name!r}, MuJoCo {self._mj.__version__}, M agrees to "
                f"{self.agreement['M']:.1e}, bias to {self.agreement['bias']:.1e})")
