"""Joint logs: the measured motion and effort of a robot, read from CSV, NPZ or ROS 2 bags.

A :class:`JointLog` holds ``N`` samples of the joint positions ``q`` [rad] or [m],
velocities ``v`` [rad/s] or [m/s], measured efforts ``tau`` [N·m] or [N] and, when the
log has them, accelerations ``a`` [rad/s²], at strictly increasing times ``t`` [s].
The effort is the torque the actuators applied, with Pinocchio's RNEA sign convention:
``τ = M(q) q̈ + N(q, q̇) + friction``.

:func:`read_log` reads

* CSV files with the header ``t,q_<joint>...,v_<joint>...,tau_<joint>...[,a_<joint>...]``
  (columns in any order; lines starting with ``#`` are comments),
* NPZ archives with arrays ``t``, ``q``, ``v``, ``tau``, optionally ``a``, and ``joint_names``,
* ROS 2 bags (a bag folder, or its ``.mcap`` / ``.db3`` file) of ``sensor_msgs/msg/JointState``
  messages, through the pure-Python ``rosbags`` package (``pip install rosbags``).

:meth:`JointLog.save` writes CSV and NPZ; :func:`write_rosbag` writes a ROS 2 bag.
"""

from __future__ import annotations

import csv
import logging
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np

from ..exceptions import LogError, LogFormatError, LogJointError, LogNotFoundError

__all__ = ["JointLog", "read_log", "write_rosbag", "JOINT_STATE", "SUPPORTED_FORMATS"]

logger = logging.getLogger(__name__)

#: The ROS 2 message type a bag's joint log is read from.
JOINT_STATE = "sensor_msgs/msg/JointState"

#: What :func:`read_log` reads, for error messages.
SUPPORTED_FORMATS = (
    "a CSV file (.csv) with columns t, q_<joint>, v_<joint>, tau_<joint>[, a_<joint>]; "
    "an NPZ archive (.npz) with arrays t, q, v, tau[, a], joint_names; "
    "a ROS 2 bag of sensor_msgs/msg/JointState (its folder, or its .mcap or .db3 file)"
)

#: Column prefixes of the CSV format, in the order :meth:`JointLog.save` writes them.
_PREFIXES = ("q", "v", "tau", "a")
_MEANING = {
    "q": "joint positions [rad] or [m]",
    "v": "joint velocities [rad/s] or [m/s]",
    "tau": "measured joint efforts [N·m] or [N]",
    "a": "joint accelerations [rad/s²] or [m/s²]",
}
_SHOWN = 5  # how many offending rows an error message lists
_HEADER = "t,q_<joint>...,v_<joint>...,tau_<joint>...[,a_<joint>...]"

PathLike = Union[str, os.PathLike]


def _joint_list(joints: Any, what: str) -> tuple[str, ...]:
    """Joint names from a sequence of strings, a Robot or a TruePlant (their ``joint_names``)."""
    names = getattr(getattr(joints, "robot", joints), "joint_names", joints)
    if isinstance(names, str) or names is None:
        raise LogError(f"{what} must be a sequence of joint names or a Robot, got {type(joints).__name__} {joints!r}")
    try:
        names = tuple(names)
    except TypeError:
        raise LogError(f"{what} must be a sequence of joint names or a Robot, got {type(joints).__name__}") from None
    bad = [n for n in names if not isinstance(n, str) or not n]
    if bad:
        raise LogError(f"{what} must be non-empty strings, got {bad!r} in {list(names)!r}")
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise LogError(f"{what} must be distinct, but {duplicates} appear more than once in {list(names)}")
    return names


def _nonfinite_report(t: np.ndarray, columns: dict[str, np.ndarray], bad_rows: np.ndarray) -> str:
    """``row 41 (t = 0.041 s): tau_elbow = nan; ...`` for the first offending rows."""
    parts = []
    for row in bad_rows[:_SHOWN]:
        cells = [f"{label} = {float(values[row])!r}" for label, values in columns.items()
                 if not math.isfinite(values[row])]
        when = f"t = {t[row]:.6g} s" if math.isfinite(t[row]) else "t not finite"
        parts.append(f"row {int(row)} ({when}): {', '.join(cells[:_SHOWN])}{' ...' if len(cells) > _SHOWN else ''}")
    more = f"; and {bad_rows.size - _SHOWN} more rows" if bad_rows.size > _SHOWN else ""
    return "; ".join(parts) + more


def _columns(t, q, v, tau, a, joint_names) -> dict[str, np.ndarray]:
    """Every column of a log by its CSV name (``t``, ``q_<joint>``...)."""
    out = {"t": t}
    for prefix, values in zip(_PREFIXES, (q, v, tau, a)):
        if values is not None:
            for j, name in enumerate(joint_names):
                out[f"{prefix}_{name}"] = values[:, j]
    return out


@dataclass(frozen=True, eq=False)
class JointLog:
    """``N`` samples of a robot's joint state and measured effort.

    Args:
        t: Sample times, shape ``(N,)`` [s], strictly increasing.
        q: Joint positions, shape ``(N, n)`` [rad] or [m] (joint coordinates: a continuous
            joint's angle, not its ``(cos, sin)`` pair).
        v: Joint velocities, shape ``(N, n)`` [rad/s] or [m/s].
        tau: Measured joint efforts, shape ``(N, n)`` [N·m] or [N]: the torque the actuators
            applied, with Pinocchio's RNEA sign (``τ = M q̈ + N + friction``).
        joint_names: The ``n`` joints, in column order.
        a: Joint accelerations, shape ``(N, n)`` [rad/s²] or [m/s²], or ``None`` when not logged.

    The arrays are copied to read-only float arrays.

    Raises:
        LogError: the log is empty; an array has the wrong shape; ``joint_names`` are not
            distinct strings; a sample is NaN or infinite (the message names the first rows and
            columns; ``read_log(..., drop_nan=True)`` drops such rows); ``t`` does not increase
            strictly (the message names the first index where it does not).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    joint_names: tuple[str, ...]
    a: Optional[np.ndarray] = None

    def __post_init__(self) -> None:
        names = _joint_list(self.joint_names, "joint_names")
        if not names:
            raise LogError("joint_names is empty; expected the names of the n ≥ 1 logged joints")
        object.__setattr__(self, "joint_names", names)
        t = self._array("t", self.t)
        if t.ndim != 1:
            raise LogError(f"t has shape {t.shape}, expected (N,): one sample time [s] per row")
        if t.size == 0:
            raise LogError("the log is empty (no samples); expected at least one sample of t, q, v and tau")
        shape = (t.size, len(names))
        arrays = {}
        for label in _PREFIXES:
            value = getattr(self, label)
            if value is None and label == "a":
                arrays[label] = None
                continue
            arr = self._array(label, value)
            if arr.shape != shape:
                raise LogError(
                    f"{label} ({_MEANING[label]}) has shape {arr.shape}, expected {shape}: one row per "
                    f"sample time (t has {t.size}) and one column per joint ({len(names)}: {list(names)})"
                )
            arrays[label] = arr
        finite = np.isfinite(t)
        for arr in arrays.values():
            if arr is not None:
                finite &= np.all(np.isfinite(arr), axis=1)
        if not np.all(finite):
            bad = np.flatnonzero(~finite)
            cols = _columns(t, arrays["q"], arrays["v"], arrays["tau"], arrays["a"], names)
            raise LogError(
                f"the log has non-finite samples in {bad.size} of {t.size} rows: "
                f"{_nonfinite_report(t, cols, bad)}; expected finite numbers (drop such rows with "
                f"read_log(..., drop_nan=True), or clean the log)"
            )
        step = np.diff(t)
        if np.any(step <= 0):
            i = int(np.flatnonzero(step <= 0)[0]) + 1
            raise LogError(
                f"t must increase strictly: t[{i}] = {t[i]:.9g} ≤ t[{i - 1}] = {t[i - 1]:.9g} "
                f"(times {'repeat' if t[i] == t[i - 1] else 'go back'} at sample {i}); "
                f"expected one sample per time, in time order"
            )
        for label, arr in (("t", t), *arrays.items()):
            if arr is not None:
                arr.setflags(write=False)
            object.__setattr__(self, label, arr)

    @staticmethod
    def _array(label: str, value) -> np.ndarray:
        if value is None or isinstance(value, (str, bytes)):
            raise LogError(f"{label} must be an array of numbers, got {type(value).__name__} {value!r}")
        try:
            return np.array(value, dtype=float)
        except (TypeError, ValueError) as err:
            meaning = _MEANING.get(label, "sample times [s]")
            raise LogError(f"{label} must be an array of numbers ({meaning}): {err}") from None

    # ------------------------------------------------------------------ properties
    @property
    def n_samples(self) -> int:
        """Number of samples ``N``."""
        return int(self.t.size)

    @property
    def n_joints(self) -> int:
        """Number of joints ``n``."""
        return len(self.joint_names)

    @property
    def duration(self) -> float:
        """``t[-1] − t[0]`` [s]."""
        return float(self.t[-1] - self.t[0])

    @property
    def rate(self) -> float:
        """Median sample rate ``1 / median(Δt)`` [Hz] (robust to dropped samples).

        Raises:
            LogError: the log has a single sample.
        """
        if self.t.size < 2:
            raise LogError("a log with one sample has no sample rate; expected at least two samples")
        return float(1.0 / np.median(np.diff(self.t)))

    def __len__(self) -> int:
        return self.n_samples

    def __repr__(self) -> str:
        extra = ", with accelerations" if self.a is not None else ""
        span = f"{self.duration:.4g} s at {self.rate:.4g} Hz" if self.t.size > 1 else "1 sample"
        return f"JointLog({self.n_samples} samples, {span}, joints={list(self.joint_names)}{extra})"

    # ------------------------------------------------------------------ reordering
    def select(self, joint_names) -> "JointLog":
        """The log with its columns in the order of ``joint_names`` (a robot's joint order).

        Args:
            joint_names: Joint names, or a Robot or TruePlant (its ``joint_names``). Joints of the log not
                asked for are dropped (e.g. a gripper's fingers).

        Raises:
            LogJointError: a joint asked for is not in the log (it names those missing and lists
                the log's joints).
            LogError: the names are not distinct strings.
        """
        wanted = _joint_list(joint_names, "joint_names")
        if not wanted:
            raise LogError("select() got no joint names; expected the robot's joints")
        index = {name: i for i, name in enumerate(self.joint_names)}
        missing = [n for n in wanted if n not in index]
        if missing:
            raise LogJointError(missing, self.joint_names, asked=wanted)
        if wanted == self.joint_names:
            return self
        cols = [index[n] for n in wanted]
        a = None if self.a is None else self.a[:, cols]
        return JointLog(self.t, self.q[:, cols], self.v[:, cols], self.tau[:, cols], wanted, a)

    # ------------------------------------------------------------------ writing
    def save(self, path: PathLike) -> Path:
        """Write the log as ``.npz`` (arrays t, q, v, tau, [a], joint_names) or ``.csv``.

        The CSV has the header ``t,q_<joint>...,v_<joint>...,tau_<joint>...[,a_<joint>...]`` and
        full double precision (``repr`` of each float), so a round trip is exact.

        Returns:
            The path written.

        Raises:
            LogFormatError: the suffix is neither ``.npz`` nor ``.csv`` (for a ROS 2 bag use
                :func:`write_rosbag`).
        """
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix == ".npz":
            arrays = dict(t=self.t, q=self.q, v=self.v, tau=self.tau, joint_names=np.array(self.joint_names, dtype=str))
            if self.a is not None:
                arrays["a"] = self.a
            with open(path, "wb") as fh:  # np.savez would append .npz to other names
                np.savez(fh, **arrays)
        elif suffix == ".csv":
            cols = _columns(self.t, self.q, self.v, self.tau, self.a, self.joint_names)
            data = np.column_stack(list(cols.values()))
            with open(path, "w", newline="") as fh:
                writer = csv.writer(fh)
                writer.writerow(cols.keys())
                writer.writerows([[repr(float(x)) for x in row] for row in data])
        else:
            raise LogFormatError(
                f"cannot save a joint log as {path.name!r}: unknown suffix {path.suffix or '(none)'!r}; "
                f"expected .npz or .csv (write ROS 2 bags with write_rosbag(log, path))"
            )
        logger.debug("wrote %r to %s", self, path)
        return path


# ---------------------------------------------------------------------- reading
def _drop_nonfinite(path: Path, arrays: dict[str, Optional[np.ndarray]], drop_nan: bool) -> dict:
    """Drop rows with a NaN or infinite entry when ``drop_nan``, logging how many (else leave them:
    :class:`JointLog` then names them)."""
    if not drop_nan:
        return arrays
    labels = [k for k in ("t", *_PREFIXES) if arrays.get(k) is not None]
    t = np.asarray(arrays["t"])
    if t.ndim != 1 or any(np.ndim(arrays[k]) != 2 or len(arrays[k]) != t.size for k in labels[1:]):
        return arrays  # malformed: JointLog says how
    finite = np.isfinite(t)
    for label in labels[1:]:
        finite &= np.all(np.isfinite(arrays[label]), axis=1)
    dropped = int(finite.size - np.count_nonzero(finite))
    if dropped:
        logger.info("%s: dropped %d of %d rows with NaN or infinite entries (first at row %d)",
                    path, dropped, finite.size, int(np.flatnonzero(~finite)[0]))
        arrays = dict(arrays, **{k: np.asarray(arrays[k])[finite] for k in labels})
    return arrays


def _read_csv(path: Path) -> dict:
    with open(path, newline="") as fh:
        rows = [row for row in csv.reader(fh) if row and not row[0].lstrip().startswith("#")]
    if not rows:
        raise LogError(f"{path} is empty; expected a header t,q_<joint>...,v_<joint>...,tau_<joint>... and samples")
    header = [h.strip() for h in rows[0]]
    where = f"{path}"
    if "t" not in header:
        raise LogError(f"{where}: the header {header} has no column 't'; expected {_HEADER}")
    duplicates = sorted({h for h in header if header.count(h) > 1})
    if duplicates:
        raise LogError(f"{where}: columns {duplicates} appear more than once in the header")
    by_prefix: dict[str, dict[str, int]] = {p: {} for p in _PREFIXES}
    ignored = []
    for i, h in enumerate(header):
        if h == "t":
            continue
        prefix, sep, joint = h.partition("_")
        if sep and joint and prefix in by_prefix:
            by_prefix[prefix][joint] = i
        else:
            ignored.append(h)
    joints = list(by_prefix["q"])
    if not joints:
        raise LogError(f"{where}: the header {header} has no q_<joint> column; expected {_HEADER}")
    if ignored:
        logger.warning("%s: ignoring columns %s (not t, q_, v_, tau_ or a_ columns)", path, ignored)
    missing = [f"{p}_{j}" for p in ("v", "tau") for j in joints if j not in by_prefix[p]]
    if by_prefix["a"]:
        missing += [f"a_{j}" for j in joints if j not in by_prefix["a"]]
    extra = [f"{p}_{j}" for p in ("v", "tau", "a") for j in by_prefix[p] if j not in by_prefix["q"]]
    if missing or extra:
        detail = (f"missing columns {missing}" if missing else "") + ("; " if missing and extra else "") + \
                 (f"columns {extra} have no q_ column" if extra else "")
        raise LogError(f"{where}: {detail}; expected q_, v_ and tau_ (and a_ for all or none) for each joint {joints}")
    body = rows[1:]
    if not body:
        raise LogError(f"{where} has a header but no samples (the log is empty); expected one row per sample")
    width = len(header)
    for k, row in enumerate(body):
        if len(row) != width:
            raise LogError(f"{where}: line {k + 2} has {len(row)} fields, expected {width} (one per header column)")
    try:
        data = np.array(body, dtype=float)
    except ValueError:
        for k, row in enumerate(body):
            for h, cell in zip(header, row):
                try:
                    float(cell)
                except ValueError:
                    raise LogError(f"{where}: line {k + 2}, column {h!r} is {cell!r}; expected a number "
                                   f"(nan and inf are read as such)") from None
        raise  # pragma: no cover - numpy and float() agree
    out: dict[str, Any] = {"t": data[:, header.index("t")], "joint_names": tuple(joints)}
    for p in _PREFIXES:
        out[p] = data[:, [by_prefix[p][j] for j in joints]] if by_prefix[p] else None
    return out


def _read_npz(path: Path) -> dict:
    try:
        archive = np.load(path, allow_pickle=False)
    except (ValueError, OSError) as err:
        raise LogError(f"{path} is not a readable NPZ archive ({err}); expected arrays t, q, v, tau[, a], "
                       f"joint_names") from None
    with archive:
        keys = list(archive.files)
        missing = [k for k in ("t", "q", "v", "tau", "joint_names") if k not in keys]
        if missing:
            raise LogError(f"{path} lacks arrays {missing} (it has {keys}); expected t, q, v, tau, joint_names "
                           f"and optionally a")
        names = archive["joint_names"]
        if names.dtype.kind not in "US" or names.ndim != 1:
            raise LogError(f"{path}: joint_names is a {names.dtype} array of shape {names.shape}, "
                           f"expected (n,) strings")
        return {
            "t": archive["t"], "q": archive["q"], "v": archive["v"], "tau": archive["tau"],
            "a": archive["a"] if "a" in keys else None, "joint_names": tuple(str(n) for n in names),
        }


def _rosbags():
    """The ``rosbags`` modules, or an error saying how to install them."""
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore
    except ImportError as err:  # pragma: no cover - rosbags is installed in the test environment
        raise LogFormatError(
            f"reading and writing ROS 2 bags needs the 'rosbags' package ({err}); install it with `pip install rosbags`"
        ) from None
    return AnyReader, Writer, StoragePlugin, Stores, get_typestore


def _is_bag(path: Path) -> bool:
    return (path.is_dir() and (path / "metadata.yaml").exists()) or path.suffix.lower() in (".mcap", ".db3")


def _read_bag(path: Path, joints: Optional[tuple[str, ...]], topic: Optional[str]) -> dict:
    AnyReader, _, _, Stores, get_typestore = _rosbags()
    typestore = get_typestore(Stores.ROS2_HUMBLE)
    try:
        reader = AnyReader([path], default_typestore=typestore)
        reader.open()
    except Exception as err:  # rosbags' errors have no common base but Exception
        raise LogError(f"{path} could not be opened as a ROS 2 bag: {err}") from None
    try:
        found = {c.topic: c.msgtype for c in reader.connections}
        states = sorted({c.topic for c in reader.connections if c.msgtype == JOINT_STATE})
        if topic is None:
            if not states:
                raise LogError(f"{path} has no {JOINT_STATE} topic (topics found: {found or 'none'}); "
                               f"expected joint states, e.g. on /joint_states")
            if len(states) > 1:
                raise LogError(f"{path} has several {JOINT_STATE} topics {states}; "
                               f"pick one with read_log(..., topic=...)")
            topic = states[0]
        elif topic not in found:
            raise LogError(f"{path} has no topic {topic!r} (topics found: {found or 'none'}; "
                           f"{JOINT_STATE} topics: {states or 'none'})")
        elif found[topic] != JOINT_STATE:
            raise LogError(f"topic {topic!r} of {path} carries {found[topic]}, expected {JOINT_STATE} "
                           f"({JOINT_STATE} topics: {states or 'none'})")
        connections = [c for c in reader.connections if c.topic == topic]
        stamps, bag_times, rows = [], [], {"q": [], "v": [], "tau": []}
        order: Optional[tuple[str, ...]] = joints
        cached_names: Optional[tuple] = None
        cols: list[int] = []
        for k, (conn, bag_time, raw) in enumerate(reader.messages(connections=connections)):
            msg = reader.deserialize(raw, conn.msgtype)
            names = tuple(msg.name)
            if order is None:
                order = _joint_list(names, f"{path} topic {topic} message 0 joint names")
                if not order:
                    raise LogError(f"{path} topic {topic}: message 0 names no joints; expected the robot's joints")
            if names != cached_names:  # the joint order may change between messages
                index = {n: i for i, n in enumerate(names)}
                missing = [n for n in order if n not in index]
                if missing:
                    where = f"{path} topic {topic} message {k} (bag time {bag_time} ns)"
                    raise LogJointError(missing, names, where=where, asked=order)
                cols, cached_names = [index[n] for n in order], names
            for label, field in (("q", "position"), ("v", "velocity"), ("tau", "effort")):
                values = np.asarray(getattr(msg, field), dtype=float)
                if values.shape != (len(names),):
                    raise LogError(
                        f"{path} topic {topic} message {k} (bag time {bag_time} ns) has {values.size} {field} "
                        f"values for {len(names)} joints {list(names)}; expected one {field} per joint "
                        f"(a joint log needs position, velocity and effort)")
                rows[label].append(values[cols])
            stamps.append(int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec))
            bag_times.append(int(bag_time))
    finally:
        reader.close()
    if not stamps:
        raise LogError(f"{path} topic {topic} has no messages (the log is empty); expected joint states")
    ns = np.array(stamps, dtype=np.int64)
    if np.any(ns == 0):
        logger.info("%s topic %s: %d of %d messages have no header stamp; using the bag's receive times",
                    path, topic, int(np.count_nonzero(ns == 0)), ns.size)
        ns = np.array(bag_times, dtype=np.int64)
    logger.info("%s topic %s: %d joint states from epoch %.9f s; t is relative to the first",
                path, topic, ns.size, ns[0] * 1e-9)
    return {"t": (ns - ns[0]) * 1e-9, "q": np.array(rows["q"]), "v": np.array(rows["v"]),
            "tau": np.array(rows["tau"]), "a": None, "joint_names": order}


def read_log(path: PathLike, joints=None, topic: Optional[str] = None, drop_nan: bool = False) -> JointLog:
    """Read a joint log from a CSV file, an NPZ archive or a ROS 2 bag.

    Args:
        path: A ``.csv`` or ``.npz`` file, a ROS 2 bag folder (with its ``metadata.yaml``), or a
            bag's ``.mcap`` / ``.db3`` file.
        joints: The joints to return, in this order: names, or a Robot or TruePlant (its ``joint_names``).
            Default: the log's own joints and order (for a bag, those of its first message).
        topic: The bag's ``sensor_msgs/msg/JointState`` topic (default: its only one).
        drop_nan: Drop samples with a NaN or infinite entry (logging how many) instead of raising.

    A bag's messages are matched to the joints by name, so the joint order may change between
    messages. Their time is ``header.stamp``; when any message has a zero stamp (not set), the
    bag's receive times are used instead. Bag times are returned relative to the first message
    (``t[0] = 0``; the absolute start is logged at INFO). Bags carry no accelerations (``a`` is None).

    Returns:
        The log.

    Raises:
        LogNotFoundError: ``path`` does not exist.
        LogFormatError: the file type is not one of those above (the message lists them).
        LogJointError: a joint asked for (or, in a bag, one of the first message's joints) is missing;
            the message names it and lists the joints present.
        LogError: the file is malformed: missing columns or arrays, no samples, a bag without a
            JointState topic (the topics found are listed), NaN rows (without ``drop_nan``), time
            that does not increase strictly, wrong shapes.
    """
    path = Path(path)
    wanted = None if joints is None else _joint_list(joints, "joints")
    if not path.exists():
        raise LogNotFoundError(f"no joint log at {path}: the path does not exist; expected {SUPPORTED_FORMATS}")
    suffix = path.suffix.lower()
    if _is_bag(path):
        arrays = _read_bag(path, wanted, topic)
    elif topic is not None:
        raise LogError(f"topic={topic!r} applies to ROS 2 bags only, but {path} is not a bag folder, "
                       f".mcap or .db3 file")
    elif suffix == ".csv" and path.is_file():
        arrays = _read_csv(path)
    elif suffix == ".npz" and path.is_file():
        arrays = _read_npz(path)
    else:
        kind = "a folder without metadata.yaml" if path.is_dir() else f"suffix {path.suffix or '(none)'!r}"
        raise LogFormatError(f"cannot read {path} as a joint log ({kind}); supported: {SUPPORTED_FORMATS}")
    arrays = _drop_nonfinite(path, arrays, drop_nan)
    try:
        log = JointLog(arrays["t"], arrays["q"], arrays["v"], arrays["tau"], arrays["joint_names"], arrays["a"])
    except LogJointError:
        raise
    except LogError as err:
        raise LogError(f"{path}: {err}") from None
    if wanted is not None:
        try:
            log = log.select(wanted)
        except LogJointError as err:
            raise LogJointError(err.missing, err.present, where=str(path), asked=wanted) from None
    logger.debug("read %r from %s", log, path)
    return log


def write_rosbag(log: JointLog, path: PathLike, topic: str = "/joint_states", storage: str = "sqlite3",
                 start_time: float = 0.0) -> Path:
    """Write a log as a ROS 2 bag of ``sensor_msgs/msg/JointState`` messages, one per sample.

    Args:
        log: The log.
        path: The bag folder to create (it must not exist yet).
        topic: The topic name.
        storage: ``"sqlite3"`` (a ``.db3`` file, ROS 2 Humble's default) or ``"mcap"``.
        start_time: Epoch time [s] of ``t = 0``; stamps (header and bag) are ``start_time + t``,
            each rounded to the nanosecond (separately, so the sample spacing stays exact).

    Accelerations are not written (JointState has no field for them).

    Returns:
        The bag folder.

    Raises:
        LogError: ``log`` is not a JointLog; ``path`` exists; a stamp would be negative;
            ``storage`` is unknown.
    """
    if not isinstance(log, JointLog):
        raise LogError(f"log must be a JointLog, got {type(log).__name__}")
    _, Writer, StoragePlugin, Stores, get_typestore = _rosbags()
    plugins = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}
    if storage not in plugins:
        raise LogError(f"storage must be one of {list(plugins)}, got {storage!r}")
    path = Path(path)
    if path.exists():
        raise LogError(f"{path} exists already; write_rosbag creates a new bag folder")
    # the epoch start and the relative times apart: (1.7e9 s + t) in floats would lose 0.24 µs
    ns = int(round(float(start_time) * 1e9)) + np.round(log.t * 1e9).astype(np.int64)
    if ns[0] < 0:
        raise LogError(f"the bag's first stamp would be {start_time + log.t[0]:.9g} s < 0; "
                       f"pass start_time ≥ {-log.t[0]:.9g}")
    if log.a is not None:
        logger.info("write_rosbag: accelerations are not written (JointState has no field for them)")
    typestore = get_typestore(Stores.ROS2_HUMBLE)
    JointState = typestore.types[JOINT_STATE]
    Header = typestore.types["std_msgs/msg/Header"]
    Time = typestore.types["builtin_interfaces/msg/Time"]
    names = list(log.joint_names)
    with Writer(path, version=9, storage_plugin=plugins[storage]) as writer:
        conn = writer.add_connection(topic, JOINT_STATE, typestore=typestore)
        for k in range(log.n_samples):
            sec, nanosec = divmod(int(ns[k]), 1_000_000_000)
            msg = JointState(header=Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=""), name=names,
                             position=np.array(log.q[k]), velocity=np.array(log.v[k]), effort=np.array(log.tau[k]))
            writer.write(conn, int(ns[k]), typestore.serialize_cdr(msg, JOINT_STATE))
    logger.debug("wrote %r to ROS 2 bag %s topic %s", log, path, topic)
    return path
