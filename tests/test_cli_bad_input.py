"""Bad input to `./nermo` verbs found by a user-mistakes review (2026-12-20): each is one error line
with exit code 2, found before the work whose result it would lose (the episodes, the training,
the stack), and nothing is written. In process (nermo_cli.__main__.main), so the work itself is
replaced by a stand-in that fails the test if it is reached."""
import json
import shutil
from pathlib import Path

import pytest

from nermo_cli.__main__ import main

ROOT = Path(__file__).resolve().parents[1]
UNWRITABLE = "/proc/nodir"          # /proc takes no new files, even for root


@pytest.fixture
def no_work(monkeypatch):
    """The long parts of eval, train and up: reaching one means a check came too late."""
    from nermo_policy import evaluate, train

    def reached(*_a, **_k):
        raise AssertionError("the work started before the bad option was found")
    monkeypatch.setattr(evaluate, "evaluate", reached)
    monkeypatch.setattr(train, "train", reached)
    from types import SimpleNamespace

    from nermo_cli.commands import bench, up
    monkeypatch.setattr(up, "build_specs", reached)
    monkeypatch.setattr(bench, "importlib", SimpleNamespace(import_module=reached))
    from nermo_policy import episode_video
    monkeypatch.setattr(episode_video, "record_episode", reached)


def one_error_line(capsys, argv, text, tmp=None):
    """`{tmp}` in an argument is the test's tmp_path: nothing is written into the repository,
    even by a check that comes too late."""
    rc = main([a.replace("{tmp}", str(tmp)) for a in argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and text in err[0], (rc, err)


def policy_with_config(tmp_path, edit) -> Path:
    """policies/stairs10 copied with its config.yaml's text passed through `edit`."""
    d = tmp_path / "policy"
    shutil.copytree(ROOT / "policies/stairs10", d)
    (d / "config.yaml").write_text(edit((d / "config.yaml").read_text()))
    return d


EVAL = ["eval", "--policy", "open-loop", "--terrain", "stairs:step_height=0.01"]


@pytest.mark.parametrize("args, text", [
    (["--seed", "-1"], "--seed must be >= 0"),
    (["--json", f"{UNWRITABLE}/x.json"], f"--json {UNWRITABLE}/x.json: cannot write in /proc"),
    (["--json", "README.md/x.json"], "README.md is a file, not a directory"),
    (["--json", "{tmp}/out.txt"], "the name must end in .json"),
    (["--plot", "{tmp}/fig.txt"], "the name must end in .png or .pdf"),
])
def test_eval_checks_its_outputs_and_seed_before_the_episodes(capsys, no_work, tmp_path, args, text):
    one_error_line(capsys, EVAL + args, text, tmp_path)


@pytest.mark.parametrize("terrain, text", [
    ("stairs:step_height=0.01,step_height=0.005", "step_height is given twice"),
    ("", "empty --terrain"),
])
def test_eval_refuses_a_terrain_given_wrong(capsys, no_work, terrain, text):
    one_error_line(capsys, ["eval", "--policy", "open-loop", "--terrain", terrain], text)


@pytest.mark.parametrize("edit, text", [
    (lambda t: t.replace("gait: walk\n", "gait: wlak\n"), "'gait' must be one of"),
    (lambda t: "seed: [\n" + t, "config.yaml: not valid YAML"),
    (lambda t: t + "seeed: 3\n", "unknown key 'seeed'"),
])
def test_a_policy_whose_config_is_broken_is_refused_not_run_in_the_terrains_gait(capsys, no_work, tmp_path, edit, text):
    pol = policy_with_config(tmp_path, edit)
    one_error_line(capsys, ["eval", "--policy", str(pol), "--terrain", "stairs:step_height=0.01"], text)


@pytest.mark.parametrize("content, text", [
    (None, "cannot read it (Is a directory)"),
    ([1, 2], "its top level is a list"),
    ("n", "field 'n' must be a whole number >= 1, got 'many'"),
    ("success_rate", "field 'success_rate' must be a number in [0, 1]"),
])
def test_eval_summary_names_the_file_and_field_that_is_wrong(capsys, tmp_path, content, text):
    good = json.loads((ROOT / "results/learned_stairs10_on_stairs_step_height_0.01.json").read_text())
    f = tmp_path / "r.json"
    if content is None:
        f.mkdir()
    elif isinstance(content, list):
        f.write_text(json.dumps(content))
    else:
        good[content] = "many" if content == "n" else 1.5
        f.write_text(json.dumps(good))
    one_error_line(capsys, ["eval", "--summary", str(f)], text)
    assert not (tmp_path / "table.md").exists()


def test_eval_summary_checks_its_markdown_path_before_printing(capsys):
    f = str(ROOT / "results/learned_stairs10_on_stairs_step_height_0.01.json")
    rc = main(["eval", "--summary", f, "--markdown", f"{UNWRITABLE}/t.md"])
    cap = capsys.readouterr()
    assert rc == 2 and "--markdown" in cap.err and cap.out == ""


@pytest.mark.parametrize("args, text", [
    (["--seed", "-1"], "'seed' must be >= 0"),
    (["--envs", "500"], "'n_envs' must be <= 64"),
    (["--out", "README.md"], "README.md is a file"),
    (["--out", "policies/stairs10"], "already holds a run"),
    (["--out", f"{UNWRITABLE}/run"], "cannot write in /proc"),
    (["--config", "docs"], "config docs is a directory"),
    (["--init-from", "/nonexistent/run"], "init_from:"),
])
def test_train_checks_before_it_says_it_is_training(capsys, no_work, args, text):
    rc = main(["train", "--terrain", "flat", "--steps", "64", *args])
    cap = capsys.readouterr()
    assert rc == 2 and text in cap.err and "training PPO" not in cap.out, (rc, cap)


def test_a_saved_config_run_from_another_directory_says_where_its_parent_is(capsys, no_work, tmp_path, monkeypatch):
    """Shipped configs name their parents from the repository root (init_from:
    results/unshipped/stairs10_250k); run from elsewhere, the error says where the parent is."""
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "again"
    one_error_line(capsys, ["train", "--config", str(ROOT / "policies/stairs10/config.yaml"), "--out", str(out)],
                   f"the repository has {ROOT / 'results/unshipped/stairs10_250k'}: run from {ROOT}")
    assert not out.exists()
    monkeypatch.chdir(ROOT)              # from the root the parent is found: no error line before the work
    with pytest.raises(AssertionError, match="the work started"):
        main(["train", "--config", "policies/stairs10/config.yaml", "--out", str(out)])


def test_a_parent_whose_config_is_broken_is_refused_before_the_run_directory_exists(capsys, no_work, tmp_path):
    parent = policy_with_config(tmp_path, lambda t: t.replace("gait: walk\n", "gait: wlak\n"))
    out = tmp_path / "child"
    one_error_line(capsys, ["train", "--terrain", "stairs:step_height=0.01", "--init-from", str(parent),
                            "--out", str(out)], "'gait' must be one of")
    assert not out.exists()


def test_an_unreadable_output_parent_is_an_error_line_not_a_traceback(capsys, no_work, tmp_path, monkeypatch):
    """Path.exists() raises PermissionError (EACCES) under a directory this user may not enter."""
    from pathlib import Path as P

    def denied(self, *a, **k):
        raise PermissionError(13, "Permission denied", str(self))
    monkeypatch.setattr(P, "exists", denied)
    one_error_line(capsys, EVAL + ["--json", f"{tmp_path}/x.json"], "Permission denied")


def test_a_batch_size_that_does_not_divide_the_rollout_is_refused(capsys, no_work, tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("ppo: {batch_size: 100}\n")
    one_error_line(capsys, ["train", "--terrain", "flat", "--config", str(cfg)],
                   "ppo.batch_size (100) must divide ppo.n_steps x n_envs (256 x 2 = 512 strides per update)")


def test_a_bad_terrain_in_a_train_config_names_the_file(capsys, no_work, tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("terrain: stair\n")
    one_error_line(capsys, ["train", "--config", str(cfg)], f"{cfg}: 'terrain': unknown terrain 'stair'")


@pytest.mark.parametrize("argv, text", [
    (["export", "--policy", "policies/stairs10", "--out", f"{UNWRITABLE}/p.npz"], "--out /proc/nodir/p.npz: cannot write"),
    (["figures", "--runs", "policies/stairs10", "--out", "{tmp}/fig6"], "the name must end in .png"),
    (["figures", "--policies", "policies/stairs10", "--search", "/nonexistent", "--out", "{tmp}/x.png"],
     "--search: no directory /nonexistent"),
    (["figures", "--bag", "{tmp}/bag", "--synthetic", "--out", f"{UNWRITABLE}/f"], "--out /proc/nodir/f: cannot write"),
    (["record", "", "--duration", "1"], "empty bag name"),
    (["record", f"{UNWRITABLE}/bag", "--duration", "1"], "cannot write in /proc"),
    (["bench", ""], "no benchmark ''"),
    (["up", "--log-dir", f"{UNWRITABLE}/logs"], "--log-dir /proc/nodir/logs: cannot write"),
    (["up", "--summary-json", "{tmp}/summary.txt"], "the name must end in .json"),
    (["demo", "--out", f"{UNWRITABLE}/demo"], "--out /proc/nodir/demo: cannot write"),
])
def test_outputs_and_names_are_checked_before_anything_runs(capsys, no_work, tmp_path, argv, text):
    one_error_line(capsys, argv, text, tmp_path)
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("make, text", [
    (lambda p: p.write_text("not an archive"), "numpy cannot read it as an .npz archive"),
    (lambda p: __import__("numpy").savez(p, format="nermo-policy-mlp-v1"), "lacks array"),
])
def test_up_loads_the_policy_before_it_starts_the_stack(capsys, no_work, tmp_path, make, text):
    pol = tmp_path / "p.npz"
    make(pol)
    one_error_line(capsys, ["up", "--terrain", "flat", "--policy", str(pol)], text)


def test_replay_of_topics_the_bag_lacks_is_a_user_error_not_a_damaged_bag(capsys, tmp_path):
    """Exit 3 is for damaged bags; a --topics name the bag does not have is exit 2, before replaying."""
    from nermo_perception.bagio import write_synthetic_bag
    bag = write_synthetic_bag(tmp_path / "bag", 2.0)
    one_error_line(capsys, ["replay", str(bag), "--topics", "/nope"], "--topics /nope: not in the bag; it has")


def test_train_says_when_sb3_rounds_the_steps_up_to_whole_updates(capsys, monkeypatch, tmp_path):
    from nermo_policy import train
    monkeypatch.setattr(train, "train", lambda cfg, out, **k: out)
    assert main(["train", "--terrain", "flat", "--steps", "600", "--envs", "2", "--out", str(tmp_path / "run")]) == 0
    out = capsys.readouterr().out
    assert "600 timesteps (SB3 trains whole updates of 512: 1024)" in out and "checkpoints/" not in out


VIDEO = ["video", "--policy", "open-loop", "--terrain", "flat", "--max-strides", "2"]


@pytest.mark.parametrize("args, text", [
    (["--out", "{tmp}/e.mp4"], "--out {tmp}/e.mp4: the name must end in .gif"),
    (["--out", f"{UNWRITABLE}/e.gif"], "cannot write in /proc"),
    (["--fps", "0"], "--fps must be 0.1-50"),
    (["--fps", "nan"], "--fps must be 0.1-50"),
    (["--fps", "0.001"], "--fps must be 0.1-50"),         # a GIF delay has 16 bits of 10 ms
    (["--fps", "100"], "--fps must be 0.1-50"),           # browsers play 10 ms delays at 100 ms
    (["--size", "1280x720", "--fps", "50", "--max-strides", "60"], "would need 15.7 GiB of memory"),
    (["--size", "480"], "--size: size must be WIDTHxHEIGHT"),
    (["--size", "4000x3000"], "16-1280 wide and 16-720 high"),
    (["--seed", "-3"], "--seed must be >= 0"),
    (["--terrain", "stairs:steps=0"], "steps"),
    (["--policy", "{tmp}/none.npz"], "none.npz"),
])
def test_video_checks_everything_before_it_films(capsys, no_work, tmp_path, args, text):
    one_error_line(capsys, VIDEO + args, text.replace("{tmp}", str(tmp_path)), tmp_path)


def test_video_writes_the_episode_eval_scores(capsys, tmp_path):
    out = tmp_path / "walk.gif"
    assert main(VIDEO + ["--out", str(out), "--size", "64x48", "--fps", "5", "--seed", "3", "--no-progress"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("episode (seed 3): timeout after 2 strides")
    assert "`./nermo eval --policy open-loop --terrain flat --episodes 1 --seed 3 --max-strides 2`" in lines[0]
    from PIL import Image
    with Image.open(out) as gif:
        assert gif.size == (64, 48) and gif.n_frames >= 3 and gif.info["duration"] == 200
    assert lines[1] == f"wrote {out} ({gif.n_frames} frames at 5 fps, {out.stat().st_size / 1e6:.1f} MB)"


def test_a_terrain_family_without_its_task_file_is_one_line(capsys, no_work, monkeypatch, tmp_path):
    """A new family in TERRAINS before its config/tasks/<family>.yaml exists (docs/extending.md):
    eval, video and up say which file is missing and what a family needs, instead of a traceback
    from inside the env; train the same for its config/ppo/<family>.yaml."""
    from nermo_policy import reward
    from nermo_sim import terrain
    family = "not_a_family_yet"          # a name no real family will take
    monkeypatch.setitem(terrain.TERRAINS, family, {})
    monkeypatch.setitem(reward.TASK_FOR_TERRAIN, family, family)
    for argv in (["eval", "--policy", "open-loop", "--terrain", family],
                 ["video", "--policy", "open-loop", "--terrain", family, "--out", "{tmp}/b.gif"],
                 ["up", "--terrain", family, "--policy", "open-loop"]):
        one_error_line(capsys, argv, f"--terrain {family}: no task file ", tmp_path)
        one_error_line(capsys, argv, f"tasks/{family}.yaml: a terrain family needs its config/tasks/<family>.yaml "
                                     "and config/ppo/<family>.yaml (docs/extending.md)", tmp_path)
    one_error_line(capsys, ["train", "--terrain", family, "--steps", "512", "--out", "{tmp}/run"],
                   f"ppo/{family}.yaml: a terrain family needs its config/ppo/<family>.yaml", tmp_path)
