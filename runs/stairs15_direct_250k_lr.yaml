# 0.25M strides on 15 mm stairs straight from policies/stairs10, the shipped stairs15 recipe with
# a learning rate and noise made for a 0.25M run: learning rate 1.5e-4 (3x the fine-tune's 5e-5,
# stairs10's 1e-4 to from-scratch 3e-4) and the noise restarted at log std -1 (std 0.37, against the
# fine-tune's -2, std 0.14). Everything else as runs/stairs15_direct_250k.yaml (seed 61 instead of 60).
# The question: is the half-the-episodes plateau of that run the fine-tune recipe's, or the 0.25M's?
# (results/stairs15_selection.md, "A 0.25M recipe", written before its training.)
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
  learning_rate: 1.5e-04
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
