"""StrideFeatures <-> nermo_msgs/EnvFeatures, by field name only: no ROS import here, the
caller passes the message instance (so the core stays importable without rclpy)."""
from __future__ import annotations

import math

import numpy as np

from nermo_perception.spectral import ENV_FIELDS, ENV_SIZE
from nermo_perception.stride import CHANNEL_NAMES
from nermo_topics.stamps import to_msg_parts


def fill_env_features(msg, features, stride_index: int, frame_id: str = ""):
    """Fill a nermo_msgs/msg/EnvFeatures from a StrideFeatures; header.stamp = window end.
    Returns msg."""
    sec, nsec = to_msg_parts(max(features.t_end, 0.0) if math.isfinite(features.t_end) else 0.0)
    msg.header.stamp.sec = sec
    msg.header.stamp.nanosec = nsec
    msg.header.frame_id = frame_id
    msg.stride_index = int(stride_index) & 0xFFFFFFFF
    period = features.t_end - features.t_start
    msg.stride_period = float(period) if math.isfinite(period) else 0.0
    msg.sample_count = int(features.sample_count)
    msg.valid = bool(features.valid)
    msg.invalid_reason = features.reason
    vec = np.asarray(features.vector, dtype=float)
    for i, name in enumerate(CHANNEL_NAMES):
        sub = getattr(msg, name)
        for j, fname in enumerate(ENV_FIELDS):
            setattr(sub, fname, float(vec[i * ENV_SIZE + j]))
    return msg


def features_from_msg(msg) -> np.ndarray:
    """The (28,) state vector carried by an EnvFeatures message (inverse of fill_env_features)."""
    return np.array([getattr(getattr(msg, name), f) for name in CHANNEL_NAMES for f in ENV_FIELDS])
