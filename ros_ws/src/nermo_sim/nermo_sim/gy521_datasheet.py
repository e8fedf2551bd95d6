"""GY-521 (MPU-6050) datasheet facts (PS-MPU-6000A-00 rev 3.4) shared by the noise model
(nermo_sim.imu) and the serial protocol (nermo_sim.serial.protocol). Pure Python."""

STANDARD_GRAVITY = 9.80665      # [m/s^2] the "g" of the datasheet's LSB/g
GYRO_FULL_SCALE_DPS = 250.0     # FS_SEL = 0
GYRO_LSB_PER_DPS = 131.0        # at FS_SEL = 0
ACCEL_FULL_SCALE_G = 2.0        # AFS_SEL = 0
ACCEL_LSB_PER_G = 16384.0       # at AFS_SEL = 0
