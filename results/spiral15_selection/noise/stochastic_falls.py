"""Falls within the protocol's 60 strides: the same SB3 policy acting deterministically (as the
evaluation does) and sampling its actions (as in training), on the same seeds.

Outside every rule (results/spiral15_selection.md, "Candidate 29's falls and the action noise").
python results/spiral15_selection/noise/stochastic_falls.py RUN_DIR TERRAIN EPISODES [SEED0]
RUN_DIR holds the run's model.zip and vecnormalize.pkl (runs/, not kept in git)."""
import sys

import numpy as np

from nermo_policy.evaluate import evaluation_env
from nermo_policy.policy_io import load_sb3_zip


def episodes(policy, terrain, seeds, deterministic, sample_seed=0):
    env = evaluation_env(policy, terrain, seed=seeds[0])
    policy.model.set_random_seed(sample_seed)
    out = []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        while True:
            x = np.asarray(obs, dtype=np.float32)
            if policy.obs_norm is not None:
                x = policy.obs_norm(x).astype(np.float32)
            action, _ = policy.model.predict(x, deterministic=deterministic)
            obs, _, terminated, truncated, info = env.step(np.asarray(action, dtype=np.float32))
            if terminated or truncated:
                break
        out.append((bool(info["fell"]), bool(info.get("success")), float(info["progress"]), int(info["strides"])))
    return out


def main(argv):
    run, terrain, n = argv[0], argv[1], int(argv[2])
    seed0 = int(argv[3]) if len(argv) > 3 else 2000
    policy = load_sb3_zip(f"{run}/model.zip")
    seeds = list(range(seed0, seed0 + n))
    print(f"{run}/model.zip on {terrain}, seeds {seeds[0]}-{seeds[-1]}, the protocol's episodes")
    for name, det in (("deterministic", True), ("sampled (training noise)", False)):
        rows = episodes(policy, terrain, seeds, det)
        falls = sum(r[0] for r in rows)
        print(f"{name:26s} falls {falls}/{n}, successes {sum(r[1] for r in rows)}/{n}, "
              f"median progress {np.median([r[2] for r in rows]):.3f} m, median strides {np.median([r[3] for r in rows]):.0f}")


if __name__ == "__main__":
    main(sys.argv[1:])
