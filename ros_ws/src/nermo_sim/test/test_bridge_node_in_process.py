"""serial_bridge in this process on a pseudo-terminal: with publish_clock, /clock follows the
robot's sensor clock through a reconnect, a robot restart after > 36 min and a u32 wrap."""
import os
import time
import tty

import pytest

import rclpy  # noqa: F401  (a pinned requirement: missing is a failure, not a skip)
import serial  # noqa: F401  (a pinned requirement: missing is a failure, not a skip)
from rclpy.parameter import Parameter  # noqa: E402

from nermo_sim.robot import load_description  # noqa: E402
from nermo_sim.serial import protocol as P  # noqa: E402
from nermo_sim.serial.bridge_node import SerialBridge  # noqa: E402

NJ = len(load_description().joint_names)


def _wait(cond, timeout=10.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.01)
    return False


@pytest.fixture
def robot_pty():
    master, slave = os.openpty()
    tty.setraw(slave)
    yield master, os.ttyname(slave)
    os.close(master)
    os.close(slave)


def test_clock_restarts_with_the_robot_after_a_reconnect_and_a_reboot(ros_context, robot_pty):
    master, port = robot_pty
    node = SerialBridge(context=ros_context, parameter_overrides=[Parameter("port", value=port),
                                                                  Parameter("publish_clock", value=True)])
    clock = []
    node.clock_pub.publish = lambda m: clock.append(m.clock.sec + m.clock.nanosec * 1e-9)
    w = P.FrameWriter()

    def send(*ts_us):
        os.write(master, b"".join(w.frame(P.IMU, P.ImuSample(t & 0xFFFFFFFF, (0, 0, 0), (0, 0, 16384)))
                                  for t in ts_us))

    def last_is(t):
        return lambda: bool(clock) and abs(clock[-1] - t) < 1e-9
    try:
        assert _wait(lambda: node.connected)
        send(10_000, 20_000, 1_000_000)
        assert _wait(last_is(1.0)), clock
        node._drop_link("test: the cable is pulled")          # the reader thread opens the port again
        assert _wait(lambda: node.connects == 2 and node.connected)
        send(10_000, 20_000)                                  # the robot's time starts again
        assert _wait(last_is(0.02)), clock
        send(3_000_000_000)                                   # up for 50 min (past 2^31 us)
        assert _wait(last_is(3000.0)), clock
        send(10_000)                                          # rebooted without the link dropping
        assert _wait(last_is(0.01)), clock                    # not 4295 s: a restart, not a wrap
        assert node.clock_est.restarts == 1
        send(2 ** 32 - 10_000, 2 ** 32 + 10_000)              # a real wrap still runs on
        assert _wait(last_is((2 ** 32 + 10_000) * 1e-6)), clock
        # a JOINT_POSITIONS frame with bytes appended (not allowed within a major version) is dropped
        jp = P.encode_payload(P.JOINT_POSITIONS, P.JointPositions(30_000, (0,) * NJ)) + b"\x01\x00"
        os.write(master, P.encode_frame(P.JOINT_POSITIONS, w.seq, jp, version=0x11))
        assert _wait(lambda: node.joint_count_mismatch == 1) and node.joints_published == 0
    finally:
        node.destroy_node()


def test_numbers_may_be_integers_and_bad_ones_are_one_line_errors(ros_context, robot_pty, capsys):
    _, port = robot_pty
    node = SerialBridge(context=ros_context, parameter_overrides=[Parameter("port", value=port),
                                                                  Parameter("imu_stale_s", value=1),
                                                                  Parameter("reconnect_max_s", value=3)])
    try:
        assert node.stale_s == 1.0 and node.backoff_max == 3.0
        import nermo_topics
        assert node.frame_id == nermo_topics.IMU_FRAME
    finally:
        node.destroy_node()
    for name, value, says in [("imu_stale_s", -0.1, "imu_stale_s must be a number > 0"),
                              ("standing_repeat_hz", "fast", "standing_repeat_hz must be a number > 0"),
                              ("baud", 9600.5, "baud must be a whole number > 0"),
                              ("reconnect_min_s", 5.0, r"reconnect_max_s \(2.0\) must be >= reconnect_min_s"),
                              ("wait_timeout", "abc", "parameter wait_timeout must be a finite number, got 'abc'")]:
        with pytest.raises(SystemExit, match="^serial_bridge: error: .*" + says):
            SerialBridge(context=ros_context, parameter_overrides=[Parameter("port", value=port),
                                                                   Parameter(name, value=value)])
    from nermo_sim.serial.bridge_node import main
    assert main(["serial_bridge", "--ros-args", "-p", f"port:={port}", "-p", "publish_clock:=3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("serial_bridge: error: "), err


def test_a_port_whose_flush_fails_is_closed_and_retried_and_a_new_link_forgets_the_old_handshake(
        ros_context, robot_pty, monkeypatch):
    """A port that vanishes between open and flush raises termios.error (not an OSError): the
    bridge closes it and retries (before: the error ended its reader thread, and the bridge never
    connected again). After a reconnect the last robot's handshake error is gone until this
    robot's HELLO says otherwise (before: /diagnostics kept the old ERROR)."""
    import termios
    master, port = robot_pty
    names = load_description().joint_names
    node = SerialBridge(context=ros_context, parameter_overrides=[Parameter("port", value=port)])
    w = P.FrameWriter()

    def hello(joint_count):
        os.write(master, w.frame(P.HELLO, P.Hello(role=P.ROLE_ROBOT, joint_count=joint_count,
                                                  names_crc=P.joint_names_crc(names), imu_rate_hz=100)))
    flushes, closes = [], []
    real_flush, real_close = serial.Serial.reset_input_buffer, serial.Serial.close

    def flaky_flush(self):
        flushes.append(1)
        if len(flushes) == 1:
            raise termios.error(5, "Input/output error")
        return real_flush(self)

    def counted_close(self):
        closes.append(1)
        return real_close(self)
    try:
        assert _wait(lambda: node.connected)
        hello(NJ - 1)                                         # a robot with another joint count
        assert _wait(lambda: bool(node.handshake_error)) and not node.handshake_ok
        monkeypatch.setattr(serial.Serial, "reset_input_buffer", flaky_flush)
        monkeypatch.setattr(serial.Serial, "close", counted_close)
        failures = node.open_failures
        node._drop_link("test: the cable is pulled")
        assert _wait(lambda: node.connected, timeout=15.0), "the bridge never reconnected"
        assert node.open_failures == failures + 1 and len(flushes) == 2
        assert len(closes) >= 2                               # the dropped link's port and the failed one
        assert node.handshake_error == "" and node.robot_hello is None and not node.handshake_ok
        hello(NJ)
        assert _wait(lambda: node.handshake_ok) and node.handshake_error == ""
    finally:
        node.destroy_node()
