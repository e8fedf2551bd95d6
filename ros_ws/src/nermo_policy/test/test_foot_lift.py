"""The foot-clearance measurement of docs/decoder.md ("Limits"): it measures what it says."""
import math

from nermo_policy.decoder import GAITS
from nermo_policy.foot_lift import LEGS, main, measure


def test_standing_action_keeps_every_foot_on_the_ground():
    r = measure("walk", rho=0.0, theta=0.0, frequency=1.0, strides=2)
    assert set(r["max_clearance_m"]) == set(LEGS)
    assert all(abs(h) < 0.003 for h in r["max_clearance_m"].values()), r   # contact penetration: ~-0.3 mm
    assert abs(r["travel_per_stride_m"]) < 0.005


def test_a_commanded_lift_lifts_the_feet_and_the_sway_changes_the_walk():
    plain = measure("walk", rho=0.025, theta=0.5, frequency=0.8, strides=2)
    sway = measure("walk", rho=0.025, theta=0.5, frequency=0.8, strides=2, sway_amplitude=0.3, sway_offset=math.pi)
    assert max(plain["max_clearance_m"].values()) > 0.010
    assert plain["max_clearance_m"] != sway["max_clearance_m"]


def test_cli_prints_one_row_per_gait_and_frequency(capsys):
    assert main(["--frequencies", "1.0", "--sway-amplitude", "0", "--strides", "1"]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if " Hz" in line]
    assert [row.split()[0] for row in rows] == sorted(GAITS, key=list(GAITS).index)


def test_sweep_keeps_only_settings_that_travel_far_enough_best_first(capsys):
    from nermo_policy.foot_lift import sweep
    rows = sweep(strides=2, min_travel=-1.0, frequencies=(1.0,), thetas=(0.5,), amplitudes=(0.3,), phases=2)
    assert len(rows) == 2 and [r[0] for r in rows] == sorted((r[0] for r in rows), reverse=True)
    assert {r[5] for r in rows} == {0, 1} and "no sway" in capsys.readouterr().out
    assert sweep(strides=2, min_travel=1.0, frequencies=(1.0,), thetas=(0.5,), amplitudes=(0.3,), phases=2) == []


def test_the_robot_walks_to_the_end_of_a_long_measurement():
    # the decoder stands the robot still 4 strides after its last action (watchdog): the tool
    # must send the action every stride like a policy, or the last strides measure a standing robot
    r = measure("walk_step", rho=0.025, theta=0.6, frequency=1.2, strides=6)
    last = r["last_stride_clearance_m"]
    assert last.shape[1] == len(LEGS) and last[:, LEGS.index("lh")].max() > 0.010, last.max(axis=0)


def test_plot_swing_writes_a_png(tmp_path):
    from nermo_policy.foot_lift import plot_swing
    out = plot_swing(tmp_path / "swing.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
