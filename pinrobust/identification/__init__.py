"""Identification from joint logs: measured inertial parameters, friction and a confidence set the
guarantee is built on (docs/identification.md).

From an excitation trajectory to the law's bounds::

    import pinrobust as pr
    from pinrobust import identification as idf

    nominal = pr.load_robot("ur5")
    design = idf.design_excitation(nominal, duration=60.0)         # Fourier series, well conditioned
    plant = pr.UncertaintySet(nominal, mass=(0.8, 1.2), inertia=(0.8, 1.2)).sample(0)
    log = idf.simulate_log(plant, design.trajectory, duration=60.0)  # or idf.read_log("run.csv")
    ident = idf.identify(nominal, log, confidence=0.95)
    unc = ident.bounds(configurations=ident.configurations_along(reference, 3.0))

Modules: :mod:`~.parameters` (what torques are linear in; base parameters),
:mod:`~.excitation` (the trajectory), :mod:`~.logs` (reading and writing logs),
:mod:`~.sensors` (simulated logging), :mod:`~.estimation` (weighted least squares and covariance),
:mod:`~.consistency` (physically consistent parameters), :mod:`~.confidence_set` (the ellipsoid and
the bounds proven over it), :mod:`~.region` (``r0`` proven over a tube around the reference),
:mod:`~.identified` (:func:`identify`, the whole pipeline).
"""

from .confidence_set import EllipsoidPsiBound, ParameterSet
from .estimation import Estimate, estimate
from .excitation import ExcitationDesign, FourierExcitation, design_excitation
from .identified import Identification, identify
from .logs import JointLog, read_log, write_rosbag
from .parameters import BaseParameters, ParameterLayout
from .region import ConfigurationTube, RegionProof, prove_r0_over
from .sensors import SensorNoise, simulate_log

__all__ = [
    "BaseParameters",
    "ConfigurationTube",
    "EllipsoidPsiBound",
    "Estimate",
    "ExcitationDesign",
    "FourierExcitation",
    "Identification",
    "JointLog",
    "ParameterLayout",
    "ParameterSet",
    "RegionProof",
    "SensorNoise",
    "design_excitation",
    "estimate",
    "identify",
    "prove_r0_over",
    "read_log",
    "simulate_log",
    "write_rosbag",
]
