# nermo train: the resolved config of this run (family defaults < --config < CLI flags).
# Reproduce: ./nermo train --config THIS_FILE --out NEW_DIR   ('meta' is recorded, not read)
seed: 50
n_envs: 2
total_timesteps: 100000
checkpoint_every: 25000
max_strides: 200
terrain_mix:
- spiral:step_height=0.015,radius=0.72,tread=0.12,steps=12
- spiral:step_height=0.015,radius=0.66,tread=0.11,steps=18
- spiral:step_height=0.015
gait: walk_step
action_bounds:
  rho:
    low: 0.0
    high: 0.025
  theta:
    low: 0.0
    high: 0.7
  frequency:
    low: 0.5
    high: 2.0
init_from: results/unshipped/spiral15_long_episodes_more   # trained from policies/spiral15 of then (candidate 23), whose files are now there
task:
  name: spiral
  gait: walk
  sub_rewards:
    yaw_rate:
      k: 2.0
      alpha: 30.0
      beta: -0.05
      gamma: 0.5
    upward_velocity:
      k: 1.0
      alpha: 300.0
      beta: 0.0
      gamma: 0.5
    forward_velocity:
      k: 6.0
      alpha: 60.0
      beta: -0.03
      gamma: 0.5
  fall:
    roll_rate: 6.0
    tilt: 1.0
    penalty: -200.0
  heading:
    threshold: 0.3
    loss: -1.0
  drift:
    k: 5.0
    delta: 0.0
    alpha: 2.0
    beta: 0.0
  episode:
    success_progress: 3.0
    max_lateral_offset: 0.3
    max_strides: 60
    goal: platform
  rocking:
    onset: 4.0
    k: 0.5
normalize:
  obs: true
  reward: true
  clip_obs: 10.0
  clip_reward: 10.0
ppo:
  learning_rate: 5.0e-05
  n_steps: 256
  batch_size: 64
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  target_kl: null
policy:
  net_arch:
  - 64
  - 64
  activation: tanh
  log_std_init: -0.5
  ortho_init: true
  reset_log_std: -1.5
terrain: spiral:step_height=0.015
meta:
  family: spiral
  family_file: /work/main/ros_ws/src/nermo_policy/config/ppo/spiral.yaml
  config_file: runs/spiral15_long_episodes_lr5e-5.yaml
  task_file: /work/main/ros_ws/src/nermo_policy/config/tasks/spiral.yaml
  git_commit: 6b6420b08b8bc700932d99e38f7781a5cc399776
  command: ./nermo train --terrain spiral:step_height=0.015 --steps 100000 --seed
    50 --envs 2 --init-from policies/spiral15 --config runs/spiral15_long_episodes_lr5e-5.yaml
    --out runs/spiral15_long_episodes_lr5e-5 --no-progress
  created: '2026-12-18T01:12:45+00:00'
  reproduce: ./nermo train --config policies/spiral15/config.yaml
    --out NEW_DIR
  versions:
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    gymnasium: 1.4.0
    numpy: 2.4.6
