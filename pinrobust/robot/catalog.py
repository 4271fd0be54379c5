"""Which robot names :func:`~pinrobust.load_robot` accepts, and why the others are left out.

example-robot-data lists 72 robots, most of them legged or humanoid: loading all of them to
find out which ones are fixed-base arms takes about 50 s. The classification here costs no
loading at all:

* a robot whose example-robot-data loader sets ``free_flyer`` gets a ``JointModelFreeFlyer``
  root joint from that loader, which :func:`~pinrobust.robot.checks.check_fixed_base` refuses;
* the few other robots that :func:`load_robot` refuses are listed in :data:`REFUSED`, found by
  loading every robot (example-robot-data 5.0, Pinocchio 4.1);
* every other name loads.

``tests/test_robot.py`` loads every robot of :data:`REFUSED`, a few floating-base ones and a few
loadable ones (and, marked slow, every robot listed as loadable), so the table cannot drift from
what :func:`load_robot` does without a test failing.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["RobotEntry", "classify_robots", "REFUSED", "FLOATING_BASE", "SHIPPED", "EXAMPLE_ROBOT_DATA"]

#: Where a name comes from.
SHIPPED = "pinrobust urdf/"
EXAMPLE_ROBOT_DATA = "example-robot-data"

#: The kind of refusal of a floating-base robot (the most common one).
FLOATING_BASE = "floating base"

#: example-robot-data robots refused for another reason than a floating base:
#: name → (kind of refusal, reason with what to do instead).
REFUSED: dict[str, tuple[str, str]] = {
    "cassie": (
        "fails to build",
        "example-robot-data builds it from an SDF file, which this Pinocchio cannot read "
        "(no SDFormat support); its base floats anyway",
    ),
    "bravo7_gripper": (
        "massless joints",
        "its finger joints move no mass; load_robot('bravo7_gripper', "
        "locked_joints=['bravo_finger1_joint', 'bravo_finger2_joint']) gives the 6-joint arm",
    ),
}


@dataclass(frozen=True)
class RobotEntry:
    """One robot name and whether :func:`~pinrobust.load_robot` loads it.

    Attributes:
        name: The name to pass to :func:`~pinrobust.load_robot`.
        source: :data:`SHIPPED` (a URDF of pinrobust's ``urdf/`` folder) or :data:`EXAMPLE_ROBOT_DATA`.
        kind: ``""`` when the robot loads as a fixed-base arm, else the kind of refusal
            (:data:`FLOATING_BASE`, ``"fails to build"``, ...).
        reason: Why it is refused and what to do instead (``""`` when it loads).
    """

    name: str
    source: str
    kind: str = ""
    reason: str = ""

    @property
    def loads(self) -> bool:
        """True when ``load_robot(name)`` gives a fixed-base robot."""
        return not self.kind


def _erd_loaders() -> dict:
    try:
        import example_robot_data as erd
    except ImportError:  # pragma: no cover - it is a hard dependency
        return {}
    return dict(erd.ROBOTS)


def classify_robots(shipped: tuple[str, ...] = ()) -> list[RobotEntry]:
    """Every robot name known to pinrobust, sorted, each with whether it loads and why not.

    Args:
        shipped: Names of the URDFs shipped with pinrobust (they all load; tested).

    Returns:
        One entry per name; a shipped URDF hides an example-robot-data robot of the same name,
        as in :func:`~pinrobust.load_robot`.
    """
    entries = {name: RobotEntry(name, SHIPPED) for name in shipped}
    for name, loader in _erd_loaders().items():
        if name in entries:
            continue
        if name in REFUSED:
            kind, reason = REFUSED[name]
        elif getattr(loader, "free_flyer", False):
            kind, reason = FLOATING_BASE, (
                "example-robot-data gives it a free-flyer root joint: a legged, flying or mobile robot, "
                "where the law needs a fixed-base, fully actuated arm")
        else:
            kind, reason = "", ""
        entries[name] = RobotEntry(name, EXAMPLE_ROBOT_DATA, kind, reason)
    return [entries[name] for name in sorted(entries)]
