"""The serial bridge's logic without ROS or a port: command validation, unit conversion and
the IMU time stamping. bridge_node.py is the thin ROS shell around it.
"""
from __future__ import annotations

import math
from collections import deque

from nermo_sim.kinematics import standing_pose
from nermo_sim.commands import command_problem
from nermo_sim.robot import RobotDescription, load_description
from nermo_sim.serial import protocol as P


class CommandFilter:
    """/servo_commands JointState -> 13 targets in joint order, validated by sim_node's rule
    (`nermo_sim.commands.command_problem`): a message with mismatched or empty arrays, a joint
    named twice, an unknown name or a non-finite position is rejected whole (counted by kind);
    a position outside the joint's limits is clamped (counted). Joints a message does not name
    keep their last target.
    """
    REJECTED_COUNT = {"malformed": "rejected_messages", "duplicate": "rejected_messages",
                      "unknown_name": "rejected_unknown_name", "not_finite": "rejected_not_finite"}

    def __init__(self, description: RobotDescription | None = None):
        d = description or load_description()
        self.names = d.joint_names
        self.index = {n: i for i, n in enumerate(self.names)}
        self.limits = [(j.lower, j.upper) for j in d.joints]
        pose = standing_pose(d)
        self.standing = [pose[n] for n in self.names]
        self.targets = list(self.standing)
        self.counts = {"messages": 0, "rejected_messages": 0, "rejected_unknown_name": 0,
                       "rejected_not_finite": 0, "clamped": 0}
        self.last_error = ""
        self.last_kind = ""

    def reset_to_standing(self) -> None:
        self.targets = list(self.standing)

    @property
    def rejected(self) -> int:
        c = self.counts
        return c["rejected_messages"] + c["rejected_unknown_name"] + c["rejected_not_finite"]

    def apply(self, names, positions) -> bool:
        """Update the targets from one message; False (and last_kind, last_error say why) if it
        was rejected."""
        c = self.counts
        c["messages"] += 1
        problem = command_problem(names, positions, self.index)
        if problem is not None:
            self.last_kind, self.last_error = problem
            c[self.REJECTED_COUNT[self.last_kind]] += 1
            return False
        for name, q in zip(names, positions):
            i = self.index[name]
            lo, hi = self.limits[i]
            q = float(q)
            if q < lo or q > hi:
                c["clamped"] += 1
                q = min(max(q, lo), hi)
            self.targets[i] = q
        return True

    def frame_payload(self, targets=None) -> P.ServoCommand:
        return P.ServoCommand(tuple(P.rad_to_centideg(q) for q in (targets or self.targets)))


# A backward step of the u32 microsecond counter is a wrap only from its last WRAP_MARGIN_US
# before 2^32 to its first WRAP_MARGIN_US after 0 (frames come every 10 ms: 5 s covers any
# ordinary pause of a connected robot); any other step back of more than restart_s is a
# restart. A reboot whose last frame fell in those 5 s before the wrap (1 in ~860 reboots at
# random) is read as a wrap: its time then runs on.
WRAP_MARGIN_US = 5_000_000


class SensorClock:
    """Host stamps for samples carrying the robot's u32 microsecond timestamp.

    stamp_k = sensor_k + offset, sensor_k the unwrapped sensor time [s] and offset the
    smallest (host reception time - sensor time) seen over the last `window` samples:
    the link only ever adds delay, so the minimum is the sample least delayed by the
    UART, the OS and the reader thread. Spacing between stamps is therefore the sensor's
    own (no reception jitter), while the sliding window follows clock drift between the
    robot's crystal and the host. Stamps never go backwards. A sensor time that jumps back
    by more than `restart_s` and is not a wrap (WRAP_MARGIN_US: a robot reboot, whatever
    its uptime) or a reset() (reconnect) starts afresh.

    A sample with the timestamp of the one stamped just before (the JOINT_POSITIONS frame
    after its tick's IMU frame) gets that one's stamp and is not a new sample of the window:
    the frames of one tick share one stamp, and the window is `window` ticks.
    """

    def __init__(self, window: int = 100, restart_s: float = 1.0):
        self.window = window
        self.restart_s = restart_s
        self.restarts = 0
        self.reset()

    def reset(self) -> None:
        self._last_raw = None
        self._wraps = 0
        self._offsets: deque = deque()      # monotonic deque of (index, offset) for the sliding minimum
        self._k = 0
        self._last_stamp = -math.inf
        self._last_stamped_raw = None       # the u32 timestamp _last_stamp was made for
        self._latest = -math.inf            # the latest sensor time since the last (re)start

    def sensor_time(self, ts_us: int) -> float:
        """The unwrapped sensor time [s]; a restart (see the class) resets the clock first."""
        last = self._last_raw
        if last is not None and ts_us < last:
            if last >= 2 ** 32 - WRAP_MARGIN_US and ts_us < WRAP_MARGIN_US:
                self._wraps += 1                       # u32 wrap after 71.6 min
            elif (last - ts_us) * 1e-6 > self.restart_s:
                self.restarts += 1
                self.reset()
        self._last_raw = ts_us
        return (self._wraps * 2 ** 32 + ts_us) * 1e-6

    def clock_time(self, ts_us: int) -> tuple[float, bool]:
        """(sensor time [s], whether it is later than every one before it since the last
        (re)start): with publish_clock the bridge publishes /clock on True (the IMU and joint
        frames of a step share one timestamp), and again from ~0 after a robot restart."""
        t = self.sensor_time(ts_us)
        if t > self._latest:
            self._latest = t
            return t, True
        return t, False

    def stamp(self, ts_us: int, host_time: float) -> float:
        if ts_us == self._last_stamped_raw:
            return self._last_stamp
        t = self.sensor_time(ts_us)
        off = host_time - t
        q = self._offsets
        while q and q[-1][1] >= off:
            q.pop()
        q.append((self._k, off))
        while q[0][0] <= self._k - self.window:
            q.popleft()
        self._k += 1
        s = t + q[0][1]
        if s <= self._last_stamp:
            s = self._last_stamp + 1e-6
        self._last_stamp = s
        self._last_stamped_raw = ts_us
        return s


def imu_to_si(sample: P.ImuSample):
    """Raw counts -> (gyro rad/s, accel m/s^2, saturated) with the datasheet scales."""
    return P.gyro_counts_to_rad_s(sample.gyro), P.accel_counts_to_mps2(sample.accel), bool(
        sample.flags & (P.FLAG_GYRO_SAT | P.FLAG_ACCEL_SAT))


def waiting_message(stats: P.DecoderStats) -> str:
    """The link's status before the robot's HELLO: if frames of another major version came, a
    robot on other firmware is the likely cause, and the words say so (its frames are dropped
    before their type is read, so its HELLO never arrives)."""
    text = "connected, waiting for the robot's hello"
    v = stats.last_unknown_version
    if stats.unknown_version and v is not None:
        text += (f"; {stats.unknown_version} frames of protocol v{v >> 4}.{v & 0xF} dropped: this bridge speaks "
                 f"v{P.VERSION_MAJOR}.x (docs/serial-protocol.md)")
    return text


def imu_covariances():
    """Diagonal variances (gyro, accel) of the GY-521 noise model the simulator uses."""
    from nermo_sim.imu import Gy521, ImuConfig
    g, a = Gy521(ImuConfig()).variances()
    return [float(v) for v in g], [float(v) for v in a]
