# Reward task: ramps (5-10 deg up, plateau, down). Paper eqs. (re_all), (reward_ge),
# (penalty): forward velocity and upward motion, L0, L1; docs/reward.md explains
# every constant and the numbers the open-loop trot gets.
name: ramp
description: ascend and descend the ramps walking straight (paper Section V-A)
# Footfall pattern (nermo_policy.decoder.GAITS): the plain trot is fastest on level
# ground and slopes (docs/decoder.md).
gait: trot
sub_rewards:                  # r(s) = k (sigmoid(alpha (s + beta)) - gamma)
  forward_velocity: {k: 2.0, alpha: 60.0, beta: -0.05, gamma: 0.5}   # s [m/stride]; 0 at 5 cm/stride (3 m in 60 strides), -0.9 standing, +0.9 at 10 cm
  upward_velocity: {k: 1.0, alpha: 300.0, beta: 0.0, gamma: 0.5}    # s [m/stride] trunk rise; 0 on the level, +0.27 at 4 mm/stride (10 mm stairs)
fall:
  roll_rate: 6.0              # omega_f [rad/s]: |roll rate| above it = fall (P_f, episode ends)
  tilt: 1.0                   # [rad] |roll| or |pitch| above it = fall too (tipped over slowly)
  penalty: -10.0              # P_f
heading:                      # L0 = loss if |heading change - intended change| between strides > threshold
  threshold: 0.3              # theta_u [rad]
  loss: -1.0
drift:                        # L1 = -k (|l_x| + delta)^alpha + beta, l_x = lateral offset [m]
  k: 5.0
  delta: 0.0
  alpha: 2.0
  beta: 0.0
episode:                      # the evaluation protocol (paper Section V-C)
  success_progress: 3.0       # [m] forward along the track
  max_lateral_offset: 0.3     # [m] farther off the line = failure, the episode ends
  max_strides: 60
  goal: progress              # progress: success_progress reached; platform: on the spiral's top platform
