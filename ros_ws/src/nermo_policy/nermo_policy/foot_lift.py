"""How high do the feet really rise? A measurement, not a test (docs/decoder.md, "Limits").

The decoder commands a foot lift of rho (radius shortening at mid-swing), but what counts on
stairs is how high the foot gets above the ground in the world: the body sags or tips
towards a swinging leg, and servos lag at high stride frequencies. This walks the robot on
flat ground with one uniform action per gait and frequency, optionally with a lateral spine
sway (spine_flex = A sin(clock phase + offset), not part of the decoder), and prints per leg
the highest foot clearance and the forward travel per stride.

    python -m nermo_policy.foot_lift [--rho 0.025] [--theta 0.5] [--frequencies 0.5 0.8 1.2 1.6]
                                     [--sway-amplitude 0.3] [--strides 6]
    python -m nermo_policy.foot_lift --sweep   # walk: f' x theta x sway amplitude x 8 phases
    python -m nermo_policy.foot_lift --plot-swing docs/images/swing_profiles.png   # walk vs walk_step
"""
from __future__ import annotations

import argparse
import itertools
import math

import numpy as np

from nermo_policy.decoder import GAITS, ActionBounds, Decoder, PolarAction

LEGS = ("lf", "rf", "lh", "rh")


def measure(gait: str, rho: float, theta: float, frequency: float, strides: int = 6,
            sway_amplitude: float = 0.0, sway_offset: float = 0.0, seed: int = 0) -> dict:
    """Walk `strides` strides on flat ground (the first two are settling, not measured)."""
    import mujoco
    from nermo_sim.simulation import Simulation
    sim = Simulation("flat", seed=seed)
    dec = Decoder(sim.description, ActionBounds.load(), start_mode="stand", dt=sim.CONTROL_DT, gait=gait)
    action = PolarAction.uniform(rho, theta, frequency)
    dec.submit(action)
    m, d = sim.model, sim.data
    sites = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{leg}_foot") for leg in LEGS]
    foot_radius = float(m.geom_size[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "lf_foot")][0])
    settle = 2.0 / frequency
    heights, phases, t, x_start = [], [], 0.0, None
    for _ in range(int(round((strides + 2) / frequency / sim.CONTROL_DT))):
        tick = dec.tick(t)
        if tick.stride is not None:      # a policy sends an action every stride; without one the
            dec.submit(action)           # decoder stops after 4 strides (its watchdog)
        assert not tick.standing
        q = tick.targets.copy()
        if sway_amplitude:
            q[dec.spine_idx] = sway_amplitude * math.sin(dec.clock.phase + sway_offset)
        sim.step(q)
        t += sim.CONTROL_DT
        if t >= settle:
            if x_start is None:
                x_start = float(d.qpos[0])
            heights.append(d.site_xpos[sites, 2].copy())
            phases.append(dec.clock.phase / (2.0 * math.pi))
    lift = np.max(np.asarray(heights), axis=0) - foot_radius
    last_stride = dec.clock.ticks_per_stride
    return {"gait": gait, "frequency": frequency, "sway_amplitude": sway_amplitude, "sway_offset": sway_offset,
            "max_clearance_m": dict(zip(LEGS, map(float, lift))),
            "travel_per_stride_m": (float(d.qpos[0]) - x_start) / strides,
            "last_stride_clearance_m": np.asarray(heights)[-last_stride:] - foot_radius,   # (ticks, 4 legs)
            "last_stride_clock": np.asarray(phases)[-last_stride:]}                        # gait-clock fraction [0, 1)


def plot_swing(out, gaits=("walk", "walk_step"), rho: float = 0.025, theta: float = 0.6, frequency: float = 1.2):
    """Two panels: (a) the commanded foot path of each gait in the hip frame, (b) the measured
    clearance of the left hind foot over its last stride on flat ground (the same action)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from nermo_policy.evaluate import save_figure
    lh = LEGS.index("lh")
    phases = np.linspace(0.0, 2.0 * math.pi, 400)
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for gait in gaits:
        r, psi = Decoder(gait=gait).foot_paths(phases, PolarAction.uniform(rho, theta, frequency))   # over one stride
        r, psi = r[:, lh], psi[:, lh]
        ax[0].plot(1000 * r * np.sin(psi), -1000 * r * np.cos(psi), label=gait)
        m = measure(gait, rho, theta, frequency)
        order = np.argsort(m["last_stride_clock"])
        c = m["last_stride_clearance_m"][order, lh]
        ax[1].plot(m["last_stride_clock"][order], 1000 * c, label=f"{gait} (max {1000 * c.max():.0f} mm)")
    ax[0].set_xlabel("x forward of the hip [mm]")
    ax[0].set_ylabel("z [mm]")
    ax[0].set_aspect("equal")
    ax[0].set_title(f"(a) commanded foot path, rho {rho * 1000:.0f} mm, theta {theta} rad")
    ax[1].axhline(15, color="0.5", ls="--", lw=1, label="15 mm riser")
    lift_off = GAITS[gaits[0]].swing_start[lh]
    ax[1].axvspan(lift_off, lift_off + 1.0 - GAITS[gaits[0]].duty_factor, color="0.9", label="commanded swing")
    ax[1].set_xlabel("gait clock [fraction of the stride]")
    ax[1].set_ylabel("left hind foot clearance [mm]")
    ax[1].set_title(f"(b) measured on flat ground, {frequency} Hz")
    for a in ax:
        a.legend(fontsize=8)
    return save_figure(fig, out)


def sweep(rho: float = 0.025, strides: int = 4, min_travel: float = 0.03, top: int = 8,
          frequencies=(0.8, 1.2), thetas=(0.5, 0.7), amplitudes=(0.15, 0.3, 0.45), phases: int = 8) -> list[tuple]:
    """Walk without and with a spine sway over f' x theta x amplitude x `phases` phases; returns
    (hind clearance, travel, f', theta, amplitude, phase index) of the settings with the highest
    hind-foot clearance among those that still travel >= min_travel per stride, best first, and
    prints the no-sway rows."""
    rows = []
    for f, theta in itertools.product(frequencies, thetas):
        base = measure("walk", rho, theta, f, strides)
        hind = min(base["max_clearance_m"]["lh"], base["max_clearance_m"]["rh"])
        print(f"walk {f:.1f} Hz theta {theta}: no sway: hind clearance {hind * 1000:5.1f} mm, "
              f"travel {base['travel_per_stride_m'] * 1000:5.1f} mm/stride", flush=True)
        for amp, k in itertools.product(amplitudes, range(phases)):
            r = measure("walk", rho, theta, f, strides, amp, k * 2 * math.pi / phases)
            hind = min(r["max_clearance_m"]["lh"], r["max_clearance_m"]["rh"])
            rows.append((hind, r["travel_per_stride_m"], f, theta, amp, k))
    rows.sort(reverse=True)
    return [row for row in rows if row[1] >= min_travel][:top]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m nermo_policy.foot_lift", description=__doc__.splitlines()[0])
    p.add_argument("--rho", type=float, default=0.025, help="[m] commanded lift (default: the bound, 25 mm)")
    p.add_argument("--theta", type=float, default=0.5, help="[rad] sweep half-amplitude")
    p.add_argument("--frequencies", type=float, nargs="+", default=[0.5, 0.8, 1.2, 1.6], help="[Hz]")
    p.add_argument("--sway-amplitude", type=float, default=0.3, help="[rad] spine sway rows at 0.8 Hz (0: none)")
    p.add_argument("--strides", type=int, default=6)
    p.add_argument("--sweep", action="store_true", help="search spine-sway settings of the walk instead (~15 s)")
    p.add_argument("--plot-swing", metavar="PNG", help="draw the walk's and walk_step's foot paths and measured "
                   "hind-foot clearance (docs/images/swing_profiles.png) instead")
    a = p.parse_args(argv)
    if a.plot_swing:
        print(f"wrote {plot_swing(a.plot_swing)}")
        return 0
    if a.sweep:
        best = sweep(a.rho)
        print("highest hind-foot clearance with a spine sway, among settings travelling >= 30 mm/stride:")
        for hind, travel, f, theta, amp, k in best:
            print(f"  walk {f:.1f} Hz theta {theta} sway {amp:.2f} rad at phase +{k}/4 pi: "
                  f"hind clearance {hind * 1000:5.1f} mm, travel {travel * 1000:5.1f} mm/stride")
        return 0
    print(f"commanded lift rho = {a.rho * 1000:.0f} mm, theta = {a.theta} rad, flat ground; "
          "max foot clearance [mm] LF RF LH RH | travel per stride [mm]")
    rows = [(g, f, 0.0, 0.0) for g in GAITS for f in a.frequencies]      # walk_sway: its own sway
    if a.sway_amplitude:
        rows += [("walk", 0.8, a.sway_amplitude, k * math.pi / 2) for k in range(4)]
    for gait, f, amp, off in rows:
        r = measure(gait, a.rho, a.theta, f, a.strides, amp, off)
        c = " ".join(f"{v * 1000:5.1f}" for v in r["max_clearance_m"].values())
        sway = f" spine sway {amp:+.1f} rad at phase +{off:.2f}" if amp else ""
        print(f"{gait:9s} {f:.1f} Hz{sway:32s} {c} | {r['travel_per_stride_m'] * 1000:6.1f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
