"""The bag recorder (`./nermo record`, `./nermo up --record`): a topic is subscribed only once it
has a publisher, with QoS that publisher can match, and stop() records everything that is
already queued instead of a fixed number of callbacks."""
import time
from types import SimpleNamespace


def _wait(cond, timeout=20.0):
    end = time.monotonic() + timeout
    while not cond() and time.monotonic() < end:
        time.sleep(0.05)
    return cond()


def test_a_topic_seen_first_with_only_a_subscriber_records_a_later_best_effort_publisher(tmp_path, ros_context):
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    from nermo_cli.bag_recorder import BagRecorder
    node = Node("qos_probe", context=ros_context)
    node.create_subscription(String, "/late_be", lambda m: None, 10)       # the topic exists, no publisher yet
    rec = BagRecorder(tmp_path / "be", topics=["/late_be"]).start(ros_context)
    try:
        assert _wait(lambda: "/late_be" in dict(rec.node.get_topic_names_and_types()))
        time.sleep(0.5)                     # ten discovery polls with the subscriber alone
        pub = node.create_publisher(String, "/late_be", QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        # a RELIABLE recorder subscription (picked before this publisher existed) never matches it
        assert _wait(lambda: pub.get_subscription_count() > 0), "the recorder never matched the best-effort publisher"
        time.sleep(0.3)
        for i in range(10):
            pub.publish(String(data=f"m{i}"))
            time.sleep(0.01)
        time.sleep(0.5)
    finally:
        counts = rec.stop()
        node.destroy_node()
    assert counts["/late_be"] >= 8          # best effort: a loaded machine may drop one or two


def test_qos_asks_only_what_every_publisher_offers():
    from rclpy.qos import DurabilityPolicy as D, QoSProfile, ReliabilityPolicy as R

    from nermo_cli.bag_recorder import BagRecorder

    def pubs(*offers):
        return [SimpleNamespace(qos_profile=QoSProfile(depth=1, reliability=r, durability=d)) for r, d in offers]
    q = BagRecorder.qos_for(pubs((R.RELIABLE, D.TRANSIENT_LOCAL)))
    assert (q.reliability, q.durability) == (R.RELIABLE, D.TRANSIENT_LOCAL)
    # a transient-local reader gets nothing from a volatile writer: one of each -> volatile
    q = BagRecorder.qos_for(pubs((R.RELIABLE, D.TRANSIENT_LOCAL), (R.BEST_EFFORT, D.VOLATILE)))
    assert (q.reliability, q.durability) == (R.BEST_EFFORT, D.VOLATILE)


def test_stop_records_everything_already_queued(tmp_path, ros_context):
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    from nermo_cli.bag_recorder import BagRecorder
    node = Node("burst", context=ros_context)
    topics = [f"/burst{i}" for i in range(3)]
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pubs = [node.create_publisher(String, t, qos) for t in topics]
    rec = BagRecorder(tmp_path / "burst", topics=topics).start(ros_context)
    try:
        assert _wait(lambda: all(p.get_subscription_count() > 0 for p in pubs))
        time.sleep(0.3)
        for k in range(600):
            for p in pubs:
                p.publish(String(data=str(k)))
    finally:
        counts = rec.stop()                 # at once: most of the burst is still queued
        node.destroy_node()
    assert counts == {t: 600 for t in topics}     # it once kept 217 of the 1800


def test_stop_records_nothing_that_arrives_after_it_on_a_live_topic(tmp_path, ros_context):
    """A stack still publishing while the recorder stops: the queue never runs empty, so the drain
    used to go on recording new messages up to its 5 s deadline (`record --duration 6` made a 10 s
    bag). Each message carries its send time; none sent after the stop may be in the bag."""
    import threading

    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    from nermo_cli.bag_recorder import BagRecorder, read_bag
    node = Node("live", context=ros_context)
    pub = node.create_publisher(String, "/live", QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    rec = BagRecorder(tmp_path / "live", topics=["/live"]).start(ros_context)
    done = threading.Event()

    def publish():
        while not done.is_set():
            pub.publish(String(data=str(time.time_ns())))
            time.sleep(0.002)
    sender = threading.Thread(target=publish, daemon=True)
    try:
        assert _wait(lambda: pub.get_subscription_count() > 0)
        sender.start()
        time.sleep(0.5)
    finally:
        asked = time.time_ns()
        counts = rec.stop()
        done.set()
        sender.join(timeout=2.0)
        node.destroy_node()
    sent = [int(m.data) for topic, _, _, m in read_bag(tmp_path / "live")]
    assert counts["/live"] == len(sent) > 50
    assert max(sent) <= asked + 200_000_000, f"recorded {(max(sent) - asked) / 1e9:.2f} s past the stop"   # one spin
