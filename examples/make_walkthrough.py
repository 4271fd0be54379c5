"""Write examples/walkthrough.ipynb (outputs stripped) from the cells below.

Run ``python examples/make_walkthrough.py`` after editing a cell; the notebook is
executed headless in CI by ``tests/test_notebook.py``. Runs are kept at 2 s of
simulated time so the whole notebook executes in well under a minute.
"""

from __future__ import annotations

from pathlib import Path

import nbformat

CELLS = [
    ("markdown", """# pinrobust walkthrough: from a robot to Theorem 2.1's guarantee

A UR5 whose real inertias are not the ones the controller knows, the Ha–Gilbert robust
tracking law told only *bounds* on that error, and the error bound of Theorem 2.1 checked
against the simulated robot. Units are SI: [rad], [rad/s], [N·m], [s], [Hz]."""),
    ("code", """import numpy as np
import pinrobust as pr
from pinrobust import plots

robot = pr.load_robot("ur5")     # the nominal model: what the controller knows
robot.name, robot.nv"""),
    ("markdown", """## 1. The true robot: a perturbed copy

`perturb_inertia` scales every link's mass and inertia by a factor drawn in [0.8, 1.4]:
this plant is what the simulator integrates; the controller never sees it."""),
    ("code", """plant = pr.perturb_inertia(robot, scale=(0.8, 1.4), seed=0)
plant.inertia_scales.round(3)"""),
    ("markdown", """## 2. What the controller is told: declared bounds

`Uncertainty.from_scaling` proves, for *every* plant in that set, the bounds the theorem needs:
`r0` bounds the relative inertia error `‖Φ⁻¹M̂⁻¹ΔMΦ‖` (it must be < 0.5) and `ψ̄_N(q, q̇)`
bounds the error in the bias torques. The law uses only these."""),
    ("code", """unc = pr.Uncertainty.from_scaling(robot, (0.8, 1.4))
print(f"r0 = {unc.r0:.3f}")"""),
    ("markdown", """## 3. The reference and θ

θ scales the boundary layer of the robust term: a small θ means a small guaranteed error, but a
stiff law. `tune_theta` picks the smallest θ whose inner gain a 5 kHz step (`dt = 0.2 ms`)
resolves, and says what ultimate error that θ guarantees (`delta_h`, in rad)."""),
    ("code", """ref = pr.Sinusoid(center=robot.q0, amplitude=0.3, frequency=0.3)
tuning = pr.tune_theta(robot, 5000.0, ref, unc, duration=2.0)
print(f"θ = {np.round(tuning.theta, 4)}, guaranteed ultimate |e| δ_H = {tuning.delta_h:.3g} rad")"""),
    ("markdown", """## 4. Simulate

The law on the true plant, starting 0.05 rad off the reference, for 2 s. The simulator checks
the stiffness of the step, runs the assumption monitor (the *actual* model error against the
declared bounds) and compares `|e(t)|` with the bound (2.24) at every step. `res` shows as a table."""),
    ("code", """law = pr.RobustTracking(robot, sigma=-4.0, omega=4.0, theta=tuning.theta, uncertainty=unc)
res = pr.simulate(plant, law, ref, q0=robot.q0 + 0.05, duration=2.0, dt=2e-4)
res"""),
    ("markdown", """`print(res)` is one line, and `res.summary()` is a dict of JSON values (what
`pinrobust simulate --json` writes) that prints as the same short table."""),
    ("code", """print(res)
s = res.summary()
print(s["verdict"], s["ultimate_error"], s["units"])"""),
    ("markdown", """## 5. The error against the bound

Green dashed: the bound (2.24), drawn green because the verdict is `held` (every check behind it
was evaluated and passed). A run the theorem does not cover draws its bound grey, or none."""),
    ("code", """plots.plot_error(res)"""),
    ("markdown", """## 6. What the verdict means"""),
    ("code", """print(res.verdict)
print(pr.simulation.VERDICTS[res.verdict])"""),
    ("markdown", """`held` is a statement about *this* run: the declared bounds were true for this plant
along the motion (checked, not assumed), the integration step resolved the law, and the error
stayed below (2.24) at every step. It is not a proof for other plants or references: the
theorem gives that, for any plant that satisfies the declared bounds. The bound is conservative
(here far above the achieved error) because the declared bounds are worst cases over the whole
set and θ must be large enough for the step to resolve the law.

Other verdicts: `sampled` (zero-order hold at a control rate: the continuous theorem does not cover
it, the bound is drawn grey), `unresolved` (the step is too coarse for the law), `n/a` (no theorem:
e.g. computed torque, below, or declared bounds that the plant breaks), `stopped`, `unchecked`,
`violated`."""),
    ("code", """ct_law = pr.ComputedTorque(robot, sigma=-4.0, omega=4.0)
ct = pr.simulate(plant, ct_law, ref, q0=robot.q0 + 0.05, duration=2.0, dt=2e-4)
print(ct)
print(f"ultimate |e|, computed torque / robust law: {ct.ultimate_error / res.ultimate_error:.0f}")
plots.plot_error(ct)"""),
    ("markdown", """Computed torque on the perturbed plant has no theorem, so no bound is drawn (the legend
says so), and its error settles far above the robust law's.

Next: `plots.plot_summary(res)` (error, per-joint bounds, `|W|`, torques on one page);
`examples/cartesian_circle.py` for a task-space error (a frame position, in m); and the 3-D
playback of a run with meshcat (`pinrobust.viz`, the `viz` extra)."""),
]


def build() -> nbformat.NotebookNode:
    """The walkthrough notebook, outputs empty, kernel ``python3``."""
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.metadata["language_info"] = {"name": "python"}
    make = {"markdown": nbformat.v4.new_markdown_cell, "code": nbformat.v4.new_code_cell}
    nb.cells = [make[kind](text) for kind, text in CELLS]
    for i, cell in enumerate(nb.cells):
        cell["id"] = f"cell-{i:02d}"  # stable ids: regenerating gives the same file
    return nb


if __name__ == "__main__":
    path = Path(__file__).with_name("walkthrough.ipynb")
    nbformat.write(build(), path)
    print(f"wrote {path}")
