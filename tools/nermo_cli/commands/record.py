"""`nermo record BAG [--topics T ...] [--storage mcap|sqlite3] [--duration S]`: the `ros2 bag record` stand-in.

Records every topic (or the listed ones) as they appear in the ROS graph into a rosbag2
directory (metadata.yaml + BAG.mcap or BAG.db3) with the rosbags library
(tools/nermo_cli/bag_recorder.py): raw CDR as received, stamped with the receive time,
the publisher's reliability/durability. Stops after --duration wall seconds or on Ctrl-C.
"""
from __future__ import annotations

import argparse
import signal
import sys
import threading
import time

from nermo_cli import CliError, check_number, check_output

HELP = "record topics into a rosbag2 bag (mcap by default, sqlite3 on request), as `ros2 bag record`"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", help="bag directory to create (BAG, BAG.mcap or BAG.db3 name the same directory BAG)")
    p.add_argument("--topics", nargs="+", metavar="TOPIC",
                   help="record only these topics (default: all but /rosout, /parameter_events)")
    p.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap")
    p.add_argument("--duration", type=float, default=0.0, help="stop after this many wall-clock seconds (0: on Ctrl-C)")


def run(args: argparse.Namespace) -> int:
    from nermo_cli.bag_recorder import BagRecorder, bag_dir_for
    if not args.bag.strip():
        raise CliError("empty bag name: give the bag directory to create, e.g. out/bags/run1")
    if bag_dir_for(args.bag).exists():
        raise CliError(f"bag {bag_dir_for(args.bag)} already exists; choose another name or remove it")
    check_number("--duration", args.duration, note=" wall-clock seconds")
    check_output("bag", bag_dir_for(args.bag), directory=True)
    import rclpy
    context = rclpy.Context()
    rclpy.init(context=context)
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    rec = BagRecorder(args.bag, topics=args.topics, storage=args.storage).start(context)
    until = f"for {args.duration:g} s (or Ctrl-C)" if args.duration else "until Ctrl-C"
    print(f"nermo record: recording {'topics ' + ', '.join(args.topics) if args.topics else 'every topic'} to {rec.dir} "
          f"({args.storage}) {until}", flush=True)
    t0 = time.monotonic()
    try:
        while not stop.is_set() and not (args.duration and time.monotonic() - t0 >= args.duration):
            time.sleep(0.1)        # not stop.wait(): the handlers' stop.set() could deadlock on its lock
    finally:
        counts = rec.stop()
        context.try_shutdown()
    print(f"nermo record: {sum(counts.values())} messages on {len(counts)} topics in {rec.dir}")
    for topic, n in sorted(counts.items()):
        print(f"  {topic:28s} {n}")
    import nermo_topics
    known = set(nermo_topics.ALL_TOPICS.values())
    for t in args.topics or ():
        if counts.get(t):
            continue
        why = ("no publisher of it appeared" if t in known or t.startswith("/") else
               f"not a full name; the stack's topics are {', '.join(sorted(known))}")
        print(f"nermo record: warning: nothing recorded on {t}: {why}", file=sys.stderr)
    return 0
