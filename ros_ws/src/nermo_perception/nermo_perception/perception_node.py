"""perception_node: the thin ROS shell around nermo_perception.stride.

Subscribes  nermo_topics.IMU (sensor_msgs/Imu, sensor-data QoS) and nermo_topics.STRIDE
            (nermo_msgs/StrideEvent);
publishes   nermo_topics.ENV_FEATURES (nermo_msgs/EnvFeatures), one per stride, and
            nermo_topics.DIAGNOSTICS (diagnostic_msgs/DiagnosticArray) at 1 Hz.

A StrideEvent announces the stride that STARTS at header.stamp; the one that just ended
ran [previous_start, header.stamp) and has index stride_index - 1: that window is cut
(as soon as the IMU sample at its last grid point is in, or after `pending_timeout`
seconds of wall time) and its features are published with header.stamp = window end.
With fixed_stride_period > 0 the node ignores /gait/stride and cuts consecutive
windows of that length, anchored at the first IMU stamp (for running before the decoder
exists). All times come from message stamps, so use_sim_time needs nothing special;
the pending timeout and the diagnostics run on the steady (wall) clock.
Bad messages are counted and logged once; nothing in a callback can stop the node.
"""
from __future__ import annotations

import math
import statistics
import sys
import time
from collections import Counter, deque

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import Imu

import nermo_topics
from nermo_topics.log_once import LogOnce
from nermo_topics.shutdown import spin_then_close
from nermo_topics.params import checked, warn_unknown_parameters
from nermo_topics.startup import help_asked, init_rclpy
from nermo_msgs.msg import EnvFeatures, StrideEvent
from nermo_perception.messages import fill_env_features
from nermo_perception.stride import DEFAULT_CONFIG, INVALID_REASONS, FeatureConfig, StrideWindower

PARAMETERS = {
    "fixed_stride_period": 0.0,        # [s] > 0: window by this period instead of /gait/stride
    "rate_hz": DEFAULT_CONFIG.rate_hz,
    "band_low_hz": DEFAULT_CONFIG.band[0],
    "band_high_hz": DEFAULT_CONFIG.band[1],
    "min_samples": DEFAULT_CONFIG.min_samples,
    "max_gap_s": DEFAULT_CONFIG.max_gap_s,
    "gyro_full_scale": DEFAULT_CONFIG.gyro_full_scale,      # [rad/s]
    "accel_full_scale": DEFAULT_CONFIG.accel_full_scale,    # [m/s^2]
    "saturation_tolerance": DEFAULT_CONFIG.saturation_tolerance,
    "refine": DEFAULT_CONFIG.refine,
    "buffer_seconds": 10.0,            # IMU history kept
    "pending_timeout": 0.05,           # [s wall] wait this long for the window's last sample
    "diagnostics_period": 1.0,         # [s wall]
}


# numbers are declared with dynamic typing so that `-p rate_hz:=100` works as well as `100.0`;
# _read_parameters checks the type itself and says what was wrong
_NUM = ParameterDescriptor(dynamic_typing=True)
_POSITIVE = ("rate_hz", "buffer_seconds", "diagnostics_period")
MAX_BUFFER_SAMPLES = 1_000_000


def _read_parameters(node) -> dict:
    p = {name: checked(name, node.get_parameter(name).value, default) for name, default in PARAMETERS.items()}
    for name in _POSITIVE:
        if not p[name] > 0:
            raise ValueError(f"parameter {name} must be > 0, got {p[name]!r}")
    if p["buffer_seconds"] * p["rate_hz"] > MAX_BUFFER_SAMPLES:     # the buffer is allocated at start
        raise ValueError(f"parameters buffer_seconds x rate_hz must be <= {MAX_BUFFER_SAMPLES:.0e} IMU samples "
                         f"(a window is one stride, a few seconds), got {p['buffer_seconds']!r} s x {p['rate_hz']!r} Hz")
    if p["pending_timeout"] < 0:
        raise ValueError(f"parameter pending_timeout must be >= 0 s, got {p['pending_timeout']!r}")
    return p


def stamp_to_sec(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


class PerceptionNode(Node):
    def __init__(self, **kwargs):
        super().__init__("perception_node", **kwargs)
        for name, default in PARAMETERS.items():
            self.declare_parameter(name, default, None if isinstance(default, bool) else _NUM)
        p = _read_parameters(self)
        self.unknown_parameters = warn_unknown_parameters(self)
        self.config = FeatureConfig(rate_hz=p["rate_hz"], band=(p["band_low_hz"], p["band_high_hz"]),
                                    min_samples=p["min_samples"], max_gap_s=p["max_gap_s"],
                                    gyro_full_scale=p["gyro_full_scale"], accel_full_scale=p["accel_full_scale"],
                                    saturation_tolerance=p["saturation_tolerance"], refine=p["refine"])
        self.fixed_period = p["fixed_stride_period"]
        if not self.fixed_period >= 0:
            raise ValueError(f"fixed_stride_period must be >= 0 s (0 = use {nermo_topics.STRIDE}); got {self.fixed_period}")
        self.pending_timeout = float(p["pending_timeout"])
        self.buffer_seconds = float(p["buffer_seconds"])
        capacity = max(64, int(p["buffer_seconds"] * self.config.rate_hz))
        self.windower = StrideWindower(capacity=capacity, config=self.config)
        self.frame_id = nermo_topics.IMU_FRAME
        self.counts = Counter()
        self.latencies_ms = deque(maxlen=1000)
        self._log_once = LogOnce(self.get_logger())
        self._pending = deque()        # (stride index, t_start, t_end, perf_counter at the event)
        self._fixed_anchor = None
        self._fixed_k = 0
        self._resets_seen = 0

        self.pub = self.create_publisher(EnvFeatures, nermo_topics.ENV_FEATURES, 10)
        self.diag_pub = self.create_publisher(DiagnosticArray, nermo_topics.DIAGNOSTICS, 10)
        imu_qos = QoSProfile(depth=100, reliability=qos_profile_sensor_data.reliability,
                             durability=qos_profile_sensor_data.durability, history=qos_profile_sensor_data.history)
        # the callbacks, each wrapped so that an exception is counted, logged once and survived
        self.on_imu = self._guard(self._handle_imu, "imu")
        self.on_stride = self._guard(self._handle_stride, "stride")
        self.create_subscription(Imu, nermo_topics.IMU, self.on_imu, imu_qos)
        self.create_subscription(StrideEvent, nermo_topics.STRIDE, self.on_stride, 10)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.01, self._guard(self._process_pending, "timer"), clock=steady)
        self.create_timer(p["diagnostics_period"], self._guard(self.publish_diagnostics, "diagnostics"),
                          clock=steady)
        mode = (f"fixed stride period {self.fixed_period} s" if self.fixed_period > 0
                else f"windows from {nermo_topics.STRIDE}")
        self.get_logger().info(f"perception_node: {nermo_topics.IMU} -> {nermo_topics.ENV_FEATURES}, {mode}")

    # -- robustness -------------------------------------------------------------------
    def _guard(self, fn, what):
        def wrapped(*args):
            try:
                fn(*args)
            except Exception as exc:  # a bad message must never stop the node
                self.counts[f"rejected_{what}"] += 1
                self._log_once(f"error:{what}:{type(exc).__name__}",
                               f"{what} callback failed ({type(exc).__name__}: {exc}); counted and ignored")
        return wrapped

    # -- callbacks --------------------------------------------------------------------
    def _handle_imu(self, msg: Imu) -> None:
        t = stamp_to_sec(msg.header.stamp)
        g = (msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z)
        a = (msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z)
        if not all(math.isfinite(v) for v in g + a):
            self.counts["non_finite_samples"] += 1   # kept: its window is flagged non_finite
        self.windower.push(t, g, a)
        self.counts["samples"] += 1
        if msg.header.frame_id:
            self.frame_id = msg.header.frame_id
        if self.windower.counts["resets"] != self._resets_seen:   # time jumped back: a sim reset
            self._resets_seen = self.windower.counts["resets"]
            self._fixed_anchor = None
            self._pending.clear()
            self._log_once("reset", "IMU stamps jumped back in time (simulation reset?): buffer cleared")
        if self.fixed_period > 0:
            self._fixed_windows()
        elif self._pending:
            self._process_pending()

    def _handle_stride(self, msg: StrideEvent) -> None:
        received = time.perf_counter()
        if self.fixed_period > 0:
            self.counts["strides_ignored_fixed_period"] += 1
            return
        if msg.stride_index == 0:
            self.counts["strides_first"] += 1   # nothing ended yet
            return
        t_end = stamp_to_sec(msg.header.stamp)
        self._pending.append((msg.stride_index - 1, float(msg.previous_start), t_end, received))
        self._process_pending()

    # -- windows ----------------------------------------------------------------------
    def _process_pending(self) -> None:
        now = time.perf_counter()
        while self._pending:
            index, t0, t1, received = self._pending[0]
            if not (self.windower.ready(t0, t1) or now - received > self.pending_timeout):
                break
            self._pending.popleft()
            if not self.windower.ready(t0, t1):
                self.counts["windows_timed_out"] += 1
            self._publish(index, t0, t1, received)

    def _fixed_windows(self) -> None:
        if self._fixed_anchor is None:
            self._fixed_anchor = self.windower.oldest_stamp
            self._fixed_k = 0
        while True:
            t0 = self._fixed_anchor + self._fixed_k * self.fixed_period
            t1 = t0 + self.fixed_period
            if not self.windower.ready(t0, t1):
                return
            nxt = self.windower.first_stamp_from(t0)
            if math.isfinite(nxt) and nxt - t0 > self.buffer_seconds:
                # a stamp far ahead (a sender on another clock): every window up to it is empty, and
                # cutting each would block the executor (one stray stamp in 2026 -> ~10^9 windows)
                k = int((nxt - self._fixed_anchor) // self.fixed_period)
                self.counts["fixed_windows_skipped"] += k - self._fixed_k
                self._log_once("fixed_skip", f"IMU stamp {nxt:.3f} s lies {nxt - t0:.1f} s after the window at "
                               f"{t0:.3f} s: skipped {k - self._fixed_k} empty windows (fixed_windows_skipped on "
                               "/diagnostics)")
                self._fixed_k = k
                continue
            self._publish(self._fixed_k, t0, t1, time.perf_counter())
            self._fixed_k += 1

    def _publish(self, index, t0, t1, received) -> None:
        features = self.windower.window(t0, t1)
        msg = fill_env_features(EnvFeatures(), features, index, self.frame_id)
        self.pub.publish(msg)
        self.latencies_ms.append((time.perf_counter() - received) * 1e3)
        self.counts["strides_published"] += 1
        if features.valid:
            self.counts["strides_valid"] += 1
        else:
            self.counts[f"invalid_{features.reason}"] += 1
            self._log_once(f"invalid:{features.reason}",
                           f"stride {index} [{t0:.3f}, {t1:.3f}) s invalid: {features.reason} (published flagged; "
                           "further ones only counted)")

    # -- diagnostics ------------------------------------------------------------------
    def diagnostics_values(self) -> dict:
        values = {k: self.counts.get(k, 0) for k in ("samples", "strides_published", "strides_valid",
                                                     "non_finite_samples", "windows_timed_out", "strides_first",
                                                     "strides_ignored_fixed_period", "fixed_windows_skipped")}
        for reason in INVALID_REASONS:
            values[f"invalid_{reason}"] = self.counts.get(f"invalid_{reason}", 0)
        values["rejected_messages"] = sum(v for k, v in self.counts.items() if k.startswith("rejected_"))
        for k in ("out_of_order", "duplicate", "resets", "dropped_old"):
            values[f"imu_{k}"] = self.windower.counts[k]
        values["buffer_samples"] = len(self.windower)
        lat = sorted(self.latencies_ms)
        if lat:
            values["latency_median_ms"] = round(statistics.median(lat), 4)
            values["latency_p95_ms"] = round(lat[min(len(lat) - 1, int(0.95 * len(lat)))], 4)
            values["latency_max_ms"] = round(lat[-1], 4)
        return values

    def publish_diagnostics(self) -> None:
        values = self.diagnostics_values()
        status = DiagnosticStatus()
        status.name = "perception_node: stride features"
        status.hardware_id = self.frame_id
        invalid = sum(values[f"invalid_{r}"] for r in INVALID_REASONS)
        if values["samples"] == 0:
            status.level, status.message = DiagnosticStatus.WARN, f"no IMU samples on {nermo_topics.IMU}"
        elif invalid or values["rejected_messages"]:
            status.level = DiagnosticStatus.WARN
            status.message = f"{invalid} invalid windows, {values['rejected_messages']} rejected messages"
        else:
            status.level, status.message = DiagnosticStatus.OK, f"{values['strides_published']} strides"
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [status]
        self.diag_pub.publish(arr)


def main(args=None) -> int:
    if help_asked(args, "perception_node", __doc__, PARAMETERS):
        return 0
    if not init_rclpy(args, "perception_node"):
        return 2
    try:
        node = PerceptionNode()
    except (ValueError, ParameterException) as exc:   # bad parameters: one line, not a traceback
        print(f"perception_node: error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    return spin_then_close(node)        # as every node (an error while spinning is not a bad parameter)


if __name__ == "__main__":
    raise SystemExit(main())
