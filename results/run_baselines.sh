#!/usr/bin/env bash
# The open-loop baselines of results/README.md: 100 episodes of the paper's protocol per
# terrain, OPEN_LOOP_TROT in the task's footfall pattern, and the plain trot where the task walks;
# on 15 mm stairs and the spiral also in walk_step, the gait of policies/stairs15 and policies/spiral15
# (their baselines in results/README.md).
set -euo pipefail
cd "$(dirname "$0")/.."
for t in ramp:slope_deg=5 ramp:slope_deg=10 stairs:step_height=0.005 stairs:step_height=0.01 stairs:step_height=0.015 spiral:step_height=0.015; do
  name=$(echo "$t" | tr ':=' '__')
  ./nermo eval --policy open-loop --terrain "$t" --episodes 100 --workers 2 --no-progress --json "results/baseline_${name}.json"
  case "$t" in stairs*|spiral*)
    ./nermo eval --policy open-loop --gait trot --terrain "$t" --episodes 100 --workers 2 --no-progress --json "results/baseline_trot_${name}.json" ;;
  esac
done
./nermo eval --policy open-loop --gait walk_step --terrain stairs:step_height=0.015 --episodes 100 --workers 2 --no-progress \
    --json results/baseline_walk_step_stairs_step_height_0.015.json
./nermo eval --policy open-loop --gait walk_step --terrain spiral:step_height=0.015 --episodes 100 --workers 2 --no-progress \
    --json results/baseline_walk_step_spiral_step_height_0.015.json
./nermo eval --policy open-loop --gait walk_step_surge --terrain stairs:step_height=0.015 --episodes 100 --workers 2 --no-progress \
    --json results/baseline_walk_step_surge_stairs_step_height_0.015.json
