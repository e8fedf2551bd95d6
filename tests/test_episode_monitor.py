"""The episode monitor of `./nermo up` counts the /odom/ground_truth samples it never saw (gaps
in the 100 Hz stamps), and the summary's timing carries the count: a monitor that falls behind
must say so instead of silently judging fewer samples."""


def _odom(t):
    from nav_msgs.msg import Odometry
    m = Odometry()
    m.header.stamp.sec = int(t)
    m.header.stamp.nanosec = int(round((t - int(t)) * 1e9))
    m.pose.pose.orientation.w = 1.0
    return m


def test_monitor_counts_odom_samples_it_missed(ros_context):
    from nermo_cli.episode import EpisodeMonitor, timing_check
    mon = EpisodeMonitor(None, context=ros_context)
    try:
        for k in (1, 2, 3, 6, 7, 8, 12):            # 4, 5 and 9, 10, 11 never arrive
            mon._on_odom(_odom(k * 0.01))
        assert mon.odom_count == 7 and mon.odom_lost == 5
        assert timing_check([], [], set(), mon.odom_lost)["monitor_lost_odom"] == 5
        mon._on_odom(_odom(0.13))
        assert mon.odom_lost == 5                   # consecutive samples add nothing
    finally:
        mon.executor.shutdown(timeout_sec=1.0)
        mon.node.destroy_node()


# ---- the judge counts a stride's samples as the in-process env does --------------------------

def test_judge_matches_the_env_stride_by_stride():
    """Feed the judge the env's own per-step states and stride boundaries (as /odom/ground_truth
    and /gait/stride would carry them): each stride's max roll rate, tilt and progress must be
    the env's. The monitor once took a running max over every sample that arrived before the
    stride event was processed (later ones counted in the ending stride) and the tilt at the
    boundary instead of one tick after it, as env._run_stride does."""
    import numpy as np
    import pytest

    from nermo_cli.episode import EpisodeJudge
    from nermo_policy.decoder import CONTROL_DT
    from nermo_policy.env import NermoTerrainEnv
    env = NermoTerrainEnv("flat", seed=3)
    env.tick_by_tick = True                 # every physics step goes through sim.step, captured here
    sim, states = env.sim, []
    step = sim.step

    def captured(targets):
        res = step(targets)
        states.append((sim.time, sim.base_position(), tuple(sim.base_quaternion()), float(sim.base_angular_velocity()[0])))
        return res
    sim.step = captured
    judge = EpisodeJudge("flat", first_stride=1)       # as `up` with a policy node: stride 0 is the standing one

    def feed(index, info):
        for s in states:
            judge.on_odom(*s)
        states.clear()
        judge.on_stride(index, round((info["sim_time"] - CONTROL_DT) / CONTROL_DT) * CONTROL_DT)

    _, info = env.reset(seed=3)
    feed(1, info)
    rng = np.random.default_rng(0)
    infos = []
    for k in range(2, 10):
        _, _, terminated, truncated, info = env.step(rng.uniform(-0.6, 0.6, 12))
        infos.append(info)
        feed(k, info)
        if terminated or truncated:
            break
    records = judge.outcome.records
    assert len(records) == len(infos) >= 3
    assert [r.max_roll_rate for r in records] == [i["max_roll_rate"] for i in infos]
    assert [r.tilt for r in records] == pytest.approx([i["tilt"] for i in infos], rel=1e-12, abs=1e-15)
    assert [r.progress for r in records] == pytest.approx([i["progress"] for i in infos], rel=1e-12, abs=1e-15)


def test_judge_counts_a_sample_in_the_stride_it_belongs_to():
    """Synthetic odometry with roll-rate spikes placed around the boundaries at 1.00, 2.00, 3.00 s,
    all of it delivered before the stride events (a late /gait/stride)."""
    from nermo_cli.episode import EpisodeJudge
    spikes = {1.01: 5.0, 1.50: 1.0, 2.00: 2.0, 2.01: 4.0, 2.02: 3.0}
    judge = EpisodeJudge("flat")
    for k in range(1, 320):
        t = round(k * 0.01, 2)
        judge.on_odom(t, (0.001 * k, 0.0, 0.05), (1.0, 0.0, 0.0, 0.0), spikes.get(t, 0.1))
    for index, stamp in ((0, 1.0), (1, 2.0), (2, 3.0)):
        judge.on_stride(index, stamp)
    first, second = judge.outcome.records
    # 1.01 s and 2.01 s are the boundary ticks' own steps (counted in no stride, as in the env);
    # 2.00 s closes the first stride, 2.02 s belongs to the second
    assert first.max_roll_rate == 2.0 and second.max_roll_rate == 3.0
