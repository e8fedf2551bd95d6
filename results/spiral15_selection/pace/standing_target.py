# scratch measurement (results/spiral15_selection.md, "Where the climb's pace goes"): the shipped
# spiral policy with one non-leg servo (head_pitch, tail_yaw, ...) held at another angle than the
# standing pose's, 200-stride episodes from seed SEED.
#   python results/spiral15_selection/pace/standing_target.py ANGLE EPISODES SEED JOINT [TERRAIN]
import sys

import numpy as np

from nermo_policy.evaluate import evaluation_env, run_episode
from nermo_policy.policy_io import load_policy

value, n, seed0, joint = float(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
terrain = sys.argv[5] if len(sys.argv) > 5 else "spiral:step_height=0.015"
pol = load_policy("policies/spiral15/policy.npz")
env = evaluation_env(pol, terrain, seed=seed0, max_strides=200)
env.decoder.standing_targets[env.decoder.joint_names.index(joint)] = value
eps = [run_episode(env, pol, seed0 + k) for k in range(n)]
p = np.array([e["progress_m"] for e in eps]); s = np.array([e["strides"] for e in eps])
ok = [e for e in eps if e["success"]]
print(f"{joint} {value:+.2f}: median progress {np.median(p):.3f} m, mean pace {np.mean(p / s) * 1000:.1f} mm/stride, "
      f"falls {sum(e['reason'] == 'fell' for e in eps)}/{n}, reached {len(ok)}, "
      f"strides of reached {np.median([e['strides'] for e in ok]) if ok else '-'}")
