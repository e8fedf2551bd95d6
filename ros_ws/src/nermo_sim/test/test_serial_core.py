"""Bridge and emulator logic without ROS: command filtering, sensor-clock stamping,
fault injection rates, lockstep determinism, and the emulator on a real pty."""
import math
import random
import subprocess
import sys
import time

import pytest

from nermo_sim.kinematics import standing_pose
from nermo_sim.robot import load_description
from nermo_sim.serial import protocol as P
from nermo_sim.serial.bridge_core import CommandFilter, SensorClock
from nermo_sim.serial.emulator import FaultInjector, RobotEmulator, StaticBackend

NAMES = load_description().joint_names


def test_command_filter_rejects_and_clamps():
    f = CommandFilter()
    assert f.targets == [standing_pose()[n] for n in NAMES]
    assert f.apply(["head_yaw"], [0.2]) and f.targets[NAMES.index("head_yaw")] == 0.2
    # a bad entry rejects the whole message (sim_node's rule): head_yaw keeps 0.2
    assert not f.apply(["head_yaw", "bogus"], [0.5, 1.0])
    assert f.last_kind == "unknown_name" and "bogus" in f.last_error and "lf_hip" in f.last_error  # names what is allowed
    assert not f.apply(["head_yaw", "tail_yaw"], [0.5, float("nan")]) and f.last_kind == "not_finite"
    assert not f.apply(["head_yaw", "head_yaw"], [0.5, 0.6]) and f.last_kind == "duplicate"
    assert not f.apply([], []) and f.last_kind == "malformed"
    assert not f.apply(["lf_knee", "rf_knee"], [0.1]) and f.last_kind == "malformed"
    assert f.targets[NAMES.index("head_yaw")] == 0.2 and f.targets[NAMES.index("tail_yaw")] == 0.0
    assert f.counts == {"messages": 6, "rejected_messages": 3, "rejected_unknown_name": 1,
                        "rejected_not_finite": 1, "clamped": 0} and f.rejected == 5
    assert f.apply(["lf_knee"], [9.0])
    assert f.targets[NAMES.index("lf_knee")] == 2.6 and f.counts["clamped"] == 1
    assert f.frame_payload().targets[NAMES.index("lf_knee")] == P.rad_to_centideg(2.6)


def test_the_bridge_and_sim_node_judge_a_command_by_one_rule():
    """The same verdicts, in the same order of checks, from the one function both nodes call."""
    from nermo_sim.commands import KINDS, command_problem
    cases = {(): "malformed", ("head_yaw",): None, ("head_yaw", "head_yaw"): "duplicate",
             ("nope",): "unknown_name", ("nope", "nope"): "duplicate"}
    for names, want in cases.items():
        got = command_problem(names, [0.1] * len(names), NAMES)
        assert (got and got[0]) == want, (names, got)
    assert command_problem(["head_yaw"], [float("inf")], NAMES)[0] == "not_finite"
    assert command_problem(["head_yaw"], [0.1, 0.2], NAMES)[0] == "malformed"
    assert set(CommandFilter.REJECTED_COUNT) == set(KINDS)
    from nermo_sim.sim_node import SimNode
    assert set(SimNode.REJECTED_COUNT) == set(KINDS)


def test_sensor_clock_removes_jitter_and_follows_drift():
    rng = random.Random(0)
    c = SensorClock()
    host0 = 1000.0
    stamps = []
    for k in range(2000):
        sensor = k * 0.01 * (1 + 50e-6)                   # robot crystal 50 ppm fast
        host = host0 + k * 0.01 + 0.002 + rng.expovariate(1 / 0.003)   # delay >= 2 ms, jittery
        stamps.append(c.stamp(int(round(sensor * 1e6)), host))
    d = [b - a for a, b in zip(stamps, stamps[1:])]
    assert min(d) > 0
    # spacing is the sensor's, not the arrival jitter's (except when the window minimum moves)
    assert sum(abs(x - 0.0100005) < 2e-6 for x in d) > 0.9 * len(d)
    # stamps stay within a few ms of the true sampling time (host0 + k*0.01)
    errs = [s - (host0 + k * 0.01) for k, s in enumerate(stamps)]
    assert max(abs(e) for e in errs[100:]) < 0.005


def test_the_frames_of_one_tick_share_one_stamp_and_the_window_counts_ticks():
    """The JOINT_POSITIONS frame after its tick's IMU frame (same timestamp) gets the IMU's
    stamp (before: 1 us later, so exact-time pairing of /imu/data_raw and /joint_states never
    matched), and it is not a second sample of the offset window: the window is 100 ticks = 1 s
    (before: 50 ticks, every tick counted twice)."""
    c = SensorClock()
    imu, joints = [], []
    for k in range(300):
        ts = 10_000 * (k + 1)
        delay = 0.001 if k == 0 else 0.005          # the first tick came through least delayed
        imu.append(c.stamp(ts, 100.0 + ts * 1e-6 + delay))
        joints.append(c.stamp(ts, 100.0 + ts * 1e-6 + delay + 0.0002))
    assert joints == imu
    # the least delayed tick (k = 0) sets the offset for the next 99 ticks and leaves the window at k = 100
    assert all(s - (100.0 + 10_000 * (k + 1) * 1e-6) == pytest.approx(0.001, abs=1e-9) for k, s in enumerate(imu[:100]))
    assert imu[100] - (100.0 + 1.01) == pytest.approx(0.005, abs=1e-9)


def test_sensor_clock_wrap_and_restart():
    c = SensorClock()
    t0 = 2 ** 32 - 20000
    s1 = c.stamp(t0, 5.0)
    s2 = c.stamp((t0 + 10000) & 0xFFFFFFFF, 5.01)
    s3 = c.stamp((t0 + 30000) & 0xFFFFFFFF, 5.03)           # wrapped
    assert s2 - s1 == pytest.approx(0.01, abs=1e-6) and s3 - s2 == pytest.approx(0.02, abs=1e-6)
    c = SensorClock()
    c.stamp(50_000_000, 55.0)                               # robot up for 50 s
    s4 = c.stamp(10000, 60.0)                               # robot rebooted
    assert c.restarts == 1 and s4 == pytest.approx(60.0)


def test_a_restart_after_more_than_2_31_us_of_uptime_is_a_restart_not_a_wrap():
    """Only a step from the last WRAP_MARGIN_US before 2^32 to the first after 0 is a wrap: a
    robot up for 50 min (past 2^31 us = 35.8 min) that reboots starts its time again from 0."""
    c = SensorClock()
    c.stamp(3_000_000_000, 3000.0)                          # up 50 min
    s1 = c.stamp(10_000, 3001.0)                            # rebooted
    s2 = c.stamp(20_000, 3001.01)
    assert c.restarts == 1 and s1 == pytest.approx(3001.0) and s2 - s1 == pytest.approx(0.01, abs=1e-6)
    assert c.sensor_time(30_000) == pytest.approx(0.03)     # not 4295 s: no wrap was counted
    # the margin: just inside it is a wrap, just outside a restart
    from nermo_sim.serial.bridge_core import WRAP_MARGIN_US
    c = SensorClock()
    c.sensor_time(2 ** 32 - WRAP_MARGIN_US)
    assert c.sensor_time(WRAP_MARGIN_US - 1) == pytest.approx((2 ** 32 + WRAP_MARGIN_US - 1) * 1e-6) and c.restarts == 0
    c = SensorClock()
    c.sensor_time(2 ** 32 - WRAP_MARGIN_US - 1)
    assert c.sensor_time(1000) == pytest.approx(0.001) and c.restarts == 1
    # a small step back (< restart_s) is neither: the time is what the counter says
    c = SensorClock()
    c.sensor_time(5_000_000)
    assert c.sensor_time(4_500_000) == pytest.approx(4.5) and c.restarts == 0


def test_clock_time_is_new_again_after_a_restart_and_after_a_reset():
    """publish_clock: /clock is published for each later sensor time; after a robot restart or
    a reconnect (reset) the time starts again from ~0 and must be published again."""
    c = SensorClock()
    assert c.clock_time(10_000) == (pytest.approx(0.01), True)
    assert c.clock_time(10_000)[1] is False                  # the joint frame of the same step
    assert c.clock_time(3_000_000_000)[1] is True
    assert c.clock_time(20_000) == (pytest.approx(0.02), True) and c.restarts == 1
    c.reset()                                               # the bridge reconnected
    assert c.clock_time(10_000) == (pytest.approx(0.01), True)


def test_fault_injector_rates_and_seed():
    frames = [P.FrameWriter().frame(P.IMU, P.ImuSample(k, (1, 2, 3), (4, 5, 6))) for k in range(1)] * 20000
    inj = FaultInjector(corrupt_rate=0.05, truncate_rate=0.02, garbage_rate=0.03, seed=4)
    data = b"".join(inj.apply(f) for f in frames)
    c = inj.counts
    for key, p in (("corrupted", 0.05), ("truncated", 0.02), ("garbage_bursts", 0.03)):
        assert abs(c[key] / 20000 - p) < 4 * math.sqrt(p * (1 - p) / 20000), (key, c[key])
    dec = P.StreamDecoder()
    dec.feed(data)
    # every damaged frame is dropped and counted once; a truncated frame followed by garbage
    # cannot be told from a bad-CRC one (docs/serial-protocol.md), so the split may shift a little
    assert dec.stats.bad_crc + dec.stats.truncated == c["corrupted"] + c["truncated"]
    assert dec.stats.frames == 20000 - c["corrupted"] - c["truncated"]
    assert abs(dec.stats.truncated - c["truncated"]) <= 0.03 * c["truncated"]
    assert abs(dec.stats.garbage_bytes - c["garbage_bytes"]) <= 0.05 * c["garbage_bytes"]
    again = FaultInjector(corrupt_rate=0.05, truncate_rate=0.02, garbage_rate=0.03, seed=4)
    assert b"".join(again.apply(f) for f in frames) == data
    with pytest.raises(ValueError, match="corrupt_rate"):
        FaultInjector(corrupt_rate=1.5)


def _drive(emu, commands):
    out = bytearray()
    w = P.FrameWriter()
    for t in commands:
        emu.receive(w.frame(P.SERVO_COMMAND, P.ServoCommand(t)), 0.0)
        out += emu.tick()
    return bytes(out)


def test_emulator_replies_hello_and_follows_commands():
    emu = RobotEmulator(StaticBackend())
    w = P.FrameWriter()
    emu.receive(w.frame(P.HELLO, P.Hello(P.ROLE_HOST, len(NAMES), P.joint_names_crc(NAMES))), 0.0)
    got = P.StreamDecoder().feed(emu.flush())
    assert got[0].type == P.HELLO and got[0].payload.role == P.ROLE_ROBOT
    assert got[0].payload.joint_count == 13 and got[0].payload.names_crc == P.joint_names_crc(NAMES)
    target = [P.rad_to_centideg(0.1)] * len(NAMES)
    frames = P.StreamDecoder().feed(_drive(emu, [target] * 100))
    joints = [f.payload for f in frames if f.type == P.JOINT_POSITIONS]
    imu = [f.payload for f in frames if f.type == P.IMU]
    assert len(joints) == len(imu) == 100
    assert [s.timestamp_us for s in imu[:3]] == [10000, 20000, 30000]
    assert all(abs(v - target[0]) <= 1 for v in joints[-1].positions)
    assert imu[0].accel == (0, 0, 16384)
    # the host goes silent: after the timeout the robot stands
    emu.check_host_timeout(10.0)
    assert emu.targets == emu.standing and emu.standing_fallbacks == 1


def test_emulator_counts_a_servo_command_with_appended_bytes_as_bad():
    """SERVO_COMMAND cannot be extended within a major version (docs/serial-protocol.md,
    "Versioning"): appended bytes read as a 14th joint, and the robot drops the frame."""
    emu = RobotEmulator(StaticBackend())
    before = list(emu.targets)
    payload = P.encode_payload(P.SERVO_COMMAND, P.ServoCommand(tuple([0] * len(NAMES)))) + b"\x01\x00"
    emu.receive(P.encode_frame(P.SERVO_COMMAND, 0, payload, version=0x11), 0.0)
    assert emu.bad_commands == 1 and emu.commands == 0 and emu.targets == before


def test_emulator_refuses_a_non_finite_start_in_one_line(capsys):
    from nermo_sim.serial.emulator import main
    assert main(["--start", "nan", "0", "0", "--duration", "1"]) == 2     # (without the check: runs 1 s, exits 0)
    err = capsys.readouterr().err.strip()
    assert err.startswith("robot_emulator: error: start pose must be finite") and "nan" in err and "\n" not in err


def test_lockstep_emulation_is_deterministic():
    from nermo_sim.serial.emulator import SimBackend
    rng = random.Random(9)
    stand = [P.rad_to_centideg(standing_pose()[n]) for n in NAMES]
    cmds = [[v + rng.randint(-300, 300) for v in stand] for _ in range(60)]
    a = _drive(RobotEmulator(SimBackend("flat", seed=5)), cmds)
    b = _drive(RobotEmulator(SimBackend("flat", seed=5)), cmds)
    c = _drive(RobotEmulator(SimBackend("flat", seed=6)), cmds)
    assert a == b and a != c


def _lockstep(emu, chunks):
    """What the emulator's --lockstep loop does with each chunk read from the port."""
    out = bytearray()
    for chunk in chunks:
        for targets in emu.receive(chunk, 0.0):
            out += emu.tick(targets)
    return bytes(out)


def test_lockstep_steps_each_command_of_a_chunk_with_its_own_targets():
    """Commands that pile up in the pty while a step runs are read in one chunk: each still
    steps once with its own targets (before: every step of the chunk used the last one's)."""
    w = P.FrameWriter()
    frames = [w.frame(P.SERVO_COMMAND, P.ServoCommand(tuple([v] * len(NAMES)))) for v in (0, 1000, -500)]
    one_by_one = _lockstep(RobotEmulator(StaticBackend()), frames)
    in_one_chunk = _lockstep(RobotEmulator(StaticBackend()), [b"".join(frames)])
    split_mid_frame = _lockstep(RobotEmulator(StaticBackend()), [frames[0] + frames[1][:5], frames[1][5:] + frames[2]])
    assert in_one_chunk == one_by_one and split_mid_frame == one_by_one
    joints = [f.payload.positions[0] for f in P.StreamDecoder().feed(one_by_one) if f.type == P.JOINT_POSITIONS]
    assert len(joints) == 3 and joints[0] < joints[1] and joints[2] < joints[1]   # it followed each in turn


def test_emulator_process_speaks_on_its_pty(tmp_path):
    """The emulator executable, in lockstep, answers each command frame with IMU + joints, the
    commands of one write stepped one by one with their own targets."""
    import serial
    link = tmp_path / "robot"
    # --lockstep-timeout: no step of its own while this test reads (a loaded machine is slow)
    p = subprocess.Popen([sys.executable, "-m", "nermo_sim.serial.emulator", "--backend", "static", "--lockstep",
                          "--lockstep-timeout", "60", "--link", str(link)], stdout=subprocess.PIPE, text=True)
    try:
        line = p.stdout.readline()
        assert "serial port /dev/pts/" in line and link.is_symlink()
        s = serial.Serial(str(link), 460800, timeout=0.1)
        w = P.FrameWriter()
        dec = P.StreamDecoder()
        commands = [w.frame(P.SERVO_COMMAND, P.ServoCommand(tuple([v] * len(NAMES)))) for v in (0, 1000, -500)]
        s.write(b"".join(commands))
        got = []
        end = time.monotonic() + 10
        while len([f for f in got if f.type == P.IMU]) < 3 and time.monotonic() < end:
            got += dec.feed(s.read(256))
        s.close()
        assert [f.type for f in got].count(P.IMU) == 3 and [f.type for f in got].count(P.JOINT_POSITIONS) == 3
        assert dec.stats.dropped() == 0
        expected = [f.payload for f in P.StreamDecoder().feed(_lockstep(RobotEmulator(StaticBackend()), commands))
                    if f.type == P.JOINT_POSITIONS]
        assert [f.payload for f in got if f.type == P.JOINT_POSITIONS] == expected
    finally:
        p.terminate()
        p.wait(10)
    assert not link.exists()        # the link is removed on a clean exit
