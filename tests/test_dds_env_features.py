"""Two separate processes exchange nermo_msgs/EnvFeatures over real DDS."""
import subprocess
import sys
import textwrap
import time

import pytest

PUBLISHER = textwrap.dedent("""
    import sys, time
    import rclpy
    from nermo_msgs.msg import EnvFeatures
    import nermo_topics
    rclpy.init()
    node = rclpy.create_node("env_features_test_publisher")
    pub = node.create_publisher(EnvFeatures, nermo_topics.ENV_FEATURES, 10)
    end = time.monotonic() + float(sys.argv[1])
    i = 0
    while time.monotonic() < end:
        m = EnvFeatures()
        m.stride_index = i
        m.stride_period = 0.8
        m.valid = True
        m.gyro_x.amplitude_1 = 0.25 * i
        m.accel_x.offset = -9.81
        m.accel_x.frequency_2 = 2.5
        pub.publish(m)
        i += 1
        time.sleep(0.05)
    node.destroy_node()
    rclpy.shutdown()
""")


@pytest.mark.system
def test_env_features_cross_process(ros_context):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from nermo_msgs.msg import EnvFeatures
    import nermo_topics

    received = []
    node = rclpy.create_node("env_features_test_subscriber", context=ros_context)
    node.create_subscription(EnvFeatures, nermo_topics.ENV_FEATURES, received.append, 10)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    publisher = subprocess.Popen([sys.executable, "-c", PUBLISHER, "8"])
    try:
        deadline = time.monotonic() + 15
        while len(received) < 20 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
    finally:
        publisher.terminate()
        publisher.wait(10)
        node.destroy_node()
    assert len(received) >= 20, f"only {len(received)} EnvFeatures arrived from the other process"
    for m in received:
        assert m.valid and m.stride_period == 0.8
        assert m.gyro_x.amplitude_1 == pytest.approx(0.25 * m.stride_index)
        assert m.accel_x.offset == -9.81 and m.accel_x.frequency_2 == 2.5
    indices = [m.stride_index for m in received]
    assert indices == sorted(indices), "messages arrived out of order"
