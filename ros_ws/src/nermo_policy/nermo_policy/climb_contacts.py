"""Where does the climb lose its pace? The riser contacts of every stride on the climb (a measurement).

Runs a policy's evaluation episodes as `./nermo eval` does, one control tick at a time, and
for every stride that ends on the climb (between the first riser and the last one up, as
`walked_line` counts them) records in how many of its ticks a robot part pressed on a riser
or a wall (a contact whose normal is within 60 deg of horizontal: not a tread). It prints the
progress per stride (along the centre line) by that share, which feet and parts pressed, and
in which part of each foot's stance or swing.

    python -m nermo_policy.climb_contacts --policy policies/spiral15 --terrain spiral:step_height=0.015 --episodes 20

A diagnosis, not an evaluation: `./nermo eval` is.
"""
from __future__ import annotations

import collections
import math
from dataclasses import dataclass

import numpy as np

LEGS = ("lf", "rf", "lh", "rh")
#: stride groups by the share of its ticks with a side contact: [low, high)
SHARE_GROUPS = ((0.0, 1e-9), (1e-9, 0.1), (0.1, 0.3), (0.3, 0.6), (0.6, 1.0 + 1e-9))
STANCE_BINS, SWING_BINS = 4, 5


@dataclass(frozen=True)
class ClimbContacts:
    seeds: int
    progress: tuple           # [m] progress of every stride that ended on the climb
    side_share: tuple         # share of that stride's ticks with a side contact (0..1)
    parts: dict               # robot geom -> ticks with a side contact, on the climb
    foot_phase: dict          # (leg, 'stance'|'swing', bin) -> ticks with that foot on a side
    touched: dict             # terrain geom kind (its name without the index) -> ticks, on the climb


def climb_contacts(policy, terrain: str, seeds) -> ClimbContacts:
    """The policy's evaluation episodes on `seeds`, tick by tick: the side contacts of the climb."""
    from nermo_policy.evaluate import evaluation_env
    from nermo_policy.open_loop_sweep import geom_names, terrain_contacts
    seeds = list(seeds)
    env = evaluation_env(policy, terrain, seed=seeds[0] if seeds else 0)
    t = env.terrain
    flight = t.flight_up()
    if flight is None:
        raise ValueError(f"terrain {terrain!r} has no steps up; climb_contacts reads stairs and spirals")
    first, tread, steps = flight
    env.tick_by_tick = True
    sim, dec = env.sim, env.decoder
    names = geom_names(sim.model)
    duty = 2.0 * math.pi * dec.gait.duty_factor
    ticks = []                                   # (leg phases, side contacts) of the stride running
    plain_step = sim.step

    def step(*args, **kwargs):
        phases = np.mod(dec.clock.phase + dec.phase_offsets, 2.0 * math.pi)   # the tick's leg phases
        res = plain_step(*args, **kwargs)
        ticks.append((phases, terrain_contacts(sim.model, sim.data, names, side_only=True)))
        return res

    sim.step = step
    progress, share = [], []
    parts, foot_phase, touched = collections.Counter(), collections.Counter(), collections.Counter()
    try:
        for seed in seeds:
            obs, _ = env.reset(seed=seed)
            before = t.progress(sim.base_position()[:2])
            while True:
                ticks.clear()
                obs, _, terminated, truncated, _ = env.step(policy.act(obs))
                now = t.progress(sim.base_position()[:2])
                if first <= now <= first + steps * tread and ticks:
                    progress.append(float(now - before))
                    share.append(sum(1 for _, c in ticks if c) / len(ticks))
                    for phases, contacts in ticks:
                        touching = {c.split(">")[0] for c in contacts}
                        parts.update(touching)
                        touched.update({c.split(">")[1].rstrip("0123456789_") for c in contacts})
                        for k, leg in enumerate(LEGS):
                            if f"{leg}_foot" in touching:
                                foot_phase[(leg, *_phase_bin(phases[k], duty))] += 1
                before = now
                if terminated or truncated:
                    break
    finally:
        sim.step = plain_step
    return ClimbContacts(len(seeds), tuple(progress), tuple(share), dict(parts), dict(foot_phase), dict(touched))


def _phase_bin(phase: float, duty: float) -> tuple[str, int]:
    """('stance', quarter) or ('swing', fifth) of a leg phase in [0, 2 pi); stance is [0, duty)."""
    if phase < duty:
        return "stance", min(int(STANCE_BINS * phase / duty), STANCE_BINS - 1)
    return "swing", min(int(SWING_BINS * (phase - duty) / (2.0 * math.pi - duty)), SWING_BINS - 1)


def by_share(cc: ClimbContacts) -> list[tuple[float, float, int, float]]:
    """(low, high, strides, mean progress [m]) per SHARE_GROUPS group that holds strides."""
    p, s = np.asarray(cc.progress), np.asarray(cc.side_share)
    rows = []
    for lo, hi in SHARE_GROUPS:
        m = (s >= lo) & (s < hi)
        if m.any():
            rows.append((lo, hi, int(m.sum()), float(p[m].mean())))
    return rows


def report(cc: ClimbContacts) -> str:
    if not cc.progress:
        return f"{cc.seeds} episodes: no stride ended on the climb"
    rows = [f"{cc.seeds} episodes, {len(cc.progress)} strides on the climb, progress {1000 * np.mean(cc.progress):.1f} "
            "mm/stride on average",
            "| ticks of the stride with a riser/wall contact | strides | progress [mm/stride] |", "| --- | --- | --- |"]
    for lo, hi, n, mean in by_share(cc):
        label = "none" if hi <= 1e-9 else f"{100 * lo:.0f}–{min(100 * hi, 100):.0f} %"
        rows.append(f"| {label} | {n} | {1000 * mean:.1f} |")
    rows += ["", "| foot | side-contact ticks in stance, by quarter | in swing, by fifth |", "| --- | --- | --- |"]
    for leg in LEGS:
        st = [cc.foot_phase.get((leg, "stance", b), 0) for b in range(STANCE_BINS)]
        sw = [cc.foot_phase.get((leg, "swing", b), 0) for b in range(SWING_BINS)]
        rows.append(f"| {leg} | {sum(st)}: {' / '.join(map(str, st))} | {sum(sw)}: {' / '.join(map(str, sw))} |")
    top = sorted(cc.parts.items(), key=lambda kv: -kv[1])[:8]
    rows.append("robot parts on a riser or wall (ticks): " + ", ".join(f"{k} {v}" for k, v in top))
    rows.append("what they touched (ticks): " + ", ".join(
        f"{k} {v}" for k, v in sorted(cc.touched.items(), key=lambda kv: -kv[1])))
    return "\n".join(rows)


def main(argv=None) -> int:
    from nermo_policy import diagnostic_cli
    p = diagnostic_cli.parser("climb_contacts", __doc__, episodes=20,
                              terrain_help="a stairs or spiral spec, e.g. spiral:step_height=0.015")
    a = diagnostic_cli.read(p, p.parse_args(argv))
    try:
        cc = climb_contacts(a.policy, a.terrain, a.seeds)
    except ValueError as exc:   # a terrain without steps up
        p.error(str(exc))
    print(report(cc))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
