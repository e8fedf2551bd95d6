"""`robot_emulator`: the NeRmo controller board, emulated on a pseudo-terminal.

It speaks the serial protocol (docs/serial-protocol.md) on a pty, backed by the simulator
(nermo_sim.Simulation): servo command frames set the servo targets, every control period
(10 ms) it steps the simulation and sends one IMU frame (GY-521 raw counts) and one
joint-positions frame. No rclpy.

    robot_emulator [--link /tmp/nermo_robot] [--terrain SPEC] [--seed N]
                   [--real-time-factor X | --lockstep]
                   [--corrupt-rate P] [--garbage-rate P] [--truncate-rate P] [--fault-seed N]
                   [--log FILE.jsonl]

Determinism: with --lockstep the simulation advances exactly one control period per servo
command frame received, so the same command sequence and --seed give the same IMU and
joint stream bit for bit, whatever the timing of the link. Paced mode (the default) steps
on the wall clock like the real robot, holding the latest targets.

Safety, as the firmware must do it: when no frame from the host arrived for
--host-timeout seconds (paced mode), the targets fall back to the standing pose.
"""
from __future__ import annotations

import argparse
import errno
import json
import math
import os
import random
import select
import signal
import sys
import time
import tty

from nermo_sim.kinematics import standing_pose
from nermo_sim.robot import load_description
from nermo_sim.serial import protocol as P

CONTROL_DT = 0.01          # [s] 100 Hz, the robot's IMU and control rate


class FaultInjector:
    """Damages outgoing frames at the given rates, reproducibly from a seed.

    Per frame, exclusive: truncate (cut to 2 .. len-1 bytes, so the sync survives) with
    truncate_rate, else flip one bit of one CRC byte with corrupt_rate. Independently, a
    burst of 1..16 garbage bytes (containing no sync and not ending in 0xAA) precedes the
    frame with garbage_rate.
    """

    def __init__(self, corrupt_rate=0.0, garbage_rate=0.0, truncate_rate=0.0, seed=0):
        for name, v in (("corrupt_rate", corrupt_rate), ("garbage_rate", garbage_rate),
                        ("truncate_rate", truncate_rate)):
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"{name} must be within [0, 1], got {v}")
        if corrupt_rate + truncate_rate > 1.0:
            raise ValueError("corrupt_rate + truncate_rate must not exceed 1")
        self.corrupt_rate, self.garbage_rate, self.truncate_rate = corrupt_rate, garbage_rate, truncate_rate
        self.rng = random.Random(seed)
        self.counts = {"frames": 0, "corrupted": 0, "truncated": 0, "garbage_bursts": 0, "garbage_bytes": 0}

    @property
    def active(self) -> bool:
        return bool(self.corrupt_rate or self.garbage_rate or self.truncate_rate)

    def apply(self, frame: bytes) -> bytes:
        c = self.counts
        c["frames"] += 1
        if not self.active:
            return frame
        rng = self.rng
        out = b""
        if rng.random() < self.garbage_rate:
            junk = bytearray(rng.randrange(256) for _ in range(rng.randint(1, 16)))
            for i in range(len(junk) - 1):
                if junk[i] == 0xAA and junk[i + 1] == 0x55:
                    junk[i + 1] = 0x00
            if junk[-1] == 0xAA:
                junk[-1] = 0x00
            out = bytes(junk)
            c["garbage_bursts"] += 1
            c["garbage_bytes"] += len(junk)
        r = rng.random()
        if r < self.truncate_rate:
            frame = frame[:rng.randint(2, len(frame) - 1)]
            c["truncated"] += 1
        elif r < self.truncate_rate + self.corrupt_rate:
            f = bytearray(frame)
            f[len(f) - 1 - rng.randrange(2)] ^= 1 << rng.randrange(8)
            frame = bytes(f)
            c["corrupted"] += 1
        return out + frame


class SimBackend:
    """The physical robot: nermo_sim.Simulation."""

    name = "simulation"

    def __init__(self, terrain: str, seed: int, start=None):
        try:
            from nermo_sim import Simulation
        except ImportError as exc:   # the simulator not built/installed
            raise RuntimeError(f"nermo_sim.Simulation is not available ({exc}); use --backend static") from exc
        self.sim = Simulation(terrain=terrain, seed=seed)
        self.sim.reset(start=tuple(start) if start is not None else None, seed=seed)
        dt = getattr(self.sim, "CONTROL_DT", CONTROL_DT)
        if abs(dt - CONTROL_DT) > 1e-12:
            raise RuntimeError(f"Simulation.CONTROL_DT is {dt}, the robot runs at {CONTROL_DT}")

    def step(self, targets):
        import numpy as np
        res = self.sim.step(np.asarray(targets, dtype=float))
        imu = res.imu
        return tuple(imu.gyro), tuple(imu.accel), bool(getattr(imu, "saturated", False)), \
            tuple(self.sim.joint_positions())


class StaticBackend:
    """A robot standing still on flat ground, for protocol tests without MuJoCo: the IMU reads
    gravity (quantised like the GY-521) and every servo reaches its target with a first-order
    lag (time constant 50 ms)."""

    name = "static"

    def __init__(self, terrain: str = "flat", seed: int = 0):
        self.q = None

    def step(self, targets):
        if self.q is None:
            self.q = list(targets)
        a = 1.0 - math.exp(-CONTROL_DT / 0.05)
        self.q = [q + a * (t - q) for q, t in zip(self.q, targets)]
        gyro = P.gyro_counts_to_rad_s((0, 0, 0))
        accel = P.accel_counts_to_mps2(P.accel_mps2_to_counts((0.0, 0.0, P.STANDARD_GRAVITY))[0])
        return gyro, accel, False, tuple(self.q)


class RobotEmulator:
    """The controller board's logic, without I/O: bytes in -> state; tick() -> bytes out."""

    def __init__(self, backend, faults: FaultInjector | None = None, log=None, host_timeout: float = P.HOST_TIMEOUT_S):
        d = load_description()
        self.names = d.joint_names
        self.limits = [(j.lower, j.upper) for j in d.joints]
        pose = standing_pose(d)
        self.standing = [pose[n] for n in self.names]
        self.targets = list(self.standing)
        self.backend = backend
        self.faults = faults or FaultInjector()
        self.decoder = P.StreamDecoder()
        self.writer = P.FrameWriter()
        self.log = log
        self.host_timeout = host_timeout
        self.steps = 0
        self.commands = 0
        self.bad_commands = 0
        self.standing_fallbacks = 0
        self.last_host_frame = None      # monotonic time of the last host frame
        self.host_hello = None
        self.names_crc = P.joint_names_crc(self.names)
        self.pending = []                # frames (bytes) to send

    # --- host -> robot
    def receive(self, data: bytes, now: float) -> list[list[float]]:
        """Feed bytes from the host; returns the targets of each servo command frame they held,
        in order. self.targets becomes the last one (paced: the newest command wins, as on the
        board); in lockstep each one is stepped with tick(targets), so that two commands read in
        one chunk step as they would have one by one."""
        commands = []
        for f in self.decoder.feed(data):
            self.last_host_frame = now
            if f.type == P.HELLO:
                self.host_hello = f.payload
                self.pending.append(self._frame(P.HELLO, self.hello()))
            elif f.type == P.SERVO_COMMAND:
                t = f.payload.targets
                if len(t) != len(self.names):
                    self.bad_commands += 1
                    continue
                self.targets = [min(max(P.centideg_to_rad(v), lo), hi) for v, (lo, hi) in zip(t, self.limits)]
                commands.append(self.targets)
                self.commands += 1
                if self.log:
                    self.log.write(json.dumps({"t": "cmd", "step": self.steps, "seq": f.seq, "targets_cdeg": list(t)}) + "\n")
        return commands

    def hello(self) -> P.Hello:
        return P.Hello(role=P.ROLE_ROBOT, joint_count=len(self.names), names_crc=self.names_crc,
                       imu_rate_hz=int(round(1.0 / CONTROL_DT)), uptime_ms=int(self.steps * CONTROL_DT * 1000))

    def check_host_timeout(self, now: float) -> None:
        if (self.last_host_frame is not None and now - self.last_host_frame > self.host_timeout
                and self.targets != self.standing):
            self.targets = list(self.standing)
            self.standing_fallbacks += 1

    # --- robot -> host
    def _frame(self, ftype, payload) -> bytes:
        return self.faults.apply(self.writer.frame(ftype, payload))

    def tick(self, targets: list[float] | None = None) -> bytes:
        """One control period: step the robot (towards `targets`, which become self.targets, or
        the current ones), queue an IMU and a joint-positions frame."""
        if targets is not None:
            self.targets = targets
        gyro, accel, saturated, q = self.backend.step(self.targets)
        self.steps += 1
        ts = int(round(self.steps * CONTROL_DT * 1e6)) & 0xFFFFFFFF
        g, gflags = P.gyro_rad_s_to_counts(gyro)
        a, aflags = P.accel_mps2_to_counts(accel)
        seq = self.writer.seq
        self.pending.append(self._frame(P.IMU, P.ImuSample(ts, g, a, gflags | aflags)))
        self.pending.append(self._frame(P.JOINT_POSITIONS,
                                        P.JointPositions(ts, tuple(P.rad_to_centideg(v) for v in q))))
        if self.log:
            self.log.write(json.dumps({"t": "imu", "step": self.steps, "seq": seq, "ts": ts, "gyro": list(gyro),
                                       "accel": list(accel), "counts": list(g + a), "sat": saturated}) + "\n")
        return self.flush()

    def flush(self) -> bytes:
        out = b"".join(self.pending)
        self.pending.clear()
        return out

    def stats(self) -> dict:
        return {"steps": self.steps, "commands": self.commands, "bad_commands": self.bad_commands,
                "standing_fallbacks": self.standing_fallbacks, "tx_seq": self.writer.seq,
                "faults": dict(self.faults.counts), "rx": self.decoder.stats.as_dict()}


class GroundTruthPublisher:
    """/odom/ground_truth of the emulated robot (the same message sim_node publishes: odom ->
    base_link, twist in base_link), stamped with the robot's sensor time. rclpy is imported
    only when this is used."""

    def __init__(self):
        import rclpy
        from nav_msgs.msg import Odometry
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        import nermo_topics
        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, args=[])
        self.node = rclpy.create_node("robot_emulator", context=self.context)
        self.pub = self.node.create_publisher(Odometry, nermo_topics.ODOM_GROUND_TRUTH,
                                              QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
        self.msg = Odometry()
        self.msg.header.frame_id = nermo_topics.ODOM_FRAME
        self.msg.child_frame_id = nermo_topics.BASE_FRAME

    def publish(self, sim, t: float) -> None:
        import numpy as np
        from builtin_interfaces.msg import Time
        ns = int(round(t * 1e9))
        o = self.msg
        o.header.stamp = Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
        p, q = sim.base_position(), sim.base_quaternion()
        o.pose.pose.position.x, o.pose.pose.position.y, o.pose.pose.position.z = (float(v) for v in p)
        o.pose.pose.orientation.w, o.pose.pose.orientation.x = float(q[0]), float(q[1])
        o.pose.pose.orientation.y, o.pose.pose.orientation.z = float(q[2]), float(q[3])
        w, x, y, z = q
        R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
        v = R.T @ sim.base_linear_velocity()
        o.twist.twist.linear.x, o.twist.twist.linear.y, o.twist.twist.linear.z = (float(c) for c in v)
        o.twist.twist.angular.x, o.twist.twist.angular.y, o.twist.twist.angular.z = (
            float(c) for c in sim.base_angular_velocity())
        self.pub.publish(o)

    def close(self) -> None:
        self.node.destroy_node()
        self.context.try_shutdown()


# ---------------------------------------------------------------- the pty process
def _make_link(link: str, target: str) -> None:
    tmp = f"{link}.{os.getpid()}.tmp"
    if os.path.lexists(tmp):
        os.unlink(tmp)
    os.symlink(target, tmp)
    os.replace(tmp, link)          # atomic: a bridge never sees a missing link during a restart


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="robot_emulator", description=__doc__.split("\n\n")[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--link", help="create a symlink to the pty's slave at this path (e.g. /tmp/nermo_robot)")
    p.add_argument("--terrain", default="flat", help="terrain spec for the simulation (default: flat)")
    p.add_argument("--seed", type=int, default=0, help="simulation seed (IMU noise, bias)")
    p.add_argument("--start", type=float, nargs=3, metavar=("X", "Y", "YAW"),
                   help="start pose [m, m, rad] (default: the start zone centre)")
    p.add_argument("--backend", choices=("simulation", "static"), default="simulation",
                   help="simulation: nermo_sim.Simulation (default); static: a robot standing still, no MuJoCo")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--real-time-factor", type=float, default=1.0,
                      help="paced mode: simulated seconds per wall-clock second (default 1.0)")
    mode.add_argument("--lockstep", action="store_true",
                      help="advance one control period per servo command frame (deterministic)")
    p.add_argument("--lockstep-timeout", type=float, default=0.1,
                   help="lockstep: step anyway after this long without a servo command once the host is talking [s] "
                        "(a lost frame must not stall a stack whose clock this robot drives)")
    p.add_argument("--ground-truth", action="store_true",
                   help="also publish the simulation's ground truth on /odom/ground_truth (rclpy; stamps = sensor time), "
                        "the emulator's stand-in for a motion-capture system")
    p.add_argument("--host-timeout", type=float, default=P.HOST_TIMEOUT_S,
                   help="paced mode: fall back to the standing pose after this long without a host frame [s]")
    p.add_argument("--corrupt-rate", type=float, default=0.0, help="fraction of frames with a flipped CRC bit")
    p.add_argument("--garbage-rate", type=float, default=0.0, help="fraction of frames preceded by 1-16 garbage bytes")
    p.add_argument("--truncate-rate", type=float, default=0.0, help="fraction of frames cut short")
    p.add_argument("--fault-seed", type=int, default=0, help="seed of the fault injection")
    p.add_argument("--duration", type=float, default=0.0, help="exit after this many wall-clock seconds (0: run until killed)")
    p.add_argument("--log", help="write a JSON line per IMU sample sent and command received, and the counters at exit")
    return p


def check_args(args) -> str | None:
    """What is wrong with the command line, in words (None: nothing), found before the pty opens."""
    if not args.lockstep and not (math.isfinite(args.real_time_factor) and args.real_time_factor > 0):
        return (f"--real-time-factor must be a finite number > 0, got {args.real_time_factor} "
                "(use --lockstep to step on commands)")
    for option, value in (("--lockstep-timeout", args.lockstep_timeout), ("--host-timeout", args.host_timeout)):
        if not (math.isfinite(value) and value > 0):
            return f"{option} must be a finite number of seconds > 0, got {value}"
    if not (math.isfinite(args.duration) and args.duration >= 0):
        return f"--duration must be a finite number of seconds >= 0 (0: run until stopped), got {args.duration}"
    for option, value in (("--seed", args.seed), ("--fault-seed", args.fault_seed)):
        if value < 0:
            return f"{option} must be >= 0, got {value}"
    if args.ground_truth and args.backend != "simulation":
        return "--ground-truth needs --backend simulation"
    for option, path in (("--link", args.link), ("--log", args.log)):
        if path is not None:
            where = os.path.dirname(os.path.abspath(path))
            if not path or os.path.isdir(path):
                return f"{option} {path!r}: give a file name (the {'symlink' if option == '--link' else 'log'} to create)"
            if not os.path.isdir(where):
                return f"{option} {path}: no directory {where}"
            if not os.access(where, os.W_OK | os.X_OK):
                return f"{option} {path}: the directory {where} may not be written"
    return None


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    problem = check_args(args)
    if problem:
        print(f"robot_emulator: error: {problem}", file=sys.stderr)
        return 2
    try:
        faults = FaultInjector(args.corrupt_rate, args.garbage_rate, args.truncate_rate, args.fault_seed)
        backend = SimBackend(args.terrain, args.seed, args.start) if args.backend == "simulation" else StaticBackend()
        log = open(args.log, "w", buffering=1 << 16) if args.log else None
    except (ValueError, RuntimeError, OSError) as exc:
        print(f"robot_emulator: error: {exc}", file=sys.stderr)
        return 2
    emu = RobotEmulator(backend, faults, log, host_timeout=args.host_timeout)
    truth = GroundTruthPublisher() if args.ground_truth else None

    master, slave = os.openpty()
    tty.setraw(slave)              # no echo, no line discipline: a serial line's behaviour
    os.set_blocking(master, False)
    path = os.ttyname(slave)       # the slave stays open so the master never sees EIO between bridges
    if args.link:
        try:
            _make_link(args.link, path)
        except OSError as exc:            # e.g. the directory went away since check_args
            print(f"robot_emulator: error: --link {args.link}: {exc.strerror or exc}", file=sys.stderr)
            return 2
    print(f"robot_emulator: serial port {path}" + (f" (link {args.link})" if args.link else "")
          + f", backend {backend.name}, " + ("lockstep" if args.lockstep else f"real-time factor {args.real_time_factor}"),
          flush=True)

    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    tx_overflow = 0
    lockstep_timeouts = 0
    last_step = time.monotonic()

    def send(data: bytes) -> None:
        nonlocal tx_overflow
        if not data:
            return
        try:
            n = os.write(master, data)
            if n < len(data):
                tx_overflow += 1
        except OSError as exc:
            if exc.errno not in (errno.EAGAIN, errno.EWOULDBLOCK, errno.EIO):
                raise
            tx_overflow += 1      # nobody reads the port: the robot's UART drops, as a real one would

    period = CONTROL_DT / (args.real_time_factor or 1.0)
    start = time.monotonic()
    t_next = start + period
    overruns = 0
    try:
        while not stop:
            now = time.monotonic()
            if args.duration and now - start > args.duration:
                break
            timeout = 0.05 if args.lockstep else max(0.0, t_next - now)
            r, _, _ = select.select([master], [], [], timeout)
            if r:
                try:
                    data = os.read(master, 4096)
                except OSError as exc:
                    if exc.errno not in (errno.EAGAIN, errno.EIO):
                        raise
                    data = b""
                commands = emu.receive(data, time.monotonic())
                send(emu.flush())
                if args.lockstep:
                    for targets in commands:
                        send(emu.tick(targets))
                        if truth is not None:
                            truth.publish(backend.sim, emu.steps * CONTROL_DT)
                    if commands:
                        last_step = time.monotonic()
            if args.lockstep and emu.commands and time.monotonic() - last_step > args.lockstep_timeout:
                lockstep_timeouts += 1               # the host went quiet (a frame lost?): keep the clock going
                send(emu.tick())
                if truth is not None:
                    truth.publish(backend.sim, emu.steps * CONTROL_DT)
                last_step = time.monotonic()
            if not args.lockstep:
                now = time.monotonic()
                if now >= t_next:
                    emu.check_host_timeout(now)
                    send(emu.tick())
                    if truth is not None:
                        truth.publish(backend.sim, emu.steps * CONTROL_DT)
                    t_next += period
                    if now - t_next > 0.1:          # fell behind by > 100 ms: do not burst to catch up
                        overruns += 1
                        t_next = now + period
                    if emu.steps % 100 == 0:         # 1 Hz heartbeat
                        send(emu._frame(P.HELLO, emu.hello()))
    finally:
        stats = emu.stats()
        stats.update(tx_overflow=tx_overflow, overruns=overruns, lockstep_timeouts=lockstep_timeouts,
                     wall_s=time.monotonic() - start)
        if truth is not None:
            truth.close()
        if log:
            log.write(json.dumps({"t": "stats", **stats}) + "\n")
            log.close()
        if args.link and os.path.islink(args.link) and os.readlink(args.link) == path:
            os.unlink(args.link)
        print("robot_emulator: " + json.dumps(stats), flush=True)
        os.close(master)
        os.close(slave)
    return 0


if __name__ == "__main__":
    sys.exit(main())
