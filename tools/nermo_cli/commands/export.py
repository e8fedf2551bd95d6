"""`nermo export --policy RUN_DIR|MODEL.zip --out policy.npz`: the weights-only policy format
(actor MLP arrays + observation normalisation), loadable without pickle (nermo_policy.policy_io)."""
from __future__ import annotations

import argparse

from nermo_cli import CliError

HELP = "export a trained SB3 policy to a weights-only .npz (no pickle needed to load it)"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--policy", required=True, help="run directory or SB3 .zip (a pickle: only files you trust)")
    p.add_argument("--out", required=True, help="output .npz")


def run(args: argparse.Namespace) -> int:
    import numpy as np
    from nermo_policy.policy_io import PolicyFileError, Sb3Policy, export_npz, load_npz, load_policy
    if not args.out.endswith(".npz"):
        raise CliError(f"--out must end in .npz, got {args.out}")
    try:
        pol = load_policy(args.policy)
        if not isinstance(pol, Sb3Policy):
            raise CliError(f"{args.policy} is a {pol.kind} policy, not an SB3 model: nothing to export")
        out = export_npz(pol, args.out)
        check = load_npz(out)
    except PolicyFileError as exc:
        raise CliError(str(exc)) from None
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(64, 40)).astype(np.float32)
    err = max(float(np.abs(pol.act(o) - check.act(o)).max()) for o in obs)
    print(f"wrote {out} ({out.stat().st_size / 1024:.0f} KiB); max action difference to the SB3 policy "
          f"on 64 random observations: {err:.2e}")
    return 0
