"""The evaluation protocol applied to a running stack: when does the episode end, and how did it go.

`EpisodeJudge` (no rclpy) takes ground-truth odometry samples and the decoder's stride
boundaries and applies the protocol of the Gymnasium env (nermo_policy.env, paper
Section V-C) with the same functions (nermo_policy.protocol: boundary_state,
stride_signals, judge_stride on the terrain and the task file): per stride, success
(progress >= the task's success_progress, or on the goal platform), fall (|roll rate| >
omega_f or tipped over), off the line (|lateral offset| > max), or max_strides strides.

`EpisodeMonitor` is the ROS shell: it subscribes nermo_topics.ODOM_GROUND_TRUTH,
STRIDE, ENV_FEATURES and SERVO_COMMANDS (counts, for the timing check) and feeds the judge.
"""
from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np


from nermo_policy.decoder import CONTROL_DT
from nermo_sim.kinematics import rpy_of
from nermo_policy.protocol import boundary_state, judge_stride, stride_signals


@dataclass
class Pose:
    t: float
    position: np.ndarray
    quat: tuple
    roll_rate: float                # body x angular velocity [rad/s]


@dataclass
class StrideRecord:
    index: int
    t_end: float
    progress: float
    lateral: float
    position: tuple
    fell: bool
    max_roll_rate: float
    tilt: float


@dataclass
class Outcome:
    terrain: str
    strides: int = 0
    progress: float = 0.0          # [m] along the track from the episode's start
    lateral: float = 0.0
    success: bool = False
    fell: bool = False
    off_line: bool = False
    reason: str = "running"        # success | fall | off_line | max_strides | stopped | duration
    sim_time: float = 0.0          # [s] simulated time of the walk (first boundary -> end)
    start_time: float | None = None
    end_time: float | None = None
    records: list = field(default_factory=list)

    def as_dict(self) -> dict:
        d = {k: getattr(self, k) for k in ("terrain", "strides", "progress", "lateral", "success", "fell", "off_line",
                                           "reason", "sim_time")}
        return d


class EpisodeJudge:
    """Feed on_odom() and on_stride(); `done` turns True when the protocol ends the episode."""

    def __init__(self, terrain: str, task=None, first_stride: int = 0, max_strides: int | None = None):
        from nermo_policy.reward import RewardTask
        from nermo_sim.terrain import Terrain
        self.terrain = Terrain(terrain)
        self.task = RewardTask.resolve(task, self.terrain.name)
        self.max_strides = int(max_strides) if max_strides else self.task.max_strides
        self.first_stride = int(first_stride)
        self.outcome = Outcome(terrain=str(self.terrain.spec))
        self.done = False
        self._odom: deque[Pose] = deque(maxlen=2000)
        self._events: deque[tuple[int, float]] = deque()
        self._start = None             # boundary state of the stride in progress
        self._origin = None
        self._lock = threading.Lock()

    # -- inputs --------------------------------------------------------------------
    def on_odom(self, t: float, position, quat_wxyz, roll_rate: float) -> None:
        with self._lock:
            p = Pose(float(t), np.asarray(position, float), tuple(float(v) for v in quat_wxyz), float(roll_rate))
            if self._odom and p.t < self._odom[-1].t - 1e-9:      # time went back: a reset
                self._odom.clear()
            self._odom.append(p)
            self._drain()

    def on_stride(self, index: int, stamp: float) -> None:
        with self._lock:
            self._events.append((int(index), float(stamp)))
            self._drain()

    # -- the protocol ----------------------------------------------------------------
    def _state(self, pose: Pose) -> dict:
        return boundary_state(self.terrain, pose.position, rpy_of(pose.quat)[2], pose.t)

    def _drain(self) -> None:
        while self._events and self._odom and not self.done:
            index, stamp = self._events[0]
            # the env (env._run_stride) judges a stride on the state at its boundary and takes the
            # tilt one tick later, after the boundary tick's step: both samples must be here
            if self._odom[-1].t < stamp + 0.5 * CONTROL_DT:
                return
            pose = next(o for o in self._odom if o.t >= stamp - 1e-6)
            after = next(o for o in self._odom if o.t > stamp + 0.5 * CONTROL_DT)
            self._events.popleft()
            self._boundary(index, pose, after)

    def _max_roll_rate(self, t_start: float, t_end: float) -> float:
        """max |roll rate| as the env counts it: over the states its stride's own steps reach,
        start + 2 dt .. end inclusive (the sample at start + dt is the boundary tick's step,
        which env._run_stride leaves out of both strides); later samples stay for the next."""
        lo, hi = t_start + 1.5 * CONTROL_DT, t_end + 1e-6
        return max((abs(o.roll_rate) for o in self._odom if lo < o.t <= hi), default=0.0)

    def _boundary(self, index: int, pose: Pose, after: Pose) -> None:
        st = self._state(pose)
        o = self.outcome
        if self._start is None:
            if index < self.first_stride:
                return
            self._start = self._origin = st
            o.start_time = st["time"]
            return
        roll, pitch, _ = rpy_of(after.quat)
        signals = stride_signals(self._start, st, self._max_roll_rate(self._start["time"], st["time"]),
                                 max(abs(roll), abs(pitch)))
        self._start = st
        o.strides += 1
        o.progress = float(st["progress"] - self._origin["progress"])
        o.lateral = float(st["lateral"])
        o.end_time = st["time"]
        o.sim_time = float(st["time"] - self._origin["time"])
        v = judge_stride(self.task, self.terrain, signals, o.progress, o.lateral, st["position"], o.strides,
                         self.max_strides)
        o.records.append(StrideRecord(index - 1, st["time"], o.progress, o.lateral,
                                      tuple(float(x) for x in st["position"]), v.fell, signals.max_roll_rate, signals.tilt))
        o.fell, o.off_line, o.success = v.fell, v.off_line, v.success
        if v.reason is None:
            return
        o.reason = v.reason
        self.done = True


NODE_NAME = "episode_monitor"


class EpisodeMonitor:
    """An rclpy node (own executor thread) that feeds an EpisodeJudge and keeps what the summary needs."""

    def __init__(self, judge: EpisodeJudge | None, context=None, keep_features: bool = True,
                 hold_joint_states: bool = False):
        import rclpy  # noqa: F401
        from nav_msgs.msg import Odometry
        from nermo_msgs.msg import EnvFeatures, StrideEvent
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState

        import nermo_topics
        self.judge = judge
        self.node = Node(NODE_NAME, context=context)
        # deep reader queues: a reliable KEEP_LAST reader that falls behind loses the oldest samples,
        # and on the loaded 2-core machine this Python process fell ~2 s behind the lockstep stack
        # (depth 200 lost 13 % of /servo_commands while the recorder, depth 1000, kept all)
        qos = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
        self.features = []             # (stride_index, stamp, EnvFeatures)
        self.strides = []              # (index, stamp, period, previous_start)
        self.trajectory = []           # (t, x, y, z)
        self.servo_commands = 0
        self.command_ticks = set()     # decoder ticks seen, in units of CONTROL_DT of ROS time
        self.odom_count = 0
        self.odom_lost = 0             # gaps in the 100 Hz odom stamps: samples this monitor never saw
        self._last_odom_tick = None
        self.last_time = 0.0           # [s] the latest /odom/ground_truth stamp: the stack's clock
        self.last_odom_wall = None
        self.keep_features = keep_features
        self._lock = threading.Lock()
        self.node.create_subscription(Odometry, nermo_topics.ODOM_GROUND_TRUTH, self._on_odom, qos)
        self.node.create_subscription(StrideEvent, nermo_topics.STRIDE, self._on_stride, qos)
        self.node.create_subscription(EnvFeatures, nermo_topics.ENV_FEATURES, self._on_features, qos)
        self.node.create_subscription(JointState, nermo_topics.SERVO_COMMANDS, self._on_cmd, qos)
        # sim_node waits for a subscriber on each of its outputs before it starts its clock; the
        # launcher withholds this one until the consumers have had time to match the sim's publishers
        self._js_args = (JointState, nermo_topics.JOINT_STATES, lambda m: None, qos)
        if not hold_joint_states:
            self.release_joint_states()
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    @staticmethod
    def _t(stamp) -> float:
        return stamp.sec + stamp.nanosec * 1e-9

    def _on_odom(self, m) -> None:
        t = self._t(m.header.stamp)
        p, q = m.pose.pose.position, m.pose.pose.orientation
        self.odom_count += 1
        tick = round(t / CONTROL_DT)
        if self._last_odom_tick is not None and tick > self._last_odom_tick + 1:
            self.odom_lost += tick - self._last_odom_tick - 1
        self._last_odom_tick = tick
        self.last_time = t
        self.last_odom_wall = time.monotonic()
        if self.odom_count % 5 == 1:
            self.trajectory.append((t, p.x, p.y, p.z))
        if self.judge is not None:
            self.judge.on_odom(t, (p.x, p.y, p.z), (q.w, q.x, q.y, q.z), m.twist.twist.angular.x)

    def _on_stride(self, m) -> None:
        t = self._t(m.header.stamp)
        self.strides.append((int(m.stride_index), t, float(m.period), float(m.previous_start)))
        if self.judge is not None:
            self.judge.on_stride(m.stride_index, t)

    def _on_features(self, m) -> None:
        if self.keep_features:
            self.features.append(m)

    def _on_cmd(self, m) -> None:
        self.servo_commands += 1
        self.command_ticks.add(round(self._t(m.header.stamp) / CONTROL_DT))

    def release_joint_states(self) -> None:
        self.node.create_subscription(*self._js_args)

    def publishers_of(self, topic: str) -> list[str]:
        return sorted(i.node_name for i in self.node.get_publishers_info_by_topic(topic))

    def node_names(self) -> list[str]:
        return sorted(self.node.get_node_names())

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.thread.join(timeout=2.0)
        self.node.destroy_node()


def timing_check(strides, features, command_ticks: set, odom_lost: int = 0) -> dict:
    """Is the stack keeping up? Servo commands seen per 10 ms of sim time between the first and
    the last stride boundary (below 1 when the decoder caught up ticks of a bursty clock, which
    send only the latest targets), stride periods against the planned ones, perception samples
    per window against period x 100 Hz, and odom samples the monitor itself missed (if it
    missed any, the command ratio undercounts too)."""
    out = {"decoder_tick_ratio": float("nan"), "monitor_lost_odom": int(odom_lost)}
    if len(strides) > 1:
        k0, k1 = round(strides[0][1] / CONTROL_DT), round(strides[-1][1] / CONTROL_DT)
        seen = sum(1 for k in command_ticks if k0 <= k < k1)
        out["decoder_tick_ratio"] = seen / max(1, k1 - k0)
    errs = []
    by_index = {i: (t, period) for i, t, period, _ in strides}
    for i, t, period, prev in strides:
        if i - 1 in by_index:
            planned = by_index[i - 1][1]
            errs.append(abs((t - by_index[i - 1][0]) - planned))
    out["stride_period_error_max_s"] = max(errs) if errs else float("nan")
    short = [abs(f.sample_count - round(f.stride_period / CONTROL_DT)) for f in features]
    out["window_sample_error_max"] = max(short) if short else float("nan")
    out["invalid_windows"] = sum(1 for f in features if not f.valid)
    out["windows"] = len(features)
    return out
