"""The evaluation protocol per stride (protocol.judge_stride): which strides end an episode,
and whether as a termination (fall, off the line: the future is lost) or a truncation
(success, max strides: the task could go on). A learner bootstraps the value only over a
truncation, so swapping the two changes what PPO learns; every env and `./nermo up` use this."""
import math

import pytest

import numpy as np

from nermo_sim.terrain import Terrain as SimTerrain

from nermo_sim.kinematics import rpy_of
from nermo_policy.protocol import (FEATURE_SIZE, boundary_state, features_usable, judge_stride, observation,
                                   stride_signals)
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


# ---------------------------------------------------------------------------------------------
# stride_signals: the per-stride reward signals from two boundary states, checked against values
# worked out by hand from the geometry (REP 103: x forward, y left, z up; yaw CCW seen from above
# positive). The boundary states are built with protocol.boundary_state on the real terrains, as
# the env does (position = trunk position, yaw = the trunk's yaw from its quaternion, t = sim time).


def _yaw_quat(yaw):
    """(w, x, y, z) of a rotation by `yaw` about world z (the trunk's orientation on level ground)."""
    return (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))


def _state(terrain, xyz, yaw, t):
    """A boundary state as env._boundary_state builds it, yaw read back from a quaternion as the sim does."""
    return boundary_state(terrain, np.array(xyz, dtype=float), rpy_of(_yaw_quat(yaw))[2], t)


def _approx(x):
    return pytest.approx(x, abs=1e-9)


def test_yaw_from_a_ccw_rotation_is_positive():
    """REP 103: turning the nose from +x towards +y (left, CCW seen from above) is a positive yaw,
    and a yaw past +pi reads back wrapped into (-pi, pi]."""
    assert rpy_of(_yaw_quat(0.3))[2] == _approx(0.3)
    assert rpy_of(_yaw_quat(-0.3))[2] == _approx(-0.3)
    assert rpy_of(_yaw_quat(math.pi + 0.05))[2] == _approx(-math.pi + 0.05)


def test_stride_signals_flat_straight_stride_by_hand():
    """Flat ground, track along +x: a stride from (0.10, 0.02, 0.060) at t=1.0 s, yaw 0.10 rad to
    (0.18, -0.01, 0.067) at t=1.8 s, yaw 0.15 rad. Per stride (not per second): forward 0.08 m,
    rise 0.007 m, yaw change +0.05 rad (left), heading deviation 0.05 rad (the track does not
    turn), lateral offset at the end -0.01 m (right of the line), duration 0.8 s."""
    flat = SimTerrain("flat")
    s = stride_signals(_state(flat, (0.10, 0.02, 0.060), 0.10, 1.0),
                       _state(flat, (0.18, -0.01, 0.067), 0.15, 1.8), max_roll_rate=2.5, tilt=0.04)
    assert s.duration == _approx(0.8)
    assert s.forward_velocity == _approx(0.08)
    assert s.upward_velocity == _approx(0.007)          # m/stride: 0.007 / 0.8 s would be 0.00875
    assert s.yaw_rate == _approx(0.05)
    assert s.heading_deviation == _approx(0.05)
    assert s.lateral_offset == _approx(-0.01)
    assert (s.max_roll_rate, s.tilt) == (2.5, 0.04)     # passed through


def test_stride_signals_backwards_right_turn_and_sinking_are_negative():
    """Signs: walking back (-x), turning right (CW, yaw decreasing) and the trunk sinking give
    negative forward, yaw and upward signals; the heading deviation is a magnitude (>= 0)."""
    flat = SimTerrain("flat")
    s = stride_signals(_state(flat, (0.50, 0.0, 0.065), 0.0, 3.0),
                       _state(flat, (0.47, 0.03, 0.061), -0.2, 3.5), 0.0, 0.0)
    assert s.forward_velocity == _approx(-0.03)
    assert s.upward_velocity == _approx(-0.004)
    assert s.yaw_rate == _approx(-0.2)
    assert s.heading_deviation == _approx(0.2)
    assert s.lateral_offset == _approx(0.03)            # + = left of the direction of travel


@pytest.mark.parametrize("yaw0, yaw1, turn", [(3.10, -3.10, 2 * math.pi - 6.20),      # left across +pi
                                              (-3.10, 3.10, -(2 * math.pi - 6.20)),   # right across -pi
                                              (math.pi - 0.01, -math.pi + 0.02, 0.03)])
def test_stride_signals_yaw_change_wraps_across_pi(yaw0, yaw1, turn):
    """A robot facing backwards that turns by a few hundredths of a radian across +-pi turned by
    that little, not by ~2 pi: yaw 3.10 -> -3.10 is +0.0832 rad (left, CCW); the reverse is -0.0832."""
    flat = SimTerrain("flat")
    s = stride_signals(_state(flat, (1.0, 0.0, 0.06), yaw0, 0.0), _state(flat, (0.95, 0.0, 0.06), yaw1, 0.8), 0.0, 0.0)
    assert s.yaw_rate == _approx(turn)
    assert s.heading_deviation == _approx(abs(turn))     # the straight track does not turn


def test_stride_signals_stairs_climb_one_step():
    """10 mm stairs (first riser 0.75 m from the start-zone centre: 0.25 m half zone + 0.5 m
    approach; tread 0.12 m): a stride from the approach onto the first tread, the trunk rising from
    0.060 to 0.070 m (one 10 mm step) over 0.8 s, 6 cm forward, going straight: upward 0.010 m/stride,
    forward 0.06 m/stride, no yaw, no heading deviation."""
    stairs = SimTerrain("stairs:step_height=0.01,tread=0.12,approach=0.5")
    below, above = _state(stairs, (0.72, 0.0, 0.060), 0.0, 2.0), _state(stairs, (0.78, 0.0, 0.070), 0.0, 2.8)
    s = stride_signals(below, above, 0, 0)
    assert s.upward_velocity == _approx(0.010)
    assert s.forward_velocity == _approx(0.06)
    assert s.yaw_rate == _approx(0.0) and s.heading_deviation == _approx(0.0)
    down = stride_signals(above, dict(below, time=3.6), 0, 0)
    assert down.upward_velocity == _approx(-0.010) and down.forward_velocity == _approx(-0.06)


# The spiral as built by Terrain: the helix starts at x0 = 0.25 + 0.5 = 0.75 m (start zone half
# length + approach) heading +x and turns left (CCW) about the centre (x0, R); the point at angle
# phi on radius r is (x0 + r sin phi, R - r cos phi), the path's heading there is phi and the
# arc length along the centre line from the start-zone centre is x0 + R phi. 24 steps of 0.1 m
# on R = 0.6 m: the helix turns 4 rad, past pi.
SPIRAL_SPEC = "spiral:radius=0.6,tread=0.1,steps=24,step_height=0.015,approach=0.5"
X0, R = 0.75, 0.6


def _on_helix(phi, lateral=0.0, z=0.06):
    r = R - lateral                       # + lateral = left of travel = towards the centre
    return (X0 + r * math.sin(phi), R - r * math.cos(phi), z)


@pytest.mark.parametrize("phi0", [0.5, math.pi - 0.04])
def test_stride_signals_spiral_follows_the_turn(phi0):
    """On the spiral a stride along the helix through dphi = 0.08 rad (4.8 cm of arc on R = 0.6 m),
    the trunk turning with it and climbing one 15 mm step: forward = R dphi = 0.048 m (arc length,
    not the chord or dx), yaw change +0.08 rad (left), heading deviation 0 (the robot turned as
    the path did), upward 0.015 m. At phi0 = pi - 0.04 the yaw crosses +pi (3.10 -> -3.10) while
    the path's heading goes on to 3.18 rad: still a turn of +0.08 and no deviation."""
    sp = SimTerrain(SPIRAL_SPEC)
    dphi = 0.08
    start = _state(sp, _on_helix(phi0, z=0.075), phi0, 10.0)
    end = _state(sp, _on_helix(phi0 + dphi, z=0.090), phi0 + dphi, 10.8)
    s = stride_signals(start, end, 0.0, 0.0)
    assert s.forward_velocity == pytest.approx(R * dphi, abs=1e-9)
    assert s.upward_velocity == _approx(0.015)
    assert s.yaw_rate == _approx(dphi)
    assert s.heading_deviation == _approx(0.0)
    assert s.lateral_offset == _approx(0.0)


def test_stride_signals_spiral_going_straight_deviates_by_the_turn():
    """On the spiral a robot that keeps its yaw (pi - 0.04) while the path turns by 0.08 rad under it
    has yaw change 0 and heading deviation 0.08 rad; one that turns twice as much (0.16 rad) also
    deviates by 0.08. Ending 5 cm inside the centre line (towards the helix centre = left of the
    direction of travel) is a lateral offset of +0.05 m; the progress is still R dphi."""
    sp = SimTerrain(SPIRAL_SPEC)
    phi0, dphi = math.pi - 0.04, 0.08
    start = _state(sp, _on_helix(phi0), phi0, 0.0)
    straight = stride_signals(start, _state(sp, _on_helix(phi0 + dphi, lateral=0.05), phi0, 0.8), 0.0, 0.0)
    assert straight.yaw_rate == _approx(0.0)
    assert straight.heading_deviation == _approx(dphi)
    assert straight.lateral_offset == _approx(0.05)
    assert straight.forward_velocity == _approx(R * dphi)
    over = stride_signals(start, _state(sp, _on_helix(phi0 + dphi), phi0 + 2 * dphi, 0.8), 0.0, 0.0)
    assert over.yaw_rate == _approx(2 * dphi)
    assert over.heading_deviation == _approx(dphi)


def test_stride_signals_heading_deviation_is_the_smaller_angle():
    """The heading deviation is an angle between two directions, so at most pi: on the spiral
    (path turning +0.08 rad) a robot that swings round by -3.10 rad (right, nearly about-face)
    deviates by 2 pi - 3.18 = 3.1032 rad (the short way round), not by 3.18 rad."""
    sp = SimTerrain(SPIRAL_SPEC)
    phi0, dphi = 0.5, 0.08
    s = stride_signals(_state(sp, _on_helix(phi0), phi0, 0.0), _state(sp, _on_helix(phi0 + dphi), phi0 - 3.10, 0.8),
                       0.0, 0.0)
    assert s.yaw_rate == _approx(-3.10)
    assert s.heading_deviation == _approx(2 * math.pi - 3.18)
