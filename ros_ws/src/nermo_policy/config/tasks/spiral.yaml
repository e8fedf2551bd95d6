# Reward task: spiral stairs (15 mm, turning left). Paper eqs. (re_all), (reward_ge),
# (penalty): yaw rate and upward motion, L0 relative to the path's turn, L1; docs/reward.md explains
# every constant and the numbers the open-loop trot gets.
name: spiral
description: climb the left-turning spiral stairs to the top platform (paper Section V-D)
# Footfall pattern (nermo_policy.decoder.GAITS): the lateral-sequence walk, three feet
# always down; a trot tips about its support diagonal onto the hind swing foot and
# cannot clear a step (measured in docs/decoder.md).
gait: walk
sub_rewards:                  # r(s) = k (sigmoid(alpha (s + beta)) - gamma)
  yaw_rate: {k: 2.0, alpha: 30.0, beta: -0.05, gamma: 0.5}           # s [rad/stride], + = left; the helix (R 0.6 m) at 5 cm/stride turns 0.083 rad -> +0.46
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
  goal: platform              # progress: success_progress reached; platform: on the spiral's top platform
