"""Robots: loading (example-robot-data by name, shipped or user URDF files, Pinocchio models), the model, payloads,
generated chains and trees (benchmarks at scale).

A :class:`Robot` bundles a Pinocchio ``Model`` (the rigid-body dynamics the law
uses) with its geometry models (for display) and where it came from.
"""

from .catalog import RobotEntry
from .checks import check_inertias
from .generated import branched_tree, serial_chain
from .loading import available_robots, load_robot, robot_catalog, shipped_urdf_dir
from .model import Robot
from .payload import Payload, add_payload, inertia_components
from .urdf_writer import write_urdf

__all__ = ["Robot", "load_robot", "available_robots", "robot_catalog", "RobotEntry", "shipped_urdf_dir",
           "check_inertias", "Payload", "add_payload", "inertia_components", "write_urdf", "serial_chain",
           "branched_tree"]
