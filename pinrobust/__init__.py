"""pinrobust: the Ha–Gilbert (1984) robust tracking law on Pinocchio dynamics.

Typical use::

    import pinrobust as pr
    robot = pr.load_robot("ur5")                                  # the controller's model
    plant = pr.perturb_inertia(robot, scale=(0.8, 1.4), seed=0)   # the "true" robot
    unc = pr.Uncertainty.from_scaling(robot, (0.8, 1.4))          # what the law is told
    ref = pr.Sinusoid(center=robot.q0, amplitude=0.3, frequency=0.3)
    theta = pr.tune_theta(robot, 5000.0, ref, unc).theta          # smallest θ a 5 kHz step resolves
    law = pr.RobustTracking(robot, sigma=-4.0, omega=4.0, theta=theta, uncertainty=unc)
    res = pr.simulate(plant, law, ref, q0=robot.q0 + 0.05, duration=3.0, dt=2e-4)
    print(res)              # one line: ultimate |e| [rad], the guaranteed bound, the verdict (held)
    print(res.summary())    # a short table (a dict of JSON values; an HTML table in a notebook)

Figures: :mod:`pinrobust.plots` (``plot_error(res)`` draws ``|e(t)|`` against the bound
that covers the run; the ``plot`` extra). A notebook from robot to guarantee:
``examples/walkthrough.ipynb``.

Where things live: the control law in :mod:`pinrobust.controllers.robust_tracking`
(its arithmetic, in spec order, in :mod:`pinrobust._kernel`); the choices of Φ in
:mod:`pinrobust.phi`; declared bounds, uncertainty sets and true plants in
:mod:`pinrobust.uncertainty`; the guarantee of Theorem 2.1 in :mod:`pinrobust.guarantee`;
the simulator in :mod:`pinrobust.simulation`; errors in :mod:`pinrobust.exceptions`.
Visualisation helpers are not imported here (meshcat and matplotlib are optional extras).
"""

from . import _compile_notice  # noqa: F401 - first: one stderr line if numba compiles the kernels
from . import exceptions, phi
from .controllers import (
    ComputedTorque,
    Controller,
    HighGain,
    PDGravity,
    RobustTracking,
    SampledRobustTracking,
    SlidingMode,
)
from .error_functions import ErrorFunction, FramePosition, JointSpaceError, check_error_function
from .exceptions import PinrobustError
from .guarantee import Guarantee
from .realtime import RealTimeLoop
from .references import Circle, Quintic, Reference, Setpoint, Sinusoid
from .robot import Robot, add_payload, available_robots, load_robot, write_urdf
from .simulation import (HeavyNoise, HidingNoise, RandomNoise, SimulationResult,
                         SquareWaveNoise, simulate)
from .tuning import tune_sampled, tune_theta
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
    # robots
    "load_robot",
    "available_robots",
    "Robot",
    "add_payload",
    "write_urdf",
    # what the controller does not know, and what it is told
    "perturb_inertia",
    "UncertaintySet",
    "TruePlant",
    "JointFriction",
    "urdf_friction",
    "Uncertainty",
    "AssumptionMonitor",
    "phi",
    # references and tracking errors
    "Reference",
    "Sinusoid",
    "Setpoint",
    "Circle",
    "Quintic",
    "ErrorFunction",
    "JointSpaceError",
    "FramePosition",
    "check_error_function",
    # controllers
    "Controller",
    "RobustTracking",
    "SampledRobustTracking",
    "ComputedTorque",
    "SlidingMode",
    "HighGain",
    "PDGravity",
    "tune_theta",
    "tune_sampled",
    # the guarantee and its check
    "Guarantee",
    "simulate",
    "SimulationResult",
    "RandomNoise",
    "SquareWaveNoise",
    "HidingNoise",
    "HeavyNoise",
    "RealTimeLoop",
    # errors (every one, with its data, in pinrobust.exceptions)
    "PinrobustError",
    "exceptions",
]
