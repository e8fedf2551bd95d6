# nermo train: the resolved config of this run (family defaults < --config < CLI flags).
# Reproduce: ./nermo train --config THIS_FILE --out NEW_DIR   ('meta' is recorded, not read)
seed: 61
n_envs: 8
total_timesteps: 250000
checkpoint_every: 50000
max_strides: null
terrain_mix: null
gait: walk_step_surge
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
init_from: policies/stairs10
task:
  name: stairs
  gait: walk
  sub_rewards:
    forward_velocity:
      k: 2.0
      alpha: 60.0
      beta: -0.05
      gamma: 0.5
    upward_velocity:
      k: 1.0
      alpha: 300.0
      beta: 0.0
      gamma: 0.5
  fall:
    roll_rate: 5.0
    tilt: 1.0
    penalty: -30.0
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
    goal: progress
  rocking:
    onset: 4.0
    k: 0.5
normalize:
  obs: true
  reward: true
  clip_obs: 10.0
  clip_reward: 10.0
ppo:
  learning_rate: 0.00015
  n_steps: 64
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
  reset_log_std: -1.0
terrain: stairs:step_height=0.015
meta:
  family: stairs
  family_file: /work/main/ros_ws/src/nermo_policy/config/ppo/stairs.yaml
  config_file: runs/stairs15_direct_250k_lr.yaml
  task_file: /work/main/ros_ws/src/nermo_policy/config/tasks/stairs.yaml
  git_commit: 483aed33f5b750fc4d76ab0c1b952ba1ad772aa9
  command: ./nermo train --config runs/stairs15_direct_250k_lr.yaml --out runs/stairs15_direct_250k_lr
    --no-progress
  created: '2026-12-22T15:32:16+00:00'
  reproduce: ./nermo train --config runs/stairs15_direct_250k_lr/config.yaml --out
    NEW_DIR
  versions:
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    gymnasium: 1.4.0
    numpy: 2.4.6
    mujoco: 4.0.1
    python: 3.11.7
