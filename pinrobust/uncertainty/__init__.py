"""Model uncertainty, in one place: what the controller does not know, and what it is told.

* :mod:`.bounds` — the declared bounds ``r0``, ``ψ̄_N`` (:class:`Uncertainty`) and (3.8),
  with the one ``r0 < 0.5`` check.
* :mod:`.psi_bounds` — proven state-dependent ``ψ̄_N(q, q̇)`` bounds (box maximum over per-body bias torques).
* :mod:`.sets` — :class:`UncertaintySet`: the physical set of true robots, its sampler and
  its bounds (proven or estimated); :func:`declared_bounds`.
* :mod:`.true_plant` — :class:`TruePlant` (the one plant type), joint friction.
* :mod:`.perturb` — :func:`perturb_inertia`, one plant with scaled inertias.
* :mod:`.monitor` — :class:`AssumptionMonitor`: are the declared bounds true for a plant?
* :mod:`.adversaries` — disturbances of the full declared size in the worst direction (test instruments).
"""

from .bounds import PsiBound, Uncertainty, check_r0
from .monitor import AssumptionMonitor, AssumptionSample
from .perturb import perturb_inertia
from .psi_bounds import ScalingPsiBound, SetPsiBound
from .sets import UncertaintySet, declared_bounds
from .true_plant import COULOMB_SMOOTHING, JointFriction, TruePlant, friction_torque, urdf_friction

__all__ = [
    "Uncertainty",
    "PsiBound",
    "check_r0",
    "ScalingPsiBound",
    "SetPsiBound",
    "UncertaintySet",
    "declared_bounds",
    "TruePlant",
    "JointFriction",
    "urdf_friction",
    "friction_torque",
    "COULOMB_SMOOTHING",
    "perturb_inertia",
    "AssumptionMonitor",
    "AssumptionSample",
]
