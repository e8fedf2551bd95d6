"""policy_node mode:=train: online PPO through the topics (nermo_policy.topic_env).

Unit tests drive TopicEnv with a fake stack (no ROS): the reward/termination equal the
in-process env's functions on the same signals, resets use the seeded start zone, time-outs
truncate and then raise, stale pre-reset windows are ignored.
The system test starts sim_node (real_time_factor 1), perception_node, decoder_node and
policy_node mode:=train with a tiny PPO config and checks the run directory, finite logged
rewards and that the episodes were reset through the sim's service."""
from __future__ import annotations

import csv
import math
import re
import threading
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


# ---------------------------------------------------------------------------- a fake stack
class FakeStack:
    """Answers each action with one stride: odometry every 10 ms, then the stride's features
    (one worker thread, in order, as the real stack delivers them). The body moves `speed` m
    per stride along x (+ `drift` in y); a reset moves the clock back to 0 and the body to the
    requested start, as sim_node does, and a window cut before it arrives after it."""

    def __init__(self, env, period=0.8, speed=0.06, drift=0.0, answer=True):
        import queue
        self.env, self.period, self.speed, self.drift = env, period, speed, drift
        self.answer = answer
        self.valid = True                  # False: the strides' windows are invalid (e.g. saturated)
        self.t, self.x, self.y, self.index = 3.0, 0.0, 0.0, 10
        self.actions, self.resets = [], []
        self.jobs = queue.Queue()
        env.link = self
        self._odom(self.t)
        threading.Thread(target=self._work, daemon=True).start()

    def _work(self):
        while True:
            job = self.jobs.get()
            job()

    def _odom(self, t):
        self.env.on_odom(t, (self.x, self.y, 0.05), (1.0, 0.0, 0.0, 0.0), 0.5)

    def _stride(self):
        t0 = self.t
        n = int(round(self.period / 0.01))
        for k in range(1, n + 1):
            self.x += self.speed / n
            self.y += self.drift / n
            self._odom(round(t0 + 0.01 * k, 6))
        self.t = round(t0 + 0.01 * n, 6)
        self.env.on_features(self.index, self.t, self.period, np.full(28, 0.1 * self.index), self.valid,
                             "" if self.valid else "saturated")
        self.index += 1

    def publish_action(self, physical, stride_index):
        self.actions.append((np.asarray(physical).copy(), stride_index))
        if self.answer:
            self.jobs.put(self._stride)

    def _reset(self, start):
        old_t = self.t
        self.t, self.x, self.y = 0.0, start[0], start[1]
        self._odom(0.0)
        self.env.on_features(self.index, old_t, self.period, np.full(28, 9.0), True, "")   # stale window
        self.index += 1

    def reset(self, start, seed):
        self.resets.append((start, seed))
        done = threading.Event()
        self.jobs.put(lambda: (self._reset(start), done.set()))
        done.wait(5)
        self.jobs.put(self._stride)                     # the standing stride after the reset
        return True, "reset"


def _env(**kw):
    from nermo_policy.topic_env import TopicEnv
    return TopicEnv("flat", seed=7, features_timeout=kw.pop("features_timeout", 2.0), reset_timeout=2.0, **kw)


def test_reward_and_protocol_are_the_in_process_envs_functions():
    from nermo_policy.protocol import boundary_state, judge_stride, stride_signals
    env = _env(max_strides=5)
    stack = FakeStack(env, speed=0.07, drift=0.01)
    obs, info = env.reset()
    assert obs.shape == (40,) and np.allclose(obs[:28], 0.1 * info["stride_index"])
    assert info["stride_index"] == 12                     # the standing stride after the reset, not the stale window (11)
    assert np.allclose(obs[28:], env._stand_norm)
    x0 = stack.x
    returns, k = [], 0
    while True:
        k += 1
        obs, r, term, trunc, info = env.step(np.zeros(12))
        # the same signals, reward and verdict computed by hand from the fake ground truth
        start = boundary_state(env.terrain, np.array([stack.x - 0.07, stack.y - 0.01, 0.05]), 0.0, 0)
        end = boundary_state(env.terrain, np.array([stack.x, stack.y, 0.05]), 0.0, 0)
        sig = stride_signals(start, end, 0.5, 0.0)
        assert r == pytest.approx(env.task.compute(sig).total, abs=1e-9)
        v = judge_stride(env.task, env.terrain, sig, stack.x - x0, end["lateral"], end["position"], k, 5)
        assert (term, trunc, info["reason"]) == (v.terminated, v.truncated, v.reason)
        assert info["progress"] == pytest.approx(stack.x - x0, abs=1e-9)
        returns.append(r)
        if term or trunc:
            break
    assert k == 5 and info["reason"] == "max_strides" and all(math.isfinite(x) for x in returns)
    # the action went out for the stride after the observed one, in physical units
    phys, idx = stack.actions[-1]
    assert idx == info["stride_index"] and np.allclose(phys, env.bounds.to_physical(np.zeros(12)))


def test_both_envs_report_a_stride_with_the_same_protocol_keys():
    """A stride's `info` as the in-process env and the topic env give it: the same reward terms,
    signals and protocol keys (SB3's `is_success` at an episode's end included), so a monitor, a
    callback or a log line reads either (they had drifted: the topic env lacked is_success)."""
    from nermo_policy.env import NermoTerrainEnv
    protocol = {"progress", "lateral_offset", "fell", "off_line", "success", "reason", "terrain", "strides",
                "sim_time", "episode_time", "stride_period", "position", "features_valid", "features_reason",
                "episode_return", "nonfinite_actions"}
    in_process = NermoTerrainEnv(terrain="flat", seed=0, max_strides=1)
    in_process.reset(seed=0)
    *_, a_term, a_trunc, a = in_process.step(np.zeros(12, np.float32))
    env = _env(max_strides=1)
    FakeStack(env, speed=0.07)
    env.reset()
    *_, b_term, b_trunc, b = env.step(np.zeros(12))
    assert (a_term or a_trunc) and (b_term or b_trunc)        # one stride is the whole episode here
    shared = protocol | {"is_success"} | {k for k in a if k.startswith("reward_")}
    assert shared <= set(a) and shared <= set(b), (shared - set(a), shared - set(b))
    assert {k for k in a if k.startswith("reward_")} == {k for k in b if k.startswith("reward_")}
    assert a["reason"] == b["reason"] == "max_strides" and a["terrain"] == b["terrain"] == "flat"


def test_an_invalid_window_is_observed_as_zeros_as_in_the_in_process_env():
    """What is trained is what runs: an invalid window enters the observation as zeros (what
    NermoTerrainEnv sees of it), even if the message carries numbers; the action rides along."""
    env = _env(max_strides=3)
    stack = FakeStack(env)
    obs, info = env.reset()
    assert info["features_valid"] and np.allclose(obs[:28], 0.1 * info["stride_index"])
    stack.valid = False
    a = np.linspace(-0.5, 0.5, 12)
    obs, r, term, trunc, info = env.step(a)
    assert not info["features_valid"] and info["features_reason"] == "saturated"
    assert np.array_equal(obs[:28], np.zeros(28)) and np.allclose(obs[28:], a)
    assert env.counts["invalid_features"] == 1


def test_resets_draw_seeded_starts_in_the_start_zone():
    starts = []
    for _ in range(2):
        env = _env(max_strides=1)
        stack = FakeStack(env)
        for _ in range(3):
            env.reset()
            env.step(np.zeros(12))
        starts.append([s for s, _ in stack.resets])
    assert starts[0] == starts[1]                          # seeded
    assert len({s for s in starts[0]}) == 3                # and a new draw per episode
    zone = env.terrain.start_zone
    for x, y, _ in starts[0]:
        assert abs(x - zone["center"][0]) <= zone["size"][0] / 2 and abs(y - zone["center"][1]) <= zone["size"][1] / 2


def test_a_fall_terminates_with_the_fall_penalty():
    env = _env()
    stack = FakeStack(env)
    env.reset()
    stack.env = env
    orig = stack._odom
    stack._odom = lambda t: env.on_odom(t, (stack.x, stack.y, 0.05), (1.0, 0.0, 0.0, 0.0), 7.0)   # |roll rate| > 6
    _, r, term, trunc, info = env.step(np.zeros(12))
    stack._odom = orig
    assert term and not trunc and info["fell"] and r == env.task.fall_penalty
    # the episode's end as the in-process env reports it: SB3's success key, the terrain, the reason
    assert info["is_success"] is False and info["terrain"] == "flat" and info["reason"] == "fall"


def test_missing_features_truncate_then_raise_a_clear_error():
    from nermo_policy.topic_env import TopicEnvError
    env = _env(features_timeout=0.2, max_timeouts=2)
    stack = FakeStack(env)
    env.reset()
    stack.answer = False
    _, r, term, trunc, info = env.step(np.zeros(12))
    assert trunc and not term and info["timeout"] and r == 0.0 and env.counts["timeouts"] == 1
    assert info["is_success"] is False and info["terrain"] == "flat"      # SB3's success_rate sees the episode end
    stack.answer = True
    env.reset()
    assert not env.step(np.zeros(12))[4]["timeout"]      # an answered stride: the count starts again
    env.reset()
    stack.answer = False
    assert env.step(np.zeros(12))[4]["timeout"]
    env.reset()                                         # (resets still work: the sim answers)
    with pytest.raises(TopicEnvError, match="/perception/env_features"):
        env.step(np.zeros(12))


def test_no_odometry_is_a_clear_error_and_stop_returns_at_once():
    from nermo_policy.topic_env import TopicEnv, TopicEnvError
    env = TopicEnv("flat", seed=0, reset_timeout=0.2)
    env.link = object()
    with pytest.raises(TopicEnvError, match="/odom/ground_truth"):
        env.reset()
    env.request_stop()
    obs, info = env.reset()
    assert info["stopped"] and obs.shape == (40,)


# ---------------------------------------------------------------------------- the stack
PPO_TINY = """\
max_strides: 6
checkpoint_every: 1000
ppo: {n_steps: 16, batch_size: 16, n_epochs: 2}
policy: {log_std_init: -1.0}
"""


@pytest.mark.system
def test_policy_node_trains_online_against_sim_node(ros_context, tmp_path):
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    import nermo_topics
    from nermo_cli.launcher import Launcher, NodeSpec
    from nermo_policy import policy_io

    cfg = tmp_path / "tiny.yaml"
    cfg.write_text(PPO_TINY)
    out = tmp_path / "run"
    node = rclpy.create_node("online_training_test", context=ros_context)
    resets = []          # sim_node's own count (its /diagnostics run on sim time, which a reset moves back)
    node.create_subscription(DiagnosticArray, nermo_topics.DIAGNOSTICS, lambda m: [
        resets.append(int(dict((kv.key, kv.value) for kv in s.values)["resets"]))
        for s in m.status if s.name == "nermo_sim: sim_node"], 50)
    clock = {"last": None, "jumps": 0}   # every served reset moves the sim's clock back to 0

    def on_clock(m):
        t = m.clock.sec + m.clock.nanosec * 1e-9
        if clock["last"] is not None and t < clock["last"] - 1e-6:
            clock["jumps"] += 1
        clock["last"] = t
    node.create_subscription(Clock, nermo_topics.CLOCK, on_clock,
                             QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE))
    node.create_subscription(JointState, nermo_topics.JOINT_STATES, lambda m: None, 10)   # sim waits for it
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    stack = Launcher(tmp_path / "logs")
    t_start = time.monotonic()
    try:
        stack.start(NodeSpec("perception", "nermo_perception", "perception_node", {"use_sim_time": True}))
        stack.start(NodeSpec("decoder", "nermo_policy", "decoder_node",
                             {"use_sim_time": True, "start_mode": "stand", "terrain": "flat"}))
        policy = stack.start(NodeSpec("policy", "nermo_policy", "policy_node", {
            "use_sim_time": True, "mode": "train", "terrain": "flat", "steps": 32, "seed": 0, "out": str(out),
            "config": str(cfg), "features_timeout": 10.0}))
        end = time.monotonic() + 60
        while time.monotonic() < end and not stack.poll():
            ex.spin_once(timeout_sec=0.1)
            if {"perception_node", "decoder_node", "policy_node"} <= set(node.get_node_names()):
                break
        assert not stack.poll(), stack.describe_death(*stack.poll()[0])
        stack.start(NodeSpec("sim", "nermo_sim", "sim_node", {
            "terrain": "flat", "seed": 0, "real_time_factor": 1.0, "wait_for_subscribers": True,
            "wait_for_nodes": ["perception_node", "decoder_node", "policy_node"]}))
        end = t_start + 85
        while time.monotonic() < end and policy.proc.poll() is None:
            ex.spin_once(timeout_sec=0.1)
            dead = [d for d in stack.poll() if d[0].spec.name != "policy"]
            assert not dead, stack.describe_death(*dead[0])
        rc = policy.proc.poll()
        t_end = time.monotonic() + 1.5            # the sim's last /diagnostics (1 Hz of sim time)
        while time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.05)
    finally:
        stack.stop()
        ex.shutdown(timeout_sec=1.0)
        node.destroy_node()
    log = (tmp_path / "logs" / "policy.log").read_text()
    assert rc == 0, f"policy_node mode:=train did not finish (rc {rc}) within 85 s:\n{log[-3000:]}"
    for name in (policy_io.MODEL_FILE, policy_io.VECNORM_FILE, policy_io.NPZ_FILE, policy_io.CONFIG_FILE):
        assert (out / name).is_file(), f"{name} missing in {sorted(p.name for p in out.iterdir())}"
    pol = policy_io.load_npz(out / policy_io.NPZ_FILE)
    assert np.all(np.isfinite(pol.act(np.zeros(40))))
    with open(out / "monitor" / "env0.monitor.csv") as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    assert rows, f"no finished episode in the monitor file:\n{log[-3000:]}"
    rewards = [float(r["r"]) for r in rows]
    assert all(math.isfinite(r) for r in rewards) and sum(int(r["l"]) for r in rows) <= 32
    progress = list(csv.DictReader(open(out / "logs" / "progress.csv")))
    assert progress and all(math.isfinite(float(p["train/value_loss"])) for p in progress if p.get("train/value_loss"))
    assert "timesteps 32/32" in log and "saved" in log, log[-3000:]
    # every episode was started by a reset through /sim/reset: the env counted them, sim_node served them
    # (its clock jumped back each time, seen here on /clock) and counted them itself
    env_resets = int(re.findall(r"timesteps 32/32: episodes \d+, resets (\d+)", log)[-1])
    assert env_resets == len(rows) + 1, (env_resets, len(rows))       # + the auto-reset after the last episode
    assert clock["jumps"] >= env_resets, (clock["jumps"], env_resets)
    assert resets and max(resets) >= 1, resets
