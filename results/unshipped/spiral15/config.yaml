# nermo train: the resolved config of this run (family defaults < --config < CLI flags).
# Reproduce: ./nermo train --config THIS_FILE --out NEW_DIR   ('meta' is recorded, not read)
seed: 5
n_envs: 2
total_timesteps: 60000
checkpoint_every: 25000
max_strides: null
init_from: runs/stairs_12mm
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
terrain: spiral:step_height=0.015
meta:
  family: spiral
  family_file: /work/main/ros_ws/src/nermo_policy/config/ppo/spiral.yaml
  config_file: null
  git_commit: c84cdd9020366f7969552e5b3bf328108378c33c-dirty
  command: ./nermo train --terrain spiral:step_height=0.015 --init-from runs/stairs_12mm
    --steps 60000 --seed 5 --envs 2 --out runs/spiral_15mm --no-progress
  created: '2026-12-14T22:35:26+00:00'
  reproduce: ./nermo train --config runs/spiral_15mm/config.yaml --out NEW_DIR
  versions:
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    gymnasium: 1.4.0
    numpy: 2.4.6
