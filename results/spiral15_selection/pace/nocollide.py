# scratch: the shipped spiral policy with some robot geoms' collisions switched off
import sys, numpy as np, mujoco
import nermo_sim.terrain as T
d, lo, hi, m = T.TERRAINS["spiral"]["step_height"]
T.TERRAINS["spiral"]["step_height"] = (d, 0.0005, hi, m)
from nermo_policy.policy_io import load_policy
from nermo_policy.evaluate import evaluation_env, run_episode
terrain, policy, n, geoms = sys.argv[1], sys.argv[2], int(sys.argv[3]), [g for g in sys.argv[4].split(",") if g]
max_strides = int(sys.argv[5]) if len(sys.argv) > 5 else 200
pol = load_policy(policy)
env = evaluation_env(pol, terrain, seed=2000, max_strides=max_strides)
reset = env.reset
def patched(*a, **k):
    out = reset(*a, **k)
    mm = env.sim.model
    for g in geoms:
        i = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_GEOM, g)
        assert i >= 0, g
        mm.geom_contype[i] = 0; mm.geom_conaffinity[i] = 0
    return out
env.reset = patched
eps = [run_episode(env, pol, 2000 + k) for k in range(n)]
p = np.array([e["progress_m"] for e in eps]); s = np.array([e["strides"] for e in eps])
fell = sum(e["reason"] == "fell" for e in eps); ok = [e for e in eps if e["success"]]
print(f"{terrain} off={geoms} max_strides={max_strides}: median progress {np.median(p):.3f} m, progress/stride {1000*np.mean(p/s):.1f} mm, falls {fell}/{n}, reached {len(ok)}, median strides of those {np.median([e['strides'] for e in ok]) if ok else '-'}")
