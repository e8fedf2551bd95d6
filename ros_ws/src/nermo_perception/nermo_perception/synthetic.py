"""Synthetic, gait-like IMU streams for tests, figures and benchmarks (seeded; numpy only).

Not a physics model: harmonics of the stride frequency per channel, white noise, an
out-of-band 23 Hz vibration, and a terrain change at `transition_s` (flat -> a ramp
up `slope_deg`, smoothed over one stride): the forward specific force gains
+g*sin(slope) of DC (nose up, as the sim's accelerometer reads an up-ramp), the pitch
rate's harmonics grow and shift, the roll rate grows.
Axes are the project's (REP 103, x forward); gravity appears as +9.81 on accel z at rest.
"""
from __future__ import annotations

import math

import numpy as np

G = 9.80665


def gait_imu(seconds: float = 20.0, *, rate_hz: float = 100.0, stride_hz: float = 1.25,
             transition_s: float | None = None, slope_deg: float = 8.0, seed: int = 0, t0: float = 0.0,
             gyro_noise: float = 0.03, accel_noise: float = 0.25):
    """(stamps (N,), gyro (N, 3) [rad/s], accel (N, 3) [m/s^2]); transition at mid-run by default."""
    rng = np.random.default_rng(seed)
    n = int(round(seconds * rate_hz))
    t = np.arange(n) / rate_hz
    tr = seconds / 2 if transition_s is None else transition_s
    # 0 before the transition, 1 after, a raised-cosine ramp over one stride
    u = np.clip((t - tr) * stride_hz, 0.0, 1.0)
    s = 0.5 - 0.5 * np.cos(np.pi * u)
    w = 2 * np.pi * stride_hz * t
    slope = math.radians(slope_deg) * s
    vib = np.sin(2 * np.pi * 23.0 * t)
    gyro = np.stack([
        (0.35 + 0.25 * s) * np.sin(w + 0.4) + 0.12 * np.sin(2 * w - 1.0),                        # roll
        (0.30 + 0.20 * s) * np.sin(2 * w + 0.3 + 0.8 * s) + (0.10 + 0.15 * s) * np.sin(w - 2.0),  # pitch
        0.15 * np.sin(w + 1.2) + 0.06 * np.sin(3 * w) + 0.02,                                    # yaw
    ], axis=1)
    accel = np.stack([
        G * np.sin(slope) + (1.2 + 0.6 * s) * np.sin(2 * w + 0.5) + 0.4 * np.sin(w - 0.3),        # forward
        0.5 * np.sin(w + 0.9),
        G * np.cos(slope) + 1.5 * np.sin(2 * w - 0.2),
    ], axis=1)
    gyro += rng.normal(0, gyro_noise, gyro.shape) + 0.05 * vib[:, None]
    accel += rng.normal(0, accel_noise, accel.shape) + 0.4 * vib[:, None]
    return t0 + t, gyro, accel
