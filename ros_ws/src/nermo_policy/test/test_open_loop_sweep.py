"""The open-loop sweep of docs/decoder.md ("Limit: 15 mm steps"): it ranks what it measures."""
import pytest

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
    assert exc.value.code == 2 and "outside the action bounds" in capsys.readouterr().err


def test_cli_prints_the_ranking(capsys):
    assert main(["--terrain", "flat", "--gaits", "walk", "--rho", "0.025", "--theta", "0.45",
                 "--frequency", "1.2", "--episodes", "1"]) == 0
    out = capsys.readouterr().out
    assert "1 fixed actions x 1 episodes" in out and "farthest any fixed action got" in out
