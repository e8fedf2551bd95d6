"""The start gate shared by sim_node and serial_bridge: has every listener matched our publishers?

A clock source that starts before its consumers have *matched* its publishers (DDS
discovery) makes them miss the first samples. The ROS graph (who subscribes) and the
match (whose samples reach whom) arrive separately, so the gate asks both: every
subscription the graph lists on our outputs must be matched, and every node we were told
to wait for must be among the subscribers. On the loaded CI machine a perception node that
the graph already listed was matched ~1.5 s of sim time late without this.
"""
from __future__ import annotations

import time


def missing_listeners(node, publishers, wait_for_nodes=(), every_topic: bool = False) -> list[str]:
    """What the gate still waits for (empty: open). every_topic: each publisher needs a subscriber."""
    missing = []
    seen: set[str] = set()
    for pub in publishers:
        listed = node.get_subscriptions_info_by_topic(pub.topic_name)
        seen.update(i.node_name for i in listed)
        matched = pub.get_subscription_count()
        if (matched == 0 and every_topic) or matched < len(listed):
            missing.append(f"{pub.topic_name} ({matched} of {max(1, len(listed))} subscriptions matched)")
    return missing + [f"node {n}" for n in wait_for_nodes if n not in seen]


class StartGate:
    """Polled gate: open once nothing is missing for `hold` seconds, or after `timeout` (then
    `timed_out` is True and `missing` says what never came)."""

    def __init__(self, node, publishers, wait_for_nodes=(), every_topic=False, timeout=30.0, hold=0.3):
        self.node, self.publishers = node, tuple(publishers)
        self.wait_for_nodes = tuple(wait_for_nodes)
        self.every_topic, self.timeout, self.hold = every_topic, timeout, hold
        self.t0 = time.monotonic()
        self._ready_since = None
        self.is_open = False
        self.timed_out = False
        self.missing: list[str] = []

    def poll(self) -> bool:
        if self.is_open:
            return True
        now = time.monotonic()
        self.missing = missing_listeners(self.node, self.publishers, self.wait_for_nodes, self.every_topic)
        if self.missing:
            self._ready_since = None
            if now - self.t0 > self.timeout:
                self.is_open = self.timed_out = True
        else:
            self._ready_since = self._ready_since or now
            self.is_open = now - self._ready_since >= self.hold
        return self.is_open


def parse_node_names(values) -> list[str]:
    """The `wait_for_nodes` parameter: names, '' entries (the declared default) dropped."""
    return [n.strip().lstrip("/") for n in values if n and n.strip()]
