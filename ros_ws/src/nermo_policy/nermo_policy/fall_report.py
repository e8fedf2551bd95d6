"""Why did a policy fall? The control ticks before each fall (a measurement, not a test).

Runs a policy's evaluation episodes exactly as `./nermo eval` does (its gait, the task file's
protocol) and, for every episode that ends in a fall, finds the control tick with the largest
|roll rate| (body x, what the fall term reads) and prints the ticks leading up to it: the roll
rate and which robot parts touch the terrain. The summary counts the falls by how many feet
were on the ground at that peak.

    python -m nermo_policy.fall_report --policy policies/stairs15 \
        --terrain stairs:step_height=0.015 --seed 2000 --episodes 40

`--recovery N` then replays each falling episode with the fall rule switched off (same seed,
same policy, so the same motion up to the fall) and walks up to N strides on (within the
protocol's 60): did the robot tip over (|roll| or |pitch| > fall.tilt), or did it recover, and
did it then reach the goal? That separates a tip-over from a stride that only crossed
omega_f (docs/reward.md). A replay is a diagnosis, not an evaluation: `./nermo eval` is.

The peak is searched in the last MAX_TICKS_PER_STRIDE ticks (more than the longest stride): a stride
that exceeds omega_f peaks higher than every earlier stride, which stayed below it, so the
peak lies in the stride that ended the episode. A fall by tilt (`fall.tilt`) is labelled so.
"""
from __future__ import annotations

import collections
from dataclasses import dataclass

LEGS = ("lf", "rf", "lh", "rh")


@dataclass(frozen=True)
class Tick:
    time: float               # [s] simulated
    roll_rate: float          # body x angular velocity [rad/s]
    contacts: tuple           # "robot geom>terrain geom", every robot-terrain contact


@dataclass(frozen=True)
class FallEvent:
    seed: int
    strides: int              # strides walked, the falling one included
    progress: float           # [m] along the track at the end
    by_roll_rate: bool        # False: the tilt limit ended it, not omega_f
    peak_roll_rate: float     # [rad/s], signed
    peak_base_position: tuple  # base x, y, z at the peak [m], world
    feet_down: tuple          # legs whose foot touched the terrain at the peak tick
    ticks: tuple              # the ticks up to and including the peak (oldest first)


def feet_in(contacts) -> tuple:
    """The legs (LEGS order) whose foot geom '<leg>_foot' is in one of the contacts."""
    robot = {c.split(">", 1)[0] for c in contacts}
    return tuple(leg for leg in LEGS if f"{leg}_foot" in robot)


def fall_events(policy, terrain: str, seeds, lookback: int = 5, task=None, gait: str | None = None):
    """(events, episodes): one FallEvent per episode of `seeds` that ended in a fall.

    task: None = the terrain's task file (as the evaluation); gait: None = the policy's."""
    from nermo_policy.env import MAX_TICKS_PER_STRIDE
    from nermo_policy.evaluate import evaluation_env, run_episode
    from nermo_policy.open_loop_sweep import geom_names, terrain_contacts
    seeds = list(seeds)
    env = evaluation_env(policy, terrain, seed=seeds[0] if seeds else 0, gait=gait, task=task)
    sim = env.sim
    m, d = sim.model, sim.data
    names = geom_names(m)
    log = collections.deque(maxlen=MAX_TICKS_PER_STRIDE)
    step = sim.step

    def step_and_look(targets=None):            # once per control tick (100 Hz)
        res = step(targets)
        log.append((Tick(float(d.time), float(d.qvel[3]), tuple(terrain_contacts(m, d, names))),
                    tuple(float(v) for v in d.qpos[:3])))
        return res

    sim.step = step_and_look                     # this env's instance only
    env.tick_by_tick = True                      # so that every tick goes through it
    events = []
    for seed in seeds:
        log.clear()
        ep = run_episode(env, policy, seed)
        if ep["reason"] != "fell" or not log:
            continue
        # the episode's last physics step is the boundary tick, which opens the next stride's
        # window: the fall rule never saw it, so neither does the report
        ticks = [t for t, _ in log][:-1]
        k = max(range(len(ticks)), key=lambda i: abs(ticks[i].roll_rate))
        events.append(FallEvent(
            seed=int(seed), strides=ep["strides"], progress=ep["progress_m"],
            by_roll_rate=abs(ticks[k].roll_rate) > env.task.fall_roll_rate,
            peak_roll_rate=ticks[k].roll_rate, peak_base_position=log[k][1],
            feet_down=feet_in(ticks[k].contacts), ticks=tuple(ticks[max(0, k - lookback + 1):k + 1])))
    return events, len(seeds)


@dataclass(frozen=True)
class Recovery:
    seed: int
    replayed_peak: float      # max |roll rate| of the falling stride in the replay [rad/s] (= the fall's)
    strides_after: int        # strides walked after the falling one (fewer if the episode ended)
    max_tilt_after: float     # max(|roll|, |pitch|) at the boundaries after it [rad]
    max_roll_rate_after: float  # [rad/s]
    tipped_over: bool         # max_tilt_after > the task's fall.tilt
    reached_goal: bool        # the replay met the protocol's goal (3 m; spiral: platform) without tipping over


def recovery(policy, terrain: str, event: FallEvent, strides_after: int = 3, gait: str | None = None) -> Recovery:
    """Replay event's episode with no fall rule and walk `strides_after` strides past the fall."""
    import dataclasses

    from nermo_policy.evaluate import evaluation_env
    from nermo_policy.reward import RewardTask
    from nermo_sim.terrain import parse_terrain
    task = RewardTask.for_terrain(parse_terrain(terrain).name)
    no_falls = dataclasses.replace(task, fall_roll_rate=float("inf"), fall_tilt=float("inf"))
    env = evaluation_env(policy, terrain, seed=event.seed, gait=gait, task=no_falls)
    obs, _ = env.reset(seed=event.seed)
    peak, tilts, rates, info = 0.0, [], [], {}
    for k in range(1, event.strides + strides_after + 1):
        obs, _, terminated, truncated, info = env.step(policy.act(obs))
        if k == event.strides:
            peak = info["max_roll_rate"]
        elif k > event.strides:
            tilts.append(info["tilt"])
            rates.append(info["max_roll_rate"])
        if terminated or truncated:
            break
    max_tilt = max(tilts, default=0.0)
    tipped = max_tilt > task.fall_tilt
    return Recovery(event.seed, float(peak), len(tilts), float(max_tilt), float(max(rates, default=0.0)),
                    tipped, bool(info.get("success", False)) and not tipped)


def recovery_summary(recs, strides_after: int) -> str:
    tipped = sum(r.tipped_over for r in recs)
    tilts = sorted(r.max_tilt_after for r in recs)
    spread = f"; max tilt after the fall: median {tilts[len(tilts) // 2]:.2f}, largest {tilts[-1]:.2f} rad" if tilts else ""
    goal = sum(r.reached_goal for r in recs)
    return (f"replayed with the fall rule off for {strides_after} strides: {len(recs) - tipped} recovered, "
            f"{tipped} tipped over{spread}; {goal} reached the goal within the protocol's strides")


def summary(events, episodes: int) -> str:
    n_feet = collections.Counter(len(e.feet_down) for e in events)
    single = collections.Counter(e.feet_down[0] for e in events if len(e.feet_down) == 1)
    lines = [f"{len(events)} falls in {episodes} episodes; by roll rate {sum(e.by_roll_rate for e in events)}, "
             f"by tilt {sum(not e.by_roll_rate for e in events)}",
             "feet on the ground at the peak: " + ", ".join(f"{k}: {n_feet[k]}" for k in range(5)),
             "the one foot, where it was one: " + (", ".join(f"{leg} {single[leg]}" for leg in LEGS if single[leg])
                                                   or "-")]
    return "\n".join(lines)


def format_event(e: FallEvent) -> str:
    x, _, z = e.peak_base_position
    head = (f"seed {e.seed}: fell in stride {e.strides} at {e.progress:.2f} m "
            f"({'roll rate' if e.by_roll_rate else 'tilt'}); peak {e.peak_roll_rate:+.2f} rad/s at base x {x:.3f} z {z:.3f}, "
            f"feet down: {' '.join(e.feet_down) or 'none'}")
    rows = [f"    t {t.time:8.2f}  roll rate {t.roll_rate:+6.2f}  {', '.join(t.contacts) or '(no contact)'}" for t in e.ticks]
    return "\n".join([head, *rows])


def main(argv=None) -> int:
    from nermo_policy import diagnostic_cli
    p = diagnostic_cli.parser("fall_report", __doc__, episodes=40,
                              terrain_help="terrain spec, e.g. stairs:step_height=0.015")
    p.add_argument("--lookback", type=int, default=5, help="ticks printed up to each peak (default 5)")
    p.add_argument("--recovery", type=int, default=0, metavar="N",
                   help="replay each fall with the fall rule off and walk up to N strides on (default 0: no replay; "
                        "60: to the end of the protocol's episode)")
    p.add_argument("--quiet", action="store_true", help="the summary only")
    args = p.parse_args(argv)
    if args.lookback < 1 or args.recovery < 0:
        p.error("--lookback must be >= 1, --recovery >= 0")
    d = diagnostic_cli.read(p, args)
    events, n = fall_events(d.policy, d.terrain, d.seeds, lookback=args.lookback)
    if not args.quiet:
        for e in events:
            print(format_event(e))
    print(summary(events, n))
    if args.recovery:
        recs = [recovery(d.policy, d.terrain, e, args.recovery) for e in events]
        for r in recs if not args.quiet else []:
            print(f"seed {r.seed}: {r.strides_after} strides after the fall: max tilt {r.max_tilt_after:.2f} rad, "
                  f"max roll rate {r.max_roll_rate_after:.1f} rad/s -> {'tipped over' if r.tipped_over else 'recovered'}")
        print(recovery_summary(recs, args.recovery))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
