"""Quickstart: a perturbed UR5 tracks a sinusoid under the Ha–Gilbert robust law."""

import numpy as np

import pinrobust as pr

robot = pr.load_robot("ur5")                                    # nominal model (the controller's)
plant = pr.perturb_inertia(robot, scale=(0.8, 1.4), seed=0)     # the "true" robot
unc = pr.Uncertainty.from_scaling(robot, (0.8, 1.4))            # proven r0 = 0.4 and ψ̄_N(q, q̇)
ref = pr.Sinusoid(center=robot.q0, amplitude=0.3, frequency=0.3)
theta = pr.tune_theta(robot, 5000.0, ref, unc).theta            # smallest θ a 5 kHz step resolves
law = pr.RobustTracking(robot, sigma=-4.0, omega=4.0, theta=theta, uncertainty=unc, phi="cholesky")
res = pr.simulate(plant, law, ref, q0=robot.q0 + 0.05, duration=3.0, dt=2e-4)
print(f"ultimate |e| = {res.ultimate_error:.2e} rad, guaranteed δ_H = {res.ultimate_bound:.2e} rad")
print(f"|e(t)| ≤ (2.24) at every step: {res.bound_held}; declared bounds held: {res.assumptions_held}")
yd, yd_dot, yd_ddot = ref(0.0)
tau = law.torque(robot.q0 + 0.01, np.zeros(robot.nv), yd, yd_dot, yd_ddot)  # one control step
print("K1 =", law.last.k1.round(2), "\nK2 =", law.last.k2.round(2), f"\n|W| = {law.last.w_norm:.3g}")
