"""Evaluation by the number of worker processes: `./nermo eval --workers N` against one process.

The same episodes (a shipped policy on its terrain, seeds from 1000) evaluated with 1 process
and with N, in interleaved rounds in one run so that each sees the same machine. Prints the wall
time of each (the spawned workers' start-up included), the ratio to one process, and whether the
results are the same (they must be, bit for bit: an episode depends only on its seed).

    ./nermo bench eval_workers [--quick]
    python -m nermo_cli.benchmarks.eval_workers [--policy policies/stairs10] [--terrain SPEC] [--episodes 20] [--workers 2]
"""
from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
DEFAULT_POLICY = ROOT / "policies" / "stairs10"
DEFAULT_TERRAIN = "stairs:step_height=0.01"


def compare(policy_path, terrain: str, episodes: int, workers: list[int], rounds: int) -> None:
    from nermo_policy.evaluate import evaluate
    from nermo_policy.policy_io import load_policy_checked
    policy = load_policy_checked(str(policy_path))
    counts = [1] + [w for w in workers if w != 1]
    times: dict[int, list[float]] = {w: [] for w in counts}
    results: dict[int, dict] = {}
    print(f"eval of {policy_path} on {terrain}: {episodes} episodes from seed 1000, {rounds} interleaved rounds")
    for r in range(rounds):
        for w in counts:
            t = time.perf_counter()
            res = evaluate(policy, terrain, episodes, seed=1000, progress=False, workers=w)
            times[w].append(time.perf_counter() - t)
            results.setdefault(w, res)
            print(f"  round {r + 1}, {w} process{'es' * (w > 1)}: {times[w][-1]:6.1f} s "
                  f"({episodes / times[w][-1]:.2f} episodes/s, {res['successes']}/{episodes} successes)")
    base = statistics.median(times[1])
    for w in counts:
        same = results[w] == results[1]
        print(f"{w} process{'es' * (w > 1)}: median {statistics.median(times[w]):6.1f} s, "
              f"{base / statistics.median(times[w]):.2f}x one process; result the same as one process's: "
              f"{'yes' if same else 'NO'}")


def run(quick: bool = False) -> int:
    compare(DEFAULT_POLICY, DEFAULT_TERRAIN, 8 if quick else 20, [2], 1 if quick else 2)
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--policy", default=str(DEFAULT_POLICY), help="a policy (default: policies/stairs10)")
    ap.add_argument("--terrain", default=DEFAULT_TERRAIN, help=f"terrain spec (default {DEFAULT_TERRAIN})")
    ap.add_argument("--episodes", type=int, default=20, help="episodes per evaluation")
    ap.add_argument("--workers", type=int, nargs="+", default=[2], help="worker counts beside one process")
    ap.add_argument("--rounds", type=int, default=2, help="interleaved rounds")
    a = ap.parse_args(argv)
    if a.episodes < 1 or a.rounds < 1 or min(a.workers) < 1:
        ap.error("--episodes, --rounds and --workers must be >= 1")
    compare(a.policy, a.terrain, a.episodes, a.workers, a.rounds)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
