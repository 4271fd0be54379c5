"""pinrobust: the Ha–Gilbert (1984) robust tracking law on Pinocchio dynamics.

Typical use::

    import pinrobust as pr
    robot = pr.load_robot("ur5")
    plant = pr.perturb_inertia(robot, scale=(0.8, 1.2), seed=0)
    law = pr.RobustTracking(robot, sigma=-4.0, omega=4.0, theta=0.05,
                            uncertainty=pr.Uncertainty.from_scaling(robot, (0.8, 1.2)))
    res = pr.simulate(plant, law, pr.Sinusoid(robot.q0, 0.3, 0.3))

The control law lives in :mod:`pinrobust.controllers.robust_tracking`; the
guarantee of Theorem 2.1 in :mod:`pinrobust.guarantee`. Visualisation helpers
are not imported here (meshcat and matplotlib are optional extras).
"""

from . import exceptions, phi
from .controllers import (
    SAFE_GAIN_STEP,
    ComputedTorque,
    Controller,
    HighGain,
    PDGravity,
    RobustTracking,
    SlidingMode,
    StepTerms,
)
from .error_functions import ErrorFunction, FDReport, FramePosition, JointSpaceError, check_error_function
from .exceptions import (
    FloatingBaseError,
    FrameNotFoundError,
    InertiaError,
    InvalidParameterError,
    JointNotFoundError,
    MassMatrixError,
    NonFiniteError,
    PinrobustError,
    PinrobustWarning,
    RobotLoadError,
    ShapeError,
    SingularErrorJacobianError,
    StiffnessWarning,
    UnknownRobotError,
    UnsupportedJointError,
    URDFError,
)
from .guarantee import Guarantee
from .realtime import LoopStats, RealTimeLoop
from .references import Circle, Quintic, Reference, Setpoint, Sinusoid
from .robot import Payload, Robot, add_payload, available_robots, load_robot, write_urdf
from .simulation import SimulationResult, simulate
from .tuning import ThetaTuning, tune_theta
from .uncertainty import (
    AssumptionMonitor,
    JointFriction,
    TruePlant,
    Uncertainty,
    UncertaintySet,
    perturb_inertia,
    urdf_friction,
)

__version__ = "0.1.0"

__all__ = [
    "load_robot",
    "available_robots",
    "Robot",
    "perturb_inertia",
    "add_payload",
    "Payload",
    "write_urdf",
    "UncertaintySet",
    "JointFriction",
    "urdf_friction",
    "TruePlant",
    "Uncertainty",
    "Reference",
    "Sinusoid",
    "Setpoint",
    "ErrorFunction",
    "JointSpaceError",
    "FramePosition",
    "check_error_function",
    "FDReport",
    "Circle",
    "Quintic",
    "Controller",
    "ComputedTorque",
    "RobustTracking",
    "SlidingMode",
    "HighGain",
    "PDGravity",
    "StepTerms",
    "SAFE_GAIN_STEP",
    "Guarantee",
    "AssumptionMonitor",
    "simulate",
    "SimulationResult",
    "tune_theta",
    "ThetaTuning",
    "RealTimeLoop",
    "LoopStats",
    "PinrobustError",
    "InvalidParameterError",
    "ShapeError",
    "NonFiniteError",
    "RobotLoadError",
    "UnknownRobotError",
    "URDFError",
    "FloatingBaseError",
    "UnsupportedJointError",
    "JointNotFoundError",
    "SingularErrorJacobianError",
    "MassMatrixError",
    "InertiaError",
    "FrameNotFoundError",
    "PinrobustWarning",
    "StiffnessWarning",
]
