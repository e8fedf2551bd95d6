"""Stride windows from timestamps: the 28-vector, robustness to dropped and late
samples, invalid windows flagged with their reason, and the windower buffer."""
import math

import numpy as np
import pytest

from nermo_perception import (CHANNEL_NAMES, STATE_SIZE, FeatureConfig, StrideWindower, env_vector,
                              stride_features)
from nermo_perception.stride import ACCEL_FULL_SCALE, GYRO_FULL_SCALE

RATE = 100.0


def imu_stream(seconds=6.0, seed=0, noise=0.01, t0=100.0):
    """Smooth gait-like IMU signals (harmonics of a 1 Hz stride) on the 100 Hz grid."""
    rng = np.random.default_rng(seed)
    n = int(seconds * RATE)
    t = t0 + np.arange(n) / RATE
    w = 2 * np.pi * (t - t0)
    gyro = np.stack([0.6 * np.sin(w + 0.3) + 0.2 * np.sin(2 * w),
                     0.4 * np.sin(2 * w - 1.0) + 0.1 * np.sin(3 * w),
                     0.2 * np.sin(w + 2.0) + 0.08 * np.sin(3 * w) + 0.05],
                    axis=1) + rng.normal(0, noise, (n, 3))
    accel = np.stack([1.5 * np.sin(2 * w + 0.5) + 0.4 * np.sin(w) - 0.8, 0.3 * np.sin(w), 9.81 + 1.0 * np.sin(2 * w)],
                     axis=1) + rng.normal(0, noise, (n, 3))
    return t, gyro, accel


def test_state_order_and_values_match_env_vector():
    t, g, a = imu_stream()
    f = stride_features(t, g, a, 102.0, 103.0)
    assert f.valid and f.reason == "" and f.sample_count == 100 and f.vector.shape == (STATE_SIZE,)
    sel = (t >= 102.0 - 1e-9) & (t < 103.0 - 1e-9)
    columns = {"gyro_x": g[sel, 0], "gyro_y": g[sel, 1], "gyro_z": g[sel, 2], "accel_x": a[sel, 0]}
    for i, name in enumerate(CHANNEL_NAMES):
        expected = env_vector(columns[name], RATE)
        assert np.allclose(f.vector[7 * i:7 * i + 7], expected, atol=1e-12)
        assert np.array_equal(f.per_channel[name], f.vector[7 * i:7 * i + 7])
    assert CHANNEL_NAMES == ("gyro_x", "gyro_y", "gyro_z", "accel_x")
    assert f.per_channel["accel_x"][6] == pytest.approx(-0.8, abs=0.01)   # C = DC
    assert np.isfinite(f.vector.astype(np.float32)).all()     # fits the message's float32 fields


@pytest.mark.parametrize("drop", [[37], [10, 11], [0], [99], [20, 55, 80]])
def test_dropped_samples_give_same_features(drop):
    t, g, a = imu_stream(noise=0.0)
    full = stride_features(t, g, a, 102.0, 103.0)
    idx = np.arange(t.size)
    keep = ~np.isin(idx, np.array(drop) + 200)
    part = stride_features(t[keep], g[keep], a[keep], 102.0, 103.0)
    assert part.valid and part.sample_count == 100 - len(drop)
    diff = np.abs(part.vector - full.vector)
    # Tolerance: linear interpolation of these smooth signals errs by at most
    # h^2/8 * max|x''| ~ 0.01 per missing sample (max|x''| ~ 40 rad/s^3 here, h = 10 ms);
    # spread over 100 bins that moves amplitudes/offsets by < 2e-3 per dropped sample.
    amps = np.r_[0:2, 6, 7:9, 13, 14:16, 20, 21:23, 27]
    assert np.max(diff[amps]) < 2e-3 * len(drop)
    freqs = np.r_[2:4, 9:11, 16:18, 23:25]
    assert np.array_equal(part.vector[freqs], full.vector[freqs])
    phases = np.r_[4:6, 11:13, 18:20, 25:27]
    assert np.max(np.abs(np.angle(np.exp(1j * (part.vector[phases] - full.vector[phases]))))) < 0.02 * len(drop)


def test_late_out_of_order_samples_and_windower_match_batch():
    t, g, a = imu_stream(noise=0.01)
    order = np.arange(t.size)
    order[[250, 251]] = order[[251, 250]]        # one sample arrives late
    order[[400, 403]] = order[[403, 400]]        # 403 early: 401, 402 and 400 arrive after it
    w = StrideWindower(capacity=800)
    for i in order:
        w.push(t[i], g[i], a[i])
    assert w.counts["out_of_order"] == 4
    batch = stride_features(t, g, a, 102.0, 103.0)
    assert np.array_equal(w.window(102.0, 103.0).vector, batch.vector)
    assert np.array_equal(stride_features(t[order], g[order], a[order], 102.0, 103.0).vector, batch.vector)


def test_window_off_the_sample_grid_keeps_phase_reference():
    """Stride boundaries 4 ms after an IMU sample: phases refer to t_start, not to the first sample."""
    t, g, a = imu_stream(noise=0.0)
    f = stride_features(t, g, a, 102.004, 103.004)
    assert f.valid
    # gyro_x = 0.6 sin(w + 0.3) + ..., seen from t_start = 102.004: phase 0.3 + 2 pi * 0.004
    assert f.per_channel["gyro_x"][4] == pytest.approx(0.3 + 2 * np.pi * 0.004, abs=3e-3)


def test_invalid_windows_are_flagged_never_raised():
    t, g, a = imu_stream()
    cases = {}
    cases["too_short"] = stride_features(t, g, a, 102.0, 102.1)
    cases["bad_window"] = stride_features(t, g, a, 103.0, 102.0)
    cases["bad_window_nan"] = stride_features(t, g, a, math.nan, 102.0)
    cases["bad_window_overflow"] = stride_features(t, g, a, -1.7e308, 102.0)   # span * rate = inf
    cases["no_samples"] = stride_features(t, g, a, 500.0, 501.0)
    keep = (t < 102.3) | (t > 102.34)                       # 4 consecutive samples missing
    cases["gap"] = stride_features(t[keep], g[keep], a[keep], 102.0, 103.0)
    g2 = g.copy()
    g2[250, 1] = np.nan
    cases["non_finite"] = stride_features(t, g2, a, 102.0, 103.0)
    a2 = a.copy()
    a2[260, 0] = np.inf
    cases["non_finite_inf"] = stride_features(t, g, a2, 102.0, 103.0)
    g3 = g.copy()
    g3[270, 2] = -GYRO_FULL_SCALE
    cases["saturated"] = stride_features(t, g3, a, 102.0, 103.0)
    a3 = a.copy()
    a3[270, 0] = ACCEL_FULL_SCALE * 0.999
    cases["saturated_accel"] = stride_features(t, g, a3, 102.0, 103.0)
    for name, f in cases.items():
        assert not f.valid, name
        assert f.reason == name.replace("_inf", "").replace("_accel", "").replace("_nan", "").replace("_overflow", ""), (
            name, f.reason)
        assert not f.vector.any() and f.vector.shape == (28,)
    # a clipped vertical accelerometer (not in the state) does not invalidate it
    a4 = a.copy()
    a4[270, 2] = ACCEL_FULL_SCALE
    assert stride_features(t, g, a4, 102.0, 103.0).valid
    # the gap limit and the thresholds are parameters
    assert stride_features(t[keep], g[keep], a[keep], 102.0, 103.0, config=FeatureConfig(max_gap_s=0.06)).valid
    assert stride_features(t, g3, a, 102.0, 103.0, config=FeatureConfig(gyro_full_scale=2 * GYRO_FULL_SCALE)).valid
    # two dropped samples are filled (the documented limit is 2 at 100 Hz)
    keep2 = ~np.isin(np.arange(t.size), [230, 231])
    assert stride_features(t[keep2], g[keep2], a[keep2], 102.0, 103.0).valid


def test_malformed_arrays_and_config_are_named():
    t, g, a = imu_stream()
    with pytest.raises(ValueError, match="gyro \\(N, 3\\)"):
        stride_features(t, g[:, :2], a, 102.0, 103.0)
    with pytest.raises(ValueError, match="max_gap_s"):
        FeatureConfig(max_gap_s=0)


def test_windower_is_bounded_handles_duplicates_and_resets():
    t, g, a = imu_stream(seconds=10.0)
    w = StrideWindower(capacity=300)
    for i in range(t.size):
        w.push(t[i], g[i], a[i])
    assert len(w) == 300 and w.oldest_stamp == pytest.approx(t[-300])
    assert np.all(np.diff(w.arrays()[0]) > 0)
    w.push(t[-5], g[-5] * 0 + 1.0, a[-5])          # same stamp again: replaces
    assert w.counts["duplicate"] == 1 and len(w) == 300 and w.arrays()[1][-5, 0] == 1.0
    assert w.ready(t[-100], t[-1] + 0.01) and not w.ready(t[-1], t[-1] + 1.0)
    # a window that cannot be cut is ready at once (flagged bad_window), never an exception
    assert w.ready(math.nan, t[-1]) and w.ready(-1.7e308, t[-1]) and w.ready(t[-1], math.inf)
    w.push(t[0], g[0], a[0])                        # 10 s back: a sim reset
    assert w.counts["resets"] == 1 and len(w) == 1
    w.push(5.0, (0, 0, GYRO_FULL_SCALE), (0, 0, 9.8))
    assert w.arrays()[3][-1]                        # flagged saturated on push
    with pytest.raises(ValueError, match="finite"):
        w.push(math.nan, g[0], a[0])


def test_samples_outside_the_window_do_not_decide_it_so_the_env_and_the_node_agree():
    """The env passes a stride's own samples [t_start, t_end); the node's windower holds its
    neighbours too. A clipped or NaN sample just outside the window, or drops just before it,
    must not make the node's window invalid where the env's is valid (before: 'saturated',
    'non_finite' and 'gap' from samples that are not the window's)."""
    t, g, a = imu_stream(noise=0.01)
    t0, t1 = 102.0, 103.0

    def own(t, g, a):
        k = (t >= t0 - 0.0025) & (t < t1 - 0.0025)
        return stride_features(t[k], g[k], a[k], t0, t1)

    def windower(t, g, a):
        w = StrideWindower(capacity=800)
        for i in range(t.size):
            w.push(t[i], g[i], a[i])
        return w.window(t0, t1)
    clean = own(t, g, a)
    assert clean.valid and windower(t, g, a).valid
    assert np.allclose(windower(t, g, a).vector, clean.vector, rtol=0, atol=1e-9)
    before, after = int(round((t0 - t[0]) * RATE)) - 1, int(round((t1 - t[0]) * RATE))   # 101.99 and 103.00
    for k, value, reason in ((before, np.nan, "non_finite"), (before, 5.0, "saturated"),
                             (after, np.inf, "non_finite"), (after, -5.0, "saturated")):
        g2 = g.copy()
        g2[k, 0] = value
        assert own(t, g2, a).valid
        for f in (stride_features(t, g2, a, t0, t1), windower(t, g2, a)):
            assert f.valid, (k, value, f.reason)
            assert np.allclose(f.vector, clean.vector, rtol=0, atol=1e-9)   # the bad neighbour is not interpolated
        g2[k + (1 if k == before else -1), 0] = value                      # the same in the window's own edge sample
        assert stride_features(t, g2, a, t0, t1).reason == reason == own(t, g2, a).reason
    keep = np.ones(t.size, bool)
    keep[[before - 1, before, before + 1]] = False                           # 101.98, 101.99, 102.00 dropped
    ref = own(t[keep], g[keep], a[keep])
    assert ref.valid                                                         # 10 ms from t_start to 102.01
    assert stride_features(t[keep], g[keep], a[keep], t0, t1).valid and windower(t[keep], g[keep], a[keep]).valid
    keep[before + 2] = False                                                 # and 102.01: 20 ms, still filled
    keep[before + 3] = False                                                 # and 102.02: 30 ms
    keep[before + 4] = False                                                 # and 102.03: 40 ms > max_gap_s
    assert own(t[keep], g[keep], a[keep]).reason == "gap" == stride_features(t[keep], g[keep], a[keep], t0, t1).reason
