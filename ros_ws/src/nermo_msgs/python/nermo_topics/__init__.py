"""The stack's topic and service names: the one place they are written down.

Every node takes its names from here (and users remap them with --ros-args -r as usual).
Installed by nermo_msgs so that every package that speaks the interfaces also knows
the names, without depending on one another.
"""

CLOCK = "/clock"
IMU = "/imu/data_raw"                   # sensor_msgs/Imu, 100 Hz, REP 145
JOINT_STATES = "/joint_states"          # sensor_msgs/JointState, 100 Hz
SERVO_COMMANDS = "/servo_commands"      # sensor_msgs/JointState position targets by name
STRIDE = "/gait/stride"                 # nermo_msgs/StrideEvent, once per stride
ENV_FEATURES = "/perception/env_features"  # nermo_msgs/EnvFeatures, once per stride
ACTION = "/policy/action"               # nermo_msgs/FootPolarAction, once per stride
ODOM_GROUND_TRUTH = "/odom/ground_truth"  # nav_msgs/Odometry, 100 Hz (simulation only)
DIAGNOSTICS = "/diagnostics"            # diagnostic_msgs/DiagnosticArray, 1 Hz

RESET_SIMULATION = "/sim/reset"         # nermo_msgs/srv/ResetSimulation

IMU_FRAME = "imu_link"
BASE_FRAME = "base_link"
ODOM_FRAME = "odom"

ALL_TOPICS = {
    "clock": CLOCK,
    "imu": IMU,
    "joint_states": JOINT_STATES,
    "servo_commands": SERVO_COMMANDS,
    "stride": STRIDE,
    "env_features": ENV_FEATURES,
    "action": ACTION,
    "odom_ground_truth": ODOM_GROUND_TRUTH,
    "diagnostics": DIAGNOSTICS,
}
