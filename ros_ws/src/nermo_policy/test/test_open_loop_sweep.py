"""The open-loop sweep of docs/decoder.md ("Limit: 15 mm steps"): it ranks what it measures."""
import pytest

from nermo_policy.decoder import ActionBounds
from nermo_policy.open_loop_sweep import main, run_setting, sweep


def test_a_walking_action_travels_and_standing_does_not():
    walk = run_setting("flat", "walk", 0.025, 0.025, 0.45, 1.2, episodes=1)
    stand = run_setting("flat", "walk", 0.0, 0.0, 0.0, 1.2, episodes=1)
    assert walk.median_progress > 1.0, walk
    assert abs(stand.median_progress) < 0.05 and stand.successes == 0, stand


def test_sweep_ranks_settings_best_first_and_sweeps_the_hind_lift_separately():
    rows = sweep("flat", ["walk"], [0.025], [0.0, 0.025], [0.0, 0.45], [1.2], episodes=1)
    assert len(rows) == 4
    assert {(r.rho_front, r.rho_hind) for r in rows} == {(0.025, 0.0), (0.025, 0.025)}
    keys = [(r.successes, r.median_progress) for r in rows]
    assert keys == sorted(keys, reverse=True)
    assert rows[-1].theta == 0.0                     # no sweep, no travel: last


def test_cli_rejects_a_bad_terrain_and_out_of_bounds_values(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--terrain", "stairs:step_height=banana", "--episodes", "1"])
    assert exc.value.code == 2 and "step_height" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["--terrain", "flat", "--rho", "0.05"])
    assert exc.value.code == 2 and "outside the action limits" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["--terrain", "flat", "--theta", "1.2"])
    assert exc.value.code == 2 and "--theta [1.2] outside the action limits [0.0, 1.0]" in capsys.readouterr().err


def test_a_fixed_action_may_use_the_limits_beyond_the_policy_range():
    from nermo_policy.env import NermoTerrainEnv
    from nermo_policy.open_loop_sweep import _envelope, _normalised_action
    b = ActionBounds.load()
    assert b.high[4] < 0.9 <= b.limit_high[4]
    env = NermoTerrainEnv("flat", seed=0, gait="walk", action_bounds=_envelope("walk"))
    a = _normalised_action(env, 0.02, 0.02, 0.9, 1.0)
    assert env.bounds.to_physical(a)[4:8] == pytest.approx([0.9] * 4)
    # in a gait with a body surge the envelope is the surge's share of theta smaller, and the env runs
    surge = NermoTerrainEnv("flat", seed=0, gait="walk_step_surge", action_bounds=_envelope("walk_step_surge"))
    assert surge.bounds.high[4] == pytest.approx(b.limit_high[4] - 0.08)


def test_cli_prints_the_ranking(capsys):
    assert main(["--terrain", "flat", "--gaits", "walk", "--rho", "0.025", "--theta", "0.45",
                 "--frequency", "1.2", "--episodes", "1"]) == 0
    out = capsys.readouterr().out
    assert "1 fixed actions x 1 episodes" in out and "farthest any fixed action got" in out


def test_trace_shows_where_the_feet_press_on_a_riser():
    from nermo_policy.open_loop_sweep import trace_setting
    rows = trace_setting("stairs:step_height=0.015", "walk", 0.025, 0.025, 0.45, 1.2, max_strides=14)
    assert [r.stride for r in rows] == list(range(14))
    xs = [r.position[0] for r in rows]
    assert xs[9] - xs[0] > 0.3                       # it walks up to the stairs ...
    pressed = {k for r in rows for k in r.side_contacts}
    assert any(k.endswith(">step_up_0") for k in pressed), pressed   # ... and meets the first riser
    assert all(">" in k and not k.startswith("step") for k in pressed)
    flat = trace_setting("flat", "walk", 0.025, 0.025, 0.45, 1.2, max_strides=5)
    assert not any(r.side_contacts for r in flat)    # nothing vertical to press on in open field


def test_trace_cli_takes_one_setting(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--terrain", "flat", "--trace"])
    assert exc.value.code == 2 and "one value for --gaits, --rho, --theta, --frequency" in capsys.readouterr().err


def test_the_step_over_swing_climbs_15_mm_steps_where_the_walk_stays_at_the_bottom():
    """docs/decoder.md, "Limit: 15 mm steps": the same fixed action with the walk's half-sine lift
    stays on the first steps; with walk_step's lift (full height until late in the swing) the
    base gets onto the top tread (5 x 15 mm up: base z ~0.14 m against ~0.066 m on the floor)."""
    from nermo_policy.open_loop_sweep import trace_setting
    tops = {gait: max(r.position[2] for r in trace_setting("stairs:step_height=0.015", gait, 0.025, 0.025,
                                                           0.6, 1.2, max_strides=34))
            for gait in ("walk", "walk_step")}
    assert tops["walk_step"] > 0.135 and tops["walk"] < 0.11, tops


def test_gait_variants_are_a_further_axis_of_the_grid_and_are_what_the_robot_walks():
    from nermo_policy.decoder import GAITS
    from nermo_policy.open_loop_sweep import gait_grid
    grid = gait_grid(["walk_step"], duties=[0.85, 0.9], lift_rises=[0.3], lift_falls=[0.1, 0.2])
    assert [g.name for g in grid] == ["walk_step[duty=0.85,lift=0.3/0.1]", "walk_step[duty=0.85,lift=0.3/0.2]",
                                      "walk_step[duty=0.9,lift=0.3/0.1]", "walk_step[duty=0.9,lift=0.3/0.2]"]
    assert gait_grid(["walk", "trot"]) == ["walk", "trot"]          # no variant asked: the named gaits
    surges = gait_grid(["walk_step"], surges=[0.05, 0.1], surge_phases=[1.5708])
    assert [(g.name, g.surge) for g in surges] == [("walk_step[surge=0.05@1.57]", 0.05), ("walk_step[surge=0.1@1.57]", 0.1)]
    # a slower stance changes the walk: the same fixed action on flat ground covers another distance
    plain, slow = (run_setting("flat", g, 0.025, 0.025, 0.6, 1.0, episodes=1)
                   for g in ("walk_step", gait_grid(["walk_step"], duties=[0.9])[0]))
    assert slow.gait == "walk_step[duty=0.9]" and plain.gait == "walk_step"
    assert abs(slow.median_progress - plain.median_progress) > 0.05, (plain, slow)
    same = run_setting("flat", gait_grid(["walk_step"], duties=[0.75])[0], 0.025, 0.025, 0.6, 1.0, episodes=1)
    assert same.median_progress == plain.median_progress              # its own duty: the same walk, bit for bit
    assert GAITS["walk_step"].duty_factor == 0.75                     # the named gait is untouched


def test_cli_rejects_bad_gait_variants(capsys):
    for args, said in ((["--duty", "1.0"], "strictly between 0 and 1"),
                       (["--lift-rise", "0.5"], "both --lift-rise and --lift-fall"),
                       (["--lift-rise", "0.7", "--lift-fall", "0.5"], "rise + fall <= 1"),
                       (["--sway", "-0.1"], "amplitude >= 0"),
                       (["--surge", "-0.1"], "amplitude >= 0 rad"),
                       (["--surge", "0.1", "--theta", "0.95"], "beyond 0.9 rad, the limit in gait walk[surge=0.1@0]")):
        with pytest.raises(SystemExit) as exc:
            main(["--terrain", "flat", "--gaits", "walk", "--episodes", "1", *args])
        assert exc.value.code == 2 and said in capsys.readouterr().err, args
    with pytest.raises(SystemExit) as exc:
        main(["--terrain", "flat", "--trace", "--gaits", "walk", "--rho", "0.02", "--theta", "0.5",
              "--frequency", "1", "--duty", "0.8", "0.9"])
    assert exc.value.code == 2 and "one value for --duty" in capsys.readouterr().err
