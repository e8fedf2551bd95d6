"""Every node of the stack publishes diagnostic_msgs/DiagnosticArray on /diagnostics: start the
four nodes (`./nermo up`), wait until the clock runs, then expect a status of each node (they
publish at 1 Hz of sim time: listened for until all four are heard, at most 15 s of wall time, so
a machine that runs the sim below real time does not fail the test)."""
import subprocess
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXPECTED = {"sim_node": "nermo_sim: sim_node", "perception_node": "perception_node: stride features",
            "policy_node": "nermo_policy: policy_node", "decoder_node": "nermo_policy: decoder_node"}


@pytest.mark.system
def test_every_node_publishes_diagnostics(ros_context, tmp_path):
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor

    import nermo_topics
    node = rclpy.create_node("diagnostics_test", context=ros_context)
    seen, odom = {}, []
    node.create_subscription(DiagnosticArray, nermo_topics.DIAGNOSTICS,
                             lambda m: [seen.setdefault(s.name, []).append(time.monotonic()) for s in m.status], 50)
    node.create_subscription(Odometry, nermo_topics.ODOM_GROUND_TRUTH, lambda m: odom.append(1), 50)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    up = subprocess.Popen([str(ROOT / "nermo"), "up", "--terrain", "flat", "--duration", "30", "--real-time-factor", "1",
                           "--log-dir", str(tmp_path / "logs")], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        end = time.monotonic() + 90
        while not odom and time.monotonic() < end and up.poll() is None:     # the stack is up and the clock runs
            ex.spin_once(timeout_sec=0.1)
        assert odom, "the stack never started its clock"
        seen.clear()
        t0 = time.monotonic()
        while time.monotonic() - t0 < 15.0 and not all(s in seen for s in EXPECTED.values()):
            ex.spin_once(timeout_sec=0.05)
    finally:
        up.send_signal(2)                                # Ctrl-C: the launcher stops every node cleanly
        out = up.communicate(timeout=60)[0]
        ex.shutdown(timeout_sec=1.0)
    missing = {n: s for n, s in EXPECTED.items() if s not in seen}
    assert not missing, f"no /diagnostics status from {sorted(missing)} in 15 s; heard {sorted(seen)}\n{out}"
    # interrupted: 130; 0 if the episode ended by itself first (slow DDS discovery on a loaded
    # machine can delay our first /odom); a node failure would be 1
    assert up.returncode in (0, 130), out
