"""The diagnostic tools' shared command line (nermo_policy.diagnostic_cli): each bad value is one
`error:` line and exit 2 before any episode runs, in every tool."""
import pytest

from nermo_policy import climb_contacts, fall_report, walked_line

TOOLS = [walked_line.main, climb_contacts.main, fall_report.main]
BAD = [
    (["--terrain", "stairs:step_height=0.01", "--episodes", "0"], "--episodes must be >= 1 (got 0)"),
    (["--terrain", "stairs:step_height=0.01", "--seed", "-1"], "--seed must be >= 0 (got -1)"),
    (["--terrain", "stairs:step_hight=0.01"], "step_hight"),
    (["--terrain", "stairs:step_height=0.01", "--episodes", "many"], "invalid int value: 'many'"),
]


@pytest.mark.parametrize("main", TOOLS, ids=lambda m: m.__module__.rsplit(".", 1)[1])
@pytest.mark.parametrize("args, says", BAD, ids=["episodes", "seed", "terrain", "not-a-number"])
def test_a_bad_shared_option_is_one_error_line(main, args, says, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--policy", "open-loop", *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2
    assert err[-1].startswith(f"{main.__module__.replace('nermo_policy.', 'python -m nermo_policy.')}: error:")
    assert says in err[-1]


@pytest.mark.parametrize("main", TOOLS, ids=lambda m: m.__module__.rsplit(".", 1)[1])
def test_a_missing_policy_is_one_error_line(main, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--policy", str(tmp_path / "nothing"), "--terrain", "stairs:step_height=0.01"])
    assert exc.value.code == 2 and "no policy at" in capsys.readouterr().err


@pytest.mark.parametrize("main", TOOLS, ids=lambda m: m.__module__.rsplit(".", 1)[1])
def test_a_policy_whose_config_is_broken_is_one_error_line(main, tmp_path, capsys):
    """The config.yaml beside a policy.npz says its gait and action range: read before any episode."""
    import shutil
    from pathlib import Path
    pol = tmp_path / "policy"
    shutil.copytree(Path(__file__).resolve().parents[4] / "policies/stairs10", pol)
    cfg = pol / "config.yaml"
    cfg.write_text(cfg.read_text().replace("gait: walk\n", "gait: wlak\n"))
    with pytest.raises(SystemExit) as exc:
        main(["--policy", str(pol), "--terrain", "stairs:step_height=0.01", "--episodes", "1"])
    assert exc.value.code == 2 and "'gait' must be one of" in capsys.readouterr().err
