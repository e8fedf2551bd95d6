# runs/spiral5_pace.yaml: spiral candidate 26, stage 1 of 3 (results/spiral15_selection.md,
# "Candidate 26"): the recipe of candidates 22-25 (runs/spiral15_long_episodes.yaml) on the same
# three spirals with 5 mm risers instead of 15, and the action noise restarted wider (std 0.37
# instead of 0.22), to learn the climbing pace where the risers are low. The shipped policy
# climbs 5 mm risers at 28 mm/stride, hardly faster than 15 mm ones (25), where a 0.5 mm
# spiral gives 52: the pace is lost at any riser, not only at high ones.
gait: walk_step
max_strides: 200
terrain_mix:
  - spiral:step_height=0.005,radius=0.72,tread=0.12,steps=12
  - spiral:step_height=0.005,radius=0.66,tread=0.11,steps=18
  - spiral:step_height=0.005
ppo:
  learning_rate: 1.0e-4
policy:
  reset_log_std: -1.0
task:
  sub_rewards:
    forward_velocity: {k: 6.0, alpha: 60.0, beta: -0.03, gamma: 0.5}
  fall:
    penalty: -200.0
  rocking: {onset: 4.0, k: 0.5}
