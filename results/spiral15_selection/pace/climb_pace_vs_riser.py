"""The spiral's second wall in one picture: climb pace along the centre line against the riser
height, for the policies measured by `python -m nermo_policy.walked_line` (40 episodes each,
seeds 2000-2039; the files in results/spiral15_selection/walked_line/), and the pace the platform
needs within the protocol's 60 strides.

    python results/spiral15_selection/pace/climb_pace_vs_riser.py [OUT.png]   # default results/spiral15_pace_vs_riser.png
"""
from __future__ import annotations

import re
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parents[1] / "walked_line"
#: series -> [(riser height [mm], walked_line output)], each a policy (or one gait's line of training)
SERIES = {
    "policies/spiral15 (candidate 25, walk_step)": [
        (0.5, "spiral15_candidate25_on_spiral_step_height_0.0005.txt"),
        (5.0, "spiral15_candidate25_on_spiral_step_height_0.005.txt"),
        (10.0, "spiral15_candidate25_on_spiral_step_height_0.010.txt"),
        (15.0, "spiral15_candidate25_on_spiral.txt"),
    ],
    "walk_step_surge_early: candidate 28 (5 mm), + 100k strides at each height (31, 30, 29)": [
        (5.0, "spiral15_candidate28_stage1_on_spiral_step_height_0.005.txt"),
        (7.5, "spiral15_candidate31_stage1_on_spiral_step_height_0.0075.txt"),
        (10.0, "spiral15_candidate30_on_spiral_step_height_0.010.txt"),
        (15.0, "spiral15_candidate29_on_spiral_step_height_0.015.txt"),
    ],
    "policies/stairs15 (stairs candidate 23, never trained on a spiral)": [
        (5.0, "stairs15_candidate23_on_spiral_step_height_0.005.txt"),
        (10.0, "stairs15_candidate23_on_spiral_step_height_0.010.txt"),
        (15.0, "stairs15_candidate23_on_spiral_step_height_0.015.txt"),
    ],
}
PACES = re.compile(r"approach ([\d.]+) mm/stride.*?climb ([\d.]+) mm/stride.*?needs ([\d.]+) on average")


def paces(name: str) -> tuple[float, float, float]:
    """(approach, climb, needed on average) [mm/stride] from a walked_line output file."""
    m = PACES.search((HERE / name).read_text())
    if m is None:
        raise SystemExit(f"{HERE / name}: no 'progress along the centre line' line (not a walked_line output?)")
    return tuple(float(v) for v in m.groups())


def main(out: str = "results/spiral15_pace_vs_riser.png") -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 6.2))
    approach, needed = [], set()
    for i, (label, points) in enumerate(SERIES.items()):
        rows = [(h, *paces(f)) for h, f in points]
        ax.plot([r[0] for r in rows], [r[2] for r in rows], "o-", color=f"C{i}", label=label)
        approach += [r[1] for r in rows]
        needed |= {r[3] for r in rows}
        for h, _, climb, _ in rows:
            ax.annotate(f"{climb:.0f}", (h, climb), textcoords="offset points", xytext=(5, 4), fontsize=8, color=f"C{i}")
    (need,) = needed                    # the same path (3.15 m) on every spiral height
    ax.axhline(need, color="k", lw=1, ls="--", label=f"the platform in 60 strides: {need:.1f} on average over the path")
    ax.axhspan(min(approach), max(approach), color="0.9", label=f"their approach pace (level): {min(approach):.0f}-{max(approach):.0f}")
    ax.set_xlabel("riser height of the spiral [mm] (24 steps, 10 cm treads on the centre line)")
    ax.set_ylabel("climb pace along the centre line [mm/stride]")
    ax.set_title("Spiral stairs: the climb pace falls with the riser height", fontsize=11)
    ax.set_xlim(0, 16)
    ax.set_ylim(0, 80)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.13))     # below: the points stay visible
    fig.tight_layout()
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(*sys.argv[1:2])
