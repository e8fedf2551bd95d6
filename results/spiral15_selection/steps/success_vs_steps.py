"""How long a 15 mm spiral the shipped spiral policy climbs (a measurement for the spec question,
not the protocol's result): `policies/spiral15` evaluated by `./nermo eval` on the spiral with
fewer steps than the 24 of `spiral:step_height=0.015` (everything else the same: radius, tread,
width, platform), 100 episodes each on the validation seeds 2000-2099, the protocol's 60 strides.

    ./nermo eval --policy policies/spiral15 --terrain spiral:step_height=0.015,steps=N --episodes 100 --seed 2000 --json results/spiral15_selection/steps/candidate25_stepsN_val2000.json
    python results/spiral15_selection/steps/success_vs_steps.py [OUT.png]   # default results/spiral15_success_vs_steps.png

The 24-step point is the policy's own validation run (results/spiral15_selection/candidate25_val2000.json).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
RUNS = {n: HERE / f"candidate25_steps{n}_val2000.json" for n in (6, 9, 12, 15, 18)}
RUNS[24] = HERE.parent / "candidate25_val2000.json"


def rows():
    """[(steps, path to the platform [m], successes, episodes, median progress [m], falls, time-outs)]."""
    from nermo_sim.terrain import Terrain
    out = []
    for n, f in sorted(RUNS.items()):
        r = json.loads(f.read_text())
        t = Terrain(r["terrain"])
        assert t.spec["steps"] == n and t.spec["step_height"] == 0.015, f
        goal = t.feature_x + n * t.spec["tread"]      # from the start zone's centre, along the centre line
        out.append((n, goal, r["successes"], r["n"], r["progress_m"]["median"],
                    r["failures"]["fell"], r["failures"]["timeout"]))
    return out


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0]) if argv else ROOT / "results" / "spiral15_success_vs_steps.png"
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    table = rows()
    print("| steps | rise [m] | path to the platform [m] | success | median progress [m] | fell / timeout |")
    print("| --- | --- | --- | --- | --- | --- |")
    for n, goal, ok, eps, med, fell, tout in table:
        print(f"| {n} | {n * 0.015:.3f} | {goal:.2f} | {ok}/{eps} | {med:.2f} | {fell} / {tout} |")
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    steps = [r[0] for r in table]
    ax[0].plot(steps, [100 * r[2] / r[3] for r in table], "o-", color="tab:blue")
    ax[0].axhline(50, color="grey", ls="--", lw=1)
    ax[0].text(steps[0], 52, "target 50 %", color="grey", fontsize=8)
    ax[0].set_xlabel("steps of 15 mm before the platform (ours: 24)")
    ax[0].set_ylabel("reached the platform within 60 strides [%]")
    ax[0].set_ylim(0, 100)
    ax[1].plot(steps, [r[1] for r in table], "s--", color="grey", label="path to the platform")
    ax[1].plot(steps, [r[4] for r in table], "o-", color="tab:blue", label="median progress")
    ax[1].set_xlabel("steps of 15 mm before the platform")
    ax[1].set_ylabel("along the centre line [m]")
    ax[1].legend(fontsize=8)
    for a in ax:
        a.axvline(24, color="tab:red", lw=1, alpha=0.5)
        a.set_xticks(steps)
        a.grid(alpha=0.3)
    fig.suptitle("policies/spiral15 on shorter 15 mm spirals (validation seeds 2000-2099; a measurement, not the protocol's spiral)",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
