"""decoder_node: the thin ROS shell around nermo_policy.decoder.Decoder.

    subscribes  nermo_topics.ACTION          nermo_msgs/FootPolarAction
    publishes   nermo_topics.SERVO_COMMANDS  sensor_msgs/JointState (position targets by name), 100 Hz
                nermo_topics.STRIDE          nermo_msgs/StrideEvent at every stride boundary
                nermo_topics.DIAGNOSTICS     diagnostic_msgs/DiagnosticArray, 1 Hz
    parameters  start_mode: 'stand' (stand until the first action) | 'open_loop' (walk
                OPEN_LOOP_TROT until actions come); use_sim_time (ticks follow /clock);
                gait: a name of decoder.GAITS, '' (default) = the gait `policy` was trained
                with, else that of `terrain`'s task file (resolve_gait); policy: the run
                directory / .zip / .npz policy_node runs ('' or 'open-loop': none); terrain.
                A gait given that differs from the policy's training gait is warned about.
                A wrong parameter type or value: one line, exit 2.

The 100 Hz tick runs on the node's clock (ROS time; sim time with use_sim_time). A new
action takes effect at the next tick. No action for 2 strides: keeps walking on the last
(diagnostics WARN); for 4: stands (logged once per timeout). Out-of-bound values are
clipped, non-finite actions rejected; both counted, logged once, never fatal.
"""
from __future__ import annotations

import sys

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nermo_msgs.msg import FootPolarAction, StrideEvent
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from sensor_msgs.msg import JointState

import nermo_topics
from nermo_topics.log_once import LogOnce
from nermo_topics.params import param, warn_unknown_parameters
from nermo_topics.shutdown import spin_then_close
from nermo_topics.stamps import to_msg_parts
from nermo_topics.startup import help_asked, init_rclpy
from nermo_policy.decoder import CONTROL_DT, MAX_CATCH_UP_TICKS, Decoder, PolarAction, StrideInfo, ticks_due


def _stamp(t: float) -> Time:
    sec, nanosec = to_msg_parts(t)          # floors and carries into sec (2.99999999999998 s is 3 s)
    return Time(sec=sec, nanosec=nanosec)


def fill_action(msg: FootPolarAction, action: PolarAction, stride_index: int = 0) -> FootPolarAction:
    msg.stride_index = int(stride_index)
    msg.rho = [float(v) for v in action.rho]
    msg.theta = [float(v) for v in action.theta]
    msg.frequency = [float(v) for v in action.frequency]
    return msg


def action_vector(msg: FootPolarAction) -> np.ndarray:
    return np.concatenate([np.asarray(msg.rho, float), np.asarray(msg.theta, float), np.asarray(msg.frequency, float)])


def gait_for_terrain(spec: str) -> str:
    """The footfall pattern of a terrain's task family (what a run without a 'gait' trains with)."""
    from nermo_policy.reward import RewardTask
    from nermo_sim.terrain import parse_terrain
    return RewardTask.for_terrain(parse_terrain(spec).name).gait


def resolve_gait(gait: str, terrain: str, policy: str = "") -> tuple[str, str | None]:
    """(the decoder's gait, the gait `policy` was trained with or None): `gait` if given, else the
    policy's training gait (policy_io.trained_gait, as evaluate and `./nermo up` use), else the
    terrain task's. PolicyFileError (a ValueError) if `policy` names a path that does not exist:
    the gait would silently be the terrain's."""
    from pathlib import Path

    from nermo_policy.policy_io import PolicyFileError, trained_gait
    if policy in ("", "open-loop"):
        trained = None
    elif not Path(policy).exists():
        raise PolicyFileError(f"parameter policy: no policy at {policy!r} (a run directory, .zip or .npz; "
                              "'' or 'open-loop' for none)")
    else:
        trained = trained_gait(policy)
    return gait or trained or gait_for_terrain(terrain), trained


class DecoderNode(Node):
    def __init__(self, **kwargs):
        super().__init__("decoder_node", **kwargs)
        mode = param(self, "start_mode", "stand")
        if mode not in Decoder.START_MODES:
            raise ValueError(f"parameter start_mode must be one of {', '.join(Decoder.START_MODES)}, got {mode!r}")
        given = param(self, "gait", "")
        terrain = param(self, "terrain", "flat")
        policy = param(self, "policy", "")
        self.unknown_parameters = warn_unknown_parameters(self)
        gait, trained = resolve_gait(given, terrain, policy)
        self.decoder = Decoder(start_mode=mode, gait=gait)      # ValueError naming the gaits for an unknown one
        self.gait, self.trained_gait = gait, trained
        if trained is not None and gait != trained:
            self.get_logger().warning(f"gait {gait} differs from the gait {trained} policy {policy} was trained with "
                                      "(its config.yaml): the policy runs a gait it never learned; "
                                      "leave gait '' to use its own")
        self.joint_names = list(self.decoder.joint_names)
        self.pub_servo = self.create_publisher(JointState, nermo_topics.SERVO_COMMANDS, 10)
        self.pub_stride = self.create_publisher(StrideEvent, nermo_topics.STRIDE, 10)
        self.pub_diag = self.create_publisher(DiagnosticArray, nermo_topics.DIAGNOSTICS, 10)
        self.create_subscription(FootPolarAction, nermo_topics.ACTION, self._on_action, 10)
        self.timer = self.create_timer(CONTROL_DT, self._tick)
        self._grid_ns = None           # the tick grid (decoder.ticks_due)
        self.ticks_caught_up = 0        # ticks run in a later callback: the clock came in a burst
        self.clock_gaps = 0             # the clock moved on by more than MAX_CATCH_UP_TICKS at once
        # on the steady clock, as perception's: a node whose /clock never starts still says so
        self.diag_timer = self.create_timer(1.0, self._diagnostics, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._once = LogOnce(self.get_logger())
        why = "given" if given else ("the policy's training gait" if trained else f"the {terrain} task's")
        self.get_logger().info(f"decoder_node: start_mode={mode}, gait={gait} ({why}), {1 / CONTROL_DT:.0f} Hz, "
                               f"action on {nermo_topics.ACTION}, commands on {nermo_topics.SERVO_COMMANDS}")

    def _on_action(self, msg: FootPolarAction) -> None:
        try:
            vec = action_vector(msg)
        except Exception:            # malformed arrays: count as rejected
            vec = np.full(3, np.nan)
        clipped_before = self.decoder.counters.action_values_clipped
        if not self.decoder.submit(vec):
            self._once("rejected",
                       f"rejected an action with non-finite values (counted; further ones silently): {vec.tolist()}")
        elif self.decoder.counters.action_values_clipped > clipped_before:
            self._once("clipped",
                       "clipped an out-of-bounds action into config/action_bounds.yaml (counted; further ones silently)")

    def _tick(self) -> None:
        now_ns = self.get_clock().now().nanoseconds
        n, self._grid_ns, what = ticks_due(self._grid_ns, now_ns)
        if what == "burst":
            self.ticks_caught_up += n - 1
            self._once("burst", f"the clock moved {n} ticks at once: the ticks in between are run now, the "
                                "strides keep their length (counted as ticks_caught_up; further ones silently)",
                       level="info")
        elif what == "gap":
            self.clock_gaps += 1
            self._once("gap", f"the clock moved more than {MAX_CATCH_UP_TICKS} ticks at once (paused? a link "
                              "outage?): one tick is run (counted as clock_gaps; further ones silently)")
        if n == 0:                  # a late callback before ran this one's tick already
            return
        clipped = 0
        for k in range(n - 1, -1, -1):          # the ticks in between first, each at its own time
            r = self._one_tick((now_ns - round(k * CONTROL_DT * 1e9)) * 1e-9)
            clipped += r.clipped_joints
        js = JointState()                       # only the latest targets: the others are past
        js.header.stamp = _stamp(now_ns * 1e-9)
        js.name = self.joint_names
        js.position = r.targets.tolist()
        self.pub_servo.publish(js)
        if clipped:
            self._once("joints", "joint targets clipped to the servo limits (counted; further ones silently)")

    def _one_tick(self, now: float):
        was_standing = self.decoder.standing
        jumps = self.decoder.counters.clock_jumps_back
        r = self.decoder.tick(now)
        if self.decoder.counters.clock_jumps_back > jumps:
            self._once("clock_back", "the clock jumped back in time (a simulation reset?): a new stride starts "
                                     "(counted as clock_jumps_back; further ones silently)", level="info")
        if r.stride is not None:
            self.pub_stride.publish(self._stride_msg(r.stride))
        if self.decoder.timed_out and not was_standing:
            self.get_logger().warning(f"no action for {self.decoder.stand_after_strides} strides: standing "
                                      f"(timeout #{self.decoder.counters.timeouts}); walking resumes with the next action")
        return r

    def _stride_msg(self, s: StrideInfo) -> StrideEvent:
        msg = StrideEvent()
        msg.header.stamp = _stamp(s.start)
        msg.stride_index = int(s.stride_index)
        msg.period = float(s.period)
        msg.previous_start = float(s.previous_start)
        msg.action.header.stamp = msg.header.stamp
        fill_action(msg.action, s.action, s.stride_index)
        return msg

    def _diagnostics(self) -> None:
        c = self.decoder.counters
        st = DiagnosticStatus()
        st.name = "nermo_policy: decoder_node"
        st.hardware_id = "nermo"
        if self._grid_ns is None:
            st.level, st.message = DiagnosticStatus.WARN, ("waiting for the clock: no tick yet"
                                                           + (" (use_sim_time: is /clock published?)"
                                                              if self.get_parameter("use_sim_time").value else ""))
        elif self.decoder.standing and self.decoder.have_action:
            st.level, st.message = DiagnosticStatus.WARN, "standing: action timeout"
        elif self.decoder.stale:
            st.level, st.message = DiagnosticStatus.WARN, "no new action: walking on the last one"
        elif not self.decoder.have_action:
            st.level, st.message = DiagnosticStatus.OK, f"waiting for the first action ({self.decoder.start_mode})"
        else:
            st.level, st.message = DiagnosticStatus.OK, "walking"
        values = {"stride_index": self.decoder.clock.stride_index, "stride_period": self.decoder.clock.period,
                  "strides_without_action": self.decoder.strides_without_action,
                  "actions_received": c.actions_received, "actions_rejected": c.actions_rejected,
                  "action_values_clipped": c.action_values_clipped, "joint_targets_clipped": c.joint_targets_clipped,
                  "timeouts": c.timeouts, "clock_jumps_back": c.clock_jumps_back,
                  "ticks_caught_up": self.ticks_caught_up, "clock_gaps": self.clock_gaps}
        st.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [st]
        self.pub_diag.publish(arr)


def main(args=None) -> int:
    if help_asked(args, "decoder_node", __doc__):
        return 0
    if not init_rclpy(args, "decoder_node"):
        return 2
    try:
        node = DecoderNode()
    except (ValueError, ParameterException) as exc:      # bad parameters: one line, not a traceback
        print(f"decoder_node: error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    return spin_then_close(node)


if __name__ == "__main__":
    sys.exit(main())
