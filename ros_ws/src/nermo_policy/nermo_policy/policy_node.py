"""policy_node: the thin ROS shell around a loaded policy (nermo_policy.policy_io).

    subscribes  nermo_topics.ENV_FEATURES  nermo_msgs/EnvFeatures (one per stride)
    publishes   nermo_topics.ACTION        nermo_msgs/FootPolarAction, physical units, for stride_index + 1
                nermo_topics.DIAGNOSTICS   diagnostic_msgs/DiagnosticArray, 1 Hz
    parameters  policy: run directory | model .zip | exported .npz | 'open-loop' (default)
                deterministic: true (the only mode of the loaded policies: the Gaussian's mean;
                                false is refused with a clear error rather than ignored)
                mode: 'run' (default) | 'train' (not implemented yet: refused with a clear error)

Observation = the 28-number Env vector of the message (nermo_perception.features_from_msg,
the same channel/field order the env uses, non-finite values -> 0 as in the env) + the
previous normalised action (standing before the first one, as after env.reset()), i.e.
exactly NermoTerrainEnv's observation. An invalid features message (valid=false, wrong
or non-finite numbers) is counted and answered with the previous action again.

Start:  ./nermo run nermo_policy policy_node --ros-args -p policy:=policies/ramp10
"""
from __future__ import annotations

import sys
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nermo_msgs.msg import EnvFeatures, FootPolarAction
from rclpy.node import Node

import nermo_topics
from nermo_perception import features_from_msg
from nermo_policy.decoder import STAND, ActionBounds, PolarAction
from nermo_policy.policy_io import FEATURE_SIZE, PolicyFileError, load_policy

MODES = ("run", "train")


def observation(features: np.ndarray, prev_action: np.ndarray) -> np.ndarray:
    """The env's observation from a 28-vector and the previous normalised action."""
    v = np.nan_to_num(np.asarray(features, dtype=np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    return np.concatenate([v, prev_action]).astype(np.float32)


class PolicyCore:
    """ROS-free: features message -> (physical action vector, normalised action, was_valid)."""

    def __init__(self, policy, bounds: ActionBounds | None = None):
        self.policy = policy
        self.bounds = bounds or ActionBounds.load()
        self.prev_action = self.bounds.to_normalised(STAND.as_vector()).astype(np.float32)
        self.last_physical = self.bounds.to_physical(self.prev_action)
        self.have_action = False
        self.counts = {"features_received": 0, "features_invalid": 0, "actions_published": 0, "policy_errors": 0}

    def step(self, msg) -> tuple[np.ndarray, bool]:
        self.counts["features_received"] += 1
        try:
            feats = np.asarray(features_from_msg(msg), dtype=np.float64)
            ok = bool(msg.valid) and feats.shape == (FEATURE_SIZE,) and bool(np.all(np.isfinite(feats)))
        except Exception:
            ok = False
        if not ok:
            self.counts["features_invalid"] += 1
            return self.last_physical, False
        try:
            a = np.clip(np.asarray(self.policy.act(observation(feats, self.prev_action)), dtype=np.float32), -1, 1)
            if a.shape != (12,) or not np.all(np.isfinite(a)):
                raise ValueError(f"policy returned {a!r}")
        except Exception:
            self.counts["policy_errors"] += 1
            return self.last_physical, False
        self.prev_action = a
        self.last_physical = self.bounds.to_physical(a)
        self.have_action = True
        return self.last_physical, True


class PolicyNode(Node):
    def __init__(self, **kwargs):
        super().__init__("policy_node", **kwargs)
        self.declare_parameter("policy", "open-loop")
        self.declare_parameter("deterministic", True)
        self.declare_parameter("mode", "run")
        mode = str(self.get_parameter("mode").value)
        if mode not in MODES:
            raise ValueError(f"parameter mode must be one of {', '.join(MODES)}, got {mode!r}")
        if mode == "train":
            raise ValueError("mode:=train (online learning through the topics) is not implemented yet; "
                             "train in-process with ./nermo train")
        if not bool(self.get_parameter("deterministic").value):
            raise ValueError("deterministic:=false is not supported: loaded policies act with the Gaussian's mean")
        path = str(self.get_parameter("policy").value)
        self.core = PolicyCore(load_policy(path))           # PolicyFileError (a ValueError) on a bad file
        self.pub = self.create_publisher(FootPolarAction, nermo_topics.ACTION, 10)
        self.pub_diag = self.create_publisher(DiagnosticArray, nermo_topics.DIAGNOSTICS, 10)
        self.create_subscription(EnvFeatures, nermo_topics.ENV_FEATURES, self._on_features, 10)
        self.create_timer(1.0, self._diagnostics)
        self._latency = []
        self._max_latency = 0.0
        self._warned = set()
        self.get_logger().info(f"policy_node: {self.core.policy.describe()}; features on {nermo_topics.ENV_FEATURES}, "
                               f"actions on {nermo_topics.ACTION}")

    def _once(self, key, text):
        if key not in self._warned:
            self._warned.add(key)
            self.get_logger().warn(text)

    def _on_features(self, msg: EnvFeatures) -> None:
        t0 = time.perf_counter()
        try:
            physical, ok = self.core.step(msg)
            if not ok:
                self._once("invalid", f"invalid features for stride {getattr(msg, 'stride_index', '?')} "
                           f"({getattr(msg, 'invalid_reason', '') or 'non-finite/malformed'}): re-sent the previous "
                           "action (counted; further ones silently)")
            out = FootPolarAction()
            out.header.stamp = self.get_clock().now().to_msg()
            out.stride_index = (int(msg.stride_index) + 1) & 0xFFFFFFFF
            pa = PolarAction.from_vector(physical)
            out.rho = [float(v) for v in pa.rho]
            out.theta = [float(v) for v in pa.theta]
            out.frequency = [float(v) for v in pa.frequency]
            self.pub.publish(out)
            self.core.counts["actions_published"] += 1
        except Exception as exc:      # never die on a message
            self.core.counts["policy_errors"] += 1
            self._once("error", f"failed to answer a features message: {type(exc).__name__}: {exc} (counted)")
            return
        dt = (time.perf_counter() - t0) * 1e3
        self._latency.append(dt)
        self._max_latency = max(self._max_latency, dt)

    def diagnostics_values(self) -> dict:
        lat = self._latency[-100:]
        vals = dict(self.core.counts)
        vals.update({"policy": self.core.policy.describe(),
                     "latency_ms_mean": f"{np.mean(lat):.3f}" if lat else "nan",
                     "latency_ms_max": f"{self._max_latency:.3f}"})
        return vals

    def _diagnostics(self) -> None:
        st = DiagnosticStatus()
        st.name = "nermo_policy: policy_node"
        st.hardware_id = "nermo"
        c = self.core.counts
        if c["features_invalid"] or c["policy_errors"]:
            st.level, st.message = DiagnosticStatus.WARN, "invalid features or policy errors seen (previous action re-sent)"
        elif not c["features_received"]:
            st.level, st.message = DiagnosticStatus.OK, "waiting for the first features"
        else:
            st.level, st.message = DiagnosticStatus.OK, "acting"
        st.values = [KeyValue(key=k, value=str(v)) for k, v in self.diagnostics_values().items()]
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [st]
        self.pub_diag.publish(arr)


def main(args=None) -> int:
    rclpy.init(args=args)
    try:
        node = PolicyNode()
    except (ValueError, PolicyFileError) as exc:
        print(f"policy_node: error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
