"""rosbag2 (mcap or sqlite3) reading and writing with the `rosbags` library, our custom
nermo_msgs types registered from their .msg files. No rclpy; needs rosbags installed
(imported lazily so the rest of nermo_perception does not depend on it).

    store = nermo_typestore()                      # Jazzy types + nermo_msgs/msg/*
    stamps, gyro, accel = read_imu(bag)            # header stamps [s], (N, 3), (N, 3)
    strides = read_strides(bag)                    # (K, 3): stride_index, start, previous_start
    (stamps, gyro, accel), strides = read_imu_and_strides(bag)    # both in one pass over the bag
    write_imu_bag(path, stamps, gyro, accel, strides=None)
    with BagReader(bag) as b: b.topics, b.messages(topics), b.problems   # raw CDR, any bag

Every reader here reads a bag as far as it can: one cut short (a killed recorder) up to its
last complete record, with BagReader.problems saying where it stopped.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import nermo_topics                 # plain Python (no rclpy), installed by nermo_msgs
from nermo_topics.stamps import to_msg_parts


def _topics():
    return nermo_topics.IMU, nermo_topics.STRIDE, nermo_topics.IMU_FRAME


def nermo_msg_dir() -> Path:
    """The directory of nermo_msgs' .msg files: installed share/ (ament index), else the source tree."""
    candidates = []
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(Path(get_package_share_directory("nermo_msgs")) / "msg")
    except Exception:  # not installed / no ament index: fall back to the source tree
        pass
    for parent in Path(__file__).resolve().parents:
        candidates.append(parent / "src" / "nermo_msgs" / "msg")
        candidates.append(parent / "nermo_msgs" / "msg")
    if os.environ.get("NERMO_ROOT"):
        candidates.append(Path(os.environ["NERMO_ROOT"]) / "ros_ws" / "src" / "nermo_msgs" / "msg")
    for c in candidates:
        if c.is_dir() and any(c.glob("*.msg")):
            return c
    raise FileNotFoundError("nermo_msgs .msg files not found (build the workspace or run from the source tree)")


def nermo_typestore(msg_dir: str | Path | None = None):
    """A rosbags Typestore with the ROS 2 Jazzy types plus every nermo_msgs/msg/*.msg."""
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg
    store = get_typestore(Stores.ROS2_JAZZY)
    directory = Path(msg_dir) if msg_dir else nermo_msg_dir()
    types = {}
    for f in sorted(directory.glob("*.msg")):
        types.update(get_types_from_msg(f.read_text(), f"nermo_msgs/msg/{f.stem}"))
    store.register(types)
    return store


def _sec(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _time(store, t: float):
    sec, nanosec = to_msg_parts(t)
    return store.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


def topics_in(path) -> dict:
    """{topic: msgtype} of a bag (BagReader: also of one cut short)."""
    with BagReader(path) as bag:
        return dict(bag.topics)


def _read(path, topics, store, problems: list | None):
    """({topic: its deserialized messages} for those of `topics` the bag has, the bag's topics
    sorted), in one pass over the bag, as far as it can be read; its problems (a bag cut short)
    appended to `problems` when given."""
    with BagReader(path) as bag:
        msgs = {t: [] for t in topics if t in bag.topics}
        for m in bag.messages(set(msgs)):
            msgs[m.topic].append(store.deserialize_cdr(m.data, m.msgtype))
        if problems is not None:
            problems.extend(bag.problems)
        return msgs, sorted(bag.topics)


def _imu_arrays(path, topic: str, msgs: dict, have: list):
    if topic not in msgs:
        raise ValueError(f"bag {path} has no topic {topic}; it has: {', '.join(have)}")
    imu = msgs[topic]
    t = np.array([_sec(m.header.stamp) for m in imu], float)
    g = np.array([(m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z) for m in imu], float)
    a = np.array([(m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z) for m in imu], float)
    g, a = g.reshape(-1, 3), a.reshape(-1, 3)
    order = np.argsort(t, kind="stable")
    return t[order], g[order], a[order]


def _stride_rows(events) -> np.ndarray:
    rows = [(m.stride_index, _sec(m.header.stamp), m.previous_start) for m in events or []]
    return np.array(rows, float).reshape(-1, 3)


def read_imu(path, topic: str | None = None, store=None, problems: list | None = None):
    """(stamps [s] from the message headers, gyro (N, 3), accel (N, 3)), sorted by stamp."""
    topic = topic or _topics()[0]
    msgs, have = _read(path, (topic,), store or nermo_typestore(), problems)
    return _imu_arrays(path, topic, msgs, have)


def read_strides(path, topic: str | None = None, store=None, problems: list | None = None) -> np.ndarray:
    """(K, 3) array of [stride_index, start (header.stamp), previous_start]; empty if none."""
    topic = topic or _topics()[1]
    msgs, _ = _read(path, (topic,), store or nermo_typestore(), problems)
    return _stride_rows(msgs.get(topic))


def read_imu_and_strides(path, store=None, problems: list | None = None):
    """(read_imu's result, read_strides' result) of the default topics, from one pass over the bag."""
    imu_topic, stride_topic = _topics()[:2]
    msgs, have = _read(path, (imu_topic, stride_topic), store or nermo_typestore(), problems)
    return _imu_arrays(path, imu_topic, msgs, have), _stride_rows(msgs.get(stride_topic))


def write_imu_bag(path, stamps, gyro, accel, *, strides=None, store=None, frame_id: str | None = None) -> Path:
    """Write sensor_msgs/Imu (and optionally nermo_msgs/StrideEvent: rows of
    [index, start, previous_start, period]) to a new rosbag2 mcap bag at path (a directory)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    imu_topic, stride_topic, imu_frame = _topics()
    store = store or nermo_typestore()
    T = store.types
    path = Path(path)
    cov = np.zeros(9)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        ci = writer.add_connection(imu_topic, "sensor_msgs/msg/Imu", typestore=store)
        cs = (writer.add_connection(stride_topic, "nermo_msgs/msg/StrideEvent", typestore=store)
              if strides is not None else None)
        events = sorted((float(r[1]), r) for r in strides) if strides is not None else []

        def write_event(r):
            action = T["nermo_msgs/msg/FootPolarAction"](
                header=T["std_msgs/msg/Header"](stamp=_time(store, float(r[1])), frame_id=""),
                stride_index=int(r[0]), rho=np.zeros(4), theta=np.zeros(4), frequency=np.zeros(4))
            ev = T["nermo_msgs/msg/StrideEvent"](
                header=T["std_msgs/msg/Header"](stamp=_time(store, float(r[1])), frame_id=""),
                stride_index=int(r[0]), period=float(r[3]) if len(r) > 3 else 0.0,
                previous_start=float(r[2]), action=action)
            writer.write(cs, int(round(float(r[1]) * 1e9)), store.serialize_cdr(ev, ev.__msgtype__))

        e = 0
        for t, g, a in zip(stamps, gyro, accel):
            while e < len(events) and events[e][0] <= t:    # in time order with the IMU
                write_event(events[e][1])
                e += 1
            cov_o = np.zeros(9)
            cov_o[0] = -1.0
            m = T["sensor_msgs/msg/Imu"](
                header=T["std_msgs/msg/Header"](stamp=_time(store, float(t)), frame_id=frame_id or imu_frame),
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0), orientation_covariance=cov_o,
                angular_velocity=T["geometry_msgs/msg/Vector3"](x=float(g[0]), y=float(g[1]), z=float(g[2])),
                angular_velocity_covariance=cov,
                linear_acceleration=T["geometry_msgs/msg/Vector3"](x=float(a[0]), y=float(a[1]), z=float(a[2])),
                linear_acceleration_covariance=cov)
            writer.write(ci, int(round(float(t) * 1e9)), store.serialize_cdr(m, m.__msgtype__))
        for _, r in events[e:]:        # events after the last IMU sample (the last stride's end)
            write_event(r)
    return path


def write_synthetic_bag(path, seconds: float = 20.0, *, stride_hz: float = 1.25, with_strides: bool = True,
                        seed: int = 0, t0: float = 1.0) -> Path:
    """A synthetic gait bag (nermo_perception.synthetic.gait_imu, terrain change halfway)
    with StrideEvents every 1/stride_hz seconds if with_strides."""
    from nermo_perception.synthetic import gait_imu
    t, g, a = gait_imu(seconds, stride_hz=stride_hz, seed=seed, t0=t0)
    strides = None
    if with_strides:
        period = 1.0 / stride_hz
        starts = t0 + period * np.arange(int(seconds * stride_hz) + 1)
        strides = [(k, s, starts[k - 1] if k else 0.0, period) for k, s in enumerate(starts)]
    return write_imu_bag(path, t, g, a, strides=strides)


# -- reading: one reader for every bag tool (replay, video, figures) ------------------------
class BagError(Exception):
    """A bag that cannot be read at all (the message names the path and the reason)."""


@dataclass
class BagMessage:
    topic: str
    msgtype: str
    timestamp: int          # [ns] the bag's log time
    data: bytes             # serialized CDR


def _mcap_files(d: Path) -> list[Path]:
    return sorted(d.glob("*.mcap"))


class BagReader:
    """A bag read as far as it can be. A bag that rosbags cannot open as a whole (an mcap cut short
    mid-write, as by a killed recorder, has no footer and no summary; a missing metadata.yaml) is
    read record by record with the mcap stream reader up to its last complete record, and
    `problems` says where and why it stopped. BagError only when nothing at all is readable."""

    def __init__(self, path: "str | Path"):
        p = Path(path)
        if p.suffix in (".mcap", ".db3") and not p.exists() and p.with_suffix("").is_dir():
            p = p.with_suffix("")
        if not p.exists():
            raise BagError(f"bag {path}: no such file or directory")
        self.path = p
        self.problems: list[str] = []
        self.mode = None
        self.topics: dict[str, str] = {}          # topic -> type
        self.counts: dict[str, int] = {}          # from metadata (may be absent)
        self._reader = None
        if p.is_dir():
            try:
                from rosbags.rosbag2 import Reader
                r = Reader(p)
                r.open()
                self._reader = r
                self.mode = "rosbags"
                for c in r.connections:
                    self.topics[c.topic] = c.msgtype
                    self.counts[c.topic] = self.counts.get(c.topic, 0) + c.msgcount
            except Exception as exc:  # noqa: BLE001 - fall back to the record-by-record reader
                files = _mcap_files(p)
                if not files:
                    raise BagError(f"bag {p}: cannot open it ({type(exc).__name__}: {exc}) and it holds no .mcap file "
                                   "to read record by record") from None
                why = ("its metadata.yaml is missing" if not (p / "metadata.yaml").exists()
                       else f"{type(exc).__name__}: {exc}")
                self.problems.append(f"bag {p}: not readable as a whole ({why}); reading its mcap file record by record")
                self.mode = "stream"
                self._files = files
        else:
            if p.suffix != ".mcap":
                raise BagError(f"bag {p}: not a bag directory or an .mcap file")
            self.mode = "stream"
            self._files = [p]
        if self.mode == "stream":
            self._scan_stream()
            if not self.topics:         # e.g. a recording killed before its first chunk was written
                raise BagError(f"bag {p}: nothing readable in it, not one complete channel or message record "
                               f"({'; '.join(self.problems)})")

    # -- record-by-record mcap ----------------------------------------------------
    def _stream(self, f):
        from mcap.exceptions import McapError
        from mcap.records import Channel, Message, Schema
        from mcap.stream_reader import StreamReader
        schemas, channels = {}, {}
        n = 0
        try:
            for rec in StreamReader(f, skip_magic=False).records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec.name
                elif isinstance(rec, Channel):
                    channels[rec.id] = (rec.topic, schemas.get(rec.schema_id, ""))
                    yield ("channel", channels[rec.id])
                elif isinstance(rec, Message):
                    topic, msgtype = channels.get(rec.channel_id, (None, None))
                    if topic is None:
                        continue
                    n += 1
                    yield ("message", BagMessage(topic, msgtype, rec.log_time, bytes(rec.data)))
        except (McapError, EOFError, ValueError, OSError, Exception) as exc:  # noqa: BLE001
            yield ("error", f"{type(exc).__name__}: {exc}".rstrip(": "), n)

    def _scan_stream(self) -> None:
        for path in self._files:
            with open(path, "rb") as f:
                for kind, *rest in self._stream(f):
                    if kind == "channel":
                        self.topics[rest[0][0]] = rest[0][1]
                    elif kind == "message":
                        m = rest[0]
                        self.counts[m.topic] = self.counts.get(m.topic, 0) + 1
                    else:
                        err, n = rest
                        self.problems.append(f"{path}: truncated or damaged after {n} complete messages "
                                             f"({err}); the rest is unreadable")

    # -- public --------------------------------------------------------------------
    def messages(self, topics: "set[str] | None" = None):
        if self.mode == "rosbags":
            conns = [c for c in self._reader.connections if topics is None or c.topic in topics]
            try:
                for c, ts, raw in self._reader.messages(connections=conns):
                    yield BagMessage(c.topic, c.msgtype, ts, bytes(raw))
            except Exception as exc:  # noqa: BLE001 - e.g. a damaged sqlite file: stop, say so
                self.problems.append(f"bag {self.path}: reading stopped: {type(exc).__name__}: {exc}")
            return
        for path in self._files:
            with open(path, "rb") as f:
                for kind, *rest in self._stream(f):
                    if kind == "message" and (topics is None or rest[0].topic in topics):
                        yield rest[0]

    def close(self) -> None:
        if self._reader is not None:
            self._reader.close()
            self._reader = None

    def __enter__(self) -> "BagReader":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
