"""rosbag2 (mcap or sqlite3) reading and writing with the `rosbags` library, our custom
nermo_msgs types registered from their .msg files. No rclpy; needs rosbags installed
(imported lazily so the rest of nermo_perception does not depend on it).

    store = nermo_typestore()                      # Jazzy types + nermo_msgs/msg/*
    stamps, gyro, accel = read_imu(bag)            # header stamps [s], (N, 3), (N, 3)
    strides = read_strides(bag)                    # (K, 3): stride_index, start, previous_start
    write_imu_bag(path, stamps, gyro, accel, strides=None)
"""
from __future__ import annotations

import os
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
    """{topic: msgtype} of a bag."""
    from rosbags.rosbag2 import Reader
    with Reader(path) as reader:
        return {c.topic: c.msgtype for c in reader.connections}


def read_imu(path, topic: str | None = None, store=None):
    """(stamps [s] from the message headers, gyro (N, 3), accel (N, 3)), sorted by stamp."""
    from rosbags.rosbag2 import Reader
    topic = topic or _topics()[0]
    store = store or nermo_typestore()
    t, g, a = [], [], []
    with Reader(path) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        if not conns:
            raise ValueError(f"bag {path} has no topic {topic}; "
                             f"it has: {', '.join(sorted(c.topic for c in reader.connections))}")
        for conn, _, raw in reader.messages(connections=conns):
            m = store.deserialize_cdr(raw, conn.msgtype)
            t.append(_sec(m.header.stamp))
            g.append((m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z))
            a.append((m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z))
    t, g, a = np.array(t, float), np.array(g, float).reshape(-1, 3), np.array(a, float).reshape(-1, 3)
    order = np.argsort(t, kind="stable")
    return t[order], g[order], a[order]


def read_strides(path, topic: str | None = None, store=None) -> np.ndarray:
    """(K, 3) array of [stride_index, start (header.stamp), previous_start]; empty if none."""
    from rosbags.rosbag2 import Reader
    topic = topic or _topics()[1]
    store = store or nermo_typestore()
    rows = []
    with Reader(path) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        for conn, _, raw in reader.messages(connections=conns):
            m = store.deserialize_cdr(raw, conn.msgtype)
            rows.append((m.stride_index, _sec(m.header.stamp), m.previous_start))
    return np.array(rows, float).reshape(-1, 3)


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
