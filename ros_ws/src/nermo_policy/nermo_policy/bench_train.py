"""Training throughput benchmark: PPO learner overhead vs the real env, in one process run.

    python -m nermo_policy.bench_train [--steps 4096] [--envs 2]

Prints timesteps/s of (1) the bare env stepping the open-loop trot on one core, (2) PPO
learning on a dummy env with the same spaces (no physics: the learner's own cost, rollout
bookkeeping + SGD), (3) PPO learning on NermoTerrain-v0 with the flat family's config and
--envs SubprocVecEnv workers, and the ratios, plus the extrapolated wall time per 10k strides
and per 0.25M. Numbers vary with machine load (the cores are shared).
"""
from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np


class DummyNermo(gym.Env):
    """Same spaces as NermoTerrain-v0, 60-step episodes, no physics."""
    observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(40,), dtype=np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, shape=(12,), dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self.np_random.normal(size=40).astype(np.float32), {}

    def step(self, action):
        self.t += 1
        return (self.np_random.normal(size=40).astype(np.float32), float(-np.square(action).mean()), False,
                self.t >= 60, {})


def main(argv=None) -> int:
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize
    from nermo_policy import train as T
    from nermo_policy.decoder import OPEN_LOOP_TROT, ActionBounds
    from nermo_policy.env import NermoTerrainEnv
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=4096)
    ap.add_argument("--envs", type=int, default=2)
    a = ap.parse_args(argv)
    torch.set_num_threads(1)
    cfg = T.resolve("flat", None, n_envs=a.envs, total_timesteps=a.steps, seed=0)

    env = NermoTerrainEnv("flat", seed=0)
    act = ActionBounds.load().to_normalised(OPEN_LOOP_TROT.as_vector())
    env.reset()
    t0, n = time.perf_counter(), 0
    while n < 600:
        _, _, te, tr, _ = env.step(act)
        n += 1
        if te or tr:
            env.reset()
    env_rate = n / (time.perf_counter() - t0)

    venv = VecNormalize(DummyVecEnv([DummyNermo for _ in range(a.envs)]), gamma=cfg["ppo"]["gamma"])
    model = T.build_model(cfg, venv)
    t0 = time.perf_counter()
    model.learn(a.steps)
    dummy_rate = a.steps / (time.perf_counter() - t0)
    venv.close()

    venv = T.build_vec_env(cfg, None)
    model = T.build_model(cfg, venv)
    t0 = time.perf_counter()
    model.learn(a.steps)
    real_rate = a.steps / (time.perf_counter() - t0)
    venv.close()

    print(f"bare env, open-loop trot, 1 core         : {env_rate:8.0f} strides/s")
    print(f"PPO learn, dummy env x{a.envs} (learner only) : {dummy_rate:8.0f} timesteps/s")
    print(f"PPO learn, NermoTerrain-v0 x{a.envs} (Subproc): {real_rate:8.0f} timesteps/s "
          f"= {real_rate / env_rate:.2f} x the bare env on one core")
    print(f"learner share of the real run's wall time  : {real_rate / dummy_rate * 100:5.1f} %")
    print(f"wall time per 10k strides (--envs {a.envs})     : {1e4 / real_rate:8.0f} s; "
          f"per 0.25M: {2.5e5 / real_rate / 60:.0f} min")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
