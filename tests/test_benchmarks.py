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


def test_the_breakdown_times_the_block_path_on_the_same_stream():
    from nermo_cli.benchmarks.env import breakdown
    b = breakdown(strides=2)
    assert b["block_same"] and b["block_ms"] > 0 and b["sim_ms"] > 0, b
