"""GY-521 (InvenSense MPU-6050) model: what the robot's only sensor reports.

Input: the ideal body-frame angular velocity [rad/s] and specific force [m/s^2]
(MuJoCo's gyro and accelerometer sensors at the IMU site, at the 500 Hz physics rate;
at rest the accelerometer reads +g on z, as a real one does).
Pipeline, per physics sample:  M (sensitivity + cross-axis) @ truth + bias + white noise
-> digital low-pass (DLPF) -> decimate to the output rate -> quantise to the 16-bit LSB
-> saturate at full scale.

Numbers (datasheet PS-MPU-6000A-00 rev 3.4, see docs/simulation.md):
  gyro  +-250 deg/s, 131 LSB/(deg/s), 0.005 deg/s/sqrt(Hz), ZRO +-20 deg/s, sensitivity +-3 %, cross-axis +-2 %
  accel +-2 g, 16384 LSB/g, 400 ug/sqrt(Hz), zero-g +-50 mg (x, y) +-80 mg (z), +-3 %, cross-axis +-2 %
  DLPF_CFG = 3: ~44 Hz bandwidth (modelled as a 2nd-order Butterworth at the physics rate).
Bias: the robot calibrates at start-up (holds still on level ground, subtracts the mean
gyro and the mean accel minus (0, 0, g)); what remains per episode is drawn uniformly
within `calibration_residual` (default 5 %) of the datasheet offsets. With
calibrated=False the full datasheet offsets are drawn instead.

The filter runs on a whole control period at once (closed-form block state update, one
small matrix product), the noise is drawn in blocks: no per-physics-step Python work.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np
from scipy.signal import lfilter

from nermo_sim.gy521_datasheet import (ACCEL_FULL_SCALE_G, ACCEL_LSB_PER_G, GYRO_FULL_SCALE_DPS, GYRO_LSB_PER_DPS,
                                       STANDARD_GRAVITY)

G0 = STANDARD_GRAVITY                 # defines the accel LSB [m/s^2]
DEG = math.pi / 180.0
# np.dot on these C-contiguous float64 operands makes the same cblas_dgemm / cblas_dgemv call
# as np.matmul (bit-identical results) with less dispatch work per call
_matmul, _rint = np.dot, np.rint


@dataclass(frozen=True)
class ImuConfig:
    noise: bool = True
    bias: bool = True
    calibrated: bool = True
    calibration_residual: float = 0.05
    scale_errors: bool = True
    dlpf: bool = True
    quantise: bool = True
    saturate: bool = True
    dlpf_hz: float = 44.0
    gyro_range_dps: float = 250.0
    accel_range_g: float = 2.0
    gyro_noise_density: float = 0.005 * DEG          # [rad/s/sqrt(Hz)]
    accel_noise_density: float = 400e-6 * G0         # [m/s^2/sqrt(Hz)]
    gyro_offset: float = 20.0 * DEG                  # zero-rate offset before calibration [rad/s]
    accel_offset: tuple = (0.050 * G0, 0.050 * G0, 0.080 * G0)   # zero-g offset [m/s^2]
    sensitivity_tolerance: float = 0.03
    cross_axis: float = 0.02

    @classmethod
    def ideal(cls) -> "ImuConfig":
        """Every error switched off (the DLPF too): the true rates and specific force at each sample."""
        return cls(noise=False, bias=False, scale_errors=False, dlpf=False, quantise=False, saturate=False)

    def with_(self, **kw) -> "ImuConfig":
        return replace(self, **kw)

    @property
    def gyro_lsb(self) -> float:
        return (self.gyro_range_dps / GYRO_FULL_SCALE_DPS) / GYRO_LSB_PER_DPS * DEG

    @property
    def accel_lsb(self) -> float:
        return (self.accel_range_g / ACCEL_FULL_SCALE_G) / ACCEL_LSB_PER_G * G0


class ImuSample(NamedTuple):
    stamp: float           # [s] simulated time of the sample
    gyro: np.ndarray       # (3,) [rad/s], IMU frame (REP 103)
    accel: np.ndarray      # (3,) [m/s^2] specific force
    saturated: bool        # a channel hit full scale


def butter2_ba(fc: float, fs: float):
    """Discrete 2nd-order Butterworth low-pass (bilinear, prewarped): (b, a) of H(z)."""
    wc = 2.0 * fs * math.tan(math.pi * fc / fs)
    k = wc / (2.0 * fs)
    q = math.sqrt(2.0)
    a0 = 1 + q * k + k * k
    return (np.array([k * k, 2 * k * k, k * k]) / a0,
            np.array([1.0, 2 * (k * k - 1) / a0, (1 - q * k + k * k) / a0]))


def butter2_ss(fc: float, fs: float):
    """The same filter as state space (A, B, C, D), controllable canonical form."""
    b, a = butter2_ba(fc, fs)
    # controllable canonical form of H(z) = (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2)
    A = np.array([[-a[1], -a[2]], [1.0, 0.0]])
    B = np.array([[1.0], [0.0]])
    C = np.array([[b[1] - b[0] * a[1], b[2] - b[0] * a[2]]])
    D = np.array([[b[0]]])
    return A, B, C, D


class Gy521:
    """Block-wise MPU-6050 model. process() takes one control period of physics samples."""

    def __init__(self, config: ImuConfig | None = None, physics_dt: float = 0.002, decimation: int = 5,
                 seed: int | None = 0, noise_block: int = 512):
        self.config = c = config or ImuConfig()
        self.dt = physics_dt
        self.n = decimation
        fs = 1.0 / physics_dt
        self.lsb = np.array([c.gyro_lsb] * 3 + [c.accel_lsb] * 3)
        self.inv_lsb = 1.0 / self.lsb
        self.sigma = np.array([c.gyro_noise_density] * 3 + [c.accel_noise_density] * 3) * math.sqrt(fs / 2.0)
        self._noise_block = noise_block
        # block filter: z = [x0 (2 rows); u_0..u_{n-1}] -> [y_{n-1}; x_n] = G @ z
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
        self._x_ss = np.linalg.solve(np.eye(m) - A, B)[:, 0]      # state per unit DC input
        # impulse response energy -> output noise variance
        h = np.zeros(4000)
        x = np.zeros(m)
        for k in range(h.size):
            u = 1.0 if k == 0 else 0.0
            h[k] = (C @ x)[0] + D[0, 0] * u
            x = A @ x + B[:, 0] * u
        self._h_energy = float(h @ h) if c.dlpf else 1.0
        self._ba = self._make_lfilter(fc=c.dlpf_hz, fs=fs)
        self._z = np.zeros((m + n, 6))
        self.truth_buffer = self._z[m:]          # callers may write physics samples straight in here
        self._out = np.zeros((1 + m, 6))
        self._hi = 32767.0 if c.quantise else 32768.0
        self._bias = np.zeros(6)
        self._fresh = True
        # process() is called once per control step: its switches and views are taken once here
        self._dlpf, self._quantise, self._saturate = c.dlpf, c.quantise, c.saturate
        self._z_state, self._z_first, self._z_last = self._z[:m], self._z[m], self._z[-1]
        self._out_y, self._out_state = self._out[0], self._out[1:]
        self.reset(seed)

    @staticmethod
    def _make_lfilter(fc: float, fs: float):
        return butter2_ba(fc, fs)

    # ---------------------------------------------------------------- episode
    def reset(self, seed: int | None = None, rng: np.random.Generator | None = None) -> None:
        """Redraw device errors and the episode bias, restart the noise stream and the filter."""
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
        self._n_noise = 0
        self._nzi = None                           # noise filter state, carried across blocks
        self._k = 0
        self._fresh = True
        self.saturation_count = 0

    def _refill(self) -> None:
        """Next block of output-instant noise (+ bias): white at the physics rate, DLPF'd, decimated.

        The model is linear and time-invariant, so filtering the noise apart from the signal
        (and adding the constant bias after the filter, DC gain 1) gives the same output as
        filtering their sum, at a fraction of the per-sample cost.
        """
        c = self.config
        N = self._noise_block * self.n
        w = self.rng.standard_normal((N, 6)) * self.sigma if c.noise else np.zeros((N, 6))
        if c.dlpf and c.noise:
            if self._nzi is None:       # start the noise filter in its stationary regime
                warm = self.rng.standard_normal((200, 6)) * self.sigma
                _, self._nzi = lfilter(self._ba[0], self._ba[1], warm, axis=0, zi=np.zeros((2, 6)))
            w, self._nzi = lfilter(self._ba[0], self._ba[1], w, axis=0, zi=self._nzi)
        self._noise = (w[self.n - 1::self.n] + self.bias) * self.inv_lsb
        self._n_noise = self._noise.shape[0]
        self._k = 0

    # ---------------------------------------------------------------- sampling
    def process(self, truth: np.ndarray | None = None) -> tuple[np.ndarray, bool]:
        """One control period of physics samples (decimation, 6) [gyro xyz, accel xyz] -> ((6,) output, saturated).

        truth=None: the samples were written into self.truth_buffer. The output is a new
        array each call (callers keep it). Hot path: the same numpy operations, in the same
        order, as the plain formulation (so the stream is bit-identical), with the switches
        and views looked up once in __init__ instead of per call.
        """
        if truth is not None:
            self.truth_buffer[...] = truth
        if self._dlpf:
            if self._fresh:
                self._z_state[...] = np.outer(self._x_ss, self._z_first)
                self._fresh = False
            _matmul(self._G, self._z, out=self._out)
            self._z_state[...] = self._out_state
            y = _matmul(self._out_y, self._MTs)        # M and 1/LSB folded into one matrix
        else:
            y = _matmul(self._z_last, self._MTs)
        k = self._k
        if k >= self._n_noise:
            self._refill()
            k = 0
        y += self._noise[k]                 # in LSB units
        self._k = k + 1
        if self._quantise:
            _rint(y, out=y)
        saturated = False
        if self._saturate:
            yl = y.tolist()                 # 6 Python floats: cheaper than two numpy reductions
            if max(yl) > self._hi or min(yl) < -32768.0:
                saturated = True
                self.saturation_count += 1
                np.clip(y, -32768.0, self._hi, out=y)
        y *= self.lsb
        return y, saturated

    # ---------------------------------------------------------------- covariances
    def variances(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-axis output variances (gyro [(rad/s)^2], accel [(m/s^2)^2]) of noise + quantisation."""
        c = self.config
        var = (self.sigma ** 2) * self._h_energy if c.noise else np.zeros(6)
        if c.quantise:
            var = var + self.lsb ** 2 / 12.0
        return var[:3].copy(), var[3:].copy()
