# runs/spiral10_from7p5_surge_early.yaml: spiral candidate 31, stage 2 (results/spiral15_selection.md,
# "Candidate 31"): runs/spiral10_pace_surge_early.yaml (candidate 30) from stage 1
# (runs/spiral7p5_pace_surge_early.yaml) with the parent's action noise kept instead of restarted at
# log std -1.5. Stage 3: runs/spiral15_long_episodes_surge_early.yaml.
gait: walk_step_surge_early
max_strides: 200
terrain_mix:
  - spiral:step_height=0.01,radius=0.72,tread=0.12,steps=12
  - spiral:step_height=0.01,radius=0.66,tread=0.11,steps=18
  - spiral:step_height=0.01
ppo:
  learning_rate: 1.0e-4
task:
  sub_rewards:
    forward_velocity: {k: 6.0, alpha: 60.0, beta: -0.03, gamma: 0.5}
  fall:
    penalty: -200.0
  rocking: {onset: 4.0, k: 0.5}
