"""Bad numbers and bad options of `./nermo demo`, `record` and `figures` are one-line errors with
exit code 2, found before anything is deleted or started (`up`'s own: test_stack_up.py)."""
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def nermo(*args, timeout=60):
    return subprocess.run([str(ROOT / "nermo"), *map(str, args)], capture_output=True, text=True, timeout=timeout)


def one_line_error(r, text):
    return r.returncode == 2 and text in r.stderr and len(r.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("args, text", [
    (["--policy", "/nonexistent/run"], "no such file or directory"),
    (["--seed", "-1"], "--seed must be >= 0"),
    (["--real-time-factor", "nan"], "--real-time-factor must be >= 0"),
])
def test_demo_checks_its_options_before_deleting_the_previous_bag(tmp_path, args, text):
    old = tmp_path / "episode"
    old.mkdir()
    (old / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    r = nermo("demo", "--out", tmp_path, *args)
    assert one_line_error(r, text), r.stdout + r.stderr
    assert (old / "metadata.yaml").exists(), "the previous demo's bag was deleted by a run that never started"


@pytest.mark.parametrize("value", ["nan", "-1", "inf"])
def test_record_duration_must_be_a_finite_number(tmp_path, value):
    r = nermo("record", tmp_path / "bag", "--duration", value, timeout=30)     # nan once recorded forever
    assert one_line_error(r, "--duration must be >= 0"), r.stderr
    assert not (tmp_path / "bag").exists()


def test_figures_with_a_stride_period_longer_than_the_bag(tmp_path):
    r = nermo("figures", "--bag", tmp_path / "syn", "--synthetic", "--stride-period", "1000", "--out", tmp_path / "fig",
              timeout=120)
    assert one_line_error(r, "less than one --stride-period of 1000 s"), r.stderr       # was an IndexError
    r = nermo("figures", "--bag", tmp_path / "syn", "--stride-period", "nan", "--out", tmp_path / "fig", timeout=120)
    assert one_line_error(r, "--stride-period must be > 0"), r.stderr


@pytest.mark.parametrize("args, text", [
    (["--policies", "/nonexistent/policy"], "--policies: no directory /nonexistent/policy"),
    (["--runs", "policies/ramp5", "--policies", "policies/ramp5"], "give one of --bag, --runs and --policies"),
    (["--runs", "policies/ramp5", "--search", "policies"], "--search goes with --policies"),
    (["--policies", "policies/ramp5", "--window", "0"], "--window must be >= 1"),
])
def test_figures_of_training_curves_check_their_options(tmp_path, args, text):
    r = nermo("figures", *args, "--out", tmp_path / "fig6.png")
    assert one_line_error(r, text), r.stderr
    assert not (tmp_path / "fig6.png").exists()
