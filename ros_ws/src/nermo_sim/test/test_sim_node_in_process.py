"""sim_node in this process (no DDS peers needed): parameter checks, /sim/reset seeds,
/diagnostics pacing across resets and its WARN level."""
import threading

import numpy as np
import pytest

import rclpy  # noqa: F401  (a pinned requirement: missing is a failure, not a skip)
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from nermo_msgs.srv import ResetSimulation  # noqa: E402
from nermo_sim.sim_node import SimNode, stamp_of  # noqa: E402


def _node(ctx, **params):
    return SimNode(context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])


@pytest.mark.parametrize("params, words", [
    ({"seed": -1}, "sim_node: error: parameter seed must be >= 0"),
    ({"start_mode": "fixed", "start_x": float("nan")},
     "sim_node: error: parameter start_x must be a finite number [m], got nan"),
    ({"start_mode": "fixed", "start_yaw": float("inf")},
     "sim_node: error: parameter start_yaw must be a finite number [rad], got inf"),
    ({"terrain": 5}, "sim_node: error: parameter terrain must be a string, got 5"),
    ({"terrain": "stair"}, "sim_node: error: parameter terrain: unknown terrain 'stair'"),
    ({"seed": "abc"}, "sim_node: error: parameter seed must be a whole number, got 'abc'"),
    ({"real_time_factor": "fast"}, "sim_node: error: parameter real_time_factor must be a finite number, got 'fast'"),
    ({"real_time_factor": True}, "sim_node: error: parameter real_time_factor must be a finite number, got True"),
    ({"duration": -5.0}, "sim_node: error: parameter duration must be >= 0 simulated seconds"),
    ({"wait_timeout": "abc"}, "sim_node: error: parameter wait_timeout must be a finite number, got 'abc'"),
    ({"wait_for_nodes": 5}, "sim_node: error: parameter wait_for_nodes must be a list of node names"),
    ({"wait_for_subscribers": "maybe"}, "sim_node: error: parameter wait_for_subscribers must be true or false, got 'maybe'"),
    ({"imu_ideal": 5}, "sim_node: error: parameter imu_ideal must be true or false, got 5"),
    ({"lockstep": "yes"}, "sim_node: error: parameter lockstep must be true or false, got 'yes'"),
    ({"lockstep_timeout": 0.0}, "sim_node: error: parameter lockstep_timeout must be > 0 s of wall time"),
    ({"start_mode": "fixed", "start_x": 1e300},
     "sim_node: error: parameters start_x, start_y: start (1e+300, 0) lies outside"),
])
def test_bad_parameters_are_one_line_errors(ros_context, params, words):
    with pytest.raises(SystemExit) as e:
        _node(ros_context, **params)
    assert str(e.value).startswith(words) and "\n" not in str(e.value)


def test_reset_to_a_new_terrain_with_seed_below_0_continues_the_sequence(ros_context):
    """seed < 0 continues the sequence: the same node seed replays the same episodes after a
    terrain change (it used to seed the new simulation from OS entropy)."""
    runs = []
    for node_seed in (3, 3, 4):             # the third, another node seed: the check can tell seeds apart
        node = _node(ros_context, seed=node_seed, start_mode="random")
        try:
            res = node.on_reset(ResetSimulation.Request(terrain="stairs:step_height=0.01", seed=-1),
                                ResetSimulation.Response())
            assert res.success, res.message
            sim = node.sim
            runs.append((sim.imu.M.copy(), sim.imu.bias.copy(), sim.base_position(),
                         np.concatenate([sim.step().imu.gyro for _ in range(5)])))
        finally:
            node.destroy_node()
    for a, b, other in zip(*runs):
        assert np.array_equal(a, b)
    assert not any(np.array_equal(a, other) for a, _, other in zip(*runs))


def test_a_fixed_start_changed_to_nan_refuses_the_reset(ros_context):
    node = _node(ros_context, start_mode="fixed", start_x=0.1)
    try:
        node.set_parameters([Parameter("start_x", value=float("nan"))])
        episode = node.sim.episode
        res = node.on_reset(ResetSimulation.Request(seed=-1), ResetSimulation.Response())
        assert not res.success and "start_x must be a finite number" in res.message and node.sim.episode == episode
    finally:
        node.destroy_node()


def test_a_reset_outside_the_terrain_is_refused_and_changes_nothing(ros_context):
    node = _node(ros_context)
    try:
        episode = node.sim.episode
        req = ResetSimulation.Request(seed=-1, set_start_pose=True, start_x=1e300, start_y=0.0, start_yaw=1e300)
        res = node.on_reset(req, ResetSimulation.Response())
        assert not res.success and "lies outside the world of terrain flat" in res.message
        req = ResetSimulation.Request(seed=-1, terrain="stairs:step_height=0.01", set_start_pose=True, start_y=-10.5)
        res = node.on_reset(req, ResetSimulation.Response())
        assert not res.success and "|y| <= 10 m" in res.message
        assert node.sim.episode == episode and str(node.sim.terrain.spec) == "flat" and node.counts["resets"] == 0
    finally:
        node.destroy_node()


def test_diagnostics_keep_their_1_hz_across_resets(ros_context):
    """Paced on control periods counted across resets, not on sim time (which a reset sets back)."""
    node = _node(ros_context, real_time_factor=0.0, duration=2.5)
    try:
        published = []
        node.publish_diagnostics = lambda: published.append(node.steps)
        step = node.sim.step

        def step_and_reset_at_150(targets=None):
            res = step(targets)
            if node.steps == 149:               # (steps counts this period after the call)
                node.sim.reset()                # what /sim/reset and a divergence do to sim time
            return res
        node.sim.step = step_and_reset_at_150
        node.run(threading.Event())
        assert published == [1, 101, 201]
    finally:
        node.destroy_node()


def test_malformed_commands_make_the_diagnostics_warn(ros_context):
    node = _node(ros_context)
    try:
        sent = []
        node.pub_diag.publish = sent.append
        node.publish_diagnostics()
        node.on_command(JointState(name=["lf_hip"], position=[]))
        node.publish_diagnostics()
        (ok,), (warn,) = sent[0].status, sent[1].status
        assert ok.level == DiagnosticStatus.OK
        assert warn.level == DiagnosticStatus.WARN and warn.message == "commands rejected"
        assert {kv.key: kv.value for kv in warn.values}["rejected_malformed"] == "1"
    finally:
        node.destroy_node()


def test_a_command_naming_a_joint_twice_is_rejected(ros_context):
    node = _node(ros_context)
    try:
        name = node.names[0]
        node.on_command(JointState(name=[name, name], position=[0.1, 0.2]))
        assert node.counts["rejected_malformed"] == 1 and node._pending_targets is None
        node.on_command(JointState(name=[name], position=[0.1]))
        assert node._pending_targets is not None and node.counts["rejected_malformed"] == 1
    finally:
        node.destroy_node()


def test_lockstep_steps_once_per_command_and_counts_the_ticks_it_waited_in_vain(ros_context):
    """lockstep: a command after a tick's state lets the next tick go at once; without one the
    node waits lockstep_timeout (wall), steps anyway and counts it. Here a 'decoder' thread
    answers the first 5 ticks and then falls silent."""
    import time
    node = _node(ros_context, lockstep=True, lockstep_timeout=0.2, duration=0.2)
    done = threading.Event()
    after_late = []

    def answer_five():
        answered = 0
        while answered < 5 and not done.is_set():
            if node.steps > answered:               # tick answered+1's state is out: answer it
                msg = JointState(name=[node.names[0]], position=[0.1])
                msg.header.stamp = stamp_of(node.sim.time)          # as decoder_node stamps its tick
                if answered == 2:                   # a late answer to an earlier tick does not count
                    late = JointState(name=[node.names[0]], position=[0.1])
                    late.header.stamp = stamp_of(node.sim.time - 0.01)
                    node.on_command(late)
                    time.sleep(0.05)
                    after_late.append(node.steps)   # still at tick 3: waiting for its own answer
                node.on_command(msg)
                answered += 1
            time.sleep(0.0005)
    decoder = threading.Thread(target=answer_five)
    try:
        decoder.start()
        start = time.monotonic()
        node.run(threading.Event())
        wall = time.monotonic() - start
        # 20 ticks; the waits after ticks 1-5 are answered, those after 6-19 time out (none after the last)
        assert node.steps == 20 and node.counts["commands"] == 6
        assert node.counts["lockstep_timeouts"] == 14 and after_late == [3]
        assert 14 * 0.2 <= wall < 19 * 0.2                 # it did not wait out the answered ticks
        assert node.sim.joint_targets()[0] == 0.1         # the answered commands were applied
    finally:
        done.set()
        decoder.join()
        node.destroy_node()


def test_lockstep_after_a_reset_waits_for_answers_to_the_new_ticks(ros_context):
    """A reset sets sim time back: a command stamped before it must not answer the ticks after it
    (with the largest stamp kept, the node would free-run until sim time caught up)."""
    node = _node(ros_context, lockstep=True, lockstep_timeout=0.05, duration=0.05)
    try:
        old = JointState(name=[node.names[0]], position=[0.1])
        old.header.stamp = stamp_of(100.0)          # the decoder's last command before the reset
        node.on_command(old)
        res = node.on_reset(ResetSimulation.Request(seed=3), ResetSimulation.Response())
        assert res.success
        node.run(threading.Event())
        assert node.steps == 5 and node.counts["lockstep_timeouts"] == 4      # every tick waited
    finally:
        node.destroy_node()


def test_lockstep_drops_an_answer_to_a_tick_before_a_reset_that_arrives_after_it(ros_context):
    """The decoder's answer to the last tick before a reset usually arrives after the reset: it
    must neither drive the new episode's first tick nor answer the ticks after it (before: its
    targets were applied and all 5 ticks ran unpaced, 0 timeouts)."""
    node = _node(ros_context, lockstep=True, lockstep_timeout=0.05, duration=0.05)
    try:
        res = node.on_reset(ResetSimulation.Request(seed=3), ResetSimulation.Response())
        assert res.success
        before = node.sim.joint_targets().copy()
        old = JointState(name=[node.names[0]], position=[0.1])
        old.header.stamp = stamp_of(100.0)          # the answer to the tick at 100 s, after the reset
        node.on_command(old)
        assert node.counts["commands_stale"] == 1
        node.run(threading.Event())
        assert node.steps == 5 and node.counts["lockstep_timeouts"] == 4      # every tick waited
        assert np.array_equal(node.sim.joint_targets(), before)              # its targets were not applied
    finally:
        node.destroy_node()


def test_tick_stamps_are_exact_multiples_of_the_tick():
    """MuJoCo's time, a sum of 2 ms steps from 1000 s, is 1 ns short of the grid 21.16 s into an
    episode; the node's stamps (and /clock) are exact, so decoder_node's sim-time timer, due at
    exact multiples, answers every tick (before: tick 2116 went unanswered in lockstep)."""
    from nermo_topics.stamps import to_nanoseconds
    from nermo_sim.sim_node import TICK_NS, tick_stamp
    t, off = 1000.0, []
    for k in range(1, 2200):
        for _ in range(5):
            t += 0.002
        stamp = t + 0.01 - 1000.0                  # Simulation's IMU stamp after tick k
        off.append(to_nanoseconds(stamp_of(stamp)) - (k + 1) * TICK_NS)
        assert to_nanoseconds(tick_stamp(stamp)) == (k + 1) * TICK_NS
    assert min(off) == -1                          # the float sum does drift off the grid
    assert to_nanoseconds(tick_stamp(0.0123)) == 12_300_000   # off the grid: as it is
