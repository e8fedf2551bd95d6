"""Training curves like the paper's Fig. 6 from `./nermo train` run directories.

Reads RUN/monitor/env*.monitor.csv (SB3 Monitor: one row per episode, r = undiscounted
episode reward of the *raw* env, l = strides, t = wall seconds since the start, plus
success/progress), orders the episodes of all workers by their end time, and puts each
at the cumulative number of timesteps (strides) trained when it ended. Plot: reward per
episode (moving average) vs timesteps, one line per run, and the success rate (moving
average of the success flag) beneath it.
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from nermo_policy.evaluate import save_figure


class RunDirError(ValueError):
    pass


def read_episodes(run_dir) -> dict:
    """{'timesteps', 'reward', 'length', 'success', 'progress'} arrays, in episode-end order."""
    run = Path(run_dir)
    files = sorted((run / "monitor").glob("*.monitor.csv"))
    if not run.is_dir():
        raise RunDirError(f"no run directory {run}")
    if not files:
        raise RunDirError(f"{run}: no monitor/*.monitor.csv (not a ./nermo train run directory)")
    rows = []
    for f in files:
        with open(f) as fh:
            first = fh.readline()
            if not first.startswith("#"):
                fh.seek(0)
            for row in csv.DictReader(fh):
                try:
                    rows.append((float(row["t"]), float(row["r"]), int(row["l"]),
                                 str(row.get("success", "False")) == "True", float(row.get("progress") or "nan")))
                except (KeyError, ValueError) as exc:
                    raise RunDirError(f"{f}: malformed monitor row ({exc})") from None
    rows.sort(key=lambda r: r[0])
    a = np.array(rows, dtype=float).reshape(-1, 5)
    return {"timesteps": np.cumsum(a[:, 2]), "reward": a[:, 1], "length": a[:, 2], "success": a[:, 3],
            "progress": a[:, 4]}


def smooth(y, window: int) -> np.ndarray:
    """Trailing moving average (shorter at the start)."""
    y = np.asarray(y, dtype=float)
    if y.size == 0:
        return y
    c = np.cumsum(np.insert(y, 0, 0.0))
    idx = np.arange(1, y.size + 1)
    lo = np.maximum(idx - window, 0)
    return (c[idx] - c[lo]) / (idx - lo)


def run_label(run_dir) -> str:
    import yaml
    p = Path(run_dir) / "config.yaml"
    if p.is_file():
        try:
            cfg = yaml.safe_load(p.read_text())
            start = f", from {Path(cfg['init_from']).name}" if cfg.get("init_from") else ""
            return f"{Path(run_dir).name}: {cfg.get('terrain')} (seed {cfg.get('seed')}{start})"
        except Exception:
            pass
    return Path(run_dir).name


def plot_runs(runs, out, window: int = 50, title: str | None = None) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    data = [(run_label(r), read_episodes(r)) for r in runs]
    fig, ax = plt.subplots(2, 1, figsize=(9, 7), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    for i, (label, d) in enumerate(data):
        if d["reward"].size == 0:
            continue
        c = f"C{i % 10}"
        ax[0].plot(d["timesteps"], d["reward"], color=c, alpha=0.15, lw=0.6)
        ax[0].plot(d["timesteps"], smooth(d["reward"], window), color=c, lw=1.8, label=label)
        ax[1].plot(d["timesteps"], 100 * smooth(d["success"], window), color=c, lw=1.5)
    ax[0].set_ylabel("reward per episode")
    ax[0].set_title(title or f"training reward (moving average over {window} episodes; faint: raw)")
    ax[0].legend(fontsize=8)
    ax[1].set_ylabel("success [%]")
    ax[1].set_ylim(-5, 105)
    ax[1].set_xlabel("timesteps (strides)")
    for a in ax:
        a.grid(alpha=0.3)
    return save_figure(fig, out)
