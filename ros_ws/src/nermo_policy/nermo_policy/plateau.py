"""When does a training's reward stop rising? The issue's "reward plateau within 0.25M timesteps".

Reads a `./nermo train` run's monitor files (curves.read_episodes: episodes in the order they
ended, at the cumulative strides of the run) and bins them by strides (default 10k): a bin's
value is the mean reward of the episodes that ended in it (the last bin is dropped when it holds
fewer than half the episodes of a typical one: the run's final partial update). Then

- the start level S is the first bin, the final level F the mean of the last fifth of the bins
  (at least two), the rise F - S; the noise of one bin, sigma, from the bins' second differences
  (median |y[i+1] - 2 y[i] + y[i-1]| * 1.4826 / sqrt(6): a smooth trend cancels in them);
- a rise within the noise (|F - S| <= 2 sigma): the stage started on its plateau (a fine-tune
  from a trained parent), `kind` "flat", plateau at 0;
- a fall (F < S - 2 sigma): `kind` "fell", no plateau;
- still rising at the end: the last fifth rose (a least-squares line through its bins, times
  their span) by more than a tenth of the whole rise (`flat`) and more than 2 sigma: `kind`
  "rising", no plateau within the run, whatever the crossing below says;
- otherwise `kind` "plateau", reached at the start of the first bin from which every later bin
  stays at or above S + 0.9 (F - S) - 2 sigma (`level`): 90 % of the run's rise, kept to its end
  (a last bin below it: "rising").

A curriculum stage's strides count after its parents' (curves.lineage), so the chain figure
is the whole chain's strides up to the last stage's plateau: the figure to hold against the
paper's 0.25M. The same is done for the training success rate (the Monitor's success flag).

    python -m nermo_policy.plateau policies/ramp5 policies/ramp10 policies/stairs5 policies/stairs10
    python -m nermo_policy.plateau runs/mine --bin 5000 --markdown

Rewards compare only within one stage's task constants, so each stage gets its own levels.
"""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nermo_policy.curves import RunDirError, lineage, out_index, read_episodes, run_pool


@dataclass(frozen=True)
class Plateau:
    bins: int                      # bins used (10k strides each by default)
    start: float                   # S: the first bin's value
    final: float                   # F: mean of the last fifth of the bins
    noise: float                   # sigma: the noise of one bin's value
    tail_rise: float               # rise of a line through the last fifth, over its span
    kind: str                      # "plateau", "flat" (started on it), "rising" (at its end), "fell"
    at: "int | None"               # strides of the run at the plateau; None unless kind is plateau/flat

    @property
    def rise(self) -> float:
        return self.final - self.start


def binned(timesteps, values, bin_strides: int = 10_000) -> tuple[np.ndarray, np.ndarray]:
    """(bin start [strides], mean value of the episodes that ended in it); empty bins skipped,
    a last bin with fewer than half the median episodes per bin dropped."""
    t = np.asarray(timesteps, dtype=float)
    v = np.asarray(values, dtype=float)
    if bin_strides < 1:
        raise ValueError(f"bin must be at least 1 stride, got {bin_strides}")
    if t.size == 0:
        return np.zeros(0), np.zeros(0)
    index = ((t - 1) // bin_strides).astype(int)        # an episode ending at exactly 10k is in the first bin
    keys, counts = np.unique(index, return_counts=True)
    means = np.array([v[index == k].mean() for k in keys])
    if keys.size > 1 and counts[-1] < 0.5 * np.median(counts):
        keys, means = keys[:-1], means[:-1]
    return keys * bin_strides, means


def plateau(timesteps, values, bin_strides: int = 10_000, level: float = 0.9, flat: float = 0.1) -> Plateau:
    """The plateau of one run's curve (see the module docstring); ValueError below 5 bins."""
    starts, means = binned(timesteps, values, bin_strides)
    n = means.size
    if n < 5:
        raise ValueError(f"{n} bins of {bin_strides} strides: too short a run to tell a plateau (need 5)")
    tail = max(2, int(math.ceil(0.2 * n)))
    tail_x, tail_y = starts[-tail:], means[-tail:]
    start, final = float(means[0]), float(tail_y.mean())
    noise = float(np.median(np.abs(np.diff(means, 2))) * 1.4826 / math.sqrt(6.0))
    tail_rise = float(np.polyfit(tail_x, tail_y, 1)[0]) * float(tail_x[-1] - tail_x[0])
    rise = final - start

    def result(kind, at=None):
        return Plateau(n, start, final, noise, tail_rise, kind, at)

    if abs(rise) <= 2.0 * noise:
        return result("flat", 0)
    if rise < 0:
        return result("fell")
    if tail_rise > flat * rise and tail_rise > 2.0 * noise:
        return result("rising")
    # the first bin from which every later one stays at or above the threshold, give or take the noise
    below = np.nonzero(means < start + level * rise - 2.0 * noise)[0]
    first = 0 if below.size == 0 else int(below[-1]) + 1
    if first == n:                                     # the last bin dipped below it: no plateau held yet
        return result("rising")
    return result("plateau", int(starts[first]))


@dataclass(frozen=True)
class StageReport:
    run: Path
    strides: int                   # strides in this stage's monitors
    before: int                    # strides of the chain before it
    reward: "Plateau | None"       # None: too short a run (reason in `problem`)
    success: "Plateau | None"
    problem: str = ""


def stages(policy_dir, pool=(), bin_strides: int = 10_000) -> list[StageReport]:
    """The plateau of every stage of the chain that ends in `policy_dir`, oldest first."""
    chain = lineage(Path(policy_dir), out_index([Path(d) for d in pool]))
    out, before = [], 0
    for run in chain:
        d = read_episodes(run)
        strides = int(d["timesteps"][-1]) if d["timesteps"].size else 0
        try:
            rw = plateau(d["timesteps"], d["reward"], bin_strides)
            sc = plateau(d["timesteps"], d["success"], bin_strides)
            out.append(StageReport(run, strides, before, rw, sc))
        except ValueError as exc:
            out.append(StageReport(run, strides, before, None, None, str(exc)))
        before += strides
    return out


_NO_PLATEAU = {"rising": "still rising", "fell": "fell"}


def _at(p: Plateau, before: int) -> str:
    if p.at is None:
        return _NO_PLATEAU[p.kind]
    return f"{p.at / 1000:.0f}k / {(before + p.at) / 1000:.0f}k"


def _level(p: Plateau, fmt: str) -> str:
    return f"{p.start:{fmt}} → {p.final:{fmt}}" + (" (flat from the start)" if p.kind == "flat" else "")


def table(reports: dict, markdown: bool = False) -> str:
    """One row per stage of each policy's chain; a stage two chains share (stairs5 in stairs10's
    and stairs15's) is shown once, under the first (its strides before it are the same in both)."""
    head = ["policy", "stage", "strides", "reward first → final bins", "reward plateau (stage / chain)",
            "training success first → final", "success plateau (stage / chain)"]
    rows, shown = [], set()
    for policy, reps in reports.items():
        for r in reps:
            if r.run.resolve() in shown:
                continue
            shown.add(r.run.resolve())
            if r.reward is None:
                rows.append([policy, r.run.as_posix(), f"{r.strides / 1000:.0f}k", r.problem, "-", "-", "-"])
                continue
            rows.append([policy, r.run.as_posix(), f"{r.strides / 1000:.0f}k", _level(r.reward, ".1f"),
                         _at(r.reward, r.before), _level(r.success, ".2f"), _at(r.success, r.before)])
    if markdown:
        lines = ["| " + " | ".join(head) + " |", "| " + " | ".join("---" for _ in head) + " |"]
        return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])
    widths = [max(len(str(x)) for x in col) for col in zip(head, *rows)]
    return "\n".join("  ".join(str(x).ljust(w) for x, w in zip(r, widths)).rstrip() for r in [head, *rows])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m nermo_policy.plateau", description=__doc__.split("\n\n")[0])
    p.add_argument("policies", nargs="+", metavar="DIR", help="./nermo train run or shipped policy directories")
    p.add_argument("--bin", type=int, default=10_000, help="bin width [strides] (default 10000)")
    p.add_argument("--search", nargs="+", default=None, metavar="DIR",
                   help="folders whose run directories may hold the chains' stages "
                        "(default: the policies' own folders and results/unshipped)")
    p.add_argument("--markdown", action="store_true", help="a Markdown table")
    args = p.parse_args(argv)
    if args.bin < 1:
        p.error(f"--bin must be at least 1 stride, got {args.bin}")
    pool = run_pool(args.policies, args.search)
    reports = {}
    for d in args.policies:
        if not Path(d).is_dir():
            p.error(f"no directory {d}")
        try:
            reports[Path(d).name] = stages(d, pool, args.bin)
        except RunDirError as exc:
            print(f"plateau: error: {exc}", file=sys.stderr)
            return 2
    print(table(reports, args.markdown))
    return 0


if __name__ == "__main__":
    sys.exit(main())
