"""policy_node over DDS: an EnvFeatures in -> a FootPolarAction out (physical units, next stride);
invalid features -> observed as zeros and answered, as in the env, counted; the core matches the
env's observation and action rules."""
import time

import numpy as np
import pytest

import rclpy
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
    bad = v.copy()
    bad[3] = np.nan
    phys2, ok2 = core.step(_msg(bad))
    assert not ok2 and core.counts["features_invalid"] == 1
    assert np.array_equal(rec.seen[2][:28], np.zeros(28))         # observed as zeros, still answered
    phys3, ok3 = core.step(_msg(v, valid=False))
    assert not ok3 and core.counts["features_invalid"] == 2 and len(rec.seen) == 4
    assert np.array_equal(rec.seen[3][:28], np.zeros(28))


class Linear:
    """A policy whose action depends on the whole observation (so a wrong one shows)."""
    kind = "linear"

    def __init__(self):
        self.w = np.random.default_rng(3).normal(0.0, 0.3, (12, 40))
        self.seen = []

    def act(self, obs):
        self.seen.append(np.array(obs))
        return np.tanh(self.w @ np.asarray(obs, dtype=np.float64)).astype(np.float32)

    def describe(self):
        return "linear"


def test_an_invalid_window_is_answered_as_the_env_answers_it():
    """What is trained is what runs: NermoTerrainEnv observes an invalid (here saturated)
    window as zeros, lets the policy act on it and keeps that action as the previous one;
    PolicyCore must give the same action and the same next observation."""
    from types import SimpleNamespace
    from nermo_policy.env import NermoTerrainEnv
    from nermo_policy.protocol import policy_action
    bounds = ActionBounds.load()
    t = np.arange(0, 0.8, 0.01)
    gyro = np.stack([np.sin(2 * np.pi * 1.25 * t), 0.5 * np.cos(2 * np.pi * 2.5 * t), 0.1 * t], 1)
    accel = np.stack([0.3 * np.sin(2 * np.pi * 1.25 * t + 1), 0 * t, 9.8 + 0 * t], 1)
    good = stride_features(t, gyro, accel, 0.0, 0.8)
    gyro[20, 0] = 6.0                                     # > 250 deg/s: the window is saturated
    sat = stride_features(t, gyro, accel, 0.0, 0.8)
    assert good.valid and not sat.valid and sat.reason == "saturated"
    robot_says = _msg(good.vector, valid=False)            # an invalid message that still carries numbers
    strides = [(good, fill_env_features(EnvFeatures(), good, 1)), (sat, fill_env_features(EnvFeatures(), sat, 2)),
               (good, fill_env_features(EnvFeatures(), good, 3)), (sat, robot_says), (good, _msg(good.vector))]
    pol = Linear()
    core = PolicyCore(pol, bounds)
    prev = bounds.to_normalised(STAND.as_vector()).astype(np.float32)     # as after env.reset()
    for k, (feats, msg) in enumerate(strides):
        env_obs = NermoTerrainEnv._obs(SimpleNamespace(_prev_action=prev), feats)    # the env's rule
        env_action = policy_action(pol.act(env_obs), 12)
        physical, ok = core.step(msg)
        assert ok == feats.valid
        assert np.array_equal(pol.seen[-1], env_obs), f"stride {k}: the node's observation is not the env's"
        assert np.allclose(physical, bounds.to_physical(env_action), atol=1e-12), f"stride {k}: not the env's action"
        prev = env_action.astype(np.float32)                                   # what env.step keeps
        assert np.array_equal(core.prev_action, prev), f"stride {k}: the next observation differs from the env's"
    assert core.counts["features_invalid"] == 2 and core.counts["policy_errors"] == 0


def test_message_order_equals_the_env_vector():
    t = np.arange(0, 0.8, 0.01)
    gyro = np.stack([np.sin(2 * np.pi * 1.25 * t), 0.5 * np.cos(2 * np.pi * 2.5 * t), 0.1 * t], 1)
    accel = np.stack([0.3 * np.sin(2 * np.pi * 1.25 * t + 1), 0 * t, 9.8 + 0 * t], 1)
    f = stride_features(t, gyro, accel, 0.0, 0.8)
    assert f.valid
    m = fill_env_features(EnvFeatures(), f, 3)
    rec = Recorder(np.zeros(12))
    PolicyCore(rec).step(m)
    assert np.allclose(rec.seen[0][:28], observation(f.vector, np.zeros(12), f.valid)[:28])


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
        t_sent = time.monotonic()
        pub.publish(_msg(np.full(28, 0.2), index=41))
        end = time.monotonic() + 5.0
        while not got and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.005)
        assert got, "no FootPolarAction"
        round_trip_ms = (got[0][0] - t_sent) * 1e3
        m = got[0][1]
        assert m.stride_index == 42
        assert np.allclose(m.rho, OPEN_LOOP_TROT.rho) and np.allclose(m.theta, OPEN_LOOP_TROT.theta)
        assert np.allclose(m.frequency, OPEN_LOOP_TROT.frequency)
        vals = node.diagnostics_values()
        # the node's latency (features in -> action out, in ms) lies within the round trip the probe saw
        # (not a speed target: those are measured by `./nermo bench`)
        assert vals["actions_published"] == 1 and 0.0 < float(vals["latency_ms_max"]) <= round_trip_ms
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


@pytest.mark.parametrize("name, value, match", [
    ("policy", 1, "parameter policy must be a string, got 1"),
    ("deterministic", 1, "parameter deterministic must be true or false, got 1"),
    ("features_timeout", "soon", "parameter features_timeout must be a finite number, got 'soon'"),
    ("steps", 2.5, "parameter steps must be a whole number, got 2.5"),
])
def test_a_parameter_of_the_wrong_type_is_one_clear_error(ros_context, name, value, match):
    with pytest.raises(ValueError, match=match):
        PolicyNode(context=ros_context, parameter_overrides=[Parameter(name, value=value)])


def test_an_integer_is_a_float_parameter(ros_context, tmp_path):
    """-p features_timeout:=5 is 5.0 s (rclpy alone refuses an integer for a float parameter)."""
    node = PolicyNode(context=ros_context, parameter_overrides=[Parameter("features_timeout", value=5)])
    try:
        assert node.train_parameters["features_timeout"] == 5.0
    finally:
        node.destroy_node()


def test_main_reports_a_bad_parameter_in_one_line_and_exits_2(capsys):
    from nermo_policy.policy_node import main
    assert main(["policy_node", "--ros-args", "-p", "policy:=1"]) == 2
    assert main(["policy_node", "--ros-args", "-p", "features_timeout:=never"]) == 2
    assert main(["policy_node", "--ros-args", "-p", "use_sim_time:=5"]) == 2      # rclpy's own check
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all(line.startswith("policy_node: error:") for line in err), err


def _wide_copy(tmp_path, theta_high):
    """policies/ramp5 with its config.yaml claiming a run range of theta [0, theta_high]."""
    import shutil
    from pathlib import Path

    import yaml
    src = Path(__file__).resolve().parents[4] / "policies" / "ramp5"
    dst = tmp_path / "wide"
    shutil.copytree(src, dst)
    cfg = yaml.safe_load((dst / "config.yaml").read_text())
    cfg["action_bounds"] = {"theta": {"low": 0.0, "high": theta_high}}
    (dst / "config.yaml").write_text(yaml.safe_dump(cfg))
    return dst


def test_the_node_maps_a_policy_with_the_action_range_it_was_trained_with(ros_context, tmp_path):
    wide = _wide_copy(tmp_path, 0.9)
    node = PolicyNode(context=ros_context, parameter_overrides=[Parameter("policy", value=str(wide))])
    try:
        assert node.core.bounds.high[4] == pytest.approx(0.9)
        assert node.core.bounds.to_physical(np.ones(12))[4:8] == pytest.approx([0.9] * 4)
    finally:
        node.destroy_node()


def test_online_training_refuses_to_continue_a_policy_in_another_range(ros_context, tmp_path):
    import subprocess
    from pathlib import Path

    from nermo_policy import train as T
    run = tmp_path / "run"
    root = Path(__file__).resolve().parents[4]
    tiny = tmp_path / "tiny.yaml"
    tiny.write_text("ppo: {n_steps: 64, batch_size: 64, n_epochs: 1}\ncheckpoint_every: 128\n")
    r = subprocess.run([str(root / "nermo"), "train", "--terrain", "flat", "--steps", "128", "--seed", "1", "--envs", "1",
                        "--out", str(run), "--config", str(tiny), "--no-progress"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-1500:]
    cfg = tmp_path / "wide.yaml"
    cfg.write_text("action_bounds: {theta: {low: 0.0, high: 0.9}}\n")
    assert T.resolve("flat", str(cfg))["action_bounds"]["theta"]["high"] == 0.9
    with pytest.raises(ValueError, match="was trained with the action range .*set the config's 'action_bounds'"):
        PolicyNode(context=ros_context, parameter_overrides=[
            Parameter("mode", value="train"), Parameter("terrain", value="flat"), Parameter("policy", value=str(run)),
            Parameter("config", value=str(cfg)), Parameter("out", value=str(tmp_path / "online"))])
    assert not (tmp_path / "online").exists()
    # the gait: a continued run keeps its policy's (before: the task file's was recorded, so the
    # new run's policy was later evaluated in another gait than it was trained in)
    import yaml
    run_cfg = yaml.safe_load((run / "config.yaml").read_text())
    run_cfg["gait"] = "walk_step"
    (run / "config.yaml").write_text(yaml.safe_dump(run_cfg))
    node = PolicyNode(context=ros_context, parameter_overrides=[
        Parameter("mode", value="train"), Parameter("terrain", value="flat"), Parameter("policy", value=str(run)),
        Parameter("out", value=str(tmp_path / "online"))])
    try:
        assert node.trainer.cfg["gait"] == "walk_step"
        assert yaml.safe_load((tmp_path / "online" / "config.yaml").read_text())["gait"] == "walk_step"
    finally:
        node.destroy_node()
    cfg.write_text("gait: walk\n")
    with pytest.raises(ValueError, match="was trained with gait walk_step; the config's is walk"):
        PolicyNode(context=ros_context, parameter_overrides=[
            Parameter("mode", value="train"), Parameter("terrain", value="flat"), Parameter("policy", value=str(run)),
            Parameter("config", value=str(cfg)), Parameter("out", value=str(tmp_path / "online2"))])
    # a curriculum stage's keys: the online trainer would record them and not apply them
    for text in (f"init_from: {run}\n", f"init_from: {run}\npolicy: {{reset_log_std: -1.0}}\n"):
        cfg.write_text(text)
        with pytest.raises(ValueError, match="init_from / policy.reset_log_std are for ./nermo train"):
            PolicyNode(context=ros_context, parameter_overrides=[
                Parameter("mode", value="train"), Parameter("terrain", value="flat"),
                Parameter("config", value=str(cfg)), Parameter("out", value=str(tmp_path / "online2"))])
    assert not (tmp_path / "online2").exists()


def test_online_training_continues_a_model_with_the_nodes_own_seed(tmp_path):
    """policy_node mode:=train policy:=RUN continues the SB3 model with the node's `seed`: the
    generators after loading are those of that seed, not of the saved run's (PPO.load reseeds
    with the saved seed unless told otherwise), so two seeds give two runs."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import DummyVecEnv
    from nermo_policy.env import NermoTerrainEnv
    from nermo_policy.policy_node import load_to_continue
    venv = DummyVecEnv([lambda: NermoTerrainEnv(terrain="flat", seed=0, max_strides=2)])
    PPO("MlpPolicy", venv, seed=1, n_steps=16, batch_size=16, device="cpu").save(tmp_path / "parent.zip")
    cfg = {"seed": 7, "ppo": {"learning_rate": 1e-4}}
    model = load_to_continue(tmp_path / "parent.zip", venv, cfg)
    after_load = np.random.rand()
    set_random_seed(7)
    assert model.seed == 7 and model.learning_rate == 1e-4
    assert after_load == np.random.rand()              # numpy's stream is seed 7's
    again = load_to_continue(tmp_path / "parent.zip", venv, dict(cfg, seed=8))
    assert again.seed == 8 and np.random.rand() != after_load
