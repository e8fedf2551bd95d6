"""climb_survival: per-riser survival read from evaluation results."""
import json
import math

import pytest

from nermo_policy.climb_survival import SPIRAL_RISERS, climb_of, hip_offsets, main, survival

STAIRS = "stairs:step_height=0.015"


def _result(terrain, episodes, policy="policies/p/policy.npz"):
    return {"terrain": terrain, "policy": policy, "policy_kind": "npz", "success_rate": 0.0,
            "n": len(episodes), "episodes": episodes}


def _ep(reason, progress, start_x=0.0):
    return {"seed": 0, "start": [start_x, 0.0, 0.0], "success": reason == "success", "reason": reason,
            "strides": 10, "time_s": 10.0, "progress_m": progress, "return": 0.0}


def test_the_climb_runs_from_the_front_hips_at_the_first_riser_to_the_hind_hips_past_the_last():
    front, hind = hip_offsets()
    assert front > 0 and hind > 0
    c = climb_of(STAIRS, (front, hind))          # 5 steps of 0.12 m and the landing; first riser at 0.75 m
    assert c.risers == 6
    assert c.start == pytest.approx(0.75 - front) and c.end == pytest.approx(0.75 + 5 * 0.12 + hind)
    spiral = climb_of("spiral:step_height=0.015", (front, hind))
    assert spiral.risers == SPIRAL_RISERS == 25
    assert spiral.end - spiral.start == pytest.approx(24 * 0.10 + front + hind)
    with pytest.raises(ValueError, match="no steps up"):
        climb_of("ramp:slope_deg=5", (front, hind))


def test_falls_per_metre_climbed_give_the_per_riser_survival():
    front, hind = hip_offsets()
    c = climb_of(STAIRS, (front, hind))
    episodes = [_ep("fell", 1.0), _ep("fell", 0.3), _ep("success", 3.0), _ep("timeout", 1.0),
                _ep("fell", 0.5, start_x=0.2),      # from its own start: 0.7 m along the track, on the climb
                _ep("fell", 2.5)]                   # past the landing
    (row,) = survival([_result(STAIRS, episodes[:3]), _result(STAIRS, episodes[3:])])   # pooled
    assert (row.episodes, row.falls_before, row.falls_on_climb, row.falls_after) == (6, 1, 2, 1)
    climbed = (1.0 - c.start) + 0.0 + c.length + (1.0 - c.start) + (0.7 - c.start) + c.length
    assert row.climbed == pytest.approx(climbed)
    assert row.per_riser == pytest.approx(math.exp(-2 / climbed * c.length / 6))
    assert row.predicted(25) == pytest.approx(row.per_riser ** 25) and row.predicted(25) < row.per_riser


def test_a_policy_that_never_falls_survives_every_riser_and_policies_stay_apart():
    rows = survival([_result(STAIRS, [_ep("success", 3.0), _ep("timeout", 1.2)], policy="a"),
                     _result(STAIRS, [_ep("fell", 1.0)], policy="b")])
    by = {r.policy: r for r in rows}
    assert by["a"].per_riser == 1.0 and by["b"].per_riser < 1.0


def test_cli_prints_the_table_and_rejects_a_ramp_and_a_bad_target(tmp_path, capsys):
    good = tmp_path / "stairs.json"
    good.write_text(json.dumps(_result(STAIRS, [_ep("fell", 1.0), _ep("success", 3.0)])))
    assert main([str(good)]) == 0
    out = capsys.readouterr().out
    assert f"`{STAIRS}`" in out and f"predicted over {SPIRAL_RISERS} risers" in out
    assert f"at least {0.5 ** (1 / SPIRAL_RISERS):.3f}" in out
    ramp = tmp_path / "ramp.json"
    ramp.write_text(json.dumps(_result("ramp:slope_deg=5", [_ep("success", 3.0)])))
    assert main([str(ramp)]) == 2 and "no steps up" in capsys.readouterr().err
    assert main([str(tmp_path / "missing.json")]) == 2 and "no result file" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main([str(good), "--target", "1.5"])
    assert exc.value.code == 2 and "--target" in capsys.readouterr().err
