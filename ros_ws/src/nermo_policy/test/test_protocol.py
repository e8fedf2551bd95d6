"""The evaluation protocol per stride (protocol.judge_stride): which strides end an episode,
and whether as a termination (fall, off the line: the future is lost) or a truncation
(success, max strides: the task could go on). A learner bootstraps the value only over a
truncation, so swapping the two changes what PPO learns; every env and `./nermo up` use this."""
import pytest

import numpy as np

from nermo_policy.protocol import FEATURE_SIZE, features_usable, judge_stride, observation
from nermo_policy.reward import RewardTask, StrideSignals

STAIRS = RewardTask.for_terrain("stairs")      # goal: progress >= 3 m; |lateral| <= 0.3 m; fall at 6 rad/s
SPIRAL = RewardTask.for_terrain("spiral")      # goal: on the top platform


class Terrain:
    """Only what judge_stride asks of a terrain: is this position on the goal platform?"""

    def __init__(self, on_goal: bool):
        self._on_goal = on_goal

    def on_goal(self, position) -> bool:
        return self._on_goal


def _signals(roll_rate=0.0, tilt=0.0):
    return StrideSignals(duration=0.8, forward_velocity=0.05, upward_velocity=0.0, yaw_rate=0.0, heading_deviation=0.0,
                         lateral_offset=0.0, max_roll_rate=roll_rate, tilt=tilt)


FALL = dict(roll_rate=STAIRS.fall_roll_rate + 0.5)
TIPPED = dict(tilt=STAIRS.fall_tilt + 0.1)

# (case, task, on the platform, signals, progress [m], lateral [m], strides, stop_on_success)
#   -> (success, fell, off_line, terminated, truncated, reason)
CASES = [
    ("walking on", STAIRS, False, {}, 1.0, 0.0, 10, True, (False, False, False, False, False, None)),
    ("success", STAIRS, False, {}, 3.0, 0.0, 40, True, (True, False, False, False, True, "success")),
    ("fall", STAIRS, False, FALL, 1.0, 0.0, 10, True, (False, True, False, True, False, "fall")),
    ("tipped over", STAIRS, False, TIPPED, 1.0, 0.0, 10, True, (False, True, False, True, False, "fall")),
    ("fall in the success stride", STAIRS, False, FALL, 3.2, 0.0, 40, True, (False, True, False, True, False, "fall")),
    ("off the line", STAIRS, False, {}, 1.0, -0.31, 10, True, (False, False, True, True, False, "off_line")),
    ("off the line at the goal", STAIRS, False, {}, 3.1, 0.31, 40, True, (False, False, True, True, False, "off_line")),
    ("fall off the line", STAIRS, False, FALL, 1.0, 0.4, 10, True, (False, True, True, True, False, "fall")),
    ("max strides", STAIRS, False, {}, 2.0, 0.0, 60, True, (False, False, False, False, True, "max_strides")),
    ("fall at max strides", STAIRS, False, FALL, 2.0, 0.0, 60, True, (False, True, False, True, False, "fall")),
    ("success at max strides", STAIRS, False, {}, 3.0, 0.0, 60, True, (True, False, False, False, True, "success")),
    ("platform reached", SPIRAL, True, {}, 0.5, 0.0, 30, True, (True, False, False, False, True, "success")),
    ("platform goal ignores progress", SPIRAL, False, {}, 5.0, 0.0, 30, True, (False, False, False, False, False, None)),
    ("fall on the platform", SPIRAL, True, FALL, 0.5, 0.0, 30, True, (False, True, False, True, False, "fall")),
    ("success, walking on", STAIRS, False, {}, 3.0, 0.0, 40, False, (True, False, False, False, False, None)),
    ("success, walking on, to max strides", STAIRS, False, {}, 3.5, 0.0, 60, False,
     (True, False, False, False, True, "max_strides")),
    ("fall after success, walking on", STAIRS, False, FALL, 3.5, 0.0, 45, False, (False, True, False, True, False, "fall")),
]


@pytest.mark.parametrize("case, task, on_goal, sig, progress, lateral, strides, stop, want", CASES,
                         ids=[c[0] for c in CASES])
def test_judge_stride(case, task, on_goal, sig, progress, lateral, strides, stop, want):
    v = judge_stride(task, Terrain(on_goal), _signals(**sig), progress, lateral, (0.0, 0.0, 0.0), strides,
                     task.max_strides, stop_on_success=stop)
    assert (v.success, v.fell, v.off_line, v.terminated, v.truncated, v.reason) == want
    assert v.done == (v.terminated or v.truncated) and not (v.terminated and v.truncated)


def test_features_beyond_float32_are_unusable_as_nan_ones_are():
    """The observation is float32: 1e308 would enter as inf, so it counts as unusable (zeros), as
    perception flags such a window itself."""
    ok = np.full(FEATURE_SIZE, 1e30)
    assert features_usable(ok)
    for bad in (np.full(FEATURE_SIZE, 1e308), np.full(FEATURE_SIZE, np.nan), np.full(FEATURE_SIZE, -np.inf)):
        assert not features_usable(bad)
        obs = observation(bad, np.zeros(12))
        assert np.isfinite(obs).all() and not obs[:FEATURE_SIZE].any()
