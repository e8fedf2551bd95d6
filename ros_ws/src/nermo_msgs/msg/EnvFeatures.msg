# The policy's IMU state for one gait stride: one SineFeatures per channel.
# Axes are REP 103 body axes (x forward, y left, z up). The paper uses y forward:
#   paper gyro_y (roll rate, the fall test)  -> gyro_x here
#   paper gyro_x (pitch rate)                -> gyro_y here
#   paper acc_y  (forward acceleration)      -> accel_x here

std_msgs/Header header     # stamp = end of the stride window; frame_id = IMU frame
uint32 stride_index        # index of the stride these features describe
float64 stride_period      # [s] duration of the stride window
uint32 sample_count        # IMU samples that fell inside the window
bool valid                 # false: features must not be trusted, see invalid_reason
string invalid_reason      # empty when valid (e.g. "too_short", "non_finite", "saturated")

SineFeatures gyro_x        # roll rate about the forward axis [rad/s]
SineFeatures gyro_y        # pitch rate about the left axis [rad/s]
SineFeatures gyro_z        # yaw rate about the up axis [rad/s]
SineFeatures accel_x       # forward specific force [m/s^2]
