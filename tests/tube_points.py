"""Random configurations of a configuration tube, for the tests of the proofs over tubes."""

from __future__ import annotations

import numpy as np


def tube_configurations(robot, tube, rng, count):
    """Random configurations of ``tube`` (|q_i − yd_i(t)| ≤ w), a third of them at its corners (|q_i − yd_i| = w on
    every joint)."""
    out = []
    for k in range(count):
        yd = np.asarray(tube.reference(float(rng.uniform(0, tube.duration)))[0])
        off = rng.choice((-1.0, 1.0), yd.size) if k % 3 == 0 else rng.uniform(-1, 1, yd.size)
        out.append(robot.q_from_coordinates(yd + tube.width * off))
    return out
