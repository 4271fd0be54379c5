"""Fixed-step simulation of a true plant under a controller, with Theorem 2.1 checked.

Modules:

* :mod:`.run`: :func:`simulate`, the fixed-step loop (continuous or zero-order
  hold), the guarantee along the recorded times and the stiffness warning;
* :mod:`.arguments`: the checked arguments of a run and their checks (in the
  order their errors are reported), :data:`MAX_RECORD_BYTES` and the
  :data:`Disturbance` type;
* :mod:`.stepping`: the actuator torque limit and the RK4 / semi-implicit Euler
  step factories (Euclidean or manifold configurations);
* :mod:`.mujoco_plant`: MuJoCo as the plant engine (``plant_engine="mujoco"``):
  :class:`~.mujoco_plant.MujocoPlant`, the true plant's URDF in MuJoCo with its
  inertias, damping and armature, checked against Pinocchio's dynamics;
* :mod:`.noise`: velocity measurement noise of a ZOH run (the law fed ``q̇_k + n_k``) and its models;
* :mod:`.recorder`: the record arrays of a run, one row per integrator step;
* :mod:`.result`: :class:`SimulationResult`, the record of a run and its
  summaries, and :data:`BOUND_RTOL`;
* :mod:`.verdict`: :func:`theorem_verdict`, the one rule that makes a run's
  verdict, and :data:`VERDICTS`;
* :mod:`._integrate`: the compiled (numba) integrator and record kernels.
"""

from __future__ import annotations

from .arguments import MAX_RECORD_BYTES, Disturbance  # noqa: F401  (importable from here; not in __all__)
from .noise import (HeavyNoise, HidingNoise, RandomNoise, SquareWaveNoise,
                    MeasurementNoise)
from .result import BOUND_RTOL, SimulationResult
from .run import simulate
from .verdict import VERDICTS, theorem_verdict

__all__ = ["simulate", "SimulationResult", "BOUND_RTOL", "theorem_verdict", "VERDICTS", "MeasurementNoise",
           "RandomNoise", "SquareWaveNoise", "HidingNoise", "HeavyNoise"]
