"""fall_report: the ticks before each fall of an evaluation episode."""
import dataclasses

import pytest

from nermo_policy.fall_report import LEGS, fall_events, feet_in, format_event, main, summary
from nermo_policy.policy_io import OpenLoopPolicy
from nermo_policy.reward import RewardTask


def test_feet_in_reads_the_foot_geoms_of_the_contacts():
    assert feet_in(["rh_foot>floor", "lh_shank>step_up_0", "lf_foot>step_up_1"]) == ("lf", "rh")
    assert feet_in(["tail>wall_right"]) == ()


def test_a_forced_fall_is_reported_at_its_peak_with_the_contacts_before_it():
    strict = dataclasses.replace(RewardTask.for_terrain("flat"), fall_roll_rate=0.3)   # the trot rocks past 0.3
    events, n = fall_events(OpenLoopPolicy(), "flat", [5, 6], lookback=4, task=strict, gait="trot")
    assert n == 2 and [e.seed for e in events] == [5, 6]
    for e in events:
        assert e.by_roll_rate and abs(e.peak_roll_rate) > 0.3
        assert 0 < len(e.ticks) <= 4 and e.ticks[-1].roll_rate == e.peak_roll_rate
        assert all(abs(t.roll_rate) <= abs(e.peak_roll_rate) for t in e.ticks)
        assert set(e.feet_down) <= set(LEGS) and e.feet_down == feet_in(e.ticks[-1].contacts)
        assert all(">" in c for t in e.ticks for c in t.contacts)
        assert any(c.endswith(">floor") for t in e.ticks for c in t.contacts)
        assert f"seed {e.seed}: fell in stride {e.strides}" in format_event(e)
    assert summary(events, n).startswith("2 falls in 2 episodes; by roll rate 2, by tilt 0")


def test_no_fall_no_event():
    events, n = fall_events(OpenLoopPolicy(), "flat", [5], gait="trot")      # the trot peaks ~3.4 < 6 rad/s
    assert events == [] and n == 1
    assert "0 falls in 1 episodes" in summary(events, n)


def test_cli_rejects_a_bad_terrain_and_a_missing_policy(capsys, tmp_path):
    with pytest.raises(SystemExit) as exc:
        main(["--policy", "open-loop", "--terrain", "stairs:step_height=banana"])
    assert exc.value.code == 2 and "step_height" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["--policy", str(tmp_path / "nothing"), "--terrain", "flat"])
    assert exc.value.code == 2 and "no policy at" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["--policy", "open-loop", "--terrain", "flat", "--episodes", "0"])
    assert exc.value.code == 2


def test_recovery_replays_the_same_fall_and_walks_on():
    from nermo_policy.fall_report import recovery
    ramp = "ramp:slope_deg=5"             # walls: the open-loop trot cannot drift off the line
    strict = dataclasses.replace(RewardTask.for_terrain("ramp"), fall_roll_rate=0.3)
    (event,), _ = fall_events(OpenLoopPolicy(), ramp, [5], task=strict, gait="trot")
    rec = recovery(OpenLoopPolicy(), ramp, event, strides_after=3, gait="trot")
    assert rec.seed == 5 and rec.strides_after == 3
    assert rec.replayed_peak == pytest.approx(abs(event.peak_roll_rate))      # the same motion up to the fall
    assert 0.3 < rec.max_roll_rate_after < 6.0 and not rec.tipped_over       # a trot rocks past 0.3 rad/s, stands
    assert not rec.reached_goal                                               # 3 strides more are not 3 m
    far = recovery(OpenLoopPolicy(), ramp, event, strides_after=60, gait="trot")
    assert far.strides_after < 60 and far.reached_goal                        # the trot climbs the 5 deg ramp
    from nermo_policy.fall_report import recovery_summary
    assert recovery_summary([rec], 3).startswith("replayed with the fall rule off for 3 strides: 1 recovered, 0 tipped over")
    assert recovery_summary([rec, far], 3).endswith("1 reached the goal within the protocol's strides")


def test_cli_prints_the_summary(capsys):
    assert main(["--policy", "open-loop", "--terrain", "flat", "--seed", "5", "--episodes", "1",
                 "--recovery", "1", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "0 falls in 1 episodes" in out and "0 recovered, 0 tipped over" in out
