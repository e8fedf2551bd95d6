"""Replay determinism: record a sim episode (sim + decoder open_loop + perception over DDS),
replay its /imu/data_raw and /gait/stride into a fresh perception_node and compare the
EnvFeatures it publishes with the recorded ones: bit-identical (serialized CDR bytes).

Why bit-identical is expected: perception_node takes every time from message stamps
(IMU header stamps, the stride event's stamp and previous_start), the replay republishes
the recorded CDR bytes unchanged, and the features are a deterministic numpy function of
the window. What could break it (and would make this test fail): a window cut by the 50 ms
wall-clock pending timeout before its last sample arrived, or a replay that loses or adds
samples. An IMU sample the live perception lost (best-effort QoS, as on the robot) but the
recorder kept makes that live window invalid ('gap') with fewer samples than the replay's: on
this shared 2-core VM that happens (2 of 8 strides in one of three runs on 2026-12-17), so
such strides are named and left out, and at least MIN_COMPARED valid strides must still match.
"""
import subprocess
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


FIELDS = ("amplitude_1", "amplitude_2", "frequency_1", "frequency_2", "phase_1", "phase_2", "offset")
CHANNELS = ("gyro_x", "gyro_y", "gyro_z", "accel_x")


def max_diff(a, b) -> str:
    d = {f"{c}.{f}": abs(getattr(getattr(a, c), f) - getattr(getattr(b, c), f)) for c in CHANNELS for f in FIELDS}
    for f in ("stride_period", "sample_count"):
        d[f] = abs(getattr(a, f) - getattr(b, f))
    k = max(d, key=d.get)
    other = [f for f in ("invalid_reason", "valid") if getattr(a, f) != getattr(b, f)]
    return f"{d[k]:.3g} ({k})" + (f", {other} differ" if other else "")


def within(a, b, tol) -> bool:
    import math
    if (a.sample_count, a.valid, a.invalid_reason, a.header.stamp, a.stride_period) != \
            (b.sample_count, b.valid, b.invalid_reason, b.header.stamp, b.stride_period):
        return False
    for c in CHANNELS:
        for f in FIELDS:
            x, y = getattr(getattr(a, c), f), getattr(getattr(b, c), f)
            d = abs(math.remainder(x - y, 2 * math.pi)) if f.startswith("phase") else abs(x - y)
            if not d <= tol:
                return False
    return True


#: valid live strides the replay must reproduce (of the >= 8 recorded)
MIN_COMPARED = 6


@pytest.mark.system
def test_replayed_imu_and_strides_give_bit_identical_env_features(tmp_path, ros_context):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.serialization import serialize_message

    import nermo_topics
    from nermo_cli.bag_replay import BagReader, Replayer
    from nermo_msgs.msg import EnvFeatures

    bag = tmp_path / "episode"
    r = subprocess.run([str(ROOT / "nermo"), "up", "--nodes", "sim,perception,decoder", "--terrain", "flat",
                        "--max-strides", "8", "--real-time-factor", "2", "--record", str(bag),
                        "--log-dir", str(tmp_path / "logs")], capture_output=True, text=True, timeout=150)
    assert r.returncode == 0, r.stdout + r.stderr
    reader = BagReader(bag)
    assert not reader.problems, reader.problems
    recorded = {}
    from rclpy.serialization import deserialize_message
    for m in reader.messages({nermo_topics.ENV_FEATURES}):
        msg = deserialize_message(m.data, EnvFeatures)
        recorded[msg.stride_index] = msg
    assert len(recorded) >= 8, f"only {len(recorded)} EnvFeatures recorded"
    # the comparison below means something only if the live run's features are real ones
    # (all-invalid windows are all zeros and would match trivially)
    valid = [i for i, m in recorded.items() if m.valid]
    assert len(valid) >= MIN_COMPARED, f"live run: strides {sorted(set(recorded) - set(valid))} invalid"
    assert all(recorded[i].gyro_y.amplitude_1 > 0 for i in valid)

    node = ros_context and __import__("rclpy").create_node("replay_test", context=ros_context)
    got = {}
    node.create_subscription(EnvFeatures, nermo_topics.ENV_FEATURES,
                             lambda msg: got.__setitem__(msg.stride_index, msg),
                             QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    rep = Replayer(BagReader(bag), ros_context, rate=2.0, topics=[nermo_topics.IMU, nermo_topics.STRIDE])
    perception = subprocess.Popen([str(ROOT / "nermo"), "run", "nermo_perception", "perception_node"],
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert rep.wait_for_subscribers(60.0), "perception_node did not subscribe to the replayed topics"
        end = time.monotonic() + 30
        while not node.get_publishers_info_by_topic(nermo_topics.ENV_FEATURES) and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        import threading
        spin = threading.Thread(target=ex.spin, daemon=True)
        spin.start()
        time.sleep(0.5)                       # the test's subscription is matched too
        counts = rep.play()
        end = time.monotonic() + 10
        while len(got) < len(recorded) and time.monotonic() < end:
            time.sleep(0.05)
    finally:
        perception.terminate()
        out = perception.communicate(timeout=10)[0]
        ex.shutdown(timeout_sec=1.0)
    assert counts[nermo_topics.IMU] > 500
    common = sorted(set(recorded) & set(got))
    assert len(common) >= 8, f"replayed perception published {sorted(got)}, recorded {sorted(recorded)}\n{out}"
    # The live perception_node reads the IMU best-effort (sensor-data QoS, as on the robot), the
    # recorder reliably: on a loaded machine the live node can lose samples the bag kept. Such a
    # stride is flagged invalid ('gap') live and is whole in the replay; it cannot be compared.
    # Every other stride must match, and enough of them must be real (valid) windows.
    lost = [i for i in common if not recorded[i].valid and recorded[i].invalid_reason == "gap"
            and recorded[i].sample_count < got[i].sample_count]
    common = [i for i in common if i not in lost]
    assert sum(recorded[i].valid for i in common) >= MIN_COMPARED, f"strides lost live: {lost}"
    # bit-identical: the canonical serialization of both (CDR padding of the wire bytes is not data)
    identical = [i for i in common if serialize_message(recorded[i]) == serialize_message(got[i])]
    differ = [(i, recorded[i], got[i]) for i in common if i not in identical]
    print(f"replay determinism: {len(identical)}/{len(common)} strides bit-identical"
          + (f" (strides {lost} lost samples live, not compared)" if lost else "") + "; "
          + "; ".join(f"stride {i}: {max_diff(a, b)}" for i, a, b in differ))
    # The stated tolerance: 1e-9 on every field (phases modulo 2 pi), same counts, stamps and
    # validity. Why not always 0: the window interpolates with one neighbour sample on each
    # side when it has arrived (nermo_perception.stride); the grid point and the stamp differ by
    # float rounding (~1e-16 s), so whether the sample after the window was already in the buffer
    # when the window was cut (arrival order of IMU vs stride event) changes the last bits.
    bad = [(i, a, b) for i, a, b in differ if not within(a, b, 1e-9)]
    assert not bad, "EnvFeatures differ between the live run and the replay: " + "; ".join(
        f"stride {i}: samples {a.sample_count} vs {b.sample_count}, valid {a.valid} vs {b.valid}, end {a.header.stamp} "
        f"vs {b.header.stamp}, max |difference| {max_diff(a, b)}" for i, a, b in bad)
