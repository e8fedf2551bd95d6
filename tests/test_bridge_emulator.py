"""serial_bridge <-> robot_emulator over a real pseudo-terminal, as separate processes.

Both are started with `./nermo run nermo_sim ...`, exactly as a user would; this process
subscribes to the bridge's topics and publishes servo commands.
"""
import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NERMO = str(ROOT / "nermo")


class Procs:
    def __init__(self, tmp_path):
        self.tmp = tmp_path
        self.procs = []

    def emulator(self, name, *args):
        out = open(self.tmp / f"{name}.out", "w")
        p = subprocess.Popen([NERMO, "run", "nermo_sim", "robot_emulator", "--link", str(self.tmp / "robot"),
                              "--log", str(self.tmp / f"{name}.jsonl"), *args],
                             stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
        self.procs.append(p)
        deadline = time.monotonic() + 30
        while not (self.tmp / "robot").is_symlink() or not (self.tmp / f"{name}.out").read_text():
            assert p.poll() is None, f"emulator died: {(self.tmp / f'{name}.out').read_text()}"
            assert time.monotonic() < deadline, "emulator did not create its pty link"
            time.sleep(0.05)
        return p

    def bridge(self, *params):
        out = open(self.tmp / "bridge.out", "w")
        p = subprocess.Popen([NERMO, "run", "nermo_sim", "serial_bridge", "--ros-args",
                              "-p", f"port:={self.tmp / 'robot'}", *(a for q in params for a in ("-p", q))],
                             stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
        self.procs.append(p)
        return p

    def stop(self, p, sig=signal.SIGTERM):
        if p.poll() is None:
            os.killpg(p.pid, sig)
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(5)

    def close(self):
        for p in self.procs:
            self.stop(p)


def read_log(path):
    records = [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]
    return ([r for r in records if r["t"] == "imu"], [r for r in records if r["t"] == "cmd"],
            next(r for r in records if r["t"] == "stats"))


class Probe:
    """The test's own node: the rest of the stack as the bridge sees it."""

    def __init__(self, ctx):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile
        from sensor_msgs.msg import Imu, JointState
        import nermo_topics
        self.node = rclpy.create_node("bridge_test_probe", context=ctx)
        self.imu, self.joints, self.diags = [], [], []
        self.node.create_subscription(Imu, nermo_topics.IMU, lambda m: self.imu.append((time.monotonic(), m)),
                                      QoSProfile(depth=200))
        self.node.create_subscription(JointState, nermo_topics.JOINT_STATES, self.joints.append, QoSProfile(depth=200))
        self.node.create_subscription(DiagnosticArray, nermo_topics.DIAGNOSTICS, self.diags.append, 10)
        self.cmd_pub = self.node.create_publisher(JointState, nermo_topics.SERVO_COMMANDS, 10)
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.node)
        self.JointState = JointState

    def spin(self, seconds, until=None):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.02)
            if until is not None and until():
                return True
        return until is None

    def command(self, pose: dict):
        m = self.JointState()
        m.name = list(pose)
        m.position = [float(v) for v in pose.values()]
        self.cmd_pub.publish(m)

    def diag(self, name):
        """Latest status of that name as (level, message, values dict)."""
        for arr in reversed(self.diags):
            for s in arr.status:
                if s.name == name:
                    return int.from_bytes(s.level, "little") if isinstance(s.level, bytes) else int(s.level), \
                        s.message, {k.key: k.value for k in s.values}
        return None

    def close(self):
        self.node.destroy_node()


@pytest.fixture
def procs(tmp_path):
    p = Procs(tmp_path)
    yield p
    p.close()


def standing():
    from nermo_sim.kinematics import standing_pose
    return standing_pose()


@pytest.mark.system
def test_imu_and_commands_through_the_bridge(procs, ros_context, tmp_path):
    from nermo_sim.serial import protocol as P
    import nermo_topics  # noqa: F401
    emu = procs.emulator("emu", "--seed", "3")
    procs.bridge()
    probe = Probe(ros_context)
    try:
        assert probe.spin(40, lambda: len(probe.imu) >= 50), \
            "no IMU through the bridge: " + (tmp_path / "bridge.out").read_text()
        n0, t0 = len(probe.imu), time.monotonic()
        probe.spin(3.0)
        arrival_rate = (len(probe.imu) - n0) / (time.monotonic() - t0)
        pose = dict(standing())
        pose.update(head_yaw=0.3, tail_yaw=-0.4, spine_flex=0.2)
        for k in range(75):                                   # 1.5 s of commands at 50 Hz
            probe.command(pose)
            probe.spin(0.02)
        probe.command({"head_yaw": 0.3, "no_such_joint": 0.1})      # rejected whole, as sim_node does
        probe.command({"head_yaw": 0.3, "tail_yaw": float("nan")})
        probe.command({"head_yaw": 5.0})                       # beyond the limit: clamped to 0.8
        probe.spin(0.3)
        probe.command(pose)
        probe.spin(1.5)
        procs.stop(emu)
        imu_log, cmd_log, stats = read_log(tmp_path / "emu.jsonl")
    finally:
        probe.close()

    # ~100 Hz, on the sensor's clock and in arrival
    assert 85 <= arrival_rate <= 115, f"IMU arrived at {arrival_rate:.1f} Hz"
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for _, m in probe.imu]
    dts = sorted(b - a for a, b in zip(stamps, stamps[1:]))
    assert all(d > 0 for d in dts), "IMU stamps went backwards"
    assert abs(dts[len(dts) // 2] - 0.01) < 1e-4, f"median stamp spacing {dts[len(dts) // 2]}"

    # REP 145 fields
    m = probe.imu[-1][1]
    assert m.header.frame_id == "imu_link" and m.orientation_covariance[0] == -1.0
    assert m.angular_velocity_covariance[0] > 0 and m.linear_acceleration_covariance[8] > 0

    # every IMU message equals a sample the simulation produced (lossless LSB round trip)
    by_counts = {tuple(s["counts"]): s for s in imu_log}
    matched = 0
    for _, m in probe.imu:
        g = (m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z)
        a = (m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z)
        key = P.gyro_rad_s_to_counts(g)[0] + P.accel_mps2_to_counts(a)[0]
        s = by_counts.get(key)
        assert s is not None, f"IMU message {g} {a} matches no simulated sample"
        for x, y in zip(g + a, s["gyro"] + s["accel"]):
            assert x == pytest.approx(y, rel=1e-12, abs=1e-12)
        matched += 1
    assert matched == len(probe.imu) >= 300
    assert len({tuple(s["counts"]) for s in imu_log}) > 50, "the simulated IMU looks constant"

    # servo commands reached the robot, in centi-degrees of the commanded angles, clamped
    from nermo_sim.robot import load_description
    names = list(load_description().joint_names)
    want = [P.rad_to_centideg(pose[n]) for n in names]
    assert any(c["targets_cdeg"] == want for c in cmd_log), "the commanded pose never reached the emulator"
    head = names.index("head_yaw")
    assert any(c["targets_cdeg"][head] == P.rad_to_centideg(0.8) for c in cmd_log), "an over-limit command was not clamped"
    # and the simulated robot moved its head there
    last = probe.joints[-1]
    assert last.name[head] == "head_yaw" and abs(last.position[head] - 0.3) < 0.05

    level, message, vals = probe.diag("serial_bridge: link")
    assert int(vals["commands_rejected_unknown_name"]) == 1 and int(vals["commands_rejected_not_finite"]) == 1
    assert level == 1 and "2 servo commands rejected" in message, (level, message)     # WARN, as sim_node
    assert int(vals["commands_clamped"]) == 1
    assert int(vals["rx_bad_crc"]) == 0 and int(vals["rx_garbage_bytes"]) == 0


@pytest.mark.system
def test_corrupted_frames_counted_while_imu_flows(procs, ros_context, tmp_path):
    corrupt, truncate, garbage = 0.05, 0.02, 0.02
    emu = procs.emulator("emu", "--seed", "1", "--corrupt-rate", str(corrupt), "--truncate-rate", str(truncate),
                         "--garbage-rate", str(garbage), "--fault-seed", "7")
    procs.bridge()
    probe = Probe(ros_context)
    try:
        assert probe.spin(40, lambda: len(probe.imu) >= 50), "no IMU through the bridge"
        n0, t0 = len(probe.imu), time.monotonic()
        pose = dict(standing())
        pose["head_yaw"] = 0.2
        while time.monotonic() - t0 < 8.0:                    # the stack keeps commanding meanwhile
            probe.command(pose)
            probe.spin(0.02)
        rate = (len(probe.imu) - n0) / (time.monotonic() - t0)
        n_diag = len(probe.diags)
        probe.spin(2.5, lambda: len(probe.diags) > n_diag)
        _, _, vals = probe.diag("serial_bridge: link")
        procs.stop(emu)
        _, cmd_log, stats = read_log(tmp_path / "emu.jsonl")
    finally:
        probe.close()
    ok = int(vals["rx_frames"])
    bad_crc, trunc = int(vals["rx_bad_crc"]), int(vals["rx_truncated"])
    seen = ok + bad_crc + trunc
    print(f"\nbridge counters: frames {ok}, bad_crc {bad_crc}, truncated {trunc}, garbage_bytes "
          f"{vals['rx_garbage_bytes']}, seq_gaps {vals['rx_seq_gaps']}; emulator injected {stats['faults']}; "
          f"IMU {rate:.1f} Hz")
    assert seen > 1500
    # binomial: with ~2000 frames the 3-sigma band is about +-1.5 % at 5 % and +-1 % at 2 %
    assert abs(bad_crc / seen - corrupt) < 0.015, f"bad-CRC rate {bad_crc / seen:.3f}, injected {corrupt}"
    assert abs(trunc / seen - truncate) < 0.01, f"truncated rate {trunc / seen:.3f}, injected {truncate}"
    # every dropped frame shows up as a gap in the robot's sequence numbers, none went unnoticed
    assert abs(int(vals["rx_seq_gaps"]) - (bad_crc + trunc)) <= 2
    # garbage bytes: the injected bursts average 8.5 bytes
    gb = int(vals["rx_garbage_bytes"])
    assert 0.5 * garbage * 8.5 * seen < gb < 1.5 * garbage * 8.5 * seen
    assert int(vals["rx_unknown_version"]) == 0 and int(vals["rx_unknown_type"]) == 0
    # IMU keeps flowing at the surviving fraction of 100 Hz
    assert rate > 100 * (1 - corrupt - truncate) * 0.85
    assert len(cmd_log) > 200 and stats["rx"]["bad_crc"] == 0


@pytest.mark.system
def test_port_vanishing_reconnects_and_stands(procs, ros_context, tmp_path):
    from nermo_sim.robot import load_description
    from nermo_sim.serial import protocol as P
    names = load_description().joint_names
    stand = [P.rad_to_centideg(standing()[n]) for n in names]
    emu = procs.emulator("emu1", "--backend", "static")
    procs.bridge()
    probe = Probe(ros_context)
    try:
        assert probe.spin(40, lambda: len(probe.imu) >= 20), "no IMU through the bridge"
        pose = dict(standing())
        pose["head_yaw"] = 0.5
        for _ in range(10):
            probe.command(pose)
            probe.spin(0.02)
        procs.stop(emu, signal.SIGKILL)                       # the cable is pulled
        t_kill = time.monotonic()

        def stale_reported():
            d = probe.diag("serial_bridge: imu")
            return d is not None and "stale" in d[1] and d[2]["stale"] == "True"
        assert probe.spin(5, stale_reported), "a stale IMU was not reported on /diagnostics"
        assert probe.spin(3, lambda: probe.diag("serial_bridge: link")[0] == 2), "a closed port is not an ERROR"
        assert time.monotonic() - t_kill < 5
        probe.spin(1.0)
        n_before = len(probe.imu)
        procs.emulator("emu2", "--backend", "static")     # plugged back in, same link path
        assert probe.spin(20, lambda: len(probe.imu) > n_before + 20), "IMU did not resume after the port came back"
        assert probe.spin(3, lambda: int(probe.diag("serial_bridge: link")[2]["reconnects"]) >= 1)
        level, _, vals = probe.diag("serial_bridge: link")
        probe.spin(0.5)
        for _ in range(10):                                   # fresh commands
            probe.command(pose)
            probe.spin(0.02)
        probe.spin(0.5)
    finally:
        probe.close()
    procs.close()
    _, cmds, _ = read_log(tmp_path / "emu2.jsonl")
    assert cmds, "the reconnected robot received no command"
    fresh = [P.rad_to_centideg(pose[n]) for n in names]
    first_fresh = next((i for i, c in enumerate(cmds) if c["targets_cdeg"] == fresh), None)
    assert first_fresh is not None, "fresh commands after the reconnect did not arrive"
    assert first_fresh > 0 and all(c["targets_cdeg"] == stand for c in cmds[:first_fresh]), \
        "after reconnecting the bridge must send the standing pose until fresh commands arrive"
    assert vals["connected"] == "True" and level == 0 and int(vals["open_failures"]) >= 1


@pytest.mark.system
def test_lockstep_robot_waits_for_a_named_late_listener(procs, ros_context, tmp_path):
    """wait_for_nodes on the bridge: it sends no standing pose, so a lockstep robot does not
    step, until the named node subscribes and is matched; that node then gets the robot's
    very first IMU sample (sensor time 0.01 s)."""
    emu = procs.emulator("emu", "--seed", "2", "--lockstep")
    procs.bridge("wait_for_nodes:=[bridge_test_probe]", "publish_clock:=true")
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    early = rclpy.create_node("early_listener", context=ros_context)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(early)
    end = time.monotonic() + 4.0                 # the bridge is up and connected meanwhile
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.05)
    probe = Probe(ros_context)
    try:
        assert probe.spin(40, lambda: len(probe.imu) >= 20), \
            "no IMU through the bridge: " + (tmp_path / "bridge.out").read_text()
        procs.stop(emu)
    finally:
        probe.close()
        ex.shutdown(timeout_sec=1.0)
    first = probe.imu[0][1].header.stamp
    assert abs(first.sec + first.nanosec * 1e-9 - 0.01) < 1e-6, \
        f"first IMU at {first.sec + first.nanosec * 1e-9} s: samples were sent before the listener matched"
    assert "every listener is matched" in (tmp_path / "bridge.out").read_text()


@pytest.mark.system
def test_paced_robot_stream_is_held_until_the_named_listener_matches(procs, ros_context, tmp_path):
    """A paced robot streams from power-on; with wait_for_nodes the bridge publishes none of it
    (IMU, joints, /clock) until the named node listens and is matched, so a node that listens
    early (here on IMU and /clock, as a decoder listens on /clock) gets nothing that the named
    one (perception, say) could miss. Then both get the same stream, without a gap."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu
    import nermo_topics
    emu = procs.emulator("emu", "--seed", "4")              # paced, real time
    procs.bridge("wait_for_nodes:=[bridge_test_probe]", "publish_clock:=true")
    early = rclpy.create_node("early_listener", context=ros_context)
    early_imu, early_clock = [], []
    early.create_subscription(Imu, nermo_topics.IMU, early_imu.append, QoSProfile(depth=500))
    early.create_subscription(Clock, nermo_topics.CLOCK, early_clock.append, QoSProfile(depth=500))
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(early)

    def spin_early(seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.02)

    spin_early(4.0)                              # the bridge is connected and the robot streams meanwhile
    held_imu, held_clock = len(early_imu), len(early_clock)
    probe = Probe(ros_context)
    probe.ex.add_node(early)                     # one executor spins both from here on
    try:
        assert probe.spin(40, lambda: len(probe.imu) >= 100 and probe.diag("serial_bridge: link") is not None), \
            "no IMU through the bridge: " + (tmp_path / "bridge.out").read_text()
        procs.stop(emu)
    finally:
        probe.close()
        early.destroy_node()
        ex.shutdown(timeout_sec=1.0)
    log = (tmp_path / "bridge.out").read_text()
    assert (held_imu, held_clock) == (0, 0), \
        f"the bridge published {held_imu} IMU and {held_clock} /clock messages before the named listener matched"
    assert "every listener is matched" in log, log
    _, _, vals = probe.diag("serial_bridge: link")
    assert int(vals["frames_held_before_start"]) > 100, vals       # ~4 s of a 100 Hz IMU + joint stream
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for _, m in probe.imu]
    steps = [round((b - a) / 0.01) for a, b in zip(stamps, stamps[1:])]
    assert stamps[0] > 2.0 and set(steps) == {1}, (stamps[0], sorted(set(steps)))
    assert len(early_imu) > 0 and early_imu[0].header.stamp == probe.imu[0][1].header.stamp, \
        "the early listener and the named one must start on the same sample"
