"""Tracking-error functions ``e = E0(q, yd)`` (spec §2), one class per file."""

from .base import ErrorFunction
from .joint_space import JointSpaceError

__all__ = ["ErrorFunction", "JointSpaceError"]
