# scratch: the physical actions the policy chooses on the approach and on the climb
import sys, numpy as np
import nermo_sim.terrain as T
d, lo, hi, m = T.TERRAINS["spiral"]["step_height"]
T.TERRAINS["spiral"]["step_height"] = (d, 0.0005, hi, m)
from nermo_policy.policy_io import load_policy
from nermo_policy.evaluate import evaluation_env
pol = load_policy(sys.argv[2]); terrain = sys.argv[1]; n = int(sys.argv[3])
env = evaluation_env(pol, terrain, seed=2000, max_strides=200)
rows = {"approach": [], "climb": []}
prog_rows = {"approach": [], "climb": []}
for k in range(n):
    obs, info = env.reset(seed=2000 + k)
    prev = 0.0
    while True:
        a = pol.act(obs)
        phys = env.bounds.to_physical(np.clip(a, -1, 1))
        obs, r, term, trunc, info = env.step(a)
        p = info["progress"]
        where = "approach" if prev < 0.75 else "climb"
        rows[where].append(phys); prog_rows[where].append(p - prev); prev = p
        if term or trunc:
            break
for w, v in rows.items():
    v = np.array(v)
    print(f"{terrain} {w}: {len(v)} strides, progress {1000*np.mean(prog_rows[w]):.1f} mm/stride; rho [mm] LF RF LH RH", np.round(1000 * v[:, 0:4].mean(0), 1),
          "theta [rad]", np.round(v[:, 4:8].mean(0), 3), "f [Hz]", np.round(v[:, 8:12].mean(0), 2))
