"""Every plot function writes a non-empty PNG of the right kind."""

from __future__ import annotations

import numpy as np
import pytest

import pinrobust as pr

pytest.importorskip("matplotlib")
from pinrobust import plots  # noqa: E402


@pytest.fixture(scope="module")
def result():
    robot = pr.load_robot("ur5")
    unc = pr.Uncertainty.from_scaling(robot, (0.8, 1.2))
    ref = pr.Sinusoid(np.array(robot.q0), 0.3, 0.3)
    law = pr.RobustTracking(robot, -4, 4, pr.tune_theta(robot, 5000, ref, unc, duration=1.0).theta, unc)
    plant = pr.perturb_inertia(robot, (0.8, 1.2), seed=0)
    return pr.simulate(plant, law, ref, q0=np.array(robot.q0) + 0.05, duration=1.0, dt=2e-4, monitor_every=20)


@pytest.mark.parametrize("fn", ["plot_error", "plot_components", "plot_torques", "plot_w", "plot_summary"])
def test_plot_writes_png(result, tmp_path, fn):
    import matplotlib.image as mpimg
    import matplotlib.pyplot as plt

    path = tmp_path / f"{fn}.png"
    fig = getattr(plots, fn)(result, path)
    plt.close(fig)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    img = mpimg.imread(path)
    assert img.shape[0] > 200 and img.shape[1] > 300
    assert img[..., :3].std() > 0.05  # not a blank canvas
