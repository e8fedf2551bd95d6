"""policy_node over DDS: an EnvFeatures in -> a FootPolarAction out (physical units, next stride);
invalid features -> the previous action again, counted; the core matches the env's observation."""
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from nermo_msgs.msg import EnvFeatures, FootPolarAction  # noqa: E402

import nermo_topics  # noqa: E402
from nermo_perception import CHANNEL_NAMES, ENV_FIELDS, fill_env_features, stride_features  # noqa: E402
from nermo_policy.decoder import OPEN_LOOP_TROT, STAND, ActionBounds  # noqa: E402
from nermo_policy.policy_node import PolicyCore, PolicyNode, observation  # noqa: E402


class Recorder:
    """A fake policy that returns a fixed action and remembers its observations."""
    kind = "recorder"

    def __init__(self, action):
        self.action = np.asarray(action, dtype=np.float32)
        self.seen = []

    def act(self, obs):
        self.seen.append(np.array(obs))
        return self.action

    def describe(self):
        return "recorder"


def _msg(vec, index=7, valid=True):
    m = EnvFeatures()
    m.stride_index = index
    m.valid = valid
    for i, name in enumerate(CHANNEL_NAMES):
        for j, f in enumerate(ENV_FIELDS):
            setattr(getattr(m, name), f, float(vec[i * len(ENV_FIELDS) + j]))
    return m


def test_core_builds_the_env_observation_and_keeps_previous_action():
    bounds = ActionBounds.load()
    a1 = np.linspace(-0.9, 0.9, 12).astype(np.float32)
    rec = Recorder(a1)
    core = PolicyCore(rec, bounds)
    v = np.arange(28, dtype=float) * 0.1
    phys, ok = core.step(_msg(v))
    assert ok
    assert np.allclose(rec.seen[0][:28], v, atol=1e-6)
    assert np.allclose(rec.seen[0][28:], bounds.to_normalised(STAND.as_vector()), atol=1e-6)
    assert np.allclose(phys, bounds.to_physical(a1))
    core.step(_msg(v))
    assert np.allclose(rec.seen[1][28:], a1)           # the previous action rides along
    bad = v.copy(); bad[3] = np.nan
    phys2, ok2 = core.step(_msg(bad))
    assert not ok2 and np.allclose(phys2, phys) and core.counts["features_invalid"] == 1
    phys3, ok3 = core.step(_msg(v, valid=False))
    assert not ok3 and core.counts["features_invalid"] == 2 and len(rec.seen) == 2


def test_message_order_equals_the_env_vector():
    t = np.arange(0, 0.8, 0.01)
    gyro = np.stack([np.sin(2 * np.pi * 1.25 * t), 0.5 * np.cos(2 * np.pi * 2.5 * t), 0.1 * t], 1)
    accel = np.stack([0.3 * np.sin(2 * np.pi * 1.25 * t + 1), 0 * t, 9.8 + 0 * t], 1)
    f = stride_features(t, gyro, accel, 0.0, 0.8)
    assert f.valid
    m = fill_env_features(EnvFeatures(), f, 3)
    rec = Recorder(np.zeros(12))
    PolicyCore(rec).step(m)
    assert np.allclose(rec.seen[0][:28], observation(f.vector, np.zeros(12))[:28])


def test_node_answers_features_with_an_action_over_dds(ros_context):
    node = PolicyNode(context=ros_context, parameter_overrides=[Parameter("policy", value="open-loop")])
    probe = rclpy.create_node("probe", context=ros_context)
    got = []
    probe.create_subscription(FootPolarAction, nermo_topics.ACTION, lambda m: got.append((time.monotonic(), m)), 10)
    pub = probe.create_publisher(EnvFeatures, nermo_topics.ENV_FEATURES, 10)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    ex.add_node(probe)
    try:
        end = time.monotonic() + 5.0
        while pub.get_subscription_count() == 0 or probe.count_publishers(nermo_topics.ACTION) == 0:
            ex.spin_once(timeout_sec=0.01)
            assert time.monotonic() < end, "no discovery"
        pub.publish(_msg(np.full(28, 0.2), index=41))
        end = time.monotonic() + 5.0
        while not got and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.005)
        assert got, "no FootPolarAction"
        m = got[0][1]
        assert m.stride_index == 42
        assert np.allclose(m.rho, OPEN_LOOP_TROT.rho) and np.allclose(m.theta, OPEN_LOOP_TROT.theta)
        assert np.allclose(m.frequency, OPEN_LOOP_TROT.frequency)
        vals = node.diagnostics_values()
        assert vals["actions_published"] == 1 and float(vals["latency_ms_max"]) < 50.0
    finally:
        ex.shutdown()
        node.destroy_node()
        probe.destroy_node()


def test_bad_parameters_are_refused(ros_context):
    from nermo_policy.policy_io import PolicyFileError
    with pytest.raises(PolicyFileError, match="no policy"):
        PolicyNode(context=ros_context, parameter_overrides=[Parameter("policy", value="/nonexistent/x.npz")])
    with pytest.raises(ValueError, match="mode"):
        PolicyNode(context=ros_context, parameter_overrides=[Parameter("mode", value="fly")])


def test_online_training_refuses_a_terrain_mix(ros_context, tmp_path):
    cfg = tmp_path / "mix.yaml"
    cfg.write_text("terrain_mix:\n  - stairs:step_height=0.01\n  - stairs:step_height=0.01,tread=0.1\n")
    with pytest.raises(ValueError, match="terrain_mix is for ./nermo train"):
        PolicyNode(context=ros_context, parameter_overrides=[
            Parameter("mode", value="train"), Parameter("terrain", value="stairs:step_height=0.01"),
            Parameter("config", value=str(cfg)), Parameter("out", value=str(tmp_path / "run"))])
    assert not (tmp_path / "run").exists()
