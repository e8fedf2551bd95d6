# nermo train: the resolved config of this run (family defaults < --config < CLI flags).
# Reproduce: ./nermo train --config THIS_FILE --out NEW_DIR   ('meta' is recorded, not read)
seed: 61
n_envs: 2
total_timesteps: 100000
checkpoint_every: 25000
max_strides: 200
terrain_mix:
- spiral:step_height=0.0075,radius=0.72,tread=0.12,steps=12
- spiral:step_height=0.0075,radius=0.66,tread=0.11,steps=18
- spiral:step_height=0.0075
gait: walk_step_surge_early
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
init_from: results/unshipped/spiral5_pace_surge_early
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
  learning_rate: 0.0001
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
  reset_log_std: null
terrain: spiral:step_height=0.0075
meta:
  family: spiral
  family_file: /work/main/ros_ws/src/nermo_policy/config/ppo/spiral.yaml
  config_file: runs/spiral7p5_pace_surge_early.yaml
  task_file: /work/main/ros_ws/src/nermo_policy/config/tasks/spiral.yaml
  git_commit: 9226292a649f38223973ab132389be849d2455e2
  command: ./nermo train --terrain spiral:step_height=0.0075 --steps 100000 --seed
    61 --envs 2 --init-from results/unshipped/spiral5_pace_surge_early --config runs/spiral7p5_pace_surge_early.yaml
    --out runs/spiral7p5_pace_surge_early --no-progress
  created: '2026-12-20T00:41:42+00:00'
  reproduce: ./nermo train --config runs/spiral7p5_pace_surge_early/config.yaml --out
    NEW_DIR
  versions:
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    gymnasium: 1.4.0
    numpy: 2.4.6
