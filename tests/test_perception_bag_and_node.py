"""Cross-process perception: perception_node as its own process over DDS, and the figures
verb on a synthetic rosbag2 bag read back with our registered nermo_msgs types."""
import math
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_bag_round_trip_and_figures(tmp_path):
    from nermo_perception import bagio
    from nermo_perception.synthetic import gait_imu
    bag = bagio.write_synthetic_bag(tmp_path / "syn", 8.0)
    assert bagio.topics_in(bag) == {"/imu/data_raw": "sensor_msgs/msg/Imu", "/gait/stride": "nermo_msgs/msg/StrideEvent"}
    t, g, a = bagio.read_imu(bag)
    t2, g2, a2 = gait_imu(8.0, seed=0, t0=1.0)
    assert np.allclose(t, t2, atol=1e-9) and np.array_equal(g, g2) and np.array_equal(a, a2)
    ev = bagio.read_strides(bag)
    assert ev[1].tolist() == pytest.approx([1, 1.8, 1.0])
    # every event is written, the one after the last IMU sample too (it ends the last stride)
    assert len(ev) == 11 and ev[-1].tolist() == pytest.approx([10, 9.0, 8.2]) and t[-1] < 9.0
    out = tmp_path / "fig"
    r = subprocess.run([str(ROOT / "nermo"), "figures", "--bag", str(bag), "--out", str(out), "--stride", "2"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert pngs == ["perception_fig3_gyro_y_stride2.png", "perception_fig4_gyro_y.png"]
    assert all((out / p).stat().st_size > 20_000 for p in pngs)
    bad = subprocess.run([str(ROOT / "nermo"), "figures", "--bag", str(bag), "--out", str(out), "--channel", "gyro_q"],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "gyro_x, gyro_y, gyro_z, accel_x" in bad.stderr and len(bad.stderr.splitlines()) == 1
    (tmp_path / "empty").mkdir()
    for not_a_bag in (ROOT / "README.md", tmp_path / "empty", tmp_path / "missing"):
        r = subprocess.run([str(ROOT / "nermo"), "figures", "--bag", str(not_a_bag), "--out", str(out)],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and len(r.stderr.splitlines()) == 1, r.stderr
        assert ("cannot read bag" in r.stderr and "rosbag2 bag directory" in r.stderr) or "no bag at" in r.stderr


@pytest.mark.system
def test_perception_node_process_over_dds(ros_context):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Imu
    import nermo_topics
    from nermo_msgs.msg import EnvFeatures, StrideEvent
    from nermo_perception import features_from_msg, stride_features
    from nermo_perception.synthetic import gait_imu

    proc = subprocess.Popen([str(ROOT / "nermo"), "run", "nermo_perception", "perception_node"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    node = rclpy.create_node("perception_dds_test", context=ros_context)
    got = []
    node.create_subscription(EnvFeatures, nermo_topics.ENV_FEATURES, got.append, 10)
    imu_pub = node.create_publisher(Imu, nermo_topics.IMU, qos_profile_sensor_data)
    stride_pub = node.create_publisher(StrideEvent, nermo_topics.STRIDE, 10)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    try:
        end = time.monotonic() + 20
        while (imu_pub.get_subscription_count() == 0 or stride_pub.get_subscription_count() == 0
               or node.count_publishers(nermo_topics.ENV_FEATURES) == 0) and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        time.sleep(0.5)
        t, g, a = gait_imu(3.0, seed=4, t0=10.0)
        for i in range(t.size):
            m = Imu()
            m.header.stamp.sec = int(math.floor(t[i]))
            m.header.stamp.nanosec = int(round((t[i] % 1) * 1e9))
            m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = (float(v) for v in g[i])
            m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = (float(v) for v in a[i])
            imu_pub.publish(m)
            if i in (80, 160, 240):
                ev = StrideEvent()
                ev.header.stamp.sec = int(math.floor(t[i]))
                ev.header.stamp.nanosec = int(round((t[i] % 1) * 1e9))
                ev.stride_index = i // 80
                ev.previous_start = float(t[i - 80])
                stride_pub.publish(ev)
            ex.spin_once(timeout_sec=0.004)
        end = time.monotonic() + 5
        while len(got) < 3 and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
    finally:
        proc.terminate()
        proc.wait(10)
        node.destroy_node()
    assert [m.stride_index for m in got] == [0, 1, 2]
    for m in got:
        assert m.valid, m.invalid_reason
        t0 = t[m.stride_index * 80]
        ref = stride_features(t, g, a, t0, t0 + 0.8).vector
        # best-effort IMU over DDS may lose a sample: then the window is interpolated
        assert m.sample_count >= 78
        amp = np.r_[0:2, 7:9, 14:16, 21:23]
        assert np.max(np.abs(features_from_msg(m)[amp] - ref[amp])) < 0.01 * (80 - m.sample_count + 1)
