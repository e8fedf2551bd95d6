"""Where on the steps does a policy walk, and what does that line ask of it? (a measurement)

On the spiral the tread is shorter inside the turn and longer outside (`Terrain.tread_at`),
and the path to the platform is longer outside. This runs a policy's evaluation episodes as
`./nermo eval` does and records the trunk's position at every stride boundary on the climb
(from the first riser to the last riser up, along the centre line). It prints the quantiles
of the lateral offset there and, for each, the tread under that line, the length of the path
from the start zone's centre to the goal along it, and the mean speed that path needs within
the protocol's strides, beside the speed the policy walks on the climb. Then the progress per
stride (the protocol's measure, along the centre line) on the approach and on the climb, and
the strides the path takes at those paces: the pace budget.

    python -m nermo_policy.walked_line --policy policies/spiral15 --terrain spiral:step_height=0.015
    python -m nermo_policy.walked_line --policy policies/stairs15 --terrain spiral:step_height=0.015 --seed 2000 --episodes 40

A diagnosis, not an evaluation: `./nermo eval` is.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

QUANTILES = (10, 25, 50, 75, 90)


@dataclass(frozen=True)
class WalkedLine:
    seeds: int
    offsets: tuple            # [m] lateral offset (+ = left) at every stride boundary on the climb
    strides: tuple            # [m] horizontal trunk travel of every stride that ended on the climb
    successful_strides: tuple  # [m] the same, in the episodes that reached the goal
    approach_progress: tuple = ()  # [m] progress (along the centre line) of every stride wholly before the first riser
    climb_progress: tuple = ()     # [m] progress of every stride that ended on the climb
    outcomes: tuple = ()           # how each episode ended (evaluate.outcome: success, fell, timeout, ...)


@dataclass(frozen=True)
class LineDemand:
    lateral: float            # [m] + = left of the centre line (inside the spiral's turn)
    tread: float              # [m] under that line
    path: float               # [m] from the start zone's centre to the goal along that line
    speed_needed: float       # [m/stride] path / the protocol's strides


def walked_line(policy, terrain: str, seeds) -> WalkedLine:
    """The policy's evaluation episodes on `seeds`: where it walked on the climb."""
    from nermo_policy.evaluate import evaluation_env, outcome
    seeds = list(seeds)
    env = evaluation_env(policy, terrain, seed=seeds[0] if seeds else 0)
    t = env.terrain
    flight = t.flight_up()
    if flight is None:
        raise ValueError(f"terrain {terrain!r} has no steps up; walked_line reads stairs and spirals")
    first, tread, steps = flight
    offsets, travel, successful, approach, climb, outcomes = [], [], [], [], [], []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        before = env.sim.base_position()[:2].copy()
        episode = []
        while True:
            obs, _, terminated, truncated, info = env.step(policy.act(obs))
            now = env.sim.base_position()[:2].copy()
            p_before, p_now = t.progress(before), t.progress(now)
            if first <= p_now <= first + steps * tread:
                offsets.append(t.lateral_offset(now))
                episode.append(float(math.hypot(*(now - before))))
                climb.append(float(p_now - p_before))
            elif p_now < first and not (terminated or truncated):
                approach.append(float(p_now - p_before))
            before = now
            if terminated or truncated:
                break
        travel += episode
        outcomes.append(outcome(info))
        if info.get("success"):
            successful += episode
    return WalkedLine(len(seeds), tuple(offsets), tuple(travel), tuple(successful), tuple(approach), tuple(climb),
                      tuple(outcomes))


def line_demand(terrain, task, lateral: float) -> LineDemand:
    """What walking `lateral` metres off the centre line asks on `terrain` (a Terrain) under
    `task` (its RewardTask): the tread there, and the path to the goal and the speed it needs."""
    first, _, steps = terrain.flight_up()
    tread = terrain.tread_at(lateral)
    path = first + steps * tread if task.goal == "platform" else task.success_progress
    return LineDemand(float(lateral), float(tread), float(path), float(path / task.max_strides))


def outcome_line(line: WalkedLine) -> str:
    """'episodes: 3 reached the goal, 12 fell, 5 timed out' (the kinds that occurred)."""
    words = {"success": "reached the goal", "fell": "fell", "deviated": "deviated", "timeout": "timed out",
             "diverged": "diverged"}
    counts = [(line.outcomes.count(k), w) for k, w in words.items() if k in line.outcomes]
    return "episodes: " + ", ".join(f"{n} {w}" for n, w in counts) if counts else ""


def report(line: WalkedLine, terrain, task) -> str:
    if not line.offsets:
        return "\n".join(filter(None, [f"{line.seeds} episodes: no stride ended on the climb", outcome_line(line)]))
    qs = np.percentile(line.offsets, QUANTILES)
    rows = [f"{line.seeds} episodes, {len(line.offsets)} stride boundaries on the climb; "
            f"{'goal: the top platform' if task.goal == 'platform' else f'goal: {task.success_progress:g} m'} "
            f"within {task.max_strides} strides",
            "| quantile | lateral offset [m] (+ = left) | tread there [m] | path to the goal there [m] "
            "| speed it needs [mm/stride] |",
            "| --- | --- | --- | --- | --- |"]
    for q, lat in zip(QUANTILES, qs):
        d = line_demand(terrain, task, lat)
        rows.append(f"| {q} % | {lat:+.3f} | {d.tread:.3f} | {d.path:.2f} | {1000 * d.speed_needed:.1f} |")
    for label, travel in (("all episodes", line.strides), ("the episodes that reached the goal", line.successful_strides)):
        if travel:
            rows.append(f"speed on the climb, {label}: {1000 * np.mean(travel):.1f} mm/stride on average over "
                        f"{len(travel)} strides (median {1000 * np.median(travel):.1f})")
    rows += pace_budget(line, terrain, task)
    if line.outcomes:
        rows.append(outcome_line(line))
    return "\n".join(rows)


def pace_budget(line: WalkedLine, terrain, task) -> list[str]:
    """Progress per stride along the centre line (the protocol's measure) on the approach and on
    the climb, and the strides the whole path takes at those two paces, against the protocol's."""
    if not (line.approach_progress and line.climb_progress):
        return []
    first, tread, steps = terrain.flight_up()
    flat, up = float(np.mean(line.approach_progress)), float(np.mean(line.climb_progress))
    goal = first + steps * tread if task.goal == "platform" else task.success_progress
    rows = [f"progress along the centre line: approach {1000 * flat:.1f} mm/stride on average over "
            f"{len(line.approach_progress)} strides (median {1000 * np.median(line.approach_progress):.1f}), climb "
            f"{1000 * up:.1f} mm/stride over {len(line.climb_progress)} (median {1000 * np.median(line.climb_progress):.1f}); "
            f"the goal at {goal:.2f} m in {task.max_strides} strides needs {1000 * goal / task.max_strides:.1f} on average"]
    if flat > 0 and up > 0:
        flight = min(steps * tread, max(goal - first, 0.0))
        rest = goal - flight                      # the approach and (stairs) what lies past the flight up
        need = rest / flat + flight / up
        rows.append(f"at these paces the goal takes {need:.0f} strides without a fall ({flight:.2f} m of flight up "
                    f"at the climb pace in {flight / up:.0f}, the other {rest:.2f} m at the approach pace in "
                    f"{rest / flat:.0f}); the whole path at the approach pace: {goal / flat:.0f}")
    return rows


def main(argv=None) -> int:
    from nermo_sim.terrain import Terrain

    from nermo_policy import diagnostic_cli
    from nermo_policy.reward import RewardTask
    p = diagnostic_cli.parser("walked_line", __doc__, episodes=20,
                              terrain_help="a stairs or spiral spec, e.g. spiral:step_height=0.015")
    a = diagnostic_cli.read(p, p.parse_args(argv))
    try:
        line = walked_line(a.policy, a.terrain, a.seeds)
    except ValueError as exc:   # a terrain without steps up
        p.error(str(exc))
    terrain = Terrain(a.terrain)
    print(report(line, terrain, RewardTask.for_terrain(terrain.name)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
