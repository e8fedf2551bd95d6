"""Policy files: each bad file is one clear PolicyFileError; the weights-only export acts like SB3."""
import numpy as np
import pytest

import stable_baselines3  # noqa: F401  (a pinned requirement: missing is a failure, not a skip)
import gymnasium as gym  # noqa: E402
from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize  # noqa: E402

import nermo_policy  # noqa: E402,F401
from nermo_policy import env as nenv  # noqa: E402
from nermo_policy import policy_io as io  # noqa: E402
from nermo_policy.decoder import OPEN_LOOP_TROT, ActionBounds  # noqa: E402


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """An untrained SB3 PPO (random weights) + VecNormalize with non-trivial statistics."""
    d = tmp_path_factory.mktemp("pol")
    venv = VecNormalize(DummyVecEnv([lambda: gym.make("NermoTerrain-v0", terrain="flat", seed=0)]), clip_obs=5.0)
    rng = np.random.default_rng(1)
    venv.obs_rms.mean = rng.normal(size=40)
    venv.obs_rms.var = rng.uniform(0.1, 4.0, size=40)
    model = PPO("MlpPolicy", venv, seed=0, device="cpu", n_steps=64, batch_size=32,
                policy_kwargs={"net_arch": dict(pi=[32, 16], vf=[32])})
    with __import__("torch").no_grad():                  # make the action mean non-trivial
        model.policy.action_net.weight.mul_(150.0)    # SB3 initialises it with gain 0.01
        model.policy.action_net.bias.add_(0.3)
    model.save(d / io.MODEL_FILE)
    venv.save(str(d / io.VECNORM_FILE))
    venv.close()
    return d


def test_obs_size_matches_env():
    assert io.OBS_SIZE == nenv.OBS_SIZE and io.FEATURE_SIZE == nenv.FEATURE_SIZE


def test_export_gives_the_same_actions(run_dir, tmp_path):
    sb3 = io.load_policy(run_dir)
    assert isinstance(sb3, io.Sb3Policy) and sb3.obs_norm.clip == 5.0
    out = io.export_npz(sb3, tmp_path / "p.npz")
    npz = io.load_policy(out)
    rng = np.random.default_rng(2)
    obs = rng.normal(scale=3.0, size=(300, 40)).astype(np.float32)
    a = np.array([sb3.act(o) for o in obs])
    b = np.array([npz.act(o) for o in obs])
    assert a.std() > 0.05                                   # not a constant: the test can fail
    assert np.abs(a).max() <= 1.0 and (np.abs(a) == 1.0).any()   # the clip to the action box is exercised
    np.testing.assert_allclose(a, b, atol=1e-5)
    # without the normalisation the actions differ: the statistics are really applied
    raw = io.NumpyMlpPolicy(npz.weights, npz.biases, npz.activation, None)
    assert np.abs(np.array([raw.act(o) for o in obs]) - b).max() > 1e-2


def test_open_loop_policy_is_the_trot():
    a = io.load_policy("open-loop").act(np.zeros(40))
    np.testing.assert_allclose(ActionBounds.load().to_physical(a), OPEN_LOOP_TROT.as_vector(), atol=1e-6)


def test_bad_policy_files(run_dir, tmp_path):
    with pytest.raises(io.PolicyFileError, match="no policy at"):
        io.load_policy(tmp_path / "nothing.zip")
    corrupt = tmp_path / "corrupt.zip"
    corrupt.write_bytes((run_dir / io.MODEL_FILE).read_bytes()[:500])
    with pytest.raises(io.PolicyFileError, match="not a zip file"):
        io.load_policy(corrupt)
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not numpy at all")
    with pytest.raises(io.PolicyFileError, match="numpy cannot read it as an .npz archive"):
        io.load_policy(junk)
    with pytest.raises(io.PolicyFileError, match="unknown policy file type"):
        io.load_policy(_touch(tmp_path / "p.txt"))
    # missing normalisation statistics
    lonely = tmp_path / "lonely"
    lonely.mkdir()
    (lonely / io.MODEL_FILE).write_bytes((run_dir / io.MODEL_FILE).read_bytes())
    with pytest.raises(io.PolicyFileError, match="missing normalisation statistics"):
        io.load_policy(lonely)
    with pytest.raises(io.PolicyFileError, match="missing normalisation statistics"):
        io.load_policy(lonely / io.MODEL_FILE)
    with pytest.raises(io.PolicyFileError, match="no model.zip or policy.npz"):
        io.load_policy(tmp_path)


def _touch(p):
    p.write_text("x")
    return p


def test_wrong_observation_size(tmp_path):
    model = PPO("MlpPolicy", gym.make("Pendulum-v1"), device="cpu", n_steps=64, batch_size=32)
    model.save(tmp_path / "pendulum.zip")
    with pytest.raises(io.PolicyFileError, match="observation size 3 and action size 1; NermoTerrain-v0 needs 40 and 12"):
        io.load_policy(tmp_path / "pendulum.zip")
    # an npz whose MLP takes 3 numbers
    w = {"format": np.array(io.NPZ_FORMAT), "n_layers": np.array(2), "activation": np.array("tanh"),
         "w0": np.zeros((8, 3)), "b0": np.zeros(8), "w1": np.zeros((12, 8)), "b1": np.zeros(12),
         "norm_obs": np.array(False), "obs_mean": np.zeros(3), "obs_var": np.ones(3),
         "clip_obs": np.array(10.0), "epsilon": np.array(1e-8)}
    np.savez(tmp_path / "small.npz", **w)
    with pytest.raises(io.PolicyFileError, match="observation size 3"):
        io.load_policy(tmp_path / "small.npz")


def test_export_cli_writes_the_train_state_of_a_run(run_dir, tmp_path):
    import subprocess
    import sys
    r = subprocess.run([sys.executable, "-m", "nermo_cli", "export", "--policy", str(run_dir), "--out",
                        str(tmp_path / "p.npz"), "--train-state", str(tmp_path / "ts.npz")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    state = io.load_train_state(tmp_path / "ts.npz")
    model = PPO.load(run_dir / io.MODEL_FILE, device="cpu")
    want = model.policy.state_dict()
    assert state.params.keys() == want.keys() and "log_std" in want
    for k, v in want.items():
        assert np.array_equal(state.params[k], v.numpy()), k
    stats = VecNormalize.load(str(run_dir / io.VECNORM_FILE), DummyVecEnv([lambda: gym.make("NermoTerrain-v0")]))
    assert np.array_equal(state.obs_mean, stats.obs_rms.mean) and state.obs_count == stats.obs_rms.count
    r = subprocess.run([sys.executable, "-m", "nermo_cli", "export", "--policy", str(run_dir / io.MODEL_FILE),
                        "--out", str(tmp_path / "q.npz"), "--train-state", str(tmp_path / "q_ts.npz")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "needs a run directory" in r.stderr
    assert not (tmp_path / "q.npz").exists()


def test_shipped_train_states_are_the_shipped_policies():
    """Each policies/<name>/train_state.npz holds the actor and statistics of its policy.npz."""
    from pathlib import Path
    shipped = sorted((Path(__file__).resolve().parents[4] / "policies").glob("*/train_state.npz"))
    assert len(shipped) >= 4
    for ts in shipped:
        state, pol = io.load_train_state(ts), io.load_npz(ts.with_name(io.NPZ_FILE))
        actor = [state.params[f"mlp_extractor.policy_net.{2 * i}.weight"] for i in range(len(pol.weights) - 1)]
        actor.append(state.params["action_net.weight"])
        for w_state, w_pol in zip(actor, pol.weights):
            assert np.array_equal(w_state.astype(np.float64), w_pol), ts
        assert np.array_equal(state.params["action_net.bias"].astype(np.float64), pol.biases[-1]), ts
        assert np.array_equal(state.obs_mean, pol.obs_norm.mean) and np.array_equal(state.obs_var, pol.obs_norm.var), ts


def _shipped_arrays():
    from pathlib import Path
    with np.load(Path(__file__).resolve().parents[4] / "policies" / "stairs15" / io.NPZ_FILE) as z:
        return {k: z[k] for k in z.files}


def _set(key, value):
    return lambda a: a.__setitem__(key, value)


def _nan_in(key):
    def mutate(a):
        a[key] = a[key].astype(np.float64)
        a[key].flat[3] = np.nan
    return mutate


# a file that loads without complaint until it acts (NaN -> 0 actions, a NaN-normalised
# observation, a traceback on the first act) must be refused on load, naming what is wrong
BAD_NPZ = [
    ("NaN weight", _nan_in("w1"), "w1 holds 1 non-finite value"),
    ("inf bias", _set("b0", np.full(64, np.inf)), "b0 holds 64 non-finite value"),
    ("NaN obs mean", _nan_in("obs_mean"), "obs_mean holds 1 non-finite value"),
    ("negative variance", lambda a: a["obs_var"].__setitem__(5, -0.5), r"obs_var\[5\] = -0.5 < 0; variances must be >= 0"),
    ("no layers", _set("n_layers", np.array(0)), "n_layers must be an integer >= 1"),
    ("fractional layers", _set("n_layers", np.array(2.5)), "n_layers must be an integer >= 1"),
    ("layers not arrays", _set("n_layers", np.array([3, 3])), "n_layers must be an integer >= 1"),
    ("bias of the wrong shape", _set("b1", np.zeros(7)), r"b1 has shape \(7,\); w1 \(64, 64\) needs \(64,\)"),
    ("2-D bias", _set("b2", np.zeros((12, 1))), "b2 must be a 1-D array of numbers"),
    ("1-D weights", _set("w0", np.zeros(40)), "w0 must be a 2-D array of numbers"),
    ("text weights", _set("w0", np.full((64, 40), "x")), "w0 must be a 2-D array of numbers"),
    ("shapes that do not chain", _set("w1", np.zeros((64, 32))), r"layer 1 shape \(64, 32\) does not follow \(64, 40\)"),
    ("statistics of another size", _set("obs_var", np.ones(39)), "normalisation statistics for 40 observations"),
    ("NaN clip", _set("clip_obs", np.array(np.nan)), "need clip_obs > 0"),
    ("clip as an array", _set("clip_obs", np.ones(3)), "malformed nermo-policy-mlp-v1 file"),
    ("unknown activation", _set("activation", np.array("gelu")), "unknown activation 'gelu'"),
]


def test_the_shipped_export_is_what_the_bad_cases_start_from(tmp_path):
    a = _shipped_arrays()
    assert int(a["n_layers"]) == 3 and a["w0"].shape == (64, 40) and a["w2"].shape == (12, 64)
    assert io.load_npz(_write(a, tmp_path / "ok.npz")).act(np.zeros(40)).shape == (12,)


def _write(arrays, path):
    np.savez(path, **arrays)
    return path


@pytest.mark.parametrize("case, mutate, needle", BAD_NPZ, ids=[c[0] for c in BAD_NPZ])
def test_a_bad_npz_is_refused_on_load(case, mutate, needle, tmp_path):
    a = _shipped_arrays()
    mutate(a)
    with pytest.raises(io.PolicyFileError, match=needle) as err:
        io.load_policy(_write(a, tmp_path / "bad.npz"))
    assert "\n" not in str(err.value) and str(tmp_path / "bad.npz") in str(err.value)


def test_eval_cli_refuses_a_nan_policy_in_one_line(tmp_path, capsys):
    from nermo_cli.__main__ import main
    a = _shipped_arrays()
    _nan_in("w0")(a)
    bad = _write(a, tmp_path / "nan.npz")
    rc = main(["eval", "--policy", str(bad), "--terrain", "flat", "--episodes", "1", "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "w0 holds 1 non-finite value" in err[0]


def test_a_policy_acts_in_the_action_range_it_was_trained_with(tmp_path, capsys):
    """evaluate, walked_line, fall_report (evaluation_env) and policy_node map a policy's
    normalised action with its run's range (config.yaml 'action_bounds'); a bad one is one line."""
    import shutil
    from pathlib import Path

    import yaml
    from nermo_cli.__main__ import main
    from nermo_policy.evaluate import evaluation_env
    root = Path(__file__).resolve().parents[4]
    table = ActionBounds.load()
    shipped = root / "policies" / "ramp5"
    assert np.array_equal(io.trained_action_bounds(shipped).high, table.high)      # no key: the table's range
    wide = tmp_path / "wide"
    shutil.copytree(shipped, wide)
    cfg = yaml.safe_load((wide / "config.yaml").read_text())
    cfg["action_bounds"] = {"theta": {"low": 0.0, "high": 0.9}}
    (wide / "config.yaml").write_text(yaml.safe_dump(cfg))
    policy = io.load_policy(wide)
    assert io.trained_action_bounds(wide).high[4] == pytest.approx(0.9)
    env = evaluation_env(policy, "flat", seed=0)
    assert env.bounds.to_physical(np.ones(12))[4:8] == pytest.approx([0.9] * 4)
    assert evaluation_env(io.load_policy(shipped), "flat", seed=0).bounds.high[4] == pytest.approx(table.high[4])
    from nermo_policy.evaluate import evaluate
    res = evaluate(policy, "flat", episodes=1, progress=False, max_strides=2)
    assert res["action_bounds"]["theta"] == {"low": 0.0, "high": 0.9}          # the result says what it ran with
    cfg["action_bounds"] = {"theta": {"low": 0.0, "high": 3.0}}
    (wide / "config.yaml").write_text(yaml.safe_dump(cfg))
    rc = main(["eval", "--policy", str(wide), "--terrain", "flat", "--episodes", "1", "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "outside the limits" in err[0] and str(wide / "config.yaml") in err[0]


def test_a_batch_of_observations_gives_each_row_its_own_action():
    """A vectorised env hands the policy (N, 40): each row acts exactly as it would alone."""
    from pathlib import Path
    root = Path(__file__).resolve().parents[4]
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(5, 40)).astype(np.float32)
    for policy in (io.load_policy(root / "policies/stairs10"), io.OpenLoopPolicy()):
        batch = policy.act(obs)
        assert batch.shape == (5, 12)
        for row, a in zip(obs, batch):
            assert np.array_equal(policy.act(row), a)


def test_every_kind_of_policy_pickles_to_the_same_actions(run_dir, tmp_path):
    """eval --workers sends the policy to other processes: an SB3 one as its file paths (loaded
    again there), a numpy or open-loop one as it is; each acts bit for bit as the original."""
    import pickle
    sb3 = io.load_policy(run_dir)
    npz = io.load_policy(io.export_npz(sb3, tmp_path / "p.npz"))
    relu = io.NumpyMlpPolicy(npz.weights, npz.biases, "relu", npz.obs_norm)
    obs = np.random.default_rng(3).normal(scale=3.0, size=(50, 40)).astype(np.float32)
    for policy in (sb3, npz, relu, io.load_policy("open-loop")):
        again = pickle.loads(pickle.dumps(policy))
        assert type(again) is type(policy)
        assert np.array_equal(again.act(obs), policy.act(obs)), policy.describe()
    assert pickle.loads(pickle.dumps(sb3)).obs_norm is not None          # the statistics came along
    # an SB3 policy whose statistics are not in a file cannot be rebuilt elsewhere: an error, not other actions
    detached = io.Sb3Policy(sb3.model, sb3.obs_norm, sb3.source)
    with pytest.raises(TypeError, match="cannot be sent to another process"):
        pickle.dumps(detached)


def test_a_checkpoint_is_run_with_its_runs_gait_and_action_range(run_dir, tmp_path):
    """RUN/checkpoints/model_<N>_steps.zip belongs to RUN: its config.yaml (gait, action range)
    is RUN's (before: none was found, so a 15 mm checkpoint was evaluated in the task file's walk
    with the table's range, and counted as trained on nothing)."""
    import shutil
    from pathlib import Path

    import yaml
    from nermo_policy.evaluate import evaluation_env
    root = Path(__file__).resolve().parents[4]
    run = tmp_path / "run"
    (run / io.CHECKPOINTS_DIR).mkdir(parents=True)
    cfg = yaml.safe_load((root / "policies" / "stairs15" / "config.yaml").read_text())
    cfg["action_bounds"] = {"theta": {"low": 0.0, "high": 0.8}}
    (run / io.CONFIG_FILE).write_text(yaml.safe_dump(cfg))
    ckpt = run / io.CHECKPOINTS_DIR / "model_256_steps.zip"
    shutil.copy(run_dir / io.MODEL_FILE, ckpt)
    shutil.copy(run_dir / io.VECNORM_FILE, run / io.CHECKPOINTS_DIR / "model_vecnormalize_256_steps.pkl")
    assert io.trained_gait(ckpt) == io.trained_gait(run) == "walk_step_surge"
    assert io.trained_action_bounds(ckpt).high[4] == pytest.approx(0.8)
    assert io.training_config(ckpt)["terrain"] == "stairs:step_height=0.015"
    env = evaluation_env(io.load_policy(ckpt), "flat", seed=0)
    assert env.gait == "walk_step_surge" and env.bounds.high[4] == pytest.approx(0.8)
    # a folder that only happens to be called checkpoints, with no run above it, has no config
    loose = tmp_path / "loose" / io.CHECKPOINTS_DIR
    loose.mkdir(parents=True)
    shutil.copy(run_dir / io.MODEL_FILE, loose / "model.zip")
    assert io.training_config(loose / "model.zip") == {} and io.trained_gait(loose / "model.zip") is None
