"""./nermo eval: the open-loop baseline over 2 episodes writes a valid JSON; --summary makes the
table and Fig. 8; bad input is one line and a non-zero exit."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

from nermo_policy import evaluate as ev
from nermo_policy.policy_io import OpenLoopPolicy


def test_open_loop_two_episodes_json_and_summary(tmp_path):
    out = tmp_path / "ol.json"
    r = subprocess.run([sys.executable, "-m", "nermo_cli", "eval", "--policy", "open-loop", "--terrain", "flat",
                        "--episodes", "2", "--seed", "3", "--json", str(out), "--plot", str(tmp_path / "one.png"),
                        "--no-progress"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    d = json.loads(out.read_text())
    assert d["n"] == 2 and d["policy_kind"] == "open-loop" and d["terrain"] == "flat"
    from nermo_policy.train import git_commit
    assert d["git_commit"] == git_commit() and d["git_commit"] != "unknown"      # the code behind the numbers
    # the episodes are those the library scores in-process, and the summary is made from them
    again = ev.evaluate(OpenLoopPolicy(), "flat", episodes=2, seed=3, progress=False)
    assert d["episodes"] == json.loads(json.dumps(again["episodes"]))
    assert d["successes"] == again["successes"] and d["failures"] == again["failures"]
    assert 0.0 <= d["success_rate"] <= 1.0 and d["successes"] == sum(e["success"] for e in d["episodes"])
    assert sum(d["failures"].values()) + d["successes"] == 2
    assert [e["seed"] for e in d["episodes"]] == [3, 4]
    assert d["episodes"][0]["start"] != d["episodes"][1]["start"]
    for e in d["episodes"]:
        assert e["reason"] in ("success", *ev.FAILURE_REASONS)
        if e["success"]:
            assert e["progress_m"] >= 3.0 and 0 < e["time_s"] <= 60 * 2.0 and e["strides"] <= 60
    t = d["time_cost_s"]
    assert t["n"] == d["successes"]
    if t["n"]:
        assert t["min"] <= t["q1"] <= t["median"] <= t["q3"] <= t["max"]
    assert (tmp_path / "one.png").stat().st_size > 1000
    # a second result, by the protocol, to gather
    ramp = ev.evaluate(OpenLoopPolicy(), "ramp:slope_deg=5", episodes=1, seed=0, progress=False)
    assert ramp["max_strides"] == ramp["protocol_max_strides"] == 60 and ev.is_protocol(ramp)
    ramp["policy_kind"] = "sb3"                          # pretend a learned one, for the table layout
    ev.write_json(ramp, tmp_path / "ramp.json")
    md = tmp_path / "README.md"
    r = subprocess.run([sys.executable, "-m", "nermo_cli", "eval", "--summary", str(out), str(tmp_path / "ramp.json"),
                        "--plot", str(tmp_path / "fig8.png"), "--markdown", str(md)], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stderr
    text = md.read_text()
    assert "| `flat` |" in text and "| `ramp:slope_deg=5` |" in text and "Regenerate:" in text
    assert f"{d['success_rate'] * 100:.0f} %" in text and (tmp_path / "fig8.png").stat().st_size > 1000


def test_max_strides_is_a_marked_diagnostic_kept_out_of_tables(tmp_path):
    out = tmp_path / "short.json"
    r = subprocess.run([sys.executable, "-m", "nermo_cli", "eval", "--policy", "open-loop", "--terrain",
                        "ramp:slope_deg=5", "--episodes", "1", "--seed", "0", "--max-strides", "3", "--json", str(out),
                        "--no-progress"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    line = next(x for x in r.stdout.splitlines() if x.startswith("max strides"))
    assert line.split(None, 2)[2].startswith("3 (NOT the protocol's 60")
    d = json.loads(out.read_text())
    assert d["max_strides"] == 3 and d["protocol_max_strides"] == 60 and not ev.is_protocol(d)
    # open loop succeeds on this ramp in ~30 strides by the protocol: 3 strides end it in a time-out
    assert d["failures"]["timeout"] == 1 and d["episodes"][0]["strides"] == 3
    r = subprocess.run([sys.executable, "-m", "nermo_cli", "eval", "--summary", str(out)],
                       capture_output=True, text=True, timeout=60)
    err = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(err) == 1 and "run with --max-strides 3, not the protocol's 60" in err[0]
    # tools that read episodes, not tables, still take it
    assert ev.load_results([out])[0]["max_strides"] == 3
    # and its Fig. 8 says it is not the protocol's, and that nothing succeeded
    figures = []
    real = ev.save_figure
    ev.save_figure = lambda fig, path, **k: (figures.append(fig), real(fig, path, **k))[1]
    try:
        ev.plot_fig8(ev.load_results([out]), tmp_path / "short.png")
    finally:
        ev.save_figure = real
    (fig,) = figures
    assert fig._suptitle is not None and fig._suptitle.get_text().startswith("NOT the protocol: episodes end at 3")
    assert any(t.get_text() == "no successes" for t in fig.axes[1].texts)


def test_stats_quartiles():
    s = ev._stats([1.0, 2.0, 3.0, 4.0, 5.0])
    assert (s["min"], s["q1"], s["median"], s["q3"], s["max"]) == (1.0, 2.0, 3.0, 4.0, 5.0)
    assert ev._stats([])["median"] is None


@pytest.mark.parametrize("args, needle", [
    (["--policy", "open-loop", "--terrain", "lava"], "unknown terrain 'lava'"),
    (["--policy", "/nonexistent/run", "--terrain", "flat"], "no policy at"),
    (["--policy", "open-loop"], "need --policy"),
    (["--summary", "/nonexistent.json"], "no result file"),
    (["--policy", "open-loop", "--terrain", "flat", "--max-strides", "0"], "--max-strides must be >= 1"),
    (["--policy", "open-loop", "--terrain", "flat", "--workers", "0"], "--workers must be >= 1"),
    (["--policy", "open-loop", "--terrain", "flat", "--workers", "65"], "--workers must be <= 64"),
])
def test_bad_input_one_line_nonzero(args, needle, capsys):
    from nermo_cli.__main__ import main
    rc = main(["eval", *args, "--no-progress"] if "--summary" not in args else ["eval", *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and needle in err[0] and err[0].startswith("nermo eval: error:")


def test_corrupt_policy_cli(tmp_path, capsys):
    from nermo_cli.__main__ import main
    bad = tmp_path / "model.zip"
    bad.write_bytes(b"PK\x03\x04 truncated")
    rc = main(["eval", "--policy", str(bad), "--terrain", "flat", "--episodes", "1", "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "not a zip file" in err[0]


def _result(terrain, kind="npz", trained_on=None, successes=1, n=2):
    return {"terrain": terrain, "policy": f"policies/x_{terrain}/policy.npz", "policy_kind": kind,
            "trained_on": trained_on, "gait": "trot", "task_gait": "trot", "n": n, "successes": successes,
            "success_rate": successes / n, "time_cost_s": ev._stats([20.0] * successes),
            "failures": {"fell": 0, "deviated": 0, "timeout": n - successes}, "episodes": []}


def test_cross_checks_get_their_own_table_not_the_terrains_row():
    own = _result("ramp:slope_deg=5", trained_on="ramp:slope_deg=5", successes=2)
    cross = _result("ramp:slope_deg=5", trained_on="ramp:slope_deg=10", successes=1)
    only_cross = _result("stairs:step_height=0.015", trained_on="stairs:step_height=0.01", successes=0)
    base = _result("stairs:step_height=0.015", kind="open-loop", successes=0)
    text = ev.markdown_table([own, cross, only_cross, base])
    main, _, cross_part = text.partition("Cross-checks")
    assert "| `ramp:slope_deg=5` | trot | policies/x_ramp:slope_deg=5/policy.npz | 100 % (2/2)" in main
    assert "50 % (1/2)" not in main and "50 % (1/2)" in cross_part
    assert "`ramp:slope_deg=10`" in cross_part and "`stairs:step_height=0.01`" in cross_part
    # a terrain whose only learned result is a cross-check shows no learned policy in its row
    row = next(line for line in main.splitlines() if line.startswith("| `stairs:step_height=0.015`"))
    assert row.split("|")[3].strip() == "-"
    # results from before 'trained_on' existed count as trained on the terrain they were run on
    legacy = dict(own)
    del legacy["trained_on"]
    assert ev._kind(legacy) == "learned" and ev._kind(cross) == "cross" and ev._kind(base) == "open-loop"


def test_the_baseline_is_the_open_loop_run_in_the_learned_policys_gait():
    def with_gait(r, gait, task_gait="walk"):
        return {**r, "gait": gait, "task_gait": task_gait}
    t = "stairs:step_height=0.015"
    learned = with_gait(_result(t, trained_on=t, successes=2), "walk_step")
    walk = with_gait(_result(t, kind="open-loop", successes=0), "walk")
    step = with_gait(_result(t, kind="open-loop", successes=1), "walk_step")
    trot = with_gait(_result(t, kind="open-loop", successes=0), "trot")
    for order in ([learned, walk, step, trot], [trot, step, walk, learned]):
        _, table = ev._by_terrain(order)
        assert table[t]["gait"] == "walk_step"
        assert table[t]["baseline"] is step and table[t]["baseline_trot"] is trot
    row = next(line for line in ev.markdown_table([walk, learned, step, trot]).splitlines() if line.startswith(f"| `{t}`"))
    cells = [c.strip() for c in row.split("|")[1:-1]]
    assert cells[1] == "walk_step" and cells[3] == "100 % (2/2)" and cells[5] == "50 % (1/2)" and cells[7] == "0 % (0/2)"
    # nothing learned: the task's gait picks the baseline
    _, table = ev._by_terrain([walk, step, trot])
    assert table[t]["gait"] == "walk" and table[t]["baseline"] is walk and "learned" not in table[t]
    # only an open-loop run in another gait: a row without a baseline, not a crash
    row = next(line for line in ev.markdown_table([step]).splitlines() if line.startswith(f"| `{t}`"))
    assert [c.strip() for c in row.split("|")[1:-1]][1:6] == ["walk", "-", "-", "-", "-"]


def test_trained_on_reads_the_config_beside_the_policy_file(tmp_path):
    (tmp_path / "config.yaml").write_text("terrain: stairs:step_height=0.01\nseed: 0\n")

    class P:
        kind, source = "npz", str(tmp_path / "policy.npz")
    assert ev.trained_on(P()) == "stairs:step_height=0.01"
    P.source = str(tmp_path)                      # a run directory
    assert ev.trained_on(P()) == "stairs:step_height=0.01"
    P.source = str(tmp_path / "elsewhere" / "policy.npz")
    assert ev.trained_on(P()) is None
    assert ev.trained_on(OpenLoopPolicy()) is None


def test_evaluation_uses_the_gait_the_policy_was_trained_with(tmp_path):
    class Fixed:
        kind, source = "npz", str(tmp_path / "policy.npz")

        def act(self, obs):
            return OpenLoopPolicy().act(obs)
    (tmp_path / "config.yaml").write_text("terrain: ramp:slope_deg=5\ngait: walk\n")
    r = ev.evaluate(Fixed(), "ramp:slope_deg=5", episodes=1, progress=False, max_strides=2)
    assert r["gait"] == "walk" and r["task_gait"] == "trot"
    assert ev.evaluate(Fixed(), "ramp:slope_deg=5", episodes=1, progress=False, max_strides=2, gait="trot")["gait"] == "trot"
    (tmp_path / "config.yaml").write_text("terrain: ramp:slope_deg=5\n")      # a run from before the key
    assert ev.evaluate(Fixed(), "ramp:slope_deg=5", episodes=1, progress=False, max_strides=2)["gait"] == "trot"


def test_evaluation_uses_the_policys_gait_but_the_task_files_protocol(monkeypatch):
    """policies/stairs15 trained with gait walk_step_surge and a `task` section (fall penalty -30,
    another forward reward): it is evaluated in its gait, but judged by the task file."""
    import nermo_policy.env as env_module
    from nermo_policy.policy_io import load_policy
    from nermo_policy.reward import RewardTask
    made = []

    class Recording(env_module.NermoTerrainEnv):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            made.append(self)
    monkeypatch.setattr(env_module, "NermoTerrainEnv", Recording)
    from pathlib import Path
    shipped = Path(__file__).resolve().parents[4] / "policies" / "stairs15"
    r = ev.evaluate(load_policy(shipped), "stairs:step_height=0.015", episodes=1, seed=1000, progress=False)
    (env,) = made
    assert env.gait == "walk_step_surge" and r["gait"] == "walk_step_surge"
    file_task = RewardTask.resolve(None, "stairs")
    assert env.task == file_task and env.task.fall_penalty == -10.0
    assert env.task.fall_roll_rate == file_task.fall_roll_rate and env.max_strides == file_task.max_strides


def test_a_plot_of_cross_checks_only_draws_one_bar_each_in_the_order_given(monkeypatch, tmp_path):
    """A sweep over a terrain parameter is all cross-checks: the plot once came out empty."""
    figures = []
    monkeypatch.setattr(ev, "save_figure", lambda fig, out: figures.append(fig) or out)
    sweep = [_result(f"stairs:step_height=0.015,tread={t}", trained_on="stairs:step_height=0.015", successes=k)
             for t, k in (("0.1", 0), ("0.12", 2), ("0.14", 1))]
    ev.plot_fig8(sweep, tmp_path / "sweep.png")
    ax = figures[0].axes[0]
    assert [round(b.get_height()) for b in ax.patches] == [0, 100, 50]
    assert [t.get_text() for t in ax.get_xticklabels()] == [r["terrain"] for r in sweep]
    # two policies on one terrain: the labels tell them apart
    twin = dict(sweep[1], policy="policies/other/policy.npz")
    ev.plot_fig8([sweep[1], twin], tmp_path / "twin.png")
    labels = [t.get_text() for t in figures[1].axes[0].get_xticklabels()]
    assert len(set(labels)) == 2 and labels[1].endswith("other")


def test_readme_tables_are_filled_between_their_markers_and_the_prose_kept(tmp_path, capsys):
    from nermo_cli.__main__ import main
    own = _result("ramp:slope_deg=5", trained_on="ramp:slope_deg=5", successes=2)
    cross = _result("ramp:slope_deg=5", trained_on="ramp:slope_deg=10", successes=1)
    files = []
    for i, r in enumerate((own, cross)):
        files.append(str(ev.write_json(r, tmp_path / f"r{i}.json")))
    b1, e1 = ev._markers("results-table")
    b2, e2 = ev._markers("results-cross-checks")
    readme = tmp_path / "README.md"
    readme.write_text(f"# Intro\n\n{b1}\n| an old row |\n{e1}\n\nProse between.\n\n{b2}\n{e2}\nEnd.\n")
    md = tmp_path / "results.md"
    assert main(["eval", "--summary", *files, "--markdown", str(md), "--readme", str(readme)]) == 0
    text = readme.read_text()
    assert "| an old row |" not in text and text.startswith("# Intro\n\n") and text.endswith(f"{e2}\nEnd.\n")
    assert "\n\nProse between.\n\n" in text
    blocks = ev.readme_blocks(ev.load_results(files, protocol_only=True))
    assert ev.read_marked_block(text, "results-table") == blocks["results-table"]
    assert ev.read_marked_block(text, "results-cross-checks") == blocks["results-cross-checks"]
    assert "100 % (2/2)" in blocks["results-table"] and "50 % (1/2)" in blocks["results-cross-checks"]
    for body in blocks.values():                       # the same tables as the results file
        assert body in md.read_text()
    # a README without the markers: one clear error, and neither file is written
    capsys.readouterr()
    readme.write_text("# no markers\n")
    md.unlink()
    assert main(["eval", "--summary", *files, "--markdown", str(md), "--readme", str(readme)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "has no block 'results-table'" in err[0] and b1 in err[0]
    assert readme.read_text() == "# no markers\n" and not md.exists()
    assert main(["eval", "--policy", "open-loop", "--terrain", "flat", "--readme", str(readme)]) == 2
    assert "--readme need --summary" in capsys.readouterr().err


def test_workers_share_the_episodes_and_give_the_same_result_bit_for_bit():
    """An episode depends only on its seed, so the episodes shared by two processes are those of
    one process, in seed order: every number of the result is the same."""
    from nermo_policy.policy_io import load_policy
    policy = load_policy(str(Path(__file__).resolve().parents[4] / "policies" / "stairs10"))
    args = dict(terrain="stairs:step_height=0.01", episodes=3, seed=1000, progress=False, max_strides=6)
    one = ev.evaluate(policy, **args)
    two = ev.evaluate(policy, workers=2, **args)
    assert [e["seed"] for e in two["episodes"]] == [1000, 1001, 1002]
    assert len({e["progress_m"] for e in one["episodes"]}) == 3      # three different episodes
    assert two == one
    with pytest.raises(ValueError, match="workers must be >= 1"):
        ev.evaluate(policy, workers=0, **args)
