"""Tracking-error functions ``e = E0(q, yd)`` (spec §2), one class per file."""

from .base import ErrorFunction
from .checks import FDReport, check_error_function
from .frame_position import FramePosition
from .joint_space import JointSpaceError

__all__ = ["ErrorFunction", "JointSpaceError", "FramePosition", "check_error_function", "FDReport"]
