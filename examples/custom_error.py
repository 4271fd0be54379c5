"""A user-written error function: track the midpoint of two frames, checked by finite differences."""

import numpy as np

import pinrobust as pr


class MidpointOfTwoFrames(pr.ErrorFunction):
    """e = yd − (p_a(q) + p_b(q)) / 2: track the midpoint of two frames (3 joints)."""

    def __init__(self, robot, a, b):
        super().__init__(3, robot.nv)
        self.fa, self.fb = pr.FramePosition(robot, a), pr.FramePosition(robot, b)

    def evaluate(self, q, v, yd, yd_dot, yd_ddot):
        for f in (self.fa, self.fb):
            f.evaluate(q, v, yd, yd_dot, yd_ddot)
        fa, fb = self.fa, self.fb
        self.e[:] = 0.5 * (fa.e + fb.e)                       # E0
        self.e_dot[:] = 0.5 * (fa.e_dot + fb.e_dot)           # ė = D1E0 q̇ + D2E0 ẏd
        self.jacobian[:] = 0.5 * (fa.jacobian + fb.jacobian)  # D1E0 = ∂E0/∂q
        self.g[:] = 0.5 * (fa.g + fb.g)                       # ë = D1E0 q̈ + g

    def midpoint(self, q):
        return 0.5 * (self.fa.position(q) + self.fb.position(q))


arm3 = pr.load_robot("ur5", locked_joints=["wrist_1_joint", "wrist_2_joint", "wrist_3_joint"])
err = MidpointOfTwoFrames(arm3, "forearm_link", "ee_link")
q0 = np.array(arm3.q0) + np.array([0.2, -0.8, 1.2])
yd0 = err.midpoint(q0)
report = pr.check_error_function(err, arm3, reference_center=yd0, q_center=q0)
print(report)
assert report.ok(1e-6), "the error function's derivatives disagree with finite differences"

ref = pr.Circle(center=yd0 - [0.05, 0, 0], radius=0.05, frequency=0.3)
unc = pr.Uncertainty.from_scaling(arm3, (0.9, 1.1))
theta = pr.tune_theta(arm3, 5000.0, ref, unc, error=err, q0=q0).theta
law = pr.RobustTracking(arm3, -4.0, 4.0, theta, unc, error=err)
plant = pr.perturb_inertia(arm3, scale=(0.9, 1.1), seed=1)
res = pr.simulate(plant, law, ref, q0=q0, duration=2.0, dt=2e-4)
print(f"midpoint tracking: ultimate |e| = {res.ultimate_error * 1e3:.3f} mm, guaranteed "
      f"{res.ultimate_bound * 1e3:.1f} mm, verdict: {res.verdict}")
