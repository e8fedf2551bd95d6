# NeRmo robot description: THE single source of truth for geometry, joint names and
# order, joint limits, servo characteristics and the IMU pose. Read by the MJCF
# generator (nermo_sim.model), the decoder's leg IK (nermo_policy.decoder) and the
# serial bridge (joint order on the wire). SI units, REP 103 body frame
# (x forward, y left, z up), origin at the trunk's geometric centre.
#
# Public facts used: overall 375 mm long, 96 mm wide, 82 mm high, ~0.2-0.25 kg,
# 13 servos (two per leg, spine lateral flexion, head, tail). Everything else is our
# own modelling choice, stated here.

name: nermo
overall: {length: 0.375, width: 0.096, height: 0.082}

trunk:
  half_size: [0.075, 0.030, 0.016]   # box; the electronics, battery and leg servos live here
  mass: 0.120
head:
  offset: [0.075, 0.0, 0.006]       # neck joint in the trunk frame
  length: 0.050
  radius: 0.016
  mass: 0.020
tail:
  offset: [-0.075, 0.0, 0.004]      # tail root joint in the trunk frame
  length: 0.170                     # overall length = 0.170 + 0.150 + 0.050 + radii ~= 0.375
  radius: 0.004
  mass: 0.008

# Spine lateral flexion is modelled as a joint between the front half of the trunk
# (the "shoulder" segment) and the rear half (the "pelvis" segment), about body z.
spine:
  joint_x: 0.0

# Each leg is a planar two-link chain in its sagittal plane: hip pitch (servo 1) and
# knee (servo 2, the knee's tendon/linkage drive modelled as a direct joint). The foot
# is the end of the shank. Closed-form IK in polar coordinates (r, psi) lives in
# nermo_policy.decoder and uses exactly these numbers.
leg:
  thigh_length: 0.035
  shank_length: 0.040
  thigh_radius: 0.0045
  shank_radius: 0.0035
  foot_radius: 0.0050
  thigh_mass: 0.008
  shank_mass: 0.004
  neutral_radius: 0.052             # hip-to-foot distance of the standing pose [m]
legs:                               # hip positions in the trunk frame [m]; order is LF, RF, LH, RH
  LF: {hip: [ 0.058,  0.040, -0.012]}
  RF: {hip: [ 0.058, -0.040, -0.012]}
  LH: {hip: [-0.058,  0.040, -0.012]}
  RH: {hip: [-0.058, -0.040, -0.012]}

# Joint order is the order of servo channels on the wire and in JointState messages.
# Limits in rad. Sign conventions (used by the MJCF generator and nermo_sim.kinematics):
#   hip  q1: angle of the thigh from the downward vertical, positive swings the foot
#            forward (+x); in MuJoCo a hinge about the body's -y axis.
#   knee q2: 0 = straight leg, positive folds the shank forward relative to the thigh,
#            so the knee lies behind the hip-foot line; also a hinge about -y.
#   foot in the leg's sagittal plane: x = l1 sin q1 + l2 sin(q1+q2),
#                                     z = -(l1 cos q1 + l2 cos(q1+q2)).
joints:
  - {name: lf_hip,     leg: LF, kind: hip,  range: [-2.15, 0.95]}
  - {name: lf_knee,    leg: LF, kind: knee, range: [0.0, 2.6]}
  - {name: rf_hip,     leg: RF, kind: hip,  range: [-2.15, 0.95]}
  - {name: rf_knee,    leg: RF, kind: knee, range: [0.0, 2.6]}
  - {name: lh_hip,     leg: LH, kind: hip,  range: [-2.15, 0.95]}
  - {name: lh_knee,    leg: LH, kind: knee, range: [0.0, 2.6]}
  - {name: rh_hip,     leg: RH, kind: hip,  range: [-2.15, 0.95]}
  - {name: rh_knee,    leg: RH, kind: knee, range: [0.0, 2.6]}
  - {name: spine_flex, kind: spine, range: [-0.5, 0.5]}    # lateral flexion about z, + bends right: the rear segment
                                                           # yaws +, so the front points right of it, the tail root to -y
  - {name: spine_tilt, kind: spine, range: [-0.3, 0.3]}    # second spine servo (tendon pre-tension / pitch), held at 0
  - {name: head_yaw,   kind: head,  range: [-0.8, 0.8]}
  - {name: head_pitch, kind: head,  range: [-0.5, 0.5]}
  - {name: tail_yaw,   kind: tail,  range: [-0.8, 0.8]}

# Micro servo (SG90/MG90-class, 4.8-6 V): stall torque ~0.18-0.22 N m, no-load speed
# ~0.1 s/60 deg (~10 rad/s). Modelled as a DC-motor servo in MuJoCo: a position
# actuator (kp) whose torque is clipped at the stall torque, plus a joint damping of
# torque_limit / speed_limit (the motor's back-EMF), so the torque-speed line falls
# from the stall torque at rest to 0 at the no-load speed. kp: 1.5 N m/rad gives full
# torque at ~7.6 deg of error (hobby servos saturate within a few degrees); with the
# armature this is a ~14 Hz, zeta ~0.6 joint. See docs/simulation.md.
servo:
  kp: 1.5                # [N m / rad]
  torque_limit: 0.20     # [N m] stall torque
  speed_limit: 10.0      # [rad/s] no-load speed -> back-EMF damping 0.02 N m s/rad
  armature: 0.0002       # [kg m^2] reflected rotor inertia through the gear train
  friction: 0.002        # [N m] gear-train dry friction

imu:
  # GY-521 board on the trunk's top plate, axes aligned with the body frame.
  site: imu
  position: [0.010, 0.0, 0.016]
  # its frame name (imu_link) is nermo_topics.IMU_FRAME, with the other names of the stack
