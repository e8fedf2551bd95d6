"""`nermo up --nodes sim --terrain SPEC --duration S [--record BAG.mcap]`: run nodes, optionally record.

This is the simulator subset of `up` (the full stack comes with the stack issue): it
starts sim_node as its own process (`nermo run nermo_sim sim_node`), runs it for the
given simulated seconds and, with --record, records every topic into a rosbag2 mcap bag
(tools/nermo_cli/bag_recorder.py). With --record the sim node waits until the recorder
has subscribed to its topics, so the bag starts at simulated time 0.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from nermo_cli import CliError

HELP = "start nodes (here: --nodes sim) for a simulated duration, optionally recording every topic to an mcap bag"
SUPPORTED_NODES = ("sim",)


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--nodes", default="sim", help="comma-separated node set; supported now: " + ", ".join(SUPPORTED_NODES))
    p.add_argument("--terrain", default="flat", help="terrain spec, e.g. flat, ramp:slope_deg=8, stairs:step_height=0.01, spiral")
    p.add_argument("--duration", type=float, default=10.0, help="simulated seconds to run (default 10)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--real-time-factor", type=float, default=1.0, help="1 = real time, 0 = as fast as possible")
    p.add_argument("--start-mode", default="center", choices=("center", "random", "fixed"))
    p.add_argument("--record", metavar="BAG.mcap", help="record every topic to this rosbag2 (mcap) bag")


def run(args: argparse.Namespace) -> int:
    nodes = [n.strip() for n in args.nodes.split(",") if n.strip()]
    bad = [n for n in nodes if n not in SUPPORTED_NODES]
    if bad or not nodes:
        raise CliError(f"unsupported --nodes {','.join(bad) or args.nodes!r}; supported now: {', '.join(SUPPORTED_NODES)}")
    from nermo_sim.terrain import TerrainSpecError, parse_terrain
    try:
        spec = parse_terrain(args.terrain)
    except TerrainSpecError as exc:
        raise CliError(str(exc)) from None
    if not args.duration > 0:
        raise CliError(f"--duration must be > 0 simulated seconds, got {args.duration}")
    if args.real_time_factor < 0:
        raise CliError(f"--real-time-factor must be >= 0 (0 = as fast as possible), got {args.real_time_factor}")

    recorder = None
    context = None
    if args.record:
        from nermo_cli.bag_recorder import BagRecorder, bag_dir_for
        if bag_dir_for(args.record).exists():
            raise CliError(f"bag {bag_dir_for(args.record)} already exists; choose another name or remove it")
        import rclpy
        context = rclpy.Context()
        rclpy.init(context=context)
        recorder = BagRecorder(args.record).start(context)

    root = Path(__file__).resolve().parents[3]
    cmd = [str(root / "nermo"), "run", "nermo_sim", "sim_node", "--ros-args",
           "-p", f"terrain:={spec}", "-p", f"seed:={args.seed}", "-p", f"duration:={float(args.duration)}",
           "-p", f"real_time_factor:={float(args.real_time_factor)}", "-p", f"start_mode:={args.start_mode}",
           "-p", f"wait_for_subscribers:={'true' if recorder else 'false'}"]
    print(f"nermo up: sim on {spec} for {args.duration:g} s simulated" + (f", recording to {bag_dir_for(args.record)}" if recorder else ""),
          flush=True)
    proc = subprocess.Popen(cmd, env=os.environ.copy())
    rc = 0
    try:
        rc = proc.wait()
    except KeyboardInterrupt:
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.terminate()
            proc.wait(timeout=10)
        if recorder is not None:
            time.sleep(0.5)                 # the last messages in flight
            counts = recorder.stop()
            context.try_shutdown()
            total = sum(counts.values())
            print(f"nermo up: recorded {total} messages on {len(counts)} topics to {recorder.dir}")
            for topic, n in sorted(counts.items()):
                print(f"  {topic:28s} {n}")
    if rc != 0:
        print(f"nermo up: sim_node exited with {rc}", file=sys.stderr)
    return rc
