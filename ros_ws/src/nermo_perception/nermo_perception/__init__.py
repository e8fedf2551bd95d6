"""Stride-windowed FFT features of the IMU stream (the paper's Env vectors), as a numpy
library and a node.

The core (spectral, stride, messages, synthetic) imports numpy only, never rclpy:

    env_vector(samples, rate_hz, *, refine=False) -> (7,) [F(f1), F(f2), f1, f2, phi1, phi2, C]
    stride_features(stamps, gyro, accel, t_start, t_end, rate_hz=100.0) -> StrideFeatures (28-vector)
    StrideWindower: the time-sorted sample buffer that cuts windows by stamp

Conventions: nermo_perception.spectral (Env) and nermo_perception.stride (axes, windows).
"""
from nermo_perception.spectral import (DEFAULT_BAND, ENV_FIELDS, ENV_SIZE, WindowAnalysis, analyse_window,
                                       env_vector, env_vectors, two_sine, wrap_phase)
from nermo_perception.stride import (ACCEL_FULL_SCALE, CHANNEL_NAMES, GYRO_FULL_SCALE, INVALID_REASONS,
                                     PAPER_NAMES, STATE_CHANNELS, STATE_SIZE, FeatureConfig, StrideFeatures,
                                     StrideWindower, saturation_mask, stride_features)
from nermo_perception.messages import fill_env_features, features_from_msg

__all__ = [
    "DEFAULT_BAND", "ENV_FIELDS", "ENV_SIZE", "WindowAnalysis", "analyse_window", "env_vector", "env_vectors",
    "two_sine", "wrap_phase", "ACCEL_FULL_SCALE", "CHANNEL_NAMES", "GYRO_FULL_SCALE", "INVALID_REASONS",
    "PAPER_NAMES", "STATE_CHANNELS", "STATE_SIZE", "FeatureConfig", "StrideFeatures", "StrideWindower",
    "saturation_mask", "stride_features", "fill_env_features", "features_from_msg",
]
