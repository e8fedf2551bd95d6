"""./nermo train: a tiny run writes every artefact; same seed + config -> the same first update;
the saved config.yaml reproduces the run's config; bad config keys are one clear error."""
import csv
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

import stable_baselines3  # noqa: F401  (a pinned requirement: missing is a failure, not a skip)
from nermo_policy import train as T  # noqa: E402

ROOT = Path(__file__).resolve().parents[4]
TINY = {"ppo": {"n_steps": 128, "batch_size": 64, "n_epochs": 2}, "checkpoint_every": 256}


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("train")
    cfg = d / "tiny.yaml"
    cfg.write_text(yaml.safe_dump(TINY))
    out = d / "run"
    r = subprocess.run([str(ROOT / "nermo"), "train", "--terrain", "flat", "--steps", "512", "--seed", "5",
                        "--envs", "2", "--out", str(out), "--config", str(cfg), "--no-progress"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    return out


def test_tiny_run_writes_every_artefact(run_dir):
    for f in ("config.yaml", "model.zip", "vecnormalize.pkl", "policy.npz", "train_state.npz", "logs/progress.csv",
              "checkpoints/model_256_steps.zip", "checkpoints/model_vecnormalize_256_steps.pkl",
              "monitor/env0.monitor.csv", "monitor/env1.monitor.csv"):
        assert (run_dir / f).is_file(), f
    assert list((run_dir / "logs").glob("events.out.tfevents.*")), "no TensorBoard file"
    cfg = yaml.safe_load((run_dir / "config.yaml").read_text())
    assert cfg["terrain"] == "flat" and cfg["seed"] == 5 and cfg["n_envs"] == 2 and cfg["total_timesteps"] == 512
    assert cfg["ppo"]["n_steps"] == 128 and cfg["ppo"]["learning_rate"] == pytest.approx(3e-4)
    assert "--steps 512" in cfg["meta"]["command"]
    commit = cfg["meta"]["git_commit"]          # this checkout's HEAD ("unknown" only without git, e.g. in the image)
    assert re.fullmatch(r"[0-9a-f]{40}(-dirty)?", commit) if (ROOT / ".git").exists() else commit == "unknown", commit
    rows = list(csv.DictReader(line for line in open(run_dir / "monitor/env0.monitor.csv") if not line.startswith("#")))
    assert rows and {"r", "l", "success", "progress"} <= set(rows[0])
    assert all(1 <= int(r["l"]) <= 60 for r in rows)


def test_a_run_takes_whole_updates_and_its_log_ends_there(run_dir):
    # what the progress bar counts to: total_timesteps rounded up to n_steps x n_envs
    cfg = {"total_timesteps": 600, "n_envs": 2, "ppo": {"n_steps": 256}}
    assert T.strides_trained(cfg) == 1024
    assert T.strides_trained({**cfg, "total_timesteps": 512}) == 512
    assert T.strides_trained({**cfg, "total_timesteps": 513, "n_envs": 8, "ppo": {"n_steps": 64}}) == 1024
    saved = yaml.safe_load((run_dir / "config.yaml").read_text())
    rows = list(csv.DictReader(open(run_dir / "logs/progress.csv")))
    assert int(rows[-1]["time/total_timesteps"]) == T.strides_trained(saved) == 512


def test_saved_config_reproduces_the_resolved_config(run_dir):
    saved = yaml.safe_load((run_dir / "config.yaml").read_text())
    again = T.resolve(config=str(run_dir / "config.yaml"))
    strip = lambda c: {k: v for k, v in c.items() if k != "meta"}  # noqa: E731
    assert strip(again) == strip(saved)
    cli = T.resolve(config=str(run_dir / "config.yaml"), seed=9)
    assert cli["seed"] == 9 and cli["ppo"] == saved["ppo"]


def _first_update(out):
    rows = list(csv.DictReader(open(out / "logs/progress.csv")))
    row = next(r for r in rows if r.get("train/loss"))
    return {k: float(v) for k, v in row.items() if k.startswith("train/") and v}


def test_same_seed_same_first_update(tmp_path):
    cfg = T.resolve("flat", None, seed=11, n_envs=1, total_timesteps=128, checkpoint_every=10_000)
    cfg["ppo"].update(n_steps=64, batch_size=32, n_epochs=1)
    a = _first_update(T.train(cfg, tmp_path / "a", progress_bar=False))
    b = _first_update(T.train(cfg, tmp_path / "b", progress_bar=False))
    assert a and a == b
    cfg["seed"] = 12
    c = _first_update(T.train(cfg, tmp_path / "c", progress_bar=False))
    assert c["train/loss"] != a["train/loss"]


def test_config_errors_are_one_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("ppo:\n  lerning_rate: 0.001\n")
    with pytest.raises(T.ConfigError, match=r"unknown key 'ppo.lerning_rate'; allowed in ppo: learning_rate"):
        T.resolve("flat", str(bad))
    bad.write_text("n_envs: two\n")
    with pytest.raises(T.ConfigError, match="'n_envs' must be int"):
        T.resolve("flat", str(bad))
    bad.write_text("ppo: {gamma: 1.5}\n")
    with pytest.raises(T.ConfigError, match=r"'ppo.gamma' must be in \(0, 1\]"):
        T.resolve("flat", str(bad))
    with pytest.raises(T.ConfigError, match="no terrain"):
        T.resolve(None, None)
    examples = {"flat": "flat", "ramp": "ramp:slope_deg=5", "stairs": "stairs:step_height=0.01", "spiral": "spiral"}
    assert set(T.FAMILIES) == set(examples)          # a new terrain family needs its files (and a line here)
    for fam in T.FAMILIES:                          # the shipped files are valid and complete
        T.resolve(examples[fam])


def test_the_variant_config_in_docs_extending_resolves_as_its_comments_say(tmp_path):
    doc = (Path(__file__).resolve().parents[4] / "docs" / "extending.md").read_text()
    text = re.search(r"```yaml\n# runs/stairs10_forward_k4.yaml\n(.*?)```", doc, re.S).group(1)
    (tmp_path / "variant.yaml").write_text(text)
    cfg = T.resolve(None, str(tmp_path / "variant.yaml"))
    stairs = T.resolve("stairs:step_height=0.01")
    assert cfg["terrain"] == "stairs:step_height=0.01" and cfg["gait"] == "walk_step" and cfg["n_envs"] == 8
    assert cfg["terrain_mix"] == ["stairs:step_height=0.01", "stairs:step_height=0.0125"]
    # key by key: k changed, the other constants the task file's
    assert cfg["task"]["sub_rewards"]["forward_velocity"] == {**stairs["task"]["sub_rewards"]["forward_velocity"],
                                                              "k": 4.0}
    assert cfg["task"]["fall"]["penalty"] == -30.0 and cfg["task"]["fall"]["roll_rate"] == stairs["task"]["fall"]["roll_rate"]


@pytest.mark.parametrize("text, match", [
    ("ppo: {clip_range: -0.2}\n", r"'ppo\.clip_range' must be > 0, got -0\.2"),
    ("ppo: {ent_coef: -1}\n", r"'ppo\.ent_coef' must be >= 0, got -1"),
    ("ppo: {vf_coef: -0.5}\n", r"'ppo\.vf_coef' must be >= 0, got -0\.5"),
    ("ppo: {max_grad_norm: 0}\n", r"'ppo\.max_grad_norm' must be > 0, got 0"),
    ("ppo: {target_kl: -0.01}\n", r"'ppo\.target_kl' must be > 0, got -0\.01"),
    ("ppo: {learning_rate: .inf}\n", r"'ppo\.learning_rate' must be a finite number, got inf"),
    ("ppo: {learning_rate: 1e-4}\n", r"must be float, got '1e-4' \(YAML reads 1e-4 as text: write it with a point"),
    ("policy: {log_std_init: .nan}\n", r"'policy\.log_std_init' must be a finite number, got nan"),
    ("policy: {net_arch: []}\n",
     r"'policy\.net_arch' must be a non-empty list of positive ints \(hidden layer sizes\), got \[\]"),
    ("policy: {net_arch: [64, true]}\n", r"'policy\.net_arch' must be a non-empty list of positive ints"),
    ("normalize: {clip_obs: .nan}\n", r"'normalize\.clip_obs' must be a finite number, got nan"),
    ("task: {fall: {penalty: 10}}\n", r"section 'task': key 'fall\.penalty' must be < 0 \(a fall costs reward\), got 10"),
    ("task: {episode: {goal: platform}}\n", r"episode\.goal 'platform', but terrain family 'flat' has no top platform"),
], ids=lambda v: v.split(":")[0] + "." + v.split("{")[1].split(":")[0] if "{" in v else None)
def test_out_of_range_hyper_parameters_are_one_line_errors(tmp_path, text, match):
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    with pytest.raises(T.ConfigError, match=match) as err:
        T.resolve("flat", str(bad))
    assert "\n" not in str(err.value)


def test_cli_bad_key_and_terrain_exit_nonzero(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("ppo:\n  lerning_rate: 0.001\n")
    for extra in (["--terrain", "flat", "--config", str(bad)], ["--terrain", "lava"]):
        r = subprocess.run([sys.executable, "-m", "nermo_cli", "train", *extra, "--out", str(tmp_path / "x")],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 2
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("nermo train: error:"), r.stderr
    assert not (tmp_path / "x").exists()


def test_init_from_copies_weights_and_obs_statistics(run_dir):
    import pickle

    from stable_baselines3 import PPO
    cfg = T.resolve("stairs:step_height=0.005", None, n_envs=1, init_from=str(run_dir), **{})
    venv = T.build_vec_env(cfg, None)
    try:
        model = T.build_model(cfg, venv, tensorboard=False)
        fresh = {k: v.clone() for k, v in model.policy.state_dict().items()}
        T.init_from_run(model, venv, cfg["init_from"])
        source = PPO.load(run_dir / "model.zip", device="cpu").policy.state_dict()
        for k, v in model.policy.state_dict().items():
            assert (v == source[k]).all(), k
        assert any((fresh[k] != source[k]).any() for k in fresh)        # it really changed something
        stats = pickle.loads((run_dir / "vecnormalize.pkl").read_bytes())
        assert np.array_equal(venv.obs_rms.mean, stats.obs_rms.mean)
    finally:
        venv.close()
    with pytest.raises(T.ConfigError, match=r"needs model.zip \+ vecnormalize.pkl .* or train_state.npz"):
        T.init_from_run(None, None, run_dir / "checkpoints")


def test_reset_log_std_restarts_only_the_action_noise(run_dir):
    """policy.reset_log_std: the stage takes the parent's weights but its own exploration noise."""
    from stable_baselines3 import PPO
    source = PPO.load(run_dir / "model.zip", device="cpu").policy.state_dict()
    cfg = T.resolve("stairs:step_height=0.005", None, n_envs=1, init_from=str(run_dir))
    assert cfg["policy"]["reset_log_std"] is None                 # the family default: keep the parent's
    venv = T.build_vec_env(cfg, None)
    try:
        model = T.build_model(cfg, venv, tensorboard=False)
        T.init_from_run(model, venv, cfg["init_from"], -1.25)
        for k, v in model.policy.state_dict().items():
            if k == "log_std":
                assert (v == -1.25).all() and not (source[k] == -1.25).all()
            else:
                assert (v == source[k]).all(), k
    finally:
        venv.close()
    with pytest.raises(T.ConfigError, match=r"'policy.reset_log_std' must be float or null"):
        T.validate({"policy": {"reset_log_std": "wide"}})
    with pytest.raises(T.ConfigError, match=r"'policy.reset_log_std' restarts a parent's noise and needs 'init_from'"):
        T.resolve("stairs:step_height=0.005", None, policy={**cfg["policy"], "reset_log_std": -1.0})


def _started_from(cfg, source):
    """(state_dict, obs_rms, torch/numpy RNG states) of a model built from cfg and started from source."""
    import torch
    venv = T.build_vec_env(cfg, None)
    try:
        model = T.build_model(cfg, venv, tensorboard=False)
        if source is not None:
            T.init_from_run(model, venv, source)
        rng = (torch.get_rng_state().clone(), np.random.get_state()[1].copy())
        return {k: v.clone() for k, v in model.policy.state_dict().items()}, venv.obs_rms, rng
    finally:
        venv.close()


def test_init_from_a_shipped_directory_is_the_run_directory(run_dir, tmp_path):
    """policies/<name>/ holds no pickles: its train_state.npz must start a stage exactly as the
    run directory it was copied from, and reading either leaves the RNGs to the new run's seed."""
    import shutil

    import torch
    shipped = tmp_path / "shipped"
    shipped.mkdir()
    for f in ("config.yaml", "policy.npz", "train_state.npz"):
        shutil.copy(run_dir / f, shipped / f)
    cfg = T.resolve("flat", None, n_envs=1, seed=21)
    a, a_rms, a_rng = _started_from(cfg, run_dir)
    b, b_rms, b_rng = _started_from(cfg, shipped)
    c, c_rms, c_rng = _started_from(cfg, shipped / "train_state.npz")
    fresh, _, fresh_rng = _started_from(cfg, None)
    assert a.keys() == b.keys() == c.keys() and any(k.startswith("value_net") for k in a) and "log_std" in a
    for k in a:
        assert torch.equal(a[k], b[k]) and torch.equal(a[k], c[k]), k
    assert any(not torch.equal(a[k], fresh[k]) for k in a)
    for r in (b_rms, c_rms):
        assert np.array_equal(r.mean, a_rms.mean) and np.array_equal(r.var, a_rms.var) and r.count == a_rms.count
    assert a_rms.count > 500                              # the parent's statistics, not a fresh 1e-4
    for rng in (a_rng, b_rng, c_rng):                     # same streams as a fresh run with seed 21
        assert torch.equal(rng[0], fresh_rng[0]) and np.array_equal(rng[1], fresh_rng[1])


def test_bad_train_state_is_one_clear_error(run_dir, tmp_path):
    from nermo_policy import policy_io
    good = policy_io.load_train_state(run_dir / "train_state.npz")
    bad = tmp_path / "train_state.npz"
    np.savez(bad, format=np.array("something-else"))
    with pytest.raises(T.ConfigError, match="not a nermo-train-state-v1 file"):
        T.init_state(bad)
    bad.write_bytes(b"not a zip")
    with pytest.raises(T.ConfigError, match="numpy cannot read it as an .npz archive"):
        T.init_state(bad)
    wide = dict(good.params)
    wide["mlp_extractor.policy_net.0.weight"] = np.zeros((32, 40), np.float32)   # a 32-unit layer
    policy_io.save_train_state(policy_io.TrainState(wide, good.obs_mean, good.obs_var, good.obs_count), bad)
    cfg = T.resolve("flat", None, n_envs=1)
    venv = T.build_vec_env(cfg, None)
    try:
        with pytest.raises(T.ConfigError, match="its network does not match"):
            T.init_from_run(T.build_model(cfg, venv, tensorboard=False), venv, bad)
    finally:
        venv.close()


def test_cli_bad_init_from_exits_2_and_makes_no_run_directory(tmp_path):
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "nermo_cli", "train", "--terrain", "flat", "--init-from",
                        str(tmp_path / "no_such_run"), "--out", str(out), "--no-progress"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "init_from" in lines[0] and "no_such_run" in lines[0], r.stderr
    assert not out.exists()


def test_gait_is_validated_and_written_resolved():
    cfg = T.resolve("stairs:step_height=0.01", None)
    assert cfg["gait"] == "walk"                                   # the task file's, written down
    assert T.resolve("ramp:slope_deg=5", None)["gait"] == "trot"
    assert T.resolve("stairs:step_height=0.01", None, gait="walk_sway")["gait"] == "walk_sway"
    with pytest.raises(T.ConfigError, match="'gait' must be one of .*walk_sway"):
        T.resolve("flat", None, gait="gallop")


def test_task_is_written_in_full_and_a_partial_override_changes_the_reward(tmp_path):
    from nermo_policy.reward import RewardTask, StrideSignals
    stairs = RewardTask.for_terrain("stairs")
    plain = T.resolve("stairs:step_height=0.01", None)
    assert plain["task"] == stairs.as_dict()                       # null -> the task file, in full
    # a shipped run's config.yaml has no 'task' key (written before it existed): the task file's
    assert T.resolve(config=str(ROOT / "policies/stairs5/config.yaml"))["task"] == stairs.as_dict()
    shipped = T.resolve(config=str(ROOT / "policies/stairs10/config.yaml"))["task"]   # the fine-tune carries its own
    assert shipped["sub_rewards"]["forward_velocity"]["beta"] == -0.06 and shipped != stairs.as_dict()
    over = tmp_path / "faster.yaml"
    over.write_text("task:\n  sub_rewards:\n    forward_velocity: {beta: -0.07}\n  fall: {penalty: -5}\n")
    cfg = T.resolve("stairs:step_height=0.01", str(over))
    assert cfg["task"]["sub_rewards"]["forward_velocity"] == {"k": 2.0, "alpha": 60.0, "beta": -0.07, "gamma": 0.5}
    assert cfg["task"]["sub_rewards"]["upward_velocity"] == plain["task"]["sub_rewards"]["upward_velocity"]
    assert cfg["task"]["fall"]["penalty"] == -5.0 and cfg["task"]["episode"] == plain["task"]["episode"]
    sig = StrideSignals(duration=1.0, forward_velocity=0.06, upward_velocity=0.0, yaw_rate=0.0,
                        heading_deviation=0.0, lateral_offset=0.0, max_roll_rate=0.0, tilt=0.0)
    assert T.task_of(cfg).compute(sig).total < stairs.compute(sig).total   # 6 cm/stride is now below target
    env = T.make_env(cfg["terrain"], 0, None, None, cfg["gait"], T.task_of(cfg))()
    try:
        assert env.unwrapped.task == T.task_of(cfg)                 # what the run's envs are built with
    finally:
        env.close()
    saved = tmp_path / "config.yaml"                               # the resolved task round-trips
    saved.write_text(yaml.safe_dump({k: v for k, v in cfg.items() if k != "meta"}))
    assert T.resolve(config=str(saved))["task"] == cfg["task"]


def test_task_errors_are_one_line_and_name_the_key(tmp_path):
    bad = tmp_path / "bad.yaml"
    for text, match in (("task:\n  fall: {rol_rate: 3}\n", r"bad.yaml: section 'task': unknown key 'fall.rol_rate'"),
                        ("task:\n  heading: {loss: big}\n", r"section 'task': key 'heading.loss' must be float"),
                        ("task:\n  sub_rewards: {speed: {k: 1}}\n", r"unknown key 'sub_rewards.speed'"),
                        ("task: 5\n", r"'task' must be dict or null")):
        bad.write_text(text)
        with pytest.raises(T.ConfigError, match=match):
            T.resolve("stairs:step_height=0.01", str(bad))
    r = subprocess.run([sys.executable, "-m", "nermo_cli", "train", "--terrain", "flat", "--config", str(bad),
                        "--out", str(tmp_path / "x")], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not (tmp_path / "x").exists()


def test_every_kept_config_resolves_and_its_kept_parent_exists():
    """The configs in policies/ and results/unshipped/ are valid (a reproduce command would run);
    an init_from that points into the repository names a directory --init-from can read."""
    configs = sorted(ROOT.glob("policies/*/config.yaml")) + sorted(ROOT.glob("results/unshipped/*/config.yaml"))
    assert len(configs) >= 8
    for path in configs:
        if path.parent.parent.name == "policies":           # its reproduce line names the file a clone has
            reproduce = yaml.safe_load(path.read_text())["meta"]["reproduce"]
            assert f"--config policies/{path.parent.name}/config.yaml " in reproduce, (path, reproduce)
        cfg = T.resolve(config=str(path))
        parent = cfg["init_from"]
        if parent and not parent.startswith("runs/"):          # runs/ is git-ignored: the machine that trained it
            T.init_state(str(ROOT / parent), cfg)                 # ConfigError if unreadable or another network


def test_a_config_of_another_family_is_refused_not_merged(tmp_path):
    """A saved config carries its family's task in full: reused on another family's terrain it
    trained that terrain with the first family's reward and gait, silently."""
    with pytest.raises(T.ConfigError, match="its task is family 'stairs', but the terrain 'ramp:slope_deg=10' is 'ramp'"):
        T.resolve("ramp:slope_deg=10", str(ROOT / "policies/stairs10/config.yaml"))
    other = tmp_path / "other.yaml"
    other.write_text("task: {name: spiral}\n")
    with pytest.raises(T.ConfigError, match="'spiral', but the terrain 'flat'"):
        T.resolve("flat", str(other))
    same = tmp_path / "same.yaml"                       # naming its own family, or no name: fine
    same.write_text("task: {name: stairs, fall: {penalty: -20.0}}\n")
    assert T.resolve("stairs:step_height=0.01", str(same))["task"]["fall"]["penalty"] == -20.0


@pytest.mark.parametrize("policy, says", [
    ({"net_arch": [32, 32]}, r"the parent's hidden layers are \[64, 64\] tanh, this config's \[32, 32\] tanh"),
    ({"activation": "relu"}, r"\[64, 64\] tanh, this config's \[64, 64\] relu"),
])
def test_cli_init_from_another_network_exits_2_before_the_run_directory(tmp_path, policy, says):
    conf = tmp_path / "net.yaml"
    conf.write_text(yaml.safe_dump({"policy": policy}))
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "nermo_cli", "train", "--terrain", "flat", "--init-from",
                        str(ROOT / "policies/ramp5"), "--config", str(conf), "--out", str(out), "--no-progress"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and re.search(says, r.stderr), r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "training PPO" not in r.stdout, r.stdout + r.stderr
    assert not out.exists()


def test_terrain_mix_is_validated_and_reaches_the_envs(tmp_path):
    mix = ["stairs:step_height=0.015", "stairs:step_height=0.015,tread=0.1"]
    cfg_file = tmp_path / "mix.yaml"
    cfg_file.write_text(yaml.safe_dump({"terrain_mix": mix}))
    cfg = T.resolve("stairs:step_height=0.015", str(cfg_file), n_envs=1, max_strides=2)
    assert cfg["terrain_mix"] == mix and cfg["terrain"] == "stairs:step_height=0.015"
    assert T.resolve("stairs:step_height=0.015")["terrain_mix"] is None
    for bad, message in (({"terrain_mix": ["ramp:slope_deg=5"]}, "family 'ramp'"),
                         ({"terrain_mix": ["stairs:tread=0.1"]}, "terrain_mix: .*step_height"),
                         ({"terrain_mix": []}, "non-empty list"),
                         ({"terrain_mix": ["stairs:step_height=0.015", "tread=0.1"]}, "one spec per '- ' line"),
                         ({"terrain_mix": "stairs:step_height=0.01"}, "'terrain_mix' must be list or null")):
        cfg_file.write_text(yaml.safe_dump(bad))
        with pytest.raises(T.ConfigError, match=message):
            T.resolve("stairs:step_height=0.015", str(cfg_file))
    venv = T.build_vec_env(cfg, tmp_path / "run")
    try:
        venv.reset()
        seen = set()
        for _ in range(120):
            _, _, dones, infos = venv.step(np.zeros((1, 12), dtype=np.float32))
            if dones[0]:
                seen.add(infos[0]["terrain"])
            if seen == set(mix):
                break
    finally:
        venv.close()
    assert seen == set(mix)
    header = (tmp_path / "run/monitor/env0.monitor.csv").read_text().splitlines()[1]
    assert header.split(",")[-1] == "terrain"


WIDE = {"theta": {"low": 0.0, "high": 0.85}}


def test_action_bounds_is_validated_written_resolved_and_reaches_the_envs():
    from nermo_policy.decoder import ActionBounds
    table = ActionBounds.load()
    cfg = T.resolve("flat", None)
    assert cfg["action_bounds"]["theta"] == {"low": float(table.low[4]), "high": float(table.high[4])}
    assert set(cfg["action_bounds"]) == {"rho", "theta", "frequency"}           # written in full
    wide = T.resolve("flat", None, n_envs=1, action_bounds=WIDE)
    assert wide["action_bounds"]["theta"] == {"low": 0.0, "high": 0.85}
    assert wide["action_bounds"]["rho"] == cfg["action_bounds"]["rho"]
    venv = T.build_vec_env(wide, None)
    try:
        env = venv.venv.envs[0].unwrapped
        assert env.bounds.high[4] == pytest.approx(0.85) and env.bounds.to_physical(np.ones(12))[5] == pytest.approx(0.85)
    finally:
        venv.close()
    with pytest.raises(T.ConfigError, match=r"'theta' \[0, 1\.6\] is outside the limits \[0, 1\]"):
        T.resolve("flat", None, action_bounds={"theta": {"low": 0.0, "high": 1.6}})
    with pytest.raises(T.ConfigError, match=r"'action_bounds' must be dict or null"):
        T.validate({"action_bounds": [0.0, 0.85]})


def test_init_from_another_action_range_starts_with_the_parents_physical_actions(run_dir):
    """A stage with a wider range re-expresses the parent's action head in it: wherever the
    parent's mean lay inside its bounds, the child commands the same physical action."""
    import pickle

    import torch
    from stable_baselines3 import PPO
    from nermo_policy.decoder import ActionBounds
    from nermo_policy.protocol import FEATURE_SIZE
    parent_b = ActionBounds.load()
    cfg = T.resolve("flat", None, n_envs=1, init_from=str(run_dir),
                    action_bounds={**WIDE, "frequency": {"low": 0.5, "high": 1.5}})
    child_b = parent_b.with_range(cfg["action_bounds"])
    parent = PPO.load(run_dir / "model.zip", device="cpu")
    stats = pickle.loads((run_dir / "vecnormalize.pkl").read_bytes())
    venv = T.build_vec_env(cfg, None)
    try:
        model = T.build_model(cfg, venv, tensorboard=False)
        T.init_from_run(model, venv, cfg["init_from"], action_bounds=child_b)
        rng = np.random.default_rng(3)
        compared = 0
        for _ in range(200):
            feats = rng.normal(0.0, 1.0, FEATURE_SIZE)
            prev_physical = parent_b.to_physical(rng.uniform(-0.9, 0.9, 12))
            o_parent = np.concatenate([feats, parent_b.to_normalised(prev_physical)])
            o_child = np.concatenate([feats, child_b.to_normalised(prev_physical)])

            def norm(o, rms):
                return np.clip((o - rms.mean) / np.sqrt(rms.var + 1e-8), -10, 10)
            with torch.no_grad():
                a_p = parent.policy.get_distribution(
                    torch.as_tensor(norm(o_parent, stats.obs_rms)[None], dtype=torch.float32)).distribution.mean.numpy()[0]
                a_c = model.policy.get_distribution(
                    torch.as_tensor(norm(o_child, venv.obs_rms)[None], dtype=torch.float32)).distribution.mean.numpy()[0]
            inside = np.abs(a_p) < 0.999
            compared += int(inside.sum())
            assert np.allclose(parent_b.to_physical(a_p)[inside], child_b.to_physical(a_c)[inside], rtol=0, atol=1e-4)
        assert compared > 1000
        std_p = np.exp(parent.policy.log_std.detach().numpy())
        std_c = np.exp(model.policy.log_std.detach().numpy())
        s = (parent_b.high - parent_b.low) / (child_b.high - child_b.low)
        assert np.allclose(std_c, std_p * s, rtol=1e-5) and not np.allclose(s, 1.0)
    finally:
        venv.close()
