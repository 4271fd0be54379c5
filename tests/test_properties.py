"""Property-based suite (hypothesis) over the public API and the CLI.

The one property, for every entry point: a call either returns finite, correctly shaped
output or raises a :class:`pinrobust.PinrobustError` subclass — never another exception
type, never a hang. The CLI either exits 0 (and ``--json`` prints strict JSON, no NaN) or
exits 2 with one ``pinrobust: error:`` line and no traceback. And no verdict says ``held``
unless every check behind it was evaluated and passed.

Profiles (``LONG``/``SETTINGS`` below): ``ci`` (the default, inside the CI budget) and ``long``
(``PINROBUST_FUZZ=long python -m pytest tests/test_properties.py``, about 15× more cases).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pinrobust as pr
from pinrobust.cli import main as cli_main

# -- value strategies: nasty numbers, shapes and types --------------------------------------------------
NASTY = st.sampled_from([0.0, -0.0, 1.0, -1.0, 1e-300, -1e-300, 1e-12, 1e12, 1e60, -1e60, 1e160, 1e308, -1e308,
                         math.nan, math.inf, -math.inf, 5e-324])
REAL = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64), NASTY)
SANE = st.floats(min_value=-3.0, max_value=3.0, allow_nan=False)
JUNK = st.one_of(st.none(), st.text(max_size=3), st.booleans(), st.just([1.0, "a"]), st.just({"a": 1}),
                 st.just(object()))


def vectors(size: int, values=REAL):
    """Mostly well-shaped float64 vectors with nasty entries, sometimes a wrong shape or type."""
    good = st.lists(values, min_size=size, max_size=size).map(lambda x: np.array(x, dtype=float))
    sane = st.lists(SANE, min_size=size, max_size=size).map(lambda x: np.array(x, dtype=float))
    wrong_shape = st.integers(0, size + 2).filter(lambda n: n != size).map(lambda n: np.zeros(n))
    other = st.one_of(st.just(np.zeros((size, 1))), st.just(np.zeros(size, dtype=np.float32)),
                      st.just(np.zeros(size, dtype=int)), st.just(list(np.zeros(size))), JUNK)
    return st.one_of(sane, sane, good, wrong_shape, other)


def params(size: int):
    """A design parameter: a scalar, a vector of the right or wrong length, or junk."""
    return st.one_of(REAL, st.floats(-10, 10), vectors(size), JUNK)


def _finite_shaped(out, shape) -> None:
    assert isinstance(out, np.ndarray) and out.shape == shape, (type(out), getattr(out, "shape", None))
    assert np.all(np.isfinite(out)), out


def _pinrobust_or_finite(call, shape=None):
    """Run ``call``; a PinrobustError is fine, any other exception fails the property."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", pr.exceptions.PinrobustWarning)
            out = call()
    except pr.PinrobustError:
        return None
    if shape is not None:
        _finite_shaped(out, shape)
    return out


# -- robots (loaded once) ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def arms(robots):
    ur5 = robots["ur5"]
    return dict(
        ur5=ur5,
        planar=robots["planar_2link"],
        pendulum=pr.load_robot("double_pendulum_continuous"),  # continuous joints: nq = 4, nv = 2
        unc=pr.Uncertainty.from_scaling(ur5, (0.9, 1.1)),
    )


#: ``PINROBUST_FUZZ=long``: about 15× more cases, drawn at random (the CI profile is derandomised, so a
#: run is reproducible and CI never fails on a case it did not try before).
LONG = os.environ.get("PINROBUST_FUZZ") == "long"
SCALE = 15 if LONG else 1
SETTINGS = dict(suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow], deadline=None,
                derandomize=not LONG, database=None)


# -- controllers -------------------------------------------------------------------------------------
def _controllers(arms):
    ur5, unc, pend = arms["ur5"], arms["unc"], arms["pendulum"]
    return [
        pr.ComputedTorque(ur5),
        pr.SlidingMode(ur5),
        pr.HighGain(ur5),
        pr.PDGravity(ur5),
        pr.RobustTracking(ur5, -4, 4, 0.5, unc),
        pr.RobustTracking(ur5, -4, 4, 0.5, pr.Uncertainty(0.2, 3.0), phi="identity"),
        pr.RobustTracking(ur5, -4, 4, 0.5, pr.Uncertainty(0.2, 3.0), phi="actuator", q_weights=50.0),
        pr.RobustTracking(pend, -4, 4, 0.5, pr.Uncertainty(0.2, 1.0), phi="cholesky"),
    ]


@settings(max_examples=60 * SCALE, **SETTINGS)
@given(data=st.data())
def test_every_controller_torque_is_finite_or_a_package_error(arms, data):
    for law in _controllers(arms):
        robot = law.robot
        q = data.draw(st.one_of(
            st.lists(SANE, min_size=robot.nv, max_size=robot.nv).map(lambda x: robot.q_from_coordinates(np.array(x))),
            vectors(robot.nq)), label="q")
        v, yd, yd_dot, yd_ddot = (data.draw(vectors(robot.nv), label=n) for n in ("v", "yd", "ẏd", "ÿd"))
        t = data.draw(st.one_of(st.floats(0, 10), REAL, JUNK), label="t")
        _pinrobust_or_finite(lambda: law.torque(q, v, yd, yd_dot, yd_ddot, t), (robot.nv,))


@settings(max_examples=100 * SCALE, **SETTINGS)
@given(sigma=params(6), omega=params(6), theta=params(6), phi=st.sampled_from(["cholesky", "identity", "actuator", "x"]),
       r0=REAL, psi=st.one_of(REAL, JUNK), q_weights=st.one_of(st.none(), params(6)))
def test_robust_tracking_constructor(arms, sigma, omega, theta, phi, r0, psi, q_weights):
    ur5 = arms["ur5"]

    def build():
        unc = pr.Uncertainty(r0, psi)
        law = pr.RobustTracking(ur5, sigma, omega, theta, unc, phi=phi, q_weights=q_weights)
        q = np.array(ur5.q0)
        return law.torque(q, np.zeros(6), q + 0.01, np.zeros(6), np.zeros(6))

    _pinrobust_or_finite(build, (6,))


@settings(max_examples=60 * SCALE, **SETTINGS)
@given(sigma=params(6), omega=params(6), gain=params(6), boundary=params(6),
       kind=st.sampled_from(["ct", "sliding", "high", "pd"]))
def test_baseline_constructors(arms, sigma, omega, gain, boundary, kind):
    ur5 = arms["ur5"]

    def build():
        law = {
            "ct": lambda: pr.ComputedTorque(ur5, sigma, omega),
            "sliding": lambda: pr.SlidingMode(ur5, sigma, omega, gain, boundary),
            "high": lambda: pr.HighGain(ur5, sigma, omega, gain),
            "pd": lambda: pr.PDGravity(ur5, sigma, omega, gain, boundary),
        }[kind]()
        q = np.array(ur5.q0)
        return law.torque(q, np.zeros(6), q + 0.01, np.zeros(6), np.zeros(6))

    _pinrobust_or_finite(build, (6,))


# -- uncertainty, plants, references, guarantee, error functions -----------------------------------------
RANGE = st.one_of(st.tuples(REAL, REAL), st.tuples(st.floats(0.5, 1.0), st.floats(1.0, 1.6)), REAL, JUNK,
                  st.tuples(REAL, REAL, REAL))


@settings(max_examples=80 * SCALE, **SETTINGS)
@given(mass=RANGE, inertia=RANGE, com=st.one_of(REAL, JUNK), viscous=RANGE, seed=st.one_of(st.integers(-5, 2**64), REAL, JUNK))
def test_uncertainty_set_sample_and_perturb(arms, mass, inertia, com, viscous, seed):
    ur5 = arms["ur5"]

    def build():
        uset = pr.UncertaintySet(ur5, mass=mass, inertia=inertia, com_offset=com, viscous=viscous)
        plant = uset.sample(seed)
        return plant.disturbance(0.1, np.array(ur5.q0), np.ones(6))

    _pinrobust_or_finite(build, (6,))
    _pinrobust_or_finite(lambda: pr.perturb_inertia(ur5, mass, seed=seed).inertia_scales, (6,))


@settings(max_examples=100 * SCALE, **SETTINGS)
@given(kind=st.sampled_from(["sinusoid", "setpoint", "quintic", "circle"]), a=vectors(6), b=params(6),
       c=st.one_of(REAL, JUNK), t=st.one_of(st.floats(-10, 10), REAL, JUNK))
def test_references(kind, a, b, c, t):
    def build():
        ref = {
            "sinusoid": lambda: pr.Sinusoid(a, b, c),
            "setpoint": lambda: pr.Setpoint(a),
            "quintic": lambda: pr.Quintic(a, b, c),
            "circle": lambda: pr.Circle(a, c, 0.2),
        }[kind]()
        out = ref(t)
        assert len(out) == 3
        return np.stack(out)

    out = _pinrobust_or_finite(build)
    if out is not None:
        assert out.ndim == 2 and out.shape[0] == 3 and np.all(np.isfinite(out)), out


@settings(max_examples=80 * SCALE, **SETTINGS)
@given(sigma=params(2), omega=params(2), theta=params(2), gamma=st.one_of(REAL, JUNK), v0=st.one_of(REAL, JUNK),
       t=st.one_of(st.floats(0, 100), REAL))
def test_guarantee(sigma, omega, theta, gamma, v0, t):
    def build():
        g = pr.Guarantee(sigma, omega, theta, gamma, v0)
        return np.concatenate([np.atleast_1d(g.bound(t)), [g.ultimate], g.component_bounds([t]).ravel()])

    out = _pinrobust_or_finite(build)
    if out is not None:
        assert np.all(np.isfinite(out)) and np.all(out >= 0), out


@settings(max_examples=60 * SCALE, **SETTINGS)
@given(frame=st.sampled_from(["tool", "link2", "nope", ""]), axes=st.one_of(
    st.tuples(st.integers(-1, 3), st.integers(-1, 3)), st.just(("x", "z")), st.just((0.5, 2)), JUNK),
    q=vectors(2), v=vectors(2), yd=vectors(2))
def test_frame_position_error(arms, frame, axes, q, v, yd):
    arm = arms["planar"]

    def build():
        err = pr.FramePosition(arm, frame, axes=axes)
        law = pr.ComputedTorque(arm, error=err)
        return law.torque(q, v, yd, np.zeros(2), np.zeros(2))

    _pinrobust_or_finite(build, (2,))


# -- simulate: output, strict JSON and the verdict rule ---------------------------------------------------
@settings(max_examples=80 * SCALE, **SETTINGS)
@given(
    dt=st.one_of(st.sampled_from([1e-3, 5e-4, 2e-3]), REAL, JUNK),
    duration=st.one_of(st.sampled_from([0.005, 0.02]), REAL),
    mode=st.sampled_from(["continuous", "zoh", "euler"]),
    rate=st.one_of(st.none(), st.sampled_from([500.0, 1000.0, 333.0]), REAL),
    monitor_every=st.one_of(st.integers(-1, 3), JUNK),
    gain_every=st.one_of(st.integers(-1, 3), REAL),
    q0=st.one_of(st.none(), vectors(6)),
    torque_limit=st.one_of(st.none(), st.just("effort"), params(6)),
    law_kind=st.sampled_from(["robust", "ct"]),
    plant_kind=st.sampled_from(["perturbed", "true", "junk"]),
    disturbance=st.sampled_from([None, "zero", "wrong", "nan", "junk"]),
)
def test_simulate(arms, dt, duration, mode, rate, monitor_every, gain_every, q0, torque_limit, law_kind, plant_kind,
                  disturbance):
    ur5, unc = arms["ur5"], arms["unc"]
    plant = {"perturbed": pr.perturb_inertia(ur5, (0.9, 1.1), seed=1),
             "true": pr.UncertaintySet(ur5, mass=(0.9, 1.1), inertia=(0.9, 1.1), viscous=(0, 0.5)).sample(2),
             "junk": "ur5"}[plant_kind]
    law = pr.RobustTracking(ur5, -4, 4, 0.5, unc) if law_kind == "robust" else pr.ComputedTorque(ur5)
    dist = {None: None, "zero": lambda t, q, v: np.zeros(6), "wrong": lambda t, q, v: np.zeros(2),
            "nan": lambda t, q, v: np.full(6, np.nan), "junk": 3.0}[disturbance]
    ref = pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3)

    def run():
        return pr.simulate(plant, law, ref, q0=q0, duration=duration, dt=dt, mode=mode, control_rate=rate,
                           monitor_every=monitor_every, gain_every=gain_every, torque_limit=torque_limit,
                           disturbance=dist)

    res = _pinrobust_or_finite(run)
    if res is None:
        return
    summary = json.loads(json.dumps(res.summary(), allow_nan=False))  # strict JSON
    if res.verdict == "held":
        assert res.stopped is None and res.gain_evaluated and res.resolved and res.monitored
        assert res.assumptions_held and res.bound_held and res.mode == "continuous"
    if res.stopped is not None:
        assert summary["verdict"] in ("stopped", "violated", "n/a", "sampled")
    repr(res)


# -- the CLI ---------------------------------------------------------------------------------------------
def _token(draw_value):
    return st.one_of(st.sampled_from(["0", "-1", "1.5", "nan", "inf", "-inf", "1e308", "abc", "", "0.8", "1000"]),
                     draw_value)


CLI_VALUE = st.one_of(st.integers(-3, 3).map(str), st.floats(-2, 2, allow_nan=False).map(repr))
OPTIONS = {
    "simulate": ["--seed", "--scale", "--declared", "--amplitude", "--frequency", "--offset", "--sigma", "--omega",
                 "--theta", "--mode", "--rate", "--dt", "--monitor-every", "--payload", "--robot", "--lock",
                 "--controller", "--phi", "--out"],
    "tune": ["--rate", "--scale", "--sigma", "--omega", "--phi", "--amplitude", "--frequency", "--robot"],
    "demo": ["--scale", "--seed", "--dt", "--robot"],
    "compare": ["--duration"],
}
SPECIAL = {
    "--scale": st.tuples(_token(CLI_VALUE), _token(CLI_VALUE)).map(list),
    "--declared": st.tuples(_token(CLI_VALUE), _token(CLI_VALUE)).map(list),
    "--mode": st.sampled_from(["continuous", "zoh", "fast"]).map(lambda x: [x]),
    "--robot": st.sampled_from(["ur5", "planar_2link", "bravo7_gripper", "hector", "nope", "/tmp", "/nonexistent.urdf",
                                "double_pendulum_continuous"]).map(lambda x: [x]),
    "--lock": st.sampled_from(["shoulder_pan_joint", "nope"]).map(lambda x: [x]),
    "--controller": st.sampled_from(["robust", "computed-torque", "sampled", "other"]).map(lambda x: [x]),
    "--phi": st.sampled_from(["cholesky", "identity", "actuator"]).map(lambda x: [x]),
    "--theta": st.sampled_from(["auto", "0.5", "0", "-1", "a,b", "nan", "0.5,0.5"]).map(lambda x: [x]),
    "--out": st.sampled_from(["__file__", "/proc/forbidden", "__dir__"]).map(lambda x: [x]),
}


@st.composite
def argv(draw):
    command = draw(st.sampled_from(sorted(OPTIONS)))
    args = [command]
    for opt in draw(st.lists(st.sampled_from(OPTIONS[command]), max_size=4, unique=True)):
        value = draw(SPECIAL.get(opt, _token(CLI_VALUE).map(lambda x: [x])))
        args += [opt, *value]
    if command in ("simulate", "demo"):
        args += ["--dt", "1e-3"] if "--dt" not in args else []
    if command == "simulate":  # --no-certify: the sampled law's proof (its default under --mode zoh) takes 10–30 s
        args += ["--duration", "0.01", "--json", "--no-certify"]
    if command == "demo":
        args += ["--duration", "0.01", "--no-certificate"]  # the certificate's proof takes ~30 s (test_cli runs it)
    if command == "compare":
        args = ["compare", "--quick", "--duration", draw(st.sampled_from(["nan", "-1", "0", "abc", "inf"]))]
    if command == "tune" and "--rate" not in args:
        args += ["--rate", "1000"]
    if command == "tune":  # the default, --law sampled, proves certificates for minutes (tested in test_sampled_tuning)
        args += ["--law", "continuous"]
    return args


@settings(max_examples=80 * SCALE, **SETTINGS)
@given(args=argv())
def test_cli_exits_0_with_strict_json_or_2_with_one_error_line(tmp_path_factory, args):
    folder = tmp_path_factory.mktemp("cli")
    afile = folder / "a_file"
    afile.write_text("")
    args = [str(afile) if a == "__file__" else str(folder / "out") if a == "__dir__" else a for a in args]
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        code = cli_main(args)
    stderr = [line for line in err.getvalue().splitlines() if line.strip() and not line.startswith(("WARNING", "  "))]
    assert "Traceback" not in err.getvalue() + out.getvalue(), (args, err.getvalue())
    if code == 0:
        if "--json" in args:
            json.loads(out.getvalue(), parse_constant=lambda c: pytest.fail(f"{c} in JSON output of {args}"))
    else:
        assert code == 2, (args, code, err.getvalue())
        errors = [line for line in stderr if line.startswith("pinrobust: error: ")]
        assert len(errors) == 1, (args, err.getvalue())
