"""The ROS-free simulation core: NeRmo in MuJoCo on a terrain, with the GY-521 model.

    sim = Simulation("stairs:step_height=0.01", seed=0)
    res = sim.step(targets)        # one 10 ms control period = 5 physics steps of 2 ms
    res.imu.gyro, res.imu.accel    # the 100 Hz IMU sample at the end of the period
    blk = sim.step_block(rows)     # k control periods at once, (k, 13) targets: bit for bit
                                   # what k step() calls give, ~20 % faster (the Gymnasium env)

Servo targets are clamped to the joint limits and held for the control period (as a
hobby servo holds its last PWM set-point) by MuJoCo position actuators modelled as a
DC-motor servo: torque = clip(kp * error, +-stall torque) - (stall torque / no-load
speed) * joint speed, so the speed limit and the torque-speed line come out of the
physics, not out of Python code (robot.yaml: servo). Used by the sim node, the
Gymnasium env, tests and benchmarks alike: keep step() lean.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import mujoco
import mujoco.rollout
import numpy as np

from nermo_sim.imu import Gy521, ImuConfig, ImuSample
from nermo_sim.kinematics import rpy_of, standing_pose
from nermo_sim.model import PHYSICS_DT, build_mjcf
from nermo_sim.robot import RobotDescription, load_description
from nermo_sim.terrain import Terrain, TerrainSpec, TerrainSpecError, parse_terrain  # noqa: F401  (re-export)

CONTROL_DT = 0.01
SUBSTEPS = int(round(CONTROL_DT / PHYSICS_DT))
SETTLE_TIME = 0.3          # [s] the robot settles on its feet at reset before t = 0
# mjData.time runs from this origin: MuJoCo's own reset on a bad state sets it to 0, so a
# drop in mjData.time detects divergence for free (sim.time subtracts the origin).
TIME_ORIGIN = 1000.0

# hot-path names bound once (module globals are one dict lookup, not two attribute lookups)
_mj_step = mujoco.mj_step
_sum = np.add.reduce            # what ndarray.sum() calls, minus its Python wrapper (same result)
_isfinite = math.isfinite
_tuple_new = tuple.__new__      # what a NamedTuple's generated __new__ calls, minus its Python frame
_CTRL = int(mujoco.mjtState.mjSTATE_CTRL)


class StepResult(NamedTuple):
    imu: ImuSample
    diverged: bool


class BlockResult(NamedTuple):
    """What step_block() did: one row per control period that ran to its end."""
    stamps: np.ndarray        # (n,) [s] IMU sample stamps, as ImuSample.stamp
    imu: np.ndarray           # (n, 6) gyro xyz [rad/s], accel xyz [m/s^2], as ImuSample
    saturated: np.ndarray     # (n,) bool
    roll_rate: np.ndarray     # (n,) base angular velocity about x (body frame) at each period's end [rad/s]
    diverged: bool            # the period after the n rows diverged: the episode was reset, as step() does


class Simulation:
    CONTROL_DT = CONTROL_DT
    PHYSICS_DT = PHYSICS_DT
    SUBSTEPS = SUBSTEPS

    def __init__(self, terrain: "str | TerrainSpec | Terrain" = "flat", seed: int | None = 0,
                 imu: ImuConfig | None = None, description: RobotDescription | None = None):
        self.description = d = description or load_description()
        self.terrain = terrain if isinstance(terrain, Terrain) else Terrain(terrain)
        self.xml = build_mjcf(self.terrain, d)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.joint_names = d.joint_names
        self._index = {n: i for i, n in enumerate(self.joint_names)}
        jids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in self.joint_names]
        self._qadr = np.array([m.jnt_qposadr[j] for j in jids])
        self._vadr = np.array([m.jnt_dofadr[j] for j in jids])
        for i, n in enumerate(self.joint_names):
            assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i) == n
        self.lower = np.array([j.lower for j in d.joints])
        self.upper = np.array([j.upper for j in d.joints])
        pose = standing_pose(d)
        self.standing_targets = np.array([pose[n] for n in self.joint_names])
        leg = d.raw["leg"]
        self.stand_height = -d.leg.hips["LF"][2] + leg["neutral_radius"] + leg["foot_radius"]
        imu_site = d.raw["imu"]["site"]
        self.imu_site_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, imu_site)
        self.base_body_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "base_link")
        self.foot_site_ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{leg.lower()}_foot")
                              for leg in ("LF", "RF", "LH", "RH")]
        assert m.nsensordata == 6
        # views into MuJoCo's buffers, held once (no per-step attribute lookups)
        self._ctrl = self.data.ctrl
        self._sd = self.data.sensordata
        self._qpos = self.data.qpos
        self._qvel = self.data.qvel
        self._target = self.standing_targets.copy()
        self.imu_config = imu or ImuConfig()
        self.imu = Gy521(self.imu_config, PHYSICS_DT, SUBSTEPS, seed=None)
        self._rows_of = None                     # the Gy521 whose truth rows _truth_rows holds
        self._truth_rows: tuple = ()
        self.divergence_count = 0
        self.last_divergence: str | None = None
        # step_block(): MuJoCo's rollout runs a block of physics steps in C with one call
        self._rollout = mujoco.rollout.Rollout(nthread=0)
        self._models, self._datas = [m], [self.data]
        self._n_full = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        self._n_integration = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_INTEGRATION)
        # columns of a FULLPHYSICS state row [time, qpos, qvel, ...]: the trunk height, the
        # velocities (divergence test) and the roll rate qvel[3]
        self._col_check = np.r_[1 + 2, 1 + m.nq:1 + m.nq + m.nv]
        self._col_roll = 1 + m.nq + 3
        self.episode = 0
        self._seed = seed
        self.rng = np.random.default_rng(seed)
        self._start = None
        self.reset(seed=seed)

    # ------------------------------------------------------------------ episode
    def reset(self, start: "tuple[float, float, float] | None" = None, seed: int | None = None) -> None:
        """Start a new episode: robot standing at start (x, y, yaw) or the start zone centre.

        seed reseeds everything stochastic (IMU noise, bias, device errors); without it
        the episode continues the generator's sequence. A non-finite start, or one outside the
        terrain's floor (Terrain.check_start), raises ValueError before anything changes (MuJoCo
        would reset the NaN state itself while settling and leave a wrong episode behind).
        """
        if start is None:
            (cx, cy) = self.terrain.start_zone["center"]
            start = (cx, cy, self.terrain.track_heading)
        x, y, yaw = (float(v) for v in start)
        self.terrain.check_start(x, y, yaw)
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        self._start = (x, y, yaw)
        z = self.terrain.height_at(x, y) + self.stand_height + 0.002
        d.qpos[0:3] = (x, y, z)
        d.qpos[3:7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        d.qpos[self._qadr] = self.standing_targets
        self._target[:] = self.standing_targets
        d.ctrl[:] = self.standing_targets
        mujoco.mj_forward(m, d)
        for _ in range(int(round(SETTLE_TIME / PHYSICS_DT))):
            mujoco.mj_step(m, d)
        d.time = TIME_ORIGIN
        self.imu.reset(rng=self.rng)
        self.episode += 1

    # ------------------------------------------------------------------ stepping
    def set_targets(self, targets) -> None:
        """Servo targets: (13,) in joint order or {name: rad} (others keep their target). Clamped to limits.

        A bad name or length raises before any target is written.
        """
        tgt = self._target
        if isinstance(targets, dict):
            index = self._index
            unknown = [n for n in targets if n not in index]
            if unknown:
                raise KeyError(f"unknown joint{'s' * (len(unknown) > 1)} {', '.join(map(repr, unknown))}; "
                               f"joints are {', '.join(self.joint_names)}")
            for name, value in targets.items():
                tgt[index[name]] = value
        else:
            try:
                n = len(targets)
            except TypeError:           # a scalar would set every joint
                n = None
            if n != tgt.size:
                raise ValueError(f"servo targets need {tgt.size} values in joint order ({', '.join(self.joint_names)}) "
                                 f"or a {{name: rad}} dict, got {'a scalar' if n is None else f'{n} values'}")
            tgt[:] = targets
        # fast path: a finite Python-float sum means every target is finite (Python floats never
        # warn); only a non-finite sum (a bad target, or an overflow) pays for the exact test
        if not _isfinite(sum(tgt.tolist())) and not np.isfinite(tgt).all():
            bad = [n for n, v in zip(self.joint_names, tgt) if not math.isfinite(v)]
            tgt[:] = self._ctrl
            raise ValueError(f"non-finite servo target for {', '.join(bad)}")
        np.minimum(tgt, self.upper, out=tgt)
        np.maximum(tgt, self.lower, out=tgt)

    def step(self, targets=None) -> StepResult:
        """Advance one control period (SUBSTEPS physics steps) holding the servo targets."""
        if targets is not None:
            self.set_targets(targets)
        imu = self.imu
        if imu is not self._rows_of:             # row views into the IMU's sample buffer, made once
            self._truth_rows = tuple(imu.truth_buffer)
            self._rows_of = imu
        m, d, sd = self.model, self.data, self._sd
        stamp = d.time + CONTROL_DT
        self._ctrl[:] = self._target
        # sensordata after mj_step is the state at the step's start: the 5 samples are the states
        # at stamp - 10 .. stamp - 2 ms, so the sample is 2 ms older than its stamp (kept: every
        # result was made so; docs/simulation.md, "IMU timing")
        for row in self._truth_rows:
            _mj_step(m, d)
            row[...] = sd
        # MuJoCo resets mjData itself (time -> 0) on a bad qacc/qpos/qvel; NaN may also sit in the state
        if d.time < stamp - 1e-9 or not _isfinite(self._qpos[2] + _sum(self._qvel)):
            return self._diverged(stamp)
        y, sat = imu.process()
        return _tuple_new(StepResult, (_tuple_new(ImuSample, (stamp - TIME_ORIGIN, y[:3], y[3:], sat)), False))

    def clamp_targets(self, targets) -> np.ndarray:
        """(k, 13) servo targets clamped to the joint limits as step_block() holds them (a new array)."""
        tg = np.array(targets, dtype=float).reshape(-1, self._target.size)
        np.minimum(tg, self.upper, out=tg)
        np.maximum(tg, self.lower, out=tg)
        return tg

    def step_block(self, targets) -> BlockResult:
        """k control periods at once, holding row j of targets (k, 13) during period j.

        Bit for bit what k step() calls give (nermo_sim/test/test_step_block.py): the same
        clamping, the same physics steps from the same state with the same controls
        (mujoco.rollout, warm start passed in), the same IMU calls on the same samples, the
        same divergence handling. Only faster, because MuJoCo runs the block's physics without
        returning to Python in between (the Gymnasium env walks a stride per block). Anything
        unusual in the block runs it again from its start state through step(), period by
        period, so that path decides it exactly: a non-finite target, or a period whose end
        state shows MuJoCo's reset (the clock fell behind: a warning stops the rollout, which
        then repeats its last state) or a huge or non-finite value. MuJoCo's warning counters
        are restarted by the rollout (they are information only).
        """
        tg = np.array(targets, dtype=float).reshape(-1, self._target.size)
        k = tg.shape[0]
        m, d = self.model, self.data
        if k == 0:
            return BlockResult(np.zeros(0), np.zeros((0, 6)), np.zeros(0, dtype=bool), np.zeros(0), False)
        if not np.isfinite(tg).all():          # a bad target: step() raises at the right period
            return self._block_by_step(tg, None)
        tg = self.clamp_targets(tg)
        start = np.empty(self._n_integration)           # to re-run the block through step()
        mujoco.mj_getState(m, d, start, mujoco.mjtState.mjSTATE_INTEGRATION)
        initial = np.empty((1, self._n_full))           # what the rollout starts from
        mujoco.mj_getState(m, d, initial[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
        n = k * SUBSTEPS
        state = np.empty((1, n, self._n_full))
        sensordata = np.empty((1, n, m.nsensordata))
        t0 = d.time
        self._rollout.rollout(self._models, self._datas, initial,
                              np.repeat(tg, SUBSTEPS, axis=0)[None], control_spec=_CTRL, skip_checks=True,
                              nstep=n, initial_warmstart=d.qacc_warmstart[None].copy(), state=state,
                              sensordata=sensordata)
        state, sensordata = state[0], sensordata[0]
        ends = state[SUBSTEPS - 1::SUBSTEPS]
        begins = np.concatenate(([t0], ends[:-1, 0]))
        stamps = begins + CONTROL_DT
        # MuJoCo's reset on a bad state zeroes the time (and the rollout then stops): a clock
        # that fell behind, or a huge or non-finite value, sends the block to step()
        if (ends[:, 0] < stamps - 1e-9).any() or not np.abs(ends[:, self._col_check]).max() < 1e10:
            return self._block_by_step(tg, start)
        self._target[:] = tg[-1]
        imu = self.imu
        buffer, process = imu.truth_buffer, imu.process
        out = np.empty((k, 6))
        sat = np.zeros(k, dtype=bool)
        for j in range(k):
            buffer[...] = sensordata[j * SUBSTEPS:(j + 1) * SUBSTEPS]
            out[j], sat[j] = process()
        return BlockResult(stamps - TIME_ORIGIN, out, sat, ends[:, self._col_roll].copy(), False)

    def _block_by_step(self, tg: np.ndarray, start: "np.ndarray | None") -> BlockResult:
        """step_block() period by period through step() (from `start`, the block's state)."""
        if start is not None:
            mujoco.mj_setState(self.model, self.data, start, mujoco.mjtState.mjSTATE_INTEGRATION)
        stamps, out, sat, roll = [], [], [], []
        for row in tg:
            res = self.step(row)
            if res.diverged:
                break
            stamps.append(res.imu.stamp)
            out.append(np.concatenate((res.imu.gyro, res.imu.accel)))
            sat.append(res.imu.saturated)
            roll.append(float(self._qvel[3]))
        else:
            res = None
        n = len(stamps)
        return BlockResult(np.array(stamps, dtype=float), np.array(out, dtype=float).reshape(n, 6),
                           np.array(sat, dtype=bool), np.array(roll, dtype=float), res is not None)

    def _diverged(self, stamp: float) -> StepResult:
        self.divergence_count += 1
        self.last_divergence = f"MuJoCo diverged at t={stamp - TIME_ORIGIN:.3f} s of episode {self.episode}; episode reset"
        self.reset(start=self._start)
        y, sat = self.imu.process(np.tile(self._sd, (SUBSTEPS, 1)))
        return StepResult(ImuSample(0.0, y[:3], y[3:], sat), True)

    # ------------------------------------------------------------------ state
    @property
    def time(self) -> float:
        return self.data.time - TIME_ORIGIN

    def joint_positions(self) -> np.ndarray:
        return self._qpos[self._qadr]

    def joint_velocities(self) -> np.ndarray:
        return self._qvel[self._vadr]

    def joint_targets(self) -> np.ndarray:
        """The clamped targets last set (before rate limiting)."""
        return self._target.copy()

    def base_position(self) -> np.ndarray:
        return self._qpos[0:3].copy()

    def base_quaternion(self) -> np.ndarray:
        """wxyz, world frame."""
        return self._qpos[3:7].copy()

    def base_linear_velocity(self) -> np.ndarray:
        """World frame [m/s]."""
        return self._qvel[0:3].copy()

    def base_angular_velocity(self) -> np.ndarray:
        """Body frame [rad/s]."""
        return self._qvel[3:6].copy()

    def base_roll_pitch_yaw(self) -> np.ndarray:
        return np.array(rpy_of(self._qpos[3:7]))

    def base_yaw(self) -> float:
        return rpy_of(self._qpos[3:7])[2]

    def foot_positions(self) -> np.ndarray:
        """(4, 3) world positions of the feet, order LF, RF, LH, RH."""
        return self.data.site_xpos[self.foot_site_ids].copy()

    def imu_variances(self) -> tuple[np.ndarray, np.ndarray]:
        return self.imu.variances()
