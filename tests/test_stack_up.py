"""`./nermo up` as a launcher: a node that dies makes it exit non-zero naming the node with its last
log lines (the others are stopped); bad options are one-line errors."""
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.system
def test_a_dying_node_is_named_with_its_last_lines_and_the_exit_code_is_1(tmp_path):
    bogus = tmp_path / "broken.npz"
    bogus.write_bytes(b"this is not a policy")
    r = subprocess.run([str(ROOT / "nermo"), "up", "--terrain", "flat", "--policy", str(bogus),
                        "--log-dir", str(tmp_path / "logs")], capture_output=True, text=True, timeout=180)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "node 'policy' (nermo_policy/policy_node) died" in r.stdout, r.stdout
    log = (tmp_path / "logs" / "policy.log").read_text()
    last = [line for line in log.strip().splitlines() if line.strip()][-1]
    assert last in r.stdout                       # its last lines are shown
    # every node's stdout/stderr is its log file: a process still holding one outlived the launcher
    logs = [str(p) for p in (tmp_path / "logs").glob("*.log")]
    assert len(logs) >= 3
    held = subprocess.run(["fuser", *logs], capture_output=True, text=True)
    assert held.stdout.strip() == "", f"nodes of the stack outlived the launcher: {held.stdout} {held.stderr}"


@pytest.mark.parametrize("args, text", [
    (["--terrain", "moon"], "terrain"),
    (["--nodes", "sim,brain"], "unknown --nodes entry 'brain'"),
    (["--real-time-factor", "-1"], "--real-time-factor must be >= 0"),
    (["--policy", "/nonexistent/run"], "no such file or directory"),
    (["--corrupt-rate", "0.1"], "--corrupt-rate needs --via-bridge"),
    (["--nodes", "perception"], "give --duration"),
])
def test_bad_options_are_one_line_errors(args, text):
    r = subprocess.run([str(ROOT / "nermo"), "up", *args], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and text in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr


@pytest.mark.system
def test_the_decoder_walks_the_gait_the_policy_was_trained_with(tmp_path):
    import shutil
    import yaml
    policy = tmp_path / "policy"
    policy.mkdir()
    shutil.copy(ROOT / "policies" / "stairs5" / "policy.npz", policy / "policy.npz")
    cfg = yaml.safe_load((ROOT / "policies" / "stairs5" / "config.yaml").read_text())
    for gait, logs in (("walk_sway", "sway"), (None, "plain")):
        if gait:
            cfg["gait"] = gait
        else:
            cfg.pop("gait", None)                       # a run from before the key: the task's gait
        (policy / "config.yaml").write_text(yaml.safe_dump(cfg))
        r = subprocess.run([str(ROOT / "nermo"), "up", "--terrain", "stairs:step_height=0.005", "--policy", str(policy),
                            "--duration", "1", "--log-dir", str(tmp_path / logs)], capture_output=True, text=True,
                           timeout=180)
        assert r.returncode == 0, r.stdout + r.stderr
        log = (tmp_path / logs / "decoder.log").read_text()
        assert f"gait={gait or 'walk'} (" in log, log


def test_the_episode_end_waits_for_the_last_strides_features():
    # perception publishes a stride's features just after the boundary that ends the episode:
    # `nermo up` waits for them (a bag of 8 strides once held only 7 EnvFeatures without this)
    import threading
    import time
    from types import SimpleNamespace

    from nermo_cli.commands.up import await_last_features
    judge = SimpleNamespace(outcome=SimpleNamespace(records=[SimpleNamespace(index=6), SimpleNamespace(index=7)]))
    monitor = SimpleNamespace(features=[SimpleNamespace(stride_index=k) for k in range(7)])
    t0 = time.monotonic()
    assert not await_last_features(monitor, judge, timeout=0.2)      # stride 7's never came
    assert time.monotonic() - t0 >= 0.2
    threading.Timer(0.05, lambda: monitor.features.append(SimpleNamespace(stride_index=7))).start()
    t0 = time.monotonic()
    assert await_last_features(monitor, judge, timeout=5.0)          # it comes: no waiting to the limit
    assert time.monotonic() - t0 < 2.0
    assert await_last_features(None, judge) and await_last_features(monitor, SimpleNamespace(outcome=SimpleNamespace(records=[])))
