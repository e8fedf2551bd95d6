"""Training curves like the paper's Fig. 6 from `./nermo train` run directories.

Reads RUN/monitor/env*.monitor.csv (SB3 Monitor: one row per episode, r = undiscounted
episode reward of the *raw* env, l = strides, t = wall seconds since the start, plus
success/progress), orders the episodes of all workers by the strides their worker had
stepped when they ended (SB3's workers step in lockstep, so that is the order they ended in,
and unlike the wall-clock column `t` it is the same in every re-run of the training), and
puts each at the cumulative number of timesteps (strides) of the episodes ended by then. Plot: reward per
episode (moving average) vs timesteps, one line per run, and the success rate (moving
average of the success flag) beneath it. A curriculum stage (`--init-from`) whose parent
run is plotted too starts where its parent ended, so the x axis counts every stride of
the chain (stage_offsets).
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
        worker = _worker_index(f)
        stepped = 0                             # this worker's strides when the episode ended
        with open(f) as fh:
            first = fh.readline()
            if not first.startswith("#"):
                fh.seek(0)
            for row in csv.DictReader(fh):
                try:
                    length = int(row["l"])
                    stepped += length
                    rows.append((stepped, worker, float(row["r"]), length,
                                 str(row.get("success", "False")) == "True", float(row.get("progress") or "nan")))
                except (KeyError, ValueError) as exc:
                    raise RunDirError(f"{f}: malformed monitor row ({exc})") from None
    rows.sort(key=lambda r: (r[0], r[1]))       # ties: workers in index order, as the VecEnv steps them
    a = np.array([r[2:] for r in rows], dtype=float).reshape(-1, 4)
    return {"timesteps": np.cumsum(a[:, 1]), "reward": a[:, 0], "length": a[:, 1], "success": a[:, 2],
            "progress": a[:, 3]}


def _worker_index(monitor_file: Path) -> int:
    """The worker number in env<N>.monitor.csv (train.py's names; 0 for any other name)."""
    digits = "".join(c for c in monitor_file.name.split(".")[0] if c.isdigit())
    return int(digits) if digits else 0


def smooth(y, window: int) -> np.ndarray:
    """Trailing moving average (shorter at the start)."""
    y = np.asarray(y, dtype=float)
    if y.size == 0:
        return y
    c = np.cumsum(np.insert(y, 0, 0.0))
    idx = np.arange(1, y.size + 1)
    lo = np.maximum(idx - window, 0)
    return (c[idx] - c[lo]) / (idx - lo)


def _config(run_dir) -> dict:
    from nermo_policy.policy_io import PolicyFileError, run_config
    try:
        cfg = run_config(Path(run_dir))
    except PolicyFileError as exc:
        raise RunDirError(str(exc)) from None
    return cfg if isinstance(cfg, dict) else {}


def _trained_as(cfg: dict) -> str | None:
    """The --out directory the run was trained into (from meta.command), normalised."""
    words = str((cfg.get("meta") or {}).get("command") or "").split()
    if "--out" in words and words.index("--out") + 1 < len(words):
        return Path(words[words.index("--out") + 1]).as_posix().rstrip("/")
    return None


def run_pool(policies, search=None) -> list[Path]:
    """The run directories (those with a config.yaml) in the folders `search` (default: the
    policies' own folders and results/unshipped): where the policies' chains' stages are looked
    for (`lineage`, `out_index`)."""
    folders = search or sorted({str(Path(d).parent) for d in policies} | {"results/unshipped"})
    return [d for f in folders if Path(f).is_dir() for d in sorted(Path(f).iterdir()) if (d / "config.yaml").is_file()]


def out_index(run_dirs, configs: dict | None = None) -> dict[str, Path]:
    """{recorded --out (normalised): run directory}: how a stage names a parent that was moved
    after training (into results/unshipped/) or shipped under another name (runs/X as policies/Y).
    configs: {directory: its config} where the caller has read them already."""
    index = {}
    for d in run_dirs:
        out = _trained_as(configs[d] if configs is not None else _config(d))
        if out:
            index.setdefault(out, d)
    return index


def stage_offsets(runs, totals: dict | None = None) -> dict[str, int]:
    """{run: strides trained before it}: a run started --init-from another plotted run (the
    parent's recorded --out directory, or the plotted directory itself, e.g. a shipped
    policies/<name>) starts where the parent's episodes end; chains add up; a parent that
    is not plotted counts 0 (the label still names it). totals: {run: strides in its
    monitor} where the caller has read them already."""
    cfgs = {str(r): _config(r) for r in runs}
    by_out = out_index(list(cfgs)[::-1], cfgs)     # two plotted runs with one --out: the later one, as always
    by_out.update({Path(r).resolve().as_posix(): r for r in cfgs})
    offsets: dict[str, int] = {}

    def offset(run: str, seen: tuple = ()) -> int:
        if run in offsets:
            return offsets[run]
        parent = cfgs[run].get("init_from")
        if parent:
            parent = by_out.get(Path(parent).as_posix().rstrip("/")) or by_out.get(Path(parent).resolve().as_posix())
        else:
            parent = None
        if parent is None or parent in seen or parent == run:
            value = 0
        else:
            if totals is not None and parent in totals:
                total = totals[parent]
            else:
                steps = read_episodes(parent)["timesteps"]
                total = int(steps[-1]) if steps.size else 0
            value = offset(parent, seen + (run,)) + total
        offsets[run] = value
        return value

    for r in cfgs:
        offset(r)
    return offsets


def run_label(run_dir) -> str:
    cfg = _config(run_dir)
    if not cfg:
        return Path(run_dir).name
    start = f", from {Path(str(cfg['init_from'])).name}" if cfg.get("init_from") else ""
    return f"{Path(run_dir).name}: {cfg.get('terrain')} (seed {cfg.get('seed')}{start})"


def plot_runs(runs, out, window: int = 50, title: str | None = None) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    data = [(run_label(r), read_episodes(r)) for r in runs]
    offsets = stage_offsets(runs, {str(r): int(d["timesteps"][-1]) if d["timesteps"].size else 0
                                   for r, (_, d) in zip(runs, data)})
    # a few runs: the legend inside; Fig. 6's twenty-odd long labels would hide the curves, so
    # they go in a column beside the axes
    many = len(runs) > 8
    fig, ax = plt.subplots(2, 1, figsize=(16, 7) if many else (9, 7), sharex=True,
                           gridspec_kw={"height_ratios": [2, 1]})
    # the default cycle has 10 colours and Fig. 6 draws more runs: tab20 keeps them apart, and
    # past 20 runs the line style changes so that no two runs look alike
    colours = [f"C{i}" for i in range(10)] if len(runs) <= 10 else list(plt.get_cmap("tab20").colors)
    styles = ("-", "--", ":")
    for i, (run, (label, d)) in enumerate(zip(runs, data)):
        if d["reward"].size == 0:
            continue
        c = colours[i % len(colours)]
        ls = styles[(i // len(colours)) % len(styles)]
        x = d["timesteps"] + offsets[str(run)]
        ax[0].plot(x, d["reward"], color=c, alpha=0.15, lw=0.6)
        ax[0].plot(x, smooth(d["reward"], window), color=c, lw=1.8, ls=ls, label=label)
        ax[1].plot(x, 100 * smooth(d["success"], window), color=c, lw=1.5, ls=ls)
    ax[0].set_ylabel("reward per episode")
    ax[0].set_title(title or f"training reward (moving average over {window} episodes; faint: raw)")
    if many:
        # one column beside both panels, laid out by hand: tight_layout would shrink the upper
        # panel to the legend's height
        ax[0].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
        fig.subplots_adjust(left=0.05, right=0.55, top=0.95, bottom=0.08, hspace=0.08)
    else:
        ax[0].legend(fontsize=8)
    ax[1].set_ylabel("success [%]")
    ax[1].set_ylim(-5, 105)
    ax[1].set_xlabel("timesteps (strides; a curriculum stage starts where its plotted parent ended)")
    for a in ax:
        a.grid(alpha=0.3)
    return save_figure(fig, out, tight=not many)


def _family(cfg: dict) -> str:
    from nermo_sim.terrain import TerrainSpecError, parse_terrain
    try:
        return parse_terrain(str(cfg.get("terrain"))).name
    except TerrainSpecError:
        return "?"


def lineage(run_dir, index: dict | None = None) -> list[Path]:
    """The training chain that ends in `run_dir`, oldest stage first: each stage's `init_from`
    followed while it names a run directory with monitor files, found as the path itself or in
    `index` (`out_index` of the directories to search: a run moved after training, e.g. into
    results/unshipped/, or a parent trained as runs/X and shipped as policies/Y). Stops at a
    parent that is not found, and at a loop."""
    by_out = index or {}
    chain = [Path(run_dir)]
    while True:
        parent = _config(chain[-1]).get("init_from")
        if not parent:
            break
        p = Path(str(parent))
        if not list((p / "monitor").glob("*.monitor.csv")):
            p = by_out.get(p.as_posix().rstrip("/"))
            p = None if p is None else Path(p)
        if p is None or any(p.resolve() == c.resolve() for c in chain):
            break
        chain.append(p)
    return chain[::-1]


def plot_policies(policies, out, pool=(), window: int = 50) -> Path:
    """Fig. 6 as the paper lays it out: one column per terrain family (ramps, stairs, spiral),
    reward per episode above, training success beneath, one colour per policy. Each policy is
    drawn with its whole training chain (`lineage`), stage after stage on one strides axis; a
    stage shared by two policies of a column is drawn once, in the colour of the policy it is
    (stairs5 in stairs10's chain) or else of the first that has it, and the stages a policy
    trained on another family's terrain (the spiral chain starts on stairs) are grey."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import EngFormatter

    from nermo_sim.terrain import TERRAINS          # its order is the paper's: ramps, stairs, spiral stairs
    policies = [Path(p) for p in policies]
    if not policies:
        raise RunDirError("no policy directories given")
    index = out_index([Path(d) for d in pool])       # read once for every policy's chain
    chains = {p: lineage(p, index) for p in policies}
    episodes = {}

    def data(run: Path) -> dict:
        key = run.resolve()
        if key not in episodes:
            episodes[key] = read_episodes(run)
        return episodes[key]

    families = {}

    def family_of(run: Path) -> str:
        key = run.resolve()
        if key not in families:
            families[key] = _family(_config(run))
        return families[key]

    fam = {p: family_of(p) for p in policies}
    order = list(TERRAINS)
    columns = sorted(set(fam.values()), key=lambda f: order.index(f) if f in order else len(order))
    fig, ax = plt.subplots(2, len(columns), figsize=(5.2 * len(columns), 6.5), sharex="col", squeeze=False,
                           gridspec_kw={"height_ratios": [2, 1]})
    for col, family in enumerate(columns):
        here = [p for p in policies if fam[p] == family]
        owner = {p.resolve(): p for p in here}     # stage -> the policy whose colour it takes: itself if given,
        for policy in here:                         # else the first policy whose chain has it
            for stage in chains[policy]:
                owner.setdefault(stage.resolve(), policy)
        drawn, grey_labelled = set(), False
        for i, policy in enumerate(here):
            colour, offset, labelled = f"C{i}", 0, False
            for stage in chains[policy]:
                d = data(stage)
                start = offset
                x = d["timesteps"] + start
                offset += int(d["timesteps"][-1]) if d["timesteps"].size else 0
                own = family_of(stage) == family
                if stage.resolve() in drawn or d["reward"].size == 0 or (own and owner[stage.resolve()] != policy):
                    continue
                drawn.add(stage.resolve())
                c = colour if own else "0.65"
                label = None
                if own and not labelled:
                    n, total = len(chains[policy]), sum(int(data(r)["length"].sum()) for r in chains[policy])
                    label, labelled = f"{policy.name}: {n} stage{'s' * (n > 1)}, {total / 1e6:.2f}M strides", True
                elif not own and not grey_labelled:
                    label, grey_labelled = "stages on another terrain family", True
                ax[0, col].plot(x, smooth(d["reward"], window), color=c, lw=1.6, label=label)
                ax[1, col].plot(x, 100 * smooth(d["success"], window), color=c, lw=1.3)
                ax[1, col].axvline(start, color=c, lw=0.5, alpha=0.5)
        ax[0, col].set_title(f"{family}: reward per episode")
        ax[0, col].legend(fontsize=8, loc="lower right")
        ax[1, col].set_ylim(-5, 105)
        ax[1, col].set_xlabel("strides trained (the whole chain)")
        ax[1, col].xaxis.set_major_formatter(EngFormatter(sep=""))
        for a in ax[:, col]:
            a.grid(alpha=0.3)
    ax[0, 0].set_ylabel(f"reward (moving average, {window} episodes)")
    ax[1, 0].set_ylabel("training success [%]\n(each stage's own episodes)")
    fig.suptitle("Training of the shipped policies (thin lines: where a curriculum stage starts; "
                 "a stage's reward uses its own task constants)", fontsize=10)
    return save_figure(fig, out)
