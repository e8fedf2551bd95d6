"""`nermo up`: start the stack, one process per node, run one evaluation episode, stop cleanly.

    ./nermo up [--terrain SPEC] [--policy PATH] [--duration S] [--record BAG] [--nodes LIST]
               [--real-time-factor X] [--seed S] [--via-bridge]

Every node is started exactly as `./nermo run PKG EXE --ros-args ...` (the `ros2 run`
equivalent) in its own process group, with use_sim_time on every node that consumes the
clock. The consumers (perception, policy, decoder) start first; the clock source
(sim_node, or robot_emulator + serial_bridge with --via-bridge) starts once they are in
the ROS graph, so the episode starts at simulated time 0 with everything listening.
An episode monitor (tools/nermo_cli/episode.py) watches /odom/ground_truth and
/gait/stride and applies the evaluation protocol; the stack is stopped (SIGINT to each
process group, SIGTERM/SIGKILL after timeouts) when the episode ends, after --duration
simulated seconds (the latest /odom/ground_truth stamp), on Ctrl-C (exit 130), SIGTERM or
SIGHUP (exit 143, 129), or when a node dies or the stack fails at run time (exit 1, with the
node named and the last lines of its log). A further signal while stopping only hurries the
escalation. A SIGKILLed launcher cannot stop its nodes in order, but they still end: each gets
SIGTERM when the launcher dies (PR_SET_PDEATHSIG, set by `nermo run` in the child before exec).
Logs: out/logs/<node>.log (or --log-dir).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path

from nermo_cli import CliError, check_number, check_output, check_terrain

HELP = "start the stack (sim, perception, policy, decoder; or --via-bridge), run one evaluation episode, print a summary"
NODE_NAMES = ("sim", "perception", "policy", "decoder")
DEFAULT_NODES = "sim,perception,policy,decoder"
ROOT = Path(__file__).resolve().parents[3]
# the ROS node names the consumers register under (to wait for them in the graph); each node
# passes its own literal to Node.__init__, test_stack_up checks that they agree
GRAPH_NAMES = {"perception": "perception_node", "policy": "policy_node", "decoder": "decoder_node"}
STARTUP_TIMEOUT_S = 90.0        # for the consumers to appear in the graph (imports on a loaded 2-core machine)


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--terrain", default="flat",
                   help="terrain spec, e.g. flat, ramp:slope_deg=10, stairs:step_height=0.01, spiral")
    p.add_argument("--policy", metavar="PATH",
                   help="trained policy (run dir, .zip or .npz) for policy_node; without it (or 'open-loop') "
                        "policy_node sends the open-loop trot (the baseline). Only the path named is loaded: SB3 .zip "
                        "files are pickles, load only files you trust")
    p.add_argument("--nodes", default=DEFAULT_NODES, help=f"comma-separated subset of {', '.join(NODE_NAMES)} (default: all)")
    p.add_argument("--duration", type=float, default=0.0,
                   help="stop after this many seconds of the stack's simulated clock (0: when the episode ends; "
                        "needed without the decoder, e.g. --nodes sim or sim,perception)")
    p.add_argument("--seed", type=int, default=0, help="simulation seed (IMU noise, bias)")
    p.add_argument("--real-time-factor", type=float, default=1.0,
                   help="1 = real time, 2 = twice as fast, 0 = as fast as the stack answers: with the decoder, the "
                        "clock source steps once per servo command (lockstep), so no tick goes without its command")
    p.add_argument("--start-mode", default="center", choices=("center", "random"),
                   help="start pose: the start zone centre, or drawn uniformly in the zone from --seed")
    p.add_argument("--record", metavar="BAG", help="record every topic to this rosbag2 mcap bag (BAG or BAG.mcap)")
    p.add_argument("--via-bridge", action="store_true",
                   help="replace sim_node by robot_emulator + serial_bridge (the real robot's path through a pty)")
    p.add_argument("--corrupt-rate", type=float, default=0.0,
                   help="with --via-bridge: fraction of robot frames with a bad CRC")
    p.add_argument("--max-strides", type=int, default=0, help="end the episode after this many strides (0: the task file's)")
    p.add_argument("--log-dir", default=str(ROOT / "out" / "logs"), help="per-node logs (default out/logs)")
    p.add_argument("--summary-json", metavar="FILE", help="also write the summary as JSON")
    p.add_argument("--timeout", type=float, default=600.0, help="wall-clock limit in seconds (default 600)")


@dataclass
class StackResult:
    rc: int
    outcome: object = None             # episode.Outcome
    wall_s: float = 0.0
    setup_s: float = 0.0
    features: list = field(default_factory=list)
    trajectory: list = field(default_factory=list)
    strides: list = field(default_factory=list)
    timing: dict = field(default_factory=dict)
    bag: "Path | None" = None
    bag_counts: dict = field(default_factory=dict)
    policy: str = "open-loop"
    stopped_by: str = ""
    error: str = ""
    exit_codes: dict = field(default_factory=dict)     # node -> return code, from Launcher.stop
    warnings: list = field(default_factory=list)


def describe_baseline(nodes) -> str:
    if "policy" in nodes:
        return "none given - policy_node runs the open-loop baseline (policy:=open-loop)"
    if "decoder" in nodes:
        return "no policy node - the decoder walks the open-loop baseline (start_mode open_loop)"
    return "none - no policy or decoder node, nothing commands the robot"


def parse_nodes(text: str) -> list[str]:
    nodes = [n.strip() for n in text.split(",") if n.strip()]
    bad = [n for n in nodes if n not in NODE_NAMES]
    if bad or not nodes:
        raise CliError(f"unknown --nodes entry {','.join(bad) or text!r}; choose from {', '.join(NODE_NAMES)}")
    return nodes


def resolve_policy(path: "str | None") -> "str | None":
    """None for the open-loop baseline, else the absolute path (only paths the user names are loaded)."""
    if path is None or path == "open-loop":
        return None
    p = Path(path).expanduser()
    if not p.exists():
        raise CliError(f"--policy {path}: no such file or directory (a run dir, .zip or .npz; or 'open-loop')")
    return str(p.resolve())


def start_pose(args):
    """None (start zone centre) or the (x, y, yaw) start: --start-mode random draws it from --seed
    with the terrain's own sample_start (as sim_node's start_mode random does), here, so that
    sim_node and the robot emulator start at the same pose."""
    if args.start_mode == "random":
        import numpy as np

        from nermo_sim.terrain import Terrain
        return tuple(float(v) for v in Terrain(args.terrain).sample_start(np.random.default_rng(args.seed)))
    return None


def lockstep(args, nodes: list[str]) -> bool:
    """Whether the clock source steps once per servo command: at real_time_factor 0 the emulator
    always does (--lockstep), sim_node when a decoder is there to answer (lockstep:=true)."""
    return args.real_time_factor == 0 and (args.via_bridge or "decoder" in nodes)


def build_specs(args, nodes: list[str], policy: "str | None", link: str) -> tuple[list, list]:
    """(consumers, clock sources) as NodeSpecs, in start order."""
    from nermo_cli.launcher import NodeSpec
    consumers = []
    if "perception" in nodes:
        consumers.append(NodeSpec("perception", "nermo_perception", "perception_node", {"use_sim_time": True}))
    if "policy" in nodes:
        consumers.append(NodeSpec("policy", "nermo_policy", "policy_node",
                                  {"use_sim_time": True, "policy": policy or "open-loop", "deterministic": True}))
    if "decoder" in nodes:
        mode = "stand" if "policy" in nodes else "open_loop"
        # the footfall pattern the policy was trained with (its config.yaml 'gait'); without one
        # the decoder takes the terrain's task gait, as in training
        from nermo_policy.policy_io import trained_gait
        gait = trained_gait(policy) if policy else None
        params = {"use_sim_time": True, "start_mode": mode, "terrain": args.terrain}
        if gait:      # (an empty '-p gait:=' is not a valid ROS argument)
            params["gait"] = gait
        consumers.append(NodeSpec("decoder", "nermo_policy", "decoder_node", params))
    sources = []
    start = start_pose(args)
    # every process that listens to the clock source must be matched before its first step, or it
    # misses the start (the start gate, nermo_sim/start_gate.py); run_stack makes a monitor unless
    # only the sim runs
    from nermo_cli import bag_recorder, episode
    listeners = [GRAPH_NAMES[c.name] for c in consumers] + ([episode.NODE_NAME] if nodes != ["sim"] else []) \
        + ([bag_recorder.NODE_NAME] if args.record else [])
    if "sim" in nodes:
        if args.via_bridge:
            emu = ["--link", link, "--terrain", args.terrain, "--seed", args.seed, "--ground-truth"]
            if start is not None:
                emu += ["--start", *(repr(float(v)) for v in start)]
            emu += ["--lockstep"] if lockstep(args, nodes) else ["--real-time-factor", args.real_time_factor]
            if args.corrupt_rate:
                emu += ["--corrupt-rate", args.corrupt_rate, "--fault-seed", args.seed]
            sources.append(NodeSpec("emulator", "nermo_sim", "robot_emulator", args=emu, ros=False))
            sources.append(NodeSpec("bridge", "nermo_sim", "serial_bridge",
                                    {"port": link, "publish_clock": True, "wait_for_nodes": listeners}))
        else:
            only_sim = nodes == ["sim"]
            sources.append(NodeSpec("sim", "nermo_sim", "sim_node", {
                "terrain": args.terrain, "seed": args.seed, "real_time_factor": float(args.real_time_factor),
                "start_mode": "fixed" if start is not None else "center", "duration": float(args.duration),
                **({"start_x": float(start[0]), "start_y": float(start[1]), "start_yaw": float(start[2])} if start else {}),
                "wait_for_subscribers": bool(args.record) or not only_sim,
                **({"lockstep": True} if lockstep(args, nodes) else {}),
                **({"wait_for_nodes": listeners} if listeners else {})}))
    return consumers, sources


def _wait_until(ready, stack, timeout: float, failure, poll_s: float = 0.05) -> None:
    """Poll `ready()` until it is true; a node that died meanwhile is _NodeDied, the deadline a
    StackFailed with the text `failure()` (called then, so that it can say what is still missing)."""
    end = time.monotonic() + timeout
    while not ready():
        dead = stack.poll()
        if dead:
            raise _NodeDied(*dead[0])
        if time.monotonic() > end:
            raise StackFailed(failure())
        time.sleep(poll_s)


def _wait_in_graph(monitor, stack, names: list[str], timeout: float) -> None:
    def missing():
        have = set(monitor.node_names())
        return [n for n in names if n not in have]
    _wait_until(lambda: not missing(), stack, timeout, poll_s=0.1,
                failure=lambda: f"nodes {', '.join(missing())} did not appear in the ROS graph within {timeout:.0f} s; "
                                f"see their logs in {stack.log_dir}")


class _NodeDied(Exception):
    pass


class StackFailed(Exception):
    """The stack failed at run time (not the user's options): reported with the summary, exit code 1."""


class _Signalled(Exception):
    pass


def exit_code_warnings(codes: dict, died: str = "") -> list[str]:
    """Nodes that did not end as asked (0, or the SIGINT/SIGTERM sent); `died` is reported already."""
    normal = (0, -signal.SIGINT, -signal.SIGTERM)
    return [f"node '{name}' ended with {f'signal {-rc}' if rc < 0 else f'exit code {rc}'} when stopped; see its log"
            for name, rc in codes.items() if rc not in normal and name != died]


def await_last_features(monitor, judge, timeout: float = 1.0) -> bool:
    """Wait (up to `timeout` s of wall time) until the EnvFeatures of the judge's last stride has
    reached the monitor. perception_node publishes a stride's features just after the boundary
    that ended it, and that boundary is where the judge may end the episode: stopping the stack
    at once could lose the last stride's features from the summary and from a recording (the
    recorder lives in this process too). Returns whether they came."""
    if monitor is None or judge is None or not judge.outcome.records:
        return True
    last = judge.outcome.records[-1].index
    end = time.monotonic() + timeout
    while True:
        if any(int(f.stride_index) >= last for f in monitor.features[-4:]):
            return True
        if time.monotonic() >= end:
            return False
        time.sleep(0.01)


def check_args(args) -> tuple[list[str], "str | None"]:
    """Check the options before anything starts (or, in `demo`, is deleted); returns (nodes, policy)."""
    nodes = parse_nodes(args.nodes)
    args.terrain = str(check_terrain(args.terrain))       # its task file too: the episode is judged by it
    check_number("--duration", args.duration, note=" simulated seconds")
    check_number("--real-time-factor", args.real_time_factor, note=" (0 = as fast as possible)")
    check_number("--seed", args.seed)
    check_number("--max-strides", args.max_strides, note=" (0: the task file's)")
    check_number("--timeout", args.timeout, above=True, note=" wall-clock seconds")
    if not 0 <= args.corrupt_rate <= 1:
        raise CliError(f"--corrupt-rate must be within [0, 1], got {args.corrupt_rate}")
    if args.corrupt_rate and not args.via_bridge:
        raise CliError("--corrupt-rate needs --via-bridge (faults are injected by the robot emulator)")
    policy = resolve_policy(args.policy)
    if policy is not None:          # loaded here once, so that a bad file is this line, not a dead policy_node
        from nermo_policy.policy_io import PolicyFileError, load_policy_checked
        try:
            load_policy_checked(policy)
        except PolicyFileError as exc:
            raise CliError(str(exc)) from None
    check_output("--log-dir", args.log_dir, directory=True)
    if args.summary_json:
        check_output("--summary-json", args.summary_json, suffixes=(".json",))
    if args.record:
        from nermo_cli.bag_recorder import bag_dir_for
        check_output("--record", bag_dir_for(args.record), directory=True)
    if "sim" not in nodes:
        raise CliError(f"--nodes {','.join(nodes)} starts no clock source (add sim): no simulated time would pass for "
                       "--duration to count or an episode to be judged on")
    if "decoder" not in nodes and not args.duration:
        raise CliError("without the decoder nothing walks and no episode ends: give --duration S (simulated seconds)")
    if nodes == ["sim"] and args.via_bridge:
        raise CliError("--via-bridge replaces sim_node inside the stack; run it with the decoder (default --nodes)")
    return nodes, policy


def _announce(say, args, nodes, specs, policy, recorder) -> None:
    say(f"nermo up: {', '.join(s.name for s in specs)} on {args.terrain}, seed {args.seed}, "
        f"real_time_factor {args.real_time_factor:g}"
        + (" (lockstep)" if lockstep(args, nodes) else "")
        + f"; policy: {policy or describe_baseline(nodes)}"
        + (f"; recording to {recorder.dir}" if recorder else ""))
    if ("decoder" in nodes and "sim" in nodes and not args.via_bridge
            and args.real_time_factor > 1.5):
        say(f"nermo up: warning: at real_time_factor {args.real_time_factor:g} the policy's actions can arrive late "
            "in sim time (the decoder keeps the strides' length up to 3); 1 is what the demo runs, and 0 (lockstep: "
            "one tick per servo command) runs as fast as the stack answers (docs/stack.md)")


def _start_nodes(stack, consumers, sources, monitor, recorder, link: str, gated: bool) -> None:
    """Consumers first (each seen in the graph), then the sources; with the start-up gate, the
    held /joint_states subscriptions are released once the sim's publishers are visible."""
    import nermo_topics as topics
    for spec in consumers:
        stack.start(spec)
    if consumers:
        _wait_in_graph(monitor, stack, [GRAPH_NAMES[s.name] for s in consumers], timeout=STARTUP_TIMEOUT_S)
    for spec in sources:
        stack.start(spec)
        if spec.name == "emulator":
            _wait_until(lambda: os.path.islink(link), stack, 60,
                        lambda: f"robot_emulator did not create {link} within 60 s; see {stack.log_dir}/emulator.log")
        if spec.name == "sim" and gated:
            sim_topics = (topics.CLOCK, topics.IMU, topics.ODOM_GROUND_TRUTH)
            _wait_until(lambda: all(monitor.publishers_of(t) for t in sim_topics), stack, 60,
                        lambda: f"sim_node's publishers did not appear within 60 s; see {stack.log_dir}/sim.log")
            time.sleep(1.0)              # discovery of the sim by the other processes
            monitor.release_joint_states()
            if recorder is not None:
                recorder.release()


def _watch(args, nodes, stack, monitor, judge, result: StackResult, walls: dict) -> None:
    """Until the episode, the duration or the wall-clock limit ends the run (result.stopped_by),
    a node dies (_NodeDied) or the stack stops moving (StackFailed). walls["walk"] is set when
    the clock starts to run: set-up is over."""
    watching = judge is not None
    last_progress = (time.monotonic(), 0)
    while True:
        dead = stack.poll()
        if dead:
            r, rc = dead[0]
            if r.spec.name == "sim" and rc == 0 and args.duration:
                result.stopped_by = "duration"
                return
            raise _NodeDied(r, rc)
        if judge is not None and judge.done:
            result.stopped_by = "episode"
            if "perception" in nodes:
                await_last_features(monitor, judge)
            return
        # the stack's clock, whatever the clock source (sim_node also stops itself there)
        if args.duration and monitor is not None and monitor.last_time >= args.duration - 1e-9:
            result.stopped_by = "duration"
            return
        if monitor is not None:
            n = monitor.odom_count + len(monitor.strides)
            if n != last_progress[1]:
                last_progress = (time.monotonic(), n)
                if walls["walk"] is None and monitor.odom_count:
                    walls["walk"] = time.monotonic()
            elif watching and time.monotonic() - last_progress[0] > 60:
                raise StackFailed(f"no /odom/ground_truth or /gait/stride message for 60 s; is the stack stuck? "
                                  f"logs in {stack.log_dir}")
        if time.monotonic() - walls["start"] > args.timeout:
            result.stopped_by = "timeout"
            result.rc = 1
            result.error = f"wall-clock limit of {args.timeout:g} s reached"
            return
        time.sleep(0.05)


def _collect(result: StackResult, monitor, judge, walls: dict, died: str) -> None:
    """What the monitor and the judge saw, into the result (after the nodes have stopped)."""
    from nermo_cli.episode import timing_check
    result.warnings = exit_code_warnings(result.exit_codes, died)
    walk0 = walls["walk"] or walls["start"]
    result.wall_s = walls["end"] - walk0
    result.setup_s = walk0 - walls["start"]
    if monitor is not None:
        result.features = list(monitor.features)
        result.trajectory = list(monitor.trajectory)
        result.strides = list(monitor.strides)
        result.timing = timing_check(monitor.strides, monitor.features, monitor.command_ticks, monitor.odom_lost)
    if judge is not None:
        if not judge.done:
            judge.outcome.reason = result.stopped_by or "stopped"
        result.outcome = judge.outcome


def run_stack(args, quiet: bool = False) -> StackResult:
    """Everything `up` does, returning the result instead of printing only (used by `demo`)."""
    from nermo_cli.launcher import STOP_SIGNALS, Launcher, trap_signals
    say = (lambda *a: None) if quiet else (lambda *a: print(*a, flush=True))
    nodes, policy = check_args(args)
    watching = "decoder" in nodes

    result = StackResult(rc=0, policy=policy or ("open-loop" if {"policy", "decoder"} & set(nodes) else "none"))
    link = f"/tmp/nermo_robot_{os.getpid()}"
    consumers, sources = build_specs(args, nodes, policy, link)

    import rclpy
    from nermo_cli.episode import EpisodeJudge, EpisodeMonitor
    context = rclpy.Context()
    rclpy.init(context=context)
    import nermo_topics as topics
    # start-up gate: sim_node starts its clock once each output has a subscriber; /joint_states is
    # subscribed here only after the sim's publishers have been visible for a while, so that every
    # consumer (each in its own process) has matched them and nobody misses the first samples
    gated = "sim" in nodes and not args.via_bridge and nodes != ["sim"]
    recorder = None
    if args.record:
        from nermo_cli.bag_recorder import BagRecorder, bag_dir_for
        if bag_dir_for(args.record).exists():
            context.try_shutdown()
            raise CliError(f"bag {bag_dir_for(args.record)} already exists; choose another name or remove it")
        gate = (topics.JOINT_STATES,) if gated else ()
        recorder = BagRecorder(args.record, defer=gate).start(context)
        result.bag = recorder.dir
    judge = None
    if watching:
        judge = EpisodeJudge(args.terrain, first_stride=1 if "policy" in nodes else 0,
                             max_strides=args.max_strides or None)
    monitor = EpisodeMonitor(judge, context=context, hold_joint_states=gated) if (watching or nodes != ["sim"]) else None

    stack = Launcher(args.log_dir)
    _announce(say, args, nodes, consumers + sources, policy, recorder)
    walls = {"start": time.monotonic(), "walk": None, "end": None}
    died = ""

    def on_signal(signum, _frame):
        raise _Signalled(signum)
    # nodes run in sessions of their own: a SIGTERM/SIGHUP that killed only the launcher would end
    # them only through their PR_SET_PDEATHSIG, with no orderly stop, bag or summary, so both take
    # the same way out as Ctrl-C
    # SIGINT explicitly too: a shell starts a background job (`./nermo up ... &` in a script) with
    # SIGINT ignored, and Python then raises no KeyboardInterrupt for it (nor would the nodes stop)
    previous = trap_signals({signal.SIGTERM: on_signal, signal.SIGHUP: on_signal,
                             signal.SIGINT: signal.default_int_handler})
    try:
        _start_nodes(stack, consumers, sources, monitor, recorder, link, gated)
        _watch(args, nodes, stack, monitor, judge, result, walls)
    except KeyboardInterrupt:
        result.stopped_by = "ctrl-c"
        result.rc = 130
    except _Signalled as exc:
        result.stopped_by = signal.Signals(exc.args[0]).name
        result.rc = 128 + exc.args[0]
    except StackFailed as exc:
        result.rc = 1
        result.error = str(exc)
        result.stopped_by = "failure"
    except _NodeDied as exc:
        r, rc = exc.args
        result.rc = 1
        result.error = stack.describe_death(r, rc)
        result.stopped_by = f"{r.spec.name} died"
        died = r.spec.name
    finally:
        walls["end"] = time.monotonic()     # the episode's end: stopping the nodes is not its time
        # the clean-up is bounded (stop() escalates to SIGKILL, the recorder drains with a
        # deadline): a further signal must not cut it short and leave nodes or a half-written bag
        during = trap_signals(STOP_SIGNALS, lambda *_: None)
        try:
            result.exit_codes = stack.stop()
            if recorder is not None:
                time.sleep(0.3)
                result.bag_counts = recorder.stop()
            if monitor is not None:
                monitor.close()
            context.try_shutdown()
            if os.path.islink(link):
                os.unlink(link)
        finally:
            trap_signals({**during, **previous})
    _collect(result, monitor, judge, walls, died)
    return result


def summary_lines(result: StackResult, terrain: str) -> list[str]:
    o = result.outcome
    lines = []
    if o is not None:
        lines.append(f"terrain      {terrain}")
        lines.append(f"policy       {result.policy}")
        lines.append(f"strides      {o.strides}")
        lines.append(f"distance     {o.progress:.3f} m along the track (lateral offset {o.lateral:+.3f} m)")
        lines.append(f"success      {'yes' if o.success else 'no'} (episode ended by: {o.reason})")
        lines.append(f"time cost    {o.sim_time:.2f} s simulated, {result.wall_s:.1f} s wall from the first sim step "
                     f"({result.setup_s:.1f} s set-up before it)")
    t = result.timing
    if t and not t.get("windows") and not math.isfinite(t.get("decoder_tick_ratio", math.nan)):
        lines.append("timing       none measured (no decoder ticks or stride windows were seen)")
    elif t:
        lines.append(f"timing       servo commands per 10 ms of sim time {t['decoder_tick_ratio']:.3f}; stride period error "
                     f"max {t['stride_period_error_max_s'] * 1e3:.1f} ms; IMU samples per window off by at most "
                     f"{t['window_sample_error_max']}; invalid windows {t['invalid_windows']}/{t['windows']}")
        if t.get("monitor_lost_odom"):
            lines.append(f"warning      the episode monitor missed {t['monitor_lost_odom']} /odom/ground_truth samples "
                         "(this process fell behind: machine overloaded?); the judge and the command ratio saw less")
    if result.bag is not None:
        total = sum(result.bag_counts.values())
        lines.append(f"bag          {result.bag} ({total} messages on {len(result.bag_counts)} topics)")
    return lines


def run(args: argparse.Namespace) -> int:
    result = run_stack(args)
    if result.error:
        print(f"nermo up: error: {result.error}", flush=True)
    for w in result.warnings:
        print(f"nermo up: warning: {w}", flush=True)
    print("nermo up: summary")
    for line in summary_lines(result, args.terrain):
        print("  " + line)
    if result.outcome is None and result.bag is not None:
        for topic, n in sorted(result.bag_counts.items()):
            print(f"  {topic:28s} {n}")
    if args.summary_json:
        write_summary_json(args.summary_json, result, args.terrain)
    return result.rc


def write_summary_json(path, result: StackResult, terrain: str) -> None:
    d = {"rc": result.rc, "terrain": terrain, "policy": result.policy, "wall_s": result.wall_s,
         "stopped_by": result.stopped_by, "error": result.error, "warnings": result.warnings, "timing": result.timing,
         "bag": str(result.bag) if result.bag else None, "bag_counts": result.bag_counts,
         "outcome": result.outcome.as_dict() if result.outcome is not None else None}
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(_json_safe(d), indent=2, allow_nan=False))


def _json_safe(value):
    """NaN/inf (a figure nothing measured, e.g. the decoder's tick ratio without a decoder) as
    null, numpy numbers as Python ones: strict JSON parsers reject NaN."""
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, (bool, int, str)) or value is None:
        return value
    f = float(value)
    return f if math.isfinite(f) else None
