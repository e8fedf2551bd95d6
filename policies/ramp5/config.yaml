# nermo train: the resolved config of this run (family defaults < --config < CLI flags).
# Reproduce: ./nermo train --config THIS_FILE --out NEW_DIR   ('meta' is recorded, not read)
seed: 0
n_envs: 2
total_timesteps: 100000
checkpoint_every: 25000
max_strides: null
init_from: null
normalize:
  obs: true
  reward: true
  clip_obs: 10.0
  clip_reward: 10.0
ppo:
  learning_rate: 0.0003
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
terrain: ramp:slope_deg=5
meta:
  family: ramp
  family_file: /work/main/ros_ws/src/nermo_policy/config/ppo/ramp.yaml
  config_file: null
  git_commit: f7fff1819d2264b7a55810cbe6e429abac19efcd
  command: ./nermo train --terrain ramp:slope_deg=5 --steps 100000 --seed 0 --envs
    2 --out runs/ramp_5deg --no-progress
  created: '2026-12-14T21:49:13+00:00'
  reproduce: ./nermo train --config policies/ramp5/config.yaml --out NEW_DIR
  versions:
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    gymnasium: 1.4.0
    numpy: 2.4.6
