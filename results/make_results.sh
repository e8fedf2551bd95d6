#!/usr/bin/env bash
# Evaluate the shipped policies (100 episodes each, the paper's protocol) and regenerate
# results/README.md, results/fig8.png and the training curves. The baselines come from
# results/run_baselines.sh. Usage: results/make_results.sh
set -euo pipefail
cd "$(dirname "$0")/.."
ev() {  # ev POLICY_DIR TERRAIN
  local name; name=$(echo "$2" | tr ':=' '__')
  [ -f "$1/policy.npz" ] || { echo "skip $1 (not shipped)"; return 0; }
  ./nermo eval --policy "$1" --terrain "$2" --episodes 100 --no-progress --json "results/learned_$(basename "$1")_on_${name}.json"
}
ev policies/ramp10 ramp:slope_deg=10
ev policies/ramp5 ramp:slope_deg=5
ev policies/ramp10 ramp:slope_deg=5          # cross-check: the 10-degree policy on 5 degrees
ev policies/stairs5 stairs:step_height=0.005
ev policies/stairs10 stairs:step_height=0.01
ev policies/stairs10 stairs:step_height=0.015  # cross-check: the 10 mm policy on 15 mm steps
ev policies/stairs10 spiral:step_height=0.015   # cross-check: the 10 mm policy on the spiral
ev policies/stairs15 stairs:step_height=0.015
ev policies/stairs15 spiral:step_height=0.015   # cross-check: the 15 mm policy on the spiral
ev policies/spiral15 spiral:step_height=0.015    # candidate 25 of results/spiral15_selection.md (a mix of three spirals, training episodes of 200 strides)
./nermo eval --summary results/*.json --plot results/fig8.png --markdown results/README.md --readme README.md
# Fig. 6: the shipped policies, their parents in results/unshipped/ (followed through each config's
# init_from, so a newly shipped stage needs no edit here), the earlier shipped stairs10 policies and
# the walk's 15 mm chain (stairs5 -> 10 -> 12.5 -> 15 mm, spiral); each curriculum stage is drawn
# from where its parent ended. The other unshipped runs: ./nermo figures --runs results/unshipped/*/ --out OUT.png
parents() {  # the init_from chain of a run directory that lies in results/unshipped/, oldest first
  local d=$1 chain=() p
  while p=$(sed -n 's/^init_from: *\([^ #]*\).*/\1/p' "$d/config.yaml"); [ -n "$p" ] && [ -f "$p/config.yaml" ]; do
    case $p in results/unshipped/*) chain=("${p%/}/" "${chain[@]}") ;; policies/*) ;; *) break ;; esac
    d=$p
  done
  printf '%s\n' "${chain[@]}"
}
runs=(policies/*/ results/unshipped/stairs10_first/ results/unshipped/stairs10_b25k/)
for d in policies/*/; do
  while read -r p; do [[ -n $p && " ${runs[*]} " != *" $p "* ]] && runs+=("$p"); done < <(parents "$d")
done
runs+=(results/unshipped/stairs12/ results/unshipped/stairs15/ results/unshipped/spiral15/)
./nermo figures --runs "${runs[@]}" --out results/fig6_training.png
# Fig. 6 as the paper lays it out: a column per terrain family, each shipped policy with its whole chain
./nermo figures --policies policies/ramp5 policies/ramp10 policies/stairs5 policies/stairs10 policies/stairs15 \
  policies/spiral15 --out results/fig6_policies.png
# The tread window of stairs candidate 23 (policies/stairs15 since 2026-12-17; the eval commands are
# in results/stairs15_selection.md after candidate 23; candidate 19's JSONs lie beside them)
./nermo eval --summary results/stairs15_selection/treads/candidate23_tread{0.10,0.11,0.115,0.12,0.125,0.13,0.135,0.14}_seed2000.json \
  --plot results/stairs15_tread_window.png > /dev/null
