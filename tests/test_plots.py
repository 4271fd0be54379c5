"""The figures: non-empty PNGs, axes in the error's units, sane log limits, and only the bound that covers a run,
styled by its verdict (certified green only when held)."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest

import pinrobust as pr

pytest.importorskip("matplotlib")
import matplotlib.colors as mcolors  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402

from pinrobust import plots  # noqa: E402

DT = 2e-4


@pytest.fixture(scope="module")
def ur5():
    return pr.load_robot("ur5")


@pytest.fixture(scope="module")
def setup(ur5):
    unc = pr.Uncertainty.from_scaling(ur5, (0.8, 1.2))
    ref = pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3)
    plant = pr.perturb_inertia(ur5, (0.8, 1.2), seed=0)
    return unc, ref, plant, np.array(ur5.q0) + 0.05


@pytest.fixture(scope="module")
def result(ur5, setup):
    """The robust law, continuous, resolved and monitored: verdict held."""
    unc, ref, plant, q0 = setup
    law = pr.RobustTracking(ur5, -4, 4, pr.tune_theta(ur5, 5000, ref, unc, duration=1.0).theta, unc)
    res = pr.simulate(plant, law, ref, q0=q0, duration=1.0, dt=DT, monitor_every=20)
    assert res.verdict == "held"
    return res


@pytest.fixture(scope="module")
def zoh(ur5, setup):
    """The robust law at 1 kHz zero-order hold: verdict sampled (no theorem covers it)."""
    unc, ref, plant, q0 = setup
    law = pr.RobustTracking(ur5, -4, 4, pr.tune_theta(ur5, 1000, ref, unc, duration=1.0).theta, unc)
    res = pr.simulate(plant, law, ref, q0=q0, duration=1.0, dt=DT, mode="zoh", control_rate=1000.0, monitor_every=20)
    assert res.verdict == "sampled"
    return res


@pytest.fixture(scope="module")
def ct_perturbed(ur5, setup):
    _, ref, plant, q0 = setup
    return pr.simulate(plant, pr.ComputedTorque(ur5, -4, 4), ref, q0=q0, duration=1.0, dt=DT)


@pytest.fixture(scope="module")
def ct_exact(ur5, setup):
    _, ref, _, q0 = setup
    return pr.simulate(ur5, pr.ComputedTorque(ur5, -4, 4), ref, q0=q0, duration=1.0, dt=DT)


@pytest.fixture(scope="module")
def frame_run():
    """examples/cartesian_circle.py, 1 s: a frame-position error [m] that starts exactly on the reference."""
    arm = pr.load_robot("ur5", locked_joints=["wrist_1_joint", "wrist_2_joint", "wrist_3_joint"])
    robot = pr.add_payload(arm, "tool0", mass=1.0)
    plant = pr.perturb_inertia(robot, scale=1.0, payload_scale=1.2)
    unc = pr.Uncertainty.from_scaling(robot, (1.0, 1.0), payload_scale=(0.8, 1.2))
    tool = pr.FramePosition(robot, "tool0")
    q0 = np.array(robot.q0) + np.array([0.2, -0.8, 1.2])
    p0 = tool.position(q0)
    ref = pr.Circle(center=p0 - [0.1, 0.0, 0.0], radius=0.1, frequency=0.3, u=[1, 0, 0], w=[0, 1, 0])
    theta = pr.tune_theta(robot, 5000.0, ref, unc, error=tool, q0=q0, duration=1.0).theta
    law = pr.RobustTracking(robot, sigma=-4.0, omega=4.0, theta=theta, uncertainty=unc, error=tool)
    res = pr.simulate(plant, law, ref, q0=q0, duration=1.0, dt=DT, monitor_every=20)
    assert res.error_norm[0] < 1e-12  # the old 1e-16 floor stretched this plot over 16 decades
    return res


def _data_lines(ax):
    """The lines of an axes that carry data (not legend-only handles)."""
    return [line for line in ax.get_lines() if len(line.get_xdata()) > 1]


def _decades(ax) -> float:
    lo, hi = ax.get_ylim()
    return math.log10(hi / lo)


@pytest.mark.parametrize("fn", ["plot_error", "plot_components", "plot_torques", "plot_w", "plot_summary"])
def test_plot_writes_png(result, tmp_path, fn):
    import matplotlib.image as mpimg

    path = tmp_path / f"{fn}.png"
    fig = getattr(plots, fn)(result, path)
    plt.close(fig)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    img = mpimg.imread(path)
    assert img.shape[0] > 200 and img.shape[1] > 300
    assert img[..., :3].std() > 0.05  # not a blank canvas


def test_plots_return_a_figure_and_write_nothing_without_a_path(result, tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    monkeypatch.chdir(tmp_path)
    fig = plots.plot_error(result)
    assert isinstance(fig, Figure) and list(tmp_path.iterdir()) == []
    plt.close(fig)


def test_axes_are_labelled_in_the_errors_units(result, frame_run):
    fig = plots.plot_error(result)
    assert fig.axes[0].get_ylabel() == "|e| [rad]"
    plt.close(fig)
    fig = plots.plot_components(result)
    assert fig.axes[0].get_ylabel().startswith("|e_i| [rad]")
    plt.close(fig)
    fig = plots.plot_error(frame_run)
    assert fig.axes[0].get_ylabel() == "|e| [m]"
    plt.close(fig)
    fig = plots.plot_components(frame_run)
    assert fig.axes[0].get_ylabel().startswith("|e_i| [m]")
    plt.close(fig)


@pytest.mark.parametrize("fn", ["plot_error", "plot_components", "plot_w"])
def test_log_axes_span_a_sane_number_of_decades(frame_run, result, fn):
    for res in (frame_run, result):
        fig = getattr(plots, fn)(res)
        ax = fig.axes[0]
        lo, hi = ax.get_ylim()
        assert _decades(ax) <= plots.MAX_DECADES + 1, (fn, lo, hi)
        if fn == "plot_error":  # the floor sits FLOOR_DECADES below the ultimate error, which stays visible
            assert lo == pytest.approx(res.ultimate_error / 10**plots.FLOOR_DECADES, rel=1e-9)
            assert hi > res.bound[0]
        plt.close(fig)


def test_held_run_draws_a_certified_green_bound(result):
    fig = plots.plot_error(result)
    lines = _data_lines(fig.axes[0])
    assert [line.get_label() for line in lines] == [
        "|e(t)| achieved", "bound (2.24), certified: below it at every step (verdict: held)"]
    assert mcolors.to_hex(lines[1].get_color()) == mcolors.to_hex("C2") and lines[1].get_linestyle() == "--"
    plt.close(fig)


def test_zoh_bound_is_grey_and_not_certified(zoh):
    style = plots.bound_style(zoh)
    assert not style.certified
    fig = plots.plot_error(zoh)
    bound = _data_lines(fig.axes[0])[1]
    assert bound.get_label() == "continuous-time bound (2.24), not certified at this rate (verdict: sampled)"
    assert mcolors.to_hex(bound.get_color()) == mcolors.to_hex("0.45") and bound.get_linestyle() == "--"
    np.testing.assert_array_equal(bound.get_ydata(), zoh.bound)
    plt.close(fig)
    fig = plots.plot_components(zoh)
    assert "not certified: verdict sampled" in fig.axes[0].get_title()
    assert all(line.get_alpha() == 0.45 for line in _data_lines(fig.axes[0]) if line.get_linestyle() == "--")
    plt.close(fig)


def test_bound_style_follows_the_verdict(zoh, result):
    """A sampled run whose verdict were held (a sampled-data certificate) is drawn green, with no change in plots."""

    class Certified(type(zoh)):
        verdict = "held"

    certified = Certified(**{f.name: getattr(zoh, f.name) for f in dataclasses.fields(zoh)})
    assert plots.bound_style(certified).color == "C2" and plots.bound_style(certified).certified
    exceeded = dataclasses.replace(result, bound=result.bound * 1e-3)  # the same run against a bound 1000× lower
    assert exceeded.verdict == "violated"
    style = plots.bound_style(exceeded)
    assert style.color == "C3" and "EXCEEDED" in style.label and not style.certified


def test_no_bound_for_computed_torque_on_a_perturbed_plant(ct_perturbed):
    assert ct_perturbed.exact_bound_applies is False
    fig = plots.plot_error(ct_perturbed)
    ax = fig.axes[0]
    assert [line.get_label() for line in _data_lines(ax)] == ["|e(t)| achieved"]  # no (2.24), no (2.25)
    assert ax.get_legend().get_title().get_text() == "no bound drawn: computed torque on a perturbed plant (no theorem)"
    assert ax.get_title() == "tracking error (no bound covers this run)"
    plt.close(fig)


def test_exact_model_bound_drawn_for_computed_torque_on_the_model(ct_exact):
    fig = plots.plot_error(ct_exact)
    labels = [line.get_label() for line in _data_lines(fig.axes[0])]
    assert labels == ["|e(t)| achieved", "exact-model bound (2.25): the plant is the controller's model"]
    assert ct_exact.exact_bound_held  # and the error is below it
    plt.close(fig)


def test_no_backend_is_forced(tmp_path):
    """The module leaves matplotlib's backend alone (a notebook's inline one, a desktop window...)."""
    code = ("import matplotlib; matplotlib.use('svg'); import numpy as np, pinrobust as pr; "
            "from pinrobust import plots; "
            "r = pr.load_robot('ur5'); ref = pr.Sinusoid(np.array(r.q0), 0.3, 0.3); "
            "res = pr.simulate(r, pr.ComputedTorque(r), ref, duration=0.01, dt=1e-3); "
            f"plots.plot_error(res, {str(tmp_path / 'e.png')!r}); print(matplotlib.get_backend())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().lower() == "svg"
    assert (tmp_path / "e.png").read_bytes()[:4] == b"\x89PNG"


def test_computed_torque_has_no_boundary_layer_to_draw(ct_perturbed):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "cannot be log-scaled" warning from an all-zero |W|
        fig = plots.plot_w(ct_perturbed)
    ax = fig.axes[0]
    assert ax.get_title() == "boundary layer: none (ComputedTorque has no W)"
    assert [line.get_label() for line in ax.get_lines()] == ["|W| = 1: saturation (η = W/|W| above)"]
    assert _decades(ax) < 3
    plt.close(fig)
