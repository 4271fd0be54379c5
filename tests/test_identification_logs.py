"""pinrobust.identification.logs and .sensors: joint logs read and written as CSV, NPZ and ROS 2 bags,
refused with concrete messages when malformed, and simulated from a true plant with stated sensor noise."""

from __future__ import annotations

import logging
import math
import time

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr
from pinrobust.exceptions import (InvalidParameterError, LogError, LogFormatError, LogJointError, LogNotFoundError,
                                  PinrobustError, ShapeError)
from pinrobust.identification.logs import JOINT_STATE, JointLog, read_log, write_rosbag
from pinrobust.identification.sensors import SensorNoise, simulate_log

try:  # the optional ROS 2 bag support: only the bag tests need it
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore
except ImportError:  # pragma: no cover - rosbags is in the test extra
    Writer = TYPESTORE = None
else:
    TYPESTORE = get_typestore(Stores.ROS2_HUMBLE)
requires_rosbags = pytest.mark.skipif(Writer is None, reason="ROS 2 bags need rosbags (pip install rosbags)")
NAMES = ("shoulder", "elbow", "wrist")


def _log(n_samples: int = 50, with_a: bool = True, names=NAMES, seed: int = 3) -> JointLog:
    rng = np.random.default_rng(seed)
    shape = (n_samples, len(names))
    return JointLog(np.arange(n_samples) * 1e-3 + 0.25, rng.normal(size=shape), rng.normal(size=shape),
                    rng.normal(size=shape) * 10, names, rng.normal(size=shape) if with_a else None)


def _assert_same(a: JointLog, b: JointLog, t_atol: float = 0.0) -> None:
    assert a.joint_names == b.joint_names
    np.testing.assert_allclose(a.t, b.t, rtol=0, atol=t_atol)
    for label in ("q", "v", "tau"):
        np.testing.assert_array_equal(getattr(a, label), getattr(b, label), err_msg=label)
    assert (a.a is None) == (b.a is None)
    if a.a is not None:
        np.testing.assert_array_equal(a.a, b.a)


def _write_csv(path, header, rows) -> None:
    path.write_text(",".join(header) + "\n" + "".join(",".join(str(x) for x in r) + "\n" for r in rows))


def _csv_rows(log: JointLog):
    header = ["t", *(f"{p}_{j}" for p in ("q", "v", "tau") for j in log.joint_names)]
    rows = np.column_stack([log.t, log.q, log.v, log.tau]).tolist()
    return header, rows


def _write_bag(path, messages, topic="/joint_states", msgtype=JOINT_STATE, extra_topic=None):
    """A bag written directly with rosbags (not write_rosbag): ``messages`` = (bag time ns, stamp ns, names,
    position, velocity, effort)."""
    JointState = TYPESTORE.types[JOINT_STATE]
    Header, Time = TYPESTORE.types["std_msgs/msg/Header"], TYPESTORE.types["builtin_interfaces/msg/Time"]
    with Writer(path, version=9) as writer:
        if extra_topic:
            other = writer.add_connection(extra_topic, "std_msgs/msg/String", typestore=TYPESTORE)
            msg = TYPESTORE.types["std_msgs/msg/String"](data="hello")
            writer.write(other, 1, TYPESTORE.serialize_cdr(msg, "std_msgs/msg/String"))
        if msgtype is None:
            return
        conn = writer.add_connection(topic, msgtype, typestore=TYPESTORE)
        for bag_ns, stamp_ns, names, pos, vel, eff in messages:
            sec, nsec = divmod(stamp_ns, 10**9)
            msg = JointState(header=Header(stamp=Time(sec=sec, nanosec=nsec), frame_id=""), name=list(names),
                             position=np.asarray(pos, float), velocity=np.asarray(vel, float),
                             effort=np.asarray(eff, float))
            writer.write(conn, bag_ns, TYPESTORE.serialize_cdr(msg, JOINT_STATE))


# ---------------------------------------------------------------------- round trips
def test_csv_and_npz_round_trips_are_exact(tmp_path):
    """save → read_log gives back the same samples bit for bit, with and without accelerations."""
    for with_a in (True, False):
        log = _log(with_a=with_a)
        for suffix in (".csv", ".npz"):
            path = log.save(tmp_path / f"log_{with_a}{suffix}")
            back = read_log(path)
            _assert_same(back, log)
    # the log owns read-only copies of what it was given
    q = np.zeros((2, 3))
    small = JointLog([0.0, 0.1], q, q, q, list(NAMES))
    q[0, 0] = 5.0
    assert small.q[0, 0] == 0.0 and not small.q.flags.writeable and small.joint_names == NAMES
    header = (tmp_path / "log_True.csv").read_text().splitlines()[0]
    assert header == ("t,q_shoulder,q_elbow,q_wrist,v_shoulder,v_elbow,v_wrist,tau_shoulder,tau_elbow,tau_wrist,"
                      "a_shoulder,a_elbow,a_wrist")


def test_csv_columns_in_any_order_and_select_reorders(tmp_path):
    """A CSV written by another tool (columns shuffled, comment lines) reads back in the requested joint order."""
    log = _log(with_a=False)
    header, rows = _csv_rows(log)
    perm = [0, *np.random.default_rng(1).permutation(np.arange(1, len(header)))]
    path = tmp_path / "other.csv"
    path.write_text("# exported by a controller\n")
    with open(path, "a") as fh:
        fh.write(",".join(header[i] for i in perm) + "\n")
        fh.writelines(",".join(repr(r[i]) for i in perm) + "\n" for r in rows)
    back = read_log(path, joints=("wrist", "shoulder", "elbow"))
    assert back.joint_names == ("wrist", "shoulder", "elbow")
    np.testing.assert_array_equal(back.q, log.q[:, [2, 0, 1]])
    np.testing.assert_array_equal(back.tau, log.tau[:, [2, 0, 1]])
    np.testing.assert_array_equal(back.t, log.t)
    # a subset (e.g. without the gripper) is a selection too
    sub = log.select(["elbow"])
    assert sub.joint_names == ("elbow",) and np.array_equal(sub.v[:, 0], log.v[:, 1]) and np.array_equal(sub.a, None)


@requires_rosbags
@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_rosbag_round_trip(tmp_path, storage):
    """write_rosbag → read_log (the folder or its storage file): same samples, t to the nanosecond, no a."""
    log = _log(with_a=True)
    bag = write_rosbag(log, tmp_path / "bag", storage=storage, start_time=1.7e9)
    assert bag.is_dir()
    back = read_log(bag)
    # stamps are whole nanoseconds from the epoch start: t (relative to the first) to within 1 ns (+ rounding of 1.7e9)
    _assert_same(back, JointLog(log.t - log.t[0], log.q, log.v, log.tau, log.joint_names), t_atol=1e-9)
    assert back.t[0] == 0.0
    (storage_file,) = [p for p in bag.iterdir() if p.suffix in (".db3", ".mcap")]
    _assert_same(read_log(storage_file), back)
    with pytest.raises(LogError, match=r"bag exists already; write_rosbag creates a new bag folder"):
        write_rosbag(log, bag)


@requires_rosbags
def test_rosbag_joint_order_per_message_is_matched_by_name(tmp_path, ur5):
    """Each message lists the joints in its own order (plus a gripper joint the robot lacks) and has no
    header stamp: the log comes back in the robot's order, timed by the bag's receive times."""
    rng = np.random.default_rng(7)
    names = ur5.joint_names + ["gripper_joint"]
    n = 20
    q, v, tau = (rng.normal(size=(n, len(names))) for _ in range(3))
    messages = []
    for k in range(n):
        perm = rng.permutation(len(names))
        messages.append((5_000_000 + 2_000_000 * k, 0, [names[i] for i in perm], q[k, perm], v[k, perm], tau[k, perm]))
    _write_bag(tmp_path / "shuffled", messages, extra_topic="/rosout")
    log = read_log(tmp_path / "shuffled", joints=ur5)
    assert log.joint_names == tuple(ur5.joint_names)
    np.testing.assert_array_equal(log.q, q[:, :6])
    np.testing.assert_array_equal(log.v, v[:, :6])
    np.testing.assert_array_equal(log.tau, tau[:, :6])
    np.testing.assert_allclose(log.t, np.arange(n) * 2e-3, rtol=0, atol=1e-15)
    assert log.rate == pytest.approx(500.0)
    # without joints=, the first message's order is kept, gripper included
    first = read_log(tmp_path / "shuffled")
    assert first.joint_names == tuple(messages[0][2])


@requires_rosbags
def test_rosbag_time_is_the_header_stamp_else_the_receive_time(tmp_path, caplog):
    """Header stamps (10 ms apart) are used over the receive times (3 ms apart); with one zero stamp the
    receive times are used, and the log says so."""
    zeros = [0, 0, 0]
    stamped = [(10**9 + 3_000_000 * k, 5 * 10**9 + 10_000_000 * k, NAMES, zeros, zeros, zeros) for k in range(4)]
    _write_bag(tmp_path / "stamped", stamped)
    np.testing.assert_allclose(read_log(tmp_path / "stamped").t, [0.0, 0.01, 0.02, 0.03], rtol=0, atol=1e-15)
    unstamped = [(*m[:1], 0 if k == 2 else m[1], *m[2:]) for k, m in enumerate(stamped)]
    _write_bag(tmp_path / "unstamped", unstamped)
    with caplog.at_level(logging.INFO, logger="pinrobust.identification.logs"):
        log = read_log(tmp_path / "unstamped")
    np.testing.assert_allclose(log.t, [0.0, 0.003, 0.006, 0.009], rtol=0, atol=1e-15)
    assert "1 of 4 messages have no header stamp; using the bag's receive times" in caplog.text


# ---------------------------------------------------------------------- bad logs
def test_missing_joints_are_named_with_those_present(tmp_path, ur5):
    log = _log(names=("shoulder_pan_joint", "shoulder_lift_joint", "elbw_joint"))
    expected = (r"has no joints \['elbow_joint', 'wrist_1_joint', 'wrist_2_joint', 'wrist_3_joint'\] "
                r"\(close names: 'elbow_joint' → 'elbw_joint'\?\); it has \['shoulder_pan_joint', "
                r"'shoulder_lift_joint', 'elbw_joint'\]")
    with pytest.raises(LogJointError, match="the log " + expected) as err:
        log.select(ur5)
    assert err.value.missing == ("elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")
    assert isinstance(err.value, KeyError) and isinstance(err.value, PinrobustError)
    path = log.save(tmp_path / "three.npz")
    with pytest.raises(LogJointError, match=r"three\.npz " + expected):
        read_log(path, joints=ur5)


@requires_rosbags
def test_rosbag_messages_missing_a_joint_or_effort_and_empty_bags(tmp_path):
    """The message that lacks a joint (or its efforts) is named; a topic without messages is an empty log."""
    good, short = list(NAMES), ["shoulder", "wrist"]
    _write_bag(tmp_path / "bag", [(1000, 1000, good, [0, 0, 0], [0, 0, 0], [0, 0, 0]),
                                  (2000, 2000, short, [0, 0], [0, 0], [0, 0])])
    with pytest.raises(LogJointError, match=r"topic /joint_states message 1 \(bag time 2000 ns\) has no joint "
                                            r"\['elbow'\]; it has \['shoulder', 'wrist'\]"):
        read_log(tmp_path / "bag")
    _write_bag(tmp_path / "no_effort", [(1, 1, NAMES, [0, 0, 0], [0, 0, 0], [])])
    with pytest.raises(LogError, match=r"message 0 \(bag time 1 ns\) has 0 effort values for 3 joints "
                                       r"\['shoulder', 'elbow', 'wrist'\]; expected one effort per joint"):
        read_log(tmp_path / "no_effort")
    _write_bag(tmp_path / "silent", [])
    with pytest.raises(LogError, match=r"silent topic /joint_states has no messages \(the log is empty\)"):
        read_log(tmp_path / "silent")


def test_time_must_increase_strictly(tmp_path):
    log = _log(n_samples=60, with_a=False)
    t = log.t.copy()
    t[41], t[40] = t[40], t[41]
    with pytest.raises(LogError, match=r"t must increase strictly: t\[41\] = 0\.29 ≤ t\[40\] = 0\.291 "
                                       r"\(times go back at sample 41\)"):
        JointLog(t, log.q, log.v, log.tau, log.joint_names)
    header, rows = _csv_rows(log)
    rows[11][0] = rows[10][0]
    _write_csv(tmp_path / "repeat.csv", header, rows)
    with pytest.raises(LogError, match=r"repeat\.csv: t must increase strictly: t\[11\] = 0\.26 ≤ t\[10\] = 0\.26 "
                                       r"\(times repeat at sample 11\)"):
        read_log(tmp_path / "repeat.csv")


def test_nan_rows_are_named_or_dropped(tmp_path, caplog):
    log = _log(n_samples=30, with_a=False)
    header, rows = _csv_rows(log)
    rows[7][header.index("tau_elbow")] = "nan"
    rows[12][header.index("v_wrist")] = "inf"
    rows[12][header.index("q_shoulder")] = "nan"
    _write_csv(tmp_path / "holes.csv", header, rows)
    with pytest.raises(LogError, match=r"holes\.csv: the log has non-finite samples in 2 of 30 rows: "
                                       r"row 7 \(t = 0\.257 s\): tau_elbow = nan; "
                                       r"row 12 \(t = 0\.262 s\): q_shoulder = nan, v_wrist = inf; "
                                       r"expected finite numbers \(drop such rows with "
                                       r"read_log\(\.\.\., drop_nan=True\)"):
        read_log(tmp_path / "holes.csv")
    with caplog.at_level(logging.INFO, logger="pinrobust.identification.logs"):
        kept = read_log(tmp_path / "holes.csv", drop_nan=True)
    assert "dropped 2 of 30 rows with NaN or infinite entries (first at row 7)" in caplog.text
    keep = np.setdiff1d(np.arange(30), [7, 12])
    np.testing.assert_array_equal(kept.t, log.t[keep])
    np.testing.assert_array_equal(kept.tau, log.tau[keep])
    # more than five bad rows: the first five are shown, and how many more
    q = log.q.copy()
    q[3:20, 1] = np.nan
    with pytest.raises(LogError, match=r"in 17 of 30 rows: row 3 .* row 7 \(t = 0\.257 s\): q_elbow = nan; "
                                       r"and 12 more rows"):
        JointLog(log.t, q, log.v, log.tau, log.joint_names)


def test_wrong_shapes_and_empty_logs(tmp_path):
    log = _log(n_samples=10, with_a=False)
    with pytest.raises(LogError, match=r"tau \(measured joint efforts \[N·m\] or \[N\]\) has shape \(10, 2\), expected "
                                       r"\(10, 3\): one row per sample time \(t has 10\) and one column per joint "
                                       r"\(3: \['shoulder', 'elbow', 'wrist'\]\)"):
        JointLog(log.t, log.q, log.v, log.tau[:, :2], log.joint_names)
    with pytest.raises(LogError, match=r"a \(joint accelerations .*\) has shape \(9, 3\), expected \(10, 3\)"):
        JointLog(log.t, log.q, log.v, log.tau, log.joint_names, a=log.q[1:])
    with pytest.raises(LogError, match=r"t has shape \(10, 1\), expected \(N,\)"):
        JointLog(log.t[:, None], log.q, log.v, log.tau, log.joint_names)
    with pytest.raises(LogError, match=r"joint_names must be distinct, but \['elbow'\] appear more than once"):
        JointLog(log.t, log.q, log.v, log.tau, ("elbow", "elbow", "wrist"))
    with pytest.raises(LogError, match=r"the log is empty \(no samples\)"):
        JointLog(np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)), NAMES)
    with pytest.raises(LogError, match=r"a log with one sample has no sample rate"):
        _ = JointLog(log.t[:1], log.q[:1], log.v[:1], log.tau[:1], NAMES).rate
    header, _ = _csv_rows(log)
    _write_csv(tmp_path / "empty.csv", header, [])
    with pytest.raises(LogError, match=r"empty\.csv has a header but no samples \(the log is empty\)"):
        read_log(tmp_path / "empty.csv")
    # a ragged CSV line and a missing column
    _write_csv(tmp_path / "ragged.csv", header, [[0.0] * len(header), [0.1] * (len(header) - 1)])
    with pytest.raises(LogError, match=r"ragged\.csv: line 3 has 9 fields, expected 10"):
        read_log(tmp_path / "ragged.csv")
    _write_csv(tmp_path / "novel.csv", [h for h in header if h != "v_elbow"], [[0.0] * (len(header) - 1)])
    with pytest.raises(LogError, match=r"novel\.csv: missing columns \['v_elbow'\]; expected q_, v_ and tau_"):
        read_log(tmp_path / "novel.csv")
    _write_csv(tmp_path / "words.csv", header, [[0.0] * 3 + ["fast"] + [0.0] * 6])
    with pytest.raises(LogError, match=r"words\.csv: line 2, column 'q_wrist' is 'fast'; expected a number"):
        read_log(tmp_path / "words.csv")
    np.savez(tmp_path / "partial.npz", t=log.t, q=log.q)
    with pytest.raises(LogError, match=r"partial\.npz lacks arrays \['v', 'tau', 'joint_names'\] "
                                       r"\(it has \['t', 'q'\]\)"):
        read_log(tmp_path / "partial.npz")


@requires_rosbags
def test_bag_topics(tmp_path):
    """No JointState topic: the topics found are listed; several: one must be chosen; a wrong one is named."""
    _write_bag(tmp_path / "chatter", [], msgtype=None, extra_topic="/chatter")
    with pytest.raises(LogError, match=r"chatter has no sensor_msgs/msg/JointState topic \(topics found: "
                                       r"\{'/chatter': 'std_msgs/msg/String'\}\)"):
        read_log(tmp_path / "chatter")
    msg = [(1, 1, NAMES, [1, 2, 3], [0, 0, 0], [0, 0, 0])]
    _write_bag(tmp_path / "arm", msg, topic="/arm/joint_states", extra_topic="/chatter")
    with pytest.raises(LogError, match=r"has no topic '/joint_states' \(topics found: \{'/chatter': "
                                       r"'std_msgs/msg/String', '/arm/joint_states': 'sensor_msgs/msg/JointState'\}; "
                                       r"sensor_msgs/msg/JointState topics: \['/arm/joint_states'\]\)"):
        read_log(tmp_path / "arm", topic="/joint_states")
    with pytest.raises(LogError, match=r"topic '/chatter' of .*arm carries std_msgs/msg/String, expected sensor_msgs"):
        read_log(tmp_path / "arm", topic="/chatter")
    assert read_log(tmp_path / "arm", topic="/arm/joint_states").q.tolist() == [[1.0, 2.0, 3.0]]
    log = _log(n_samples=3)
    path = log.save(tmp_path / "x.npz")
    with pytest.raises(LogError, match=r"topic='/joint_states' applies to ROS 2 bags only, but .*x\.npz is not a bag"):
        read_log(path, topic="/joint_states")


def test_unknown_file_types_and_missing_paths(tmp_path):
    log = _log(n_samples=3)
    with pytest.raises(LogFormatError, match=r"cannot save a joint log as 'log\.txt': unknown suffix '\.txt'; expected "
                                             r"\.npz or \.csv \(write ROS 2 bags with write_rosbag"):
        log.save(tmp_path / "log.txt")
    (tmp_path / "log.txt").write_text("t,q_a\n0,1\n")
    with pytest.raises(LogFormatError, match=r"log\.txt as a joint log \(suffix '\.txt'\); supported: a CSV file "
                                             r"\(\.csv\) .* an NPZ archive \(\.npz\) .* a ROS 2 bag .*\.mcap or \.db3"):
        read_log(tmp_path / "log.txt")
    (tmp_path / "folder").mkdir()
    with pytest.raises(LogFormatError, match=r"folder as a joint log \(a folder without metadata\.yaml\)"):
        read_log(tmp_path / "folder")
    with pytest.raises(LogNotFoundError, match=r"no joint log at .*nowhere\.csv: the path does not exist") as err:
        read_log(tmp_path / "nowhere.csv")
    assert isinstance(err.value, FileNotFoundError) and isinstance(err.value, LogError)


# ---------------------------------------------------------------------- simulated logs
def _plant(ur5) -> pr.TruePlant:
    """A perturbed UR5 with viscous and Coulomb friction and an external torque."""
    plant = pr.perturb_inertia(ur5, (0.8, 1.2), seed=4)
    return pr.TruePlant(plant.robot, viscous=np.linspace(0.5, 2.0, 6), coulomb=np.linspace(0.2, 1.0, 6),
                        disturbance_amplitude=np.full(6, 0.3), disturbance_frequency=0.7)


def _reference(ur5):
    return pr.Sinusoid(np.array(ur5.q0), np.linspace(0.3, 0.8, 6), np.linspace(0.15, 0.4, 6), np.arange(6) * 0.4)


def test_noise_free_log_is_the_plant_inverse_dynamics(ur5):
    """SensorNoise.none(): q, v, a are the reference and τ is RNEA_plant + friction + D_ext, to 1e-9 N·m."""
    plant, ref = _plant(ur5), _reference(ur5)
    log = simulate_log(plant, ref, duration=2.0, rate=500.0, noise=SensorNoise.none(), log_acceleration=True)
    assert log.n_samples == 1001 and log.t[-1] == 2.0 and log.rate == pytest.approx(500.0)
    assert log.joint_names == tuple(ur5.joint_names)
    data = plant.robot.model.createData()
    for k in range(0, log.n_samples, 37):
        yd, yd_dot, yd_ddot = ref(float(log.t[k]))
        # (the compiled sampler and ref(t) round differently in the last bit)
        np.testing.assert_allclose(log.q[k], yd, rtol=0, atol=1e-12)
        np.testing.assert_allclose(log.v[k], yd_dot, rtol=0, atol=1e-12)
        np.testing.assert_allclose(log.a[k], yd_ddot, rtol=0, atol=1e-12)
        expected = (pin.rnea(plant.robot.model, data, yd, yd_dot, yd_ddot)
                    + plant.viscous * yd_dot + plant.coulomb * np.tanh(yd_dot / pr.uncertainty.COULOMB_SMOOTHING)
                    + 0.3 * math.sin(2 * math.pi * 0.7 * log.t[k]))
        np.testing.assert_allclose(log.tau[k], expected, rtol=0, atol=1e-9)
    # the friction and D_ext are really in it: the bare rigid body differs
    rigid = simulate_log(plant.robot, ref, duration=2.0, rate=500.0, noise=SensorNoise.none())
    assert np.max(np.abs(log.tau - rigid.tau)) > 0.5
    # a plant whose disturbance is its own code is called per sample; a bare callable trajectory is sampled
    # per call: same numbers as the vectorised paths
    custom = _OwnDisturbance(plant.robot, plant.viscous, plant.coulomb, plant.disturbance_amplitude, 0.7)
    generic = simulate_log(custom, _PerSample(ref), duration=2.0, rate=500.0, noise=SensorNoise.none())
    assert custom.calls == log.n_samples
    np.testing.assert_allclose(generic.tau, log.tau, rtol=0, atol=1e-12)


class _OwnDisturbance(pr.TruePlant):
    """A TruePlant subclass with its own (here: the same) disturbance, which simulate_log cannot vectorise."""

    calls = 0

    def disturbance(self, t, q, v):
        self.calls += 1
        return super().disturbance(t, q, v)


def test_continuous_joint_is_logged_as_its_angle():
    """A continuous joint (nq = 3, nv = 2): the log holds its angle; τ is RNEA at the (cos, sin) configuration."""
    model = pin.Model()
    spin = model.addJoint(0, pin.JointModelRUBZ(), pin.SE3.Identity(), "spin")
    model.appendBodyToJoint(spin, pin.Inertia(2.0, np.array([0.1, 0, 0.05]), np.diag([0.02, 0.03, 0.04])),
                            pin.SE3.Identity())
    tilt = model.addJoint(spin, pin.JointModelRY(), pin.SE3(np.eye(3), np.array([0.3, 0, 0])), "tilt")
    model.appendBodyToJoint(tilt, pin.Inertia(1.0, np.array([0.2, 0, 0]), np.diag([0.01, 0.02, 0.02])),
                            pin.SE3.Identity())
    model.effortLimit = np.array([10.0, 5.0])
    robot = pr.Robot.from_pinocchio(model, name="spinner")
    ref = pr.Sinusoid(np.array([3.0, 0.2]), [2.0, 0.3], [0.5, 0.4])  # the spin angle passes ±π
    log = simulate_log(robot, ref, duration=1.0, noise=SensorNoise.none())
    assert log.q.shape == (1001, 2) and log.q.max() > math.pi
    data = model.createData()
    for k in (0, 500, 1000):
        yd, yd_dot, yd_ddot = ref(float(log.t[k]))
        config = np.array([math.cos(yd[0]), math.sin(yd[0]), yd[1]])
        np.testing.assert_allclose(log.tau[k], pin.rnea(model, data, config, yd_dot, yd_ddot), rtol=0, atol=1e-9)


class _PerSample:
    """A trajectory that is only a callable (no sample_into, no sample_many)."""

    def __init__(self, ref):
        self.ref, self.size = ref, ref.size

    def __call__(self, t):
        return self.ref(t)


class _Vectorised(pr.references.Reference):
    """A reference with ``sample_many``: simulate_log must use it (and check what it returns)."""

    def __init__(self, ref, broken=False):
        self.ref, self.size, self.broken, self.calls = ref, ref.size, broken, 0

    def __call__(self, t):
        raise AssertionError("per-sample path used although sample_many exists")

    def sample_many(self, t):
        self.calls += 1
        parts = np.stack([np.array([self.ref(float(s))[i] for s in t]) for i in range(3)])
        return parts[:, :-1] if self.broken else parts


def test_sample_many_is_used_and_checked(ur5):
    ref = _reference(ur5)
    fast = _Vectorised(ref)
    a = simulate_log(ur5, fast, duration=0.2, noise=SensorNoise.none())
    b = simulate_log(ur5, ref, duration=0.2, noise=SensorNoise.none())
    assert fast.calls == 1
    np.testing.assert_allclose(a.tau, b.tau, rtol=0, atol=1e-12)
    with pytest.raises(ShapeError, match=r"_Vectorised.sample_many\(t\) for 201 times has shape \(3, 200, 6\), "
                                         r"expected \(yd, ẏd, ÿd\) each \(201, 6\), or one array \(3, 201, 6\)"):
        simulate_log(ur5, _Vectorised(ref, broken=True), duration=0.2)


def test_noisy_log_residuals_match_the_declared_noise(ur5):
    """Residuals against the exact log have the declared std per joint, q lies on the encoder grid.

    With N = 20001 independent Gaussian samples the sample std has relative standard error 1/√(2N) = 0.5 %,
    so a 3 % tolerance is 6 standard errors (false alarm ≈ 2e-9 per joint); the mean is within 6 σ/√N.
    The position residual is the encoder count's uniform error (Δ²/12, independent of the noise because the
    motion sweeps many counts) plus the pre-quantisation noise: std √(Δ²/12 + σ_q²).
    """
    plant, ref = _plant(ur5), _reference(ur5)
    kw = dict(duration=20.0, rate=1000.0)
    exact = simulate_log(plant, ref, noise=SensorNoise.none(), **kw)
    noise = SensorNoise()
    log = simulate_log(plant, ref, noise=noise, seed=11, **kw)
    sigma = noise.per_joint(ur5)
    np.testing.assert_allclose(sigma["effort_noise"], 0.002 * np.array([150, 150, 150, 28, 28, 28]))
    n = log.n_samples
    step = 2 * math.pi / 2**20
    checks = {
        "tau": (log.tau - exact.tau, sigma["effort_noise"]),
        "v": (log.v - exact.v, np.full(6, 1e-3)),
        "q": (log.q - exact.q, np.full(6, math.sqrt(step**2 / 12 + 1e-12))),
    }
    for label, (residual, std) in checks.items():
        np.testing.assert_allclose(residual.std(axis=0), std, rtol=0.03, err_msg=label)
        assert np.all(np.abs(residual.mean(axis=0)) < 6 * std / math.sqrt(n)), label
    # quantisation: every logged position is a whole number of counts, and consecutive samples differ by counts
    counts = log.q / step
    np.testing.assert_allclose(counts, np.round(counts), rtol=0, atol=1e-6)
    jumps = np.abs(np.diff(log.q, axis=0)) / step
    np.testing.assert_allclose(jumps, np.round(jumps), rtol=0, atol=1e-6)
    assert np.min(jumps[jumps > 0.5]) == pytest.approx(1.0)  # the smallest change is one count
    assert np.all(np.abs(log.q - exact.q) <= step / 2 + 6e-6)
    # the seed fixes the noise
    np.testing.assert_array_equal(simulate_log(plant, ref, noise=noise, seed=11, duration=0.1).tau, log.tau[:101])
    assert not np.array_equal(simulate_log(plant, ref, noise=noise, seed=12, duration=0.1).tau, log.tau[:101])


def test_sixty_seconds_at_one_kilohertz_is_fast(ur5):
    """The issue's budget: 60 s at 1 kHz on a UR5 with friction in a few seconds (takes ~0.3 s here)."""
    start = time.perf_counter()
    log = simulate_log(_plant(ur5), _reference(ur5), duration=60.0)
    elapsed = time.perf_counter() - start
    assert log.n_samples == 60001 and log.a is None
    assert elapsed < 5.0, f"simulate_log took {elapsed:.2f} s"


def test_sensor_noise_and_simulate_log_refuse_bad_arguments(ur5):
    with pytest.raises(InvalidParameterError, match=r"velocity_noise must be ≥ 0 \(a standard deviation \[rad/s\] "
                                                    r"or \[m/s\]\), got \[0\.001, -0\.001\]"):
        SensorNoise(velocity_noise=[1e-3, -1e-3])
    with pytest.raises(InvalidParameterError, match=r"effort_noise must be finite \(a standard deviation \[N·m\] "
                                                    r"or \[N\]\), got nan"):
        SensorNoise(effort_noise=float("nan"))
    with pytest.raises(ShapeError, match=r"position_noise has shape \(2, 2\), expected \(\) or \(n,\)"):
        SensorNoise(position_noise=np.zeros((2, 2)))
    with pytest.raises(ShapeError, match=r"SensorNoise.effort_noise for 'ur5' \(6 joints .*\) has shape \(3,\), "
                                         r"expected \(\) or \(6,\)"):
        simulate_log(ur5, _reference(ur5), duration=0.1, noise=SensorNoise(effort_noise=[0.1, 0.1, 0.1]))
    unlimited = ur5.copy()
    limits = np.array(unlimited.model.effortLimit)
    limits[4] = 0.0
    unlimited.model.effortLimit = limits
    with pytest.raises(InvalidParameterError, match=r"'ur5' joints \['wrist_2_joint'\] have effort limits \[0\.0\] "
                                                    r"N·m; expected finite limits > 0 in the URDF, or "
                                                    r"SensorNoise\(effort_noise=<std in N·m>\)"):
        simulate_log(unlimited, _reference(ur5), duration=0.1)
    fixed = simulate_log(unlimited, _reference(ur5), duration=0.1, noise=SensorNoise(effort_noise=0.1))
    assert fixed.n_samples == 101
    with pytest.raises(ShapeError, match=r"trajectory Sinusoid.* \(size of yd\) has shape \(2,\), expected \(6,\)"):
        simulate_log(ur5, pr.Sinusoid(np.zeros(2)), duration=0.1)
    with pytest.raises(InvalidParameterError, match=r"duration must be > 0 \(the length of the log, \[s\]\), "
                                                    r"got -1\.0"):
        simulate_log(ur5, _reference(ur5), duration=-1.0)
    with pytest.raises(InvalidParameterError, match=r"plant must be a pinrobust TruePlant"):
        simulate_log("ur5", _reference(ur5), duration=0.1)
    with pytest.raises(InvalidParameterError, match=r"noise must be a SensorNoise or None \(the defaults\), got float"):
        simulate_log(ur5, _reference(ur5), duration=0.1, noise=0.1)
