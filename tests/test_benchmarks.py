"""The benchmarks' baselines are what they claim to be (their timings are not tested)."""
from nermo_cli.benchmarks.env import bench


def test_the_env_benchmark_replays_exactly_the_physics_the_env_did():
    # its bare mj_step baseline replays each stride from the recorded state with the recorded
    # controls; if that were not the same physics, the ratio would compare different work
    for terrain, policy in (("flat", "trot"), ("ramp:slope_deg=10", "random")):
        r = bench(terrain, 4, policy)
        assert r["same_physics"] and r["strides"] == 4, r
        assert r["bare_wall"] > 0 and r["wall"] > 0


def test_the_block_speedup_benchmark_compares_the_same_episodes():
    from nermo_cli.benchmarks.env import block_speedup
    r = block_speedup("stairs:step_height=0.01", 5)
    assert r["same"] and r["strides"] == 5 and r["speedup"] > 0, r


def test_the_island_benchmark_compares_the_same_episodes_with_islands_on_and_off():
    from nermo_cli.benchmarks.env import island_speedup
    r = island_speedup("spiral:step_height=0.015", 5)
    assert r["same"] and r["strides"] == 5 and r["speedup"] > 0, r
    assert r["islands_off"] == {"off": True, "default": False}, r


def test_the_breakdown_times_the_block_path_on_the_same_stream():
    from nermo_cli.benchmarks.env import breakdown
    b = breakdown(strides=2)
    assert b["block_same"] and b["block_ms"] > 0 and b["sim_ms"] > 0, b


def test_the_workers_benchmark_keeps_the_strides_per_update_and_counts_the_workers_cpu(tmp_path):
    import io
    import pytest
    from nermo_cli.benchmarks.train_workers import compare, n_steps_for
    cfg = {"n_envs": 2, "ppo": {"n_steps": 16}}
    assert [n_steps_for(cfg, k) for k in (1, 2, 4, 8)] == [32, 16, 8, 4]
    with pytest.raises(ValueError, match="3 workers do not divide the config's 32 strides per update"):
        n_steps_for(cfg, 3)
    config = tmp_path / "tiny.yaml"
    config.write_text("terrain: flat\nn_envs: 2\nppo: {n_steps: 16, batch_size: 16, n_epochs: 1}\n")
    out = io.StringIO()
    r = compare(config, [1, 2], 32, 1, out=out)
    assert [(x["workers"], x["n_steps"], x["strides"]) for x in r["runs"]] == [(1, 32, 32), (2, 16, 32)]
    assert all(x["worker_cores"] > 0 and x["strides_per_s"] > 0 for x in r["runs"]), r
    assert "2 workers: median" in out.getvalue()


def test_the_eval_workers_benchmark_says_whether_the_results_agree(capsys, monkeypatch):
    from nermo_cli.benchmarks import eval_workers
    eval_workers.compare("open-loop", "flat", 2, [2], 1)
    out = capsys.readouterr().out
    assert out.count("result the same as one process's: yes") == 2, out
    # a worker count whose result differed would say so
    from nermo_policy import evaluate
    real = evaluate.evaluate
    monkeypatch.setattr(evaluate, "evaluate", lambda *a, workers=1, **k: {**real(*a, **k), "n": workers})
    eval_workers.compare("open-loop", "flat", 1, [2], 1)
    assert "result the same as one process's: NO" in capsys.readouterr().out
