"""`serial_bridge`: the real robot on the same topics as sim_node.

    ros2 run nermo_sim serial_bridge --ros-args -p port:=/dev/ttyUSB0 -p baud:=460800

Publishes nermo_topics.IMU (sensor_msgs/Imu, REP 145, raw GY-521 counts converted with
the datasheet scales), nermo_topics.JOINT_STATES and nermo_topics.DIAGNOSTICS (1 Hz);
subscribes nermo_topics.SERVO_COMMANDS and sends servo command frames. Protocol:
docs/serial-protocol.md.

Parameters (a wrong type or value: one line, exit 2): port (default /tmp/nermo_robot, the
robot_emulator's link), baud (460800), reconnect_min_s / reconnect_max_s (0.1 / 2.0, the
back-off between tries to open the port), imu_stale_s (0.1: no IMU frame for this long is a
WARN on /diagnostics), standing_repeat_hz (20: the standing pose's rate after a reconnect,
until commands come), publish_clock (false; true: /clock from the robot's frame stamps),
wait_for_nodes (publish nothing and send no standing pose until these nodes listen and every
listed subscription is matched; default none), wait_timeout (30 s).

Threads: a reader thread owns the port (open, read, decode, publish, reconnect with
exponential back-off); the executor runs the command subscription, a 20 Hz link timer
(start gate, handshake, standing pose after a reconnect, heartbeat, stale-IMU watchdog) and the
1 Hz diagnostics. Port writes are serialised by a lock.
"""
from __future__ import annotations

import math
import sys
import threading
import time

import rclpy
import serial
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import Imu, JointState

import nermo_topics
from nermo_topics.log_once import LogOnce
from nermo_topics.params import param, warn_unknown_parameters
from nermo_topics.shutdown import spin_then_close
from nermo_topics.startup import help_asked, init_rclpy
from nermo_sim.robot import load_description
from nermo_sim.serial import protocol as P
from nermo_sim.serial.bridge_core import CommandFilter, SensorClock, imu_covariances, imu_to_si, waiting_message
from nermo_sim.start_gate import StartGate, parse_node_names


class SerialBridge(Node):
    def __init__(self, **kwargs):
        super().__init__("serial_bridge", **kwargs)
        self.port_name = self.declare_parameter("port", "/tmp/nermo_robot").value
        self.baud = int(self._positive("baud", 460800, whole=True))
        self.backoff_min = self._positive("reconnect_min_s", 0.1)
        self.backoff_max = self._positive("reconnect_max_s", 2.0)
        if self.backoff_max < self.backoff_min:
            raise SystemExit(f"serial_bridge: error: reconnect_max_s ({self.backoff_max}) must be >= reconnect_min_s "
                             f"({self.backoff_min})")
        self.stale_s = self._positive("imu_stale_s", 0.1)
        self.standing_hz = self._positive("standing_repeat_hz", 20.0)
        # publish_clock: the robot's sensor clock is the stack's clock (/clock from the frame
        # timestamps, stamps = sensor time); how `./nermo up --via-bridge` drives time
        self.publish_clock = bool(self.declare_parameter("publish_clock", False).value)
        # wait_for_nodes: publish nothing (IMU, joints, /clock) and send no standing pose until these
        # nodes subscribe to our outputs and every listed subscription is matched. A lockstep robot
        # (robot_emulator --lockstep) steps only on command frames, so this holds the stack's clock
        # until everyone listens (as sim_node does); a paced or real robot streams from power-on, so
        # its frames are dropped (counted) until then: published, a decoder matched on /clock before
        # perception on the IMU would start a stride whose first samples perception never got.
        self.wait_for_nodes = parse_node_names(self.declare_parameter("wait_for_nodes", [""]).value)
        try:
            self.wait_timeout = param(self, "wait_timeout", 30.0)
        except ValueError as exc:
            raise SystemExit(f"serial_bridge: error: {exc}")
        if not self.wait_timeout >= 0:
            raise SystemExit(f"serial_bridge: error: parameter wait_timeout must be >= 0 seconds, got {self.wait_timeout}")
        self.unknown_parameters = warn_unknown_parameters(self)

        d = load_description()
        self.names = list(d.joint_names)
        self.names_crc = P.joint_names_crc(self.names)
        self.frame_id = nermo_topics.IMU_FRAME      # the frame sim_node stamps too
        self.gyro_var, self.accel_var = imu_covariances()
        self.commands = CommandFilter(d)
        self.decoder = P.StreamDecoder()
        self.writer = P.FrameWriter()
        self.clock_est = SensorClock()

        qos = QoSProfile(depth=100)
        self.imu_pub = self.create_publisher(Imu, nermo_topics.IMU, qos)
        self.joint_pub = self.create_publisher(JointState, nermo_topics.JOINT_STATES, qos)
        self.diag_pub = self.create_publisher(DiagnosticArray, nermo_topics.DIAGNOSTICS, 10)
        self.create_subscription(JointState, nermo_topics.SERVO_COMMANDS, self._on_command, qos)
        if self.publish_clock:
            from rosgraph_msgs.msg import Clock
            self._Clock = Clock
            self.clock_pub = self.create_publisher(Clock, nermo_topics.CLOCK, qos)

        outputs = (self.imu_pub, self.joint_pub) + ((self.clock_pub,) if self.publish_clock else ())
        self.gate = StartGate(self, outputs, self.wait_for_nodes, timeout=self.wait_timeout) \
            if self.wait_for_nodes else None
        self._lock = threading.Lock()          # guards the port and the link state below
        self._ser: serial.Serial | None = None
        self.connected = False
        self.handshake_ok = False
        self.handshake_error = ""
        self.robot_hello: P.Hello | None = None
        self.awaiting_fresh = True             # send the standing pose until a command arrives
        self.connects = 0
        self.reconnects = 0
        self.disconnects = 0
        self.open_failures = 0
        self.last_open_error = ""
        self.tx_frames = 0
        self.tx_errors = 0
        self.commands_sent = 0
        self.commands_not_sent = 0             # arrived while the link was down / not handshaken
        self.standing_sent = 0
        self.last_imu_rx = None
        self.stale = True
        self.stale_events = 0
        self.imu_published = 0
        self.joints_published = 0
        self.joint_count_mismatch = 0
        self.frames_held = 0                   # IMU / joint frames dropped while the start gate was closed
        self._imu_count_at_diag = 0
        self._diag_t = time.monotonic()
        self._last_hello_tx = 0.0
        self._last_standing_tx = 0.0
        self._log_once = LogOnce(self.get_logger(), " (logged once; counted on /diagnostics)")

        self._running = True
        self._reader = threading.Thread(target=self._reader_loop, name="serial_reader", daemon=True)
        self._reader.start()
        self.create_timer(0.05, self._link_timer)
        self.create_timer(1.0, self._publish_diagnostics)
        self.get_logger().info(f"serial bridge on {self.port_name} at {self.baud} baud, protocol "
                               f"v{P.VERSION_MAJOR}.{P.VERSION_MINOR}, {len(self.names)} joints")

    def _positive(self, name, default, whole=False):
        """A number > 0 (an integer is taken where a float is declared: `-p imu_stale_s:=1`)."""
        value = self.declare_parameter(name, default, ParameterDescriptor(dynamic_typing=True)).value
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0 \
                or (whole and value != int(value)):
            raise SystemExit(f"serial_bridge: error: parameter {name} must be a {'whole ' if whole else ''}number > 0, "
                             f"got {value!r}")
        return float(value)

    # ---------------------------------------------------------------- port
    def _open(self) -> bool:
        ser = None
        try:
            ser = serial.Serial(self.port_name, self.baud, timeout=0.02, write_timeout=0.05)
            ser.reset_input_buffer()           # bytes from before we were listening are stale
        except Exception as exc:  # noqa: BLE001 - SerialException, OSError, ValueError, or termios.error from the
            # flush of a port that vanished just after opening (not an OSError): each is retried, never the end of
            # the reader thread, and a port that opened is closed again (no fd leaks per retry)
            if ser is not None:
                try:
                    ser.close()
                except Exception:  # noqa: BLE001 - it is gone either way
                    pass
            self.open_failures += 1
            self.last_open_error = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            return False
        with self._lock:
            self._ser = ser
            self.connected = True
            self.handshake_ok = False
            self.handshake_error = ""          # the last link's; this one's comes with its robot's HELLO
            self.robot_hello = None
            self.awaiting_fresh = True
            self.decoder.reset()
            self.clock_est.reset()
            if self.connects:
                self.reconnects += 1
            self.connects += 1
        self.get_logger().info(f"connected to {self.port_name}"
                               + (f" (reconnect {self.reconnects})" if self.reconnects else ""))
        self._send_hello()
        return True

    def _drop_link(self, why: str) -> None:
        with self._lock:
            ser, self._ser = self._ser, None
            was = self.connected
            self.connected = False
            self.handshake_ok = False
            self.awaiting_fresh = True
            self.decoder.finish()
        if ser is not None:
            try:
                ser.close()
            except Exception:  # noqa: BLE001 - a vanished port may fail to close; it is gone either way
                pass
        if was and self._running:
            self.disconnects += 1
            self.get_logger().warning(f"lost {self.port_name}: {why}; reconnecting with back-off")

    def _write(self, ftype: int, payload) -> bool:
        """Frame and send under the lock: the reader thread (HELLO on connect) and the executor
        (commands, heartbeat) share the sequence number."""
        with self._lock:
            ser = self._ser
            if ser is None:
                return False
            try:
                ser.write(self.writer.frame(ftype, payload))
                self.tx_frames += 1
                return True
            except (serial.SerialException, OSError) as exc:
                self.tx_errors += 1
                err = exc
        self._drop_link(f"write failed: {err}")
        return False

    def _send_hello(self) -> None:
        self._last_hello_tx = time.monotonic()
        self._write(P.HELLO, P.Hello(role=P.ROLE_HOST, joint_count=len(self.names), names_crc=self.names_crc))

    def _reader_loop(self) -> None:
        backoff = self.backoff_min
        while self._running:
            if self._ser is None:
                if self._open():
                    backoff = self.backoff_min
                else:
                    self._log_once("open:" + self.last_open_error,
                                   f"cannot open {self.port_name}: {self.last_open_error}; retrying "
                                   f"every {self.backoff_min}..{self.backoff_max} s")
                    time.sleep(backoff)
                    backoff = min(backoff * 2.0, self.backoff_max)
                    continue
            ser = self._ser
            try:
                data = ser.read(max(1, ser.in_waiting))
            except (serial.SerialException, OSError, TypeError, AttributeError) as exc:
                self._drop_link(f"read failed: {exc}")
                continue
            if not data:
                continue
            now = self.get_clock().now().nanoseconds * 1e-9
            with self._lock:
                frames = self.decoder.feed(data)
            for f in frames:
                try:
                    self._handle_frame(f, now)
                except Exception as exc:  # noqa: BLE001 - a node never dies on a bad frame
                    if not self.context.ok():       # Ctrl-C shut rclpy down under this thread: stopping,
                        return                      # not a bad frame (its publishers are gone)
                    self._log_once(f"frame:{type(exc).__name__}", f"frame {P.TYPE_NAMES.get(f.type)} failed: {exc}")

    # ---------------------------------------------------------------- robot -> host
    def _handle_frame(self, f: P.Frame, now: float) -> None:
        if f.type in (P.IMU, P.JOINT_POSITIONS) and not self.streaming:
            if f.type == P.IMU:
                self.last_imu_rx = time.monotonic()     # the link is alive; nobody is listening yet
            self.frames_held += 1
            return
        if f.type == P.IMU:
            self.last_imu_rx = time.monotonic()
            stamp = self._stamp(f.payload.timestamp_us, now)
            gyro, accel, _sat = imu_to_si(f.payload)
            m = Imu()
            m.header.stamp = _to_time(stamp)
            m.header.frame_id = self.frame_id
            m.orientation_covariance[0] = -1.0
            m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = gyro
            m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = accel
            for i in range(3):
                m.angular_velocity_covariance[4 * i] = self.gyro_var[i]
                m.linear_acceleration_covariance[4 * i] = self.accel_var[i]
            self.imu_pub.publish(m)
            self.imu_published += 1
        elif f.type == P.JOINT_POSITIONS:
            pos = f.payload.positions
            if len(pos) != len(self.names):
                self.joint_count_mismatch += 1
                self._log_once("jointcount", f"robot sent {len(pos)} joint positions, the description has {len(self.names)}")
                return
            m = JointState()
            m.header.stamp = _to_time(self._stamp(f.payload.timestamp_us, now))
            m.name = self.names
            m.position = [P.centideg_to_rad(v) for v in pos]
            self.joint_pub.publish(m)
            self.joints_published += 1
        elif f.type == P.HELLO:
            self._on_robot_hello(f.payload)

    def _stamp(self, ts_us: int, now: float) -> float:
        if not self.publish_clock:
            return self.clock_est.stamp(ts_us, now)
        # the latest time restarts with the sensor clock: on a (re)connect and a robot restart
        t, later = self.clock_est.clock_time(ts_us)
        if later:                               # IMU and joint frames of a step share one timestamp
            self.clock_pub.publish(self._Clock(clock=_to_time(t)))
        return t

    def _on_robot_hello(self, h: P.Hello) -> None:
        self.robot_hello = h
        err = ""
        if h.role != P.ROLE_ROBOT:
            err = f"peer says it is role {h.role}, expected a robot ({P.ROLE_ROBOT})"
        elif h.major != P.VERSION_MAJOR:
            err = f"robot speaks protocol v{h.major}.{h.minor}, this bridge v{P.VERSION_MAJOR}.x"
        elif h.joint_count != len(self.names) or h.names_crc != self.names_crc:
            err = (f"robot has {h.joint_count} joints (order hash 0x{h.names_crc:04X}), robot.yaml has "
                   f"{len(self.names)} (0x{self.names_crc:04X}): servo commands are not sent")
        self.handshake_error = err
        if err:
            self._log_once("hs:" + err, err, "error")
        elif not self.handshake_ok:
            self.get_logger().info(f"robot hello: protocol v{h.major}.{h.minor}, {h.joint_count} joints, "
                                   f"IMU {h.imu_rate_hz} Hz")
        self.handshake_ok = not err

    # ---------------------------------------------------------------- host -> robot
    def _on_command(self, msg: JointState) -> None:
        if not self.commands.apply(list(msg.name), list(msg.position)):      # sim_node's rule
            self._log_once(f"cmd_{self.commands.last_kind}", f"rejected {self.commands.last_error}")
            return
        if not (self.connected and self.handshake_ok):
            self.commands_not_sent += 1
            return
        self.awaiting_fresh = False
        if self._write(P.SERVO_COMMAND, self.commands.frame_payload()):
            self.commands_sent += 1

    @property
    def streaming(self) -> bool:
        """Whether the robot's frames are published: no start gate, or it has opened."""
        return self.gate is None or self.gate.is_open

    def _poll_start_gate(self) -> None:
        """Until the start gate opens: has every listener matched? (then say so, once)"""
        if self.streaming:
            return
        if self.gate.poll():
            if self.gate.timed_out:
                self.get_logger().warning(f"wait_for_nodes: after {self.wait_timeout:g} s still waiting for "
                                          f"{', '.join(self.gate.missing)}; starting anyway")
            else:
                self.get_logger().info("every listener is matched; publishing the robot's stream and sending the "
                                       f"standing pose ({self.frames_held} frames dropped before)")

    def _link_timer(self) -> None:
        now = time.monotonic()
        self._poll_start_gate()
        if self.connected:
            if not self.handshake_ok and now - self._last_hello_tx > 0.5:
                self._send_hello()
            elif self.handshake_ok and now - self._last_hello_tx >= 0.2:
                self._send_hello()                  # 5 Hz heartbeat: the robot stands after 0.5 s without one
            if self.handshake_ok and self.awaiting_fresh and now - self._last_standing_tx >= 1.0 / self.standing_hz \
                    and self.streaming:
                # after (re)connecting the robot stands until fresh commands arrive
                self._last_standing_tx = now
                self.commands.reset_to_standing()
                if self._write(P.SERVO_COMMAND, self.commands.frame_payload()):
                    self.standing_sent += 1
        stale = self.last_imu_rx is None or now - self.last_imu_rx > self.stale_s
        if stale and not self.stale:
            self.stale_events += 1
            self.stale = True
            self._publish_diagnostics()            # report the transition at once, not at the next 1 Hz tick
        elif not stale:
            self.stale = False

    # ---------------------------------------------------------------- diagnostics
    def _publish_diagnostics(self) -> None:
        now = time.monotonic()
        dt = max(now - self._diag_t, 1e-3)
        imu_rate = (self.imu_published - self._imu_count_at_diag) / dt
        self._diag_t, self._imu_count_at_diag = now, self.imu_published
        age = None if self.last_imu_rx is None else now - self.last_imu_rx

        link = DiagnosticStatus(name="serial_bridge: link", hardware_id=self.port_name)
        if not self.connected:
            link.level, link.message = DiagnosticStatus.ERROR, f"port closed: {self.last_open_error or 'connecting'}"
        elif self.handshake_error:
            link.level, link.message = DiagnosticStatus.ERROR, self.handshake_error
        elif not self.handshake_ok:
            link.level, link.message = DiagnosticStatus.WARN, waiting_message(self.decoder.stats)
        elif self.commands.rejected:           # as sim_node: WARN once a command was rejected
            link.level, link.message = DiagnosticStatus.WARN, (f"connected; {self.commands.rejected} servo commands "
                                                               "rejected (commands_rejected_*)")
        elif not self.streaming:
            link.level, link.message = DiagnosticStatus.OK, ("connected; publishing nothing until every listener "
                                                             "is matched (wait_for_nodes)")
        elif self.awaiting_fresh:
            link.level, link.message = DiagnosticStatus.OK, "connected; robot standing until servo commands arrive"
        else:
            link.level, link.message = DiagnosticStatus.OK, "connected"
        st = self.decoder.stats.as_dict()
        vals = {"connected": self.connected, "handshake_ok": self.handshake_ok, "connects": self.connects,
                "reconnects": self.reconnects, "disconnects": self.disconnects, "open_failures": self.open_failures,
                **{f"rx_{k}": v for k, v in st.items()}, "tx_frames": self.tx_frames, "tx_errors": self.tx_errors,
                "commands_sent": self.commands_sent, "commands_not_sent": self.commands_not_sent,
                "standing_frames_sent": self.standing_sent,
                **{f"commands_{k}": v for k, v in self.commands.counts.items()},
                "joint_count_mismatch": self.joint_count_mismatch, "frames_held_before_start": self.frames_held}
        link.values = [KeyValue(key=k, value=str(v)) for k, v in vals.items()]

        imu = DiagnosticStatus(name="serial_bridge: imu", hardware_id=self.port_name)
        if self.stale:
            imu.level = DiagnosticStatus.WARN if self.connected else DiagnosticStatus.ERROR
            imu.message = ("IMU stream stale: " + ("no frame yet" if age is None else f"no frame for {age * 1e3:.0f} ms")
                           + f" (limit {self.stale_s * 1e3:.0f} ms)")
        else:
            imu.level, imu.message = DiagnosticStatus.OK, f"{imu_rate:.1f} Hz"
        imu.values = [KeyValue(key=k, value=str(v)) for k, v in {
            "stale": self.stale, "stale_events": self.stale_events, "rate_hz": round(imu_rate, 2),
            "last_frame_age_ms": "none" if age is None else round(age * 1e3, 1),
            "imu_published": self.imu_published, "joint_states_published": self.joints_published,
            "sensor_clock_restarts": self.clock_est.restarts}.items()]

        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [link, imu]
        self.diag_pub.publish(arr)

    def destroy_node(self):
        self._running = False
        self._reader.join(timeout=1.0)
        self._drop_link("shutting down")
        return super().destroy_node()


def _to_time(t: float):
    from builtin_interfaces.msg import Time
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def main(argv=None) -> int:
    if help_asked(argv, "serial_bridge", __doc__):
        return 0
    if not init_rclpy(argv if argv is not None else sys.argv, "serial_bridge"):
        return 2
    try:
        node = SerialBridge()
    except (SystemExit, ParameterException) as exc:     # a bad parameter: one line, exit code 2
        print(exc if isinstance(exc, SystemExit) else f"serial_bridge: error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    return spin_then_close(node)


if __name__ == "__main__":
    sys.exit(main())
