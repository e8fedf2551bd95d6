# PPO hyper-parameters for the 'flat' terrain family: flat ground: the smoke/debug family (walk 3 m straight).
# Read by nermo_policy.train (validated: an unknown or mistyped key is an error).
# One timestep = one stride. The paper's budget is 0.25M timesteps.
# SB3/RL Zoo MuJoCo-style defaults, except: more, smaller updates (n_steps 256 per env) and
# a wider initial action noise (log_std_init -0.5 -> std 0.61). A first 10 mm stairs run with
# n_steps 1024 and log_std_init -1 moved its mean progress only from 0.94 to 1.22 m in 57k
# strides (runs/stairs_10mm_try1_nsteps1024, not shipped): the policy has to drift from the
# centre of the action space to large steps and lifts, which needs many updates.
seed: 0
n_envs: 2                     # SubprocVecEnv workers (this machine has 2 cores)
total_timesteps: 250000
checkpoint_every: 25000       # [timesteps] model + VecNormalize statistics
max_strides: null             # null = the task file's 60 (the evaluation protocol)
terrain_mix: null             # training terrains, each episode draws one (one family); null = the run's terrain
gait: null                 # footfall pattern (decoder.GAITS); null = the task file's (config/tasks), written resolved
action_bounds: null          # the action range {theta: {low, high}, ...} inside config/action_bounds.yaml's limits; null = its range (written resolved)
init_from: null               # a run dir to start from (curriculum); null = a fresh policy
task: null                    # reward/episode constants merged over config/tasks/<family>.yaml; null = that file (written resolved)
normalize:                    # VecNormalize
  obs: true
  reward: true                # return-based reward scaling, as RL Zoo does for MuJoCo (fall = -10)
  clip_obs: 10.0
  clip_reward: 10.0
ppo:
  learning_rate: 3.0e-4
  n_steps: 256                # per env -> 512 strides per update with 2 envs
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
  log_std_init: -0.5
  ortho_init: true
  reset_log_std: null          # with init_from: restart the action noise's log std here (a new task); null = the parent's
