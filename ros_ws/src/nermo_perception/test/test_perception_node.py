"""perception_node in-process (its own rclpy context, real executors): stride events cut the
windows, features equal the library's, bad input is flagged and counted, never fatal."""
import math
import time

import numpy as np
import pytest

RATE = 100.0


def make_imu(Imu, t, g, a):
    m = Imu()
    m.header.stamp.sec = int(math.floor(t))
    m.header.stamp.nanosec = int(round((t - math.floor(t)) * 1e9))
    m.header.frame_id = "imu_link"
    m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = (float(v) for v in g)
    m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = (float(v) for v in a)
    m.orientation_covariance[0] = -1.0
    return m


class Harness:
    def __init__(self, ctx, overrides=()):
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter
        from rclpy.qos import qos_profile_sensor_data
        from sensor_msgs.msg import Imu
        from diagnostic_msgs.msg import DiagnosticArray
        import nermo_topics
        from nermo_msgs.msg import EnvFeatures, StrideEvent
        from nermo_perception.perception_node import PerceptionNode
        import rclpy
        self.Imu, self.StrideEvent = Imu, StrideEvent
        self.node = PerceptionNode(context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in overrides])
        self.drv = rclpy.create_node("perception_test_driver", context=ctx)
        self.imu_pub = self.drv.create_publisher(Imu, nermo_topics.IMU, qos_profile_sensor_data)
        self.stride_pub = self.drv.create_publisher(StrideEvent, nermo_topics.STRIDE, 10)
        self.features, self.diags = [], []
        self.drv.create_subscription(EnvFeatures, nermo_topics.ENV_FEATURES, self.features.append, 10)
        self.drv.create_subscription(DiagnosticArray, nermo_topics.DIAGNOSTICS, self.diags.append, 10)
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.node)
        self.ex.add_node(self.drv)
        self.spin_until(lambda: self.imu_pub.get_subscription_count() > 0 and self.stride_pub.get_subscription_count() > 0)

    def spin_until(self, cond, timeout=5.0):
        end = time.monotonic() + timeout
        while not cond() and time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.01)
        return cond()

    def imu(self, t, g, a):
        before = self.node.counts["samples"]
        self.imu_pub.publish(make_imu(self.Imu, t, g, a))
        self.spin_until(lambda: self.node.counts["samples"] > before, 1.0)

    def stride(self, index, start, previous_start):
        m = self.StrideEvent()
        m.header.stamp.sec = int(math.floor(start))
        m.header.stamp.nanosec = int(round((start - math.floor(start)) * 1e9))
        m.stride_index = index
        m.period = 1.0
        m.previous_start = float(previous_start)
        self.stride_pub.publish(m)

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()
        self.drv.destroy_node()


def signals(n, t0=50.0, seed=0):
    rng = np.random.default_rng(seed)
    t = t0 + np.arange(n) / RATE
    w = 2 * np.pi * (t - t0)
    g = np.stack([0.5 * np.sin(w + 0.2), 0.3 * np.sin(2 * w), 0.1 * np.sin(3 * w) + 0.02], 1) + rng.normal(0, 0.01, (n, 3))
    a = np.stack([1.2 * np.sin(2 * w) - 0.5, 0.1 * np.sin(w), 9.8 + 0 * w], 1) + rng.normal(0, 0.01, (n, 3))
    return t, g, a


def test_stride_event_cuts_previous_window(ros_context):
    from nermo_perception import features_from_msg, stride_features
    h = Harness(ros_context)
    try:
        t, g, a = signals(230)
        h.stride(0, t[0], 0.0)                    # first stride: nothing ended
        for i in range(101):
            h.imu(t[i], g[i], a[i])
        h.stride(1, t[100], t[0])                 # stride 0 = [t0, t0 + 1 s) ended
        assert h.spin_until(lambda: len(h.features) == 1)
        for i in range(101, 230):
            h.imu(t[i], g[i], a[i])
        h.stride(2, t[200], t[100])
        assert h.spin_until(lambda: len(h.features) == 2)
        f0, f1 = h.features
        assert (f0.stride_index, f1.stride_index) == (0, 1)
        assert f0.valid and f0.invalid_reason == "" and f0.sample_count == 100
        assert f0.stride_period == pytest.approx(1.0, abs=1e-6) and f0.header.frame_id == "imu_link"
        assert f0.header.stamp.sec + f0.header.stamp.nanosec * 1e-9 == pytest.approx(t[100], abs=1e-6)
        expected = stride_features(t, g, a, t[0], t[100]).vector
        assert np.allclose(features_from_msg(f0), expected, atol=1e-6)
        assert np.allclose(features_from_msg(f1), stride_features(t, g, a, t[100], t[200]).vector, atol=1e-6)
        assert h.node.counts["strides_first"] == 1

        def latest():         # the node's 1 Hz timer may have published one before the second stride
            return {kv.key: kv.value for kv in h.diags[-1].status[0].values} if h.diags else {}
        h.node.publish_diagnostics()
        assert h.spin_until(lambda: latest().get("strides_published") == "2"), latest()
        values = latest()
        assert values["samples"] == "230"
        assert float(values["latency_median_ms"]) >= 0
    finally:
        h.close()


def test_bad_input_is_flagged_counted_and_survived(ros_context):
    h = Harness(ros_context)
    try:
        t, g, a = signals(330)
        g[150, 0] = np.nan
        a[250, 0] = 25.0                              # beyond the 2 g full scale
        for i in range(330):
            h.imu(t[i], g[i], a[i])
        h.stride(1, t[200], t[100])                   # NaN inside
        h.stride(2, t[300], t[200])                   # saturated sample inside
        h.stride(3, t[20], t[300])                    # ends before it starts
        h.stride(4, t[30], t[20])                     # 0.1 s: too short
        assert h.spin_until(lambda: len(h.features) == 4)
        reasons = [(m.stride_index, m.valid, m.invalid_reason) for m in h.features]
        assert reasons == [(0, False, "non_finite"), (1, False, "saturated"), (2, False, "bad_window"),
                           (3, False, "too_short")]
        for m in h.features:
            assert m.gyro_x.amplitude_1 == 0.0 and m.accel_x.offset == 0.0
        # a callback that raises is counted, the node keeps going
        h.node.on_imu(None)
        assert h.node.counts["rejected_imu"] == 1
        h.stride(5, t[110], t[10])
        assert h.spin_until(lambda: len(h.features) == 5) and h.features[-1].valid
    finally:
        h.close()


def test_non_finite_stride_times_do_not_block_later_windows(ros_context):
    # a NaN or absurd previous_start is published at once as 'bad_window'; it must not stay at
    # the head of the queue and hold back every stride after it
    h = Harness(ros_context)
    try:
        t, g, a = signals(330)
        for i in range(330):
            h.imu(t[i], g[i], a[i])
        h.stride(1, t[100], math.nan)
        h.stride(2, t[150], -1.7e308)                 # a finite stamp, a span that overflows
        h.stride(3, t[200], t[100])
        h.stride(4, t[300], t[200])
        assert h.spin_until(lambda: len(h.features) == 4)
        got = [(m.stride_index, m.valid, m.invalid_reason) for m in h.features]
        assert got == [(0, False, "bad_window"), (1, False, "bad_window"), (2, True, ""), (3, True, "")]
        assert not any(k.startswith("rejected_") for k in h.node.counts)
    finally:
        h.close()


def test_fixed_stride_period_without_decoder(ros_context):
    """Windows of the fixed length from the first stamp; one IMU stamp 2000 s ahead (a sender on
    another clock) skips the empty windows up to it, counted, instead of cutting them one by one
    in the IMU callback (before: 4000 windows published here; for a wall-clock stamp among
    sim-time ones, ~10^9, the executor blocked for a day)."""
    h = Harness(ros_context, overrides=[("fixed_stride_period", 0.5)])
    try:
        t, g, a = signals(210)
        for i in range(160):
            h.imu(t[i], g[i], a[i])
        assert h.spin_until(lambda: len(h.features) >= 3)
        assert [m.stride_index for m in h.features[:3]] == [0, 1, 2]
        assert all(m.valid and m.sample_count == 50 for m in h.features[:3])
        assert h.features[1].header.stamp.sec + h.features[1].header.stamp.nanosec * 1e-9 == pytest.approx(t[0] + 1.0)
        h.imu(t[0] + 2000.0, g[160], a[160])
        h.spin_until(lambda: False, 0.5)
        skipped = h.node.counts["fixed_windows_skipped"]
        assert 3990 <= skipped <= 4000 and len(h.features) < 10, (skipped, len(h.features))   # 2000 s of 0.5 s windows
        assert h.node.diagnostics_values()["fixed_windows_skipped"] == skipped
        for i in range(161, 210):        # the sender's own clock again: a reset, and the node goes on
            h.imu(t[i], g[i], a[i])
        assert h.node.windower.counts["resets"] == 1
    finally:
        h.close()


def test_parameters_accept_integers_and_refuse_bad_values(ros_context):
    # `-p rate_hz:=100` arrives as an integer; it must work like 100.0
    h = Harness(ros_context, overrides=[("rate_hz", 100), ("fixed_stride_period", 1), ("min_samples", 20.0)])
    try:
        assert h.node.config.rate_hz == 100.0 and h.node.fixed_period == 1.0 and h.node.config.min_samples == 20
    finally:
        h.close()
    from rclpy.parameter import Parameter
    from nermo_perception.perception_node import PerceptionNode
    for name, value, says in [("diagnostics_period", -1.0, "diagnostics_period must be > 0"),
                              ("rate_hz", "fast", "rate_hz must be a finite number"),
                              ("min_samples", 20.5, "min_samples must be a whole number"),
                              ("pending_timeout", -0.1, "pending_timeout must be >= 0"),
                              ("buffer_seconds", 1e12, r"buffer_seconds x rate_hz must be <= 1e\+06 IMU samples")]:
        with pytest.raises(ValueError, match=says):
            PerceptionNode(context=ros_context, parameter_overrides=[Parameter(name, value=value)])


def test_main_reports_a_bad_parameter_in_one_line(capsys):
    from nermo_perception.perception_node import main
    assert main(["perception_node", "--ros-args", "-p", "refine:=3"]) == 2       # a bool given an integer
    assert main(["perception_node", "--ros-args", "-p", "buffer_seconds:=0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("perception_node: error:") for line in err), err
