# scratch measurement: how a run's training episodes on one terrain of its mix ended, per sixth of the run
#   python results/spiral15_selection/pace/training_full_spiral.py RUN_DIR TERRAIN_SPEC_AS_IN_THE_MONITOR
# (both env monitors, episodes in the order they ended; a success = the goal reached within the
# run's max_strides; also counted: successes within the protocol's 60 strides)
import csv, glob, sys
import numpy as np
run, terrain = sys.argv[1], sys.argv[2]
rows = []
for f in sorted(glob.glob(run + "/monitor/*.monitor.csv")):
    rows += list(csv.DictReader(l for l in open(f) if not l.startswith("#")))
rows.sort(key=lambda x: float(x["t"]))
eps = [x for x in rows if x["terrain"] == terrain]
n = len(eps)
parts = []
for k in range(6):
    part = eps[k * n // 6:(k + 1) * n // 6]
    s = [int(x["l"]) for x in part if x["success"] == "True"]
    parts.append(f"{100 * len(s) / len(part):.0f} % (median {np.median(s):.0f} strides)" if s else "0 %")
w60 = sum(1 for x in eps if x["success"] == "True" and int(x["l"]) <= 60)
print(f"{run}: {n} training episodes on {terrain}; reached the goal, per sixth: {'; '.join(parts)}; within 60 strides: {w60}")
