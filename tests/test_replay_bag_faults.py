"""Damaged bags: a real recorded mcap truncated at several offsets, a topic of a message type
that is not installed, a missing bag. The reader must say what is wrong in one line and
yield everything readable; `./nermo replay` must replay that and exit 3, and the other bag
tools (video, figures; nermo_perception.bagio) read it as far as it goes (the two commands also
exit 3 then, their warnings on stderr)."""
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


CHUNK = 1 << 20       # rosbags writes its mcap in chunks of 1 MiB (the last one at close)


@pytest.fixture(scope="module")
def recorded_bag(tmp_path_factory):
    """20 s of sim_node's topics: ~3.5 MB, so some cuts fall between complete chunks."""
    d = tmp_path_factory.mktemp("bag")
    r = subprocess.run([str(ROOT / "nermo"), "up", "--nodes", "sim", "--terrain", "flat", "--duration", "20",
                        "--real-time-factor", "0", "--record", str(d / "run"), "--log-dir", str(d / "logs")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    return d / "run"


def _count(reader):
    return sum(1 for _ in reader.messages())


def test_truncated_mcap_reports_and_reads_the_complete_part(recorded_bag, tmp_path):
    from nermo_cli.bag_replay import BagError, BagReader
    full = BagReader(recorded_bag)
    assert full.mode == "rosbags" and not full.problems
    n_full = _count(full)
    assert n_full > 300
    data = (recorded_bag / "run.mcap").read_bytes()
    assert len(data) > 3 * CHUNK
    previous, partial = 0, []
    for frac in (0.2, 0.5, 0.8, 0.97):
        cut = tmp_path / f"cut{int(frac * 100)}"
        shutil.copytree(recorded_bag, cut)
        (cut / "run.mcap").write_bytes(data[:int(len(data) * frac)])
        if len(data) * frac < CHUNK:          # not one complete chunk: nothing readable, one clear error
            with pytest.raises(BagError, match="nothing readable"):
                BagReader(cut)
            continue
        bag = BagReader(cut)
        n = _count(bag)
        assert bag.mode == "stream"
        assert any("truncated" in p for p in bag.problems), bag.problems
        assert previous < n <= n_full and (frac > 0.9 or n < n_full), (frac, n, n_full)
        partial += [frac] if n < n_full else []
        previous = n
    assert {0.5, 0.8} <= set(partial)         # the complete chunks before a cut are read back
    assert previous > 0.8 * n_full            # 97 % of the file: most messages survive
    # a file cut inside its magic/header, an empty one (a recorder killed before its first chunk)
    for name, content in (("tiny.mcap", data[:5]), ("empty.mcap", b"")):
        (tmp_path / name).write_bytes(content)
        with pytest.raises(BagError, match="nothing readable"):
            BagReader(tmp_path / name)
    with pytest.raises(BagError, match="no such file"):
        BagReader(tmp_path / "absent")


def _killed_recording(recorded_bag, tmp_path, frac=0.6):
    """What a SIGKILLed recorder leaves: the mcap cut mid-write and no metadata.yaml (written at close)."""
    cut = tmp_path / "killed"
    shutil.copytree(recorded_bag, cut)
    data = (cut / "run.mcap").read_bytes()
    (cut / "run.mcap").write_bytes(data[:int(len(data) * frac)])
    (cut / "metadata.yaml").unlink()
    return cut


def test_every_bag_tool_reads_a_killed_recording_up_to_its_cut(recorded_bag, tmp_path):
    import nermo_topics
    from nermo_perception import bagio
    from nermo_policy import episode_video
    cut = _killed_recording(recorded_bag, tmp_path)
    whole, part = episode_video.read_bag_motion(recorded_bag), episode_video.read_bag_motion(cut)
    assert whole["problems"] == [] and any("truncated" in p for p in part["problems"]), part["problems"]
    n = len(part["joint_t"])
    assert 100 < n < len(whole["joint_t"]) and part["terrain"] == whole["terrain"] == "flat"
    assert part["joint_t"].tolist() == whole["joint_t"][:n].tolist()            # what was read is what was recorded
    problems = []
    t_whole, _, _ = bagio.read_imu(recorded_bag)
    t_part, g_part, _ = bagio.read_imu(cut, problems=problems)
    assert 100 < len(t_part) < len(t_whole) and t_part.tolist() == t_whole[:len(t_part)].tolist()
    assert g_part.shape == (len(t_part), 3) and any("metadata.yaml is missing" in p for p in problems), problems
    assert set(bagio.topics_in(cut)) >= {nermo_topics.IMU, nermo_topics.JOINT_STATES}


def test_video_cli_films_a_killed_recording_and_says_it_was_cut(recorded_bag, tmp_path):
    cut = _killed_recording(recorded_bag, tmp_path)
    gif = tmp_path / "cut.gif"
    r = subprocess.run([str(ROOT / "nermo"), "video", "--bag", str(cut), "--out", str(gif), "--size", "64x48",
                        "--fps", "2"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 3, r.stdout + r.stderr          # as replay's: made from what a damaged bag holds
    assert "warning:" in r.stderr and "truncated" in r.stderr and gif.stat().st_size > 0, r.stdout + r.stderr
    assert "wrote" in r.stdout, r.stdout


def test_figures_cli_draws_a_killed_recording_and_exits_3(recorded_bag, tmp_path):
    cut = _killed_recording(recorded_bag, tmp_path)
    for bag, code in ((recorded_bag, 0), (cut, 3)):
        out = tmp_path / f"fig_{code}"
        r = subprocess.run([str(ROOT / "nermo"), "figures", "--bag", str(bag), "--stride-period", "0.8",
                            "--out", str(out)], capture_output=True, text=True, timeout=120)
        assert r.returncode == code, r.stdout + r.stderr
        assert ("truncated" in r.stderr) == (code == 3), r.stderr
        assert len(list(out.glob("*.png"))) == 2, r.stdout


def test_a_bag_without_its_metadata_is_read_whole_and_says_what_is_missing(recorded_bag, tmp_path):
    from nermo_cli.bag_replay import BagReader
    n_full = _count(BagReader(recorded_bag))
    d = tmp_path / "nometa"
    shutil.copytree(recorded_bag, d)
    (d / "metadata.yaml").unlink()
    bag = BagReader(d)
    assert bag.mode == "stream" and _count(bag) == n_full
    assert any("metadata.yaml is missing" in p for p in bag.problems), bag.problems


def test_replay_cli_on_a_bag_with_nothing_readable_exits_2(tmp_path):
    d = tmp_path / "killed"          # what a SIGKILLed recording of under 1 MiB leaves
    d.mkdir()
    (d / "killed.mcap").write_bytes(b"")
    r = subprocess.run([str(ROOT / "nermo"), "replay", str(d)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "nothing readable" in r.stderr, r.stdout + r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_replay_cli_on_a_truncated_bag_replays_the_rest_and_exits_3(recorded_bag, tmp_path):
    cut = tmp_path / "cut"
    shutil.copytree(recorded_bag, cut)
    data = (cut / "run.mcap").read_bytes()
    (cut / "run.mcap").write_bytes(data[:int(len(data) * 0.97)])       # the summary section is lost
    r = subprocess.run([str(ROOT / "nermo"), "replay", str(cut), "--rate", "0"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 3, r.stdout + r.stderr
    assert "truncated" in r.stderr and "messages replayed" in r.stdout
    replayed = int(r.stdout.split("messages replayed")[0].split()[-1])
    assert replayed > 0


def test_unknown_message_type_is_skipped_and_named(recorded_bag, tmp_path, ros_context):
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg

    from nermo_cli.bag_replay import BagReader, Replayer
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg("float64 x", "nowhere_msgs/msg/Thing"))
    d = tmp_path / "mixed"
    with Writer(d, version=9) as w:
        c1 = w.add_connection("/thing", "nowhere_msgs/msg/Thing", typestore=store)
        c2 = w.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
        Thing = store.types["nowhere_msgs/msg/Thing"]
        String = store.types["std_msgs/msg/String"]
        for i in range(5):
            w.write(c1, 1000 + i, store.serialize_cdr(Thing(x=float(i)), "nowhere_msgs/msg/Thing"))
            w.write(c2, 1000 + i, store.serialize_cdr(String(data=str(i)), "std_msgs/msg/String"))
    bag = BagReader(d)
    rep = Replayer(bag, ros_context, rate=0)
    counts = rep.play()
    rep.close()
    assert counts == {"/chatter": 5}
    assert any("/thing" in p and "nowhere_msgs/msg/Thing" in p and "unknown message type" in p for p in bag.problems)


def test_sqlite3_storage_round_trip(tmp_path, ros_context):
    import time

    from rclpy.node import Node
    from std_msgs.msg import String

    from nermo_cli.bag_recorder import BagRecorder
    from nermo_cli.bag_replay import BagReader
    node = Node("talker", context=ros_context)
    pub = node.create_publisher(String, "/chatter_sql", 10)
    rec = BagRecorder(tmp_path / "sq", topics=["/chatter_sql"], storage="sqlite3").start(ros_context)
    end = time.monotonic() + 20
    while pub.get_subscription_count() == 0 and time.monotonic() < end:
        time.sleep(0.05)
    time.sleep(0.3)
    for i in range(10):
        pub.publish(String(data=f"m{i}"))
        time.sleep(0.01)
    time.sleep(0.5)
    counts = rec.stop()
    node.destroy_node()
    assert counts == {"/chatter_sql": 10}
    assert list((tmp_path / "sq").glob("*.db3"))
    bag = BagReader(tmp_path / "sq")
    assert [m.topic for m in bag.messages()] == ["/chatter_sql"] * 10 and not bag.problems


# ---- `./nermo replay`: --wait that ends without subscribers, Ctrl-C, bad numbers ---------------

def _sparse_bag(d):
    """/chatter_sparse at 0 s, 1 s and 120 s of bag time."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    String = store.types["std_msgs/msg/String"]
    with Writer(d, version=9) as w:
        c = w.add_connection("/chatter_sparse", "std_msgs/msg/String", typestore=store)
        for i, t in enumerate((0, 1, 120)):
            w.write(c, t * 1_000_000_000, store.serialize_cdr(String(data=str(i)), "std_msgs/msg/String"))
    return d


def test_replay_ctrl_c_during_a_long_gap_stops_at_once_with_130(tmp_path):
    import signal
    import time
    bag = _sparse_bag(tmp_path / "sparse")
    p = subprocess.Popen([str(ROOT / "nermo"), "replay", str(bag)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    try:
        assert "topics at rate" in p.stdout.readline()
        time.sleep(2.0)                     # into the 119 s gap before the last message
        p.send_signal(signal.SIGINT)
        t0 = time.monotonic()
        out, err = p.communicate(timeout=20)          # a time.sleep(119) would not have noticed
        assert time.monotonic() - t0 < 10
    finally:
        p.kill()
        p.wait()
    assert p.returncode == 130, out + err
    assert "2 messages replayed (interrupted)" in out, out


def test_replay_wait_without_subscribers_says_so(tmp_path):
    bag = _sparse_bag(tmp_path / "sparse")
    r = subprocess.run([str(ROOT / "nermo"), "replay", str(bag), "--rate", "0", "--wait", "0.5"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "no subscriber after --wait 0.5 s on /chatter_sparse" in r.stderr, r.stderr


@pytest.mark.parametrize("args, text", [
    (["--wait", "-1"], "--wait must be >= 0"),
    (["--wait", "nan"], "--wait must be >= 0"),
    (["--rate", "nan"], "--rate must be >= 0"),
    (["--rate", "inf"], "--rate must be >= 0"),
])
def test_replay_bad_numbers_are_one_line_errors(tmp_path, args, text):
    bag = _sparse_bag(tmp_path / "sparse")
    r = subprocess.run([str(ROOT / "nermo"), "replay", str(bag), *args], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and text in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_replay_topics_with_clock_plays_their_timeline_and_delivers_every_message(tmp_path, ros_context):
    """--topics with --clock: /clock ticks at the chosen topics' messages only, from the first of
    them (the bag's earlier messages of other topics are not waited through), and a reliable
    subscriber gets every message, the last one included (the replay waits for its acks)."""
    import threading

    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String
    store = get_typestore(Stores.ROS2_JAZZY)
    S = store.types["std_msgs/msg/String"]
    d = tmp_path / "two"
    n_late, t_late = 300, 5_000_000_000                   # /late from 5 s of bag time on
    with Writer(d, version=9) as w:
        early = w.add_connection("/replay_early", "std_msgs/msg/String", typestore=store)
        late = w.add_connection("/replay_late", "std_msgs/msg/String", typestore=store)
        for i in range(50):
            w.write(early, i * 100_000_000, store.serialize_cdr(S(data=f"e{i}"), "std_msgs/msg/String"))
        for i in range(n_late):
            w.write(late, t_late + i * 1_000_000, store.serialize_cdr(S(data=f"l{i}"), "std_msgs/msg/String"))
    node = Node("replay_listener", context=ros_context)
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    got, clocks = [], []
    node.create_subscription(String, "/replay_late", lambda m: got.append(m.data), qos)
    node.create_subscription(Clock, "/clock", lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec), qos)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    spinning = threading.Thread(target=ex.spin, daemon=True)
    spinning.start()
    try:
        r = subprocess.run([str(ROOT / "nermo"), "replay", str(d), "--topics", "/replay_late", "--clock",
                            "--rate", "1", "--wait", "20"], capture_output=True, text=True, timeout=60)
        assert r.returncode == 0, r.stdout + r.stderr
        assert f"{n_late} messages replayed" in r.stdout, r.stdout
    finally:
        ex.shutdown(timeout_sec=2.0)
        node.destroy_node()
    assert got == [f"l{i}" for i in range(n_late)]                        # all, in order, the last too
    assert len(clocks) == n_late and clocks[0] == t_late and clocks[-1] == t_late + (n_late - 1) * 1_000_000
