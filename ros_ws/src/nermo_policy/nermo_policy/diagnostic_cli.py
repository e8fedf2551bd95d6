"""The command line the diagnostic tools share (`walked_line`, `climb_contacts`, `fall_report`):
`--policy`, `--terrain`, `--seed`, `--episodes`, and one `error: ...` line (exit 2) for a bad
value of any of them, before the first episode runs.

Each tool adds its own options to `parser(...)` and then calls `read(p, args)`.
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass


@dataclass(frozen=True)
class DiagnosticArgs:
    policy: object          # a loaded policy (policy_io.load_policy), or the open-loop action
    terrain: str            # the spec as given (checked to parse)
    seeds: range            # the episodes' reset seeds


def parser(module: str, doc: str, *, terrain_help: str, episodes: int) -> argparse.ArgumentParser:
    """`python -m nermo_policy.MODULE`'s parser with the four shared options; the description is
    the first paragraph of the module's docstring."""
    p = argparse.ArgumentParser(prog=f"python -m nermo_policy.{module}", description=doc.split("\n\n")[0])
    p.add_argument("--policy", required=True, help="run directory, .zip, .npz or 'open-loop'")
    p.add_argument("--terrain", required=True, help=terrain_help)
    p.add_argument("--seed", type=int, default=2000, help="first reset seed (default 2000, the validation seeds)")
    p.add_argument("--episodes", type=int, default=episodes, help=f"episodes (default {episodes})")
    return p


def read(p: argparse.ArgumentParser, args: argparse.Namespace) -> DiagnosticArgs:
    """The shared options checked and loaded; `p.error` (one line, exit 2) on a bad one."""
    from nermo_sim.terrain import TerrainSpecError, parse_terrain

    from nermo_policy.policy_io import PolicyFileError, load_policy_checked
    if args.episodes < 1:
        p.error(f"--episodes must be >= 1 (got {args.episodes})")
    if args.seed < 0:
        p.error(f"--seed must be >= 0 (got {args.seed})")
    try:
        parse_terrain(args.terrain)
        policy = load_policy_checked(args.policy)     # its config.yaml (gait, action range), as eval does
    except (PolicyFileError, TerrainSpecError) as exc:
        p.error(str(exc))
    return DiagnosticArgs(policy, args.terrain, range(args.seed, args.seed + args.episodes))
