# Bounds of the foot-polar action (paper Section IV-A), THE one table of them.
# Read by nermo_policy.decoder (clipping, the normalised [-1, 1]^12 policy action space)
# and therefore by decoder_node, the Gymnasium env and training. See docs/decoder.md.
#
# Physical check against robot.yaml (thigh 35 mm, shank 40 mm, neutral radius 52 mm,
# hip [-2.15, 0.95] rad, knee [0, 2.6] rad), checked by test_decoder_bounds.py:
#   theta 0.7 rad at r = 52 mm  -> hip q1 in [-1.58, -0.18], knee 1.61: inside the limits;
#   foot sweep 2 * 0.052 * sin(0.7) = 67 mm per stride (>= 5 cm needed for 3 m / 60 strides);
#   rho 25 mm (r = 27 mm at mid-swing) -> knee 2.42 rad (< 2.6), hip >= -2.08 (> -2.15);
#   lift 25 mm >= the 15 mm step of the hardest stairs.
rho:       {low: 0.0, high: 0.025}   # [m]   radius shortening at mid-swing (foot lift)
theta:     {low: 0.0, high: 0.7}     # [rad] sweep half-amplitude around the neutral angle
frequency: {low: 0.5, high: 2.0}     # [Hz]  stride frequency f'
neutral_angle: 0.0                   # [rad] psi0, the sweep centre (0 = foot under the hip)
# The range above is what a policy's normalised action [-1, 1] means unless its run sets its own
# (training config 'action_bounds', recorded in the policy's config.yaml). The limits are the
# physical envelope: every action is clipped to them (decoder, decoder_node), and a run's range
# must lie inside them. A parameter without limits is limited to its range.
#   theta 1.0 rad at r = 52 mm -> hip q1 in [-1.88, 0.12] in stance, down to -2.05 with the 25 mm
#   lift of walk_step (limits [-2.15, 0.95]); no joint target is clipped in any gait (checked by
#   test_decoder.py); sweep 2 * 0.052 * sin(1.0) = 88 mm per stride.
#   The hip servo's no-load speed (10 rad/s) is the price: the swing's peak rate is
#   pi * theta / swing time, 12.6 rad/s at theta 1.0 in the walk at 1 Hz (0.7 rad: 8.8 rad/s).
#   rho 30 mm (r = 22 mm at full lift) -> knee 2.56 rad (< 2.6), hip >= -2.11 (> -2.15) with
#   theta 1.0 in walk_step; r = 20 mm would need a knee of 2.62.
limits:
  rho:     {low: 0.0, high: 0.030}   # [m]
  theta:   {low: 0.0, high: 1.0}     # [rad]
# The footfall pattern (decoder.GAITS) is chosen per task family (config/tasks/*.yaml 'gait') or per run (training config 'gait').
