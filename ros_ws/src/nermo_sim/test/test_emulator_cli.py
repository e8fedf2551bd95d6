"""robot_emulator's command line: a bad value is one `error:` line and exit code 2, found
before the pty opens (a link or log path it cannot write gave a traceback, -1 s durations and
timeouts were taken)."""
import pytest

from nermo_sim.serial import emulator


@pytest.mark.parametrize("argv, text", [
    (["--link", "/proc/no_such_dir/robot"], "--link /proc/no_such_dir/robot: no directory /proc/no_such_dir"),
    (["--link", "{readme}/robot"], "no directory"),
    (["--link", "{tmp}"], "give a file name (the symlink to create)"),
    (["--log", "/proc/no_such_dir/x.jsonl"], "--log /proc/no_such_dir/x.jsonl: no directory"),
    (["--duration", "-1"], "--duration must be a finite number of seconds >= 0"),
    (["--lockstep", "--lockstep-timeout", "-1"], "--lockstep-timeout must be a finite number of seconds > 0"),
    (["--host-timeout", "0"], "--host-timeout must be a finite number of seconds > 0"),
    (["--real-time-factor", "inf"], "--real-time-factor must be a finite number > 0"),
    (["--real-time-factor", "0"], "--real-time-factor must be a finite number > 0"),
    (["--seed", "-1"], "--seed must be >= 0"),
    (["--fault-seed", "-3"], "--fault-seed must be >= 0"),
    (["--backend", "static", "--ground-truth"], "--ground-truth needs --backend simulation"),
    (["--corrupt-rate", "2"], "corrupt"),
])
def test_bad_arguments_are_one_error_line_and_exit_2(capsys, tmp_path, argv, text):
    readme = tmp_path / "README.md"
    readme.write_text("a file, not a directory\n")
    argv = [a.format(readme=readme, tmp=tmp_path) for a in argv]
    assert emulator.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("robot_emulator: error: ") and text in err[0], err
