# PPO hyper-parameters for the 'spiral' terrain family: spiral stairs 15 mm, reach the top platform (paper Section V-D).
# Read by nermo_policy.train (validated: an unknown or mistyped key is an error).
# One timestep = one stride. The paper's budget is 0.25M timesteps.
# Not tuned per family yet: SB3/RL Zoo MuJoCo-style defaults, with a narrower initial
# action noise (log_std_init -1 -> std 0.37 in the normalised [-1, 1] action space).
seed: 0
n_envs: 2                     # SubprocVecEnv workers (this machine has 2 cores)
total_timesteps: 250000
checkpoint_every: 25000       # [timesteps] model + VecNormalize statistics
max_strides: null             # null = the task file's 60 (the evaluation protocol)
normalize:                    # VecNormalize
  obs: true
  reward: true                # return-based reward scaling, as RL Zoo does for MuJoCo (fall = -10)
  clip_obs: 10.0
  clip_reward: 10.0
ppo:
  learning_rate: 3.0e-4
  n_steps: 1024               # per env -> 2048 strides per update with 2 envs
  batch_size: 64
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  target_kl: null
policy:                       # SB3 MlpPolicy, separate actor and critic MLPs
  net_arch: [64, 64]
  activation: tanh
  log_std_init: -1.0
  ortho_init: true
