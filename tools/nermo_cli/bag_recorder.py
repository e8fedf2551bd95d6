"""Record ROS 2 topics into a rosbag2 (mcap storage) with the `rosbags` library.

The stand-in for `ros2 bag record` on machines without rosbag2: a node that discovers
topics as they appear, subscribes to each once it has a publisher, with the publishers'
reliability/durability (as rosbag2 adapts its requests to the offers) and raw (serialized
CDR) delivery, and writes every message unchanged, stamped with
the receive time. Message definitions come from rosbags' Jazzy type store; types it
does not know (our nermo_msgs) are read from the installed .msg files.

    rec = BagRecorder("out/run1.mcap")      # -> rosbag2 directory out/run1/ (metadata.yaml + run1.mcap)
    rec.start(context)                      # its own node and executor thread
    ...
    rec.stop()                              # drain what is queued, close, return per-topic counts

Reusable (`./nermo up --record`, `./nermo record`; replay: bag_replay.py): no CLI code in here.
Storage: mcap (default) or sqlite3 (`storage="sqlite3"`), both rosbag2 version 9 bags.
"""
from __future__ import annotations

import importlib
import threading
import time
from pathlib import Path


STORAGES = ("mcap", "sqlite3")


def bag_dir_for(path: "str | Path") -> Path:
    """'x/run.mcap', 'x/run.db3' or 'x/run' -> the rosbag2 directory x/run."""
    p = Path(path)
    return p.with_suffix("") if p.suffix in (".mcap", ".db3") else p


def message_class(type_name: str):
    """'sensor_msgs/msg/Imu' -> the Python class."""
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def make_typestore(extra_types: "list[str]" = ()):
    """rosbags Jazzy type store plus the named types read from installed .msg files."""
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    for t in extra_types:
        register_type(store, t)
    return store


def register_type(store, type_name: str) -> None:
    """Register a message type (and the types it uses) from its installed .msg file."""
    from rosbags.typesys import get_types_from_msg
    if type_name in store.fielddefs:
        return
    from ament_index_python.packages import get_package_share_directory
    pkg, kind, name = type_name.split("/")
    text = (Path(get_package_share_directory(pkg)) / kind / f"{name}.msg").read_text()
    types = get_types_from_msg(text, type_name)
    store.register(types)
    # nested types of the same kind that the store still lacks
    for _, fields in types.values():
        for _, fdesc in fields:
            for part in _nested_names(fdesc):
                if part not in store.fielddefs:
                    register_type(store, part)


def _nested_names(fdesc):
    out = []
    if isinstance(fdesc, tuple):
        for item in fdesc:
            if isinstance(item, str) and item.count("/") == 2:
                out.append(item)
            elif isinstance(item, tuple):
                out.extend(_nested_names(item))
    return out


NODE_NAME = "bag_recorder"
DRAIN_DEADLINE_S = 5.0          # stop(): the most time spent recording what is still queued
DRAIN_IDLE_ROUNDS = 3           # ... done once this many spin_once rounds of 10 ms added nothing


class BagRecorder:
    """Record all topics (or the listed ones) into a rosbag2 mcap bag."""

    def __init__(self, path: "str | Path", topics: "list[str] | None" = None,
                 exclude: "tuple[str, ...]" = ("/rosout", "/parameter_events"),
                 discovery_period: float = 0.05, storage: str = "mcap", defer: "tuple[str, ...]" = ()):
        from rosbags.rosbag2 import StoragePlugin, Writer
        if storage not in STORAGES:
            raise ValueError(f"storage must be one of {', '.join(STORAGES)}, got {storage!r}")
        self.dir = bag_dir_for(path)
        if self.dir.exists():
            raise FileExistsError(f"bag {self.dir} already exists; choose another name or remove it")
        self.dir.parent.mkdir(parents=True, exist_ok=True)
        self.topics = set(topics) if topics else None
        self.exclude = set(exclude)
        self.deferred = set(defer)       # not subscribed until release() (a launcher's start-up gate)
        self.discovery_period = discovery_period
        self.store = make_typestore()
        self.writer = Writer(self.dir, version=9,
                             storage_plugin=StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3)
        self.counts: dict[str, int] = {}
        self._conns: dict[str, object] = {}
        self._lock = threading.Lock()
        self._open = False
        self._cut_ns = None              # set when stop() is asked: later receptions are not recorded
        self.node = None

    # ---------------------------------------------------------------- lifecycle
    def start(self, context=None) -> "BagRecorder":
        """Open the bag and record in a thread of its own. Every writer call (open, add_connection,
        write, close) happens in that thread: sqlite3 connections may not change threads."""
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        self.node = Node(NODE_NAME, context=context)
        self._subs = {}
        self._executor = SingleThreadedExecutor(context=context)
        self._executor.add_node(self.node)
        self._stop = threading.Event()
        self._started = threading.Event()
        self._error = None
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()
        self._started.wait(10.0)
        if self._error is not None:
            raise self._error
        return self

    def _loop(self) -> None:
        try:
            self.writer.open()
            self._open = True
            self._discover()
        except Exception as exc:  # noqa: BLE001 - reported by start()
            self._error = exc
            self._started.set()
            return
        self._started.set()
        next_discovery = time.monotonic() + self.discovery_period
        try:
            while not self._stop.is_set():
                self._executor.spin_once(timeout_sec=0.02)
                if time.monotonic() >= next_discovery:
                    self._discover()
                    next_discovery = time.monotonic() + self.discovery_period
            # record what is already queued (callbacks run one per spin_once) until idle, then
            # close in this thread; what arrives after the stop is not recorded (the middleware's
            # receive time says which), and the deadline bounds a queue that is still filling
            self._cut_ns = time.time_ns()
            end, idle, seen = time.monotonic() + DRAIN_DEADLINE_S, 0, -1
            while idle < DRAIN_IDLE_ROUNDS and time.monotonic() < end:
                self._executor.spin_once(timeout_sec=0.01)
                total = sum(self.counts.values())
                idle = idle + 1 if total == seen else 0
                seen = total
        finally:
            with self._lock:
                if self._open:
                    self.writer.close()
                    self._open = False

    def release(self) -> None:
        """Subscribe to the deferred topics too (at the next discovery tick)."""
        self.deferred = set()

    def stop(self) -> dict[str, int]:
        if self.node is not None:
            self._stop.set()
            self._thread.join(timeout=10.0)
            self._executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
            self.node = None
        return dict(self.counts)

    # ---------------------------------------------------------------- internals
    def _discover(self) -> None:
        for topic, types in self.node.get_topic_names_and_types():
            if (topic in self._subs or topic in self.exclude or topic in self.deferred
                    or (self.topics is not None and topic not in self.topics)):
                continue
            # QoS is fixed at subscription: with only subscribers in the graph yet, the publisher's
            # (e.g. best effort) is unknown, so wait for one (re-checked at every poll)
            infos = self.node.get_publishers_info_by_topic(topic)
            if not types or not infos:
                continue
            type_name = types[0]
            try:
                cls = message_class(type_name)
                register_type(self.store, type_name)
            except Exception as exc:  # an unknown type must not stop the recording
                self.node.get_logger().warning(f"not recording {topic}: type {type_name}: {exc}")
                self._subs[topic] = None
                continue
            qos = self.qos_for(infos)
            with self._lock:
                self._conns[topic] = self.writer.add_connection(topic, type_name, typestore=self.store)
                self.counts[topic] = 0
            self._subs[topic] = self.node.create_subscription(
                cls, topic, lambda data, info, t=topic: self._on_message(t, data, info), qos, raw=True)

    @staticmethod
    def qos_for(infos):
        """A subscription every one of these publishers matches: reliable / transient local only if
        all of them offer it (a reader asking for more than a writer offers gets nothing from it)."""
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
        latched = all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
        return QoSProfile(depth=1000,
                          reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)

    def _on_message(self, topic: str, data: bytes, info=None) -> None:
        received = (info or {}).get("received_timestamp") or 0       # rmw's receive time [ns, system clock]
        with self._lock:
            if not self._open or (self._cut_ns is not None and received > self._cut_ns):
                return
            # the receive time, as rosbag2 stamps (a message drained after a stop is not stamped late)
            self.writer.write(self._conns[topic], received or time.time_ns(), data)
            self.counts[topic] += 1


def read_bag(path: "str | Path"):
    """Yield (topic, type name, timestamp ns, deserialized message) from a bag written here."""
    from rosbags.rosbag2 import Reader
    d = bag_dir_for(path)
    store = make_typestore()
    with Reader(d) as reader:
        for conn in reader.connections:
            if conn.msgtype not in store.fielddefs:
                register_type(store, conn.msgtype)
        for conn, ts, raw in reader.messages():
            yield conn.topic, conn.msgtype, ts, store.deserialize_cdr(raw, conn.msgtype)
