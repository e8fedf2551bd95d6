"""NermoTerrain-v0: Gymnasium API conformance, determinism, the open-loop trot walks."""
import numpy as np
import pytest

import gymnasium as gym
from gymnasium.utils.env_checker import check_env  # noqa: E402

import nermo_policy  # noqa: E402,F401  (registers the env)
from nermo_policy.decoder import CONTROL_DT, OPEN_LOOP_TROT, ActionBounds  # noqa: E402
from nermo_policy.env import OBS_SIZE, NermoTerrainEnv  # noqa: E402

TROT = ActionBounds.load().to_normalised(OPEN_LOOP_TROT.as_vector()).astype(np.float32)


def test_registered_and_passes_check_env():
    env = gym.make("NermoTerrain-v0", terrain="flat", seed=0, max_strides=5)
    assert env.observation_space.shape == (OBS_SIZE,) == (40,)
    assert env.action_space.shape == (12,)
    check_env(env.unwrapped, skip_render_check=True)


def test_same_seed_same_observations_and_start_in_zone():
    def rollout(seed):
        env = NermoTerrainEnv(terrain="stairs:step_height=0.01", seed=seed, max_strides=4)
        obs, info = env.reset(seed=seed)
        out = [obs]
        rng = np.random.default_rng(7)
        for _ in range(4):
            obs, r, te, tr, info = env.step(rng.uniform(-1, 1, 12).astype(np.float32))
            out.append(np.r_[obs, r])
        return np.concatenate(out), env
    a, env = rollout(3)
    b, _ = rollout(3)
    c, _ = rollout(4)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    (cx, cy), (sx, sy) = env.terrain.start_zone["center"], env.terrain.start_zone["size"]
    starts = [env.reset(seed=s)[1]["start"] for s in range(20)]
    xs, ys = np.array([s[0] for s in starts]), np.array([s[1] for s in starts])
    assert np.all(np.abs(xs - cx) <= sx / 2) and np.all(np.abs(ys - cy) <= sy / 2)
    assert np.ptp(xs) > sx / 3 and np.ptp(ys) > sy / 3          # spread over the zone


def test_observation_holds_features_and_previous_action():
    env = NermoTerrainEnv(terrain="flat", seed=0, max_strides=3)
    obs, info = env.reset(seed=0)
    assert info["features_valid"]
    assert np.allclose(obs[28:], env.bounds.to_normalised([0] * 8 + [1.25] * 4))   # standing: rho=theta=0
    obs, r, te, tr, info = env.step(TROT)
    assert np.allclose(obs[28:], TROT)
    assert info["features_valid"] and np.any(obs[:28] != 0)
    for key in ("reward_total", "reward_fall", "reward_L0", "reward_L1", "reward_forward_velocity", "progress",
                "lateral_offset", "fell", "success", "sim_time", "divergences"):
        assert key in info
    assert info["reward_total"] == pytest.approx(r)


def test_open_loop_trot_advances_on_flat_ground():
    env = NermoTerrainEnv(terrain="flat", seed=0, max_strides=12)
    env.reset(seed=0, options={"start": (0.0, 0.0, 0.0)})
    rewards, progress = [], []
    for _ in range(12):
        obs, r, te, tr, info = env.step(TROT)
        rewards.append(r)
        progress.append(info["progress"])
        assert not info["fell"]
    per_stride = np.diff(progress)[2:]
    assert np.mean(per_stride) > 0.05                      # >= 5 cm/stride: 3 m within 60 strides
    assert np.mean(rewards[2:]) > 0.3                      # clearly positive reward


def test_standing_still_is_rewarded_below_walking():
    env = NermoTerrainEnv(terrain="flat", seed=0, max_strides=6)
    env.reset(seed=0, options={"start": (0.0, 0.0, 0.0)})
    stand = env.bounds.to_normalised([0] * 8 + [1.25] * 4).astype(np.float32)
    rewards = [env.step(stand)[1] for _ in range(4)]
    assert max(rewards) < 0


def test_bad_terrain_and_task_give_clear_errors():
    from nermo_sim import TerrainSpecError
    from nermo_policy.reward import TaskFileError
    with pytest.raises(TerrainSpecError):
        NermoTerrainEnv(terrain="moon")
    with pytest.raises(TaskFileError):
        NermoTerrainEnv(terrain="flat", task="/nonexistent/task.yaml")
    with pytest.raises(ValueError, match="terrain must be a spec string"):
        NermoTerrainEnv(terrain=3)
    for seed in ("0", -1, 1.5, True):
        with pytest.raises(ValueError, match="seed must be a whole number >= 0 or None"):
            NermoTerrainEnv(terrain="flat", seed=seed)


def test_the_last_step_of_an_episode_says_is_success_as_sb3_expects():
    """SB3 logs rollout/success_rate from info['is_success'] at an episode's end."""
    env = NermoTerrainEnv(terrain="flat", seed=0, max_strides=2)
    env.reset(seed=0)
    _, _, term, trunc, info = env.step(np.zeros(12))
    assert not (term or trunc) and "is_success" not in info
    _, _, term, trunc, info = env.step(np.zeros(12))
    assert trunc and info["is_success"] is False and info["success"] is False


def test_episodes_after_the_first_draw_new_starts_from_the_constructor_seed():
    """Regression: resets without a seed must continue the seeded stream, not restart it
    (each training worker would otherwise see one start and one noise seed forever)."""
    def starts(seed):
        env = NermoTerrainEnv(terrain="flat", seed=seed, max_strides=1)
        out = []
        for _ in range(3):
            out.append(env.reset()[1]["start"])
            done = False
            while not done:
                _, _, term, trunc, _ = env.step(env.action_space.sample() * 0)
                done = term or trunc
        return out
    a = starts(5)
    assert len({tuple(s) for s in a}) == 3, a          # three different starts
    assert a == starts(5)                               # and the same three for the same seed


def test_a_terrain_mix_draws_its_terrains_from_the_seed_and_keeps_one_family():
    mix = ["stairs:step_height=0.015", "stairs:step_height=0.015,tread=0.1"]

    def terrains(seed):
        env = NermoTerrainEnv(terrain=mix, seed=seed, max_strides=1)
        out = []
        for _ in range(12):
            _, info = env.reset()
            out.append(info["terrain"])
            assert str(env.terrain.spec) == info["terrain"] and env.sim.terrain is env.terrain
            _, _, _, _, info = env.step(env.action_space.sample() * 0)
            assert info["terrain"] == out[-1]
        return out
    a = terrains(1)
    assert a == terrains(1)                         # same seed, same terrains
    assert set(a) == set(mix)                       # both drawn (p = 2 * 0.5^12 that this fails by chance)
    assert a != terrains(2)
    # a one-element mix is the plain terrain: the same random stream, the same episodes
    obs_single = NermoTerrainEnv(terrain=mix[0], seed=3, max_strides=1).reset()[0]
    obs_mix1 = NermoTerrainEnv(terrain=mix[:1], seed=3, max_strides=1).reset()[0]
    assert np.array_equal(obs_single, obs_mix1)
    with pytest.raises(ValueError, match="one family"):
        NermoTerrainEnv(terrain=["stairs:step_height=0.01", "ramp:slope_deg=5"])
    with pytest.raises(ValueError, match="empty terrain mix"):
        NermoTerrainEnv(terrain=[])


def _episode_record(env, seed, strides):
    """Everything the env hands a learner over `strides` random strides (resets included)."""
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    out = [(obs, info)]
    for _ in range(strides):
        step = env.step(rng.uniform(-1.0, 1.0, 12).astype(np.float32))
        out.append(step)
        if step[2] or step[3]:
            out.append(env.reset())
    return out


def _assert_identical(a, b):
    if isinstance(a, (tuple, list)):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            _assert_identical(x, y)
    elif isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            _assert_identical(a[k], b[k])
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype
        np.testing.assert_array_equal(a, b)
    else:
        assert type(a) is type(b) and (a == b or (a != a and b != b)), (a, b)


@pytest.mark.parametrize("terrain", ["stairs:step_height=0.015", "spiral:step_height=0.015",
                                     ["ramp:slope_deg=5", "ramp:slope_deg=10"]])
def test_strides_stepped_as_one_block_are_the_strides_stepped_tick_by_tick(terrain):
    # the env steps each stride through Simulation.step_block; tick_by_tick is the path a
    # hook on sim.step needs: both must be the same episodes, bit for bit and type for type
    records = []
    for tick_by_tick in (True, False):
        env = NermoTerrainEnv(terrain, seed=5)
        env.tick_by_tick = tick_by_tick
        records.append(_episode_record(env, 11, 70))
    _assert_identical(*records)


def test_one_observation_rule_and_one_size_for_every_consumer(monkeypatch):
    """The observation is built by protocol.observation everywhere (env, online env, policy_node) and
    its sizes are defined once, from nermo_perception's state and the decoder's action."""
    from nermo_perception import STATE_SIZE
    from nermo_policy import env as nenv, policy_io, protocol, topic_env
    from nermo_policy.decoder import ACTION_SIZE
    assert protocol.FEATURE_SIZE == STATE_SIZE and protocol.OBS_SIZE == STATE_SIZE + ACTION_SIZE == 40
    for m in (nenv, policy_io, topic_env):
        assert (m.FEATURE_SIZE, m.OBS_SIZE) == (protocol.FEATURE_SIZE, protocol.OBS_SIZE)
    assert topic_env.observation is protocol.observation
    calls = []
    monkeypatch.setattr(nenv, "observation", lambda *a: calls.append(a) or protocol.observation(*a))
    env = NermoTerrainEnv(terrain="flat", seed=0, max_strides=2)
    obs, info = env.reset(seed=0)
    obs2, *_ = env.step(TROT)
    assert len(calls) == 2 and calls[0][2] is info["features_valid"] is True
    assert np.array_equal(obs2[28:], TROT)


def test_non_finite_actions_are_counted_in_info():
    env = NermoTerrainEnv(terrain="flat", seed=0, max_strides=4)
    env.reset(seed=0)
    nan = TROT.copy()
    nan[3] = np.nan
    inf = TROT.copy()
    inf[0] = np.inf
    counts = [env.step(a)[4]["nonfinite_actions"] for a in (TROT, nan, TROT, inf)]
    assert counts == [0, 1, 1, 2]
    env.reset(seed=1)
    assert env.step(TROT)[4]["nonfinite_actions"] == 0       # per episode


@pytest.mark.parametrize("tick_by_tick", [True, False], ids=["tick_by_tick", "step_block"])
def test_observation_is_the_perception_of_the_simulated_imu_stream(tick_by_tick):
    """What the policy sees in training is what the ROS nodes would give it: obs[:28] is
    nermo_perception.stride_features of exactly the GY-521 samples the env's Simulation produced
    in the stride (stamps in [previous_start, start) of the decoder's stride event, as
    decoder_node publishes it), and matches perception_node's path (StrideWindower.window on the
    whole stream); obs[28:] is the previous action clipped to [-1, 1] (the standing action after
    reset). The samples are recorded by hooks on sim.step / sim.step_block, in both stepping modes.

    The windower's result is compared to 1e-6, not bit for bit: it interpolates onto the nominal
    grid with one neighbour sample past the window, while the stamps sit ~1e-13 s off the grid
    (t - 1000 s, Simulation.TIME_ORIGIN), so its float64 features differ by ~1e-9 and can round
    to the neighbouring float32 (1 ulp, ~1e-7)."""
    from nermo_perception import StrideWindower, stride_features
    env = NermoTerrainEnv(terrain="flat", seed=0, max_strides=4)
    env.tick_by_tick = tick_by_tick
    sim, dec = env.sim, env.decoder
    samples, strides = [], []           # (stamp, gyro, accel) as sim_node publishes them; StrideInfo
    inner_step, inner_block, inner_tick = sim.step, sim.step_block, dec.tick

    def step(targets=None):
        res = inner_step(targets)
        assert not res.diverged
        samples.append((float(res.imu.stamp), np.array(res.imu.gyro, float), np.array(res.imu.accel, float)))
        return res

    def step_block(rows):
        blk = inner_block(rows)
        assert not blk.diverged
        samples.extend((float(t), np.array(y[:3], float), np.array(y[3:], float)) for t, y in zip(blk.stamps, blk.imu))
        return blk

    def tick(now):
        out = inner_tick(now)
        if out.stride is not None:
            strides.append(out.stride)
        return out
    sim.step, sim.step_block, dec.tick = step, step_block, tick

    # the standing action (rho = theta = 0, 1.25 Hz) normalised by hand: x -> 2 (x - low) / (high - low) - 1
    b = env.bounds
    prev = 2.0 * (np.r_[np.zeros(8), np.full(4, 1.25)] - b.low) / (b.high - b.low) - 1.0
    actions = [TROT.copy() for _ in range(3)]
    actions[1][0], actions[1][5] = 1.6, -1.4            # out of range: the env clips them
    actions[2][3] = 7.0
    obs, _ = env.reset(seed=0, options={"start": (0.0, 0.0, 0.0)})
    for k in range(len(actions) + 1):
        if k:
            obs, _, te, tr, _ = env.step(actions[k - 1])
            assert not (te or tr)
            prev = np.clip(actions[k - 1], -1.0, 1.0)
        assert obs.dtype == np.float32 and obs.shape == (40,)
        event = strides[-1]                             # the boundary that ended the observed stride
        assert event.stride_index == k + 1
        t0, t1 = event.previous_start, event.start
        stamps = np.array([s[0] for s in samples])
        inside = (stamps >= t0 - CONTROL_DT / 2) & (stamps < t1 - CONTROL_DT / 2)    # one sample per tick
        # one sample per control tick of the stride; the standing stride after reset lacks the
        # one stamped at its start (no tick ran before the reset instant)
        assert inside.sum() == round((t1 - t0) / CONTROL_DT) - (k == 0)
        gyro = np.array([s[1] for s in samples])[inside]
        accel = np.array([s[2] for s in samples])[inside]
        feats = stride_features(stamps[inside], gyro, accel, t0, t1, 1.0 / CONTROL_DT)
        assert feats.valid
        assert np.array_equal(obs[:28], feats.vector.astype(np.float32))
        windower = StrideWindower()                     # perception_node: every sample pushed, cut at the event
        for t, g, a in samples:
            windower.push(t, g, a)
        node = windower.window(t0, t1)
        assert node.valid and node.sample_count == inside.sum()
        assert np.allclose(obs[:28], node.vector, rtol=0, atol=1e-6)
        assert np.array_equal(obs[28:], prev.astype(np.float32))
