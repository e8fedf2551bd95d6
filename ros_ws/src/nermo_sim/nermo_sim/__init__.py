"""MuJoCo digital twin of the NeRmo rat robot: robot model, terrains, GY-521 IMU noise model, the sim node and the real robot's serial bridge."""
