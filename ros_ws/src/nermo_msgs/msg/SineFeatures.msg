# The paper's Env(x) = [F(f1), F(f2), f1, f2, phi1, phi2, C] for one IMU channel over
# one stride window (Section III). The two dominant sinusoids of the band-passed window:
#   x(t) ~= C + amplitude_1*sin(2*pi*frequency_1*t + phase_1)
#             + amplitude_2*sin(2*pi*frequency_2*t + phase_2),   t = 0 at the window start.
# Amplitudes and offset are in the channel's units: rad/s for gyro, m/s^2 for accel.

float64 amplitude_1   # F(f1), amplitude of the strongest sinusoid (channel units)
float64 amplitude_2   # F(f2), amplitude of the second strongest sinusoid (channel units)
float64 frequency_1   # f1 [Hz]
float64 frequency_2   # f2 [Hz]
float64 phase_1       # phi1 [rad], in (-pi, pi], sine convention above
float64 phase_2       # phi2 [rad], in (-pi, pi]
float64 offset        # C, the window's DC offset (channel units)
