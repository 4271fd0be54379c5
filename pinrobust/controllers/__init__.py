"""Tracking controllers sharing one interface: ``torque(q, v, yd, ẏd, ÿd, t)``."""

from .base import Controller, StepTerms, TrackingController
from .computed_torque import ComputedTorque
from .robust_tracking import SAFE_GAIN_STEP, RobustTracking

__all__ = [
    "Controller",
    "TrackingController",
    "StepTerms",
    "ComputedTorque",
    "RobustTracking",
    "SAFE_GAIN_STEP",
]
