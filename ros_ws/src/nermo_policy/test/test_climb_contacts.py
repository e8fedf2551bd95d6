"""climb_contacts: the riser and wall contacts of each stride on the climb."""
from pathlib import Path
import math

import pytest

from nermo_policy.climb_contacts import ClimbContacts, _phase_bin, by_share, climb_contacts, main, report
from nermo_policy.policy_io import load_policy

ROOT = Path(__file__).resolve().parents[4]     # the repository: colcon test runs from the package folder


def test_phase_bins_split_stance_in_quarters_and_swing_in_fifths():
    duty = 2 * math.pi * 0.75
    assert _phase_bin(0.0, duty) == ("stance", 0) and _phase_bin(duty - 1e-9, duty) == ("stance", 3)
    assert _phase_bin(duty, duty) == ("swing", 0) and _phase_bin(2 * math.pi - 1e-9, duty) == ("swing", 4)
    assert _phase_bin(duty + 0.5 * (2 * math.pi - duty), duty) == ("swing", 2)


def test_strides_are_grouped_by_their_share_of_side_contact_ticks():
    cc = ClimbContacts(1, (0.05, 0.04, 0.01, 0.0), (0.0, 0.05, 0.4, 1.0), {}, {}, {})
    groups = by_share(cc)
    assert [(n, round(m, 3)) for _, _, n, m in groups] == [(1, 0.05), (1, 0.04), (1, 0.01), (1, 0.0)]
    text = report(cc)
    assert "| none | 1 | 50.0 |" in text and "| 60–100 % | 1 | 0.0 |" in text


def test_a_policy_on_its_stairs_is_measured_tick_by_tick_on_the_climb():
    cc = climb_contacts(load_policy(ROOT / "policies/stairs10"), "stairs:step_height=0.01", range(2000, 2001))
    assert len(cc.progress) == len(cc.side_share) > 5
    assert all(0.0 <= s <= 1.0 for s in cc.side_share)
    assert sum(n for _, _, n, _ in by_share(cc)) == len(cc.progress)
    assert sum(cc.foot_phase.values()) <= sum(cc.parts.values())
    again = climb_contacts(load_policy(ROOT / "policies/stairs10"), "stairs:step_height=0.01", range(2000, 2001))
    assert again == cc                                            # same seed, same numbers


def test_cli_rejects_a_terrain_without_steps(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--policy", str(ROOT / "policies/ramp5"), "--terrain", "ramp:slope_deg=5", "--episodes", "1"])
    assert exc.value.code == 2 and "has no steps up" in capsys.readouterr().err
