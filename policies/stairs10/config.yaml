# nermo train: the resolved config of this run (family defaults < --config < CLI flags).
# Reproduce: ./nermo train --config THIS_FILE --out NEW_DIR   ('meta' is recorded, not read)
seed: 6
n_envs: 2
total_timesteps: 50000
checkpoint_every: 25000
max_strides: null
gait: walk
init_from: results/unshipped/stairs10_250k   # moved there when this policy replaced it in policies/stairs10 (meta.command names the old place)
task:
  name: stairs
  gait: walk
  sub_rewards:
    forward_velocity:
      k: 2.0
      alpha: 60.0
      beta: -0.06
      gamma: 0.5
    upward_velocity:
      k: 1.0
      alpha: 300.0
      beta: 0.0
      gamma: 0.5
  fall:
    roll_rate: 6.0
    tilt: 1.0
    penalty: -10.0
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
terrain: stairs:step_height=0.01
meta:
  family: stairs
  family_file: /work/main/ros_ws/src/nermo_policy/config/ppo/stairs.yaml
  config_file: runs/ft_lr1e-4_fwd6.yaml
  task_file: /work/main/ros_ws/src/nermo_policy/config/tasks/stairs.yaml
  git_commit: c1fc68c802a7eae68a333fec796b2639e8cf5dc5
  command: ./nermo train --terrain stairs:step_height=0.01 --steps 50000 --seed 6
    --envs 2 --init-from policies/stairs10 --config runs/ft_lr1e-4_fwd6.yaml --out
    runs/stairs10_ft_fwd6 --no-progress
  created: '2026-12-15T07:53:54+00:00'
  reproduce: ./nermo train --config policies/stairs10/config.yaml --out NEW_DIR
  versions:
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    gymnasium: 1.4.0
    numpy: 2.4.6
