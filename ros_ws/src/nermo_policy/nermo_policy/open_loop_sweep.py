"""Can ANY fixed action cross a terrain? An open-loop sweep (a measurement, not a test).

Where a learned policy fails, the first question is whether the mechanics allow the task
at all. This runs the paper's evaluation episodes (the env, its start zone and its
success rule) with one uniform action held for the whole episode, for every combination
of gait x lift rho x sweep theta x frequency f', and prints the settings by median
progress. The front and hind lift can be swept separately (`--rho-hind`), because on
steps the hind feet are the limit (docs/decoder.md, "Limit: 15 mm steps").

    python -m nermo_policy.open_loop_sweep --terrain stairs:step_height=0.015
    python -m nermo_policy.open_loop_sweep --terrain stairs:step_height=0.01 --episodes 4 --top 5

`--trace` runs one setting (one value of each option) for one episode and prints, per stride,
the base pose and which robot parts pressed against a vertical face (a riser or a wall):
where a fixed action gets stuck, and on what.

    python -m nermo_policy.open_loop_sweep --terrain stairs:step_height=0.015 --trace \
        --gaits walk --rho 0.025 --theta 0.45 --frequency 1.2

`--duty`, `--sway`/`--sway-phase` and `--lift-rise`/`--lift-fall` sweep variants of the named
gaits too (decoder.gait_variant: the stance fraction, the spine sway, the swing's lift profile;
the footfall order stays the gait's), each value a further axis of the grid:

    python -m nermo_policy.open_loop_sweep --terrain stairs:step_height=0.015,tread=0.1 \
        --gaits walk_step --rho 0.025 --theta 0.5 0.6 0.7 --frequency 0.6 0.8 1.0 --duty 0.8 0.85 0.9
"""
from __future__ import annotations

import argparse
import dataclasses
import itertools
from dataclasses import dataclass

import numpy as np

from nermo_policy.decoder import GAITS, ActionBounds, Gait, PolarAction, gait_variant, limits_in_gait, resolve_gait


@dataclass(frozen=True)
class SweepRow:
    gait: str                 # the gait's name (a variant's lists its changes: 'walk_step[duty=0.85]')
    rho_front: float          # [m]
    rho_hind: float           # [m]
    theta: float              # [rad]
    frequency: float          # [Hz]
    median_progress: float    # [m] along the track, over the episodes
    max_progress: float       # [m]
    successes: int
    falls: int
    episodes: int


class _FixedAction:
    """The same normalised action every stride, kept in float64 (policy_io.OpenLoopPolicy casts
    to float32 like a network would, and the contact dynamics turn that rounding into other
    episodes)."""
    def __init__(self, normalised):
        self.normalised = normalised

    def act(self, obs):
        return self.normalised


def _envelope(gait: str | Gait, table: ActionBounds | None = None) -> ActionBounds:
    """The bounds with the gait's limits as the range: a fixed action may be anywhere the robot
    allows (config/action_bounds.yaml 'limits', less a body surge's share of theta), also beyond
    the policies' default range. table: the loaded config/action_bounds.yaml, if at hand."""
    b = table or ActionBounds.load()
    in_gait = limits_in_gait(b, resolve_gait(gait))
    return dataclasses.replace(b, low=b.limit_low.copy(), high=in_gait.limit_high.copy())


def _normalised_action(env, rho_front, rho_hind, theta, frequency) -> np.ndarray:
    """The uniform action (front/hind lift, one sweep and frequency), clipped to the bounds, normalised."""
    action = PolarAction(np.array([rho_front, rho_front, rho_hind, rho_hind]), np.full(4, float(theta)),
                         np.full(4, float(frequency)))
    return env.bounds.to_normalised(env.bounds.clip(action.as_vector())[0])


def run_setting(terrain: str, gait: str | Gait, rho_front: float, rho_hind: float, theta: float, frequency: float,
                episodes: int = 4, seed: int = 100) -> SweepRow:
    """`episodes` evaluation episodes (reset seeds seed, seed + 1, ...) with one fixed action;
    gait: a name of decoder.GAITS or a variant (decoder.gait_variant)."""
    from nermo_policy.env import NermoTerrainEnv
    from nermo_policy.evaluate import run_episode
    env = NermoTerrainEnv(terrain, seed=seed, gait=gait, action_bounds=_envelope(gait))
    policy = _FixedAction(_normalised_action(env, rho_front, rho_hind, theta, frequency))
    eps = [run_episode(env, policy, seed + k) for k in range(episodes)]
    progress = [e["progress_m"] for e in eps]
    return SweepRow(env.decoder.gait.name, rho_front, rho_hind, float(theta), float(frequency), float(np.median(progress)),
                    float(max(progress)), sum(e["success"] for e in eps), sum(e["reason"] == "fell" for e in eps),
                    episodes)


@dataclass(frozen=True)
class TraceRow:
    stride: int
    position: tuple           # base x, y, z [m], world
    yaw_deg: float
    side_contacts: dict       # "robot geom>terrain geom" -> control ticks in contact, normal within 60 deg of horizontal


def geom_names(model) -> list[str]:
    """Every geom's name by id ('geom<id>' for an unnamed one)."""
    import mujoco
    return [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}" for g in range(model.ngeom)]


def terrain_contacts(model, data, names, side_only: bool = False) -> list[str]:
    """'robot geom>terrain geom' for each robot-terrain contact; side_only: only those whose normal
    is within 60 deg of horizontal (a riser or a wall, not a tread)."""
    out = []
    for i in range(data.ncon):
        c = data.contact[i]
        b1, b2 = model.geom_bodyid[c.geom1], model.geom_bodyid[c.geom2]
        if (b1 == 0) == (b2 == 0) or (side_only and abs(c.frame[2]) >= 0.5):
            continue                       # robot-robot, terrain-terrain, or (side_only) a tread
        robot, other = (c.geom2, c.geom1) if b1 == 0 else (c.geom1, c.geom2)
        out.append(f"{names[robot]}>{names[other]}")
    return out


def trace_setting(terrain: str, gait: str | Gait, rho_front: float, rho_hind: float, theta: float, frequency: float,
                  seed: int = 100, max_strides: int = 60) -> list[TraceRow]:
    """One episode with one fixed action (the start of reset seed `seed`), stride by stride."""
    import collections
    import math

    from nermo_policy.env import NermoTerrainEnv
    env = NermoTerrainEnv(terrain, seed=seed, gait=gait, action_bounds=_envelope(gait))
    a = _normalised_action(env, rho_front, rho_hind, theta, frequency)
    env.reset(seed=seed)
    sim = env.sim
    m, d = sim.model, sim.data
    names = geom_names(m)
    counts = collections.Counter()
    step = sim.step

    def step_and_look(targets=None):        # contacts sampled once per control tick (100 Hz)
        res = step(targets)
        counts.update(terrain_contacts(m, d, names, side_only=True))
        return res

    sim.step = step_and_look                # this env's instance only
    env.tick_by_tick = True                 # so that every tick goes through it
    rows = []
    for k in range(max_strides):
        counts.clear()
        _, _, terminated, truncated, _ = env.step(a)
        rows.append(TraceRow(k, tuple(float(v) for v in sim.base_position()), math.degrees(sim.base_yaw()),
                             dict(counts.most_common())))
        if terminated or truncated:
            break
    return rows


def gait_grid(gaits, duties=None, sways=None, sway_phases=None, lift_rises=None, lift_falls=None,
              surges=None, surge_phases=None) -> list:
    """Every named gait x every variant of it the lists ask for (None or empty = the gait's own value):
    names for the plain gaits, decoder.Gait objects for the variants. Raises ValueError."""
    if bool(lift_rises) != bool(lift_falls):
        raise ValueError("a lift profile needs both --lift-rise and --lift-fall")
    lifts = list(itertools.product(lift_rises, lift_falls)) if lift_rises else [None]
    out = []
    for name, duty, amp, phase, lift, surge, surge_phase in itertools.product(
            gaits, duties or [None], sways or [None], sway_phases or [None], lifts, surges or [None], surge_phases or [None]):
        if (duty, amp, phase, lift, surge, surge_phase) == (None,) * 6:
            out.append(name)
        else:
            out.append(gait_variant(name, duty=duty, spine_sway=amp, spine_phase=phase, lift_profile=lift,
                                    surge=surge, surge_phase=surge_phase))
    return out


def sweep(terrain: str, gaits, rhos, rhos_hind, thetas, frequencies, episodes: int = 4, seed: int = 100) -> list[SweepRow]:
    """Every combination; gaits: names or Gait variants (gait_grid); rhos_hind None = the same
    lift front and hind. Best median progress first."""
    rows = []
    for gait, rho, rho_h, theta, f in itertools.product(gaits, rhos, rhos_hind or [None], thetas, frequencies):
        rows.append(run_setting(terrain, gait, rho, rho if rho_h is None else rho_h, theta, f, episodes, seed))
    rows.sort(key=lambda r: (r.successes, r.median_progress), reverse=True)
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m nermo_policy.open_loop_sweep", description=__doc__.splitlines()[0])
    p.add_argument("--terrain", required=True, help="terrain spec, e.g. stairs:step_height=0.015")
    p.add_argument("--gaits", nargs="+", default=["walk", "walk_sway", "walk_step"], choices=sorted(GAITS))
    p.add_argument("--duty", type=float, nargs="+", default=None, help="stance fractions in (0, 1) (default: the gait's)")
    p.add_argument("--sway", type=float, nargs="+", default=None, help="[rad] spine sway amplitudes (default: the gait's)")
    p.add_argument("--sway-phase", type=float, nargs="+", default=None, help="[rad] spine sway phases (default: the gait's)")
    p.add_argument("--lift-rise", type=float, nargs="+", default=None,
                   help="fractions of the swing to full lift (with --lift-fall; default: the gait's profile)")
    p.add_argument("--lift-fall", type=float, nargs="+", default=None, help="fractions of the swing to land in")
    p.add_argument("--surge", type=float, nargs="+", default=None,
                   help="[rad] fore-aft body surge amplitudes (default: the gait's)")
    p.add_argument("--surge-phase", type=float, nargs="+", default=None, help="[rad] body surge phases (default: the gait's)")
    p.add_argument("--rho", type=float, nargs="+", default=[0.015, 0.025], help="[m] lift (front, or all legs)")
    p.add_argument("--rho-hind", type=float, nargs="+", default=None, help="[m] hind lift (default: = --rho)")
    p.add_argument("--theta", type=float, nargs="+", default=[0.45, 0.7], help="[rad] sweep half-amplitude")
    p.add_argument("--frequency", type=float, nargs="+", default=[0.8, 1.2, 1.8], help="[Hz] stride frequency")
    p.add_argument("--episodes", type=int, default=4, help="episodes per setting (default 4)")
    p.add_argument("--seed", type=int, default=100, help="reset seed of the first episode")
    p.add_argument("--top", type=int, default=12, help="rows to print (default 12)")
    p.add_argument("--trace", action="store_true",
                   help="one setting (one value per option), one episode: per-stride pose and side contacts")
    a = p.parse_args(argv)
    if a.episodes < 1 or a.top < 1:
        p.error("--episodes and --top must be >= 1")
    bounds = ActionBounds.load()
    for name, values, k in (("--rho", a.rho + (a.rho_hind or []), 0), ("--theta", a.theta, 4),
                            ("--frequency", a.frequency, 8)):
        lo, hi = bounds.limit_low[k], bounds.limit_high[k]
        bad = [v for v in values if not lo <= v <= hi]
        if bad:
            p.error(f"{name} {bad} outside the action limits [{lo}, {hi}] (config/action_bounds.yaml)")
    try:
        gaits = gait_grid(a.gaits, a.duty, a.sway, a.sway_phase, a.lift_rise, a.lift_fall, a.surge, a.surge_phase)
    except ValueError as exc:
        p.error(str(exc))
    for gait in gaits:                      # a body surge takes its share of theta's limit
        top = _envelope(gait, bounds).high[4]
        if max(a.theta) > top:
            p.error(f"--theta {max(a.theta)} beyond {top:g} rad, the limit in gait "
                    f"{resolve_gait(gait).name} (its body surge moves the sweep centre)")
    from nermo_sim.terrain import TerrainSpecError
    if a.trace:
        many = [n for n, v in (("--gaits", a.gaits), ("--rho", a.rho), ("--rho-hind", a.rho_hind or [0]),
                               ("--theta", a.theta), ("--frequency", a.frequency), ("--duty", a.duty or [0]),
                               ("--sway", a.sway or [0]), ("--sway-phase", a.sway_phase or [0]),
                               ("--lift-rise", a.lift_rise or [0]), ("--lift-fall", a.lift_fall or [0]),
                               ("--surge", a.surge or [0]), ("--surge-phase", a.surge_phase or [0])) if len(v) != 1]
        if many:
            p.error(f"--trace runs one setting: give one value for {', '.join(many)}")
        try:
            trace = trace_setting(a.terrain, gaits[0], a.rho[0], (a.rho_hind or a.rho)[0], a.theta[0], a.frequency[0],
                                  a.seed)
        except TerrainSpecError as exc:
            p.error(str(exc))
        gait_name = resolve_gait(gaits[0]).name
        print(f"{a.terrain}, {gait_name}, rho {a.rho[0] * 1000:g}/{(a.rho_hind or a.rho)[0] * 1000:g} mm, theta "
              f"{a.theta[0]:g}, f' {a.frequency[0]:g} Hz, reset seed {a.seed}: per stride, base x y z [m], yaw [deg], "
              "control ticks pressing on a vertical face (top 3)")
        for r in trace:
            top = ", ".join(f"{k} {v}" for k, v in list(r.side_contacts.items())[:3])
            print(f"  {r.stride:2d}  x {r.position[0]:.3f} y {r.position[1]:+.3f} z {r.position[2]:.3f}  "
                  f"yaw {r.yaw_deg:+6.1f}  {top}")
        return 0
    try:
        rows = sweep(a.terrain, gaits, a.rho, a.rho_hind, a.theta, a.frequency, a.episodes, a.seed)
    except TerrainSpecError as exc:
        p.error(str(exc))
    n = len(rows)
    print(f"{a.terrain}: {n} fixed actions x {a.episodes} episodes (evaluation protocol); "
          f"best {min(n, a.top)} by median progress")
    for r in rows[:a.top]:
        print(f"  {r.gait:9s} rho {r.rho_front * 1000:4.1f}/{r.rho_hind * 1000:4.1f} mm "
              f"theta {r.theta:.2f} f' {r.frequency:.2f} Hz: "
              f"progress median {r.median_progress:.2f} m, max {r.max_progress:.2f} m; "
              f"{r.successes}/{r.episodes} successes, {r.falls} falls")
    best = max(r.max_progress for r in rows)
    print(f"farthest any fixed action got: {best:.2f} m; successes in total: {sum(r.successes for r in rows)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
