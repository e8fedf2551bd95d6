"""The wire protocol codec (nermo_sim.serial.protocol): round trips, resync, fault counting."""
import math
import random
import struct

import pytest

from nermo_sim.robot import load_description
from nermo_sim.serial import protocol as P

NAMES = load_description().joint_names
NJ = len(NAMES)


def sample_frames(rng, n=50):
    out = []
    for k in range(n):
        kind = k % 4
        if kind == 0:
            out.append((P.IMU, P.ImuSample(rng.randrange(2 ** 32), tuple(rng.randint(-32768, 32767) for _ in range(3)),
                                           tuple(rng.randint(-32768, 32767) for _ in range(3)), rng.randrange(64))))
        elif kind == 1:
            out.append((P.JOINT_POSITIONS, P.JointPositions(rng.randrange(2 ** 32),
                                                            tuple(rng.randint(-32768, 32767) for _ in range(NJ)))))
        elif kind == 2:
            out.append((P.SERVO_COMMAND, P.ServoCommand(tuple(rng.randint(-32768, 32767) for _ in range(NJ)))))
        else:
            out.append((P.HELLO, P.Hello(role=rng.choice([P.ROLE_HOST, P.ROLE_ROBOT]), joint_count=NJ,
                                         names_crc=P.joint_names_crc(NAMES), imu_rate_hz=100,
                                         uptime_ms=rng.randrange(2 ** 32))))
    return out


def test_crc_is_ccitt_false_check_value():
    # the documented check value of CRC-16/CCITT-FALSE
    assert P.crc16(b"123456789") == 0x29B1


@pytest.mark.parametrize("ftype", [P.HELLO, P.IMU, P.JOINT_POSITIONS, P.SERVO_COMMAND])
def test_round_trip_every_type(ftype):
    rng = random.Random(ftype)
    frames = [f for f in sample_frames(rng, 40) if f[0] == ftype]
    w = P.FrameWriter()
    data = b"".join(w.frame(t, p) for t, p in frames)
    dec = P.StreamDecoder()
    got = dec.feed(data)
    assert [(f.type, f.payload) for f in got] == frames
    assert [f.seq for f in got] == list(range(len(frames)))
    assert dec.stats.dropped() == 0 and dec.stats.garbage_bytes == 0 and dec.stats.seq_gaps == 0


def test_documented_frame_sizes():
    w = P.FrameWriter()
    assert len(w.frame(P.IMU, P.ImuSample(0, (0, 0, 0), (0, 0, 0)))) == 9 + 17
    assert len(w.frame(P.JOINT_POSITIONS, P.JointPositions(0, (0,) * 13))) == 9 + 30
    assert len(w.frame(P.SERVO_COMMAND, P.ServoCommand((0,) * 13))) == 9 + 26
    assert len(w.frame(P.HELLO, P.Hello(P.ROLE_HOST, 13, 0))) == 9 + 12


def test_byte_layout_matches_docs():
    """The example frame printed in docs/serial-protocol.md."""
    data = P.encode_frame(P.IMU, 0x0102, P.ImuSample(1000, (131, -131, 0), (0, 0, 16384), 0))
    assert data[:2] == b"\xAA\x55" and data[2] == 0x10 and data[3] == 0x10
    assert data[4:6] == b"\x02\x01" and data[6] == 17
    assert struct.unpack_from("<I6hB", data, 7) == (1000, 131, -131, 0, 0, 0, 16384, 0)
    assert struct.unpack_from("<H", data, len(data) - 2)[0] == P.crc16(data[2:-2])


def test_the_docs_test_vectors_round_trip():
    """docs/serial-protocol.md's test vectors decode to what their labels say and encode back to
    the same bytes; the joint-order hash and the standing pose it states are the code's."""
    import re
    from pathlib import Path

    from nermo_sim.kinematics import standing_pose
    doc = (Path(__file__).resolve().parents[4] / "docs" / "serial-protocol.md").read_text()
    block = doc.split("### Test vectors", 1)[1].split("```")[1]
    lines = re.findall(r"^(.+?):\s+((?:[0-9A-F]{2} ?)+)$", block, re.M)
    vectors = {label.strip(): bytes.fromhex(hexes) for label, hexes in lines}
    assert len(vectors) == 4, vectors.keys()
    frames = {}
    for label, data in vectors.items():
        dec = P.StreamDecoder()
        got = dec.feed(data)
        assert len(got) == 1 and dec.stats.dropped() == 0 and dec.stats.garbage_bytes == 0, label
        f = got[0]
        assert P.encode_frame(f.type, f.seq, f.payload, version=f.version) == data, label
        frames[label.split(",")[0]] = f
    assert frames["IMU"].payload == P.ImuSample(1000, (131, -131, 0), (0, 0, 16384), 0) and frames["IMU"].seq == 0x0102
    robot, host = frames["robot HELLO"].payload, frames["host HELLO"].payload
    assert (robot.role, robot.imu_rate_hz, robot.uptime_ms) == (P.ROLE_ROBOT, 100, 1000)
    assert (host.role, host.imu_rate_hz, host.uptime_ms) == (P.ROLE_HOST, 0, 0)
    assert robot.names_crc == host.names_crc == P.joint_names_crc(NAMES)
    assert f"today `0x{P.joint_names_crc(NAMES):04X}`" in doc
    pose = standing_pose()
    want = tuple(P.rad_to_centideg(pose[n]) for n in NAMES)
    assert frames["SERVO_COMMAND"].payload.targets == want
    hip, knee = want[0], want[1]
    assert f"today {hip}, {knee} for every leg's hip" in doc.replace("\u2212", "-")


def test_arbitrary_chunking():
    rng = random.Random(1)
    frames = sample_frames(rng, 200)
    w = P.FrameWriter()
    data = b"".join(w.frame(t, p) for t, p in frames)
    dec = P.StreamDecoder()
    got = []
    i = 0
    while i < len(data):
        k = rng.randint(1, 40)
        got += dec.feed(data[i:i + k])
        i += k
    assert [(f.type, f.payload) for f in got] == frames


def test_resync_after_garbage_counts_the_garbage_bytes():
    rng = random.Random(2)
    frames = sample_frames(rng, 100)
    w = P.FrameWriter()
    data = bytearray()
    injected = 0
    for t, p in frames:
        if rng.random() < 0.3:
            junk = bytes(rng.choice([0x00, 0xFF, 0xAA, 0x55, 0x13]) for _ in range(rng.randint(1, 20)))
            junk = junk.replace(P.SYNC, b"\x00\x00")      # a junk burst without a sync in it
            if junk.endswith(b"\xAA"):
                junk = junk[:-1] + b"\x00"
            data += junk
            injected += len(junk)
        data += w.frame(t, p)
    dec = P.StreamDecoder()
    got = dec.feed(bytes(data))
    assert [(f.type, f.payload) for f in got] == frames
    assert dec.stats.garbage_bytes == injected > 0
    assert dec.stats.dropped() == 0


def test_random_garbage_never_crashes_and_real_frames_survive():
    rng = random.Random(3)
    frames = sample_frames(rng, 300)
    w = P.FrameWriter()
    data = bytearray()
    for t, p in frames:
        data += bytes(rng.randrange(256) for _ in range(rng.randint(0, 30)))
        data += w.frame(t, p)
    dec = P.StreamDecoder()
    got = dec.feed(bytes(data))
    # a garbage burst may contain a false sync that swallows nothing: every real frame is found
    assert [(f.type, f.payload) for f in got] == frames


def test_bad_crc_counted_and_stream_goes_on():
    rng = random.Random(4)
    frames = sample_frames(rng, 400)
    w = P.FrameWriter()
    data = bytearray()
    corrupted = []
    for k, (t, p) in enumerate(frames):
        f = bytearray(w.frame(t, p))
        if rng.random() < 0.1:
            f[-1 - rng.randrange(2)] ^= 1 << rng.randrange(8)    # flip one bit of the CRC
            corrupted.append(k)
        data += f
    dec = P.StreamDecoder()
    got = dec.feed(bytes(data))
    expected = [fr for k, fr in enumerate(frames) if k not in set(corrupted)]
    assert [(f.type, f.payload) for f in got] == expected
    assert dec.stats.bad_crc == len(corrupted) > 0
    assert dec.stats.seq_gaps == len(corrupted)
    assert dec.stats.garbage_bytes == 0 and dec.stats.truncated == 0


def test_payload_bit_flip_detected():
    w = P.FrameWriter()
    good = w.frame(P.IMU, P.ImuSample(5, (1, 2, 3), (4, 5, 6)))
    for bit in range(8 * (len(good) - 4)):
        f = bytearray(good)
        f[2 + bit // 8] ^= 1 << (bit % 8)
        dec = P.StreamDecoder()
        assert dec.feed(bytes(f)) == []
        assert dec.stats.frames == 0


def test_truncated_frames_counted():
    rng = random.Random(5)
    frames = sample_frames(rng, 400)
    w = P.FrameWriter()
    data = bytearray()
    truncated = set()
    for k, (t, p) in enumerate(frames):
        f = w.frame(t, p)
        if rng.random() < 0.1:
            f = f[:rng.randint(2, len(f) - 1)]     # at least the sync survives
            truncated.add(k)
        data += f
    dec = P.StreamDecoder()
    got = dec.feed(bytes(data))
    expected = [fr for k, fr in enumerate(frames) if k not in truncated]
    assert [(f.type, f.payload) for f in got] == expected
    assert dec.stats.truncated == len(truncated) > 0
    assert dec.stats.bad_crc == 0


def test_a_frame_after_a_cut_one_is_neither_held_back_nor_lost_at_the_end():
    """A cut frame whose claimed length runs past the bytes received so far must not hold back a
    complete frame that already arrived inside that length (before: it waited up to 73 bytes for
    the claimed end, and finish() dropped the frame when the stream ended there)."""
    w = P.FrameWriter()
    good = w.frame(P.IMU, P.ImuSample(5, (1, 2, 3), (4, 5, 6)))
    cut = bytes.fromhex("aa551010000040")        # a header claiming 64 bytes of payload, then nothing
    dec = P.StreamDecoder()
    assert [f.payload for f in dec.feed(cut + good)] == [P.ImuSample(5, (1, 2, 3), (4, 5, 6))]
    assert dec.stats.truncated == 1 and dec.stats.garbage_bytes == 0
    dec.finish()
    assert dec.stats.truncated == 1 and dec.stats.frames == 1


def test_every_frame_comes_out_when_its_last_byte_arrives_whatever_the_chunking():
    """Cut frames, bit flips and garbage with sync bytes in it, fed whole, byte by byte and in
    random chunks: the same frames and counters, and each frame is yielded by the feed that
    brings its last byte."""
    rng = random.Random(11)
    frames = sample_frames(rng, 400)
    w = P.FrameWriter()
    data, ends = bytearray(), []
    for t, p in frames:
        if rng.random() < 0.2:
            data += bytes(rng.choice([0xAA, 0x55, 0x00, 0x40, 0x10]) for _ in range(rng.randint(1, 8)))
        f = bytearray(w.frame(t, p))
        r = rng.random()
        if r < 0.1:
            f = f[:rng.randint(2, len(f) - 1)]
        elif r < 0.15:
            f[rng.randrange(2, len(f))] ^= 1 << rng.randrange(8)
        data += f
        ends.append(len(data))
    whole = P.StreamDecoder()
    expected = [(f.type, f.seq, f.payload) for f in whole.feed(bytes(data))]
    whole.finish()
    assert len(expected) > 300
    bytewise, arrival = P.StreamDecoder(), []
    got = []
    for i in range(len(data)):
        new = bytewise.feed(data[i:i + 1])
        got += [(f.type, f.seq, f.payload) for f in new]
        arrival += [i + 1] * len(new)
    bytewise.finish()
    assert got == expected and bytewise.stats.as_dict() == whole.stats.as_dict()
    assert set(arrival) <= set(ends)                 # each frame the moment its last byte came
    chunked, got, i = P.StreamDecoder(), [], 0
    while i < len(data):
        k = rng.randint(1, 60)
        got += [(f.type, f.seq, f.payload) for f in chunked.feed(data[i:i + k])]
        i += k
    chunked.finish()
    assert got == expected and chunked.stats.as_dict() == whole.stats.as_dict()


def test_truncated_at_end_of_stream():
    w = P.FrameWriter()
    dec = P.StreamDecoder()
    f = w.frame(P.IMU, P.ImuSample(5, (1, 2, 3), (4, 5, 6)))
    assert dec.feed(f[:10]) == []
    dec.finish()
    assert dec.stats.truncated == 1


def test_unknown_version_and_type_rejected_and_counted():
    w = P.FrameWriter()
    imu = P.encode_payload(P.IMU, P.ImuSample(5, (1, 2, 3), (4, 5, 6)))
    data = (P.encode_frame(P.IMU, 0, imu, version=(2 << 4) | 0)      # major 2
            + P.encode_frame(0x7E, 1, b"\x01\x02")                    # unknown type
            + P.encode_frame(P.IMU, 2, imu[:5])                       # too short for its type
            + P.encode_frame(P.IMU, 3, imu, version=(1 << 4) | 3)     # newer minor: accepted
            + w.frame(P.HELLO, P.Hello(P.ROLE_ROBOT, NJ, 0)))
    dec = P.StreamDecoder()
    got = dec.feed(data)
    assert [f.type for f in got] == [P.IMU, P.HELLO]
    assert dec.stats.unknown_version == 1 and dec.stats.unknown_type == 1 and dec.stats.bad_length == 1


def test_a_robot_on_another_major_version_is_named_in_the_links_status():
    from nermo_sim.serial.bridge_core import waiting_message
    dec = P.StreamDecoder()
    assert waiting_message(dec.stats) == "connected, waiting for the robot's hello"
    hello = P.encode_payload(P.HELLO, P.Hello(P.ROLE_ROBOT, NJ, 0))
    dec.feed(P.encode_frame(P.HELLO, 0, hello, version=(2 << 4) | 1) * 3)     # v2.1 firmware's HELLOs
    assert dec.stats.frames == 0
    assert waiting_message(dec.stats) == ("connected, waiting for the robot's hello; 3 frames of protocol v2.1 "
                                          "dropped: this bridge speaks v1.x (docs/serial-protocol.md)")


def test_minor_version_may_append_fields():
    """A v1.x robot may append fields to a payload: a v1.0 decoder reads the known prefix."""
    imu = P.encode_payload(P.IMU, P.ImuSample(5, (1, 2, 3), (4, 5, 6))) + b"\x99\x00"
    got = P.StreamDecoder().feed(P.encode_frame(P.IMU, 0, imu, version=0x11))
    assert got[0].payload == P.ImuSample(5, (1, 2, 3), (4, 5, 6))


def test_joint_frames_cannot_be_extended_within_a_major_version():
    """JOINT_POSITIONS and SERVO_COMMAND: the length is the joint count, so bytes a newer minor
    version appended read as more joints (which the bridge and the robot then drop and count);
    docs/serial-protocol.md says so and keeps minor extensions to the fixed-size types."""
    pos = tuple(range(NJ))
    jp = P.encode_payload(P.JOINT_POSITIONS, P.JointPositions(7, pos)) + b"\x05\x00"
    sc = P.encode_payload(P.SERVO_COMMAND, P.ServoCommand(pos)) + b"\x05\x00"
    got = P.StreamDecoder().feed(P.encode_frame(P.JOINT_POSITIONS, 0, jp, version=0x11)
                                 + P.encode_frame(P.SERVO_COMMAND, 1, sc, version=0x11))
    assert [len(f.payload.positions if f.type == P.JOINT_POSITIONS else f.payload.targets) for f in got] == [NJ + 1] * 2
    dec = P.StreamDecoder()
    assert dec.feed(P.encode_frame(P.JOINT_POSITIONS, 0, jp + b"\x05")) == [] and dec.stats.bad_length == 1


def test_encode_rejects_out_of_range():
    with pytest.raises(P.ProtocolError, match="int16"):
        P.encode_payload(P.SERVO_COMMAND, P.ServoCommand((40000,)))
    with pytest.raises(P.ProtocolError, match="unknown frame type"):
        P.encode_payload(0x55, None)


def test_unit_conversions_lossless_on_lsb_grid():
    rng = random.Random(6)
    for _ in range(1000):
        g = tuple(rng.randint(-32767, 32766) for _ in range(3))
        a = tuple(rng.randint(-32767, 32766) for _ in range(3))
        assert P.gyro_rad_s_to_counts(P.gyro_counts_to_rad_s(g)) == (g, 0)
        assert P.accel_mps2_to_counts(P.accel_counts_to_mps2(a)) == (a, 0)
    # datasheet scales: 131 LSB = 1 deg/s, 16384 LSB = 1 g
    assert P.gyro_counts_to_rad_s((131, 0, 0))[0] == pytest.approx(math.radians(1.0))
    assert P.accel_counts_to_mps2((16384, 0, 0))[0] == pytest.approx(9.80665)
    counts, flags = P.accel_mps2_to_counts((0.0, 0.0, 3 * 9.81))
    assert counts[2] == 32767 and flags == P.FLAG_ACCEL_SAT_Z
    counts, flags = P.gyro_rad_s_to_counts((-10.0, 0.0, 0.0))
    assert counts[0] == -32768 and flags == P.FLAG_GYRO_SAT_X
    for q in (-2.15, 0.0, 0.95, 2.6):
        assert abs(P.centideg_to_rad(P.rad_to_centideg(q)) - q) <= 0.5 / P.CENTIDEG_PER_RAD


def test_joint_order_comes_from_the_description():
    assert P.joint_names_crc(NAMES) == P.crc16(",".join(NAMES).encode())
    assert P.joint_names_crc(NAMES) != P.joint_names_crc(tuple(reversed(NAMES)))
