"""The paper's evaluation protocol (Section V-C) for any policy (policy_io.Policy), and the
results table / Fig. 8-style plots.

NermoTerrain-v0 already implements the protocol: uniform start in the 0.5 m x 0.2 m zone,
success = >= 3 m forward (spiral: the top platform) within 60 strides, failure on a fall,
on |lateral offset| > 0.3 m, or at 60 strides. Here: N episodes, episode k reset with seed
S + k (each one reproducible alone), deterministic policy actions, and the statistics:
success rate, the simulated time cost of the successes (median, quartiles, min, max),
progress, and why the failures failed (fell / deviated / timeout / diverged).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

FAILURE_REASONS = ("fell", "deviated", "timeout", "diverged")


def _stats(values) -> dict:
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return {"n": 0, "median": None, "q1": None, "q3": None, "min": None, "max": None, "mean": None}
    q1, med, q3 = np.percentile(v, [25, 50, 75])
    return {"n": int(v.size), "median": float(med), "q1": float(q1), "q3": float(q3), "min": float(v.min()),
            "max": float(v.max()), "mean": float(v.mean())}


def outcome(info: dict) -> str:
    """How an episode ended, from its last step's info: success or one of FAILURE_REASONS."""
    if info.get("success"):
        return "success"
    if info.get("diverged"):
        return "diverged"
    if info.get("fell"):
        return "fell"
    if info.get("off_line"):
        return "deviated"
    return "timeout"


def run_episode(env, policy, seed: int) -> dict:
    obs, info = env.reset(seed=seed)
    start = info.get("start")
    ret, strides = 0.0, 0
    while True:
        obs, r, term, trunc, info = env.step(policy.act(obs))
        ret += r
        strides += 1
        if term or trunc:
            break
    success = bool(info.get("success", False))
    reason = outcome(info)
    prog = info.get("progress", float("nan"))
    return {"seed": int(seed), "start": [float(x) for x in start] if start is not None else None,
            "success": success, "reason": reason, "strides": strides,
            "time_s": float(info.get("episode_time", float("nan"))), "progress_m": float(prog),
            "return": float(ret)}


def _policy_config(policy) -> dict:
    from nermo_policy.policy_io import training_config
    return {} if policy.kind == "open-loop" else training_config(getattr(policy, "source", ""))


def _text(cfg: dict, key: str) -> str | None:
    value = cfg.get(key)
    return value if isinstance(value, str) else None


def trained_on(policy) -> str | None:
    """The terrain a learned policy was trained on, from the config.yaml beside its file (None if unknown)."""
    return _text(_policy_config(policy), "terrain")


def evaluation_env(policy, terrain: str, seed: int = 0, max_strides: int | None = None, gait: str | None = None,
                   task=None, cfg: dict | None = None, **env_kwargs):
    """The env the protocol runs `policy` in. gait: None = the one the policy was trained with
    (its config.yaml; the task file's if it has none), and the action range it was trained with;
    task: None = the terrain's task file,
    never the run's `task` section (docs/training.md); cfg: the policy's config if already read;
    env_kwargs: more NermoTerrainEnv arguments (render_mode, render_size: episode_video)."""
    from nermo_policy.env import NermoTerrainEnv
    from nermo_policy.policy_io import config_action_bounds, config_gait
    cfg = _policy_config(policy) if cfg is None else cfg
    if gait is None:
        gait = config_gait(cfg)
    # the policy's normalised action means what it meant in training: its run's action range
    return NermoTerrainEnv(terrain, seed=seed, max_strides=max_strides, gait=gait, task=task,
                           action_bounds=config_action_bounds(cfg), **env_kwargs)


# one env per worker process (evaluate(workers=N)), made once by _start_worker
_worker: dict = {}


def _start_worker(policy, terrain, seed, max_strides, gait, cfg) -> None:
    _worker["policy"] = policy
    _worker["env"] = evaluation_env(policy, terrain, seed=seed, max_strides=max_strides, gait=gait, cfg=cfg)


def _worker_episode(seed: int) -> dict:
    return run_episode(_worker["env"], _worker["policy"], seed)


def evaluate(policy, terrain: str, episodes: int = 100, seed: int = 0, progress: bool = True,
             max_strides: int | None = None, gait: str | None = None, workers: int = 1) -> dict:
    """Run the protocol; returns the JSON-able result dict. gait: None = the one the policy was
    trained with (its config.yaml), else the task's footfall pattern. workers: processes that
    share the episodes (each its own env; an episode depends only on its seed, so the result is
    the same, bit for bit, for any number of them)."""
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    from nermo_policy.train import git_commit
    cfg = _policy_config(policy)                # read once: the gait and the terrain it was trained on
    env = evaluation_env(policy, terrain, seed=seed, max_strides=max_strides, gait=gait, cfg=cfg)
    seeds = [seed + k for k in range(episodes)]
    workers = min(workers, episodes)
    pool = None
    if workers == 1:
        it = (run_episode(env, policy, s) for s in seeds)
    else:
        import multiprocessing
        # spawn: a fresh interpreter per worker (no forked torch or MuJoCo state); the policy
        # travels pickled (an SB3 one as its file paths, policy_io.Sb3Policy)
        pool = multiprocessing.get_context("spawn").Pool(
            workers, initializer=_start_worker, initargs=(policy, terrain, seed, max_strides, gait, cfg))
        it = pool.imap(_worker_episode, seeds)          # in seed order, whichever worker ran it
    if progress:
        from tqdm import tqdm
        it = tqdm(it, total=episodes, desc=f"eval {terrain}", unit="ep", leave=False)
    try:
        eps = list(it)
    finally:
        if pool is not None:
            pool.terminate()
            pool.join()
    ok = [e for e in eps if e["success"]]
    fails = {r: sum(e["reason"] == r for e in eps) for r in FAILURE_REASONS}
    return {
        "terrain": terrain, "policy": getattr(policy, "source", ""), "policy_kind": policy.kind,
        "trained_on": _text(cfg, "terrain"),
        "gait": env.gait, "task_gait": env.task.gait,
        "action_bounds": env.bounds.ranges(),   # what the policy's normalised action meant
        "n": len(eps), "seed": int(seed), "max_strides": env.max_strides,
        "protocol_max_strides": env.task.max_strides,     # the task file's; another max_strides is a diagnostic
        "success_progress_m": env.task.success_progress, "goal": env.task.goal,
        "successes": len(ok), "success_rate": len(ok) / len(eps),
        "time_cost_s": _stats([e["time_s"] for e in ok]),
        "strides_of_successes": _stats([e["strides"] for e in ok]),
        "progress_m": _stats([e["progress_m"] for e in eps if math.isfinite(e["progress_m"])]),
        "failures": fails,
        "episodes": eps,
        "git_commit": git_commit(),          # the code that produced these numbers (as a run's config.yaml meta)
    }


def format_table(res: dict) -> str:
    t = res["time_cost_s"]
    p = res["progress_m"]
    f = res["failures"]
    tc = "-" if t["n"] == 0 else f"{t['median']:.1f} s (IQR {t['q1']:.1f}-{t['q3']:.1f}, range {t['min']:.1f}-{t['max']:.1f})"
    rows = [("terrain", res["terrain"]), ("policy", f"{res['policy_kind']} {res['policy']}"),
            ("episodes", str(res["n"])),
            *([("max strides", f"{res['max_strides']} (NOT the protocol's {res['protocol_max_strides']}: a diagnostic)")]
              if not is_protocol(res) else []),
            ("success rate", f"{res['success_rate'] * 100:.0f} % ({res['successes']}/{res['n']})"),
            ("time cost (successes)", tc),
            ("progress", "-" if p["n"] == 0 else f"median {p['median']:.2f} m, min {p['min']:.2f}, max {p['max']:.2f}"),
            ("failures", ", ".join(f"{k} {v}" for k, v in f.items()))]
    w = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{w}}  {v}" for k, v in rows)


def write_json(res: dict, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(res, indent=1) + "\n")
    return path


class ResultFileError(ValueError):
    pass


def is_protocol(res: dict) -> bool:
    """False for a result run with another stride limit than its task file's (`--max-strides`).
    Results written before the key existed were all run with the task file's limit."""
    return res.get("protocol_max_strides") in (None, res.get("max_strides"))


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _whole(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 0


def _stats_ok(v) -> bool:
    return isinstance(v, dict) and _whole(v.get("n")) and all(
        v.get(k) is None if v["n"] == 0 else _number(v.get(k)) for k in ("median", "q1", "q3", "min", "max"))


# what every reader takes from a result, and what each must be
RESULT_FIELDS = {
    "terrain": ("a terrain spec string", lambda v: isinstance(v, str) and bool(v)),
    "policy_kind": ("a string", lambda v: isinstance(v, str)),
    "n": ("a whole number >= 1", lambda v: _whole(v) and v >= 1),
    "success_rate": ("a number in [0, 1]", lambda v: _number(v) and 0 <= v <= 1),
    "episodes": ("a list", lambda v: isinstance(v, list)),
}
# and what the tables and Fig. 8 read besides
TABLE_FIELDS = {
    **RESULT_FIELDS,
    "successes": ("a whole number", _whole),
    "failures": ("a mapping of reason to count", lambda v: isinstance(v, dict) and all(_whole(c) for c in v.values())),
    "time_cost_s": ("statistics (n, median, q1, q3, min, max)", _stats_ok),
}


def load_results(paths, protocol_only: bool = False) -> list[dict]:
    """./nermo eval JSONs; protocol_only (the results tables): also the table's fields, and refuse
    a run with another stride limit. ResultFileError (one line naming the file and the field)."""
    out = []
    for p in paths:
        p = Path(p)
        what = f"{p}: not a ./nermo eval JSON result"
        try:
            d = json.loads(p.read_text())
        except FileNotFoundError:
            raise ResultFileError(f"no result file {p}") from None
        except OSError as exc:
            raise ResultFileError(f"{p}: cannot read it ({exc.strerror})") from None
        except (ValueError, UnicodeDecodeError) as exc:
            raise ResultFileError(f"{what} (not JSON: {exc})") from None
        if not isinstance(d, dict):
            raise ResultFileError(f"{what} (its top level is a {type(d).__name__}, not an object)")
        for key, (want, ok) in (TABLE_FIELDS if protocol_only else RESULT_FIELDS).items():
            if key not in d:
                raise ResultFileError(f"{what} (no field '{key}')")
            if not ok(d[key]):
                raise ResultFileError(f"{what}: field '{key}' must be {want}, got {d[key]!r:.60}")
        if protocol_only and not is_protocol(d):
            raise ResultFileError(f"{p}: run with --max-strides {d['max_strides']}, not the protocol's "
                                  f"{d['protocol_max_strides']} strides; a results table takes protocol results only")
        d["_file"] = str(p)
        out.append(d)
    if not out:
        raise ResultFileError("no result files given")
    return out


def _kind(r) -> str:
    """learned | cross (a policy trained on another terrain) | open-loop."""
    if r["policy_kind"] != "open-loop":
        return "learned" if r.get("trained_on") in (None, r["terrain"]) else "cross"
    return "open-loop"


def _by_terrain(results):
    """Per terrain: the learned result, 'baseline' = the open-loop result in the learned policy's
    gait (the same decoder, everything but the learning; the task's gait where no policy was
    learned), and 'baseline_trot' = the open-loop plain trot where that gait is not the trot.
    Open-loop results in other gaits are listed among the files only."""
    terrains, learned, open_loop = [], {}, {}
    for r in results:
        kind = _kind(r)
        if kind == "cross":              # cross-checks get their own table (markdown_table), not a row
            continue
        if r["terrain"] not in learned:
            terrains.append(r["terrain"])
            learned[r["terrain"]], open_loop[r["terrain"]] = None, {}
        if kind == "learned":
            learned[r["terrain"]] = r
        else:
            open_loop[r["terrain"]][r.get("gait", "trot")] = r
    table = {}
    for t in terrains:
        L, by_gait = learned[t], open_loop[t]
        some = L or next(iter(by_gait.values()))
        gait = (L or {}).get("gait") or some.get("task_gait", "trot")
        row = {"gait": gait, "any": some}      # 'any': for the failures column when no row result exists
        if L:
            row["learned"] = L
        if gait in by_gait:
            row["baseline"] = by_gait[gait]
        if gait != "trot" and "trot" in by_gait:
            row["baseline_trot"] = by_gait["trot"]
        table[t] = row
    return terrains, table


def save_figure(fig, out, tight: bool = True) -> Path:
    """Lay out, write (creating the folder) and close a matplotlib figure; returns the path.

    tight=False keeps the caller's own `subplots_adjust` (tight_layout would shrink the axes
    to make room for a legend placed beside them)."""
    import matplotlib.pyplot as plt
    if tight:
        fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def plot_fig8(results, out) -> Path:
    """Paper Fig. 8: (a) success rate per terrain, (b) time cost of the successes as boxes (red medians)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    terrains, table = _by_terrain(results)
    kinds = [("learned", "C0", -0.2, 0.38, "learned (PPO)"), ("baseline", "0.6", 0.2, 0.38, "open-loop baseline (same gait)")]
    if not terrains:
        # only cross-checks (policies on terrains they were not trained on, e.g. a sweep over a
        # terrain parameter): one bar per result, in the order given
        labels = [r["terrain"] for r in results]
        labels = [t if labels.count(t) == 1 else f"{t}\n{Path(str(r.get('policy'))).parent.name}"
                  for t, r in zip(labels, results)]
        terrains, table = labels, {t: {"cross": r} for t, r in zip(labels, results)}
        kinds = [("cross", "C1", 0.0, 0.6, "policy on a terrain it was not trained on")]
    x = np.arange(len(terrains))
    fig, ax = plt.subplots(2, 1, figsize=(max(6, 1.6 * len(terrains) + 2), 8))
    for kind, color, dx, width, name in kinds:
        rates = [table[t][kind]["success_rate"] * 100 if kind in table[t] else np.nan for t in terrains]
        if all(np.isnan(rates)):
            continue
        bars = ax[0].bar(x + dx, rates, width=width, color=color, label=name)
        for b, v in zip(bars, rates):
            if np.isfinite(v):
                ax[0].text(b.get_x() + b.get_width() / 2, v + 1, f"{v:.0f}", ha="center", fontsize=8)
        data = [[e["time_s"] for e in table[t][kind]["episodes"] if e["success"]] if kind in table[t] else []
                for t in terrains]
        pos = [xi + dx for xi, d in zip(x, data) if d]
        if pos:
            ax[1].boxplot([d for d in data if d], positions=pos, widths=width - 0.04, patch_artist=True,
                          boxprops=dict(facecolor=color, alpha=0.5), medianprops=dict(color="red", lw=2))
    ax[0].set_ylabel("success rate [%]")
    ax[0].set_ylim(0, 110)
    ax[0].legend(fontsize=8)
    ax[0].set_title("(a) success rate (n = " + ", ".join(sorted({str(r['n']) for r in results})) + " episodes)")
    ax[1].set_ylabel("time cost of successes [s, simulated]")
    ax[1].set_title("(b) time cost (red line = median)")
    for a in ax:
        a.set_xticks(x)
        a.set_xticklabels(terrains, rotation=15, fontsize=8)
        a.set_xlim(-0.6, len(terrains) - 0.4)
    if not any(e["success"] for r in results for e in r["episodes"]):
        ax[1].text(0.5, 0.5, "no successes", transform=ax[1].transAxes, ha="center", color="grey")
    other = sorted({r["max_strides"] for r in results if not is_protocol(r)})
    if other:       # a --max-strides diagnostic must not pass for the protocol's Fig. 8
        fig.suptitle(f"NOT the protocol: episodes end at {', '.join(map(str, other))} strides (a diagnostic)",
                     color="tab:red", fontsize=10)
    return save_figure(fig, out)


def _cell(r):
    if r is None:
        return "-", "-"
    t = r["time_cost_s"]
    return (f"{r['success_rate'] * 100:.0f} % ({r['successes']}/{r['n']})",
            "-" if not t["n"] else f"{t['median']:.1f} ({t['q1']:.1f}-{t['q3']:.1f})")


def _main_table(results) -> list[str]:
    """The results table's lines: one row per terrain, learned policy beside its baselines."""
    terrains, table = _by_terrain(results)
    lines = ["| terrain | gait | policy | success rate | median time [s] | baseline success rate | baseline median time [s] "
             "| open-loop plain trot | failures (fell/deviated/timeout) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for t in terrains:
        L, B, T = table[t].get("learned"), table[t].get("baseline"), table[t].get("baseline_trot")
        ls, lt = _cell(L)
        bs, bt = _cell(B)
        ts, _ = _cell(T)
        src = L or B or T or table[t]["any"]
        f = src["failures"]
        lines.append(f"| `{t}` | {table[t]['gait']} | {L['policy'] if L else '-'} | {ls} | {lt} | {bs} | {bt} | {ts} | "
                     f"{f.get('fell', 0)}/{f.get('deviated', 0)}/{f.get('timeout', 0)} |")
    return lines


def _cross_table(results) -> list[str]:
    """The cross-check table's lines (policies on terrains they were not trained on); [] if none."""
    cross = [r for r in results if _kind(r) == "cross"]
    if not cross:
        return []
    lines = ["| terrain | policy | trained on | success rate | median time [s] | failures (fell/deviated/timeout) |",
             "| --- | --- | --- | --- | --- | --- |"]
    for r in cross:
        s, t = _cell(r)
        f = r["failures"]
        lines.append(f"| `{r['terrain']}` | {r['policy']} | `{r['trained_on']}` | {s} | {t} | "
                     f"{f.get('fell', 0)}/{f.get('deviated', 0)}/{f.get('timeout', 0)} |")
    return lines


def markdown_table(results, command: str | None = None) -> str:
    lines = ["# Results: the paper's evaluation protocol (Section V-C)", "",
             "Success = at least 3 m forward (spiral: the top platform) within 60 strides, no fall, "
             "|lateral offset| <= 0.3 m; uniform start in a 0.5 m x 0.2 m zone; deterministic actions. "
             "Time = simulated seconds of the successful episodes, median (quartiles).", ""]
    tables = readme_blocks(results)          # the same text the README gets
    lines.append(tables["results-table"])
    if tables["results-cross-checks"]:
        lines += ["", "Cross-checks: policies evaluated on a terrain they were not trained on (not counted above).", "",
                  tables["results-cross-checks"]]
    lines += ["", "Baseline = the fixed action OPEN_LOOP_TROT every stride, decoded with the learned policy's footfall "
              "pattern (gait column; the task's where nothing was learned): the same decoder, no learning; where that "
              "gait is not the trot, the plain trot of that action is shown too. Failures are those of the learned policy "
              "(of the baseline where there is none).",
              "Files: " + ", ".join(f"`{r['_file']}`" for r in results if "_file" in r)]
    if command:
        lines += ["", f"Regenerate: `{command}`"]
    return "\n".join(lines) + "\n"


# The top-level README shows the same two tables; they are copied into it between these markers by
# `./nermo eval --summary ... --readme README.md`, never by hand (tests/test_workspace.py checks it).
README_BLOCKS = ("results-table", "results-cross-checks")


def readme_blocks(results) -> dict[str, str]:
    """The text of each README block (README_BLOCKS) for these results."""
    return dict(zip(README_BLOCKS, ("\n".join(_main_table(results)), "\n".join(_cross_table(results)))))


def _markers(name: str) -> tuple[str, str]:
    return (f"<!-- {name}: generated by ./nermo eval --summary --readme, do not edit -->", f"<!-- {name}: end -->")


def _block_span(text: str, name: str, where: str) -> tuple[int, int]:
    """(start, end) of the text between a block's markers; ResultFileError names what is missing."""
    begin, end = _markers(name)
    i = text.find(begin)
    j = text.find(end, i + len(begin)) if i >= 0 else -1
    if j < 0:
        raise ResultFileError(f"{where} has no block '{name}': it needs the line {begin!r} and, after it, {end!r}")
    return i + len(begin), j


def read_marked_block(text: str, name: str, where: str = "the file") -> str:
    """The text between a block's markers (stripped of its newlines at either end)."""
    i, j = _block_span(text, name, where)
    return text[i:j].strip("\n")


def fill_marked_blocks(text: str, blocks: dict[str, str], where: str = "the file") -> str:
    """text with the lines between each block's markers replaced by blocks[name]."""
    for name, body in blocks.items():
        i, j = _block_span(text, name, where)
        text = text[:i] + "\n" + body + "\n" + text[j:]
    return text
