"""Republish rosbag2 bags (mcap or sqlite3): the `ros2 bag play` stand-in. The bag is read by
nermo_perception.bagio.BagReader, the one reader of every bag tool here (video, figures, replay):

    bag = BagReader("out/demo/episode")           # a bag directory, or a bare .mcap file
    for m in bag.messages(): ...                  # BagMessage(topic, msgtype, timestamp ns, raw CDR bytes)
    bag.problems                                  # one line per problem met (truncation, unknown type)

A topic whose message type is not installed is skipped (named in `problems`); the others replay.

    Replayer(bag, context, rate=1.0, topics=None, clock=False).play()

republishes the raw CDR bytes unchanged (bit-identical messages) with the recorded
spacing of the bag timestamps divided by `rate` (rate 0: as fast as possible), and with
`clock=True` publishes /clock from the bag timestamps at every message of the replayed
timeline (the whole bag; with `topics`, only those topics' messages) and stops republishing
a recorded /clock topic, which would contradict it. No CLI code in here.
"""
from __future__ import annotations

import threading
import time

from nermo_perception.bagio import BagError, BagMessage, BagReader  # noqa: F401 (the bag tools' names)


def sleep_unless(stop, seconds: float) -> bool:
    """Sleep up to `seconds`, less once `stop` (a threading.Event) is set; returns whether it is.
    Polls is_set() every 50 ms rather than stop.wait(): a signal handler's stop.set() can
    deadlock on the Event's lock when it interrupts a wait() of the same (main) thread."""
    end = time.monotonic() + seconds
    while not stop.is_set() and (left := end - time.monotonic()) > 0:
        time.sleep(min(left, 0.05))
    return stop.is_set()


def message_class_or_none(type_name: str):
    from nermo_cli.bag_recorder import message_class
    try:
        return message_class(type_name)
    except Exception:  # noqa: BLE001 - not installed / not a message type
        return None


class Replayer:
    def __init__(self, bag: BagReader, context=None, rate: float = 1.0, topics: "list[str] | None" = None,
                 clock: bool = False, exclude: "tuple[str, ...]" = ()):
        from rclpy.node import Node
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock

        import nermo_topics
        if not rate >= 0:
            raise ValueError(f"rate must be >= 0 (0 = as fast as possible), got {rate}")
        self.bag, self.rate, self.clock = bag, float(rate), bool(clock)
        self.node = Node("bag_replayer", context=context)
        want = set(topics) if topics else None
        if want:
            missing = sorted(want - set(bag.topics))
            if missing:
                bag.problems.append(f"topics not in the bag: {', '.join(missing)} (it has {', '.join(sorted(bag.topics))})")
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.publishers, self.skipped = {}, {}
        for topic, msgtype in sorted(bag.topics.items()):
            if (want is not None and topic not in want) or topic in exclude:
                continue
            if clock and topic == nermo_topics.CLOCK:
                continue                     # --clock drives /clock from the bag timestamps instead
            cls = message_class_or_none(msgtype)
            if cls is None:
                self.skipped[topic] = msgtype
                bag.problems.append(f"topic {topic}: unknown message type {msgtype!r} (not installed here); its "
                                    "messages are skipped, the other topics replay")
                continue
            self.publishers[topic] = self.node.create_publisher(cls, topic, qos)
        self.clock_pub = self.node.create_publisher(Clock, nermo_topics.CLOCK, qos) if clock else None
        # the messages played, in bag time: with --clock and no topic list the whole bag (every
        # message ticks /clock), else the replayed topics alone (then the replay starts at the
        # first of them, not at the bag's start; `--topics /clock --clock` ticks at /clock's)
        self.timeline = None if clock and want is None else set(self.publishers) | (
            {nermo_topics.CLOCK} if clock and nermo_topics.CLOCK in want else set())
        self._Clock = Clock
        self.counts: dict[str, int] = {t: 0 for t in self.publishers}

    def without_subscribers(self, topics: "list[str] | None" = None) -> list[str]:
        """The listed replayed topics (default: all, and /clock when it is driven) that have no
        subscriber now."""
        pubs = dict(self.publishers)
        if self.clock_pub is not None:
            pubs[self.clock_pub.topic_name] = self.clock_pub
        return [t for t in (topics or pubs) if t in pubs and pubs[t].get_subscription_count() == 0]

    def wait_for_subscribers(self, timeout: float, topics: "list[str] | None" = None, stop=None) -> bool:
        """Wait until each listed replayed topic (default: all) has a subscriber (or `stop` is set)."""
        stop = stop or threading.Event()
        end = time.monotonic() + timeout
        while self.without_subscribers(topics):
            if time.monotonic() >= end or sleep_unless(stop, 0.05):
                return False
        return True

    def play(self, stop=None) -> dict[str, int]:
        """Replay until the bag ends or `stop` (a threading.Event) is set, within 50 ms also in a long gap."""
        from builtin_interfaces.msg import Time
        stop = stop or threading.Event()
        wall0 = bag0 = None
        for m in self.bag.messages(self.timeline):
            if stop.is_set():
                break
            if wall0 is None:
                wall0, bag0 = time.monotonic(), m.timestamp
            if self.rate > 0:
                delay = wall0 + (m.timestamp - bag0) * 1e-9 / self.rate - time.monotonic()
                if delay > 0 and sleep_unless(stop, delay):
                    break
            if self.clock_pub is not None:
                self.clock_pub.publish(self._Clock(clock=Time(sec=m.timestamp // 1_000_000_000,
                                                              nanosec=m.timestamp % 1_000_000_000)))
            pub = self.publishers.get(m.topic)
            if pub is not None:
                pub.publish(m.data)          # the recorded bytes, unchanged
                self.counts[m.topic] += 1
        return dict(self.counts)

    def close(self, wait_acked_s: float = 0.0) -> None:
        """wait_acked_s > 0: first wait (up to that long) until the reliable subscribers have
        acknowledged every message; destroying the writers at once can lose the last ones."""
        if wait_acked_s > 0:
            from rclpy.duration import Duration
            end = time.monotonic() + wait_acked_s
            for pub in [*self.publishers.values(), *([self.clock_pub] if self.clock_pub else [])]:
                pub.wait_for_all_acked(Duration(nanoseconds=max(0, int((end - time.monotonic()) * 1e9))))
        self.node.destroy_node()
