"""Task space: the UR5's first three joints track a Cartesian circle with a 20 % payload error.

The wrist is locked, so the tool position (3 coordinates) is driven by 3 joints
and D1E0 = −J is square. The controller's model carries a 1 kg payload at the
tool; the true robot carries 1.2 kg. The declared set (payload 0.8–1.2 kg,
links exact) gives a proven r0 = 0.2 and ψ̄_N(q, q̇) from the regressor.
"""

import numpy as np

import pinrobust as pr

arm = pr.load_robot("ur5", locked_joints=["wrist_1_joint", "wrist_2_joint", "wrist_3_joint"])
robot = pr.add_payload(arm, "tool0", mass=1.0)                 # the controller's model
plant = pr.perturb_inertia(robot, scale=1.0, payload_scale=1.2)  # true payload: 1.2 kg
unc = pr.Uncertainty.from_scaling(robot, (1.0, 1.0), payload_scale=(0.8, 1.2))
tool = pr.FramePosition(robot, "tool0")                        # e = yd − p_tool(q) [m]
q0 = np.array(robot.q0) + np.array([0.2, -0.8, 1.2])
p0 = tool.position(q0)
ref = pr.Circle(center=p0 - [0.1, 0.0, 0.0], radius=0.1, frequency=0.3, u=[1, 0, 0], w=[0, 1, 0])
theta = pr.tune_theta(robot, 5000.0, ref, unc, error=tool, q0=q0).theta
law = pr.RobustTracking(robot, sigma=-4.0, omega=4.0, theta=theta, uncertainty=unc, error=tool)
res = pr.simulate(plant, law, ref, q0=q0, duration=3.0, dt=2e-4)
ct = pr.simulate(plant, pr.ComputedTorque(robot, -4.0, 4.0, error=tool), ref, q0=q0, duration=3.0, dt=2e-4)
print(f"robust law:      ultimate |e| = {res.ultimate_error * 1e3:.3f} mm, guaranteed δ_H = "
      f"{res.ultimate_bound * 1e3:.1f} mm, (2.24) held at every step: {res.bound_held} ({res.verdict})")
print(f"computed torque: ultimate |e| = {ct.ultimate_error * 1e3:.3f} mm (no guarantee)")
print(f"declared r0 = {unc.r0:.2f}, largest actual ‖L⁻¹ΔM L⁻ᵀ‖ = {np.nanmax(res.r_actual):.3f}; "
      f"κ₂(J) at the last step: {law.condition_number:.2f}")
