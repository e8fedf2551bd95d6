"""GY-521 model: rest readings, noise density, quantisation, saturation, determinism, switches."""
import math

import numpy as np
import pytest
from scipy.signal import welch

from nermo_sim import Simulation
from nermo_sim.imu import DEG, G0, Gy521, ImuConfig

GYRO_D = 0.005 * DEG          # datasheet densities
ACCEL_D = 400e-6 * G0


def _stream(imu, truth6, n):
    block = np.tile(np.asarray(truth6, float), (imu.n, 1))
    return np.array([imu.process(block)[0] for _ in range(n)])


def test_at_rest_on_flat_ground_reads_gravity_up():
    sim = Simulation("flat", seed=3)
    samples = [sim.step().imu for _ in range(300)]
    acc = np.array([s.accel for s in samples])
    gyro = np.array([s.gyro for s in samples])
    # default config: calibrated residual bias (<= 2.5/4 mg) and +-3 % scale, +-2 % cross-axis
    tol_xy = 0.02 * 9.81 + 0.05 * 0.05 * G0 + 0.01
    assert abs(acc[:, 0].mean()) < tol_xy and abs(acc[:, 1].mean()) < tol_xy
    assert acc[:, 2].mean() == pytest.approx(9.81, abs=0.03 * 9.81 + 0.05 * 0.08 * G0 + 0.01)
    assert np.all(np.abs(gyro.mean(0)) < 0.05 * 20 * DEG + 0.01)
    ideal = Simulation("flat", seed=3, imu=ImuConfig.ideal())
    acc = np.array([ideal.step().imu.accel for _ in range(100)])
    assert np.abs(acc[:, :2].mean(0)).max() < 0.02
    assert acc[:, 2].mean() == pytest.approx(9.81, abs=0.02)


@pytest.mark.parametrize("channel, density", [(0, GYRO_D), (2, GYRO_D), (3, ACCEL_D), (5, ACCEL_D)])
def test_noise_density_matches_datasheet(channel, density):
    cfg = ImuConfig(bias=False, scale_errors=False)         # noise, DLPF, quantisation on
    imu = Gy521(cfg, seed=11)
    y = _stream(imu, [0, 0, 0, 0, 0, 9.81], 30000)[:, channel]
    f, psd = welch(y - y.mean(), fs=100.0, nperseg=512)
    band = (f >= 1.0) & (f <= 20.0)
    measured = math.sqrt(psd[band].mean())
    assert measured == pytest.approx(density, rel=0.20)
    # and the output variance the node puts in the message's covariance is the measured one
    gv, av = imu.variances()
    var = (list(gv) + list(av))[channel]
    assert y.var() == pytest.approx(var, rel=0.1)


def test_noise_switch_off_gives_constant_output():
    imu = Gy521(ImuConfig(noise=False, bias=False, scale_errors=False), seed=1)
    y = _stream(imu, [0.1, -0.2, 0.3, 0.5, -0.4, 9.81], 50)
    assert np.ptp(y, axis=0).max() == 0.0


def test_quantisation_step_is_one_lsb():
    cfg = ImuConfig()
    imu = Gy521(cfg, seed=2)
    y = _stream(imu, [0.01, 0.02, -0.03, 0.1, 0.2, 9.7], 2000)
    for ch, lsb in ((0, cfg.gyro_lsb), (4, cfg.accel_lsb)):
        counts = y[:, ch] / lsb
        assert np.allclose(counts, np.rint(counts), atol=1e-6)
        steps = np.diff(np.unique(counts))
        assert steps.min() == pytest.approx(1.0)
    assert cfg.gyro_lsb == pytest.approx(math.radians(1 / 131))
    assert cfg.accel_lsb == pytest.approx(G0 / 16384)
    off = Gy521(ImuConfig(quantise=False), seed=2)
    y = _stream(off, [0.01, 0.02, -0.03, 0.1, 0.2, 9.7], 200)
    assert not np.allclose(y[:, 0] / cfg.gyro_lsb, np.rint(y[:, 0] / cfg.gyro_lsb), atol=1e-3)


def test_saturation_at_full_scale():
    cfg = ImuConfig(noise=False, bias=False, scale_errors=False)
    imu = Gy521(cfg, seed=0)
    block = np.tile([math.radians(400), -math.radians(300), 0.1, 3 * G0, -5 * G0, 9.81], (5, 1))
    for _ in range(20):
        y, sat = imu.process(block)
    assert sat and imu.saturation_count == 20
    assert y[0] == pytest.approx(32767 * cfg.gyro_lsb) and y[1] == pytest.approx(-32768 * cfg.gyro_lsb)
    assert y[0] == pytest.approx(math.radians(250), rel=1e-3)
    assert y[3] == pytest.approx(32767 * cfg.accel_lsb) and y[4] == pytest.approx(-2 * G0)
    assert y[2] == pytest.approx(0.1, abs=cfg.gyro_lsb)        # other channels unaffected
    y, sat = imu.process(np.tile([0.1, 0, 0, 0, 0, 9.81], (5, 1)))
    for _ in range(20):
        y, sat = imu.process(np.tile([0.1, 0, 0, 0, 0, 9.81], (5, 1)))
    assert not sat
    nosat = Gy521(cfg.with_(saturate=False), seed=0)
    for _ in range(20):
        y, sat = nosat.process(block)
    assert not sat and y[0] == pytest.approx(math.radians(400), abs=cfg.gyro_lsb)


def test_same_seed_bit_identical_imu_stream_different_seed_not():
    def run(seed):
        sim = Simulation("stairs:step_height=0.01", seed=seed)
        tg = sim.standing_targets.copy()
        out = []
        for k in range(150):
            tg[0] = sim.standing_targets[0] + 0.4 * math.sin(k * 0.08)
            r = sim.step(tg)
            out.append(np.concatenate([r.imu.gyro, r.imu.accel]))
        return np.array(out)
    a, b, c = run(5), run(5), run(6)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    sim = Simulation("flat", seed=5)
    first = [sim.step().imu.accel.copy() for _ in range(20)]
    sim.reset(seed=5)
    again = [sim.step().imu.accel.copy() for _ in range(20)]
    assert np.array_equal(np.array(first), np.array(again))


def test_bias_drawn_per_episode_within_bounds():
    cfg = ImuConfig()
    imu = Gy521(cfg, seed=0)
    biases = []
    for _ in range(200):
        imu.reset(rng=imu.rng)
        biases.append(imu.bias.copy())
    biases = np.array(biases)
    assert np.all(np.abs(biases[:, :3]) <= 0.05 * 20 * DEG)
    assert np.all(np.abs(biases[:, 3:5]) <= 0.05 * 0.05 * G0) and np.all(np.abs(biases[:, 5]) <= 0.05 * 0.08 * G0)
    assert biases.std(0).min() > 0
    raw = Gy521(cfg.with_(calibrated=False), seed=0)
    assert np.abs(raw.bias[:3]).max() > 0.05 * 20 * DEG         # the uncalibrated draw is wider


# ---------------------------------------------------------------------------------------------
# DLPF frequency response. The model's filter is the datasheet's DLPF_CFG 3 (~44 Hz bandwidth)
# taken as a 2nd-order Butterworth with its -3 dB point at the configured bandwidth, discretised
# at the 500 Hz physics rate by the bilinear transform prewarped at that bandwidth (docs/simulation.md).
# For such a filter the bilinear map is exact on the unit circle: H(e^jw) = H_a(j tan(w/2) / tan(wc/2))
# with H_a(jx) = 1 / (1 - x^2 + j sqrt(2) x), the analog Butterworth normalised to its cut-off.

PHYSICS_HZ = 500.0


def _butterworth2_closed_form(f, fc, fs=PHYSICS_HZ):
    x = math.tan(math.pi * f / fs) / math.tan(math.pi * fc / fs)
    return 1.0 / complex(1.0 - x * x, math.sqrt(2.0) * x)


def _measured_gain(imu, f, amplitude, offset, seconds=3.0, settle=0.5):
    """Feed sin(2 pi f t) at the physics rate (one control period of `imu.n` samples per call) and fit
    a sinusoid of that frequency to the decimated output: complex gain per channel (output / input,
    with the output sample taken at the physics instant it belongs to, the last of its period)."""
    dt, n = imu.dt, imu.n
    periods = int(round(seconds / (dt * n)))
    t = np.arange(periods * n) * dt
    truth = offset + amplitude * np.sin(2 * math.pi * f * t)[:, None]
    y = np.array([imu.process(truth[k * n:(k + 1) * n])[0] for k in range(periods)])
    t_out = t[n - 1::n]
    keep = t_out >= settle
    w = 2 * math.pi * f * t_out[keep]
    X = np.column_stack([np.sin(w), np.cos(w), np.ones_like(w)])
    (s, c, _), *_ = np.linalg.lstsq(X, y[keep], rcond=None)
    # A|H| sin(wt + phi) = A|H| cos(phi) sin(wt) + A|H| sin(phi) cos(wt)
    return (s + 1j * c) / amplitude


@pytest.mark.parametrize("fc, f", [(44.0, 2.0), (44.0, 30.0), (44.0, 44.0), (20.0, 20.0)])
def test_dlpf_frequency_response_is_the_bandwidths_butterworth(fc, f):
    """Noise, bias, scale errors, quantisation and saturation off, the DLPF on: a sinusoidal rate
    (and specific force) comes out with the gain and phase of a 2nd-order Butterworth with its
    -3 dB point at the configured bandwidth: ~1 (within 0.2 %, lagging 5 ms) at 2 Hz, 0.91 at
    30 Hz and 1/sqrt(2) (-3 dB, -90 deg) at the 44 Hz of DLPF_CFG 3; the same at 20 Hz with
    dlpf_hz=20. Expected values
    from the closed form, cross-checked against scipy's own Butterworth design (not the model)."""
    from scipy.signal import butter, freqz
    assert ImuConfig().dlpf_hz == 44.0                         # datasheet DLPF_CFG 3: 44 Hz (accel)
    want = _butterworth2_closed_form(f, fc)
    b, a = butter(2, fc, fs=PHYSICS_HZ)                        # bilinear, prewarped at fc
    assert freqz(b, a, worN=[f], fs=PHYSICS_HZ)[1][0] == pytest.approx(want, abs=1e-9)
    if f == fc:
        assert abs(want) == pytest.approx(1 / math.sqrt(2), abs=1e-12)
    if f <= 2.0:
        assert abs(want) == pytest.approx(1.0, abs=2e-3)
    imu = Gy521(ImuConfig.ideal().with_(dlpf=True, dlpf_hz=fc), seed=0)
    amplitude = np.array([1.0, 0.5, 2.0, 4.0, 3.0, 5.0])       # [rad/s] x3, [m/s^2] x3
    offset = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 9.81])         # gravity on z: DC, gain 1
    g = _measured_gain(imu, f, amplitude, offset)
    assert np.abs(g) == pytest.approx(np.full(6, abs(want)), abs=1e-5)     # noise-free: a clean fit
    assert np.angle(g) == pytest.approx(np.full(6, np.angle(want)), abs=1e-5)


def test_dlpf_off_passes_the_sinusoid_unattenuated():
    """The switch: with dlpf=False the 44 Hz sinusoid comes out at gain 1, phase 0 (decimated truth),
    so the attenuation above is the filter's and not the decimation's."""
    imu = Gy521(ImuConfig.ideal(), seed=0)
    g = _measured_gain(imu, 44.0, np.ones(6), np.zeros(6))
    assert np.abs(g) == pytest.approx(np.ones(6), abs=1e-9)
    assert np.angle(g) == pytest.approx(np.zeros(6), abs=1e-9)


# ---------------------------------------------------------------------------------------------
# The per-device sensitivity / cross-axis matrix M (output = M @ truth before bias and noise).
# Datasheet PS-MPU-6000A-00 rev 3.4: gyro sensitivity scale factor tolerance +-3 %, cross-axis
# sensitivity +-2 %; accelerometer initial calibration tolerance +-3 %, cross-axis +-2 %.
SENSITIVITY_TOL, CROSS_AXIS = 0.03, 0.02


def _blocks(M):
    return M[:3, :3], M[3:, 3:]


def _assert_within_datasheet(M):
    for blk in _blocks(M):
        d = np.diag(blk)
        off = blk[~np.eye(3, dtype=bool)]
        assert np.all(np.abs(d - 1.0) <= SENSITIVITY_TOL), d
        assert np.all(np.abs(off) <= CROSS_AXIS), off
    assert not M[:3, 3:].any() and not M[3:, :3].any()        # gyro and accel are separate sensors


def test_scale_cross_axis_matrix_drawn_per_seed_within_datasheet():
    """Every seed draws a device: M's diagonal within 1 +- 3 %, its off-diagonals within +-2 %, and
    never the identity; over 200 seeds the draws fill those bounds (a narrower or zero draw fails);
    different seeds give different devices, the same seed the same device."""
    imu = Gy521(ImuConfig(), seed=0)
    Ms = []
    for seed in range(200):
        imu.reset(seed)
        _assert_within_datasheet(imu.M)
        assert np.abs(imu.M - np.eye(6)).max() > 1e-3, seed
        Ms.append(imu.M.copy())
    Ms = np.array(Ms)
    blocks = np.concatenate([Ms[:, :3, :3], Ms[:, 3:, 3:]], axis=0)
    diag = np.abs(np.diagonal(blocks, axis1=1, axis2=2) - 1.0)
    off = np.abs(blocks[:, ~np.eye(3, dtype=bool)])
    assert diag.max() > 0.9 * SENSITIVITY_TOL and off.max() > 0.9 * CROSS_AXIS
    assert diag.mean() == pytest.approx(SENSITIVITY_TOL / 2, rel=0.1)     # uniform: mean |e| = half the bound
    assert off.mean() == pytest.approx(CROSS_AXIS / 2, rel=0.1)
    flat = Ms.reshape(200, -1)
    assert len({row.tobytes() for row in flat}) == 200                     # all devices differ
    imu.reset(7)
    assert np.array_equal(imu.M, Ms[7])
    assert np.array_equal(Gy521(ImuConfig(), seed=7).M, Ms[7])
    off_cfg = Gy521(ImuConfig(scale_errors=False), seed=7)
    assert np.array_equal(off_cfg.M, np.eye(6))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_output_applies_the_devices_matrix(seed):
    """What the sensor reports is M @ truth: a rate of 1 rad/s about one axis (or 1 m/s^2 along one)
    reads 1 +- 3 % on that axis and up to +-2 % on the other two of the same sensor (noise, bias,
    quantisation and saturation off; the DLPF's DC gain is 1). The columns measured this way are
    the device's M, not the identity."""
    cfg = ImuConfig(noise=False, bias=False, quantise=False, saturate=False)
    imu = Gy521(cfg, seed=seed)
    cols = []
    for j in range(6):
        imu.reset(seed)                         # the same device, the filter restarted at rest
        u = np.zeros(6)
        u[j] = 1.0
        for _ in range(30):                     # 0.3 s of constant input: settled
            y, _ = imu.process(np.tile(u, (imu.n, 1)))
        cols.append(y)
    measured = np.array(cols).T
    _assert_within_datasheet(measured)
    assert np.abs(measured - np.eye(6)).max() > 1e-3
    assert measured == pytest.approx(imu.M, abs=1e-9)
