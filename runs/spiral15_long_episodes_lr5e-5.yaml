# runs/spiral15_long_episodes_lr5e-5.yaml: spiral candidate 25 = runs/spiral15_long_episodes.yaml (candidates 22-24) with half the learning rate. That file: candidate 16's recipe
# (runs/spiral15_mix_fall200_fwd6.yaml) with training episodes of up to 200 strides instead of
# the task's 60, so that training reaches the upper risers (results/spiral15_selection.md).
# The evaluation keeps the task file's 60.
gait: walk_step
max_strides: 200
terrain_mix:
  - spiral:step_height=0.015,radius=0.72,tread=0.12,steps=12
  - spiral:step_height=0.015,radius=0.66,tread=0.11,steps=18
  - spiral:step_height=0.015
ppo:
  learning_rate: 5.0e-5   # half of candidates 22-24: candidate 24 went backwards at 1e-4
policy:
  reset_log_std: -1.5
task:
  sub_rewards:
    forward_velocity: {k: 6.0, alpha: 60.0, beta: -0.03, gamma: 0.5}
  fall:
    penalty: -200.0
  rocking: {onset: 4.0, k: 0.5}
