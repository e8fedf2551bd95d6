"""`nermo demo` (what `make demo` runs): the four nodes over DDS, one evaluation episode.

sim_node, perception_node, policy_node and decoder_node as separate processes
(`./nermo up`), on ramp:slope_deg=10 by default, at real_time_factor 1 (real time, as the
robot would walk; `--real-time-factor 0` is lockstep, one tick per servo command, exact and
about 1.5x faster here; docs/stack.md has the measurements). The policy is a shipped one (policies/<name>/ whose
config.yaml names the same terrain, else the same terrain family) or, when none exists,
the open-loop baseline, which the output says. Leaves in --out (default out/demo/):
episode/ (rosbag2, mcap: every topic), demo.png (trajectory x-y and x-z, Env features over
strides), demo.gif (the bag's episode, `./nermo video --bag`), summary.json, logs/.
"""
from __future__ import annotations

import argparse
import shutil
import time
from pathlib import Path

from nermo_cli import CliError, check_output

HELP = "run the whole stack for one evaluation episode; leave a bag, a PNG, a GIF and a summary in out/demo/"
ROOT = Path(__file__).resolve().parents[3]
DEFAULT_TERRAIN = "ramp:slope_deg=10"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--terrain", default=DEFAULT_TERRAIN, help=f"terrain spec (default {DEFAULT_TERRAIN})")
    p.add_argument("--out", default=str(ROOT / "out" / "demo"), help="output folder (default out/demo)")
    p.add_argument("--policy", help="policy to use instead of the shipped one (run dir, .zip, .npz, or 'open-loop')")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--real-time-factor", type=float, default=1.0,
                   help="default 1 (real time); 0 = lockstep, as fast as the stack answers (docs/stack.md)")
    p.add_argument("--start-mode", default="random", choices=("center", "random"),
                   help="random (default): uniformly in the start zone from --seed, as the evaluation protocol does")
    p.add_argument("--via-bridge", action="store_true", help="through robot_emulator + serial_bridge instead of sim_node")


def shipped_policy(terrain: str, policies_dir: Path = ROOT / "policies") -> "tuple[Path | None, str]":
    """The shipped policy for a terrain: exact spec match first, then same family. (path, why)."""
    import yaml

    from nermo_sim.terrain import parse_terrain
    want = parse_terrain(terrain)
    if not policies_dir.is_dir():
        return None, f"no {policies_dir.relative_to(ROOT) if policies_dir.is_relative_to(ROOT) else policies_dir}/ folder"
    exact, family = [], []
    for d in sorted(p for p in policies_dir.iterdir() if p.is_dir()):
        cfg = d / "config.yaml"
        try:
            spec = parse_terrain(str(yaml.safe_load(cfg.read_text())["terrain"]))
        except Exception:                 # noqa: BLE001 - not a run dir we understand: skip it
            continue
        if str(spec) == str(want):
            exact.append(d)
        elif spec.name == want.name:
            family.append(d)
    if exact:
        return exact[0], f"shipped policy trained on {want}"
    if family:
        return family[0], f"shipped policy of the {want.name} family (trained on another {want.name})"
    return None, f"no shipped policy for {want} in {policies_dir}"


def plot(result, terrain: str, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from nermo_sim.terrain import Terrain
    tr = np.array(result.trajectory) if result.trajectory else np.zeros((0, 4))
    fig, ax = plt.subplots(2, 2, figsize=(12, 8))
    a = ax[0, 0]
    a.plot(tr[:, 1], tr[:, 2], "b-", lw=1.5, label="trunk (ground truth)")
    if len(tr):
        a.plot(tr[0, 1], tr[0, 2], "go", label="start")
        a.plot(tr[-1, 1], tr[-1, 2], "rs", label="end")
    a.set_xlabel("x [m]")
    a.set_ylabel("y [m]")
    a.set_title("trajectory, x-y (top view)")
    a.axis("equal")
    a.grid(True, alpha=0.3)
    a.legend(fontsize=8)
    a = ax[0, 1]
    t = Terrain(terrain)
    if len(tr):
        xs = np.linspace(min(tr[:, 1].min(), 0) - 0.1, tr[:, 1].max() + 0.3, 400)
        a.fill_between(xs, [t.height_at(x, 0.0) for x in xs], -0.02, color="0.85", label="ground (y = 0)")
    a.plot(tr[:, 1], tr[:, 3], "b-", lw=1.5, label="trunk height")
    a.set_xlabel("x [m]")
    a.set_ylabel("z [m]")
    a.set_title("trajectory, x-z (side view)")
    a.grid(True, alpha=0.3)
    a.legend(fontsize=8)
    feats = [f for f in result.features]
    idx = [f.stride_index for f in feats]
    chans = ("gyro_x", "gyro_y", "gyro_z", "accel_x")
    for col, (field, label) in enumerate((("amplitude_1", "F(f1), strongest sinusoid's amplitude"),
                                          ("frequency_1", "f1 [Hz]"))):
        a = ax[1, col]
        for c in chans:
            vals = [getattr(getattr(f, c), field) for f in feats]
            a.plot(idx, vals, ".-", label=c + (" [m/s^2]" if c.startswith("accel") else " [rad/s]") * (field == "amplitude_1"))
        bad = [f.stride_index for f in feats if not f.valid]
        for b in bad:
            a.axvline(b, color="r", alpha=0.2)
        a.set_xlabel("stride")
        a.set_title(f"Env features over strides: {label}")
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
    o = result.outcome
    if o is not None:
        fig.suptitle(f"{terrain}: {o.strides} strides, {o.progress:.2f} m, "
                     f"{'success' if o.success else 'no success'} ({o.reason}), {o.sim_time:.1f} s;"
                     f" policy {Path(result.policy).name}")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def film(bag: Path, gif: Path, terrain: str) -> None:
    """The episode the bag recorded as a GIF (`./nermo video --bag`, 5 fps, 320 x 180: ~5 s), from
    sim_node's or (--via-bridge) robot_emulator's ground truth; a bag without one gets none, and
    says so."""
    from nermo_policy import episode_video
    try:
        episode_video.check_rendering()
        motion = episode_video.read_bag_motion(bag)
        episode_video.film_bag(motion, terrain, gif, size=(320, 180), every_ticks=20, header=f"make demo: {terrain}")
    except (episode_video.BagVideoError, RuntimeError) as exc:
        print(f"nermo demo: no video: {exc}")


def run(args: argparse.Namespace) -> int:
    from nermo_cli.commands import up
    from nermo_sim.terrain import TerrainSpecError, parse_terrain
    try:
        terrain = str(parse_terrain(args.terrain))
    except TerrainSpecError as exc:
        raise CliError(str(exc)) from None
    out = Path(args.out)
    bag = out / "episode"
    if bag.exists() and not (bag / "metadata.yaml").exists():
        raise CliError(f"{bag} exists and is not a bag written by a previous demo; remove it or choose another --out")
    if args.policy:
        policy, why = args.policy, "given with --policy"
    else:
        path, why = shipped_policy(terrain)
        policy = str(path) if path else None
    ns = argparse.Namespace(terrain=terrain, policy=policy, nodes=up.DEFAULT_NODES, duration=0.0, seed=args.seed,
                            real_time_factor=args.real_time_factor, start_mode=args.start_mode, record=str(bag),
                            via_bridge=args.via_bridge, corrupt_rate=0.0, max_strides=0, log_dir=str(out / "logs"),
                            summary_json=None, timeout=600.0)
    check_output("--out", out, directory=True)
    up.check_args(ns)             # every option, before the previous demo's bag is deleted
    print(f"nermo demo: terrain {terrain}; " + (f"policy {policy} ({why})" if policy and policy != "open-loop" else
          f"{why}: running the OPEN-LOOP BASELINE (policy_node with policy:=open-loop), not a trained policy"), flush=True)
    out.mkdir(parents=True, exist_ok=True)
    if bag.exists():
        shutil.rmtree(bag)
    if (out / "demo.gif").exists():
        (out / "demo.gif").unlink()     # never a previous demo's video beside this demo's bag
    t0 = time.monotonic()
    result = up.run_stack(ns)
    total = time.monotonic() - t0
    if result.error:
        print(f"nermo demo: error: {result.error}")
    for w in result.warnings:
        print(f"nermo demo: warning: {w}")
    png, gif = out / "demo.png", out / "demo.gif"
    if result.outcome is not None:
        plot(result, terrain, png)
        film(bag, gif, terrain)
    up.write_summary_json(out / "summary.json", result, terrain)
    print("nermo demo: summary")
    for line in up.summary_lines(result, terrain):
        print("  " + line)
    print(f"  total        {total:.1f} s wall for the whole run (node start-up included)")
    print(f"nermo demo: left in {out}/: bag {bag}/ (mcap), plot {png}, "
          + (f"video {gif}, " if gif.exists() else "") + f"summary {out / 'summary.json'}, logs {out / 'logs'}/")
    return result.rc
