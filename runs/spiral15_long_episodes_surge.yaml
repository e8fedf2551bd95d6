# runs/spiral15_long_episodes_surge.yaml: spiral candidate 27, stage 3 of 3
# (results/spiral15_selection.md, "Candidate 27"): runs/spiral15_long_episodes.yaml (candidates
# 22-25: 200-stride training episodes, the three-spiral mix, fall -200, forward k 6) in the
# body-surge gait, from stage 2 (runs/spiral10_pace_surge.yaml). The evaluation keeps the task file's 60.
gait: walk_step_surge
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
