"""`nermo export --policy RUN_DIR|MODEL.zip --out policy.npz [--train-state train_state.npz]`:
the weights-only policy format (actor MLP arrays + observation normalisation), loadable
without pickle (nermo_policy.policy_io); with --train-state also the whole network and the
observation statistics a curriculum stage starts from (`./nermo train --init-from`)."""
from __future__ import annotations

import argparse

from nermo_cli import CliError, check_output

HELP = "export a trained SB3 policy to a weights-only .npz (no pickle needed to load it)"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--policy", required=True, help="run directory or SB3 .zip (a pickle: only files you trust)")
    p.add_argument("--out", required=True, help="output .npz")
    p.add_argument("--train-state", default=None, metavar="OUT.npz",
                   help="also write the run's train state (actor, critic, log std, obs statistics); needs a run directory")


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    import numpy as np
    from nermo_policy.policy_io import (VECNORM_FILE, PolicyFileError, Sb3Policy, export_npz, load_npz, load_policy,
                                        load_train_state, read_vecnormalize, save_train_state, train_state_of)
    if not args.out.endswith(".npz"):
        raise CliError(f"--out must end in .npz, got {args.out}")
    if args.train_state is not None and not args.train_state.endswith(".npz"):
        raise CliError(f"--train-state must end in .npz, got {args.train_state}")
    check_output("--out", args.out)
    if args.train_state is not None:
        check_output("--train-state", args.train_state)
    if args.train_state is not None and not Path(args.policy).is_dir():
        raise CliError(f"--train-state needs a run directory (model.zip + vecnormalize.pkl), got {args.policy}")
    try:
        pol = load_policy(args.policy)
        if not isinstance(pol, Sb3Policy):
            raise CliError(f"{args.policy} is a {pol.kind} policy, not an SB3 model: nothing to export")
        # the model loaded above, with the statistics' count (not kept by load_policy)
        state = None if args.train_state is None else train_state_of(
            pol.model, read_vecnormalize(Path(args.policy) / VECNORM_FILE).obs_rms, args.policy)
        out = export_npz(pol, args.out)
        check = load_npz(out)
        written = None if state is None else save_train_state(state, args.train_state)
        again = None if written is None else load_train_state(written)
    except PolicyFileError as exc:
        raise CliError(str(exc)) from None
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(64, 40)).astype(np.float32)
    err = max(float(np.abs(pol.act(o) - check.act(o)).max()) for o in obs)
    print(f"wrote {out} ({out.stat().st_size / 1024:.0f} KiB); max action difference to the SB3 policy "
          f"on 64 random observations: {err:.2e}")
    if again is not None:
        same = again.params.keys() == state.params.keys() and all(
            np.array_equal(again.params[k], v) for k, v in state.params.items())
        if not same:
            raise CliError(f"{written}: reads back differently from what was written")
        print(f"wrote {written} ({written.stat().st_size / 1024:.0f} KiB): {len(state.params)} network arrays "
              f"(actor, critic, log std), observation statistics over {state.obs_count:.0f} samples")
    return 0
