"""`nermo replay BAG [--rate X] [--topics T ...] [--clock]`: the `ros2 bag play` stand-in.

Republishes the recorded messages byte for byte with the recorded spacing (÷ --rate;
--rate 0: as fast as possible), and waits (at most 2 s) until reliable subscribers have
acknowledged the last ones. --clock publishes /clock from the bag timestamps of the replayed
messages (and does not republish a recorded /clock). A truncated bag or a topic of a message
type that is not installed is reported in one line each, and everything readable is replayed;
the exit code is then 3 (2 for a bag with nothing readable in it). --wait S that ends without a
subscriber on some topic says which, and replays anyway. Ctrl-C (or SIGTERM) stops at once:
exit 130.
"""
from __future__ import annotations

import argparse
import signal
import sys
import threading

from nermo_cli import CliError, check_number

HELP = "replay a rosbag2 bag (mcap or sqlite3) with its recorded timing, optionally driving /clock"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", help="bag directory (or a bare .mcap file)")
    p.add_argument("--rate", type=float, default=1.0, help="speed factor (default 1; 0 = as fast as possible)")
    p.add_argument("--topics", nargs="+", metavar="TOPIC", help="replay only these topics")
    p.add_argument("--clock", action="store_true", help="publish /clock from the bag timestamps of the replayed messages")
    p.add_argument("--wait", type=float, default=0.0, metavar="S",
                   help="wait up to S seconds for a subscriber on every replayed topic before starting")


def run(args: argparse.Namespace) -> int:
    from nermo_cli.bag_replay import BagError, BagReader, Replayer
    check_number("--rate", args.rate, note=" (0 = as fast as possible)")
    check_number("--wait", args.wait, note=" s")
    try:
        bag = BagReader(args.bag)
    except BagError as exc:
        raise CliError(str(exc)) from None
    missing = [t for t in args.topics or () if t not in bag.topics]
    if missing:             # a user error (exit 2), not a damaged bag (exit 3)
        bag.close()
        raise CliError(f"--topics {', '.join(missing)}: not in the bag; it has {', '.join(sorted(bag.topics))}")
    import rclpy
    context = rclpy.Context()
    rclpy.init(context=context)
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        rep = Replayer(bag, context, rate=args.rate, topics=args.topics, clock=args.clock)
        for line in bag.problems:
            print(f"nermo replay: warning: {line}", file=sys.stderr, flush=True)
        n_before = len(bag.problems)
        if args.wait and not rep.wait_for_subscribers(args.wait, stop=stop) and not stop.is_set():
            print(f"nermo replay: warning: no subscriber after --wait {args.wait:g} s on "
                  f"{', '.join(rep.without_subscribers())}; replaying anyway", file=sys.stderr, flush=True)
        print(f"nermo replay: {bag.path}: {len(rep.publishers)} topics at rate {args.rate:g}"
              + (", driving /clock" if args.clock else ""), flush=True)
        counts = rep.play(stop)
        for line in bag.problems[n_before:]:
            print(f"nermo replay: warning: {line}", file=sys.stderr, flush=True)
        rep.close(wait_acked_s=0.0 if stop.is_set() else 2.0)     # Ctrl-C stops at once
    finally:
        bag.close()
        context.try_shutdown()
    print(f"nermo replay: {sum(counts.values())} messages replayed" + (" (interrupted)" if stop.is_set() else ""))
    for topic, n in sorted(counts.items()):
        print(f"  {topic:28s} {n}")
    if stop.is_set():
        return 130
    return 3 if bag.problems else 0
