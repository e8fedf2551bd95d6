# runs/spiral5_pace_surge_early.yaml: spiral candidate 28, stage 1 (results/spiral15_selection.md,
# "Candidate 28"): runs/spiral5_pace_surge.yaml (candidate 27's 5 mm stage) in walk_step_surge_early,
# the surge gait whose foot is fully lifted after 25 % of its swing instead of 40 %, with the
# parent's action noise kept (log std -1.62 to -1.75 at the end of candidate 27).
gait: walk_step_surge_early
max_strides: 200
terrain_mix:
  - spiral:step_height=0.005,radius=0.72,tread=0.12,steps=12
  - spiral:step_height=0.005,radius=0.66,tread=0.11,steps=18
  - spiral:step_height=0.005
ppo:
  learning_rate: 1.0e-4
task:
  sub_rewards:
    forward_velocity: {k: 6.0, alpha: 60.0, beta: -0.03, gamma: 0.5}
  fall:
    penalty: -200.0
  rocking: {onset: 4.0, k: 0.5}
