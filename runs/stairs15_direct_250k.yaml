# 0.25M strides on 15 mm stairs straight from policies/stairs10 with the shipped stairs15 recipe
# (policies/stairs15/config.yaml: gait walk_step_surge, its task section, learning rate 5e-5, the
# noise restarted at log std -2), changed only in: init_from, seed 60, 250k strides, and 8 env
# workers at n_steps 64 (the same 512 strides per update, docs/training.md). The question: does the
# recipe that took the 1.05M-stride chain reach a plateau within the paper's 0.25M from stairs10?
# (results/stairs15_selection.md, "A 0.25M run from stairs10", written before its training.)
seed: 60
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
  learning_rate: 5.0e-05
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
  reset_log_std: -2.0
terrain: stairs:step_height=0.015
