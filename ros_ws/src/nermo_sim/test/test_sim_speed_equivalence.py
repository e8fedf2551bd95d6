"""The speed work on Simulation.step / Gy521.process changed no output (issue 3).

The reference below is a frozen copy of the code path as it was before the speed work
(Gy521 at commit 6d7a492, Simulation.step/_diverged/set_targets of the same commit).
A reference Simulation gets that IMU model and is stepped by that step function; the
current code runs the same sequence (same seed, same targets, same injected faults) and
every IMU sample (stamp, gyro, accel, saturated), every divergence flag, the final
physics state and the counters must be bit-identical (np.array_equal, no tolerance).
"""
from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from scipy.signal import lfilter

from nermo_sim import Simulation
from nermo_sim.imu import Gy521, ImuConfig, ImuSample, butter2_ba, butter2_ss
from nermo_sim.model import PHYSICS_DT
from nermo_sim.simulation import CONTROL_DT, SUBSTEPS, TIME_ORIGIN, StepResult


# --------------------------------------------------------------------------- frozen reference
class _RefGy521:
    """Gy521 before the speed work (verbatim apart from the name)."""

    def __init__(self, config=None, physics_dt=0.002, decimation=5, seed=0, noise_block=512):
        self.config = c = config or ImuConfig()
        self.dt = physics_dt
        self.n = decimation
        fs = 1.0 / physics_dt
        self.lsb = np.array([c.gyro_lsb] * 3 + [c.accel_lsb] * 3)
        self.inv_lsb = 1.0 / self.lsb
        self.sigma = np.array([c.gyro_noise_density] * 3 + [c.accel_noise_density] * 3) * math.sqrt(fs / 2.0)
        self._noise_block = noise_block
        A, B, C, D = butter2_ss(c.dlpf_hz, fs)
        m = A.shape[0]
        n = decimation
        G = np.zeros((1 + m, m + n))
        An1 = np.linalg.matrix_power(A, n - 1)
        G[0, :m] = (C @ An1)[0]
        for j in range(n - 1):
            G[0, m + j] = (C @ np.linalg.matrix_power(A, n - 2 - j) @ B)[0, 0]
        G[0, m + n - 1] = D[0, 0]
        An = A @ An1
        G[1:, :m] = An
        for j in range(n):
            G[1:, m + j] = (np.linalg.matrix_power(A, n - 1 - j) @ B)[:, 0]
        self._G = G
        self._m = m
        self._x_ss = np.linalg.solve(np.eye(m) - A, B)[:, 0]
        self._ba = butter2_ba(c.dlpf_hz, fs)
        self._z = np.zeros((m + n, 6))
        self.truth_buffer = self._z[m:]
        self._out = np.zeros((1 + m, 6))
        self._hi = 32767.0 if c.quantise else 32768.0
        self._fresh = True
        self.reset(seed)

    def reset(self, seed=None, rng=None):
        c = self.config
        self.rng = rng if rng is not None else np.random.default_rng(seed)
        M = np.eye(6)
        if c.scale_errors:
            for s in (slice(0, 3), slice(3, 6)):
                E = self.rng.uniform(-c.cross_axis, c.cross_axis, (3, 3))
                np.fill_diagonal(E, self.rng.uniform(-c.sensitivity_tolerance, c.sensitivity_tolerance, 3))
                M[s, s] += E
        self.M = M
        self._MTs = np.ascontiguousarray(M.T * self.inv_lsb)
        bias = np.zeros(6)
        if c.bias:
            frac = c.calibration_residual if c.calibrated else 1.0
            bound = np.array([c.gyro_offset] * 3 + list(c.accel_offset)) * frac
            bias = self.rng.uniform(-bound, bound)
        self.bias = bias
        self._noise = np.zeros((0, 6))
        self._nzi = None
        self._k = 0
        self._fresh = True
        self.saturation_count = 0

    def _refill(self):
        c = self.config
        N = self._noise_block * self.n
        w = self.rng.standard_normal((N, 6)) * self.sigma if c.noise else np.zeros((N, 6))
        if c.dlpf and c.noise:
            if self._nzi is None:
                warm = self.rng.standard_normal((200, 6)) * self.sigma
                _, self._nzi = lfilter(self._ba[0], self._ba[1], warm, axis=0, zi=np.zeros((2, 6)))
            w, self._nzi = lfilter(self._ba[0], self._ba[1], w, axis=0, zi=self._nzi)
        self._noise = (w[self.n - 1::self.n] + self.bias) * self.inv_lsb
        self._k = 0

    def process(self, truth=None):
        c = self.config
        m = self._m
        if truth is not None:
            self._z[m:] = truth
        if c.dlpf:
            if self._fresh:
                self._z[:m] = np.outer(self._x_ss, self._z[m])
                self._fresh = False
            out = self._out
            np.matmul(self._G, self._z, out=out)
            self._z[:m] = out[1:]
            y = out[0] @ self._MTs
        else:
            y = self._z[-1] @ self._MTs
        if self._k >= self._noise.shape[0]:
            self._refill()
        y += self._noise[self._k]
        self._k += 1
        saturated = False
        if c.quantise:
            np.rint(y, out=y)
        if c.saturate:
            yl = y.tolist()
            if max(yl) > self._hi or min(yl) < -32768.0:
                saturated = True
                self.saturation_count += 1
                np.clip(y, -32768.0, self._hi, out=y)
        y *= self.lsb
        return y, saturated


def _ref_set_targets(self, targets):
    if isinstance(targets, dict):
        for name, value in targets.items():
            i = self._index.get(name)
            if i is None:
                raise KeyError(f"unknown joint {name!r}; joints are {', '.join(self.joint_names)}")
            self._target[i] = value
    else:
        self._target[:] = targets
    if not np.isfinite(self._target).all():
        bad = [n for n, v in zip(self.joint_names, self._target) if not math.isfinite(v)]
        self._target[:] = self._ctrl
        raise ValueError(f"non-finite servo target for {', '.join(bad)}")
    np.minimum(self._target, self.upper, out=self._target)
    np.maximum(self._target, self.lower, out=self._target)


def _ref_diverged(self, stamp):
    self.divergence_count += 1
    self.last_divergence = f"MuJoCo diverged at t={stamp - TIME_ORIGIN:.3f} s of episode {self.episode}; episode reset"
    self.reset(start=self._start)
    y, sat = self.imu.process(np.tile(self._sd, (SUBSTEPS, 1)))
    return StepResult(ImuSample(0.0, y[:3], y[3:], sat), True)


def _ref_step(self, targets=None):
    if targets is not None:
        _ref_set_targets(self, targets)
    m, d, ctrl, sd, truth = self.model, self.data, self._ctrl, self._sd, self.imu.truth_buffer
    stamp = d.time + CONTROL_DT
    ctrl[:] = self._target
    for k in range(SUBSTEPS):
        mujoco.mj_step(m, d)
        truth[k] = sd
    if d.time < stamp - 1e-9 or not math.isfinite(self._qpos[2] + self._qvel.sum()):
        return _ref_diverged(self, stamp)
    y, sat = self.imu.process()
    return StepResult(ImuSample(stamp - TIME_ORIGIN, y[:3], y[3:], sat), False)


# --------------------------------------------------------------------------- harness
def _trot(sim, n, f=1.25, amp=0.5, lift=0.4):
    names = list(sim.joint_names)
    out = np.repeat(sim.standing_targets[None], n, 0)
    t = np.arange(n) * CONTROL_DT
    for leg, ph in {"lf": 0.0, "rh": 0.0, "rf": math.pi, "lh": math.pi}.items():
        a = 2 * math.pi * f * t + ph
        out[:, names.index(f"{leg}_hip")] += amp * np.sin(a)
        out[:, names.index(f"{leg}_knee")] += lift * np.maximum(0.0, np.cos(a))
    return out


def _run(sim, stepper, script):
    """script: list of ("step", targets|None) / ("reset", seed|None) / ("nan",) / ("bad", targets)."""
    stamps, ys, sats, divs = [], [], [], []
    for op in script:
        if op[0] == "reset":
            sim.reset(seed=op[1])
            continue
        if op[0] == "nan":                 # a blown-up state: MuJoCo resets itself on the next step
            sim.data.qvel[7] = np.nan
            targets = None
        elif op[0] == "bad":
            with pytest.raises(ValueError, match="non-finite"):
                stepper(sim, op[1])
            continue
        else:
            targets = op[1]
        res = stepper(sim, targets)
        stamps.append(res.imu.stamp)
        ys.append(np.concatenate([res.imu.gyro, res.imu.accel]))
        sats.append(res.imu.saturated)
        divs.append(res.diverged)
        assert res.imu.gyro.shape == (3,) and res.imu.accel.shape == (3,)
    return {"stamp": np.array(stamps), "y": np.array(ys), "sat": np.array(sats), "div": np.array(divs),
            "qpos": sim.data.qpos.copy(), "qvel": sim.data.qvel.copy(), "time": sim.time,
            "sat_count": sim.imu.saturation_count, "div_count": sim.divergence_count,
            "targets": sim.joint_targets()}


def _bits_equal(a, b) -> bool:
    """Equal bit for bit: float arrays compared as their int64 patterns (-0.0 != 0.0, NaN == NaN)."""
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype != b.dtype or a.shape != b.shape:
        return False
    if a.dtype == np.float64:
        return np.array_equal(a.view(np.int64), b.view(np.int64))
    return np.array_equal(a, b)


def _compare(terrain, seed, cfg, script):
    ref = Simulation(terrain, seed=seed, imu=cfg)
    ref.imu = _RefGy521(cfg, PHYSICS_DT, SUBSTEPS, seed=None)
    ref.reset(seed=seed)                   # the same fresh episode, now with the reference IMU
    new = Simulation(terrain, seed=seed, imu=cfg)
    a = _run(ref, _ref_step, script)
    b = _run(new, Simulation.step, script)
    for k in a:
        assert _bits_equal(a[k], b[k]), f"{k} differs from the reference code path"
    # the outputs really are stochastic, stepped and moving (a constant stream would prove little)
    assert np.ptp(a["y"], axis=0).min() > 0
    return a


ALL_ON = ImuConfig()                        # noise, bias, scale/cross-axis, DLPF, quantise, saturate


def test_standing_stream_bit_identical():
    s = [("step", None)] * 560 + [("reset", 7)] + [("step", None)] * 300 + [("reset", None)] + [("step", None)] * 40
    a = _compare("flat", 0, ALL_ON, s)
    assert not a["div"].any() and len(a["y"]) == 900


def test_trotting_stream_bit_identical_with_dicts_bad_targets_and_divergence(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)             # MuJoCo writes its divergence warning to MUJOCO_LOG.TXT in the cwd
    sim = Simulation("flat", seed=0)
    tr = _trot(sim, 900)
    s = [("step", tr[k]) for k in range(400)]
    s += [("step", {"lf_hip": 0.3, "rh_knee": 9.0})]            # by name, one clamped
    s += [("bad", np.where(np.arange(13) == 4, np.inf, tr[0]))]
    s += [("bad", np.where(np.arange(13) == 12, np.nan, tr[0]))]
    s += [("step", tr[k]) for k in range(400, 600)]
    s += [("nan",)] + [("step", tr[k]) for k in range(600, 900)]
    a = _compare("flat", 3, ImuConfig(calibrated=False), s)
    assert a["div"].sum() == 1 and a["div_count"] == 1


def test_saturating_trot_on_stairs_bit_identical():
    sim = Simulation("flat", seed=0)
    tr = _trot(sim, 600)
    cfg = ImuConfig(gyro_range_dps=20.0, accel_range_g=1.0)
    a = _compare("stairs:step_height=0.01", 5, cfg, [("step", tr[k]) for k in range(600)])
    assert 0 < a["sat"].sum() < len(a["sat"])            # both saturated and clean samples exercised


@pytest.mark.parametrize("cfg", [
    ImuConfig(), ImuConfig.ideal(), ImuConfig(noise=False), ImuConfig(dlpf=False), ImuConfig(quantise=False),
    ImuConfig(saturate=False), ImuConfig(bias=False, scale_errors=False), ImuConfig(calibrated=False, dlpf_hz=21.0),
    ImuConfig(quantise=False, gyro_range_dps=30.0, accel_range_g=0.5),
], ids=["all", "ideal", "no_noise", "no_dlpf", "no_quant", "no_sat", "no_bias_scale", "raw_21hz", "sat_unquant"])
def test_gy521_block_stream_bit_identical(cfg):
    rng = np.random.default_rng(42)
    # gyro x tiny: many outputs round to +-0 LSB, whose sign must survive too
    truth = rng.normal(0.0, [1e-4, 1.0, 1.0, 8.0, 8.0, 1e-3], (1100, 5, 6)) + [0, 0, 0, 0, 0, 9.81]
    ref, new = _RefGy521(cfg, seed=9, noise_block=256), Gy521(cfg, seed=9, noise_block=256)
    ya, yb = [], []
    for k, blk in enumerate(truth):
        if k == 700:
            ref.reset(seed=10)
            new.reset(seed=10)
        if k % 2:                           # both entry points: explicit samples and the shared buffer
            ra, rb = ref.process(blk), new.process(blk)
        else:
            ref.truth_buffer[:] = blk
            new.truth_buffer[:] = blk
            ra, rb = ref.process(), new.process()
        assert ra[1] == rb[1]
        ya.append(ra[0].copy())
        yb.append(rb[0].copy())
    assert _bits_equal(np.array(ya), np.array(yb))
    assert ref.saturation_count == new.saturation_count
