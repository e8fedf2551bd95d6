"""`nermo eval --policy PATH --terrain SPEC [--episodes N] [--seed S] [--max-strides N] [--workers N] [--json OUT]
[--plot PNG]`: the paper's evaluation protocol (nermo_policy.evaluate); `--policy open-loop` is the baseline.
`nermo eval --summary A.json B.json ... [--plot PNG] [--markdown MD] [--readme README.md]`: the results table and Fig. 8."""
from __future__ import annotations

import argparse
import shlex
import sys

from nermo_cli import FIGURE_SUFFIXES, CliError, check_number, check_output, check_seed, check_terrain

HELP = "evaluate a policy by the paper's protocol (success rate, time cost), or --summary JSON files into a table"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--policy", default=None,
                   help="run directory, SB3 .zip, exported .npz, or 'open-loop' (the baseline). "
                        ".zip/.pkl are pickles: load only files you trust")
    p.add_argument("--terrain", default=None, help="terrain spec, e.g. ramp:slope_deg=10")
    p.add_argument("--episodes", type=int, default=100, help="episodes (default 100)")
    p.add_argument("--seed", type=int, default=1000, help="episode k uses seed S+k (default 1000, apart from training seeds)")
    from nermo_policy.decoder import GAITS
    p.add_argument("--gait", default=None, choices=sorted(GAITS),
                   help="footfall pattern (default: the policy's training gait, else the task's); "
                        "e.g. --policy open-loop --gait trot")
    p.add_argument("--max-strides", type=int, default=None, metavar="N",
                   help="end an episode after N strides instead of the task file's (a diagnostic, not the "
                        "protocol: such a result is marked and kept out of --summary tables)")
    p.add_argument("--workers", type=int, default=1, metavar="N",
                   help="processes sharing the episodes (default 1); the result is the same for any N, "
                        "`--workers 2` about halves the time on 2 cores")
    p.add_argument("--json", default=None, help="write the result JSON here")
    p.add_argument("--plot", default=None, help="write a Fig. 8-style PNG (success rate bars, time-cost boxes)")
    p.add_argument("--summary", nargs="+", default=None, metavar="JSON", help="gather result JSON files instead")
    p.add_argument("--markdown", default=None, help="with --summary: write the results table (Markdown) here")
    p.add_argument("--readme", default=None, metavar="MD",
                   help="with --summary: replace the tables between the results-table and results-cross-checks "
                        "markers of this file (the top-level README) with the same tables")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from nermo_policy import evaluate as ev
    if args.summary:
        if args.policy or args.terrain:
            raise CliError("--summary gathers JSON files; it takes no --policy/--terrain")
        try:
            results = ev.load_results(args.summary, protocol_only=True)
        except ev.ResultFileError as exc:
            raise CliError(str(exc)) from None
        from pathlib import Path
        if args.markdown:
            check_output("--markdown", args.markdown)
        if args.plot:
            check_output("--plot", args.plot, suffixes=FIGURE_SUFFIXES)
        readme = None
        if args.readme:         # read and checked before anything is written
            try:
                old = Path(args.readme).read_text()
            except OSError as exc:
                raise CliError(f"--readme {args.readme}: cannot read it ({exc.strerror})") from None
            try:
                readme = ev.fill_marked_blocks(old, ev.readme_blocks(results), where=args.readme)
            except ev.ResultFileError as exc:
                raise CliError(str(exc)) from None
        md = ev.markdown_table(results, command="./nermo " + shlex.join(sys.argv[1:]))
        print(md)
        if args.markdown:
            Path(args.markdown).parent.mkdir(parents=True, exist_ok=True)
            Path(args.markdown).write_text(md)
            print(f"wrote {args.markdown}")
        if readme is not None:
            Path(args.readme).write_text(readme)
            print(f"wrote the tables into {args.readme}")
        if args.plot:
            print(f"wrote {ev.plot_fig8(results, args.plot)}")
        return 0
    if args.markdown or args.readme:
        raise CliError("--markdown and --readme need --summary JSON ...")
    if args.terrain == "" or args.policy == "":
        raise CliError(f"empty {'--terrain' if args.terrain == '' else '--policy'}: give a terrain spec, e.g. "
                       "stairs:step_height=0.01, and a policy (run directory, .zip, .npz or open-loop)")
    if not args.policy or not args.terrain:
        raise CliError("need --policy PATH|open-loop and --terrain SPEC (or --summary JSON ...)")
    if args.episodes < 1:
        raise CliError(f"--episodes must be >= 1, got {args.episodes}")
    check_seed("--seed", args.seed)
    check_number("--workers", args.workers, 1)
    from nermo_policy.train import MAX_ENVS     # the same bound as training's env workers: one process each
    if args.workers > MAX_ENVS:
        raise CliError(f"--workers must be <= {MAX_ENVS} (one process each), got {args.workers}")
    if args.json:           # checked before the episodes, so that their result is not lost at the end
        check_output("--json", args.json, suffixes=(".json",))
    if args.plot:
        check_output("--plot", args.plot, suffixes=FIGURE_SUFFIXES)
    if args.max_strides is not None:
        check_number("--max-strides", args.max_strides, 1, note=" (or left out for the task file's)")
    from nermo_policy.policy_io import PolicyFileError, load_policy_checked
    check_terrain(args.terrain)
    try:
        policy = load_policy_checked(args.policy)      # its config's gait and action range too
    except PolicyFileError as exc:
        raise CliError(str(exc)) from None
    res = ev.evaluate(policy, args.terrain, args.episodes, args.seed, progress=not args.no_progress, gait=args.gait,
                      max_strides=args.max_strides, workers=args.workers)
    res["command"] = "./nermo " + shlex.join(sys.argv[1:])
    print(ev.format_table(res))
    if args.json:
        print(f"wrote {ev.write_json(res, args.json)}")
    if args.plot:
        print(f"wrote {ev.plot_fig8([res], args.plot)}")
    return 0
