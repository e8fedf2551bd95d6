"""Gymnasium environment `NermoTerrain-v0`: one step = one gait stride.

It runs, in-process and without ROS, exactly the code the nodes run: nermo_sim.Simulation
(the physics and the GY-521 model), nermo_policy.decoder.Decoder (gait clock + IK, the
one-tick action delay of the real robot) and nermo_perception.stride_features (the
28-number Env state of a stride). Observation = [Env(gyro_x), Env(gyro_y), Env(gyro_z),
Env(accel_x)] of the stride that just ended (zeros for an invalid window) + the previous
normalised action (40 float32; protocol.observation, which policy_node uses too).
Action = the normalised foot-polar action in [-1, 1]^12 (decoder.ActionBounds).

terrain may be a list of specs of one family (a training terrain mix, `terrain_mix` in a run's
config): each reset draws one of them uniformly from the env's seeded generator; `info`
names the episode's terrain.

Episode (the paper's evaluation protocol, Section V-C; constants in the task file):
reset places the robot uniformly in the terrain's 0.5 m x 0.2 m start zone (seeded) and
lets it stand for one stride (the first observation describes standing there). Then
  terminated: fall (|roll rate| > omega_f or tipped over) or |lateral offset| > max;
  truncated:  success (progress >= 3 m, or on the spiral's top platform), or
              max_strides strides, or a MuJoCo divergence.
Success ends the episode as a *truncation*: the task could go on, the protocol simply
stops measuring, so a learner bootstraps the value there instead of learning that
arriving early forfeits reward (docs/reward.md).
"""
from __future__ import annotations

import gymnasium as gym
import numpy as np

from nermo_perception import stride_features
from nermo_sim import Simulation
from nermo_policy.decoder import ACTION_SIZE, CONTROL_DT, STAND, ActionBounds, Decoder, Gait
from nermo_policy.protocol import (FEATURE_SIZE, OBS_SIZE, boundary_state, judge_stride,  # noqa: F401 (re-exported)
                                   observation, policy_action, stride_info, stride_signals)
from nermo_policy.reward import RewardTask

MAX_TICKS_PER_STRIDE = 256        # > 1 / (0.5 Hz * 0.01 s) = 200


class NermoTerrainEnv(gym.Env):
    # one step = one stride, 0.5-2 s by the policy's f' (0.8 s at 1.25 Hz, the nominal rate here):
    # render() per step is no real-time video; nermo_policy.episode_video renders every few ticks
    metadata = {"render_modes": ["rgb_array"], "render_fps": 1.25}

    def __init__(self, terrain: "str | list[str]" = "flat", seed: int | None = None, task=None,
                 max_strides: int | None = None, imu=None, stop_on_success: bool = True, gait: "str | Gait | None" = None,
                 action_bounds: "dict | ActionBounds | None" = None, render_mode: str | None = None,
                 render_size: tuple[int, int] = (480, 270)):
        super().__init__()
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.render_mode = render_mode
        from nermo_policy.episode_video import check_size
        self._render_size = check_size(render_size)
        self._camera = None             # episode_video.ChaseCamera, made at the first render()
        # a list of specs = a terrain mix (one family, so one task file): each reset draws one
        # uniformly from the env's seeded generator; every terrain keeps its own built model
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
            raise ValueError(f"seed must be a whole number >= 0 or None, got {seed!r}")
        if not isinstance(terrain, (str, list, tuple)) or (not isinstance(terrain, str)
                                                           and not all(isinstance(t, str) for t in terrain)):
            raise ValueError(f"terrain must be a spec string (e.g. 'stairs:step_height=0.01') or a list of them, "
                             f"got {terrain!r}")
        specs = [terrain] if isinstance(terrain, str) else list(terrain)
        if not specs:
            raise ValueError("terrain: an empty terrain mix; give a spec or a list of specs")
        self._sims = [Simulation(s, seed=seed, imu=imu) for s in specs]    # raises TerrainSpecError on a bad spec
        families = sorted({sim.terrain.name for sim in self._sims})
        if len(families) > 1:
            raise ValueError(f"a terrain mix must be of one family (one task file), got {', '.join(families)}")
        self.sim = self._sims[0]
        self.terrain = self.sim.terrain
        self.task = RewardTask.resolve(task, self.terrain.name)
        self.max_strides = int(max_strides) if max_strides is not None else self.task.max_strides
        if self.max_strides < 1:
            raise ValueError(f"max_strides must be >= 1, got {max_strides}")
        self.stop_on_success = bool(stop_on_success)
        # action_bounds: what the normalised action means: None = config/action_bounds.yaml's
        # range; a run's own range {parameter: {low, high}} inside its limits; or ActionBounds
        self.bounds = ActionBounds.of(action_bounds)
        # gait: None = the task's footfall pattern (config/tasks/*.yaml 'gait'); a name of
        # decoder.GAITS, or a decoder.Gait (a measured variant: open_loop_sweep --duty ...)
        self.gait = self.task.gait if gait is None else gait
        self.decoder = Decoder(self.sim.description, self.bounds, start_mode="stand", dt=self.sim.CONTROL_DT, gait=self.gait)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(ACTION_SIZE,), dtype=np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(OBS_SIZE,), dtype=np.float32)
        self._init_seed = seed
        n = MAX_TICKS_PER_STRIDE + 1
        self._stamps = np.zeros(n)
        self._gyro = np.zeros((n, 3))
        self._accel = np.zeros((n, 3))
        self._stand_norm = self.bounds.to_normalised(STAND.as_vector()).astype(np.float32)
        self._prev_action = self._stand_norm.copy()
        self._ready = False
        self._seeded = False
        # True: step the simulation one control tick at a time, so that a hook on sim.step sees
        # every tick (fall_report, open_loop_sweep --trace); False: a stride's ticks in one
        # Simulation.step_block, bit for bit the same episode, ~20 % faster
        self.tick_by_tick = False

    # ------------------------------------------------------------------ helpers
    def _boundary_state(self):
        return boundary_state(self.terrain, self.sim.base_position(), self.sim.base_yaw(), self.sim.time)

    def _run_stride(self):
        """Tick until the next stride boundary, then step that boundary tick too.

        Returns (features of the stride that ended, its ground-truth signals, diverged).
        A stride's IMU window is [start, next start) by sample stamp: a tick at time t
        yields the sample stamped t + dt, so the window holds the sample of the previous
        stride's last tick (stamped at the start, carried over in slot 0) and those of the
        stride's own ticks but the last one (stamped at the next start, carried on).
        The boundary tick (tick 0 of the new stride) runs before the policy can answer,
        as on the robot, so its sample becomes slot 1 of the next window."""
        sim, dec = self.sim, self.decoder
        stamps, gyro, accel = self._stamps, self._gyro, self._accel
        n = self._n_buf
        max_roll = 0.0
        qvel = sim.data.qvel
        limit = n + MAX_TICKS_PER_STRIDE - 2
        while True:
            tick = dec.tick(sim.time)
            if tick.stride is not None and tick.stride.stride_index > self._window_stride:
                break
            if n >= limit:  # pragma: no cover - the clock guarantees a boundary within 200 ticks
                raise RuntimeError("no stride boundary within the longest stride")
            if self.tick_by_tick:
                res = sim.step(tick.targets)
                if res.diverged:
                    return None, None, True
                imu = res.imu
                stamps[n] = imu.stamp
                gyro[n] = imu.gyro
                accel[n] = imu.accel
                n += 1
                w = abs(qvel[3])
                if w > max_roll:
                    max_roll = w
                continue
            # the rest of the stride in one block: its targets do not depend on the physics
            # (the decoder reads the time only at a boundary), so the decoder runs ahead and
            # the simulation steps them all at once, bit for bit as tick by tick
            ahead = dec.ticks_ahead(min(dec.ticks_to_boundary(), limit - n - 1))
            rows = np.empty((ahead.shape[0] + 1, ahead.shape[1]))
            rows[0] = tick.targets
            rows[1:] = ahead
            blk = sim.step_block(rows)
            k = blk.stamps.size
            stamps[n:n + k] = blk.stamps
            gyro[n:n + k] = blk.imu[:, :3]
            accel[n:n + k] = blk.imu[:, 3:]
            n += k
            if blk.diverged:
                return None, None, True
            if k:
                w = np.abs(blk.roll_rate).max()
                if w > max_roll:
                    max_roll = w
        info = tick.stride
        end = self._boundary_state()
        m = n - 1
        # saturation is judged by perception on the channels the state uses (the sim's
        # per-sample flag also covers accel_z, which clips on foot impacts: not passed on)
        feats = stride_features(stamps[:m], gyro[:m], accel[:m], info.previous_start, info.start, 1.0 / CONTROL_DT,
                                sorted_stamps=True)
        stamps[0], gyro[0], accel[0] = stamps[m], gyro[m], accel[m]
        self._window_stride = info.stride_index
        self._stride_info = info
        res = sim.step(tick.targets)
        if res.diverged:
            return None, None, True
        stamps[1], gyro[1], accel[1] = res.imu.stamp, res.imu.gyro, res.imu.accel
        self._n_buf = 2
        rpy = sim.base_roll_pitch_yaw()
        # per stride, the RL timestep: success is counted in strides (3 m within 60), so
        # the reward asks for distance per stride, not per second (docs/reward.md)
        signals = stride_signals(self._start_state, end, max_roll, max(abs(rpy[0]), abs(rpy[1])))
        self._start_state = end
        return feats, signals, False

    def _obs(self, feats) -> np.ndarray:
        return observation(feats.vector, self._prev_action, feats.valid)

    # ------------------------------------------------------------------ gym API
    def render(self):
        """render_mode 'rgb_array': the robot now, (height, width, 3) uint8, from a camera that
        follows it along the terrain's intended heading (episode_video.ChaseCamera); None
        without a render_mode, as Gymnasium asks."""
        if self.render_mode is None:
            gym.logger.warn("render() without a render_mode: make the env with render_mode='rgb_array'")
            return None
        if self._camera is None:
            from nermo_policy.episode_video import ChaseCamera
            self._camera = ChaseCamera(*self._render_size)
        return self._camera.frame(self.sim)

    def walk_state(self) -> dict:
        """Where the episode stands now, also between two strides (a camera's captions): strides
        walked, simulated time since the walk began (after the standing stride) and progress along
        the terrain from the start [m]."""
        if not self._ready or self._walk_start_time is None:
            raise RuntimeError("walk_state() needs a walk in progress: after reset() (and its standing stride)")
        return {"strides": self._strides, "time_s": float(self.sim.time - self._walk_start_time),
                "progress_m": float(self.terrain.progress(self.sim.base_position()) - self._origin["progress"])}

    def close(self):
        if self._camera is not None:
            self._camera.close()
            self._camera = None
        super().close()

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is None and not self._seeded and self._init_seed is not None:
            seed = self._init_seed          # the constructor's seed, once: later episodes continue its stream
        self._seeded = self._seeded or seed is not None
        super().reset(seed=seed)
        if len(self._sims) > 1:           # drawn only for a mix: a single terrain keeps its random stream
            self.sim = self._sims[int(self.np_random.integers(len(self._sims)))]
            self.terrain = self.sim.terrain
        self._terrain_label = str(self.terrain.spec)      # for info, once per episode, not per stride
        options = options or {}
        start = options.get("start")
        if start is None:
            start = self.terrain.sample_start(self.np_random)
        self.sim.reset(start=tuple(float(v) for v in start), seed=int(self.np_random.integers(2 ** 31 - 1)))
        self.decoder.reset()
        self._prev_action = self._stand_norm.copy()
        self._n_buf = 0
        self._window_stride = 0
        self._start_state = self._boundary_state()
        self._origin = self._start_state
        self._divergences = 0
        self._walk_start_time = None       # set after the standing stride: the walk begins there
        self._nonfinite_actions = 0
        self._strides = 0
        self._return = 0.0
        self._ready = True
        feats, _, diverged = self._run_stride()        # one stride standing in the start zone
        if diverged:
            self._divergences += 1
            return self.reset(seed=None, options=options)
        self._walk_start_time = self.sim.time
        self._origin = self._start_state
        self._last_feats = feats
        info = {"terrain": self._terrain_label, "start": tuple(float(v) for v in start), "progress": 0.0,
                "lateral_offset": float(self._origin["lateral"]),
                "features_valid": bool(feats.valid), "features_reason": feats.reason, "sim_time": float(self.sim.time)}
        return self._obs(feats), info

    def step(self, action):
        if not self._ready:
            raise RuntimeError("call reset() before step()")
        a = policy_action(action, ACTION_SIZE)
        if not np.isfinite(np.asarray(action, dtype=np.float64)).all():
            self._nonfinite_actions += 1    # taken as 0 (NaN) or the bound (inf), counted so that it shows
        self.decoder.submit_normalised(a)
        self._prev_action = a.astype(np.float32)
        feats, signals, diverged = self._run_stride()
        self._strides += 1
        if diverged:
            self._divergences += 1
            self._ready = False
            obs = self._obs(self._last_feats)
            info = {"diverged": True, "divergences": self._divergences, "fell": False, "success": False,
                    "nonfinite_actions": self._nonfinite_actions,
                    "is_success": False, "terrain": self._terrain_label,
                    "strides": self._strides, "sim_time": float(self.sim.time)}
            return obs, 0.0, False, True, info
        terms = self.task.compute(signals)
        pos = self._start_state["position"]
        progress = float(self._start_state["progress"] - self._origin["progress"])
        lateral = float(self._start_state["lateral"])
        v = judge_stride(self.task, self.terrain, signals, progress, lateral, pos, self._strides, self.max_strides,
                         stop_on_success=self.stop_on_success)
        self._return += terms.total
        self._last_feats = feats
        info = stride_info(terms, v, signals, progress=progress, lateral=lateral, position=pos,
                           terrain=self._terrain_label, strides=self._strides, sim_time=self.sim.time,
                           episode_time=self.sim.time - self._walk_start_time, features_valid=feats.valid,
                           features_reason=feats.reason, episode_return=self._return,
                           nonfinite_actions=self._nonfinite_actions)
        info.update({"divergences": self._divergences, "diverged": False,
                     "joint_targets_clipped": self.decoder.counters.joint_targets_clipped})
        if v.done:
            self._ready = False
        return self._obs(feats), float(terms.total), v.terminated, v.truncated, info
