"""`nermo train --terrain SPEC [--steps N] [--seed S] [--envs K] [--out DIR] [--config YAML] [--init-from DIR]
[--gait NAME]`: SB3 PPO on
NermoTerrain-v0 (nermo_policy.train); writes a run directory (docs/training.md)."""
from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

from nermo_cli import CliError, check_output

HELP = "train a PPO policy on a terrain (SB3; hyper-parameters from config/ppo/FAMILY.yaml)"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--terrain", default=None, help="terrain spec, e.g. flat, ramp:slope_deg=10, stairs:step_height=0.01")
    p.add_argument("--steps", type=int, default=None, help="total timesteps (strides); default from the config (250000)")
    p.add_argument("--seed", type=int, default=None, help="seed (default from the config: 0)")
    p.add_argument("--envs", type=int, default=None, help="parallel envs, SubprocVecEnv (default from the config: 2)")
    p.add_argument("--out", default=None, help="run directory (default runs/<terrain>_s<seed>_<time>)")
    p.add_argument("--config", default=None, help="YAML merged over the family defaults (e.g. a run's config.yaml)")
    p.add_argument("--init-from", default=None, metavar="DIR",
                   help="start from another run's weights and observation statistics (curriculum): a run "
                        "directory, or a shipped policies/<name> directory (its train_state.npz)")
    p.add_argument("--gait", default=None, help="footfall pattern, a name of decoder.GAITS (default: the task file's)")
    p.add_argument("--checkpoint-every", type=int, default=None,
                   help="[timesteps] checkpoint period (default from the config: 25000)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _slug(spec: str) -> str:
    return "".join(c if c.isalnum() or c in "._-" else "_" for c in spec)


def _init_from_hint(source) -> str:
    """A relative init_from is read from the working directory (saved configs name their parents
    from the repository root): where it is not there but is in the repository, say so."""
    from nermo_cli.launcher import ROOT
    path = Path(str(source))
    if path.is_absolute() or path.exists() or not (ROOT / path).exists() or Path.cwd().resolve() == ROOT:
        return ""
    return (f" (a relative init_from is read from the working directory, {Path.cwd()}; the repository has "
            f"{ROOT / path}: run from {ROOT}, or give --init-from {ROOT / path})")


def run(args: argparse.Namespace) -> int:
    from nermo_sim.terrain import TerrainSpecError
    from nermo_policy import policy_io
    from nermo_policy.train import ConfigError, check_out, init_state, resolve, strides_trained, train
    if args.terrain == "":
        raise CliError("empty terrain spec: give e.g. --terrain stairs:step_height=0.01")
    try:
        cfg = resolve(args.terrain, args.config, total_timesteps=args.steps, seed=args.seed, n_envs=args.envs,
                      checkpoint_every=args.checkpoint_every, init_from=args.init_from, gait=args.gait)
    except (ConfigError, TerrainSpecError) as exc:
        raise CliError(str(exc)) from None
    out = (Path(args.out) if args.out
           else Path("runs") / f"{_slug(cfg['terrain'])}_s{cfg['seed']}_{time.strftime('%Y%m%d-%H%M%S')}")
    try:            # before any work: nothing is written to a place that cannot take it
        check_out(out)
    except ConfigError as exc:
        raise CliError(str(exc)) from None
    check_output("--out", out, directory=True)
    try:            # the parent, its state and its config.yaml, before any directory
        start = init_state(cfg["init_from"], cfg) if cfg["init_from"] else None
    except ConfigError as exc:
        raise CliError(str(exc) + _init_from_hint(cfg["init_from"])) from None
    command = "./nermo " + shlex.join(sys.argv[1:])
    per_update = cfg["ppo"]["n_steps"] * cfg["n_envs"]
    steps = strides_trained(cfg)
    rounded = "" if steps == cfg["total_timesteps"] else f" (SB3 trains whole updates of {per_update}: {steps})"
    print(f"training PPO on {cfg['terrain']}: {cfg['total_timesteps']} timesteps{rounded}, {cfg['n_envs']} envs, "
          f"seed {cfg['seed']} -> {out}")
    t0 = time.monotonic()
    try:
        train(cfg, out, command=command, progress_bar=not args.no_progress, start=start)
    except ConfigError as exc:
        raise CliError(str(exc)) from None
    dt = time.monotonic() - t0
    checkpoints = ", checkpoints/" if any((out / policy_io.CHECKPOINTS_DIR).glob("*.zip")) else ""
    print(f"done in {dt:.0f} s ({steps / dt:.0f} timesteps/s); wrote {out}/model.zip, "
          f"vecnormalize.pkl, policy.npz, train_state.npz, config.yaml, monitor/, logs/{checkpoints}")
    print(f"evaluate: ./nermo eval --policy {out}/policy.npz --terrain {cfg['terrain']} --episodes 100 "
          f"--json {out}/eval.json   (policy.npz, as the shipped policies and the results; the run directory "
          "itself is evaluated through model.zip, docs/training.md)")
    return 0
