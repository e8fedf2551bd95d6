"""Decoder core: foot trajectory, IK round trip, trot phases, gait clock, bounds, timeouts."""
import math

import numpy as np
import pytest

from nermo_sim.kinematics import LegKinematics, standing_pose
from nermo_sim.robot import LEG_ORDER, load_description
from nermo_policy.decoder import (ACTION_SIZE, BASELINE_GAIT, GAITS, OPEN_LOOP_TROT, STAND, TROT_PHASE_OFFSETS, ActionBounds,
                                  ActionBoundsError, Decoder, GaitClock, PolarAction, foot_polar,
                                  limits_in_gait, swing_lift)

DESC = load_description()
KIN = LegKinematics(DESC)
R0 = DESC.leg.neutral_radius


def leg_feet(decoder, targets):
    """FK of the 13 targets -> per-leg (r, psi)."""
    q1 = targets[decoder.hip_idx]
    q2 = targets[decoder.knee_idx]
    return KIN.polar_forward(q1, q2)


def test_foot_polar_shape_of_one_stride():
    theta, rho = 0.4, 0.012
    phases = np.linspace(0, 2 * math.pi, 400, endpoint=False)
    r, psi = foot_polar(phases, rho, theta, R0)
    stance = phases < math.pi
    assert np.allclose(r[stance], R0)                       # stance on the neutral radius
    assert psi[0] == pytest.approx(theta)                   # stance starts forward
    assert np.all(np.diff(psi[stance]) < 0)                 # and sweeps backwards linearly
    assert np.allclose(np.diff(psi[stance]), np.diff(psi[stance])[0])
    mid = np.argmin(np.abs(phases - 1.5 * math.pi))
    assert r[mid] == pytest.approx(R0 - rho, abs=1e-6)      # full lift at mid-swing
    assert np.all(np.diff(psi[~stance]) > 0)                # swing returns forward
    assert psi[~stance][0] == pytest.approx(-theta, abs=1e-9)
    # the trajectory is closed: the end of swing meets the start of stance
    r_end, psi_end = foot_polar(2 * math.pi - 1e-9, rho, theta, R0)
    assert psi_end == pytest.approx(theta, abs=1e-6) and r_end == pytest.approx(R0, abs=1e-6)


@pytest.mark.parametrize("gait", sorted(GAITS))
def test_ik_round_trip_through_the_decoder(gait):
    dec = Decoder(start_mode="open_loop", gait=gait)
    action = PolarAction(np.array([0.02, 0.01, 0.015, 0.005]), np.array([0.6, 0.3, 0.5, 0.1]), np.full(4, 1.0))
    for phase in np.linspace(0, 2 * math.pi, 37, endpoint=False):
        q, clipped = dec.targets_at(phase, action)
        assert clipped == 0
        r, psi = leg_feet(dec, q)
        r_cmd, psi_cmd = foot_polar(phase + GAITS[gait].phase_offsets, action.rho, action.theta, R0,
                                    psi0=GAITS[gait].surge_offset(phase),
                                    duty=GAITS[gait].duty_factor, lift_profile=GAITS[gait].lift_profile)
        assert np.allclose(r, r_cmd, atol=1e-9) and np.allclose(psi, psi_cmd, atol=1e-9)
        others = np.setdiff1d(np.arange(13), np.r_[dec.hip_idx, dec.knee_idx])
        if GAITS[gait].spine_sway:                           # walk_sway: the spine is the gait's (test below)
            others = np.setdiff1d(others, [dec.spine_idx])
        assert np.all(q[others] == 0.0)                      # spine, head, tail held at 0


def test_trot_phase_relations():
    assert np.allclose(GAITS[BASELINE_GAIT].phase_offsets, TROT_PHASE_OFFSETS) and GAITS["trot"].duty_factor == 0.5
    dec = Decoder(start_mode="open_loop", gait="trot")
    a = OPEN_LOOP_TROT
    for phase in np.linspace(0, 2 * math.pi, 16, endpoint=False):
        q, _ = dec.targets_at(phase, a)
        r, psi = leg_feet(dec, q)
        lf, rf, lh, rh = (LEG_ORDER.index(n) for n in ("LF", "RF", "LH", "RH"))
        assert psi[lf] == pytest.approx(psi[rh]) and r[lf] == pytest.approx(r[rh])   # diagonal pair 1
        assert psi[rf] == pytest.approx(psi[lh]) and r[rf] == pytest.approx(r[lh])   # diagonal pair 2
        q_half, _ = dec.targets_at(phase + math.pi, a)                               # half a stride later
        r2, psi2 = leg_feet(dec, q_half)
        assert psi2[rf] == pytest.approx(psi[lf], abs=1e-9) and r2[rf] == pytest.approx(r[lf], abs=1e-9)
    # at phase 0 the pairs are in opposite halves: LF starts stance, RF starts swing
    q, _ = dec.targets_at(0.0, a)
    r, psi = leg_feet(dec, q)
    assert psi[0] == pytest.approx(a.theta[0]) and psi[1] == pytest.approx(-a.theta[1])


def test_walk_keeps_three_feet_down_and_lifts_in_lateral_sequence():
    dec = Decoder(start_mode="open_loop", gait="walk")
    assert dec.gait.name == "walk" and dec.gait.duty_factor == 0.75
    a = PolarAction.uniform(0.02, 0.5, 1.0)
    n = 400
    lifted = np.zeros((n, 4), bool)
    for k, phase in enumerate(2 * math.pi * np.arange(n) / n):
        q, _ = dec.targets_at(phase, a)
        r, _ = leg_feet(dec, q)
        lifted[k] = r < R0 - 1e-6
    assert lifted.sum(axis=1).max() == 1                 # never more than one foot in the air
    assert np.allclose(lifted.mean(axis=0), 0.25, atol=0.01)   # each foot swings a quarter stride
    first = [int(np.argmax(lifted[:, i])) for i in range(4)]   # lift-off tick per leg LF, RF, LH, RH
    assert first[2] < first[0] < first[3] < first[1]     # LH, LF, RH, RF


def test_foot_polar_duty_factor_splits_stance_and_swing():
    phases = np.linspace(0, 2 * math.pi, 800, endpoint=False)
    r, psi = foot_polar(phases, 0.02, 0.5, R0, duty=0.75)
    stance = phases < 1.5 * math.pi
    assert np.allclose(r[stance], R0) and np.all(r[~stance][1:] < R0)
    assert psi[0] == pytest.approx(0.5) and np.all(np.diff(psi[stance]) < 0)
    mid = np.argmin(np.abs(phases - 1.75 * math.pi))
    assert r[mid] == pytest.approx(R0 - 0.02, abs=1e-6)
    with pytest.raises(ValueError, match="gait must be one of"):
        Decoder(gait="gallop")


def test_step_over_lift_profile_is_up_early_and_down_late():
    s = np.linspace(0.0, 1.0, 201)
    np.testing.assert_array_equal(swing_lift(s), np.sin(math.pi * s))       # None: the half sine
    g = swing_lift(s, (0.4, 0.15))
    assert g[0] == 0.0 and g[-1] == pytest.approx(0.0, abs=1e-12)          # leaves and lands on the stance path
    assert np.all(g[(s >= 0.4) & (s <= 0.85)] == pytest.approx(1.0))        # full lift from 40 % to 85 % of the swing
    assert np.all(np.diff(g[s <= 0.4]) > 0) and np.all(np.diff(g[s >= 0.85]) < 0)
    assert np.all(g >= swing_lift(s) - 1e-12)                              # never lower than the half sine


def test_walk_step_is_the_walk_with_the_feet_higher_late_in_the_swing():
    action = PolarAction.uniform(0.025, 0.6, 1.2)
    walk, step = Decoder(gait="walk"), Decoder(gait="walk_step")
    assert np.allclose(walk.phase_offsets, step.phase_offsets) and step.gait.duty_factor == walk.gait.duty_factor
    phases = np.linspace(0, 2 * math.pi, 400, endpoint=False)
    r_w, psi_w = foot_polar(phases, 0.025, 0.6, R0, duty=0.75)
    r_s, psi_s = foot_polar(phases, 0.025, 0.6, R0, duty=0.75, lift_profile=step.gait.lift_profile)
    np.testing.assert_array_equal(psi_w, psi_s)                             # same sweep; only the lift differs
    stance = phases < 1.5 * math.pi
    np.testing.assert_array_equal(r_w[stance], r_s[stance])
    late = (phases - 1.5 * math.pi) / (0.5 * math.pi) >= 0.8                 # last fifth of the swing
    late &= phases < 2 * math.pi - 0.02
    assert np.all(r_s[late] < r_w[late])                                   # foot higher where a riser stands
    tw, _ = walk.stride_table(100, action)
    ts, _ = step.stride_table(100, action)
    assert not np.array_equal(tw, ts) and np.array_equal(tw[:, walk.spine_idx], ts[:, step.spine_idx])


def test_gait_clock_boundaries_and_phase_continuity():
    clock = GaitClock(1.25, dt=0.01)
    starts, phases = [], []
    freqs = {0: 1.25, 3: 2.0, 5: 0.5, 6: 1.3}
    t = 0.0
    for k in range(1000):
        t = k * 0.01
        if clock.tick(t):
            starts.append((clock.stride_index, t, clock.period))
            if clock.stride_index + 1 in freqs:       # change the frequency mid-stride
                clock.set_frequency(freqs[clock.stride_index + 1])
        phases.append(clock.phase)
    # periods: stride 0 at 1.25 Hz (80 ticks); a change takes effect at the NEXT boundary
    periods = {i: p for i, _, p in starts}
    assert periods[0] == pytest.approx(0.8) and periods[1] == pytest.approx(0.8)
    assert periods[3] == pytest.approx(0.5) and periods[5] == pytest.approx(2.0)
    assert periods[6] == pytest.approx(round(1 / 1.3 / 0.01) * 0.01)
    # each stride lasts exactly its period: the next one starts period seconds later
    for (i, t0, p), (j, t1, _) in zip(starts, starts[1:]):
        assert j == i + 1 and t1 - t0 == pytest.approx(p)
    # phase continuity: the phase never jumps except through 2 pi == 0
    d = np.diff(np.unwrap(phases))
    assert np.all(d > 0) and np.all(d <= 2 * math.pi * 0.01 * 2.0 + 1e-9)


def test_time_going_back_starts_a_new_stride_that_spans_no_jump():
    """A simulation reset under ROS time makes the node's clock jump back: the stride in progress
    ends there (counted) and the next one has no previous start, so perception cuts no window
    across the jump; the stride index goes on. The env's NaN times between boundaries never count."""
    dec = Decoder(start_mode="open_loop")
    infos = [r.stride for k in range(150) if (r := dec.tick(100.0 + k * 0.01)).stride is not None]
    assert [i.stride_index for i in infos] == [0, 1] and dec.counters.clock_jumps_back == 0
    jump = dec.tick(5.0)
    assert dec.counters.clock_jumps_back == 1
    assert jump.stride is not None and jump.stride.stride_index == 2 and jump.stride.start == 5.0
    assert math.isnan(jump.stride.previous_start)
    later = [r.stride for k in range(1, 150) if (r := dec.tick(5.0 + k * 0.01)).stride is not None]
    assert later[0].stride_index == 3 and later[0].previous_start == 5.0 and dec.counters.clock_jumps_back == 1
    dec.tick(math.nan)
    dec.tick(7.0)
    assert dec.counters.clock_jumps_back == 1
    # the cut stride does not count towards the action watchdog: an action every stride keeps it at 0
    # (each action arrives 3 ticks after its boundary, as a policy's answer does; the jump comes 1 tick in)
    fed, t, due = Decoder(start_mode="stand"), 100.0, None
    while True:
        if fed.tick(t).stride is not None:
            due = 3
            if fed.clock.stride_index == 3:
                break
        t += 0.01
        due = None if due is None else due - 1
        if due == 0:
            fed.submit(OPEN_LOOP_TROT)
    fed.tick(t + 0.01)
    assert fed.strides_without_action == 0
    fed.tick(5.0)
    assert fed.counters.clock_jumps_back == 1 and fed.strides_without_action == 0


def test_action_normalisation_both_ways():
    b = ActionBounds.load()
    rng = np.random.default_rng(0)
    a = rng.uniform(-1, 1, ACTION_SIZE)
    p = b.to_physical(a)
    assert np.all(p >= b.low) and np.all(p <= b.high)
    assert np.allclose(b.to_normalised(p), a)
    assert np.allclose(b.to_physical(-np.ones(12)), b.low) and np.allclose(b.to_physical(np.ones(12)), b.high)
    assert np.allclose(b.to_physical(b.to_normalised(OPEN_LOOP_TROT.as_vector())), OPEN_LOOP_TROT.as_vector())
    assert np.allclose(b.to_physical(np.zeros(12))[:4], 0.5 * (b.low[:4] + b.high[:4]))


def test_bounds_allow_the_sweep_and_lift_the_tasks_need_and_stay_in_joint_limits():
    b = ActionBounds.load()
    theta_max, rho_max = b.high[4], b.high[0]
    sweep = 2 * R0 * math.sin(theta_max)
    assert sweep >= 0.05                    # >= 5 cm per stride (3 m in 60 strides)
    assert rho_max >= 0.015                 # >= 15 mm lift (the highest step)
    # the whole envelope (the limits a run's range may widen to, less a gait's surge) stays inside the
    # joint limits, in every gait
    for gait in GAITS:
        dec = Decoder(start_mode="open_loop", gait=gait)
        g = GAITS[gait]
        assert dec.limits.limit_high[4] == pytest.approx(min(b.limit_high[4] - g.surge, g.theta_limit or math.inf))
        assert dec.limits.limit_high[0] == pytest.approx(min(b.limit_high[0], g.rho_limit or math.inf))
        for extreme in (PolarAction.from_vector(b.high), PolarAction.from_vector(dec.limits.limit_high)):
            for phase in np.linspace(0, 2 * math.pi, 200, endpoint=False):
                q, clipped = dec.targets_at(phase, extreme)
                assert clipped == 0, f"extreme action {extreme} needs joint clipping at phase {phase} ({gait})"
    dec = Decoder(start_mode="open_loop")
    extreme = PolarAction.from_vector(b.high)
    # the foot really sweeps that far: FK of the extreme stance
    o = dec.phase_offsets[0]                                   # LF: its stance starts at clock phase -o
    q_front, _ = dec.targets_at(-o, extreme)
    q_back, _ = dec.targets_at(2 * math.pi * dec.gait.duty_factor - o - 1e-9, extreme)
    x_front, _ = KIN.forward(q_front[dec.hip_idx[0]], q_front[dec.knee_idx[0]])
    x_back, _ = KIN.forward(q_back[dec.hip_idx[0]], q_back[dec.knee_idx[0]])
    assert x_front - x_back >= 0.05


def test_stand_action_is_the_standing_pose():
    dec = Decoder()
    pose = standing_pose(DESC)
    for phase in (0.0, 1.0, 4.0):
        q, _ = dec.targets_at(phase, STAND)
        assert np.allclose(q, [pose[n] for n in DESC.joint_names])


def test_bad_actions_are_clipped_or_rejected_and_counted():
    dec = Decoder(start_mode="open_loop")
    v = OPEN_LOOP_TROT.as_vector()
    v[4] = 5.0            # theta far too large
    v[8] = 0.01           # frequency too low
    assert dec.submit(v)
    assert dec.counters.action_values_clipped == 2
    dec.tick(0.0)
    # clipped to the physical limits (the envelope), not to the policy range
    assert dec.action.theta[0] == pytest.approx(dec.bounds.limit_high[4]) and dec.bounds.limit_high[4] > dec.bounds.high[4]
    assert dec.action.frequency[0] == pytest.approx(0.5)
    bad = OPEN_LOOP_TROT.as_vector()
    bad[2] = np.nan
    assert not dec.submit(bad)
    assert not dec.submit(np.full(12, np.inf))
    assert not dec.submit(np.zeros(5))
    assert dec.counters.actions_rejected == 3
    dec.tick(0.01)
    assert dec.action.theta[0] == pytest.approx(dec.bounds.limit_high[4])   # the rejected ones changed nothing


def test_action_takes_effect_one_tick_later_and_frequency_at_the_boundary():
    dec = Decoder(start_mode="stand")
    r = dec.tick(0.0)
    assert r.stride is not None and r.stride.stride_index == 0 and r.standing
    fast = PolarAction.uniform(0.01, 0.4, 2.0)
    dec.submit(fast)
    assert dec.action is STAND                               # nothing changes before the next tick
    r = dec.tick(0.01)
    assert not r.standing and np.allclose(dec.action.theta, 0.4)
    assert dec.clock.period == pytest.approx(0.8)            # stride 0 keeps its 1.25 Hz period
    k = 1
    while True:
        k += 1
        r = dec.tick(k * 0.01)
        if r.stride:
            break
    assert k == 80 and r.stride.period == pytest.approx(0.5) and r.stride.previous_start == 0.0
    assert np.allclose(r.stride.action.frequency, 2.0)


def test_timeouts_keep_walking_then_stand():
    dec = Decoder(start_mode="stand")
    dec.submit(OPEN_LOOP_TROT)
    events = []
    for k in range(80 * 7):
        r = dec.tick(k * 0.01)
        if r.stride:
            events.append((r.stride.stride_index, dec.stale, r.standing))
    # stride 0 got the action; strides 1, 2, 3 start without a new one
    by = {i: (stale, standing) for i, stale, standing in events}
    assert by[1] == (False, False)
    assert by[2] == (True, False) and by[3] == (True, False)     # 2 strides: keep walking, stale
    assert by[4][1] and by[5][1]                                 # 4 strides: standing
    assert dec.counters.timeouts == 1
    assert np.allclose(r.targets, dec.standing_targets)
    dec.submit(OPEN_LOOP_TROT)                                   # an action brings it back
    r = dec.tick(7 * 0.8)
    assert not r.standing and not dec.stale


def test_open_loop_start_mode_walks_without_actions_forever():
    dec = Decoder(start_mode="open_loop")
    qs = [dec.tick(k * 0.01) for k in range(80 * 6)]
    assert not any(r.standing for r in qs)
    assert dec.counters.timeouts == 0
    assert np.ptp([r.targets[dec.hip_idx[0]] for r in qs]) > 0.5


def test_bounds_file_errors_name_file_and_key(tmp_path):
    p = tmp_path / "b.yaml"
    p.write_text("rho: {low: 0, high: 0.02}\ntheta: {low: 0, high: 0.7}\n")
    with pytest.raises(ActionBoundsError, match=r"b\.yaml.*'frequency'"):
        ActionBounds.load(p)
    p.write_text("rho: {low: 0, high: 0.02}\ntheta: {low: 0, high: 0.7}\nfrequency: {low: 0.5, high: 2}\nspeed: 3\n")
    with pytest.raises(ActionBoundsError, match=r"unknown key.*speed.*allowed"):
        ActionBounds.load(p)
    p.write_text("rho: {low: 0, high: x}\ntheta: {low: 0, high: 0.7}\nfrequency: {low: 0.5, high: 2}\n")
    with pytest.raises(ActionBoundsError, match=r"'rho'"):
        ActionBounds.load(p)


def test_limits_contain_the_range_and_a_run_range_must_lie_inside_them(tmp_path):
    b = ActionBounds.load()
    assert np.all(b.limit_low <= b.low) and np.all(b.limit_high >= b.high)
    wide = b.with_range({"theta": {"low": 0.0, "high": 0.85}})
    assert wide.high[4:8] == pytest.approx([0.85] * 4) and np.array_equal(wide.high[:4], b.high[:4])
    assert np.array_equal(wide.limit_high, b.limit_high)
    assert wide.to_physical(np.ones(12))[4] == pytest.approx(0.85)
    assert b.with_range(None) is b and b.with_range({}) is b
    with pytest.raises(ActionBoundsError, match=r"'theta' \[0, 1\.5\] is outside the limits \[0, 1\]"):
        b.with_range({"theta": {"low": 0.0, "high": 1.5}})
    with pytest.raises(ActionBoundsError, match=r"rho.*theta.*frequency"):
        b.with_range({"sweep": {"low": 0.0, "high": 0.5}})
    with pytest.raises(ActionBoundsError, match=r"'theta' needs numbers with low < high"):
        b.with_range({"theta": {"low": 0.5, "high": 0.5}})
    p = tmp_path / "b.yaml"
    p.write_text("rho: {low: 0, high: 0.02}\ntheta: {low: 0, high: 0.7}\nfrequency: {low: 0.5, high: 2}\n"
                 "limits: {theta: {low: 0, high: 0.6}}\n")
    with pytest.raises(ActionBoundsError, match=r"'limits\.theta' \[0\.0, 0\.6\] must contain the range"):
        ActionBounds.load(p)
    p.write_text("rho: {low: 0, high: 0.02}\ntheta: {low: 0, high: 0.7}\nfrequency: {low: 0.5, high: 2}\n")
    plain = ActionBounds.load(p)                      # no limits: each parameter is limited to its range
    assert np.array_equal(plain.limit_high, plain.high) and np.array_equal(plain.limit_low, plain.low)


def test_tick_targets_equal_the_direct_computation_across_action_and_period_changes():
    dec = Decoder(start_mode="open_loop")
    rng = np.random.default_rng(1)
    b = dec.bounds
    for k in range(400):
        if k % 37 == 5:
            dec.submit(b.to_physical(rng.uniform(-1, 1, 12)))
        r = dec.tick(k * 0.01)
        q, _ = dec.targets_at(dec.clock.phase, dec.action)
        assert np.allclose(r.targets, q, rtol=0, atol=1e-12)


def test_task_files_name_known_gaits_and_env_uses_them():
    from nermo_policy.reward import GAIT_NAMES, RewardTask
    assert set(GAIT_NAMES) == set(GAITS)
    assert RewardTask.for_terrain("ramp").gait == "trot"
    assert RewardTask.for_terrain("stairs").gait == "walk"
    assert Decoder().gait.name == "trot"              # no task: the baseline's plain trot


def test_walk_sway_moves_the_spine_in_phase_with_the_clock_and_leaves_the_legs_as_in_the_walk():
    action = PolarAction.uniform(0.02, 0.5, 1.0)
    walk, sway = Decoder(gait="walk"), Decoder(gait="walk_sway")
    tw, _ = walk.stride_table(100, action)
    ts, _ = sway.stride_table(100, action)
    legs = np.r_[walk.hip_idx, walk.knee_idx]
    assert np.array_equal(tw[:, legs], ts[:, legs])
    others = [i for i in range(len(walk.joint_names)) if i not in set(legs) | {walk.spine_idx}]
    assert np.array_equal(tw[:, others], ts[:, others])
    g = GAITS["walk_sway"]
    phases = 2 * math.pi * np.arange(100) / 100
    np.testing.assert_allclose(ts[:, sway.spine_idx], g.spine_sway * np.sin(phases + g.spine_phase), atol=1e-12)
    assert np.all(tw[:, walk.spine_idx] == 0.0)          # the plain gaits keep the spine straight
    # the per-tick path gives the same rows as the table
    for k in (0, 37, 99):
        q, _ = sway.targets_at(phases[k], action)
        np.testing.assert_allclose(q, ts[k], atol=1e-12)


def test_a_gait_variant_changes_only_what_it_names():
    from nermo_policy.decoder import gait_variant
    base = GAITS["walk_step"]
    v = gait_variant("walk_step", duty=0.85, spine_sway=0.1, spine_phase=1.0)
    assert v.name == "walk_step[duty=0.85,sway=0.1@1]"
    assert (v.duty_factor, v.spine_sway, v.spine_phase) == (0.85, 0.1, 1.0)
    assert v.swing_start == base.swing_start and v.lift_profile == base.lift_profile
    assert gait_variant("walk") is GAITS["walk"]                      # nothing changed: the gait itself
    dec = Decoder(start_mode="open_loop", gait=v)
    assert dec.gait is v
    # each foot is in the air 15 % of the stride: its commanded radius leaves r0 only there
    phases = np.linspace(0.0, 2 * math.pi, 2000, endpoint=False)
    r, _ = foot_polar(phases, 0.025, 0.6, R0, duty=v.duty_factor, lift_profile=v.lift_profile)
    assert abs(np.mean(r < R0 - 1e-9) - 0.15) < 0.01
    with pytest.raises(ValueError, match="gait must be one of"):
        gait_variant("gallop", duty=0.8)


def test_the_body_surge_moves_every_sweep_centre_together_twice_per_stride():
    from nermo_policy.decoder import gait_variant
    surge, plain = Decoder(start_mode="open_loop", gait="walk_step_surge"), Decoder(start_mode="open_loop", gait="walk_step")
    g = surge.gait
    assert (g.surge, g.surge_phase) == (0.08, pytest.approx(0.5 * math.pi))
    assert g.swing_start == plain.gait.swing_start and g.lift_profile == plain.gait.lift_profile
    action = PolarAction(np.array([0.02, 0.01, 0.015, 0.005]), np.array([0.6, 0.3, 0.5, 0.1]), np.full(4, 1.0))
    phases = np.linspace(0, 2 * math.pi, 64, endpoint=False)
    shifts = []
    for phase in phases:
        (r_s, psi_s), (r_p, psi_p) = (leg_feet(d, d.targets_at(phase, action)[0]) for d in (surge, plain))
        np.testing.assert_allclose(r_s, r_p, atol=1e-9)                     # the lift is walk_step's
        d_psi = psi_s - psi_p
        np.testing.assert_allclose(d_psi, d_psi[0], atol=1e-9)              # all four feet shift alike
        shifts.append(d_psi[0])
    shifts = np.array(shifts)
    np.testing.assert_allclose(shifts, -0.08 * np.cos(2 * phases), atol=1e-9)   # -A sin(2 phi + pi/2)
    # the feet furthest behind the hips (the body forward) as LH and RH lift off (clock 0 and 1/2),
    # furthest ahead as LF and RF do (1/4, 3/4); no net shift over a stride
    lift_off = {leg: int(round(f * 64)) for leg, f in zip(("LF", "RF", "LH", "RH"), g.swing_start)}
    assert shifts[lift_off["LH"]] == pytest.approx(-0.08) and shifts[lift_off["RH"]] == pytest.approx(-0.08)
    assert shifts[lift_off["LF"]] == pytest.approx(0.08) and shifts[lift_off["RF"]] == pytest.approx(0.08)
    assert abs(shifts.mean()) < 1e-12
    assert not np.any(GAITS["walk_step"].surge_offset(phases))                # no surge: no shift
    v = gait_variant("walk_step", surge=0.05, surge_phase=0.0)
    assert v.name == "walk_step[surge=0.05@0]" and v.surge_offset(math.pi / 4) == pytest.approx(-0.05)
    with pytest.raises(ValueError, match="amplitude >= 0 rad"):
        gait_variant("walk_step", surge=-0.1)


def test_a_surge_gait_keeps_the_feet_inside_the_sweep_limit():
    b = ActionBounds.load()
    dec = Decoder(gait="walk_step_surge")
    assert dec.limits.limit_high[4:8] == pytest.approx(b.limit_high[4:8] - 0.08)
    assert np.array_equal(dec.limits.high, b.high) and np.array_equal(dec.limits.low, b.low)   # the range is the policy's
    assert dec.bounds is not dec.limits and dec.bounds.limit_high[4] == b.limit_high[4]
    assert Decoder(gait="walk_step").limits.limit_high[4] == b.limit_high[4]
    assert limits_in_gait(b, GAITS["walk_step"]) is b
    wide = PolarAction.uniform(0.02, 1.0, 1.0).as_vector()            # past the surge gait's limit: clipped to it
    clipped, n = dec.limits.clip(wide)
    assert n == 4 and clipped[4:8] == pytest.approx(np.full(4, b.limit_high[4] - 0.08))
    dec.submit(wide)
    assert dec.counters.action_values_clipped == 4
    # a run whose range reaches past that limit cannot use the gait
    with pytest.raises(ActionBoundsError, match="walk_step_surge.*0.92"):
        Decoder(bounds=b.with_range({"theta": {"low": 0.0, "high": 0.95}}), gait="walk_step_surge")


def test_the_early_lift_gait_keeps_its_own_envelope_and_rejects_a_range_beyond_it():
    b = ActionBounds.load()
    dec = Decoder(gait="walk_step_surge_early")                      # the policies' range (25 mm, 0.7 rad) fits
    assert dec.limits.limit_high[0] == pytest.approx(0.025) and dec.limits.limit_high[4] == pytest.approx(0.88)
    clipped, n = dec.limits.clip(PolarAction.uniform(0.03, 0.92, 1.0).as_vector())
    assert n == 8 and clipped[0] == pytest.approx(0.025) and clipped[4] == pytest.approx(0.88)
    with pytest.raises(ActionBoundsError, match="walk_step_surge_early.*rho may reach 0.025 m.*asks for 0.03"):
        Decoder(bounds=b.with_range({"rho": {"low": 0.0, "high": 0.03}}), gait="walk_step_surge_early")
    with pytest.raises(ActionBoundsError, match="walk_step_surge_early.*theta may reach 0.88 rad.*asks for 0.9"):
        Decoder(bounds=b.with_range({"theta": {"low": 0.0, "high": 0.9}}), gait="walk_step_surge_early")


@pytest.mark.parametrize("gait", sorted(GAITS))
def test_ticks_ahead_is_the_ticks_it_replaces(gait):
    """The env's block path: the rest of a stride in one slice, bit for bit n tick(nan) calls
    (targets, clip counter, the clock's tick), and the next tick is still the boundary."""
    rng = np.random.default_rng(3)
    a, b = Decoder(gait=gait), Decoder(gait=gait)
    for stride in range(12):
        act = rng.uniform(-1.2, 1.2, 12)              # beyond the bounds too: clipped targets counted
        for d in (a, b):
            d.submit_normalised(act)
        assert np.array_equal(a.tick(0.5 * stride).targets, b.tick(0.5 * stride).targets)
        n = a.ticks_to_boundary()
        one_by_one = np.array([a.tick(math.nan).targets for _ in range(n)]).reshape(n, -1)
        assert np.array_equal(b.ticks_ahead(n), one_by_one)
        assert a.counters == b.counters and a.clock.tick_in_stride == b.clock.tick_in_stride
        ta, tb = a.tick(0.5 * stride + 0.4), b.tick(0.5 * stride + 0.4)
        assert ta.stride is not None and tb.stride is not None and np.array_equal(ta.targets, tb.targets)


def test_ticks_ahead_refuses_a_boundary_or_a_pending_action():
    d = Decoder()
    d.submit_normalised(np.zeros(12))
    with pytest.raises(ValueError, match="no action pending"):
        d.ticks_ahead(1)
    d.tick(0.0)
    with pytest.raises(ValueError, match="before the next boundary"):
        d.ticks_ahead(d.ticks_to_boundary() + 1)
    assert d.ticks_ahead(0).shape == (0, 13)


def test_ticks_due_follows_a_bursty_or_jittery_clock_on_its_grid():
    from nermo_policy.decoder import MAX_CATCH_UP_TICKS, ticks_due
    ms = 1_000_000
    assert ticks_due(None, 5000 * ms) == (1, 5000 * ms, "")              # the first callback
    assert ticks_due(5000 * ms, 5010 * ms) == (1, 5010 * ms, "")
    assert ticks_due(5000 * ms, 5030 * ms) == (3, 5030 * ms, "burst")    # /clock came 3 ticks at once
    # a wall clock's late callback (16 ms) runs 2 ticks, the next one (at 20.1 ms) none: 2 in 20 ms
    n1, grid, _ = ticks_due(0, 16 * ms)
    n2, grid, _ = ticks_due(grid, int(20.1 * ms))
    n3, grid, _ = ticks_due(grid, int(30.2 * ms))
    assert (n1, n2, n3) == (2, 0, 1) and grid == 30 * ms
    # a clock slightly slower than 100 Hz: one tick per callback until the grid is half a tick behind
    grid, total, now = 0, 0, 0
    for _ in range(100):
        now += int(10.2 * ms)
        n, grid, _ = ticks_due(grid, now)
        total += n
    assert total == round(now / (10 * ms)) and abs(now - grid) <= 5 * ms
    assert ticks_due(5000 * ms, 4000 * ms) == (1, 4000 * ms, "back")     # a reset: the decoder restarts
    far = 5000 * ms + (MAX_CATCH_UP_TICKS + 1) * 10 * ms
    assert ticks_due(5000 * ms, far) == (1, far, "gap")                   # an outage is not replayed
