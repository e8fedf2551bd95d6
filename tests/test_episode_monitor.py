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
