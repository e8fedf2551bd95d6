"""Gymnasium env over the stack's topics: one step = one stride of a running robot (the sim node,
or one day the real one), for online training by policy_node mode:=train.

    step(a)   publishes a as nermo_msgs/FootPolarAction (physical units) on nermo_topics.ACTION,
              waits for the next nermo_msgs/EnvFeatures on nermo_topics.ENV_FEATURES, and
              judges that stride from nav_msgs/Odometry on nermo_topics.ODOM_GROUND_TRUTH
    reset()   sends the standing action, calls nermo_topics.RESET_SIMULATION
              (nermo_msgs/srv/ResetSimulation) with a start drawn in the terrain's start zone
              from the env's seeded RNG, and returns the features of the first whole stride
              after the reset (standing), as NermoTerrainEnv.reset() does

Observation, reward and episode are the in-process env's (nermo_policy.env): the same
observation (protocol.observation: 28 Env features, zeros for an invalid window, + the
previous normalised action), the same per-stride signals (nermo_policy.protocol.boundary_state /
stride_signals on the terrain),
the same reward (nermo_policy.reward.RewardTask.compute) and the same protocol
(nermo_policy.protocol.judge_stride). The terrain must be the sim's.

A stride's signals come from the odometry at its two boundaries (the features' window
[stamp - stride_period, stamp]) and the largest |body roll rate| (twist.angular.x) of the
odometry samples inside it; tilt from the orientation at its end.

Time and what differs from the in-process env:
  - the robot does not wait for the learner: while PPO updates, the decoder keeps walking
    on the last action (2 strides, then stands). The next action is sent for the stride
    after the newest features seen, and the step's reward is that stride's; such steps
    are counted as `late_steps` (their observation is older than one stride).
  - no features within `features_timeout` s of wall time: the step ends the episode as a
    truncation (info['timeout'] = True, reward 0) and is counted; `max_timeouts` in a row,
    or a timeout in reset (no odometry, no reset service, no features), raise
    TopicEnvError with what to start.
  - sim_node's reset moves its clock back to 0: the env detects the jump in the odometry
    stamps and accepts only features whose whole window lies after it.

Plain Python/numpy: the transport is a `link` object (publish_action(vector, stride_index),
reset(start_xyyaw, seed) -> (ok, message), ready() -> bool); `RosTopicLink` is the rclpy one.
The link (or a test) feeds on_odom() and on_features().
"""
from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from nermo_sim.kinematics import rpy_of
from nermo_policy.decoder import ACTION_SIZE, CONTROL_DT, STAND, ActionBounds
from nermo_policy.protocol import (FEATURE_SIZE, OBS_SIZE, boundary_state, features_usable, judge_stride,  # noqa: F401
                                   observation, policy_action, stride_info, stride_signals)
from nermo_policy.reward import RewardTask

STAMP_TOLERANCE = 0.006          # [s] odometry sample "at" a boundary: within this of its stamp (100 Hz)
RESET_MIN_TIME = 0.2             # [s] of sim time before a reset (so that the clock's jump back is visible)


class TopicEnvError(RuntimeError):
    """The stack does not answer (one line naming the topic/service and what to start)."""


class TopicEnvStopped(RuntimeError):
    """request_stop() was called while the env waited."""


@dataclass
class FeaturesRecord:
    index: int                # stride_index of the window
    stamp: float              # window end [s]
    period: float             # window length [s]
    vector: np.ndarray        # the 28 numbers (nermo_perception.features_from_msg)
    valid: bool
    reason: str
    epoch: int = 0            # odometry epoch at arrival (bumped by a clock jump back, a reset)


@dataclass
class OdomSample:
    t: float
    position: np.ndarray
    quat: tuple               # (w, x, y, z)
    roll_rate: float          # body x angular velocity [rad/s]


class TopicEnv(gym.Env):
    metadata = {"render_modes": []}

    def __init__(self, terrain: str, link=None, seed: int | None = None, task=None, max_strides: int | None = None,
                 features_timeout: float = 10.0, max_timeouts: int = 3, reset_timeout: float = 30.0,
                 action_bounds=None):
        super().__init__()
        from nermo_sim.terrain import Terrain
        self.terrain = Terrain(terrain)                      # TerrainSpecError on a bad spec
        self._terrain_label = str(self.terrain.spec)         # for info (the sim's terrain does not change)
        self.task = RewardTask.resolve(task, self.terrain.name)
        self.max_strides = int(max_strides) if max_strides is not None else self.task.max_strides
        if self.max_strides < 1:
            raise ValueError(f"max_strides must be >= 1, got {max_strides}")
        if not features_timeout > 0:
            raise ValueError(f"features_timeout must be > 0 s, got {features_timeout}")
        self.link = link
        self.features_timeout = float(features_timeout)
        self.reset_timeout = float(reset_timeout)
        self.max_timeouts = int(max_timeouts)
        # action_bounds: as NermoTerrainEnv's (None = the table's range, a {parameter: {low, high}}
        # range, or ActionBounds)
        self.bounds = ActionBounds.of(action_bounds)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(ACTION_SIZE,), dtype=np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(OBS_SIZE,), dtype=np.float32)
        self._init_seed = seed
        self._stand_norm = self.bounds.to_normalised(STAND.as_vector()).astype(np.float32)
        self._prev_action = self._stand_norm.copy()
        self._cv = threading.Condition()
        self._odom: deque[OdomSample] = deque(maxlen=3000)      # 30 s at 100 Hz
        self._features: deque[FeaturesRecord] = deque(maxlen=64)
        self._epoch = 0
        self._epoch_start = -np.inf        # first odometry stamp of the current epoch
        self._newest_index = -1
        self._stop = False
        self._ready = False
        self._obs_record: FeaturesRecord | None = None
        self._consecutive_timeouts = 0
        self.counts = {"steps": 0, "episodes": 0, "resets": 0, "timeouts": 0, "late_steps": 0, "invalid_features": 0,
                       "odom": 0, "features": 0, "features_stale": 0, "clock_jumps": 0}

    # ------------------------------------------------------------------ inputs (any thread)
    def on_odom(self, t: float, position, quat_wxyz, roll_rate: float) -> None:
        with self._cv:
            t = float(t)
            if self._odom and t < self._odom[-1].t - 1e-6:        # the clock went back: a reset
                self._odom.clear()
                self._epoch += 1
                self._epoch_start = t
                self.counts["clock_jumps"] += 1
            elif not self._odom and self._epoch_start == -np.inf:
                self._epoch_start = t
            self._odom.append(OdomSample(t, np.asarray(position, dtype=np.float64), tuple(float(v) for v in quat_wxyz),
                                         float(roll_rate)))
            self.counts["odom"] += 1
            self._cv.notify_all()

    def on_features(self, index: int, stamp: float, period: float, vector, valid: bool, reason: str = "") -> None:
        with self._cv:
            self.counts["features"] += 1
            last_t = self._odom[-1].t if self._odom else None
            # a window from before the last clock jump (its stamp lies ahead of the odometry) is stale
            if last_t is not None and stamp > last_t + 0.05:
                self.counts["features_stale"] += 1
                return
            rec = FeaturesRecord(int(index), float(stamp), float(period), np.asarray(vector, dtype=np.float64),
                                 bool(valid), str(reason), self._epoch)
            self._features.append(rec)
            self._newest_index = max(self._newest_index, rec.index)
            self._cv.notify_all()

    def request_stop(self) -> None:
        """Make every wait return at once (the step truncates, reset returns the last observation)."""
        with self._cv:
            self._stop = True
            self._cv.notify_all()

    @property
    def stopped(self) -> bool:
        return self._stop

    # ------------------------------------------------------------------ waiting
    def _wait(self, predicate, timeout: float):
        """Wait (holding the condition) until predicate() returns something truthy; None on timeout."""
        end = time.monotonic() + timeout
        while True:
            if self._stop:
                raise TopicEnvStopped()
            got = predicate()
            if got:
                return got
            left = end - time.monotonic()
            if left <= 0:
                return None
            self._cv.wait(min(left, 0.1))

    def _take_features(self, min_index: int, epoch: int, after: float):
        """The first record of this epoch with index >= min_index and window start >= after."""
        while self._features:
            rec = self._features[0]
            if (rec.epoch < epoch or rec.index < min_index or not rec.period > 0
                    or rec.stamp - rec.period < after - 1e-6):
                self._features.popleft()
                continue
            return self._features.popleft()
        return None

    def _pose_at(self, t: float) -> OdomSample | None:
        for o in reversed(self._odom):
            if abs(o.t - t) <= STAMP_TOLERANCE:
                return o
            if o.t < t - STAMP_TOLERANCE:
                return None
        return None

    def _state(self, o: OdomSample) -> dict:
        return boundary_state(self.terrain, o.position, rpy_of(o.quat)[2], o.t)

    def _window(self, rec: FeaturesRecord):
        """(start pose, end pose, max |roll rate|) of a features window, or None if the odometry lacks it."""
        t0, t1 = rec.stamp - rec.period, rec.stamp
        if not self._odom or self._odom[-1].t < t1 - 1e-6:
            return None
        p0, p1 = self._pose_at(t0), self._pose_at(t1)
        if p0 is None or p1 is None:
            return False
        rolls = [abs(o.roll_rate) for o in self._odom if t0 + 1e-6 < o.t <= t1 + 1e-6]
        return p0, p1, max(rolls, default=0.0)

    def _window_wait(self, rec: FeaturesRecord, timeout: float):
        """_window once the odometry has reached the window's end (None on timeout, False if it has a gap)."""
        def ready():
            w = self._window(rec)
            return None if w is None else (w,)
        got = self._wait(ready, timeout)
        return got[0] if got else None

    def _obs(self, rec: FeaturesRecord) -> np.ndarray:
        return observation(rec.vector, self._prev_action, rec.valid)

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is None and not self._ready and self._init_seed is not None and self.counts["resets"] == 0:
            seed = self._init_seed
        super().reset(seed=seed)
        options = options or {}
        start = options.get("start")
        if start is None:
            start = self.terrain.sample_start(self.np_random)
        sim_seed = int(self.np_random.integers(2 ** 31 - 1))
        start = tuple(float(v) for v in start)
        try:
            return self._reset(start, sim_seed)
        except TopicEnvStopped:
            self._ready = False
            return observation(np.zeros(FEATURE_SIZE), self._stand_norm), {"stopped": True}

    def _reset(self, start, sim_seed):
        link = self.link
        with self._cv:
            if self._wait(lambda: bool(self._odom), self.reset_timeout) is None:
                raise TopicEnvError("no odometry on /odom/ground_truth within "
                                    f"{self.reset_timeout:g} s: is sim_node running (or a pose source on a robot)?")
            # the reset is seen as the odometry clock jumping back to ~0: let it run a little first
            self._wait(lambda: self._odom[-1].t >= RESET_MIN_TIME, self.reset_timeout)
            self._prev_action = self._stand_norm.copy()
            link.publish_action(self.bounds.to_physical(self._stand_norm), self._newest_index + 1)
            epoch = self._epoch
        ok, message = link.reset(start, sim_seed)          # blocking; the callbacks keep arriving
        if not ok:
            raise TopicEnvError(f"reset service refused: {message}")
        self.counts["resets"] += 1
        with self._cv:
            if self._wait(lambda: self._epoch > epoch, self.reset_timeout) is None:
                raise TopicEnvError(f"the odometry clock did not restart within {self.reset_timeout:g} s after the reset "
                                    "(is the sim the one that served the reset?)")
            after = self._epoch_start - CONTROL_DT
            rec = self._wait(lambda: self._take_features(0, self._epoch, after), self.reset_timeout)
            if rec is None:
                raise TopicEnvError(f"no EnvFeatures on /perception/env_features within {self.reset_timeout:g} s after "
                                    "the reset: are perception_node and decoder_node running (use_sim_time:=true)?")
            win = self._window_wait(rec, self.features_timeout)
            if not win:
                raise TopicEnvError("no odometry at the boundaries of the first stride after the reset "
                                    f"([{rec.stamp - rec.period:.3f}, {rec.stamp:.3f}] s)")
            self._origin = self._state(win[1])
            self._epoch_now = self._epoch
        self._obs_record = rec
        self._strides = 0
        self._nonfinite_actions = 0
        self._return = 0.0
        self._walk_start_time = rec.stamp
        self._ready = True
        self.counts["episodes"] += 1
        info = {"start": start, "progress": 0.0, "lateral_offset": float(self._origin["lateral"]),
                "features_valid": rec.valid, "features_reason": rec.reason, "sim_time": rec.stamp,
                "stride_index": rec.index, "reset_seed": sim_seed}
        return self._obs(rec), info

    def step(self, action):
        if not self._ready:
            raise RuntimeError("call reset() before step()")
        a = policy_action(action, ACTION_SIZE)
        if not np.isfinite(np.asarray(action, dtype=np.float64)).all():
            self._nonfinite_actions += 1    # taken as 0 (NaN) or the bound (inf), counted as the env does
        self._prev_action = a.astype(np.float32)
        self._strides += 1
        self.counts["steps"] += 1
        try:
            with self._cv:
                # the stride after the newest one seen (stride indices grow across resets: the
                # decoder's clock is not reset); later than obs + 1 when the learner was slow
                target = max(self._obs_record.index, self._newest_index) + 1
                if target > self._obs_record.index + 1:
                    self.counts["late_steps"] += 1
                self.link.publish_action(self.bounds.to_physical(a), target)
                rec = self._wait(lambda: self._take_features(target, self._epoch_now, -np.inf), self.features_timeout)
                win = self._window_wait(rec, self.features_timeout) if rec is not None else None
                if self._epoch != self._epoch_now:
                    rec, win = None, None              # somebody else reset the sim: end this episode
        except TopicEnvStopped:
            self._ready = False
            return self._obs(self._obs_record), 0.0, False, True, {
                "stopped": True, "strides": self._strides, "timeout": False}
        if rec is None or not win:
            self.counts["timeouts"] += 1
            self._consecutive_timeouts += 1
            self._ready = False
            if self._consecutive_timeouts >= self.max_timeouts:
                raise TopicEnvError(f"{self._consecutive_timeouts} strides in a row without EnvFeatures on "
                                    f"/perception/env_features (and odometry for them) within {self.features_timeout:g} s; "
                                    "is the stack (sim_node, perception_node, decoder_node) running?")
            return self._obs(self._obs_record), 0.0, False, True, {
                "timeout": True, "strides": self._strides, "success": False, "fell": False, "off_line": False,
                "progress": float("nan"), "episode_time": float("nan"), "terrain": self._terrain_label,
                "is_success": False}          # an episode ended without features counts as no success
        self._consecutive_timeouts = 0
        p0, p1, max_roll = win
        start, end = self._state(p0), self._state(p1)
        roll, pitch, _ = rpy_of(p1.quat)
        signals = stride_signals(start, end, max_roll, max(abs(roll), abs(pitch)))
        terms = self.task.compute(signals)
        progress = float(end["progress"] - self._origin["progress"])
        lateral = float(end["lateral"])
        v = judge_stride(self.task, self.terrain, signals, progress, lateral, end["position"], self._strides,
                         self.max_strides)
        if not rec.valid:
            self.counts["invalid_features"] += 1
        self._return += terms.total
        info = stride_info(terms, v, signals, progress=progress, lateral=lateral, position=end["position"],
                           terrain=self._terrain_label, strides=self._strides, sim_time=rec.stamp,
                           episode_time=rec.stamp - self._walk_start_time, features_valid=rec.valid,
                           features_reason=rec.reason, episode_return=self._return,
                           nonfinite_actions=self._nonfinite_actions)
        info.update({"stride_index": rec.index, "late": rec.index > self._obs_record.index + 1, "timeout": False})
        self._obs_record = rec
        if v.done:
            self._ready = False
        return self._obs(rec), float(terms.total), v.terminated, v.truncated, info


class RosTopicLink:
    """The rclpy side of a TopicEnv on a node: subscriptions feed the env, publish_action and the
    reset service client serve it. Callbacks run in the node's executor (another thread than
    the env's waits); reset() waits on the service future without spinning."""

    def __init__(self, node, env: TopicEnv, service_timeout: float = 10.0):
        from nav_msgs.msg import Odometry
        from nermo_msgs.msg import EnvFeatures, FootPolarAction
        from nermo_msgs.srv import ResetSimulation
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        import nermo_topics
        self.node, self.env = node, env
        self._FootPolarAction, self._Req = FootPolarAction, ResetSimulation.Request
        self.service_timeout = float(service_timeout)
        qos = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
        self.pub = node.create_publisher(FootPolarAction, nermo_topics.ACTION, 10)
        node.create_subscription(Odometry, nermo_topics.ODOM_GROUND_TRUTH, self._on_odom, qos)
        node.create_subscription(EnvFeatures, nermo_topics.ENV_FEATURES, self._on_features, 50)
        self.client = node.create_client(ResetSimulation, nermo_topics.RESET_SIMULATION)
        self.service_name = nermo_topics.RESET_SIMULATION
        self.errors = 0
        env.link = self

    def _on_odom(self, m) -> None:
        try:
            s = m.header.stamp
            p, q = m.pose.pose.position, m.pose.pose.orientation
            self.env.on_odom(s.sec + s.nanosec * 1e-9, (p.x, p.y, p.z), (q.w, q.x, q.y, q.z), m.twist.twist.angular.x)
        except Exception:                 # never die on a message
            self.errors += 1

    def _on_features(self, m) -> None:
        from nermo_perception import features_from_msg
        try:
            vec = np.asarray(features_from_msg(m), dtype=np.float64)
            ok = features_usable(vec, m.valid)
            if vec.shape != (FEATURE_SIZE,):
                vec = np.zeros(FEATURE_SIZE)
            s = m.header.stamp
            self.env.on_features(int(m.stride_index), s.sec + s.nanosec * 1e-9, float(m.stride_period), vec, ok,
                                 m.invalid_reason)
        except Exception:
            self.errors += 1

    def publish_action(self, physical, stride_index: int) -> None:
        from nermo_policy.decoder import PolarAction
        from nermo_policy.decoder_node import fill_action
        out = fill_action(self._FootPolarAction(), PolarAction.from_vector(np.asarray(physical, dtype=np.float64)),
                          int(stride_index) & 0xFFFFFFFF)
        out.header.stamp = self.node.get_clock().now().to_msg()
        self.pub.publish(out)

    def reset(self, start, seed: int) -> tuple[bool, str]:
        if not self.client.wait_for_service(timeout_sec=self.service_timeout):
            raise TopicEnvError(f"no reset service {self.service_name} within {self.service_timeout:g} s: "
                                "is sim_node running?")
        req = self._Req()
        req.terrain = ""                        # keep the sim's terrain (it must be the env's)
        req.set_start_pose = True
        req.start_x, req.start_y, req.start_yaw = (float(v) for v in start)
        req.seed = int(seed)
        done = threading.Event()
        fut = self.client.call_async(req)
        fut.add_done_callback(lambda _f: done.set())
        end = time.monotonic() + self.service_timeout
        while not done.wait(0.1):
            if self.env.stopped:
                raise TopicEnvStopped()
            if time.monotonic() > end:
                raise TopicEnvError(f"{self.service_name} did not answer within {self.service_timeout:g} s")
        res = fut.result()
        return bool(res.success), str(res.message)
