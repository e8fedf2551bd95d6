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
