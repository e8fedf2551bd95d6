"""scratch: does putting each terrain geom on its own static body change mj_step's cost or its numbers?"""
import sys, time
import mujoco, numpy as np
from nermo_sim.simulation import Simulation
from nermo_policy.decoder import Decoder, PolarAction
from terrain_bodies import split_terrain_geoms   # this folder (on sys.path as the script's own)

spec = sys.argv[1] if len(sys.argv) > 1 else "stairs:step_height=0.01"
sim = Simulation(terrain=spec, seed=0)
split_xml, moved = split_terrain_geoms(sim.xml)

def rollout(xml, n=3000):
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    sim.reset(seed=0)
    # copy the start state of the project's sim
    d.qpos[:] = sim.data.qpos; d.qvel[:] = sim.data.qvel; d.ctrl[:] = sim.data.ctrl
    mujoco.mj_forward(m, d)
    dec = Decoder(start_mode="open_loop", gait="walk_step")
    a = PolarAction.uniform(0.02, 0.6, 1.0)
    phases = np.linspace(0, 2 * np.pi, 100, endpoint=False)
    targets = [dec.targets_at(p, a)[0] for p in phases]
    qs, ncon = [], 0
    t0 = time.perf_counter()
    for k in range(n):
        if k % 5 == 0:
            d.ctrl[:len(targets[0])] = targets[(k // 5) % 100]
        mujoco.mj_step(m, d)
        ncon += d.ncon
    dt = time.perf_counter() - t0
    return dt / n * 1e6, np.array(d.qpos), ncon, d.timer

for name, xml in (("as is", sim.xml), (f"split ({moved} bodies)", split_xml), ("as is", sim.xml), (f"split ({moved} bodies)", split_xml)):
    us, q, ncon, timer = rollout(xml)
    print(f"{name:20s} {us:6.1f} us/step  ncon total {ncon}  qpos[:3] {q[:3]}  narrow {timer[mujoco.mjtTimer.mjTIMER_COL_NARROW].duration/ max(1,timer[mujoco.mjtTimer.mjTIMER_COL_NARROW].number)*1e6:.1f} us broad {timer[mujoco.mjtTimer.mjTIMER_COL_BROAD].duration/max(1,timer[mujoco.mjtTimer.mjTIMER_COL_BROAD].number)*1e6:.1f} us")
    if name == "as is": ref = q
    else: print("   bit-identical to 'as is':", np.array_equal(q, ref), " max |dq|", np.max(np.abs(q - ref)))
