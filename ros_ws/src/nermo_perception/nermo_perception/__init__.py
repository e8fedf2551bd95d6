"""Stride-windowed FFT features of the IMU stream (the paper's Env vectors), as a numpy library and a node."""
