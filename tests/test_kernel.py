"""pinrobust._kernel: the compiled step against the plain-numpy reference implementation of the same formulas.

Both evaluate the specialised law of ``robust_tracking.py`` in double precision;
they differ only in the order of operations (one RNEA at a modified acceleration
vs ``N̂ + M̂U + K2``; a block Cholesky solve in the kernel vs an explicit ``L⁻ᵀ``).
Each difference is a few ulps of the terms summed, so the torques agree to
~1e-14 of the largest term; 1e-12 relative leaves two orders of margin and still
catches any change of formula (those move the torque at order 1).
"""

from __future__ import annotations

import numpy as np
import pytest

import pinrobust as pr
from conftest import assert_close, random_state
from reference_step import reference_step

RTOL = 1e-12


@pytest.mark.parametrize("phi", ["identity", "cholesky", "actuator"])
@pytest.mark.parametrize("name", ["ur5", "panda", "talos_arm", "planar_2link"])
def test_fast_step_equals_reference_implementation(robots, rng, name, phi):
    robot = robots[name]
    n = robot.nv
    sigma, omega, theta = -rng.uniform(2, 6, n), rng.uniform(2, 6, n), rng.uniform(0.02, 0.5, n)
    r0, psi_n = 0.3, 2.5
    Q = rng.uniform(1.0, 20.0, n) if phi == "actuator" else None
    law_phi = pr.phi.Cholesky("exact") if phi == "cholesky" else phi  # the reference takes ‖Φ⁻¹‖ exact
    law = pr.RobustTracking(robot, sigma, omega, theta, pr.Uncertainty(r0, psi_n), phi=law_phi, q_weights=Q)
    worst, saturated = 0.0, 0
    for k in range(100):
        q, v, yd, yd_dot, yd_ddot = random_state(robot, rng, 10 ** rng.uniform(-6, -1))
        u = np.array(law.torque(q, v, yd, yd_dot, yd_ddot))
        u_ref = reference_step(robot.model, q, v, yd, yd_dot, yd_ddot, sigma, omega, theta, r0, psi_n, phi, Q)
        scale = np.linalg.norm(u_ref)
        assert_close(u, u_ref, rtol=0, atol=RTOL * scale, what=f"u ({name}, {phi}, state {k})")
        worst = max(worst, np.linalg.norm(u - u_ref) / scale)
        saturated += law.last.saturated
    assert 0 < saturated < 100, "both branches of η(W) must be exercised"
    print(f"{name} {phi}: worst relative difference {worst:.2e}")
