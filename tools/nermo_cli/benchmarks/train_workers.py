"""Training throughput by the number of env workers: PPO on NermoTerrain-v0 with K
SubprocVecEnv workers, for each K in turn, the same strides per PPO update (n_steps x K held at
the config's), interleaved rounds in one process run, so every K sees the same machine.

Why it exists: SB3 steps its envs in lockstep, each step waiting for the slowest worker, and a
stride's simulated length follows the policy's frequency (0.5-2 Hz: 50-200 control ticks), so
two workers on two cores leave both idle part of the time (docs/training.md, "Throughput").
More workers than cores fill those gaps. Prints strides/s per run, the median per K and its
ratio to the first K, the workers' CPU seconds over the wall time (how many cores they kept
busy), and the extrapolated minutes per 0.25M strides.

    ./nermo bench train_workers [--quick]
    python -m nermo_cli.benchmarks.train_workers [--config FILE] [--workers 2 4] [--steps 4096] [--rounds 2]

Default config: the 0.25M benchmark run's (results/unshipped/stairs10_fwd6_250k/config.yaml,
from policies/stairs5, so the actions are a trained walk's). Target (issue 5): a 0.25M run
within 60 minutes on this 2-core machine.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
DEFAULT_CONFIG = ROOT / "results" / "unshipped" / "stairs10_fwd6_250k" / "config.yaml"


def _cpu_timed(thunk):
    """Wrap an env thunk so that the worker counts the CPU seconds its env spends (reset + step)."""
    def make():
        import gymnasium as gym

        class CpuTimed(gym.Wrapper):
            cpu = 0.0

            def step(self, action):
                t = time.process_time()
                out = self.env.step(action)
                self.cpu += time.process_time() - t
                return out

            def reset(self, **kwargs):
                t = time.process_time()
                out = self.env.reset(**kwargs)
                self.cpu += time.process_time() - t
                return out
        return CpuTimed(thunk())
    return make


def n_steps_for(cfg: dict, workers: int) -> int:
    """Rollout steps per worker that keep the config's strides per update (n_steps x n_envs)."""
    per_update = cfg["ppo"]["n_steps"] * cfg["n_envs"]
    if workers < 1 or per_update % workers:
        raise ValueError(f"{workers} workers do not divide the config's {per_update} strides per update "
                         f"(n_steps {cfg['ppo']['n_steps']} x n_envs {cfg['n_envs']})")
    return per_update // workers


def one_run(cfg: dict, workers: int, steps: int) -> dict:
    """PPO learning `steps` strides with `workers` env workers; wall time and the workers' CPU time."""
    import copy

    import torch
    from nermo_policy import train as T
    torch.set_num_threads(1)
    cfg = copy.deepcopy(cfg)
    cfg["ppo"]["n_steps"] = n_steps_for(cfg, workers)
    cfg["n_envs"] = workers
    venv = T.build_vec_env(cfg, None, wrap=_cpu_timed)
    try:
        model = T.start_model(cfg, venv)
        t0 = time.perf_counter()
        model.learn(total_timesteps=steps, progress_bar=False)
        wall = time.perf_counter() - t0
        cpu = sum(venv.get_attr("cpu"))
        strides = model.num_timesteps
    finally:
        venv.close()
    return {"workers": workers, "n_steps": cfg["ppo"]["n_steps"], "strides": strides, "wall": wall,
            "strides_per_s": strides / wall, "worker_cores": cpu / wall}


def compare(config, workers, steps: int, rounds: int, out=sys.stdout) -> dict:
    from nermo_policy import train as T
    cfg = T.resolve(config=str(config))
    if cfg.get("init_from") and not Path(cfg["init_from"]).is_absolute():
        cfg["init_from"] = str(ROOT / cfg["init_from"])     # the committed configs name it from the root
    for k in workers:
        n_steps_for(cfg, k)                 # every K checked before the first run
    print(f"PPO on {cfg['terrain']} ({config}), {steps} strides per run, "
          f"{cfg['ppo']['n_steps'] * cfg['n_envs']} strides per update, {rounds} interleaved round(s)", file=out)
    print(f"{'round':>5s} {'workers':>7s} {'n_steps':>7s} {'strides/s':>10s} {'worker cores busy':>18s}", file=out)
    runs = []
    for r in range(rounds):
        for k in workers:
            run = one_run(cfg, k, steps)
            runs.append(run)
            print(f"{r + 1:5d} {k:7d} {run['n_steps']:7d} {run['strides_per_s']:10.1f} {run['worker_cores']:18.2f}",
                  file=out, flush=True)
    medians = {k: statistics.median(x["strides_per_s"] for x in runs if x["workers"] == k) for k in workers}
    base = medians[workers[0]]
    for k in workers:
        print(f"{k} workers: median {medians[k]:.1f} strides/s = {medians[k] / base:.2f}x {workers[0]} workers; "
              f"0.25M strides in {2.5e5 / medians[k] / 60:.0f} min", file=out)
    return {"runs": runs, "medians": medians}


def run(quick: bool = False) -> int:
    compare(DEFAULT_CONFIG, [2, 4], 1024 if quick else 4096, 1 if quick else 2)
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(DEFAULT_CONFIG), help="a training config (default: the 0.25M run's)")
    ap.add_argument("--workers", type=int, nargs="+", default=[2, 4], help="worker counts to compare (first = baseline)")
    ap.add_argument("--steps", type=int, default=4096, help="strides per run")
    ap.add_argument("--rounds", type=int, default=2, help="interleaved rounds")
    a = ap.parse_args(argv)
    if a.steps < 1 or a.rounds < 1:
        ap.error("--steps and --rounds must be >= 1")
    try:
        compare(a.config, a.workers, a.steps, a.rounds)
    except ValueError as exc:
        ap.error(str(exc))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
