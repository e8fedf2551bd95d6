"""Gymnasium env throughput: strides per second of NermoTerrain-v0 (one process, one core),
and its ratio to a bare Python loop of mujoco.mj_step doing the same physics: every stride the
env walked is replayed from its recorded MuJoCo state with the same controls, tick by tick, and
the replay is checked to end in the same state bit for bit. (The env steps a stride's physics
in one mujoco.rollout call, Simulation.step_block, so it can come close to that loop or beat it;
a second table times it against the same env stepping tick by tick, a third against the same env
with MuJoCo's constraint islands on, its default.) Each stride is replayed right after
the env walked it, so both timings see the same machine (this VM's speed moves by 2x within an hour; the ratio does not);
the env's resets are timed but not replayed, so the ratio is conservative. Also splits one
stride's cost into physics+IMU (Simulation.step, and Simulation.step_block as the env steps it),
decoder ticks and perception.

    python -m nermo_cli.benchmarks.env [--quick]
    python -m nermo_cli.benchmarks.env --baseline    # open-loop trot: progress and reward per stride

Target (issue 5): >= 60 strides/s on one core.
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np


def bench(terrain: str, strides: int, policy: str) -> dict:
    import mujoco
    from nermo_policy.decoder import OPEN_LOOP_TROT
    from nermo_policy.env import NermoTerrainEnv
    from nermo_sim.simulation import SUBSTEPS

    env = NermoTerrainEnv(terrain=terrain, seed=0, max_strides=60)
    trot = env.bounds.to_normalised(OPEN_LOOP_TROT.as_vector()).astype(np.float32)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    for _ in range(3):                                  # warm-up
        env.step(trot)
    env.reset(seed=1)
    m, d = env.sim.model, env.sim.data
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.empty(mujoco.mj_stateSize(m, spec))
    d2 = mujoco.MjData(m)
    ticks = []                                          # the controls of the stride being walked
    step, step_block = env.sim.step, env.sim.step_block
    sim = env.sim

    def recording_step(targets=None):                   # timed with the env: slightly pessimistic for it
        res = step(targets)
        ticks.append(d.ctrl.copy())
        return res

    def recording_block(targets):                       # the env's path: a stride's ticks in one block
        res = step_block(targets)
        ticks.extend(sim.clamp_targets(targets)[:res.stamps.size + res.diverged])
        return res

    sim.step, sim.step_block = recording_step, recording_block
    sim_t0 = env.sim.time
    sim_time = 0.0
    n = 0
    wall = bare = 0.0
    same = True
    while n < strides:
        a = trot if policy == "trot" else rng.uniform(-1, 1, 12).astype(np.float32)
        mujoco.mj_getState(m, d, state, spec)
        ticks.clear()
        t0 = time.perf_counter()
        _, _, te, tr, _ = env.step(a)
        wall += time.perf_counter() - t0
        # at once, so that both see the same machine: the bare loop does the same physics
        # steps with the same controls from the same state, and nothing else
        mujoco.mj_setState(m, d2, state, spec)
        t0 = time.perf_counter()
        for c in ticks:
            d2.ctrl[:] = c
            for _ in range(SUBSTEPS):
                mujoco.mj_step(m, d2)
        bare += time.perf_counter() - t0
        same = same and bool(np.array_equal(d2.qpos, d.qpos))
        n += 1
        if te or tr:
            sim_time += env.sim.time - sim_t0
            t0 = time.perf_counter()
            env.reset()
            wall += time.perf_counter() - t0          # the env's resets count against it (not replayed)
            sim_t0 = env.sim.time
    sim_time += env.sim.time - sim_t0
    sim.step, sim.step_block = step, step_block
    return {"terrain": terrain, "policy": policy, "strides": n, "sim_time": sim_time, "wall": wall,
            "strides_per_s": n / wall, "bare_wall": bare, "ratio": wall / bare, "same_physics": same,
            "realtime_factor": sim_time / wall}


def _interleaved(envs: dict, strides: int) -> tuple[dict, bool]:
    """Step the envs (same seed) with the same random actions, stride by stride in turn so that
    each sees the same machine: their wall times, and whether observations and rewards agreed
    exactly (the first env against each other one)."""
    wall = dict.fromkeys(envs, 0.0)
    for env in envs.values():
        env.reset(seed=1)
    rng = np.random.default_rng(0)
    same = True
    first = next(iter(envs))
    for _ in range(strides):
        a = rng.uniform(-1, 1, 12).astype(np.float32)
        out = {}
        for mode, env in envs.items():
            t0 = time.perf_counter()
            out[mode] = env.step(a)
            if out[mode][2] or out[mode][3]:
                env.reset()
            wall[mode] += time.perf_counter() - t0
        same = same and all(bool(np.array_equal(out[first][0], o[0])) and out[first][1] == o[1] for o in out.values())
    return wall, same


def block_speedup(terrain: str, strides: int) -> dict:
    """The env as it runs (a stride's ticks in one Simulation.step_block) against the same env
    stepping tick by tick (env.tick_by_tick, the path a hook on sim.step needs)."""
    from nermo_policy.env import NermoTerrainEnv

    envs = {mode: NermoTerrainEnv(terrain=terrain, seed=0, max_strides=60) for mode in ("block", "tick")}
    envs["tick"].tick_by_tick = True
    wall, same = _interleaved(envs, strides)
    return {"terrain": terrain, "strides": strides, "block_strides_per_s": strides / wall["block"],
            "tick_strides_per_s": strides / wall["tick"], "speedup": wall["tick"] / wall["block"], "same": same}


def island_speedup(terrain: str, strides: int) -> dict:
    """The env as it runs (nermo_sim.model turns MuJoCo's constraint islands off) against the same
    env with MuJoCo's default, islands found at every physics step."""
    import mujoco
    from nermo_policy.env import NermoTerrainEnv

    envs = {mode: NermoTerrainEnv(terrain=terrain, seed=0, max_strides=60) for mode in ("off", "default")}
    island = int(mujoco.mjtDisableBit.mjDSBL_ISLAND)
    assert envs["off"].sim.model.opt.disableflags & island, "the model no longer turns islands off"
    envs["default"].sim.model.opt.disableflags &= ~island
    wall, same = _interleaved(envs, strides)
    flags = {mode: bool(env.sim.model.opt.disableflags & island) for mode, env in envs.items()}
    return {"terrain": terrain, "strides": strides, "off_strides_per_s": strides / wall["off"],
            "default_strides_per_s": strides / wall["default"], "speedup": wall["default"] / wall["off"],
            "same": same, "islands_off": flags}   # after the run: each env still stepped as it was set


def breakdown(terrain: str = "flat", strides: int = 40) -> dict:
    """Per-stride cost of the three parts, measured separately on the same work."""
    from nermo_perception import stride_features
    from nermo_policy.decoder import OPEN_LOOP_TROT, Decoder
    from nermo_sim import Simulation

    sim = Simulation(terrain, seed=0)
    dec = Decoder(start_mode="open_loop")
    ticks = int(round(strides / OPEN_LOOP_TROT.stride_frequency / sim.CONTROL_DT))
    t_dec = t_sim = 0.0
    stamps, gyro, accel = np.zeros(ticks), np.zeros((ticks, 3)), np.zeros((ticks, 3))
    targets = np.zeros((ticks, sim.standing_targets.size))
    for k in range(ticks):
        t0 = time.perf_counter()
        r = dec.tick(sim.time)
        if r.stride:
            dec.submit(OPEN_LOOP_TROT)
        t1 = time.perf_counter()
        res = sim.step(r.targets)
        t2 = time.perf_counter()
        t_dec += t1 - t0
        t_sim += t2 - t1
        stamps[k], gyro[k], accel[k] = res.imu.stamp, res.imu.gyro, res.imu.accel
        targets[k] = r.targets
    per = ticks // strides
    # the same ticks again as the env steps them: one Simulation.step_block per stride
    twin = Simulation(terrain, seed=0)
    t0 = time.perf_counter()
    blocks = [twin.step_block(targets[s:s + per]) for s in range(0, ticks, per)]
    t_block = time.perf_counter() - t0
    same = bool(np.array_equal(np.concatenate([b.imu[:, :3] for b in blocks]), gyro))
    t0 = time.perf_counter()
    for s in range(strides):
        sl = slice(s * per, (s + 1) * per)
        stride_features(stamps[sl], gyro[sl], accel[sl], stamps[sl][0], stamps[sl][0] + per * sim.CONTROL_DT,
                        sorted_stamps=True)
    t_perc = time.perf_counter() - t0
    # the decoder as the env runs it: the boundary tick, the tick that takes the new action, the
    # rest of the stride in one Decoder.ticks_ahead slice (the same targets, test_decoder.py)
    ahead = Decoder(start_mode="open_loop")
    t0 = time.perf_counter()
    for s in range(strides):
        ahead.tick(float(s))
        ahead.submit(OPEN_LOOP_TROT)
        ahead.tick(math.nan)
        ahead.ticks_ahead(ahead.ticks_to_boundary())
    t_ahead = time.perf_counter() - t0
    return {"sim_ms": 1e3 * t_sim / strides, "block_ms": 1e3 * t_block / strides, "block_same": same,
            "decoder_ms": 1e3 * t_dec / strides, "decoder_ahead_ms": 1e3 * t_ahead / strides,
            "perception_ms": 1e3 * t_perc / strides}


def run(quick: bool = False) -> int:
    n = 60 if quick else 300
    print(f"Gymnasium env NermoTerrain-v0, one step = one stride ({n} strides per row, one process)")
    print(f"{'terrain':26s} {'actions':7s} {'strides/s':>10s} {'sim s/wall s':>13s} {'env/bare mj_step':>17s} "
          f"{'replay = env':>13s}")
    rows = []
    for terrain, policy in (("flat", "trot"), ("stairs:step_height=0.01", "trot"), ("ramp:slope_deg=10", "random")):
        r = bench(terrain, n, policy)
        rows.append(r)
        print(f"{terrain:26s} {policy:7s} {r['strides_per_s']:10.1f} {r['realtime_factor']:13.1f} {r['ratio']:16.2f}x "
              f"{'yes' if r['same_physics'] else 'NO':>13s}")
    comparisons = (
        ("the same env stepping tick by tick (env.tick_by_tick) against one block per stride", block_speedup,
         ("tick by tick", "tick_strides_per_s"), ("blocks", "block_strides_per_s")),
        ("the same env with MuJoCo's constraint islands found at every physics step (MuJoCo's default) "
         "against off (nermo_sim.model)", island_speedup,
         ("islands on", "default_strides_per_s"), ("off", "off_strides_per_s")))
    for title, compare, (slow, slow_key), (fast, fast_key) in comparisons:
        print(f"\n{title}, random actions, {n // 2} strides each, interleaved")
        for terrain in ("stairs:step_height=0.01", "spiral:step_height=0.015"):
            r = compare(terrain, n // 2)
            print(f"{terrain:26s} {slow} {r[slow_key]:6.1f} strides/s, {fast} {r[fast_key]:6.1f}: "
                  f"{r['speedup']:.2f}x, same observations and rewards: {'yes' if r['same'] else 'NO'}")
    b = breakdown(strides=20 if quick else 60)
    total = b["block_ms"] + b["decoder_ahead_ms"] + b["perception_ms"]
    print(f"per stride (0.8 s, 80 ticks): physics + IMU {b['sim_ms']:.2f} ms tick by tick (Simulation.step), "
          f"{b['block_ms']:.2f} ms in one Simulation.step_block (same stream: {'yes' if b['block_same'] else 'NO'}); "
          f"decoder {b['decoder_ms']:.2f} ms tick by tick, {b['decoder_ahead_ms']:.2f} ms as the env runs it "
          f"(Decoder.ticks_ahead); perception {b['perception_ms']:.2f} ms (sum with the block and ticks_ahead {total:.2f} ms)")
    worst = min(r["strides_per_s"] for r in rows)
    print(f"target >= 60 strides/s on one core: {'met' if worst >= 60 else 'NOT met'} (slowest row {worst:.1f})")
    return 0


def open_loop_table(episodes: int = 5) -> int:
    """OPEN_LOOP_TROT in the env on flat, ramp 10 deg and stairs 10 mm (seeds 0..episodes-1)."""
    from nermo_policy.decoder import OPEN_LOOP_TROT
    from nermo_policy.env import NermoTerrainEnv
    print(f"open-loop trot (OPEN_LOOP_TROT), {episodes} episodes per terrain, seeds 0..{episodes - 1}")
    for terrain in ("flat", "ramp:slope_deg=10", "stairs:step_height=0.01"):
        env = NermoTerrainEnv(terrain, seed=0)
        a = env.bounds.to_normalised(OPEN_LOOP_TROT.as_vector()).astype(np.float32)
        per, rew, succ, fell, off = [], [], 0, 0, 0
        for ep in range(episodes):
            env.reset(seed=ep)
            rs = []
            while True:
                _, r, te, tr, info = env.step(a)
                rs.append(r)
                if te or tr:
                    break
            per.append(info["progress"] / info["strides"])
            rew.append(float(np.mean(rs)))
            succ += info["success"]
            fell += info["fell"]
            off += info["off_line"]
        print(f"{terrain:25s} progress/stride {100 * np.mean(per):5.1f} cm  reward/stride {np.mean(rew):+.2f}  "
              f"success {succ}/{episodes}  fell {fell}  off line {off}")
    return 0


if __name__ == "__main__":
    from nermo_cli.benchmarks import script_args
    args = script_args("env", __doc__, baseline=True)
    sys.exit(open_loop_table() if args.baseline else run(quick=args.quick))
