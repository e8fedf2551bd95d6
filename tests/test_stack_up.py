"""`./nermo up` as a launcher: a node that dies makes it exit non-zero naming the node with its last
log lines (the others are stopped); bad options are one-line errors."""
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.system
def test_a_dying_node_is_named_with_its_last_lines_and_the_exit_code_is_1(tmp_path):
    """policy_node killed (SIGKILL, as a crash) once it has logged its first line. (A bad policy file no longer
    gets that far: `up` loads it before it starts the stack.)"""
    import shutil
    policy = tmp_path / "policy"            # a path of this test's own, to find its node by
    shutil.copytree(ROOT / "policies/ramp5", policy)
    logs = tmp_path / "logs"
    proc = subprocess.Popen([str(ROOT / "nermo"), "up", "--terrain", "flat", "--policy", str(policy),
                             "--log-dir", str(logs), "--timeout", "120"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 90
        pid = None
        while pid is None and time.monotonic() < deadline and proc.poll() is None:
            log = logs / "policy.log"
            if log.exists() and len(log.read_text().strip().splitlines()) >= 2:    # the node's own first line
                found = subprocess.run(["pgrep", "-f", f"policy_node .*{policy}"], capture_output=True, text=True)
                pid = int(found.stdout.split()[0]) if found.stdout.split() else None
            time.sleep(0.2)
        assert pid is not None, "policy_node never started"
        os.kill(pid, signal.SIGKILL)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1, out + err
    assert "node 'policy' (nermo_policy/policy_node) died" in out, out
    log = (logs / "policy.log").read_text()
    last = [line for line in log.strip().splitlines() if line.strip()][-1]
    assert last in out                            # its last lines are shown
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
    (["--nodes", "sim"], "give --duration"),
    (["--nodes", "sim,perception"], "give --duration"),
    (["--nodes", "perception"], "starts no clock source"),
    (["--nodes", "perception", "--duration", "1"], "starts no clock source"),
    (["--seed", "-1", "--start-mode", "random"], "--seed must be >= 0"),
    (["--seed", "-1"], "--seed must be >= 0"),
    (["--timeout", "0"], "--timeout must be > 0"),
    (["--timeout", "nan"], "--timeout must be > 0"),
    (["--max-strides", "-3"], "--max-strides must be >= 0"),
    (["--duration", "nan"], "--duration must be >= 0"),
    (["--real-time-factor", "inf"], "--real-time-factor must be >= 0"),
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
    assert await_last_features(None, judge)
    assert await_last_features(monitor, SimpleNamespace(outcome=SimpleNamespace(records=[])))


def _log_holders(log_dir: Path) -> set[int]:
    """pids of the processes that hold a log of log_dir open (every node holds its own)."""
    logs = [str(p) for p in log_dir.glob("*.log")]
    out = subprocess.run(["fuser", *logs], capture_output=True, text=True).stdout if logs else ""
    return {int(x) for x in out.split()}


@pytest.mark.system
@pytest.mark.parametrize("sig, nodes, started_ignoring_sigint", [
    (signal.SIGTERM, "sim,perception", False), (signal.SIGHUP, "sim", False),
    (signal.SIGINT, "sim", True)])          # how a shell starts a script's background job (`... &`)
def test_sigterm_and_sighup_stop_every_node(tmp_path, sig, nodes, started_ignoring_sigint):
    # the nodes run in sessions of their own: a launcher killed by the default SIGTERM action
    # left every one of them running; one started with SIGINT ignored did not stop on `kill -INT`
    logs = tmp_path / "logs"
    ignore = (lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)) if started_ignoring_sigint else None
    p = subprocess.Popen([str(ROOT / "nermo"), "up", "--nodes", nodes, "--duration", "1000", "--log-dir", str(logs)],
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, preexec_fn=ignore)
    pids = set()
    try:
        end = time.monotonic() + 150
        # until each node's process holds its log (a short-lived helper process of a node's start
        # can hold it for a moment too: wait until exactly one per node is left)
        while len(pids) != len(nodes.split(",")) and time.monotonic() < end and p.poll() is None:
            time.sleep(0.2)
            pids = _log_holders(logs)
        assert len(pids) == len(nodes.split(",")), pids
        p.send_signal(sig)
        out, _ = p.communicate(timeout=60)
        assert p.returncode == 128 + sig, out
        assert "nermo up: summary" in out
        assert not _log_holders(logs), "nodes outlived the launcher"
        for pid in pids:
            with pytest.raises(ProcessLookupError):
                os.kill(pid, 0)
    finally:
        p.kill()
        for pid in pids:                        # what a failing run left behind
            try:
                os.killpg(pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass


def test_a_second_ctrl_c_while_stopping_escalates_instead_of_abandoning_the_nodes(tmp_path):
    from nermo_cli.launcher import Launcher, NodeSpec

    class Stubborn(NodeSpec):                   # a node that ignores SIGINT
        def command(self):
            return [sys.executable, "-c", "import signal, time; signal.signal(signal.SIGINT, signal.SIG_IGN); "
                                          "print('up', flush=True); time.sleep(60)"]
    stack = Launcher(tmp_path)
    r = stack.start(Stubborn("stubborn", "none", "none"))
    try:
        end = time.monotonic() + 30
        while "up" not in r.log_path.read_text().splitlines()[1:] and time.monotonic() < end:
            time.sleep(0.05)
        threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT)).start()     # the second Ctrl-C
        t0 = time.monotonic()
        try:
            codes = stack.stop(sigint_timeout=30.0)
        except KeyboardInterrupt:
            codes = "interrupted: the node was left running"
        assert codes == {"stubborn": -signal.SIGTERM}
        assert time.monotonic() - t0 < 10       # SIGTERM at once, not after the 30 s SIGINT wait
    finally:
        stack._signal(r, signal.SIGKILL)
        r.proc.wait()


@pytest.mark.system
def test_duration_is_honoured_without_the_decoder_through_the_bridge(tmp_path):
    # only sim_node stopped itself after --duration; through the bridge (no sim_node) the run
    # went on to --timeout and exited 1
    summary = tmp_path / "summary.json"
    r = subprocess.run([str(ROOT / "nermo"), "up", "--nodes", "sim,perception", "--via-bridge", "--duration", "1",
                        "--timeout", "90", "--log-dir", str(tmp_path / "logs"), "--summary-json", str(summary)],
                       capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stdout + r.stderr
    import json

    def no_nan(name):
        raise AssertionError(f"{name} in the summary: not JSON")
    d = json.loads(summary.read_text(), parse_constant=no_nan)          # strict: NaN was written once
    assert d["stopped_by"] == "duration" and d["policy"] == "none"      # nothing commanded the robot
    assert d["timing"]["decoder_tick_ratio"] is None                     # no decoder: nothing measured
    assert "timing       none measured" in r.stdout, r.stdout


def test_a_start_up_failure_is_reported_with_exit_code_1_not_2(tmp_path, monkeypatch, capsys):
    # a stack that fails at run time is not a user error (exit 2): exit 1, the error, the summary
    from nermo_cli import __main__ as cli
    from nermo_cli.commands import up
    from nermo_cli.launcher import Launcher
    monkeypatch.setattr(Launcher, "start", lambda self, spec: None)     # so the consumers never appear
    monkeypatch.setattr(up, "STARTUP_TIMEOUT_S", 1.0, raising=False)
    rc = cli.main(["up", "--nodes", "sim,perception", "--duration", "1", "--log-dir", str(tmp_path)])
    out = capsys.readouterr().out
    assert rc == 1, out
    assert "nermo up: error: nodes perception_node did not appear in the ROS graph" in out
    assert "nermo up: summary" in out


def test_nodes_that_did_not_stop_as_asked_are_warned_about():
    from nermo_cli.commands.up import exit_code_warnings
    codes = {"sim": 0, "perception": -signal.SIGINT, "policy": -signal.SIGTERM, "decoder": -signal.SIGKILL, "bridge": 3}
    assert exit_code_warnings(codes, died="bridge") == ["node 'decoder' ended with signal 9 when stopped; see its log"]
    assert exit_code_warnings(codes) == ["node 'decoder' ended with signal 9 when stopped; see its log",
                                         "node 'bridge' ended with exit code 3 when stopped; see its log"]


def test_graph_names_are_the_names_the_nodes_give_themselves():
    # each node passes its name to Node.__init__ as a literal; `up` waits for these in the graph
    import importlib.util
    import re

    from nermo_cli.__main__ import build_parser
    from nermo_cli.commands import up
    args = build_parser()[0].parse_args(["up"])
    consumers, _ = up.build_specs(args, list(up.NODE_NAMES), None, "/tmp/unused")
    assert {c.name for c in consumers} == set(up.GRAPH_NAMES)
    for c in consumers:
        source = Path(importlib.util.find_spec(f"{c.package}.{c.executable}").origin).read_text()
        assert re.findall(r'super\(\).__init__\("(\w+)"', source) == [up.GRAPH_NAMES[c.name]], c


def test_the_baseline_line_names_what_actually_walks():
    from nermo_cli.commands.up import describe_baseline
    assert "policy_node runs the open-loop baseline" in describe_baseline(["sim", "policy", "decoder"])
    assert "the decoder walks" in describe_baseline(["sim", "perception", "decoder"])
    assert "walks" not in describe_baseline(["sim", "perception"])       # no decoder: nothing walks


def _gone(pid: int) -> bool:
    """True once pid has exited (a zombie counts: nobody may be left to reap it here)."""
    try:
        with open(f"/proc/{pid}/status") as f:
            return any(line.startswith("State:") and "Z" in line.split()[1] for line in f)
    except FileNotFoundError:
        return True


@pytest.mark.system
def test_a_sigkilled_launcher_takes_its_nodes_with_it(tmp_path):
    # a SIGKILL cannot be trapped: the nodes (in sessions of their own) used to run on for good
    script = ("import sys, time\n"
              "from nermo_cli.launcher import Launcher, NodeSpec\n"
              f"r = Launcher({str(tmp_path)!r}).start(NodeSpec('perception', 'nermo_perception', 'perception_node'))\n"
              "print(r.proc.pid, flush=True)\n"
              "time.sleep(300)\n")
    launcher = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    node = None
    try:
        node = int(launcher.stdout.readline())
        end = time.monotonic() + 60
        # until `nermo run` has made the tie and exec'ed the node
        while time.monotonic() < end and not _gone(node):
            try:
                # the installed script, not `nermo run ... perception_node` before its exec
                if "nermo_perception/perception_node" in Path(f"/proc/{node}/cmdline").read_text():
                    break
            except FileNotFoundError:
                pass
            time.sleep(0.1)
        assert not _gone(node), (tmp_path / "perception.log").read_text()
        launcher.kill()
        launcher.wait()
        end = time.monotonic() + 20
        while time.monotonic() < end and not _gone(node):
            time.sleep(0.1)
        assert _gone(node), "the node outlived its SIGKILLed launcher"
    finally:
        launcher.kill()
        if node is not None and not _gone(node):
            os.kill(node, signal.SIGKILL)


def test_the_tie_to_a_launcher_that_is_already_gone_ends_the_process():
    from nermo_cli.commands.run import PARENT_PID_ENV
    code = ("import os\n"
            "from nermo_cli.commands.run import die_with_parent\n"
            f"env = {{{PARENT_PID_ENV!r}: str(os.getppid())}}\n"
            "assert die_with_parent(env) and not env, env\n"          # the right parent: tied, variable gone
            "assert not die_with_parent({})\n"                          # no launcher: nothing to do
            f"die_with_parent({{{PARENT_PID_ENV!r}: str(os.getppid() + 12345)}})\n"
            "print('still running')\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == -signal.SIGTERM, (p.returncode, p.stdout, p.stderr)
    assert "still running" not in p.stdout
