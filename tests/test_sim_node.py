"""sim_node in its own process over DDS: IMU rate against sim time, REP 145 fields,
command rejection/clamping counters, the reset service, and `./nermo up --record`."""
import subprocess
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _start_sim(*params):
    args = [str(ROOT / "nermo"), "run", "nermo_sim", "sim_node", "--ros-args"]
    for p in params:
        args += ["-p", p]
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _stop(proc):
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)
    return proc.stdout.read() if proc.stdout else ""


def _t(stamp):
    return stamp.sec + stamp.nanosec * 1e-9


@pytest.mark.system
def test_imu_arrives_at_100_hz_of_sim_time_and_commands_are_policed(ros_context):
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu, JointState

    import nermo_topics
    from nermo_msgs.srv import ResetSimulation

    qos = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
    node = rclpy.create_node("sim_node_test", context=ros_context)
    imu, clock, diags, js = [], [], [], []
    node.create_subscription(Imu, nermo_topics.IMU, imu.append, qos)
    node.create_subscription(Clock, nermo_topics.CLOCK, clock.append, qos)
    node.create_subscription(JointState, nermo_topics.JOINT_STATES, js.append, qos)
    node.create_subscription(DiagnosticArray, nermo_topics.DIAGNOSTICS, diags.append, 10)
    cmd_pub = node.create_publisher(JointState, nermo_topics.SERVO_COMMANDS, qos)
    reset = node.create_client(ResetSimulation, nermo_topics.RESET_SIMULATION)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    proc = _start_sim("real_time_factor:=2.0", "terrain:=flat", "seed:=1")
    try:
        deadline = time.monotonic() + 30
        while len(imu) < 600 and time.monotonic() < deadline and proc.poll() is None:
            executor.spin_once(timeout_sec=0.05)
        assert len(imu) >= 600, f"only {len(imu)} IMU messages"
        # policing: unknown name, NaN, out of limits
        cmd_pub.publish(JointState(name=["lf_elbow"], position=[0.1]))
        cmd_pub.publish(JointState(name=["lf_hip"], position=[float("nan")]))
        cmd_pub.publish(JointState(name=["lf_knee"], position=[9.0]))
        assert reset.wait_for_service(timeout_sec=10)
        fut = reset.call_async(ResetSimulation.Request(terrain="stairs:step_height=0.02"))
        end = time.monotonic() + 10
        while not fut.done() and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        assert fut.done() and not fut.result().success and "out of range" in fut.result().message
        n_before = len(diags)
        end = time.monotonic() + 10
        seen = {}
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
            if len(diags) > n_before:
                seen = {kv.key: kv.value for kv in diags[-1].status[0].values}
                if seen.get("clamped") == "1" and seen.get("rejected_unknown_name") == "1":
                    break
        # the diagnostics can report the clamp before the servo has moved the knee there: wait for it

        def knee_now():
            return js[-1].position[list(js[-1].name).index("lf_knee")] if js else float("nan")
        end = time.monotonic() + 5
        while not knee_now() > 2.0 and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        knee = knee_now()
    finally:
        out = _stop(proc)
        node.destroy_node()
    # rate against sim time, over the messages received in one run (no gaps, no duplicates)
    stamps = [_t(m.header.stamp) for m in imu[:600]]
    span = stamps[-1] - stamps[0]
    rate = (len(stamps) - 1) / span
    assert rate == pytest.approx(100.0, rel=0.02), f"{rate:.2f} Hz"
    periods = [b - a for a, b in zip(stamps, stamps[1:])]
    assert max(abs(p - 0.01) for p in periods) < 0.002
    assert len(clock) >= 590
    m = imu[-1]
    assert m.header.frame_id == nermo_topics.IMU_FRAME
    assert m.orientation_covariance[0] == -1.0
    assert 0 < m.angular_velocity_covariance[0] < 1e-5 and 0 < m.linear_acceleration_covariance[8] < 1e-3
    assert sum(x.linear_acceleration.z for x in imu[100:300]) / 200 == pytest.approx(9.81, abs=0.4)
    assert seen.get("rejected_unknown_name") == "1" and seen.get("rejected_nonfinite") == "1", seen
    assert seen.get("clamped") == "1" and seen.get("divergences") == "0"
    assert knee > 2.0                                     # clamped to the 2.6 rad limit, and tracked
    assert out.count("unknown joints") == 1


@pytest.mark.system
def test_up_records_every_topic_to_an_mcap_bag(tmp_path):
    bag = tmp_path / "run.mcap"
    r = subprocess.run([str(ROOT / "nermo"), "up", "--nodes", "sim", "--terrain", "ramp:slope_deg=6",
                        "--duration", "2", "--real-time-factor", "0", "--record", str(bag)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    from nermo_cli.bag_recorder import read_bag
    topics, imu_t = {}, []
    for topic, _, _, msg in read_bag(bag):
        topics[topic] = topics.get(topic, 0) + 1
        if topic == "/imu/data_raw":
            imu_t.append(_t(msg.header.stamp))
    assert (tmp_path / "run" / "metadata.yaml").exists()
    for t in ("/clock", "/imu/data_raw", "/joint_states", "/odom/ground_truth", "/diagnostics"):
        assert t in topics
    assert topics["/imu/data_raw"] == 200 and imu_t[0] == pytest.approx(0.01) and imu_t[-1] == pytest.approx(2.0)
    r = subprocess.run([str(ROOT / "nermo"), "up", "--nodes", "sim,teleport", "--duration", "1"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "unknown --nodes entry 'teleport'; choose from sim, perception, policy, decoder" in r.stderr


@pytest.mark.system
def test_clock_waits_for_a_named_late_listener_and_it_gets_the_first_sample(ros_context):
    """wait_for_nodes: a listener that joins 3 s after the sim (another node already subscribed
    to every output, so 'each topic has a subscriber' alone would start the clock) still gets
    the very first IMU sample; a name that never comes delays the start by wait_timeout only."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import Imu, JointState

    import nermo_topics
    qos = QoSProfile(depth=500, reliability=ReliabilityPolicy.RELIABLE)
    early = rclpy.create_node("early_listener", context=ros_context)
    for typ, topic in ((Clock, nermo_topics.CLOCK), (Imu, nermo_topics.IMU), (JointState, nermo_topics.JOINT_STATES),
                       (Odometry, nermo_topics.ODOM_GROUND_TRUTH)):
        early.create_subscription(typ, topic, lambda m: None, qos)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(early)
    proc = _start_sim("real_time_factor:=4.0", "wait_for_nodes:=[late_listener]", "duration:=3.0")
    late, imu = None, []
    try:
        t0 = time.monotonic()
        while time.monotonic() - t0 < 3.0 and proc.poll() is None:
            executor.spin_once(timeout_sec=0.05)
        assert proc.poll() is None, _stop(proc)
        late = rclpy.create_node("late_listener", context=ros_context)
        late.create_subscription(Imu, nermo_topics.IMU, imu.append, qos)
        executor.add_node(late)
        end = time.monotonic() + 60
        while proc.poll() is None and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        for _ in range(20):
            executor.spin_once(timeout_sec=0.05)
    finally:
        out = _stop(proc)
        executor.shutdown(timeout_sec=1.0)
    assert imu, f"late_listener got no IMU sample\n{out}"
    assert abs(_t(imu[0].header.stamp) - 0.01) < 1e-6, f"first IMU sample at {_t(imu[0].header.stamp)} s\n{out}"
    assert len(imu) >= 295, f"{len(imu)} IMU samples of 300\n{out}"

    # a node that never subscribes: the sim says so and starts after wait_timeout
    proc = _start_sim("real_time_factor:=4.0", "wait_for_nodes:=[nobody]", "wait_timeout:=1.0", "duration:=0.5")
    try:
        proc.wait(60)
    finally:
        out = _stop(proc)
    assert proc.returncode == 0 and "still waiting for" in out and "node nobody" in out, out


@pytest.mark.system
def test_lockstep_over_dds_is_the_in_process_simulation_bit_for_bit(tmp_path):
    """`./nermo up --real-time-factor 0` with the decoder: sim_node steps once per servo command
    (lockstep), so the stack of separate processes is the same modules run in one: every
    ground-truth pose of the bag equals Simulation + Decoder stepped here (the first tick holds
    the start targets, as sim_node publishes its first clock after one step)."""
    import json

    import numpy as np

    from nermo_policy import episode_video
    from nermo_policy.decoder import Decoder
    from nermo_policy.decoder_node import resolve_gait
    from nermo_sim.simulation import Simulation
    terrain, bag, summary = "ramp:slope_deg=10", tmp_path / "bag", tmp_path / "summary.json"
    r = subprocess.run([str(ROOT / "nermo"), "up", "--nodes", "sim,decoder", "--terrain", terrain, "--real-time-factor",
                        "0", "--max-strides", "4", "--record", str(bag), "--summary-json", str(summary),
                        "--log-dir", str(tmp_path / "logs")], capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "(lockstep)" in r.stdout
    timing = json.loads(summary.read_text())["timing"]
    assert timing["decoder_tick_ratio"] == 1.0 and timing["stride_period_error_max_s"] < 1e-9, timing
    motion = episode_video.read_bag_motion(bag)
    t_bag, p_bag = motion["odom_t"], motion["position"]
    assert len(t_bag) > 300 and np.allclose(np.diff(t_bag), 0.01)
    sim = Simulation(terrain, seed=0)
    sim.reset(seed=0)
    decoder = Decoder(start_mode="open_loop", gait=resolve_gait("", terrain)[0])
    sim.step(None)
    here = [sim.base_position().copy()]
    for k in range(1, len(t_bag)):
        sim.step(decoder.tick(k * 0.01).targets)
        here.append(sim.base_position().copy())
    assert t_bag[0] == pytest.approx(0.01) and np.array_equal(np.array(here), p_bag)
    assert p_bag[-1][0] - p_bag[0][0] > 0.2                  # it walked
    diag = {}
    from nermo_cli.bag_recorder import read_bag
    for topic, _, _, msg in read_bag(bag):
        if topic == "/diagnostics":
            for s in msg.status:
                if s.name == "nermo_sim: sim_node":
                    diag = {kv.key: kv.value for kv in s.values}
    assert diag["lockstep"] == "True" and diag["lockstep_timeouts"] == "0", diag
