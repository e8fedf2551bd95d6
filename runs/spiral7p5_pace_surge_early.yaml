# runs/spiral7p5_pace_surge_early.yaml: spiral candidate 31, stage 1 (results/spiral15_selection.md,
# "Candidate 31"): candidate 28's 5 mm stage (runs/spiral5_pace_surge_early.yaml) with 7.5 mm risers,
# the rung between candidate 28's 5 mm and candidate 30's 10 mm, from candidate 28, the parent's
# action noise kept (as candidate 28 kept candidate 27's).
gait: walk_step_surge_early
max_strides: 200
terrain_mix:
  - spiral:step_height=0.0075,radius=0.72,tread=0.12,steps=12
  - spiral:step_height=0.0075,radius=0.66,tread=0.11,steps=18
  - spiral:step_height=0.0075
ppo:
  learning_rate: 1.0e-4
task:
  sub_rewards:
    forward_velocity: {k: 6.0, alpha: 60.0, beta: -0.03, gamma: 0.5}
  fall:
    penalty: -200.0
  rocking: {onset: 4.0, k: 0.5}
