"""The README's figure: the quickstart run's |e(t)| against Theorem 2.1's bound, with computed torque for contrast.

Writes docs/img/error-vs-bound.png (or the path given as the first argument). Headless is fine:
matplotlib picks its Agg backend itself when there is no display.
"""

import sys
from pathlib import Path

import pinrobust as pr
from pinrobust import plots

robot = pr.load_robot("ur5")
plant = pr.perturb_inertia(robot, scale=(0.8, 1.4), seed=0)
unc = pr.Uncertainty.from_scaling(robot, (0.8, 1.4))
ref = pr.Sinusoid(center=robot.q0, amplitude=0.3, frequency=0.3)
theta = pr.tune_theta(robot, 5000.0, ref, unc).theta
law = pr.RobustTracking(robot, sigma=-4.0, omega=4.0, theta=theta, uncertainty=unc, phi="cholesky")
res = pr.simulate(plant, law, ref, q0=robot.q0 + 0.05, duration=3.0, dt=2e-4)
ct = pr.simulate(plant, pr.ComputedTorque(robot, -4.0, 4.0), ref, q0=robot.q0 + 0.05, duration=3.0, dt=2e-4)

fig = plots.plot_error(res)  # |e(t)| [rad] and the bound (2.24), green: the verdict is held
ax = fig.axes[0]
ax.get_lines()[0].set_label("robust law |e(t)|")
ax.semilogy(ct.t, ct.error_norm, color="C1", lw=1, label="computed torque |e(t)| (no theorem on this plant)")
ax.legend(fontsize=8, loc="lower left")
ax.set_title("quickstart: UR5, inertias ×0.8–1.4: |e(t)| and Theorem 2.1's bound", fontsize=10)
fig.tight_layout()
default = Path(__file__).resolve().parents[1] / "docs" / "img" / "error-vs-bound.png"
path = Path(sys.argv[1]) if len(sys.argv) > 1 else default
fig.savefig(path, dpi=110)
print(res)
print(ct)
print(f"wrote {path}")
