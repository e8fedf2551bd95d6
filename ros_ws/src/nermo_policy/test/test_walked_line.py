"""walked_line: where on the climb a policy walks and what that line asks of it."""
from pathlib import Path
import pytest

from nermo_sim.terrain import Terrain
from nermo_policy.policy_io import load_policy
from nermo_policy.reward import RewardTask
from nermo_policy.walked_line import line_demand, main, report, walked_line

ROOT = Path(__file__).resolve().parents[4]     # the repository: colcon test runs from the package folder


def test_the_line_decides_the_spiral_tread_and_path_but_not_the_straight_ones():
    spiral, stairs = Terrain("spiral:step_height=0.015"), Terrain("stairs:step_height=0.015")
    task_sp, task_st = RewardTask.for_terrain("spiral"), RewardTask.for_terrain("stairs")
    first, tread, steps = spiral.flight_up()
    inside = line_demand(spiral, task_sp, 0.1)                      # 0.1 m inside the 0.6 m radius
    assert inside.tread == pytest.approx(0.10 * 0.5 / 0.6)
    assert inside.path == pytest.approx(first + 24 * 0.10 * 0.5 / 0.6)
    assert inside.speed_needed == pytest.approx(inside.path / 60)
    centre = line_demand(spiral, task_sp, 0.0)
    assert centre.path == pytest.approx(3.15) and inside.path < centre.path < line_demand(spiral, task_sp, -0.1).path
    assert line_demand(stairs, task_st, 0.1).path == line_demand(stairs, task_st, -0.1).path == 3.0


def test_a_policy_on_its_stairs_is_measured_only_on_the_climb():
    line = walked_line(load_policy(ROOT / "policies/stairs10"), "stairs:step_height=0.01", range(2000, 2002))
    assert line.seeds == 2 and len(line.offsets) == len(line.strides) > 5
    assert all(abs(o) < 0.2 for o in line.offsets)                 # inside the corridor
    assert 0.005 < sum(line.strides) / len(line.strides) < 0.07     # it climbs, within the gait's 67 mm sweep
    assert set(line.successful_strides) <= set(line.strides)
    text = report(line, Terrain("stairs:step_height=0.01"), RewardTask.for_terrain("stairs"))
    assert "| 50 % |" in text and "speed on the climb, all episodes" in text
    # how each episode ended, as ./nermo eval counts it (the same seeds, the same policy)
    from nermo_policy.evaluate import evaluate
    res = evaluate(load_policy(ROOT / "policies/stairs10"), "stairs:step_height=0.01", 2, seed=2000, progress=False)
    assert list(line.outcomes) == [e["reason"] for e in res["episodes"]]
    n_ok = line.outcomes.count("success")
    assert (f"{n_ok} reached the goal" in text) == (n_ok > 0) and text.splitlines()[-1].startswith("episodes: ")


def test_cli_rejects_a_terrain_without_steps(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--policy", str(ROOT / "policies/ramp5"), "--terrain", "ramp:slope_deg=5", "--episodes", "1"])
    assert exc.value.code == 2 and "has no steps up" in capsys.readouterr().err


def test_the_pace_budget_counts_the_strides_the_path_takes_at_the_measured_paces():
    from nermo_policy.walked_line import WalkedLine, pace_budget
    spiral, task = Terrain("spiral:step_height=0.015"), RewardTask.for_terrain("spiral")
    first, tread, steps = spiral.flight_up()                        # 0.75 m, then 24 x 0.10 m up to the platform
    line = WalkedLine(1, (0.0,), (0.03,), (), approach_progress=(0.05, 0.05), climb_progress=(0.02, 0.03))
    rows = pace_budget(line, spiral, task)
    # 0.75 m at 50 mm/stride = 15 strides, 2.40 m at 25 mm/stride = 96: 111; the whole 3.15 m at 50: 63
    assert "approach 50.0 mm/stride" in rows[0] and "climb 25.0 mm/stride" in rows[0] and "needs 52.5" in rows[0]
    assert rows[1].startswith("at these paces the goal takes 111 strides") and "in 96" in rows[1] and "in 15" in rows[1]
    assert rows[1].endswith("approach pace: 63")
    assert pace_budget(WalkedLine(1, (), (), ()), spiral, task) == []    # nothing measured: no budget
    from nermo_policy.walked_line import outcome_line
    assert outcome_line(WalkedLine(4, (), (), (), outcomes=("fell", "timeout", "fell", "success"))) == \
        "episodes: 1 reached the goal, 2 fell, 1 timed out"
    measured = walked_line(load_policy(ROOT / "policies/stairs10"), "stairs:step_height=0.01", range(2000, 2001))
    assert measured.approach_progress and measured.climb_progress
    assert 0.02 < sum(measured.approach_progress) / len(measured.approach_progress) < 0.09
