# runs/spiral15_long_episodes_surge_early.yaml: spiral candidate 28, stage 3 of 3
# (results/spiral15_selection.md, "Candidate 28"): runs/spiral15_long_episodes_surge.yaml (candidate
# 27's unrun 15 mm stage) in the early-lift surge gait, from stage 2 (runs/spiral10_pace_surge_early.yaml).
# The evaluation keeps the task file's 60.
gait: walk_step_surge_early
max_strides: 200
terrain_mix:
  - spiral:step_height=0.015,radius=0.72,tread=0.12,steps=12
  - spiral:step_height=0.015,radius=0.66,tread=0.11,steps=18
  - spiral:step_height=0.015
ppo:
  learning_rate: 1.0e-4
policy:
  reset_log_std: -1.5
task:
  sub_rewards:
    forward_velocity: {k: 6.0, alpha: 60.0, beta: -0.03, gamma: 0.5}
  fall:
    penalty: -200.0
  rocking: {onset: 4.0, k: 0.5}
