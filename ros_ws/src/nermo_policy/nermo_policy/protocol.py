"""The evaluation protocol per stride (paper Section V-C), in one place.

Used by every consumer that judges a stride: the in-process env (nermo_policy.env), the
online env over the topics (nermo_policy.topic_env) and `./nermo up`'s episode monitor
(tools/nermo_cli/episode.py); the observation and action rules also by policy_node, so that
what is trained is what runs:

    observation(features, prev_action, valid)   the policy's 40-number input (FEATURE_SIZE + ACTION_SIZE)
    policy_action(action, size)                 the policy's output as the decoder gets it
    boundary_state(terrain, position, yaw, t)   the ground truth at a stride boundary
    stride_signals(start, end, max_roll, tilt)  -> reward.StrideSignals, rates per stride
    judge_stride(task, terrain, signals, ...)   -> StrideVerdict: success / fall / off the
                                                 line / max strides -> terminated, truncated

terminated: a fall (task.fell: |roll rate| > omega_f or tipped over) or |lateral offset| >
the task's max; truncated: success (progress >= success_progress, or on the spiral's top
platform; only with stop_on_success) or max_strides strides. Success is a truncation
(docs/reward.md). numpy only (and nermo_perception's numpy core), no ROS, no MuJoCo.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nermo_perception import STATE_SIZE
from nermo_policy.decoder import ACTION_SIZE
from nermo_policy.reward import RewardTask, StrideSignals

FEATURE_SIZE = STATE_SIZE                     # 4 IMU channels x the 7-number Env vector
OBS_SIZE = FEATURE_SIZE + ACTION_SIZE         # + the previous normalised action


_FLOAT32_MAX = float(np.finfo(np.float32).max)


def features_usable(features, valid: bool = True) -> bool:
    """Whether a stride's features enter the observation: a valid window of FEATURE_SIZE finite
    numbers, finite as the float32 the observation is (1e308 would be inf there)."""
    v = np.asarray(features, dtype=np.float64)
    return bool(valid) and v.shape == (FEATURE_SIZE,) and bool((np.abs(v) <= _FLOAT32_MAX).all())


def observation(features, prev_action, valid: bool = True) -> np.ndarray:
    """The policy's observation: the stride's Env features + the previous normalised action (float32).

    An unusable window (valid=False: saturated, a gap, ...; or not FEATURE_SIZE finite numbers)
    enters as zeros, which is what nermo_perception.stride_features returns for an invalid window,
    so the in-process env (training, evaluation), the online env and policy_node agree."""
    v = np.asarray(features, dtype=np.float64)
    if not features_usable(v, valid):
        v = np.zeros(FEATURE_SIZE)
    return np.concatenate([v, prev_action]).astype(np.float32)


def policy_action(action, size: int) -> np.ndarray:
    """The policy's normalised action as the envs apply it: `size` numbers, NaN -> 0, clipped to [-1, 1]."""
    a = np.asarray(action, dtype=np.float64).reshape(-1)
    if a.shape != (size,):
        raise ValueError(f"action must have {size} numbers, got shape {np.shape(action)}")
    return np.clip(np.nan_to_num(a, nan=0.0), -1.0, 1.0)


def wrap_angle(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def boundary_state(terrain, position, yaw: float, t: float) -> dict:
    """What a stride boundary contributes to the signals: position, yaw, the terrain's
    progress / lateral offset / intended heading there, and the time."""
    return {"position": position, "yaw": yaw, "progress": terrain.progress(position),
            "lateral": terrain.lateral_offset(position), "heading": terrain.heading_at(position), "time": t}


def stride_signals(start: dict, end: dict, max_roll_rate: float, tilt: float) -> StrideSignals:
    """The reward's signals of the stride between two boundary states, per stride (the RL
    timestep: success is counted in strides, docs/reward.md)."""
    dyaw = wrap_angle(end["yaw"] - start["yaw"])
    return StrideSignals(
        duration=end["time"] - start["time"],
        forward_velocity=end["progress"] - start["progress"],
        upward_velocity=end["position"][2] - start["position"][2],
        yaw_rate=dyaw,
        heading_deviation=abs(wrap_angle(dyaw - (end["heading"] - start["heading"]))),
        lateral_offset=end["lateral"],
        max_roll_rate=max_roll_rate,
        tilt=tilt,
    )


@dataclass(frozen=True)
class StrideVerdict:
    success: bool          # goal reached this stride (and neither fell nor left the line)
    fell: bool
    off_line: bool
    terminated: bool       # fall or off the line
    truncated: bool        # success (with stop_on_success) or max_strides, if not terminated
    reason: str | None     # 'fall' | 'off_line' | 'success' | 'max_strides' | None (goes on)

    @property
    def done(self) -> bool:
        return self.terminated or self.truncated


def judge_stride(task: RewardTask, terrain, signals: StrideSignals, progress: float, lateral: float, position,
                 strides: int, max_strides: int, stop_on_success: bool = True) -> StrideVerdict:
    """The protocol's decision after `strides` strides of the episode.

    progress: [m] along the track since the episode's first boundary; lateral: [m] offset
    from the intended line now; position: world position now (for the spiral's platform)."""
    if task.goal == "platform":
        success = bool(terrain.on_goal(position))
    else:
        success = progress >= task.success_progress
    off_line = abs(lateral) > task.max_lateral_offset
    fell = task.fell(signals)
    success = success and not fell and not off_line
    terminated = fell or off_line
    truncated = (not terminated) and ((success and stop_on_success) or strides >= max_strides)
    if fell:
        reason = "fall"
    elif off_line:
        reason = "off_line"
    elif success and stop_on_success:
        reason = "success"
    elif truncated:
        reason = "max_strides"
    else:
        reason = None
    return StrideVerdict(bool(success), bool(fell), bool(off_line), bool(terminated), bool(truncated), reason)


def stride_info(terms, verdict: StrideVerdict, signals: StrideSignals, *, progress: float, lateral: float,
                position, terrain: str, strides: int, sim_time: float, episode_time: float, features_valid: bool,
                features_reason: str, episode_return: float, nonfinite_actions: int) -> dict:
    """A stride's `info`, the keys both envs (in-process and over the topics) report: each reward
    term (RewardTerms.as_info), the signals, the verdict and the episode so far; SB3's
    `is_success` at an episode's end (rollout/success_rate). Each env adds its own keys."""
    info = terms.as_info()
    info.update({
        "progress": float(progress), "lateral_offset": float(lateral), "fell": verdict.fell,
        "off_line": verdict.off_line, "success": verdict.success, "reason": verdict.reason, "terrain": terrain,
        "strides": strides, "sim_time": float(sim_time), "episode_time": float(episode_time),
        "stride_period": float(signals.duration), **signals.as_info(), "position": np.array(position, dtype=float),
        "features_valid": bool(features_valid), "features_reason": features_reason,
        "episode_return": episode_return, "nonfinite_actions": nonfinite_actions,
    })
    if verdict.done:
        info["is_success"] = verdict.success
    return info
