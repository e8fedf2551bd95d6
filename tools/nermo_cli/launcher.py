"""Start nodes as separate processes (each exactly as `./nermo run PKG EXE --ros-args ...`,
the `ros2 run` equivalent), watch them, stop them cleanly.

Each node runs in its own process group (so Ctrl-C in the terminal reaches only the
launcher, which then forwards SIGINT to every group), its stdout/stderr go to
LOG_DIR/<name>.log, and a node that exits before it is asked to is reported with the
last lines of its log. A node gets SIGTERM if the launcher dies, even by SIGKILL
(`nermo run`'s `die_with_parent`). No rclpy in here.

    stack = Launcher(log_dir)
    stack.start(NodeSpec("sim", "nermo_sim", "sim_node", params={"terrain": "flat"}))
    dead = stack.poll()            # [(Running, returncode)] of nodes that died (r.spec.name names one)
    stack.stop()                   # SIGINT, then SIGTERM, then SIGKILL after timeouts
"""
from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from nermo_cli.commands.run import PARENT_PID_ENV

ROOT = Path(__file__).resolve().parents[2]
NERMO = ROOT / "nermo"
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def trap_signals(signals, handler=None) -> dict:
    """Install `handler` for each of `signals` (or a {signal: handler} dict, e.g. the return value,
    to restore); returns the previous handlers. Python allows this in the main thread only;
    elsewhere it does nothing and returns {}."""
    if threading.current_thread() is not threading.main_thread():
        return {}
    todo = signals if isinstance(signals, dict) else dict.fromkeys(signals, handler)
    return {s: signal.signal(s, h) for s, h in todo.items()}


def ros_param(value) -> str:
    """A Python value as a `-p name:=value` literal (YAML as ros2 param parses it)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(ros_param(v) for v in value) + "]"
    return str(value)


@dataclass
class NodeSpec:
    name: str                       # short name for messages and the log file
    package: str
    executable: str
    params: dict = field(default_factory=dict)     # ROS parameters (-p k:=v)
    args: list = field(default_factory=list)       # plain arguments before --ros-args (non-ROS programs)
    ros: bool = True                               # False: no --ros-args at all

    def command(self) -> list[str]:
        cmd = [str(NERMO), "run", self.package, self.executable, *map(str, self.args)]
        if self.ros:
            cmd.append("--ros-args")
            for k, v in self.params.items():
                cmd += ["-p", f"{k}:={ros_param(v)}"]
        return cmd

    def shell_line(self) -> str:
        import shlex
        return " ".join(shlex.quote(c) for c in ["./nermo", *self.command()[1:]])


@dataclass
class Running:
    spec: NodeSpec
    proc: subprocess.Popen
    log_path: Path
    started: float


def tail(path: Path, lines: int = 12) -> str:
    try:
        text = path.read_text(errors="replace")
    except OSError:
        return ""
    return "\n".join(text.rstrip().splitlines()[-lines:])


class Launcher:
    def __init__(self, log_dir: "str | Path", env: dict | None = None):
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.env = dict(os.environ if env is None else env)
        self.env.setdefault("PYTHONUNBUFFERED", "1")
        self.env.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")
        self.running: list[Running] = []
        self.stopping = False

    def start(self, spec: NodeSpec) -> Running:
        log_path = self.log_dir / f"{spec.name}.log"
        log = open(log_path, "w")
        log.write("$ " + spec.shell_line() + "\n")
        log.flush()
        env = dict(self.env)
        # `nermo run` ties the node to this process (PR_SET_PDEATHSIG): it gets SIGTERM if the
        # launcher dies, even by SIGKILL. Linux ties it to the thread that forks, so only from
        # the main thread, which lives as long as the process.
        if threading.current_thread() is threading.main_thread():
            env[PARENT_PID_ENV] = str(os.getpid())
        else:                       # nor a value inherited from elsewhere, which would not be our pid
            env.pop(PARENT_PID_ENV, None)
        proc = subprocess.Popen(spec.command(), stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                env=env, cwd=str(ROOT), start_new_session=True)
        log.close()
        r = Running(spec, proc, log_path, time.monotonic())
        self.running.append(r)
        return r

    def poll(self) -> list[tuple[Running, int]]:
        """Nodes that have exited (while not being stopped)."""
        return [(r, r.proc.returncode) for r in self.running if r.proc.poll() is not None]

    def _signal(self, r: Running, sig) -> None:
        try:
            os.killpg(r.proc.pid, sig)
        except (ProcessLookupError, PermissionError):
            pass

    def stop(self, sigint_timeout: float = 8.0, sigterm_timeout: float = 4.0) -> dict[str, int]:
        """SIGINT to every node's process group, then SIGTERM, then SIGKILL. Returns exit codes.

        Meanwhile SIGINT/SIGTERM/SIGHUP to the launcher (a second Ctrl-C) only cut the current
        wait short: the default KeyboardInterrupt would abort this and leave the nodes running."""
        self.stopping = True
        # appended to by the handler (which runs in this thread between bytecodes): no lock, since
        # a handler that took a lock held by the code it interrupted (Event.set/clear) would deadlock
        hurried = []
        previous = trap_signals(STOP_SIGNALS, lambda *_: hurried.append(1))
        try:
            for sig, timeout in ((signal.SIGINT, sigint_timeout), (signal.SIGTERM, sigterm_timeout), (signal.SIGKILL, 3.0)):
                live = [r for r in self.running if r.proc.poll() is None]
                if not live:
                    break
                seen = len(hurried)
                for r in live:
                    self._signal(r, sig)
                end = time.monotonic() + timeout
                while time.monotonic() < end and any(r.proc.poll() is None for r in live) and len(hurried) == seen:
                    time.sleep(0.05)
            # a node's children (none expected) must not outlive it either
            for r in self.running:
                self._signal(r, signal.SIGKILL)
            return {r.spec.name: r.proc.wait() for r in self.running}
        finally:
            trap_signals(previous)

    def describe_death(self, r: Running, rc: int, lines: int = 12) -> str:
        how = f"signal {-rc}" if rc < 0 else f"exit code {rc}"
        return (f"node '{r.spec.name}' ({r.spec.package}/{r.spec.executable}) died with {how} after "
                f"{time.monotonic() - r.started:.1f} s; last lines of {r.log_path}:\n" + tail(r.log_path, lines))
