"""decoder_node over DDS: actions in -> servo commands + stride events out; timeouts."""
import math
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from nermo_msgs.msg import FootPolarAction, StrideEvent  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402

import nermo_topics  # noqa: E402
from nermo_sim.kinematics import standing_pose  # noqa: E402
from nermo_policy.decoder import PolarAction  # noqa: E402
from nermo_policy.decoder_node import DecoderNode, fill_action  # noqa: E402

pytestmark = pytest.mark.system


def test_actions_in_commands_and_strides_out_then_timeout(ros_context):
    node = DecoderNode(context=ros_context)
    probe = rclpy.create_node("probe", context=ros_context)
    servo, strides, diags = [], [], []
    probe.create_subscription(JointState, nermo_topics.SERVO_COMMANDS, lambda m: servo.append((time.monotonic(), m)), 50)
    probe.create_subscription(StrideEvent, nermo_topics.STRIDE, strides.append, 10)
    probe.create_subscription(DiagnosticArray, nermo_topics.DIAGNOSTICS, diags.append, 10)
    pub = probe.create_publisher(FootPolarAction, nermo_topics.ACTION, 10)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    ex.add_node(probe)

    def spin_for(seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.005)

    try:
        spin_for(0.5)                           # standing (start_mode 'stand') until the first action
        pose = standing_pose()
        assert servo, "no servo commands"
        first = servo[-1][1]
        assert list(first.name) == list(node.joint_names)
        assert np.allclose(first.position, [pose[n] for n in first.name])
        fast = PolarAction.uniform(0.015, 0.5, 2.0)
        bad = fill_action(FootPolarAction(), fast)
        bad.theta = [float("nan")] * 4
        pub.publish(bad)                                    # rejected, counted, node lives on
        for _ in range(3):                                  # one action per stride for 3 strides
            pub.publish(fill_action(FootPolarAction(), fast))
            n0 = len(strides)
            end = time.monotonic() + 2.0
            while len(strides) == n0 and time.monotonic() < end:
                ex.spin_once(timeout_sec=0.005)
        assert node.decoder.counters.actions_rejected == 1
        walking = [np.asarray(m.position) for _, m in servo[-40:]]
        assert np.ptp([q[0] for q in walking]) > 0.3        # the hips swing
        # commands at ~100 Hz
        stamps = [t for t, _ in servo[-60:]]
        rate = (len(stamps) - 1) / (stamps[-1] - stamps[0])
        assert 70 < rate < 130
        # stride events: consecutive, previous_start = the last stamp, period of 2 Hz once it took effect
        s = strides[-1]
        prev = strides[-2]
        t_prev = prev.header.stamp.sec + prev.header.stamp.nanosec * 1e-9
        assert s.stride_index == prev.stride_index + 1
        assert s.previous_start == pytest.approx(t_prev, abs=1e-6)
        assert s.period == pytest.approx(0.5)
        assert np.allclose(s.action.theta, 0.5) and np.allclose(s.action.frequency, 2.0)
        assert math.isnan(strides[0].previous_start) or strides[0].stride_index > 0
        # silence: keeps walking for 2 strides, then stands after 4 (0.5 s each)
        n0 = len(strides)
        spin_for(1.25)
        assert not node.decoder.standing
        spin_for(1.5)
        assert node.decoder.standing and node.decoder.counters.timeouts == 1
        spin_for(0.1)
        assert np.allclose(servo[-1][1].position, [pose[n] for n in servo[-1][1].name])
        assert len(strides) - n0 >= 5                       # the clock keeps running while standing
        assert diags and diags[-1].status[0].level == b'\x01'    # WARN: standing on timeout
        assert {kv.key: kv.value for kv in diags[-1].status[0].values}["actions_rejected"] == "1"
    finally:
        ex.shutdown()
        node.destroy_node()
        probe.destroy_node()


def test_bad_start_mode_is_one_clear_error(ros_context):
    from rclpy.parameter import Parameter
    with pytest.raises(ValueError, match="start_mode must be one of stand, open_loop"):
        DecoderNode(context=ros_context, parameter_overrides=[Parameter("start_mode", value="dance")])
