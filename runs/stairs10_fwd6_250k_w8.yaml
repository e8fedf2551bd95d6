# runs/stairs10_fwd6_250k_w8.yaml: the 0.25M benchmark run (results/unshipped/stairs10_fwd6_250k/config.yaml)
# with 8 env workers on the 2 cores instead of 2, n_steps 64 instead of 256 (the same 512 strides per update);
# everything else as it was (docs/training.md, "More workers than cores").
seed: 3
n_envs: 8
total_timesteps: 250000
checkpoint_every: 25000
max_strides: null
gait: walk
init_from: policies/stairs5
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
  learning_rate: 0.0003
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
terrain: stairs:step_height=0.01
