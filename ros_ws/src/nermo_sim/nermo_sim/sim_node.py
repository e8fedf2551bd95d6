"""sim_node: the MuJoCo NeRmo as a ROS 2 node (a thin shell around nermo_sim.Simulation).

Publishes /clock (every 10 ms control tick), /imu/data_raw (sensor_msgs/Imu, 100 Hz,
REP 145), /joint_states, /odom/ground_truth (100 Hz) and /diagnostics (1 Hz of sim
time); subscribes /servo_commands (JointState position targets by name); serves
/sim/reset (nermo_msgs/srv/ResetSimulation).

Parameters: terrain (spec string), seed (int), start_mode (center | random | fixed),
start_x, start_y, start_yaw (fixed start), real_time_factor (1.0 real time, >1 faster,
0 = as fast as possible), duration (simulated seconds, 0 = run until stopped),
wait_for_subscribers (start the clock only once every output topic has a subscriber),
wait_for_nodes (names of nodes that must be among the subscribers of the outputs, e.g.
[perception_node]); with either, every subscription the ROS graph shows on the outputs must
also be matched by this node's publishers (nermo_sim.start_gate); wait_timeout (seconds to
wait, then start anyway with a warning; default 30), imu_ideal (switch every GY-521 error off),
lockstep (false; true: step one control period per accepted /servo_commands message stamped
at or after the tick just published (decoder_node stamps each with its tick) instead of pacing
by real_time_factor, so the stack runs as fast as its decoder answers and no tick goes by
without its command, as robot_emulator --lockstep; after lockstep_timeout seconds of wall time
without one (default 0.1) it steps anyway and counts a lockstep_timeout).
"""
from __future__ import annotations

import signal
import sys
import threading
import time

import mujoco
import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

import nermo_topics as topics
from nermo_topics.log_once import LogOnce
from nermo_topics.params import checked, checked_names, param, warn_unknown_parameters
from nermo_topics.stamps import to_msg_parts, to_nanoseconds
from nermo_topics.startup import help_asked, init_rclpy
from nermo_msgs.srv import ResetSimulation
from nermo_sim.commands import command_problem
from nermo_sim.imu import ImuConfig
from nermo_sim.simulation import Simulation
from nermo_sim.start_gate import StartGate, parse_node_names
from nermo_sim.terrain import Terrain, TerrainSpecError, parse_terrain

_ANY = ParameterDescriptor(dynamic_typing=True)   # types are checked by nermo_topics.params, in one line
START_MODES = ("center", "random", "fixed")
START_POSE = (("start_x", "m"), ("start_y", "m"), ("start_yaw", "rad"))     # the fixed start's parameters
DIAG_STEPS = int(round(1.0 / Simulation.CONTROL_DT))      # /diagnostics at 1 Hz of sim time
TICK_NS = int(round(Simulation.CONTROL_DT * 1e9))
HALF_TICK_NS = TICK_NS // 2                               # lockstep: an answer's stamp may round below the tick's


def stamp_of(t: float) -> Time:
    sec, nanosec = to_msg_parts(t)
    return Time(sec=sec, nanosec=nanosec)


def tick_stamp(t: float) -> Time:
    """The stamp of a sample time on the control grid, exactly: MuJoCo's time is a sum of 2 ms
    steps whose float error reaches 1 ns ~21 s into an episode (21.159999999 s), and
    decoder_node's sim-time timer is due at exact multiples of the tick, so a stamp 1 ns early
    went unanswered in lockstep (a 0.1 s timeout, a tick on old targets). A time more than
    1 us off the grid (not a tick's sample) is stamped as it is."""
    k = round(t * 1e9 / TICK_NS)
    ns = k * TICK_NS
    if abs(ns - t * 1e9) > 1000:
        return stamp_of(t)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


class SimNode(Node):
    def __init__(self, **kw):
        super().__init__("sim_node", **kw)
        try:
            self._read_parameters()
        except ValueError as exc:       # a wrong type or value: one line, exit 2 (main)
            raise SystemExit(f"sim_node: error: {exc}")
        self.unknown_parameters = warn_unknown_parameters(self)
        self.imu_config = ImuConfig.ideal() if self.imu_ideal else ImuConfig()
        self.lock = threading.Lock()
        seed = self.seed
        self.sim = Simulation(self.terrain, seed=seed, imu=self.imu_config)
        try:
            self._reset_episode(seed=seed)
        except ValueError as exc:       # a fixed start outside the terrain's floor
            raise SystemExit(f"sim_node: error: parameters start_x, start_y: {exc}")
        self.names = list(self.sim.joint_names)
        self.index = {n: i for i, n in enumerate(self.names)}

        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.pub_clock = self.create_publisher(Clock, topics.CLOCK, qos)
        self.pub_imu = self.create_publisher(Imu, topics.IMU, qos)
        self.pub_js = self.create_publisher(JointState, topics.JOINT_STATES, qos)
        self.pub_odom = self.create_publisher(Odometry, topics.ODOM_GROUND_TRUTH, qos)
        self.pub_diag = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self.create_subscription(JointState, topics.SERVO_COMMANDS, self.on_command, qos)
        self.create_service(ResetSimulation, topics.RESET_SIMULATION, self.on_reset)

        self.counts = {"commands": 0, "rejected_unknown_name": 0, "rejected_nonfinite": 0,
                       "rejected_malformed": 0, "clamped": 0, "divergences": 0, "resets": 0, "imu_saturated": 0,
                       "lockstep_timeouts": 0, "commands_stale": 0}
        # lockstep: a command stamped at or after the last published tick answers it (the decoder
        # stamps each command with its tick's time, so a late answer to an earlier tick does not count)
        self._command_arrived = threading.Event()
        self._published_ns = -1
        self._answered_ns = -1
        self._log_once = LogOnce(self.get_logger(), " (logged once; see /diagnostics for counts)")
        self._pending_targets: np.ndarray | None = None
        self._pending_reset = None
        self.steps = 0
        self._imu_msg = self._make_imu_msg()
        self._js = JointState(name=self.names)
        self._odom = Odometry()
        self._odom.header.frame_id = topics.ODOM_FRAME
        self._odom.child_frame_id = topics.BASE_FRAME
        self.achieved_rtf = 0.0
        self._R = np.empty(9)
        pace = "lockstep (one tick per /servo_commands)" if self.lockstep else f"real_time_factor {self.rtf:g}"
        self.get_logger().info(f"terrain {self.sim.terrain.spec}, seed {seed}, {pace}"
                               + (f", duration {self.duration:g} s" if self.duration > 0 else ""))

    def _read_parameters(self) -> None:
        """Every parameter declared with dynamic typing and checked by nermo_topics.params (a wrong
        type is one line naming the parameter, not rclpy's traceback); ValueError for a bad one."""
        terrain = param(self, "terrain", "flat")
        try:
            parse_terrain(terrain)
        except TerrainSpecError as exc:
            raise ValueError(f"parameter terrain: {exc}") from None
        self.terrain = terrain
        self.seed = param(self, "seed", 0)
        if self.seed < 0:        # (only /sim/reset gives seed < 0 a meaning: continue the sequence)
            raise ValueError(f"parameter seed must be >= 0 (it seeds the IMU errors and the random start), got {self.seed}")
        self.start_mode = param(self, "start_mode", "center")
        if self.start_mode not in START_MODES:
            raise ValueError(f"parameter start_mode must be one of {', '.join(START_MODES)}, got {self.start_mode!r}")
        for name, _ in START_POSE:
            self.declare_parameter(name, 0.0, _ANY)
        self._fixed_start()             # checked in every start mode: a later reset may switch to fixed
        self.rtf = param(self, "real_time_factor", 1.0)
        if self.rtf < 0:
            raise ValueError(f"parameter real_time_factor must be >= 0 (0 = as fast as possible), got {self.rtf}")
        self.duration = param(self, "duration", 0.0)
        if self.duration < 0:
            raise ValueError(f"parameter duration must be >= 0 simulated seconds (0 = run until stopped), "
                             f"got {self.duration}")
        self.wait_all_topics = param(self, "wait_for_subscribers", False)
        self.declare_parameter("wait_for_nodes", [""], _ANY)
        self.wait_for_nodes = parse_node_names(checked_names("wait_for_nodes", self.get_parameter("wait_for_nodes").value))
        self.wait_timeout = param(self, "wait_timeout", 30.0)
        if self.wait_timeout < 0:
            raise ValueError(f"parameter wait_timeout must be >= 0 seconds, got {self.wait_timeout}")
        self.wait_enabled = self.wait_all_topics or bool(self.wait_for_nodes)
        self.imu_ideal = param(self, "imu_ideal", False)
        self.lockstep = param(self, "lockstep", False)
        self.lockstep_timeout = param(self, "lockstep_timeout", 0.1)
        if not self.lockstep_timeout > 0:
            raise ValueError(f"parameter lockstep_timeout must be > 0 s of wall time, got {self.lockstep_timeout}")

    # ------------------------------------------------------------------ helpers
    def _fixed_start(self) -> tuple[float, float, float]:
        """(start_x, start_y, start_yaw) as the parameters say now (they may be set at run time);
        ValueError names a bad one."""
        out = []
        for name, unit in START_POSE:
            value = self.get_parameter(name).value
            try:
                out.append(checked(name, value, 0.0))
            except ValueError:
                raise ValueError(f"parameter {name} must be a finite number [{unit}], got {value!r}") from None
        return tuple(out)

    def _reset_episode(self, seed=None, start=None):
        if start is None:
            if self.start_mode == "random":
                # default_rng(seed) here is the stream Simulation.reset(seed) draws the IMU errors
                # from: a known coupling, kept (docs/simulation.md, "Seeds and start poses")
                start = self.sim.terrain.sample_start(np.random.default_rng(seed) if seed is not None else self.sim.rng)
            elif self.start_mode == "fixed":
                start = self._fixed_start()
        self.sim.reset(start=start, seed=seed)

    def _make_imu_msg(self) -> Imu:
        m = Imu()
        m.header.frame_id = topics.IMU_FRAME
        m.orientation_covariance = [-1.0] + [0.0] * 8      # REP 145: no orientation estimate
        gv, av = self.sim.imu_variances()
        m.angular_velocity_covariance = [float(gv[0]), 0.0, 0.0, 0.0, float(gv[1]), 0.0, 0.0, 0.0, float(gv[2])]
        m.linear_acceleration_covariance = [float(av[0]), 0.0, 0.0, 0.0, float(av[1]), 0.0, 0.0, 0.0, float(av[2])]
        return m

    # ------------------------------------------------------------------ callbacks
    REJECTED_COUNT = {"malformed": "rejected_malformed", "duplicate": "rejected_malformed",
                      "unknown_name": "rejected_unknown_name", "not_finite": "rejected_nonfinite"}

    def on_command(self, msg: JointState) -> None:
        self.counts["commands"] += 1
        names, pos = list(msg.name), list(msg.position)
        problem = command_problem(names, pos, self.index)          # the rule serial_bridge applies too
        if problem is not None:
            kind, words = problem
            self.counts[self.REJECTED_COUNT[kind]] += 1
            self._log_once(kind, f"rejected {words}")
            return
        stamp = to_nanoseconds(msg.header.stamp) if self.lockstep else None   # (paced: not on its 100 Hz path)
        if stamp is not None and stamp > self._published_ns + HALF_TICK_NS:
            # later than the last tick out: the answer to a tick before a reset (or a divergence),
            # arriving after it. Applied, its targets would drive the new episode's first tick, and
            # its stamp would answer every tick until the new sim time caught up with it.
            self.counts["commands_stale"] += 1
            self._log_once("stale", "lockstep: dropped a /servo_commands message stamped after the last tick "
                           "(an answer to a tick before a reset, or a decoder not on use_sim_time); counted as commands_stale")
            return
        with self.lock:
            target = self._pending_targets if self._pending_targets is not None else self.sim.joint_targets()
            for n, v in zip(names, pos):
                target[self.index[n]] = v
            clipped = np.clip(target, self.sim.lower, self.sim.upper)
            if np.any(clipped != target):
                self.counts["clamped"] += 1
                self._log_once("clamped", "clamped /servo_commands targets outside the joint limits")
            self._pending_targets = clipped
        # the latest command's stamp (not the largest: after a reset the clock and the stamps start over)
        if stamp is not None:
            self._answered_ns = stamp
            self._command_arrived.set()

    def on_reset(self, req, res):
        if req.terrain:
            try:
                parse_terrain(req.terrain)
            except TerrainSpecError as exc:
                res.success, res.message = False, str(exc)
                return res
        start = (req.start_x, req.start_y, req.start_yaw) if req.set_start_pose else None
        try:
            if start is None and self.start_mode == "fixed":
                start = self._fixed_start()
            if start is not None:       # checked here, on the terrain it will be: a refused reset changes nothing
                (Terrain(req.terrain) if req.terrain else self.sim.terrain).check_start(*start)
        except ValueError as exc:
            res.success, res.message = False, str(exc)
            return res
        with self.lock:
            seed = req.seed if req.seed >= 0 else None
            if req.terrain and req.terrain != str(self.sim.terrain.spec):
                # seed < 0 continues the sequence: the new simulation's seed is the old generator's next draw
                new_seed = seed if seed is not None else int(self.sim.rng.integers(2 ** 31 - 1))
                self.sim = Simulation(req.terrain, seed=new_seed, imu=self.imu_config)
                self._imu_msg = self._make_imu_msg()
            self._reset_episode(seed=seed, start=start)
            self._pending_targets = None
            self.counts["resets"] += 1
            self._answered_ns = -1          # (lockstep) an answer to a tick before the reset answers none after it
            self._published_ns = -1         # ... and one still on its way is dropped (on_command)
            res.success = True
            res.message = (f"reset on {self.sim.terrain.spec} "
                           f"at {tuple(round(float(v), 3) for v in self.sim.base_position()[:2])}")
        return res

    # ------------------------------------------------------------------ publishing
    def publish_state(self, imu) -> None:
        sim = self.sim
        st = tick_stamp(imu.stamp)
        if self.lockstep:
            self._published_ns = to_nanoseconds(st)
        self.pub_clock.publish(Clock(clock=st))
        m = self._imu_msg
        m.header.stamp = st
        g, a = imu.gyro, imu.accel
        m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = float(g[0]), float(g[1]), float(g[2])
        m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = float(a[0]), float(a[1]), float(a[2])
        self.pub_imu.publish(m)
        js = self._js
        js.header.stamp = st
        js.position = sim.joint_positions().tolist()
        js.velocity = sim.joint_velocities().tolist()
        js.effort = sim.data.actuator_force.tolist()
        self.pub_js.publish(js)
        o = self._odom
        o.header.stamp = st
        p, q = sim.base_position(), sim.base_quaternion()
        o.pose.pose.position.x, o.pose.pose.position.y, o.pose.pose.position.z = float(p[0]), float(p[1]), float(p[2])
        o.pose.pose.orientation.w, o.pose.pose.orientation.x = float(q[0]), float(q[1])
        o.pose.pose.orientation.y, o.pose.pose.orientation.z = float(q[2]), float(q[3])
        R = self._R
        mujoco.mju_quat2Mat(R, q)
        v_body = R.reshape(3, 3).T @ sim.base_linear_velocity()     # nav_msgs: twist in child_frame_id
        w = sim.base_angular_velocity()
        o.twist.twist.linear.x, o.twist.twist.linear.y, o.twist.twist.linear.z = (float(v) for v in v_body)
        o.twist.twist.angular.x, o.twist.twist.angular.y, o.twist.twist.angular.z = (float(v) for v in w)
        self.pub_odom.publish(o)

    def publish_diagnostics(self) -> None:
        s = DiagnosticStatus(name="nermo_sim: sim_node", hardware_id="mujoco")
        c = self.counts
        bad = c["divergences"] or c["rejected_unknown_name"] or c["rejected_nonfinite"] or c["rejected_malformed"]
        s.level = DiagnosticStatus.WARN if bad else DiagnosticStatus.OK
        s.message = self.sim.last_divergence or ("commands rejected" if bad else "running")
        vals = dict(self.counts, sim_time=f"{self.sim.time:.3f}", steps=self.steps, terrain=str(self.sim.terrain.spec),
                    real_time_factor_target=self.rtf, real_time_factor_achieved=f"{self.achieved_rtf:.3f}",
                    lockstep=self.lockstep)
        s.values = [KeyValue(key=k, value=str(v)) for k, v in vals.items()]
        arr = DiagnosticArray(status=[s])
        arr.header.stamp = stamp_of(self.sim.time)
        self.pub_diag.publish(arr)

    # ------------------------------------------------------------------ main loop
    def wait_for_subscribers(self, stop: threading.Event | None = None) -> bool:
        gate = StartGate(self, (self.pub_clock, self.pub_imu, self.pub_js, self.pub_odom), self.wait_for_nodes,
                         every_topic=self.wait_all_topics, timeout=self.wait_timeout)
        while not gate.poll():
            if stop is not None and stop.is_set():      # Ctrl-C while waiting
                return False
            time.sleep(0.05)
        if gate.timed_out:
            self.get_logger().warning(f"wait_for_subscribers: after {self.wait_timeout:g} s still waiting for "
                                      f"{', '.join(gate.missing)}; starting anyway")
        return not gate.timed_out

    def wait_for_acks(self, timeout: float) -> bool:
        """Before exiting: wait until every reliable reader has acknowledged what was published
        (a fixed pause lost a bag's last IMU sample on a loaded machine); True if all were."""
        from rclpy.duration import Duration
        end = time.monotonic() + timeout
        ok = True
        for pub in (self.pub_clock, self.pub_imu, self.pub_js, self.pub_odom, self.pub_diag):
            left = max(0.0, end - time.monotonic())
            ok = pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))) and ok
        return ok

    def _wait_for_answer(self, stop: threading.Event) -> bool:
        """lockstep: wait (at most lockstep_timeout of wall time) for a command stamped at or after
        the tick just published; True if one came. The event only wakes the wait: the stamps decide."""
        deadline = time.monotonic() + self.lockstep_timeout
        while self._answered_ns < self._published_ns - HALF_TICK_NS:      # (stamps rounded to the ns)
            left = deadline - time.monotonic()
            if left <= 0 or stop.is_set():
                return False
            self._command_arrived.wait(left)
            self._command_arrived.clear()
        return True

    def run(self, stop: threading.Event) -> None:
        dt = Simulation.CONTROL_DT
        wall0, sim0 = time.monotonic(), 0.0
        elapsed_sim = 0.0
        # diagnostics every DIAG_STEPS control periods, counted across resets (a reset sets sim
        # time back; pacing on it would silence /diagnostics until the new episode caught up)
        next_diag = self.steps + 1
        rate_wall, rate_sim = time.monotonic(), 0.0
        while not stop.is_set():
            with self.lock:
                targets = self._pending_targets
                self._pending_targets = None
                res = self.sim.step(targets)
                if res.diverged:
                    self.counts["divergences"] += 1
                    self._log_once("diverged", self.sim.last_divergence)
                    self._answered_ns = -1      # the simulation started over: as after a reset
                if res.imu.saturated:
                    self.counts["imu_saturated"] += 1
                self.steps += 1
                self.publish_state(res.imu)
            elapsed_sim += dt
            if self.steps >= next_diag:
                now = time.monotonic()
                if now > rate_wall:
                    self.achieved_rtf = (elapsed_sim - rate_sim) / (now - rate_wall)
                rate_wall, rate_sim = now, elapsed_sim
                self.publish_diagnostics()
                next_diag = self.steps + DIAG_STEPS
            if self.duration > 0 and elapsed_sim >= self.duration - 1e-9:
                break
            if self.lockstep:
                if not self._wait_for_answer(stop) and not stop.is_set():
                    self.counts["lockstep_timeouts"] += 1
                    self._log_once("lockstep_timeout", f"lockstep: no /servo_commands within {self.lockstep_timeout:g} s "
                                   "of a tick; stepping anyway (is a decoder running?)")
            elif self.rtf > 0:
                target = wall0 + (elapsed_sim - sim0) / self.rtf
                delay = target - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                elif delay < -0.2:          # fell behind (machine busy): do not burst to catch up
                    wall0, sim0 = time.monotonic(), elapsed_sim


def main(argv=None) -> int:
    if help_asked(argv, "sim_node", __doc__):
        return 0
    if not init_rclpy(argv if argv is not None else sys.argv, "sim_node"):
        return 2
    try:
        node = SimNode()
    except SystemExit as exc:
        print(exc, file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spin = threading.Thread(target=executor.spin, daemon=True)
    spin.start()
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        if node.wait_enabled:
            node.wait_for_subscribers(stop)
        node.run(stop)
        node.publish_diagnostics()
        node.wait_for_acks(2.0)             # let the last messages reach their (reliable) readers
    finally:
        executor.shutdown(timeout_sec=1.0)
        spin.join(timeout=2.0)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
