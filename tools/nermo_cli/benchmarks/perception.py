"""Perception benchmarks: cost of the 4-channel stride state against scipy's curve_fit of the
same two-sine model, and the node's latency from a stride boundary to the published
EnvFeatures (real processes over DDS, and in one process with an executor).

    python -m nermo_cli.benchmarks.perception [--quick]
"""
from __future__ import annotations

import statistics
import subprocess
import sys
import time

import numpy as np

RATE = 100.0
STRIDE_HZ = 1.25


def _pct(values, q):
    v = sorted(values)
    return v[min(len(v) - 1, int(q * len(v)))]


def bench_features(strides: int = 400, fit_strides: int = 40) -> dict:
    from scipy.optimize import curve_fit
    from nermo_perception import CHANNEL_NAMES, stride_features
    from nermo_perception.synthetic import gait_imu
    period = 1.0 / STRIDE_HZ
    t, g, a = gait_imu(strides * period + 2, stride_hz=STRIDE_HZ, seed=1)
    wins = [(t[0] + k * period, t[0] + (k + 1) * period) for k in range(strides)]
    for w in wins[:20]:
        stride_features(t, g, a, *w)       # warm-up
    t0 = time.perf_counter()
    ours = [stride_features(t, g, a, *w) for w in wins]
    us_ours = (time.perf_counter() - t0) / len(wins) * 1e6

    def model(tt, a1, a2, f1, f2, p1, p2, c):
        return c + a1 * np.sin(2 * np.pi * f1 * tt + p1) + a2 * np.sin(2 * np.pi * f2 * tt + p2)

    fails, errs = 0, []
    t0 = time.perf_counter()
    for k, (ws, we) in enumerate(wins[:fit_strides]):
        n = int(round((we - ws) * RATE))
        i0 = int(np.searchsorted(t, ws - 1e-6))
        tt = np.arange(n) / RATE
        for c, x in enumerate((g[i0:i0 + n, 0], g[i0:i0 + n, 1], g[i0:i0 + n, 2], a[i0:i0 + n, 0])):
            # what one would do without the FFT: start at the stride frequency and its 2nd harmonic
            p0 = [x.std() * 1.4, x.std() * 0.7, STRIDE_HZ, 2 * STRIDE_HZ, 0.0, 0.0, x.mean()]
            try:
                p, _ = curve_fit(model, tt, x, p0=p0, maxfev=2000)
                fit = model(tt, *p)
                mine = ours[k].per_channel[CHANNEL_NAMES[c]]
                errs.append(np.sqrt(np.mean((fit - x) ** 2)) - np.sqrt(np.mean((model(tt, *mine) - x) ** 2)))
            except RuntimeError:
                fails += 1
    us_fit = (time.perf_counter() - t0) / fit_strides * 1e6
    return {"us_ours": us_ours, "us_fit": us_fit, "ratio": us_fit / us_ours, "fit_failures": fails,
            "fit_tries": 4 * fit_strides, "rms_gain_fit_minus_ours": float(np.median(errs)) if errs else float("nan"),
            "strides": len(wins)}


DRIVER_SECONDS = 10.0


def _driver(ctx, node_factory=None, seconds=DRIVER_SECONDS, spin_node=None):
    """Publish IMU at 100 Hz (real time) and a StrideEvent every 0.8 s; measure the time from
    publishing a StrideEvent to receiving its EnvFeatures. Returns (latencies ms, diagnostics dict)."""
    import math
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import qos_profile_sensor_data
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import Imu
    import nermo_topics
    from nermo_msgs.msg import EnvFeatures, StrideEvent
    from nermo_perception.synthetic import gait_imu
    node = rclpy.create_node("perception_bench_driver", context=ctx)
    imu_pub = node.create_publisher(Imu, nermo_topics.IMU, qos_profile_sensor_data)
    stride_pub = node.create_publisher(StrideEvent, nermo_topics.STRIDE, 10)
    sent, lat, diag = {}, [], {}

    def on_features(m):
        if m.stride_index in sent:
            lat.append((time.perf_counter() - sent.pop(m.stride_index)) * 1e3)

    def on_diag(m):
        for s in m.status:
            if s.name.startswith("perception_node"):
                diag.update({kv.key: kv.value for kv in s.values})

    node.create_subscription(EnvFeatures, nermo_topics.ENV_FEATURES, on_features, 10)
    node.create_subscription(DiagnosticArray, nermo_topics.DIAGNOSTICS, on_diag, 10)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    if spin_node is not None:
        ex.add_node(spin_node)
    end = time.monotonic() + 15
    while (imu_pub.get_subscription_count() == 0 or stride_pub.get_subscription_count() == 0) and time.monotonic() < end:
        ex.spin_once(timeout_sec=0.05)
    time.sleep(0.5)
    t, g, a = gait_imu(seconds + 2, stride_hz=STRIDE_HZ, seed=2)
    period_n = int(round(RATE / STRIDE_HZ))
    start = time.perf_counter()
    stride = 0
    for i in range(int(seconds * RATE)):
        while time.perf_counter() < start + i / RATE:
            ex.spin_once(timeout_sec=max(0.0, start + i / RATE - time.perf_counter()))
        if i % period_n == 0:
            ev = StrideEvent()
            ev.header.stamp.sec = int(math.floor(t[i]))
            ev.header.stamp.nanosec = int(round((t[i] % 1) * 1e9))
            ev.stride_index = stride
            ev.previous_start = float(t[i - period_n]) if stride else 0.0
            ev.period = 1.0 / STRIDE_HZ
            if stride:
                sent[stride - 1] = time.perf_counter()
            stride_pub.publish(ev)
            stride += 1
        m = Imu()
        m.header.stamp.sec = int(math.floor(t[i]))
        m.header.stamp.nanosec = int(round((t[i] % 1) * 1e9))
        m.header.frame_id = nermo_topics.IMU_FRAME
        m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = (float(v) for v in g[i])
        m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = (float(v) for v in a[i])
        imu_pub.publish(m)
    end = time.monotonic() + 1.5
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.05)
    ex.shutdown()
    node.destroy_node()
    return lat, diag


def bench_node_processes(seconds=DRIVER_SECONDS):
    import rclpy
    proc = subprocess.Popen([sys.executable, "-m", "nermo_perception.perception_node", "--ros-args",
                             "-p", "diagnostics_period:=0.5"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        return _driver(ctx, seconds=seconds)
    finally:
        proc.terminate()
        proc.wait(10)
        ctx.try_shutdown()


def bench_node_in_process(seconds=DRIVER_SECONDS):
    import rclpy
    from nermo_perception.perception_node import PerceptionNode
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = PerceptionNode(context=ctx)
    try:
        lat, _ = _driver(ctx, seconds=seconds, spin_node=node)
        return lat, node.diagnostics_values()
    finally:
        node.destroy_node()
        ctx.try_shutdown()


def _summary(lat):
    if not lat:
        return "no EnvFeatures received"
    return f"median {statistics.median(lat):.3f} ms, p95 {_pct(lat, 0.95):.3f} ms, max {max(lat):.3f} ms (n={len(lat)})"


def run(quick: bool = False) -> int:
    r = bench_features(strides=200 if quick else 400, fit_strides=20 if quick else 40)
    print("perception: 4-channel stride state (gyro x/y/z, accel x), 0.8 s strides at 100 Hz")
    print(f"  stride_features (numpy rfft):      {r['us_ours']:9.1f} us/stride  ({r['strides']} strides)")
    print(f"  scipy.optimize.curve_fit, 4 fits:  {r['us_fit']:9.1f} us/stride  "
          f"({r['fit_failures']}/{r['fit_tries']} fits did not converge)")
    print(f"  ratio curve_fit / ours:            {r['ratio']:9.1f} x")
    print(f"  median (rms residual curve_fit - rms residual ours): {r['rms_gain_fit_minus_ours']:+.4f}"
          " (channel units; < 0: curve_fit fits tighter)")
    seconds = 5.0 if quick else DRIVER_SECONDS
    lat, diag = bench_node_processes(seconds)
    print("perception_node latency, stride boundary -> EnvFeatures (two processes over DDS):")
    print(f"  end to end (driver publishes StrideEvent .. receives EnvFeatures, 2 DDS hops): {_summary(lat)}")
    if "latency_median_ms" in diag:
        print(f"  inside the node (StrideEvent callback .. publish returned): median {diag['latency_median_ms']} ms, "
              f"p95 {diag['latency_p95_ms']} ms, max {diag['latency_max_ms']} ms; "
              f"{diag.get('strides_published')} published, {diag.get('strides_valid')} valid")
    lat2, d2 = bench_node_in_process(seconds)
    print("perception_node latency, one process, one SingleThreadedExecutor:")
    print(f"  end to end: {_summary(lat2)}")
    if "latency_median_ms" in d2:
        print(f"  inside the node: median {d2['latency_median_ms']} ms, p95 {d2['latency_p95_ms']} ms")
    return 0


if __name__ == "__main__":
    from nermo_cli.benchmarks import script_args
    raise SystemExit(run(quick=script_args("perception", __doc__).quick))
