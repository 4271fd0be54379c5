"""Tracking controllers sharing one interface: ``torque(q, v, yd, ẏd, ÿd, t)``."""

from .base import Controller, StepTerms, TrackingController
from .computed_torque import ComputedTorque
from .high_gain import HighGain
from .pd_gravity import PDGravity
from .robust_tracking import SAFE_GAIN_STEP, RobustLaw, RobustTracking
from .sampled_tracking import SampledRobustTracking
from .sliding_mode import SlidingMode

__all__ = [
    "Controller",
    "TrackingController",
    "StepTerms",
    "ComputedTorque",
    "RobustTracking",
    "RobustLaw",
    "SampledRobustTracking",
    "SlidingMode",
    "HighGain",
    "PDGravity",
    "SAFE_GAIN_STEP",
]
