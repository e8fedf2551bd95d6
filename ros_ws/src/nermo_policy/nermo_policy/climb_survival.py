"""How often does a policy survive one riser? Read from `./nermo eval` JSON results.

A climb of n risers at a per-riser survival p succeeds about p**n of the time if each riser
is an independent try (an estimate, not a measurement). This reads evaluation results on
staircases (stairs or spiral) and estimates p from the falls on the climb per metre of climb
walked, so that an episode that stopped early (a time-out on the first steps) counts only the
risers it tried. It prints p and what p predicts for a longer climb: by default the default
spiral's risers (24 steps and the top platform), beside the p that a success rate `--target`
would need there.

    python -m nermo_policy.climb_survival results/stairs15_selection/treads/*.json
    python -m nermo_policy.climb_survival A.json B.json --risers 25 --target 0.5

Files of the same policy on the same terrain are pooled. An episode's `progress_m` counts
from its own start point, so the start's progress is added. Progress is that of the trunk
centre, so the climb runs from the front hips at the first riser to the hind hips past the
last riser up (hip positions from robot.yaml); falls before and after it are counted apart.
Only falls count: a time-out or a deviation is not a riser the robot failed to survive.
"""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass

from nermo_sim.terrain import TERRAINS, Terrain, TerrainSpecError

#: Risers of the default spiral: its steps and the top platform.
SPIRAL_RISERS = int(TERRAINS["spiral"]["steps"][0]) + 1


@dataclass(frozen=True)
class Climb:
    risers: int               # risers up: the steps and the landing or platform
    start: float              # [m] trunk-centre progress with the front hips at the first riser
    end: float                # [m] trunk-centre progress with the hind hips past the last riser up

    @property
    def length(self) -> float:
        return self.end - self.start


def hip_offsets() -> tuple[float, float]:
    """(front, hind) distance of the hips ahead of and behind the trunk centre [m], robot.yaml."""
    from nermo_sim.robot import load_description
    xs = [hip[0] for hip in load_description().leg.hips.values()]
    return max(xs), -min(xs)


def climb_of(terrain: "str | Terrain", offsets: tuple[float, float]) -> Climb:
    """The climb of a staircase terrain; ValueError for a terrain without steps up."""
    t = terrain if isinstance(terrain, Terrain) else Terrain(terrain)
    flight = t.flight_up()
    if flight is None:
        raise ValueError(f"terrain {str(t.spec)!r} has no steps up; climb_survival reads stairs and spiral results")
    first, tread, steps = flight
    return Climb(steps + 1, first - offsets[0], first + steps * tread + offsets[1])


@dataclass(frozen=True)
class Survival:
    terrain: str
    policy: str
    episodes: int
    climb: Climb
    falls_before: int         # on the approach, before the front hips reached the first riser
    falls_on_climb: int
    falls_after: int
    climbed: float            # [m] of the climb walked, summed over the episodes

    @property
    def per_riser(self) -> float:
        """exp(-falls per metre x metres per riser); 1 when nothing was climbed and nothing fell."""
        if self.climbed <= 0.0:
            return 1.0 if self.falls_on_climb == 0 else 0.0
        return math.exp(-self.falls_on_climb / self.climbed * self.climb.length / self.climb.risers)

    def predicted(self, risers: int) -> float:
        return self.per_riser ** risers


def survival(results) -> list[Survival]:
    """One Survival per (policy, terrain) over `./nermo eval` results (evaluate.load_results dicts)."""
    offsets = hip_offsets()
    groups: dict = {}
    for r in results:
        groups.setdefault((r["policy"], r["terrain"]), []).extend(r["episodes"])
    out = []
    for (policy, terrain), episodes in groups.items():
        t = Terrain(terrain)
        c = climb_of(t, offsets)
        # an episode's progress_m counts from its own start; the climb is placed from the zone centre
        progress = [t.progress(e["start"]) + float(e["progress_m"]) for e in episodes]
        fell = [p for p, e in zip(progress, episodes) if e["reason"] == "fell"]
        out.append(Survival(
            terrain, policy, len(episodes), c,
            falls_before=sum(p < c.start for p in fell),
            falls_on_climb=sum(c.start <= p < c.end for p in fell),
            falls_after=sum(p >= c.end for p in fell),
            climbed=sum(min(max(p, c.start), c.end) - c.start for p in progress)))
    return out


def format_rows(rows, risers: int, target: float) -> str:
    lines = [f"| terrain | policy | episodes | risers | falls before / on / after the climb | climb walked [m] "
             f"| per riser | predicted over {risers} risers |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for s in rows:
        lines.append(f"| `{s.terrain}` | {s.policy} | {s.episodes} | {s.climb.risers} "
                     f"| {s.falls_before} / {s.falls_on_climb} / {s.falls_after} | {s.climbed:.1f} "
                     f"| {s.per_riser:.3f} | {s.predicted(risers):.3f} |")
    lines.append(f"A success rate of {target:g} over {risers} risers needs a per-riser survival of at least "
                 f"{target ** (1.0 / risers):.3f} (independent risers, falls only).")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m nermo_policy.climb_survival", description=__doc__.splitlines()[0])
    p.add_argument("results", nargs="+", help="./nermo eval --json files on stairs or spiral terrains")
    p.add_argument("--risers", type=int, default=SPIRAL_RISERS,
                   help=f"risers of the climb to predict (default {SPIRAL_RISERS}: the default spiral)")
    p.add_argument("--target", type=float, default=0.5, help="success rate to reach over --risers (default 0.5)")
    args = p.parse_args(argv)
    if args.risers < 1:
        p.error(f"--risers must be at least 1, got {args.risers}")
    if not 0.0 < args.target < 1.0:
        p.error(f"--target must lie in (0, 1), got {args.target:g}")
    from nermo_policy.evaluate import ResultFileError, load_results
    try:
        rows = survival(load_results(args.results))
    except (ResultFileError, TerrainSpecError, ValueError, KeyError) as exc:
        print(f"climb_survival: {exc}", file=sys.stderr)
        return 2
    print(format_rows(rows, args.risers, args.target))
    return 0


if __name__ == "__main__":
    sys.exit(main())
