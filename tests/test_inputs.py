"""Every bad input of the reliability review gets a package error that says what was wrong and what
was expected (type *and* message checked), and finite inputs never give a non-finite torque."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr
from pinrobust.campaign import CampaignSpec, run_campaign

Z6 = np.zeros(6)


def _z():
    return np.zeros(6)


# -- model validation at load ------------------------------------------------------------------------
def _urdf_variant(tmp_path, name, old, new, count=1):
    text = (pr.robot.shipped_urdf_dir() / "planar_2link.urdf").read_text()
    assert text.count(old) >= count
    path = tmp_path / f"{name}.urdf"
    path.write_text(text.replace(old, new, count))
    return path


@pytest.mark.parametrize(
    "name, old, new, count, message",
    [
        ("nan_mass", '<mass value="1.0"/>', '<mass value="nan"/>', 1,
         r"links with a non-numeric, non-finite or negative inertial value: link1 \(<mass value=\"nan\">\)"),
        ("negative_mass", '<mass value="1.0"/>', '<mass value="-2.0"/>', 1,
         r"link1 \(<mass value=\"-2.0\">\); expected finite numbers, a mass ≥ 0 \[kg\]"),
        ("zero_mass", '<mass value="1.0"/>', '<mass value="0.0"/>', 2,
         r"joints \['joint1', 'joint2'\] move no mass .*lock them, e\.g\. load_robot\("),
        ("triangle", 'ixx="0.0001"', 'ixx="0.5"', 1,
         r"rotational inertia is not physical: joint1 \(principal moments .*triangle inequality I_a \+ I_b ≥ I_c"),
        ("negative_inertia", 'izz="0.0833333333333333"', 'izz="-0.0833333333333333"', 1,
         r"joint1 .*expected a symmetric positive semi-definite matrix"),
    ],
)
def test_unphysical_inertias_are_refused_at_load(tmp_path, name, old, new, count, message):
    path = _urdf_variant(tmp_path, name, old, new, count)
    with pytest.raises(pr.InertiaError, match=message) as info:
        pr.load_robot(path)
    assert {"joint1", "link1"} & set(info.value.bodies) and info.value.robot == name


def test_negative_mass_in_a_model_is_refused(ur5):
    """Models built in Python (not from a URDF) get the same check, on the Pinocchio inertias."""
    model = ur5.model.copy()
    model.inertias[2] = pin.Inertia(-1.0, np.zeros(3), np.eye(3) * 1e-3)
    with pytest.raises(pr.InertiaError, match=r"bodies with a negative or non-finite mass .*shoulder_lift_joint \(mass -1.0 kg"):
        pr.robot.check_inertias(model, "edited")


def test_a_directory_is_not_called_missing(tmp_path):
    with pytest.raises(pr.URDFError, match=r"is a directory; expected the path of a .urdf file"):
        pr.load_robot(str(tmp_path) + "/")


def test_massless_fingers_name_the_joints_to_lock():
    with pytest.raises(pr.InertiaError, match=r"joints \['bravo_finger1_joint', 'bravo_finger2_joint'\] move no mass"):
        pr.load_robot("bravo7_gripper")
    arm = pr.load_robot("bravo7_gripper", locked_joints=["bravo_finger1_joint", "bravo_finger2_joint"])
    assert arm.nv == 6


def test_mass_matrix_error_carries_q(ur5):
    """A model made singular after loading (a user's own edit) fails with q, in the law and the ψ̄_N bound."""
    broken = ur5.copy()
    for j in range(1, broken.model.njoints):
        broken.model.inertias[j] = pin.Inertia.Zero()
    unc = pr.Uncertainty.from_scaling(broken, (0.9, 1.1))
    law = pr.RobustTracking(broken, -4, 4, 0.5, unc)
    q = np.array(ur5.q0)
    with pytest.raises(pr.MassMatrixError, match=r"not positive definite at q = \[.*expected a model whose every joint"):
        law.torque(q, _z(), q.copy(), _z(), _z())
    with pytest.raises(pr.MassMatrixError) as info:
        unc.psi_n(q, _z())
    np.testing.assert_array_equal(info.value.q, q)


# -- controllers ------------------------------------------------------------------------------------
@pytest.mark.parametrize("cls", [pr.ComputedTorque, pr.SlidingMode, pr.HighGain])
@pytest.mark.parametrize(
    "arg, value, message",
    [
        (1, 1e160, r"v has an entry of magnitude 1e\+160, beyond 1e\+50.*expected a state in SI units"),
        (0, 1e308, r"q has an entry of magnitude 1e\+308, beyond 1e\+50"),
        (4, -1e60, r"yd_ddot has an entry of magnitude 1e\+60"),
        (2, np.nan, r"yd must be finite, but entries \[0, 1, 2, 3, 4, 5\] are \[nan"),
    ],
)
def test_huge_or_non_finite_inputs_are_refused_by_every_controller(ur5, cls, arg, value, message):
    args = [np.array(ur5.q0), _z(), np.array(ur5.q0), _z(), _z()]
    args[arg] = np.full(6, value)
    with pytest.raises(pr.PinrobustError, match=message):
        cls(ur5).torque(*args)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(sigma=-1e200), r"sigma must be ≥ -1e\+06 \[1/s\] \(poles that fast are beyond any actuator\)"),
        (dict(omega=1e200), r"omega must be in \[1e-06, 1e\+06\] \[rad/s\]"),
        (dict(omega=1e-300), r"omega must be in \[1e-06, 1e\+06\] \[rad/s\]"),
        (dict(sigma="fast"), r"sigma must be numbers, got str 'fast'"),
        (dict(theta=1e-300), r"theta must be in \[1e-09, 1e\+09\] \(units of e; the boundary-layer gain"),
        (dict(phi="actuator", q_weights=1e-200), r"q_weights must be in \[1e-9, 1e12\] \[N·m\] \(the law divides by Q²\)"),
    ],
)
def test_out_of_range_design_parameters(ur5, kwargs, message):
    unc = pr.Uncertainty(0.1, 1.0)
    kw = dict(sigma=-4.0, omega=4.0, theta=0.5, phi="identity") | kwargs
    with pytest.raises(pr.InvalidParameterError, match=message):
        pr.RobustTracking(ur5, kw.pop("sigma"), kw.pop("omega"), kw.pop("theta"), unc, **kw)


def test_time_and_psi_callable_outputs_are_checked(ur5):
    ct = pr.ComputedTorque(ur5)
    q = np.array(ur5.q0)
    with pytest.raises(pr.InvalidParameterError, match=r"t must be a number \(the time of the step, \[s\]\), got str 'x'"):
        ct.torque(q, _z(), q.copy(), _z(), _z(), t="x")
    for bad, shown in ((lambda q, v, t: np.ones(3), "ndarray"), (lambda q, v, t: None, "NoneType"),
                       (lambda q, v, t: "1.0", "str")):
        law = pr.RobustTracking(ur5, -4, 4, 0.5, pr.Uncertainty(0.1, bad), phi="identity")
        with pytest.raises(pr.InvalidParameterError, match=rf"psi_n\(q, v, t\) returned {shown} .*expected one float"):
            law.torque(q, _z(), q.copy(), _z(), _z())


def test_continuous_joints_need_unit_cos_sin_pairs():
    dp = pr.load_robot("double_pendulum_continuous")
    msg = r"continuous joint 'joint1' has \(cos θ, sin θ\) = \[3.0, 0.0\] of norm 3; expected a unit vector"
    with pytest.raises(pr.InvalidParameterError, match="q: " + msg):
        pr.ComputedTorque(dp).torque(np.array([3.0, 0, 1, 0]), np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2))
    with pytest.raises(pr.InvalidParameterError, match="q0: " + msg):
        pr.simulate(dp, pr.ComputedTorque(dp), pr.Setpoint(np.zeros(2)), q0=np.array([3.0, 0, 1, 0]), duration=0.01)


# -- uncertainty, plants, references, guarantee, tuning, campaigns --------------------------------------
def test_uncertainty_and_plant_arguments(ur5):
    cases = [
        (lambda: pr.UncertaintySet(ur5, mass=0.9), r"mass = 0.9: expected a range \(lo, hi\) of two numbers"),
        (lambda: pr.UncertaintySet(ur5, mass=(0.9, 1, 1.1)), r"mass = \(0.9, 1, 1.1\): expected a range \(lo, hi\)"),
        (lambda: pr.UncertaintySet(ur5, com_offset="big"), r"com_offset must be a number \(largest centre-of-mass"),
        (lambda: pr.UncertaintySet(ur5, com_offset=0.01).bounds(samples=0), r"samples must be ≥ 1"),
        (lambda: pr.UncertaintySet(ur5, com_offset=0.01).bounds(margin=0.5),
         r"margin must be ≥ 1 \(a factor < 1 would label an under-estimate as a bound\)"),
        (lambda: pr.UncertaintySet(ur5).sample(-1), r"seed must be ≥ 0 \(a random seed: an integer ≥ 0\), got -1"),
        (lambda: pr.UncertaintySet(ur5).sample(None), r"seed must be an integer .*got NoneType None"),
        (lambda: pr.perturb_inertia(ur5, (0.9, 1.1), seed=1.5), r"seed must be an integer .*got float 1.5"),
        (lambda: pr.perturb_inertia(ur5, "abc"), r"scale must be numbers, got str 'abc'"),
        (lambda: pr.perturb_inertia(ur5, ("a", 1.1)), r"scale must be numbers \(a scalar or an array of floats\)"),
        (lambda: pr.add_payload(ur5, "tool0", float("nan")), r"payload mass must be a finite number \(\[kg\]\)"),
    ]
    for make, message in cases:
        with pytest.raises(pr.InvalidParameterError, match=message):
            make()


def test_reference_guarantee_and_frame_arguments(ur5, robots):
    cases = [
        (lambda: pr.Sinusoid(ur5.q0)("x"), r"t must be a number \(the sample time, \[s\]\), got str 'x'"),
        (lambda: pr.Quintic(Z6, Z6 + 1, duration="2"), r"duration must be a number \(the motion time, \[s\]\)"),
        (lambda: pr.Guarantee(np.array([-4.0]), np.array([4.0]), np.array([0.1]), 0.5, -1.0),
         r"v0 must be finite and ≥ 0 \(v\(t0\) = \|P_H⁻¹ T\(t0\)\| ≥ 0, a norm\), got -1.0"),
        (lambda: pr.Guarantee(np.array([4.0]), np.array([4.0]), np.array([0.1]), 0.5, 1.0), r"sigma must be < 0"),
        (lambda: pr.FramePosition(ur5, "tool0", axes=("x", "z")),
         r"axes must be distinct world axes among 0 \(x\), 1 \(y\), 2 \(z\), given as integers, got \('x', 'z'\)"),
        (lambda: pr.FramePosition(robots["planar_2link"], "tool", axes=(0.5, 2)), r"given as integers, got \(0.5, 2\)"),
    ]
    for make, message in cases:
        with pytest.raises(pr.InvalidParameterError, match=message):
            make()


def test_tuning_arguments(ur5):
    unc = pr.Uncertainty.from_scaling(ur5, (0.9, 1.1))
    ref = pr.Sinusoid(ur5.q0)
    for kwargs, message in [
        (dict(omega=-4), r"omega must be > 0 \(imaginary part of the error poles"),
        (dict(psi_margin=float("nan")), r"psi_margin must be a finite number \(the safety factor on ψ, ≥ 1\), got nan"),
        (dict(samples=0), r"samples must be ≥ 1 \(the number of sample times\)"),
        (dict(duration=-1.0), r"duration must be > 0 \(the time span of the reference sampled"),
    ]:
        with pytest.raises(pr.InvalidParameterError, match=message):
            pr.tune_theta(ur5, 1000.0, ref, unc, **kwargs)


def test_campaign_arguments(ur5):
    uset = pr.UncertaintySet(ur5, mass=(0.9, 1.1), inertia=(0.9, 1.1))
    spec = CampaignSpec(uset, uset.bounds(), 0.5)
    for kwargs, message in [
        (dict(workers=-1), r"workers must be ≥ 1 \(local processes; None = all cores\), got -1"),
        (dict(batch=0), r"batch must be ≥ 1 \(plants per task\)"),
        (dict(seed=-1), r"seed must be ≥ 0"),
        (dict(n=2.5), r"n must be an integer \(the number of plants\)"),
    ]:
        with pytest.raises(pr.InvalidParameterError, match=message):
            run_campaign(spec, **{"n": 2, **kwargs})


def test_unreachable_dask_scheduler_fails_fast(ur5):
    pytest.importorskip("dask.distributed")
    uset = pr.UncertaintySet(ur5, mass=(0.9, 1.1), inertia=(0.9, 1.1))
    spec = CampaignSpec(uset, uset.bounds(), 0.5)
    with pytest.raises(pr.InvalidParameterError, match=r"could not reach the Dask scheduler at 'tcp://127.0.0.1:9' within 1 s"):
        run_campaign(spec, n=1, scheduler="tcp://127.0.0.1:9", scheduler_timeout=1.0)


class _WrongShape(pr.Reference):
    size = 6

    def __call__(self, t):
        return np.zeros(2), np.zeros(6), np.zeros(6)


def test_a_wrong_shape_reference_is_named_as_the_reference(ur5):
    with pytest.raises(pr.ShapeError, match=r"reference\(0.0\) yd has shape \(2,\), expected \(6,\)"):
        pr.simulate(ur5, pr.ComputedTorque(ur5), _WrongShape(), duration=0.01)
    with pytest.raises(pr.InvalidParameterError, match=r"reference must be a pinrobust Reference"):
        pr.simulate(ur5, pr.ComputedTorque(ur5), lambda t: (Z6, Z6, Z6), duration=0.01)


def test_references_whose_derivatives_overflow_are_refused():
    with pytest.raises(pr.InvalidParameterError, match=r"Sinusoid: these parameters make the reference or its "
                                                       r"derivatives overflow"):
        pr.Sinusoid(Z6, 0.0, 1e160)
    with pytest.raises(pr.InvalidParameterError, match=r"Quintic: these parameters make the reference"):
        pr.Quintic(Z6, Z6 + 1, duration=1e-300)
