"""Env(x) on synthetic signals: known sines are recovered within tolerances derived
from the noise level, the band removes what it should, and the phase convention
matches a closed form."""
import math

import numpy as np
import pytest

from nermo_perception import analyse_window, env_vector, env_vectors, two_sine, wrap_phase

RATE = 100.0


def sines(t, comps, dc=0.0):
    return dc + sum(a * np.sin(2 * np.pi * f * t + p) for a, f, p in comps)


def angle_diff(a, b):
    return float(np.abs(wrap_phase(np.asarray(a) - np.asarray(b))))


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
@pytest.mark.parametrize("n", [100, 160])   # one stride of 1.0 s and 1.6 s
def test_two_sines_dc_and_noise_recovered(seed, n):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / RATE
    df = RATE / n
    k1, k2 = rng.choice(np.arange(1, int(10 / df) + 1), size=2, replace=False)
    a1, a2 = 1.0 + rng.random(), 0.3 + 0.4 * rng.random()    # a1 > a2 always
    p1, p2 = rng.uniform(-np.pi, np.pi, size=2)
    dc, sigma = rng.uniform(-10, 10), 0.05
    x = sines(t, [(a1, k1 * df, p1), (a2, k2 * df, p2)], dc) + rng.normal(0, sigma, n)
    env = env_vector(x, RATE)
    # Tolerances: 5 standard deviations of the estimators under white noise
    # (a bin's amplitude: sigma*sqrt(2/N); its phase: that / A; the mean: sigma/sqrt(N)).
    amp_tol = 5 * sigma * math.sqrt(2 / n)
    assert env[2] == pytest.approx(k1 * df, abs=1e-12) and env[3] == pytest.approx(k2 * df, abs=1e-12)
    assert abs(env[0] - a1) < amp_tol and abs(env[1] - a2) < amp_tol
    assert angle_diff(env[4], p1) < amp_tol / a1 and angle_diff(env[5], p2) < amp_tol / a2
    assert abs(env[6] - dc) < 5 * sigma / math.sqrt(n)
    assert env[0] >= env[1]


def test_phase_convention_closed_form():
    """x = A sin(2 pi f t + phi), t = 0 at the window start, gives back phi for a sweep of phi;
    and cos (= sin(.. + pi/2)), -sin (phi = pi) are where the closed form says."""
    t = np.arange(100) / RATE
    for phi in np.linspace(-np.pi, np.pi, 25)[1:]:
        env = env_vector(0.7 * np.sin(2 * np.pi * 3.0 * t + phi), RATE)
        assert env[2] == 3.0 and env[0] == pytest.approx(0.7, rel=1e-9)
        assert angle_diff(env[4], phi) < 1e-9
        assert -np.pi < env[4] <= np.pi
    assert env_vector(np.cos(2 * np.pi * 2.0 * t), RATE)[4] == pytest.approx(np.pi / 2, abs=1e-9)
    assert env_vector(-np.sin(2 * np.pi * 2.0 * t), RATE)[4] == pytest.approx(np.pi, abs=1e-9)
    # and the model evaluates back to the signal
    x = sines(t, [(1.1, 2.0, 0.4), (0.5, 6.0, -2.5)], 0.25)
    assert np.allclose(two_sine(env_vector(x, RATE), t), x, atol=1e-9)


def test_components_outside_band_removed():
    """A 0.05 Hz drift (20 s window) and strong 20 and 35 Hz vibrations are out of band:
    the filtered o'(t) is the in-band part only, and Env ignores them although larger."""
    n = 2000
    t = np.arange(n) / RATE
    inband = sines(t, [(0.8, 1.5, 0.3), (0.4, 4.0, -1.0)])
    out = sines(t, [(3.0, 0.05, 1.0), (2.0, 20.0, 0.0), (1.5, 35.0, 2.0)])
    w = analyse_window(inband + out + 2.0, RATE)
    assert np.max(np.abs(w.filtered - inband)) < 1e-9
    assert not w.band[w.freqs == 0.05].any() and not w.band[w.freqs > 10].any()
    assert w.env[2] == 1.5 and w.env[3] == 4.0
    assert w.env[0] == pytest.approx(0.8, abs=1e-9) and w.env[1] == pytest.approx(0.4, abs=1e-9)
    # the full Fourier-series reconstruction (eq. sum_fuc) is o'(t) + C
    assert np.allclose(w.reconstruction, w.filtered + w.env[6], atol=1e-9)


def test_frequency_resolution_is_one_over_window():
    t = np.arange(80) / RATE   # 0.8 s window: bins every 1.25 Hz
    env = env_vector(np.sin(2 * np.pi * 3.4 * t), RATE)
    assert env[2] in (2.5, 3.75)   # nearest bins to 3.4 Hz
    assert abs(env[2] - 3.4) <= 1.25 / 2 + 1e-12


@pytest.mark.parametrize("f1,f2", [(1.37, 4.6), (1.6, 3.7), (2.2, 6.7)])
def test_refine_recovers_off_bin_frequencies(f1, f2):
    rng = np.random.default_rng(11)
    t = np.arange(100) / RATE
    x = sines(t, [(1.2, f1, 0.7), (0.5, f2, -2.0)], 0.1) + rng.normal(0, 0.02, t.size)
    plain = env_vector(x, RATE)
    env = env_vector(x, RATE, refine=True)
    assert abs(env[2] - f1) < 0.02 and abs(env[3] - f2) < 0.05
    assert abs(env[0] - 1.2) < 0.03 and abs(env[1] - 0.5) < 0.03
    assert angle_diff(env[4], 0.7) < 0.05 and angle_diff(env[5], -2.0) < 0.15
    assert abs(plain[2] - f1) > 0.05 or abs(plain[3] - f2) > 0.05   # the default is bin-quantised


def test_vectorised_equals_per_channel_and_bad_input_is_named():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(4, 120))
    many = env_vectors(x, RATE)
    for c in range(4):
        assert np.array_equal(many[c], env_vector(x[c], RATE))
    with pytest.raises(ValueError, match="1-D"):
        env_vector(x, RATE)
    with pytest.raises(ValueError, match="rate_hz"):
        env_vector(x[0], 0.0)
    with pytest.raises(ValueError, match="at least 4"):
        env_vector([1.0, 2.0], RATE)
