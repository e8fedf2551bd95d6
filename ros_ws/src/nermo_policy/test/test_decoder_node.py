"""decoder_node over DDS: actions in -> servo commands + stride events out; timeouts."""
import math
import time

import numpy as np
import pytest

import rclpy
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from nermo_msgs.msg import FootPolarAction, StrideEvent  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402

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


ROOT = __import__("pathlib").Path(__file__).resolve().parents[4]


def test_stamps_carry_into_the_second():
    from nermo_policy.decoder_node import _stamp
    s = _stamp(2.99999999999998)                        # rounds up to a whole second
    assert (s.sec, s.nanosec) == (3, 0)
    s = _stamp(1.25)
    assert (s.sec, s.nanosec) == (1, 250_000_000)


def test_gait_comes_from_the_policy_as_nermo_up_gives_it(ros_context, monkeypatch):
    """policies/stairs15 was trained with walk_step_surge, the stairs task walks 'walk': with gait ''
    and the policy given (the launch file passes it), the decoder runs the policy's gait, the
    one `./nermo up` gives it; a gait given that differs from it is warned about."""
    from types import SimpleNamespace
    from rclpy.impl.rcutils_logger import RcutilsLogger
    from rclpy.parameter import Parameter
    from nermo_cli.commands import up
    policy, terrain = str(ROOT / "policies" / "stairs15"), "stairs:step_height=0.015"
    args = SimpleNamespace(terrain=terrain, start_mode="center", seed=0, record=False)
    consumers, _ = up.build_specs(args, ["perception", "policy", "decoder"], policy, "")
    up_gait = next(c for c in consumers if c.name == "decoder").params["gait"]
    warnings = []
    monkeypatch.setattr(RcutilsLogger, "warning", lambda self, msg, **kw: warnings.append(msg))
    common = [Parameter("terrain", value=terrain), Parameter("policy", value=policy)]
    node = DecoderNode(context=ros_context, parameter_overrides=common)
    try:
        assert node.gait == node.decoder.gait.name == up_gait == "walk_step_surge" and not warnings
    finally:
        node.destroy_node()
    node = DecoderNode(context=ros_context, parameter_overrides=common + [Parameter("gait", value="walk")])
    try:
        assert node.gait == "walk" and node.trained_gait == "walk_step_surge"
        assert len(warnings) == 1 and "gait walk differs from the gait walk_step_surge" in warnings[0]
    finally:
        node.destroy_node()
    node = DecoderNode(context=ros_context, parameter_overrides=[Parameter("terrain", value=terrain),
                                                                 Parameter("policy", value="open-loop")])
    try:
        assert node.gait == "walk" and node.trained_gait is None      # the baseline: the task's gait
    finally:
        node.destroy_node()


@pytest.mark.parametrize("name, value, match", [
    ("gait", 1, "parameter gait must be a string, got 1"),
    ("policy", 1, "parameter policy must be a string, got 1"),
    ("terrain", 5, "parameter terrain must be a string, got 5"),
    ("start_mode", True, "parameter start_mode must be a string, got True"),
])
def test_a_parameter_of_the_wrong_type_is_one_clear_error(ros_context, name, value, match):
    from rclpy.parameter import Parameter
    with pytest.raises(ValueError, match=match):
        DecoderNode(context=ros_context, parameter_overrides=[Parameter(name, value=value)])


def test_a_policy_that_is_not_there_is_one_clear_error(ros_context, tmp_path):
    """Its gait would otherwise silently be the terrain's."""
    from rclpy.parameter import Parameter
    with pytest.raises(ValueError, match="parameter policy: no policy at"):
        DecoderNode(context=ros_context, parameter_overrides=[Parameter("policy", value=str(tmp_path / "nothing"))])


def test_main_reports_a_bad_parameter_in_one_line_and_exits_2(capsys):
    from nermo_policy.decoder_node import main
    assert main(["decoder_node", "--ros-args", "-p", "gait:=1"]) == 2
    assert main(["decoder_node", "--ros-args", "-p", "gait:=gallop"]) == 2
    assert main(["decoder_node", "--ros-args", "-p", "use_sim_time:=5"]) == 2     # rclpy's own check
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all(line.startswith("decoder_node: error:") for line in err), err
    assert "parameter gait must be a string, got 1" in err[0] and "gallop" in err[1]


def test_on_sim_time_one_command_per_10_ms_of_clock_and_the_timeout_in_strides(ros_context):
    """With use_sim_time the decoder ticks on /clock, not on the wall clock: stepping the clock by
    10 ms at a time gives exactly one servo command per step, stamped with that clock time, stride
    events one period apart, and the stand-after-4-strides timeout at its sim time, however fast
    or slow this machine runs (the wall-clock test above can only bound the rate)."""
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    node = DecoderNode(context=ros_context, parameter_overrides=[Parameter("use_sim_time", value=True)])
    probe = rclpy.create_node("probe_sim_time", context=ros_context)
    servo, strides = [], []
    probe.create_subscription(JointState, nermo_topics.SERVO_COMMANDS, servo.append, 500)
    probe.create_subscription(StrideEvent, nermo_topics.STRIDE, strides.append, 50)
    clock = probe.create_publisher(Clock, nermo_topics.CLOCK, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    act = probe.create_publisher(FootPolarAction, nermo_topics.ACTION, 10)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    ex.add_node(probe)
    t_ns = 5_000_000_000                                    # sim time starts at 5 s

    def publish_clock():
        m = Clock()
        m.clock.sec, m.clock.nanosec = divmod(t_ns, 1_000_000_000)
        clock.publish(m)

    def step(n=1):
        """Advance the clock by n ticks of 10 ms, waiting (wall time) for each tick's command."""
        nonlocal t_ns
        for _ in range(n):
            t_ns += 10_000_000
            before = len(servo)
            publish_clock()
            end = time.monotonic() + 2.0
            while len(servo) == before and time.monotonic() < end:
                ex.spin_once(timeout_sec=0.01)
            assert len(servo) == before + 1, f"no command for the clock at {t_ns * 1e-9:.2f} s"

    def stamp(m):
        return m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
    try:
        end = time.monotonic() + 5.0
        while clock.get_subscription_count() == 0 or act.get_subscription_count() == 0:
            ex.spin_once(timeout_sec=0.01)
            assert time.monotonic() < end, "no discovery"
        publish_clock()
        end = time.monotonic() + 5.0
        while not servo:                                    # the node takes the first clock value and ticks
            ex.spin_once(timeout_sec=0.01)
            assert time.monotonic() < end, "no command for the first clock value"
        for _ in range(5):
            ex.spin_once(timeout_sec=0.01)
        servo.clear()
        step(50)                                            # 0.5 s of sim time, standing
        assert len(servo) == 50 and [stamp(m) for m in servo] == [t_ns - 10_000_000 * k for k in range(49, -1, -1)]
        act.publish(fill_action(FootPolarAction(), PolarAction.uniform(0.015, 0.5, 2.0)))   # 2 Hz: 0.5 s strides
        end = time.monotonic() + 2.0
        while node.decoder.counters.actions_received == 0 and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
        assert node.decoder.counters.actions_received == 1
        strides.clear()
        # the action's frequency starts at the next boundary: the standing clock's (1.25 Hz) first, 0.8 s
        # after the node's first tick at 5.0 s; from there 0.5 s strides. With no action after it, the
        # decoder walks on it for 4 strides and stands at the 4th boundary: 5.8 + 4 x 0.5 = 7.8 s
        flips = []
        for _ in range(300):                                # 3 s of clock with no further action
            was = node.decoder.standing
            step()
            if node.decoder.standing != was:
                flips.append(t_ns)
        starts = [stamp(s) for s in strides]
        assert starts[:6] == [5_800_000_000 + 500_000_000 * k for k in range(6)], starts
        assert all(s.period == pytest.approx(0.5) for s in strides[:6])
        # walking from the first tick after the action came (5.51 s), standing again at the 4th
        # boundary without a new one
        assert flips == [5_510_000_000, 7_800_000_000], flips
        assert node.decoder.counters.timeouts == 1
        pose = standing_pose()
        assert np.allclose(servo[-1].position, [pose[n] for n in servo[-1].name])
    finally:
        ex.shutdown()
        node.destroy_node()
        probe.destroy_node()


def test_a_clock_that_comes_in_bursts_keeps_the_strides_their_length(ros_context):
    """/clock moving 2 or 3 ticks at once (a serial bridge's reads): the ticks in between run in
    the same callback, so the strides start exactly one period apart on the clock, as with a
    clock that moves tick by tick (the timer ran once per message and strides grew ~40 %)."""
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    node = DecoderNode(context=ros_context, parameter_overrides=[Parameter("use_sim_time", value=True),
                                                                 Parameter("start_mode", value="open_loop")])
    probe = rclpy.create_node("probe_burst", context=ros_context)
    servo, strides = [], []
    probe.create_subscription(JointState, nermo_topics.SERVO_COMMANDS, servo.append, 500)
    probe.create_subscription(StrideEvent, nermo_topics.STRIDE, strides.append, 50)
    clock = probe.create_publisher(Clock, nermo_topics.CLOCK, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    ex.add_node(probe)

    def publish_and_wait(t_ns):
        m = Clock()
        m.clock.sec, m.clock.nanosec = divmod(t_ns, 1_000_000_000)
        before = len(servo)
        clock.publish(m)
        end = time.monotonic() + 2.0
        while len(servo) == before and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
        assert len(servo) == before + 1, f"no command for the clock at {t_ns * 1e-9:.2f} s"
    try:
        end = time.monotonic() + 5.0
        while clock.get_subscription_count() == 0:
            ex.spin_once(timeout_sec=0.01)
            assert time.monotonic() < end, "no discovery"
        t_ns = 5_000_000_000
        publish_and_wait(t_ns)                  # the first tick: stride 0 starts at 5.0 s
        for i in range(160):                    # 4 s of clock in steps of 20 and 30 ms
            t_ns += (20_000_000, 30_000_000)[i % 2]
            publish_and_wait(t_ns)
        starts = [s.header.stamp.sec * 1_000_000_000 + s.header.stamp.nanosec for s in strides]
        period = round(strides[0].period * 1e9)
        assert len(starts) >= 4 and period == 800_000_000, (starts, period)    # the open-loop trot, 1.25 Hz
        assert starts == [5_000_000_000 + period * k for k in range(len(starts))], starts
        assert node.ticks_caught_up == 80 * 1 + 80 * 2 and node.clock_gaps == 0
        assert [s.stride_index for s in strides] == list(range(len(strides)))
    finally:
        ex.shutdown()
        node.destroy_node()
        probe.destroy_node()


def test_without_a_clock_the_decoder_and_policy_node_still_report_and_say_why(ros_context):
    """Under use_sim_time with nobody publishing /clock (serial_bridge without publish_clock)
    both nodes were silent, /diagnostics included: their 1 Hz runs on the steady clock now, and
    the decoder says it waits for the clock."""
    from rclpy.parameter import Parameter

    from nermo_policy.policy_node import PolicyNode
    sim_time = Parameter("use_sim_time", value=True)
    decoder = DecoderNode(context=ros_context, parameter_overrides=[sim_time])
    policy = PolicyNode(context=ros_context, parameter_overrides=[sim_time, Parameter("policy", value="open-loop")])
    probe = rclpy.create_node("probe_no_clock", context=ros_context)
    seen = {}
    probe.create_subscription(DiagnosticArray, nermo_topics.DIAGNOSTICS,
                              lambda m: seen.update({s.name: s for s in m.status}), 10)
    ex = SingleThreadedExecutor(context=ros_context)
    for n in (decoder, policy, probe):
        ex.add_node(n)
    try:
        end = time.monotonic() + 6.0
        while len(seen) < 2 and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        assert set(seen) == {"nermo_policy: decoder_node", "nermo_policy: policy_node"}, sorted(seen)
        st = seen["nermo_policy: decoder_node"]
        assert st.level == DiagnosticStatus.WARN and "waiting for the clock" in st.message, st.message
        assert "/clock" in st.message, st.message
    finally:
        ex.shutdown()
        for n in (decoder, policy, probe):
            n.destroy_node()
